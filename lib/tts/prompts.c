/* Prompts files (prompts.h). Once two copies, one per program, which differed: tts-label's
 * refused a malformed line, avsynth's skipped it silently and split a line over 4 KB into
 * lines of their own (its tail read as a prompt of its own), and both cut a long id short
 * without a word. Here a line is whole (lib/util/textline), and a line that is not a prompt is
 * an error in both. */
#include <string.h>

#include "tts/prompts.h"
#include "util/err.h"
#include "util/textline.h"

static int blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

/* A byte of an id: printable ASCII except blanks and the festival syntax's '"', '(' and ')'. */
static int id_byte(unsigned char c) { return c > 0x20 && c < 0x7f && !strchr("\"()", c); }

/* The festival line s (trimmed) into out: 0, or AVF_EFORMAT with the message. */
static int parse_festival(const tts_prompts_t *p, const char *s, size_t len, tts_prompt_t *out,
                          char *err, size_t errsz)
{
    char q[64];
    const char *end = s + len, *at = s;
    const char *q1 = NULL, *q2 = NULL;
    if (*at == '(') {
        at++;
        while (at < end && blank(*at))
            at++;
        const char *id = at;
        while (at < end && id_byte((unsigned char)*at))
            at++;
        size_t n = (size_t)(at - id);
        while (at < end && blank(*at))
            at++;
        if (n && at < end && *at == '"') {
            q1 = at;
            q2 = memrchr(q1 + 1, '"', (size_t)(end - q1 - 1));
            const char *t = q2 ? q2 + 1 : end;
            while (t < end && blank(*t))
                t++;
            /* the closing parenthesis last: a line cut short is not read as a prompt */
            if (!q2 || t + 1 != end || *t != ')')
                q1 = NULL;
        }
        if (q1 && n > TTS_PROMPT_ID_MAX)
            return err_fail(err, errsz, AVF_EFORMAT,
                            "%s:%ld: prompt id '%s' is longer than %d bytes", p->path, p->line,
                            err_quote(id, n, q, sizeof q), TTS_PROMPT_ID_MAX);
        if (q1) {
            memcpy(out->id, id, n);
            out->id[n] = 0;
        }
    }
    if (!q1)
        return err_fail(err, errsz, AVF_EFORMAT,
                        "%s:%ld: want a festival prompt ( id \"text\" ), got '%s'%s", p->path,
                        p->line, err_quote(s, len, q, sizeof q),
                        p->not_festival_hint ? p->not_festival_hint : "");
    size_t tn = (size_t)(q2 - q1 - 1);
    memcpy(out->text, q1 + 1, tn);
    out->text[tn] = 0;
    return 0;
}

int tts_prompts_next(tts_prompts_t *p, tts_prompt_t *out, char *err, size_t errsz)
{
    char q[64];
    long len;
    while ((len = text_line_read(p->fp, p->buf, sizeof p->buf)) >= 0) {
        p->line++;
        if (len > TTS_PROMPT_LINE_MAX)
            return err_fail(err, errsz, AVF_ETOOBIG,
                            "%s:%ld: line longer than %d bytes (one prompt a line; split it)",
                            p->path, p->line, TTS_PROMPT_LINE_MAX);
        const char *s = p->buf;
        size_t n = (size_t)len;
        for (size_t i = 0; i < n; i++) {
            unsigned char c = (unsigned char)s[i];
            /* a NUL would end the text early and a control byte reach the synthesiser (and
             * raw, the error lines); tab is a blank, CR the end of a CRLF line */
            if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f || (c == '\r' && i + 1 < n))
                return err_fail(err, errsz, AVF_EFORMAT,
                                "%s:%ld: %s byte \\x%02x at byte %zu of '%s'", p->path, p->line,
                                c ? "control" : "NUL", c, i + 1, err_quote(s, n, q, sizeof q));
        }
        while (n && blank(s[n - 1]))
            n--;
        while (n && blank(*s))
            s++, n--;
        if (!n)
            continue;
        int rc;
        if (p->text_lines) {
            snprintf(out->id, sizeof out->id, "line%ld", p->line);
            memcpy(out->text, s, n);
            out->text[n] = 0;
        } else if ((rc = parse_festival(p, s, n, out, err, errsz))) {
            return rc;
        }
        if (!out->text[strspn(out->text, " \t")])
            return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: prompt %s has no text", p->path,
                            p->line, out->id);
        return 1;
    }
    if (ferror(p->fp))
        return err_fail(err, errsz, AVF_EIO, "%s: read error", p->path);
    return 0;
}
