/* lib/util by known answers: quaternion products and rotations of the basis (i j = k, j k = i,
 * k i = j; 90 degrees about z takes x to y), the rotation matrix, point-segment distances on both sides of a
 * segment and past either end, point-in-polygon, the moments of the random generators, and the
 * clocks: their units agree, wall time never goes back, and a sleep is wall time but not CPU. */
#include <math.h>
#include <stdint.h>
#include <time.h>

#include "check.h"
#include "util/clock.h"
#include "util/geom.h"
#include "util/quat.h"
#include "util/rng.h"

static void quat_basis_products(void)
{
    const float one[4] = {1, 0, 0, 0}, i[4] = {0, 1, 0, 0}, j[4] = {0, 0, 1, 0}, k[4] = {0, 0, 0, 1};
    const float *want[][3] = {{i, j, k}, {j, k, i}, {k, i, j}};
    float o[4];
    for (int n = 0; n < 3; n++) {
        quat_mul(want[n][0], want[n][1], o); /* a b = c */
        for (int c = 0; c < 4; c++)
            CHECK_NEAR(o[c], want[n][2][c], 1e-7);
        quat_mul(want[n][1], want[n][0], o); /* b a = -c */
        for (int c = 0; c < 4; c++)
            CHECK_NEAR(o[c], -want[n][2][c], 1e-7);
    }
    quat_mul(i, i, o); /* i^2 = -1 */
    CHECK_NEAR(o[0], -1, 1e-7);
    quat_mul(one, j, o);
    CHECK_NEAR(o[2], 1, 1e-7);
    /* a general pair, by hand: (1 2 3 4)(5 6 7 8) = (-60 12 30 24) */
    const float a[4] = {1, 2, 3, 4}, b[4] = {5, 6, 7, 8}, ab[4] = {-60, 12, 30, 24};
    quat_mul(a, b, o);
    for (int c = 0; c < 4; c++)
        CHECK_NEAR(o[c], ab[c], 1e-5);
}

static void quat_rotations(void)
{
    const float z[3] = {0, 0, 1}, x[3] = {1, 0, 0}, v[3] = {1, 2, 3};
    float q[4], o[3];
    quat_from_axis_angle(z, (float)(M_PI / 2), q);
    CHECK_NEAR(q[0], sqrt(0.5), 1e-6);
    CHECK_NEAR(q[3], sqrt(0.5), 1e-6);
    quat_rotate(q, x, o); /* x -> y */
    CHECK_NEAR(o[0], 0, 1e-6);
    CHECK_NEAR(o[1], 1, 1e-6);
    CHECK_NEAR(o[2], 0, 1e-6);
    quat_rotate(q, v, o); /* (1 2 3) -> (-2 1 3) */
    CHECK_NEAR(o[0], -2, 1e-5);
    CHECK_NEAR(o[1], 1, 1e-5);
    CHECK_NEAR(o[2], 3, 1e-5);
    /* two quarter turns about x compose to a half turn: (1 2 3) -> (1 -2 -3) */
    float qx[4], qq[4];
    quat_from_axis_angle(x, (float)(M_PI / 2), qx);
    quat_mul(qx, qx, qq);
    quat_rotate(qq, v, o);
    CHECK_NEAR(o[0], 1, 1e-5);
    CHECK_NEAR(o[1], -2, 1e-5);
    CHECK_NEAR(o[2], -3, 1e-5);
    /* halfway from identity to the quarter turn about z: 45 degrees */
    const float id[4] = {1, 0, 0, 0};
    float h[4];
    quat_nlerp(id, q, 0.5f, h);
    quat_rotate(h, x, o);
    CHECK_NEAR(o[0], sqrt(0.5), 1e-5);
    CHECK_NEAR(o[1], sqrt(0.5), 1e-5);
}

/* quat_to_matrix: the quarter turn about z by hand, R p = quat_rotate for a general unit q,
 * a non-unit q normalised, and a zero or NaN q the identity. */
