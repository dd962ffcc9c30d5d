/* lib/lipreg (paper Sec. 5.3) on small databases built here (avdb_builder -> temp file ->
 * avdb_load) with known structure: sentences of one-hot phone states whose w follow a known
 * trajectory and whose v = base + B w. An input equal to a database sentence is reproduced at
 * 100 Hz and at the video rate; silence + low c^v gives the neutral sequence; beta follows
 * 2.7 exp(-c^a/c^v); --audio-only ignores v and --visual-knn ignores a; greedy with Delta = 1
 * equals a brute-force Eq. 3 written here from the paper; DP's energy <= greedy's and equals an
 * exhaustive search on a tiny instance; full search finds the exact Eq. 1 minimum that the
 * two KD-trees miss. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avdb/avdb.h"
#include "check.h"
#include "lipreg/lipreg.h"

#define DA 6
#define NL 4
#define DV (3 * NL)
#define NE 5

typedef struct {
    int N;
    float A[512][DA], V[512][DV], W[512][NE], sil[512];
    int first[512], end[512];
    avdb_t *db;
} tdb_t;

static float base[DV], B[DV][NE];
static uint64_t rs = 88172645463325252ull;
static double ur(void)
{
    rs ^= rs << 13, rs ^= rs >> 7, rs ^= rs << 17;
    return (rs >> 11) * (1.0 / 9007199254740992.0);
}
static double gauss(void)
{
    double u = ur() + 1e-12, v = ur();
    return sqrt(-2 * log(u)) * cos(6.283185307179586 * v);
}

static void v_of_w(const float *w, float *v)
{
    for (int i = 0; i < DV; i++) {
        double s = base[i];
        for (int e = 0; e < NE; e++)
            s += B[i][e] * w[e];
        v[i] = (float)s;
    }
}

/* Sentences of len[s] frames: one-hot phone states held 2-5 frames, w a smooth trajectory of
 * the global frame index, v = base + B w. Written with its KD-trees and loaded. */
static int build(tdb_t *D, int nsent, const int *len)
{
    static int n_db;
    char path[256], err[256];
    const char *names[NE] = {"jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthSmile"};
    avdb_builder_t *b = avdb_builder_new(DA, DV, NE, names, err, sizeof err);
    if (!b)
        return printf("  builder: %s\n", err), -1;
    int i = 0;
    for (int s = 0; s < nsent; s++) {
        char name[32];
        snprintf(name, sizeof name, "s%d", s);
        if (avdb_builder_sentence(b, name, err, sizeof err))
            return printf("  sentence: %s\n", err), -1;
        int state = 0, hold = 0, first = i;
        for (int j = 0; j < len[s]; j++, i++) {
            if (hold-- <= 0)
                state = (int)(ur() * DA) % DA, hold = 1 + (int)(ur() * 4);
            memset(D->A[i], 0, sizeof D->A[i]);
            D->A[i][state] = 1;
            D->sil[i] = state == 0 ? 1.0f : 0.0f;
            for (int e = 0; e < NE; e++)
                D->W[i][e] = (float)(0.5 + 0.5 * sin(0.11 * i * (e + 1) + e));
            v_of_w(D->W[i], D->V[i]);
            if (avdb_builder_add(b, j * 10000, D->A[i], D->sil[i], D->V[i], D->W[i], err,
                                 sizeof err))
                return printf("  add: %s\n", err), -1;
        }
        for (int j = first; j < i; j++)
            D->first[j] = first, D->end[j] = i;
    }
    D->N = i;
    snprintf(path, sizeof path, "/tmp/test_lipreg_%d_%d.avdb", (int)getpid(), n_db++);
    int rc = avdb_builder_write(b, path, 1, err, sizeof err);
    avdb_builder_free(b);
    if (rc)
        return printf("  write: %s\n", err), -1;
    rc = avdb_load(path, &D->db, err, sizeof err);
    unlink(path);
    if (rc)
        return printf("  load: %s\n", err), -1;
    return 0;
}

static tdb_t g_db, g_tiny;

static lipreg_t *make(const tdb_t *D, int K, int checks, int full, lipreg_mode_t mode)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    o.K = K, o.checks = checks, o.full_search = full, o.mode = mode;
    char err[256];
    lipreg_t *r = lipreg_new(D->db, base, &o, err, sizeof err);
    if (!r)
        printf("  lipreg_new: %s\n", err);
    return r;
}

/* Input frame t of a sequence whose 100 Hz PSPP rows are a[0..], lips v (NULL = none). */
static lipreg_frame_t frame_at(float (*a)[DA], int t, const float *v, float silence, float cv,
                               int delta)
{
    lipreg_frame_t in = {0};
    for (int j = 0; j <= 2; j++)
        in.a[j] = t - j >= 0 ? a[t - j] : NULL;
    in.silence = silence, in.v = v, in.c_visual = cv, in.delta = delta;
    return in;
}

/* ---- the reference Eq. 1 / Eq. 3, written from the paper (f = 2, Delta = 1) ------------- */

static int clampi(int i, int lo, int hi_excl)
{
    return i < lo ? lo : i >= hi_excl ? hi_excl - 1 : i;
}

static double sq(const float *x, const float *y, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += (double)(x[i] - y[i]) * (x[i] - y[i]);
    return s;
}

/* d(t,k) = sum_{j=-2..0} ||a_{t+j} - a_{k+j}||^2 + beta ||v_t - v_k||^2; the input's missing
 * history repeats its first frame, the database's a_{k+j} stays within k's sentence. */
static double ref_d(const tdb_t *D, float (*a)[DA], int t, const float *v, double beta, int k)
{
    double d = 0;
    for (int j = -2; j <= 0; j++) {
        int ti = t + j < 0 ? 0 : t + j;
        d += sq(a[ti], D->A[clampi(k + j, D->first[k], D->end[k])], DA);
    }
    return d + beta * sq(v, D->V[k], DV);
}

/* dis = 1/(2fn) sum_{j=-f}^{f-1} sum_i ||v_i(w^{p+j+1}) - v_i(w^{q+j})||^2. */
static double ref_dis(const tdb_t *D, int p, int q)
{
    double s = 0;
    for (int j = -2; j <= 1; j++)
        s += sq(D->V[clampi(p + j + 1, D->first[p], D->end[p])],
                D->V[clampi(q + j, D->first[q], D->end[q])], DV);
    return s / (2.0 * 2 * NL);
}

