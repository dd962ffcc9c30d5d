/* lib/align: forced alignment on synthetic posteriors built from a known segmentation
 * (peaked at the right class, with noise), optional silences, errors, scores, flite words. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "align/align.h"
#include "check.h"
#include "phone/phone.h"

#define NC (PHONE_COUNT * ALIGN_STATES)

static uint64_t rng = 88172645463325252ull;
static double urand(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static int class_of[NC];
static void identity_map(void)
{
    for (int i = 0; i < NC; i++)
        class_of[i] = i;
}

/* Posteriors for a true class sequence: the right class gets peak in [lo, hi], the rest is
 * spread at random over the other classes. */
static void make_post(const int *truth, int T, double lo, double hi, float *post)
{
    for (int t = 0; t < T; t++) {
        float *p = post + (size_t)t * NC;
        double peak = lo + (hi - lo) * urand(), sum = 0;
        for (int c = 0; c < NC; c++)
            sum += p[c] = (float)(urand() * urand());
        for (int c = 0; c < NC; c++)
            p[c] = (float)((1 - peak) * p[c] / sum);
        p[truth[t]] += (float)peak;
    }
}

/* A known path: units' state durations (0 for a skipped optional unit's states). Fills
 * truth[] classes and returns T. */
static int lay_out(const align_unit_t *units, int n_units, const int dur[][ALIGN_STATES],
                   int *truth)
{
    int T = 0;
    for (int u = 0; u < n_units; u++)
        for (int k = 0; k < ALIGN_STATES; k++)
            for (int d = 0; d < dur[u][k]; d++)
                truth[T++] = units[u].phone * ALIGN_STATES + k;
    return T;
}

static float post[4000 * NC], scores[4000 * NC];
static align_seg_t segs[4000];

static void viterbi_recovers_boundaries(void)
{
    identity_map();
    /* "hh ah l ow | w er l d" with edge and between silences. */
    int ph[] = {phoneset_id("hh"), phoneset_id("ah"), phoneset_id("l"), phoneset_id("ow"),
                phoneset_id("w"),  phoneset_id("er"), phoneset_id("l"), phoneset_id("d")};
    int wl[] = {4, 4};
    align_unit_t units[16];
    size_t nu;
    char err[256];
    CHECK(!align_units_build(ph, wl, 2, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 16, &nu,
                             err, sizeof err));
    CHECK(nu == 11);
    for (int trial = 0; trial < 20; trial++) {
        int dur[11][ALIGN_STATES], truth[400];
        for (int u = 0; u < 11; u++)
            for (int k = 0; k < ALIGN_STATES; k++)
                dur[u][k] = 1 + (int)(urand() * 8);
        /* Trial parity: the middle silence is present or absent. */
        if (trial % 2)
            dur[5][0] = dur[5][1] = dur[5][2] = 0;
        int T = lay_out(units, 11, dur, truth);
        make_post(truth, T, 0.25, 0.7, post);
        CHECK(!align_scores(post, T, NC, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, scores, err,
                            sizeof err));
        align_config_t cfg;
        align_config_default(&cfg);
        size_t ns;
        double lp;
        CHECK(!align_viterbi(scores, T, NC, class_of, units, nu, &cfg, segs, 400, &ns, &lp, err,
                             sizeof err));
        CHECK(isfinite(lp));
        /* Segments tile [0, T) and every state of each kept unit appears in order. */
        int t = 0, seg = 0;
        for (int u = 0; u < 11; u++) {
            if (!dur[u][0])
                continue;
            for (int k = 0; k < ALIGN_STATES; k++, seg++) {
                CHECK((size_t)seg < ns);
                CHECK(segs[seg].unit == u);
                CHECK(segs[seg].state == k + 1);
                CHECK(segs[seg].phone == units[u].phone);
                CHECK(abs(segs[seg].start - t) <= 1);
                CHECK(segs[seg].n_frames >= 1);
                t += dur[u][k];
            }
        }
        CHECK((size_t)seg == ns);
        CHECK(segs[0].start == 0);
        CHECK(segs[ns - 1].start + segs[ns - 1].n_frames == T);
        for (size_t i = 1; i < ns; i++)
            CHECK(segs[i].start == segs[i - 1].start + segs[i - 1].n_frames);
    }
}

