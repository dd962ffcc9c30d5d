/* Renderer: analytic depth and coverage at small sizes, shading values, occlusion, clipping,
 * determinism and a committed golden image; PNG, EXR and intrinsics-file round trips.
 * `test_render --bench [N]` instead prints the render-640x480 benchmark line (scripts/bench.d). */
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "check.h"
#include "image/image.h"
#include "render/render.h"

static char err[512];

/* 64x48 with fx = fy = 100: a point at w = 100 cm projects to u = cx + x, v = cy - y, so
 * screen positions can be placed exactly. */
static render_camera_t cam64(void)
{
    render_camera_t c = {64, 48, 100, 100, 32, 24, 1, 0, 0};
    return c;
}

/* Camera point at distance w whose projection is screen (u, v). */
static void unproject(const render_camera_t *c, float u, float v, float w, float *p)
{
    p[0] = (u - c->cx) / c->fx * w;
    p[1] = -(v - c->cy) / c->fy * w;
    p[2] = -w;
}

static int draw_tri_screen(render_t *r, const float uv[6], float w, int two_sided, int mat)
{
    float v[9];
    for (int k = 0; k < 3; k++)
        unproject(render_camera(r), uv[2 * k], uv[2 * k + 1], w, v + 3 * k);
    int32_t t[3] = {0, 1, 2};
    render_mesh_t m = {0};
    m.n_vertices = 3;
    m.vertices = v;
    m.n_triangles = 1;
    m.triangles = t;
    m.material = mat;
    m.two_sided = two_sided;
    return render_draw_mesh(r, &m, NULL, err, sizeof err);
}

static int covered(render_t *r, int x, int y)
{
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    return d[y * 64 + x] != 0;
}

static int count_covered(render_t *r)
{
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    int n = 0;
    for (int i = 0; i < 64 * 48; i++)
        n += d[i] != 0;
    return n;
}

/* Pixel centres exactly on the edges: top and left edges own them, bottom/right/diagonal-bottom
 * do not (top-left rule), so two triangles splitting a square cover it exactly once. */
static void fill_rule(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    /* front-facing (CCW seen from the camera) = clockwise in y-down numbers reversed */
    float upper[6] = {10.5f, 10.5f, 10.5f, 30.5f, 30.5f, 10.5f};
    float lower[6] = {30.5f, 30.5f, 30.5f, 10.5f, 10.5f, 30.5f};
    render_clear(r, NULL);
    CHECK(draw_tri_screen(r, upper, 100, 0, RENDER_MAT_SKIN) == RENDER_OK);
    int a[64 * 48], n_upper = 0;
    for (int y = 0; y < 48; y++)
        for (int x = 0; x < 64; x++) {
            a[y * 64 + x] = covered(r, x, y);
            /* centre (x+.5, y+.5) strictly inside or on the top/left edges */
            int want = x >= 10 && y >= 10 && (x + 0.5) + (y + 0.5) < 41;
            if (a[y * 64 + x] != want)
                printf("  upper pixel (%d,%d) covered %d want %d\n", x, y, a[y * 64 + x], want);
            CHECK(a[y * 64 + x] == want);
            n_upper += want;
        }
    CHECK(n_upper == 210);
    render_clear(r, NULL);
    CHECK(draw_tri_screen(r, lower, 100, 0, RENDER_MAT_SKIN) == RENDER_OK);
    for (int y = 0; y < 48; y++)
        for (int x = 0; x < 64; x++) {
            int want = x <= 29 && y <= 29 && (x + 0.5) + (y + 0.5) >= 41;
            CHECK(covered(r, x, y) == want);
            CHECK(!(want && a[y * 64 + x])); /* never both */
        }
    CHECK(count_covered(r) == 190); /* 210 + 190 = the 20x20 square */
    render_destroy(r);
}

static void backface_culling(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    float back[6] = {10.5f, 10.5f, 30.5f, 10.5f, 10.5f, 30.5f}; /* CW seen from the camera */
    render_clear(r, NULL);
    CHECK(draw_tri_screen(r, back, 100, 0, RENDER_MAT_SKIN) == RENDER_OK);
    CHECK(count_covered(r) == 0);
    render_clear(r, NULL);
    CHECK(draw_tri_screen(r, back, 100, 1, RENDER_MAT_SKIN) == RENDER_OK);
    CHECK(count_covered(r) == 210);
    render_destroy(r);
}

