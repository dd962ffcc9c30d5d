/* PLP extractor: agreement with the independent NumPy reference (tests/ref/plp_ref.py), gain
 * invariance of c1..c12, bit-identical output under any chunking, silence and clipping, and the
 * causal rolling normalisation. */
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "audio/audio_file.h"
#include "plp/plp.h"

/* Reference agreement: both sides compute in double, so the differences are the float32
 * output rounding plus FFT/solver rounding amplified by the all-pole fit. Measured worst case
 * 6e-8 (gcc 12, x86-64); the tolerance leaves room for other compilers, libms and -ffast-math
 * style reorderings, and is still far below any difference that matters for recognition. */
#define REF_TOL 1e-4 /* absolute, and relative to |ref| when |ref| > 1 */

typedef struct {
    float *x;
    size_t n;
    double *ref; /* nframes * 13 */
    size_t nframes;
} ref_t;

static const char *data_dir(void)
{
    const char *d = getenv("TESTDATA");
    return d ? d : "tests/data";
}

static int load_ref(const char *name, ref_t *r)
{
    char path[512];
    snprintf(path, sizeof path, "%s/plp_ref_%s.txt", data_dir(), name);
    FILE *f = fopen(path, "r");
    if (!f) {
        printf("  cannot open %s\n", path);
        return -1;
    }
    char line[4096];
    if (!fgets(line, sizeof line, f) || line[0] != '#' || fscanf(f, "samples %zu", &r->n) != 1)
        goto bad;
    r->x = malloc(sizeof(float) * r->n);
    for (size_t i = 0; i < r->n; i++)
        if (fscanf(f, "%f", &r->x[i]) != 1)
            goto bad;
    int nc;
    if (fscanf(f, " frames %zu %d", &r->nframes, &nc) != 2 || nc != PLP_NCEPS)
        goto bad;
    r->ref = malloc(sizeof(double) * PLP_NCEPS * r->nframes);
    for (size_t i = 0; i < PLP_NCEPS * r->nframes; i++)
        if (fscanf(f, "%lf", &r->ref[i]) != 1)
            goto bad;
    fclose(f);
    return 0;
bad:
    printf("  %s: malformed\n", path);
    fclose(f);
    return -1;
}

static void free_ref(ref_t *r)
{
    free(r->x);
    free(r->ref);
}

/* Run x through a fresh extractor in chunks of `chunk` samples (0 = all at once); frames go
 * to out (capacity cap). Returns the frame count, or -1 on an error. */
/* D of the c0 floor rule for run() (plp_set_c0_floor); < 0 = the library's default. */
static double g_c0_floor = -1;

static long run(const plp_config_t *cfg, const float *x, size_t n, size_t chunk, plp_frame_t *out,
                size_t cap)
{
    plp_t *p = plp_open(cfg, NULL, 0);
    if (!p)
        return -1;
    if (g_c0_floor >= 0 && plp_set_c0_floor(p, g_c0_floor)) {
        plp_close(p);
        return -1;
    }
    long nf = 0;
    if (!chunk)
        chunk = n ? n : 1;
    for (size_t off = 0; off < n; off += chunk) {
        size_t len = n - off < chunk ? n - off : chunk, done = 0;
        while (done < len) {
            size_t used;
            if (plp_push(p, x + off + done, len - done, &used)) {
                plp_close(p);
                return -1;
            }
            done += used;
            plp_frame_t fr;
            while (plp_pull(p, &fr)) {
                if ((size_t)nf < cap)
                    out[nf] = fr;
                nf++;
            }
        }
    }
    plp_close(p);
    return nf;
}

static size_t expected_frames(size_t n)
{
    return n < PLP_WINDOW ? 0 : 1 + (n - PLP_WINDOW) / PLP_HOP;
}

static const plp_config_t no_norm = {0, 0};

static int all_finite(const plp_frame_t *f, long n)
{
    for (long i = 0; i < n; i++)
        for (int j = 0; j < PLP_NCEPS; j++)
            if (!isfinite(f[i].coeffs[j]))
                return 0;
    return 1;
}

