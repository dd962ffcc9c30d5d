/* libFuzzer target: lib/fit's model files (issue 12), the files mlfit reads from the user:
 * the learned c^v (--cv-model FILE, data/fit-cv.txt: fit_cv_load), the mouth prior
 * (--mouth-prior FILE, data/fit-mouth-prior.txt: fit_prior_load) and the colour-only output map
 * (--exp-map-2d FILE, data/fit-map-2d.txt: fit_exp_map_load), through their stream entry
 * points on the input (fmemopen: no file per execution). The first byte picks the reader (its
 * value mod 3: '0' c^v, '1' prior, '2' output map, as the seeds start); the rest is the file.
 * Whatever is accepted must keep its promises: every c^v weight and bias finite within +-1e4;
 * the prior sized for the model, mean and precision finite within +-1e4, the precision
 * symmetric; the map's coefficients in (-100, 100) and its offsets in (-1, 1), finite. Every
 * refusal is one line naming the file. Bounded work: one pass over the bytes.
 *
 * The readers ask the face model only for its expression names (ml_n_exp, ml_expr_index);
 * those two are given here with the 53 names of data/face.model (the ICT model), so that the
 * target needs neither the 23 MB model nor the BLAS that lib/model links. */
// fuzz-link: lib/fit/cv.c lib/fit/prior.c lib/fit/outmap.c lib/util/textline.c
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fit/fit.h"
#include "fit/models_int.h"
#include "fuzz_exp_names.h"


/* lib/model's two, as lib/model/eval.c has them, on the names above (the model handle is not
 * looked at). */
uint32_t ml_n_exp(const ml_model_t *m)
{
    (void)m;
    return N_EXP;
}

int ml_expr_index(const ml_model_t *m, const char *name)
{
    (void)m;
    for (uint32_t i = 0; i < N_EXP; i++)
        if (!strcmp(fuzz_exp_names[i], name))
            return (int)i;
    return -1;
}

static int ok_value(float v, float bound)
{
    return isfinite(v) && fabsf(v) <= bound;
}

/* A refusal: one line, naming the file (or saying it is out of memory). */
static void check_refusal(const char *err)
{
    if (!err[0] || strchr(err, '\n') || (!strstr(err, "'FUZZ'") && !strstr(err, "out of memory")))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    int which = data[0] % 3;
    FILE *fp = fmemopen((void *)(data + 1), size - 1, "r");
    if (!fp)
        return 0;
    char err[512] = "";
    static char model; /* the stubs above do not look at it */
    const ml_model_t *m = (const ml_model_t *)&model;
    if (which == 0) {
        fit_cv_model_t *cv = fit_cv_load_fp(fp, "FUZZ", err, sizeof err);
        if (!cv)
            check_refusal(err);
        else
            for (int k = 0; k < 2; k++) {
                if (!ok_value(cv->bias[k], 1e4f))
                    abort();
                for (int c = 0; c < FIT_N_CUES; c++)
                    if (!ok_value(cv->w[k][c], 1e4f))
                        abort();
            }
        fit_cv_free(cv);
    } else if (which == 1) {
        fit_prior_t *p = fit_prior_load_fp(fp, "FUZZ", m, err, sizeof err);
        if (!p)
            check_refusal(err);
        else {
            if (p->n_exp != N_EXP)
                abort();
            for (uint32_t i = 0; i < N_EXP; i++) {
                if (!ok_value(p->mean[i], 1e4f))
                    abort();
                for (uint32_t j = 0; j < N_EXP; j++)
                    if (!ok_value(p->prec[i * N_EXP + j], 1e4f) ||
                        p->prec[i * N_EXP + j] != p->prec[j * N_EXP + i])
                        abort();
            }
        }
        fit_prior_free(p);
    } else {
        float *C = fit_exp_map_load_fp(fp, "FUZZ", m, err, sizeof err);
        if (!C)
            check_refusal(err);
        else {
            for (uint32_t k = 0; k < N_EXP * N_EXP; k++)
                if (!(C[k] > -100 && C[k] < 100))
                    abort();
            for (uint32_t k = 0; k < N_EXP; k++)
                if (!(C[N_EXP * N_EXP + k] > -1 && C[N_EXP * N_EXP + k] < 1))
                    abort();
        }
        free(C);
    }
    fclose(fp);
    return 0;
}
