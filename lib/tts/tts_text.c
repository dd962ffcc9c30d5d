/* Limits on the text given to the synthesisers and the aligner's front end (tts.h). */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "tts.h"
#include "util/err.h"

int tts_check_text(const char *text, char *err, size_t errsz)
{
    size_t run = 0, start = 0, i = 0;
    for (; text[i]; i++) {
        if (strchr(" \t\r\n", text[i])) {
            run = 0;
            continue;
        }
        if (run++ == 0)
            start = i;
        if (run > TTS_MAX_WORD) {
            size_t n = run;
            while (text[start + n] && !strchr(" \t\r\n", text[start + n]))
                n++;
            err_set(err, errsz, "a word of %zu bytes at byte %zu of the text is over the %d-byte "
                    "limit (flite's letter-to-sound slows down on long words; split it)", n,
                    start, TTS_MAX_WORD);
            return -1;
        }
    }
    return 0;
}

const char *tts_text_preview(const char *text, char *out, size_t outsz)
{
    size_t k = 0, i = 0;
    if (!outsz)
        return out;
    out[0] = 0;
    for (; text[i] && i < 40 && k + 8 < outsz; i++) {
        unsigned char c = (unsigned char)text[i];
        int n = snprintf(out + k, outsz - k, c >= 0x20 && c < 0x7f ? "%c" : "\\x%02x", c);
        if (n < 0)
            break;
        k += (size_t)n;
    }
    if (text[i] && k + 4 <= outsz)
        memcpy(out + k, "...", 4);
    return out;
}
