/* lib/tts text limits (issue 12, pathological text): tts_check_text's word-length limit at its
 * boundary, its separators and the byte offset it reports; tts_text_preview's escaping and
 * cut. Expected values worked out by hand from the contract in tts.h. */
#include <string.h>

#include "check.h"
#include "tts/tts.h"

static char err[512];

static void fill(char *b, char c, size_t n)
{
    memset(b, c, n);
    b[n] = 0;
}

static void test_word_limit_boundary(void)
{
    static char t[2048];
    fill(t, 'a', TTS_MAX_WORD);
    CHECK(tts_check_text(t, err, sizeof err) == 0);
    fill(t, 'a', TTS_MAX_WORD + 1);
    CHECK(tts_check_text(t, err, sizeof err) == -1);
    CHECK(strstr(err, "a word of 257 bytes at byte 0 ") != NULL);
    CHECK(strchr(err, '\n') == NULL);
}

/* Space, tab, CR and LF end a word; other bytes (punctuation, '-', NBSP) do not. */
static void test_separators(void)
{
    static char t[2048];
    memset(t, 'a', 600);
    t[200] = ' ', t[400] = '\t';
    t[600] = 0;
    CHECK(tts_check_text(t, err, sizeof err) == 0);
    t[400] = '-';
    CHECK(tts_check_text(t, err, sizeof err) == -1);
    CHECK(strstr(err, "a word of 399 bytes at byte 201 ") != NULL);
    t[400] = '\r';
    t[300] = '\n';
    CHECK(tts_check_text(t, err, sizeof err) == 0);
    CHECK(tts_check_text("", err, sizeof err) == 0);
}

static void test_preview(void)
{
    char out[200];
    CHECK(!strcmp(tts_text_preview("ok text", out, sizeof out), "ok text"));
    CHECK(!strcmp(tts_text_preview("a\x01\xc3\n", out, sizeof out), "a\\x01\\xc3\\x0a"));
    char t[100];
    fill(t, 'z', 41);
    tts_text_preview(t, out, sizeof out);
    CHECK(strlen(out) == 43 && !strcmp(out + 40, "..."));
    fill(t, 'z', 40);
    CHECK(!strcmp(tts_text_preview(t, out, sizeof out), t));
    /* 40 bytes all escaped (160 chars) fit the 200 the contract promises */
    memset(t, 0x7f, 40);
    t[40] = 'q', t[41] = 0;
    tts_text_preview(t, out, sizeof out);
    CHECK(strlen(out) == 163 && !strncmp(out, "\\x7f\\x7f", 8) && !strcmp(out + 160, "..."));
    /* a small buffer is never overrun */
    char small[10];
    tts_text_preview("abcdefghijkl", small, sizeof small);
    CHECK(strlen(small) < sizeof small);
}

int main(void)
{
    RUN(test_word_limit_boundary);
    RUN(test_separators);
    RUN(test_preview);
    CHECK_EXIT();
}
