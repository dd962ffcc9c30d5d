/* lib/fit's learned models (not a public header): the c^v model of cv.c and the mouth prior of
 * prior.c, opaque in fit.h. Read by track.c (the c^v), solve.c (the prior) and the unit tests
 * of their readers. */
#ifndef AVFACE_FIT_MODELS_INT_H
#define AVFACE_FIT_MODELS_INT_H

#include <stdint.h>

#include "fit.h"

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

#endif