static void optional_silence_only_where_posteriors_say(void)
{
    identity_map();
    /* Three words; truth: no leading silence, a pause after word 1 only, a trailing one. */
    int ph[] = {phoneset_id("k"), phoneset_id("ae"), phoneset_id("t"), phoneset_id("s"),
                phoneset_id("ae"), phoneset_id("t"), phoneset_id("m"), phoneset_id("ae"),
                phoneset_id("t")};
    int wl[] = {3, 3, 3};
    align_unit_t units[16];
    size_t nu;
    char err[256];
    CHECK(!align_units_build(ph, wl, 3, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 16, &nu,
                             err, sizeof err));
    CHECK(nu == 13); /* sil k ae t sil s ae t sil m ae t sil */
    int dur[13][ALIGN_STATES], truth[400];
    for (int u = 0; u < 13; u++)
        for (int k = 0; k < ALIGN_STATES; k++)
            dur[u][k] = units[u].phone == PHONE_SIL ? 6 : 3;
    for (int k = 0; k < ALIGN_STATES; k++)
        dur[0][k] = dur[8][k] = 0;
    int T = lay_out(units, 13, dur, truth);
    make_post(truth, T, 0.3, 0.6, post);
    CHECK(!align_scores(post, T, NC, ALIGN_PRIOR_MEAN, NULL, 1e-10, scores, err, sizeof err));
    align_config_t cfg;
    align_config_default(&cfg);
    size_t ns;
    CHECK(!align_viterbi(scores, T, NC, class_of, units, nu, &cfg, segs, 400, &ns, NULL, err,
                         sizeof err));
    int seen[13] = {0};
    for (size_t i = 0; i < ns; i++)
        seen[segs[i].unit]++;
    for (int u = 0; u < 13; u++)
        CHECK(seen[u] == (dur[u][0] ? ALIGN_STATES : 0));
    CHECK(segs[0].phone == phoneset_id("k"));
    CHECK(segs[ns - 1].phone == PHONE_SIL);
    CHECK(ns == (13 - 2) * ALIGN_STATES);

    /* The same speech, silences required: every silence gets its 3 frames anyway. */
    CHECK(!align_units_build(ph, wl, 3, ALIGN_SIL_REQUIRED, ALIGN_SIL_REQUIRED, units, 16, &nu,
                             err, sizeof err));
    CHECK(align_min_frames(units, nu) == 13 * 3);
    CHECK(!align_viterbi(scores, T, NC, class_of, units, nu, &cfg, segs, 400, &ns, NULL, err,
                         sizeof err));
    CHECK(ns == 13 * ALIGN_STATES);
}

static void whole_phone_classes(void)
{
    /* 40 classes, one per phone: all three states score the same class. */
    for (int i = 0; i < NC; i++)
        class_of[i] = i / ALIGN_STATES;
    int ph[] = {phoneset_id("b"), phoneset_id("iy"), phoneset_id("n")};
    int wl[] = {3};
    align_unit_t units[8];
    size_t nu;
    char err[256];
    CHECK(!align_units_build(ph, wl, 1, ALIGN_SIL_REQUIRED, ALIGN_SIL_NONE, units, 8, &nu, err,
                             sizeof err));
    CHECK(nu == 5);
    int len[5] = {10, 7, 15, 9, 12}, T = 0;
    static float p40[200 * PHONE_COUNT], s40[200 * PHONE_COUNT];
    for (int u = 0; u < 5; u++)
        for (int d = 0; d < len[u]; d++, T++) {
            for (int c = 0; c < PHONE_COUNT; c++)
                p40[T * PHONE_COUNT + c] = 0.4f / (PHONE_COUNT - 1);
            p40[T * PHONE_COUNT + units[u].phone] = 0.6f;
        }
    CHECK(!align_scores(p40, T, PHONE_COUNT, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, s40, err,
                        sizeof err));
    align_config_t cfg;
    align_config_default(&cfg);
    size_t ns;
    CHECK(!align_viterbi(s40, T, PHONE_COUNT, class_of, units, nu, &cfg, segs, 200, &ns, NULL,
                         err, sizeof err));
    CHECK(ns == 15);
    int t = 0;
    for (int u = 0; u < 5; u++) {
        CHECK(segs[u * 3].start == t);
        t += len[u];
        CHECK(segs[u * 3 + 2].start + segs[u * 3 + 2].n_frames == t);
    }
}

