/* lib/cnn's MediaPipe custom operators (cnn_ops.h) and their FlexBuffers options (flexbuf.h):
 * each kernel on a case computed by hand from the operator's definition, the option parsers on
 * maps built here and on the attention mesh's own options, refusals of unknown, missing,
 * ill-typed and malformed options, every truncation of a real options buffer refused without a
 * read outside it (ASan in make check-asan), and cnn_create on the attention mesh
 * (face_landmark_with_attention.tflite: its 7 outputs; a custom operator renamed, of another
 * version or with bad options refused in one line). The model cases skip without the model. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "cnn/cnn.h"
#include "cnn/cnn_ops.h"
#include "cnn/flexbuf.h"
#include "tflite/tflite.h"

static char err[512];

/* ---- a FlexBuffers map builder (every width 4 bytes; keys given in sorted order) ---------- */

typedef struct {
    const char *key;
    int kind; /* 'i' int, 'f' float, 'v' int vector, 's' string */
    double num;
    const int *vec;
    int n;
    const char *str;
} fkv_t;

typedef struct {
    uint8_t b[4096];
    size_t n;
} fbuf_t;

static void put(fbuf_t *f, const void *p, size_t n)
{
    memcpy(f->b + f->n, p, n);
    f->n += n;
}
static void put_u32(fbuf_t *f, uint32_t v) { put(f, &v, 4); }
static void align4(fbuf_t *f)
{
    while (f->n % 4)
        f->b[f->n++] = 0;
}

static size_t build_map(fbuf_t *f, const fkv_t *kv, int n)
{
    size_t key_at[16], val_at[16];
    memset(f, 0, sizeof *f);
    for (int i = 0; i < n; i++) {
        key_at[i] = f->n;
        put(f, kv[i].key, strlen(kv[i].key) + 1);
    }
    for (int i = 0; i < n; i++) {
        align4(f);
        if (kv[i].kind == 'v') {
            put_u32(f, (uint32_t)kv[i].n);
            val_at[i] = f->n;
            for (int k = 0; k < kv[i].n; k++)
                put_u32(f, (uint32_t)kv[i].vec[k]);
        } else if (kv[i].kind == 's') {
            put_u32(f, (uint32_t)strlen(kv[i].str));
            val_at[i] = f->n;
            put(f, kv[i].str, strlen(kv[i].str) + 1);
        }
    }
    align4(f);
    put_u32(f, (uint32_t)n); /* keys vector */
    size_t keys = f->n;
    for (int i = 0; i < n; i++)
        put_u32(f, (uint32_t)(f->n - key_at[i]));
    put_u32(f, (uint32_t)(f->n - keys)); /* map prefix: keys offset, keys width, size */
    put_u32(f, 4);
    put_u32(f, (uint32_t)n);
    size_t map = f->n;
    uint8_t types[16];
    for (int i = 0; i < n; i++) {
        if (kv[i].kind == 'i') {
            put_u32(f, (uint32_t)(int32_t)kv[i].num);
            types[i] = FXB_INT << 2 | 2;
        } else if (kv[i].kind == 'f') {
            float v = (float)kv[i].num;
            put(f, &v, 4);
            types[i] = FXB_FLOAT << 2 | 2;
        } else {
            put_u32(f, (uint32_t)(f->n - val_at[i]));
            types[i] = (uint8_t)((kv[i].kind == 'v' ? FXB_VECTOR_INT : FXB_STRING) << 2 | 2);
        }
    }
    put(f, types, (size_t)n);
    align4(f);
    put_u32(f, (uint32_t)(f->n - map)); /* root: an offset to the map, its type, width 4 */
    uint8_t tail[2] = {FXB_MAP << 2 | 2, 4};
    put(f, tail, 2);
    return f->n;
}

/* ---- Landmarks2TransformMatrix -------------------------------------------------------------- */

static const int sub4[4] = {2, 3, 4, 5};

