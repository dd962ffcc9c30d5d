/* MediaPipe's custom operators (cnn_ops.h). */
#include "cnn/cnn_ops.h"

#include <math.h>
#include <string.h>

#include "cnn/cnn.h"
#include "cnn/flexbuf.h"
#include "util/err.h"

/* ---- options -------------------------------------------------------------------------------- */

enum { K_INT, K_FLOAT, K_INTS };

typedef struct {
    const char *key;
    int kind;
    int64_t lo, hi;   /* range of an int, or of each of the ints */
    void *dst;        /* int *, float * or cnn_l2t_t * (subset) */
    int seen;
} opt_key_t;

/* The FlexBuffers map of op's options against keys[]: each key known, of its kind and range,
 * given once; every key required. An empty options buffer is an empty map. */
static int read_map(const char *op, const uint8_t *opt, size_t len, opt_key_t *keys, int nk,
                    char *err, size_t errsz)
{
    fxb_ref_t root;
    int64_t n = 0;
    if (opt && len) {
        if (fxb_root(opt, len, &root) || root.type != FXB_MAP || (n = fxb_size(&root)) < 0)
            return err_fail(err, errsz, CNN_EUNSUPPORTED,
                            "%s: its custom options are not a FlexBuffers map", op);
    }
    for (int64_t i = 0; i < n; i++) {
        const char *key;
        fxb_ref_t v;
        if (fxb_key(&root, i, &key) || fxb_elem(&root, i, &v))
            return err_fail(err, errsz, CNN_EUNSUPPORTED, "%s: custom option %lld is malformed",
                            op, (long long)i);
        opt_key_t *k = NULL;
        for (int j = 0; j < nk; j++)
            if (!strcmp(keys[j].key, key))
                k = &keys[j];
        if (!k)
            return err_fail(err, errsz, CNN_EUNSUPPORTED, "%s: unknown custom option '%.40s'", op,
                            key);
        if (k->seen++)
            return err_fail(err, errsz, CNN_EUNSUPPORTED, "%s: custom option '%s' given twice",
                            op, k->key);
        int64_t iv;
        double dv;
        if (k->kind == K_INT) {
            if (fxb_int(&v, &iv) || iv < k->lo || iv > k->hi)
                return err_fail(err, errsz, CNN_EUNSUPPORTED,
                                "%s: custom option '%s' is not an integer in [%lld, %lld]", op,
                                k->key, (long long)k->lo, (long long)k->hi);
            *(int *)k->dst = (int)iv;
        } else if (k->kind == K_FLOAT) {
            if (fxb_float(&v, &dv) || !isfinite(dv) || fabs(dv) > 1e6)
                return err_fail(err, errsz, CNN_EUNSUPPORTED,
                                "%s: custom option '%s' is not a finite number", op, k->key);
            *(float *)k->dst = (float)dv;
        } else {
            cnn_l2t_t *o = k->dst;
            int64_t m = fxb_size(&v);
            if (m < 1 || m > CNN_L2T_MAX_SUBSET || v.type == FXB_MAP)
                return err_fail(err, errsz, CNN_EUNSUPPORTED,
                                "%s: custom option '%s' is not a vector of 1 to %d integers", op,
                                k->key, CNN_L2T_MAX_SUBSET);
            for (int64_t e = 0; e < m; e++) {
                fxb_ref_t ev;
                if (fxb_elem(&v, e, &ev) || fxb_int(&ev, &iv) || iv < k->lo || iv > k->hi)
                    return err_fail(err, errsz, CNN_EUNSUPPORTED,
                                    "%s: element %lld of custom option '%s' is not an integer in "
                                    "[%lld, %lld]", op, (long long)e, k->key, (long long)k->lo,
                                    (long long)k->hi);
                o->subset[e] = (int32_t)iv;
            }
            o->n_subset = (int)m;
        }
    }
    for (int j = 0; j < nk; j++)
        if (!keys[j].seen)
            return err_fail(err, errsz, CNN_EUNSUPPORTED, "%s: custom option '%s' is missing", op,
                            keys[j].key);
    return CNN_OK;
}

int cnn_l2t_options(const uint8_t *opt, size_t len, cnn_l2t_t *o, char *err, size_t errsz)
{
    memset(o, 0, sizeof *o);
    opt_key_t keys[] = {
        {"subset_idxs", K_INTS, 0, 1 << 20, o, 0},
        {"left_rotation_idx", K_INT, 0, 1 << 20, &o->left, 0},
        {"right_rotation_idx", K_INT, 0, 1 << 20, &o->right, 0},
        {"target_rotation_radians", K_FLOAT, 0, 0, &o->target_rotation, 0},
        {"output_height", K_INT, 1, CNN_OP_MAX_SIDE, &o->out_h, 0},
        {"output_width", K_INT, 1, CNN_OP_MAX_SIDE, &o->out_w, 0},
        {"scale_x", K_FLOAT, 0, 0, &o->scale_x, 0},
        {"scale_y", K_FLOAT, 0, 0, &o->scale_y, 0},
    };
    int rc = read_map("Landmarks2TransformMatrix", opt, len, keys, 8, err, errsz);
    if (!rc && (!(o->scale_x > 0) || !(o->scale_y > 0)))
        rc = err_fail(err, errsz, CNN_EUNSUPPORTED,
                      "Landmarks2TransformMatrix: scale_x and scale_y must be positive");
    return rc;
}

