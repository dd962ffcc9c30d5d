/* dnn-align's transcript files (--text-file, --transcripts DIR's ID.txt), read here rather
 * than in the program so that a fuzz target reaches them (issue 12): whole lines, a bounded
 * length, no NUL byte (it cut the file short: the transcripts after it were silently lost),
 * no control byte (it reached flite, and raw, the error lines). */
#include <stdlib.h>
#include <string.h>

#include "align/align.h"
#include "util/textline.h"

/* A line of len bytes in buf: 0, or ALIGN_ETEXT with what is wrong. */
static int check_line(const char *buf, long len, const char *path, long line, char *err,
                      size_t errsz)
{
    char q[64];
    if (len > ALIGN_TRANSCRIPT_MAX)
        return err_fail(err, errsz, ALIGN_ETEXT, "'%s' line %ld: longer than %d bytes", path,
                        line, ALIGN_TRANSCRIPT_MAX);
    for (long i = 0; i < len; i++) {
        unsigned char c = (unsigned char)buf[i];
        if (!c)
            return err_fail(err, errsz, ALIGN_ETEXT, "'%s' line %ld: a NUL byte", path, line);
        if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f)
            return err_fail(err, errsz, ALIGN_ETEXT,
                            "'%s' line %ld: control byte \\x%02x at byte %ld of '%s'", path,
                            line, c, i + 1, err_quote(buf, (size_t)len, q, sizeof q));
    }
    return 0;
}

int align_transcripts_read_fp(FILE *fp, const char *path, int first_only, char ***items,
                              size_t *n, char *err, size_t errsz)
{
    *items = NULL;
    *n = 0;
    char *buf = malloc(ALIGN_TRANSCRIPT_MAX + 2);
    if (!buf)
        return err_fail(err, errsz, ALIGN_ENOMEM, "out of memory reading '%s'", path);
    size_t cap = 0;
    long len, line = 0;
    int rc = 0;
    while ((len = text_line_read(fp, buf, ALIGN_TRANSCRIPT_MAX + 2)) >= 0) {
        line++;
        if ((rc = check_line(buf, len, path, line, err, errsz)))
            break;
        buf[strcspn(buf, "\r")] = 0;
        if (!first_only && !buf[strspn(buf, " \t")])
            continue;
        if (*n == cap) {
            size_t nc = cap ? 2 * cap : 16;
            char **p = realloc(*items, nc * sizeof *p);
            if (!p) {
                rc = err_fail(err, errsz, ALIGN_ENOMEM, "out of memory reading '%s'", path);
                break;
            }
            *items = p, cap = nc;
        }
        if (!((*items)[*n] = strdup(buf))) {
            rc = err_fail(err, errsz, ALIGN_ENOMEM, "out of memory reading '%s'", path);
            break;
        }
        (*n)++;
        if (first_only)
            break;
    }
    free(buf);
    if (!rc && ferror(fp))
        rc = err_fail(err, errsz, AVF_EIO, "cannot read '%s'", path);
    if (rc) {
        align_transcripts_free(*items, *n);
        *items = NULL;
        *n = 0;
    }
    return rc;
}

void align_transcripts_free(char **items, size_t n)
{
    for (size_t i = 0; items && i < n; i++)
        free(items[i]);
    free(items);
}
