/* Camera and depth geometry shared by the tracker and the simulated landmark detector. */
#include <math.h>
#include <string.h>

#include "fit.h"
#include "model/contour.h"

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

int fit_depth_at(const fit_depth_t *d, const fit_camera_t *colour, float u, float v, int radius,
                 float *dist_cm)
{
    if (!d || !d->mm)
        return 0;
    /* Registered: the same ray through both cameras' pinholes. */
    float du = d->cam.cx + (u - colour->cx) * d->cam.fx / colour->fx;
    float dv = d->cam.cy + (v - colour->cy) * d->cam.fy / colour->fy;
    if (!(du >= 0 && dv >= 0 && du < d->cam.width && dv < d->cam.height))
        return 0;
    int i0 = (int)du, j0 = (int)dv, n = 0;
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
    /* Insertion sort: at most 81 values. */
    for (int a = 1; a < n; a++) {
        uint16_t x = vals[a];
        int b = a - 1;
        while (b >= 0 && vals[b] > x) {
            vals[b + 1] = vals[b];
            b--;
        }
        vals[b + 1] = x;
    }
    float med = n & 1 ? vals[n / 2] : 0.5f * ((float)vals[n / 2 - 1] + vals[n / 2]);
    *dist_cm = med / 10.0f;
    return 1;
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
