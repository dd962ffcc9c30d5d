/* lib/dnn/silence (dnn-pspp --silence-score) and lib/phone's class names. Expected values come
 * from the signals' own definitions (a sine's power, its period), not from the code. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dnn/silence.h"
#include "phone/phone.h"
#include "util/err.h"
#include "util/rng.h"

static dnn_sil_t *scorer(double bias, double w_post, double w_snr, double w_per, double rise,
                         double hold)
{
    dnn_sil_config_t c = {bias, w_post, w_snr, w_per, rise, hold, 0, 0, 6, 3, 0, 20};
    char err[256];
    return dnn_sil_new(&c, err, sizeof err);
}

static void sine(float *x, size_t n, double amp, double hz)
{
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(amp * sin(2 * M_PI * hz * (double)i / 16000));
}

/* Window k is samples [160 k, 160 k + 400): 400 + 160 k samples complete k + 1 windows. */
static void test_window_count(void)
{
    dnn_sil_t *s = scorer(0, 1, 0, 0, 0.02, 0);
    CHECK(s);
    float x[400 + 160 * 4] = {0};
    CHECK(dnn_sil_push_audio(s, x, 399) == 0);
    double score;
    char err[256];
    CHECK(dnn_sil_next(s, 0.5, &score, NULL, err, sizeof err) == AVF_EORDER);
    CHECK(dnn_sil_push_audio(s, x + 399, 1 + 160 * 4 - 1) == 0);
    for (int k = 0; k < 4; k++)
        CHECK(dnn_sil_next(s, 0.5, &score, NULL, err, sizeof err) == 0);
    CHECK(dnn_sil_next(s, 0.5, &score, NULL, err, sizeof err) == AVF_EORDER);
    CHECK(strstr(err, "no audio for PLP window 4"));
    CHECK(dnn_sil_push_audio(s, x, 1) == 0);
    CHECK(dnn_sil_next(s, 0.5, &score, NULL, err, sizeof err) == 0);
    dnn_sil_free(s);
}

/* Energy of a 200 Hz sine of amplitude 0.1 (5 whole periods per window: mean 0) is A^2 / 2,
 * -23.01 dB; its periodicity (one period = 80 samples, inside 40..200) near 1; white noise's
 * small. With only w_post = 1 the score is the posterior itself. */
static void test_cues(void)
{
    dnn_sil_t *s = scorer(0, 1, 0, 0, 0.02, 0);
    float x[400 + 160];
    sine(x, 560, 0.1, 200);
    CHECK(dnn_sil_push_audio(s, x, 560) == 0);
    double score;
    dnn_sil_cues_t c;
    char err[256];
    CHECK(dnn_sil_next(s, 0.3, &score, &c, err, sizeof err) == 0);
    CHECK_NEAR(c.energy_db, 10 * log10(0.01 / 2), 0.05);
    CHECK(c.periodicity > 0.95);
    CHECK_NEAR(score, 0.3, 1e-9);
    CHECK_NEAR(c.snr_db, 0, 1e-9); /* the first window sets the floor */
    dnn_sil_free(s);

    s = scorer(0, 1, 0, 0, 0.02, 0);
    rng_t r;
    rng_seed(&r, 5);
    for (int i = 0; i < 560; i++)
        x[i] = (float)(0.1 * (rng_uniform(&r) - 0.5));
    dnn_sil_push_audio(s, x, 560);
    CHECK(dnn_sil_next(s, 0.9, &score, &c, err, sizeof err) == 0);
    CHECK(c.periodicity < 0.4);
    CHECK_NEAR(score, 0.9, 1e-9);
    dnn_sil_free(s);
}

/* The floor: 1 s of noise at -40 dB, then a tone 30 dB louder. The floor stays at the noise
 * (rising rise_db per frame while the tone lasts), so the tone's snr is about 30 dB less the
 * rise; the noise after the tone is back near 0 dB once the floor has fallen to it. */
static void test_noise_floor(void)
{
    double rise = 0.05;
    dnn_sil_t *s = scorer(0, 1, 0, 0, rise, 0);
    size_t n = 16000 * 2;
    float *x = malloc(sizeof(float) * n);
    rng_t r;
    rng_seed(&r, 9);
    for (size_t i = 0; i < n; i++) /* uniform noise: power (0.02 sqrt 3)^2 / 3 = 4e-4: -34 dB */
        x[i] = (float)(0.02 * sqrt(3.0) * (2 * rng_uniform(&r) - 1));
    float tone[3200];
    sine(tone, 3200, sqrt(2.0) * 0.02 * pow(10, 30 / 20.0), 200); /* 30 dB above */
    for (int i = 0; i < 3200; i++)
        x[16000 + i] += tone[i];
    dnn_sil_push_audio(s, x, n);
    double score, snr_tone = 0, snr_after = 1e9;
    dnn_sil_cues_t c;
    char err[256];
    for (int k = 0; dnn_sil_next(s, 0.5, &score, &c, err, sizeof err) == 0; k++) {
        if (k == 110) /* windows 100..117 lie inside the tone (samples 16000..19200) */
            snr_tone = c.snr_db;
        if (k == 150)
            snr_after = c.snr_db;
    }
    CHECK(snr_tone > 30 - 10 * rise - 3 && snr_tone < 30 + 1);
    CHECK(snr_after < 4);
    free(x);
    dnn_sil_free(s);
}

/* w_snr weighs snr / 10 (capped at 40 dB): for the tone above, z = w_snr * snr / 10 exactly. And
 * the hold: a score rising from z0 to z1 moves to z1 + hold (z0 - z1) in one frame; falling, at
 * once. */
