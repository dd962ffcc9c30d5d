/* lib/mocap/tracks's gap rule at its boundary (tracks.h: "invalid runs of at most
 * max_gap_frames with valid samples on both sides -> interpolated and valid; longer runs ...
 * stay invalid"): with the default 10, a run of exactly 10 unseen frames is filled (and,
 * markers moving linearly, filled with the true positions), a run of 11 is kept invalid. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "mocap/tracks.h"

enum { F = 40, M = 8 };

static void test_gap_of_exactly_max_is_filled(void)
{
    static float pos[F * M * 3], res[F * M];
    static uint8_t valid[F * M], ok[F];
    for (uint32_t f = 0; f < F; f++)
        for (uint32_t i = 0; i < M; i++) {
            float *p = pos + 3 * (f * M + i);
            p[0] = 2.0f * (float)i + 0.1f * (float)f, p[1] = (float)i;
            p[2] = 0.05f * (float)f;
            res[f * M + i] = 0.1f;
        }
    for (uint32_t f = 10; f < 20; f++)
        res[f * M + 0] = -1; /* marker 0 unseen for exactly 10 frames */
    for (uint32_t f = 10; f < 21; f++)
        res[f * M + 1] = -1; /* marker 1 for 11 */
    tracks_opts_t o;
    tracks_opts_default(&o);
    CHECK(o.max_gap_frames == 10);
    tracks_stats_t st;
    char err[256];
    CHECK(tracks_repair(pos, valid, res, F, M, 100, &o, NULL, NULL, ok, &st, err, sizeof err) ==
          TRACKS_OK);
    for (uint32_t f = 10; f < 20; f++) {
        CHECK(valid[f * M + 0] == 1);
        const float *p = pos + 3 * (f * M);
        CHECK_NEAR(p[0], 0.1 * f, 1e-4);
        CHECK_NEAR(p[1], 0, 1e-4);
        CHECK_NEAR(p[2], 0.05 * f, 1e-4);
    }
    for (uint32_t f = 10; f < 21; f++)
        CHECK(valid[f * M + 1] == 0);
    CHECK(valid[9 * M + 1] == 1 && valid[21 * M + 1] == 1);
    CHECK(st.filled == 1 && st.gaps_kept == 1 && st.samples_invalid == 11);
    for (uint32_t f = 0; f < F; f++)
        CHECK(ok[f] == 1); /* 7 or 8 of 8 markers valid everywhere */
}

int main(void)
{
    RUN(test_gap_of_exactly_max_is_filled);
    CHECK_EXIT();
}
