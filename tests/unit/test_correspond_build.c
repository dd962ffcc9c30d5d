/* lib/correspond/build: the steps bin/mlcorrespond uses to turn detections in renders into the
 * map, on hand-made scenes whose answers are worked out by hand in the comments (no renderer, no
 * detector): the lift through depth and each reason to skip one, the choice of the stored point
 * (the robust median beats an outlier and the individual lifts), and the iBUG assignment
 * (nearest first, one point per landmark; the open-jaw mesh tells touching lips apart). */
#include <math.h>
#include <string.h>

#include "check.h"
#include "correspond/build.h"

/* One triangle in the plane z = 0: A(-10,-10), B(10,-10), C(0,10); the origin has barycentrics
 * (0.25, 0.25, 0.5): x: -10a + 10b = 0, y: -10a - 10b + 10c = 0, a + b + c = 1. */
static const float plane[9] = {-10, -10, 0, 10, -10, 0, 0, 10, 0};
static const uint32_t one_tri[3] = {0, 1, 2};
static const uint8_t all_in[3] = {1, 1, 1};

enum { W = 64, H = 48 };
static const corr_camera_t cam = {500, 500, 32, 24};

/* The head at 50 cm straight ahead: p_cam = p + (0, 0, -50). */
static corr_view_t view_ahead(void)
{
    corr_view_t v = {0};
    v.q[0] = 1;
    v.t[2] = -50;
    v.found = 1;
    return v;
}

static void fill(float *depth, float z)
{
    for (int i = 0; i < W * H; i++)
        depth[i] = z;
}

static void test_lift_and_skips(void)
{
    static float depth[W * H];
    corr_face_tris_t ft;
    CHECK(corr_face_tris_init(&ft, one_tri, 1, all_in) == CORR_OK);
    CHECK(ft.n == 1);
    corr_face_tris_update(&ft, one_tri, plane);
    corr_view_t vw = view_ahead();
    /* canon = the plane moved by (1, 2, 3): the lift is carried there through its triangle. */
    float canon[9];
    for (int i = 0; i < 9; i++)
        canon[i] = plane[i] + (float[]){1, 2, 3}[i % 3];
    corr_lift_t s;
    const float centre[2] = {32, 24};
    fill(depth, 50);
    int rc = corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s);
    CHECK(rc == CORR_LIFTED);
    CHECK(s.tri == 0);
    CHECK_NEAR(s.bary[0], 0.25, 1e-5);
    CHECK_NEAR(s.bary[1], 0.25, 1e-5);
    CHECK_NEAR(s.bary[2], 0.5, 1e-5);
    CHECK_NEAR(s.pos[0], 1, 1e-4);
    CHECK_NEAR(s.pos[1], 2, 1e-4);
    CHECK_NEAR(s.pos[2], 3, 1e-4);
    /* 10 px right of centre at 50 cm with fx 500 is 1 cm right: pos x = 1 + 1. */
    const float right[2] = {42, 24};
    CHECK(corr_lift(right, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_LIFTED);
    CHECK_NEAR(s.pos[0], 2, 1e-4);
    CHECK_NEAR(s.pos[1], 2, 1e-4);

    const float corner[2] = {1, 1};
    CHECK(corr_lift(corner, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_OUTSIDE);
    /* Nothing rendered under the point, or only beyond the face's depth range. */
    depth[24 * W + 32] = 0;
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_BACKGROUND);
    fill(depth, 80);
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_BACKGROUND);
    /* A 3 cm step 2 px away is an edge (more than 2.5 cm within the 5 x 5 window); 2 cm is not. */
    fill(depth, 50);
    depth[26 * W + 34] = 53;
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_EDGE);
    depth[26 * W + 34] = 52;
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_LIFTED);
    /* Background 2 px away is an edge too; 3 px away is outside the window. */
    depth[26 * W + 34] = 50, depth[24 * W + 34] = 0;
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_EDGE);
    depth[24 * W + 34] = 50, depth[24 * W + 35] = 0;
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_LIFTED);
    /* Depth 48.5 puts the point 1.5 cm in front of the plane (> 1 cm): far; 49.5: lifted. */
    fill(depth, 48.5f);
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_SKIP_FAR);
    fill(depth, 49.5f);
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, plane, canon, &s) ==
          CORR_LIFTED);
    corr_face_tris_free(&ft);

    /* A triangle in the plane x = 0 holds the optical axis: seen edge-on (cos 0 < 0.3). */
    const float side[9] = {0, -10, -10, 0, 10, -10, 0, 0, 10};
    CHECK(corr_face_tris_init(&ft, one_tri, 1, all_in) == CORR_OK);
    corr_face_tris_update(&ft, one_tri, side);
    fill(depth, 50);
    CHECK(corr_lift(centre, depth, W, H, 75, &cam, &vw, &ft, one_tri, side, side, &s) ==
          CORR_SKIP_GRAZING);
    corr_face_tris_free(&ft);
}