static void check_reference(const char *name)
{
    ref_t r;
    CHECK(load_ref(name, &r) == 0);
    plp_frame_t *fr = calloc(r.nframes + 1, sizeof *fr);
    long nf = run(&no_norm, r.x, r.n, 0, fr, r.nframes + 1);
    int ok = nf == (long)r.nframes && (size_t)nf == expected_frames(r.n);
    double worst = 0;
    int worst_f = 0, worst_j = 0;
    for (long i = 0; ok && i < nf; i++) {
        CHECK(fr[i].index == i && fr[i].normalised == 0);
        for (int j = 0; j < PLP_NCEPS; j++) {
            double want = r.ref[i * PLP_NCEPS + j];
            double err = fabs(fr[i].coeffs[j] - want) / (fabs(want) > 1 ? fabs(want) : 1);
            if (!(err <= worst)) {
                worst = err;
                worst_f = (int)i;
                worst_j = j;
            }
        }
    }
    printf("  %s: %ld frames, worst scaled error %.3g (frame %d c%d)\n", name, nf, worst, worst_f,
           worst_j);
    free(fr);
    free_ref(&r);
    CHECK(ok);
    CHECK(worst <= REF_TOL);
}

static void test_reference_sweep(void) { check_reference("sweep"); }
static void test_reference_vowel(void) { check_reference("vowel"); }
static void test_reference_noise(void) { check_reference("noise"); }

/* Gain g multiplies the power spectrum by g^2, the auditory spectrum and r by g^0.66, so the
 * all-pole shape (c1..c12) is unchanged and c0 = ln E shifts by 0.66 ln g. */
static void check_gain(const char *name, float g)
{
    ref_t r;
    CHECK(load_ref(name, &r) == 0);
    float *y = malloc(sizeof(float) * r.n);
    for (size_t i = 0; i < r.n; i++)
        y[i] = r.x[i] * g;
    size_t cap = r.nframes;
    plp_frame_t *a = calloc(cap, sizeof *a), *b = calloc(cap, sizeof *b);
    long na = run(&no_norm, r.x, r.n, 0, a, cap), nb = run(&no_norm, y, r.n, 0, b, cap);
    double worst = 0, worst_c0 = 0;
    for (long i = 0; i < na && na == nb; i++) {
        for (int j = 1; j < PLP_NCEPS; j++)
            worst = fmax(worst, fabs(a[i].coeffs[j] - b[i].coeffs[j]));
        worst_c0 = fmax(worst_c0, fabs(b[i].coeffs[0] - a[i].coeffs[0] - 0.66 * log(g)));
    }
    printf("  %s x%g: max |dc1..12| %.3g, max c0 shift error %.3g\n", name, g, worst, worst_c0);
    free(y);
    free(a);
    free(b);
    free_ref(&r);
    CHECK(na == nb && na > 0);
    CHECK(worst < 1e-3);
    CHECK(worst_c0 < 1e-3);
}

static void test_gain_invariance(void)
{
    const char *names[] = {"sweep", "vowel", "noise"};
    for (int i = 0; i < 3; i++) {
        check_gain(names[i], 0.1f);
        if (check_case_failed)
            return;
        check_gain(names[i], 10.0f);
        if (check_case_failed)
            return;
    }
}

/* A deterministic speech-like test signal: segments of voiced sound (harmonics of a gliding f0
 * through moving resonances), noise bursts and quiet pauses, at varying levels. */
static float *speechlike(size_t n, uint32_t seed)
{
    float *x = malloc(sizeof(float) * n);
    uint32_t s = seed;
#define RND() (s = s * 1664525u + 1013904223u, (double)(s >> 8) / 16777216.0)
    size_t i = 0;
    double phase = 0;
    while (i < n) {
        size_t len = 800 + (size_t)(RND() * 1600); /* 50-150 ms, phone-like */
        int kind = (int)(RND() * 3);
        double level = 0.02 + 0.5 * RND(), f0 = 90 + 150 * RND(), fr = 300 + 2500 * RND();
        for (size_t k = 0; k < len && i < n; k++, i++) {
            double v = 0;
            if (kind == 0) {
                double f = f0 * (1 + 0.2 * (double)k / (double)len);
                phase += 2 * M_PI * f / PLP_SAMPLE_RATE;
                for (int h = 1; h * f < 7000; h++)
                    v += sin(h * phase) / (1 + pow((h * f - fr) / 200, 2));
            } else {
                v = (kind == 1 ? 1.0 : 0.01) * (2 * RND() - 1); /* burst, or room noise */
            }
            x[i] = (float)(level * v);
        }
    }
#undef RND
    return x;
}

