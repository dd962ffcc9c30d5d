/* espeak-ng synthesis with phone timings from its phoneme events: a second family of voices
 * (formant synthesis, many accents and variants) for the speaker-independent acoustic model of
 * paper Sec. 4.1. */
#include "tts.h"

#include <espeak-ng/speak_lib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "phone/phone.h"
#include "util/err.h"

typedef struct {
    char sym[9];
    int ms;
} espeak_mark_t;

/* What the synthesis callback collects for one utterance. */
typedef struct {
    short *pcm;
    size_t n, cap;
    espeak_mark_t *marks;
    size_t n_marks, cap_marks;
    int oom;
} collect_t;

static int synth_cb(short *wav, int n, espeak_EVENT *ev)
{
    collect_t *c = ev ? (collect_t *)ev->user_data : NULL;
    if (!c || c->oom)
        return 0;
    if (wav && n > 0) {
        if (c->n + (size_t)n > c->cap) {
            size_t cap = c->cap ? c->cap : 1 << 16;
            while (cap < c->n + (size_t)n)
                cap *= 2;
            short *p = realloc(c->pcm, cap * sizeof *p);
            if (!p) {
                c->oom = 1;
                return 0;
            }
            c->pcm = p;
            c->cap = cap;
        }
        memcpy(c->pcm + c->n, wav, (size_t)n * sizeof *wav);
        c->n += (size_t)n;
    }
    for (; ev->type != espeakEVENT_LIST_TERMINATED; ev++) {
        if (ev->type != espeakEVENT_PHONEME)
            continue;
        if (c->n_marks == c->cap_marks) {
            size_t cap = c->cap_marks ? c->cap_marks * 2 : 256;
            espeak_mark_t *m = realloc(c->marks, cap * sizeof *m);
            if (!m) {
                c->oom = 1;
                return 0;
            }
            c->marks = m;
            c->cap_marks = cap;
        }
        espeak_mark_t *m = &c->marks[c->n_marks++];
        memcpy(m->sym, ev->id.string, 8);
        m->sym[8] = 0;
        m->ms = ev->audio_position;
    }
    return 0;
}

static int espeak_rate; /* 0 = not initialised, < 0 = failed */
static char espeak_voice[128];

static int espeak_setup(const char *voice, char *err, size_t errsz)
{
    if (!espeak_rate) {
        espeak_rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, NULL,
                                        espeakINITIALIZE_PHONEME_EVENTS |
                                            espeakINITIALIZE_DONT_EXIT);
        if (espeak_rate > 0)
            espeak_SetSynthCallback(synth_cb);
        else
            espeak_rate = -1;
    }
    if (espeak_rate < 0) {
        err_set(err, errsz, "espeak-ng failed to initialise (is espeak-ng-data installed?)");
        return -1;
    }
    if (strcmp(espeak_voice, voice)) {
        /* espeak-ng falls back to the plain voice on a variant it does not have: a misspelt
         * "+f9" would give another voice than asked for, silently */
        const char *variant = strchr(voice, '+');
        const char *data_dir = NULL;
        espeak_Info(&data_dir);
        if (variant && data_dir) {
            char vpath[512];
            struct stat st;
            int n = snprintf(vpath, sizeof vpath, "%s/voices/!v/%s", data_dir, variant + 1);
            if (!variant[1] || strchr(variant + 1, '/') || n >= (int)sizeof vpath ||
                stat(vpath, &st) || !S_ISREG(st.st_mode)) {
                espeak_voice[0] = 0;
                err_set(err, errsz, "unknown espeak-ng voice variant '%.40s' in '%.80s' (the "
                        "variants: ls '%.200s/voices/!v')", variant + 1, voice, data_dir);
                return -1;
            }
        }
        if (espeak_SetVoiceByName(voice) != EE_OK) {
            /* "en-gb" is a language, not a voice name: look it up by language; with a variant
             * ("en-gb+f5", which the espeak-ng command accepts) the language's voice file
             * ("gmw/en") takes the variant */
            char lang[64];
            const char *plus = strchr(voice, '+');
            size_t n = plus ? (size_t)(plus - voice) : strlen(voice);
            snprintf(lang, sizeof lang, "%.*s", (int)(n < sizeof lang ? n : sizeof lang - 1), voice);
            espeak_VOICE spec = {0};
            spec.languages = lang;
            int ok = n < sizeof lang && espeak_SetVoiceByProperties(&spec) == EE_OK;
            if (ok && plus) {
                const espeak_VOICE *v = espeak_GetCurrentVoice();
                char full[192];
                ok = v && v->identifier && !strchr(v->identifier, '+') &&
                     snprintf(full, sizeof full, "%s%s", v->identifier, plus) < (int)sizeof full &&
                     espeak_SetVoiceByName(full) == EE_OK;
            }
            if (!ok) {
                espeak_voice[0] = 0;
                err_set(err, errsz,
                        "unknown espeak-ng voice '%s' (try en-us, en-gb, en-us-nyc, "
                        "en-gb-scotland, en-029, en-us+f3; list: espeak-ng --voices=en)",
                        voice);
                return -1;
            }
        }
        snprintf(espeak_voice, sizeof espeak_voice, "%s", voice);
    }
    return 0;
}

