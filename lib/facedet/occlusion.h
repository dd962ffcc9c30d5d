/* Mouth occlusion from colour alone (issue 10, items 2-3): an online appearance model of the
 * lip ring, learned on the first frames of a session and adapted slowly, that lowers the
 * per-point confidence of the mouth's face-mesh points when the ring stops looking like the
 * user's mouth (a hand, a box, a cup over it). No depth, no per-user training.
 *
 * The paper (Sec. 5.3, Eq. 2) takes the visual confidence c^v from the depth residual of the
 * mouth; a webcam has none, and the face mesh keeps placing plausible lips under an occluder.
 * This cue looks at the pixels under those lips instead:
 *  - 20 samples round the mouth (MediaPipe mesh indices): per outer-lip point j, a "lip" pixel
 *    a third of the way from the outer to the inner lip contour, and a "skin" pixel outside the
 *    outer contour, 0.15 mouth widths away from the mouth centre's direction. Both stay what
 *    they are while the mouth opens and closes (the inner mouth, teeth and tongue, is never
 *    sampled), so talking does not change them.
 *  - Each is a box mean of RGB (side ~0.08 mouth widths); the sample's features are the
 *    lip-to-skin contrast, per channel log(C_lip / C_skin), split into 2 chromaticities (log
 *    ratio minus its mean over R, G, B) and 1 brightness (the mean). A change of light that
 *    is the same on both pixels (dimming, a colour cast: a per-channel gain) cancels exactly;
 *    shading changes mostly the brightness, which weighs less (its floor is larger). An
 *    occluder puts the same surface under both pixels: the contrast goes to 0 (or to an
 *    edge's), whatever its colour, skin included.
 *  - Their mean and variance per sample are learned on the first init_frames tracked frames
 *    (Welford), then adapted by alpha on frames judged clear.
 *  - The score of a sample is the RMS z over its 3 features (variance floored), averaged over
 *    the sample and its two ring neighbours either side (a hand covers a run of the ring),
 *    smoothed in time (EMA 0.5). A mesh point near the mouth (within near_frac mouth widths of
 *    the outer lip contour) takes the factor of its nearest sample:
 *        f = clamp((z_off - z) / (z_off - z_on), 0, 1)
 *    and when more than half the ring scores above z_off every near point gets 0.
 *  - The model assumes the mouth is clear while it learns. When it was not (an occluder at
 *    the start of the session), the clear mouth later shows a contrast far stronger than
 *    the learned one, which an occluder does not produce: after relearn_frames such frames
 *    in a row it learns again.
 * Cost: ~40 box means of ~25 pixels and 468 nearest-sample look-ups per frame (tens of us).
 *
 * lib/ convention: nothing printed; functions return 0 or a negative OCCL_E* code (AVF_E*,
 * lib/util/err.h). */
#ifndef AVFACE_FACEDET_OCCLUSION_H
#define AVFACE_FACEDET_OCCLUSION_H

#include <stddef.h>
#include <stdint.h>

#include "facedet/facedet.h"
#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define OCCL_OK AVF_OK
#define OCCL_EARG AVF_EARG

#define OCCL_N_SAMPLES 20 /* round the outer lip contour */
#define OCCL_N_FEAT 3     /* per sample: lip-to-skin contrast, chroma 2 + brightness 1 */

typedef struct {
    int init_frames;     /* frames learned before scoring (default 20) */
    float alpha;         /* adaptation rate on clear frames (default 0.01) */
    float z_on, z_off;   /* RMS z where the factor starts to fall / reaches 0 (default 3, 4.5) */
    float floor_chroma;  /* std floor of a chromaticity log ratio (default 0.01) */
    float floor_bright;  /* std floor of the brightness log ratio (default 0.1) */
    float near_frac;     /* points within this many mouth widths of the outer lip are the
                            mouth's (default 0.35) */
    int relearn_frames;  /* start learning again after this many frames in a row judged
                            occluded whose contrast is over 2x the model's + 3 sd (a model
                            learned on an occluder); 0 = never (default 60) */
} occl_params_t;

typedef struct {
    occl_params_t p;
    int n_learned;                              /* frames in the model */
    double mean[OCCL_N_SAMPLES][OCCL_N_FEAT];
    double m2[OCCL_N_SAMPLES][OCCL_N_FEAT];     /* Welford sums, then variance * n_learned */
    float z_smooth[OCCL_N_SAMPLES];
    int have_smooth;
    int n_stronger;                             /* frames in a row for relearn_frames */
} occl_t;

typedef struct {
    int scored;                     /* 0 while learning (factors all 1) or when not measurable */
    float score;                    /* mean ring z, the whole mouth */
    float occluded_fraction;        /* share of the ring whose z > z_off */
    int relearned;                  /* 1 when this frame restarted the model */
    float z[OCCL_N_SAMPLES];        /* per sample, ring-smoothed */
} occl_result_t;

/* The defaults above. */
void occl_default_params(occl_params_t *p);

/* A fresh model (nothing learned). p NULL = the defaults. */
void occl_init(occl_t *o, const occl_params_t *p);

/* The 6 features of each of the 20 samples of one frame: rgb (width x height, 8-bit RGB rows),
 * pts the 468 mesh points (x, y pixels). Returns 0, or OCCL_EARG when the mouth is too small
 * (under 6 px wide) or a sample falls outside the image. */
int occl_features(const uint8_t *rgb, int width, int height, const float pts[][3],
                  float feat[OCCL_N_SAMPLES][OCCL_N_FEAT]);

/* One tracked frame: scores it against the model, then learns from it (the first init_frames,
 * then with alpha when the frame scores clear). factor[468] receives the multiplier of each
 * mesh point's confidence (1 away from the mouth and while learning). Returns 0, or OCCL_EARG
 * (bad arguments, or an unmeasurable mouth: factors 1, nothing learned). */
int occl_frame(occl_t *o, const uint8_t *rgb, int width, int height, const float pts[][3],
               float factor[FACEDET_N_MESH], occl_result_t *res);

#endif