static int same_frames(const plp_frame_t *a, const plp_frame_t *b, long n)
{
    for (long i = 0; i < n; i++)
        if (a[i].index != b[i].index || a[i].normalised != b[i].normalised ||
            memcmp(a[i].coeffs, b[i].coeffs, sizeof a[i].coeffs))
            return 0;
    return 1;
}

static void check_chunking(const plp_config_t *cfg)
{
    const size_t n = 3 * PLP_SAMPLE_RATE + 123;
    float *x = speechlike(n, 7);
    size_t cap = expected_frames(n);
    plp_frame_t *whole = calloc(cap, sizeof *whole), *other = calloc(cap, sizeof *other);
    long nw = run(cfg, x, n, 0, whole, cap);
    CHECK(nw == (long)cap);
    const size_t chunks[] = {1, 7, 160, 399, 400, 401, 1000};
    for (size_t c = 0; c < sizeof chunks / sizeof chunks[0]; c++) {
        long no = run(cfg, x, n, chunks[c], other, cap);
        if (no != nw || !same_frames(whole, other, nw))
            printf("  chunk %zu differs from whole\n", chunks[c]);
        CHECK(no == nw && same_frames(whole, other, nw));
    }
    /* Irregular chunk sizes, as a real capture device gives. */
    plp_t *p;
    CHECK((p = plp_open(cfg, NULL, 0)) != NULL);
    uint32_t s = 99;
    long nf = 0;
    for (size_t off = 0; off < n;) {
        s = s * 1664525u + 1013904223u;
        size_t len = (s >> 16) % 700, used;
        if (len > n - off)
            len = n - off;
        size_t done = 0;
        do {
            CHECK(plp_push(p, x + off + done, len - done, &used) == 0);
            done += used;
            while (nf < (long)cap && plp_pull(p, &other[nf]))
                nf++;
        } while (done < len);
        off += len;
    }
    plp_close(p);
    CHECK(nf == nw && same_frames(whole, other, nw));
    free(x);
    free(whole);
    free(other);
}

static void test_chunking_invariance_raw(void) { check_chunking(&no_norm); }
static void test_chunking_invariance_normalised(void)
{
    plp_config_t c = plp_default_config();
    check_chunking(&c);
}

static void test_frame_count_and_index(void)
{
    plp_frame_t fr[8];
    float x[2000] = {0};
    CHECK(run(&no_norm, x, 399, 1, fr, 8) == 0);
    CHECK(run(&no_norm, x, 400, 1, fr, 8) == 1);
    CHECK(run(&no_norm, x, 559, 1, fr, 8) == 1);
    CHECK(run(&no_norm, x, 560, 1, fr, 8) == 2);
    CHECK(run(&no_norm, x, 1520, 0, fr, 8) == 8);
    for (int i = 0; i < 8; i++)
        CHECK(fr[i].index == i);
}

static void test_silence_finite(void)
{
    const size_t n = PLP_SAMPLE_RATE;
    float *x = calloc(n, sizeof *x);
    size_t cap = expected_frames(n);
    plp_frame_t *fr = calloc(cap, sizeof *fr);
    long nf = run(&no_norm, x, n, 0, fr, cap);
    CHECK(nf == (long)cap);
    CHECK(all_finite(fr, nf));
    /* Every window of silence is the same window. */
    CHECK(!memcmp(fr[0].coeffs, fr[nf - 1].coeffs, sizeof fr[0].coeffs));
    plp_config_t c = plp_default_config();
    nf = run(&c, x, n, 0, fr, cap);
    CHECK(all_finite(fr, nf));
    /* Silence after sound: the normalised stream stays finite too. */
    float *y = speechlike(n, 3);
    memset(y + n / 2, 0, sizeof(float) * (n - n / 2));
    nf = run(&c, y, n, 0, fr, cap);
    CHECK(all_finite(fr, nf));
    free(x);
    free(y);
    free(fr);
}

