/* The prompts files the synthesisers read (tts-label PROMPTS, avsynth --prompts): festival's
 * "( id "text" )" lines, as CMU ARCTIC's cmuarctic.data has them, or with text_lines one
 * utterance a line. One reader for both programs (issue 12: a parser of user input with a
 * fuzz target, tests/fuzz/fuzz_program_texts.c). */
#ifndef AVFACE_TTS_PROMPTS_H
#define AVFACE_TTS_PROMPTS_H

#include <stddef.h>
#include <stdio.h>

/* The longest line (bytes before its '\n'; the longest of cmuarctic.data is 110: 8190 is
 * tts-label's old limit, long enough that a pathological word still reaches the synthesiser's
 * own size checks, tests/cmd/badtext.sh) and the longest id (bytes; ARCTIC's are 12). */
#define TTS_PROMPT_LINE_MAX 8190
#define TTS_PROMPT_ID_MAX 127

/* A prompts file being read. The caller fills the first four fields (e.g. with a designated
 * initializer, the rest zero) and owns fp; the reader keeps the line count. */
typedef struct {
    FILE *fp;
    const char *path; /* the file's name, for the messages */
    int text_lines;   /* 1: every non-blank line is an utterance, its id "lineN" */
    /* appended to the "want a festival prompt" refusal (tts-label: " (plain text? use
     * --text-lines)"); NULL: nothing */
    const char *not_festival_hint;
    long line; /* lines read so far */
    char buf[TTS_PROMPT_LINE_MAX + 2];
} tts_prompts_t;

/* One prompt: id (1..TTS_PROMPT_ID_MAX bytes of printable ASCII, no blank, quote or
 * parenthesis, so that it can be echoed in a message as it is) and text (at most
 * TTS_PROMPT_LINE_MAX bytes with something other than blanks, no control byte but tab; bytes
 * 0x80 and above as they are, for UTF-8). */
typedef struct {
    char id[TTS_PROMPT_ID_MAX + 1];
    char text[TTS_PROMPT_LINE_MAX + 1];
} tts_prompt_t;

/* The next prompt of p into *out, blank lines skipped; a line's leading and trailing blanks
 * (space, tab, CR) are not part of it. A festival line is '(', the id, blanks, '"', the text,
 * '"' (the last one of the line: the text may hold quotes), ')', blanks between the parts
 * allowed. Returns 1 with *out set; 0 at the end of the file; or AVF_EFORMAT (a line that is
 * not a prompt, with a NUL or control byte, an empty text, an id too long or of other bytes),
 * AVF_ETOOBIG (a line over TTS_PROMPT_LINE_MAX) or AVF_EIO (a read error), with a one-line
 * message "PATH:LINE: ..." in err that shows the line's bytes escaped (err_quote), after
 * which the caller stops (p is not meant to be read on). */
int tts_prompts_next(tts_prompts_t *p, tts_prompt_t *out, char *err, size_t errsz);

#endif