/* ---- cases ------------------------------------------------------------------------------ */

static void reproduces_sentence_at(int delta, int checks)
{
    lipreg_t *r = make(&g_db, 20, checks, 0, LIPREG_FUSED);
    CHECK(r);
    int s0 = g_db.first[100], len = g_db.end[100] - s0; /* the sentence holding frame 100 */
    float(*a)[DA] = &g_db.A[s0];
    int n = 0;
    for (int t = 0; t < len; t += delta, n++) {
        lipreg_frame_t in = frame_at(a, t, g_db.V[s0 + t], 0.0f, 0.9f, delta);
        lipreg_out_t out;
        char err[256];
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        if (out.k != (uint64_t)(s0 + t))
            printf("  delta %d frame %d: k %llu, want %d (d %g)\n", delta, t,
                   (unsigned long long)out.k, s0 + t, out.d);
        CHECK(out.k == (uint64_t)(s0 + t));
        CHECK(out.source == 0);
        for (int e = 0; e < NE; e++)
            CHECK_NEAR(out.w[e], g_db.W[s0 + t][e], 0);
        CHECK_NEAR(out.d, 0, 1e-6);
    }
    CHECK(n >= 10);
    CHECK_NEAR(lipreg_energy(r), 0, 1e-5);
    lipreg_free(r);
}

static void reproduces_sentence_100hz(void) { reproduces_sentence_at(1, 0); }
static void reproduces_sentence_100hz_kdtree(void) { reproduces_sentence_at(1, 128); }
static void reproduces_sentence_video_rate(void) { reproduces_sentence_at(3, 0); }
static void reproduces_sentence_delta_over_2f(void) { reproduces_sentence_at(5, 0); }

static void neutral_fallback(void)
{
    lipreg_t *r = make(&g_db, 20, 0, 0, LIPREG_FUSED);
    CHECK(r);
    lipreg_out_t out;
    char err[256];
    /* silence (0.9 > 0.4) and c^v 0.3 < 0.5: the neutral sequence, source 1, w = 0 */
    lipreg_frame_t in = frame_at(g_db.A, 5, g_db.V[5], 0.9f, 0.3f, 1);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 1 && out.k == LIPREG_NEUTRAL && out.n_cand == 1);
    CHECK(out.c_audio == 0);
    for (int e = 0; e < NE; e++)
        CHECK(out.w[e] == 0);
    /* the next frame after a neutral one is regressed again (dis against v(0) = base) */
    in = frame_at(g_db.A, 6, g_db.V[6], 0.1f, 0.9f, 1);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 0 && out.n_cand > 1 && out.k != LIPREG_NEUTRAL);
    /* silence with good c^v 0.6: regression, not the fallback */
    in = frame_at(g_db.A, 7, g_db.V[7], 0.9f, 0.6f, 1);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 0 && out.n_cand > 1);
    /* speech with no visual confidence: regression */
    in = frame_at(g_db.A, 8, g_db.V[8], 0.2f, 0.0f, 1);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 0);
    /* silence exactly at the threshold is still speech (c^a = 0 only above 0.4) */
    in = frame_at(g_db.A, 9, g_db.V[9], 0.4f, 0.1f, 1);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 0 && out.c_audio == 1);
    lipreg_free(r);
}

static void beta_formula(void)
{
    CHECK_NEAR(lipreg_beta(2.7f, 1, 0.8f), 2.7 * exp(-1 / 0.8), 1e-5);
    CHECK_NEAR(lipreg_beta(2.7f, 0, 0.8f), 2.7, 1e-6);
    CHECK_NEAR(lipreg_beta(2.7f, 1, 0), 0, 0);
    CHECK_NEAR(lipreg_beta(1.5f, 1, 0.25f), 1.5 * exp(-4.0), 1e-6);
    /* and as the regression uses it: c^a from the silence element, c^v from the input */
    lipreg_t *r = make(&g_db, 20, 0, 0, LIPREG_FUSED);
    CHECK(r);
    struct { float sil, cv; double beta; } cases[] = {
        {0.1f, 0.9f, 2.7 * exp(-1 / 0.9)},
        {0.1f, 0.5f, 2.7 * exp(-2.0)},
        {0.8f, 0.7f, 2.7},
        {0.1f, 0.0f, 0.0},
    };
    for (int i = 0; i < 4; i++) {
        lipreg_frame_t in = frame_at(g_db.A, 20 + i, g_db.V[20 + i], cases[i].sil, cases[i].cv,
                                     1);
        lipreg_out_t out;
        char err[256];
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK_NEAR(out.beta, cases[i].beta, 1e-5);
    }
    lipreg_free(r);
    /* beta_power P (an avface addition): beta = S exp(-c^a / (c^v)^P); P = 1 is the above */
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK_NEAR(o.beta_power, 1, 0);
    o.K = 20, o.checks = 0, o.beta_power = 2, o.beta_scale = 3.3f;
    char err[256];
    r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    struct { float sil, cv; double beta; } pcases[] = {
        {0.1f, 0.85f, 3.3 * exp(-1 / (0.85 * 0.85))},
        {0.1f, 0.6f, 3.3 * exp(-1 / 0.36)},
        {0.8f, 0.6f, 3.3},
        {0.1f, 0.0f, 0.0},
    };
    for (int i = 0; i < 4; i++) {
        lipreg_frame_t in = frame_at(g_db.A, 30 + i, g_db.V[30 + i], pcases[i].sil,
                                     pcases[i].cv, 1);
        lipreg_out_t out;
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK_NEAR(out.beta, pcases[i].beta, 1e-5);
    }
    lipreg_free(r);
    o.beta_power = 0;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "beta power"));
}

/* A noisy rendition of the sentence holding frame 100: a and v perturbed. */
static float noisy_a[200][DA], noisy_v[200][DV], other_a[200][DA], other_v[200][DV];
static int noisy_s0, noisy_len;