static void quat_matrices(void)
{
    const float z[3] = {0, 0, 1};
    float q[4];
    double R[9];
    quat_from_axis_angle(z, (float)(M_PI / 2), q);
    quat_to_matrix(q, R);
    const double quarter[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
    for (int i = 0; i < 9; i++)
        CHECK_NEAR(R[i], quarter[i], 1e-6);
    const float g[4] = {0.5f, -0.3f, 0.7f, 0.2f}, v[3] = {1, -2, 3};
    float n = sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2] + g[3] * g[3]);
    const float u[4] = {g[0] / n, g[1] / n, g[2] / n, g[3] / n};
    float o[3];
    quat_rotate(u, v, o);
    quat_to_matrix(g, R); /* not unit: normalised first */
    for (int r = 0; r < 3; r++)
        CHECK_NEAR(R[3 * r] * v[0] + R[3 * r + 1] * v[1] + R[3 * r + 2] * v[2], o[r], 1e-5);
    const float zero[4] = {0, 0, 0, 0}, bad[4] = {NAN, 0, 0, 0};
    for (int k = 0; k < 2; k++) {
        quat_to_matrix(k ? bad : zero, R);
        for (int i = 0; i < 9; i++)
            CHECK(R[i] == (i % 4 == 0));
    }
}

static void segment_distance(void)
{
    /* segment (0,0)-(4,0) */
    CHECK_NEAR(geom_segment_distance(2, 3, 0, 0, 4, 0), 3, 1e-6);   /* above the middle */
    CHECK_NEAR(geom_segment_distance(2, -1, 0, 0, 4, 0), 1, 1e-6);  /* below */
    CHECK_NEAR(geom_segment_distance(7, 4, 0, 0, 4, 0), 5, 1e-6);   /* past the far end: 3-4-5 */
    CHECK_NEAR(geom_segment_distance(-3, -4, 0, 0, 4, 0), 5, 1e-6); /* before the start */
    CHECK_NEAR(geom_segment_distance(1, 1, 2, 2, 2, 2), sqrt(2), 1e-6); /* a point segment */
}

static void inside_polygon(void)
{
    const float sq[8] = {0, 0, 4, 0, 4, 4, 0, 4};
    CHECK(geom_inside_polygon(sq, 4, 2, 2) == 1);
    CHECK(geom_inside_polygon(sq, 4, 5, 2) == 0);
    CHECK(geom_inside_polygon(sq, 4, 2, -0.5f) == 0);
    /* a concave "U": the notch is outside */
    const float u[16] = {0, 0, 6, 0, 6, 6, 4, 6, 4, 2, 2, 2, 2, 6, 0, 6};
    CHECK(geom_inside_polygon(u, 8, 3, 4) == 0);
    CHECK(geom_inside_polygon(u, 8, 1, 4) == 1);
    CHECK(geom_inside_polygon(u, 8, 3, 1) == 1);
}

/* Points 0..10 on the x axis (vertex k at x = k, stored as vertex 10 - k so that the indices
 * are not the positions): from x = 0 the next sites are the far end 10, the middle 5, then 2
 * (the first of 2, 3, 7, 8, each 2 from its nearest site, in the candidates' order). */
static void farthest_points(void)
{
    float pts[33] = {0};
    uint32_t cand[11], sites[11];
    float dist[11];
    for (int k = 0; k <= 10; k++) {
        pts[3 * (10 - k)] = (float)k;
        cand[k] = (uint32_t)(10 - k); /* candidate k is the point at x = k */
    }
    CHECK(geom_farthest_points(pts, cand, 11, 0, 4, sites, dist) == 4);
    CHECK(sites[0] == 10 && sites[1] == 0 && sites[2] == 5 && sites[3] == 8);
    /* asking for more than there are gives every candidate once */
    CHECK(geom_farthest_points(pts, cand, 11, 3, 20, sites, dist) == 11);
    int seen[11] = {0};
    for (int k = 0; k < 11; k++)
        seen[sites[k]]++;
    for (int k = 0; k < 11; k++)
        CHECK(seen[k] == 1);
    CHECK(sites[0] == 7); /* candidate 3: x = 3, vertex 7 */
    CHECK(geom_farthest_points(pts, cand, 11, 11, 4, sites, dist) == 0); /* first out of range */
    CHECK(geom_farthest_points(pts, cand, 0, 0, 4, sites, dist) == 0);
}

