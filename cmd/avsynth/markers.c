/* avsynth markers: what a marker studio records for the database actor (paper Sec. 4.2). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avsynth.h"
#include "c3d/c3d.h"
#include "mesh/mesh.h"
#include "util/geom.h"
#include "util/quat.h"
#include "util/rng.h"

int write_neutral_obj(const ml_model_t *m, const float *neutral, const char *path, char *err,
                      size_t errsz)
{
    uint32_t nt, nuv;
    const uint32_t *tri = ml_triangles(m, &nt);
    const float *uv = ml_uvs(m, &nuv);
    const uint32_t *tuv = ml_tri_uvs(m);
    return mesh_write_obj(path, neutral, ml_n_vertices(m), tuv ? uv : NULL, tuv ? nuv : 0, tri,
                          tuv, nt, "avsynth neutral scan (cm); ICT FaceKit topology (MIT)", err,
                          errsz) ? -1 : 0;
}


/* Marker sites: face-region vertices within a box around the mouth and cheeks of the neutral
 * mesh, spread evenly by farthest-point sampling (a studio places markers ~1 cm apart), the
 * first site being the one nearest the mouth centre. Returns the count chosen. */
static int choose_sites(const ml_model_t *m, const float *nv, int n, uint32_t *sites)
{
    uint32_t nl, nm;
    const uint32_t *lm = ml_landmarks(m, &nl);
    const uint32_t *mouth = ml_mouth_vertices(m, &nm);
    (void)mouth;
    float c[3] = {0};
    for (int i = 48; i < 68; i++)
        for (int k = 0; k < 3; k++)
            c[k] += nv[3 * lm[i] + k] / 20;
    /* Cheek-to-cheek width from the jaw landmarks 3 and 13; chin (8) to nose tip (30). */
    float half_w = 0.5f * fabsf(nv[3 * lm[13]] - nv[3 * lm[3]]);
    float top = nv[3 * lm[30] + 1], bottom = nv[3 * lm[8] + 1];
    int face_r = ml_region_index(m, "face");
    const uint32_t *masks = ml_region_masks(m);
    uint32_t nvtx = ml_n_vertices(m);
    uint32_t *cand = malloc(sizeof *cand * nvtx);
    float *dist = malloc(sizeof *dist * nvtx);
    if (!cand || !dist) {
        free(cand), free(dist);
        return 0;
    }
    /* Markers go on the outer skin and lips, never inside the mouth: skip vertices within the
     * inner lip contour (landmarks 60-67) or behind the lip ring. */
    float inner[16];
    for (int i = 0; i < 8; i++)
        inner[2 * i] = nv[3 * lm[60 + i]], inner[2 * i + 1] = nv[3 * lm[60 + i] + 1];
    /* ...and only where the skin faces the camera (vertex normal z > 0.4 on the neutral), as
     * a marker camera rig above and below the actor would still not see inside the nostrils
     * or under the chin. */
    float *nz = calloc(nvtx, sizeof *nz);
    uint32_t ntri;
    const uint32_t *tri = ml_triangles(m, &ntri);
    float *nrm = calloc((size_t)nvtx * 3, sizeof *nrm);
    if (!nz || !nrm) {
        free(nz), free(nrm), free(cand), free(dist);
        return 0;
    }
    for (uint32_t t = 0; t < ntri; t++) {
        const float *a = nv + 3 * tri[3 * t], *b = nv + 3 * tri[3 * t + 1], *cc = nv + 3 * tri[3 * t + 2];
        float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {cc[0] - a[0], cc[1] - a[1], cc[2] - a[2]};
        float n3[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        for (int k = 0; k < 3; k++)
            for (int d = 0; d < 3; d++)
                nrm[3 * tri[3 * t + k] + d] += n3[d];
    }
    for (uint32_t v = 0; v < nvtx; v++) {
        float l = sqrtf(nrm[3 * v] * nrm[3 * v] + nrm[3 * v + 1] * nrm[3 * v + 1] + nrm[3 * v + 2] * nrm[3 * v + 2]);
        nz[v] = l > 0 ? nrm[3 * v + 2] / l : 0;
    }
    free(nrm);
    int nc = 0;
    for (uint32_t v = 0; v < nvtx; v++) {
        if (nz[v] < 0.4f)
            continue;
        if (face_r >= 0 && !(masks[v] >> face_r & 1))
            continue;
        const float *p = nv + 3 * v;
        if (fabsf(p[0] - c[0]) > half_w || p[1] > top || p[1] < bottom || p[2] < c[2] - 4.0f)
            continue;
        if (geom_inside_polygon(inner, 8, p[0], p[1]) || (fabsf(p[0] - c[0]) < 2.5f &&
                                                 fabsf(p[1] - c[1]) < 1.2f && p[2] < c[2] - 0.4f))
            continue;
        cand[nc++] = v;
    }
    free(nz);
    int best = 0;
    float bd = 1e30f;
    for (int i = 0; i < nc; i++) {
        const float *p = nv + 3 * cand[i];
        float d = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]) +
                  (p[2] - c[2]) * (p[2] - c[2]);
        if (d < bd)
            bd = d, best = i;
    }
    int k = (int)geom_farthest_points(nv, cand, (uint32_t)nc, (uint32_t)best, (uint32_t)n, sites,
                                      dist);
    free(cand), free(dist);
    return k;
}