static void make_noisy(void)
{
    noisy_s0 = g_db.first[100];
    noisy_len = g_db.end[100] - noisy_s0;
    for (int t = 0; t < noisy_len; t++) {
        for (int c = 0; c < DA; c++) {
            noisy_a[t][c] = g_db.A[noisy_s0 + t][c] + (float)(0.25 * gauss());
            other_a[t][c] = (float)ur();
        }
        for (int i = 0; i < DV; i++) {
            noisy_v[t][i] = g_db.V[noisy_s0 + t][i] + (float)(0.3 * gauss());
            other_v[t][i] = (float)(3 * gauss());
        }
    }
}

static void run_seq(lipreg_t *r, float (*a)[DA], float (*v)[DV], float sil, int n, uint64_t *k)
{
    char err[256];
    for (int t = 0; t < n; t++) {
        lipreg_frame_t in = frame_at(a, t, v[t], sil, 0.8f, 1);
        lipreg_out_t out;
        if (lipreg_push(r, &in, &out, err, sizeof err))
            printf("  push: %s\n", err);
        k[t] = out.k;
    }
}

/* Whether a regression of `mode` (K 20) picks the same database frames for two inputs (a1, v1,
 * silence element sil1) and (a2, v2, sil2), each run from a reset state. */
static int same_choices(int mode, float (*a1)[DA], float (*v1)[DV], float sil1, float (*a2)[DA],
                        float (*v2)[DV], float sil2)
{
    uint64_t k1[200], k2[200];
    lipreg_t *r = make(&g_db, 20, 0, 0, mode);
    if (!r)
        return -1; /* the callers' CHECKs fail: neither 0 nor 1 */
    run_seq(r, a1, v1, sil1, noisy_len, k1);
    lipreg_reset(r);
    run_seq(r, a2, v2, sil2, noisy_len, k2);
    lipreg_free(r);
    return memcmp(k1, k2, sizeof(uint64_t) * noisy_len) == 0;
}

static void audio_only_ignores_v(void)
{
    CHECK(same_choices(LIPREG_AUDIO_ONLY, noisy_a, noisy_v, 0.1f, noisy_a, other_v, 0.1f) == 1);
    /* the fused regression does see the change (the test can tell v matters) */
    CHECK(same_choices(LIPREG_FUSED, noisy_a, noisy_v, 0.1f, noisy_a, other_v, 0.1f) == 0);
}

static void visual_knn_ignores_a(void)
{
    CHECK(same_choices(LIPREG_VISUAL_KNN, noisy_a, noisy_v, 0.1f, other_a, noisy_v, 0.9f) == 1);
    CHECK(same_choices(LIPREG_FUSED, noisy_a, noisy_v, 0.1f, other_a, noisy_v, 0.1f) == 0);
}

/* Greedy with every database frame a candidate (K = N, exact search) against Eq. 3 minimised
 * over all frames by brute force. */
static void greedy_equals_bruteforce_eq3(void)
{
    const tdb_t *D = &g_tiny;
    lipreg_t *r = make(D, D->N, 0, 0, LIPREG_FUSED);
    CHECK(r);
    float a[40][DA], v[40][DV];
    int n = 30;
    for (int t = 0; t < n; t++) {
        int src = (t * 7 / 3) % D->N;
        for (int c = 0; c < DA; c++)
            a[t][c] = D->A[src][c] + (float)(0.3 * gauss());
        for (int i = 0; i < DV; i++)
            v[t][i] = D->V[src][i] + (float)(0.5 * gauss());
    }
    double beta = 2.7 * exp(-1 / 0.8), E = 0;
    int p = -1, changed = 0;
    for (int t = 0; t < n; t++) {
        lipreg_frame_t in = frame_at(a, t, v[t], 0.1f, 0.8f, 1);
        lipreg_out_t out;
        char err[256];
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.n_cand == D->N);
        int best = -1;
        double bestD = DBL_MAX;
        for (int q = 0; q < D->N; q++) {
            double Dq = t == 0 ? ref_d(D, a, t, v[t], beta, q)
                               : ref_d(D, a, t - 1, v[t - 1], beta, p) +
                                     ref_d(D, a, t, v[t], beta, q) + 5.0 * ref_dis(D, p, q);
            if (Dq < bestD)
                bestD = Dq, best = q;
        }
        if (out.k != (uint64_t)best)
            printf("  frame %d: k %llu, brute force %d\n", t, (unsigned long long)out.k, best);
        CHECK(out.k == (uint64_t)best);
        CHECK_NEAR(out.D, bestD, 1e-4 * (1 + bestD));
        int nearest = 0; /* the frame of minimum Eq. 1 alone: smoothness must change some */
        for (int q = 1; q < D->N; q++)
            if (ref_d(D, a, t, v[t], beta, q) < ref_d(D, a, t, v[t], beta, nearest))
                nearest = q;
        changed += nearest != best;
        if (t)
            E += bestD;
        p = best;
    }
    CHECK(changed > 0);
    CHECK_NEAR(lipreg_energy(r), E, 1e-4 * E);
    lipreg_free(r);
}