static void test_clipping_finite(void)
{
    const size_t n = PLP_SAMPLE_RATE;
    float *x = speechlike(n, 11);
    for (size_t i = 0; i < n; i++) {
        float v = x[i] * 50.0f;
        x[i] = v > 1.0f ? 1.0f : v < -1.0f ? -1.0f : v;
    }
    /* Full-scale square wave and full-scale DC: the worst a clipped input can be. */
    for (size_t i = n / 2; i < 3 * n / 4; i++)
        x[i] = (i / 40) % 2 ? 1.0f : -1.0f;
    for (size_t i = 3 * n / 4; i < n; i++)
        x[i] = 1.0f;
    size_t cap = expected_frames(n);
    plp_frame_t *fr = calloc(cap, sizeof *fr);
    CHECK(run(&no_norm, x, n, 0, fr, cap) == (long)cap);
    CHECK(all_finite(fr, (long)cap));
    plp_config_t c = plp_default_config();
    CHECK(run(&c, x, n, 0, fr, cap) == (long)cap);
    CHECK(all_finite(fr, (long)cap));
    /* The largest finite floats do not overflow either. */
    for (size_t i = 0; i < n; i++)
        x[i] = (i % 3) ? 3.4e38f : -3.4e38f;
    CHECK(run(&c, x, n, 0, fr, cap) == (long)cap);
    CHECK(all_finite(fr, (long)cap));
    free(x);
    free(fr);
}

/* Appending future audio must not change any earlier frame: no lookahead. */
static void test_normalisation_causal(void)
{
    const size_t n1 = 2 * PLP_SAMPLE_RATE, n2 = 5 * PLP_SAMPLE_RATE;
    float *x = speechlike(n2, 5);
    plp_config_t c = {100, 0}; /* plain window: frame 0 has nothing to compare with */
    size_t cap1 = expected_frames(n1), cap2 = expected_frames(n2);
    plp_frame_t *a = calloc(cap1, sizeof *a), *b = calloc(cap2, sizeof *b);
    CHECK(run(&c, x, n1, 0, a, cap1) == (long)cap1);
    CHECK(run(&c, x, n2, 0, b, cap2) == (long)cap2);
    CHECK(same_frames(a, b, (long)cap1));
    for (size_t i = 0; i < cap1; i++)
        CHECK(a[i].normalised == 1);
    /* The first frame has nothing to compare with: zero after normalisation. */
    for (int j = 0; j < PLP_NCEPS; j++)
        CHECK(a[0].coeffs[j] == 0.0f);
    free(x);
    free(a);
    free(b);
}

/* Largest difference between warm-started frames and the pooled formula of plp.h applied to
 * the raw cepstra (window W, prior P, c0 floor rule with offset D; D = 0: c0's own mean). */
static double warm_formula_diff(const plp_frame_t *raw, const plp_frame_t *warm, size_t cap, int W,
                                int P, double D)
{
    double worst = 0, floor0 = INFINITY;
    for (size_t t = 0; t < cap; t++) {
        size_t lo = t + 1 > (size_t)W ? t + 1 - W : 0;
        double m = (double)(t + 1 - lo);
        double w = m < W ? P * (W - m) / W : 0;
        floor0 = fmin(floor0, raw[t].coeffs[0]);
        for (int j = 0; j < PLP_NCEPS; j++) {
            double s = 0, ss = 0;
            for (size_t k = lo; k <= t; k++) {
                s += raw[k].coeffs[j];
                ss += (double)raw[k].coeffs[j] * raw[k].coeffs[j];
            }
            double mu0 = j == 0 ? s / m : plp_prior_mean[j];
            double lift = D * (1 - m / PLP_C0_FLOOR_FADE);
            if (j == 0 && lift > 0 && floor0 + lift > mu0)
                mu0 = floor0 + lift;
            double mean = (s + w * mu0) / (m + w);
            double var = (ss + w * (plp_prior_var[j] + mu0 * mu0)) / (m + w) - mean * mean;
            double want = (raw[t].coeffs[j] - mean) / sqrt(var > PLP_VAR_FLOOR ? var : PLP_VAR_FLOOR);
            worst = fmax(worst, fabs(want - warm[t].coeffs[j]));
        }
    }
    return worst;
}

/* The warm start (plp.h): every frame is the documented pooled formula applied to the raw
 * cepstra (with the default c0 floor rule, and without it), and from frame W on it is exactly
 * the plain rolling window. */
