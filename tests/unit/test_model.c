/* Unit tests for lib/mesh and lib/model: OBJ reading/writing, the JSON reader, mlbuild on tiny
 * synthetic ICT and FaceWarehouse layouts with known answers, file round trip, corrupt files,
 * and the default model against every ICT expression mesh (1e-3 cm).
 * `test_model --bench MODEL` instead prints the ml-eval benchmark line (scripts/bench.d). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

#include "check.h"
#include "mesh/mesh.h"
#include "model/json.h"
#include "model/model.h"
#include "../fuzz/fuzz_exp_names.h"

static char tmpdir[256];

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/* ---- mesh -------------------------------------------------------------------------------- */

static void test_mesh_read(void)
{
    write_file(tpath("quad.obj"), "# a quad and a triangle\nmtllib x.mtl\nv 0 0 0\nv 1 0 0\n"
                                  "v 1 1 0\nv 0 1 0.5\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                  "vn 0 0 1\ng grp\nusemtl m\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
                                  "f -4/-4 -2/-2 -1/-1\n");
    mesh_t m;
    char err[256];
    CHECK(mesh_read_obj(tpath("quad.obj"), 0, &m, err, sizeof err) == MESH_OK);
    CHECK(m.n_v == 4 && m.n_vt == 4 && m.n_f == 2 && m.n_corners == 7);
    CHECK_NEAR(m.v[3 * 3 + 2], 0.5, 0);
    CHECK(m.c_v[4] == 0 && m.c_v[5] == 2 && m.c_v[6] == 3 && m.c_vt[6] == 3);
    uint32_t *tv, *tt, nt;
    CHECK(mesh_triangulate(&m, &tv, &tt, &nt, err, sizeof err) == MESH_OK);
    CHECK(nt == 3 && tt != NULL);
    CHECK(tv[3] == 0 && tv[4] == 2 && tv[5] == 3);
    /* Write gzipped, read back. */
    CHECK(mesh_write_obj(tpath("out.obj.gz"), m.v, m.n_v, m.vt, m.n_vt, tv, tt, nt, "test\nx",
                         err, sizeof err) == MESH_OK);
    mesh_t r;
    CHECK(mesh_read_obj(tpath("out.obj.gz"), 0, &r, err, sizeof err) == MESH_OK);
    CHECK(r.n_v == 4 && r.n_vt == 4 && r.n_f == 3);
    for (int i = 0; i < 12; i++)
        CHECK_NEAR(r.v[i], m.v[i], 1e-6);
    CHECK(r.c_v[5] == 3 && r.c_vt[5] == 3);
    mesh_free(&r);
    CHECK(mesh_read_obj(tpath("out.obj.gz"), MESH_POSITIONS_ONLY, &r, err, sizeof err) == 0);
    CHECK(r.n_v == 4 && r.n_f == 0);
    mesh_free(&r);
    free(tv);
    free(tt);
    mesh_free(&m);
}

