#include "gesture.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "phone/phone.h"
#include "util/rng.h"

struct gesture {
    gesture_style_t s;
    uint64_t seed;
    int started;
    double last_t;
    double y[VIS_CHANNELS];
};

/* Which articulator (and so which time constants) moves each channel. */
static const int channel_group[VIS_CHANNELS] = {
    [VIS_JAW_OPEN] = GES_JAW,      [VIS_MOUTH_CLOSE] = GES_LIPS, [VIS_FUNNEL] = GES_ROUND,
    [VIS_PUCKER] = GES_ROUND,      [VIS_PRESS] = GES_LIPS,       [VIS_ROLL_LOWER] = GES_LIPS,
    [VIS_ROLL_UPPER] = GES_LIPS,   [VIS_STRETCH] = GES_SPREAD,   [VIS_SMILE] = GES_SPREAD,
    [VIS_UPPER_UP] = GES_LIPS,     [VIS_LOWER_DOWN] = GES_JAW,   [VIS_SHRUG_UPPER] = GES_LIPS};

static int is(int phone, const char *set)
{
    const char *n = phoneset_name(phone);
    if (!n)
        return 0;
    size_t l = strlen(n);
    for (const char *p = set; (p = strstr(p, n)) != NULL; p += l)
        if ((p == set || p[-1] == ' ') && (p[l] == ' ' || p[l] == 0))
            return 1;
    return 0;
}

static int is_sil(int phone) { return phone == PHONE_SIL || phoneset_name(phone) == NULL; }
static int is_bilabial(int phone) { return is(phone, "p b m"); }
/* The carrier: vowels and silence (Öhman's vowel-to-vowel gesture; a pause is its rest). */
static int is_carrier(int phone) { return is_sil(phone) || phoneset_is_vowel(phone); }
/* Segments that specify the lips' rounding (rounded ones, and the unrounded vowels that
 * specify its absence); every other consonant leaves rounding free for look-ahead. */
static int is_rounded(int phone) { return is(phone, "uw uh ow oy ao aw er r w sh zh ch jh"); }
static int specifies_round(int phone)
{
    return is_sil(phone) || is_rounded(phone) || phoneset_is_vowel(phone);
}
static int specifies_spread(int phone)
{
    return is_sil(phone) || is_rounded(phone) || phoneset_is_vowel(phone);
}

/* How strongly a consonant holds the jaw to its own target against the vowel carrier
 * (coarticulation resistance, after Recasens et al. 1997: alveolar and postalveolar
 * fricatives and stops high, velars and /h/ low). */
static double jaw_resistance(int phone)
{
    if (is(phone, "s z sh zh ch jh"))
        return 0.9;
    if (is(phone, "t d n l th dh"))
        return 0.7;
    if (is(phone, "f v"))
        return 0.6;
    if (is(phone, "p b m"))
        return 0.5;
    if (is(phone, "k g ng"))
        return 0.35;
    return 0.2; /* hh y w r */
}

static double smooth01(double x) { return x <= 0 ? 0 : x >= 1 ? 1 : x * x * (3 - 2 * x); }