/* DP on a tiny instance against every path (N^T of them), and DP <= greedy. */
static void dp_is_optimal_and_beats_greedy(void)
{
    const tdb_t *D = &g_tiny;
    enum { T = 4 };
    float a[T][DA], v[T][DV];
    for (int t = 0; t < T; t++) {
        for (int c = 0; c < DA; c++)
            a[t][c] = (float)ur();
        for (int i = 0; i < DV; i++)
            v[t][i] = D->V[(t * 5) % D->N][i] + (float)gauss();
    }
    double beta = 2.7 * exp(-1 / 0.8), d[T][64];
    for (int t = 0; t < T; t++)
        for (int k = 0; k < D->N; k++)
            d[t][k] = ref_d(D, a, t, v[t], beta, k);
    double best = DBL_MAX;
    int path[T];
    for (long code = 0; code < (long)pow(D->N, T); code++) {
        long c = code;
        for (int t = 0; t < T; t++)
            path[t] = (int)(c % D->N), c /= D->N;
        double E = 0;
        for (int t = 1; t < T && E < best; t++)
            E += d[t - 1][path[t - 1]] + d[t][path[t]] + 5.0 * ref_dis(D, path[t - 1], path[t]);
        if (E < best)
            best = E;
    }
    lipreg_t *dp = make(D, D->N, 0, 0, LIPREG_FUSED), *gr = make(D, D->N, 0, 0, LIPREG_FUSED);
    CHECK(dp && gr);
    char err[256];
    for (int t = 0; t < T; t++) {
        lipreg_frame_t in = frame_at(a, t, v[t], 0.1f, 0.8f, 1);
        lipreg_out_t out;
        CHECK(lipreg_dp_push(dp, &in, err, sizeof err) == 0);
        CHECK(lipreg_push(gr, &in, &out, err, sizeof err) == 0);
    }
    CHECK(lipreg_dp_solve(dp, err, sizeof err) == 0);
    CHECK(lipreg_dp_frames(dp) == T);
    double Edp = lipreg_energy(dp), Egr = lipreg_energy(gr);
    CHECK_NEAR(Edp, best, 1e-4 * best);
    CHECK(Edp <= Egr + 1e-6 * Egr);
    /* the DP path's own Eq. 3 sum is its energy */
    double E = 0;
    lipreg_out_t o1, o0;
    for (int t = 1; t < T; t++) {
        lipreg_dp_result(dp, t - 1, &o0);
        lipreg_dp_result(dp, t, &o1);
        E += d[t - 1][o0.k] + d[t][o1.k] + 5.0 * ref_dis(D, (int)o0.k, (int)o1.k);
    }
    CHECK_NEAR(E, Edp, 1e-4 * Edp);
    lipreg_free(dp);
    lipreg_free(gr);

    /* a longer noisy sentence on the larger database, KD-tree candidates, video rate */
    dp = make(&g_db, 20, 128, 0, LIPREG_FUSED), gr = make(&g_db, 20, 128, 0, LIPREG_FUSED);
    CHECK(dp && gr);
    for (int t = 0; t < noisy_len; t += 3) {
        lipreg_frame_t in = frame_at(noisy_a, t, noisy_v[t], 0.1f, 0.6f, 3);
        lipreg_out_t out;
        CHECK(lipreg_dp_push(dp, &in, err, sizeof err) == 0);
        CHECK(lipreg_push(gr, &in, &out, err, sizeof err) == 0);
    }
    CHECK(lipreg_dp_solve(dp, err, sizeof err) == 0);
    Edp = lipreg_energy(dp), Egr = lipreg_energy(gr);
    CHECK(Edp > 0);
    CHECK(Edp <= Egr + 1e-6 * Egr);
    CHECK(lipreg_energy_frames(dp) == lipreg_energy_frames(gr));
    lipreg_free(dp);
    lipreg_free(gr);
}

/* Frame X matches a exactly but v badly, Y v exactly but a badly, Z both a little: with K = 1
 * the trees give X and Y, the full search Z, the true minimum of Eq. 1. */
static void full_search_finds_eq1_minimum(void)
{
    tdb_t *D = calloc(1, sizeof *D);
    CHECK(D);
    int len[1] = {24};
    if (build(D, 1, len)) {
        free(D);
        CHECK(0);
    }
    /* the query: frame 12's history and lips, moved off every frame */
    float a[13][DA], v[DV];
    for (int t = 0; t <= 12; t++)
        for (int c = 0; c < DA; c++)
            a[t][c] = D->A[t][c] + 0.05f * (float)gauss();
    for (int i = 0; i < DV; i++)
        v[i] = D->V[12][i] + 0.05f * (float)gauss();
    double beta = 2.7 * exp(-1 / 1.0);
    int best = 0;
    for (int k = 1; k < D->N; k++)
        if (ref_d(D, a, 12, v, beta, k) < ref_d(D, a, 12, v, beta, best))
            best = k;
    lipreg_t *full = make(D, 1, 0, 1, LIPREG_FUSED);
    CHECK(full);
    lipreg_frame_t in = frame_at(a, 12, v, 0.0f, 1.0f, 1);
    lipreg_out_t out;
    char err[256];
    CHECK(lipreg_push(full, &in, &out, err, sizeof err) == 0);
    CHECK(out.n_cand == 2);
    CHECK(out.k == (uint64_t)best);
    CHECK_NEAR(out.d, ref_d(D, a, 12, v, beta, best), 1e-5);
    lipreg_free(full);
    avdb_free(D->db);
    free(D);
}

static void full_search_beats_the_two_trees(void)
{
    /* one sentence built by hand: X = a-neighbour with far lips, Y = v-neighbour with far a,
     * Z = near in both; all frames far apart otherwise */
    char err[256];
    const char *names[NE] = {"a", "b", "c", "d", "e"};
    avdb_builder_t *b = avdb_builder_new(DA, DV, NE, names, err, sizeof err);
    CHECK(b);
    float q_a[DA] = {1, 0, 0, 0, 0, 0}, q_v[DV] = {0};
    float w[NE] = {0};
    float rows_a[4][DA] = {{1, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 1}, {0.8f, 0.2f, 0, 0, 0, 0},
                           {0, 0, 0, 1, 0, 0}};
    float rows_v[4][DV];
    for (int r = 0; r < 4; r++)
        for (int i = 0; i < DV; i++)
            rows_v[r][i] = r == 0 ? 3.0f : r == 1 ? 0.0f : r == 2 ? 0.25f : -5.0f;
    for (int r = 0; r < 4; r++) {
        CHECK(avdb_builder_sentence(b, names[r], err, sizeof err) == 0); /* one frame each */
        CHECK(avdb_builder_add(b, 0, rows_a[r], 0, rows_v[r], w, err, sizeof err) == 0);
    }
    char path[128];
    snprintf(path, sizeof path, "/tmp/test_lipreg_%d_x.avdb", (int)getpid());
    CHECK(avdb_builder_write(b, path, 1, err, sizeof err) == 0);
    avdb_builder_free(b);
    avdb_t *db;
    CHECK(avdb_load(path, &db, err, sizeof err) == 0);
    unlink(path);
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    o.K = 1, o.checks = 0;
    lipreg_t *trees = lipreg_new(db, base, &o, err, sizeof err);
    o.full_search = 1;
    lipreg_t *full = lipreg_new(db, base, &o, err, sizeof err);
    CHECK(trees && full);
    /* beta = 2.7 e^-1 ~ 0.993: X: 0 + 3*0.993*9*12; Y: 3*2 + 0; Z: 3*0.08 + 0.993*12*0.0625 */
    lipreg_frame_t in = {{q_a}, 0.0f, q_v, 1.0f, 1};
    lipreg_out_t out;
    CHECK(lipreg_push(trees, &in, &out, err, sizeof err) == 0);
    CHECK(out.k == 1 && out.n_cand == 2); /* Y, the better of X and Y */
    CHECK(lipreg_push(full, &in, &out, err, sizeof err) == 0);
    CHECK(out.k == 2);
    CHECK_NEAR(out.d, 3 * 0.08 + 2.7 * exp(-1.0) * DV * 0.0625, 1e-4);
    lipreg_free(trees);
    lipreg_free(full);
    avdb_free(db);
}