static int l2t_opts(cnn_l2t_t *o, const int *subset, int n_sub, int left, int right,
                    double target, double sx, double sy)
{
    fkv_t kv[] = {
        {"left_rotation_idx", 'i', left, NULL, 0, NULL},
        {"output_height", 'i', 16, NULL, 0, NULL},
        {"output_width", 'i', 16, NULL, 0, NULL},
        {"right_rotation_idx", 'i', right, NULL, 0, NULL},
        {"scale_x", 'f', sx, NULL, 0, NULL},
        {"scale_y", 'f', sy, NULL, 0, NULL},
        {"subset_idxs", 'v', 0, subset, n_sub, NULL},
        {"target_rotation_radians", 'f', target, NULL, 0, NULL},
    };
    fbuf_t f;
    size_t n = build_map(&f, kv, 8);
    return cnn_l2t_options(f.b, n, o, err, sizeof err);
}

static void check_matrix(const float *m, const float *want)
{
    for (int k = 0; k < 16; k++)
        CHECK_NEAR(m[k], want[k], 1e-5);
}

/* Eyes (0,0) -> (2,2): 45 degrees, turned to level (target 0); the subset a square of side 2 sqrt2
 * turned 45 degrees about (1,1). The 16x16 crop's matrix: shift(1,1) rot(45) scale(2 sqrt2 / 16)
 * shift(-8,-8): crop (0,0) -> the corner (1,-1), crop (8,8) -> the centre. With scale_x 2 the
 * x column doubles. Then a level pair and target pi/2 on the rectangle [0,4]x[0,2]: crop width
 * along the rectangle's height (2/16), crop height along its width (4/16). */
static void test_l2t_hand(void)
{
    static const float lm[6 * 3] = {0, 0, 0, 2, 2, 0, 1, -1, 0, 3, 1, 0, 1, 3, 0, -1, 1, 0};
    cnn_l2t_t o;
    float m[16];
    CHECK(l2t_opts(&o, sub4, 4, 0, 1, 0, 1, 1) == CNN_OK);
    CHECK(o.n_subset == 4 && o.left == 0 && o.right == 1 && o.out_w == 16 && o.out_h == 16);
    CHECK(cnn_l2t_max_index(&o) == 5);
    cnn_l2t(&o, lm, m);
    check_matrix(m, (const float[16]){0.125f, -0.125f, 0, 1, 0.125f, 0.125f, 0, -1, 0, 0, 1, 0,
                                      0, 0, 0, 1});
    CHECK(l2t_opts(&o, sub4, 4, 0, 1, 0, 2, 1) == CNN_OK);
    cnn_l2t(&o, lm, m);
    check_matrix(m, (const float[16]){0.25f, -0.125f, 0, 0, 0.25f, 0.125f, 0, -2, 0, 0, 1, 0,
                                      0, 0, 0, 1});
    static const float rect[6 * 3] = {0, 0, 0, 1, 0, 0, 0, 0, 0, 4, 0, 0, 0, 2, 0, 4, 2, 0};
    CHECK(l2t_opts(&o, sub4, 4, 0, 1, M_PI / 2, 1, 1) == CNN_OK);
    cnn_l2t(&o, rect, m);
    check_matrix(m, (const float[16]){0, 0.25f, 0, 0, -0.125f, 0, 0, 2, 0, 0, 1, 0, 0, 0, 0, 1});
}

/* ---- TransformTensorBilinear -------------------------------------------------------------- */

/* f(y, x, c) = 10 y + x + 100 c on a 3x4x2 map: bilinear sampling of a linear map is exact, so
 * each output is f at the sampled point, 0 outside [0,3]x[0,2]. */
static float f_at(double y, double x, int c) { return (float)(10 * y + x + 100 * c); }

