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

/* ---- transitions decide: an independent exhaustive search, and hand-derived answers ---- */

/* Every path of the HMM described in align.h, enumerated: states s = unit * 3 + k; from s the
 * path stays (log self_loop), moves to s + 1 (log(1 - self_loop), times sil_prob when s + 1
 * enters an optional unit) or, from a unit's last state, jumps over an optional next unit to
 * the first state of the one after (log(1 - self_loop) + log(1 - sil_prob)). It starts in
 * unit 0 (log sil_prob if that is optional) or past an optional unit 0 (log(1 - sil_prob)),
 * and ends in the last unit's last state or, past an optional last unit, the state before. */
typedef struct {
    const float *sc;
    const align_unit_t *u;
    int n_units, T;
    double ls, ln, lsil, lnosil;
    double best;
    int path[64], best_path[64];
} brute_t;

static void brute_from(brute_t *b, int t, int s, double v)
{
    int S = b->n_units * ALIGN_STATES;
    b->path[t] = s;
    v += b->sc[(size_t)t * NC + b->u[s / ALIGN_STATES].phone * ALIGN_STATES + s % ALIGN_STATES];
    if (t == b->T - 1) {
        int end_ok = s == S - 1 || (b->u[b->n_units - 1].optional && s == S - 1 - ALIGN_STATES);
        if (end_ok && v > b->best) {
            b->best = v;
            memcpy(b->best_path, b->path, sizeof b->path);
        }
        return;
    }
    brute_from(b, t + 1, s, v + b->ls);
    if (s + 1 < S) {
        int u1 = (s + 1) / ALIGN_STATES;
        brute_from(b, t + 1, s + 1,
                   v + b->ln + ((s + 1) % ALIGN_STATES == 0 && b->u[u1].optional ? b->lsil : 0));
    }
    if (s % ALIGN_STATES == ALIGN_STATES - 1 && s + 1 + ALIGN_STATES < S &&
        b->u[(s + 1) / ALIGN_STATES].optional)
        brute_from(b, t + 1, s + 1 + ALIGN_STATES, v + b->ln + b->lnosil);
}

static double brute_best(const float *sc, int T, const align_unit_t *u, int n_units,
                         double self_loop, double sil_prob, int *best_path)
{
    brute_t b = {sc, u, n_units, T, log(self_loop), log(1 - self_loop), log(sil_prob),
                 log(1 - sil_prob), -INFINITY, {0}, {0}};
    if (u[0].optional) {
        brute_from(&b, 0, 0, b.lsil);
        brute_from(&b, 0, ALIGN_STATES, b.lnosil);
    } else {
        brute_from(&b, 0, 0, 0);
    }
    memcpy(best_path, b.best_path, sizeof b.best_path);
    return b.best;
}

/* Broad, unpeaked posteriors (every class 0.2..1 before normalising): the transitions and the
 * silence probability matter. The aligner's log score and path equal the exhaustive search's
 * for several self-loop / silence probabilities, and those probabilities change the path. */
static void viterbi_equals_exhaustive_search(void)
{
    identity_map();
    int a = phoneset_id("aa"), b = phoneset_id("b"), sil = PHONE_SIL;
    align_unit_t units[] = {{sil, 1, -1}, {a, 0, 0}, {sil, 1, -1}, {b, 0, 1}, {sil, 1, -1}};
    const int T = 12;
    for (int t = 0; t < T; t++) {
        double sum = 0;
        for (int c = 0; c < NC; c++)
            sum += post[t * NC + c] = (float)(0.2 + 0.8 * urand());
        for (int c = 0; c < NC; c++)
            post[t * NC + c] /= (float)sum;
    }
    char err[256];
    CHECK(align_scores(post, T, NC, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, scores, err, sizeof err) == 0);
    const double cfgs[][2] = {{0.6, 0.3}, {0.2, 0.3}, {0.9, 0.3}, {0.2, 0.05}, {0.2, 0.9}, {0.5, 0.5}};
    int distinct = 0, first[64] = {0};
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        align_config_t cfg;
        align_config_default(&cfg);
        cfg.self_loop = cfgs[i][0];
        cfg.sil_prob = cfgs[i][1];
        int want[64];
        double best = brute_best(scores, T, units, 5, cfg.self_loop, cfg.sil_prob, want);
        size_t n;
        double lp;
        CHECK(align_viterbi(scores, T, NC, class_of, units, 5, &cfg, segs, 4000, &n, &lp, err,
                            sizeof err) == 0);
        CHECK_NEAR(lp, best, 1e-4);
        int got[64], t = 0;
        for (size_t k = 0; k < n; k++)
            for (int f = 0; f < segs[k].n_frames; f++)
                got[t++] = segs[k].unit * ALIGN_STATES + segs[k].state - 1;
        CHECK(t == T && !memcmp(got, want, sizeof(int) * T));
        if (i == 0)
            memcpy(first, got, sizeof first);
        else
            distinct += memcmp(first, got, sizeof(int) * T) != 0;
    }
    CHECK(distinct >= 2); /* the probabilities decide the path, not the posteriors alone */
}

