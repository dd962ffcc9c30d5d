/* Camera and depth geometry shared by the tracker and the simulated landmark detector, and
 * the tracker's per-frame cache of depth medians. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fit.h"
#include "model/contour.h"
#include "track_int.h"
#ifdef __SSE2__
#include <emmintrin.h>
#endif

double fit_quat_angle_deg(const float a[4], const float b[4])
{
    double d = fabs((double)a[0] * b[0] + (double)a[1] * b[1] + (double)a[2] * b[2] +
                    (double)a[3] * b[3]);
    if (d > 1)
        d = 1;
    return 2 * acos(d) * 180 / M_PI;
}

int fit_project(const fit_camera_t *c, const float p[3], float uv[2])
{
    if (!(p[2] < -1e-3f))
        return 0;
    float w = -p[2];
    uv[0] = c->cx + c->fx * p[0] / w;
    uv[1] = c->cy - c->fy * p[1] / w;
    return 1;
}

void fit_backproject(const fit_camera_t *c, float u, float v, float dist_cm, float p[3])
{
    p[0] = (u - c->cx) * dist_cm / c->fx;
    p[1] = -(v - c->cy) * dist_cm / c->fy;
    p[2] = -dist_cm;
}

/* The depth pixel (i0, j0) under colour pixel position (u, v); 0 when it lies outside the
 * depth image. Registered: the same ray through both cameras' pinholes. */
static int depth_pixel(const fit_depth_t *d, const fit_camera_t *colour, float u, float v,
                       int *i0, int *j0)
{
    float du = d->cam.cx + (u - colour->cx) * d->cam.fx / colour->fx;
    float dv = d->cam.cy + (v - colour->cy) * d->cam.fy / colour->fy;
    if (!(du >= 0 && dv >= 0 && du < d->cam.width && dv < d->cam.height))
        return 0;
    *i0 = (int)du, *j0 = (int)dv;
    return 1;
}

/* The two middle values of a[0..n) (n <= 88, a padded with 0xffff to a multiple of 8):
 * *lo the (n - 1) / 2-th smallest, *hi the n / 2-th (0-based; equal for odd n). By rank
 * counting: a[i] is the k-th smallest when at most k values are below it and more than k are
 * at or below it. Without branches on the data (with SSE2, eight comparisons at a time),
 * where a selection or a sort mispredicts about every other comparison on noisy depth; the
 * same numbers. */
static void middle_pair(const uint16_t *a, int n, uint16_t *lo, uint16_t *hi)
{
    int klo = (n - 1) / 2, khi = n / 2, found = 0;
#ifdef __SSE2__
    /* unsigned 16-bit order as signed order: flip the sign bit */
    const __m128i flip = _mm_set1_epi16((short)0x8000);
    __m128i v[11];
    int nv = (n + 7) / 8, pad = 8 * nv - n;
    for (int q = 0; q < nv; q++)
        v[q] = _mm_xor_si128(_mm_loadu_si128((const __m128i *)(a + 8 * q)), flip);
#endif
    for (int i = 0; i < n && found != 3; i++) {
        int nlt = 0, nle = 0;
#ifdef __SSE2__
        __m128i x = _mm_set1_epi16((short)(a[i] ^ 0x8000)), lt = _mm_setzero_si128(),
                gt = _mm_setzero_si128();
        for (int q = 0; q < nv; q++) {
            lt = _mm_sub_epi16(lt, _mm_cmplt_epi16(v[q], x));
            gt = _mm_sub_epi16(gt, _mm_cmpgt_epi16(v[q], x));
        }
        /* horizontal sums of the eight lane counts */
        lt = _mm_add_epi16(lt, _mm_srli_si128(lt, 8));
        gt = _mm_add_epi16(gt, _mm_srli_si128(gt, 8));
        lt = _mm_add_epi16(lt, _mm_srli_si128(lt, 4));
        gt = _mm_add_epi16(gt, _mm_srli_si128(gt, 4));
        lt = _mm_add_epi16(lt, _mm_srli_si128(lt, 2));
        gt = _mm_add_epi16(gt, _mm_srli_si128(gt, 2));
        int ngt = _mm_cvtsi128_si32(gt) & 0xffff;
        if (a[i] != 0xffff)
            ngt -= pad; /* the padding is above everything but 0xffff */
        nlt = _mm_cvtsi128_si32(lt) & 0xffff, nle = n - ngt;
#else
        for (int j = 0; j < n; j++)
            nlt += a[j] < a[i], nle += a[j] <= a[i];
#endif
        if (nlt <= klo && klo < nle)
            *lo = a[i], found |= 1;
        if (nlt <= khi && khi < nle)
            *hi = a[i], found |= 2;
    }
}