static void test_ttb_hand(void)
{
    float in[3 * 4 * 2], out[3 * 5 * 2];
    for (int y = 0; y < 3; y++)
        for (int x = 0; x < 4; x++)
            for (int c = 0; c < 2; c++)
                in[(y * 4 + x) * 2 + c] = f_at(y, x, c);
    /* identity: (x + .5) - .5 = x, the map itself; the fifth column is outside */
    float id[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(in, 3, 4, 2, id, out, 3, 5);
    for (int y = 0; y < 3; y++)
        for (int x = 0; x < 5; x++)
            for (int c = 0; c < 2; c++)
                CHECK_NEAR(out[(y * 5 + x) * 2 + c], x < 4 ? f_at(y, x, c) : 0, 1e-5);
    /* shifted by (0.5, 0.25): between pixels in both directions; x = 3 lands at 3.5, outside */
    float sh[16] = {1, 0, 0, 0.5f, 0, 1, 0, 0.25f, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(in, 3, 4, 2, sh, out, 3, 5);
    for (int y = 0; y < 3; y++)
        for (int x = 0; x < 5; x++)
            for (int c = 0; c < 2; c++) {
                int inside = x + 0.5 <= 3 && y + 0.25 <= 2;
                CHECK_NEAR(out[(y * 5 + x) * 2 + c], inside ? f_at(y + 0.25, x + 0.5, c) : 0, 1e-4);
            }
    /* half scale: output (x, y) samples at 0.5 (x + .5) - .5 = x/2 - 0.25: x = 0 is outside */
    float half[16] = {0.5f, 0, 0, 0, 0, 0.5f, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(in, 3, 4, 2, half, out, 3, 5);
    CHECK_NEAR(out[0], 0, 0);
    CHECK_NEAR(out[(1 * 5 + 1) * 2 + 1], f_at(0.25, 0.25, 1), 1e-4);
    CHECK_NEAR(out[(2 * 5 + 3) * 2 + 0], f_at(0.75, 1.25, 0), 1e-4);
    /* a non-linear map (the product of the corners' indices) at a cell's middle: the average
     * of its four corners, so a missing neighbour shows */
    float g[2 * 2] = {1, 2, 3, 5}, o1[1];
    float mid[16] = {1, 0, 0, 0.5f, 0, 1, 0, 0.5f, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(g, 2, 2, 1, mid, o1, 1, 1);
    CHECK_NEAR(o1[0], (1 + 2 + 3 + 5) / 4.0, 1e-6);
    /* a tall map (4 rows, 2 columns), between rows 2 and 3: the lower row exists */
    float tall[4 * 2] = {0, 1, 10, 11, 20, 21, 30, 31};
    float down[16] = {1, 0, 0, 0, 0, 1, 0, 2.5f, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(tall, 4, 2, 1, down, o1, 1, 1);
    CHECK_NEAR(o1[0], 25, 1e-5);
    /* a NaN matrix samples nothing */
    float nanm[16] = {NAN, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    cnn_ttb(in, 3, 4, 2, nanm, out, 3, 5);
    for (int k = 0; k < 30; k++)
        CHECK(out[k] == 0);
}

/* ---- TransformLandmarks ------------------------------------------------------------------- */

static void test_tl_hand(void)
{
    float m[16] = {2, 0.5f, 7, 10, -1, 3, 7, -4, 0, 0, 1, 0, 0, 0, 0, 1};
    float in2[4] = {1, 2, 3, -1}, out2[4];
    cnn_tl(in2, 2, 2, m, out2);
    CHECK_NEAR(out2[0], 13, 1e-6); /* 2*1 + 0.5*2 + 10 (m2 multiplies the absent z: 0) */
    CHECK_NEAR(out2[1], 1, 1e-6);  /* -1 + 6 - 4 */
    CHECK_NEAR(out2[2], 15.5, 1e-6);
    CHECK_NEAR(out2[3], -10, 1e-6);
    float in3[3] = {1, 2, 42}, out3[3];
    cnn_tl(in3, 1, 3, m, out3);
    CHECK(out3[0] == 13 && out3[1] == 1 && out3[2] == 42); /* z kept */
}

/* ---- options ------------------------------------------------------------------------------ */

/* TransformTensorBilinear's options as the attention mesh stores them (a width-1 map). */
static const uint8_t ttb_real[40] = {
    0x6f, 0x75, 0x74, 0x70, 0x75, 0x74, 0x5f, 0x68, 0x65, 0x69, 0x67, 0x68, 0x74, 0x00,
    0x6f, 0x75, 0x74, 0x70, 0x75, 0x74, 0x5f, 0x77, 0x69, 0x64, 0x74, 0x68, 0x00, 0x02,
    0x1c, 0x0f, 0x02, 0x01, 0x02, 0x10, 0x10, 0x04, 0x04, 0x04, 0x24, 0x01};

static void test_options(void)
{
    int oh = 0, ow = 0;
    CHECK(cnn_ttb_options(ttb_real, sizeof ttb_real, &oh, &ow, err, sizeof err) == CNN_OK);
    CHECK(oh == 16 && ow == 16);
    uint8_t b[40];
    memcpy(b, ttb_real, sizeof b);
    b[34] = 9; /* output_width 9 */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_OK && ow == 9);
    b[34] = 0; /* 0: out of range */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "'output_width' is not an integer in [1, 4096]") && !strchr(err, '\n'));
    memcpy(b, ttb_real, sizeof b);
    b[25] = 'X'; /* "output_widtX": unknown */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "unknown custom option 'output_widtX'"));
    memcpy(b, ttb_real, sizeof b);
    b[38] = FXB_VECTOR << 2; /* the root is not a map */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "not a FlexBuffers map"));
    memcpy(b, ttb_real, sizeof b);
    b[39] = 3; /* root width 3 */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    memcpy(b, ttb_real, sizeof b);
    b[28] = 0x7f; /* key 0's offset points before the buffer */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "custom option 0 is malformed"));
    memcpy(b, ttb_real, sizeof b);
    b[26] = 'x'; /* no NUL after key 1: it would run off the end */
    CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "custom option 1 is malformed"));
    /* a key with a control byte is malformed, not echoed: the message stays one line
     * (fuzz_cnn: "unknown custom option 'outpu\x01\nwidth'") */
    static const uint8_t ctl[] = {'\n', '\r', 0x01, 0x1b, 0x7f};
    for (size_t c = 0; c < sizeof ctl; c++) {
        memcpy(b, ttb_real, sizeof b);
        b[19] = ctl[c];
        CHECK(cnn_ttb_options(b, sizeof b, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
        CHECK(strstr(err, "custom option 1 is malformed") && !strchr(err, '\n'));
    }
    /* every truncation refused (a buffer's end is where its root is read from) */
    for (size_t n = 0; n < sizeof ttb_real; n++) {
        uint8_t *cut = malloc(n + 1);
        memcpy(cut, ttb_real, n);
        int rc = cnn_ttb_options(cut, n, &oh, &ow, err, sizeof err);
        free(cut);
        CHECK(rc == CNN_EUNSUPPORTED);
    }
    /* maps built here: a missing key, a float where an int belongs, a duplicate, an index
     * vector holding a string, TransformLandmarks with any key */
    fbuf_t f;
    fkv_t one[] = {{"output_height", 'i', 4, NULL, 0, NULL}};
    size_t n = build_map(&f, one, 1);
    CHECK(cnn_ttb_options(f.b, n, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "custom option 'output_width' is missing"));
    fkv_t fl[] = {{"output_height", 'f', 4.5, NULL, 0, NULL}, {"output_width", 'i', 4, NULL, 0, NULL}};
    n = build_map(&f, fl, 2);
    CHECK(cnn_ttb_options(f.b, n, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    fl[0].num = 6; /* a whole float is an integer */
    n = build_map(&f, fl, 2);
    CHECK(cnn_ttb_options(f.b, n, &oh, &ow, err, sizeof err) == CNN_OK && oh == 6 && ow == 4);
    fkv_t dup[] = {{"output_width", 'i', 4, NULL, 0, NULL}, {"output_width", 'i', 4, NULL, 0, NULL}};
    n = build_map(&f, dup, 2);
    CHECK(cnn_ttb_options(f.b, n, &oh, &ow, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "given twice"));
    fkv_t tl[] = {{"scale", 'f', 2, NULL, 0, NULL}};
    n = build_map(&f, tl, 1);
    CHECK(cnn_tl_options(f.b, n, err, sizeof err) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "TransformLandmarks: unknown custom option 'scale'"));
    CHECK(cnn_tl_options(NULL, 0, err, sizeof err) == CNN_OK);
    cnn_l2t_t o;
    CHECK(l2t_opts(&o, sub4, 4, 0, 1, 0, 0, 1) == CNN_EUNSUPPORTED); /* scale_x 0 */
    CHECK(strstr(err, "scale_x and scale_y must be positive"));
    CHECK(l2t_opts(&o, sub4, 0, 0, 1, 0, 1, 1) == CNN_EUNSUPPORTED); /* empty subset */
    static const int neg[2] = {3, -1};
    CHECK(l2t_opts(&o, neg, 2, 0, 1, 0, 1, 1) == CNN_EUNSUPPORTED);
    CHECK(strstr(err, "element 1 of custom option 'subset_idxs'"));
    fkv_t sv[] = {{"subset_idxs", 's', 0, NULL, 0, "abc"}};
    n = build_map(&f, sv, 1);
    CHECK(cnn_l2t_options(f.b, n, &o, err, sizeof err) == CNN_EUNSUPPORTED);
}

/* ---- the attention mesh ------------------------------------------------------------------- */

static int load_attention(tfl_model_t *m)
{
    char p[1024];
    check_root_path("build/models/face_landmark_with_attention.tflite", p, sizeof p);
    if (access(p, R_OK))
        return 0;
    tfl_init(m);
    return tfl_load(p, m, err, sizeof err) == TFL_OK ? 1 : -1;
}

static int find_custom(const tfl_model_t *m, const char *name)
{
    for (int i = 0; i < m->n_operators; i++)
        if (m->operators[i].opcode == TFL_OP_CUSTOM && !strcmp(m->operators[i].custom_code, name))
            return i;
    return -1;
}

/* It builds and runs: 7 outputs (mesh 1404, lips 160, eyes 142, irises 10, the face flag),
 * finite, and the same again after a run on another input (on a face, the lips against the mesh:
 * test_facedet_attention), and the Landmarks2TransformMatrix options are the model's: 16x16 crops, scale 1.5, the lips'
 * subset the 80 mesh points of facedet_lip_index in the same order. */
static void test_attention_model(void)
{
    tfl_model_t m;
    int got = load_attention(&m);
    if (!got)
        SKIP("no build/models/face_landmark_with_attention.tflite (run scripts/fetch-face-models)");
    CHECK(got == 1);
    int oi = find_custom(&m, "Landmarks2TransformMatrix");
    CHECK(oi >= 0);
    cnn_l2t_t o;
    const tfl_operator_t *op = &m.operators[oi];
    CHECK(cnn_l2t_options(op->custom_options, op->custom_options_len, &o, err, sizeof err) ==
          CNN_OK);
    CHECK(o.out_w == 16 && o.out_h == 16 && o.scale_x == 1.5f && o.scale_y == 1.5f);
    CHECK(o.n_subset == 80 && o.subset[0] == 61 && o.subset[1] == 146 && o.subset[79] == 407);
    cnn_net_t *net = NULL;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc)
        printf("  cnn_create: %s\n", err);
    CHECK(rc == CNN_OK);
    static const size_t want[7] = {1404, 160, 142, 142, 10, 10, 1};
    CHECK(cnn_n_outputs(net) == 7);
    for (int i = 0; i < 7; i++)
        CHECK(cnn_output_shape(net, i).count == want[i]);
    float *x = cnn_input(net, 0);
    for (size_t i = 0; i < 192 * 192 * 3; i++)
        x[i] = (float)((i * 2654435761u) >> 24) / 255.0f;
    CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
    const float *lips = cnn_output(net, 1);
    float first[160];
    memcpy(first, lips, sizeof first);
    for (int i = 0; i < 160; i++)
        CHECK(isfinite(lips[i]));
    /* another input, then the first again: the same lips (each segment reads this run's crops,
     * not the previous run's) */
    for (size_t i = 0; i < 192 * 192 * 3; i++)
        x[i] = 0.5f;
    CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
    CHECK(memcmp(first, cnn_output(net, 1), sizeof first));
    for (size_t i = 0; i < 192 * 192 * 3; i++)
        x[i] = (float)((i * 2654435761u) >> 24) / 255.0f;
    CHECK(cnn_run(net, err, sizeof err) == CNN_OK);
    CHECK(!memcmp(first, cnn_output(net, 1), sizeof first));
    cnn_destroy(net);
    tfl_free(&m);
}

/* cnn_create_some without the eye and iris outputs: the mesh, lips and face flag bit-identical
 * to the whole net's, the others left zero. */
static void test_attention_pruned(void)
{
    tfl_model_t m;
    int got = load_attention(&m);
    if (!got)
        SKIP("no build/models/face_landmark_with_attention.tflite (run scripts/fetch-face-models)");
    CHECK(got == 1 && m.n_outputs == 7);
    static const uint8_t want[7] = {1, 1, 0, 0, 0, 0, 1};
    cnn_net_t *all = NULL, *some = NULL;
    CHECK(cnn_create(&m, &all, err, sizeof err) == CNN_OK);
    CHECK(cnn_create_some(&m, want, &some, err, sizeof err) == CNN_OK);
    float *xa = cnn_input(all, 0), *xs = cnn_input(some, 0);
    for (size_t i = 0; i < 192 * 192 * 3; i++)
        xa[i] = xs[i] = 0.3f + 0.4f * (float)((i / 3 * 7919u) % 192) / 192.0f;
    CHECK(cnn_run(all, err, sizeof err) == CNN_OK && cnn_run(some, err, sizeof err) == CNN_OK);
    for (int i = 0; i < 7; i++) {
        cnn_shape_t sh = cnn_output_shape(some, i);
        const float *a = cnn_output(all, i), *b = cnn_output(some, i);
        if (want[i]) {
            CHECK(!memcmp(a, b, sh.count * sizeof *a));
        } else {
            int nz = 0;
            for (size_t k = 0; k < sh.count; k++)
                nz += b[k] != 0 || a[k] == 0;
            CHECK(nz < (int)sh.count / 4); /* zeros here, values in the whole net */
        }
    }
    cnn_destroy(all);
    cnn_destroy(some);
    tfl_free(&m);
}

/* Refusals through cnn_create, one line each, no net: a custom name not known (the supported-set
 * check names it), a version 1 operator, bad options, an output shape the options do not give. */
static void test_attention_refusals(void)
{
    tfl_model_t m;
    int got = load_attention(&m);
    if (!got)
        SKIP("no build/models/face_landmark_with_attention.tflite (run scripts/fetch-face-models)");
    CHECK(got == 1);
    int ttb = find_custom(&m, "TransformTensorBilinear");
    int tl = find_custom(&m, "TransformLandmarks");
    CHECK(ttb >= 0 && tl >= 0);
    tfl_operator_t *op = &m.operators[ttb];
    cnn_net_t *net = (cnn_net_t *)&m;
    struct {
        const char *what, *want;
    } cases[] = {
        {"name", "custom operator 'FancyOp'"},
        {"version", "version 1 (only version 2 runs here)"},
        {"options", "TransformTensorBilinear: unknown custom option 'output_widtX'"},
        {"tl options", "TransformLandmarks: its custom options are not a FlexBuffers map"},
        {"shape", "needs a [1,H,W,C] input and a [1,16,16,C] output"},
    };
    uint8_t bad[40];
    memcpy(bad, ttb_real, sizeof bad);
    bad[25] = 'X';
    static const uint8_t junk[3] = {1, 2, 3};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const char *code = op->custom_code;
        const uint8_t *opts = op->custom_options;
        size_t opts_len = op->custom_options_len;
        int ver = op->opcode_version;
        tfl_operator_t *tlop = &m.operators[tl];
        int out = op->outputs[0], odim = m.tensors[out].dims[1];
        if (c == 0)
            op->custom_code = "FancyOp";
        else if (c == 1)
            op->opcode_version = 1;
        else if (c == 2)
            op->custom_options = bad, op->custom_options_len = sizeof bad;
        else if (c == 3)
            tlop->custom_options = junk, tlop->custom_options_len = sizeof junk;
        else
            m.tensors[out].dims[1] = 15;
        net = (cnn_net_t *)&m;
        int rc = cnn_create(&m, &net, err, sizeof err);
        if (!strstr(err, cases[c].want))
            printf("  %s: %d '%s'\n", cases[c].what, rc, err);
        CHECK(rc == CNN_EUNSUPPORTED && net == NULL && strstr(err, cases[c].want) &&
              !strchr(err, '\n'));
        op->custom_code = code;
        op->opcode_version = ver;
        op->custom_options = opts;
        op->custom_options_len = opts_len;
        tlop->custom_options = NULL;
        tlop->custom_options_len = 0;
        m.tensors[out].dims[1] = odim;
    }
    tfl_free(&m);
}

int main(void)
{
    RUN(test_l2t_hand);
    RUN(test_ttb_hand);
    RUN(test_tl_hand);
    RUN(test_options);
    RUN(test_attention_model);
    RUN(test_attention_pruned);
    RUN(test_attention_refusals);
    CHECK_EXIT();
}
