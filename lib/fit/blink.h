/* Eyelid closure from facemark --refine-eyes's refined eyes (point set 3): per eye an aperture
 * ratio, the lid gap over the eye's width, mapped to the model's eyeBlink weight in [0, 1]
 * against a causal per-user open-eye reference. The face mesh's own lids barely move at a
 * blink (its eye points come from the whole-face crop; MediaPipe's attention mesh refines them
 * from eye crops, which is what these outputs are), so the fit's eyeBlink stays near 0; this
 * replaces it after the solve and changes nothing else the fit computes. Streaming, no
 * lookahead. */
#ifndef AVFACE_FIT_BLINK_H
#define AVFACE_FIT_BLINK_H

#include "facedet/facedet.h"

typedef struct {
    float open;      /* aperture ratio of an open eye: the reference's start (and, adapt 0, its
                        fixed value) */
    float start;     /* fraction of the reference at which eyeBlink starts to rise from 0 */
    float full;      /* fraction of the reference at which eyeBlink reaches 1 (< start) */
    float adapt;     /* per-frame relative step of the reference's quantile tracker (0: fixed) */
    float pct;       /* the quantile of the aperture the reference tracks, in (0, 1) */
    float min_conf;  /* eye points below this confidence: not seen */
    float decay;     /* per frame not seen, the last eyeBlink is multiplied by this (to open) */
} fit_blink_params_t;

typedef struct {
    fit_blink_params_t p;
    float ref[2];    /* the open-eye reference per eye (the model's output order) */
    float blink[2];  /* the last value per eye */
    float ratio[2];  /* the last pose-corrected aperture ratio (0 when not seen) */
} fit_blink_t;

/* The measured defaults (lib/fit/blink.c says where they come from). */
void fit_blink_default_params(fit_blink_params_t *p);
/* Start a session: references at p->open, eyes open. */
void fit_blink_init(fit_blink_t *b, const fit_blink_params_t *p);

/* The pose-corrected aperture ratio of one refined eye (FACEDET_N_EYE points, image pixels):
 * the mean distance between the middle halves of the upper and lower lid, across the line
 * through the corners, over the corners' distance, times |R x| / |R y| projected to the image
 * (weak perspective: a yaw shortens the width, a pitch the gap; rotation a unit quaternion w,
 * x, y, z, model to camera; NULL: no correction). 0 for a degenerate eye (corners < 1 px
 * apart) or a non-finite input. */
float fit_blink_aperture(const float (*eye)[2], const float *rotation);

/* One frame. eyes: the 2 x FACEDET_N_EYE refined points (point set 3's points 468..609), conf
 * their confidences, or NULL (no face). out[0], out[1]: eyeBlink of the model's output_left_eye
 * (the subject's right eye) and output_right_eye (the subject's left eye), in [0, 1], never
 * NaN. A seen eye: clamp((start - r / ref) / (start - full)); the reference then moves towards
 * the aperture's pct quantile (a closing eye, r / ref < start, at a tenth of the step). An eye not
 * seen keeps its last value times decay. */
void fit_blink_frame(fit_blink_t *b, const float (*eyes)[2], const float *conf,
                     const float *rotation, float out[2]);

#endif
