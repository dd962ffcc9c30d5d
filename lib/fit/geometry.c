/* Camera and depth geometry shared by the tracker and the simulated landmark detector, and
 * the tracker's per-frame cache of depth medians. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fit.h"
#include "model/contour.h"
#include "track_int.h"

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

/* The k-th smallest of a[0..n) (0-based, k < n), a reordered so that a[0..k) <= a[k]
 * (Wirth's selection: O(n) on average where the insertion sort it replaces was O(n^2) on the
 * 25 readings of a radius-2 window; the median it gives is the same number). */
static uint16_t select_kth(uint16_t *a, int n, int k)
{
    int l = 0, m = n - 1;
    while (l < m) {
        uint16_t x = a[k];
        int i = l, j = m;
        do {
            while (a[i] < x)
                i++;
            while (x < a[j])
                j--;
            if (i <= j) {
                uint16_t s = a[i];
                a[i] = a[j], a[j] = s;
                i++, j--;
            }
        } while (i <= j);
        if (j < k)
            l = i;
        if (k < i)
            m = j;
    }
    return a[k];
}

/* The median (cm) of the non-zero readings in the (2 radius + 1)^2 window around depth pixel
 * (i0, j0); 0 when there are none. */
static int window_median(const fit_depth_t *d, int i0, int j0, int radius, float *dist_cm)
{
    int n = 0;
    uint16_t vals[81];
    if (radius > 4)
        radius = 4;
    for (int j = j0 - radius; j <= j0 + radius; j++) {
        if (j < 0 || j >= d->cam.height)
            continue;
        const uint16_t *row = d->mm + (size_t)j * d->cam.width;
        for (int i = i0 - radius; i <= i0 + radius; i++)
            if (i >= 0 && i < d->cam.width && row[i])
                vals[n++] = row[i];
    }
    if (!n)
        return 0;
    uint16_t hi = select_kth(vals, n, n / 2);
    float med = hi;
    if (!(n & 1)) {
        /* the lower middle value: the largest of those select_kth left below */
        uint16_t lo = vals[0];
        for (int i = 1; i < n / 2; i++)
            lo = vals[i] > lo ? vals[i] : lo;
        med = 0.5f * ((float)lo + hi);
    }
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