static void transcript_longer_than_audio_fails(void)
{
    identity_map();
    int ph[] = {phoneset_id("s"), phoneset_id("t"), phoneset_id("aa"), phoneset_id("p")};
    int wl[] = {4};
    align_unit_t units[8];
    size_t nu, ns = 99;
    char err[256] = "";
    CHECK(!align_units_build(ph, wl, 1, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 8, &nu,
                             err, sizeof err));
    CHECK(align_min_frames(units, nu) == 12);
    for (int i = 0; i < 11 * NC; i++)
        scores[i] = -5;
    align_config_t cfg;
    align_config_default(&cfg);
    int rc = align_viterbi(scores, 11, NC, class_of, units, nu, &cfg, segs, 100, &ns, NULL, err,
                           sizeof err);
    CHECK(rc == ALIGN_ETOOSHORT);
    CHECK(ns == 0);
    CHECK(strstr(err, "at least 12 frames"));
    CHECK(strstr(err, "has 11"));
    /* Exactly enough frames: one per state. */
    CHECK(!align_viterbi(scores, 12, NC, class_of, units, nu, &cfg, segs, 100, &ns, NULL, err,
                         sizeof err));
    CHECK(ns == 12);
    for (size_t i = 0; i < ns; i++)
        CHECK(segs[i].n_frames == 1 && segs[i].start == (int)i);
}

static void bad_arguments(void)
{
    identity_map();
    int ph[] = {phoneset_id("aa")};
    int wl[] = {1}, wl0[] = {0};
    align_unit_t units[4];
    size_t nu, ns;
    char err[256];
    CHECK(align_units_build(ph, wl, 0, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 4, &nu,
                            err, sizeof err) == ALIGN_EARG);
    CHECK(align_units_build(ph, wl0, 1, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 4, &nu,
                            err, sizeof err) == ALIGN_EARG);
    CHECK(align_units_build(ph, wl, 1, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 2, &nu,
                            err, sizeof err) == ALIGN_EARG);
    CHECK(!align_units_build(ph, wl, 1, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 4, &nu,
                             err, sizeof err));
    align_config_t cfg;
    align_config_default(&cfg);
    for (int i = 0; i < 20 * NC; i++)
        scores[i] = -1;
    cfg.self_loop = 1;
    CHECK(align_viterbi(scores, 20, NC, class_of, units, nu, &cfg, segs, 20, &ns, NULL, err,
                        sizeof err) == ALIGN_EARG);
    align_config_default(&cfg);
    class_of[phoneset_id("aa") * 3 + 1] = -1; /* a phone the model lacks */
    CHECK(align_viterbi(scores, 20, NC, class_of, units, nu, &cfg, segs, 20, &ns, NULL, err,
                        sizeof err) == ALIGN_EARG);
    CHECK(strstr(err, "aa state 2"));
    float p[2] = {0.5f, NAN}, s[2];
    CHECK(align_scores(p, 1, 2, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, s, err, sizeof err) ==
          ALIGN_EARG);
    p[1] = 0.5f;
    CHECK(align_scores(p, 1, 2, ALIGN_PRIOR_GIVEN, NULL, 1e-10, s, err, sizeof err) ==
          ALIGN_EARG);
    CHECK(align_scores(p, 1, 2, ALIGN_PRIOR_UNIFORM, NULL, 0, s, err, sizeof err) == ALIGN_EARG);
}

