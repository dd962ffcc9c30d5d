/* lib/mocap (paper Sec. 4.2 marker path) on synthetic marker frames made here from the real
 * face model (data/face.model): an identity drawn from N(0, 1), known expression weights and
 * head pose, markers on ~100 face vertices around the mouth and cheeks (sites chosen here by
 * farthest-point sampling, as a studio spaces markers ~1 cm apart), exactly at the model
 * vertices, with 0.3 mm noise, with markers missing, with one marker moved 5 cm. Checks the
 * recovered w and mouth vertices (Avd: mean distance over the model's mouth vertices on the
 * neutral identity), the pose, the linear-response + Woodbury deformation against CHOLMOD
 * solves of the same system (set-up factor, and a refactored system with the reduced
 * constraints), and the 6-marker minimum.
 *
 * `test_mocap --eval DIR` reconstructs w from DIR/markers.c3d of an avsynth recording and
 * prints the figures against DIR/truth.frames as one JSON line (scripts/bench.d/mocap.sh). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "c3d/c3d.h"
#include "check.h"
#include "frame/frame.h"
#include "util/geom.h"
#include "frame_schema.h"
#include "mesh/mesh.h"
#include "mocap/mocap.h"
#include "mocap/mocap_internal.h"
#include "model/model.h"
#include "util/quat.h"
#include "util/rng.h"

static ml_model_t *model;
static uint32_t NV, NE, NI, NMOUTH;
static float *w_id, *scan;
static uint32_t sites[128];
static uint32_t n_sites;
static mocap_t *solver; /* default options, built once for the synthetic actor */

/* Marker sites: face vertices facing the camera (+z) in a box from nose tip to chin and
 * cheek to cheek, outside the inner lip contour, spread by farthest-point sampling. */
static uint32_t choose_sites(uint32_t want)
{
    uint32_t nl;
    const uint32_t *lm = ml_landmarks(model, &nl);
    float c[3] = {0};
    for (int i = 48; i < 68; i++)
        for (int k = 0; k < 3; k++)
            c[k] += scan[3 * lm[i] + k] / 20;
    float half_w = 0.5f * fabsf(scan[3 * lm[13]] - scan[3 * lm[3]]);
    float top = scan[3 * lm[30] + 1], bottom = scan[3 * lm[8] + 1];
    float lip_top = scan[3 * lm[62] + 1], lip_bot = scan[3 * lm[66] + 1];
    float lip_l = scan[3 * lm[60]], lip_r = scan[3 * lm[64]];
    int face = ml_region_index(model, "face");
    const uint32_t *masks = ml_region_masks(model);
    uint32_t *cand = malloc(sizeof *cand * NV), nc = 0;
    float *dist = malloc(sizeof *dist * NV);
    for (uint32_t v = 0; v < NV; v++) {
        const float *p = scan + 3 * v;
        if (face >= 0 && !(masks[v] >> face & 1))
            continue;
        if (fabsf(p[0] - c[0]) > half_w || p[1] > top || p[1] < bottom || p[2] < c[2] - 3.0f)
            continue;
        float lo = fminf(lip_l, lip_r), hi = fmaxf(lip_l, lip_r);
        if (p[0] > lo && p[0] < hi && p[1] < fmaxf(lip_top, lip_bot) + 0.05f &&
            p[1] > fminf(lip_top, lip_bot) - 0.05f)
            continue; /* inside the mouth opening */
        if (p[2] < c[2] - 0.4f && fabsf(p[0] - c[0]) < 2.5f && fabsf(p[1] - c[1]) < 1.2f)
            continue; /* behind the lips */
        cand[nc++] = v;
    }
    uint32_t best = 0;
    float bd = 1e30f;
    for (uint32_t i = 0; i < nc; i++) {
        const float *p = scan + 3 * cand[i];
        float d = (p[0] - c[0]) * (p[0] - c[0]) + (p[1] - c[1]) * (p[1] - c[1]);
        if (d < bd)
            bd = d, best = i;
    }
    uint32_t k = geom_farthest_points(scan, cand, nc, best, want, sites, dist);
    free(cand), free(dist);
    return k;
}

/* A test expression: weights on lip and jaw shapes (names the ICT model has). */
static void test_weights(float *w, float scale)
{
    memset(w, 0, sizeof *w * NE);
    const char *names[] = {"jawOpen", "mouthSmileLeft", "mouthFunnel", "mouthLowerDownRight",
                           "mouthPressLeft", "cheekPuff"};
    const float val[] = {0.45f, 0.3f, 0.25f, 0.2f, 0.15f, 0.1f};
    for (int i = 0; i < 6; i++) {
        int e = ml_expr_index(model, names[i]);
        if (e >= 0)
            w[e] = val[i] * scale;
    }
}

