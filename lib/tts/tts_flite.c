#include "tts.h"

#include <flite/flite.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "phone/phone.h"
#include "util/err.h"

/* flite's voice registration functions (no header declares them). */
cst_voice *register_cmu_us_kal(const char *voxdir);
cst_voice *register_cmu_us_kal16(const char *voxdir);
cst_voice *register_cmu_us_awb(const char *voxdir);
cst_voice *register_cmu_us_rms(const char *voxdir);
cst_voice *register_cmu_us_slt(const char *voxdir);

const char *const tts_flite_voices[] = {"kal", "kal16", "awb", "rms", "slt", NULL};

static cst_voice *get_voice(const char *name)
{
    static cst_voice *cache[5];
    static int inited;
    if (!inited) {
        flite_init();
        inited = 1;
    }
    cst_voice *(*reg[5])(const char *) = {register_cmu_us_kal, register_cmu_us_kal16,
                                          register_cmu_us_awb, register_cmu_us_rms,
                                          register_cmu_us_slt};
    for (int i = 0; tts_flite_voices[i]; i++)
        if (!strcmp(tts_flite_voices[i], name)) {
            if (!cache[i])
                cache[i] = reg[i](NULL);
            return cache[i];
        }
    return NULL;
}

int tts_flite_synth(const char *voice, const char *text, tts_utt_t *out, char *err, size_t errsz)
{
    memset(out, 0, sizeof *out);
    if (tts_check_text(text, err, errsz))
        return -1;
    cst_voice *v = get_voice(voice);
    if (!v) {
        err_set(err, errsz, "unknown flite voice '%s' (have kal, kal16, awb, rms, slt)", voice);
        return -1;
    }
    cst_utterance *u = flite_synth_text(text, v);
    cst_wave *w = u ? utt_wave(u) : NULL;
    if (!w || w->num_samples <= 0) {
        {
            char shown[200];
            err_set(err, errsz, "flite produced no audio for \"%s\"",
                    tts_text_preview(text, shown, sizeof shown));
        }
        if (u)
            delete_utterance(u);
        return -1;
    }
    out->rate = w->sample_rate;
    out->n_samples = (size_t)w->num_samples;
    out->samples = malloc(sizeof(float) * out->n_samples);
    size_t nseg = 0;
    for (cst_item *s = relation_head(utt_relation(u, "Segment")); s; s = item_next(s))
        nseg++;
    out->phones = calloc(nseg ? nseg : 1, sizeof *out->phones);
    if (!out->samples || !out->phones) {
        err_set(err, errsz, "out of memory");
        delete_utterance(u);
        tts_utt_free(out);
        return -1;
    }
    int ch = w->num_channels > 0 ? w->num_channels : 1;
    for (size_t i = 0; i < out->n_samples; i++)
        out->samples[i] = (float)w->samples[i * (size_t)ch] / 32768.0f;
    double prev = 0;
    double total = (double)out->n_samples / out->rate;
    for (cst_item *s = relation_head(utt_relation(u, "Segment")); s; s = item_next(s)) {
        const char *sym = item_feat_string(s, "name");
        int id = phoneset_from_flite(sym);
        if (id < 0) {
            err_set(err, errsz, "flite phone '%s' is not in the phone set (lib/phone)", sym);
            delete_utterance(u);
            tts_utt_free(out);
            return -1;
        }
        double end = item_feat_float(s, "end");
        if (end > total)
            end = total;
        if (end < prev)
            end = prev;
        tts_phone_t *p = &out->phones[out->n_phones++];
        p->phone = id;
        p->start_s = prev;
        p->end_s = end;
        prev = end;
    }
    delete_utterance(u);
    return 0;
}

void tts_utt_free(tts_utt_t *u)
{
    free(u->samples);
    free(u->phones);
    memset(u, 0, sizeof *u);
}