/* A fronto-parallel plane at w gives exactly round(10 w) mm everywhere; a tilted plane gives
 * the ray-plane distance to within rounding. */
static void plane_depth(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    float quad[12] = {-500, -500, -123.4f, 500, -500, -123.4f, 500, 500, -123.4f,
                      -500, 500, -123.4f};
    int32_t tris[6] = {0, 1, 2, 0, 2, 3};
    render_mesh_t m = {0};
    m.n_vertices = 4;
    m.vertices = quad;
    m.n_triangles = 2;
    m.triangles = tris;
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    for (int i = 0; i < 64 * 48; i++)
        CHECK(d[i] == 1234);
    /* tilted: z = -100 - 0.5 x  (plane through (0,0,-100), normal ~ (0.5, 0, 1)) */
    for (int k = 0; k < 4; k++)
        quad[3 * k + 2] = -100.0f - 0.5f * quad[3 * k];
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    render_depth_mm(r, d);
    float dc[64 * 48];
    render_depth_cm(r, dc);
    int exact = 0;
    for (int y = 0; y < 48; y++)
        for (int x = 0; x < 64; x++) {
            /* ray (a w, b w, -w) with a = (u-cx)/fx: -w = -100 - 0.5 a w -> w = 100/(1-0.5a) */
            double a = (x + 0.5 - c.cx) / c.fx;
            double w = 100.0 / (1.0 - 0.5 * a);
            CHECK_NEAR(dc[y * 64 + x], w, 1e-3 * w);
            long want = lround(w * 10);
            CHECK(labs((long)d[y * 64 + x] - want) <= 1);
            exact += d[y * 64 + x] == want;
        }
    CHECK(exact >= 64 * 48 - 8);
    render_destroy(r);
}

/* Lambert + ambient in linear light: a face lit head-on has albedo * (ambient + diffuse l_z). */
static double srgb_to_lin(double s) { return s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4); }
static double lin_to_srgb(double l) { return l <= 0.0031308 ? 12.92 * l : 1.055 * pow(l, 1 / 2.4) - 0.055; }

static void shading_values(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    float quad[12] = {-500, -500, -80, 500, -500, -80, 500, 500, -80, -500, 500, -80};
    int32_t tris[6] = {0, 1, 2, 0, 2, 3};
    render_mesh_t m = {0};
    m.n_vertices = 4;
    m.vertices = quad;
    m.n_triangles = 2;
    m.triangles = tris;
    for (int mat = 0; mat < RENDER_N_MATERIALS; mat++) {
        m.material = mat;
        render_clear(r, NULL);
        CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
        float alb[3];
        CHECK(render_material_default(mat, alb) == RENDER_OK);
        render_light_t l = render_light_default();
        double lz = l.direction[2] / sqrt(l.direction[0] * l.direction[0] +
                                          l.direction[1] * l.direction[1] + 1.0);
        const uint8_t *px = render_rgb(r) + 3 * (20 * 64 + 30);
        for (int k = 0; k < 3; k++) {
            double want = 255 * lin_to_srgb(srgb_to_lin(alb[k]) * (l.ambient + l.diffuse * lz));
            CHECK_NEAR(px[k], want, 1.0);
        }
    }
    /* vertex colours, ambient only */
    float red[12] = {1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0};
    m.vertex_rgb = red;
    render_light_t flat = {{0, 0, 1}, 1.0f, 0.0f, {1, 1, 1}};
    render_set_light(r, &flat);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    const uint8_t *px = render_rgb(r) + 3 * (5 * 64 + 5);
    CHECK(px[0] == 255 && px[1] == 0 && px[2] == 0);
    /* material override */
    m.vertex_rgb = NULL;
    m.material = RENDER_MAT_TEETH;
    float white[3] = {1, 1, 1};
    CHECK(render_set_material(r, RENDER_MAT_TEETH, white) == RENDER_OK);
    CHECK(render_set_material(r, 99, white) == RENDER_EARG);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    px = render_rgb(r);
    CHECK(px[0] == 255 && px[1] == 255 && px[2] == 255);
    render_destroy(r);
}

