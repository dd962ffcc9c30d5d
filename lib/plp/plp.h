/* Streaming PLP front end (Hermansky 1990, "Perceptual linear predictive (PLP) analysis of
 * speech", JASA 87(4)), as the acoustic feature of the paper's Sec. 4.1: 13 static cepstra
 * c0..c12 per 25 ms window every 10 ms, then an optional causal rolling-window mean-variance
 * normalisation.
 *
 * Analysis of window k (samples [160 k, 160 k + 400) of the stream, 16 kHz):
 *   pre-emphasis y[n] = x[n] - 0.97 x[n-1] (x[-1] = 0; state carried across pushes)
 *   -> Hamming window (0.54 - 0.46 cos(2 pi n / 399)) -> 512-point FFT power spectrum
 *   + a floor of PLP_POWER_FLOOR per bin (so digital silence stays finite; no dither)
 *   -> 21 critical bands 0..19.7 Bark (Bark(f) = 6 asinh(f / 600)), weighted by Hermansky's
 *      critical-band masking curve -> equal-loudness weighting E(w) at each band centre
 *   -> cube-root compression (exponent 0.33) -> first and last band copied from neighbours
 *   -> inverse DFT of the even-extended 40-point auditory spectrum: autocorrelation r0..r12
 *   -> order-12 all-pole model 1 / A(z), A(z) = 1 + a1 z^-1 + ... + a12 z^-12 (Levinson-Durbin)
 *   -> cepstrum: c0 = ln E12 (natural log of the model gain G^2, the final prediction-error
 *      power); c1..c12 the cepstrum of ln(1 / A(z)) by the LPC recursion; no liftering.
 * Scaling the input by g adds 0.66 ln g to c0 and leaves c1..c12 unchanged (while the signal is
 * well above the floor).
 *
 * Normalisation (paper Sec. 4.1, "rolling-window mean-variance normalization", made causal):
 * frame t is (c_t - mean) / sqrt(max(var, PLP_VAR_FLOOR)) per coefficient, mean and population
 * variance over frames max(0, t - W + 1) .. t, the current frame included, nothing ahead.
 * Warm start: until the window has filled (n = t + 1 < W frames seen), a prior worth
 * w = P (W - n) / W frames (P = warmup_frames) is pooled with those n frames:
 *   mean = (sum + w mu0) / (n + w),  var = (sumsq + w (var0 + mu0^2)) / (n + w) - mean^2
 * with mu0, var0 = plp_prior_mean/var[j], except that c0's mu0 is the n frames' own mean
 * (c0 moves with the input gain; only its variance has a prior) - or, with the c0 floor rule
 * (plp_set_c0_floor, D > 0), max(that mean, the lowest c0 since the stream's start
 * + D (1 - n / F)), F = PLP_C0_FLOOR_FADE frames (n >= F: the own mean): a stream that starts
 * with the room alone (a live microphone before anyone speaks) then normalises the room below
 * the level speech will have, instead of at it. It cannot tell stationary noise from speech
 * that fills the stream from its first frame in loud noise (whose c0 range is small too):
 * that speech is then normalised as quieter for the first second. D = 2.5 and the 1 s fade
 * were chosen on 20 cathy test utterances and the GRID clip (lead-in called silence 88 ->
 * 99 %, GRID's 0.5 s before the first word 54 -> 96 %; at 10 dB fan noise from the first
 * frame 1.7 points of phone accuracy lost, where D = 1.7 without a fade lost 3.5). Without it the first frames
 * of every stream are degenerate (frame 0 is all zeros, frame 1 all +-1) and the first second
 * is normalised by a few phones' statistics; from frame W on it makes no difference.
 *
 * Everything is deterministic per sample, so the output is bit-identical however the input is
 * split into pushes. Memory is fixed at plp_open (8 * 13 * W bytes plus about 25 KB). The
 * library never prints or exits. */