static void test_weights_and_hold(void)
{
    dnn_sil_t *s = scorer(0, 0, -1, 0, 0.02, 0.5);
    float x[400 + 160 * 3];
    sine(x, 400 + 160 * 3, 0.1, 200);
    for (int i = 0; i < 400; i++)
        x[i] *= 0.01f; /* window 0 quiet: 40 dB below */
    dnn_sil_push_audio(s, x, 400 + 160 * 3);
    double score[4];
    dnn_sil_cues_t c[4];
    char err[256];
    for (int k = 0; k < 4; k++)
        CHECK(dnn_sil_next(s, 0.5, &score[k], &c[k], err, sizeof err) == 0);
    /* window 0: snr 0 -> z 0 -> 0.5 */
    CHECK_NEAR(score[0], 0.5, 1e-9);
    /* window 3 is all tone: z = -snr / 10 (falling: no hold) */
    double z3 = -fmin(c[3].snr_db, 40) / 10;
    CHECK_NEAR(score[3], 1 / (1 + exp(-z3)), 1e-9);
    CHECK(c[3].snr_db > 20);
    dnn_sil_free(s);

    /* Rising (a pause begins), with the posterior alone: logit(0.1) then logit(0.9) twice. */
    s = scorer(0, 1, 0, 0, 0.02, 0.5);
    float q[400 + 160 * 2] = {0};
    dnn_sil_push_audio(s, q, 400 + 160 * 2);
    double a, b, d;
    dnn_sil_next(s, 0.1, &a, NULL, err, sizeof err);
    dnn_sil_next(s, 0.9, &b, NULL, err, sizeof err);
    dnn_sil_next(s, 0.9, &d, NULL, err, sizeof err);
    double l1 = log(0.1 / 0.9), l9 = -l1;
    double zb = l9 + 0.5 * (l1 - l9), zd = l9 + 0.5 * (zb - l9);
    CHECK_NEAR(a, 0.1, 1e-9);
    CHECK_NEAR(b, 1 / (1 + exp(-zb)), 1e-9);
    CHECK_NEAR(d, 1 / (1 + exp(-zd)), 1e-9);
    dnn_sil_free(s);
}

/* Chunking does not change anything; reset starts a new stream. */
static void test_chunking_and_reset(void)
{
    size_t n = 4000;
    float *x = malloc(sizeof(float) * n);
    rng_t r;
    rng_seed(&r, 3);
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(0.3 * sin(i * 0.07) * (rng_uniform(&r) + 0.2));
    dnn_sil_t *a = scorer(-0.5, 0.7, -1.2, 0.8, 0.03, 0.6), *b = scorer(-0.5, 0.7, -1.2, 0.8, 0.03, 0.6);
    dnn_sil_push_audio(a, x, n);
    for (size_t i = 0; i < n; i += 7)
        dnn_sil_push_audio(b, x + i, n - i < 7 ? n - i : 7);
    char err[256];
    double sa, sb;
    int k = 0, same = 1;
    while (dnn_sil_next(a, 0.2 + 0.001 * k, &sa, NULL, err, sizeof err) == 0) {
        CHECK(dnn_sil_next(b, 0.2 + 0.001 * k, &sb, NULL, err, sizeof err) == 0);
        same &= sa == sb;
        k++;
    }
    CHECK(k == (int)((n - 400) / 160 + 1));
    CHECK(same);
    double first;
    dnn_sil_reset(a);
    dnn_sil_push_audio(a, x, 400);
    CHECK(dnn_sil_next(a, 0.2, &first, NULL, err, sizeof err) == 0);
    dnn_sil_t *c = scorer(-0.5, 0.7, -1.2, 0.8, 0.03, 0.6);
    dnn_sil_push_audio(c, x, 400);
    CHECK(dnn_sil_next(c, 0.2, &sb, NULL, err, sizeof err) == 0);
    CHECK(first == sb);
    free(x);
    dnn_sil_free(a);
    dnn_sil_free(b);
    dnn_sil_free(c);
}

/* 2 s of uniform noise at -34 dB (seed seed) with a 200 Hz tone 40 dB louder over samples
 * 16000 .. 24000 (windows 100..147 lie inside it, 150.. after it); n = 32000 samples. */
static float *noise_with_tone(unsigned seed, size_t *n)
{
    *n = 16000 * 2;
    float *x = malloc(sizeof(float) * *n);
    rng_t r;
    rng_seed(&r, seed);
    for (size_t i = 0; i < *n; i++)
        x[i] = (float)(0.02 * sqrt(3.0) * (2 * rng_uniform(&r) - 1));
    float tone[8000];
    sine(tone, 8000, sqrt(2.0) * 0.02 * pow(10, 40 / 20.0), 200);
    for (int i = 0; i < 8000; i++)
        x[16000 + i] += tone[i];
    return x;
}

/* The level and the onset gate: 1 s of noise at -34 dB, then a tone 40 dB louder for 0.5 s,
 * then the noise again. In the noise the level stays near the low tracker (within the 10 dB
 * range it is scaled by: the noise's own spread); the tone's first window, 40 dB above the
 * noise, is far above the range: clamped to 1.5. The gate is 1 through the noise, closes for
 * good on the gate_frames-th tone window and stays 0 after the tone; z has w_level * level +
 * w_gate * gate exactly. */
