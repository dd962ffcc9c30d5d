/* lib/facedet/occlusion: the colour-only mouth occlusion cue on synthetic faces. A 200x200
 * image of skin with red lips (an outer ellipse, a dark inner mouth that opens and closes
 * between frames, pixel noise), and a "mesh" whose 40 lip points lie on the two contours (the
 * other 428 far above, on the forehead). The model learns on clear frames; then:
 *  - talking and noise keep the lip points' factors near 1 (none under 0.5: the factor ramps
 *    down from z_on, a corner may dip a little) and a global light change (dimming, a colour
 *    cast) keeps them 1;
 *  - a box over the mouth (skin-coloured or blue) takes the lip points to 0 and leaves the far
 *    points at 1; the model does not learn the occluder (still 0 after 100 frames, 1 again
 *    once it is gone);
 *  - half a box takes the covered side's points to 0 and leaves the other corner's at 1; a box
 *    over most of the ring takes out the part still seen too;
 *  - pale lips under a skin-coloured box still go to 0 (the one-sided loss of contrast);
 *  - a model learned on an occluder (the session began covered) learns again once the clear
 *    mouth has shown far more contrast than it for relearn_frames frames;
 *  - a mouth under 6 px or a sample outside the image is refused with factors 1. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "facedet/occlusion.h"

#define W 200
#define H 200
static uint8_t img[W * H * 3];
static float pts[FACEDET_N_MESH][3];
static float factor[FACEDET_N_MESH];

static const int outer_lip[20] = {61,  185, 40,  39,  37,  0,   267, 269, 270, 409,
                                  291, 375, 321, 405, 314, 17,  84,  181, 91,  146};
static const int inner_lip[20] = {78,  191, 80,  81,  82,  13,  312, 311, 310, 415,
                                  308, 324, 318, 402, 317, 14,  87,  178, 88,  95};

static unsigned rng_state = 12345;
static int noise(int amp)
{
    rng_state = rng_state * 1103515245u + 12345u;
    return (int)((rng_state >> 16) % (unsigned)(2 * amp + 1)) - amp;
}

static uint8_t clamp8(double v)
{
    return v < 0 ? 0 : v > 255 ? 255 : (uint8_t)lrint(v);
}

/* A face with the mouth centred at (100, 120), half-width a, outer half-height b, opening
 * open (inner half-height, px), colours scaled by gain[3]. */
static double lip[3] = {190, 70, 80};
static void draw(double a, double b, double open, const double gain[3])
{
    const double cx = 100, cy = 120, ai = 0.8 * a;
    const double skin[3] = {220, 170, 140}, dark[3] = {40, 20, 25};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double u = (x + 0.5 - cx) / a, v = (y + 0.5 - cy) / b;
            double ui = (x + 0.5 - cx) / ai, vi = (y + 0.5 - cy) / (open > 0.5 ? open : 0.5);
            const double *c = skin;
            if (u * u + v * v < 1)
                c = ui * ui + vi * vi < 1 ? dark : lip;
            for (int k = 0; k < 3; k++)
                img[3 * (y * W + x) + k] = clamp8(gain[k] * (c[k] + noise(6)));
        }
    for (int i = 0; i < FACEDET_N_MESH; i++)
        pts[i][0] = 100, pts[i][1] = 30, pts[i][2] = 0;
    for (int j = 0; j < 20; j++) {
        /* upper lip: the subject's right corner (image left) to the left one; then back */
        double th = j <= 10 ? M_PI - M_PI * j / 10 : -M_PI * (j - 10) / 10;
        pts[outer_lip[j]][0] = (float)(cx + a * cos(th));
        pts[outer_lip[j]][1] = (float)(cy - b * sin(th));
        pts[inner_lip[j]][0] = (float)(cx + ai * cos(th));
        pts[inner_lip[j]][1] = (float)(cy - (open > 0.5 ? open : 0.5) * sin(th));
    }
}

/* A box of colour c over x0..x1, y0..y1 (with noise). */
static void box(int x0, int y0, int x1, int y1, const double c[3])
{
    for (int y = y0; y < y1; y++)
        for (int x = x0; x < x1; x++)
            for (int k = 0; k < 3; k++)
                img[3 * (y * W + x) + k] = clamp8(c[k] + noise(6));
}

static const double unit[3] = {1, 1, 1};

/* Learn on talking frames (the mouth opening 0..8 px). */
static void learn(occl_t *o)
{
    occl_init(o, NULL);
    for (int f = 0; f < o->p.init_frames; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.9), unit);
        CHECK(occl_frame(o, img, W, H, (const float(*)[3])pts, factor, NULL) == OCCL_OK);
    }
}

static float lip_mean(void)
{
    float s = 0;
    for (int j = 0; j < 20; j++)
        s += factor[outer_lip[j]] + factor[inner_lip[j]];
    return s / 40;
}

