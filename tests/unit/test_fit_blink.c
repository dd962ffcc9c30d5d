/* lib/fit/blink.h: the aperture ratio of a drawn eye (lid contour as facedet.h lays out the
 * refined eye: 0 outer corner, 1..7 lower lid, 8 inner corner, 9..15 upper lid), its pose
 * correction, and the mapping to eyeBlink: open 0, closed 1, linear between, the per-user
 * reference, an eye not seen decaying to open, never NaN. */
#include "check.h"
#include "fit/blink.h"

/* An eye of width w px at (x0, y0), lids opened to gap px at the middle (a lens shape:
 * the gap at fraction u of the width is gap * 4u(1-u)... halved to each lid), turned by
 * angle a; the points after the lid contour repeat the corners (blink.c reads only 0..15). */
static void draw_eye(float (*eye)[2], float x0, float y0, float w, float gap, float a)
{
    float ca = cosf(a), sa = sinf(a);
    for (int i = 0; i < FACEDET_N_EYE; i++) {
        float u, v;
        if (i <= 8) { /* 0..8: lower lid, outer to inner (image y down: below = +v) */
            u = (float)i / 8;
            v = gap / 2 * 4 * u * (1 - u);
        } else if (i <= 15) { /* 9..15: upper lid, outer to inner */
            u = (float)(i - 8) / 8;
            v = -gap / 2 * 4 * u * (1 - u);
        } else {
            u = 0, v = 0;
        }
        float x = u * w, y = v;
        eye[i][0] = x0 + x * ca - y * sa;
        eye[i][1] = y0 + x * sa + y * ca;
    }
}

static void aperture(void)
{
    float eye[FACEDET_N_EYE][2];
    draw_eye(eye, 100, 200, 40, 12, 0);
    /* lid points 3..6 / 11..14 at u = 3/8..6/8: mean 4u(1-u) = (15+16+15+12)/64 */
    float want = 12 * (15 + 16 + 15 + 12) / 64.0f / 40;
    CHECK(fabsf(fit_blink_aperture((const float(*)[2])eye, NULL) - want) < 1e-4f);
    /* scale and in-plane rotation do not change it */
    draw_eye(eye, 300, 50, 80, 24, 0.6f);
    CHECK(fabsf(fit_blink_aperture((const float(*)[2])eye, NULL) - want) < 1e-4f);
    /* the frontal pose is no correction; a yaw of 60 degrees about y (the width seen at
     * half): the ratio read is doubled back down... the image ratio of a yawed eye is 2x,
     * the correction halves it */
    float q0[4] = {1, 0, 0, 0};
    CHECK(fabsf(fit_blink_aperture((const float(*)[2])eye, q0) - want) < 1e-4f);
    float h = 0.5235988f; /* 30 degrees: half of 60 */
    float qy[4] = {cosf(h), 0, sinf(h), 0};
    draw_eye(eye, 100, 200, 20, 12, 0); /* 40 px seen as 20 */
    CHECK(fabsf(fit_blink_aperture((const float(*)[2])eye, qy) - want) < 1e-3f);
    /* degenerate and non-finite eyes give 0 */
    draw_eye(eye, 100, 200, 0.5f, 12, 0);
    CHECK(fit_blink_aperture((const float(*)[2])eye, NULL) == 0);
    draw_eye(eye, 100, 200, 40, 12, 0);
    eye[12][1] = NAN;
    CHECK(fit_blink_aperture((const float(*)[2])eye, NULL) == 0);
}

/* Both eyes drawn with gaps g0, g1 (px, width 40) into eyes[2 * FACEDET_N_EYE]. */
static void draw_pair(float (*eyes)[2], float g0, float g1)
{
    draw_eye(eyes, 100, 200, 40, g0, 0);
    draw_eye(eyes + FACEDET_N_EYE, 200, 200, 40, g1, 0);
}

