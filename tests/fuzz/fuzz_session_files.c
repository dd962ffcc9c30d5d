/* libFuzzer target: the text files of a recorded session (issue 12), through their stream
 * entry points on the input (fmemopen: no file per execution): avdb-build's marker_map.txt
 * ("LABEL vertex" lines: lib/mocap/session_files mocap_marker_map_load) and --sentences file
 * ("start_s end_s name": mocap_sentences_load), and aveval --recording's recording.txt
 * ("occlude T0 T1" lines: lib/eval eval_read_occlusions). The first byte picks the reader (its
 * value mod 3: '0' marker map, '1' sentences, '2' recording.txt, as the seeds start); the rest
 * is the file. The marker map is read against the 100 labels M001..M100 avsynth writes plus
 * two of a studio's (LIP_UP, a 32-character one: C3D's longest), on the 24591 vertices of
 * data/face.model. Whatever is accepted must keep its promises: each point mapped at most once
 * to a vertex below the count, the count of mapped points right, every ignored label reported
 * once per line in line order (a non-empty field without blanks); the sentences non-empty,
 * finite, 0 <= start < end, in order without overlaps, names of 1..63 printable characters
 * (what the database builder takes); the occlusions finite [T0, T1] with T0 <= T1 in µs (no
 * arrays when there are none). Every refusal is one line naming the file. Bounded work: one
 * pass over the bytes (the marker map: a label lookup over 102 points per line).
 *
 * lib/eval's other functions evaluate the face model: they are not called here, and the four
 * lib/model functions eval.c refers to are stubs that abort, so that the target needs neither
 * the model nor the BLAS lib/model links. */
// fuzz-link: lib/mocap/session_files.c lib/c3d/c3d.c lib/eval/eval.c lib/util/textline.c
#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "c3d/c3d.h"
#include "eval/eval.h"
#include "mocap/session_files.h"

/* Not called by eval_read_occlusions_fp (see above). */
uint32_t ml_n_exp(const ml_model_t *m) { (void)m; abort(); }
int ml_expr_index(const ml_model_t *m, const char *name) { (void)m, (void)name; abort(); }
const uint32_t *ml_mouth_vertices(const ml_model_t *m, uint32_t *n)
{
    (void)m, (void)n;
    abort();
}
int ml_eval_subset(const ml_model_t *m, const float *w_id, const float *w_exp,
                   const uint32_t *idx, size_t n, float *out)
{
    (void)m, (void)w_id, (void)w_exp, (void)idx, (void)n, (void)out;
    abort();
}

#define N_POINTS 102
#define N_VERTICES 24591u

static c3d_t c3d;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    c3d_init(&c3d);
    if (c3d_alloc(&c3d, N_POINTS, 1, 0, 0))
        abort();
    for (int i = 0; i < 100; i++)
        snprintf(c3d.labels + (size_t)i * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "M%03d", i + 1);
    snprintf(c3d.labels + 100 * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "LIP_UP");
    snprintf(c3d.labels + 101 * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "%s",
             "STUDIO_MARKER_WITH_A_LONG_LABEL1");
    return 0;
}

/* A refusal: one line, naming the file (or saying it is out of memory). */
static void check_refusal(int rc, const char *err)
{
    if (rc >= 0 || !err[0] || strchr(err, '\n') ||
        (!strstr(err, "FUZZ") && !strstr(err, "out of memory")))
        abort();
}

static long last_ignored_line;

static void on_ignored(const char *path, long line, const char *label, void *user)
{
    (void)user;
    if (strcmp(path, "FUZZ") || line <= last_ignored_line || !label[0] ||
        label[strcspn(label, " \t\r\n")] || c3d_find_label(&c3d, label) >= 0)
        abort();
    last_ignored_line = line;
}

static void marker_map(FILE *fp)
{
    uint32_t vertex_of[N_POINTS], n_mapped = 12345;
    char err[512] = "";
    last_ignored_line = 0;
    int rc = mocap_marker_map_load_fp(fp, "FUZZ", &c3d, N_VERTICES, vertex_of, &n_mapped,
                                      on_ignored, NULL, err, sizeof err);
    if (rc) {
        check_refusal(rc, err);
        if (n_mapped)
            abort();
        return;
    }
    uint32_t n = 0;
    for (uint32_t i = 0; i < N_POINTS; i++)
        if (vertex_of[i] != UINT32_MAX) {
            if (vertex_of[i] >= N_VERTICES)
                abort();
            n++;
        }
    if (n != n_mapped)
        abort();
}

static void sentences(FILE *fp)
{
    mocap_sentence_t *s = (mocap_sentence_t *)&s; /* must be reset */
    size_t n = 12345;
    char err[512] = "";
    int rc = mocap_sentences_load_fp(fp, "FUZZ", &s, &n, err, sizeof err);
    if (rc) {
        check_refusal(rc, err);
        if (s || n)
            abort();
        return;
    }
    if (!s || !n)
        abort();
    for (size_t k = 0; k < n; k++) {
        size_t len = strnlen(s[k].name, sizeof s[k].name);
        if (!isfinite(s[k].start) || !isfinite(s[k].end) || !(s[k].start >= 0) ||
            !(s[k].start < s[k].end) || (k && s[k].start < s[k - 1].end) || !len ||
            len > MOCAP_SENTENCE_NAME_MAX)
            abort();
        for (size_t j = 0; j < len; j++)
            if ((unsigned char)s[k].name[j] <= 0x20 || (unsigned char)s[k].name[j] > 0x7e)
                abort();
    }
    free(s);
}

static void occlusions(FILE *fp)
{
    int64_t *t0 = (int64_t *)&t0, *t1 = (int64_t *)&t1; /* must be reset */
    size_t n = 12345;
    char err[512] = "";
    int rc = eval_read_occlusions_fp(fp, "FUZZ", &t0, &t1, &n, err, sizeof err);
    if (rc) {
        check_refusal(rc, err);
        if (t0 || t1 || n)
            abort();
        return;
    }
    if (!n != !t0 || !n != !t1)
        abort();
    for (size_t k = 0; k < n; k++)
        if (t0[k] > t1[k] || llabs(t0[k]) > 1000000000000000ll || llabs(t1[k]) > 1000000000000000ll)
            abort();
    free(t0), free(t1);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    FILE *fp = fmemopen((void *)(data + 1), size - 1, "r");
    if (!fp)
        return 0;
    switch (data[0] % 3) {
    case 0: marker_map(fp); break;
    case 1: sentences(fp); break;
    default: occlusions(fp); break;
    }
    fclose(fp);
    return 0;
}