static void test_features_contrast(void)
{
    /* Flat colours (no noise): the contrast is log((lip + 4) / (skin + 4)) per channel, split
     * into chroma (minus the mean over R, G, B) and brightness (the mean). */
    rng_state = 1;
    draw(30, 12, 2, unit);
    /* remove the noise: repaint flat */
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double u = (x + 0.5 - 100) / 30, v = (y + 0.5 - 120) / 12.0;
            double ui = (x + 0.5 - 100) / 24, vi = (y + 0.5 - 120) / 2.0;
            int lipc = u * u + v * v < 1 && !(ui * ui + vi * vi < 1);
            int dark = u * u + v * v < 1 && ui * ui + vi * vi < 1;
            uint8_t c[3] = {220, 170, 140};
            if (lipc)
                c[0] = 190, c[1] = 70, c[2] = 80;
            if (dark)
                c[0] = 40, c[1] = 20, c[2] = 25;
            memcpy(img + 3 * (y * W + x), c, 3);
        }
    float feat[OCCL_N_SAMPLES][OCCL_N_FEAT];
    CHECK(occl_features(img, W, H, (const float(*)[3])pts, feat) == OCCL_OK);
    double r = log(194.0 / 224), g = log(74.0 / 174), bl = log(84.0 / 144), m = (r + g + bl) / 3;
    /* the middle of the upper and of the lower lip (samples 5 and 15): all lip vs all skin */
    for (int j = 5; j <= 15; j += 10) {
        CHECK_NEAR(feat[j][0], r - m, 1e-4);
        CHECK_NEAR(feat[j][1], g - m, 1e-4);
        CHECK_NEAR(feat[j][2], m, 1e-4);
    }
}

static void test_light_invariance(void)
{
    /* A per-channel gain on the whole image (dimming to 55 % with a warm cast) hardly moves
     * the features: both pixels of a sample see the same gain. */
    rng_state = 7;
    float f1[OCCL_N_SAMPLES][OCCL_N_FEAT], f2[OCCL_N_SAMPLES][OCCL_N_FEAT];
    draw(30, 12, 3, unit);
    CHECK(occl_features(img, W, H, (const float(*)[3])pts, f1) == OCCL_OK);
    const double g[3] = {0.65, 0.55, 0.45};
    rng_state = 7;
    draw(30, 12, 3, g);
    CHECK(occl_features(img, W, H, (const float(*)[3])pts, f2) == OCCL_OK);
    for (int j = 0; j < OCCL_N_SAMPLES; j++)
        for (int k = 0; k < OCCL_N_FEAT; k++)
            CHECK_NEAR(f1[j][k], f2[j][k], 0.05);
}

static void test_talking_stays_clear(void)
{
    occl_t o;
    rng_state = 11;
    learn(&o);
    occl_result_t res;
    for (int f = 0; f < 60; f++) {
        /* other phases of the opening (up to 8.5 px) and a slightly wider mouth */
        draw(30 + (f % 3), 12, 4.5 + 4 * sin(f * 1.3 + 0.4), unit);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
        CHECK(res.scored == 1);
        for (int i = 0; i < FACEDET_N_MESH; i++)
            CHECK(factor[i] > 0.5f); /* lowered a little at most, never taken out */
        CHECK(res.occluded_fraction == 0.0f);
        CHECK(lip_mean() > 0.95f);
    }
    /* and under a global light change */
    const double g[3] = {0.6, 0.5, 0.45};
    for (int f = 0; f < 20; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.7), g);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
        CHECK(lip_mean() == 1.0f);
    }
}

static void covered(const double c[3])
{
    occl_t o;
    rng_state = 21;
    learn(&o);
    occl_result_t res;
    for (int f = 0; f < 5; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.9), unit);
        box(55, 95, 145, 150, c);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    CHECK(res.scored == 1);
    CHECK(res.score > o.p.z_off);
    CHECK(res.occluded_fraction > 0.9f);
    for (int j = 0; j < 20; j++)
        CHECK(factor[outer_lip[j]] == 0.0f && factor[inner_lip[j]] == 0.0f);
    CHECK(factor[10] == 1.0f && factor[152] == 1.0f); /* far points (on the forehead here) */
    /* The occluder was not learned: 100 occluded frames later it still scores occluded, and
     * the clear mouth is clear again within a few frames (the temporal smoothing). */
    for (int f = 0; f < 100; f++) {
        draw(30, 12, 4, unit);
        box(55, 95, 145, 150, c);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    CHECK(lip_mean() == 0.0f);
    CHECK(o.n_stronger == 0 && o.n_learned == o.p.init_frames);
    for (int f = 0; f < 6; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.9), unit);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    CHECK(lip_mean() == 1.0f);
}

static void test_skin_box(void)
{
    /* the occluder has the face's own skin colour, slightly lighter (a hand) */
    const double hand[3] = {228, 178, 150};
    covered(hand);
}

static void test_blue_box(void)
{
    const double blue[3] = {60, 90, 170};
    covered(blue);
}

