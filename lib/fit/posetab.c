/* mlfit --pose-oracle's pose table (issue 10's error split: pose against expression), read
 * here rather than in the program so that its fuzz target (tests/fuzz/fuzz_option_files.c)
 * reaches it (issue 12): whole lines (util/textline), '#' comments anywhere, every value
 * finite and bounded, a unit quaternion. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "models_int.h"
#include "util/textline.h"

#define WANT "want 't_us qw qx qy qz tx ty tz', times increasing"

static int bad(char *err, size_t errsz, const char *path, int line, const char *what,
               const char *tok, size_t toklen)
{
    char q[64];
    if (tok)
        return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: %s '%s'", path, line, what,
                        err_quote(tok, toklen, q, sizeof q));
    return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: %s", path, line, what);
}

/* One data line (comment cut) into t and v[7]; 0, 1 (blank) or FIT_EFORMAT. */
static int parse_line(char *buf, const char *path, int line, long long *t, float v[7], char *err,
                      size_t errsz)
{
    static const char *const sep = " \t\r\f\v";
    char *tok[9];
    int n = 0;
    for (char *s = strtok(buf, sep); s && n < 9; s = strtok(NULL, sep))
        tok[n++] = s;
    if (!n)
        return 1;
    if (n != 8)
        return err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: " WANT " (%s%d fields, not 8)",
                        path, line, n > 8 ? "over " : "", n > 8 ? 8 : n);
    char *end;
    errno = 0;
    *t = strtoll(tok[0], &end, 10);
    if (*end || end == tok[0])
        return bad(err, errsz, path, line, WANT ": t_us is not an integer:", tok[0],
                   strlen(tok[0]));
    if (errno == ERANGE || *t > FIT_POSE_MAX_T_US || *t < -FIT_POSE_MAX_T_US)
        return bad(err, errsz, path, line, "t_us beyond +-1e18:", tok[0], strlen(tok[0]));
    for (int i = 0; i < 7; i++) {
        double d = strtod(tok[1 + i], &end);
        if (*end || end == tok[1 + i])
            return bad(err, errsz, path, line, WANT ": not a number:", tok[1 + i],
                       strlen(tok[1 + i]));
        double lim = i < 4 ? 1 + FIT_POSE_NORM_TOL : FIT_POSE_MAX_T;
        if (!(fabs(d) <= lim))
            return bad(err, errsz, path, line,
                       i < 4 ? "a quaternion element not finite within +-1:"
                             : "a translation not finite within +-1e5 cm:",
                       tok[1 + i], strlen(tok[1 + i]));
        v[i] = (float)d;
    }
    double nn = sqrt((double)v[0] * v[0] + (double)v[1] * v[1] + (double)v[2] * v[2] +
                     (double)v[3] * v[3]);
    if (!(fabs(nn - 1) <= FIT_POSE_NORM_TOL))
        return err_fail(err, errsz, FIT_EFORMAT,
                        "'%s' line %d: the quaternion (qw qx qy qz) has norm %.6g, not 1", path,
                        line, nn);
    for (int i = 0; i < 4; i++)
        v[i] = (float)(v[i] / nn);
    return 0;
}

int fit_pose_table_load_fp(FILE *fp, const char *path, fit_pose_table_t *pt, char *err,
                           size_t errsz)
{
    memset(pt, 0, sizeof *pt);
    size_t cap = 0;
    char buf[512];
    int line = 0, rc = FIT_OK;
    long len;
    while ((len = text_line_read(fp, buf, sizeof buf)) >= 0) {
        line++;
        char *hash = strchr(buf, '#');
        if ((rc = fit_text_line_check(buf, sizeof buf, len, hash, path, line, err, errsz)))
            break;
        if (hash)
            *hash = 0;
        long long t = 0;
        float v[7] = {0};
        rc = parse_line(buf, path, line, &t, v, err, errsz);
        if (rc == 1) {
            rc = FIT_OK;
            continue;
        }
        if (rc)
            break;
        if (pt->n && t <= pt->t[pt->n - 1]) {
            rc = err_fail(err, errsz, FIT_EFORMAT, "'%s' line %d: " WANT " (t_us %lld after %lld)",
                          path, line, t, (long long)pt->t[pt->n - 1]);
            break;
        }
        if (pt->n == cap) {
            size_t nc = cap ? 2 * cap : 1024;
            int64_t *nt = realloc(pt->t, nc * sizeof *nt);
            if (nt)
                pt->t = nt;
            float *np = nt ? realloc(pt->p, 7 * nc * sizeof *np) : NULL;
            if (!np) {
                rc = err_fail(err, errsz, FIT_ENOMEM, "out of memory for the pose oracle");
                break;
            }
            pt->p = np, cap = nc;
        }
        pt->t[pt->n] = t;
        memcpy(pt->p + 7 * pt->n, v, sizeof v);
        pt->n++;
    }
    if (rc == FIT_OK && ferror(fp))
        rc = err_fail(err, errsz, FIT_EIO, "cannot read the pose oracle '%s'", path);
    if (rc == FIT_OK && !pt->n)
        rc = err_fail(err, errsz, FIT_EFORMAT, "'%s': no pose", path);
    if (rc)
        fit_pose_table_free(pt);
    return rc;
}

int fit_pose_table_load(const char *path, fit_pose_table_t *pt, char *err, size_t errsz)
{
    memset(pt, 0, sizeof *pt);
    FILE *fp = fopen(path, "r");
    if (!fp)
        return err_fail(err, errsz, FIT_EIO, "cannot open the pose oracle '%s'", path);
    int rc = fit_pose_table_load_fp(fp, path, pt, err, errsz);
    fclose(fp);
    return rc;
}

void fit_pose_table_at(const fit_pose_table_t *pt, int64_t t_us, float q[4], float T[3])
{
    size_t k = 0;
    while (k + 1 < pt->n && pt->t[k + 1] <= t_us)
        k++;
    size_t k1 = k + 1 < pt->n ? k + 1 : k;
    float u = k1 == k || t_us <= pt->t[k]
                  ? 0
                  : (float)(t_us - pt->t[k]) / (float)(pt->t[k1] - pt->t[k]);
    quat_nlerp(pt->p + 7 * k, pt->p + 7 * k1, u, q);
    for (int i = 0; i < 3; i++)
        T[i] = (1 - u) * pt->p[7 * k + 4 + i] + u * pt->p[7 * k1 + 4 + i];
}

void fit_pose_table_free(fit_pose_table_t *pt)
{
    if (!pt)
        return;
    free(pt->t), free(pt->p);
    memset(pt, 0, sizeof *pt);
}
