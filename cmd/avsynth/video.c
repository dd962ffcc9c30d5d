/* avsynth video: the RGB-D camera's view of the actor at --fps, as a Kinect would record it
 * (registered colour and depth, noise growing with distance², holes at random and at depth
 * edges), with a hand or box passing over the mouth and the light changing on request. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "actor/appearance.h"
#include "avsynth.h"
#include "image/image.h"
#include "recording/recording.h"
#include "render/render.h"
#include "util/quat.h"
#include "util/rng.h"


void truth_at(const truth_t *t, double time, float rot[4], float trans[3], float *w)
{
    double x = time * 100.0;
    size_t k = x <= 0 ? 0 : (size_t)x;
    if (k + 1 >= t->n_frames) {
        k = t->n_frames ? t->n_frames - 1 : 0;
        memcpy(rot, t->rot + 4 * k, 4 * sizeof(float));
        memcpy(trans, t->trans + 3 * k, 3 * sizeof(float));
        memcpy(w, t->w + (size_t)t->n_exp * k, t->n_exp * sizeof(float));
        return;
    }
    float u = (float)(x - (double)k);
    quat_nlerp(t->rot + 4 * k, t->rot + 4 * (k + 1), u, rot);
    for (int i = 0; i < 3; i++)
        trans[i] = (1 - u) * t->trans[3 * k + i] + u * t->trans[3 * (k + 1) + i];
    const float *a = t->w + (size_t)t->n_exp * k, *b = a + t->n_exp;
    for (uint32_t i = 0; i < t->n_exp; i++)
        w[i] = (1 - u) * a[i] + u * b[i];
}


static double smooth01(double x) { return x <= 0 ? 0 : x >= 1 ? 1 : x * x * (3 - 2 * x); }

/* Occluder centre offset from the mouth (camera cm) at progress u of its pass: in from the
 * lower right, over the mouth, out to the lower left. NULL-like: returns 0 outside. */
static int occluder_offset(const video_opts_t *o, double t, float off[3])
{
    for (int i = 0; i < o->n_occ; i++) {
        double t0 = o->occ[i][0], t1 = o->occ[i][1];
        if (t < t0 || t > t1)
            continue;
        double u = (t - t0) / (t1 - t0);
        double in = smooth01(u / 0.3), out = smooth01((u - 0.7) / 0.3);
        float start[3] = {16, -14, 7}, mid[3] = {1.5f, -0.5f, 5}, end[3] = {-16, -14, 7};
        for (int k = 0; k < 3; k++)
            off[k] = (float)(out > 0 ? mid[k] + out * (end[k] - mid[k]) : start[k] + in * (mid[k] - start[k]));
        return 1;
    }
    return 0;
}

/* The look's steady light: the default's direction unless given, its ambient and diffuse
 * scaled by the level; flat shading puts the same total into ambient alone. */
static render_light_t look_light(const look_t *k)
{
    render_light_t l = render_light_default();
    if (k->light_dir_set)
        memcpy(l.direction, k->light_dir, sizeof l.direction);
    memcpy(l.color, k->light_color, sizeof l.color);
    l.ambient = (float)(l.ambient * k->light_level);
    l.diffuse = (float)(l.diffuse * k->light_level);
    if (k->shading == LOOK_FLAT) {
        l.ambient = (float)((0.35 + 0.7 * 0.6) * k->light_level);
        l.diffuse = 0;
    }
    return l;
}

static render_light_t light_at(const video_opts_t *o, double t)
{
    if (o->look.set) {
        /* the same swing and dimming as below, relative to the look's light */
        render_light_t l = look_light(&o->look);
        if (!o->light_set || t < o->light[0] || t > o->light[1])
            return l;
        double u = sin(M_PI * (t - o->light[0]) / (o->light[1] - o->light[0]));
        l.direction[0] = (float)(l.direction[0] - 1.1 * u);
        l.direction[1] = (float)(l.direction[1] - 0.2 * u);
        l.diffuse = (float)(l.diffuse * (1 - 0.5 * u));
        l.ambient = (float)(l.ambient * (1 - 0.43 * u));
        l.color[2] = (float)(l.color[2] * (1.0 - 0.25 * u));
        return l;
    }
    render_light_t l = render_light_default();
    if (!o->light_set || t < o->light[0] || t > o->light[1])
        return l;
    double u = sin(M_PI * (t - o->light[0]) / (o->light[1] - o->light[0]));
    l.direction[0] = (float)(0.3 - 1.1 * u);
    l.direction[1] = (float)(0.4 - 0.2 * u);
    l.diffuse = (float)(0.7 - 0.35 * u);
    l.ambient = (float)(0.35 - 0.15 * u);
    l.color[2] = (float)(1.0 - 0.25 * u); /* warmer, dimmer light */
    return l;
}