/* Capture-space markers of identity w_id with expression w under pose q, t, plus noise. */
static void make_markers(const float *w, const float q[4], const float t[3], double noise_cm,
                         uint64_t seed, float *mk)
{
    float *pos = malloc(sizeof *pos * 3 * n_sites);
    ml_eval_subset(model, w_id, w, sites, n_sites, pos);
    rng_t r;
    rng_seed(&r, seed);
    for (uint32_t j = 0; j < n_sites; j++) {
        float cam[3];
        quat_rotate(q, pos + 3 * j, cam);
        for (int c = 0; c < 3; c++)
            mk[3 * j + c] = cam[c] + t[c] + (float)(noise_cm * rng_normal(&r));
    }
    free(pos);
}

static void pose_of(float yaw_deg, float pitch_deg, float q[4])
{
    float ay[3] = {0, 1, 0}, ax[3] = {1, 0, 0}, q1[4], q2[4];
    quat_from_axis_angle(ay, yaw_deg * (float)M_PI / 180, q1);
    quat_from_axis_angle(ax, pitch_deg * (float)M_PI / 180, q2);
    quat_mul(q1, q2, q);
}

/* Mean distance over the mouth vertices between w and w_ref on the neutral identity. */
static double avd(const float *w, const float *w_ref)
{
    uint32_t n;
    const uint32_t *mv = ml_mouth_vertices(model, &n);
    float *a = malloc(sizeof *a * 3 * n), *b = malloc(sizeof *b * 3 * n);
    ml_eval_subset(model, NULL, w, mv, n, a);
    ml_eval_subset(model, NULL, w_ref, mv, n, b);
    double s = 0;
    for (uint32_t i = 0; i < n; i++)
        s += sqrt((a[3 * i] - b[3 * i]) * (a[3 * i] - b[3 * i]) +
                  (a[3 * i + 1] - b[3 * i + 1]) * (a[3 * i + 1] - b[3 * i + 1]) +
                  (a[3 * i + 2] - b[3 * i + 2]) * (a[3 * i + 2] - b[3 * i + 2]));
    free(a), free(b);
    return s / n;
}

static double max_abs_diff(const float *a, const float *b, uint32_t n)
{
    double m = 0;
    for (uint32_t i = 0; i < n; i++)
        m = fmax(m, fabs((double)a[i] - b[i]));
    return m;
}

static const float T0[3] = {1.5f, -2.0f, 70.0f};
static float *deformed_out; /* when set, run_frame asks mocap_frame for the deformed mesh */

/* Run a neutral alignment then one frame on solver s. Returns mocap_frame's code. */
static int run_frame(mocap_t *s, const float *w_true, const float q[4], const float *t,
                     double noise, const uint8_t *valid, const float *override_mk, int moved,
                     float *w, float *v, float *rms)
{
    float *mk = malloc(sizeof *mk * 3 * n_sites);
    uint8_t *all = malloc(n_sites);
    memset(all, 1, n_sites);
    char err[256];
    float q0[4];
    pose_of(10, 5, q0);
    make_markers(NULL, q0, T0, noise, 11, mk);
    int rc = mocap_align_neutral(s, mk, all, err, sizeof err);
    if (rc == 0) {
        make_markers(w_true, q, t, noise, 12, mk);
        if (override_mk)
            for (int c = 0; c < 3; c++)
                mk[3 * moved + c] = override_mk[c];
        rc = mocap_frame(s, mk, valid ? valid : all, w, v, deformed_out, rms, err, sizeof err);
        if (rc)
            printf("  mocap_frame: %s\n", err);
    } else
        printf("  mocap_align_neutral: %s\n", err);
    free(mk), free(all);
    return rc;
}