/* Append phone [s, e) (seconds), merging adjacent sils and dropping empty spans. */
static void push_phone(tts_utt_t *u, int id, double s, double e)
{
    if (e <= s)
        return;
    if (u->n_phones && u->phones[u->n_phones - 1].phone == id && id == PHONE_SIL) {
        u->phones[u->n_phones - 1].end_s = e;
        return;
    }
    u->phones[u->n_phones++] = (tts_phone_t){id, s, e};
}

int tts_espeak_synth(const char *voice, const char *text, tts_utt_t *out, char *err, size_t errsz)
{
    memset(out, 0, sizeof *out);
    if (tts_check_text(text, err, errsz))
        return -1;
    if (espeak_setup(voice, err, errsz))
        return -1;
    collect_t c = {0};
    espeak_ERROR rc = espeak_Synth(text, strlen(text) + 1, 0, POS_CHARACTER, 0,
                                   espeakCHARS_UTF8, NULL, &c);
    if (rc == EE_OK)
        rc = espeak_Synchronize();
    if (rc != EE_OK || c.oom || c.n == 0) {
        char shown[200];
        err_set(err, errsz, c.oom ? "out of memory" : "espeak-ng produced no audio for \"%s\"",
                tts_text_preview(text, shown, sizeof shown));
        free(c.pcm);
        free(c.marks);
        return -1;
    }
    out->rate = espeak_rate;
    out->n_samples = c.n;
    out->samples = malloc(c.n * sizeof *out->samples);
    /* each mark may become two phones, plus leading/trailing sil */
    out->phones = malloc((2 * c.n_marks + 2) * sizeof *out->phones);
    if (!out->samples || !out->phones) {
        free(c.pcm);
        free(c.marks);
        tts_utt_free(out);
        err_set(err, errsz, "out of memory");
        return -1;
    }
    for (size_t i = 0; i < c.n; i++)
        out->samples[i] = (float)c.pcm[i] / 32768.0f;
    free(c.pcm);
    double total = (double)c.n / out->rate, prev = 0;
    for (size_t i = 0; i < c.n_marks; i++) {
        int ids[2];
        int k = phoneset_from_espeak(c.marks[i].sym, ids);
        if (k < 0) {
            err_set(err, errsz,
                    "espeak-ng phoneme '%s' (voice %s) is not in the mapping table "
                    "(lib/phone/phone.c, schemas/phones.md)",
                    c.marks[i].sym, voice);
            free(c.marks);
            tts_utt_free(out);
            return -1;
        }
        double s = c.marks[i].ms / 1000.0;
        double e = i + 1 < c.n_marks ? c.marks[i + 1].ms / 1000.0 : total;
        if (s < prev)
            s = prev;
        if (s > total)
            s = total;
        if (e > total)
            e = total;
        if (e < s)
            e = s;
        if (i == 0)
            push_phone(out, PHONE_SIL, 0, s);
        if (k == 1) {
            push_phone(out, ids[0], s, e);
        } else {
            double mid = 0.5 * (s + e);
            push_phone(out, ids[0], s, mid);
            push_phone(out, ids[1], mid, e);
        }
        prev = e;
    }
    push_phone(out, PHONE_SIL, prev, total);
    free(c.marks);
    return 0;
}