static void scores_and_priors(void)
{
    float p[6] = {0.7f, 0.2f, 0.1f, 0.1f, 0.6f, 0.3f}, s[6], prior[3] = {0.5f, 0.25f, 0.25f};
    char err[256];
    CHECK(!align_scores(p, 2, 3, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, s, err, sizeof err));
    CHECK_NEAR(s[0], log(0.7), 1e-6);
    CHECK_NEAR(s[5], log(0.3), 1e-6);
    CHECK(!align_scores(p, 2, 3, ALIGN_PRIOR_GIVEN, prior, 1e-10, s, err, sizeof err));
    CHECK_NEAR(s[0], log(0.7 / 0.5), 1e-6);
    CHECK_NEAR(s[4], log(0.6 / 0.25), 1e-6);
    CHECK(!align_scores(p, 2, 3, ALIGN_PRIOR_MEAN, NULL, 1e-10, s, err, sizeof err));
    CHECK_NEAR(s[0], log(0.7 / 0.4), 1e-6);
    CHECK_NEAR(s[4], log(0.6 / 0.4), 1e-6);
    CHECK_NEAR(s[2], log(0.1 / 0.2), 1e-6);
    /* A zero posterior is floored, not -inf. */
    float z[2] = {1, 0}, sz[2];
    CHECK(!align_scores(z, 1, 2, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, sz, err, sizeof err));
    CHECK_NEAR(sz[1], log(1e-10), 1e-3);
}

static void beam_keeps_the_best_path(void)
{
    identity_map();
    int ph[] = {phoneset_id("f"), phoneset_id("ao"), phoneset_id("r"), phoneset_id("t"),
                phoneset_id("uw")};
    int wl[] = {3, 2};
    align_unit_t units[16];
    size_t nu;
    char err[256];
    CHECK(!align_units_build(ph, wl, 2, ALIGN_SIL_OPTIONAL, ALIGN_SIL_OPTIONAL, units, 16, &nu,
                             err, sizeof err));
    int dur[8][ALIGN_STATES], truth[400];
    for (size_t u = 0; u < nu; u++)
        for (int k = 0; k < ALIGN_STATES; k++)
            dur[u][k] = 2 + (int)(urand() * 6);
    int T = lay_out(units, (int)nu, dur, truth);
    make_post(truth, T, 0.2, 0.5, post);
    CHECK(!align_scores(post, T, NC, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, scores, err, sizeof err));
    align_config_t cfg;
    align_config_default(&cfg);
    size_t ns, nb;
    double lp, lpb;
    static align_seg_t segb[400];
    CHECK(!align_viterbi(scores, T, NC, class_of, units, nu, &cfg, segs, 400, &ns, &lp, err,
                         sizeof err));
    cfg.beam = 40;
    CHECK(!align_viterbi(scores, T, NC, class_of, units, nu, &cfg, segb, 400, &nb, &lpb, err,
                         sizeof err));
    CHECK(ns == nb);
    CHECK_NEAR(lp, lpb, 1e-9);
    CHECK(!memcmp(segs, segb, ns * sizeof *segs));
}

static void flite_words(void)
{
    int ph[64], wl[16];
    size_t np, nw;
    char err[256];
    CHECK(!align_text_words("Author of the danger trail.", ph, 64, &np, wl, 16, &nw, err,
                            sizeof err));
    CHECK(nw == 5);
    const char *want[] = {"ao", "th", "er", "ah", "v", "dh", "ah", "d", "ey", "n", "jh", "er",
                          "t", "r", "ey", "l"};
    CHECK(np == sizeof want / sizeof *want);
    for (size_t i = 0; i < np; i++)
        CHECK(!strcmp(phoneset_name(ph[i]), want[i]));
    CHECK(wl[0] == 3 && wl[1] == 2 && wl[2] == 2 && wl[3] == 5 && wl[4] == 4);
    /* A clitic stays in its word; punctuation alone has no words. */
    CHECK(!align_text_words("It's", ph, 64, &np, wl, 16, &nw, err, sizeof err));
    CHECK(nw == 1 && np == 3);
    CHECK(align_text_words(" ... ", ph, 64, &np, wl, 16, &nw, err, sizeof err) == ALIGN_ETEXT);
    CHECK(nw == 0);
    CHECK(align_text_words("one two three", ph, 2, &np, wl, 16, &nw, err, sizeof err) ==
          ALIGN_ETOOBIG);
}

int main(void)
{
    RUN(viterbi_recovers_boundaries);
    RUN(optional_silence_only_where_posteriors_say);
    RUN(whole_phone_classes);
    RUN(transcript_longer_than_audio_fails);
    RUN(bad_arguments);
    RUN(scores_and_priors);
    RUN(beam_keeps_the_best_path);
    RUN(flite_words);
    CHECK_EXIT();
}
