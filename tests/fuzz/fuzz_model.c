/* libFuzzer target: the face model loader on arbitrary bytes. The CRCs are fixed up first so
 * that mutated inputs reach the structural checks behind them (a CRC mismatch alone is caught
 * trivially). Whatever the loader accepts must evaluate safely: full mesh, subsets, the
 * expression basis, and every index set it hands out. */
// fuzz-link: lib/model/*.c lib/mesh/*.c lib/util/crc32.c lib/util/textline.c -lopenblas -llapacke
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "model/model.h"

static void fix_crcs(uint8_t *b, size_t len)
{
    const size_t data_start = (256 + 20 * 24 + 63) / 64 * 64; /* schemas/facemodel.md */
    if (len < data_start)
        return;
    memset(b + 104, 0, 8);
    uint32_t dc = (uint32_t)crc32(0, b + data_start, (uInt)(len - data_start));
    uint32_t hc = (uint32_t)crc32(0, b, (uInt)data_start);
    memcpy(b + 104, &hc, 4);
    memcpy(b + 108, &dc, 4);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *b = malloc(size + 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    /* Half the inputs keep their own CRCs, so the CRC checks are exercised too. */
    if (size && (data[size - 1] & 1))
        fix_crcs(b, size);
    char err[256];
    ml_model_t *m;
    int rc = ml_load_buffer(b, size, &m, err, sizeof err);
    free(b);
    if (rc)
        return 0;
    uint32_t V = ml_n_vertices(m), NI = ml_n_id(m), NE = ml_n_exp(m);
    float *out = malloc(3 * (size_t)V * sizeof *out), *B = malloc(3 * (size_t)V * (NE + 1) * sizeof *B);
    float *wid = calloc(NI + 1, sizeof *wid), *wexp = calloc(NE + 1, sizeof *wexp);
    if (out && B && wid && wexp) {
        for (uint32_t i = 0; i < NI; i++)
            wid[i] = 0.5f;
        for (uint32_t j = 0; j < NE; j++)
            wexp[j] = 0.25f;
        ml_eval(m, wid, wexp, out);
        ml_expr_basis(m, wid, out, B);
        uint32_t n, nr, nl;
        const uint32_t *idx = ml_landmarks(m, &n);
        float *sub = malloc((3 * (size_t)n + 1) * sizeof *sub);
        if (sub) {
            ml_eval_subset(m, wid, wexp, idx, n, sub);
            free(sub);
        }
        idx = ml_mouth_vertices(m, &n);
        ml_subset_t *s = ml_subset_new(m, idx, n, wid, err, sizeof err);
        if (s) {
            float *o = malloc((3 * (size_t)n + 1) * sizeof *o);
            if (o)
                ml_subset_eval(s, wexp, o);
            free(o);
            ml_subset_free(s);
        }
        idx = ml_contour(m, &nr, &nl);
        for (uint32_t i = 0; i < nr + nl; i++)
            out[3 * idx[i]] += 1.0f;
        uint32_t nt;
        const uint32_t *t = ml_triangles(m, &nt), *tu = ml_tri_uvs(m);
        uint32_t nuv;
        const float *uv = ml_uvs(m, &nuv);
        for (uint32_t i = 0; i < 3 * nt; i++) {
            out[3 * t[i]] += 1.0f;
            if (tu)
                out[0] += uv[2 * tu[i]];
        }
        for (uint32_t j = 0; j < NE; j++)
            if (ml_expr_index(m, ml_expr_name(m, j)) != (int)j)
                abort();
        for (uint32_t r = 0; r < ml_n_regions(m); r++)
            if (ml_region_index(m, ml_region_name(m, r)) != (int)r)
                abort();
    }
    free(out);
    free(B);
    free(wid);
    free(wexp);
    ml_free(m);
    return 0;
}
