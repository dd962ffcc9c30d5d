/* dnn-pspp's --silence-weights and --silence-head-weights lists (silence.h), parsed here
 * rather than in the program so that a fuzz target reaches them (issue 12): every element a
 * whole number (no garbage after it: sscanf's "%lf," let '0,1,0,0,0.02,0x' through as six),
 * a bounded count, the list quoted in messages with its bytes escaped. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dnn/silence.h"
#include "util/err.h"

/* The longest element read (the shipped heads' are 10 bytes). */
#define SIL_MAX_TOKEN 64

/* Split s[0..len) at commas into at most max numbers v, *n of them. 0, or what is wrong in
 * why[whysz] (an element's number and bytes, or "over MAX numbers"). */
static int numbers(const char *s, size_t len, double *v, int max, int *n, char *why,
                   size_t whysz)
{
    *n = 0;
    why[0] = 0;
    if (memchr(s, 0, len)) {
        snprintf(why, whysz, ": a NUL byte");
        return -1;
    }
    size_t i = 0;
    for (;;) {
        size_t j = i;
        while (j < len && s[j] != ',')
            j++;
        char tok[SIL_MAX_TOKEN + 1], q[64];
        size_t tl = j - i;
        if (*n == max) {
            snprintf(why, whysz, ": over %d numbers", max);
            return -1;
        }
        int ok = tl <= SIL_MAX_TOKEN;
        double d = 0;
        if (ok) {
            memcpy(tok, s + i, tl);
            tok[tl] = 0;
            char *end;
            errno = 0;
            d = strtod(tok, &end);
            while (*end == ' ' || *end == '\t')
                end++;
            ok = end != tok && !*end;
            if (ok && errno == ERANGE && fabs(d) > 1) {
                snprintf(why, whysz, ": number %d '%s' is out of range", *n + 1,
                         err_quote(s + i, tl, q, sizeof q));
                return -1;
            }
        }
        if (!ok) {
            snprintf(why, whysz, ": number %d '%s' is not a number", *n + 1,
                     err_quote(s + i, tl, q, sizeof q));
            return -1;
        }
        v[(*n)++] = d;
        if (j == len)
            return 0;
        i = j + 1;
    }
}

int dnn_sil_config_parse(const char *s, size_t len, dnn_sil_config_t *cfg, char *err,
                         size_t errsz)
{
    double v[12];
    int n;
    char why[160], q[64];
    if (numbers(s, len, v, 12, &n, why, sizeof why) || (n != 6 && n != 10 && n != 12))
        return err_fail(err, errsz, AVF_EARG,
                        "wants six numbers bias,w_post,w_snr,w_per,rise_db,hold, ten (then "
                        "w_level,w_gate,gate_db,gate_frames) or twelve (then w_recent,"
                        "recent_frames), got '%s'%s",
                        err_quote(s, len, q, sizeof q), why);
    if (n == 6) /* session 6's score: no level, no onset gate */
        v[6] = v[7] = 0, v[8] = 6, v[9] = 3;
    if (n <= 10) /* session 7's: no recent level */
        v[10] = 0, v[11] = 20;
    *cfg = (dnn_sil_config_t){v[0], v[1], v[2], v[3], v[4],  v[5],
                              v[6], v[7], v[8], v[9], v[10], v[11]};
    return 0;
}

int dnn_sil_head_parse(const char *s, size_t len, double *w, int max, int *hidden, int *layout,
                       char *err, size_t errsz)
{
    *hidden = 0;
    *layout = len >= 3 && !memcmp(s, "v1:", 3) ? 1 : len >= 3 && !memcmp(s, "v2:", 3) ? 2 : 0;
    const int nf = *layout == 1   ? DNN_SIL_HEAD_FEATS_V1
                   : *layout == 2 ? DNN_SIL_HEAD_FEATS_V2
                                  : DNN_SIL_HEAD_FEATS;
    const char *p = *layout ? s + 3 : s;
    size_t plen = *layout ? len - 3 : len;
    int n;
    char why[160], q[64];
    if (!numbers(p, plen, w, max, &n, why, sizeof why)) {
        if (n == nf + 1)
            return 0;
        if (n > 1 && (n - 1) % (nf + 2) == 0 && (n - 1) / (nf + 2) <= DNN_SIL_HEAD_MAX_HIDDEN) {
            *hidden = (n - 1) / (nf + 2);
            return 0;
        }
    }
    *hidden = 0;
    return err_fail(err, errsz, AVF_EARG,
                    "wants %s%d numbers (bias and %d weights) or H x %d + 1 (H = 1..%d hidden "
                    "units), got '%s'%s",
                    *layout == 1 ? "after 'v1:' " : *layout == 2 ? "after 'v2:' " : "", nf + 1,
                    nf, nf + 2, DNN_SIL_HEAD_MAX_HIDDEN, err_quote(s, len, q, sizeof q), why);
}
