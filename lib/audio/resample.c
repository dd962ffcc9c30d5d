#include "audio/resample.h"

#include <math.h>
#include <soxr.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

int audio_resample(const float *x, size_t n, double in_rate, double out_rate, float **y,
                   size_t *ny, char *err, size_t errsz)
{
    if (!(isfinite(in_rate) && in_rate > 0 && isfinite(out_rate) && out_rate > 0))
        return err_fail(err, errsz, AVF_EARG, "cannot resample from %g Hz to %g Hz (rates "
                        "must be > 0)", in_rate, out_rate);
    if (!x && n)
        return err_fail(err, errsz, AVF_EARG, "no samples to resample");
    double want = (double)n * out_rate / in_rate + 64; /* soxr's output may run a few long */
    if (want > (double)(SIZE_MAX / sizeof(float)))
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory resampling %zu samples", n);
    size_t cap = in_rate == out_rate ? n + 1 : (size_t)want;
    float *out = malloc(cap * sizeof *out);
    if (!out)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory resampling %zu samples", n);
    size_t done = n;
    if (in_rate == out_rate) {
        if (n)
            memcpy(out, x, n * sizeof *out);
    } else {
        soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
        soxr_quality_spec_t q = soxr_quality_spec(SOXR_HQ, 0);
        soxr_error_t e =
            soxr_oneshot(in_rate, out_rate, 1, x, n, NULL, out, cap, &done, &io, &q, NULL);
        if (e) {
            free(out);
            return err_fail(err, errsz, AVF_EEXTERNAL, "resampling %g Hz to %g Hz: soxr: %s",
                            in_rate, out_rate, e);
        }
    }
    *y = out;
    *ny = done;
    return 0;
}
