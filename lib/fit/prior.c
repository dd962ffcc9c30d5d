/* The learned mouth prior of the expression solve (issue 10 item 1: "a learned prior on
 * mouth weights"): a Gaussian on the mouth and jaw expression weights, mean and precision
 * estimated from the true weights of the fit's own training renders (scripts/train-mouth-prior:
 * both of avsynth's coarticulation models), so that among the expression combinations that
 * explain the landmarks about equally (mouthPucker against mouthRollLower and the dimples, a
 * narrowing mouth) the solve prefers the ones speech produces. This file reads it;
 * solve.c adds prior_reg (w - mean)' P (w - mean) to the expression step. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "models_int.h"
#include "util/textline.h"

/* A mean or precision entry beyond this is not a trained prior's (data/fit-mouth-prior.txt's
 * are within +-2); a NaN would reach the expression solve and make every weight NaN. */
#define FIT_PRIOR_MAX_VALUE 1e4

static int bad(char *err, size_t errsz, const char *path, int line, const char *what)
{
    return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: %s", path, line, what);
}

fit_prior_t *fit_prior_load_fp(FILE *fp, const char *path, const ml_model_t *m, char *err,
                               size_t errsz)
{
    uint32_t NE = ml_n_exp(m);
    fit_prior_t *p = calloc(1, sizeof *p);
    if (p) {
        p->n_exp = NE;
        p->mean = calloc(NE + 1, sizeof *p->mean);
        p->prec = calloc((size_t)NE * NE + 1, sizeof *p->prec);
    }
    if (!p || !p->mean || !p->prec) {
        fit_prior_free(p);
        err_set(err, errsz, "out of memory for the mouth prior");
        return NULL;
    }
    char buf[256];
    int line = 0, rc = FIT_OK, n_prec = 0;
    long len;
    while (rc == FIT_OK && (len = text_line_read(fp, buf, sizeof buf)) >= 0) {
        line++;
        char *hash = strchr(buf, '#');
        if ((rc = fit_text_line_check(buf, sizeof buf, len, hash, path, line, err, errsz)))
            break;
        if (hash)
            *hash = 0;
        char key[16], a[64], b[64], extra[8];
        double v;
        int n = sscanf(buf, "%15s %63s", key, a);
        if (n <= 0)
            continue;
        if (!strcmp(key, "mean") && sscanf(buf, "%15s %63s %lf %7s", key, a, &v, extra) == 3) {
            int i = ml_expr_index(m, a);
            if (!(fabs(v) <= FIT_PRIOR_MAX_VALUE))
                rc = bad(err, errsz, path, line, "the value is not a finite number within +-1e4");
            else if (i < 0)
                rc = bad(err, errsz, path, line, "no such expression in the face model");
            else
                p->mean[i] = (float)v;
        } else if (!strcmp(key, "prec") &&
                   sscanf(buf, "%15s %63s %63s %lf %7s", key, a, b, &v, extra) == 4) {
            int i = ml_expr_index(m, a), j = ml_expr_index(m, b);
            if (!(fabs(v) <= FIT_PRIOR_MAX_VALUE))
                rc = bad(err, errsz, path, line, "the value is not a finite number within +-1e4");
            else if (i < 0 || j < 0)
                rc = bad(err, errsz, path, line, "no such expression in the face model");
            else
                p->prec[(size_t)i * NE + j] = p->prec[(size_t)j * NE + i] = (float)v, n_prec++;
        } else {
            rc = bad(err, errsz, path, line, "want 'mean NAME V' or 'prec NAME NAME V'");
        }
    }
    if (rc == FIT_OK && ferror(fp))
        rc = err_fail(err, errsz, FIT_EIO, "cannot read the mouth prior '%s'", path);
    if (rc == FIT_OK && !n_prec)
        rc = bad(err, errsz, path, line, "no 'prec' line");
    if (rc) {
        fit_prior_free(p);
        return NULL;
    }
    return p;
}

fit_prior_t *fit_prior_load(const char *path, const ml_model_t *m, char *err, size_t errsz)
{
    FILE *fp = fopen(path, "r");
    if (!fp) {
        err_set(err, errsz, "cannot open the mouth prior '%s'", path);
        return NULL;
    }
    fit_prior_t *p = fit_prior_load_fp(fp, path, m, err, errsz);
    fclose(fp);
    return p;
}

void fit_prior_free(fit_prior_t *p)
{
    if (!p)
        return;
    free(p->mean), free(p->prec);
    free(p);
}