static void test_face_tris_keeps_face_only(void)
{
    /* Two triangles; the second has a corner outside the face: only the first is searched. */
    const float v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 0};
    const uint32_t tri[6] = {0, 1, 2, 1, 3, 2};
    const uint8_t in_face[4] = {1, 1, 1, 0};
    corr_face_tris_t ft;
    CHECK(corr_face_tris_init(&ft, tri, 2, in_face) == CORR_OK);
    CHECK(ft.n == 1 && ft.tri[0] == 0);
    corr_face_tris_update(&ft, tri, v);
    uint32_t t = 9;
    float b[3];
    /* (3, 3, 0) lies on triangle 1, but the nearest face point is on edge (1,0)-(0,1) of
     * triangle 0 at (0.5, 0.5): distance sqrt(2 * 2.5^2). */
    const float p[3] = {3, 3, 0};
    float d = corr_face_nearest(&ft, tri, v, p, &t, b);
    corr_face_tris_free(&ft);
    CHECK(t == 0);
    CHECK_NEAR(d, sqrt(12.5), 1e-4);
    CHECK_NEAR(b[1], 0.5, 1e-5);
    CHECK_NEAR(b[2], 0.5, 1e-5);
}

/* A lift at position p on the plane (canon = plane): its triangle and barycentrics. */
static corr_lift_t lift_at(const corr_face_tris_t *ft, float x, float y, int view)
{
    corr_lift_t s = {.view = view, .pos = {x, y, 0}};
    corr_face_nearest(ft, one_tri, plane, s.pos, &s.tri, s.bary);
    return s;
}

static void test_choose_point_median_beats_outlier(void)
{
    corr_face_tris_t ft;
    CHECK(corr_face_tris_init(&ft, one_tri, 1, all_in) == CORR_OK);
    corr_face_tris_update(&ft, one_tri, plane);
    enum { NVIEW = 5 };
    corr_view_t views[NVIEW];
    float view_verts[NVIEW * 9], det[NVIEW * 2];
    /* The true point P = (2, 1, 0): at 50 cm it projects to u = 32 + 500 * 2 / 50 = 52,
     * v = 24 - 500 * 1 / 50 = 14 in every view. */
    for (int v = 0; v < NVIEW; v++) {
        views[v] = view_ahead();
        memcpy(view_verts + 9 * v, plane, sizeof plane);
        det[2 * v] = 52, det[2 * v + 1] = 14;
    }
    /* Four lifts 0.1 cm around P and an outlier 5 cm away. The medoid is P + (0.1, 0): distance
     * sums 5.38 vs 5.58 and 5.48. Distances to it: 0, 0.2, 0.141, 0.141, 4.9 -> median 0.141,
     * radius 0.424 keeps the four; their component-wise medians (element 2 of 4 sorted) are
     * exactly P, which reprojects with error 0 and beats every lift. */
    corr_lift_t s[5] = {lift_at(&ft, 2.1f, 1, 0), lift_at(&ft, 1.9f, 1, 1),
                        lift_at(&ft, 2, 1.1f, 2), lift_at(&ft, 2, 0.9f, 3),
                        lift_at(&ft, 7, 1, 4)};
    corr_lift_t best;
    CHECK(corr_choose_point(s, 5, views, view_verts, 3, one_tri, &cam, det, 2, &ft, plane,
                            &best) == CORR_OK);
    CHECK(best.view == -1);
    CHECK_NEAR(best.pos[0], 2, 1e-5);
    CHECK_NEAR(best.pos[1], 1, 1e-5);
    CHECK_NEAR(corr_reproj_error(&best, &views[0], view_verts, one_tri, &cam, det, NULL), 0, 1e-3);

    /* When the detections sit on one lift (P + (0.1, 0) projects 1 px right: u = 53), that
     * lift reprojects exactly and wins over the median (1 px off). */
    for (int v = 0; v < NVIEW; v++)
        det[2 * v] = 53;
    CHECK(corr_choose_point(s, 5, views, view_verts, 3, one_tri, &cam, det, 2, &ft, plane,
                            &best) == CORR_OK);
    CHECK(best.view == 0);
    CHECK_NEAR(best.pos[0], 2.1, 1e-5);
    CHECK(corr_choose_point(s, 0, views, view_verts, 3, one_tri, &cam, det, 2, &ft, plane,
                            &best) == CORR_EARG);

    /* The stored entry for the winner P + (0.1, 0): triangle 0; the nearest face vertex is C
     * (distances to A, B, C: 16.4, 13.5, 9.2) = vertex 2; the spread is the median distance of
     * the five lifts from it = element 2 of {0, 0.141, 0.141, 0.2, 4.9} = sqrt(0.02). */
    corr_point_t cp;
    corr_point_fill(&cp, &best, s, 5, plane, all_in, 3, one_tri);
    corr_face_tris_free(&ft);
    CHECK(cp.triangle == 0 && cp.vertex == 2 && cp.views == 5);
    CHECK_NEAR(cp.spread_cm, sqrt(0.02), 1e-5);
}