static void mapping(void)
{
    fit_blink_params_t p;
    fit_blink_default_params(&p);
    CHECK(p.full < p.start && p.open > 0);
    p.adapt = 0; /* a fixed reference first */
    fit_blink_t b;
    fit_blink_init(&b, &p);
    float eyes[2 * FACEDET_N_EYE][2], conf[2 * FACEDET_N_EYE], out[2];
    for (int i = 0; i < 2 * FACEDET_N_EYE; i++)
        conf[i] = 1;
    float k = (15 + 16 + 15 + 12) / 64.0f / 40; /* ratio per px of gap */
    /* open: the reference's ratio, eyeBlink 0 */
    draw_pair(eyes, p.open / k, p.open / k);
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] == 0 && out[1] == 0);
    /* eye 0 closed (gap 0.1 x), eye 1 halfway between start and full */
    float mid = (p.start + p.full) / 2;
    draw_pair(eyes, 0.1f * p.open / k, mid * p.open / k);
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] == 1);
    CHECK(fabsf(out[1] - 0.5f) < 1e-3f);
    /* just above start: 0; just below full: 1 */
    draw_pair(eyes, (p.start + 0.01f) * p.open / k, (p.full - 0.01f) * p.open / k);
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] == 0 && out[1] == 1);
    /* no face: the last values decay to open, never NaN */
    fit_blink_frame(&b, NULL, NULL, NULL, out);
    CHECK(out[0] == 0 && fabsf(out[1] - p.decay) < 1e-6f);
    for (int i = 0; i < 200; i++)
        fit_blink_frame(&b, NULL, NULL, NULL, out);
    CHECK(out[1] >= 0 && out[1] < 1e-6f);
    /* low confidence: not seen either (the closed eye is not read) */
    draw_pair(eyes, 0, 0);
    for (int i = 0; i < 2 * FACEDET_N_EYE; i++)
        conf[i] = p.min_conf / 2;
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] < 1e-6f && out[1] < 1e-6f);
    /* NaN points: never a NaN out */
    for (int i = 0; i < 2 * FACEDET_N_EYE; i++)
        conf[i] = 1, eyes[i][0] = NAN;
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(isfinite(out[0]) && isfinite(out[1]) && out[0] >= 0 && out[1] >= 0);
}

/* The per-user reference: a user whose open eye reads 1.4x the default ratio is read open
 * after the tracker has seen a few seconds of it, and then a blink of that user is still 1;
 * a closing eye pulls the reference down only slowly. */
static void adaptation(void)
{
    fit_blink_params_t p;
    fit_blink_default_params(&p);
    CHECK(p.adapt > 0);
    fit_blink_t b;
    fit_blink_init(&b, &p);
    float eyes[2 * FACEDET_N_EYE][2], conf[2 * FACEDET_N_EYE], out[2];
    for (int i = 0; i < 2 * FACEDET_N_EYE; i++)
        conf[i] = 1;
    float k = (15 + 16 + 15 + 12) / 64.0f / 40;
    float user = 1.4f * p.open;
    for (int i = 0; i < 300; i++) {
        draw_pair(eyes, user / k, user / k);
        fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    }
    CHECK(fabsf(b.ref[0] - user) < 0.05f * user && fabsf(b.ref[1] - user) < 0.05f * user);
    /* a small user eye at the default's 0.8 x reads as a blink before, open after adapting */
    fit_blink_init(&b, &p);
    float small = 0.6f * p.open;
    draw_pair(eyes, small / k, small / k);
    fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] > 0.5f);
    /* it reads closing, so it feeds the reference at a tenth of the step: still a blink a
     * blink's length later (5 frames), read open within 20 s */
    for (int i = 0; i < 5; i++)
        fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] > 0.5f && b.ref[0] > 0.97f * p.open);
    for (int i = 0; i < 600; i++)
        fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] == 0 && fabsf(b.ref[0] - small) < 0.05f * small);
    /* a long closure after adapting leaves the reference as it was */
    fit_blink_init(&b, &p);
    for (int i = 0; i < 300; i++) {
        draw_pair(eyes, user / k, user / k);
        fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    }
    float ra = b.ref[1];
    draw_pair(eyes, 0.05f * user / k, 0.05f * user / k);
    for (int i = 0; i < 60; i++)
        fit_blink_frame(&b, (const float(*)[2])eyes, conf, NULL, out);
    CHECK(out[0] == 1 && out[1] == 1 && b.ref[1] > 0.85f * ra && b.ref[1] < ra);
}

int main(void)
{
    RUN(aperture);
    RUN(mapping);
    RUN(adaptation);
    CHECK_EXIT();
}
