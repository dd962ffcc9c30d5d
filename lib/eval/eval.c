/* Sec. 6.1 metrics (contract in eval.h): Avd, Cor, lip opening, segment helpers, plots. */
#include "eval/eval.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"
#include "util/textline.h"

int eval_lip_pair(const ml_model_t *m, uint32_t *upper, uint32_t *lower, char *err,
                  size_t errsz)
{
    uint32_t n;
    const uint32_t *idx = ml_mouth_vertices(m, &n);
    int jaw = ml_expr_index(m, "jawOpen");
    if (jaw < 0)
        return err_fail(err, errsz, AVF_EARG, "the face model has no jawOpen expression");
    float *p0 = malloc(3 * (size_t)n * sizeof *p0), *p1 = malloc(3 * (size_t)n * sizeof *p1);
    float *w = calloc(ml_n_exp(m), sizeof *w);
    if (!p0 || !p1 || !w) {
        free(p0), free(p1), free(w);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    w[jaw] = 1;
    int rc = ml_eval_subset(m, NULL, NULL, idx, n, p0);
    if (!rc)
        rc = ml_eval_subset(m, NULL, w, idx, n, p1);
    double best = -1;
    if (!rc) {
        /* Pass 1: the largest growth; pass 2: the closest neutral pair within 5 % of it. */
        for (int pass = 0; pass < 2; pass++) {
            double best_d0 = INFINITY;
            for (uint32_t a = 0; a < n; a++)
                for (uint32_t b = 0; b < n; b++) {
                    if (fabsf(p0[3 * a]) >= 0.1f || fabsf(p0[3 * b]) >= 0.1f ||
                        !(p0[3 * a + 1] > p0[3 * b + 1]))
                        continue;
                    double d0 = eval_mean_distance(p0 + 3 * a, p0 + 3 * b, 1);
                    double d1 = eval_mean_distance(p1 + 3 * a, p1 + 3 * b, 1);
                    double g = d1 - d0;
                    if (pass == 0 && g > best) {
                        best = g;
                        *upper = a, *lower = b;
                    } else if (pass == 1 && g >= 0.95 * best && d0 < best_d0) {
                        best_d0 = d0;
                        *upper = a, *lower = b;
                    }
                }
        }
    }
    free(p0), free(p1), free(w);
    if (rc)
        return err_fail(err, errsz, AVF_ENOMEM, "cannot evaluate the mouth vertices");
    if (best < 0)
        return err_fail(err, errsz, AVF_EARG,
                        "the face model has fewer than two mouth vertices on the midline");
    return AVF_OK;
}

double eval_yaw_deg(const float q[4])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    /* R (0, 0, 1): the model's forward axis in camera coordinates. */
    double fx = 2 * (x * z + w * y), fz = 1 - 2 * (x * x + y * y);
    return atan2(fx, fz) * 180.0 / M_PI;
}

int eval_read_occlusions_fp(FILE *fp, const char *path, int64_t **t0, int64_t **t1, size_t *n,
                            char *err, size_t errsz)
{
    *t0 = *t1 = NULL;
    *n = 0;
    char line[512];
    size_t cap = 0;
    int rc = AVF_OK, lineno = 0;
    long len;
    /* lines of any length (a long prompts path): only a line's start says what it is */
    while ((len = text_line_read(fp, line, sizeof line)) >= 0) {
        lineno++;
        if (strncmp(line, "occlude", 7) || (line[7] != ' ' && line[7] != '\t'))
            continue;
        double a, b;
        if ((size_t)len != strlen(line) || sscanf(line + 7, "%lf %lf", &a, &b) != 2 ||
            !isfinite(a) || !isfinite(b) || b < a || fabs(a) > 1e9 || fabs(b) > 1e9) {
            err_one_line(line);
            rc = err_fail(err, errsz, AVF_EFORMAT,
                          "'%s' line %d: '%s' is not 'occlude T0 T1' with T0 <= T1 in seconds",
                          path, lineno, line);
            break;
        }
        if (*n == cap) {
            cap = cap ? 2 * cap : 8;
            int64_t *x = realloc(*t0, cap * sizeof *x), *y = x ? realloc(*t1, cap * sizeof *y) : NULL;
            if (x)
                *t0 = x;
            if (!x || !y) {
                rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
                break;
            }
            *t1 = y;
        }
        (*t0)[*n] = llround(a * 1e6);
        (*t1)[*n] = llround(b * 1e6);
        (*n)++;
    }
    if (!rc && ferror(fp))
        rc = err_fail(err, errsz, AVF_EIO, "cannot read '%s'", path);
    if (rc) {
        free(*t0), free(*t1);
        *t0 = *t1 = NULL;
        *n = 0;
    }
    return rc;
}

