/* Software rasteriser; the conventions are in render.h. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"
#include "util/quat.h"

#define SUB_BITS 8
#define SUB (1 << SUB_BITS)
#define GUARD_PX 1048576.0f /* 2^20: keeps edge products inside int64 */
#define LUT_N 4096

/* Material albedos, sRGB 0..255. */
static const uint8_t default_albedo[RENDER_N_MATERIALS][3] = {
    [RENDER_MAT_SKIN] = {222, 170, 145},
    [RENDER_MAT_LIPS] = {176, 88, 90},
    [RENDER_MAT_TEETH] = {236, 230, 212},
    [RENDER_MAT_TONGUE] = {190, 84, 98},
    [RENDER_MAT_EYE_WHITE] = {238, 236, 228},
    [RENDER_MAT_IRIS] = {58, 40, 30},
    [RENDER_MAT_BROW] = {62, 44, 32},
    [RENDER_MAT_MOUTH] = {44, 14, 16},
    [RENDER_MAT_HAND] = {200, 148, 120},
    [RENDER_MAT_OBJECT] = {70, 96, 150},
    [RENDER_MAT_WALL] = {176, 172, 162},
};

/* A vertex ready for rasterisation: fixed-point screen position, 1/w and attributes already
 * multiplied by 1/w (perspective-correct interpolation divides them back). */
typedef struct {
    int64_t X, Y;
    float iw;
    float n[3];
    float c[3];
} svert_t;

/* A camera-space vertex with its attributes (for near-plane clipping). */
typedef struct {
    float p[3];
    float n[3];
    float c[3];
} cvert_t;

struct render {
    render_camera_t cam;
    render_light_t light;
    float ldir[3];
    float spec, shininess; /* Blinn-Phong highlight; spec 0 = Lambert only (the default) */
    float hdir[3];         /* half vector of the light and the viewer (taken along +z) */
    float albedo[RENDER_N_MATERIALS][3]; /* linear */
    uint8_t *rgb;
    float *zinv; /* 1/w per pixel, 0 = empty */
    /* scratch, grown as needed */
    int cap_v;
    cvert_t *cv;
    svert_t *sv;
    uint8_t *sv_ok;
    float *nrm;
    uint8_t lut[LUT_N + 1]; /* linear [0,1] -> sRGB byte */
    /* The textured wall costs more than a frame's geometry: keep the last one drawn. */
    uint8_t *wall_rgb;
    render_background_t wall_bg;
    render_light_t wall_light;
};

static float srgb_to_linear(float s)
{
    return s <= 0.04045f ? s / 12.92f : powf((s + 0.055f) / 1.055f, 2.4f);
}

static float linear_to_srgb(float l)
{
    return l <= 0.0031308f ? 12.92f * l : 1.055f * powf(l, 1.0f / 2.4f) - 0.055f;
}

render_camera_t render_camera_kinect(int width, int height)
{
    render_camera_t c;
    memset(&c, 0, sizeof c);
    c.width = width;
    c.height = height;
    c.fx = c.fy = 525.0f * (float)width / 640.0f;
    c.cx = (float)width / 2;
    c.cy = (float)height / 2;
    c.near_cm = 1.0f;
    c.depth_min_mm = 400;
    c.depth_max_mm = 8000;
    return c;
}

render_light_t render_light_default(void)
{
    render_light_t l = {{0.3f, 0.4f, 1.0f}, 0.35f, 0.7f, {1.0f, 1.0f, 1.0f}};
    return l;
}

render_background_t render_background_default(void)
{
    render_background_t b = {150.0f, {0.69f, 0.67f, 0.635f}, 0.08f, 6.0f, 1};
    return b;
}

int render_material_default(int id, float rgb[3])
{
    if (id < 0 || id >= RENDER_N_MATERIALS)
        return RENDER_EARG;
    for (int k = 0; k < 3; k++)
        rgb[k] = default_albedo[id][k] / 255.0f;
    return RENDER_OK;
}