void gesture_style_from_seed(uint64_t seed, gesture_style_t *s)
{
    rng_t r;
    rng_seed(&r, seed * 0x9E3779B97F4A7C15ull + 0x5eed);
    memset(s, 0, sizeof *s);
    s->amplitude = rng_range(&r, 0.75, 1.25);
    s->jaw_share = rng_range(&r, 0.75, 1.3);
    s->round_lookahead_s = rng_range(&r, 0.15, 0.35);
    s->spread_lookahead_s = rng_range(&r, 0.08, 0.2);
    static const double on[GES_ARTICULATORS][2] = {
        {0.040, 0.070}, {0.012, 0.022}, {0.060, 0.100}, {0.035, 0.060}};
    static const double off[GES_ARTICULATORS][2] = {
        {0.030, 0.050}, {0.030, 0.060}, {0.050, 0.090}, {0.040, 0.070}};
    for (int g = 0; g < GES_ARTICULATORS; g++) {
        s->tau_on_s[g] = rng_range(&r, on[g][0], on[g][1]);
        s->tau_off_s[g] = rng_range(&r, off[g][0], off[g][1]);
    }
    for (int p = 0; p < 40; p++) {
        double f = 1 + 0.12 * rng_normal(&r);
        s->vowel_jaw[p] = f < 0.75 ? 0.75 : f > 1.3 ? 1.3 : f;
    }
    s->rest_open = rng_range(&r, 0.0, 0.08);
    s->rest_lips_sealed = rng_uniform(&r) < 0.5;
    s->breath_hz = rng_range(&r, 0.2, 0.35);
    s->breath_amp = rng_range(&r, 0.01, 0.05);
    s->inhale_open = rng_range(&r, 0.05, 0.2);
    s->p_lick = rng_range(&r, 0.1, 0.3);
    s->p_press = rng_range(&r, 0.1, 0.3);
    s->p_open = rng_range(&r, 0.1, 0.3);
}

gesture_t *gesture_new(const gesture_style_t *s, uint64_t seed)
{
    gesture_t *g = calloc(1, sizeof *g);
    if (!g)
        return NULL;
    g->s = *s;
    g->seed = seed;
    return g;
}

void gesture_free(gesture_t *g) { free(g); }

/* The segment holding t, or -1 outside the timeline. */
static long segment_at(const tts_phone_t *ph, size_t n, double t)
{
    for (size_t i = 0; i < n; i++)
        if (t >= ph[i].start_s && t < ph[i].end_s)
            return (long)i;
    return -1;
}

/* Carrier value of channel c for segment i (a vowel or a pause). */
static double carrier_value(const gesture_t *g, const tts_phone_t *p, int c)
{
    if (is_sil(p->phone))
        return c == VIS_JAW_OPEN ? g->s.rest_open : 0;
    float tg[VIS_CHANNELS];
    double alpha, theta;
    viseme_target(p->phone, tg, &alpha, &theta);
    double v = tg[c];
    if (c == VIS_JAW_OPEN || c == VIS_LOWER_DOWN)
        v *= g->s.vowel_jaw[p->phone % 40];
    return v;
}

/* Öhman's carrier at t: inside a vowel or pause its value; across a consonant run a smooth
 * interpolation from the previous carrier segment's end to the next one's start. */
static double carrier(const gesture_t *g, const tts_phone_t *ph, size_t n, long i, double t,
                      int c)
{
    if (i < 0)
        return c == VIS_JAW_OPEN ? g->s.rest_open : 0;
    if (is_carrier(ph[i].phone))
        return carrier_value(g, &ph[i], c);
    long a = i - 1, b = i + 1;
    while (a >= 0 && !is_carrier(ph[a].phone))
        a--;
    while (b < (long)n && !is_carrier(ph[b].phone))
        b++;
    double va = a >= 0 ? carrier_value(g, &ph[a], c) : -1;
    double vb = b < (long)n ? carrier_value(g, &ph[b], c) : -1;
    if (va < 0 && vb < 0)
        return c == VIS_JAW_OPEN ? g->s.rest_open : 0;
    if (va < 0)
        return vb;
    if (vb < 0)
        return va;
    double t0 = ph[a].end_s, t1 = ph[b].start_s;
    return va + (vb - va) * smooth01(t1 > t0 ? (t - t0) / (t1 - t0) : 1);
}

/* A consonant gesture's activation (Löfqvist): rising over lead_s before its segment, full on
 * it, falling over lag_s after. */
static double activation(const tts_phone_t *p, double t, double lead_s, double lag_s)
{
    if (t < p->start_s)
        return smooth01(1 - (p->start_s - t) / lead_s);
    if (t > p->end_s)
        return smooth01(1 - (t - p->end_s) / lag_s);
    return 1;
}

