/* libFuzzer target: the text inputs the synthesis and simulation programs read themselves
 * (issue 12: "every parser with a fuzz target"), through their stream or string entry points
 * on the input (fmemopen: no file per execution): the prompts files of tts-label and avsynth
 * --prompts (lib/tts/prompts tts_prompts_next, festival ( id "text" ) lines and tts-label
 * --text-lines), facemark-sim's identity.txt (lib/model ml_identity_read_fp), avsynth's
 * --occlude T0:T1[,T0:T1...] and its one-range --pause and --light-change (cmd/common
 * cli_ranges_parse) and avsynth's --size WxH (cli_size_parse, 16..4096). The first byte picks
 * the reader (its value mod 6: '0' festival prompts, '1' text lines, '2' identity.txt, '3'
 * --occlude, '4' --pause, '5' --size, as the seeds start); the rest is the file or the
 * option's value (which ends at a NUL byte, as argv's do). Whatever is accepted must keep its
 * promises: each prompt an id of 1..TTS_PROMPT_ID_MAX printable bytes without blanks, quotes
 * or parentheses ("lineN", N the line, for text lines) and a text of at most
 * TTS_PROMPT_LINE_MAX bytes, not blank, without control bytes but tab (a text line also
 * without blanks at its ends), the line numbers increasing; the identity weights (read for the
 * 50 of data/face.model and for 4) finite within +-ML_ID_WEIGHT_MAX; the ranges 1..max of
 * them (32 for --occlude, 1 for --pause), as many as the value has commas plus one, each
 * 0 <= T0 < T1 <= 1e6 and not before the one before ends; a size digits x digits in range.
 * Every refusal is one line of printable ASCII (the file's bytes are never echoed raw) naming
 * the file ("FUZZ") or what is wrong, and a refused range list leaves the count alone.
 * Bounded work: one pass over the bytes per reader call. */
// fuzz-link: lib/tts/prompts.c lib/model/identity_txt.c lib/util/textline.c cmd/common/opts.c
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_cli.h"
#include "image/image.h"
#include "model/model.h"
#include "tts/prompts.h"

#define N_ID 50          /* data/face.model's identity weights, what avsynth writes */
#define RANGE_MAX_S 1e6  /* avsynth's bound on a range option */
#define N_OCC 32         /* avsynth's --occlude windows */

static int blank(char c) { return c == ' ' || c == '\t'; }

static void prompts(FILE *fp, int text_lines)
{
    static tts_prompts_t p;
    static tts_prompt_t pr;
    p = (tts_prompts_t){.fp = fp, .path = "FUZZ", .text_lines = text_lines,
                        .not_festival_hint = " (hint)"};
    long last_line = 0;
    int rc;
    char err[512] = "";
    while ((rc = tts_prompts_next(&p, &pr, err, sizeof err)) > 0) {
        size_t ni = strlen(pr.id), nt = strlen(pr.text);
        if (!ni || ni > TTS_PROMPT_ID_MAX || !nt || nt > TTS_PROMPT_LINE_MAX ||
            p.line <= last_line || !pr.text[strspn(pr.text, " \t")])
            abort();
        last_line = p.line;
        for (size_t i = 0; i < ni; i++) {
            unsigned char c = (unsigned char)pr.id[i];
            if (c <= 0x20 || c >= 0x7f || strchr("\"()", c))
                abort();
        }
        for (size_t i = 0; i < nt; i++) {
            unsigned char c = (unsigned char)pr.text[i];
            if ((c < 0x20 && c != '\t') || c == 0x7f)
                abort();
        }
        if (text_lines) {
            char want[32];
            snprintf(want, sizeof want, "line%ld", p.line);
            if (strcmp(pr.id, want) || blank(pr.text[0]) || blank(pr.text[nt - 1]))
                abort();
        }
    }
    if (rc < 0)
        fuzz_check_refusal(rc, err, "FUZZ");
}

static void identity(FILE *fp, uint32_t n)
{
    float w[N_ID];
    char err[512] = "";
    int rc = ml_identity_read_fp(fp, "FUZZ", w, n, err, sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "FUZZ");
        return;
    }
    for (uint32_t i = 0; i < n; i++)
        if (!isfinite(w[i]) || fabsf(w[i]) > ML_ID_WEIGHT_MAX)
            abort();
}

static void ranges(const char *v, int max)
{
    static double r[N_OCC][2];
    int n = 0;
    char why[256] = "";
    if (cli_ranges_parse(v, RANGE_MAX_S, max, r, &n, why, sizeof why)) {
        fuzz_check_refusal(-1, why, "");
        if (n)
            abort();
        return;
    }
    int commas = 0;
    for (const char *c = v; *c; c++)
        commas += *c == ',';
    if (n < 1 || n > max || n != commas + 1)
        abort();
    for (int k = 0; k < n; k++)
        if (!(r[k][0] >= 0 && r[k][0] < r[k][1] && r[k][1] <= RANGE_MAX_S) ||
            (k && r[k][0] < r[k - 1][1]))
            abort();
}

/* Readers 0..2: the bytes as a file. */
static void file_reader(int which, const char *s, size_t len)
{
    FILE *fp = fmemopen((void *)s, len, "r");
    if (!fp)
        return;
    if (which < 2) {
        prompts(fp, which);
    } else {
        identity(fp, N_ID);
        rewind(fp);
        identity(fp, 4);
    }
    fclose(fp);
}

/* Readers 3..5: the bytes as an option value. */
static void value_reader(int which, const char *s, size_t len)
{
    char *v = fuzz_option_value(s, len);
    if (!v)
        return;
    if (which == 3)
        ranges(v, N_OCC);
    else if (which == 4)
        ranges(v, 1);
    else
        fuzz_check_size(v, 16, 4096, IMAGE_MAX_PIXELS);
    free(v);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!size)
        return 0;
    int which = data[0] % 6;
    (which <= 2 ? file_reader : value_reader)(which, (const char *)data + 1, size - 1);
    return 0;
}
