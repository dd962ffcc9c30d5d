/* The learned visual confidence (issues 10, 14): Eq. 2 of Sec. 5.3 defines c^v from the mouth
 * misfit alone; here it is one cue of several (the detector's mouth confidences, the mouth seen
 * in the depth, pose, recovery after a hold, temporal change), combined by a logistic model
 * trained on renders with known truth so that c^v is the probability that the fitted mouth is
 * right. This file reads the model; track.c computes the cues and applies it. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "models_int.h"
#include "util/textline.h"

static const char *const cue_names[FIT_N_CUES] = {
    "eq2", "excess", "seen", "lm_conf", "lm_min", "yaw", "recover", "step", "fit_err", "front",
    "prev_conf", "held", "activity"};

const char *fit_cue_name(int k)
{
    return k >= 0 && k < FIT_N_CUES ? cue_names[k] : NULL;
}

static int bad(char *err, size_t errsz, const char *path, int line, const char *what)
{
    return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: %s", path, line, what);
}

fit_cv_model_t *fit_cv_load_fp(FILE *fp, const char *path, char *err, size_t errsz)
{
    fit_cv_model_t *m = calloc(1, sizeof *m);
    if (!m) {
        err_set(err, errsz, "out of memory for the c^v model");
        return NULL;
    }
    char buf[256];
    int line = 0, mode = -1, seen_mode[2] = {0, 0}, rc = FIT_OK;
    long len;
    while (rc == FIT_OK && (len = text_line_read(fp, buf, sizeof buf)) >= 0) {
        line++;
        char key[64], val[64], extra[8];
        char *hash = strchr(buf, '#');
        if ((rc = fit_text_line_check(buf, sizeof buf, len, hash, path, line, err, errsz)))
            break;
        if (hash)
            *hash = 0;
        int n = sscanf(buf, "%63s %63s %7s", key, val, extra);
        if (n <= 0)
            continue;
        if (n != 2) {
            rc = bad(err, errsz, path, line, "want 'NAME VALUE'");
            break;
        }
        if (!strcmp(key, "mode")) {
            mode = !strcmp(val, "rgbd") ? 0 : !strcmp(val, "colour") ? 1 : -1;
            if (mode < 0)
                rc = bad(err, errsz, path, line, "mode must be rgbd or colour");
            else
                seen_mode[mode] = 1;
            continue;
        }
        char *end;
        double v = strtod(val, &end);
        if (*end || !isfinite(v) || fabs(v) > 1e4) {
            rc = bad(err, errsz, path, line, "the value is not a finite number within +-1e4");
            break;
        }
        if (mode < 0) {
            rc = bad(err, errsz, path, line, "a weight before any 'mode' line");
            break;
        }
        if (!strcmp(key, "bias")) {
            m->bias[mode] = (float)v;
            continue;
        }
        int k = 0;
        while (k < FIT_N_CUES && strcmp(key, cue_names[k]))
            k++;
        if (k == FIT_N_CUES)
            rc = bad(err, errsz, path, line, "unknown cue name");
        else
            m->w[mode][k] = (float)v;
    }
    if (rc == FIT_OK && ferror(fp))
        rc = err_fail(err, errsz, FIT_EIO, "cannot read the c^v model '%s'", path);
    if (rc == FIT_OK && !(seen_mode[0] && seen_mode[1]))
        rc = bad(err, errsz, path, line, "both 'mode rgbd' and 'mode colour' are needed");
    if (rc) {
        fit_cv_free(m);
        return NULL;
    }
    return m;
}

fit_cv_model_t *fit_cv_load(const char *path, char *err, size_t errsz)
{
    FILE *fp = fopen(path, "r");
    if (!fp) {
        err_set(err, errsz, "cannot open the c^v model '%s'", path);
        return NULL;
    }
    fit_cv_model_t *m = fit_cv_load_fp(fp, path, err, errsz);
    fclose(fp);
    return m;
}

void fit_cv_free(fit_cv_model_t *m)
{
    free(m);
}