/* Blinn-Phong highlight (render_set_specular): on a plane facing the camera, pixel =
 * albedo (ambient + diffuse n.l) + strength diffuse (n.h)^shininess in linear light, h the
 * normalised sum of the light direction and +z; strength 0 is the Lambert image exactly;
 * parameters out of range are refused and change nothing. */
static void specular_highlight(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    float quad[12] = {-500, -500, -80, 500, -500, -80, 500, 500, -80, -500, 500, -80};
    int32_t tris[6] = {0, 1, 2, 0, 2, 3};
    render_mesh_t m = {0};
    m.n_vertices = 4, m.vertices = quad, m.n_triangles = 2, m.triangles = tris;
    m.material = RENDER_MAT_WALL;
    static uint8_t lambert[64 * 48 * 3];
    render_light_t l = {{1, 0, 1}, 0.2f, 0.5f, {1, 1, 1}};
    render_set_light(r, &l);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    memcpy(lambert, render_rgb(r), sizeof lambert);
    CHECK(render_set_specular(r, 0, 24) == RENDER_OK);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    CHECK(!memcmp(lambert, render_rgb(r), sizeof lambert));
    CHECK(render_set_specular(r, 1.5f, 24) == RENDER_EARG);
    CHECK(render_set_specular(r, 0.5f, 0.5f) == RENDER_EARG);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    CHECK(!memcmp(lambert, render_rgb(r), sizeof lambert)); /* still off */
    CHECK(render_set_specular(r, 0.6f, 24) == RENDER_OK);
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    float alb[3];
    CHECK(render_material_default(RENDER_MAT_WALL, alb) == RENDER_OK);
    double nl = 1 / sqrt(2.0), hx = nl, hz = nl + 1, nh = hz / sqrt(hx * hx + hz * hz);
    double hi = 0.6 * 0.5 * pow(nh, 24);
    const uint8_t *px = render_rgb(r) + 3 * (20 * 64 + 30);
    for (int k = 0; k < 3; k++) {
        double lin = srgb_to_lin(alb[k]) * (0.2 + 0.5 * nl) + hi;
        CHECK_NEAR(px[k], 255 * lin_to_srgb(lin > 1 ? 1 : lin), 1.0);
        CHECK(px[k] > lambert[3 * (20 * 64 + 30) + k]);
    }
    render_destroy(r);
}

/* The nearer surface wins whatever the drawing order; equal depth keeps the first. */
static void occlusion_order(void)
{
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    float big[6] = {0, 0, 0, 48, 64, 0};
    float small[6] = {20, 10, 20, 30, 40, 10};
    uint8_t first[64 * 48 * 3];
    for (int order = 0; order < 2; order++) {
        render_clear(r, NULL);
        if (order == 0) {
            CHECK(draw_tri_screen(r, big, 200, 0, RENDER_MAT_WALL) == RENDER_OK);
            CHECK(draw_tri_screen(r, small, 100, 0, RENDER_MAT_LIPS) == RENDER_OK);
        } else {
            CHECK(draw_tri_screen(r, small, 100, 0, RENDER_MAT_LIPS) == RENDER_OK);
            CHECK(draw_tri_screen(r, big, 200, 0, RENDER_MAT_WALL) == RENDER_OK);
        }
        uint16_t d[64 * 48];
        render_depth_mm(r, d);
        CHECK(d[20 * 64 + 25] == 1000); /* inside the small one */
        CHECK(d[40 * 64 + 5] == 2000);  /* big only */
        if (order == 0)
            memcpy(first, render_rgb(r), sizeof first);
        else
            CHECK(!memcmp(first, render_rgb(r), sizeof first));
    }
    /* a box occluder in front of the wall */
    render_background_t bg = render_background_default();
    bg.wall_depth_cm = 300;
    render_clear(r, &bg);
    render_pose_t pose = {{1, 0, 0, 0}, {0, 0, -100}};
    float half[3] = {5, 5, 5};
    CHECK(render_draw_box(r, &pose, half, RENDER_MAT_OBJECT) == RENDER_OK);
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    CHECK(d[24 * 64 + 32] == 950); /* front face at w = 95 */
    CHECK(d[2 * 64 + 2] == 3000);  /* wall */
    /* box edges: |x| <= 5 at w = 95 -> |u - 32| <= 5.26 px */
    CHECK(d[24 * 64 + 26] == 3000 && d[24 * 64 + 27] == 950);
    CHECK(d[24 * 64 + 36] == 950 && d[24 * 64 + 37] == 3000);
    render_destroy(r);
}