int eval_read_occlusions(const char *path, int64_t **t0, int64_t **t1, size_t *n, char *err,
                         size_t errsz)
{
    *t0 = *t1 = NULL;
    *n = 0;
    FILE *fp = fopen(path, "r");
    if (!fp)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s'", path);
    int rc = eval_read_occlusions_fp(fp, path, t0, t1, n, err, errsz);
    fclose(fp);
    return rc;
}

/* Per trajectory (vertex, axis) and for the opening: sums for Pearson's r. */
typedef struct {
    double sx, sy, sxx, syy, sxy;
} sums_t;

struct eval_acc {
    size_t n_vert, frames;
    double dist_sum, open_abs_sum;
    sums_t *traj; /* 3 * n_vert */
    sums_t open;
};

eval_acc_t *eval_acc_new(size_t n_vert)
{
    eval_acc_t *a = calloc(1, sizeof *a);
    if (!a)
        return NULL;
    a->n_vert = n_vert;
    a->traj = calloc(3 * n_vert + 1, sizeof *a->traj);
    if (!a->traj) {
        free(a);
        return NULL;
    }
    return a;
}

void eval_acc_free(eval_acc_t *a)
{
    if (a)
        free(a->traj);
    free(a);
}

static void sums_add(sums_t *s, double x, double y)
{
    s->sx += x, s->sy += y, s->sxx += x * x, s->syy += y * y, s->sxy += x * y;
}

double eval_mean_distance(const float *a, const float *b, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) {
        double dx = a[3 * i] - b[3 * i], dy = a[3 * i + 1] - b[3 * i + 1],
               dz = a[3 * i + 2] - b[3 * i + 2];
        s += sqrt(dx * dx + dy * dy + dz * dz);
    }
    return n ? s / (double)n : 0;
}

void eval_acc_add(eval_acc_t *a, const float *est, const float *truth, double open_est,
                  double open_true)
{
    a->frames++;
    a->dist_sum += eval_mean_distance(est, truth, a->n_vert);
    for (size_t k = 0; k < 3 * a->n_vert; k++)
        sums_add(&a->traj[k], est[k], truth[k]);
    sums_add(&a->open, open_est, open_true);
    a->open_abs_sum += fabs(open_est - open_true);
}

double eval_pearson(double n, double sx, double sy, double sxx, double syy, double sxy,
                    double min_std)
{
    if (n < 2)
        return NAN;
    double vx = sxx / n - (sx / n) * (sx / n), vy = syy / n - (sy / n) * (sy / n);
    if (!(vy > 0) || sqrt(vy) < min_std)
        return NAN;
    /* An estimate with no variance (relative to its magnitude) explains none of the truth. */
    if (!(vx > 1e-12 * (sxx / n) + 1e-20))
        return 0;
    double c = sxy / n - (sx / n) * (sy / n);
    double r = c / sqrt(vx * vy);
    return r > 1 ? 1 : r < -1 ? -1 : r;
}

void eval_acc_result(const eval_acc_t *a, eval_result_t *r)
{
    memset(r, 0, sizeof *r);
    double n = (double)a->frames;
    r->frames = a->frames;
    r->avd_cm = a->frames ? a->dist_sum / n : NAN;
    double cs = 0;
    for (size_t k = 0; k < 3 * a->n_vert; k++) {
        const sums_t *s = &a->traj[k];
        double c = eval_pearson(n, s->sx, s->sy, s->sxx, s->syy, s->sxy, EVAL_MIN_STD_CM);
        if (isnan(c)) {
            r->cor_skipped++;
        } else {
            cs += c;
            r->cor_used++;
        }
    }
    r->cor = r->cor_used ? cs / (double)r->cor_used : NAN;
    const sums_t *o = &a->open;
    r->open_cor = eval_pearson(n, o->sx, o->sy, o->sxx, o->syy, o->sxy, EVAL_MIN_STD_CM);
    r->open_mae_cm = a->frames ? a->open_abs_sum / n : NAN;
    r->open_est_mean_cm = a->frames ? o->sx / n : NAN;
    r->open_true_mean_cm = a->frames ? o->sy / n : NAN;
}

