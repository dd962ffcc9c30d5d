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
 * synthesis failure, a phone outside the phone set). *out is owned by the caller: free it with
 * tts_utt_free. Not thread-safe (flite's voices are global). */
int tts_flite_synth(const char *voice, const char *text, tts_utt_t *out, char *err, size_t errsz);
void tts_utt_free(tts_utt_t *u);

#endif