render_t *render_create(const render_camera_t *cam, char *err, size_t errsz)
{
    if (cam->width < 1 || cam->height < 1 || cam->width > 16384 || cam->height > 16384) {
        err_set(err, errsz, "image size %dx%d out of range (1..16384)", cam->width, cam->height);
        return NULL;
    }
    if (!(cam->fx > 0 && cam->fy > 0 && isfinite(cam->fx) && isfinite(cam->fy) &&
          isfinite(cam->cx) && isfinite(cam->cy))) {
        err_set(err, errsz, "intrinsics fx=%g fy=%g cx=%g cy=%g: focal lengths must be "
                "positive and all finite", cam->fx, cam->fy, cam->cx, cam->cy);
        return NULL;
    }
    render_t *r = calloc(1, sizeof *r);
    if (!r) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    r->cam = *cam;
    if (!(r->cam.near_cm > 0))
        r->cam.near_cm = 1.0f;
    size_t n = (size_t)cam->width * cam->height;
    r->rgb = calloc(n, 3);
    r->zinv = calloc(n, sizeof(float));
    if (!r->rgb || !r->zinv) {
        render_destroy(r);
        err_set(err, errsz, "out of memory for a %dx%d image", cam->width, cam->height);
        return NULL;
    }
    for (int i = 0; i <= LUT_N; i++) {
        float s = linear_to_srgb((float)i / LUT_N);
        r->lut[i] = (uint8_t)lrintf(fminf(fmaxf(s, 0.0f), 1.0f) * 255.0f);
    }
    for (int id = 0; id < RENDER_N_MATERIALS; id++)
        for (int k = 0; k < 3; k++)
            r->albedo[id][k] = srgb_to_linear(default_albedo[id][k] / 255.0f);
    render_light_t l = render_light_default();
    render_set_light(r, &l);
    return r;
}

void render_destroy(render_t *r)
{
    if (!r)
        return;
    free(r->rgb);
    free(r->zinv);
    free(r->cv);
    free(r->sv);
    free(r->sv_ok);
    free(r->nrm);
    free(r->wall_rgb);
    free(r);
}

const render_camera_t *render_camera(const render_t *r) { return &r->cam; }

void render_set_light(render_t *r, const render_light_t *light)
{
    r->light = *light;
    float d[3] = {light->direction[0], light->direction[1], light->direction[2]};
    float len = sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; k++)
        r->ldir[k] = len > 0 ? d[k] / len : 0.0f;
    float h[3] = {r->ldir[0], r->ldir[1], r->ldir[2] + 1.0f};
    float hl = sqrtf(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    for (int k = 0; k < 3; k++)
        r->hdir[k] = hl > 0 ? h[k] / hl : 0.0f;
}

int render_set_specular(render_t *r, float strength, float shininess)
{
    if (!(strength >= 0 && strength <= 1) || !(shininess >= 1 && shininess <= 1000))
        return RENDER_EARG;
    r->spec = strength;
    r->shininess = shininess;
    return RENDER_OK;
}

int render_set_material(render_t *r, int id, const float rgb[3])
{
    if (id < 0 || id >= RENDER_N_MATERIALS)
        return RENDER_EARG;
    for (int k = 0; k < 3; k++)
        r->albedo[id][k] = srgb_to_linear(fminf(fmaxf(rgb[k], 0.0f), 1.0f));
    return RENDER_OK;
}

/* ---------- background ---------- */

static uint32_t hash2(int32_t x, int32_t y, uint32_t seed)
{
    uint32_t h = (uint32_t)x * 0x8da6b343u ^ (uint32_t)y * 0xd8163841u ^ seed * 0xcb1ab31fu;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return h;
}

/* Smooth value noise in [-1, 1]. */
static float value_noise(float x, float y, uint32_t seed)
{
    float fx = floorf(x), fy = floorf(y);
    int32_t ix = (int32_t)fx, iy = (int32_t)fy;
    float tx = x - fx, ty = y - fy;
    tx = tx * tx * (3 - 2 * tx);
    ty = ty * ty * (3 - 2 * ty);
    float v00 = (float)(hash2(ix, iy, seed) & 0xffff) / 32767.5f - 1;
    float v10 = (float)(hash2(ix + 1, iy, seed) & 0xffff) / 32767.5f - 1;
    float v01 = (float)(hash2(ix, iy + 1, seed) & 0xffff) / 32767.5f - 1;
    float v11 = (float)(hash2(ix + 1, iy + 1, seed) & 0xffff) / 32767.5f - 1;
    float a = v00 + (v10 - v00) * tx, b = v01 + (v11 - v01) * tx;
    return a + (b - a) * ty;
}

static uint8_t to_srgb8(const render_t *r, float lin)
{
    if (!(lin > 0))
        return r->lut[0];
    if (lin >= 1)
        return r->lut[LUT_N];
    return r->lut[(int)(lin * LUT_N + 0.5f)];
}