/* Look-ahead track of channel c among segments that specify it: inside a specifying segment
 * its value; between two, the previous value held until the next one is at most lookahead_s
 * away, then a smooth move onto it, arriving at its start. */
static double lookahead_track(const gesture_t *g, const tts_phone_t *ph, size_t n, long i,
                              double t, int c, int (*spec)(int), double lookahead_s)
{
    (void)g;
    float tg[VIS_CHANNELS];
    double alpha, theta;
    if (i < 0)
        return 0;
    if (spec(ph[i].phone)) {
        if (is_sil(ph[i].phone))
            return 0;
        viseme_target(ph[i].phone, tg, &alpha, &theta);
        return tg[c];
    }
    long a = i - 1, b = i + 1;
    while (a >= 0 && !spec(ph[a].phone))
        a--;
    while (b < (long)n && !spec(ph[b].phone))
        b++;
    double va = 0, vb = 0, ta = ph[i].start_s, tb = ph[i].end_s;
    if (a >= 0 && !is_sil(ph[a].phone)) {
        viseme_target(ph[a].phone, tg, &alpha, &theta);
        va = tg[c];
    }
    if (a >= 0)
        ta = ph[a].end_s;
    if (b < (long)n) {
        tb = ph[b].start_s;
        if (!is_sil(ph[b].phone)) {
            viseme_target(ph[b].phone, tg, &alpha, &theta);
            vb = tg[c];
        }
    } else {
        return va;
    }
    double begin = tb - lookahead_s > ta ? tb - lookahead_s : ta;
    if (t <= begin)
        return va;
    return va + (vb - va) * smooth01((t - begin) / (tb - begin));
}

static double bump(double u) /* 0 at u <= 0 and u >= 1, 1 at 0.5, smooth */
{
    if (u <= 0 || u >= 1)
        return 0;
    double s = sin(M_PI * u);
    return s * s;
}

/* The mouth in pause segment i (an additive plan): breathing, the in-breath before speech,
 * and at most one gesture per long pause, drawn from the seed and the pause's index. */
static void pause_motion(const gesture_t *g, const tts_phone_t *ph, size_t n, long i, double t,
                         double out[VIS_CHANNELS])
{
    const tts_phone_t *p = &ph[i];
    double s0 = p->start_s, s1 = p->end_s, len = s1 - s0;
    if (len < 0.5)
        return;
    double env = smooth01((t - s0) / 0.25) * smooth01((s1 - t) / 0.25);
    out[VIS_JAW_OPEN] += g->s.breath_amp * env * (0.5 - 0.5 * cos(2 * M_PI * g->s.breath_hz * (t - s0)));
    if ((size_t)i + 1 < n && len >= 0.4)
        out[VIS_JAW_OPEN] += g->s.inhale_open * bump((t - (s1 - 0.4)) / 0.35);
    if (len < 0.9)
        return;
    rng_t r;
    rng_seed(&r, g->seed * 1000003ull + (uint64_t)i * 7919ull + 1);
    double u = rng_uniform(&r), glen = len - 0.7 < 0.9 ? len - 0.7 : 0.9;
    double start = s0 + 0.2 + rng_uniform(&r) * (len - 0.7 - glen);
    double b = bump((t - start) / glen);
    if (b <= 0)
        return;
    if (u < g->s.p_lick) { /* tongue over the lower lip: it rolls out and in, jaw slightly down */
        out[VIS_ROLL_LOWER] += 0.45 * b;
        out[VIS_ROLL_UPPER] += 0.15 * b;
        out[VIS_JAW_OPEN] += 0.08 * b;
    } else if (u < g->s.p_lick + g->s.p_press) {
        out[VIS_PRESS] += 0.5 * b;
        out[VIS_MOUTH_CLOSE] += 0.05 * b;
    } else if (u < g->s.p_lick + g->s.p_press + g->s.p_open) {
        out[VIS_JAW_OPEN] += 0.12 * b;
        out[VIS_LOWER_DOWN] += 0.1 * b;
    }
}