static void wall_and_limits(void)
{
    render_camera_t c = cam64();
    c.depth_min_mm = 500;
    c.depth_max_mm = 2000;
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    render_background_t bg = render_background_default();
    bg.wall_depth_cm = 150;
    render_clear(r, &bg);
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    for (int i = 0; i < 64 * 48; i++)
        CHECK(d[i] == 1500);
    /* texture varies the wall, gently */
    const uint8_t *px = render_rgb(r);
    int lo = 255, hi = 0;
    for (int i = 0; i < 64 * 48; i++) {
        lo = px[3 * i] < lo ? px[3 * i] : lo;
        hi = px[3 * i] > hi ? px[3 * i] : hi;
    }
    CHECK(hi > lo && hi - lo < 60);
    bg.wall_depth_cm = 250; /* beyond depth_max: no reading */
    render_clear(r, &bg);
    render_depth_mm(r, d);
    CHECK(d[0] == 0);
    float near_tri[6] = {0, 0, 0, 48, 64, 0};
    CHECK(draw_tri_screen(r, near_tri, 30, 0, RENDER_MAT_SKIN) == RENDER_OK); /* 300 mm < min */
    render_depth_mm(r, d);
    CHECK(d[40 * 64 + 5] == 0);
    bg.wall_depth_cm = 0; /* plain colour, no depth */
    render_clear(r, &bg);
    render_depth_mm(r, d);
    CHECK(d[100] == 0);
    render_destroy(r);
    c.width = 0;
    CHECK(render_create(&c, err, sizeof err) == NULL);
    CHECK(strstr(err, "size"));
}

/* A triangle crossing the near plane is clipped, not dropped or mirrored. */
static void near_clipping(void)
{
    render_camera_t c = cam64();
    c.near_cm = 10;
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    /* floor-like triangle from w = 50 to w = -50 (behind the camera), below the eye */
    float v[9] = {-20, -10, -50, 20, -10, -50, 0, -10, 50};
    int32_t t[3] = {0, 1, 2};
    render_mesh_t m = {0};
    m.n_vertices = 3;
    m.vertices = v;
    m.n_triangles = 1;
    m.triangles = t;
    m.two_sided = 1;
    render_clear(r, NULL);
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_OK);
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    int n = 0;
    for (int y = 0; y < 48; y++)
        for (int x = 0; x < 64; x++) {
            if (!d[y * 64 + x])
                continue;
            n++;
            CHECK(d[y * 64 + x] >= 100 && d[y * 64 + x] <= 500);
            CHECK(y >= 24); /* below the horizon only */
            /* on the floor plane y = -10: w = 10 fy / (v - cy) */
            double w = 10.0 * 100 / (y + 0.5 - 24);
            if (w <= 50)
                CHECK(labs((long)d[y * 64 + x] - lround(w * 10)) <= 1);
        }
    CHECK(n > 100);
    int32_t bad[3] = {0, 1, 3};
    m.triangles = bad;
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_EARG);
    CHECK(strstr(err, "vertex 3"));
    /* material ids past the table, per triangle or per vertex, are named with their index */
    m.triangles = t;
    uint8_t tri_bad[1] = {RENDER_N_MATERIALS}, vtx_bad[3] = {0, RENDER_N_MATERIALS + 5, 0};
    m.tri_material = tri_bad;
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_EARG);
    char want[64];
    snprintf(want, sizeof want, "triangle 0 has material id %d (0..%d)", RENDER_N_MATERIALS,
             RENDER_N_MATERIALS - 1);
    CHECK(!strcmp(err, want));
    m.tri_material = NULL;
    m.vertex_material = vtx_bad;
    CHECK(render_draw_mesh(r, &m, NULL, err, sizeof err) == RENDER_EARG);
    snprintf(want, sizeof want, "vertex 1 has material id %d (0..%d)", RENDER_N_MATERIALS + 5,
             RENDER_N_MATERIALS - 1);
    CHECK(!strcmp(err, want));
    render_destroy(r);
}

