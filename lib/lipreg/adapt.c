/* Per-user adaptation of the audio half (contract and the regression in adapt.h). */
#include "lipreg/adapt.h"

#include <math.h>
#include <stdlib.h>

#include "util/err.h"

/* A tiny absolute ridge on the gain (relative to the frames' weight) keeps the 2x2 system
 * regular for a coefficient the audio half never moves (x = 0 throughout). */
#define GAIN_RIDGE 1e-6

typedef struct {
    double s1, sx, sy, sxx, sxy;
} moments_t;

struct lipreg_adapt {
    uint32_t n;
    lipreg_adapt_opts_t o;
    double lambda; /* per 10 ms frame */
    moments_t *m;
};

void lipreg_adapt_opts_default(lipreg_adapt_opts_t *o)
{
    *o = (lipreg_adapt_opts_t){.tau_ms = 0.0f, .prior = 50.0f, .learn_cv = 0.8f};
}

lipreg_adapt_t *lipreg_adapt_new(uint32_t n, const lipreg_adapt_opts_t *o, char *err,
                                 size_t errsz)
{
    if (!o || n == 0) {
        err_set(err, errsz, "lipreg_adapt_new: no options or no coefficients");
        return NULL;
    }
    if (!(o->tau_ms >= 0) || !isfinite(o->tau_ms) || !(o->prior > 0) || !isfinite(o->prior) ||
        !isfinite(o->learn_cv)) {
        err_set(err, errsz, "adaptation: time constant must be finite and >= 0, prior finite "
                "and > 0, c^v threshold finite");
        return NULL;
    }
    lipreg_adapt_t *a = calloc(1, sizeof *a);
    if (a)
        a->m = calloc(n, sizeof *a->m);
    if (!a || !a->m) {
        lipreg_adapt_free(a);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    a->n = n;
    a->o = *o;
    a->lambda = o->tau_ms > 0 ? exp(-10.0 / o->tau_ms) : 1.0;
    return a;
}

void lipreg_adapt_free(lipreg_adapt_t *a)
{
    if (!a)
        return;
    free(a->m);
    free(a);
}

void lipreg_adapt_reset(lipreg_adapt_t *a)
{
    for (uint32_t j = 0; j < a->n; j++)
        a->m[j] = (moments_t){0};
}

int lipreg_adapt_observe(lipreg_adapt_t *a, const float *x, const float *y, float c_audio,
                         float c_visual, int delta)
{
    if (a->lambda < 1.0 && delta > 0) {
        double k = pow(a->lambda, delta);
        for (uint32_t j = 0; j < a->n; j++) {
            moments_t *m = &a->m[j];
            m->s1 *= k, m->sx *= k, m->sy *= k, m->sxx *= k, m->sxy *= k;
        }
    }
    if (!(c_audio > 0) || !(c_visual >= a->o.learn_cv) || !x || !y)
        return 0;
    for (uint32_t j = 0; j < a->n; j++)
        if (!isfinite(x[j]) || !isfinite(y[j]))
            return 0;
    for (uint32_t j = 0; j < a->n; j++) {
        moments_t *m = &a->m[j];
        double xj = x[j], yj = y[j];
        m->s1 += 1, m->sx += xj, m->sy += yj, m->sxx += xj * xj, m->sxy += xj * yj;
    }
    return 1;
}

/* The ridge solution of adapt.h for one coefficient. */
static void solve(const lipreg_adapt_t *a, const moments_t *m, double *g, double *b)
{
    *g = 1.0, *b = 0.0;
    if (!(m->s1 > 0))
        return;
    double P = a->o.prior, mx = m->sx / m->s1, mxx = m->sxx / m->s1;
    double ridge = GAIN_RIDGE * (m->s1 + P);
    double a11 = m->sxx + P * mxx + ridge, a12 = m->sx + P * mx, a22 = m->s1 + P;
    double r1 = m->sxy + P * mxx + ridge, r2 = m->sy + P * mx;
    double det = a11 * a22 - a12 * a12;
    if (!(det > 0) || !isfinite(det))
        return;
    *g = (r1 * a22 - a12 * r2) / det;
    *b = (a11 * r2 - a12 * r1) / det;
}

void lipreg_adapt_apply(const lipreg_adapt_t *a, const float *x, float *out)
{
    for (uint32_t j = 0; j < a->n; j++) {
        double g, b;
        solve(a, &a->m[j], &g, &b);
        double v = g * x[j] + b;
        out[j] = (float)(v < 0 ? 0 : v > 1 ? 1 : v);
    }
}

void lipreg_adapt_map(const lipreg_adapt_t *a, uint32_t j, float *gain, float *offset)
{
    double g = 1, b = 0;
    if (j < a->n)
        solve(a, &a->m[j], &g, &b);
    *gain = (float)g, *offset = (float)b;
}

double lipreg_adapt_frames(const lipreg_adapt_t *a)
{
    return a->m[0].s1;
}