void render_clear(render_t *r, const render_background_t *bg)
{
    int W = r->cam.width, H = r->cam.height;
    size_t n = (size_t)W * H;
    if (!bg) {
        memset(r->rgb, 0, n * 3);
        memset(r->zinv, 0, n * sizeof(float));
        return;
    }
    float lin[3];
    for (int k = 0; k < 3; k++)
        lin[k] = srgb_to_linear(fminf(fmaxf(bg->color[k], 0.0f), 1.0f));
    if (!(bg->wall_depth_cm > 0)) {
        uint8_t px[3];
        for (int k = 0; k < 3; k++)
            px[k] = to_srgb8(r, lin[k]);
        for (size_t i = 0; i < n; i++)
            memcpy(r->rgb + 3 * i, px, 3);
        memset(r->zinv, 0, n * sizeof(float));
        return;
    }
    float D = bg->wall_depth_cm, iz = 1.0f / D;
    for (size_t i = 0; i < n; i++)
        r->zinv[i] = iz;
    if (r->wall_rgb && !memcmp(&r->wall_bg, bg, sizeof *bg) &&
        !memcmp(&r->wall_light, &r->light, sizeof r->light)) {
        memcpy(r->rgb, r->wall_rgb, n * 3);
        return;
    }
    float cell = bg->texture_cell_cm > 0 ? bg->texture_cell_cm : 6.0f;
    /* The wall faces the camera: normal +z. */
    float shade = r->light.ambient + r->light.diffuse * fmaxf(0.0f, r->ldir[2]);
    for (int y = 0; y < H; y++) {
        float wy = -((float)y + 0.5f - r->cam.cy) / r->cam.fy * D;
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            float t = 1.0f;
            if (bg->texture > 0) {
                float wx = ((float)x + 0.5f - r->cam.cx) / r->cam.fx * D;
                float nz = 0.65f * value_noise(wx / cell, wy / cell, bg->seed) +
                           0.35f * value_noise(wx / (0.31f * cell), wy / (0.31f * cell), bg->seed + 7);
                t = 1.0f + bg->texture * nz;
            }
            for (int k = 0; k < 3; k++)
                r->rgb[3 * i + k] = to_srgb8(r, lin[k] * t * shade * r->light.color[k]);
        }
    }
    if (!r->wall_rgb)
        r->wall_rgb = malloc(n * 3);
    if (r->wall_rgb) { /* no cache without memory: just slower */
        memcpy(r->wall_rgb, r->rgb, n * 3);
        r->wall_bg = *bg;
        r->wall_light = r->light;
    }
}

/* ---------- rasterisation ---------- */

typedef struct {
    float alb[3];   /* linear albedo (when no vertex colours) */
    int vcolor;     /* interpolate vertex colours instead */
    float nsign;    /* -1 for a back face drawn two-sided */
} tri_shade_t;

static int64_t floor_div(int64_t a, int64_t b) /* b > 0 */
{
    int64_t q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
}