static void test_exact_markers(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(18, -6, q);
    float t[3] = {2.0f, -1.0f, 68.0f};
    CHECK(run_frame(solver, wt, q, t, 0, NULL, NULL, 0, w, v, &rms) == 0);
    double a = avd(w, wt);
    printf("  exact markers: Avd %.4f cm, max |w - w_true| %.4f, marker RMS %.4f cm\n", a,
           max_abs_diff(w, wt, NE), rms);
    CHECK(a < 0.03);
    CHECK(max_abs_diff(w, wt, NE) < 0.08);
    CHECK(rms < 0.03);
    float qe[4], te[3];
    CHECK(mocap_pose(solver, qe, te) == 0);
    double dot = fabs(q[0] * qe[0] + q[1] * qe[1] + q[2] * qe[2] + q[3] * qe[3]);
    double ang = 2 * acos(fmin(1.0, dot)) * 180 / M_PI;
    printf("  exact markers: pose error %.4f deg, %.4f cm\n", ang,
           sqrt((t[0] - te[0]) * (t[0] - te[0]) + (t[1] - te[1]) * (t[1] - te[1]) +
                (t[2] - te[2]) * (t[2] - te[2])));
    CHECK(ang < 0.1); /* exp_reg biases w slightly, and the pose with it */
    CHECK(fabs(t[0] - te[0]) < 0.01 && fabs(t[1] - te[1]) < 0.01 && fabs(t[2] - te[2]) < 0.01);
    /* v is the mouth of w on the neutral identity */
    float v2[3 * 256];
    uint32_t n;
    const uint32_t *mv = ml_mouth_vertices(model, &n);
    ml_eval_subset(model, NULL, w, mv, n, v2);
    CHECK(max_abs_diff(v, v2, 3 * n) < 1e-4);
}

static void test_noisy_markers(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 0.8f);
    pose_of(-12, 10, q);
    float t[3] = {-1.0f, 0.5f, 72.0f};
    CHECK(run_frame(solver, wt, q, t, 0.03, NULL, NULL, 0, w, v, &rms) == 0);
    double a = avd(w, wt);
    printf("  0.3 mm noise: Avd %.4f cm, RMS %.4f cm\n", a, rms);
    CHECK(a < 0.05);
    CHECK(rms > 0.01 && rms < 0.06); /* the noise shows in the residual, ~0.03 x sqrt(3) */
}

static void test_pose_recovered(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms, qe[4], te[3];
    test_weights(wt, 1);
    pose_of(25, 12, q);
    float t[3] = {3.0f, 2.0f, 65.0f};
    CHECK(run_frame(solver, wt, q, t, 0.03, NULL, NULL, 0, w, v, &rms) == 0);
    CHECK(mocap_pose(solver, qe, te) == 0);
    double dot = fabs(q[0] * qe[0] + q[1] * qe[1] + q[2] * qe[2] + q[3] * qe[3]);
    double ang = 2 * acos(fmin(1.0, dot)) * 180 / M_PI;
    double dt = sqrt((t[0] - te[0]) * (t[0] - te[0]) + (t[1] - te[1]) * (t[1] - te[1]) +
                     (t[2] - te[2]) * (t[2] - te[2]));
    printf("  pose error %.4f deg, %.4f cm\n", ang, dt);
    CHECK(ang < 0.2);
    CHECK(dt < 0.1);
}

static void test_missing_markers(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(8, 4, q);
    uint8_t valid[128];
    memset(valid, 1, sizeof valid);
    for (uint32_t j = 3; j < n_sites; j += 9)
        valid[j] = 0; /* 11 of 100 not seen */
    float t[3] = {0, 0, 70};
    CHECK(run_frame(solver, wt, q, t, 0.03, valid, NULL, 0, w, v, &rms) == 0);
    double a = avd(w, wt);
    printf("  11 markers missing: Avd %.4f cm\n", a);
    CHECK(a < 0.05);
}

static void test_outlier_marker(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(5, 0, q);
    float t[3] = {0, 0, 70};
    /* marker 7 jumps 5 cm (a swapped label) */
    float *mk = malloc(sizeof *mk * 3 * n_sites);
    make_markers(wt, q, t, 0.03, 12, mk);
    float moved[3] = {mk[21] + 3.0f, mk[22] - 4.0f, mk[23]};
    free(mk);
    CHECK(run_frame(solver, wt, q, t, 0.03, NULL, moved, 7, w, v, &rms) == 0);
    double a = avd(w, wt);
    /* without down-weighting the same frame is visibly off: the robust path matters */
    mocap_opts_t o;
    mocap_opts_default(&o);
    o.outlier_cm = 1000;
    char err[256];
    mocap_t *plain = mocap_new(model, scan, n_sites, sites, &o, err, sizeof err);
    CHECK(plain);
    float w2[64];
    int rc = run_frame(plain, wt, q, t, 0.03, NULL, moved, 7, w2, v, &rms);
    mocap_free(plain);
    CHECK(rc == 0);
    double a2 = avd(w2, wt);
    printf("  one marker 5 cm off: Avd %.4f cm (%.4f cm without down-weighting)\n", a, a2);
    CHECK(a < 0.05);
    CHECK(a2 > 2 * a);
}

