/* The gestural coarticulation model (lib/actor/gesture.h) and the actor's --coart switch:
 * bilabials seal the lips (as weights over many speaking styles, and as geometry on the face
 * model when data/face.model is here), rounding anticipates an upcoming rounded vowel across
 * consonants but not beyond the look-ahead span, lips close faster than they release, pauses
 * move, and everything is deterministic for a seed. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "actor/actor.h"
#include "actor/gesture.h"
#include "actor/viseme.h"
#include "check.h"
#include "model/model.h"
#include "phone/phone.h"

static ml_model_t *model; /* data/face.model, or NULL (the geometric case skips) */

static int ph(const char *name) { return phoneset_id(name); }

/* Run a fresh model of seed over the timeline at 100 Hz into out[k][VIS_CHANNELS]. */
static void run(uint64_t seed, const tts_phone_t *p, size_t n, int steps, float (*out)[VIS_CHANNELS])
{
    gesture_style_t s;
    gesture_style_from_seed(seed, &s);
    gesture_t *g = gesture_new(&s, seed);
    for (int k = 0; k < steps; k++)
        gesture_step(g, p, n, k / 100.0, out[k]);
    gesture_free(g);
}

static void test_bilabial_closure_is_hard(void)
{
    /* "a m a" with a short (60 ms) m between open vowels: the jaw stays partly open, the lips
     * must still meet. */
    tts_phone_t p[] = {{PHONE_SIL, 0, 0.3},        {ph("aa"), 0.3, 0.5}, {ph("m"), 0.5, 0.56},
                       {ph("aa"), 0.56, 0.8},      {ph("b"), 0.8, 0.87}, {ph("iy"), 0.87, 1.1},
                       {PHONE_SIL, 1.1, 1.6}};
    static float o[160][VIS_CHANNELS];
    for (uint64_t seed = 1; seed <= 30; seed++) {
        run(seed, p, 7, 160, o);
        for (int k = 50; k < 56; k++) {
            CHECK(o[k][VIS_MOUTH_CLOSE] == o[k][VIS_JAW_OPEN]); /* sealed over the jaw */
            CHECK(o[k][VIS_PRESS] > 0.1f);
        }
        for (int k = 80; k < 87; k++)
            CHECK(o[k][VIS_MOUTH_CLOSE] == o[k][VIS_JAW_OPEN]);
        /* and open in the vowels: the closure is not everywhere */
        CHECK(o[40][VIS_JAW_OPEN] - o[40][VIS_MOUTH_CLOSE] > 0.2f);
        CHECK(o[70][VIS_JAW_OPEN] - o[70][VIS_MOUTH_CLOSE] > 0.2f);
        for (int k = 0; k < 160; k++)
            for (int c = 0; c < VIS_CHANNELS; c++)
                CHECK(o[k][c] >= 0 && o[k][c] <= 1 && o[k][VIS_MOUTH_CLOSE] <= o[k][VIS_JAW_OPEN]);
    }
}

/* The lips on the face model: the inner-lip gap (landmark 62 to 66) in the middle of m is
 * under 1.5 mm, and over 4 mm in the vowel before it. */
static void test_bilabial_closure_geometry(void)
{
    if (!model)
        SKIP("no data/face.model");
    uint32_t ne = ml_n_exp(model), nid = ml_n_id(model), nl;
    const uint32_t *lm = ml_landmarks(model, &nl);
    CHECK(lm && nl >= 68);
    const char **names = malloc(sizeof(char *) * ne);
    for (uint32_t i = 0; i < ne; i++)
        names[i] = ml_expr_name(model, i);
    tts_phone_t p[] = {{PHONE_SIL, 0, 0.3}, {ph("aa"), 0.3, 0.55}, {ph("m"), 0.55, 0.63},
                       {ph("aa"), 0.63, 0.9}, {PHONE_SIL, 0.9, 1.3}};
    float *w = malloc(sizeof(float) * ne), *wid = calloc(nid ? nid : 1, sizeof(float));
    float *v = malloc(sizeof(float) * 3 * ml_n_vertices(model));
    for (uint64_t seed = 1; seed <= 4; seed++) {
        actor_opts_t o;
        actor_default_opts(&o);
        o.seed = seed;
        o.coart = ACTOR_COART_GESTURAL;
        actor_t *a = actor_new(names, (int)ne, &o);
        CHECK(a);
        double gap_m = 0, gap_aa = 0;
        for (int k = 0; k <= 60; k++) {
            float r[4], t[3];
            actor_step(a, p, 5, k / 100.0, r, t, w);
            if (k == 45 || k == 59) {
                CHECK(ml_eval(model, wid, w, v) == 0);
                const float *top = v + 3 * lm[62], *bot = v + 3 * lm[66];
                double gap = top[1] - bot[1];
                if (k == 45)
                    gap_aa = gap;
                else
                    gap_m = gap;
            }
        }
        actor_free(a);
        CHECK(gap_m < 0.15);
        CHECK(gap_aa > 0.4);
    }
    free(w), free(wid), free(v), free(names);
}

