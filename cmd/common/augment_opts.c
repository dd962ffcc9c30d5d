#include "common/augment_opts.h"

#include <stdlib.h>
#include <string.h>

#include "augment/augment.h"
#include "audio/audio_file.h"

void augment_opts_init(augment_opts_t *o)
{
    memset(o, 0, sizeof *o);
    o->speed = o->vtlp = 1;
    o->rt60 = 0.4;
    o->seed = 1;
}

augment_settings_t augment_opts_draw(const augment_opts_t *o, rng_t *rng)
{
    augment_settings_t s = {o->speed, o->pitch, o->vtlp, o->rt60, o->snr, o->gain,
                            o->set_reverb, o->set_snr, o->pink};
    if (!o->random)
        return s;
    double speed = rng_range(rng, 0.9, 1.1), pitch = rng_range(rng, -2, 2),
           vtlp = rng_range(rng, 0.9, 1.1), rev = rng_uniform(rng),
           rt60 = rng_range(rng, 0.15, 0.6), noise = rng_uniform(rng),
           snr = rng_range(rng, 5, 30), pink = rng_uniform(rng), gain = rng_range(rng, -10, 3);
    if (!o->set_speed)
        s.speed = speed;
    if (!o->set_pitch)
        s.pitch = pitch;
    if (!o->set_vtlp)
        s.vtlp = vtlp;
    if (!o->set_reverb) {
        s.reverb = rev < 0.4;
        s.rt60 = rt60;
    }
    if (!o->set_snr) {
        s.noise = noise < 0.7;
        s.snr = snr;
    }
    if (!o->set_color)
        s.pink = pink < 0.5;
    if (!o->set_gain)
        s.gain = gain;
    return s;
}

int augment_apply_voice(const augment_settings_t *s, float **x, size_t *n, const char **what)
{
    int rc;
    if (s->speed != 1) {
        float *y;
        size_t ny;
        if ((rc = augment_speed(*x, *n, s->speed, &y, &ny))) {
            *what = "--speed";
            return rc;
        }
        free(*x);
        *x = y;
        *n = ny;
    }
    if (s->pitch != 0 && (rc = augment_pitch(*x, *n, AUDIO_PIPE_RATE, s->pitch))) {
        *what = "--pitch";
        return rc;
    }
    if (s->vtlp != 1 && (rc = augment_vtlp(*x, *n, AUDIO_PIPE_RATE, s->vtlp))) {
        *what = "--vtlp";
        return rc;
    }
    return 0;
}

int augment_apply_room(const augment_settings_t *s, float *x, size_t n, size_t n_ref, rng_t *rng,
                       const char **what)
{
    int rc;
    /* wet 0.5: the reverberant tail carries half the direct energy (a mid-sized room). */
    if (s->reverb && (rc = augment_reverb(x, n, AUDIO_PIPE_RATE, s->rt60, 0.5, rng))) {
        *what = "--reverb";
        return rc;
    }
    if (s->noise && (rc = augment_noise(x, n, n_ref, s->snr, s->pink, rng))) {
        *what = "--noise-snr";
        return rc;
    }
    if (s->gain != 0)
        augment_gain(x, n, s->gain);
    return 0;
}