/* Flat posteriors: only transitions count. Units aa, optional sil, b over 9 frames. Skipping
 * the silence visits 6 states: 5 moves (one a skip, times 1 - sil_prob) and 3 self-loops;
 * taking it visits 9: 8 moves (one times sil_prob), no self-loop. By hand (natural logs):
 *   self 0.2, sil 0.3:  skip 5 ln .8 + ln .7 + 3 ln .2 = -6.30   take 8 ln .8 + ln .3 = -2.99
 *   self 0.6, sil 0.3:  skip 5 ln .4 + ln .7 + 3 ln .6 = -6.47   take 8 ln .4 + ln .3 = -8.53
 *   self 0.2, sil 0.01: skip 5 ln .8 + ln .99 + 3 ln .2 = -5.95  take 8 ln .8 + ln .01 = -6.39 */
static void flat_posteriors_transitions_decide(void)
{
    identity_map();
    int a = phoneset_id("aa"), b = phoneset_id("b");
    align_unit_t units[] = {{a, 0, 0}, {PHONE_SIL, 1, -1}, {b, 0, 1}};
    const int T = 9;
    for (int i = 0; i < T * NC; i++)
        post[i] = 1.0f / NC;
    char err[256];
    CHECK(align_scores(post, T, NC, ALIGN_PRIOR_UNIFORM, NULL, 1e-10, scores, err, sizeof err) == 0);
    struct { double self, sil, want; int sil_taken; } c[] = {
        {0.2, 0.3, 8 * log(0.8) + log(0.3), 1},
        {0.6, 0.3, 5 * log(0.4) + log(0.7) + 3 * log(0.6), 0},
        {0.2, 0.01, 5 * log(0.8) + log(0.99) + 3 * log(0.2), 0},
    };
    for (int i = 0; i < 3; i++) {
        align_config_t cfg;
        align_config_default(&cfg);
        cfg.self_loop = c[i].self;
        cfg.sil_prob = c[i].sil;
        size_t n;
        double lp;
        CHECK(align_viterbi(scores, T, NC, class_of, units, 3, &cfg, segs, 4000, &n, &lp, err,
                            sizeof err) == 0);
        /* uniform scores are log(1/120) per frame (the prior is uniform too: a constant) */
        double frame = scores[0];
        CHECK_NEAR(lp - T * frame, c[i].want, 1e-4);
        int took = 0;
        for (size_t k = 0; k < n; k++)
            took |= segs[k].unit == 1;
        CHECK(took == c[i].sil_taken);
        CHECK(n == (c[i].sil_taken ? 9u : 6u));
    }
}

/* The phone set the aligner's units use, against schemas/phones.md's table (ids 0..39 in this
 * order); names outside it and ids out of range are refused. */
