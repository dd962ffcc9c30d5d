/* Phone -> mouth targets (visemes) in ARKit blendshape space, and Cohen–Massaro coarticulation
 * (Cohen & Massaro 1993, "Modeling coarticulation in synthetic visual speech"): each phone
 * segment s pulls the mouth towards its target T_s with a dominance
 *     D_s(t) = alpha_s * exp(-theta_s * |t - c_s|^c)
 * centred on the segment, and the mouth at time t is sum_s D_s T_s / sum_s D_s. Bilabials and
 * labiodentals dominate strongly (lips must close / touch), vowels moderately, /h/ and
 * silence weakly, so neighbouring vowels colour them. Consonant dominance falls off faster
 * (larger theta) than a vowel's, so a closure does not keep the next vowel from its target. */
#ifndef AVFACE_VISEME_H
#define AVFACE_VISEME_H

#include <stddef.h>

#include "tts/tts.h"

/* The ARKit mouth/jaw channels visemes drive. */
enum {
    VIS_JAW_OPEN, VIS_MOUTH_CLOSE, VIS_FUNNEL, VIS_PUCKER, VIS_PRESS, VIS_ROLL_LOWER,
    VIS_ROLL_UPPER, VIS_STRETCH, VIS_SMILE, VIS_UPPER_UP, VIS_LOWER_DOWN, VIS_SHRUG_UPPER,
    VIS_CHANNELS
};

/* ARKit base name of channel c ("jawOpen"; sided channels name both sides with _L/_R). */
const char *viseme_channel_name(int c);
/* 1 if the channel is sided (the model has NAME_L and NAME_R). */
int viseme_channel_sided(int c);

/* Target (VIS_CHANNELS weights in [0,1]) and dominance parameters of phone id. */
void viseme_target(int phone, float target[VIS_CHANNELS], double *alpha, double *theta);

/* Coarticulated mouth channels at time t (seconds) over the phone timeline. articulation
 * scales every target (speaker style, ~0.8–1.2). */
void viseme_blend(const tts_phone_t *phones, size_t n, double t, double articulation,
                  float out[VIS_CHANNELS]);

/* The contacts real speakers make and dominance blending does not guarantee (blending leaves
 * /p b m/ with the lips apart, mouthClose 0.04 over jawOpen 0.16): through a bilabial the
 * lips are sealed (mouthClose = jawOpen, the ARKit convention for closed lips over an open
 * jaw) and pressed (mouthPress_L/R >= 0.2 x articulation); through a labiodental the lower
 * lip is under the upper teeth (mouthRollLower >= 0.35 x articulation). Each constraint is
 * eased in and out over VISEME_SEAL_RAMP_S (raised cosine) around its segment; mouthClose never
 * exceeds jawOpen. vis is the blended (and jaw-filtered) mouth at t, changed in place. */
#define VISEME_SEAL_RAMP_S 0.04
void viseme_seal(const tts_phone_t *phones, size_t n, double t, double articulation,
                 float vis[VIS_CHANNELS]);

#endif