static void test_quantile(void)
{
    float x[5] = {5, 1, 4, 2, 3};
    CHECK_NEAR(corr_quantile(x, 5, 0.5), 3, 0);
    CHECK_NEAR(corr_quantile(x, 5, 0.9), 5, 0); /* element round(0.9 * 4) = 4 */
    CHECK_NEAR(corr_quantile(x, 5, 0.0), 1, 0);
    CHECK(isnan(corr_quantile(x, 0, 0.5)));
}

/* Landmark l is vertex l; meshes have CORR_N_IBUG vertices. Landmarks 2..67 sit far apart at
 * x = 100 + 10 l, each with its own point (point 100 + l) on it; the other points are far away. */
static void ibug_scene(float *neutral, float *open, float *mapped, float *mapped_open,
                       uint32_t *lm)
{
    for (int l = 0; l < CORR_N_IBUG; l++) {
        lm[l] = (uint32_t)l;
        float x = l < 2 ? 0 : 100 + 10.0f * l;
        float *n = neutral + 3 * l, *o = open + 3 * l;
        n[0] = o[0] = x, n[1] = o[1] = n[2] = o[2] = 0;
    }
    for (int k = 0; k < CORR_N_POINTS; k++) {
        float *p = mapped + 3 * k, *q = mapped_open + 3 * k;
        p[0] = q[0] = 1e4f + 10.0f * k, p[1] = q[1] = p[2] = q[2] = 0;
        if (k >= 102 && k < 100 + CORR_N_IBUG)
            p[0] = q[0] = 100 + 10.0f * (float)(k - 100);
    }
}

static void test_assign_ibug_nearest_first(void)
{
    static float neutral[3 * CORR_N_IBUG], open[3 * CORR_N_IBUG];
    static float mapped[3 * CORR_N_POINTS], mapped_open[3 * CORR_N_POINTS];
    uint32_t lm[CORR_N_IBUG];
    static corr_map_t map;
    ibug_scene(neutral, open, mapped, mapped_open, lm);
    /* L0 at x = 0, L1 at x = 1; point 7 at x = 0.4, point 9 at x = 2. Both landmarks' nearest
     * point is 7 (0.4 and 0.6); the pair L0-7 is the nearest of all, so L1 gets 9 (1.0). */
    neutral[3] = open[3] = 1;
    mapped[21] = mapped_open[21] = 0.4f;
    mapped[27] = mapped_open[27] = 2;
    CHECK(corr_assign_ibug(&map, lm, mapped, neutral, mapped_open, open) == CORR_OK);
    CHECK(map.ibug[0] == 7 && map.ibug[1] == 9);
    CHECK_NEAR(map.ibug_dist_cm[0], 0.4, 1e-5);
    CHECK_NEAR(map.ibug_dist_cm[1], 1.0, 1e-5);
    for (int l = 2; l < CORR_N_IBUG; l++)
        CHECK(map.ibug[l] == (uint32_t)(100 + l) && map.ibug_dist_cm[l] == 0);
}

static void test_assign_ibug_open_jaw_separates_lips(void)
{
    static float neutral[3 * CORR_N_IBUG], open[3 * CORR_N_IBUG];
    static float mapped[3 * CORR_N_POINTS], mapped_open[3 * CORR_N_POINTS];
    uint32_t lm[CORR_N_IBUG];
    static corr_map_t map;
    ibug_scene(neutral, open, mapped, mapped_open, lm);
    /* Closed: L0, L1 and points 7, 9 all at the origin (the lips touch). Open: L0 (upper lip)
     * at y = +1, L1 at y = -1; point 7 goes down with the lower lip, point 9 up. Costs
     * 0 + |...|: L0-9 = 0, L1-7 = 0, L0-7 = L1-9 = 2, so L0 -> 9 and L1 -> 7. */
    mapped[21] = mapped_open[21] = 0, mapped[27] = mapped_open[27] = 0;
    open[1] = 1, open[4] = -1;
    mapped_open[22] = -1, mapped_open[28] = 1;
    CHECK(corr_assign_ibug(&map, lm, mapped, neutral, mapped_open, open) == CORR_OK);
    CHECK(map.ibug[0] == 9 && map.ibug[1] == 7);
    /* Non-finite meshes are refused rather than indexing out of range. */
    for (int i = 0; i < 3 * CORR_N_POINTS; i++)
        mapped[i] = NAN;
    CHECK(corr_assign_ibug(&map, lm, mapped, neutral, mapped_open, open) == CORR_EARG);
}

int main(void)
{
    RUN(test_lift_and_skips);
    RUN(test_face_tris_keeps_face_only);
    RUN(test_choose_point_median_beats_outlier);
    RUN(test_quantile);
    RUN(test_assign_ibug_nearest_first);
    RUN(test_assign_ibug_open_jaw_separates_lips);
    CHECK_EXIT();
}