static void test_level_and_gate(void)
{
    dnn_sil_config_t cfg = {0, 0, 0, 0, 0.02, 0, -2, 5, 6, 3, 0, 20};
    dnn_sil_t *s;
    char err[256];
    CHECK((s = dnn_sil_new(&cfg, err, sizeof err)) != NULL);
    size_t n;
    float *x = noise_with_tone(13, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0);
    double score;
    dnn_sil_cues_t c;
    int k, first_tone = -1, onset = -1, noise_ok = 1, exact = 1, after_ok = 1;
    for (k = 0; dnn_sil_next(s, 0.5, &score, &c, err, sizeof err) == 0; k++) {
        double z = -2 * c.level + 5 * c.pre_onset;
        exact &= fabs(score - 1 / (1 + exp(-z))) < 1e-12;
        if (k >= 20 && k < 97)
            noise_ok &= c.pre_onset == 1 && c.level > -0.5 && c.level < 0.5;
        if (first_tone < 0 && k >= 98 && c.energy_db > -34 + 20)
            first_tone = k;
        if (onset < 0 && !c.pre_onset)
            onset = k;
        if (k == 100)
            CHECK_NEAR(c.level, 1.5, 1e-12);
        if (k > 160)
            after_ok &= c.pre_onset == 0;
    }
    CHECK(exact && noise_ok && after_ok);
    CHECK(first_tone >= 98 && first_tone <= 100);
    CHECK(onset == first_tone + 2); /* the third window in a row above the mean + 6 dB */
    CHECK(k == (int)((n - 400) / 160 + 1));
    /* reset: a new stream is before its onset again */
    dnn_sil_reset(s);
    CHECK(dnn_sil_push_audio(s, x, 400) == 0);
    CHECK(dnn_sil_next(s, 0.5, &score, &c, err, sizeof err) == 0 && c.pre_onset == 1);
    CHECK_NEAR(c.level, 0, 1e-12); /* the first window starts the trackers */
    free(x);
    dnn_sil_free(s);
}

/* The recent level: the same noise, tone, noise as above. recent is the largest level over the
 * last recent_frames windows (this one included), z has w_recent * recent exactly; a noise
 * window 10 windows after the tone still carries the tone's level (a quiet frame just after
 * speech), 25 windows after it only the noise's; with w_recent 0 recent is the window's own
 * level. */
static void test_recent_level(void)
{
    dnn_sil_config_t cfg = {0, 0, 0, 0, 0.02, 0, 0, 0, 6, 3, -3, 20};
    dnn_sil_t *s, *off;
    char err[256];
    CHECK((s = dnn_sil_new(&cfg, err, sizeof err)) != NULL);
    cfg.w_recent = 0;
    CHECK((off = dnn_sil_new(&cfg, err, sizeof err)) != NULL);
    size_t n;
    float *x = noise_with_tone(17, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0 && dnn_sil_push_audio(off, x, n) == 0);
    double score, score_off, level[200];
    dnn_sil_cues_t c, co;
    int k, exact = 1, is_max = 1, own = 1;
    for (k = 0; dnn_sil_next(s, 0.5, &score, &c, err, sizeof err) == 0; k++) {
        CHECK(dnn_sil_next(off, 0.5, &score_off, &co, err, sizeof err) == 0);
        own &= co.recent == co.level && score_off == 0.5;
        exact &= fabs(score - 1 / (1 + exp(3 * c.recent))) < 1e-12;
        if (k < 200) {
            level[k] = c.level;
            double m = -1e9;
            for (int i = k - 19 < 0 ? 0 : k - 19; i <= k; i++)
                m = fmax(m, level[i]);
            is_max &= c.recent == m;
        }
        if (k == 147 + 10) {
            CHECK(c.level < 0.3);
            CHECK(c.recent >= level[147] && level[147] > 0.5);
        }
        if (k == 147 + 25)
            CHECK(c.recent < 0.3);
    }
    CHECK(k > 180);
    CHECK(exact && is_max && own);
    free(x);
    dnn_sil_free(s);
    dnn_sil_free(off);
}

/* The silence head (dnn_sil_set_head): its features are what silence.h says, from this window
 * and the ones before it only (the posteriors are a known sequence, so the windowed max and
 * mean of logit p are checked against their definitions), the score is sigmoid(w . f)
 * exactly, a reset forgets the history, and bad weights are refused. */
