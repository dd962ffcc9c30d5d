/* lib/tts/prompts (tts-label PROMPTS, avsynth --prompts; issue 12): festival ( id "text" )
 * lines as CMU ARCTIC writes them, text lines, and the refusals: not a prompt, a cut line, a
 * NUL or control byte, an empty text, an id too long, a line too long; each one line with the
 * bytes escaped. Expected values worked out by hand from the contract in prompts.h. */
#include <string.h>

#include "check.h"
#include "tts/prompts.h"
#include "util/err.h"

static tts_prompts_t p;
static tts_prompt_t pr;
static char err[512];

/* Reading starts over on text[0..len) (len < 0: strlen). */
static FILE *open_text(const char *text, long len, int text_lines)
{
    static FILE *fp;
    static char copy[3 * TTS_PROMPT_LINE_MAX];
    if (fp)
        fclose(fp);
    size_t n = len < 0 ? strlen(text) : (size_t)len;
    memcpy(copy, text, n);
    fp = fmemopen(copy, n, "r");
    p = (tts_prompts_t){.fp = fp, .path = "p.data", .text_lines = text_lines,
                        .not_festival_hint = " (hint)"};
    err[0] = 0;
    return fp;
}

static void festival_lines(void)
{
    CHECK(open_text("( arctic_a0001 \"Author of the danger trail, Philip Steels, etc.\" )\n"
                    "\n  \t\r\n"
                    "(t2\"He said \"no\" twice.\")\r\n"
                    "( x\t \" spaced \"  )",
                    -1, 0));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1);
    CHECK(!strcmp(pr.id, "arctic_a0001") && p.line == 1);
    CHECK(!strcmp(pr.text, "Author of the danger trail, Philip Steels, etc."));
    /* blank lines skipped; CRLF; no blanks needed; the text runs to the line's last quote */
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1);
    CHECK(!strcmp(pr.id, "t2") && !strcmp(pr.text, "He said \"no\" twice.") && p.line == 4);
    /* blanks inside the quotes are the text's; the last line without a newline */
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1);
    CHECK(!strcmp(pr.id, "x") && !strcmp(pr.text, " spaced "));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 0);
    CHECK(open_text("", 0, 0) && tts_prompts_next(&p, &pr, err, sizeof err) == 0);
}

static void text_lines(void)
{
    CHECK(open_text("Judge the pleasure of measure.\n\n  Who are you, boy?\t\r\n", -1, 1));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1);
    CHECK(!strcmp(pr.id, "line1") && !strcmp(pr.text, "Judge the pleasure of measure."));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1);
    CHECK(!strcmp(pr.id, "line3") && !strcmp(pr.text, "Who are you, boy?"));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 0);
    /* a festival line is text too in this mode */
    CHECK(open_text("( a \"x\" )\n", -1, 1));
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1 && !strcmp(pr.text, "( a \"x\" )"));
}

/* One refusal: the code, the message (one line, printable ASCII) holding want. */
static int refused(const char *text, long len, int text_lines, int code, const char *want)
{
    open_text(text, len, text_lines);
    int rc;
    while ((rc = tts_prompts_next(&p, &pr, err, sizeof err)) == 1)
        ;
    for (const char *c = err; *c; c++)
        if (*c < 0x20 || *c > 0x7e)
            return 0;
    if (rc != code || !strstr(err, want))
        printf("  got %d '%s', want %d '%s'\n", rc, err, code, want);
    return rc == code && strstr(err, want) != NULL;
}

static void refusals(void)
{
    const char *shape = "want a festival prompt ( id \"text\" ), got ";
    CHECK(refused("Judge the pleasure of measure.\n", -1, 0, AVF_EFORMAT,
                  "p.data:1: want a festival prompt ( id \"text\" ), got 'Judge the pleasure of "
                  "measure.' (hint)"));
    /* the second line is cut short: no closing quote, then no closing parenthesis */
    CHECK(refused("( a \"ok\" )\n( b \"cut\n", -1, 0, AVF_EFORMAT, "p.data:2: want a festival"));
    CHECK(refused("( b \"cut\"\n", -1, 0, AVF_EFORMAT, shape));
    CHECK(refused("( b \"x\" ) junk\n", -1, 0, AVF_EFORMAT, shape));
    CHECK(refused("( \"no id\" )\n", -1, 0, AVF_EFORMAT, shape));
    CHECK(refused("( a b \"two ids\" )\n", -1, 0, AVF_EFORMAT, shape));
    CHECK(refused("( a\xc3\xa9 \"x\" )\n", -1, 0, AVF_EFORMAT, "got '( a\\xc3\\xa9 \"x\" )'"));
    CHECK(refused("( a \"\" )\n", -1, 0, AVF_EFORMAT, "p.data:1: prompt a has no text"));
    CHECK(refused("( a \" \t \" )\n", -1, 0, AVF_EFORMAT, "prompt a has no text"));
    CHECK(refused("( a \"x\0y\" )\n", 12, 0, AVF_EFORMAT,
                  "p.data:1: NUL byte \\x00 at byte 7 of '( a \"x\\x00y\" )'"));
    CHECK(refused("ab\x01\n", -1, 1, AVF_EFORMAT, "control byte \\x01 at byte 3 of 'ab\\x01'"));
    CHECK(refused("a\x7f\n", -1, 1, AVF_EFORMAT, "control byte \\x7f"));
    CHECK(refused("a\rb\n", -1, 1, AVF_EFORMAT, "control byte \\x0d at byte 2"));
    static char t[3 * TTS_PROMPT_LINE_MAX];
    /* the id's limit: 127 bytes read, 128 refused (not cut short) */
    char id[TTS_PROMPT_ID_MAX + 2];
    memset(id, 'i', TTS_PROMPT_ID_MAX);
    id[TTS_PROMPT_ID_MAX] = 0;
    snprintf(t, sizeof t, "( %s \"x\" )", id);
    open_text(t, -1, 0);
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1 && !strcmp(pr.id, id));
    strcat(id, "i");
    snprintf(t, sizeof t, "( %s \"x\" )", id);
    CHECK(refused(t, -1, 0, AVF_EFORMAT, "p.data:1: prompt id 'iiii"));
    CHECK(strstr(err, "...' is longer than 127 bytes"));
    /* the line's limit: TTS_PROMPT_LINE_MAX bytes read whole, one more refused (its tail is
     * not read as a line of its own) */
    memset(t, 'w', TTS_PROMPT_LINE_MAX);
    strcpy(t + TTS_PROMPT_LINE_MAX, "\n");
    open_text(t, -1, 1);
    CHECK(tts_prompts_next(&p, &pr, err, sizeof err) == 1 &&
          strlen(pr.text) == TTS_PROMPT_LINE_MAX);
    memset(t, 'w', TTS_PROMPT_LINE_MAX + 1);
    strcpy(t + TTS_PROMPT_LINE_MAX + 1, "\nnext\n");
    CHECK(refused(t, -1, 1, AVF_ETOOBIG, "p.data:1: line longer than 8190 bytes"));
}

int main(void)
{
    RUN(festival_lines);
    RUN(text_lines);
    RUN(refusals);
    CHECK_EXIT();
}