/* The deformed mesh: at the marker vertices it follows the (pose-free) markers, far from them
 * it is the scan, untouched. */
static void test_deformed_mesh(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(10, 3, q);
    float t[3] = {0.5f, 0, 70};
    float *def = malloc(sizeof *def * 3 * NV), *truth = malloc(sizeof *truth * 3 * NV);
    deformed_out = def;
    int rc = run_frame(solver, wt, q, t, 0, NULL, NULL, 0, w, v, &rms);
    deformed_out = NULL;
    ml_eval(model, w_id, wt, truth);
    double at_markers = 0, far_moved = 0;
    for (uint32_t j = 0; j < n_sites; j++)
        for (int c = 0; c < 3; c++)
            at_markers = fmax(at_markers, fabs(def[3 * sites[j] + c] - truth[3 * sites[j] + c]));
    /* vertices 6 cm or more from every marker (forehead, ears) */
    uint32_t n_far = 0;
    for (uint32_t i = 0; i < NV; i++) {
        float dmin = 1e30f;
        for (uint32_t j = 0; j < n_sites; j++) {
            const float *a = scan + 3 * i, *b = scan + 3 * sites[j];
            float d = sqrtf((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                            (a[2] - b[2]) * (a[2] - b[2]));
            dmin = fminf(dmin, d);
        }
        if (dmin < 6)
            continue;
        n_far++;
        for (int c = 0; c < 3; c++)
            far_moved = fmax(far_moved, fabs(def[3 * i + c] - scan[3 * i + c]));
    }
    free(def), free(truth);
    printf("  deformed mesh: max %.4f cm from the true marker vertices, far vertices (%u) moved "
           "%.3g cm\n", at_markers, n_far, far_moved);
    CHECK(rc == 0);
    CHECK(at_markers < 0.02);
    CHECK(n_far > 100);
    CHECK(far_moved == 0);
}

/* 40 frames of a moving head and mouth, each frame warm-started from the previous; a frame
 * with too few markers fails without disturbing the next. */
static void test_sequence(void)
{
    float wt[64], w[64], v[3 * 256], q[4];
    float *mk = malloc(sizeof *mk * 3 * n_sites);
    uint8_t all[128], few[128] = {0};
    memset(all, 1, sizeof all);
    for (int j = 0; j < 4; j++)
        few[j] = 1;
    char err[256];
    pose_of(0, 0, q);
    make_markers(NULL, q, T0, 0.03, 40, mk);
    CHECK(mocap_align_neutral(solver, mk, all, err, sizeof err) == 0);
    double sum = 0, worst = 0;
    for (int k = 0; k < 40; k++) {
        double ph = k / 40.0 * 2 * M_PI;
        test_weights(wt, (float)(0.5 + 0.5 * sin(ph)));
        pose_of((float)(20 * sin(ph)), (float)(8 * cos(ph)), q);
        float t[3] = {T0[0] + (float)sin(ph), T0[1], T0[2] + 2 * (float)cos(ph)};
        make_markers(wt, q, t, 0.03, 100 + (uint64_t)k, mk);
        if (k == 20)
            CHECK(mocap_frame(solver, mk, few, w, v, NULL, NULL, err, sizeof err) == MOCAP_EARG);
        CHECK(mocap_frame(solver, mk, all, w, v, NULL, NULL, err, sizeof err) == 0);
        double a = avd(w, wt);
        sum += a, worst = fmax(worst, a);
    }
    free(mk);
    printf("  40-frame sequence: mean Avd %.4f cm, worst %.4f cm\n", sum / 40, worst);
    CHECK(sum / 40 < 0.04);
    CHECK(worst < 0.08);
}

/* Uniform Laplacian weights work too (the comparison figure of the cotangent choice). */
static void test_uniform_weights(void)
{
    mocap_opts_t o;
    mocap_opts_default(&o);
    o.laplacian = MOCAP_LAPLACIAN_UNIFORM;
    char err[256];
    mocap_t *u = mocap_new(model, scan, n_sites, sites, &o, err, sizeof err);
    CHECK(u);
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(18, -6, q);
    float t[3] = {2.0f, -1.0f, 68.0f};
    int rc = run_frame(u, wt, q, t, 0, NULL, NULL, 0, w, v, &rms);
    mocap_free(u);
    CHECK(rc == 0);
    double a = avd(w, wt);
    printf("  uniform weights, exact markers: Avd %.4f cm\n", a);
    CHECK(a < 0.03);
}

/* The per-frame linear response (+ Woodbury for dropped / down-weighted markers) equals
 * CHOLMOD solves: with the set-up factor when every marker constrains, with a refactored
 * normal matrix otherwise. */
static void test_response_equals_cholmod(void)
{
    double *r = malloc(sizeof *r * 3 * n_sites), *mw = malloc(sizeof *mw * n_sites);
    double *d0 = malloc(sizeof *d0 * 3 * NV), *d1 = malloc(sizeof *d1 * 3 * NV);
    rng_t g;
    rng_seed(&g, 3);
    for (uint32_t j = 0; j < 3 * n_sites; j++)
        r[j] = rng_range(&g, -0.5, 0.5);
    for (uint32_t j = 0; j < n_sites; j++)
        mw[j] = 1;
    CHECK(mocap_deform(solver, r, mw, MOCAP_DEFORM_RESPONSE, d0) == 0);
    CHECK(mocap_deform(solver, r, mw, MOCAP_DEFORM_SOLVE, d1) == 0);
    double m = 0, big = 0;
    for (uint32_t i = 0; i < 3 * NV; i++)
        m = fmax(m, fabs(d0[i] - d1[i])), big = fmax(big, fabs(d1[i]));
    printf("  response vs cholmod_solve: max diff %.3g cm (max displacement %.3f cm)\n", m, big);
    CHECK(big > 0.1);
    CHECK(m < 1e-9);
    /* SOLVE refuses a reduced set (the set-up factor does not hold for it) */
    mw[0] = 0;
    CHECK(mocap_deform(solver, r, mw, MOCAP_DEFORM_SOLVE, d1) == MOCAP_EARG);
    for (uint32_t j = 0; j < n_sites; j += 7)
        mw[j] = j % 2 ? 0.0 : 0.3;
    CHECK(mocap_deform(solver, r, mw, MOCAP_DEFORM_RESPONSE, d0) == 0);
    CHECK(mocap_deform(solver, r, mw, MOCAP_DEFORM_REFACTOR, d1) == 0);
    m = 0;
    for (uint32_t i = 0; i < 3 * NV; i++)
        m = fmax(m, fabs(d0[i] - d1[i]));
    printf("  Woodbury vs refactored cholmod: max diff %.3g cm\n", m);
    CHECK(m < 1e-7);
    free(r), free(mw), free(d0), free(d1);
}

static void test_too_few_markers(void)
{
    float wt[64], w[64], v[3 * 256], q[4], rms;
    test_weights(wt, 1);
    pose_of(0, 0, q);
    float t[3] = {0, 0, 70};
    uint8_t valid[128] = {0};
    for (int j = 0; j < 5; j++)
        valid[10 * j] = 1;
    CHECK(run_frame(solver, wt, q, t, 0, valid, NULL, 0, w, v, &rms) == MOCAP_EARG);
    valid[55] = 1; /* six is enough to run */
    CHECK(run_frame(solver, wt, q, t, 0, valid, NULL, 0, w, v, &rms) == 0);
    char err[256] = "";
    CHECK(mocap_new(model, scan, 5, sites, NULL, err, sizeof err) == NULL);
    CHECK(strstr(err, "5 markers"));
    uint32_t bad[6] = {0, 1, 2, 3, 4, NV};
    CHECK(mocap_new(model, scan, 6, bad, NULL, err, sizeof err) == NULL);
    CHECK(strstr(err, "vertex"));
}

/* A FaceWarehouse-style (Tucker) model is refused with a message naming the kind: its
 * expression basis depends on identity, which the additive fit assumes it does not. */
static void test_tucker_refused(void)
{
    char tmpl[] = "/tmp/mocap-test-XXXXXX";
    char *dir = mkdtemp(tmpl);
    CHECK(dir);
    char d[600], p[700];
    for (int i = 0; i < 3; i++) {
        snprintf(d, sizeof d, "%s/Tester_%d", dir, i + 1);
        mkdir(d, 0755);
        for (int e = 0; e < 3; e++) {
            snprintf(p, sizeof p, "%s/shape_%d.obj", d, e);
            FILE *f = fopen(p, "w");
            for (int v = 0; v < 12; v++)
                fprintf(f, "v %d %d %.3f\n", v % 4, v / 4, 0.1 * i + 0.05 * e * (v % 3));
            fprintf(f, "f 1 2 6 5\nf 2 3 7 6\nf 5 6 10 9\n");
            fclose(f);
        }
    }
    ml_build_opts_t o;
    ml_build_opts_default(&o);
    ml_spec_t spec;
    char err[512];
    int rc = ml_build_facewarehouse(dir, &o, &spec, err, sizeof err);
    snprintf(p, sizeof p, "%s/fw.model", dir);
    if (rc == 0) {
        rc = ml_write(&spec, p, err, sizeof err);
        ml_spec_free(&spec);
    }
    ml_model_t *fw = NULL;
    if (rc == 0)
        rc = ml_load(p, &fw, err, sizeof err);
    snprintf(p, sizeof p, "rm -rf %s", dir);
    if (system(p))
        printf("  could not remove %s\n", dir);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0 && ml_kind(fw) == ML_KIND_TUCKER);
    float sc[36] = {0};
    uint32_t mv[6] = {0, 1, 2, 3, 4, 5};
    err[0] = 0;
    mocap_t *s = mocap_new(fw, sc, 6, mv, NULL, err, sizeof err);
    ml_free(fw);
    CHECK(s == NULL);
    CHECK(strstr(err, "Tucker"));
}