static int plot_args_ok(const uint8_t *rgb, int width, int height, int64_t t_lo, int64_t t_hi,
                        double v_hi)
{
    return rgb && width >= 2 && height >= 2 && width <= 16384 && height <= 16384 && t_hi > t_lo &&
           v_hi > 0 && isfinite(v_hi);
}

static void put(uint8_t *rgb, int width, int height, int x, int y, const uint8_t c[3])
{
    if (x < 0 || y < 0 || x >= width || y >= height)
        return;
    memcpy(rgb + 3 * ((size_t)y * (size_t)width + (size_t)x), c, 3);
}

static double x_of(int64_t t, int64_t t_lo, int64_t t_hi, int width)
{
    return (double)(t - t_lo) / (double)(t_hi - t_lo) * (width - 1);
}

static double y_of(double v, double v_hi, int height)
{
    if (v > v_hi)
        v = v_hi;
    if (v < 0)
        v = 0;
    return (1.0 - v / v_hi) * (height - 1);
}

int eval_plot_frame(uint8_t *rgb, int width, int height, int64_t t_lo, int64_t t_hi,
                    double v_hi, double grid_step, const eval_span_t *spans, size_t n_spans)
{
    if (!plot_args_ok(rgb, width, height, t_lo, t_hi, v_hi))
        return AVF_EARG;
    memset(rgb, 255, 3 * (size_t)width * (size_t)height);
    for (size_t k = 0; k < n_spans; k++) {
        int x0 = (int)ceil(x_of(spans[k].t0, t_lo, t_hi, width));
        int x1 = (int)floor(x_of(spans[k].t1, t_lo, t_hi, width));
        for (int x = x0 < 0 ? 0 : x0; x <= x1 && x < width; x++)
            for (int y = 0; y < height; y++)
                put(rgb, width, height, x, y, spans[k].rgb);
    }
    static const uint8_t grey[3] = {190, 190, 190};
    if (grid_step > 0 && v_hi / grid_step < 1000)
        for (double v = 0; v <= v_hi + 1e-12; v += grid_step) {
            int y = (int)lround(y_of(v, v_hi, height));
            for (int x = 0; x < width; x++)
                put(rgb, width, height, x, y, grey);
        }
    return AVF_OK;
}

int eval_plot_curve(uint8_t *rgb, int width, int height, int64_t t_lo, int64_t t_hi,
                    double v_hi, const int64_t *t, const double *v, size_t n,
                    const uint8_t colour[3])
{
    if (!plot_args_ok(rgb, width, height, t_lo, t_hi, v_hi))
        return AVF_EARG;
    for (size_t i = 0; i + 1 < n; i++) {
        if (!isfinite(v[i]) || !isfinite(v[i + 1]))
            continue;
        double xa = x_of(t[i], t_lo, t_hi, width), ya = y_of(v[i], v_hi, height);
        double xb = x_of(t[i + 1], t_lo, t_hi, width), yb = y_of(v[i + 1], v_hi, height);
        int steps = (int)ceil(fmax(fabs(xb - xa), fabs(yb - ya))) + 1;
        if (steps > 4 * (width + height))
            steps = 4 * (width + height);
        for (int s = 0; s <= steps; s++) {
            double u = (double)s / steps;
            int x = (int)lround(xa + u * (xb - xa)), y = (int)lround(ya + u * (yb - ya));
            put(rgb, width, height, x, y, colour);
            put(rgb, width, height, x, y + 1, colour); /* 2 px thick */
        }
    }
    if (n == 1 && isfinite(v[0]))
        put(rgb, width, height, (int)lround(x_of(t[0], t_lo, t_hi, width)),
            (int)lround(y_of(v[0], v_hi, height)), colour);
    return AVF_OK;
}
