/* avsynth speech: prompts -> flite speech with its phone timings, or a recorded utterance with
 * its alignment; utterances joined by pauses of random length (silent stretches in which the
 * actor makes non-speech mouth motion). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "audio/resample.h"
#include "avsynth.h"
#include "phone/phone.h"
#include "tts/prompts.h"
#include "util/err.h"
#include "util/rng.h"

/* Growable arrays for the performance. */
static int push_audio(performance_t *p, size_t *cap, const float *x, size_t n)
{
    if (p->n_audio + n > *cap) {
        size_t c = *cap ? *cap : 16000;
        while (c < p->n_audio + n)
            c *= 2;
        float *a = realloc(p->audio, c * sizeof *a);
        if (!a)
            return -1;
        p->audio = a;
        *cap = c;
    }
    if (x)
        memcpy(p->audio + p->n_audio, x, n * sizeof *x);
    else
        memset(p->audio + p->n_audio, 0, n * sizeof *x);
    p->n_audio += n;
    return 0;
}

static int push_phone(performance_t *p, size_t *cap, int phone, double s, double e)
{
    /* merge adjacent silences: one pause is one sil segment */
    if (p->n_phones && phone == PHONE_SIL && p->phones[p->n_phones - 1].phone == PHONE_SIL) {
        p->phones[p->n_phones - 1].end_s = e;
        return 0;
    }
    if (p->n_phones == *cap) {
        size_t c = *cap ? *cap * 2 : 256;
        tts_phone_t *a = realloc(p->phones, c * sizeof *a);
        if (!a)
            return -1;
        p->phones = a;
        *cap = c;
    }
    p->phones[p->n_phones++] = (tts_phone_t){phone, s, e};
    return 0;
}

static int speech_recorded(const speech_opts_t *o, performance_t *p, char *err, size_t errsz)
{
    audio_file_opts_t ao = {-1};
    audio_file_t *a = audio_file_open(o->audio_path, &ao, err, errsz);
    if (!a)
        return -1;
    size_t cap = 0, pcap = 0;
    float buf[4096];
    long n;
    while ((n = audio_file_read(a, buf, 4096, err, errsz)) > 0)
        if (push_audio(p, &cap, buf, (size_t)n)) {
            audio_file_close(a);
            err_set(err, errsz, "out of memory");
            return -1;
        }
    audio_file_close(a);
    if (n < 0)
        return -1;
    p->duration_s = (double)p->n_audio / AUDIO_PIPE_RATE;
    FILE *f = fopen(o->phones_path, "r");
    if (!f) {
        err_set(err, errsz, "cannot open alignment '%s' (want lines \"start_s end_s phone\")",
               o->phones_path);
        return -1;
    }
    char line[256], ph[64];
    double s, e, last = 0;
    int ln = 0;
    while (fgets(line, sizeof line, f)) {
        ln++;
        if (line[0] == '#' || strspn(line, " \t\r\n") == strlen(line))
            continue;
        /* Written as "not in order" so that a NaN time is refused too (every comparison with
         * NaN is false); times past the audio's end (+1 s) would also overflow the microsecond
         * clock (llround) for huge values. */
        if (sscanf(line, "%lf %lf %63s", &s, &e, ph) != 3 || !(e >= s) || !(s >= last - 1e-6) ||
            !(e <= p->duration_s + 1.0)) {
            fclose(f);
            err_set(err, errsz, "%s:%d: want \"start_s end_s phone\" in time order, within the "
                    "audio's %.2f s", o->phones_path, ln, p->duration_s);
            return -1;
        }
        int id = phoneset_id(ph);
        if (id < 0)
            id = phoneset_from_flite(ph);
        if (id < 0) {
            fclose(f);
            err_set(err, errsz, "%s:%d: phone '%s' is not in the phone set (schemas/phones.md)",
                   o->phones_path, ln, ph);
            return -1;
        }
        if (s > last)
            push_phone(p, &pcap, PHONE_SIL, last, s);
        push_phone(p, &pcap, id, s, e);
        last = e;
    }
    fclose(f);
    if (last < p->duration_s)
        push_phone(p, &pcap, PHONE_SIL, last, p->duration_s);
    return 0;
}