/* ---- --eval DIR ------------------------------------------------------------------------- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts); /* CPU time: the machine is shared */
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int eval_mode(const char *d)
{
    char path[4096], err[512];
    c3d_t c;
    c3d_init(&c);
    snprintf(path, sizeof path, "%s/markers.c3d", d);
    if (c3d_read(path, &c, err, sizeof err)) {
        fprintf(stderr, "test_mocap: %s\n", err);
        return 1;
    }
    double u = c3d_units_to_cm(&c);
    /* marker_map.txt: LABEL vertex */
    snprintf(path, sizeof path, "%s/marker_map.txt", d);
    FILE *fp = fopen(path, "r");
    if (!fp || !u)
        return fprintf(stderr, "test_mocap: cannot read %s (or unknown units)\n", path), 1;
    uint32_t *mv = malloc(sizeof *mv * c.n_points), *col = malloc(sizeof *col * c.n_points);
    uint32_t nm = 0;
    char line[256], lab[64];
    unsigned vtx;
    while (fgets(line, sizeof line, fp))
        if (line[0] != '#' && sscanf(line, "%63s %u", lab, &vtx) == 2) {
            int k = c3d_find_label(&c, lab);
            if (k >= 0 && nm < c.n_points)
                mv[nm] = vtx, col[nm++] = (uint32_t)k;
        }
    fclose(fp);
    mesh_t mesh;
    snprintf(path, sizeof path, "%s/neutral.obj", d);
    if (mesh_read_obj(path, MESH_POSITIONS_ONLY, &mesh, err, sizeof err) || mesh.n_v != NV)
        return fprintf(stderr, "test_mocap: %s\n", err), 1;
    /* truth.frames: FACE at 100 Hz */
    snprintf(path, sizeof path, "%s/truth.frames", d);
    fp = fopen(path, "rb");
    if (!fp)
        return fprintf(stderr, "test_mocap: cannot open %s\n", path), 1;
    frame_reader_t *rd = frame_reader_open(fileno(fp), path);
    frame_t f;
    frame_init(&f);
    size_t nt = 0, cap = 1 << 16;
    int64_t *tt = malloc(sizeof *tt * cap);
    float *tw = malloc(sizeof *tw * cap * NE), *tq = malloc(sizeof *tq * cap * 4),
          *ttr = malloc(sizeof *ttr * cap * 3);
    while (frame_read(rd, &f) == FRAME_OK && nt < cap) {
        frame_face_t fc;
        if (f.type != FRAME_FACE || frame_face_decode(&f, &fc, err, sizeof err))
            continue;
        tt[nt] = f.t_us;
        memcpy(tw + nt * NE, fc.w_exp, sizeof(float) * NE);
        memcpy(tq + nt * 4, fc.rotation, 16), memcpy(ttr + nt * 3, fc.translation, 12);
        nt++;
        frame_face_release(&fc);
    }
    frame_free(&f);
    frame_reader_close(rd);
    fclose(fp);
    mocap_opts_t o;
    mocap_opts_default(&o);
    const char *env;
    if ((env = getenv("MOCAP_LAMBDA")))
        o.constraint_weight = strtof(env, NULL);
    if ((env = getenv("MOCAP_RADIUS")))
        o.region_radius_cm = strtof(env, NULL);
    if ((env = getenv("MOCAP_FIT_RADIUS")))
        o.fit_radius_cm = strtof(env, NULL);
    if ((env = getenv("MOCAP_EXP_REG")))
        o.exp_reg = strtof(env, NULL);
    if ((env = getenv("MOCAP_UNIFORM")))
        o.laplacian = MOCAP_LAPLACIAN_UNIFORM;
    double t0 = now_s();
    mocap_t *s = mocap_new(model, mesh.v, nm, mv, &o, err, sizeof err);
    double t_setup = now_s() - t0;
    if (!s)
        return fprintf(stderr, "test_mocap: %s\n", err), 1;
    float *mk = malloc(sizeof *mk * 3 * nm);
    uint8_t *valid = malloc(nm);
    float w[64], v[3 * 256], wt0[64];
    int jaw = ml_expr_index(model, "jawOpen");
    /* c3d frame i is at (first_frame - 1 + i) / rate s from the first audio sample
     * (schemas/recording.md); truth FACE frames carry their time in t_us. */
    /* MOCAP_DROP=F: hide a fraction F of the markers at random in every frame (occlusion) */
    double drop = getenv("MOCAP_DROP") ? strtod(getenv("MOCAP_DROP"), NULL) : 0;
    rng_t dr;
    rng_seed(&dr, 99);
    double sum_avd = 0, max_avd = 0, t_frames = 0, rot_err = 0, tr_err = 0;
    double sj = 0, sjt = 0, sjj = 0, sjtjt = 0, sjjt = 0, first_w0 = 0;
    long n = 0, unmatched = 0;
    size_t k = 0;
    for (uint32_t i = 0; i < c.n_frames; i++) {
        int64_t us = llround((c.first_frame - 1.0 + i) * 1e6 / c.rate);
        while (k + 1 < nt && llabs(tt[k + 1] - us) <= llabs(tt[k] - us))
            k++;
        if (llabs(tt[k] - us) > 1000) {
            unmatched++;
            continue;
        }
        for (uint32_t j = 0; j < nm; j++) {
            const float *p = c3d_point(&c, i, col[j]);
            valid[j] = c3d_residual(&c, i, col[j]) >= 0 && !(n > 0 && rng_uniform(&dr) < drop);
            for (int a = 0; a < 3; a++)
                mk[3 * j + a] = (float)(p[a] * u);
        }
        if (n == 0) {
            /* the first frame is the neutral one (avsynth starts at rest) */
            for (uint32_t e = 0; e < NE; e++)
                first_w0 = fmax(first_w0, tw[k * NE + e]);
            if (mocap_align_neutral(s, mk, valid, err, sizeof err))
                return fprintf(stderr, "test_mocap: %s\n", err), 1;
        }
        double a0 = now_s();
        int rc = mocap_frame(s, mk, valid, w, v, NULL, NULL, err, sizeof err);
        t_frames += now_s() - a0;
        if (rc)
            return fprintf(stderr, "test_mocap: frame %u: %s\n", i, err), 1;
        const float *wt = tw + k * NE;
        double a = avd(w, wt);
        sum_avd += a, max_avd = fmax(max_avd, a);
        float qe[4], te[3];
        mocap_pose(s, qe, te);
        const float *qt = tq + 4 * k, *trt = ttr + 3 * k;
        double dot = fabs(qe[0] * qt[0] + qe[1] * qt[1] + qe[2] * qt[2] + qe[3] * qt[3]);
        rot_err += 2 * acos(fmin(1.0, dot)) * 180 / M_PI;
        tr_err += sqrt((te[0] - trt[0]) * (te[0] - trt[0]) + (te[1] - trt[1]) * (te[1] - trt[1]) +
                       (te[2] - trt[2]) * (te[2] - trt[2]));
        if (jaw >= 0) {
            double x = w[jaw], y = wt[jaw];
            sj += x, sjt += y, sjj += x * x, sjtjt += y * y, sjjt += x * y;
        }
        n++;
    }
    (void)wt0;
    double corr = 0;
    if (n > 1) {
        double cov = sjjt / n - sj / n * sjt / n, vx = sjj / n - sj / n * sj / n,
               vy = sjtjt / n - sjt / n * sjt / n;
        corr = vx > 0 && vy > 0 ? cov / sqrt(vx * vy) : 0;
    }
    /* per-frame cholmod_solve (3 right-hand sides) with the set-up factor, for comparison */
    double *r = calloc(3 * nm, sizeof *r), *mw = malloc(sizeof *mw * nm), *dd = malloc(sizeof *dd * 3 * NV);
    for (uint32_t j = 0; j < nm; j++)
        mw[j] = 1, r[3 * j + 1] = 0.1;
    double b0 = now_s();
    for (int it = 0; it < 50; it++)
        mocap_deform(s, r, mw, MOCAP_DEFORM_SOLVE, dd);
    double t_solve = (now_s() - b0) / 50;
    printf("{\"name\":\"mocap\",\"recording\":\"%s\",\"frames\":%ld,\"unmatched_frames\":%ld,"
           "\"markers\":%u,\"region_vertices\":%u,\"avd_cm\":%.5f,\"avd_max_cm\":%.5f,"
           "\"jaw_open_corr\":%.5f,\"rotation_err_deg\":%.4f,\"translation_err_cm\":%.4f,"
           "\"ms_per_frame\":%.4f,\"cholmod_solve_ms\":%.4f,\"setup_ms\":%.1f,"
           "\"neutral_frame_max_w\":%.3f,\"dropped_fraction\":%.3f}\n",
           d, n, unmatched, nm, mocap_region_size(s), sum_avd / n, max_avd, corr, rot_err / n,
           tr_err / n, 1e3 * t_frames / n, 1e3 * t_solve, 1e3 * t_setup, first_w0, drop);
    free(r), free(mw), free(dd), free(mk), free(valid), free(mv), free(col);
    free(tt), free(tw), free(tq), free(ttr);
    mocap_free(s);
    mesh_free(&mesh);
    c3d_free(&c);
    return 0;
}