/* ---- a subdivided icosahedron: the test and bench mesh ---- */
#define MAXV 50000
#define MAXT 100000
static float sph_v[MAXV * 3];
static int32_t sph_t[MAXT * 3];
static int sph_nv, sph_nt;

/* Midpoint of edge a-b, made once per edge (open-addressing table keyed by the pair). */
#define HASH_N (1 << 18)
static int64_t mid_key[HASH_N];
static int mid_val[HASH_N];

static int midpoint(int a, int b)
{
    if (a > b) {
        int t = a;
        a = b;
        b = t;
    }
    int64_t key = (int64_t)a * MAXV + b + 1;
    uint32_t h = (uint32_t)(key * 2654435761u) & (HASH_N - 1);
    while (mid_key[h] && mid_key[h] != key)
        h = (h + 1) & (HASH_N - 1);
    if (mid_key[h])
        return mid_val[h];
    float *p = sph_v + 3 * sph_nv;
    double s = 0;
    for (int k = 0; k < 3; k++) {
        p[k] = (sph_v[3 * a + k] + sph_v[3 * b + k]) / 2;
        s += p[k] * p[k];
    }
    for (int k = 0; k < 3; k++)
        p[k] = (float)(p[k] / sqrt(s));
    mid_key[h] = key;
    mid_val[h] = sph_nv;
    return sph_nv++;
}

static void build_sphere(int levels)
{
    const double g = (1 + sqrt(5.0)) / 2;
    double iv[12][3] = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                        {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
    int it[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9},
                     {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2},
                     {3, 2, 6}, {3, 6, 8}, {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10},
                     {8, 6, 7}, {9, 8, 1}};
    sph_nv = 12;
    sph_nt = 20;
    for (int i = 0; i < 12; i++) {
        double n = sqrt(iv[i][0] * iv[i][0] + iv[i][1] * iv[i][1] + iv[i][2] * iv[i][2]);
        for (int k = 0; k < 3; k++)
            sph_v[3 * i + k] = (float)(iv[i][k] / n);
    }
    memcpy(sph_t, it, sizeof it);
    for (int l = 0; l < levels; l++) {
        static int32_t nt[MAXT * 3];
        int nn = 0;
        memset(mid_key, 0, sizeof mid_key);
        for (int t = 0; t < sph_nt; t++) {
            int a = sph_t[3 * t], b = sph_t[3 * t + 1], c = sph_t[3 * t + 2];
            int ab = midpoint(a, b), bc = midpoint(b, c), ac = midpoint(a, c);
            int32_t q[12] = {a, ab, ac, b, bc, ab, c, ac, bc, ab, bc, ac};
            memcpy(nt + 3 * nn, q, sizeof q);
            nn += 4;
        }
        memcpy(sph_t, nt, (size_t)nn * 3 * sizeof(int32_t));
        sph_nt = nn;
    }
}

static render_mesh_t sphere_mesh(float radius, float *scaled)
{
    for (int i = 0; i < 3 * sph_nv; i++)
        scaled[i] = sph_v[i] * radius;
    render_mesh_t m = {0};
    m.n_vertices = sph_nv;
    m.vertices = scaled;
    m.n_triangles = sph_nt;
    m.triangles = sph_t;
    return m;
}

static float scaled[MAXV * 3];

/* Small scene used for determinism and the golden image: wall, sphere, box, hand. */
static void golden_scene(render_t *r)
{
    render_background_t bg = render_background_default();
    bg.wall_depth_cm = 120;
    render_clear(r, &bg);
    render_mesh_t m = sphere_mesh(12, scaled);
    render_pose_t pose = {{0.9659258f, 0, 0.2588190f, 0}, {-3, 2, -70}};
    m.material = RENDER_MAT_SKIN;
    render_draw_mesh(r, &m, &pose, err, sizeof err);
    render_pose_t bp = {{0.9238795f, 0.3826834f, 0, 0}, {14, -8, -55}};
    float half[3] = {4, 3, 2};
    render_draw_box(r, &bp, half, RENDER_MAT_OBJECT);
    render_pose_t hp = {{1, 0, 0, 0}, {-12, -10, -50}};
    render_draw_hand(r, &hp, 1.0f, RENDER_MAT_HAND);
}

