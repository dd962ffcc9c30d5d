#include "geom.h"

#include <math.h>
#include <stddef.h>

int geom_inside_polygon(const float *poly, int n, float x, float y)
{
    int in = 0;
    for (int i = 0, j = n - 1; i < n; j = i++) {
        float xi = poly[2 * i], yi = poly[2 * i + 1], xj = poly[2 * j], yj = poly[2 * j + 1];
        if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi)
            in = !in;
    }
    return in;
}

float geom_segment_distance(float px, float py, float ax, float ay, float bx, float by)
{
    float dx = bx - ax, dy = by - ay, l2 = dx * dx + dy * dy;
    float t = l2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / l2 : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    float ex = ax + t * dx - px, ey = ay + t * dy - py;
    return sqrtf(ex * ex + ey * ey);
}

uint32_t geom_farthest_points(const float *pts, const uint32_t *cand, uint32_t nc,
                              uint32_t first, uint32_t n, uint32_t *sites, float *dist)
{
    if (first >= nc)
        return 0;
    for (uint32_t i = 0; i < nc; i++)
        dist[i] = 1e30f;
    uint32_t k = 0, best = first;
    while (k < n && k < nc) {
        sites[k++] = cand[best];
        const float *q = pts + 3 * (size_t)cand[best];
        float far = -1;
        for (uint32_t i = 0; i < nc; i++) {
            const float *p = pts + 3 * (size_t)cand[i];
            float d = (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                      (p[2] - q[2]) * (p[2] - q[2]);
            if (d < dist[i])
                dist[i] = d;
            if (dist[i] > far)
                far = dist[i], best = i;
        }
    }
    return k;
}