static void test_warm_start(void)
{
    const size_t n = 5 * PLP_SAMPLE_RATE;
    float *x = speechlike(n, 23);
    size_t cap = expected_frames(n);
    plp_frame_t *raw = calloc(cap, sizeof *raw), *warm = calloc(cap, sizeof *warm),
                *plain = calloc(cap, sizeof *plain), *own = calloc(cap, sizeof *own);
    const int W = 300, P = 100;
    plp_config_t cw = {W, P}, cp = {W, 0};
    CHECK(run(&no_norm, x, n, 0, raw, cap) == (long)cap);
    CHECK(run(&cw, x, n, 0, warm, cap) == (long)cap);
    CHECK(run(&cp, x, n, 0, plain, cap) == (long)cap);
    g_c0_floor = 0;
    CHECK(run(&cw, x, n, 0, own, cap) == (long)cap);
    g_c0_floor = -1;
    double worst = warm_formula_diff(raw, warm, cap, W, P, PLP_DEFAULT_C0_FLOOR);
    double worst_own = warm_formula_diff(raw, own, cap, W, P, 0);
    printf("  warm start vs the formula on raw cepstra: max diff %.3g (c0 floor %g), %.3g (off)\n",
           worst, PLP_DEFAULT_C0_FLOOR, worst_own);
    CHECK(worst < 2e-3);
    CHECK(worst_own < 2e-3);
    /* Without the floor rule frame 0's c0 is its own mean: exactly 0. */
    CHECK(own[0].coeffs[0] == 0.0f && own[0].coeffs[1] != 0.0f);
    CHECK(!same_frames(warm, plain, W - 1));
    CHECK(same_frames(warm + W, plain + W, (long)cap - W));
    CHECK(same_frames(own + W, plain + W, (long)cap - W));
    CHECK(plp_default_config().warmup_frames == PLP_DEFAULT_WARMUP);
    free(x);
    free(raw);
    free(warm);
    free(plain);
    free(own);
}

/* The c0 floor rule's purpose: a stream that starts with 1 s of steady room noise (then
 * speech) normalises that noise as quieter than speech. Without the rule the noise's c0 sits
 * at its own mean (about 0); with it, well below (the lift fades over the first second). The
 * speech after it is not pushed down:
 * its c0 averages above the noise's. Bad offsets are refused. */
static void test_c0_floor_lead_in(void)
{
    const size_t lead = PLP_SAMPLE_RATE, n = 4 * PLP_SAMPLE_RATE;
    float *x = speechlike(n, 31);
    uint32_t r = 7;
    for (size_t i = 0; i < lead; i++) {
        r = r * 1664525u + 1013904223u;
        x[i] = 0.003f * (float)((double)(r >> 8) / 16777216.0 - 0.5);
    }
    size_t cap = expected_frames(n), nl = lead / PLP_HOP - 2;
    plp_frame_t *on = calloc(cap, sizeof *on), *off = calloc(cap, sizeof *off);
    plp_config_t c = plp_default_config();
    CHECK(run(&c, x, n, 0, on, cap) == (long)cap);
    g_c0_floor = 0;
    CHECK(run(&c, x, n, 0, off, cap) == (long)cap);
    g_c0_floor = -1;
    double m_on = 0, m_off = 0, sp_on = 0;
    for (size_t t = 5; t < nl; t++) {
        m_on += on[t].coeffs[0];
        m_off += off[t].coeffs[0];
    }
    m_on /= (double)(nl - 5);
    m_off /= (double)(nl - 5);
    for (size_t t = nl + 10; t < nl + 110; t++)
        sp_on += on[t].coeffs[0] / 100.0;
    printf("  lead-in noise c0: %.2f with the floor rule, %.2f without; speech after it %.2f\n",
           m_on, m_off, sp_on);
    CHECK(fabs(m_off) < 0.3);
    CHECK(m_on < -0.5);
    CHECK(sp_on > m_on + 1.0);
    plp_t *p;
    CHECK((p = plp_open(&c, NULL, 0)) != NULL);
    CHECK(plp_set_c0_floor(p, -0.1) == PLP_EINVAL);
    CHECK(plp_set_c0_floor(p, PLP_MAX_C0_FLOOR + 1) == PLP_EINVAL);
    CHECK(plp_set_c0_floor(p, NAN) == PLP_EINVAL);
    CHECK(plp_set_c0_floor(NULL, 1) == PLP_EINVAL);
    CHECK(plp_set_c0_floor(p, 0) == PLP_OK);
    plp_close(p);
    free(x);
    free(on);
    free(off);
}