#ifndef AVFACE_PLP_H
#define AVFACE_PLP_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#define PLP_SAMPLE_RATE 16000
#define PLP_WINDOW 400  /* 25 ms */
#define PLP_HOP 160     /* 10 ms */
#define PLP_ORDER 12
#define PLP_NCEPS 13    /* c0..c12 */
#define PLP_DEFAULT_NORM_WINDOW 300 /* frames: 3 s */
#define PLP_MAX_NORM_WINDOW 100000  /* frames: 1000 s; bounds the ring buffer */
#define PLP_POWER_FLOOR 1e-12       /* per FFT bin, full scale = 1.0 sample amplitude */
#define PLP_DEFAULT_WARMUP 100     /* frames of prior at a stream's start (1 s), see above */
#define PLP_DEFAULT_C0_FLOOR 2.5   /* D of the c0 floor rule (see above); 0 = off */
#define PLP_MAX_C0_FLOOR 20.0
#define PLP_C0_FLOOR_FADE 100.0    /* frames over which the c0 floor rule's D fades to 0 */
#define PLP_VAR_FLOOR 1e-6          /* normalisation: variance never below (std 0.001, well under
                                       * the ~0.02 std of c12 in speech) */

enum {
    PLP_OK = 0,
    PLP_EINVAL = AVF_EARG,          /* bad configuration or argument */
    PLP_ENOMEM = AVF_ENOMEM,
    PLP_ENONFINITE = AVF_ENONFINITE, /* a pushed sample is NaN or infinite */
};

typedef struct {
    /* Rolling normalisation window in frames (1 .. PLP_MAX_NORM_WINDOW); 0 = no normalisation,
     * raw cepstra. */
    int norm_window;
    /* Weight of the normalisation prior at a stream's start, in frames (0 .. PLP_MAX_NORM_WINDOW;
     * 0 = plain window from the first frame); fades to 0 as the window fills. */
    int warmup_frames;
} plp_config_t;

/* The prior of the warm start: steady-state 3 s-window mean and variance of raw c0..c12 over
 * eight synthetic voices and cathy's training split (scripts/plp-prior prints them). c0's mean
 * is not used (see above). */
extern const double plp_prior_mean[PLP_NCEPS], plp_prior_var[PLP_NCEPS];

/* One completed analysis window. */
typedef struct {
    int64_t index;     /* k: the window covers samples [160 k, 160 k + 400) since open/reset */
    int normalised;    /* 1 if coeffs are normalised, 0 if raw */
    float coeffs[PLP_NCEPS];
} plp_frame_t;

typedef struct plp plp_t;

/* Default configuration: normalised over PLP_DEFAULT_NORM_WINDOW frames, warm start of
 * PLP_DEFAULT_WARMUP frames. */
plp_config_t plp_default_config(void);

/* Create an extractor (cfg NULL: plp_default_config), the caller's: plp_close it. NULL when
 * norm_window or warmup_frames is out of range or out of memory, with plp_strerror's text of
 * PLP_EINVAL or PLP_ENOMEM in err (may be NULL). */
plp_t *plp_open(const plp_config_t *cfg, char *err, size_t errsz);

/* Free the extractor (NULL is fine). */
void plp_close(plp_t *p);

/* Set D of the warm start's c0 floor rule (see above; 0 .. PLP_MAX_C0_FLOOR, 0 = off, the
 * default PLP_DEFAULT_C0_FLOOR at open). Kept across plp_reset. Returns PLP_OK or PLP_EINVAL. */
int plp_set_c0_floor(plp_t *p, double offset);

/* Forget all samples and normalisation history, as if just opened (a new stream starts). */
void plp_reset(plp_t *p);

/* Feed up to n samples (full scale +-1.0; the caller keeps ownership of x). Samples are taken
 * until all n are consumed or a window becomes complete; that window is then pending and no
 * more samples are taken until plp_pull has returned it. *consumed (required) gets the number
 * taken. So a caller loops: push the rest, pull while a frame comes, until all are consumed.
 * Returns PLP_OK, or PLP_ENONFINITE when x[*consumed] is NaN or infinite (nothing from it on is
 * taken; the extractor is still consistent), or PLP_EINVAL for NULL arguments. */
int plp_push(plp_t *p, const float *x, size_t n, size_t *consumed);

/* Take the pending frame, if any, into *out (caller-owned). Returns 1 when a frame was
 * written, 0 when none is pending (more samples needed). */
int plp_pull(plp_t *p, plp_frame_t *out);

/* Samples consumed since open/reset. */
uint64_t plp_samples(const plp_t *p);

/* Static text for a PLP_E* code. */
const char *plp_strerror(int rc);

#endif