/* render_camera_kinect by its documented values (render.h): fx = fy = 525 * width / 640,
 * principal point at the image centre, near 1 cm, depth 400..8000 mm. */
static void kinect_camera_values(void)
{
    render_camera_t a = render_camera_kinect(640, 480), b = render_camera_kinect(64, 48);
    CHECK(a.width == 640 && a.height == 480);
    CHECK_NEAR(a.fx, 525, 1e-4);
    CHECK_NEAR(a.fy, 525, 1e-4);
    CHECK_NEAR(a.cx, 320, 1e-6);
    CHECK_NEAR(a.cy, 240, 1e-6);
    CHECK_NEAR(b.fx, 52.5, 1e-5);
    CHECK_NEAR(b.cx, 32, 1e-6);
    CHECK_NEAR(b.cy, 24, 1e-6);
    CHECK_NEAR(a.near_cm, 1, 1e-6);
    CHECK(a.depth_min_mm == 400 && a.depth_max_mm == 8000);
}

static void determinism(void)
{
    build_sphere(3);
    render_camera_t c = cam64();
    render_t *a = render_create(&c, err, sizeof err), *b = render_create(&c, err, sizeof err);
    CHECK(a && b);
    golden_scene(a);
    golden_scene(b);
    golden_scene(b); /* reused target */
    CHECK(!memcmp(render_rgb(a), render_rgb(b), 64 * 48 * 3));
    uint16_t da[64 * 48], db[64 * 48];
    render_depth_mm(a, da);
    render_depth_mm(b, db);
    CHECK(!memcmp(da, db, sizeof da));
    /* the hand sits in front of the wall and shows its material */
    int hand = 0;
    for (int i = 0; i < 64 * 48; i++)
        hand += da[i] > 0 && da[i] < 600;
    CHECK(hand > 40);
    render_destroy(a);
    render_destroy(b);
}

/* The committed golden image: tests/data/render_golden.png (+ _depth.png, 16-bit mm). Set
 * RENDER_GOLDEN_UPDATE=1 to rewrite them after an intended change. Colours may differ by one
 * level where libm's powf rounds differently; depth must match exactly. */
static void golden_image(void)
{
    build_sphere(3);
    render_camera_t c = cam64();
    render_t *r = render_create(&c, err, sizeof err);
    CHECK(r);
    golden_scene(r);
    uint16_t d[64 * 48];
    render_depth_mm(r, d);
    const char *dir = getenv("TESTDATA") ? getenv("TESTDATA") : "tests/data";
    char cpath[512], dpath[512];
    snprintf(cpath, sizeof cpath, "%s/render_golden.png", dir);
    snprintf(dpath, sizeof dpath, "%s/render_golden_depth.png", dir);
    if (getenv("RENDER_GOLDEN_UPDATE")) {
        CHECK(image_png_write_rgb(cpath, 64, 48, render_rgb(r), err, sizeof err) == IMAGE_OK);
        CHECK(image_png_write_u16(dpath, 64, 48, d, err, sizeof err) == IMAGE_OK);
    }
    int w, h;
    uint8_t *rgb;
    uint16_t *gd;
    int rc = image_png_read_rgb(cpath, &w, &h, &rgb, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == IMAGE_OK && w == 64 && h == 48);
    int off = 0;
    for (int i = 0; i < 64 * 48 * 3; i++) {
        int diff = abs((int)rgb[i] - render_rgb(r)[i]);
        CHECK(diff <= 1);
        off += diff != 0;
    }
    CHECK(off < 20);
    free(rgb);
    CHECK(image_png_read_u16(dpath, &w, &h, &gd, err, sizeof err) == IMAGE_OK);
    CHECK(!memcmp(gd, d, sizeof d));
    free(gd);
    render_destroy(r);
}

/* ---- image files ---- */

