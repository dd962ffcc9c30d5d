/* The synthetic speaking actor's motion: from a phone timeline to ground-truth ARKit expression
 * weights and head pose at a fixed rate. Mouth: Cohen–Massaro coarticulated visemes
 * (viseme.h) with jaw inertia; plus blinks, brow motion, an idle expression, head motion, and
 * non-speech mouth motion in silent stretches (what the paper's audio-only mode cannot see,
 * Sec. 6.1.2). Deterministic for a seed. A second, gestural coarticulation model with its own
 * per-actor speaking style and pause behaviour (gesture.h) is selectable for held-out actors. */
#ifndef AVFACE_ACTOR_H
#define AVFACE_ACTOR_H

#include <stddef.h>
#include <stdint.h>

#include "tts/tts.h"

typedef struct {
    uint64_t seed;
    double yaw_deg, pitch_deg, roll_deg; /* head rotation amplitude (peak) */
    double sway_cm;                      /* head translation amplitude */
    double distance_cm;                  /* mean distance of the pivot from the camera */
    float pivot[3];                      /* model-space point the head turns about (cm) */
    double blink_interval_s;             /* mean time between blinks */
    int silent_motion;                   /* gestures (smile, press, pucker…) in long pauses */
    int coart;                           /* ACTOR_COART_*: how phones become mouth motion */
    int cm_seal;                         /* Cohen–Massaro only: lips sealed through /p b m/,
                                          * lower lip at the teeth through /f v/
                                          * (viseme_seal); 0 = plain dominance blending */
} actor_opts_t;

enum {
    ACTOR_COART_COHEN_MASSARO = 0, /* viseme.h: dominance blending, jaw spring (the default) */
    ACTOR_COART_GESTURAL = 1       /* gesture.h: Öhman carrier + Löfqvist gestures, look-ahead
                                    * rounding, hard bilabial closure, the actor's own style and
                                    * pause motion (silent_motion then picks that, not the
                                    * Cohen–Massaro actor's pause gestures) */
};

/* ACTOR_COART_* of a name ("cohen-massaro", "gestural"), or -1. */
int actor_coart_from_name(const char *name);

/* Defaults: ±15° yaw, ±8° pitch, ±4° roll, 1.5 cm sway, 70 cm, blinks every ~3.5 s,
 * silent motion on, Cohen–Massaro coarticulation. pivot is (0,0,0): set it from the model. */
void actor_default_opts(actor_opts_t *o);

typedef struct actor actor_t;

/* names: the model's n_exp expression names (ARKit). Channels the actor drives but the model
 * lacks are ignored. Returns NULL only on allocation failure. */
actor_t *actor_new(const char *const *names, int n_exp, const actor_opts_t *o);
void actor_free(actor_t *a);

/* State at time t_s (call with increasing t at a fixed rate, e.g. every 10 ms: jaw inertia and
 * blinks carry state). Writes rotation (unit quaternion w,x,y,z, model to camera),
 * translation (cm) and n_exp weights in [0, 1]. */
void actor_step(actor_t *a, const tts_phone_t *phones, size_t n_phones, double t_s,
                float rotation[4], float translation[3], float *w_exp);

#endif