static void test_silence_head(void)
{
    dnn_sil_config_t cfg = dnn_sil_default_config();
    char err[256];
    dnn_sil_t *s = dnn_sil_new(&cfg, err, sizeof err);
    CHECK(s != NULL);
    double w[DNN_SIL_HEAD_FEATS + 1] = {0};
    w[0] = 0.25;
    w[2] = 1; /* max logit p over the last 5 */
    w[16] = -0.5;
    CHECK(dnn_sil_set_head(s, w, 0, err, sizeof err) == 0);
    size_t n;
    float *x = noise_with_tone(23, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0);
    double lp[400], lv[400], score;
    dnn_sil_cues_t c;
    int k, defs = 1, exact = 1;
    for (k = 0; k < 400; k++) {
        double post = 0.5 + 0.45 * sin(0.37 * k); /* in (0.05, 0.95): no clamping */
        if (dnn_sil_next(s, post, &score, &c, err, sizeof err))
            break;
        lp[k] = log(post / (1 - post));
        lv[k] = c.level;
        double mx5 = -1e9, mean20 = 0, mxl20 = -1e9, mxl5 = -1e9, mnl10 = 1e9, meanl50 = 0;
        int n20 = 0, n50 = 0;
        for (int i = k; i >= 0 && i > k - 50; i--) {
            if (i > k - 5)
                mx5 = fmax(mx5, lp[i]), mxl5 = fmax(mxl5, lv[i]);
            if (i > k - 10)
                mnl10 = fmin(mnl10, lv[i]);
            if (i > k - 20)
                mean20 += lp[i], n20++, mxl20 = fmax(mxl20, lv[i]);
            meanl50 += lv[i], n50++;
        }
        defs &= c.head[0] == 1 && fabs(c.head[1] - lp[k]) < 1e-12 && fabs(c.head[2] - mx5) < 1e-12;
        defs &= fabs(c.head[3] - mean20 / n20) < 1e-9 && c.head[4] == c.level;
        defs &= c.head[5] == mxl20 && c.head[6] == mxl5 && fabs(c.head[7] - meanl50 / n50) < 1e-9;
        defs &= c.head[8] == c.pre_onset && c.head[9] == c.periodicity && c.head[17] == mnl10;
        defs &= fabs(c.head[11] - fmin(c.snr_db, 40) / 10) < 1e-12;
        defs &= c.head[12] >= 1 && c.head[12] <= 6 && fabs(c.head[13] - c.level * c.head[12]) < 1e-12;
        defs &= fabs(c.head[14] - lp[k] * c.level) < 1e-12 && fabs(c.head[18] - c.pre_onset * lp[k]) < 1e-12;
        defs &= fabs(c.head[16] - exp(-k / 100.0)) < 1e-12 && fabs(c.head[15]) <= 3;
        exact &= fabs(score - 1 / (1 + exp(-(0.25 + mx5 - 0.5 * exp(-k / 100.0))))) < 1e-12;
    }
    CHECK(k > 180);
    CHECK(defs);
    CHECK(exact);
    /* A reset: the next window's max over the last 5 is its own logit p. */
    dnn_sil_reset(s);
    CHECK(dnn_sil_push_audio(s, x, 400) == 0);
    CHECK(dnn_sil_next(s, 0.2, &score, &c, err, sizeof err) == 0);
    CHECK(fabs(c.head[2] - log(0.25)) < 1e-12 && c.head[16] == 1);
    /* Bad weights: refused, the head set before kept. */
    w[5] = NAN;
    CHECK(dnn_sil_set_head(s, w, 0, err, sizeof err) == AVF_EARG && strstr(err, "weight 5"));
    w[5] = 1001;
    CHECK(dnn_sil_set_head(s, w, 0, err, sizeof err) == AVF_EARG && strstr(err, "(1001)"));
    CHECK(dnn_sil_set_head(s, w, -1, err, sizeof err) == AVF_EARG && strstr(err, "-1 hidden"));
    CHECK(dnn_sil_set_head(s, w, DNN_SIL_HEAD_MAX_HIDDEN + 1, err, sizeof err) == AVF_EARG);
    CHECK(dnn_sil_set_head(s, NULL, 7, err, sizeof err) == 0); /* the fitted default */
    int hidden;
    const double *dw = dnn_sil_default_head(&hidden);
    CHECK(hidden >= 0 && hidden <= DNN_SIL_HEAD_MAX_HIDDEN && dw[DNN_SIL_HEAD_WEIGHTS(hidden) - 1] != 0);
    free(x);
    dnn_sil_free(s);
}

/* A head with 2 tanh units: z = b + v1 tanh(u1 . f) + v2 tanh(u2 . f), from the weights' layout
 * of silence.h, checked against the features the trace reports. */
static void test_silence_head_hidden(void)
{
    dnn_sil_config_t cfg = dnn_sil_default_config();
    char err[256];
    dnn_sil_t *s = dnn_sil_new(&cfg, err, sizeof err);
    const int F = DNN_SIL_HEAD_FEATS + 1;
    double w[DNN_SIL_HEAD_WEIGHTS(2)] = {0};
    CHECK(DNN_SIL_HEAD_WEIGHTS(2) == 2 * F + 3);
    w[0] = 0.1, w[1] = 0.5, w[4] = -1;         /* unit 1: 0.1 + 0.5 logit p - level */
    w[F + 0] = -0.2, w[F + 8] = 2, w[F + 16] = 1; /* unit 2: -0.2 + 2 gate + exp(-k/100) */
    w[2 * F] = 0.3, w[2 * F + 1] = 1.5, w[2 * F + 2] = -0.7;
    CHECK(dnn_sil_set_head(s, w, 2, err, sizeof err) == 0);
    size_t n;
    float *x = noise_with_tone(29, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0);
    double score;
    dnn_sil_cues_t c;
    int k, exact = 1;
    for (k = 0; dnn_sil_next(s, 0.3 + 0.002 * k, &score, &c, err, sizeof err) == 0; k++) {
        double u1 = tanh(0.1 + 0.5 * c.head[1] - c.head[4]);
        double u2 = tanh(-0.2 + 2 * c.head[8] + c.head[16]);
        exact &= fabs(score - 1 / (1 + exp(-(0.3 + 1.5 * u1 - 0.7 * u2)))) < 1e-12;
    }
    CHECK(k > 180 && exact);
    free(x);
    dnn_sil_free(s);
}

/* Session 10's features f19..f24 (silence.h) against their definitions, with the posterior's
 * statistics a known sequence (and one window in 11 without them: f19 = 1 - p, f20 = 0) and a
 * posterior confident of speech (logit p < -3) every 7th window: the windows since the last
 * one, the speech level as the running mean of those windows' energies, the max periodicity
 * over the last 5 and the mean top over the last 20; a logistic head weighing only them gives
 * sigmoid(w . f) exactly (a feature computed but fed to the wrong weight fails). And a head in
 * session 9's 18-feature layout (dnn_sil_set_head_v1) scores as the same weights padded with
 * zeros for f19..f24. */
