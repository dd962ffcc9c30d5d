/* tts-frames: a stop-gap labelled-speech generator for scripts/train-acoustic while
 * bin/tts-label (issue 4 item 1) is not built: ARCTIC-format prompts -> flite voice -> per
 * utterance LABEL frames (one per phone, state 0) then AUDIO frames (10 ms chunks) then END.
 * Optional white noise at a random SNR per utterance (--snr-lo/--snr-hi, dB) and a random
 * gain, drawn from --seed. Not a program of the toolchain (tools/, built by the script).
 * Usage: tts-frames --voice V [--from N --to M] [--every K --offset J] [--snr-lo A --snr-hi B]
 *        [--noise-frac F] [--seed S] PROMPTS > frames */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "frame_schema.h"
#include "phone/phone.h"
#include "augment/augment.h"
#include "tts/tts.h"
#include "util/rng.h"

static int parse_prompt(char *line, char **id, char **text)
{
    char *p = strchr(line, '(');
    if (!p)
        return 0;
    p++;
    while (*p == ' ')
        p++;
    *id = p;
    while (*p && *p != ' ')
        p++;
    if (!*p)
        return 0;
    *p++ = 0;
    char *q = strchr(p, '"');
    if (!q)
        return 0;
    q++;
    char *e = strrchr(q, '"');
    if (!e)
        return 0;
    *e = 0;
    *text = q;
    return 1;
}

