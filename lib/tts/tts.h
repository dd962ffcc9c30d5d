/* Text-to-speech with exact phone timings, for labelled training speech (paper Sec. 4.1 needs
 * phone-state labels) and the synthetic speaking actor. flite's Segment relation gives each
 * phone's end time, so labels come for free. */
#ifndef AVFACE_TTS_H
#define AVFACE_TTS_H

#include <stddef.h>

typedef struct {
    int phone;      /* avface phone id (lib/phone) */
    double start_s; /* from the start of the utterance's audio */
    double end_s;
} tts_phone_t;

typedef struct {
    float *samples; /* mono, [-1, 1] */
    size_t n_samples;
    int rate;       /* Hz: 16000 for kal16/awb/rms/slt, 8000 for kal */
    tts_phone_t *phones;
    size_t n_phones;
} tts_utt_t;

/* The flite voices this build has, NULL-terminated: kal, kal16, awb, rms, slt. */
extern const char *const tts_flite_voices[];

/* Synthesise text with flite voice `voice`. Returns 0, or -1 with err set (unknown voice,
 * a word over TTS_MAX_WORD, synthesis failure, a phone outside the phone set). *out is owned by the caller: free it with
 * tts_utt_free. Not thread-safe (flite's voices are global). */
int tts_flite_synth(const char *voice, const char *text, tts_utt_t *out, char *err, size_t errsz);
/* Synthesise text with espeak-ng voice `voice`: a voice name or language ("en-us", "en-gb",
 * "en-us-nyc") optionally with a variant ("en-us+f3"). Phone boundaries come from its
 * espeakEVENT_PHONEME events (audio_position, 1 ms resolution); each mnemonic maps to the
 * phone set by phoneset_from_espeak (an r-coloured vowel's span is split evenly between its two
 * phones); the stretches before the first and after the last phone are sil, adjacent sils are
 * merged and zero-length phones dropped, so the phones tile [0, n_samples/rate) exactly.
 * rate is espeak's own (22050 Hz). Returns 0, or -1 with err set (espeak-ng data missing,
 * unknown voice, a phoneme the table cannot map). *out is owned by the caller (tts_utt_free).
 * Not thread-safe (espeak-ng keeps global state). */
int tts_espeak_synth(const char *voice, const char *text, tts_utt_t *out, char *err, size_t errsz);

/* The longest word (a run of bytes other than space, tab, CR, LF) given to a synthesiser or
 * to the aligner's text front end (issue 12, pathological text): flite's text analysis and
 * letter-to-sound take time that grows faster than linearly with one word's length (4096
 * letters 0.15 s, 65536 letters over a minute of CPU in dnn-align), and no word of a real
 * prompt comes near it. */
#define TTS_MAX_WORD 256
/* 0 when every word of text is at most TTS_MAX_WORD bytes; else -1 with "a word of N bytes at
 * byte B of the text is over the 256-byte limit (...)" in err (the text itself is not
 * echoed: it may hold any bytes). Both synth calls and align_text_words check it first. */
int tts_check_text(const char *text, char *err, size_t errsz);

/* The start of text for a one-line message: at most 40 bytes, bytes outside printable ASCII
 * (control bytes, a cut UTF-8 sequence, newlines) as \xNN, "..." when cut; into out (outsz
 * bytes; 200 is always enough). Returns out. */
const char *tts_text_preview(const char *text, char *out, size_t outsz);

/* Release what a synth call allocated; safe on a zeroed or already-freed utterance. */
void tts_utt_free(tts_utt_t *u);

#endif