static void test_silence_head_v2(void)
{
    dnn_sil_config_t cfg = dnn_sil_default_config();
    char err[256];
    dnn_sil_t *s = dnn_sil_new(&cfg, err, sizeof err);
    CHECK(s != NULL);
    double w[DNN_SIL_HEAD_FEATS + 1] = {0};
    w[0] = -0.3, w[19] = 1.1, w[20] = -0.7, w[21] = 0.45, w[22] = 0.8, w[23] = -1.3, w[24] = 0.6;
    CHECK(dnn_sil_set_head(s, w, 0, err, sizeof err) == 0);
    size_t n;
    float *x = noise_with_tone(31, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0);
    double tops[400], pers[400], score, speech = NAN;
    long since = 0, nconf = 0;
    dnn_sil_cues_t c;
    int k, defs = 1, exact = 1, given = 1, seen_conf = 0;
    for (k = 0; k < 400; k++) {
        double post = k % 7 == 3 ? 0.01 : 0.5 + 0.4 * sin(0.37 * k);
        double top = 0.1 + 0.2 * (k % 5), ent = 0.3 + 0.1 * (k % 3);
        int stats = k % 11 != 5;
        if (stats)
            dnn_sil_set_post_stats(s, top, ent);
        else
            top = 1 - post, ent = 0;
        if (dnn_sil_next(s, post, &score, &c, err, sizeof err))
            break;
        tops[k] = top;
        pers[k] = c.periodicity;
        double lp = log(post / (1 - post));
        if (lp < -3) {
            since = 0;
            nconf++;
            speech = isnan(speech) ? c.energy_db
                                   : speech + (c.energy_db - speech) / (double)(nconf < 20 ? nconf : 20);
            seen_conf = 1;
        } else
            since++;
        double mxp5 = 0, mt20 = 0;
        int n20 = 0;
        for (int i = k; i >= 0 && i > k - 20; i--) {
            if (i > k - 5)
                mxp5 = fmax(mxp5, pers[i]);
            mt20 += tops[i], n20++;
        }
        given &= fabs(c.head[19] - top) < 1e-12 && fabs(c.head[20] - ent) < 1e-12;
        defs &= fabs(c.head[21] - (since < 200 ? since : 200) / 100.0) < 1e-12;
        if (seen_conf)
            defs &= fabs(c.head[22] - fmin(fmax((c.energy_db - speech) / 10, -5), 2)) < 1e-9;
        defs &= c.head[22] >= -5 && c.head[22] <= 2;
        defs &= c.head[23] == mxp5 && fabs(c.head[24] - mt20 / n20) < 1e-12;
        double z = w[0];
        for (int i = 19; i <= 24; i++)
            z += w[i] * c.head[i];
        exact &= fabs(score - 1 / (1 + exp(-z))) < 1e-12;
    }
    CHECK(k > 180 && nconf > 20);
    CHECK(given);
    CHECK(defs);
    CHECK(exact);
    /* The statistics are clamped to [0, 1] and used once. */
    dnn_sil_reset(s);
    CHECK(dnn_sil_push_audio(s, x, 560) == 0);
    dnn_sil_set_post_stats(s, 1.5, -0.2);
    CHECK(dnn_sil_next(s, 0.2, &score, &c, err, sizeof err) == 0);
    CHECK(c.head[19] == 1 && c.head[20] == 0 && c.head[21] == 0.01);
    CHECK(dnn_sil_next(s, 0.2, &score, &c, err, sizeof err) == 0);
    CHECK(fabs(c.head[19] - 0.8) < 1e-12 && c.head[20] == 0);
    /* Session 9's layout: a 2-unit head of 18 features, and the same padded. */
    const int F1 = DNN_SIL_HEAD_FEATS_V1 + 1, F = DNN_SIL_HEAD_FEATS + 1;
    double w1[2 * (DNN_SIL_HEAD_FEATS_V1 + 2) + 1], wp[DNN_SIL_HEAD_WEIGHTS(2)] = {0};
    for (int i = 0; i < 2 * (DNN_SIL_HEAD_FEATS_V1 + 2) + 1; i++)
        w1[i] = 0.05 * sin(1.3 * i + 0.2);
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < F1; i++)
            wp[F * j + i] = w1[F1 * j + i];
    for (int j = 0; j <= 2; j++)
        wp[F * 2 + j] = w1[F1 * 2 + j];
    dnn_sil_t *a = dnn_sil_new(&cfg, err, sizeof err), *b = dnn_sil_new(&cfg, err, sizeof err);
    CHECK(a && b);
    CHECK(dnn_sil_set_head_v1(a, w1, 2, err, sizeof err) == 0);
    CHECK(dnn_sil_set_head(b, wp, 2, err, sizeof err) == 0);
    CHECK(dnn_sil_push_audio(a, x, n) == 0 && dnn_sil_push_audio(b, x, n) == 0);
    double sa, sb;
    int same = 1;
    for (k = 0; dnn_sil_next(a, 0.3 + 0.002 * k, &sa, NULL, err, sizeof err) == 0; k++) {
        dnn_sil_set_post_stats(b, 0.9, 0.9); /* f19, f20 weigh 0 in the padded head */
        CHECK(dnn_sil_next(b, 0.3 + 0.002 * k, &sb, NULL, err, sizeof err) == 0);
        same &= sa == sb;
    }
    CHECK(k > 180 && same);
    w1[3] = NAN;
    CHECK(dnn_sil_set_head_v1(a, w1, 2, err, sizeof err) == AVF_EARG && strstr(err, "weight 3"));
    /* The default head (session 9's 18-feature table) in the current layout: f19..f30 weigh 0. */
    int hidden;
    const double *dw = dnn_sil_default_head(&hidden);
    int pad0 = 1;
    for (int j = 0; j < hidden; j++)
        for (int i = DNN_SIL_HEAD_FEATS_V1 + 1; i < F; i++)
            pad0 &= dw[F * j + i] == 0;
    CHECK(hidden > 0 && pad0);
    free(x);
    dnn_sil_free(a);
    dnn_sil_free(b);
    dnn_sil_free(s);
}

/* Session 11's cues f25..f30 (silence.h) against their definitions, recomputed here from the
 * windows' energies: the smoothed power P_k = 0.7 P_{k-1} + 0.3 10^(e_k / 10), the floor N_k
 * the smallest 10 log10 P over the last 150 windows, f25 = (e - N) / 10, f26 = (S - N) / 10 with
 * S the speech level of f22, f27/f28/f30 the max/mean/max of f25 over 20/5/5 windows, f29 =
 * (10 log10 P - N) / 10, each clamped; a logistic head on f25..f30 scores sigmoid(w . f)
 * exactly. And what they are for, from the signal itself: noise at -34 dB, a tone 40 dB above it
 * for 0.5 s, the noise again: in the noise f25 is near 0, in the tone near 4 (40 dB above the
 * floor, not squashed by any range), just after the tone f25 is back near 0 while the smoothed
 * f29 is still high. A noise that steps up 20 dB lifts the floor only once the quieter
 * windows have left the 150-window span (f25 still ~2 after 140 windows, ~0 after 160). The
 * session 10 layout (dnn_sil_set_head_v2) scores as its weights padded with zeros. */