/* The median (cm) of the non-zero readings in the (2 radius + 1)^2 window around depth pixel
 * (i0, j0); 0 when there are none. */
static int window_median(const fit_depth_t *d, int i0, int j0, int radius, float *dist_cm)
{
    if (radius <= 0) { /* the one reading (Eq. 2's nearest-point search asks ~4000 a frame) */
        uint16_t v = d->mm[(size_t)j0 * d->cam.width + i0];
        if (!v)
            return 0;
        *dist_cm = (float)v / 10.0f;
        return 1;
    }
    int n = 0;
    uint16_t vals[88];
    if (radius > 4)
        radius = 4;
    for (int j = j0 - radius; j <= j0 + radius; j++) {
        if (j < 0 || j >= d->cam.height)
            continue;
        const uint16_t *row = d->mm + (size_t)j * d->cam.width;
        int i1 = i0 - radius < 0 ? 0 : i0 - radius,
            i2 = i0 + radius >= d->cam.width ? d->cam.width - 1 : i0 + radius;
        for (int i = i1; i <= i2; i++) /* no branch on the holes */
            vals[n] = row[i], n += row[i] != 0;
    }
    if (!n)
        return 0;
    for (int i = n; i < ((n + 7) & ~7); i++)
        vals[i] = 0xffff;
    uint16_t lo = 0, hi = 0;
    middle_pair(vals, n, &lo, &hi);
    float med = n & 1 ? hi : 0.5f * ((float)lo + hi);
    *dist_cm = med / 10.0f;
    return 1;
}

int fit_depth_at(const fit_depth_t *d, const fit_camera_t *colour, float u, float v, int radius,
                 float *dist_cm)
{
    int i0, j0;
    if (!d || !d->mm || !depth_pixel(d, colour, u, v, &i0, &j0))
        return 0;
    return window_median(d, i0, j0, radius, dist_cm);
}

int ft_depth_at1(fit_tracker_t *t, const fit_depth_t *d, const fit_camera_t *colour, float u,
                 float v, float *dist_cm)
{
    int i0, j0;
    if (!d || !d->mm || !depth_pixel(d, colour, u, v, &i0, &j0))
        return 0;
    size_t np = (size_t)d->cam.width * (size_t)d->cam.height;
    if (np > t->n_dmed) {
        free(t->dmed);
        t->dmed = calloc(np, sizeof *t->dmed);
        t->n_dmed = t->dmed ? np : 0;
        if (!t->dmed) /* no cache: the same median, computed each time */
            return window_median(d, i0, j0, 1, dist_cm);
    }
    ft_depth_cell_t *e = &t->dmed[(size_t)j0 * (size_t)d->cam.width + (size_t)i0];
    if (e->stamp != t->dgen) {
        e->stamp = t->dgen;
        if (!window_median(d, i0, j0, 1, &e->cm))
            e->cm = 0; /* no reading (a reading's median is at least 0.1 cm) */
    }
    *dist_cm = e->cm;
    return e->cm > 0;
}

void fit_jaw_choose(const fit_camera_t *c, const float *lm_cam, const float *contour_cam,
                    uint32_t n_right, uint32_t n_left, uint8_t use[17])
{
    memset(use, 0, 17);
    float nose[2];
    if (!fit_project(c, lm_cam + 3 * 27, nose))
        return;
    for (int i = 0; i < 17; i++) {
        int k = ml_contour_substitute(i, n_right, n_left);
        if (k < 0)
            continue;
        const float *sub = contour_cam + 3 * k;
        float a[2], b[2];
        if (!fit_project(c, lm_cam + 3 * i, a) || !fit_project(c, sub, b))
            continue;
        use[i] = fabsf(b[0] - nose[0]) > fabsf(a[0] - nose[0]);
    }
}
