/* Transcript -> words -> phones through flite's English front end (paper Sec. 4.1 aligns
 * transcripts; flite's lexicon and letter-to-sound rules stand in for a pronouncing
 * dictionary). The front end of a registered voice is run up to its post-lexical rules, not
 * its waveform synthesis, so the phones are the ones flite's voices would say. */
#include "align.h"

#include <flite/flite.h>
#include <stdio.h>
#include <string.h>

#include "phone/phone.h"
#include "tts/tts.h"
#include "util/err.h"

/* No flite header declares the voice registration functions. */
cst_voice *register_cmu_us_kal16(const char *voxdir);

static cst_voice *front_end_voice(void)
{
    static cst_voice *v;
    if (!v) {
        flite_init();
        v = register_cmu_us_kal16(NULL);
    }
    return v;
}

/* Text processing only: flite's module chain stops before prosody and waveform. */
static const cst_synth_module text_modules[] = {
    {"tokenizer_func", default_tokenization},
    {"textanalysis_func", default_textanalysis},
    {"pos_tagger_func", default_pos_tagger},
    {"phrasing_func", default_phrasing},
    {"lexical_insertion_func", default_lexical_insertion},
    {"pause_insertion_func", default_pause_insertion},
    {"postlex_func", NULL},
    {NULL, NULL},
};

int align_text_words(const char *text, int *phones, size_t cap_phones, size_t *n_phones,
                     int *word_len, size_t cap_words, size_t *n_words, char *err,
                     size_t errsz)
{
    *n_phones = *n_words = 0;
    /* Sizes before flite sees the text (issue 12): its time grows with a word's length faster
     * than linearly, so long words are refused, and a transcript of more than
     * ALIGN_TEXT_BYTES_PER_PHONE bytes per allowed phone cannot fit cap_phones anyway
     * (English spends 1-2 letters on a phone; only runs of spaces or punctuation would). */
    if (tts_check_text(text, err, errsz))
        return ALIGN_ETEXT;
    size_t len = strlen(text);
    if (len / ALIGN_TEXT_BYTES_PER_PHONE > cap_phones)
        return err_fail(err, errsz, ALIGN_ETOOBIG, "a transcript of %zu bytes is over the limit "
                        "of %zu phones (%d bytes a phone)", len, cap_phones,
                        ALIGN_TEXT_BYTES_PER_PHONE);
    cst_voice *v = front_end_voice();
    if (!v)
        return err_fail(err, errsz, ALIGN_ETEXT, "flite voice kal16 is not available");
    cst_utterance *u = new_utterance();
    utt_set_input_text(u, text);
    utt_init(u, v);
    if (!apply_synth_method(u, text_modules)) {
        /* apply_synth_method deletes nothing on failure; the utterance is still ours. */
        delete_utterance(u);
        char shown[200];
        return err_fail(err, errsz, ALIGN_ETEXT, "flite could not analyse \"%s\"",
                        tts_text_preview(text, shown, sizeof shown));
    }
    int rc = 0;
    const cst_item *word = NULL;
    for (cst_item *s = relation_head(utt_relation(u, "Segment")); s; s = item_next(s)) {
        const char *sym = item_feat_string(s, "name");
        int id = phoneset_from_flite(sym);
        if (id < 0) {
            rc = err_fail(err, errsz, ALIGN_ETEXT,
                          "flite phone '%s' is not in the phone set (lib/phone)", sym);
            break;
        }
        if (id == PHONE_SIL)
            continue; /* flite's pauses: silence is the aligner's to place */
        const cst_item *w = path_to_item(s, "R:SylStructure.parent.parent");
        /* A clitic flite tokenises apart ("it's" -> it + 's) stays in its host word: no
         * pause goes inside a written word. */
        int clitic = w && *n_words > 0 && item_feat_string(w, "name")[0] == '\'';
        if (!clitic && (!w || *n_words == 0 || !item_equal(w, word))) {
            if (*n_words >= cap_words) {
                rc = err_fail(err, errsz, ALIGN_ETOOBIG, "more than %zu words", cap_words);
                break;
            }
            word_len[(*n_words)++] = 0;
        }
        word = w;
        if (*n_phones >= cap_phones) {
            rc = err_fail(err, errsz, ALIGN_ETOOBIG, "more than %zu phones", cap_phones);
            break;
        }
        phones[(*n_phones)++] = id;
        word_len[*n_words - 1]++;
    }
    delete_utterance(u);
    char shown[200];
    if (!rc && *n_words == 0)
        rc = err_fail(err, errsz, ALIGN_ETEXT, "no words to align in \"%s\"",
                      tts_text_preview(text, shown, sizeof shown));
    if (rc)
        *n_phones = *n_words = 0;
    return rc;
}
