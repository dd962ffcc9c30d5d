/* Per-user adaptation of the audio half of the lip motion regression (an avface addition, not
 * in the paper; issue 9). Sec. 6.1.2 notes that "different people may have different mouth
 * shapes when speaking the same speech content": the audio-only regression (Sec. 5.3 with
 * beta = 0) gives the database actors' way of speaking. While the video is trusted (c^v high,
 * c^a = 1) this module learns, causally and online, a map from the audio-predicted mouth x
 * (the audio-only regression's w) to the visually fitted one y (the FIT's w_exp) of THIS
 * speaker, and applies it where audio drives the result (occlusion, low c^v).
 *
 * The map is affine per coefficient, y_j ~ g_j x_j + b_j, an exponentially weighted ridge
 * regression with a prior towards the identity (g = 1, b = 0):
 *
 *   min_{g,b} sum_t lambda^(age_t) (y_tj - g x_tj - b)^2 + P [ m_xx (g-1)^2 + 2 m_x (g-1) b + b^2 ]
 *
 * where m_x, m_xx are the weighted means of x_j and x_j^2 so far: the prior is P pseudo-frames
 * on which y = x (scale-free: P = 50 means "as much evidence as 50 trusted frames"), and
 * lambda = exp(-10 ms / tau) per database frame (10 ms) of age. Five running sums per
 * coefficient: O(n) memory and time per frame, deterministic, no allocation after _new.
 *
 * lib/ convention: nothing printed; lipreg_adapt_new's failures (AVF_EARG, AVF_ENOMEM of
 * lib/util/err.h) are a NULL return with the message in err. */
#ifndef AVFACE_LIPREG_ADAPT_H
#define AVFACE_LIPREG_ADAPT_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    float tau_ms;   /* forgetting time constant (ms of stream time); 0 = never forget */
    float prior;    /* P: pseudo-frames of the identity map (> 0) */
    float learn_cv; /* learn from a frame when c^v >= this and c^a > 0 */
} lipreg_adapt_opts_t;

/* avface's defaults: tau 0 (never forget), P 50, learn at c^v >= 0.8 (chosen on the tune take). */
void lipreg_adapt_opts_default(lipreg_adapt_opts_t *o);

typedef struct lipreg_adapt lipreg_adapt_t;

/* A map for n coefficients, starting at the identity. NULL on a bad option (err says which)
 * or out of memory. */
lipreg_adapt_t *lipreg_adapt_new(uint32_t n, const lipreg_adapt_opts_t *o, char *err,
                                 size_t errsz);
void lipreg_adapt_free(lipreg_adapt_t *a);

/* Forget everything learned: the identity map again. */
void lipreg_adapt_reset(lipreg_adapt_t *a);

/* One frame, delta database frames (10 ms) after the previous one (<= 0 counts as 0): the
 * evidence so far ages by lambda^delta, and the pair (x audio-predicted, y visually fitted,
 * n floats each, borrowed) is added when c_audio > 0 and c_visual >= learn_cv. Non-finite
 * values in x or y skip the pair. Returns 1 when the pair was learned, else 0. */
int lipreg_adapt_observe(lipreg_adapt_t *a, const float *x, const float *y, float c_audio,
                         float c_visual, int delta);

/* out = g x + b per coefficient, clamped to [0, 1] (the expression weights' range); out may
 * alias x. */
void lipreg_adapt_apply(const lipreg_adapt_t *a, const float *x, float *out);

/* The current map of coefficient j (gain, offset), and the weighted count of frames learned. */
void lipreg_adapt_map(const lipreg_adapt_t *a, uint32_t j, float *gain, float *offset);
double lipreg_adapt_frames(const lipreg_adapt_t *a);

#endif