static void test_pale_lips(void)
{
    /* Lips barely redder than the skin (214,152,134 on 220,170,140: a contrast of about 6
     * floored standard deviations), under a box of the skin's own colour: the contrast
     * collapses to 0 along its learned direction -- one-sided z ~6, over z_off, while the
     * RMS over the 3 features alone would be ~3.4 -- so the lip points go to 0. */
    const double pale[3] = {214, 152, 134}, red[3] = {190, 70, 80}, skin[3] = {220, 170, 140};
    memcpy(lip, pale, sizeof lip);
    occl_t o;
    rng_state = 41;
    learn(&o);
    occl_result_t res;
    for (int f = 0; f < 5; f++) {
        draw(30, 12, 3, unit);
        box(55, 95, 145, 150, skin);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    memcpy(lip, red, sizeof lip);
    CHECK(lip_mean() == 0.0f);
}

static void test_mostly_covered(void)
{
    /* A box over 60 % of the ring: the ring's majority is occluded, so the points of the
     * part still seen are taken out too (their mesh positions are no longer trusted). */
    occl_t o;
    rng_state = 51;
    learn(&o);
    occl_result_t res;
    const double blue[3] = {60, 90, 170};
    for (int f = 0; f < 5; f++) {
        draw(30, 12, 3, unit);
        box(50, 95, 112, 150, blue);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    CHECK(res.occluded_fraction > 0.5f && res.occluded_fraction < 0.9f);
    CHECK(lip_mean() == 0.0f);
    CHECK(factor[291] == 0.0f); /* the uncovered corner */
}

static void test_half_covered(void)
{
    /* A box over the image-left half of the mouth (the subject's right corner, samples 0-3
     * and 17-19): those points fall lower than the other corner's (samples 8-12), which stay
     * 1. */
    occl_t o;
    rng_state = 31;
    learn(&o);
    occl_result_t res;
    const double hand[3] = {228, 178, 150};
    for (int f = 0; f < 5; f++) {
        draw(30, 12, 3, unit);
        box(50, 95, 98, 150, hand);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    float right = 0, left = 0;
    for (int j = 0; j < 3; j++)
        right += factor[outer_lip[j]] + factor[outer_lip[19 - j]];
    for (int j = 9; j <= 11; j++)
        left += factor[outer_lip[j]];
    CHECK(right == 0.0f);
    CHECK(left == 3.0f);
    CHECK(res.occluded_fraction > 0.2f && res.occluded_fraction < 0.8f);
}

static void test_learned_on_occluder(void)
{
    /* The session starts with a skin-coloured box over the mouth: the model learns it. The
     * clear mouth then scores occluded, but with far more contrast than the model has; after
     * relearn_frames such frames the model starts again and, once learned, the mouth is clear.
     * A model learned on the clear mouth never relearns under the box (test_skin_box). */
    const double hand[3] = {228, 178, 150};
    occl_t o;
    occl_init(&o, NULL);
    rng_state = 61;
    occl_result_t res;
    for (int f = 0; f < o.p.init_frames; f++) {
        draw(30, 12, 3, unit);
        box(55, 95, 145, 150, hand);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    int relearned_at = -1;
    for (int f = 0; f < o.p.relearn_frames + 5 && relearned_at < 0; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.9), unit);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
        if (f == 3)
            CHECK(lip_mean() == 0.0f); /* at first the clear mouth looks "occluded" */
        if (res.relearned)
            relearned_at = f;
    }
    CHECK(relearned_at >= o.p.relearn_frames - 3 && relearned_at <= o.p.relearn_frames);
    for (int f = 0; f < o.p.init_frames + 10; f++) {
        draw(30, 12, 4 + 4 * sin(f * 0.9), unit);
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    }
    CHECK(res.scored == 1);
    CHECK(lip_mean() > 0.95f);
    draw(30, 12, 3, unit);
    box(55, 95, 145, 150, hand);
    for (int f = 0; f < 3; f++)
        CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, &res) == OCCL_OK);
    CHECK(lip_mean() == 0.0f);
}

static void test_bad_input(void)
{
    occl_t o;
    occl_init(&o, NULL);
    draw(2.5, 1.5, 0.5, unit); /* a 5 px mouth */
    for (int i = 0; i < FACEDET_N_MESH; i++)
        factor[i] = 0.5f;
    CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, NULL) == OCCL_EARG);
    for (int i = 0; i < FACEDET_N_MESH; i++)
        CHECK(factor[i] == 1.0f);
    CHECK(o.n_learned == 0);
    draw(30, 12, 2, unit);
    pts[61][0] = 1; /* a sample outside the image */
    CHECK(occl_frame(&o, img, W, H, (const float(*)[3])pts, factor, NULL) == OCCL_EARG);
    CHECK(occl_frame(&o, NULL, W, H, (const float(*)[3])pts, factor, NULL) == OCCL_EARG);
    CHECK(o.n_learned == 0);
}

int main(void)
{
    RUN(test_features_contrast);
    RUN(test_light_invariance);
    RUN(test_talking_stays_clear);
    RUN(test_skin_box);
    RUN(test_blue_box);
    RUN(test_half_covered);
    RUN(test_pale_lips);
    RUN(test_mostly_covered);
    RUN(test_learned_on_occluder);
    RUN(test_bad_input);
    CHECK_EXIT();
}
