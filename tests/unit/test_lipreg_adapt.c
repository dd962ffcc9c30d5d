/* lib/lipreg/adapt: the per-user map of the audio half against closed-form answers of the
 * weighted ridge regression written in adapt.h: identity before any data; an exact affine
 * speaker (y = 1.5 x + 0.1) is recovered; the prior is P pseudo-frames of the identity, so P
 * equal to the data's count on y = 2 x gives the pooled slope 1.5; frames with low c^v or
 * silence teach nothing; forgetting (tau) follows a speaker who changes; non-finite pairs are
 * skipped; output is clamped to [0, 1]; bad options are refused with a message. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "lipreg/adapt.h"

#define N 3

static uint64_t rs = 0x2545f4914f6cdd1dull;
static double ur(void)
{
    rs ^= rs << 13, rs ^= rs >> 7, rs ^= rs << 17;
    return (rs >> 11) * (1.0 / 9007199254740992.0);
}

static lipreg_adapt_t *make(float tau, float prior, float learn_cv)
{
    lipreg_adapt_opts_t o;
    lipreg_adapt_opts_default(&o);
    o.tau_ms = tau, o.prior = prior, o.learn_cv = learn_cv;
    char err[256];
    return lipreg_adapt_new(N, &o, err, sizeof err);
}

static void identity_before_data(void)
{
    lipreg_adapt_t *a = make(0, 50, 0.8f);
    CHECK(a);
    float x[N] = {0.0f, 0.3f, 0.9f}, y[N];
    lipreg_adapt_apply(a, x, y);
    for (int j = 0; j < N; j++)
        CHECK_NEAR(y[j], x[j], 1e-7);
    float g, b;
    lipreg_adapt_map(a, 1, &g, &b);
    CHECK_NEAR(g, 1, 1e-9);
    CHECK_NEAR(b, 0, 1e-9);
    CHECK_NEAR(lipreg_adapt_frames(a), 0, 0);
    lipreg_adapt_free(a);
}

/* y_j = 1.5 x_j + 0.1 on 2000 trusted frames, prior 1 frame: the map is that line (the prior's
 * pull is about 1/2000 of the way back to the identity). */
static void recovers_an_affine_speaker(void)
{
    lipreg_adapt_t *a = make(0, 1, 0.8f);
    CHECK(a);
    for (int t = 0; t < 2000; t++) {
        float x[N], y[N];
        for (int j = 0; j < N; j++)
            x[j] = (float)(0.5 * ur()), y[j] = 1.5f * x[j] + 0.1f;
        CHECK(lipreg_adapt_observe(a, x, y, 1.0f, 0.9f, 3) == 1);
    }
    CHECK_NEAR(lipreg_adapt_frames(a), 2000, 1e-9);
    for (uint32_t j = 0; j < N; j++) {
        float g, b;
        lipreg_adapt_map(a, j, &g, &b);
        CHECK_NEAR(g, 1.5, 2e-3);
        CHECK_NEAR(b, 0.1, 1e-3);
    }
    float x[N] = {0.2f, 0.4f, 0.0f}, y[N];
    lipreg_adapt_apply(a, x, y);
    CHECK_NEAR(y[0], 0.4, 2e-3);
    CHECK_NEAR(y[1], 0.7, 2e-3);
    CHECK_NEAR(y[2], 0.1, 2e-3);
    lipreg_adapt_free(a);
}

/* P pseudo-frames with the data's own x moments on which y = x, pooled with P real frames on
 * which y = 2 x: least squares through the pooled points gives slope 1.5 and offset 0. */
static void prior_is_identity_pseudo_frames(void)
{
    lipreg_adapt_t *a = make(0, 400, 0.5f);
    CHECK(a);
    for (int t = 0; t < 400; t++) {
        float x[N], y[N];
        for (int j = 0; j < N; j++)
            x[j] = (float)(0.1 + 0.4 * ur()), y[j] = 2 * x[j];
        lipreg_adapt_observe(a, x, y, 1.0f, 0.6f, 1);
    }
    float g, b;
    lipreg_adapt_map(a, 0, &g, &b);
    CHECK_NEAR(g, 1.5, 2e-3);
    CHECK_NEAR(b, 0, 1e-3);
    lipreg_adapt_free(a);
}

