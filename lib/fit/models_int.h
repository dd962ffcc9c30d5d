/* lib/fit's learned models (not a public header): the c^v model of cv.c and the mouth prior of
 * prior.c, opaque in fit.h. Read by track.c (the c^v), solve.c (the prior) and the unit tests
 * of their readers. */
#ifndef AVFACE_FIT_MODELS_INT_H
#define AVFACE_FIT_MODELS_INT_H

#include <stdint.h>
#include <string.h>

#include "fit.h"
#include "util/err.h"

/* One set of weights for RGB-D frames (mode 0) and one for colour-only frames (mode 1). */
struct fit_cv_model {
    float bias[2];
    float w[2][FIT_N_CUES];
};

/* mean (n_exp) and precision (n_exp x n_exp, row-major, symmetric; zero rows for expressions
 * it does not cover), in the model's expression order. */
struct fit_prior {
    uint32_t n_exp;
    float *mean, *prec;
};

/* A line of one of lib/fit's text files as util/textline.h read it into buf[size] (len bytes;
 * hash: its first '#', or NULL): FIT_EFORMAT with the message when the line is longer than buf
 * or has a NUL byte, either in its data (a comment is skipped whatever it holds and however long
 * it is); else 0. Shared by the readers of cv.c, prior.c and outmap.c. */
static inline int fit_text_line_check(const char *buf, size_t size, long len, const char *hash,
                                      const char *path, int line, char *err, size_t errsz)
{
    if (hash)
        return FIT_OK;
    if ((size_t)len > size - 1)
        return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: longer than %zu bytes", path,
                        line, size - 1);
    if (strlen(buf) < (size_t)len)
        return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: a NUL byte", path, line);
    return FIT_OK;
}

#endif