static void test_silence_head_v3(void)
{
    dnn_sil_config_t cfg = dnn_sil_default_config();
    char err[256];
    dnn_sil_t *s = dnn_sil_new(&cfg, err, sizeof err);
    CHECK(s != NULL);
    double w[DNN_SIL_HEAD_FEATS + 1] = {0};
    CHECK(DNN_SIL_HEAD_FEATS == 30);
    w[0] = 0.2, w[25] = -0.9, w[26] = 0.35, w[27] = -0.4, w[28] = 0.7, w[29] = -1.1, w[30] = 0.25;
    CHECK(dnn_sil_set_head(s, w, 0, err, sizeof err) == 0);
    size_t n;
    float *x = noise_with_tone(41, &n);
    CHECK(dnn_sil_push_audio(s, x, n) == 0);
    static double hps[400], af[400];
    double score, P = NAN, speech = NAN;
    long nconf = 0;
    dnn_sil_cues_t c;
    int k, defs = 1, exact = 1, noise0 = 1, tone4 = 1, after = 1, seen_conf = 0;
    for (k = 0; k < 400; k++) {
        double post = k % 9 == 4 ? 0.01 : 0.6;
        if (dnn_sil_next(s, post, &score, &c, err, sizeof err))
            break;
        double e = c.energy_db, pw = pow(10, e / 10);
        P = isnan(P) ? pw : 0.7 * P + 0.3 * pw;
        hps[k] = 10 * log10(P);
        double N = hps[k];
        for (int i = k; i >= 0 && i > k - 150; i--)
            N = fmin(N, hps[i]);
        if (log(post / (1 - post)) < -3) {
            nconf++;
            speech = isnan(speech) ? e : speech + (e - speech) / (double)(nconf < 20 ? nconf : 20);
            seen_conf = 1;
        }
        af[k] = fmin(fmax((e - N) / 10, -1), 6);
        double mx20 = af[k], mx5 = af[k], mn5 = 0;
        int n5 = 0;
        for (int i = k; i >= 0 && i > k - 20; i--) {
            mx20 = fmax(mx20, af[i]);
            if (i > k - 5)
                mx5 = fmax(mx5, af[i]), mn5 += af[i], n5++;
        }
        defs &= fabs(c.head[25] - af[k]) < 1e-9 && fabs(c.head[27] - mx20) < 1e-9;
        defs &= fabs(c.head[28] - mn5 / n5) < 1e-9 && fabs(c.head[30] - mx5) < 1e-9;
        defs &= fabs(c.head[29] - fmin(fmax((hps[k] - N) / 10, -1), 6)) < 1e-9;
        if (seen_conf)
            defs &= fabs(c.head[26] - fmin(fmax((speech - N) / 10, 0), 8)) < 1e-9;
        defs &= c.head[26] >= 0 && c.head[26] <= 8;
        double z = w[0];
        for (int i = 25; i <= 30; i++)
            z += w[i] * c.head[i];
        exact &= fabs(score - 1 / (1 + exp(-z))) < 1e-12;
        /* Window k covers samples [160 k, 160 k + 400); the tone is [16000, 24000). */
        if (k >= 5 && 160 * k + 400 <= 16000)
            noise0 &= fabs(c.head[25]) < 0.3;
        if (160 * k >= 16000 && 160 * k + 400 <= 24000)
            tone4 &= fabs(c.head[25] - 4) < 0.3;
        if (160 * k >= 24000 + 160 && 160 * k <= 24000 + 480)
            after &= fabs(c.head[25]) < 0.3 && c.head[29] > 2;
    }
    CHECK(k > 180 && nconf > 20);
    CHECK(defs);
    CHECK(exact);
    CHECK(noise0 && tone4 && after);
    /* The floor by minimum statistics: noise at -34 dB for 1 s, then 20 dB louder for 3 s. */
    size_t m = 16000 * 4;
    float *y = malloc(sizeof(float) * m);
    CHECK(y != NULL);
    rng_t r;
    rng_seed(&r, 43);
    for (size_t i = 0; i < m; i++)
        y[i] = (float)((i < 16000 ? 0.02 : 0.2) * sqrt(3.0) * (2 * rng_uniform(&r) - 1));
    dnn_sil_reset(s);
    CHECK(dnn_sil_push_audio(s, y, m) == 0);
    int step = 100; /* the first window wholly in the louder noise: 160 k >= 16000 */
    double at140 = NAN, at160 = NAN;
    for (k = 0; dnn_sil_next(s, 0.6, &score, &c, err, sizeof err) == 0; k++) {
        if (k == step + 140)
            at140 = c.head[25];
        if (k == step + 160)
            at160 = c.head[25];
    }
    CHECK(fabs(at140 - 2) < 0.3 && fabs(at160) < 0.3);
    /* Session 10's layout: a 2-unit head of 24 features and the same padded with zeros. */
    const int F2 = DNN_SIL_HEAD_FEATS_V2 + 1, F = DNN_SIL_HEAD_FEATS + 1;
    double w2[2 * (DNN_SIL_HEAD_FEATS_V2 + 2) + 1], wp[DNN_SIL_HEAD_WEIGHTS(2)] = {0};
    for (int i = 0; i < 2 * (DNN_SIL_HEAD_FEATS_V2 + 2) + 1; i++)
        w2[i] = 0.05 * sin(0.7 * i + 0.4);
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < F2; i++)
            wp[F * j + i] = w2[F2 * j + i];
    for (int j = 0; j <= 2; j++)
        wp[F * 2 + j] = w2[F2 * 2 + j];
    dnn_sil_t *a = dnn_sil_new(&cfg, err, sizeof err), *b = dnn_sil_new(&cfg, err, sizeof err);
    CHECK(a && b);
    CHECK(dnn_sil_set_head_v2(a, w2, 2, err, sizeof err) == 0);
    CHECK(dnn_sil_set_head(b, wp, 2, err, sizeof err) == 0);
    CHECK(dnn_sil_push_audio(a, x, n) == 0 && dnn_sil_push_audio(b, x, n) == 0);
    double sa, sb;
    int same = 1, differs = 0;
    for (k = 0; dnn_sil_next(a, 0.3 + 0.002 * k, &sa, &c, err, sizeof err) == 0; k++) {
        CHECK(dnn_sil_next(b, 0.3 + 0.002 * k, &sb, NULL, err, sizeof err) == 0);
        same &= sa == sb;
        differs |= c.head[25] != 0; /* f25.. are computed, they weigh 0 */
    }
    CHECK(k > 180 && same && differs);
    w2[5] = INFINITY;
    CHECK(dnn_sil_set_head_v2(a, w2, 2, err, sizeof err) == AVF_EARG && strstr(err, "weight 5"));
    free(x);
    free(y);
    dnn_sil_free(a);
    dnn_sil_free(b);
    dnn_sil_free(s);
}