int speech_build(const speech_opts_t *o, performance_t *p, char *err, size_t errsz)
{
    memset(p, 0, sizeof *p);
    if (o->audio_path)
        return speech_recorded(o, p, err, errsz);
    static tts_prompts_t pf; /* its line buffer: 4 KB, off the stack */
    pf = (tts_prompts_t){.fp = fopen(o->prompts_path, "r"), .path = o->prompts_path};
    FILE *f = pf.fp;
    if (!f) {
        err_set(err, errsz, "cannot open prompts '%s'", o->prompts_path);
        return -1;
    }
    rng_t rng;
    rng_seed(&rng, o->seed ^ 0x5eec4ULL);
    size_t cap = 0, pcap = 0;
    static tts_prompt_t pr;
    const char *id = pr.id, *text = pr.text;
    long index = 0, used = 0;
    int got = 0;
    double t = 0;
    /* lead-in silence: the neutral frames mlfit uses for identity fitting (Sec. 5.1) */
    double lead = 1.0;
    if (push_audio(p, &cap, NULL, (size_t)(lead * AUDIO_PIPE_RATE)) ||
        push_phone(p, &pcap, PHONE_SIL, 0, lead))
        goto oom;
    t = lead;
    while (used < o->count && (got = tts_prompts_next(&pf, &pr, err, errsz)) > 0) {
        if (index++ < o->first)
            continue;
        tts_utt_t u;
        /* espeak:NAME is an espeak-ng voice (another synthesiser, other voices) */
        int rc = strncmp(o->voice, "espeak:", 7)
                     ? tts_flite_synth(o->voice, text, &u, err, errsz)
                     : tts_espeak_synth(o->voice + 7, text, &u, err, errsz);
        if (rc) {
            fclose(f);
            return -1;
        }
        size_t n16;
        float *y;
        if (audio_resample(u.samples, u.n_samples, u.rate, AUDIO_PIPE_RATE, &y, &n16, err,
                           errsz)) {
            tts_utt_free(&u);
            fclose(f);
            return -1;
        }
        if (push_audio(p, &cap, y, n16)) {
            free(y);
            tts_utt_free(&u);
            goto oom;
        }
        free(y);
        double len = (double)n16 / AUDIO_PIPE_RATE;
        for (size_t i = 0; i < u.n_phones; i++)
            if (push_phone(p, &pcap, u.phones[i].phone, t + u.phones[i].start_s,
                           t + u.phones[i].end_s)) {
                tts_utt_free(&u);
                goto oom;
            }
        double end = t + (u.n_phones ? u.phones[u.n_phones - 1].end_s : 0);
        if (end < t + len && push_phone(p, &pcap, PHONE_SIL, end, t + len)) {
            tts_utt_free(&u);
            goto oom;
        }
        tts_utt_free(&u);
        t += len;
        double pause = rng_range(&rng, o->pause_min_s, o->pause_max_s);
        if (push_audio(p, &cap, NULL, (size_t)(pause * AUDIO_PIPE_RATE)) ||
            push_phone(p, &pcap, PHONE_SIL, t, t + pause))
            goto oom;
        t = (double)p->n_audio / AUDIO_PIPE_RATE;
        p->phones[p->n_phones - 1].end_s = t;
        used++;
        if (o->verbose)
            fprintf(stderr, "avsynth: speech %ld/%ld %s (%.1f s)\r", used, o->count, id, t);
    }
    fclose(f);
    if (o->verbose && used)
        fputc('\n', stderr);
    if (got < 0) {
        /* before any prompt is used, say so first (what a file of no prompts at all gets) */
        if (used == 0) {
            char why[512];
            snprintf(why, sizeof why, "%s", err);
            err_set(err, errsz, "no prompts read from '%s': %s", o->prompts_path, why);
        }
        return -1;
    }
    if (used == 0) {
        err_set(err, errsz, "no prompts read from '%s' (first %ld); want ( id \"text\" ) lines",
               o->prompts_path, o->first);
        return -1;
    }
    p->duration_s = t;
    return 0;
oom:
    fclose(f);
    err_set(err, errsz, "out of memory");
    return -1;
}

void performance_free(performance_t *p)
{
    free(p->audio);
    free(p->phones);
    memset(p, 0, sizeof *p);
}