int cnn_l2t_max_index(const cnn_l2t_t *o)
{
    int mx = o->left > o->right ? o->left : o->right;
    for (int i = 0; i < o->n_subset; i++)
        mx = o->subset[i] > mx ? o->subset[i] : mx;
    return mx;
}

int cnn_ttb_options(const uint8_t *opt, size_t len, int *out_h, int *out_w, char *err,
                    size_t errsz)
{
    opt_key_t keys[] = {
        {"output_height", K_INT, 1, CNN_OP_MAX_SIDE, out_h, 0},
        {"output_width", K_INT, 1, CNN_OP_MAX_SIDE, out_w, 0},
    };
    return read_map("TransformTensorBilinear", opt, len, keys, 2, err, errsz);
}

int cnn_tl_options(const uint8_t *opt, size_t len, char *err, size_t errsz)
{
    return read_map("TransformLandmarks", opt, len, NULL, 0, err, errsz);
}

/* ---- kernels -------------------------------------------------------------------------------- */

void cnn_l2t(const cnn_l2t_t *o, const float *lm, float m[16])
{
    const float *l = lm + 3 * (size_t)o->left, *r = lm + 3 * (size_t)o->right;
    double rot = o->target_rotation - atan2((double)r[1] - l[1], (double)r[0] - l[0]);
    double c = cos(rot), s = sin(rot);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int i = 0; i < o->n_subset; i++) {
        const float *p = lm + 3 * (size_t)o->subset[i];
        double x = c * p[0] - s * p[1], y = s * p[0] + c * p[1]; /* rotated by rot */
        x0 = x < x0 ? x : x0;
        x1 = x > x1 ? x : x1;
        y0 = y < y0 ? y : y0;
        y1 = y > y1 ? y : y1;
    }
    double mx = (x0 + x1) / 2, my = (y0 + y1) / 2;
    double cx = c * mx + s * my, cy = -s * mx + c * my; /* the centre rotated back by -rot */
    /* rot(-rot) . scale(kx, ky): columns (c kx, -s kx) and (s ky, c ky) */
    double kx = o->scale_x * (x1 - x0) / o->out_w, ky = o->scale_y * (y1 - y0) / o->out_h;
    double a = c * kx, b = s * ky, d = -s * kx, e = c * ky;
    double hx = -o->out_w / 2.0, hy = -o->out_h / 2.0;
    memset(m, 0, 16 * sizeof *m);
    m[0] = (float)a;
    m[1] = (float)b;
    m[3] = (float)(cx + a * hx + b * hy);
    m[4] = (float)d;
    m[5] = (float)e;
    m[7] = (float)(cy + d * hx + e * hy);
    m[10] = 1;
    m[15] = 1;
}

void cnn_ttb(const float *in, int h, int w, int c, const float m[16], float *out, int oh, int ow)
{
    /* sample at T (x + 0.5, y + 0.5) - 0.5 */
    double tx = m[3] + 0.5 * m[0] + 0.5 * m[1] - 0.5, ty = m[7] + 0.5 * m[4] + 0.5 * m[5] - 0.5;
    for (int y = 0; y < oh; y++)
        for (int x = 0; x < ow; x++) {
            float *o = out + ((size_t)y * (size_t)ow + (size_t)x) * (size_t)c;
            double sx = m[0] * (double)x + m[1] * (double)y + tx;
            double sy = m[4] * (double)x + m[5] * (double)y + ty;
            if (!(sx >= 0 && sx <= w - 1 && sy >= 0 && sy <= h - 1)) { /* NaN too */
                memset(o, 0, (size_t)c * sizeof *o);
                continue;
            }
            int x0 = (int)floor(sx), y0 = (int)floor(sy);
            float fx = (float)(sx - x0), fy = (float)(sy - y0);
            int hasx = x0 + 1 < w, hasy = y0 + 1 < h;
            const float *p00 = in + ((size_t)y0 * (size_t)w + (size_t)x0) * (size_t)c;
            const float *p01 = p00 + (size_t)c, *p10 = p00 + (size_t)w * (size_t)c;
            const float *p11 = p10 + (size_t)c;
            for (int k = 0; k < c; k++) {
                float q00 = p00[k], q01 = hasx ? p01[k] : 0;
                float q10 = hasy ? p10[k] : 0, q11 = hasx && hasy ? p11[k] : 0;
                float top = (1 - fx) * q00 + fx * q01, bottom = (1 - fx) * q10 + fx * q11;
                o[k] = fy * bottom + (1 - fy) * top;
            }
        }
}

void cnn_tl(const float *in, int n, int d, const float m[16], float *out)
{
    for (int i = 0; i < n; i++) {
        const float *p = in + (size_t)i * (size_t)d;
        float *q = out + (size_t)i * (size_t)d;
        float x = p[0], y = p[1];
        q[0] = m[0] * x + m[1] * y + m[3];
        q[1] = m[4] * x + m[5] * y + m[7];
        for (int k = 2; k < d; k++)
            q[k] = p[k];
    }
}
