/* Eyelid closure from the refined eyes (blink.h). */
#include "fit/blink.h"

#include <math.h>
#include <stddef.h>

/* The middle halves of the lids on the refined eye's lid contour (facedet.h: points 0..15,
 * 0 outer corner, 1..7 lower lid, 8 inner corner, 9..15 upper lid): four points each, at about
 * 0.2-0.85 of the width, so that one point's jitter counts a quarter. */
static const int upper_lid[4] = {11, 12, 13, 14};
static const int lower_lid[4] = {3, 4, 5, 6};

void fit_blink_default_params(fit_blink_params_t *p)
{
    /* Chosen on the tuning renders only (scripts/fit-takes cathy-tune, look-1, train-2, RGB-D
     * and colour, 16 true blinks a mode; a grid over open 0.24-0.30, start 0.7-0.9, full
     * 0.3-0.75, adapt 0-0.03, pct 0.5-0.9, scored by the mean Pearson r, blinks found and
     * false ones): an open eye's ratio is 0.25-0.30 there, 0.03-0.10 at a full blink. The
     * adaptive reference finds all 32 blinks where the best fixed one finds 20-32; start 0.8,
     * full 0.5 (r 0.865, 32 of 32, none false) sits two grid steps from the first false blink
     * each way (start 0.85 with full 0.7, start 0.9), where 0.85 / 0.65 scored a little higher
     * (r 0.914) next to them. The held-out figures: scripts/bench.d/blink.sh, README. */
    p->open = 0.27f;
    p->start = 0.8f;
    p->full = 0.5f;
    p->adapt = 0.03f;
    p->pct = 0.5f;
    p->min_conf = 0.5f;
    p->decay = 0.8f;
}

void fit_blink_init(fit_blink_t *b, const fit_blink_params_t *p)
{
    b->p = *p;
    for (int e = 0; e < 2; e++)
        b->ref[e] = p->open, b->blink[e] = 0, b->ratio[e] = 0;
}

float fit_blink_aperture(const float (*eye)[2], const float *rotation)
{
    const float *o = eye[FACEDET_EYE_OUTER_PT], *i = eye[FACEDET_EYE_INNER_PT];
    float dx = i[0] - o[0], dy = i[1] - o[1], w = hypotf(dx, dy);
    if (!(w >= 1.0f) || !isfinite(w))
        return 0;
    float ux = dx / w, uy = dy / w, gap = 0;
    for (int k = 0; k < 4; k++) {
        const float *a = eye[upper_lid[k]], *c = eye[lower_lid[k]];
        gap += -((a[0] - c[0]) * uy) + (a[1] - c[1]) * ux;
    }
    float r = fabsf(gap) / 4 / w;
    if (rotation) {
        /* Columns 0 and 1 of the rotation (the model's x and y axes in the camera), their
         * image-plane lengths: the width is foreshortened by the first, the gap by the
         * second. Bounded so that a wild pose cannot blow the ratio up. */
        float qw = rotation[0], qx = rotation[1], qy = rotation[2], qz = rotation[3];
        float x0 = 1 - 2 * (qy * qy + qz * qz), x1 = 2 * (qx * qy + qw * qz);
        float y0 = 2 * (qx * qy - qw * qz), y1 = 1 - 2 * (qx * qx + qz * qz);
        float f = hypotf(x0, x1) / hypotf(y0, y1);
        if (isfinite(f))
            r *= fminf(2.0f, fmaxf(0.5f, f));
    }
    return isfinite(r) ? r : 0;
}

void fit_blink_frame(fit_blink_t *b, const float (*eyes)[2], const float *conf,
                     const float *rotation, float out[2])
{
    const fit_blink_params_t *p = &b->p;
    for (int e = 0; e < 2; e++) {
        const float(*eye)[2] = eyes ? eyes + e * FACEDET_N_EYE : NULL;
        float c = 0;
        for (int k = 0; eye && conf && k < FACEDET_N_EYE; k++)
            c += conf[e * FACEDET_N_EYE + k];
        c /= FACEDET_N_EYE;
        float r = eye && c >= p->min_conf ? fit_blink_aperture(eye, rotation) : 0;
        b->ratio[e] = r;
        if (!(r > 0)) {
            b->blink[e] *= p->decay; /* not seen: relax to open, never a jump */
        } else {
            float n = r / b->ref[e];
            float v = (p->start - n) / (p->start - p->full);
            b->blink[e] = fminf(1.0f, fmaxf(0.0f, v));
            /* The per-user open-eye reference: a quantile tracker (the reference moves up by
             * pct of a step when the aperture is above it, down by 1 - pct when below). An
             * eye read as closing moves it at a tenth of the step: a blink (a few frames)
             * barely drags it down, while a user whose open eye is small for the start value
             * is not read as half-closed for ever (about 7 s at 30 fps from 0.27 to 0.2). */
            if (p->adapt > 0) {
                float step = p->adapt * b->ref[e] * (n >= p->start ? 1.0f : 0.1f);
                b->ref[e] += r > b->ref[e] ? step * p->pct : -step * (1 - p->pct);
                b->ref[e] = fminf(1.0f, fmaxf(0.02f, b->ref[e]));
            }
        }
        if (!isfinite(b->blink[e]))
            b->blink[e] = 0;
        out[e] = b->blink[e];
    }
}
