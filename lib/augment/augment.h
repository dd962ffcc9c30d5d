/* Speech augmentation for acoustic-model training data (paper Sec. 4.1 trains its DNN on many
 * speakers and conditions; we have few voices, so we perturb them): speed, pitch, vocal tract
 * length perturbation, reverberation, additive noise at a set SNR, gain. Mono float signals at
 * any rate; every function is deterministic (randomness only through a caller's rng_t).
 * Errors: 0 on success, AUGMENT_ENOMEM / AUGMENT_EINVAL (negative) on failure; nothing prints. */
#ifndef AVFACE_AUGMENT_H
#define AVFACE_AUGMENT_H

#include <stddef.h>

#include "util/err.h"
#include "util/rng.h"

/* lib/util/err.h's codes under the module's names (issue 13: one code set). */
enum { AUGMENT_ENOMEM = AVF_ENOMEM, AUGMENT_EINVAL = AVF_EARG };

/* Speed change by resampling (libsoxr, HQ), as a tape played `factor` times faster: duration
 * divides by factor, all frequencies multiply by it. *y (malloc'd, caller frees) gets *ny
 * samples, *ny = round(n / factor) within a sample. factor in [0.25, 4]. */
int augment_speed(const float *x, size_t n, double factor, float **y, size_t *ny);

/* Time-stretch x (n samples) to exactly n_out samples without changing pitch: WSOLA
 * (waveform-similarity overlap-add, 32 ms Hann windows at 16 kHz scaled by rate, 50 % overlap,
 * best-correlation search of +-8 ms). y holds n_out samples (caller's). n_out/n in [0.25, 4]. */
int augment_time_stretch(const float *x, size_t n, int rate, float *y, size_t n_out);

/* Pitch shift by `semitones` keeping duration: resample by 2^(s/12), then WSOLA back to n
 * samples. This scales F0 and formants together (like sox's pitch effect); see augment_vtlp
 * for formants alone. In place. semitones in [-12, 12]. */
int augment_pitch(float *x, size_t n, int rate, double semitones);

/* Vocal tract length perturbation in the waveform: short-time spectra (32 ms Hann, 8 ms hop)
 * are split into a smooth envelope (LPC of order 2 + rate/1000, i.e. 18 poles at 16 kHz) and
 * the fine (harmonic) structure; only the envelope is warped in frequency, f -> alpha f below a
 * knee at 0.8 * min(1, alpha) * Nyquist and linearly to Nyquist above (the piecewise-linear
 * warp of Jaitly & Hinton's VTLP, which warps filterbanks instead), so formants move by alpha
 * while F0 and duration stay. Original phases are kept (weighted overlap-add). alpha > 1 =
 * shorter vocal tract. In place. alpha in [0.7, 1.4]. */
int augment_vtlp(float *x, size_t n, int rate, double alpha);

/* Reverberation: convolve with a synthetic room impulse response, a unit direct path followed
 * after 5 ms by Gaussian noise decaying exponentially by 60 dB over rt60 seconds (energy
 * decay is what RT60 measures), scaled so the reverberant energy is `wet` times the direct
 * energy; the output is rescaled to the input's RMS. The IR is drawn from rng. Output keeps n
 * samples (the tail past the end is cut). In place. rt60 in [0.05, 2] s, wet in [0, 10]. */
int augment_reverb(float *x, size_t n, int rate, double rt60, double wet, rng_t *rng);

/* Add white (pink = 0) or pink (1/f power, pink = 1) Gaussian noise to x[0..n) at snr_db
 * relative to the mean power of x[0..n_ref) (the speech part; n_ref <= n), scaled exactly:
 * the added noise realisation has power P_ref / 10^(snr/10). Returns AUGMENT_EINVAL when that
 * reference is silent. In place. */
int augment_noise(float *x, size_t n, size_t n_ref, double snr_db, int pink, rng_t *rng);

/* augment_noise with the reference power taken over x[ref_lo..ref_hi) (e.g. the speech after
 * a lead-in of silence; ref_lo < ref_hi <= n); the same noise for the same rng. */
int augment_noise_ref(float *x, size_t n, size_t ref_lo, size_t ref_hi, double snr_db, int pink,
                      rng_t *rng);

/* Add a recorded noise (noise[0..nn), looped, starting at noise[offset % nn]) to x[0..n) at
 * snr_db relative to the mean power of x[ref_lo..ref_hi), scaled exactly: the added segment
 * has power P_ref / 10^(snr/10). AUGMENT_EINVAL when the reference or the noise segment is
 * silent or a range is empty. In place; noise stays the caller's. */
int augment_mix(float *x, size_t n, size_t ref_lo, size_t ref_hi, const float *noise, size_t nn,
                size_t offset, double snr_db);

/* Multiply by 10^(db/20). No clipping (AUDIO frames are float). */
void augment_gain(float *x, size_t n, double db);

#endif
