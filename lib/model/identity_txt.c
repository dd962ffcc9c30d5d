/* identity.txt (model.h ml_identity_read_fp), here rather than in facemark-sim so that a fuzz
 * target reaches it (issue 12). The program's copy took what strtof made of a line's start:
 * "nan", "inf" and "0.5junk" were weights, and a NaN one made every simulated landmark NaN. */
#include <stdlib.h>
#include <string.h>

#include "model/model.h"
#include "util/textline.h"

static int blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

int ml_identity_read_fp(FILE *fp, const char *path, float *w, uint32_t n, char *err,
                        size_t errsz)
{
    char buf[ML_ID_LINE_MAX + 2], q[64];
    long len, line = 0;
    uint32_t k = 0;
    while ((len = text_line_read(fp, buf, sizeof buf)) >= 0) {
        line++;
        if (len > ML_ID_LINE_MAX)
            return err_fail(err, errsz, ML_EFORMAT, "'%s' line %ld: longer than %d bytes", path,
                            line, ML_ID_LINE_MAX);
        for (long i = 0; i < len; i++) {
            unsigned char c = (unsigned char)buf[i];
            if ((c < 0x20 && !blank((char)c)) || c == 0x7f)
                return err_fail(err, errsz, ML_EFORMAT,
                                "'%s' line %ld: %s byte \\x%02x at byte %ld of '%s'", path, line,
                                c ? "control" : "NUL", c, i + 1,
                                err_quote(buf, (size_t)len, q, sizeof q));
        }
        const char *s = buf;
        size_t m = (size_t)len;
        while (m && blank(s[m - 1]))
            m--;
        while (m && blank(*s))
            s++, m--;
        if (!m || *s == '#')
            continue;
        /* decimal only: strtod would also take "nan", "inf" and hex floats */
        size_t num = strspn(s, "0123456789.eE+-");
        char *end = NULL;
        double v = num == m ? strtod(s, &end) : 0;
        if (num != m || end != s + m)
            return err_fail(err, errsz, ML_EFORMAT,
                            "'%s' line %ld: want one identity weight (a decimal number), got "
                            "'%s'", path, line, err_quote(s, m, q, sizeof q));
        if (!(v >= -ML_ID_WEIGHT_MAX && v <= ML_ID_WEIGHT_MAX))
            return err_fail(err, errsz, ML_EFORMAT,
                            "'%s' line %ld: identity weight %s is outside [-%g, %g]", path, line,
                            err_quote(s, m, q, sizeof q), ML_ID_WEIGHT_MAX, ML_ID_WEIGHT_MAX);
        if (k == n)
            return err_fail(err, errsz, ML_EFORMAT,
                            "'%s' line %ld: more than the model's %u identity weights", path,
                            line, n);
        w[k++] = (float)v;
    }
    if (ferror(fp))
        return err_fail(err, errsz, ML_EIO, "cannot read '%s'", path);
    if (k != n)
        return err_fail(err, errsz, ML_EFORMAT, "'%s' has %u identity weights, the model %u",
                        path, k, n);
    return 0;
}