static void test_mesh_errors(void)
{
    mesh_t m;
    char err[256];
    CHECK(mesh_read_obj(tpath("nonexistent.obj"), 0, &m, err, sizeof err) == MESH_EIO);
    CHECK(strstr(err, "nonexistent.obj") != NULL);
    write_file(tpath("bad1.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n");
    CHECK(mesh_read_obj(tpath("bad1.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    CHECK(strstr(err, "vertex 4 of 3") != NULL);
    write_file(tpath("bad2.obj"), "v 0 0 0\nv 1 0\n");
    CHECK(mesh_read_obj(tpath("bad2.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    CHECK(strstr(err, ":2:") != NULL);
    write_file(tpath("bad3.obj"), "v 0 0 0\nv 1 0 0\nf 1 2\n");
    CHECK(mesh_read_obj(tpath("bad3.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    write_file(tpath("bad4.obj"), "v 0 0 nan\n");
    CHECK(mesh_read_obj(tpath("bad4.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    write_file(tpath("bad5.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/2 3/1\n");
    CHECK(mesh_read_obj(tpath("bad5.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    write_file(tpath("bad6.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 -9\n");
    CHECK(mesh_read_obj(tpath("bad6.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    write_file(tpath("bad7.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2x 3\n");
    CHECK(mesh_read_obj(tpath("bad7.obj"), 0, &m, err, sizeof err) == MESH_EFORMAT);
    CHECK(m.v == NULL && m.n_v == 0);
}

static void test_json(void)
{
    const char *t = "{ \"skip\": {\"a\": [1, {\"b\": null}], \"c\": \"x\\\"y\"}, \"t\": true,\n"
                    "  \"names\": [\"jawOpen\", \"mouth_L\"], \"idx\": [3, -1, 20] }";
    int64_t *v;
    size_t n;
    int found;
    char err[200];
    CHECK(mljson_int_array(t, strlen(t), "idx", &found, &v, &n, err, sizeof err) == 0);
    CHECK(found && n == 3 && v[0] == 3 && v[1] == -1 && v[2] == 20);
    free(v);
    char **s;
    CHECK(mljson_string_array(t, strlen(t), "names", &found, &s, &n, err, sizeof err) == 0);
    CHECK(found && n == 2 && !strcmp(s[1], "mouth_L"));
    mljson_free_strings(s, n);
    CHECK(mljson_int_array(t, strlen(t), "absent", &found, &v, &n, err, sizeof err) == 0);
    CHECK(!found);
    CHECK(mljson_int_array(t, strlen(t), "names", &found, &v, &n, err, sizeof err) == -1);
    const char *bad[] = {"{\"idx\": [1, 2", "{\"a\": [}, \"idx\": [1]}", "[1]",
                         "{\"idx\": [1.5]}", "{\"x\": tru, \"idx\": [1]}", "{\"idx\" [1]}"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        CHECK(mljson_int_array(bad[i], strlen(bad[i]), "idx", &found, &v, &n, err, sizeof err) ==
              -1);
    /* Length respected: the text is not NUL-terminated where len ends. */
    CHECK(mljson_int_array("{\"idx\": [12]}", 10, "idx", &found, &v, &n, err, sizeof err) == -1);
}

/* ---- tiny ICT layout --------------------------------------------------------------------- */

/* A 10 x 10 grid (vertices 0..99, quads) plus a 4-vertex "extras" shell (100..103) that the
 * region table drops. Identity i moves vertex v by id_delta(i, v); expression j by ex_delta. */
#define G 10
#define TINY_NS (G * G + 4)
static float tiny_pos(int v, int k)
{
    if (v >= G * G)
        return k == 2 ? -1.0f : (float)(v - G * G);
    int x = v % G, y = v / G;
    return k == 0 ? (float)x : k == 1 ? (float)y : 0.1f * (float)((x * 7 + y * 3) % 5);
}
static float id_delta(int i, int v, int k) { return 0.01f * (float)((i + 1) * (v % 7 + k + 1)); }
static float ex_delta(int j, int v, int k)
{
    /* local: expression 0 moves the bottom rows, expression 1 the left columns */
    if (v >= G * G)
        return 0;
    int x = v % G, y = v / G;
    if (j == 0)
        return y < 3 ? 0.1f * (float)(k + 1) * (float)(3 - y) : 0.0f;
    return x < 2 ? -0.05f * (float)(k + 2) : 0.0f;
}

static void write_ict_dir(const char *dir, int n_id)
{
    mkdir(dir, 0755);
    char p[600];
    snprintf(p, sizeof p, "%s/generic_neutral_mesh.obj", dir);
    FILE *f = fopen(p, "w");
    for (int v = 0; v < TINY_NS; v++)
        fprintf(f, "v %.6f %.6f %.6f\n", tiny_pos(v, 0), tiny_pos(v, 1), tiny_pos(v, 2));
    for (int v = 0; v < G * G; v++)
        fprintf(f, "vt %.4f %.4f\n", (v % G) / 9.0, (v / G) / 9.0);
    fprintf(f, "vt 0 0\n");
    for (int y = 0; y + 1 < G; y++)
        for (int x = 0; x + 1 < G; x++) {
            int a = y * G + x + 1;
            fprintf(f, "f %d/%d %d/%d %d/%d %d/%d\n", a, a, a + 1, a + 1, a + G + 1, a + G + 1,
                    a + G, a + G);
        }
    fprintf(f, "f 101/101 102/101 103/101\nf 1/1 2/2 104/101\n"); /* dropped, and straddling */
    fclose(f);
    for (int i = 0; i < n_id; i++) {
        snprintf(p, sizeof p, "%s/identity%03d.obj", dir, i);
        f = fopen(p, "w");
        for (int v = 0; v < TINY_NS; v++)
            fprintf(f, "v %.6f %.6f %.6f\n", tiny_pos(v, 0) + id_delta(i, v, 0),
                    tiny_pos(v, 1) + id_delta(i, v, 1), tiny_pos(v, 2) + id_delta(i, v, 2));
        fclose(f);
    }
    const char *names[] = {"jawOpen", "mouthLeft"};
    for (int j = 0; j < 2; j++) {
        snprintf(p, sizeof p, "%s/%s.obj.gz", dir, names[j]);
        gzFile z = gzopen(p, "wb");
        for (int v = 0; v < TINY_NS; v++)
            gzprintf(z, "v %.6f %.6f %.6f\n", tiny_pos(v, 0) + ex_delta(j, v, 0),
                     tiny_pos(v, 1) + ex_delta(j, v, 1), tiny_pos(v, 2) + ex_delta(j, v, 2));
        gzclose(z);
    }
    /* Landmarks: a plausible iBUG layout on the grid (lips around (4.5, 3), nose at y 6,
     * chin at y 0); only lips, 8 and 33 matter to the builder. */
    snprintf(p, sizeof p, "%s/vertex_indices.json", dir);
    f = fopen(p, "w");
    fprintf(f, "{\n \"expressions\": [\"jawOpen\", \"mouthLeft\"],\n \"other\": {\"x\": [1]},\n"
               " \"idx_to_landmark_verts\": [");
    for (int i = 0; i < 68; i++) {
        int v;
        if (i == 8)
            v = 0 * G + 4;
        else if (i == 33)
            v = 6 * G + 4;
        else if (i >= 48 && i < 60) {
            static const int ox[12] = {2, 3, 4, 5, 6, 7, 7, 6, 5, 4, 3, 2};
            static const int oy[12] = {3, 4, 4, 4, 4, 3, 3, 2, 2, 2, 2, 3};
            v = oy[i - 48] * G + ox[i - 48];
        } else if (i >= 60)
            v = 3 * G + 3 + (i - 60) % 4;
        else
            v = (i * 13) % (G * G);
        fprintf(f, "%s%d", i ? ", " : "", v);
    }
    fprintf(f, "],\n \"idx_to_rigid_verts\": [90, 91, 92, 102]\n}\n");
    fclose(f);
}

static const ml_region_def_t tiny_regions[] = {
    {"face", 0, 69, 1}, {"head_neck", 70, 99, 1}, {"eye_extras", 100, 103, 0}};
static const uint32_t tiny_cr[] = {10, 20}, tiny_cl[] = {19};

static void tiny_opts(ml_build_opts_t *o, unsigned id_modes)
{
    ml_build_opts_default(o);
    o->id_modes = id_modes;
    o->regions = tiny_regions;
    o->n_regions = 3;
    o->contour_right = tiny_cr;
    o->n_contour_right = 2;
    o->contour_left = tiny_cl;
    o->n_contour_left = 1;
}

static void test_build_ict_tiny(void)
{
    const char *dir = tpath("ict");
    write_ict_dir(dir, 3);
    ml_build_opts_t o;
    tiny_opts(&o, 2);
    ml_spec_t s;
    char err[512];
    int rc = ml_build_ict(dir, &o, &s, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    CHECK(s.kind == ML_KIND_ADDITIVE && s.n_vertices == 100 && s.n_source == TINY_NS);
    CHECK(s.n_id == 2 && s.n_exp == 2 && !strcmp(s.exp_names[1], "mouthLeft"));
    CHECK(s.n_triangles == 2 * 81 && s.n_uvs == 100);
    CHECK(s.n_rigid == 3 && s.rigid[2] == 92); /* vertex 102 is cropped away */
    CHECK(s.n_landmarks == 68 && s.landmarks[33] == 64);
    CHECK(s.n_contour_right == 2 && s.contour[2] == 19);
    CHECK(s.n_regions == 3 && !strcmp(s.region_names[2], "mouth"));
    CHECK(s.region_mask[5] & 1u && s.region_mask[75] & 2u && !(s.region_mask[75] & 1u));
    CHECK(s.n_mouth >= 12 && s.n_mouth <= 52);
    /* Sparse expression basis holds exactly the moved vertices: 30 + 20 - 6. */
    CHECK(s.exp_nnz == 30 + 20);
    CHECK(ml_write(&s, tpath("tiny.model"), err, sizeof err) == 0);
    ml_spec_free(&s);

    ml_model_t *m;
    CHECK(ml_load(tpath("tiny.model"), &m, err, sizeof err) == 0);
    CHECK(ml_expr_index(m, "mouthLeft") == 1 && ml_expr_index(m, "nope") == -1);
    /* Known answer: neutral + sum w_i (identity_i - neutral) + sum w_j (expr_j - neutral). */
    float wid[2] = {0.5f, -1.25f}, wex[2] = {0.3f, 0.7f};
    float out[300];
    CHECK(ml_eval(m, wid, wex, out) == 0);
    for (int v = 0; v < 100; v++)
        for (int k = 0; k < 3; k++) {
            double want = tiny_pos(v, k) + 0.5 * id_delta(0, v, k) - 1.25 * id_delta(1, v, k) +
                          0.3 * ex_delta(0, v, k) + 0.7 * ex_delta(1, v, k);
            CHECK_NEAR(out[3 * v + k], want, 2e-5);
        }
    /* Subsets, baked subsets and the expression basis agree with the full mesh. */
    uint32_t idx[4] = {99, 0, 31, 31};
    float sub[12];
    CHECK(ml_eval_subset(m, wid, wex, idx, 4, sub) == 0);
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            CHECK_NEAR(sub[3 * i + k], out[3 * idx[i] + k], 1e-6);
    ml_subset_t *ss = ml_subset_new(m, idx, 4, wid, err, sizeof err);
    CHECK(ss != NULL);
    ml_subset_eval(ss, wex, sub);
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            CHECK_NEAR(sub[3 * i + k], out[3 * idx[i] + k], 1e-5);
    CHECK(ml_subset_set_identity(ss, NULL) == 0);
    ml_subset_eval(ss, NULL, sub);
    CHECK_NEAR(sub[0], tiny_pos(99, 0), 1e-6);
    ml_subset_free(ss);
    uint32_t bad = 100;
    CHECK(ml_eval_subset(m, wid, wex, &bad, 1, sub) == ML_EARG);
    CHECK(ml_subset_new(m, &bad, 1, NULL, err, sizeof err) == NULL);
    float base[300], B[600];
    CHECK(ml_expr_basis(m, wid, base, B) == 0);
    for (int r = 0; r < 300; r++)
        CHECK_NEAR(base[r] + B[2 * r] * wex[0] + B[2 * r + 1] * wex[1], out[r], 1e-5);
    ml_free(m);

    /* Asking for more identity modes than exist is an argument error. */
    tiny_opts(&o, 4);
    CHECK(ml_build_ict(dir, &o, &s, err, sizeof err) == ML_EARG);
    CHECK(strstr(err, "has 3") != NULL);
    /* Default (ICT) region table on the tiny mesh: rejected, with the reason. */
    ml_build_opts_default(&o);
    CHECK(ml_build_ict(dir, &o, &s, err, sizeof err) == ML_EFORMAT);
    CHECK(strstr(err, "not the ICT FaceKit topology") != NULL);
    CHECK(ml_build_ict(tpath("nodir"), &o, &s, err, sizeof err) == ML_EIO);
}

/* ---- tiny FaceWarehouse layout ----------------------------------------------------------- */

/* T[i][e] = N + a_i A + b_e B + a_i b_e C: multilinear rank 2 x 2 by construction. */
#define FW_V 12
#define FW_NI 4
#define FW_NE 3
static float fw_val(int i, int e, int v, int k)
{
    static const float a[FW_NI] = {0.0f, 1.0f, -0.5f, 2.0f}, b[FW_NE] = {0.0f, 1.0f, 0.4f};
    float N = (float)(v % 4) + 0.3f * (float)k + (float)(v / 4) * (k == 1);
    float A = 0.2f * sinf((float)(v * 3 + k));
    float Bv = 0.15f * cosf((float)(v + 2 * k));
    float C = 0.05f * (float)((v + k) % 3);
    return N + a[i] * A + b[e] * Bv + a[i] * b[e] * C;
}

static void write_fw_dir(const char *dir, int blendshape_subdir)
{
    mkdir(dir, 0755);
    for (int i = 0; i < FW_NI; i++) {
        char d[600], p[700];
        snprintf(d, sizeof d, "%s/Tester_%d", dir, i + 1);
        mkdir(d, 0755);
        if (blendshape_subdir && i % 2) {
            strcat(d, "/Blendshape");
            mkdir(d, 0755);
        }
        for (int e = 0; e < FW_NE; e++) {
            snprintf(p, sizeof p, "%s/shape_%d.obj", d, e);
            FILE *f = fopen(p, "w");
            for (int v = 0; v < FW_V; v++)
                fprintf(f, "v %.7f %.7f %.7f\n", fw_val(i, e, v, 0), fw_val(i, e, v, 1),
                        fw_val(i, e, v, 2));
            fprintf(f, "f 1 2 6 5\nf 2 3 7 6\nf 5 6 10 9\n");
            fclose(f);
        }
    }
}

static void check_fw_reproduces(const ml_model_t *m, double tol, int *ok)
{
    uint32_t nt;
    const float *train = ml_training_identities(m, &nt);
    *ok = nt == FW_NI && ml_n_exp(m) == FW_NE - 1;
    if (!*ok)
        return;
    for (int i = 0; i < FW_NI; i++)
        for (int e = 0; e < FW_NE; e++) {
            float w[FW_NE - 1] = {0}, out[3 * FW_V];
            if (e)
                w[e - 1] = 1.0f;
            ml_eval(m, train + i * ml_n_id(m), w, out);
            for (int v = 0; v < FW_V; v++)
                for (int k = 0; k < 3; k++)
                    if (fabs(out[3 * v + k] - fw_val(i, e, v, k)) > tol) {
                        printf("  identity %d shape %d vertex %d: %g vs %g\n", i, e, v,
                               out[3 * v + k], fw_val(i, e, v, k));
                        *ok = 0;
                        return;
                    }
        }
}

static void test_build_fw_tiny(void)
{
    const char *dir = tpath("fw");
    write_fw_dir(dir, 1);
    ml_build_opts_t o;
    ml_build_opts_default(&o);
    o.id_rank = 0;
    o.exp_rank = 0;
    ml_spec_t s;
    char err[512];
    int rc = ml_build_facewarehouse(dir, &o, &s, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    CHECK(s.kind == ML_KIND_TUCKER && s.n_vertices == FW_V && s.n_id == FW_NI &&
          s.core_exp == FW_NE && s.n_triangles == 6 && s.n_uvs == 0);
    CHECK(!strcmp(s.exp_names[0], "shape_1"));
    CHECK(ml_write(&s, tpath("fw.model"), err, sizeof err) == 0);
    ml_spec_free(&s);
    ml_model_t *m;
    CHECK(ml_load(tpath("fw.model"), &m, err, sizeof err) == 0);
    int ok;
    check_fw_reproduces(m, 1e-4, &ok);
    CHECK(ok);
    /* Subset and basis paths agree with the full evaluation for the Tucker kind too. */
    float wid[FW_NI] = {0.3f, -0.2f, 0.1f, 0.5f}, wex[2] = {0.6f, 0.2f}, out[3 * FW_V];
    CHECK(ml_eval(m, wid, wex, out) == 0);
    uint32_t idx[2] = {11, 3};
    float sub[6], base[3 * FW_V], B[3 * FW_V * 2];
    CHECK(ml_eval_subset(m, wid, wex, idx, 2, sub) == 0);
    CHECK_NEAR(sub[0], out[33], 1e-5);
    CHECK_NEAR(sub[5], out[11], 1e-5);
    CHECK(ml_expr_basis(m, wid, base, B) == 0);
    for (int r = 0; r < 3 * FW_V; r++)
        CHECK_NEAR(base[r] + B[2 * r] * wex[0] + B[2 * r + 1] * wex[1], out[r], 1e-5);
    ml_free(m);
    /* The data is multilinear rank 2 x 2: the reduced core still reproduces every mesh. */
    o.id_rank = 2;
    o.exp_rank = 2;
    CHECK(ml_build_facewarehouse(dir, &o, &s, err, sizeof err) == 0);
    CHECK(s.n_id == 2 && s.core_exp == 2);
    CHECK(ml_write(&s, tpath("fw2.model"), err, sizeof err) == 0);
    ml_spec_free(&s);
    CHECK(ml_load(tpath("fw2.model"), &m, err, sizeof err) == 0);
    check_fw_reproduces(m, 1e-4, &ok);
    ml_free(m);
    CHECK(ok);
    o.id_rank = 9;
    CHECK(ml_build_facewarehouse(dir, &o, &s, err, sizeof err) == ML_EARG);
}

/* ---- file round trip and corruption ------------------------------------------------------ */

static void fix_crcs(uint8_t *b, size_t len)
{
    /* Offsets from schemas/facemodel.md: header CRC at 104, data CRC at 108, 20 sections. */
    size_t data_start = (256 + 20 * 24 + 63) / 64 * 64;
    if (len < data_start)
        return;
    uint32_t z = 0, c;
    memcpy(b + 104, &z, 4);
    memcpy(b + 108, &z, 4);
    c = (uint32_t)crc32(0, b + data_start, (uInt)(len - data_start));
    uint8_t h[256];
    memcpy(h, b, 256);
    uint32_t hc = (uint32_t)crc32(0, h, 256);
    hc = (uint32_t)crc32(hc, b + 256, (uInt)(data_start - 256));
    memcpy(b + 104, &hc, 4);
    memcpy(b + 108, &c, 4);
}

static void test_roundtrip_and_corrupt(void)
{
    char err[512];
    ml_model_t *m;
    CHECK(ml_load(tpath("tiny.model"), &m, err, sizeof err) == 0);
    CHECK(ml_save(m, tpath("tiny2.model"), err, sizeof err) == 0);
    ml_free(m);
    uint8_t *a, *b;
    size_t la, lb;
    CHECK(check_read_file(tpath("tiny.model"), &a, &la) == 0);
    CHECK(check_read_file(tpath("tiny2.model"), &b, &lb) == 0);
    CHECK(la == lb && !memcmp(a, b, la));
    free(b);
    /* Every truncation is rejected with an error, never a crash. */
    for (size_t n = 0; n < la; n += (n < 1024 ? 1 : 97)) {
        CHECK(ml_load_buffer(a, n, &m, err, sizeof err) == ML_EFORMAT);
        CHECK(m == NULL && err[0]);
    }
    /* Byte flips: caught by the CRCs; with CRCs fixed up, by the structural checks. */
    uint8_t *c = malloc(la);
    int structural = 0;
    for (size_t pos = 0; pos < la; pos += 7) {
        memcpy(c, a, la);
        c[pos] ^= 0x5a;
        int rc = ml_load_buffer(c, la, &m, err, sizeof err);
        if (rc != ML_EFORMAT)
            printf("  flip at byte %zu accepted (rc %d)\n", pos, rc);
        CHECK(rc == ML_EFORMAT);
        fix_crcs(c, la);
        rc = ml_load_buffer(c, la, &m, err, sizeof err);
        if (rc == 0)
            ml_free(m); /* a flip inside float data can still be a valid model */
        else
            structural++;
    }
    CHECK(structural > 0);
    /* Huge dimensions with valid CRCs: bounded before sizing anything. */
    memcpy(c, a, la);
    uint32_t huge = 0xfffffff0u;
    memcpy(c + 32, &huge, 4);
    fix_crcs(c, la);
    CHECK(ml_load_buffer(c, la, &m, err, sizeof err) == ML_EFORMAT);
    CHECK(strstr(err, "n_vertices") != NULL);
    memcpy(c, a, la);
    memcpy(c, "AVFMODEX", 8);
    CHECK(ml_load_buffer(c, la, &m, err, sizeof err) == ML_EFORMAT);
    CHECK(strstr(err, "magic") != NULL);
    free(c);
    free(a);
    FILE *f = fopen(tpath("trunc.model"), "w");
    fputs("AVFMODEL", f);
    fclose(f);
    CHECK(ml_load(tpath("trunc.model"), &m, err, sizeof err) == ML_EFORMAT);
    CHECK(strstr(err, "trunc.model") != NULL);
    CHECK(ml_load(tpath("absent.model"), &m, err, sizeof err) == ML_EIO);
}

/* ---- the default model against the ICT data --------------------------------------------- */

static const char *ict_dir(void)
{
    static char p[1024];
    return check_shared_path("ict-face-model", p, sizeof p);
}

static const char *default_model(void)
{
    static char p[1024];
    const char *root = getenv("AVFACE_ROOT");
    snprintf(p, sizeof p, "%s/data/face.model", root ? root : ".");
    return p;
}

static void test_default_model_reproduces_ict(void)
{
    char err[512];
    if (!ict_dir())
        SKIP("no ICT FaceKit data in the shared data directory ($AVFACE_SHARED/ict-face-model)");
    ml_model_t *m;
    int rc = ml_load(default_model(), &m, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    struct stat st;
    CHECK(stat(default_model(), &st) == 0 && st.st_size <= 25000000);
    CHECK(ml_n_exp(m) == 53 && ml_expr_index(m, "jawOpen") == 26);
    /* the fuzz targets' copy of the names (tests/fuzz/fuzz_exp_names.h) is the model's */
    CHECK(ml_n_exp(m) == N_EXP);
    for (uint32_t j = 0; j < N_EXP; j++)
        CHECK(!strcmp(ml_expr_name(m, j), fuzz_exp_names[j]));
    CHECK(ml_n_id(m) >= 40);
    uint32_t V = ml_n_vertices(m), NS, nm, nl;
    const uint32_t *src = ml_source_index(m, &NS);
    CHECK(NS == 26719 && V == 24591);
    ml_mouth_vertices(m, &nm);
    ml_landmarks(m, &nl);
    CHECK(nm >= 40 && nm <= 60 && nl == 68);
    CHECK(ml_region_index(m, "mouth") >= 0 && ml_region_index(m, "teeth") >= 0);
    float *out = malloc(3 * V * sizeof *out), *w = calloc(ml_n_exp(m), sizeof *w);
    float *wid = calloc(ml_n_id(m), sizeof *wid);
    char path[1200];
    double worst = 0;
    const char *worst_name = "";
    mesh_t ref, neu;
    snprintf(path, sizeof path, "%s/generic_neutral_mesh.obj.gz", ict_dir());
    CHECK(mesh_read_obj(path, MESH_POSITIONS_ONLY, &neu, err, sizeof err) == 0);
    /* Every expression: neutral + delta, one weight at 1. */
    for (uint32_t j = 0; j <= ml_n_exp(m); j++) {
        memset(w, 0, ml_n_exp(m) * sizeof *w);
        if (j < ml_n_exp(m)) {
            w[j] = 1.0f;
            snprintf(path, sizeof path, "%s/%s.obj.gz", ict_dir(), ml_expr_name(m, j));
        } else { /* and the first and last kept identity modes */
            wid[0] = 1.0f;
            snprintf(path, sizeof path, "%s/identity000.obj.gz", ict_dir());
        }
        CHECK(mesh_read_obj(path, MESH_POSITIONS_ONLY, &ref, err, sizeof err) == 0);
        CHECK(ref.n_v == NS);
        CHECK(ml_eval(m, wid, w, out) == 0);
        for (uint32_t v = 0; v < V; v++)
            for (int k = 0; k < 3; k++) {
                double e = fabs(out[3 * v + k] - ref.v[3 * src[v] + k]);
                if (e > worst) {
                    worst = e;
                    worst_name = j < ml_n_exp(m) ? ml_expr_name(m, j) : "identity000";
                }
            }
        mesh_free(&ref);
    }
    mesh_free(&neu);
    printf("  worst error %.3g cm (%s)\n", worst, worst_name);
    CHECK(worst < 1e-3);
    free(out);
    free(w);
    free(wid);
    ml_free(m);
}

/* ---- benchmark --------------------------------------------------------------------------- */

static double now_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e6 + t.tv_nsec / 1e3;
}

static int bench(const char *path)
{
    char err[512];
    ml_model_t *m;
    if (ml_load(path, &m, err, sizeof err)) {
        fprintf(stderr, "test_model: %s\n", err);
        return 1;
    }
    uint32_t V = ml_n_vertices(m), E = ml_n_exp(m), I = ml_n_id(m), nm, nl;
    const uint32_t *mouth = ml_mouth_vertices(m, &nm), *lmk = ml_landmarks(m, &nl);
    float *out = malloc(3 * (size_t)V * sizeof *out), *w = malloc(E * sizeof *w);
    float *wid = malloc(I * sizeof *wid), sub[3 * 256];
    for (uint32_t i = 0; i < I; i++)
        wid[i] = 0.3f * sinf((float)i);
    double t_full, t_mouth, t_lmk, t_baked;
    int n = 200;
    double t0 = now_us();
    for (int r = 0; r < n; r++) {
        for (uint32_t j = 0; j < E; j++)
            w[j] = 0.5f + 0.4f * sinf((float)(r + j)); /* a dense expression, the worst case */
        ml_eval(m, wid, w, out);
    }
    t_full = (now_us() - t0) / n;
    n = 20000;
    t0 = now_us();
    for (int r = 0; r < n; r++) {
        w[r % E] += 1e-3f;
        ml_eval_subset(m, wid, w, mouth, nm, sub);
    }
    t_mouth = (now_us() - t0) / n;
    t0 = now_us();
    for (int r = 0; r < n; r++) {
        w[r % E] += 1e-3f;
        ml_eval_subset(m, wid, w, lmk, nl, sub);
    }
    t_lmk = (now_us() - t0) / n;
    ml_subset_t *s = ml_subset_new(m, mouth, nm, NULL, err, sizeof err);
    t0 = now_us();
    for (int r = 0; r < n; r++) {
        w[r % E] += 1e-3f;
        ml_subset_eval(s, w, sub);
    }
    t_baked = (now_us() - t0) / n;
    printf("{\"name\":\"ml-eval\",\"full_us\":%.1f,\"mouth_us\":%.2f,\"landmarks_us\":%.2f,"
           "\"mouth_baked_us\":%.2f,\"vertices\":%u,\"mouth_vertices\":%u,\"id\":%u,\"exp\":%u,"
           "\"sum\":%.3f}\n",
           t_full, t_mouth, t_lmk, t_baked, V, nm, I, E, out[0] + sub[0]);
    ml_subset_free(s);
    free(out);
    free(w);
    free(wid);
    ml_free(m);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 3 && !strcmp(argv[1], "--bench"))
        return bench(argv[2]);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/test_model.XXXXXX");
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    RUN(test_mesh_read);
    RUN(test_mesh_errors);
    RUN(test_json);
    RUN(test_build_ict_tiny);
    RUN(test_build_fw_tiny);
    RUN(test_roundtrip_and_corrupt);
    RUN(test_default_model_reproduces_ict);
    const char *seeds = getenv("AVFACE_FUZZ_SEED_DIR"); /* refresh tests/fuzz/corpus/model */
    if (seeds) {
        char cmd[1200];
        snprintf(cmd, sizeof cmd, "cp '%s/tiny.model' '%s/fw2.model' '%s/'", tmpdir, tmpdir,
                 seeds);
        if (system(cmd) != 0)
            printf("  could not copy the seed models to %s\n", seeds);
    }
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        printf("  could not remove %s\n", tmpdir);
    CHECK_EXIT();
}