static void test_config_errors(void)
{
    dnn_sil_config_t c = dnn_sil_default_config();
    dnn_sil_t *s;
    char err[256];
    c.hold = 1;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    CHECK(strstr(err, "hold 1"));
    c = dnn_sil_default_config();
    c.w_snr = NAN;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    c = dnn_sil_default_config();
    c.rise_db = -1;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    c = dnn_sil_default_config();
    c.w_gate = 1;
    c.gate_db = 6;
    c.gate_frames = 2.5;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "gate 6 dB over 2.5"));
    c.gate_frames = 0; /* without the gate its parameters are not looked at */
    c.w_gate = 0;
    CHECK((s = dnn_sil_new(&c, err, sizeof err)) != NULL);
    dnn_sil_free(s);
    c = dnn_sil_default_config();
    c.w_level = 101;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "level weight 101"));
    c = dnn_sil_default_config();
    c.w_recent = -1;
    c.recent_frames = 101;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "over 101 windows"));
    c.recent_frames = 2.5;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "over 2.5 windows"));
    c.recent_frames = 0;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    c.w_recent = 0; /* off: its span is not looked at */
    CHECK((s = dnn_sil_new(&c, err, sizeof err)) != NULL);
    dnn_sil_free(s);
    c = dnn_sil_default_config();
    c.w_recent = NAN;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    /* Off, a span or gate level is not range-checked, but NaN/Inf is still refused (the fuzz
     * target option_files found "...,0,nan,2" accepted with the gate off). */
    c = dnn_sil_default_config();
    c.w_gate = 0;
    c.gate_db = NAN;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "gate nan dB"));
    c.gate_db = 6;
    c.gate_frames = INFINITY;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)));
    c = dnn_sil_default_config();
    c.w_recent = 0;
    c.recent_frames = NAN;
    CHECK(!(s = dnn_sil_new(&c, err, sizeof err)) && strstr(err, "over nan windows"));
    c = dnn_sil_default_config();
    CHECK((s = dnn_sil_new(&c, err, sizeof err)) != NULL);
    dnn_sil_free(s);
}

/* dnn-pspp's option lists (dnn_sil_config_parse, dnn_sil_head_parse, issue 12): the counts the
 * options take, each element a whole number (garbage after one, an empty one, an overflow, a
 * NUL byte refused), the list quoted escaped; NaN passes the parse and dnn_sil_new or
 * dnn_sil_set_head refuses it. */