static void raster_tri(render_t *r, const svert_t *v0, const svert_t *v1, const svert_t *v2,
                       int cull, const tri_shade_t *ts_in)
{
    tri_shade_t ts = *ts_in;
    /* Twice the signed area in sub-pixel units, y down: a triangle that is CCW seen from the
     * camera (front-facing, +y up) comes out negative here. */
    int64_t area = (v1->X - v0->X) * (v2->Y - v0->Y) - (v1->Y - v0->Y) * (v2->X - v0->X);
    if (area == 0)
        return;
    if (area > 0) {
        if (cull)
            return;
        ts.nsign = -ts.nsign;
    } else {
        const svert_t *t = v1;
        v1 = v2;
        v2 = t;
        area = -area;
    }
    /* Now area > 0 with edge functions positive inside (clockwise on screen). */
    const svert_t *v[3] = {v0, v1, v2};
    int64_t minX = v0->X, maxX = v0->X, minY = v0->Y, maxY = v0->Y;
    for (int k = 1; k < 3; k++) {
        if (v[k]->X < minX) minX = v[k]->X;
        if (v[k]->X > maxX) maxX = v[k]->X;
        if (v[k]->Y < minY) minY = v[k]->Y;
        if (v[k]->Y > maxY) maxY = v[k]->Y;
    }
    int W = r->cam.width, H = r->cam.height;
    /* pixel i's centre is at i*SUB + SUB/2 */
    int64_t px0 = -floor_div(-(minX - SUB / 2), SUB), px1 = floor_div(maxX - SUB / 2, SUB);
    int64_t py0 = -floor_div(-(minY - SUB / 2), SUB), py1 = floor_div(maxY - SUB / 2, SUB);
    if (px0 < 0) px0 = 0;
    if (py0 < 0) py0 = 0;
    if (px1 > W - 1) px1 = W - 1;
    if (py1 > H - 1) py1 = H - 1;
    if (px0 > px1 || py0 > py1)
        return;
    /* Edge k is opposite vertex k: from v[k+1] to v[k+2]. E = (b-a) x (p-a). */
    int64_t ex[3], ey[3], bias[3], e_row[3];
    for (int k = 0; k < 3; k++) {
        const svert_t *a = v[(k + 1) % 3], *b = v[(k + 2) % 3];
        int64_t dx = b->X - a->X, dy = b->Y - a->Y;
        ex[k] = dx;
        ey[k] = dy;
        /* top edge: horizontal going right; left edge: going up (clockwise on screen) */
        int top_left = (dy == 0 && dx > 0) || dy < 0;
        bias[k] = top_left ? 0 : -1;
        int64_t PX = px0 * SUB + SUB / 2, PY = py0 * SUB + SUB / 2;
        e_row[k] = dx * (PY - a->Y) - dy * (PX - a->X) + bias[k];
    }
    const float inv_area = 1.0f / (float)area;
    const float iw0 = v0->iw, iw1 = v[1]->iw, iw2 = v[2]->iw;
    const float *ld = r->ldir;
    const float amb = r->light.ambient, dif = r->light.diffuse;
    const float *lc = r->light.color;
    for (int64_t py = py0; py <= py1; py++) {
        int64_t e0 = e_row[0], e1 = e_row[1], e2 = e_row[2];
        size_t row = (size_t)py * W;
        for (int64_t px = px0; px <= px1; px++) {
            if ((e0 | e1 | e2) >= 0) {
                float b0 = (float)(e0 - bias[0]) * inv_area;
                float b1 = (float)(e1 - bias[1]) * inv_area;
                float b2 = (float)(e2 - bias[2]) * inv_area;
                float iw = b0 * iw0 + b1 * iw1 + b2 * iw2;
                size_t i = row + (size_t)px;
                if (iw > r->zinv[i]) {
                    r->zinv[i] = iw;
                    float nx = b0 * v0->n[0] + b1 * v[1]->n[0] + b2 * v[2]->n[0];
                    float ny = b0 * v0->n[1] + b1 * v[1]->n[1] + b2 * v[2]->n[1];
                    float nz = b0 * v0->n[2] + b1 * v[1]->n[2] + b2 * v[2]->n[2];
                    float len2 = nx * nx + ny * ny + nz * nz;
                    float d = 0.0f;
                    if (len2 > 0) {
                        d = ts.nsign * (nx * ld[0] + ny * ld[1] + nz * ld[2]) / sqrtf(len2);
                        if (d < 0)
                            d = 0;
                    }
                    float s = amb + dif * d;
                    uint8_t *o = r->rgb + 3 * i;
                    float hi = 0.0f; /* added light of the highlight (Blinn 1977) */
                    if (r->spec > 0 && d > 0) {
                        const float *hd = r->hdir;
                        float nh = ts.nsign * (nx * hd[0] + ny * hd[1] + nz * hd[2]) / sqrtf(len2);
                        if (nh > 0)
                            hi = r->spec * dif * powf(nh, r->shininess);
                    }
                    if (ts.vcolor) {
                        float w = 1.0f / iw;
                        for (int k = 0; k < 3; k++) {
                            float c = (b0 * v0->c[k] + b1 * v[1]->c[k] + b2 * v[2]->c[k]) * w;
                            o[k] = hi > 0 ? to_srgb8(r, (c * s + hi) * lc[k])
                                          : to_srgb8(r, c * s * lc[k]);
                        }
                    } else {
                        for (int k = 0; k < 3; k++)
                            o[k] = hi > 0 ? to_srgb8(r, (ts.alb[k] * s + hi) * lc[k])
                                          : to_srgb8(r, ts.alb[k] * s * lc[k]);
                    }
                }
            }
            e0 -= ey[0] * SUB;
            e1 -= ey[1] * SUB;
            e2 -= ey[2] * SUB;
        }
        for (int k = 0; k < 3; k++)
            e_row[k] += ex[k] * SUB;
    }
}

/* Project a camera-space vertex with w >= near. Returns 0 if outside the guard band. */
static int project(const render_t *r, const cvert_t *c, svert_t *s)
{
    float w = -c->p[2];
    float iw = 1.0f / w;
    float u = r->cam.cx + r->cam.fx * c->p[0] * iw;
    float vv = r->cam.cy - r->cam.fy * c->p[1] * iw;
    if (!(fabsf(u) < GUARD_PX && fabsf(vv) < GUARD_PX))
        return 0;
    s->X = (int64_t)lrintf(u * SUB);
    s->Y = (int64_t)lrintf(vv * SUB);
    s->iw = iw;
    for (int k = 0; k < 3; k++) {
        s->n[k] = c->n[k] * iw;
        s->c[k] = c->c[k] * iw;
    }
    return 1;
}