static void test_rounding_anticipates(void)
{
    /* iy, then the consonants s t (unspecified for the lips), then uw or iy. */
    tts_phone_t to_uw[] = {{PHONE_SIL, 0, 0.1}, {ph("iy"), 0.1, 0.3}, {ph("s"), 0.3, 0.4},
                           {ph("t"), 0.4, 0.48}, {ph("uw"), 0.48, 0.7}, {PHONE_SIL, 0.7, 1.2}};
    tts_phone_t to_iy[6];
    memcpy(to_iy, to_uw, sizeof to_iy);
    to_iy[4].phone = ph("iy");
    /* a long cluster: uw more than the longest look-ahead (0.35 s) plus lead away */
    tts_phone_t far[] = {{PHONE_SIL, 0, 0.1}, {ph("iy"), 0.1, 0.3}, {ph("s"), 0.3, 0.5},
                         {ph("t"), 0.5, 0.7},  {ph("k"), 0.7, 0.9},  {ph("uw"), 0.9, 1.1},
                         {PHONE_SIL, 1.1, 1.5}};
    static float a[120][VIS_CHANNELS], b[120][VIS_CHANNELS], c[150][VIS_CHANNELS];
    for (uint64_t seed = 1; seed <= 30; seed++) {
        run(seed, to_uw, 6, 120, a);
        run(seed, to_iy, 6, 120, b);
        run(seed, far, 7, 150, c);
        /* 40 ms before uw, inside t: the lips are already rounding, for uw only */
        CHECK(a[44][VIS_PUCKER] > 0.15f);
        CHECK(a[44][VIS_PUCKER] > a[25][VIS_PUCKER] + 0.12f);
        CHECK(b[44][VIS_PUCKER] < 0.03f);
        /* 500 ms ahead the rounding has not started */
        CHECK(c[40][VIS_PUCKER] < 0.03f);
        CHECK(c[85][VIS_PUCKER] > 0.15f);
    }
}

/* The lips close fast and release slowly (asymmetric time constants): mouthPress rises from
 * 10 % to 90 % of its held value in less time than it takes to fall back. */
static void test_lips_close_faster_than_release(void)
{
    tts_phone_t p[] = {{PHONE_SIL, 0, 0.2}, {ph("aa"), 0.2, 0.6}, {ph("m"), 0.6, 1.0},
                       {ph("aa"), 1.0, 1.6}, {PHONE_SIL, 1.6, 2.0}};
    static float o[200][VIS_CHANNELS];
    for (uint64_t seed = 1; seed <= 30; seed++) {
        run(seed, p, 5, 200, o);
        /* press as it would be without the hard floor: take the plateau and the 10/90 %
         * crossings of the smooth parts either side */
        double top = o[90][VIS_PRESS];
        CHECK(top > 0.2);
        int r10 = -1, r90 = -1, f90 = -1, f10 = -1;
        for (int k = 40; k < 100; k++) {
            if (r10 < 0 && o[k][VIS_PRESS] >= 0.1 * top) r10 = k;
            if (r90 < 0 && o[k][VIS_PRESS] >= 0.9 * top) r90 = k;
        }
        for (int k = 95; k < 200; k++) {
            if (f90 < 0 && o[k][VIS_PRESS] <= 0.9 * top) f90 = k;
            if (f10 < 0 && o[k][VIS_PRESS] <= 0.1 * top) f10 = k;
        }
        CHECK(r10 >= 0 && r90 >= 0 && f90 >= 0 && f10 >= 0);
        CHECK(r90 - r10 < f10 - f90);
        CHECK(r90 <= 62); /* closed within 20 ms of the acoustic onset of m */
    }
}

static const char *const names8[] = {"jawOpen", "mouthClose", "mouthPress_L", "mouthPress_R",
                                      "mouthPucker", "eyeBlink_L", "eyeBlink_R", "mouthRollLower"};