/* Over a long stretch, the normalised coefficients have about zero mean and unit variance. */
static void test_normalisation_converges(void)
{
    const size_t n = 60 * PLP_SAMPLE_RATE;
    float *x = speechlike(n, 17);
    plp_config_t c = plp_default_config();
    size_t cap = expected_frames(n);
    plp_frame_t *fr = calloc(cap, sizeof *fr);
    CHECK(run(&c, x, n, 1000, fr, cap) == (long)cap);
    double worst_mean = 0, lo_var = 1e9, hi_var = 0;
    for (int j = 0; j < PLP_NCEPS; j++) {
        double s = 0, ss = 0;
        size_t m = 0;
        for (size_t i = (size_t)c.norm_window; i < cap; i++, m++) {
            s += fr[i].coeffs[j];
            ss += (double)fr[i].coeffs[j] * fr[i].coeffs[j];
        }
        double mean = s / m, var = ss / m - mean * mean;
        worst_mean = fmax(worst_mean, fabs(mean));
        lo_var = fmin(lo_var, var);
        hi_var = fmax(hi_var, var);
    }
    printf("  over %zu frames: max |mean| %.3f, variance %.3f .. %.3f\n",
           cap - (size_t)c.norm_window, worst_mean, lo_var, hi_var);
    CHECK(worst_mean < 0.15);
    CHECK(lo_var > 0.75 && hi_var < 1.25);
    free(x);
    free(fr);
}

/* The warm-start prior's constants against an independent recomputation: the steady-state
 * 3 s window mean and variance of raw c1..c12 measured here on ten real utterances of the
 * shared speech (cathy b0530..b0539, joined; the prior used cathy's a-set), not the constants
 * themselves. This voice differs from the nine-stream average the prior holds by under a
 * factor 2 in every variance (worst measured ratio 1.87) and under a standard deviation in
 * every mean (worst 0.81 sd); a prior off by x10 (or /10) is far outside [1/3, 3] and 1 sd.
 * c0: only its variance is a prior, and it is of the order of the measured one. */
static void test_warm_start_prior_vs_real_speech(void)
{
    char dir[1024], path[1200], err[512];
    if (!check_shared_path("speech/cathy/arctic_b0539.flac", dir, sizeof dir))
        SKIP("no %s (the shared data directory, $AVFACE_SHARED)", dir);
    check_shared_path("speech/cathy", dir, sizeof dir);
    size_t cap = 16000 * 60, n = 0;
    float *x = malloc(cap * sizeof *x);
    CHECK(x);
    for (int k = 530; k <= 539; k++) {
        snprintf(path, sizeof path, "%s/arctic_b0%03d.flac", dir, k);
        audio_file_t *a = audio_file_open(path, NULL, err, sizeof err);
        if (!a) {
            free(x);
            printf("  %s\n", err);
            CHECK(a);
        }
        long got;
        while ((got = audio_file_read(a, x + n, cap - n, err, sizeof err)) > 0)
            n += (size_t)got;
        audio_file_close(a);
        CHECK(got == 0 && n < cap);
    }
    plp_config_t raw = {0, 0};
    size_t fcap = n / PLP_HOP + 1;
    plp_frame_t *f = calloc(fcap, sizeof *f);
    long nf = run(&raw, x, n, 0, f, fcap);
    free(x);
    CHECK(nf > 2000 && (size_t)nf <= fcap);
    const int W = PLP_DEFAULT_NORM_WINDOW;
    double ms[PLP_NCEPS] = {0}, vs[PLP_NCEPS] = {0};
    int cnt = 0;
    for (long t = W - 1; t < nf; t += 10, cnt++)
        for (int j = 0; j < PLP_NCEPS; j++) {
            double m = 0, v = 0;
            for (long u = t - W + 1; u <= t; u++)
                m += f[u].coeffs[j];
            m /= W;
            for (long u = t - W + 1; u <= t; u++)
                v += (f[u].coeffs[j] - m) * (f[u].coeffs[j] - m);
            ms[j] += m;
            vs[j] += v / W;
        }
    free(f);
    double worst_ratio = 1, worst_d = 0;
    for (int j = 0; j < PLP_NCEPS; j++) {
        double m = ms[j] / cnt, v = vs[j] / cnt;
        double ratio = plp_prior_var[j] / v, d = fabs(plp_prior_mean[j] - m) / sqrt(v);
        if (fabs(log(ratio)) > fabs(log(worst_ratio)))
            worst_ratio = ratio;
        CHECK(ratio > 1.0 / 3 && ratio < 3);
        if (j > 0) {
            worst_d = fmax(worst_d, d);
            CHECK(d < 1.0);
        }
    }
    printf("  prior vs cathy b0530..b0539: worst variance ratio %.2f, worst mean offset %.2f sd\n",
           worst_ratio, worst_d);
}

