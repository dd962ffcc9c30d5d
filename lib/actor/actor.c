#include "actor.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "actor/gesture.h"
#include "actor/viseme.h"
#include "phone/phone.h"
#include "util/quat.h"
#include "util/rng.h"

#define N_SINES 3

struct actor {
    actor_opts_t o;
    int n_exp;
    rng_t rng;
    /* model expression index per viseme channel (and side); -1 if the model lacks it */
    int idx[VIS_CHANNELS][2];
    int blink_l, blink_r, brow_in, brow_out_l, brow_out_r, brow_down_l, brow_down_r, smile_l,
        smile_r, press_l, press_r, pucker, mouth_left, mouth_right, cheek_sq_l, cheek_sq_r;
    double articulation, idle_smile;
    double sine_f[6][N_SINES], sine_ph[6][N_SINES], sine_a[6][N_SINES];
    /* stateful parts */
    double last_t, jaw, jaw_v;
    double next_blink, blink_start;
    double brow_start, brow_amp, next_brow;
    double gesture_start, gesture_len;
    int gesture;
    int started;
    gesture_t *gesture_model; /* ACTOR_COART_GESTURAL only */
};

int actor_coart_from_name(const char *name)
{
    if (!strcmp(name, "cohen-massaro"))
        return ACTOR_COART_COHEN_MASSARO;
    if (!strcmp(name, "gestural"))
        return ACTOR_COART_GESTURAL;
    return -1;
}

void actor_default_opts(actor_opts_t *o)
{
    memset(o, 0, sizeof *o);
    o->seed = 1;
    o->yaw_deg = 15;
    o->pitch_deg = 8;
    o->roll_deg = 4;
    o->sway_cm = 1.5;
    o->distance_cm = 70;
    o->blink_interval_s = 3.5;
    o->silent_motion = 1;
}

static int find(const char *const *names, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(names[i], name))
            return i;
    return -1;
}

actor_t *actor_new(const char *const *names, int n_exp, const actor_opts_t *o)
{
    actor_t *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    a->o = *o;
    a->n_exp = n_exp;
    rng_seed(&a->rng, o->seed);
    char buf[64];
    for (int c = 0; c < VIS_CHANNELS; c++) {
        const char *base = viseme_channel_name(c);
        if (viseme_channel_sided(c)) {
            snprintf(buf, sizeof buf, "%s_L", base);
            a->idx[c][0] = find(names, n_exp, buf);
            snprintf(buf, sizeof buf, "%s_R", base);
            a->idx[c][1] = find(names, n_exp, buf);
        } else {
            a->idx[c][0] = find(names, n_exp, base);
            a->idx[c][1] = -1;
        }
    }
    a->blink_l = find(names, n_exp, "eyeBlink_L");
    a->blink_r = find(names, n_exp, "eyeBlink_R");
    a->brow_in = find(names, n_exp, "browInnerUp_L");
    a->brow_out_l = find(names, n_exp, "browOuterUp_L");
    a->brow_out_r = find(names, n_exp, "browOuterUp_R");
    a->brow_down_l = find(names, n_exp, "browDown_L");
    a->brow_down_r = find(names, n_exp, "browDown_R");
    a->smile_l = find(names, n_exp, "mouthSmile_L");
    a->smile_r = find(names, n_exp, "mouthSmile_R");
    a->press_l = find(names, n_exp, "mouthPress_L");
    a->press_r = find(names, n_exp, "mouthPress_R");
    a->pucker = find(names, n_exp, "mouthPucker");
    a->mouth_left = find(names, n_exp, "mouthLeft");
    a->mouth_right = find(names, n_exp, "mouthRight");
    a->cheek_sq_l = find(names, n_exp, "cheekSquint_L");
    a->cheek_sq_r = find(names, n_exp, "cheekSquint_R");
    /* Speaker style from the seed: how strongly this actor articulates, resting smile. */
    a->articulation = rng_range(&a->rng, 0.85, 1.15);
    a->idle_smile = rng_range(&a->rng, 0.0, 0.12);
    /* Head motion: per axis (yaw, pitch, roll, x, y, z) a sum of slow sines with random
     * frequencies (0.05–0.6 Hz) and phases, amplitudes normalised so the peak is the option. */
    for (int ax = 0; ax < 6; ax++) {
        double sum = 0;
        for (int k = 0; k < N_SINES; k++) {
            a->sine_f[ax][k] = rng_range(&a->rng, 0.05, 0.6);
            a->sine_ph[ax][k] = rng_range(&a->rng, 0, 2 * M_PI);
            a->sine_a[ax][k] = rng_range(&a->rng, 0.3, 1.0);
            sum += a->sine_a[ax][k];
        }
        for (int k = 0; k < N_SINES; k++)
            a->sine_a[ax][k] /= sum;
    }
    a->next_blink = rng_range(&a->rng, 0.5, 2.0 * o->blink_interval_s);
    a->blink_start = -10;
    a->next_brow = rng_range(&a->rng, 0.5, 3.0);
    a->brow_start = -10;
    a->gesture = -1;
    if (o->coart == ACTOR_COART_GESTURAL) {
        /* its own random stream, so the head, blinks and brows of a seed stay as they are */
        gesture_style_t st;
        gesture_style_from_seed(o->seed, &st);
        if (!o->silent_motion)
            st.breath_amp = st.inhale_open = st.p_lick = st.p_press = st.p_open = 0;
        a->gesture_model = gesture_new(&st, o->seed);
        if (!a->gesture_model) {
            free(a);
            return NULL;
        }
    }
    return a;
}

