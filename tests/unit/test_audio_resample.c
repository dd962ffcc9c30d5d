/* lib/audio/resample: a whole signal resampled in one go. Expected values from the signal
 * itself: the length scales by the rate ratio, a 1 kHz tone stays 1 kHz (zero crossings per
 * second) at its amplitude, equal rates copy exactly, bad arguments are refused with the
 * output untouched. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "audio/resample.h"
#include "check.h"
#include "util/err.h"

static float *tone(size_t n, double rate, double hz)
{
    float *x = malloc(n * sizeof *x);
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(0.5 * sin(2 * M_PI * hz * (double)i / rate));
    return x;
}

static void tone_keeps_its_pitch(void)
{
    const size_t n = 22050; /* 1 s at 22.05 kHz (flite's rate) */
    float *x = tone(n, 22050, 1000), *y = NULL;
    size_t ny = 0;
    char err[256];
    CHECK(audio_resample(x, n, 22050, 16000, &y, &ny, err, sizeof err) == 0);
    CHECK(y != NULL);
    CHECK(fabs((double)ny - 16000) <= 2); /* 1 s at 16 kHz */
    /* Away from the ends (the filter's edges), 2000 zero crossings a second, amplitude 0.5. */
    int cross = 0;
    float peak = 0;
    for (size_t i = 1000; i < 15000; i++) {
        cross += (y[i - 1] < 0) != (y[i] < 0);
        if (fabsf(y[i]) > peak)
            peak = fabsf(y[i]);
    }
    CHECK(abs(cross - 1750) <= 2); /* 14000 samples = 0.875 s */
    CHECK(fabsf(peak - 0.5f) < 0.01f);
    free(x), free(y);
}

static void equal_rates_copy(void)
{
    float x[5] = {0.1f, -0.2f, 0.3f, 1e-3f, -0.5f}, *y = NULL;
    size_t ny = 0;
    CHECK(audio_resample(x, 5, 16000, 16000, &y, &ny, NULL, 0) == 0);
    CHECK(ny == 5 && y && !memcmp(x, y, sizeof x));
    free(y);
    y = NULL;
    CHECK(audio_resample(NULL, 0, 16000, 16000, &y, &ny, NULL, 0) == 0 && ny == 0 && y);
    free(y);
}

static void bad_arguments(void)
{
    float x[4] = {0}, *y = (float *)x;
    size_t ny = 77;
    char err[256];
    CHECK(audio_resample(x, 4, 0, 16000, &y, &ny, err, sizeof err) == AVF_EARG);
    CHECK(strstr(err, "0 Hz") != NULL);
    CHECK(audio_resample(x, 4, 16000, NAN, &y, &ny, err, sizeof err) == AVF_EARG);
    CHECK(audio_resample(x, 4, -8000, 16000, &y, &ny, err, sizeof err) == AVF_EARG);
    CHECK(audio_resample(NULL, 4, 8000, 16000, &y, &ny, err, sizeof err) == AVF_EARG);
    CHECK(y == x && ny == 77);
}

int main(void)
{
    RUN(tone_keeps_its_pitch);
    RUN(equal_rates_copy);
    RUN(bad_arguments);
    CHECK_EXIT();
}