/* Kinect-like depth degradation in place. */
static void degrade_depth(uint16_t *d, int w, int h, const video_opts_t *o, rng_t *rng)
{
    uint16_t *src = malloc(sizeof *src * (size_t)w * (size_t)h);
    if (!src)
        return;
    memcpy(src, d, sizeof *src * (size_t)w * (size_t)h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t i = (size_t)y * (size_t)w + (size_t)x;
            if (!src[i])
                continue;
            /* holes where depth jumps (the IR shadow and edge dropouts of structured light) */
            int edge = 0;
            if (x + 1 < w && src[i + 1] && abs((int)src[i + 1] - (int)src[i]) > 30) edge = 1;
            if (y + 1 < h && src[i + (size_t)w] && abs((int)src[i + (size_t)w] - (int)src[i]) > 30) edge = 1;
            if ((edge && rng_uniform(rng) < 0.5) || rng_uniform(rng) < o->depth_holes) {
                d[i] = 0;
                continue;
            }
            double z_m = src[i] / 1000.0;
            double v = src[i] + o->depth_noise_mm * z_m * z_m * rng_normal(rng);
            d[i] = (uint16_t)(v < 1 ? 1 : v > 65535 ? 65535 : lround(v));
        }
    free(src);
}

/* Per-vertex colours for a textured skin: each material's albedo (the look's skin tone for
 * skin), the skin modulated by smooth blotches (three random plane waves over the neutral
 * mesh) and sparse darker freckles. Deterministic for the seed. */
static void skin_colours(const look_t *k, const uint8_t *mat, const float *neutral, uint32_t nv,
                         uint64_t seed, float *rgb)
{
    rng_t r;
    rng_seed(&r, seed * 613 + 29);
    double f[3][3], ph[3];
    for (int i = 0; i < 3; i++) {
        for (int d = 0; d < 3; d++)
            f[i][d] = rng_range(&r, -1.2, 1.2); /* rad/cm: blotches a few cm across */
        ph[i] = rng_range(&r, 0, 2 * M_PI);
    }
    for (uint32_t v = 0; v < nv; v++) {
        float base[3];
        if (mat[v] == RENDER_MAT_SKIN && k->skin_set)
            memcpy(base, k->skin, sizeof base);
        else
            render_material_default(mat[v], base);
        double mod = 1;
        if (mat[v] == RENDER_MAT_SKIN) {
            const float *p = neutral + 3 * v;
            double b = 0;
            for (int i = 0; i < 3; i++)
                b += sin(f[i][0] * p[0] + f[i][1] * p[1] + f[i][2] * p[2] + ph[i]) / 3;
            mod = 1 + 0.25 * k->skin_texture * b;
            if (rng_uniform(&r) < 0.04 * k->skin_texture)
                mod *= 1 - 0.35 * k->skin_texture; /* a freckle */
        } else {
            (void)rng_uniform(&r);
        }
        for (int d = 0; d < 3; d++) {
            double c = base[d] * mod;
            rgb[3 * v + d] = (float)(c < 0 ? 0 : c > 1 ? 1 : c);
        }
    }
}

/* The camera's own look on the colour image, in place: exposure gain in linear light, a
 * Gaussian blur (separable), then sensor noise. */