int main(int argc, char **argv)
{
    const char *root = getenv("AVFACE_ROOT");
    char mpath[512], err[256];
    snprintf(mpath, sizeof mpath, "%s/data/face.model", root ? root : ".");
    if (ml_load(mpath, &model, err, sizeof err)) {
        printf("PASS skipped_no_model (%s)\n", err);
        return 0;
    }
    NV = ml_n_vertices(model), NE = ml_n_exp(model), NI = ml_n_id(model);
    ml_mouth_vertices(model, &NMOUTH);
    if (argc >= 3 && !strcmp(argv[1], "--eval")) {
        int rc = eval_mode(argv[2]);
        ml_free(model);
        return rc;
    }
    w_id = malloc(sizeof *w_id * NI);
    scan = malloc(sizeof *scan * 3 * NV);
    rng_t g;
    rng_seed(&g, 77);
    for (uint32_t i = 0; i < NI; i++)
        w_id[i] = (float)rng_normal(&g);
    ml_eval(model, w_id, NULL, scan);
    n_sites = choose_sites(100);
    if (n_sites < 90 || NE > 64 || NMOUTH > 256) {
        printf("FAIL setup: %u marker sites, %u expressions, %u mouth vertices\n", n_sites, NE,
               NMOUTH);
        return 1;
    }
    mocap_opts_t o0;
    mocap_opts_default(&o0);
    if (getenv("MOCAP_ITERS"))
        o0.pose_iterations = atoi(getenv("MOCAP_ITERS"));
    if (getenv("MOCAP_OUTLIER"))
        o0.outlier_cm = strtof(getenv("MOCAP_OUTLIER"), NULL);
    if (getenv("MOCAP_FIT_RADIUS"))
        o0.fit_radius_cm = strtof(getenv("MOCAP_FIT_RADIUS"), NULL);
    solver = mocap_new(model, scan, n_sites, sites, &o0, err, sizeof err);
    if (!solver) {
        printf("FAIL setup: mocap_new: %s\n", err);
        return 1;
    }
    printf("  %u markers, %u region vertices\n", n_sites, mocap_region_size(solver));
    RUN(test_exact_markers);
    RUN(test_noisy_markers);
    RUN(test_pose_recovered);
    RUN(test_missing_markers);
    RUN(test_outlier_marker);
    RUN(test_deformed_mesh);
    RUN(test_sequence);
    RUN(test_uniform_weights);
    RUN(test_response_equals_cholmod);
    RUN(test_too_few_markers);
    RUN(test_tucker_refused);
    mocap_free(solver);
    free(w_id), free(scan);
    ml_free(model);
    CHECK_EXIT();
}