/* smooth_ms: the output is y_t = k y_{t-1} + (1 - k) w_t, k = exp(-10 delta / smooth_ms), on
 * top of an unchanged path (the sentence is still reproduced frame by frame, energy 0); a
 * segment's first output is the chosen w itself, also after a reset. */
static void smoothing_is_causal_exponential(void)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK(o.smooth_ms == 0 && o.average == 1);
    o.checks = 0, o.smooth_ms = 30.0f;
    char err[256];
    lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    int s0 = g_db.first[100], len = g_db.end[100] - s0;
    for (int delta = 1; delta <= 3; delta += 2) {
        double k = exp(-10.0 * delta / 30.0), y[NE];
        int n = 0;
        for (int t = 0; t < len; t += delta, n++) {
            lipreg_frame_t in = frame_at(&g_db.A[s0], t, g_db.V[s0 + t], 0.0f, 0.9f, delta);
            lipreg_out_t out;
            CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
            CHECK(out.k == (uint64_t)(s0 + t));
            for (int e = 0; e < NE; e++) {
                y[e] = n == 0 ? g_db.W[s0 + t][e] : k * y[e] + (1 - k) * g_db.W[s0 + t][e];
                CHECK_NEAR(out.w[e], y[e], 1e-5);
            }
            /* the trajectory moves: smoothing must differ from the raw w somewhere */
            if (n == 5)
                CHECK(fabs(out.w[0] - g_db.W[s0 + t][0]) > 1e-4);
        }
        CHECK_NEAR(lipreg_energy(r), 0, 1e-5);
        lipreg_reset(r);
    }
    lipreg_free(r);
    lipreg_opts_default(&o);
    o.smooth_ms = -1;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "smoothing"));
    o.smooth_ms = NAN;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
}

/* silence_relax_ms: a neutral choice decays the previous output by exp(-10 delta / tau)
 * (delta 3: video rate) instead of jumping to 0; speech frames are the chosen w as before; a
 * reset forgets the previous output (a segment starting in silence is 0). A frame with neither
 * PSPP nor lips is neutral whatever cv_threshold. */
static void silence_relax_decays(void)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK(o.silence_relax_ms == 0);
    o.checks = 0, o.silence_relax_ms = 80.0f;
    char err[256];
    lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    int s0 = g_db.first[100];
    lipreg_out_t out;
    float y[NE];
    for (int t = 0; t < 10; t += 3) {
        lipreg_frame_t in = frame_at(&g_db.A[s0], t, g_db.V[s0 + t], 0.0f, 0.9f, 3);
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.source == 0);
        for (int e = 0; e < NE; e++)
            CHECK_NEAR(out.w[e], g_db.W[s0 + t][e], 1e-6);
        memcpy(y, out.w, sizeof y);
    }
    double k = exp(-10.0 * 3 / 80.0), mx = 0;
    for (int n = 0; n < 4; n++) {
        lipreg_frame_t in = frame_at(&g_db.A[s0], 12 + 3 * n, g_db.V[s0], 0.9f, 0.2f, 3);
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.source == 1 && out.k == LIPREG_NEUTRAL);
        for (int e = 0; e < NE; e++) {
            y[e] = (float)(k * y[e]);
            CHECK_NEAR(out.w[e], y[e], 1e-6);
            mx = fmax(mx, fabs(y[e]));
        }
    }
    CHECK(mx > 1e-3); /* the decay did not reach 0: the check above tested something */
    lipreg_reset(r);
    lipreg_frame_t in = frame_at(&g_db.A[s0], 3, g_db.V[s0], 0.9f, 0.2f, 3);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    for (int e = 0; e < NE; e++)
        CHECK(out.w[e] == 0);
    lipreg_free(r);
    lipreg_opts_default(&o);
    o.checks = 0, o.cv_threshold = 0;
    r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    in = (lipreg_frame_t){.silence = 1.0f, .delta = 1};
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 1);
    lipreg_free(r);
    lipreg_opts_default(&o);
    o.silence_relax_ms = -1;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "relaxation"));
}

/* Three speech frames of sentence s0 at 30 Hz (clear lips): the regression's choice each
 * time; ws = the last output (the mouth a pause relaxes from). */
static void speak(lipreg_t *r, int s0, float ws[NE])
{
    char err[256];
    lipreg_out_t out;
    for (int t = 0; t < 9; t += 3) {
        lipreg_frame_t in = frame_at(&g_db.A[s0], t, g_db.V[s0 + t], 0.0f, 0.9f, 3);
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.source == 0);
        memcpy(ws, out.w, sizeof(float) * NE);
    }
}

/* silence_relax_damped: after speech, a neutral choice gives w_s (1 + L/tau) exp(-L/tau), L
 * the time since the last speech output w_s (not the previous output: the shape is not
 * first order), so the output first holds near w_s and then falls below the first-order
 * exp(-L/tau); speech again takes the chosen w at once. Values written from the formula. */