/* Moments over 200000 draws: uniform mean 1/2, variance 1/12; normal mean 0, variance 1 (the
 * standard errors are ~0.0006 and ~0.003); a seed repeats its sequence. */
static void rng_moments(void)
{
    rng_t r, r2;
    rng_seed(&r, 12345);
    const int N = 200000;
    double s = 0, ss = 0, ns = 0, nss = 0, n4 = 0, lo = 1, hi = 0;
    for (int i = 0; i < N; i++) {
        double u = rng_uniform(&r), g = rng_normal(&r);
        s += u, ss += u * u;
        lo = fmin(lo, u), hi = fmax(hi, u);
        ns += g, nss += g * g, n4 += g * g * g * g;
    }
    CHECK(lo >= 0 && hi < 1);
    CHECK_NEAR(s / N, 0.5, 0.003);
    CHECK_NEAR(ss / N - (s / N) * (s / N), 1.0 / 12, 0.002);
    CHECK_NEAR(ns / N, 0, 0.01);
    CHECK_NEAR(nss / N, 1, 0.015);
    CHECK_NEAR(n4 / N, 3, 0.1); /* normal kurtosis */
    double x = rng_range(&r, -2, 6);
    CHECK(x >= -2 && x < 6);
    rng_seed(&r, 7);
    rng_seed(&r2, 7);
    for (int i = 0; i < 100; i++)
        CHECK(rng_u64(&r) == rng_u64(&r2));
}

static void clock_units(void)
{
    /* Each unit read between two readings in seconds lies between them (1 us of slack for
     * the integer units' truncation). */
    for (int i = 0; i < 1000; i++) {
        double s0 = avf_wall_s();
        double ms = avf_wall_ms();
        int64_t us = avf_wall_us(), ns = avf_wall_ns();
        double s1 = avf_wall_s();
        CHECK(s1 >= s0);
        CHECK(ms / 1e3 >= s0 - 1e-6 && ms / 1e3 <= s1 + 1e-6);
        CHECK((double)us / 1e6 >= s0 - 1e-6 && (double)us / 1e6 <= s1 + 1e-6);
        CHECK((double)ns / 1e9 >= s0 - 1e-6 && (double)ns / 1e9 <= s1 + 1e-6);
    }
    /* 30 ms asleep: the wall clock moves by at least that, the CPU clocks barely (a CPU clock
     * that read wall time would move by 30 ms too). */
    double w0 = avf_wall_s(), c0 = avf_cpu_s(), t0 = avf_thread_cpu_s();
    struct timespec nap = {0, 30000000};
    nanosleep(&nap, NULL);
    CHECK(avf_wall_s() - w0 >= 0.029);
    CHECK(avf_cpu_s() - c0 < 0.015);
    CHECK(avf_thread_cpu_s() - t0 < 0.015);
    /* Spinning: this thread's CPU time grows, and the process's by at least as much. */
    c0 = avf_cpu_s(), t0 = avf_thread_cpu_s(), w0 = avf_wall_s();
    volatile double sink = 0;
    while (avf_thread_cpu_s() - t0 < 0.02 && avf_wall_s() - w0 < 10)
        for (int i = 0; i < 10000; i++)
            sink += i;
    double dt = avf_thread_cpu_s() - t0;
    CHECK(dt >= 0.02);
    CHECK(avf_cpu_s() - c0 >= dt - 1e-3);
    CHECK(avf_wall_s() - w0 >= dt - 1e-3); /* one thread cannot use more CPU than wall time */
}

int main(void)
{
    RUN(quat_basis_products);
    RUN(quat_rotations);
    RUN(quat_matrices);
    RUN(segment_distance);
    RUN(inside_polygon);
    RUN(farthest_points);
    RUN(rng_moments);
    RUN(clock_units);
    CHECK_EXIT();
}