static void phone_set_matches_schema(void)
{
    static const char *doc[40] = {
        "sil", "aa", "ae", "ah", "ao", "aw", "ay", "b", "ch", "d", "dh", "eh", "er", "ey",
        "f", "g", "hh", "ih", "iy", "jh", "k", "l", "m", "n", "ng", "ow", "oy", "p", "r",
        "s", "sh", "t", "th", "uh", "uw", "v", "w", "y", "z", "zh"};
    CHECK(PHONE_COUNT == 40 && PHONE_SIL == 0);
    for (int i = 0; i < 40; i++) {
        CHECK(phoneset_name(i) && !strcmp(phoneset_name(i), doc[i]));
        CHECK(phoneset_id(doc[i]) == i);
    }
    CHECK(phoneset_name(40) == NULL && phoneset_name(-1) == NULL);
    CHECK(phoneset_id("qq") < 0 && phoneset_id("") < 0 && phoneset_id("AA") < 0);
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

/* dnn-align's transcript reader (align_transcripts_read_fp, issue 12): the non-blank lines,
 * cut at a CR, or the first line alone; a long line, a NUL byte, a control byte refused naming
 * the file, the line and the bytes (escaped). */
static void transcripts_reader(void)
{
    char **it, err[512];
    size_t n;
    static const char text[] = "hello world\r\n\n  \t\nsecond one\tline\nlast";
    FILE *f = fmemopen((void *)text, sizeof text - 1, "r");
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 0, &it, &n, err, sizeof err) == 0);
    fclose(f);
    CHECK(n == 3 && !strcmp(it[0], "hello world") && !strcmp(it[1], "second one\tline") &&
          !strcmp(it[2], "last"));
    align_transcripts_free(it, n);
    f = fmemopen((void *)"\nsecond", 7, "r");
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 1, &it, &n, err, sizeof err) == 0);
    fclose(f);
    CHECK(n == 1 && !strcmp(it[0], ""));
    align_transcripts_free(it, n);
    f = fmemopen((void *)"one\n\001\n", 6, "r"); /* the first line alone is looked at */
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 1, &it, &n, err, sizeof err) == 0 &&
          n == 1 && !strcmp(it[0], "one"));
    fclose(f);
    align_transcripts_free(it, n);
    f = fmemopen((void *)" \n\t\n", 4, "r");
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 0, &it, &n, err, sizeof err) == 0 &&
          n == 0 && !it);
    fclose(f);
    static const struct {
        const char *s;
        size_t len;
        const char *want;
    } bad[] = {
        {"ok\nbye\0 now\nlast\n", 17, "'t.txt' line 2: a NUL byte"},
        {"hi \033[31m there\n", 15, "'t.txt' line 1: control byte \\x1b at byte 4 of 'hi \\x1b[31m there'"},
        {"a\x7f" "b\n", 4, "control byte \\x7f at byte 2 of 'a\\x7fb'"},
        {"x\x01\xff\n", 4, "of 'x\\x01\\xff'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        err[0] = 0;
        f = fmemopen((void *)bad[i].s, bad[i].len, "r");
        int rc = f ? align_transcripts_read_fp(f, "t.txt", 0, &it, &n, err, sizeof err) : -99;
        if (f)
            fclose(f);
        if (!strstr(err, bad[i].want))
            printf("  case %zu: %s\n", i, err);
        CHECK(rc == ALIGN_ETEXT && !it && !n && strstr(err, bad[i].want));
    }
    static char big[ALIGN_TRANSCRIPT_MAX + 10];
    memset(big, 'a', sizeof big);
    big[ALIGN_TRANSCRIPT_MAX] = '\n'; /* a line of exactly the limit is taken */
    f = fmemopen(big, ALIGN_TRANSCRIPT_MAX + 1, "r");
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 0, &it, &n, err, sizeof err) == 0 &&
          n == 1 && strlen(it[0]) == ALIGN_TRANSCRIPT_MAX);
    fclose(f);
    align_transcripts_free(it, n);
    big[ALIGN_TRANSCRIPT_MAX] = 'a';
    f = fmemopen(big, sizeof big, "r");
    CHECK(f && align_transcripts_read_fp(f, "t.txt", 0, &it, &n, err, sizeof err) ==
                   ALIGN_ETEXT && strstr(err, "'t.txt' line 1: longer than 32768 bytes"));
    fclose(f);
}

int main(void)
{
    RUN(viterbi_recovers_boundaries);
    RUN(transcripts_reader);
    RUN(optional_silence_only_where_posteriors_say);
    RUN(viterbi_equals_exhaustive_search);
    RUN(flat_posteriors_transitions_decide);
    RUN(phone_set_matches_schema);
    RUN(whole_phone_classes);
    RUN(transcript_longer_than_audio_fails);
    RUN(bad_arguments);
    RUN(scores_and_priors);
    RUN(beam_keeps_the_best_path);
    RUN(flite_words);
    CHECK_EXIT();
}