static void plan_at(const gesture_t *g, const tts_phone_t *ph, size_t n, double t,
                    double out[VIS_CHANNELS])
{
    long i = segment_at(ph, n, t);
    for (int c = 0; c < VIS_CHANNELS; c++)
        out[c] = 0;
    /* Carrier: jaw and the lips' vertical opening. */
    out[VIS_JAW_OPEN] = carrier(g, ph, n, i, t, VIS_JAW_OPEN);
    out[VIS_LOWER_DOWN] = carrier(g, ph, n, i, t, VIS_LOWER_DOWN);
    out[VIS_UPPER_UP] = carrier(g, ph, n, i, t, VIS_UPPER_UP);
    /* Consonant gestures superimposed on the carrier (overlapping neighbours share). */
    const double lead = 0.05, lag = 0.04;
    double jaw_pull = 0, jaw_sum = 0, lip_pull[2] = {0}, lip_sum = 0;
    double lipmax[VIS_CHANNELS] = {0};
    int bilabial_w = 0;
    double bilabial_a = 0;
    for (size_t k = 0; k < n; k++) {
        const tts_phone_t *p = &ph[k];
        if (is_carrier(p->phone) || t < p->start_s - lead || t > p->end_s + lag)
            continue;
        double a = activation(p, t, lead, lag);
        float tg[VIS_CHANNELS];
        double alpha, theta;
        viseme_target(p->phone, tg, &alpha, &theta);
        double r = jaw_resistance(p->phone) * a;
        jaw_pull += r * tg[VIS_JAW_OPEN];
        jaw_sum += r;
        lip_pull[0] += 0.8 * a * tg[VIS_LOWER_DOWN];
        lip_pull[1] += 0.8 * a * tg[VIS_UPPER_UP];
        lip_sum += 0.8 * a;
        static const int lips[] = {VIS_PRESS, VIS_ROLL_LOWER, VIS_ROLL_UPPER, VIS_SHRUG_UPPER};
        for (size_t q = 0; q < sizeof lips / sizeof lips[0]; q++)
            if (a * tg[lips[q]] > lipmax[lips[q]])
                lipmax[lips[q]] = a * tg[lips[q]];
        if (is_bilabial(p->phone) && a > bilabial_a)
            bilabial_a = a, bilabial_w = 1;
    }
    if (jaw_sum > 0) {
        double w = jaw_sum > 1 ? 1 : jaw_sum;
        out[VIS_JAW_OPEN] += w * (jaw_pull / jaw_sum - out[VIS_JAW_OPEN]);
    }
    if (lip_sum > 0) {
        double w = lip_sum > 1 ? 1 : lip_sum;
        out[VIS_LOWER_DOWN] += w * (lip_pull[0] / lip_sum - out[VIS_LOWER_DOWN]);
        out[VIS_UPPER_UP] += w * (lip_pull[1] / lip_sum - out[VIS_UPPER_UP]);
    }
    for (int c = 0; c < VIS_CHANNELS; c++)
        if (lipmax[c] > 0)
            out[c] = lipmax[c];
    /* Look-ahead rounding and spreading. */
    out[VIS_FUNNEL] = lookahead_track(g, ph, n, i, t, VIS_FUNNEL, specifies_round, g->s.round_lookahead_s);
    out[VIS_PUCKER] = lookahead_track(g, ph, n, i, t, VIS_PUCKER, specifies_round, g->s.round_lookahead_s);
    out[VIS_STRETCH] = lookahead_track(g, ph, n, i, t, VIS_STRETCH, specifies_spread, g->s.spread_lookahead_s);
    out[VIS_SMILE] = lookahead_track(g, ph, n, i, t, VIS_SMILE, specifies_spread, g->s.spread_lookahead_s);
    /* Speaking style: amplitude, and the jaw's share of the opening against the lips'. */
    for (int c = 0; c < VIS_CHANNELS; c++) {
        double f = g->s.amplitude;
        f *= channel_group[c] == GES_JAW ? g->s.jaw_share : 1 / g->s.jaw_share;
        out[c] *= f < 0.6 ? 0.6 : f > 1.4 ? 1.4 : f; /* within what a speaker plausibly does */
    }
    /* The bilabial closure's plan is the lips meeting over wherever the jaw is. */
    if (bilabial_w)
        out[VIS_MOUTH_CLOSE] = bilabial_a * out[VIS_JAW_OPEN];
    if (i >= 0 && is_sil(ph[i].phone)) {
        if (g->s.rest_lips_sealed) {
            double env = smooth01((t - ph[i].start_s) / 0.15) * smooth01((ph[i].end_s - t) / 0.15);
            double c = env * g->s.rest_open;
            if (c > out[VIS_MOUTH_CLOSE])
                out[VIS_MOUTH_CLOSE] = c;
        }
        pause_motion(g, ph, n, i, t, out);
    }
}

