/* The colour-only output map of the visual tracker (issue 10, session 11; fit.h
 * fit_opts_t.exp_map_2d): the FIT's weights are C w + c, C and c learned by scripts/train-fit-map on the
 * fit's own tuning renders (both coarticulation models, varied looks) from the fitted and the
 * true weights, so that the mouth the 2D solve fits too small (jawOpen) or not at all
 * (mouthPucker, mouthStretch: the detector's lip contour does not follow them) is read off
 * the weights that do move. This file reads it. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "models_int.h"
#include "util/textline.h"

float *fit_exp_map_load_fp(FILE *fp, const char *path, const ml_model_t *m, char *err,
                           size_t errsz)
{
    uint32_t NE = ml_n_exp(m);
    float *C = calloc((size_t)NE * NE + NE + 1, sizeof *C); /* C, then the offsets c */
    uint8_t *named = calloc(NE + 1, 1);
    if (!C || !named) {
        free(C), free(named);
        err_set(err, errsz, "out of memory for the output map");
        return NULL;
    }
    for (uint32_t j = 0; j < NE; j++)
        C[(size_t)j * NE + j] = 1;
    char buf[256];
    int line = 0, ok = 1, n_map = 0;
    long len;
    while (ok && (len = text_line_read(fp, buf, sizeof buf)) >= 0) {
        line++;
        /* a comment (its rebuild line names the options) may be of any length; a data line
         * longer than buf is not one of ours */
        char *hash = strchr(buf, '#');
        if (fit_text_line_check(buf, sizeof buf, len, hash, path, line, err, errsz)) {
            ok = 0;
            break;
        }
        if (hash)
            *hash = 0;
        char key[16], a[64], b[64], extra[8];
        double v;
        if (sscanf(buf, "%15s", key) != 1)
            continue;
        if (!strcmp(key, "offset") && sscanf(buf, "%15s %63s %lf %7s", key, a, &v, extra) == 3) {
            int i = ml_expr_index(m, a);
            if (i < 0 || !(v > -1 && v < 1)) {
                err_set(err, errsz, "'%s' line %d: %s", path, line,
                        i < 0 ? "no such expression in the face model" : "offset not in (-1, 1)");
                ok = 0;
                break;
            }
            C[(size_t)NE * NE + i] = (float)v;
            continue;
        }
        if (strcmp(key, "map") || sscanf(buf, "%15s %63s %63s %lf %7s", key, a, b, &v, extra) != 4) {
            err_set(err, errsz, "'%s' line %d: want 'map OUT IN C' or 'offset OUT V'", path, line);
            ok = 0;
            break;
        }
        int i = ml_expr_index(m, a), k = ml_expr_index(m, b);
        if (i < 0 || k < 0 || !(v > -100 && v < 100)) {
            err_set(err, errsz, "'%s' line %d: %s", path, line,
                    i < 0 || k < 0 ? "no such expression in the face model" : "coefficient not in (-100, 100)");
            ok = 0;
            break;
        }
        if (!named[i]) { /* a named row is the file's alone */
            memset(C + (size_t)i * NE, 0, NE * sizeof *C);
            named[i] = 1;
        }
        C[(size_t)i * NE + k] = (float)v;
        n_map++;
    }
    free(named);
    if (ok && ferror(fp)) {
        err_set(err, errsz, "cannot read the output map '%s'", path);
        ok = 0;
    }
    if (ok && !n_map) {
        err_set(err, errsz, "'%s': no 'map' line", path);
        ok = 0;
    }
    if (!ok) {
        free(C);
        return NULL;
    }
    return C;
}

float *fit_exp_map_load(const char *path, const ml_model_t *m, char *err, size_t errsz)
{
    FILE *fp = fopen(path, "r");
    if (!fp) {
        err_set(err, errsz, "cannot open the output map '%s'", path);
        return NULL;
    }
    float *C = fit_exp_map_load_fp(fp, path, m, err, errsz);
    fclose(fp);
    return C;
}