static void silence_relax_damped_shape(void)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK(o.silence_relax_damped == 0);
    o.checks = 0, o.silence_relax_ms = 100.0f, o.silence_relax_damped = 1;
    char err[256];
    lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    int s0 = g_db.first[100];
    lipreg_out_t out;
    float ws[NE];
    speak(r, s0, ws);
    double mx = 0;
    for (int e = 0; e < NE; e++)
        mx = fmax(mx, fabs(ws[e]));
    CHECK(mx > 1e-2); /* a speech mouth to relax from */
    for (int n = 1; n <= 12; n++) {
        lipreg_frame_t in = frame_at(&g_db.A[s0], 9 + 3 * n, g_db.V[s0], 0.9f, 0.2f, 3);
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.source == 1);
        double L = 30.0 * n / 100.0, g = (1 + L) * exp(-L);
        for (int e = 0; e < NE; e++)
            CHECK_NEAR(out.w[e], g * ws[e], 1e-6);
        if (n == 1) /* held: above the first-order decay at 30 ms */
            CHECK(g > exp(-L) + 0.03);
    }
    /* speech again: the chosen w, and the next pause relaxes from that one */
    lipreg_frame_t in = frame_at(&g_db.A[s0], 3, g_db.V[s0 + 3], 0.0f, 0.9f, 3);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    CHECK(out.source == 0);
    memcpy(ws, out.w, sizeof ws);
    in = frame_at(&g_db.A[s0], 6, g_db.V[s0], 0.9f, 0.2f, 3);
    CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
    double g = (1 + 0.3) * exp(-0.3);
    for (int e = 0; e < NE; e++)
        CHECK_NEAR(out.w[e], g * ws[e], 1e-6);
    lipreg_free(r);
}

/* pause_mean's curve, recomputed here from the test database's rows: m(L) = the mean w of
 * the silent frames (silence > 0.4) L frames into their run, a run starting after a speech
 * frame or where the 10 ms clock breaks (each sentence restarts at t = 0); rows stop where
 * fewer pauses than the youngest age's count reach (fewer than 20 pauses here). */
static void pause_curve_is_the_mean_by_age(void)
{
    static double sum[512][NE];
    static int cnt[512];
    memset(sum, 0, sizeof sum), memset(cnt, 0, sizeof cnt);
    int L = -1, runs_longer_than_2 = 0;
    for (int i = 0; i < g_db.N; i++) {
        if (!(g_db.sil[i] > 0.4f)) {
            L = -1;
            continue;
        }
        L = (i == g_db.first[i] || L < 0) ? 0 : L + 1;
        runs_longer_than_2 += L == 2;
        for (int e = 0; e < NE; e++)
            sum[L][e] += g_db.W[i][e];
        cnt[L]++;
    }
    CHECK(cnt[0] > 3 && cnt[0] < 20 && runs_longer_than_2 > 0); /* the rule for few pauses */
    int len = 0;
    while (cnt[len] >= 1)
        len++;
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    o.checks = 0, o.pause_mean = 1;
    char err[256];
    lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    const float *m = NULL;
    int n = 0;
    CHECK(lipreg_pause_curve(r, &m, &n) == 0);
    CHECK(n == len);
    for (int l = 0; l < n && l < len; l++)
        for (int e = 0; e < NE; e++)
            CHECK_NEAR(m[l * NE + e], sum[l][e] / cnt[l], 1e-5);
    lipreg_free(r);
    /* off: no curve; a threshold no frame passes: refused */
    lipreg_opts_default(&o);
    o.checks = 0;
    r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r && lipreg_pause_curve(r, &m, &n) == LIPREG_EARG);
    lipreg_free(r);
    o.pause_mean = 1, o.silence_threshold = 1.0f;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "no silent frame"));
}


/* v_trust_ms (issue 9, session 9): with every database frame among a_t's neighbours (exact
 * scan, K >= N) v^a is the database's mean v and S its mean spread, so the running means are
 * known here: S = that spread, O = the plain mean (tau huge) of ||v_t - mean||^2 over the
 * speech frames with c^v >= v_trust_cv (a silent frame and a low-c^v frame do not count).
 * beta = the paper's x f, f = min(1, S / O) from the frame after 10 are in, 1 before (with
 * v_trust_mix c^v + (1 - c^v) f); lips offset from the database lower it; off,
 * lipreg_v_trust says so and beta is the paper's. */
static void v_trust_run(int mix, float lz);
static void v_trust_weighs_beta(void)
{
    v_trust_run(0, 1.0f);
    v_trust_run(1, 1.0f);
    /* v_z_weight: S and O with each vertex's dz^2 weighted (0: x and y alone) */
    v_trust_run(0, 0.0f);
    v_trust_run(0, 0.25f);
}

/* weight of component i of a lip vector under v_z_weight lz (x, y, z per vertex) */
static double vz_wt(int i, float lz)
{
    return i % 3 == 2 ? lz : 1.0;
}

