/* The speech augmentation options shared by tts-label (synthetic speech) and speech-augment
 * (recorded speech): parsing, per-utterance random draws, and applying them in one order.
 * The signal processing itself is lib/augment. */
#ifndef AVFACE_AUGMENT_OPTS_H
#define AVFACE_AUGMENT_OPTS_H

#include <stddef.h>

#include "common/opts.h"
#include "util/rng.h"

/* The augmentation options as cli_opt_t entries (common/opts.h) of a program whose options
 * struct T holds an augment_opts_t M (initialised by augment_opts_init): list them in its
 * table as `AUGMENT_OPTS_TABLE(options, aug),`, at a help column of 20 (test_opts checks the
 * lines they print there). */
#define AUGMENT_OPTS_TABLE(T, M)                                                              \
    CLI_OPT_GIVEN(T, "--speed", "F", CLI_DOUBLE, M.speed, 0.5, 2, M.set_speed,                \
                  "play F times faster (resampling: duration / F, pitch * F; 0.5..2)"),       \
    CLI_OPT_GIVEN(T, "--pitch", "ST", CLI_DOUBLE, M.pitch, -12, 12, M.set_pitch,              \
                  "shift pitch and formants by ST semitones, duration kept (-12..12)"),       \
    CLI_OPT_GIVEN(T, "--vtlp", "A", CLI_DOUBLE, M.vtlp, 0.7, 1.4, M.set_vtlp,                 \
                  "vocal tract length perturbation: warp the spectral envelope by A,\n"       \
                  "F0 and duration kept (0.7..1.4; > 1 = shorter tract)"),                    \
    CLI_OPT(T, "--reverb", NULL, CLI_FLAG, M.set_reverb, 0, 0,                                \
            "convolve with a synthetic exponentially decaying room response"),                \
    CLI_OPT_GIVEN(T, "--rt60", "S", CLI_DOUBLE, M.rt60, 0.05, 2, M.set_reverb,                \
                  "its reverberation time (default 0.4 s; 0.05..2; implies --reverb)"),       \
    CLI_OPT_GIVEN(T, "--noise-snr", "DB", CLI_DOUBLE, M.snr, -10, 60, M.set_snr,              \
                  "add noise at DB dB SNR over the utterance (-10..60)"),                     \
    {"--noise-color", "C", CLI_CHOICE, offsetof(T, M.pink), 0, 0, "white (default) or pink",  \
     NULL, NULL, "white|pink", 1 + offsetof(T, M.set_color)},                                 \
    CLI_OPT_GIVEN(T, "--gain", "DB", CLI_DOUBLE, M.gain, -40, 20, M.set_gain,                 \
                  "scale by DB dB (-40..20)"),                                                \
    CLI_OPT(T, "--augment-random", NULL, CLI_FLAG, M.random, 0, 0,                            \
            "draw every setting not given above per utterance: speed 0.9..1.1,\n"             \
            "pitch -2..2, vtlp 0.9..1.1, reverb (rt60 0.15..0.6) on 40 %,\n"                  \
            "noise (5..30 dB, white or pink) on 70 %, gain -10..3 dB"),                       \
    CLI_OPT(T, "--seed", "N", CLI_ULLONG, M.seed, 0, 9223372036854775807.0,                   \
            "seed for noise, reverb and --augment-random (default 1)")

/* What the command line fixed (set_*) and the fixed values. */
typedef struct {
    double speed, pitch, vtlp, rt60, snr, gain;
    int set_speed, set_pitch, set_vtlp, set_reverb, set_snr, set_gain, set_color;
    int pink;
    int random;
    unsigned long long seed;
} augment_opts_t;

/* One utterance's settings. */
typedef struct {
    double speed, pitch, vtlp, rt60, snr, gain;
    int reverb, noise, pink;
} augment_settings_t;

/* Defaults: no augmentation, seed 1. */
void augment_opts_init(augment_opts_t *o);

/* The settings of the next utterance: the fixed ones, the rest drawn from rng under
 * --augment-random (every value is always drawn, so fixing one does not shift the others). */
augment_settings_t augment_opts_draw(const augment_opts_t *o, rng_t *rng);

/* The voice stage, before any silence is appended: speed (replaces *x, *n), pitch, VTLP.
 * Returns 0, or a negative AUGMENT_E* code with `what` set to the option that failed. */
int augment_apply_voice(const augment_settings_t *s, float **x, size_t *n, const char **what);

/* The room stage over the whole n samples: reverb, noise at the SNR of x[0..n_ref), gain. */
int augment_apply_room(const augment_settings_t *s, float *x, size_t n, size_t n_ref, rng_t *rng,
                       const char **what);

#endif
