/* Known answer for lib/augment's WSOLA window (augment.h: 32 ms Hann windows, 50 % overlap,
 * overlap-add normalised by the summed windows). On white noise compressed 2:1 at 16 kHz the
 * second segment (output samples 256..511) cannot continue the first exactly (its search
 * range, nominal input 512 +- 128, excludes the continuation at 256), so the overlap region
 * mixes two different inputs. With a periodic Hann window of 512 the two windows there sum to
 * 1 and the output is y[256 + j] = (1 - h_j) x[256 + j] + h_j x[b + j], h_j = 0.5 - 0.5
 * cos(2 pi j / 512), for the segment's input start b — whichever b the search picked. The
 * test finds the b in the search range that explains the output best and requires the fit to
 * be exact (a rectangular window would give the plain average: y[256] != x[256]). */
#include <math.h>
#include <stdlib.h>

#include "augment/augment.h"
#include "check.h"
#include "util/rng.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void test_wsola_hann_overlap(void)
{
    const size_t n = 32000, n_out = 16000, hs = 256;
    float *x = malloc(n * sizeof *x), *y = malloc(n_out * sizeof *y);
    CHECK(x && y);
    rng_t r;
    rng_seed(&r, 2024);
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(0.3 * rng_normal(&r));
    CHECK(augment_time_stretch(x, n, 16000, y, n_out) == 0);
    /* the first window's peak carries sample 256 alone: y[256] = x[256] */
    CHECK_NEAR(y[hs], x[hs], 1e-6);
    double best = INFINITY;
    long best_b = -1;
    for (long b = 512 - 128; b <= 512 + 128; b++) {
        double e = 0;
        for (size_t j = 0; j < hs; j++) {
            double h = 0.5 - 0.5 * cos(2 * M_PI * (double)j / 512.0);
            double want = (1 - h) * x[hs + j] + h * x[(size_t)b + j];
            e = fmax(e, fabs(y[hs + j] - want));
        }
        if (e < best)
            best = e, best_b = b;
    }
    printf("  WSOLA overlap 256..511: input start %ld explains it to %.3g\n", best_b, best);
    CHECK(best < 1e-5);
    /* and the first half window (no overlap before it) is the input itself, normalised */
    for (size_t j = 16; j < hs; j++)
        CHECK_NEAR(y[j], x[j], 1e-5);
    free(x);
    free(y);
}

int main(void)
{
    RUN(test_wsola_hann_overlap);
    CHECK_EXIT();
}