int write_markers(const ml_model_t *m, const float *w_id, const float *neutral,
                  const truth_t *t, int n, double noise_mm, uint64_t seed, const char *dir,
                  char *err, size_t errsz)
{
    uint32_t sites[128];
    int ns = choose_sites(m, neutral, n, sites);
    if (ns < n) {
        snprintf(err, errsz, "only %d marker sites on the model's face, want %d", ns, n);
        return -1;
    }
    ml_subset_t *sub = ml_subset_new(m, sites, (size_t)n, w_id, err, errsz);
    if (!sub)
        return -1;
    c3d_t c;
    c3d_init(&c);
    if (c3d_alloc(&c, (uint32_t)n, (uint32_t)t->n_frames, 0, 0)) {
        ml_subset_free(sub);
        snprintf(err, errsz, "out of memory for %zu marker frames", t->n_frames);
        return -1;
    }
    c.rate = 100;
    c.scale = -0.01f; /* float storage; residual resolution 0.01 mm */
    snprintf(c.units, sizeof c.units, "mm");
    char path[4096];
    snprintf(path, sizeof path, "%s/marker_map.txt", dir);
    FILE *f = fopen(path, "w");
    if (!f) {
        snprintf(err, errsz, "cannot write '%s'", path);
        goto fail;
    }
    fprintf(f, "# marker label -> face model vertex index (data/face.model numbering)\n");
    for (int i = 0; i < n; i++) {
        snprintf(c.labels + (size_t)i * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "M%03d", i + 1);
        fprintf(f, "M%03d %u\n", i + 1, sites[i]);
    }
    fclose(f);
    rng_t rng;
    rng_seed(&rng, seed * 31 + 5);
    float *pos = malloc(sizeof(float) * 3 * (size_t)n);
    if (!pos) {
        snprintf(err, errsz, "out of memory");
        goto fail;
    }
    for (size_t k = 0; k < t->n_frames; k++) {
        ml_subset_eval(sub, t->w + (size_t)t->n_exp * k, pos);
        for (int i = 0; i < n; i++) {
            float cam[3];
            quat_rotate(t->rot + 4 * k, pos + 3 * i, cam);
            float *out = c.points + ((size_t)k * (size_t)n + (size_t)i) * 3;
            for (int d = 0; d < 3; d++)
                out[d] = (float)((cam[d] + t->trans[3 * k + d]) * 10.0 + noise_mm * rng_normal(&rng));
            c.residuals[k * (size_t)n + (size_t)i] = (float)(noise_mm > 0 ? noise_mm : 0.01);
        }
    }
    free(pos);
    snprintf(path, sizeof path, "%s/markers.c3d", dir);
    if (c3d_write(path, &c, err, errsz))
        goto fail;
    c3d_free(&c);
    ml_subset_free(sub);
    return 0;
fail:
    c3d_free(&c);
    ml_subset_free(sub);
    return -1;
}