static void lerp_cvert(const cvert_t *a, const cvert_t *b, float t, cvert_t *o)
{
    for (int k = 0; k < 3; k++) {
        o->p[k] = a->p[k] + (b->p[k] - a->p[k]) * t;
        o->n[k] = a->n[k] + (b->n[k] - a->n[k]) * t;
        o->c[k] = a->c[k] + (b->c[k] - a->c[k]) * t;
    }
}

/* Triangle with a vertex nearer than the near plane: clip the polygon to w >= near in camera
 * space (attributes are linear there), then rasterise the 0, 1 or 2 triangles left. */
static void clip_and_raster(render_t *r, const cvert_t *a, const cvert_t *b, const cvert_t *c,
                            int cull, const tri_shade_t *ts)
{
    const cvert_t *in[3] = {a, b, c};
    cvert_t out[4];
    int n = 0;
    float nearw = r->cam.near_cm;
    for (int k = 0; k < 3; k++) {
        const cvert_t *p = in[k], *q = in[(k + 1) % 3];
        float wp = -p->p[2], wq = -q->p[2];
        int pin = wp >= nearw, qin = wq >= nearw;
        if (pin)
            out[n++] = *p;
        if (pin != qin)
            lerp_cvert(p, q, (nearw - wp) / (wq - wp), &out[n++]);
    }
    if (n < 3)
        return;
    svert_t s[4];
    for (int k = 0; k < n; k++) {
        if (-out[k].p[2] < nearw)
            out[k].p[2] = -nearw; /* rounding in the lerp */
        if (!project(r, &out[k], &s[k]))
            return;
    }
    raster_tri(r, &s[0], &s[1], &s[2], cull, ts);
    if (n == 4)
        raster_tri(r, &s[0], &s[2], &s[3], cull, ts);
}

static int grow(render_t *r, int n)
{
    if (n <= r->cap_v)
        return 0;
    int cap = n;
    cvert_t *cv = realloc(r->cv, (size_t)cap * sizeof *cv);
    if (cv)
        r->cv = cv;
    svert_t *sv = realloc(r->sv, (size_t)cap * sizeof *sv);
    if (sv)
        r->sv = sv;
    uint8_t *ok = realloc(r->sv_ok, (size_t)cap);
    if (ok)
        r->sv_ok = ok;
    float *nrm = realloc(r->nrm, (size_t)cap * 3 * sizeof *nrm);
    if (nrm)
        r->nrm = nrm;
    if (!cv || !sv || !ok || !nrm)
        return -1;
    r->cap_v = cap;
    return 0;
}

/* The pose's rotation as a float matrix (util/quat's, normalised, identity for a zero q). */
static void rotation_matrix(const float q[4], float R[9])
{
    double Rd[9];
    quat_to_matrix(q, Rd);
    for (int i = 0; i < 9; i++)
        R[i] = (float)Rd[i];
}

static int tri_material(const render_mesh_t *m, int t, const int32_t *tv)
{
    if (m->tri_material)
        return m->tri_material[t];
    if (m->vertex_material) {
        int a = m->vertex_material[tv[0]], b = m->vertex_material[tv[1]],
            c = m->vertex_material[tv[2]];
        return (b == c && a != b) ? b : a;
    }
    return m->material;
}

/* Each of ids[0..n) (NULL: none given) a material id, or RENDER_EARG naming the first bad one
 * ("WHAT K has material id I (0..N)"). */
static int check_material_ids(const uint8_t *ids, int n, const char *what, char *err,
                              size_t errsz)
{
    for (int k = 0; ids && k < n; k++)
        if (ids[k] >= RENDER_N_MATERIALS)
            return err_fail(err, errsz, RENDER_EARG, "%s %d has material id %d (0..%d)", what, k,
                            ids[k], RENDER_N_MATERIALS - 1);
    return 0;
}