static void camera_effects(const look_t *k, uint8_t *img, int w, int h, rng_t *rng)
{
    if (k->exposure_ev == 0 && k->blur_px <= 0 && k->noise_sigma <= 0)
        return;
    size_t n = (size_t)w * (size_t)h * 3;
    float *lin = malloc(sizeof(float) * n), *tmp = malloc(sizeof(float) * n);
    if (!lin || !tmp) {
        free(lin), free(tmp);
        return;
    }
    float lut[256];
    for (int i = 0; i < 256; i++) {
        double s = i / 255.0;
        lut[i] = (float)(s <= 0.04045 ? s / 12.92 : pow((s + 0.055) / 1.055, 2.4));
    }
    float gain = (float)pow(2.0, k->exposure_ev);
    for (size_t i = 0; i < n; i++)
        lin[i] = lut[img[i]] * gain;
    if (k->blur_px > 0) {
        int rad = (int)ceil(3 * k->blur_px);
        if (rad > 32)
            rad = 32;
        float ker[65], sum = 0;
        for (int i = -rad; i <= rad; i++)
            sum += ker[i + rad] = (float)exp(-0.5 * i * i / (k->blur_px * k->blur_px));
        for (int i = 0; i <= 2 * rad; i++)
            ker[i] /= sum;
        for (int y = 0; y < h; y++) /* rows, clamped at the border */
            for (int x = 0; x < w; x++)
                for (int c = 0; c < 3; c++) {
                    float a = 0;
                    for (int i = -rad; i <= rad; i++) {
                        int xx = x + i < 0 ? 0 : x + i >= w ? w - 1 : x + i;
                        a += ker[i + rad] * lin[((size_t)y * w + xx) * 3 + c];
                    }
                    tmp[((size_t)y * w + x) * 3 + c] = a;
                }
        for (int y = 0; y < h; y++) /* columns */
            for (int x = 0; x < w; x++)
                for (int c = 0; c < 3; c++) {
                    float a = 0;
                    for (int i = -rad; i <= rad; i++) {
                        int yy = y + i < 0 ? 0 : y + i >= h ? h - 1 : y + i;
                        a += ker[i + rad] * tmp[((size_t)yy * w + x) * 3 + c];
                    }
                    lin[((size_t)y * w + x) * 3 + c] = a;
                }
    }
    for (size_t i = 0; i < n; i++) {
        double l = lin[i] < 0 ? 0 : lin[i] > 1 ? 1 : lin[i];
        double s = l <= 0.0031308 ? 12.92 * l : 1.055 * pow(l, 1 / 2.4) - 0.055;
        double v = 255 * s + (k->noise_sigma > 0 ? k->noise_sigma * rng_normal(rng) : 0);
        img[i] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : lround(v));
    }
    free(lin), free(tmp);
}

/* The occluder over the mouth at time (if one is due then): a box or a hand placed on the
 * posed mouth centre (the mean of the inner lip landmarks 60-67) plus its offset. */
static void draw_occluder(render_t *r, const video_opts_t *o, double time, const float *verts,
                          const uint32_t *lm, const render_pose_t *pose)
{
    float off[3];
    if (!occluder_offset(o, time, off))
        return;
    float mc[3] = {0}, cm[3];
    for (int i = 60; i < 68; i++)
        for (int d = 0; d < 3; d++)
            mc[d] += verts[3 * lm[i] + d] / 8;
    quat_rotate(pose->rotation, mc, cm);
    render_pose_t hp = {{1, 0, 0, 0}, {0}};
    for (int d = 0; d < 3; d++)
        hp.translation[d] = cm[d] + pose->translation[d] + off[d];
    if (o->occluder_box) {
        const float half[3] = {5, 3.5f, 1.5f};
        render_draw_box(r, &hp, half, RENDER_MAT_OBJECT);
    } else {
        /* fingers pointing across the face (towards -x), as a hand over the mouth */
        float ang = 1.45f;
        hp.rotation[0] = cosf(ang / 2), hp.rotation[3] = sinf(ang / 2);
        render_draw_hand(r, &hp, 1.0f, RENDER_MAT_HAND);
    }
}

/* The look's wall, skin, shading and skin texture (*vrgb: per-vertex colours, the caller's
 * to free) set on the renderer. -1 when out of memory. */
static int apply_look(render_t *r, const video_opts_t *o, const uint8_t *mat,
                      const float *neutral, uint32_t nv, render_background_t *bg, float **vrgb)
{
    const look_t *look = &o->look;
    if (look->wall_set)
        memcpy(bg->color, look->wall, sizeof bg->color);
    if (look->skin_set) {
        render_set_material(r, RENDER_MAT_SKIN, look->skin);
        render_set_material(r, RENDER_MAT_HAND, look->skin);
    }
    if (look->shading == LOOK_SPECULAR)
        render_set_specular(r, 0.35f, 24.0f);
    if (look->skin_texture > 0) {
        *vrgb = malloc(sizeof(float) * 3 * nv);
        if (!*vrgb)
            return -1;
        skin_colours(look, mat, neutral, nv, o->seed, *vrgb);
    }
    return 0;
}