static void test_option_parse(void)
{
    dnn_sil_config_t c;
    char err[512];
    const char *l6 = "0,1,-1,0,0.02,0";
    CHECK(dnn_sil_config_parse(l6, strlen(l6), &c, err, sizeof err) == 0);
    CHECK(c.w_snr == -1 && c.rise_db == 0.02 && c.w_gate == 0 && c.gate_db == 6 &&
          c.gate_frames == 3 && c.w_recent == 0 && c.recent_frames == 20);
    const char *l12 = "0,0,0,0,0.02,0,0,0,6,3,-3,20";
    CHECK(dnn_sil_config_parse(l12, strlen(l12), &c, err, sizeof err) == 0 && c.w_recent == -3);
    const char *lnan = "nan,1,0,0,0.02,0";
    CHECK(dnn_sil_config_parse(lnan, strlen(lnan), &c, err, sizeof err) == 0 && isnan(c.bias));
    CHECK(!dnn_sil_new(&c, err, sizeof err) && strstr(err, "must be finite"));
    static const struct {
        const char *s;
        size_t len;
        const char *want;
    } bad[] = {
        {"1,2", 3, "got '1,2'"},
        {"0,1,0,0,0.02,0x", 15, "got '0,1,0,0,0.02,0x': number 6 '0x' is not a number"},
        {"0,1,0,0,0.02,", 13, "number 6 '' is not a number"},
        {"1,2,3,4,5,6,7,8,9,10,11,12,13", 29, "over 12 numbers"},
        {"1e999,1,0,0,0.02,0", 18, "number 1 '1e999' is out of range"},
        {"0,1\x01,0,0,0.02,0", 15, "got '0,1\\x01,0,0,0.02,0': number 2 '1\\x01' is not"},
        {"0,1\0,0,0,0.02,0", 15, "a NUL byte"},
        {"", 0, "got ''"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        err[0] = 0;
        CHECK(dnn_sil_config_parse(bad[i].s, bad[i].len, &c, err, sizeof err) == AVF_EARG);
        if (!strstr(err, bad[i].want))
            printf("  config case %zu: %s\n", i, err);
        CHECK(strstr(err, "wants six numbers") && strstr(err, bad[i].want));
    }
    /* a huge list: refused after 13 elements, its quote cut */
    static char huge[1 << 20];
    for (size_t i = 0; i < sizeof huge; i += 2)
        huge[i] = '1', huge[i + 1] = ',';
    CHECK(dnn_sil_config_parse(huge, sizeof huge - 1, &c, err, sizeof err) == AVF_EARG &&
          strstr(err, "1,1,1,...'") && strlen(err) < 300);

    static double w[DNN_SIL_HEAD_WEIGHTS(DNN_SIL_HEAD_MAX_HIDDEN)];
    const int max = (int)(sizeof w / sizeof *w);
    int hidden, layout;
    char list[20000];
    size_t k = 0;
    for (int i = 0; i < DNN_SIL_HEAD_FEATS + 1; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%d", i ? "," : "", i);
    CHECK(dnn_sil_head_parse(list, k, w, max, &hidden, &layout, err, sizeof err) == 0 &&
          hidden == 0 && layout == 0 && w[30] == 30);
    k = (size_t)snprintf(list, sizeof list, "v1:");
    for (int i = 0; i < 2 * (DNN_SIL_HEAD_FEATS_V1 + 2) + 1; i++)
        k += (size_t)snprintf(list + k, sizeof list - k, "%s%d", i ? "," : "", i);
    CHECK(dnn_sil_head_parse(list, k, w, max, &hidden, &layout, err, sizeof err) == 0 &&
          hidden == 2 && layout == 1 && w[40] == 40);
    k = (size_t)snprintf(list, sizeof list, "0");
    for (int i = 0; i < 65 * (DNN_SIL_HEAD_FEATS_V1 + 2); i++)
        k += (size_t)snprintf(list + k, sizeof list - k, ",0");
    CHECK(dnn_sil_head_parse(list, k, w, max, &hidden, &layout, err, sizeof err) == AVF_EARG);
    memcpy(list, "v1:", 3); /* 65 hidden units of the v1 layout: too many */
    CHECK(dnn_sil_head_parse(list, k, w, max, &hidden, &layout, err, sizeof err) == AVF_EARG &&
          strstr(err, "wants after 'v1:' 19 numbers") && hidden == 0);
    static const struct {
        const char *s, *want;
    } hbad[] = {
        {"1,2,3", "wants 31 numbers (bias and 30 weights) or H x 32 + 1 (H = 1..64 hidden units), got '1,2,3'"},
        {"v2:1,2,3", "wants after 'v2:' 25 numbers"},
        {"v3:1,2,3", "number 1 'v3:1' is not a number"},
        {"1,2,3x", "number 3 '3x' is not a number"},
        {"1,,3", "number 2 '' is not a number"},
        {"1,1e400", "number 2 '1e400' is out of range"},
        {"1,\xff\x1b[2J", "got '1,\\xff\\x1b[2J': number 2 '\\xff\\x1b[2J' is not"},
    };
    for (size_t i = 0; i < sizeof hbad / sizeof *hbad; i++) {
        err[0] = 0;
        int rc = dnn_sil_head_parse(hbad[i].s, strlen(hbad[i].s), w, max, &hidden, &layout, err,
                                    sizeof err);
        if (!strstr(err, hbad[i].want))
            printf("  head case %zu: %s\n", i, err);
        CHECK(rc == AVF_EARG && strstr(err, hbad[i].want));
    }
}

/* Class names: every phone x state round-trips; bare phones; what is not a class. */
static void test_class_names(void)
{
    char nm[32];
    int id, st, all = 1;
    for (int p = 0; p < PHONE_COUNT; p++)
        for (int s = 0; s <= PHONE_STATES; s++) {
            all &= phoneset_class_name(p, s, nm, sizeof nm) == 0;
            all &= phoneset_parse_class(nm, &id, &st) == 0 && id == p && st == s;
        }
    CHECK(all);
    CHECK(phoneset_class_name(0, 2, nm, sizeof nm) == 0 && !strcmp(nm, "sil_2"));
    CHECK(phoneset_parse_class("zh_3", &id, &st) == 0 && id == phoneset_id("zh") && st == 3);
    CHECK(phoneset_parse_class("sil", &id, &st) == 0 && id == PHONE_SIL && st == 0);
    CHECK(phoneset_parse_class("aa_4", &id, &st) == -1);
    CHECK(phoneset_parse_class("aa_0", &id, &st) == -1);
    CHECK(phoneset_parse_class("qq_1", &id, &st) == -1);
    CHECK(phoneset_parse_class("_1", &id, &st) == -1);
    CHECK(phoneset_parse_class("", &id, &st) == -1);
    CHECK(phoneset_parse_class("silence_1", &id, &st) == -1);
    CHECK(phoneset_class_name(PHONE_COUNT, 1, nm, sizeof nm) == -1 && !nm[0]);
    CHECK(phoneset_class_name(1, 4, nm, sizeof nm) == -1);
}

int main(void)
{
    RUN(test_window_count);
    RUN(test_cues);
    RUN(test_noise_floor);
    RUN(test_weights_and_hold);
    RUN(test_chunking_and_reset);
    RUN(test_level_and_gate);
    RUN(test_recent_level);
    RUN(test_silence_head);
    RUN(test_silence_head_hidden);
    RUN(test_silence_head_v2);
    RUN(test_silence_head_v3);
    RUN(test_config_errors);
    RUN(test_option_parse);
    RUN(test_class_names);
    CHECK_EXIT();
}