static int quiet_stderr_begin(void)
{
    fflush(stderr);
    int saved = dup(2);
    int fd = open("/tmp/test_render_stderr", O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(fd, 2);
    close(fd);
    return saved;
}

static long quiet_stderr_end(int saved)
{
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    FILE *fp = fopen("/tmp/test_render_stderr", "r");
    long n = 0;
    if (fp) {
        fseek(fp, 0, SEEK_END);
        n = ftell(fp);
        fclose(fp);
    }
    unlink("/tmp/test_render_stderr");
    return n;
}

static void png_roundtrip(void)
{
    uint8_t rgb[7 * 5 * 3];
    uint16_t v[7 * 5];
    for (int i = 0; i < 7 * 5 * 3; i++)
        rgb[i] = (uint8_t)(i * 37 + 11);
    for (int i = 0; i < 7 * 5; i++)
        v[i] = (uint16_t)(i * 1999);
    const char *p = "/tmp/test_render_rt.png";
    CHECK(image_png_write_rgb(p, 7, 5, rgb, err, sizeof err) == IMAGE_OK);
    int w, h;
    uint8_t *back;
    CHECK(image_png_read_rgb(p, &w, &h, &back, err, sizeof err) == IMAGE_OK);
    CHECK(w == 7 && h == 5 && !memcmp(back, rgb, sizeof rgb));
    free(back);
    uint16_t *vb;
    CHECK(image_png_read_u16(p, &w, &h, &vb, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(image_png_write_u16(p, 7, 5, v, err, sizeof err) == IMAGE_OK);
    CHECK(image_png_read_u16(p, &w, &h, &vb, err, sizeof err) == IMAGE_OK);
    CHECK(w == 7 && h == 5 && !memcmp(vb, v, sizeof v));
    free(vb);
    unlink(p);
    int saved = quiet_stderr_begin();
    int rc1 = image_png_read_rgb("/nonexistent/a.png", &w, &h, &back, err, sizeof err);
    FILE *fp = fopen(p, "w");
    fputs("not a png", fp);
    fclose(fp);
    int rc2 = image_png_read_rgb(p, &w, &h, &back, err, sizeof err);
    int rc3 = image_png_write_rgb("/nonexistent/dir/a.png", 7, 5, rgb, err, sizeof err);
    long printed = quiet_stderr_end(saved);
    unlink(p);
    CHECK(rc1 == IMAGE_EIO && rc2 == IMAGE_EFORMAT && rc3 == IMAGE_EIO);
    CHECK(strstr(err, "/nonexistent/dir/a.png"));
    CHECK(printed == 0);
}

static void exr_roundtrip(void)
{
    enum { W = 33, H = 21 }; /* odd sizes: partial chunks */
    uint16_t mm[W * H];
    for (int i = 0; i < W * H; i++)
        mm[i] = i % 17 == 0 ? 0 : (uint16_t)(400 + i * 97 % 65000);
    mm[5] = 65535;
    mm[6] = 1;
    image_intrinsics_t in = {W, H, 525.5f, 524.25f, 16.5f, 10.5f}, out;
    const char *p = "/tmp/test_render_rt.exr";
    CHECK(image_exr_write_depth_mm(p, W, H, mm, &in, err, sizeof err) == IMAGE_OK);
    int w, h;
    uint16_t *back;
    int rc = image_exr_read_depth_mm(p, &w, &h, &back, &out, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == IMAGE_OK);
    CHECK(w == W && h == H && !memcmp(back, mm, sizeof mm));
    free(back);
    CHECK(out.fx == in.fx && out.fy == in.fy && out.cx == in.cx && out.cy == in.cy);
    CHECK(out.width == W && out.height == H);
    float *m;
    CHECK(image_exr_read_depth(p, &w, &h, &m, NULL, err, sizeof err) == IMAGE_OK);
    CHECK_NEAR(m[7], mm[7] / 1000.0, 1e-7);
    CHECK(m[0] == 0.0f);
    free(m);
    /* metres exactly, no intrinsics */
    float f[W * H];
    for (int i = 0; i < W * H; i++)
        f[i] = 0.123456789f * (float)i;
    CHECK(image_exr_write_depth(p, W, H, f, NULL, err, sizeof err) == IMAGE_OK);
    CHECK(image_exr_read_depth(p, &w, &h, &m, &out, err, sizeof err) == IMAGE_OK);
    CHECK(!memcmp(m, f, sizeof f));
    CHECK(out.fx == 0);
    free(m);
    /* errors: silent, with the path in the message */
    FILE *fp = fopen(p, "w");
    fputs("not an exr file at all, just text that goes on for a while", fp);
    fclose(fp);
    int saved = quiet_stderr_begin();
    int rc1 = image_exr_read_depth(p, &w, &h, &m, NULL, err, sizeof err);
    int rc2 = image_exr_read_depth("/nonexistent/d.exr", &w, &h, &m, NULL, err, sizeof err);
    int rc3 = image_exr_write_depth("/nonexistent/dir/d.exr", W, H, f, NULL, err, sizeof err);
    long printed = quiet_stderr_end(saved);
    unlink(p);
    CHECK(rc1 == IMAGE_EFORMAT && rc2 == IMAGE_EIO && rc3 == IMAGE_EIO);
    CHECK(strstr(err, "/nonexistent/dir/d.exr"));
    CHECK(printed == 0);
}

static void intrinsics_file(void)
{
    image_intrinsics_t in = {640, 480, 525.0f, 525.0f, 319.5f, 239.5f}, out;
    const char *p = "/tmp/test_render_intr.json";
    CHECK(image_intrinsics_write(p, &in, err, sizeof err) == IMAGE_OK);
    CHECK(image_intrinsics_read(p, &out, err, sizeof err) == IMAGE_OK);
    CHECK(!memcmp(&in, &out, sizeof in));
    FILE *fp = fopen(p, "w");
    fputs("{ \"cy\": 1, \"cx\" : 2,\n \"fy\":3, \"fx\":4, \"height\": 5, \"width\": 6 }", fp);
    fclose(fp);
    CHECK(image_intrinsics_read(p, &out, err, sizeof err) == IMAGE_OK);
    CHECK(out.width == 6 && out.height == 5 && out.fx == 4 && out.fy == 3 && out.cx == 2 && out.cy == 1);
    fp = fopen(p, "w");
    fputs("{\"width\":6,\"height\":5,\"fx\":-4}", fp);
    fclose(fp);
    CHECK(image_intrinsics_read(p, &out, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "fx"));
    unlink(p);
}

/* ---- benchmark ---- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int bench(int frames)
{
    build_sphere(5); /* 20480 triangles */
    render_camera_t c = render_camera_kinect(640, 480);
    render_t *r = render_create(&c, err, sizeof err);
    if (!r)
        return 1;
    render_mesh_t m = sphere_mesh(10, scaled); /* a head-sized ball at 60 cm: ~40% of the frame */
    render_background_t bg = render_background_default();
    static uint16_t depth[640 * 480];
    double best = 1e9, total = 0;
    for (int f = 0; f < frames; f++) {
        double t0 = now_s();
        render_clear(r, &bg);
        float ang = 0.02f * (float)f;
        render_pose_t pose = {{cosf(ang), 0, sinf(ang), 0}, {0, 0, -60}};
        render_draw_mesh(r, &m, &pose, err, sizeof err);
        render_depth_mm(r, depth);
        double dt = now_s() - t0;
        total += dt;
        if (dt < best)
            best = dt;
    }
    printf("{\"name\":\"render-640x480\",\"ms_per_frame\":%.3f,\"ms_best\":%.3f,"
           "\"triangles\":%d,\"frames\":%d,\"includes\":\"clear+wall, mesh, depth_mm\"}\n",
           1e3 * total / frames, 1e3 * best, sph_nt, frames);
    render_destroy(r);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && !strcmp(argv[1], "--bench"))
        return bench(argc >= 3 ? atoi(argv[2]) : 100);
    RUN(fill_rule);
    RUN(backface_culling);
    RUN(plane_depth);
    RUN(shading_values);
    RUN(specular_highlight);
    RUN(occlusion_order);
    RUN(wall_and_limits);
    RUN(near_clipping);
    RUN(kinect_camera_values);
    RUN(determinism);
    RUN(golden_image);
    RUN(png_roundtrip);
    RUN(exr_roundtrip);
    RUN(intrinsics_file);
    CHECK_EXIT();
}