/* mix: v_trust_mix, beta = the paper's x (c^v + (1 - c^v) f); lz: v_z_weight */
static void v_trust_run(int mix, float lz)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK(o.v_trust_ms == 0 && o.v_trust_cv == 0.3f && o.v_trust_scale == 1.0f);
    CHECK(o.v_trust_mix == 0);
    o.checks = 0, o.K = LIPREG_MAX_K, o.v_trust_ms = 1e9f, o.v_trust_mix = mix;
    o.v_z_weight = lz;
    char err[256];
    lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r);
    double mean[DV] = {0}, S = 0, Osum = 0;
    for (int k = 0; k < g_db.N; k++)
        for (int i = 0; i < DV; i++)
            mean[i] += g_db.V[k][i] / g_db.N;
    for (int k = 0; k < g_db.N; k++)
        for (int i = 0; i < DV; i++)
            S += vz_wt(i, lz) * (g_db.V[k][i] - mean[i]) * (g_db.V[k][i] - mean[i]) / g_db.N;
    int s0 = g_db.first[100], n = 0;
    double S1, O1;
    uint64_t nf = 99;
    float fac = 0;
    for (int t = 0; t < 30; t++) {
        float v[DV];
        for (int i = 0; i < DV; i++) /* depth offset more than x and y: lz must change O */
            v[i] = g_db.V[s0 + t][i] + (i % 3 == 2 ? 3.0f : 1.5f);
        float sil = t == 4 ? 1.0f : 0.0f, cv = t == 7 ? 0.2f : 0.9f;
        lipreg_frame_t in = frame_at(&g_db.A[s0], t, v, sil, cv, 1);
        lipreg_out_t out;
        double f = n >= 10 ? fmin(1.0, S / (Osum / n)) : 1.0;
        if (mix)
            f = cv + (1 - cv) * f;
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK_NEAR(out.beta, lipreg_beta(2.7f, sil > 0.4f ? 0 : 1, cv) * f, 1e-4);
        if (sil == 0 && cv >= 0.3f) {
            double O = 0;
            for (int i = 0; i < DV; i++)
                O += vz_wt(i, lz) * (v[i] - mean[i]) * (v[i] - mean[i]);
            Osum += O, n++;
        }
    }
    CHECK(lipreg_v_trust(r, &S1, &O1, &nf, &fac) == 0);
    CHECK(nf == 28);
    CHECK_NEAR(S1 / S, 1, 1e-3);
    CHECK_NEAR(O1 / (Osum / n), 1, 1e-3);
    CHECK_NEAR(fac, fmin(1.0, S / (Osum / n)), 1e-4);
    CHECK(fac < 0.8f); /* the offset lips weigh less: the checks above saw the factor work */
    /* a reset keeps the means (one speaker, one camera) */
    lipreg_reset(r);
    CHECK(lipreg_v_trust(r, &S1, &O1, &nf, &fac) == 0 && nf == 28);
    lipreg_free(r);
    if (mix || lz != 1.0f)
        return;
    lipreg_opts_default(&o);
    o.checks = 0;
    r = lipreg_new(g_db.db, base, &o, err, sizeof err);
    CHECK(r && lipreg_v_trust(r, &S1, &O1, &nf, &fac) == LIPREG_EARG);
    lipreg_free(r);
    o.v_trust_ms = -1;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err) && strstr(err, "v trust"));
    o.v_trust_ms = 100, o.v_trust_cv = 1.5f;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    o.v_trust_cv = 0.3f, o.v_trust_scale = 0;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
}

/* pause_mean output: a neutral choice L frames into a pause gives m(L), and with the damped
 * relaxation m(L) + g (w_s - m(0)), g = (1 + T/tau) exp(-T/tau), T the time since the last
 * speech output w_s; pauses older than the curve hold its last row; speech takes the chosen
 * w at once. Values from the formula and the curve the regressor reports. */
static void pause_mean_output(void)
{
    for (int damped = 0; damped <= 1; damped++) {
        lipreg_opts_t o;
        lipreg_opts_default(&o);
        o.checks = 0, o.pause_mean = 1;
        if (damped)
            o.silence_relax_ms = 100.0f, o.silence_relax_damped = 1;
        char err[256];
        lipreg_t *r = lipreg_new(g_db.db, base, &o, err, sizeof err);
        CHECK(r);
        const float *m;
        int n;
        CHECK(lipreg_pause_curve(r, &m, &n) == 0 && n >= 2);
        int s0 = g_db.first[100];
        lipreg_out_t out;
        float ws[NE];
        speak(r, s0, ws);
        double far = 0;
        for (int k = 0; k < 40; k++) {
            lipreg_frame_t in = frame_at(&g_db.A[s0], 9 + 3 * k, g_db.V[s0], 0.9f, 0.2f, 3);
            CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
            CHECK(out.source == 1);
            int L = 3 * k < n - 1 ? 3 * k : n - 1;
            double T = 30.0 * (k + 1) / 100.0, g = damped ? (1 + T) * exp(-T) : 0;
            for (int e = 0; e < NE; e++) {
                double want = m[L * NE + e] + g * (ws[e] - m[e]);
                CHECK_NEAR(out.w[e], want, 1e-5);
                far = fmax(far, fabs(want));
            }
        }
        CHECK(far > 1e-2); /* not the neutral w = 0 */
        lipreg_frame_t in = frame_at(&g_db.A[s0], 3, g_db.V[s0 + 3], 0.0f, 0.9f, 3);
        CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
        CHECK(out.source == 0);
        CHECK(memcmp(out.w, avdb_w(g_db.db, out.k), sizeof(float) * NE) == 0);
        lipreg_free(r);
    }
}

/* v_z_weight (lambda_z, session 11): where tracked lips meet the database's, each vertex's dz^2
 * counts lambda_z times. One-frame sentences with the same a: X = the query's lips with every
 * z + 1 (4 vertices: 4 dz^2), Y = x + 0.6 (1.44), U = y + 0.7 (1.96), far = everything + 5.
 * lambda 1 (the paper): Y nearest; lambda 0 and 0.25: X (4 x 0.25 = 1 < 1.44); a weight put
 * on x or y instead of z would pick Y or U. Checked for the v-tree's K = 1 nearest (visual
 * KNN: its candidate alone; with the weighted tree and with the exact scan), Eq. 1's d of the
 * choice (beta lambda-weighted distance) and the full search's exact Eq. 1 minimum. */