static float clamp01(double v) { return (float)(v < 0 ? 0 : v > 1 ? 1 : v); }

void gesture_plan(const gesture_t *g, const tts_phone_t *ph, size_t n, double t,
                  float out[VIS_CHANNELS])
{
    double p[VIS_CHANNELS];
    plan_at(g, ph, n, t, p);
    for (int c = 0; c < VIS_CHANNELS; c++)
        out[c] = clamp01(p[c]);
}

void gesture_step(gesture_t *g, const tts_phone_t *ph, size_t n, double t,
                  float out[VIS_CHANNELS])
{
    double dt = g->started ? t - g->last_t : 0;
    if (dt < 0 || dt > 0.1)
        dt = 0.01;
    g->last_t = t;
    /* Each articulator moves towards the plan evaluated one onset time constant ahead, so a
     * gesture starts before its segment and arrives near its acoustic onset (Löfqvist). */
    double plan[GES_ARTICULATORS][VIS_CHANNELS];
    for (int a = 0; a < GES_ARTICULATORS; a++)
        plan_at(g, ph, n, t + g->s.tau_on_s[a], plan[a]);
    for (int c = 0; c < VIS_CHANNELS; c++) {
        int a = channel_group[c];
        double target = plan[a][c];
        if (!g->started) {
            g->y[c] = target;
            continue;
        }
        double tau = target > g->y[c] ? g->s.tau_on_s[a] : g->s.tau_off_s[a];
        g->y[c] += (target - g->y[c]) * (1 - exp(-dt / tau));
    }
    g->started = 1;
    double *y = g->y;
    /* Hard constraints: lips sealed through a bilabial, the lower lip under the upper teeth
     * through a labiodental; the lips never close past the jaw (ARKit mouthClose). */
    long i = segment_at(ph, n, t);
    if (i >= 0 && is_bilabial(ph[i].phone)) {
        y[VIS_MOUTH_CLOSE] = y[VIS_JAW_OPEN];
        if (y[VIS_PRESS] < 0.2 * g->s.amplitude)
            y[VIS_PRESS] = 0.2 * g->s.amplitude;
    } else if (i >= 0 && is(ph[i].phone, "f v")) {
        if (y[VIS_ROLL_LOWER] < 0.35 * g->s.amplitude)
            y[VIS_ROLL_LOWER] = 0.35 * g->s.amplitude;
    }
    if (y[VIS_MOUTH_CLOSE] > y[VIS_JAW_OPEN])
        y[VIS_MOUTH_CLOSE] = y[VIS_JAW_OPEN];
    /* (in the state itself: the constrained articulators release from where they were held) */
    for (int c = 0; c < VIS_CHANNELS; c++)
        out[c] = clamp01(y[c]);
}