void actor_free(actor_t *a)
{
    if (a)
        gesture_free(a->gesture_model);
    free(a);
}

static double head_axis(const actor_t *a, int ax, double t)
{
    double v = 0;
    for (int k = 0; k < N_SINES; k++)
        v += a->sine_a[ax][k] * sin(2 * M_PI * a->sine_f[ax][k] * t + a->sine_ph[ax][k]);
    return v;
}



static void add(float *w, int n, int i, double v)
{
    if (i >= 0 && i < n) {
        double x = w[i] + v;
        w[i] = (float)(x < 0 ? 0 : x > 1 ? 1 : x);
    }
}

/* Is t inside a silence of at least min_s, at least margin_s from its ends? */
static int in_long_silence(const tts_phone_t *ph, size_t n, double t, double min_s, double *start,
                           double *len)
{
    for (size_t i = 0; i < n; i++) {
        if (ph[i].phone != PHONE_SIL || t < ph[i].start_s || t >= ph[i].end_s)
            continue;
        double l = ph[i].end_s - ph[i].start_s;
        if (l < min_s)
            return 0;
        *start = ph[i].start_s;
        *len = l;
        return 1;
    }
    return 0;
}

static void mouth_cohen_massaro(actor_t *a, const tts_phone_t *ph, size_t n, double t, double dt,
                                float *w);
static void eyes_brows_head(actor_t *a, double t, float rot[4], float trans[3], float *w);

void actor_step(actor_t *a, const tts_phone_t *ph, size_t n, double t, float rot[4],
                float trans[3], float *w)
{
    int ne = a->n_exp;
    memset(w, 0, sizeof(float) * (size_t)ne);
    double dt = a->started ? t - a->last_t : 0.01;
    if (dt <= 0 || dt > 0.1)
        dt = 0.01;
    a->last_t = t;

    if (a->gesture_model) {
        float vis[VIS_CHANNELS];
        gesture_step(a->gesture_model, ph, n, t, vis);
        a->started = 1;
        for (int c = 0; c < VIS_CHANNELS; c++)
            for (int s = 0; s < 2; s++)
                add(w, ne, a->idx[c][s], vis[c]);
        add(w, ne, a->smile_l, a->idle_smile);
        add(w, ne, a->smile_r, a->idle_smile);
    } else {
        mouth_cohen_massaro(a, ph, n, t, dt, w);
    }
    eyes_brows_head(a, t, rot, trans, w);
}

