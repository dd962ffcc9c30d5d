/* Unit tests for lib/mocap/tracks: smooth synthetic marker tracks (a grid 2 cm apart, each
 * marker on its own 2-4 Hz sinusoid of 0.4 cm) with a planted gap, NaN, jump, label swap,
 * long gap and a run of frames with too few markers; each must be found, reported once with
 * the right marker and frame range, and repaired to the true track (or left invalid). Clean
 * tracks must give no report at all. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "mocap/tracks.h"

enum { F = 200, M = 10, MAXREP = 64 };

static void truth(uint32_t f, uint32_t i, float *p)
{
    float t = (float)f / 100.0f, fr = 2.0f + 0.2f * (float)i;
    p[0] = 2.0f * (float)(i % 5) + 0.4f * sinf(6.2831853f * fr * t);
    p[1] = 2.0f * (float)(i / 5) + 0.4f * cosf(6.2831853f * fr * t + (float)i);
    p[2] = 50.0f + 0.2f * sinf(6.2831853f * 1.5f * t + (float)i);
}

static tracks_repair_t reps[MAXREP];
static int n_reps;
static void collect(const tracks_repair_t *r, void *user)
{
    (void)user;
    if (n_reps < MAXREP)
        reps[n_reps++] = *r;
}

static const tracks_repair_t *find(tracks_kind_t kind, uint32_t marker)
{
    for (int k = 0; k < n_reps; k++)
        if (reps[k].kind == kind && reps[k].marker == marker)
            return &reps[k];
    return NULL;
}

static int count_kind(tracks_kind_t kind)
{
    int n = 0;
    for (int k = 0; k < n_reps; k++)
        n += reps[k].kind == kind;
    return n;
}

static float pos[F * M * 3], res[F * M];
static uint8_t valid[F * M], ok[F];

static void fill_truth(void)
{
    for (uint32_t f = 0; f < F; f++)
        for (uint32_t i = 0; i < M; i++) {
            truth(f, i, pos + 3 * (f * M + i));
            res[f * M + i] = 0.1f;
        }
}

static void test_clean(void)
{
    fill_truth();
    n_reps = 0;
    tracks_stats_t st;
    char err[256];
    CHECK(tracks_repair(pos, valid, res, F, M, 100, NULL, collect, NULL, ok, &st, err,
                        sizeof err) == 0);
    CHECK(n_reps == 0);
    CHECK(st.frames_skipped == 0 && st.samples_invalid == 0);
    for (int k = 0; k < F * M; k++)
        CHECK(valid[k] == 1);
    for (int f = 0; f < F; f++)
        CHECK(ok[f] == 1);
}

static void test_planted(void)
{
    fill_truth();
    /* gap: marker 2 not seen in frames 50..54 */
    for (int f = 50; f < 55; f++)
        res[f * M + 2] = -1;
    /* NaN: marker 3, frame 80 */
    pos[3 * (80 * M + 3) + 1] = NAN;
    /* jump: marker 4, frame 120, 5 cm off */
    pos[3 * (120 * M + 4) + 0] += 5.0f;
    /* swap: markers 6 and 7 (2 cm apart) exchanged in frames 140..159 */
    for (int f = 140; f < 160; f++)
        for (int c = 0; c < 3; c++) {
            float t = pos[3 * (f * M + 6) + c];
            pos[3 * (f * M + 6) + c] = pos[3 * (f * M + 7) + c];
            pos[3 * (f * M + 7) + c] = t;
        }
    /* long gap: marker 8, frames 10..40 */
    for (int f = 10; f <= 40; f++)
        res[f * M + 8] = -1;
    /* markers 0..4 lost for good from frame 185: 5 valid < 6 -> frames skipped */
    for (int f = 185; f < F; f++)
        for (int i = 0; i < 5; i++)
            res[f * M + i] = -1;
    n_reps = 0;
    tracks_stats_t st;
    char err[256];
    tracks_opts_t o;
    tracks_opts_default(&o);
    CHECK(tracks_repair(pos, valid, res, F, M, 100, &o, collect, NULL, ok, &st, err,
                        sizeof err) == 0);
    for (int k = 0; k < n_reps; k++)
        printf("  report: %s marker %u other %u frames %u+%u\n", tracks_kind_name(reps[k].kind),
               reps[k].marker, reps[k].other, reps[k].first, reps[k].count);
    const tracks_repair_t *r;
    /* gap filled, close to the truth */
    CHECK((r = find(TRACKS_FILLED, 2)) && r->first == 50 && r->count == 5);
    float p[3];
    for (int f = 50; f < 55; f++) {
        truth((uint32_t)f, 2, p);
        CHECK(valid[f * M + 2]);
        for (int c = 0; c < 3; c++)
            CHECK_NEAR(pos[3 * (f * M + 2) + c], p[c], 0.05);
    }
    /* NaN: invalidated, then filled */
    CHECK((r = find(TRACKS_NONFINITE, 3)) && r->first == 80 && r->count == 1);
    CHECK((r = find(TRACKS_FILLED, 3)) && r->first == 80 && r->count == 1);
    truth(80, 3, p);
    for (int c = 0; c < 3; c++)
        CHECK_NEAR(pos[3 * (80 * M + 3) + c], p[c], 0.02);
    /* jump: invalidated, filled */
    CHECK((r = find(TRACKS_JUMP, 4)) && r->first == 120 && r->count == 1);
    CHECK((r = find(TRACKS_FILLED, 4)) && r->first == 120 && r->count == 1);
    truth(120, 4, p);
    CHECK_NEAR(pos[3 * (120 * M + 4)], p[0], 0.02);
    /* swap: found with its range and undone */
    CHECK((r = find(TRACKS_SWAP, 6)) && r->other == 7 && r->first == 140 && r->count == 20);
    for (int f = 135; f < 165; f++)
        for (int i = 6; i <= 7; i++) {
            truth((uint32_t)f, (uint32_t)i, p);
            CHECK(valid[f * M + i]);
            CHECK_NEAR(pos[3 * (f * M + i)], p[0], 1e-6);
        }
    /* the long gap stays invalid */
    CHECK((r = find(TRACKS_GAP_KEPT, 8)) && r->first == 10 && r->count == 31);
    CHECK(!valid[25 * M + 8]);
    /* the end: gaps kept for markers 0..4, frames 185.. skipped */
    for (uint32_t i = 0; i < 5; i++)
        CHECK((r = find(TRACKS_GAP_KEPT, i)) && r->first == 185 && r->count == 15);
    CHECK((r = find(TRACKS_SKIPPED, UINT32_MAX)) && r->first == 185 && r->count == 15);
    CHECK(st.frames_skipped == 15 && ok[184] == 1 && ok[185] == 0 && ok[199] == 0);
    /* nothing else reported */
    CHECK(count_kind(TRACKS_SWAP) == 1 && count_kind(TRACKS_JUMP) == 1 &&
          count_kind(TRACKS_NONFINITE) == 1 && count_kind(TRACKS_FILLED) == 3 &&
          count_kind(TRACKS_GAP_KEPT) == 6 && count_kind(TRACKS_SKIPPED) == 1);
    CHECK(st.swaps == 1 && st.jumps == 1 && st.nonfinite == 1 && st.filled == 3 &&
          st.gaps_kept == 6);
    CHECK(st.samples_invalid == 31 + 5 * 15);
    for (int k = 0; k < F * M * 3; k++)
        CHECK(isfinite(pos[k]));
}

