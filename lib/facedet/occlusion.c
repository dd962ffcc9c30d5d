/* Mouth occlusion from colour alone: the online lip-ring appearance model of occlusion.h. */
#include "facedet/occlusion.h"

#include <math.h>
#include <string.h>

/* MediaPipe's lip contours, corner 61 (the subject's right) to corner 291 along the upper lip,
 * then back along the lower one; outer[j] pairs with inner[j]. */
static const int outer_lip[OCCL_N_SAMPLES] = {61,  185, 40,  39,  37,  0,   267, 269, 270, 409,
                                              291, 375, 321, 405, 314, 17,  84,  181, 91,  146};
static const int inner_lip[OCCL_N_SAMPLES] = {78,  191, 80,  81,  82,  13,  312, 311, 310, 415,
                                              308, 324, 318, 402, 317, 14,  87,  178, 88,  95};

void occl_default_params(occl_params_t *p)
{
    p->init_frames = 20;
    p->alpha = 0.01f;
    p->z_on = 3.0f;
    p->z_off = 4.5f;
    p->floor_chroma = 0.01f;
    p->floor_bright = 0.1f;
    p->near_frac = 0.35f;
    p->relearn_frames = 60;
}

void occl_init(occl_t *o, const occl_params_t *p)
{
    memset(o, 0, sizeof *o);
    if (p)
        o->p = *p;
    else
        occl_default_params(&o->p);
}

/* Mean RGB of the (2r+1)^2 box at (x, y); 0 when it is not inside the image. */
static int box_mean(const uint8_t *rgb, int width, int height, float x, float y, int r,
                    double out[3])
{
    int cx = (int)floorf(x), cy = (int)floorf(y);
    if (cx - r < 0 || cy - r < 0 || cx + r >= width || cy + r >= height)
        return 0;
    unsigned s[3] = {0, 0, 0};
    for (int v = cy - r; v <= cy + r; v++) {
        const uint8_t *row = rgb + ((size_t)v * (size_t)width + (size_t)(cx - r)) * 3;
        for (int u = 0; u <= 2 * r; u++)
            s[0] += row[3 * u], s[1] += row[3 * u + 1], s[2] += row[3 * u + 2];
    }
    double n = (double)((2 * r + 1) * (2 * r + 1));
    for (int k = 0; k < 3; k++)
        out[k] = s[k] / n;
    return 1;
}

/* The lip-to-skin contrast log(C_lip / C_skin) per channel -> 2 chromaticities (the log ratio
 * minus its mean over R, G, B) and the brightness (the mean). */
static void contrast(const double c[3], const double ref[3], float f[3])
{
    double a[3];
    for (int k = 0; k < 3; k++)
        a[k] = log((c[k] + 4.0) / (ref[k] + 4.0)); /* +4: dark pixels and codec noise */
    double m = (a[0] + a[1] + a[2]) / 3;
    f[0] = (float)(a[0] - m);
    f[1] = (float)(a[1] - m);
    f[2] = (float)m;
}

static float mouth_width(const float pts[][3])
{
    return hypotf(pts[291][0] - pts[61][0], pts[291][1] - pts[61][1]);
}

int occl_features(const uint8_t *rgb, int width, int height, const float pts[][3],
                  float feat[OCCL_N_SAMPLES][OCCL_N_FEAT])
{
    if (!rgb || width <= 0 || height <= 0 || !pts || !feat)
        return OCCL_EARG;
    float W = mouth_width(pts);
    if (!(W >= 6))
        return OCCL_EARG;
    int r = (int)lrintf(0.04f * W);
    r = r < 1 ? 1 : r > 6 ? 6 : r;
    float mx = 0, my = 0;
    for (int j = 0; j < OCCL_N_SAMPLES; j++)
        mx += pts[outer_lip[j]][0] / OCCL_N_SAMPLES, my += pts[outer_lip[j]][1] / OCCL_N_SAMPLES;
    for (int j = 0; j < OCCL_N_SAMPLES; j++) {
        const float *o = pts[outer_lip[j]], *in = pts[inner_lip[j]];
        float lx = o[0] + (in[0] - o[0]) / 3, ly = o[1] + (in[1] - o[1]) / 3;
        float dx = o[0] - mx, dy = o[1] - my, d = hypotf(dx, dy);
        if (!(d > 0))
            return OCCL_EARG;
        float sx = o[0] + 0.15f * W * dx / d, sy = o[1] + 0.15f * W * dy / d;
        double cl[3], cs[3];
        if (!box_mean(rgb, width, height, lx, ly, r, cl) ||
            !box_mean(rgb, width, height, sx, sy, r, cs))
            return OCCL_EARG;
        contrast(cl, cs, feat[j]);
    }
    return OCCL_OK;
}

/* The z of one sample's features against the model: the larger of their RMS z (a change of
 * colour or of the contrast's direction) and the one-sided z of the loss of contrast along the
 * learned mean's direction (the contrast collapsing to 0, as under an occluder of the skin's
 * own colour), both in the units of the (floored) standard deviations. */
static float sample_z(const occl_t *o, int j, const float f[OCCL_N_FEAT])
{
    double dd = 0, dm = 0, mm = 0;
    for (int k = 0; k < OCCL_N_FEAT; k++) {
        double fl = k == 2 ? o->p.floor_bright : o->p.floor_chroma;
        double sd = sqrt(o->m2[j][k] / o->n_learned + fl * fl);
        double d = (f[k] - o->mean[j][k]) / sd, m = o->mean[j][k] / sd;
        dd += d * d, dm += d * m, mm += m * m;
    }
    double rms = sqrt(dd / OCCL_N_FEAT), loss = mm > 0 ? -dm / sqrt(mm) : 0;
    return (float)(loss > rms ? loss : rms);
}

