/* A second coarticulation model for the synthetic actor, built on other assumptions than
 * Cohen–Massaro's dominance blending (viseme.h), so that held-out actors do not share the
 * database actors' mouth dynamics:
 *  - Öhman (1967), "Numerical model of coarticulation": the vowels form a slow carrier
 *    gesture of the jaw and lips that interpolates from vowel to vowel straight across the
 *    consonants; each consonant is a local gesture superimposed on the carrier, pulling only
 *    the articulators it needs, by its coarticulation resistance (Recasens, Pallarès &
 *    Fontdevila 1997, the DAC model: /s t sh/ hold the jaw high, /k h/ barely).
 *  - Löfqvist (1990), "Speech as audible gestures": gestures are intervals of activation that
 *    start before their acoustic segment and overlap their neighbours; articulators follow
 *    their planned targets with their own, asymmetric onset and offset time constants (a fast
 *    lip closure, a slower release, a slow rounding).
 *  - Look-ahead rounding (Henke 1966; Benguerel & Cowan 1974): lip rounding for a rounded
 *    vowel starts as soon as the last unrounded segment ends, across any consonants that do
 *    not specify the lips, up to a per-speaker maximum anticipation; spreading likewise.
 *  - Bilabial closure is a hard constraint: during /p b m/ the lips are sealed (mouthClose
 *    equals jawOpen, the ARKit convention for closed lips over an open jaw) whatever the
 *    jaw does.
 * Per-actor speaking style (from the seed): articulation amplitude, jaw versus lip share,
 * per-vowel target idiolect, time constants, anticipation spans, and the mouth in pauses:
 * a rest opening, breathing, an in-breath before speech, and occasional lip licks, presses
 * or a slightly opened mouth.
 * Deterministic for a seed and independent of the step rate: every random choice is drawn from
 * the seed and the pause it belongs to, not from the sequence of calls. */
#ifndef AVFACE_GESTURE_H
#define AVFACE_GESTURE_H

#include <stddef.h>
#include <stdint.h>

#include "actor/viseme.h"
#include "tts/tts.h"

enum { GES_JAW, GES_LIPS, GES_ROUND, GES_SPREAD, GES_ARTICULATORS };

typedef struct {
    double amplitude;          /* every target scaled (0.7..1.3) */
    double jaw_share;          /* > 1: a jaw speaker (jaw × share, lip channels ÷ share) */
    double round_lookahead_s;  /* maximum anticipation of rounding across consonants */
    double spread_lookahead_s; /* and of spreading */
    double tau_on_s[GES_ARTICULATORS];  /* time constant towards a larger target */
    double tau_off_s[GES_ARTICULATORS]; /* towards a smaller one */
    double vowel_jaw[40];      /* per phone id: jaw target factor (idiolect), 1 = table */
    double rest_open;          /* jawOpen at rest in pauses */
    int rest_lips_sealed;      /* 1: lips closed over the dropped jaw at rest */
    double breath_hz, breath_amp; /* jaw motion of breathing in pauses */
    double inhale_open;        /* jaw opening of the in-breath just before speech */
    double p_lick, p_press, p_open; /* chance of each pause gesture (else none) */
} gesture_style_t;

/* The style of actor seed (deterministic; every field within the ranges above). */
void gesture_style_from_seed(uint64_t seed, gesture_style_t *s);

typedef struct gesture gesture_t;

/* A model for style s (copied); seed draws the per-pause choices. NULL on allocation
 * failure. */
gesture_t *gesture_new(const gesture_style_t *s, uint64_t seed);
void gesture_free(gesture_t *g);

/* Mouth channels at time t_s over the phone timeline. Call with increasing t (e.g. every
 * 10 ms; the articulators' dynamics carry state); the first call starts at rest on the plan. */
void gesture_step(gesture_t *g, const tts_phone_t *phones, size_t n, double t_s,
                  float out[VIS_CHANNELS]);

/* The planned (pre-dynamics) targets at t, for tests and plots. */
void gesture_plan(const gesture_t *g, const tts_phone_t *phones, size_t n, double t_s,
                  float out[VIS_CHANNELS]);

#endif