static void test_nonfinite_rejected(void)
{
    plp_t *p;
    CHECK((p = plp_open(NULL, NULL, 0)) != NULL);
    float x[500];
    for (int i = 0; i < 500; i++)
        x[i] = 0.1f * (float)sin(i);
    x[450] = NAN;
    size_t used;
    CHECK(plp_push(p, x, 500, &used) == 0 && used == 400); /* window complete: pending */
    plp_frame_t fr;
    CHECK(plp_pull(p, &fr) == 1 && !plp_pull(p, &fr));
    CHECK(plp_push(p, x + 400, 100, &used) == PLP_ENONFINITE && used == 50);
    CHECK(plp_samples(p) == 450);
    x[450] = INFINITY;
    CHECK(plp_push(p, x + 450, 50, &used) == PLP_ENONFINITE && used == 0);
    plp_close(p);
}

static void test_open_errors(void)
{
    plp_t *p;
    char err[64];
    plp_config_t bad = {-1, 0};
    CHECK(plp_open(&bad, err, sizeof err) == NULL && !strcmp(err, plp_strerror(PLP_EINVAL)));
    bad.norm_window = PLP_MAX_NORM_WINDOW + 1;
    CHECK(plp_open(&bad, err, sizeof err) == NULL);
    plp_config_t bad_warm = {300, -1};
    CHECK(plp_open(&bad_warm, NULL, 0) == NULL);
    CHECK((p = plp_open(NULL, NULL, 0)) != NULL);
    size_t used;
    CHECK(plp_push(p, NULL, 5, &used) == PLP_EINVAL);
    CHECK(plp_push(p, NULL, 0, &used) == PLP_OK && used == 0);
    plp_close(p);
    plp_close(NULL);
    CHECK(strcmp(plp_strerror(PLP_ENONFINITE), "unknown error"));
}

static void test_reset_restarts(void)
{
    const size_t n = PLP_SAMPLE_RATE / 2;
    float *x = speechlike(n, 23);
    size_t cap = expected_frames(n);
    plp_frame_t *a = calloc(cap, sizeof *a), *b = calloc(cap, sizeof *b);
    plp_config_t c = {50, 20};
    CHECK(run(&c, x, n, 0, a, cap) == (long)cap);
    plp_t *p;
    CHECK((p = plp_open(&c, NULL, 0)) != NULL);
    size_t used, off = 0;
    while (off < n) { /* a first stream, then reset, then the same audio again */
        CHECK(plp_push(p, x + off, n - off, &used) == 0);
        off += used;
        plp_frame_t fr;
        while (plp_pull(p, &fr))
            ;
    }
    plp_reset(p);
    long nf = 0;
    for (off = 0; off < n;) {
        CHECK(plp_push(p, x + off, n - off, &used) == 0);
        off += used;
        while (nf < (long)cap && plp_pull(p, &b[nf]))
            nf++;
    }
    plp_close(p);
    CHECK(nf == (long)cap && same_frames(a, b, nf));
    free(x);
    free(a);
    free(b);
}

int main(void)
{
    RUN(test_reference_sweep);
    RUN(test_reference_vowel);
    RUN(test_reference_noise);
    RUN(test_gain_invariance);
    RUN(test_chunking_invariance_raw);
    RUN(test_chunking_invariance_normalised);
    RUN(test_frame_count_and_index);
    RUN(test_silence_finite);
    RUN(test_clipping_finite);
    RUN(test_normalisation_causal);
    RUN(test_normalisation_converges);
    RUN(test_warm_start);
    RUN(test_c0_floor_lead_in);
    RUN(test_warm_start_prior_vs_real_speech);
    RUN(test_nonfinite_rejected);
    RUN(test_open_errors);
    RUN(test_reset_restarts);
    CHECK_EXIT();
}