int render_draw_mesh(render_t *r, const render_mesh_t *m, const render_pose_t *pose, char *err,
                     size_t errsz)
{
    int nv = m->n_vertices, nt = m->n_triangles;
    if (nv < 0 || nt < 0 || (nv && !m->vertices) || (nt && !m->triangles)) {
        err_set(err, errsz, "mesh with %d vertices, %d triangles and missing arrays", nv, nt);
        return RENDER_EARG;
    }
    for (int t = 0; t < 3 * nt; t++)
        if (m->triangles[t] < 0 || m->triangles[t] >= nv) {
            err_set(err, errsz, "triangle %d uses vertex %d of %d", t / 3, (int)m->triangles[t],
                    nv);
            return RENDER_EARG;
        }
    if (!m->tri_material && !m->vertex_material &&
        (m->material < 0 || m->material >= RENDER_N_MATERIALS)) {
        err_set(err, errsz, "material id %d (0..%d)", m->material, RENDER_N_MATERIALS - 1);
        return RENDER_EARG;
    }
    if (check_material_ids(m->tri_material, nt, "triangle", err, errsz) ||
        check_material_ids(m->vertex_material, nv, "vertex", err, errsz))
        return RENDER_EARG;
    if (grow(r, nv)) {
        err_set(err, errsz, "out of memory for %d vertices", nv);
        return RENDER_ENOMEM;
    }
    /* Normals in model coordinates: given, or area-weighted face sums. */
    const float *N = m->normals;
    if (!N) {
        float *acc = r->nrm;
        memset(acc, 0, (size_t)nv * 3 * sizeof *acc);
        for (int t = 0; t < nt; t++) {
            const int32_t *tv = m->triangles + 3 * t;
            const float *a = m->vertices + 3 * tv[0], *b = m->vertices + 3 * tv[1],
                        *c = m->vertices + 3 * tv[2];
            float u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            float w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            float fn[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                           u[0] * w[1] - u[1] * w[0]};
            for (int k = 0; k < 3; k++)
                for (int d = 0; d < 3; d++)
                    acc[3 * tv[k] + d] += fn[d];
        }
        N = acc;
    }
    float R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, T[3] = {0, 0, 0};
    if (pose) {
        rotation_matrix(pose->rotation, R);
        memcpy(T, pose->translation, sizeof T);
    }
    float nearw = r->cam.near_cm;
    for (int i = 0; i < nv; i++) {
        const float *p = m->vertices + 3 * i, *n = N + 3 * i;
        cvert_t *c = &r->cv[i];
        for (int k = 0; k < 3; k++) {
            c->p[k] = R[3 * k] * p[0] + R[3 * k + 1] * p[1] + R[3 * k + 2] * p[2] + T[k];
            c->n[k] = R[3 * k] * n[0] + R[3 * k + 1] * n[1] + R[3 * k + 2] * n[2];
            c->c[k] = m->vertex_rgb ? srgb_to_linear(fminf(fmaxf(m->vertex_rgb[3 * i + k], 0), 1))
                                    : 0.0f;
        }
        /* 0: behind the near plane (clip), 1: projected, 2: outside the guard band (drop) */
        if (!(isfinite(c->p[0]) && isfinite(c->p[1]) && isfinite(c->p[2])))
            r->sv_ok[i] = 2;
        else if (-c->p[2] < nearw)
            r->sv_ok[i] = 0;
        else
            r->sv_ok[i] = project(r, c, &r->sv[i]) ? 1 : 2;
    }
    int cull = !m->two_sided;
    for (int t = 0; t < nt; t++) {
        const int32_t *tv = m->triangles + 3 * t;
        int mat = tri_material(m, t, tv);
        tri_shade_t ts = {{r->albedo[mat][0], r->albedo[mat][1], r->albedo[mat][2]},
                          m->vertex_rgb != NULL, 1.0f};
        uint8_t o0 = r->sv_ok[tv[0]], o1 = r->sv_ok[tv[1]], o2 = r->sv_ok[tv[2]];
        if (o0 == 1 && o1 == 1 && o2 == 1)
            raster_tri(r, &r->sv[tv[0]], &r->sv[tv[1]], &r->sv[tv[2]], cull, &ts);
        else if (o0 != 2 && o1 != 2 && o2 != 2)
            clip_and_raster(r, &r->cv[tv[0]], &r->cv[tv[1]], &r->cv[tv[2]], cull, &ts);
    }
    return RENDER_OK;
}

/* ---------- occluders ---------- */

/* An occluder's vertex, normal and triangle arrays drawn as one mesh of one material. */
static int draw_arrays(render_t *r, const float *v, const float *n, int nv, const int32_t *tri,
                       int nt, int material, const render_pose_t *pose)
{
    render_mesh_t m = {0};
    m.n_vertices = nv;
    m.vertices = v;
    m.n_triangles = nt;
    m.triangles = tri;
    m.normals = n;
    m.material = material;
    return render_draw_mesh(r, &m, pose, NULL, 0);
}