static void learn(occl_t *o, float feat[OCCL_N_SAMPLES][OCCL_N_FEAT])
{
    if (o->n_learned < o->p.init_frames) {
        /* Welford: the exact mean and variance of the first frames. */
        o->n_learned++;
        for (int j = 0; j < OCCL_N_SAMPLES; j++)
            for (int k = 0; k < OCCL_N_FEAT; k++) {
                double d = feat[j][k] - o->mean[j][k];
                o->mean[j][k] += d / o->n_learned;
                o->m2[j][k] += d * (feat[j][k] - o->mean[j][k]);
            }
        return;
    }
    /* Then an exponential forgetting of the same statistics (m2 / n stays the variance). */
    double a = o->p.alpha;
    for (int j = 0; j < OCCL_N_SAMPLES; j++)
        for (int k = 0; k < OCCL_N_FEAT; k++) {
            double d = feat[j][k] - o->mean[j][k];
            double var = o->m2[j][k] / o->n_learned;
            o->mean[j][k] += a * d;
            var = (1 - a) * (var + a * d * d);
            o->m2[j][k] = var * o->n_learned;
        }
}

int occl_frame(occl_t *o, const uint8_t *rgb, int width, int height, const float pts[][3],
               float factor[FACEDET_N_MESH], occl_result_t *res)
{
    occl_result_t dummy;
    if (!res)
        res = &dummy;
    memset(res, 0, sizeof *res);
    if (!o || !factor)
        return OCCL_EARG;
    for (int i = 0; i < FACEDET_N_MESH; i++)
        factor[i] = 1;
    float feat[OCCL_N_SAMPLES][OCCL_N_FEAT];
    int rc = occl_features(rgb, width, height, pts, feat);
    if (rc)
        return rc;
    if (o->n_learned < o->p.init_frames) {
        learn(o, feat);
        return OCCL_OK;
    }
    float z[OCCL_N_SAMPLES], zs[OCCL_N_SAMPLES];
    for (int j = 0; j < OCCL_N_SAMPLES; j++)
        z[j] = sample_z(o, j, feat[j]);
    int n_off = 0;
    double total = 0;
    for (int j = 0; j < OCCL_N_SAMPLES; j++) {
        float s = 0;
        for (int d = -2; d <= 2; d++)
            s += z[(j + d + OCCL_N_SAMPLES) % OCCL_N_SAMPLES];
        s /= 5;
        zs[j] = o->have_smooth ? 0.5f * (o->z_smooth[j] + s) : s;
        o->z_smooth[j] = zs[j];
        res->z[j] = zs[j];
        total += zs[j];
        n_off += zs[j] > o->p.z_off;
    }
    o->have_smooth = 1;
    res->scored = 1;
    res->score = (float)(total / OCCL_N_SAMPLES);
    res->occluded_fraction = (float)n_off / OCCL_N_SAMPLES;
    float fj[OCCL_N_SAMPLES];
    int all_off = 2 * n_off > OCCL_N_SAMPLES;
    for (int j = 0; j < OCCL_N_SAMPLES; j++) {
        float f = (o->p.z_off - zs[j]) / (o->p.z_off - o->p.z_on);
        fj[j] = all_off ? 0 : f < 0 ? 0 : f > 1 ? 1 : f;
    }
    float W = mouth_width(pts), near2 = o->p.near_frac * W * o->p.near_frac * W;
    for (int i = 0; i < FACEDET_N_MESH; i++) {
        float best = 1e30f;
        int bj = 0;
        for (int j = 0; j < OCCL_N_SAMPLES; j++) {
            float dx = pts[i][0] - pts[outer_lip[j]][0], dy = pts[i][1] - pts[outer_lip[j]][1];
            float d2 = dx * dx + dy * dy;
            if (d2 < best)
                best = d2, bj = j;
        }
        if (best <= near2) /* the inner lips too: within 0.35 W of the outer contour */
            factor[i] = fj[bj];
    }
    if (res->score <= o->p.z_on && !n_off)
        learn(o, feat);
    /* A model learned on an occluder (the session began with the mouth covered): the ring
     * stays "occluded" while showing a far stronger contrast than the model's, which an
     * occluder does not make (it removes contrast). After relearn_frames such frames in a row
     * the model starts again. */
    double e_now = 0, e_model = 0;
    for (int j = 0; j < OCCL_N_SAMPLES; j++) {
        double a = 0, b = 0;
        for (int k = 0; k < OCCL_N_FEAT; k++) {
            double fl = k == 2 ? o->p.floor_bright : o->p.floor_chroma;
            double var = o->m2[j][k] / o->n_learned + fl * fl;
            a += feat[j][k] * feat[j][k] / var, b += o->mean[j][k] * o->mean[j][k] / var;
        }
        e_now += sqrt(a) / OCCL_N_SAMPLES, e_model += sqrt(b) / OCCL_N_SAMPLES;
    }
    o->n_stronger = all_off && e_now > 2 * e_model + 3 ? o->n_stronger + 1 : 0;
    if (o->p.relearn_frames > 0 && o->n_stronger >= o->p.relearn_frames) {
        occl_params_t p = o->p;
        occl_init(o, &p);
        res->relearned = 1;
    }
    return OCCL_OK;
}
