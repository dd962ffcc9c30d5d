/* Known-answer tests for small geometry helpers whose existing tests used configurations that
 * hide a sign or an axis: lib/correspond's closest point on a triangle on a triangle whose
 * edges are not orthogonal (a01 != 0 in the 2x2 normal equations), and lib/fit's pinhole
 * back-projection with fx != fy and a principal point off the centre. Expected values worked
 * out by hand in the comments. */
#include <math.h>

#include "check.h"
#include "correspond/correspond.h"
#include "fit/fit.h"

static void test_closest_on_oblique_triangle(void)
{
    /* a = 0, b = (4,0,0), c = (1,3,0): p = (2,1,5) projects to (2,1,0) = a + s (b - a) + t (c - a)
     * with 2 = 4 s + t, 1 = 3 t -> t = 1/3, s = 5/12; barycentrics (1 - s - t, s, t) =
     * (1/4, 5/12, 1/3), squared distance 5^2 = 25. */
    const float a[3] = {0, 0, 0}, b[3] = {4, 0, 0}, c[3] = {1, 3, 0}, p[3] = {2, 1, 5};
    float bary[3];
    CHECK_NEAR(corr_closest_on_triangle(p, a, b, c, bary), 25, 1e-4);
    CHECK_NEAR(bary[0], 0.25, 1e-6);
    CHECK_NEAR(bary[1], 5.0 / 12, 1e-6);
    CHECK_NEAR(bary[2], 1.0 / 3, 1e-6);
    /* Tilted out of the z = 0 plane: the same triangle rotated 90 degrees about x,
     * (x, y, z) -> (x, -z, y), and p with it: the same answer. */
    const float a2[3] = {0, 0, 0}, b2[3] = {4, 0, 0}, c2[3] = {1, 0, 3}, p2[3] = {2, -5, 1};
    CHECK_NEAR(corr_closest_on_triangle(p2, a2, b2, c2, bary), 25, 1e-4);
    CHECK_NEAR(bary[0], 0.25, 1e-6);
    CHECK_NEAR(bary[1], 5.0 / 12, 1e-6);
    CHECK_NEAR(bary[2], 1.0 / 3, 1e-6);
    /* Outside across edge b-c: p = (4, 3, 0). Edge b-c: b + u (c - b) = (4 - 3u, 3u); the
     * nearest point minimises (3u)^2 + (3u - 3)^2 -> u = 1/2, point (2.5, 1.5), squared
     * distance 1.5^2 + 1.5^2 = 4.5, barycentrics (0, 1/2, 1/2). */
    const float q[3] = {4, 3, 0};
    CHECK_NEAR(corr_closest_on_triangle(q, a, b, c, bary), 4.5, 1e-4);
    CHECK_NEAR(bary[0], 0, 1e-6);
    CHECK_NEAR(bary[1], 0.5, 1e-6);
    CHECK_NEAR(bary[2], 0.5, 1e-6);
}

static void test_backproject_known_answer(void)
{
    /* fx 500, fy 400, centre (300, 200): pixel (400, 100) at 100 cm ->
     * x = (400 - 300) 100 / 500 = 20, y = -(100 - 200) 100 / 400 = 25, z = -100. */
    fit_camera_t cam = {640, 480, 500, 400, 300, 200};
    float p[3], uv[2];
    fit_backproject(&cam, 400, 100, 100, p);
    CHECK_NEAR(p[0], 20, 1e-5);
    CHECK_NEAR(p[1], 25, 1e-5);
    CHECK_NEAR(p[2], -100, 1e-5);
    /* and the forward projection by the documented formula u = cx + fx x / -z,
     * v = cy - fy y / -z: (10, -5, -50) -> (300 + 100, 200 + 40) */
    const float q[3] = {10, -5, -50};
    CHECK(fit_project(&cam, q, uv) == 1);
    CHECK_NEAR(uv[0], 400, 1e-4);
    CHECK_NEAR(uv[1], 240, 1e-4);
    const float behind[3] = {0, 0, 10};
    CHECK(fit_project(&cam, behind, uv) == 0);
}

int main(void)
{
    RUN(test_closest_on_oblique_triangle);
    RUN(test_backproject_known_answer);
    CHECK_EXIT();
}