int render_draw_box(render_t *r, const render_pose_t *pose, const float half[3], int material)
{
    /* 6 faces x 4 vertices so that each face is lit flat. */
    float v[72], n[72];
    int32_t tri[36];
    int nv = 0, ntri = 0;
    for (int axis = 0; axis < 3; axis++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            int u = (axis + 1) % 3, w = (axis + 2) % 3;
            /* corners ordered CCW when seen from outside (along +sgn*axis) */
            float cu[4] = {-1, 1, 1, -1}, cw[4] = {-1, -1, 1, 1};
            int base = nv;
            for (int k = 0; k < 4; k++) {
                float p[3];
                p[axis] = (float)sgn * half[axis];
                p[u] = cu[k] * half[u];
                p[w] = cw[k] * half[w] * (float)sgn;
                memcpy(v + 3 * nv, p, sizeof p);
                n[3 * nv] = n[3 * nv + 1] = n[3 * nv + 2] = 0;
                n[3 * nv + axis] = (float)sgn;
                nv++;
            }
            int32_t q[6] = {base, base + 1, base + 2, base, base + 2, base + 3};
            memcpy(tri + 3 * ntri, q, sizeof q);
            ntri += 2;
        }
    return draw_arrays(r, v, n, nv, tri, ntri, material, pose);
}

#define CAP_SEG 20   /* around the axis */
#define CAP_RING 6   /* per hemisphere, pole excluded */

/* A capsule: all points within radius of the segment a-b (camera coordinates, cm); the
 * hand's palm and fingers. */