static void v_z_weight_ignores_depth(void)
{
    char err[256];
    const char *names[NE] = {"a", "b", "c", "d", "e"};
    avdb_builder_t *b = avdb_builder_new(DA, DV, NE, names, err, sizeof err);
    CHECK(b);
    float q_a[DA] = {1, 0, 0, 0, 0, 0}, q_v[DV], w[NE] = {0}, rows_v[4][DV];
    for (int i = 0; i < DV; i++)
        q_v[i] = base[i];
    for (int r = 0; r < 4; r++)
        for (int i = 0; i < DV; i++)
            rows_v[r][i] = q_v[i] + (r == 0 ? (i % 3 == 2 ? 1.0f : 0.0f)
                                     : r == 1 ? (i % 3 == 0 ? 0.6f : 0.0f)
                                     : r == 2 ? (i % 3 == 1 ? 0.7f : 0.0f)
                                              : 5.0f);
    for (int r = 0; r < 4; r++) {
        CHECK(avdb_builder_sentence(b, names[r], err, sizeof err) == 0);
        CHECK(avdb_builder_add(b, 0, q_a, 0, rows_v[r], w, err, sizeof err) == 0);
    }
    char path[128];
    snprintf(path, sizeof path, "/tmp/test_lipreg_%d_vz.avdb", (int)getpid());
    CHECK(avdb_builder_write(b, path, 1, err, sizeof err) == 0);
    avdb_builder_free(b);
    avdb_t *db;
    CHECK(avdb_load(path, &db, err, sizeof err) == 0);
    unlink(path);
    const float lz[3] = {1.0f, 0.0f, 0.25f};
    const uint64_t want[3] = {1, 0, 0};
    const double dist[3] = {4 * 0.36, 0.0, 0.25 * 4};
    for (int l = 0; l < 3; l++)
        for (int pass = 0; pass < 3; pass++) { /* tree, exact scan, full search (fused) */
            lipreg_opts_t o;
            lipreg_opts_default(&o);
            CHECK(o.v_z_weight == 1.0f);
            o.K = 1, o.v_z_weight = lz[l];
            o.checks = pass == 1 ? 0 : 128;
            o.full_search = pass == 2;
            o.mode = pass == 2 ? LIPREG_FUSED : LIPREG_VISUAL_KNN;
            lipreg_t *r = lipreg_new(db, base, &o, err, sizeof err);
            CHECK(r);
            if (!r)
                continue;
            lipreg_frame_t in = {{q_a, q_a, q_a}, 0.0f, q_v, 1.0f, 1};
            lipreg_out_t out;
            CHECK(lipreg_push(r, &in, &out, err, sizeof err) == 0);
            if (out.k != want[l])
                printf("  lambda_z %g pass %d: chose %llu, want %llu\n", (double)lz[l], pass,
                       (unsigned long long)out.k, (unsigned long long)want[l]);
            CHECK(out.k == want[l]);
            /* visual KNN: c^a counts as 0, beta = 2.7; fused: c^a = c^v = 1 and the a term 0 */
            double beta = pass == 2 ? 2.7 * exp(-1.0) : 2.7;
            CHECK_NEAR(out.d, beta * dist[l], 1e-4);
            lipreg_free(r);
        }
    /* the weighted index itself: weights checked, the exact scan's distances weighted */
    float wt[DV];
    for (int i = 0; i < DV; i++)
        wt[i] = i % 3 == 2 ? 0.25f : 1.0f;
    avdb_vindex_t *x = avdb_vindex_new(db, wt, 1, err, sizeof err);
    CHECK(x);
    uint64_t idx[4];
    float d2[4];
    CHECK(avdb_vindex_knn(x, q_v, 4, 1, idx, d2, err, sizeof err) == 4);
    CHECK(idx[0] == 0 && idx[1] == 1 && idx[2] == 2 && idx[3] == 3);
    CHECK_NEAR(d2[0], 1.0, 1e-5);
    CHECK_NEAR(d2[1], 1.44, 1e-5);
    CHECK_NEAR(d2[3], 4 * (25 + 25 + 0.25 * 25), 1e-3);
    CHECK(avdb_vindex_knn(x, q_v, 2, 0, idx, d2, err, sizeof err) == 2);
    CHECK(idx[0] == 0 && idx[1] == 1);
    avdb_vindex_free(x);
    wt[2] = -1;
    CHECK(!avdb_vindex_new(db, wt, 0, err, sizeof err) && strstr(err, "weight 2"));
    for (int i = 0; i < DV; i++)
        wt[i] = 0;
    CHECK(!avdb_vindex_new(db, wt, 0, err, sizeof err) && strstr(err, "every"));
    avdb_free(db);
}

static void blend_baseline(void)
{
    float wa[3] = {1, 0, 0.5f}, wv[3] = {0, 1, 0.5f}, out[3];
    CHECK(lipreg_blend(1, wa, 0.25f, wv, 3, out) == 0);
    CHECK_NEAR(out[0], 0.8, 1e-6);
    CHECK_NEAR(out[1], 0.2, 1e-6);
    CHECK_NEAR(out[2], 0.5, 1e-6);
    CHECK(lipreg_blend(0, wa, 0, wv, 3, out) == 1);
    CHECK(out[0] == 0 && out[1] == 0 && out[2] == 0);
}

static void bad_options(void)
{
    lipreg_opts_t o;
    lipreg_opts_default(&o);
    CHECK(o.K == 20 && o.f == 2 && o.alpha == 5.0f && o.beta_scale == 2.7f);
    CHECK(o.silence_threshold == 0.4f && o.cv_threshold == 0.5f);
    char err[256] = "";
    o.K = 0;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "K = 0"));
    lipreg_opts_default(&o);
    o.f = LIPREG_MAX_F + 1;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "f = 17"));
    lipreg_opts_default(&o);
    o.v_z_weight = -0.5f;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
    CHECK(strstr(err, "v z weight = -0.5"));
    o.v_z_weight = NAN;
    CHECK(!lipreg_new(g_db.db, base, &o, err, sizeof err));
}

int main(void)
{
    for (int i = 0; i < DV; i++) {
        base[i] = (float)(2 * gauss());
        for (int e = 0; e < NE; e++)
            B[i][e] = (float)gauss();
    }
    int len[4] = {40, 60, 50, 45}, tiny[2] = {5, 5};
    if (build(&g_db, 4, len) || build(&g_tiny, 2, tiny)) {
        printf("FAIL build_database\n");
        return 1;
    }
    make_noisy();
    RUN(reproduces_sentence_100hz);
    RUN(reproduces_sentence_100hz_kdtree);
    RUN(reproduces_sentence_video_rate);
    RUN(reproduces_sentence_delta_over_2f);
    RUN(neutral_fallback);
    RUN(beta_formula);
    RUN(audio_only_ignores_v);
    RUN(visual_knn_ignores_a);
    RUN(greedy_equals_bruteforce_eq3);
    RUN(dp_is_optimal_and_beats_greedy);
    RUN(full_search_finds_eq1_minimum);
    RUN(full_search_beats_the_two_trees);
    RUN(blend_baseline);
    RUN(smoothing_is_causal_exponential);
    RUN(silence_relax_decays);
    RUN(silence_relax_damped_shape);
    RUN(pause_curve_is_the_mean_by_age);
    RUN(pause_mean_output);
    RUN(v_trust_weighs_beta);
    RUN(v_z_weight_ignores_depth);
    RUN(bad_options);
    avdb_free(g_db.db);
    avdb_free(g_tiny.db);
    CHECK_EXIT();
}