int main(int argc, char **argv)
{
    cli_init("tts-frames");
    const char *voice = NULL, *prompts = NULL;
    long every = 1, offset = 0, from = 0, to = 1L << 30;
    double snr_lo = 0, snr_hi = 0, noise_frac = 0, vtlp = 0, speed = 0;
    long seed = 1;
    int espeak = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--voice") && v)
            voice = argv[++i];
        else if (!strcmp(a, "--espeak") && v) /* an espeak-ng voice instead of flite */
            voice = argv[++i], espeak = 1;
        else if (!strcmp(a, "--every") && v)
            every = cli_parse_long(a, argv[++i], 1, 1000000);
        else if (!strcmp(a, "--offset") && v)
            offset = cli_parse_long(a, argv[++i], 0, 1000000);
        else if (!strcmp(a, "--from") && v)
            from = cli_parse_long(a, argv[++i], 0, 1000000);
        else if (!strcmp(a, "--to") && v)
            to = cli_parse_long(a, argv[++i], 0, 1000000);
        else if (!strcmp(a, "--snr-lo") && v)
            snr_lo = cli_parse_double(a, argv[++i], -20, 100);
        else if (!strcmp(a, "--snr-hi") && v)
            snr_hi = cli_parse_double(a, argv[++i], -20, 100);
        else if (!strcmp(a, "--noise-frac") && v)
            noise_frac = cli_parse_double(a, argv[++i], 0, 1);
        else if (!strcmp(a, "--vtlp") && v) /* alpha drawn in [1-x, 1+x] */
            vtlp = cli_parse_double(a, argv[++i], 0, 0.3);
        else if (!strcmp(a, "--speed") && v) /* factor drawn in [1-x, 1+x] */
            speed = cli_parse_double(a, argv[++i], 0, 0.5);
        else if (!strcmp(a, "--seed") && v)
            seed = cli_parse_long(a, argv[++i], 0, 1L << 40);
        else if (a[0] != '-')
            prompts = a;
        else
            cli_usage_error("unknown option '%s'", a);
    }
    if (!voice || !prompts)
        cli_usage_error("need --voice V and a prompts file");
    FILE *in = fopen(prompts, "r");
    if (!in)
        cli_die(EXIT_RUNTIME, "cannot open '%s'", prompts);
    frame_writer_t *w = frame_writer_open(1);
    rng_t rng;
    rng_seed(&rng, (uint64_t)seed);
    char line[4096];
    long k = -1, done = 0;
    int64_t t0 = 0;
    char err[256];
    while (fgets(line, sizeof line, in)) {
        char *id, *text;
        if (!parse_prompt(line, &id, &text))
            continue;
        k++;
        if (k < from || k >= to || (k - from) % every != offset)
            continue;
        tts_utt_t u;
        int rc = espeak ? tts_espeak_synth(voice, text, &u, err, sizeof err)
                        : tts_flite_synth(voice, text, &u, err, sizeof err);
        if (rc) {
            if (!done)
                cli_die(EXIT_RUNTIME, "%s: %s", id, err);
            cli_warn("%s: %s (skipped)", id, err);
            continue;
        }
        if (u.rate != 16000) { /* resampling = augment_speed by rate / 16000 */
            float *y;
            size_t ny;
            if (augment_speed(u.samples, u.n_samples, u.rate / 16000.0, &y, &ny))
                cli_die(EXIT_RUNTIME, "%s: resampling failed", id);
            free(u.samples);
            u.samples = y;
            u.n_samples = ny;
            u.rate = 16000;
        }
        if (u.rate != 16000)
            cli_die(EXIT_RUNTIME, "voice %s is %d Hz, want 16000", voice, u.rate);
        if (vtlp > 0 && augment_vtlp(u.samples, u.n_samples, u.rate,
                                     rng_range(&rng, 1 - vtlp, 1 + vtlp)))
            cli_die(EXIT_RUNTIME, "%s: vtlp failed", id);
        if (speed > 0) {
            double f = rng_range(&rng, 1 - speed, 1 + speed);
            float *y;
            size_t ny;
            if (augment_speed(u.samples, u.n_samples, f, &y, &ny))
                cli_die(EXIT_RUNTIME, "%s: speed failed", id);
            free(u.samples);
            u.samples = y;
            u.n_samples = ny;
            for (size_t i = 0; i < u.n_phones; i++) {
                u.phones[i].start_s /= f;
                u.phones[i].end_s /= f;
            }
        }
        if (noise_frac > 0 && rng_uniform(&rng) < noise_frac) {
            double p = 0;
            for (size_t i = 0; i < u.n_samples; i++)
                p += (double)u.samples[i] * u.samples[i];
            p /= (double)(u.n_samples ? u.n_samples : 1);
            double snr = rng_range(&rng, snr_lo, snr_hi > snr_lo ? snr_hi : snr_lo + 1e-9);
            double sd = sqrt(p / pow(10, snr / 10));
            for (size_t i = 0; i < u.n_samples; i++)
                u.samples[i] += (float)(sd * rng_normal(&rng));
        }
        double gain = pow(10, rng_range(&rng, -12, 6) / 20);
        for (size_t i = 0; i < u.n_samples; i++)
            u.samples[i] *= (float)gain;
        for (size_t i = 0; i < u.n_phones; i++) {
            const char *name = phoneset_name(u.phones[i].phone);
            int64_t s = t0 + (int64_t)llround(u.phones[i].start_s * 1e6);
            int64_t e = t0 + (int64_t)llround(u.phones[i].end_s * 1e6);
            if (e <= s)
                continue;
            frame_label_t lab = {(uint32_t)(e - s), 0, (uint32_t)strlen(name), (char *)name};
            cli_check_write(w, frame_label_write(w, s, &lab, err, sizeof err), "LABEL");
        }
        for (size_t i = 0; i < u.n_samples; i += 160) {
            size_t n = u.n_samples - i < 160 ? u.n_samples - i : 160;
            frame_audio_t a = {16000, (uint32_t)n, u.samples + i};
            cli_check_write(w, frame_audio_write(w, t0 + (int64_t)i * 1000000 / 16000, &a, err,
                                                 sizeof err),
                            "AUDIO");
        }
        int64_t tend = t0 + (int64_t)u.n_samples * 1000000 / 16000;
        frame_end_t end = {0};
        cli_check_write(w, frame_end_write(w, tend, &end, err, sizeof err), "END");
        cli_flush(w);
        t0 = tend + 1000000; /* 1 s gap between utterances */
        tts_utt_free(&u);
        done++;
    }
    fclose(in);
    cli_close_writer(w);
    return 0;
}