/* The default mouth: Cohen–Massaro visemes, the jaw spring, the idle smile, pause gestures. */
static void mouth_cohen_massaro(actor_t *a, const tts_phone_t *ph, size_t n, double t, double dt,
                                float *w)
{
    /* Coarticulated visemes; the jaw follows its target through a critically damped spring
     * (~7 Hz), as a heavy jaw lags the lips. */
    int ne = a->n_exp;
    float vis[VIS_CHANNELS];
    viseme_blend(ph, n, t, a->articulation, vis);
    if (!a->started) {
        a->jaw = vis[VIS_JAW_OPEN];
        a->started = 1;
    }
    double wn = 2 * M_PI * 7.0;
    for (int sub = 0; sub < 4; sub++) { /* semi-implicit Euler, 4 substeps for stability */
        double h = dt / 4;
        a->jaw_v += h * (wn * wn * (vis[VIS_JAW_OPEN] - a->jaw) - 2 * wn * a->jaw_v);
        a->jaw += h * a->jaw_v;
    }
    vis[VIS_JAW_OPEN] = (float)(a->jaw < 0 ? 0 : a->jaw > 1 ? 1 : a->jaw);
    if (a->o.cm_seal)
        viseme_seal(ph, n, t, a->articulation, vis); /* over the jaw where it now is */
    for (int c = 0; c < VIS_CHANNELS; c++)
        for (int s = 0; s < 2; s++)
            add(w, ne, a->idx[c][s], vis[c]);

    /* Idle expression. */
    add(w, ne, a->smile_l, a->idle_smile);
    add(w, ne, a->smile_r, a->idle_smile);

    /* Non-speech mouth motion in long pauses: one gesture per pause, smooth in and out. */
    double s0, slen;
    if (a->o.silent_motion && in_long_silence(ph, n, t, 0.8, &s0, &slen)) {
        if (a->gesture_start != s0) {
            a->gesture_start = s0;
            a->gesture = (int)(rng_u64(&a->rng) % 5);
            a->gesture_len = slen;
        }
        double u = (t - s0) / a->gesture_len; /* 0..1 across the pause */
        double env = sin(M_PI * u);
        env = env > 0 ? env * env : 0;
        switch (a->gesture) {
        case 0: add(w, ne, a->smile_l, 0.6 * env); add(w, ne, a->smile_r, 0.6 * env);
                add(w, ne, a->cheek_sq_l, 0.3 * env); add(w, ne, a->cheek_sq_r, 0.3 * env); break;
        case 1: add(w, ne, a->press_l, 0.6 * env); add(w, ne, a->press_r, 0.6 * env); break;
        case 2: add(w, ne, a->pucker, 0.6 * env); break;
        case 3: add(w, ne, a->mouth_left, 0.5 * env); break;
        default: add(w, ne, a->mouth_right, 0.5 * env); break;
        }
    }

}

static void eyes_brows_head(actor_t *a, double t, float rot[4], float trans[3], float *w)
{
    int ne = a->n_exp;
    /* Blinks: ~150 ms, at random intervals. */
    if (t >= a->next_blink) {
        a->blink_start = t;
        a->next_blink = t + rng_range(&a->rng, 0.4, 2.0) * a->o.blink_interval_s;
    }
    double bu = (t - a->blink_start) / 0.15;
    if (bu >= 0 && bu < 1) {
        double b = sin(M_PI * bu);
        add(w, ne, a->blink_l, b);
        add(w, ne, a->blink_r, b);
    }

    /* Brows: occasional raises (emphasis) and frowns, ~0.6 s each. */
    if (t >= a->next_brow) {
        a->brow_start = t;
        a->brow_amp = rng_range(&a->rng, -0.4, 0.6);
        a->next_brow = t + rng_range(&a->rng, 1.0, 4.0);
    }
    double ru = (t - a->brow_start) / 0.6;
    if (ru >= 0 && ru < 1) {
        double b = a->brow_amp * sin(M_PI * ru);
        if (b > 0) {
            add(w, ne, a->brow_in, b);
            add(w, ne, a->brow_out_l, 0.7 * b);
            add(w, ne, a->brow_out_r, 0.7 * b);
        } else {
            add(w, ne, a->brow_down_l, -b);
            add(w, ne, a->brow_down_r, -b);
        }
    }

    /* Head pose: yaw about +y, pitch about +x, roll about +z, turning about the pivot, the
     * pivot held distance_cm in front of the camera (which looks down -z). */
    double yaw = a->o.yaw_deg * M_PI / 180 * head_axis(a, 0, t);
    double pitch = a->o.pitch_deg * M_PI / 180 * head_axis(a, 1, t);
    double roll = a->o.roll_deg * M_PI / 180 * head_axis(a, 2, t);
    const float ay[3] = {0, 1, 0}, ax[3] = {1, 0, 0}, az[3] = {0, 0, 1};
    float qy[4], qx[4], qz[4], tmp[4], q[4];
    quat_from_axis_angle(ay, (float)yaw, qy);
    quat_from_axis_angle(ax, (float)pitch, qx);
    quat_from_axis_angle(az, (float)roll, qz);
    quat_mul(qy, qx, tmp);
    quat_mul(tmp, qz, q);
    float rp[3];
    quat_rotate(q, a->o.pivot, rp);
    double sway[3] = {a->o.sway_cm * head_axis(a, 3, t), a->o.sway_cm * head_axis(a, 4, t),
                      a->o.sway_cm * head_axis(a, 5, t)};
    for (int i = 0; i < 4; i++)
        rot[i] = q[i];
    trans[0] = (float)(sway[0] - rp[0]);
    trans[1] = (float)(sway[1] - rp[1]);
    trans[2] = (float)(sway[2] - a->o.distance_cm - rp[2]);
}