static int render_draw_capsule(render_t *r, const float a[3], const float b[3], float radius,
                               int material)
{
    if (!(radius > 0))
        return RENDER_EARG;
    /* Orthonormal frame (e1, e2, ax) with ax along a->b. */
    float ax[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    float len = sqrtf(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
    if (len > 0)
        for (int k = 0; k < 3; k++)
            ax[k] /= len;
    else
        ax[0] = 0, ax[1] = 1, ax[2] = 0;
    float h[3] = {1, 0, 0};
    if (fabsf(ax[0]) > 0.9f)
        h[0] = 0, h[1] = 1;
    float e1[3] = {h[1] * ax[2] - h[2] * ax[1], h[2] * ax[0] - h[0] * ax[2],
                   h[0] * ax[1] - h[1] * ax[0]};
    float l1 = sqrtf(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    for (int k = 0; k < 3; k++)
        e1[k] /= l1;
    float e2[3] = {ax[1] * e1[2] - ax[2] * e1[1], ax[2] * e1[0] - ax[0] * e1[2],
                   ax[0] * e1[1] - ax[1] * e1[0]};
    /* Rings from the pole at a (-ax) to the pole at b (+ax): latitude -90..0 at a, 0..90 at b. */
    enum { NRING = 2 * (CAP_RING + 1) };
    float v[(NRING * CAP_SEG + 2) * 3], n[(NRING * CAP_SEG + 2) * 3];
    int32_t tri[(NRING - 1) * CAP_SEG * 6 + 2 * CAP_SEG * 3];
    int nv = 0, nt = 0;
    for (int ring = 0; ring < NRING; ring++) {
        int top = ring > CAP_RING;
        int k = top ? ring - CAP_RING - 1 : ring; /* 0..CAP_RING */
        double lat = top ? (double)k / (CAP_RING + 1) * (M_PI / 2)
                         : -(M_PI / 2) + (double)(k + 1) / (CAP_RING + 1) * (M_PI / 2);
        const float *c = top ? b : a;
        for (int s = 0; s < CAP_SEG; s++) {
            double lon = 2 * M_PI * s / CAP_SEG;
            float dir[3];
            for (int d = 0; d < 3; d++)
                dir[d] = (float)(cos(lat) * (cos(lon) * e1[d] + sin(lon) * e2[d]) + sin(lat) * ax[d]);
            for (int d = 0; d < 3; d++) {
                v[3 * nv + d] = c[d] + radius * dir[d];
                n[3 * nv + d] = dir[d];
            }
            nv++;
        }
    }
    int pa = nv, pb = nv + 1;
    for (int d = 0; d < 3; d++) {
        v[3 * pa + d] = a[d] - radius * ax[d];
        n[3 * pa + d] = -ax[d];
        v[3 * pb + d] = b[d] + radius * ax[d];
        n[3 * pb + d] = ax[d];
    }
    nv += 2;
    /* (e1, e2, ax) is right-handed, so increasing lon runs CCW seen from +ax. */
    for (int ring = 0; ring + 1 < NRING; ring++)
        for (int s = 0; s < CAP_SEG; s++) {
            int i0 = ring * CAP_SEG + s, i1 = ring * CAP_SEG + (s + 1) % CAP_SEG;
            int j0 = i0 + CAP_SEG, j1 = i1 + CAP_SEG;
            int32_t q[6] = {i0, i1, j1, i0, j1, j0};
            memcpy(tri + 3 * nt, q, sizeof q);
            nt += 2;
        }
    for (int s = 0; s < CAP_SEG; s++) {
        int i0 = s, i1 = (s + 1) % CAP_SEG;
        int32_t qa[3] = {pa, i1, i0};
        memcpy(tri + 3 * nt++, qa, sizeof qa);
        int base = (NRING - 1) * CAP_SEG;
        int32_t qb[3] = {pb, base + i0, base + i1};
        memcpy(tri + 3 * nt++, qb, sizeof qb);
    }
    return draw_arrays(r, v, n, nv, tri, nt, material, NULL);
}

int render_draw_hand(render_t *r, const render_pose_t *pose, float scale, int material)
{
    if (!(scale > 0))
        return RENDER_EARG;
    float R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, T[3] = {0, 0, 0};
    if (pose) {
        rotation_matrix(pose->rotation, R);
        memcpy(T, pose->translation, sizeof T);
    }
    /* In the hand frame (cm): the palm is a slab (a box) rounded by capsules along its four
     * edges; then the fingers (base, tip, radius) and the thumb. */
    struct { float a[3], b[3], rad; } parts[] = {
        {{-3.3f, -3.6f, 0}, {-3.3f, 3.0f, 0}, 1.15f},   /* palm: index side */
        {{3.3f, -3.6f, 0}, {3.3f, 3.0f, 0}, 1.15f},     /* little-finger side */
        {{-3.3f, -3.6f, 0}, {3.3f, -3.6f, 0}, 1.15f},   /* heel */
        {{-3.3f, 3.0f, 0}, {3.3f, 3.0f, 0}, 1.15f},     /* knuckles */
        {{-3.1f, 3.4f, 0.1f}, {-3.4f, 9.4f, 0.4f}, 0.85f}, /* index */
        {{-1.0f, 3.6f, 0.1f}, {-1.0f, 11.0f, 0.4f}, 0.9f}, /* middle */
        {{1.1f, 3.5f, 0.1f}, {1.2f, 10.4f, 0.4f}, 0.88f},  /* ring */
        {{3.1f, 3.2f, 0.1f}, {3.5f, 8.4f, 0.4f}, 0.78f},   /* little */
        {{-3.6f, -2.4f, 0.6f}, {-7.0f, 2.6f, 1.6f}, 1.0f}, /* thumb */
    };
    render_pose_t palm = {{1, 0, 0, 0}, {T[0], T[1], T[2]}};
    if (pose)
        memcpy(palm.rotation, pose->rotation, sizeof palm.rotation);
    float half[3] = {3.3f * scale, 3.3f * scale, 1.15f * scale};
    palm.translation[0] += R[1] * -0.3f * scale;
    palm.translation[1] += R[4] * -0.3f * scale;
    palm.translation[2] += R[7] * -0.3f * scale;
    if (render_draw_box(r, &palm, half, material) != RENDER_OK)
        return RENDER_EARG;
    int rc = RENDER_OK;
    for (size_t i = 0; i < sizeof parts / sizeof parts[0] && rc == RENDER_OK; i++) {
        float a[3], b[3];
        for (int k = 0; k < 3; k++) {
            a[k] = T[k];
            b[k] = T[k];
            for (int d = 0; d < 3; d++) {
                a[k] += R[3 * k + d] * parts[i].a[d] * scale;
                b[k] += R[3 * k + d] * parts[i].b[d] * scale;
            }
        }
        rc = render_draw_capsule(r, a, b, parts[i].rad * scale, material);
    }
    return rc;
}

/* ---------- output ---------- */

const uint8_t *render_rgb(const render_t *r) { return r->rgb; }

void render_depth_mm(const render_t *r, uint16_t *out)
{
    size_t n = (size_t)r->cam.width * r->cam.height;
    uint16_t lo = r->cam.depth_min_mm, hi = r->cam.depth_max_mm;
    for (size_t i = 0; i < n; i++) {
        float iz = r->zinv[i];
        uint16_t d = 0;
        if (iz > 0) {
            float mm = 10.0f / iz;
            d = mm >= 65534.5f ? 65535 : (uint16_t)lrintf(mm);
            if ((lo && d < lo) || (hi && d > hi))
                d = 0;
        }
        out[i] = d;
    }
}

void render_depth_cm(const render_t *r, float *out)
{
    size_t n = (size_t)r->cam.width * r->cam.height;
    for (size_t i = 0; i < n; i++)
        out[i] = r->zinv[i] > 0 ? 1.0f / r->zinv[i] : 0.0f;
}