static void test_linear_and_args(void)
{
    fill_truth();
    for (int f = 60; f < 63; f++)
        res[f * M + 1] = -1;
    tracks_opts_t o;
    tracks_opts_default(&o);
    o.cubic = 0;
    char err[256];
    n_reps = 0;
    CHECK(tracks_repair(pos, valid, res, F, M, 100, &o, collect, NULL, NULL, NULL, err,
                        sizeof err) == 0);
    float a[3], b[3];
    truth(59, 1, a);
    truth(63, 1, b);
    for (int c = 0; c < 3; c++) /* frame 61 = halfway: the mean of the neighbours */
        CHECK_NEAR(pos[3 * (61 * M + 1) + c], 0.5f * (a[c] + b[c]), 1e-5);
    CHECK(n_reps == 1 && reps[0].kind == TRACKS_FILLED);
    CHECK(tracks_repair(pos, valid, res, F, M, 0, &o, NULL, NULL, NULL, NULL, err, sizeof err) ==
          TRACKS_EARG);
    CHECK(strstr(err, "rate"));
    CHECK(tracks_repair(pos, valid, res, F, 0, 100, &o, NULL, NULL, NULL, NULL, err,
                        sizeof err) == TRACKS_EARG);
    CHECK(tracks_repair(pos, valid, res, 0, M, 100, &o, NULL, NULL, NULL, NULL, err,
                        sizeof err) == 0);
}

int main(void)
{
    RUN(test_clean);
    RUN(test_planted);
    RUN(test_linear_and_args);
    CHECK_EXIT();
}