int write_video(const ml_model_t *m, const float *w_id, const float *neutral, const truth_t *t,
                const video_opts_t *o, const char *dir, char *err, size_t errsz)
{
    render_camera_t cam = render_camera_kinect(o->width, o->height);
    image_intrinsics_t intr = {cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy};
    /* The recording's camera.json and video.txt (lib/recording): every frame is listed first,
     * the images follow when rendering. */
    recording_writer_t *rw = recording_writer_open(dir, &intr, RECORDING_REPLACE, err, errsz);
    if (!rw)
        return -1;
    double duration = (double)t->n_frames / 100.0;
    long n_video = (long)floor(duration * o->fps);
    for (long k = 0; k < n_video; k++)
        if (recording_writer_list(rw, k, (int64_t)llround(k * 1e6 / o->fps), 1, err, errsz)) {
            recording_writer_close(rw, NULL, 0);
            return -1;
        }
    if (!o->render)
        return recording_writer_close(rw, err, errsz) ? -1 : 0;

    uint32_t nv = ml_n_vertices(m), nt;
    const uint32_t *tri = ml_triangles(m, &nt);
    uint8_t *mat = malloc(nv);
    float *verts = malloc(sizeof(float) * 3 * nv), *w = malloc(sizeof(float) * t->n_exp);
    uint16_t *depth = malloc(sizeof(uint16_t) * (size_t)cam.width * (size_t)cam.height);
    uint8_t *img = malloc((size_t)cam.width * (size_t)cam.height * 3);
    float *vrgb = NULL;
    render_t *r = render_create(&cam, err, errsz);
    int rc = -1;
    if (!mat || !verts || !w || !depth || !img || !r) {
        if (!r)
            goto done;
        snprintf(err, errsz, "out of memory");
        goto done;
    }
    if (actor_vertex_materials(m, neutral, mat)) {
        snprintf(err, errsz, "the face model has no landmarks to place lips and brows");
        goto done;
    }
    render_background_t bg = render_background_default();
    rng_t rng, cam_rng;
    rng_seed(&rng, o->seed * 131 + 7);
    rng_seed(&cam_rng, o->seed * 977 + 3); /* the look's sensor noise: its own stream */
    const look_t *look = &o->look;
    if (look->set && apply_look(r, o, mat, neutral, nv, &bg, &vrgb)) {
        snprintf(err, errsz, "out of memory");
        goto done;
    }
    uint32_t nl;
    const uint32_t *lm = ml_landmarks(m, &nl);
    for (long k = 0; k < n_video; k++) {
        double time = k / o->fps;
        render_pose_t pose;
        truth_at(t, time, pose.rotation, pose.translation, w);
        if (ml_eval(m, w_id, w, verts)) {
            snprintf(err, errsz, "out of memory evaluating the model");
            goto done;
        }
        render_light_t light = light_at(o, time);
        render_set_light(r, &light);
        render_clear(r, &bg);
        render_mesh_t mesh = {(int)nv, verts, (int)nt, (const int32_t *)tri, NULL, NULL, mat,
                              vrgb, RENDER_MAT_SKIN, 0};
        if (render_draw_mesh(r, &mesh, &pose, err, errsz))
            goto done;
        draw_occluder(r, o, time, verts, lm, &pose);
        render_depth_mm(r, depth);
        degrade_depth(depth, cam.width, cam.height, o, &rng);
        const uint8_t *rgb = render_rgb(r);
        if (look->set) {
            memcpy(img, rgb, (size_t)cam.width * (size_t)cam.height * 3);
            camera_effects(look, img, cam.width, cam.height, &cam_rng);
            rgb = img;
        }
        if (recording_writer_images(rw, k, rgb, depth, err, errsz))
            goto done;
        if (o->verbose && (k % 30 == 0 || k + 1 == n_video))
            fprintf(stderr, "avsynth: video frame %ld/%ld\r", k + 1, n_video);
    }
    if (o->verbose)
        fputc('\n', stderr);
    rc = 0;
done:
    if (recording_writer_close(rw, rc ? NULL : err, rc ? 0 : errsz))
        rc = -1;
    render_destroy(r);
    free(mat), free(verts), free(w), free(depth), free(img), free(vrgb);
    return rc;
}
