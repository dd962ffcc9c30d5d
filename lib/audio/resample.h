/* One-shot resampling of a whole signal held in memory (libsoxr's soxr_oneshot, high quality,
 * mono float): what a program synthesising or perturbing one utterance at a time needs. A
 * stream read from a file is resampled chunk by chunk by audio_file instead (audio_file.h). */
#ifndef AVFACE_AUDIO_RESAMPLE_H
#define AVFACE_AUDIO_RESAMPLE_H

#include <stddef.h>

/* Resample x[0..n) from in_rate to out_rate samples a second (only their ratio matters; each
 * finite and > 0) into a new malloc'd array *y of *ny samples (about n * out_rate / in_rate;
 * the caller frees it). Equal rates copy x unchanged. Returns 0, or AVF_EARG (a bad rate,
 * x NULL with n > 0), AVF_ENOMEM or AVF_EEXTERNAL (soxr failed) with the reason in err; *y and
 * *ny are then left as they were. */
int audio_resample(const float *x, size_t n, double in_rate, double out_rate, float **y,
                   size_t *ny, char *err, size_t errsz);

#endif
