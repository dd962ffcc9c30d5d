/* lib/model ml_identity_read_fp (facemark-sim's identity.txt; issue 12): the file as avsynth
 * writes it, comments and blank lines, and the refusals: not a number, garbage after one,
 * NaN, infinity, hex, a weight over ML_ID_WEIGHT_MAX, too many, too few, a long line, a NUL or
 * control byte; each one line with the bytes escaped. Expected values worked out by hand. */
#include <string.h>

#include "check.h"
#include "model/model.h"

static char err[512];
static float w[8];

/* Read text[0..len) (len < 0: strlen) for n weights: the return code. */
static int read_text(const char *text, long len, uint32_t n)
{
    static char copy[1024];
    size_t k = len < 0 ? strlen(text) : (size_t)len;
    memcpy(copy, text, k);
    FILE *fp = fmemopen(copy, k, "r");
    if (!fp)
        return 99;
    err[0] = 0;
    memset(w, 0, sizeof w);
    int rc = ml_identity_read_fp(fp, "id.txt", w, n, err, sizeof err);
    fclose(fp);
    return rc;
}

static void accepts(void)
{
    CHECK(read_text("# identity weights w_id (3), identity seed 5\n-0.772690594\n0.450668126\n"
                    "1e-3\n",
                    -1, 3) == 0);
    CHECK(w[0] == -0.772690594f && w[1] == 0.450668126f && w[2] == 1e-3f);
    /* blanks around a number, CRLF, blank and indented comment lines, no final newline */
    CHECK(read_text("\n  # c\n\t+2.5 \r\n\r\n-100\n100", -1, 3) == 0);
    CHECK(w[0] == 2.5f && w[1] == -100 && w[2] == 100);
    CHECK(read_text("# none\n", -1, 0) == 0);
}

/* One refusal: ML_EFORMAT and a message (one line, printable ASCII) holding want. */
static int refused(const char *text, long len, uint32_t n, const char *want)
{
    int rc = read_text(text, len, n);
    for (const char *c = err; *c; c++)
        if (*c < 0x20 || *c > 0x7e)
            return 0;
    if (rc != ML_EFORMAT || !strstr(err, want))
        printf("  got %d '%s', want '%s'\n", rc, err, want);
    return rc == ML_EFORMAT && strstr(err, want) != NULL;
}

static void refusals(void)
{
    const char *nan = "want one identity weight (a decimal number), got";
    CHECK(refused("0.5\nnan\n", -1, 2, "'id.txt' line 2: want one identity weight (a decimal "
                                        "number), got 'nan'"));
    CHECK(refused("-inf\n", -1, 1, "got '-inf'"));
    CHECK(refused("infinity\n", -1, 1, nan));
    CHECK(refused("0x1p3\n", -1, 1, "got '0x1p3'"));
    CHECK(refused("0.5junk\n", -1, 1, "line 1: want one identity weight (a decimal number), got "
                                      "'0.5junk'"));
    CHECK(refused("0.5 0.25\n", -1, 1, "got '0.5 0.25'"));
    CHECK(refused("1e-\n", -1, 1, "got '1e-'"));
    CHECK(refused("1-2\n", -1, 1, nan));
    CHECK(refused("\xff\n", -1, 1, "got '\\xff'"));
    CHECK(refused("100.001\n", -1, 1, "line 1: identity weight 100.001 is outside [-100, 100]"));
    CHECK(refused("-1e39\n", -1, 1, "identity weight -1e39 is outside"));
    CHECK(refused("1\n2\n3\n", -1, 2, "'id.txt' line 3: more than the model's 2 identity weights"));
    CHECK(refused("1\n# two\n", -1, 2, "'id.txt' has 1 identity weights, the model 2"));
    CHECK(refused("", 0, 2, "'id.txt' has 0 identity weights, the model 2"));
    CHECK(refused("1\n\x00" "2\n", 4, 2, "line 2: NUL byte \\x00 at byte 1 of '\\x002'"));
    CHECK(refused("1\x0b\n", -1, 1, "control byte \\x0b at byte 2"));
    CHECK(refused("1\r2\n", -1, 1, "got '1\\x0d2'"));
    /* the line limit: a comment of ML_ID_LINE_MAX bytes is read, one more byte refused */
    char t[600];
    memset(t, ' ', sizeof t);
    t[0] = '#';
    strcpy(t + ML_ID_LINE_MAX, "\n1\n");
    CHECK(read_text(t, -1, 1) == 0 && w[0] == 1);
    memset(t, ' ', sizeof t);
    t[0] = '#';
    strcpy(t + ML_ID_LINE_MAX + 1, "\n1\n");
    CHECK(refused(t, -1, 1, "'id.txt' line 1: longer than 255 bytes"));
}

int main(void)
{
    RUN(accepts);
    RUN(refusals);
    CHECK_EXIT();
}