static void learns_only_trusted_speech(void)
{
    lipreg_adapt_t *a = make(0, 1, 0.8f);
    CHECK(a);
    float x[N] = {0.2f, 0.3f, 0.4f}, y[N] = {0.6f, 0.9f, 1.0f};
    for (int t = 0; t < 100; t++) {
        CHECK(lipreg_adapt_observe(a, x, y, 1.0f, 0.79f, 1) == 0); /* c^v below learn_cv */
        CHECK(lipreg_adapt_observe(a, x, y, 0.0f, 0.95f, 1) == 0); /* silence */
        CHECK(lipreg_adapt_observe(a, x, NULL, 1.0f, 0.95f, 1) == 0); /* no FIT */
    }
    float out[N];
    lipreg_adapt_apply(a, x, out);
    for (int j = 0; j < N; j++)
        CHECK_NEAR(out[j], x[j], 1e-7);
    float bad[N] = {0.2f, NAN, 0.4f};
    CHECK(lipreg_adapt_observe(a, bad, y, 1.0f, 0.95f, 1) == 0);
    CHECK(lipreg_adapt_observe(a, x, bad, 1.0f, 0.95f, 1) == 0);
    CHECK_NEAR(lipreg_adapt_frames(a), 0, 0);
    lipreg_adapt_free(a);
}

/* tau 100 ms: 1000 frames of y = 2 x, then 300 frames (3 s, 30 time constants) of y = x: the
 * old speaker weighs exp(-30) of the new one, so the gain is back at 1; without forgetting it
 * stays near the pooled (1000 * 2 + 300 * 1) / 1300-ish slope, well above 1.5. */
static void forgetting_follows_a_change(void)
{
    lipreg_adapt_t *f = make(100, 1, 0.5f), *k = make(0, 1, 0.5f);
    CHECK(f && k);
    for (int t = 0; t < 1300; t++) {
        float x[N], y[N];
        for (int j = 0; j < N; j++)
            x[j] = (float)(0.1 + 0.4 * ur()), y[j] = (t < 1000 ? 2.0f : 1.0f) * x[j];
        lipreg_adapt_observe(f, x, y, 1.0f, 0.9f, 1);
        lipreg_adapt_observe(k, x, y, 1.0f, 0.9f, 1);
    }
    float gf, bf, gk, bk;
    lipreg_adapt_map(f, 2, &gf, &bf);
    lipreg_adapt_map(k, 2, &gk, &bk);
    CHECK_NEAR(gf, 1.0, 2e-3);
    CHECK(gk > 1.6);
    /* the weighted frame count of the forgetting map is the geometric sum 1/(1 - lambda) */
    CHECK_NEAR(lipreg_adapt_frames(f), 1.0 / (1.0 - exp(-10.0 / 100.0)), 0.05);
    lipreg_adapt_reset(k);
    lipreg_adapt_map(k, 2, &gk, &bk);
    CHECK_NEAR(gk, 1, 1e-9);
    lipreg_adapt_free(f);
    lipreg_adapt_free(k);
}

static void output_is_clamped(void)
{
    lipreg_adapt_t *a = make(0, 1, 0.5f);
    CHECK(a);
    for (int t = 0; t < 500; t++) {
        float x[N], y[N];
        for (int j = 0; j < N; j++)
            x[j] = (float)(0.5 * ur()), y[j] = 3 * x[j] - 0.2f;
        lipreg_adapt_observe(a, x, y, 1.0f, 0.9f, 1);
    }
    float x[N] = {0.0f, 0.5f, 0.1f}, out[N];
    lipreg_adapt_apply(a, x, out);
    CHECK_NEAR(out[0], 0, 0);
    CHECK_NEAR(out[1], 1, 0);
    CHECK_NEAR(out[2], 0.1, 2e-3);
    lipreg_adapt_free(a);
}

static void bad_options(void)
{
    lipreg_adapt_opts_t o;
    lipreg_adapt_opts_default(&o);
    char err[256] = "";
    o.prior = 0;
    CHECK(!lipreg_adapt_new(N, &o, err, sizeof err));
    CHECK(strstr(err, "prior"));
    lipreg_adapt_opts_default(&o);
    o.tau_ms = -1;
    err[0] = 0;
    CHECK(!lipreg_adapt_new(N, &o, err, sizeof err));
    CHECK(strstr(err, "time constant"));
    lipreg_adapt_opts_default(&o);
    err[0] = 0;
    CHECK(!lipreg_adapt_new(0, &o, err, sizeof err));
    CHECK(err[0]);
}

int main(void)
{
    RUN(identity_before_data);
    RUN(recovers_an_affine_speaker);
    RUN(prior_is_identity_pseudo_frames);
    RUN(learns_only_trusted_speech);
    RUN(forgetting_follows_a_change);
    RUN(output_is_clamped);
    RUN(bad_options);
    CHECK_EXIT();
}