static void test_deterministic_and_distinct(void)
{
    tts_phone_t p[] = {{PHONE_SIL, 0, 0.4},  {ph("hh"), 0.4, 0.5}, {ph("ow"), 0.5, 0.75},
                       {ph("m"), 0.75, 0.85}, {ph("iy"), 0.85, 1.1}, {PHONE_SIL, 1.1, 3.5},
                       {ph("b"), 3.5, 3.6},  {ph("aa"), 3.6, 3.9}, {PHONE_SIL, 3.9, 4.5}};
    actor_opts_t o;
    actor_default_opts(&o);
    o.seed = 11;
    o.coart = ACTOR_COART_GESTURAL;
    actor_t *a = actor_new(names8, 8, &o), *b = actor_new(names8, 8, &o);
    actor_opts_t o2 = o;
    o2.seed = 12;
    actor_t *c = actor_new(names8, 8, &o2);
    actor_opts_t cm = o;
    cm.coart = ACTOR_COART_COHEN_MASSARO;
    actor_t *d = actor_new(names8, 8, &cm);
    actor_opts_t still = o;
    still.silent_motion = 0;
    actor_t *e = actor_new(names8, 8, &still);
    CHECK(a && b && c && d && e);
    double diff_seed = 0, diff_model = 0, pause_min = 1, pause_max = 0, still_min = 1, still_max = 0;
    for (int k = 0; k < 450; k++) {
        double t = k / 100.0;
        float ra[4], ta[3], wa[8], rb[4], tb[3], wb[8], wc[8], wd[8], we[8];
        actor_step(a, p, 9, t, ra, ta, wa);
        actor_step(b, p, 9, t, rb, tb, wb);
        CHECK(!memcmp(ra, rb, sizeof ra) && !memcmp(ta, tb, sizeof ta));
        actor_step(c, p, 9, t, rb, tb, wc);
        actor_step(d, p, 9, t, rb, tb, wd);
        actor_step(e, p, 9, t, rb, tb, we);
        CHECK(!memcmp(wa, wb, sizeof wa));
        for (int i = 0; i < 8; i++) {
            if (i == 5 || i == 6)
                continue; /* blinks are the same in both models */
            diff_seed += fabs(wa[i] - wc[i]);
            diff_model += fabs(wa[i] - wd[i]);
        }
        if (t > 1.5 && t < 3.3) { /* inside the long pause, into the in-breath before b */
            double m = wa[0] + wa[2] + wa[7];
            pause_min = fmin(pause_min, m), pause_max = fmax(pause_max, m);
            double s = we[0] + we[2] + we[7];
            still_min = fmin(still_min, s), still_max = fmax(still_max, s);
        }
    }
    CHECK(diff_seed > 1.0);  /* another seed, another speaker */
    CHECK(diff_model > 1.0); /* not Cohen–Massaro under another name */
    CHECK(pause_max - pause_min > 0.03); /* the mouth moves in a pause (breathing, in-breath) */
    CHECK(still_max - still_min < 0.003); /* and settles to rest without silent motion */
    actor_free(a), actor_free(b), actor_free(c), actor_free(d), actor_free(e);
    CHECK(actor_coart_from_name("gestural") == ACTOR_COART_GESTURAL);
    CHECK(actor_coart_from_name("cohen-massaro") == ACTOR_COART_COHEN_MASSARO);
    CHECK(actor_coart_from_name("Gestural") == -1);
}

/* The per-pause choices come from the seed and the pause, not the call sequence: stepping at
 * 100 Hz and at 50 Hz gives the same plan (the planned targets) at common times. */
static void test_plan_independent_of_step_rate(void)
{
    tts_phone_t p[] = {{PHONE_SIL, 0, 2.0}, {ph("aa"), 2.0, 2.3}, {PHONE_SIL, 2.3, 4.0}};
    gesture_style_t s;
    gesture_style_from_seed(5, &s);
    s.p_lick = 1; /* make the pause gesture certain */
    gesture_t *g = gesture_new(&s, 5), *h = gesture_new(&s, 5);
    float o[VIS_CHANNELS], pa[VIS_CHANNELS], pb[VIS_CHANNELS];
    double lick = 0;
    for (int k = 0; k < 400; k++) {
        gesture_step(g, p, 3, k / 100.0, o);
        if (k % 2 == 0)
            gesture_step(h, p, 3, k / 100.0, o);
        gesture_plan(g, p, 3, k / 100.0, pa);
        gesture_plan(h, p, 3, k / 100.0, pb);
        CHECK(!memcmp(pa, pb, sizeof pa));
        if (pa[VIS_ROLL_LOWER] > lick)
            lick = pa[VIS_ROLL_LOWER];
    }
    CHECK(lick > 0.2); /* the lick happens in one of the pauses */
    gesture_free(g), gesture_free(h);
}

int main(void)
{
    const char *root = getenv("AVFACE_ROOT");
    char mpath[512], err[256];
    snprintf(mpath, sizeof mpath, "%s/data/face.model", root ? root : ".");
    if (ml_load(mpath, &model, err, sizeof err))
        model = NULL;
    RUN(test_bilabial_closure_is_hard);
    RUN(test_bilabial_closure_geometry);
    RUN(test_rounding_anticipates);
    RUN(test_lips_close_faster_than_release);
    RUN(test_deterministic_and_distinct);
    RUN(test_plan_independent_of_step_rate);
    if (model)
        ml_free(model);
    CHECK_EXIT();
}
