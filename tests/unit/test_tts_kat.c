/* lib/tts's flite labels against the audio they label: the phones tile the utterance's audio
 * exactly, first start 0, each phone starting where the previous ended, the last ending at
 * the last sample (n_samples / rate). flite's own last Segment end runs past its waveform
 * (measured: 3.909 s of labels for 3.790 s of kal16 audio on the first sentence below, 0.1 s
 * over on every kal16 utterance), so the end is where lib/tts clamps it, and a label track
 * longer than its audio would misplace every later frame of tts-label's LABEL stream. */
#include <math.h>

#include "check.h"
#include "phone/phone.h"
#include "tts/tts.h"

static void test_flite_phones_tile_the_audio(void)
{
    const char *voices[] = {"kal16", "kal", "awb", "slt"};
    const char *texts[] = {"Author of the danger trail, Philip Steels, etc.", "Hello.",
                           "It is a truth universally acknowledged."};
    char err[256];
    for (int v = 0; v < 4; v++)
        for (int t = 0; t < 3; t++) {
            tts_utt_t u;
            CHECK(tts_flite_synth(voices[v], texts[t], &u, err, sizeof err) == 0);
            double total = (double)u.n_samples / u.rate;
            CHECK(u.n_phones >= 3 && total > 0.3);
            CHECK(u.phones[0].start_s == 0);
            for (size_t i = 0; i < u.n_phones; i++) {
                CHECK(u.phones[i].phone >= 0 && u.phones[i].phone < PHONE_COUNT);
                CHECK(u.phones[i].end_s >= u.phones[i].start_s);
                if (i)
                    CHECK(u.phones[i].start_s == u.phones[i - 1].end_s);
            }
            CHECK_NEAR(u.phones[u.n_phones - 1].end_s, total, 1e-9);
            /* speech in the middle: not all silence */
            int speech = 0;
            for (size_t i = 0; i < u.n_phones; i++)
                speech += u.phones[i].phone != PHONE_SIL;
            CHECK(speech >= 2);
            tts_utt_free(&u);
        }
}

int main(void)
{
    RUN(test_flite_phones_tile_the_audio);
    CHECK_EXIT();
}
