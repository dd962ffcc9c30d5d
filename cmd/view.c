/* view: a person's look at the pipe (issue 11 item 2): the input colour with the landmarks and
 * the tracked mesh over the face, c^v and c^a bars (paper Sec. 5.3, Eq. 1-2), and the animated
 * face (the FACE w_t, q_t of Sec. 5.4) beside it, in a window and/or an MP4 with the stream's
 * sound. Every frame passes through unchanged, so it can sit anywhere in a pipeline. */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "actor/appearance.h"
#include "common/cli.h"
#include "common/face_model.h"
#include "common/opts.h"
#include "image/image.h"
#include "util/err.h"
#include "frame_schema.h"
#include "model/model.h"
#include "render/render.h"
#include "ui/ui.h"
#include "util/clock.h"

typedef struct {
    const char *out, *model, *title, *sound;
    int no_window, panel_w, panel_h;
    double fps;
} options;

static void size_opt(void *opts, const char *opt, const char *v)
{
    options *o = opts;
    int w = 0, h = 0;
    char why[256], q[64];
    (void)opt;
    int rc = cli_size_parse(v, 16, 4096, IMAGE_MAX_PIXELS, &w, &h, why, sizeof why);
    if (!rc && (w % 2 || h % 2))
        snprintf(why, sizeof why, "%s %d is odd", w % 2 ? "width" : "height", w % 2 ? w : h), rc = -1;
    if (rc)
        cli_usage_error("--size wants WxH, even, 16..4096 each (e.g. 640x480), got '%s': %s",
                        err_quote(v, strlen(v), q, sizeof q), why);
    o->panel_w = w;
    o->panel_h = h;
}

/* view has no file arguments: one is refused as an option would be. */
static void no_file(void *o, const char *opt, const char *arg)
{
    (void)o, (void)opt;
    cli_usage_error("unknown option '%s'", arg);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--out", "FILE.mp4", CLI_STR, out, 0, 0,
        "also write the pictures with the stream's sound as an H.264 MP4\n"
        "(through the ffmpeg program); every video frame is drawn"),
    OPT("--sound", "FRAMES", CLI_STR, sound, 0, 0,
        "the MP4's sound from this frame file's AUDIO frames instead of the\n"
        "stream's, read at the end (plp-extract consumes AUDIO: scripts/live\n"
        "tees the source's into a file for this)"),
    OPT("--no-window", NULL, CLI_FLAG, no_window, 0, 0,
        "no window (the default when DISPLAY is unset and --out is given)"),
    OPT("--fps", "F", CLI_DOUBLE, fps, 1, 240,
        "MP4 frame rate (default 30): picture k shows the stream at\n"
        "t0 + k/F, t0 the first frame's time"),
    CLI_OPT_CALL("--size", "WxH", size_opt,
                 "size of each of the two panels when the stream has no COLOR\n"
                 "(default 640x480; COLOR frames set it, the first one fixes it)"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model of the FIT and FACE weights (default\n"
        "$AVFACE_ROOT/data/face.model)"),
    OPT("--title", "T", CLI_STR, title, 0, 0, "window title (default 'avface view')"),
    CLI_OPT_ARGS(no_file),
};
static const cli_cmd_t cmdline = {
    "view: show the pipe: input, landmarks, tracked mesh, c^v / c^a, and the animated face.\n"
    "Usage: view [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Left: the COLOR image, the FIT mesh (model with its w_id, w_exp and pose through the\n"
    "COLOR frame's intrinsics) blended over it, the LANDMARKS points (red where their\n"
    "confidence is below 0.5). Right: the FACE weights and pose on the tracked identity, drawn\n"
    "by the same camera (the FIT's own weights while no FACE has come). Below: bars for c^v\n"
    "(FIT, or MOUTH), c^a (MOUTH), speech = 1 - PSPP silence, and the AUDIO level.\n"
    "Reads any stream: frames it does not draw pass through too. A picture is drawn once a\n"
    "video time is complete: at its FACE frame, or when a later video time begins. While more\n"
    "input is already waiting the window gets at most one picture per 100 ms (so a slow\n"
    "display never holds the pipe); the MP4 gets every one. Closing the window (q, Esc)\n"
    "stops the display, not the stream. Lookahead: none; each frame is passed on and flushed\n"
    "before it is drawn.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.fps = 30;
    o.panel_w = 640;
    o.panel_h = 480;
    o.title = "avface view";
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (o.sound && !o.out)
        cli_usage_error("--sound %s is for the MP4: give --out FILE.mp4 too", o.sound);
    if (o.no_window && !o.out)
        cli_usage_error("--no-window without --out shows nothing: give --out FILE.mp4");
    return o;
}

#define BAR_H 56
#define LATE_US 100000

/* What the picture shows: the latest frame of each kind. */
typedef struct {
    ml_model_t *m;
    uint32_t nv, ni, ne, nt;
    const uint32_t *tri;
    float *verts, *neutral, *mat_id;
    uint8_t *mat;
    int have_mat;

    int pw, ph;                 /* panel size, fixed by the first COLOR frame or --size */
    int fixed;
    uint8_t *color;             /* last COLOR scaled into the panel (pw x ph) */
    int have_color;
    float fx, fy, cx, cy;       /* its intrinsics in panel pixels */
    float sx, sy;               /* COLOR pixels -> panel pixels */
    float *lm, *lm_conf;        /* last LANDMARKS, panel pixels */
    uint32_t n_lm, lm_cap;
    int64_t t_lm;
    frame_fit_t fit;
    int have_fit;
    frame_face_t face;
    int have_face;
    float c_v, c_a, speech, level;
    int have_cv, have_ca, have_speech, have_level;
    uint32_t mouth_source;

    render_t *r;
    float *depth;
    uint8_t *canvas;
    int cw, ch;
} view_t;

static void fit_panel(view_t *v, int w, int h)
{
    v->pw = w;
    v->ph = h;
    v->cw = 2 * w;
    v->ch = h + BAR_H;
    char err[256];
    render_camera_t cam = render_camera_kinect(w, h);
    v->r = render_create(&cam, err, sizeof err);
    v->color = malloc((size_t)w * h * 3);
    v->depth = malloc((size_t)w * h * sizeof *v->depth);
    v->canvas = malloc((size_t)v->cw * v->ch * 3);
    if (!v->r || !v->color || !v->depth || !v->canvas)
        cli_die(EXIT_RUNTIME, "out of memory for %dx%d panels", w, h);
    v->fx = v->fy = cam.fx;
    v->cx = cam.cx;
    v->cy = cam.cy;
    v->sx = v->sy = 1;
    v->fixed = 1;
}

static int finite_all(const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

/* Draw the model with w_id, w_exp under (rot, tr) with the panel's camera into v->r. */
static void draw_model(view_t *v, const float *wid, const float *wexp, const float rot[4],
                       const float tr[3], const render_background_t *bg)
{
    char err[256];
    if (!v->have_mat || memcmp(v->mat_id, wid, v->ni * sizeof *wid)) {
        if (ml_eval(v->m, wid, NULL, v->neutral))
            cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
        if (actor_vertex_materials(v->m, v->neutral, v->mat))
            memset(v->mat, RENDER_MAT_SKIN, v->nv);
        memmove(v->mat_id, wid, v->ni * sizeof *wid); /* wid may be mat_id itself */
        v->have_mat = 1;
    }
    if (ml_eval(v->m, wid, wexp, v->verts))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    render_camera_t cam = *render_camera(v->r);
    if (cam.fx != v->fx || cam.fy != v->fy || cam.cx != v->cx || cam.cy != v->cy) {
        cam.fx = v->fx, cam.fy = v->fy, cam.cx = v->cx, cam.cy = v->cy;
        render_t *r = render_create(&cam, err, sizeof err);
        if (!r)
            cli_die(EXIT_RUNTIME, "COLOR intrinsics fx %g fy %g cx %g cy %g: %s", cam.fx,
                    cam.fy, cam.cx, cam.cy, err);
        render_destroy(v->r);
        v->r = r;
    }
    render_clear(v->r, bg);
    render_mesh_t mesh = {0};
    mesh.n_vertices = (int)v->nv;
    mesh.vertices = v->verts;
    mesh.n_triangles = (int)v->nt;
    mesh.triangles = (const int32_t *)v->tri;
    mesh.vertex_material = v->mat;
    render_pose_t pose;
    memcpy(pose.rotation, rot, sizeof pose.rotation);
    memcpy(pose.translation, tr, sizeof pose.translation);
    if (render_draw_mesh(v->r, &mesh, &pose, err, sizeof err))
        cli_die(EXIT_RUNTIME, "cannot draw the face: %s", err);
}

/* One confidence bar: its label and value above, the bar below, w px wide at (x, y). */
static void bar(view_t *v, int x, int y, int w, const char *label, int have, float value,
                const uint8_t col[3])
{
    static const uint8_t grey[3] = {70, 70, 70}, text[3] = {230, 230, 230};
    char s[48];
    ui_fill_rect(v->canvas, v->cw, v->ch, x, y + 6, w, 12, grey);
    if (have) {
        float f = value < 0 ? 0 : value > 1 ? 1 : value;
        ui_fill_rect(v->canvas, v->cw, v->ch, x, y + 6, (int)lroundf(f * (float)w), 12, col);
        snprintf(s, sizeof s, "%s %.2f", label, value);
    } else {
        snprintf(s, sizeof s, "%s -", label);
    }
    ui_text(v->canvas, v->cw, v->ch, x, y, 0.5, s, text);
}

static void compose_picture(view_t *v, int64_t t_us)
{
    static const uint8_t dark[3] = {24, 24, 28}, green[3] = {60, 230, 90}, red[3] = {240, 60, 50},
                         white[3] = {235, 235, 235}, blue[3] = {70, 150, 255},
                         orange[3] = {255, 160, 40}, violet[3] = {190, 110, 255},
                         cyan[3] = {60, 210, 210};
    int pw = v->pw, ph = v->ph, cw = v->cw, ch = v->ch;
    uint8_t *c = v->canvas;
    ui_fill_rect(c, cw, ch, 0, 0, cw, ch, dark);
    /* Left: input, mesh blended over it, landmarks. */
    if (v->have_color)
        ui_blit(c, cw, ch, 0, 0, pw, ph, v->color, pw, ph);
    else
        ui_text(c, cw, ch, 20, 40, 0.8, "no COLOR", white);
    if (v->have_fit && v->fit.tracked) {
        draw_model(v, v->fit.w_id, v->fit.w_exp, v->fit.rotation, v->fit.translation, NULL);
        render_depth_cm(v->r, v->depth);
        const uint8_t *rr = render_rgb(v->r);
        for (int y = 0; y < ph; y++)
            for (int x = 0; x < pw; x++) {
                size_t k = (size_t)y * pw + x;
                if (v->depth[k] <= 0)
                    continue;
                uint8_t *p = c + ((size_t)y * cw + x) * 3;
                for (int j = 0; j < 3; j++) /* a greenish translucent mesh */
                    p[j] = (uint8_t)((p[j] * 5 + rr[3 * k + j] * 3 + (j == 1 ? 255 : 60) * 2) / 10);
            }
    }
    for (uint32_t i = 0; i < v->n_lm; i++)
        if (fabsf(v->lm[2 * i]) < 1e5f && fabsf(v->lm[2 * i + 1]) < 1e5f) /* drawable */
            ui_circle(c, cw, ch, v->lm[2 * i], v->lm[2 * i + 1], 2,
                      v->lm_conf[i] < 0.5f ? red : green);
    /* Right: the animated face. */
    const float *wid = v->have_fit ? v->fit.w_id : v->mat_id;
    if (v->have_face) {
        render_background_t bg = {0, {0.09f, 0.09f, 0.11f}, 0, 0, 0};
        draw_model(v, wid, v->face.w_exp, v->face.rotation, v->face.translation, &bg);
        ui_blit(c, cw, ch, pw, 0, pw, ph, render_rgb(v->r), pw, ph);
        ui_text(c, cw, ch, pw + 10, 24, 0.7, "FACE", white);
    } else if (v->have_fit && v->fit.tracked) {
        render_background_t bg = {0, {0.09f, 0.09f, 0.11f}, 0, 0, 0};
        draw_model(v, wid, v->fit.w_exp, v->fit.rotation, v->fit.translation, &bg);
        ui_blit(c, cw, ch, pw, 0, pw, ph, render_rgb(v->r), pw, ph);
        ui_text(c, cw, ch, pw + 10, 24, 0.7, "FIT (no FACE yet)", white);
    } else {
        ui_text(c, cw, ch, pw + 20, 40, 0.8, "no face", white);
    }
    /* Bottom: confidences and sound. */
    int bw = (cw - 20) / 4, y = ph + 16; /* bars k at 10 + k bw, bw - 10 wide, rows ph+22..34 */
    bar(v, 10, y, bw - 10, "c^v", v->have_cv, v->c_v, blue);
    bar(v, 10 + bw, y, bw - 10, "c^a", v->have_ca, v->c_a, orange);
    bar(v, 10 + 2 * bw, y, bw - 10, "speech", v->have_speech, v->speech, violet);
    bar(v, 10 + 3 * bw, y, bw - 10, "level", v->have_level, v->level, cyan);
    char s[128];
    snprintf(s, sizeof s, "t %.3f s%s%s", (double)t_us / 1e6,
             v->have_fit && !v->fit.tracked ? "   face lost" : "",
             v->have_ca && v->mouth_source == 1 ? "   mouth: neutral fallback" : "");
    ui_text(c, cw, ch, 10, ph + 50, 0.5, s, white);
}

static int is_video_type(uint16_t t)
{
    return t == FRAME_COLOR || t == FRAME_DEPTH || t == FRAME_LANDMARKS || t == FRAME_FIT ||
           t == FRAME_MOUTH || t == FRAME_FACE;
}

/* Take in one frame's content (decoded; bad frames are errors naming the frame). With apply 0
 * only check it: frames are checked before they pass through, drawn after. One function per
 * frame type, each (view_t, the frame, its index n in the input, apply). */
static void absorb_color(view_t *v, const frame_t *f, long n, int apply)
{
    frame_color_t col;
    CLI_DECODE(color, f, &col, "stdin");
    if (col.width < 2 || col.height < 2 || col.width > 4096 || col.height > 4096)
        cli_die(EXIT_RUNTIME, "input frame %ld: COLOR %ux%u: view shows 2x2 to 4096x4096",
                n, col.width, col.height);
    if (!apply) {
        frame_color_release(&col);
        return;
    }
    if (!v->fixed)
        fit_panel(v, (int)(col.width + col.width % 2), (int)(col.height + col.height % 2));
    ui_blit(v->color, v->pw, v->ph, 0, 0, v->pw, v->ph, col.rgb, (int)col.width,
            (int)col.height);
    float s = (float)v->pw / (float)col.width, sy = (float)v->ph / (float)col.height;
    v->sx = s, v->sy = sy;
    if (col.fx > 0 && col.fy > 0 && isfinite(col.fx) && isfinite(col.fy) &&
        isfinite(col.cx) && isfinite(col.cy)) {
        v->fx = col.fx * s, v->fy = col.fy * sy, v->cx = col.cx * s, v->cy = col.cy * sy;
    } else { /* unknown intrinsics: a 60 degree webcam */
        v->fx = v->fy = 0.5f * (float)v->pw / tanf((float)M_PI / 6);
        v->cx = 0.5f * (float)v->pw, v->cy = 0.5f * (float)v->ph;
    }
    v->have_color = 1;
    v->n_lm = 0; /* landmarks of an older picture are not drawn on this one */
    frame_color_release(&col);
}

static void absorb_landmarks(view_t *v, const frame_t *f, long n, int apply)
{
    frame_landmarks_t lm;
    CLI_DECODE(landmarks, f, &lm, "stdin");
    if (!finite_all(lm.points, 2 * (size_t)lm.n_points))
        cli_die(EXIT_RUNTIME, "input frame %ld: LANDMARKS points are not finite "
                "(upstream facemark?)", n);
    if (!apply) {
        frame_landmarks_release(&lm);
        return;
    }
    if (lm.n_points > v->lm_cap) {
        v->lm = realloc(v->lm, 2 * sizeof *v->lm * lm.n_points);
        v->lm_conf = realloc(v->lm_conf, sizeof *v->lm_conf * lm.n_points);
        if (!v->lm || !v->lm_conf)
            cli_die(EXIT_RUNTIME, "out of memory (%u landmarks)", lm.n_points);
        v->lm_cap = lm.n_points;
    }
    /* Points are in COLOR pixels, the panel may be scaled. */
    for (uint32_t i = 0; i < lm.n_points; i++) {
        v->lm[2 * i] = lm.points[2 * i] * v->sx;
        v->lm[2 * i + 1] = lm.points[2 * i + 1] * v->sy;
        v->lm_conf[i] = lm.confidence[i];
    }
    v->n_lm = lm.n_points;
    v->t_lm = f->t_us;
    frame_landmarks_release(&lm);
}

static void absorb_fit(view_t *v, const frame_t *f, long n, int apply)
{
    frame_fit_t fit;
    CLI_DECODE(fit, f, &fit, "stdin");
    if (fit.n_exp != v->ne || fit.n_id != v->ni)
        cli_die(EXIT_RUNTIME, "FIT frame %ld has %u identity and %u expression weights, the "
                "model %u and %u: a different model? (pass it with -m)", n, fit.n_id,
                fit.n_exp, v->ni, v->ne);
    if (!finite_all(fit.rotation, 4) || !finite_all(fit.translation, 3) ||
        !finite_all(fit.w_id, fit.n_id) || !finite_all(fit.w_exp, fit.n_exp) ||
        !isfinite(fit.c_visual))
        cli_die(EXIT_RUNTIME, "input frame %ld: FIT pose or weights are not finite "
                "(upstream mlfit?)", n);
    if (!apply) {
        frame_fit_release(&fit);
        return;
    }
    if (v->have_fit)
        frame_fit_release(&v->fit);
    v->fit = fit;
    v->have_fit = 1;
    v->c_v = fit.c_visual;
    v->have_cv = 1;
}

static void absorb_face(view_t *v, const frame_t *f, long n, int apply)
{
    frame_face_t face;
    CLI_DECODE(face, f, &face, "stdin");
    if (face.n_exp != v->ne)
        cli_die(EXIT_RUNTIME, "FACE frame %ld has %u expression weights, the model %u: a "
                "different model? (pass it with -m)", n, face.n_exp, v->ne);
    if (!finite_all(face.rotation, 4) || !finite_all(face.translation, 3) ||
        !finite_all(face.w_exp, face.n_exp))
        cli_die(EXIT_RUNTIME, "input frame %ld: FACE pose or weights are not finite "
                "(upstream compose?)", n);
    if (!apply) {
        frame_face_release(&face);
        return;
    }
    if (v->have_face)
        frame_face_release(&v->face);
    v->face = face;
    v->have_face = 1;
}

static void absorb_mouth(view_t *v, const frame_t *f, long n, int apply)
{
    (void)n;
    frame_mouth_t mo;
    CLI_DECODE(mouth, f, &mo, "stdin");
    if (!apply) {
        frame_mouth_release(&mo);
        return;
    }
    if (isfinite(mo.c_audio)) {
        v->c_a = mo.c_audio;
        v->have_ca = 1;
    }
    if (!v->have_fit && isfinite(mo.c_visual)) {
        v->c_v = mo.c_visual;
        v->have_cv = 1;
    }
    v->mouth_source = mo.source;
    frame_mouth_release(&mo);
}

static void absorb_pspp(view_t *v, const frame_t *f, long n, int apply)
{
    (void)n;
    frame_pspp_t p;
    CLI_DECODE(pspp, f, &p, "stdin");
    if (!apply) {
        frame_pspp_release(&p);
        return;
    }
    if (isfinite(p.silence)) {
        v->speech = 1 - p.silence;
        v->have_speech = 1;
    }
    frame_pspp_release(&p);
}

static void absorb(view_t *v, const frame_t *f, long n, int apply)
{
    switch (f->type) {
    case FRAME_COLOR: absorb_color(v, f, n, apply); break;
    case FRAME_LANDMARKS: absorb_landmarks(v, f, n, apply); break;
    case FRAME_FIT: absorb_fit(v, f, n, apply); break;
    case FRAME_FACE: absorb_face(v, f, n, apply); break;
    case FRAME_MOUTH: absorb_mouth(v, f, n, apply); break;
    case FRAME_PSPP: absorb_pspp(v, f, n, apply); break;
    default: break;
    }
}

/* The loudness bar: RMS of the chunk in dBFS, -60..0 dB mapped to 0..1. */
static void audio_level(view_t *v, const frame_audio_t *a)
{
    double e = 0;
    for (uint32_t i = 0; i < a->n_samples; i++)
        e += (double)a->samples[i] * a->samples[i];
    double db = a->n_samples ? 10 * log10(e / a->n_samples + 1e-12) : -120;
    v->level = (float)((db + 60) / 60);
    v->have_level = 1;
}

/* Where pictures go: the window and/or the MP4 (opened at the first picture or sound). */
typedef struct {
    const options *o;
    view_t *v;
    ui_window_t *win;
    ui_mp4_t *mp4;
    int64_t t0;   /* the first frame's time: picture k shows t0 + k / fps */
    long slot;    /* MP4 pictures written */
    long long last_show_us; /* when the window last got a picture */
    long long last_pump_us; /* ... and its events */
    float *early;          /* sound before the MP4 is opened, from sample early_at */
    size_t early_n, early_cap;
    int64_t early_at;
} out_t;

/* An error exit (cli_die) removes the unfinished MP4 and its temporaries. */
static ui_mp4_t *g_open_mp4;
static void abort_open_mp4(void)
{
    ui_mp4_abort(g_open_mp4);
    g_open_mp4 = NULL;
}

static void open_mp4(out_t *out)
{
    char err[600];
    if (!out->v->fixed)
        fit_panel(out->v, out->o->panel_w, out->o->panel_h);
    out->mp4 = ui_mp4_open(out->o->out, out->v->cw, out->v->ch, out->o->fps, err, sizeof err);
    if (!out->mp4)
        cli_die(EXIT_RUNTIME, "--out %s: %s", out->o->out, err);
    g_open_mp4 = out->mp4;
    if (out->early_n &&
        ui_mp4_audio(out->mp4, out->early_at, out->early, out->early_n, err, sizeof err)) {
        cli_die(EXIT_RUNTIME, "--out %s: %s", out->o->out, err);
    }
    free(out->early);
    out->early = NULL;
    out->early_n = out->early_cap = 0;
}

/* Video time t is complete: draw it for the window (unless running late) and the MP4. */
static void emit(out_t *out, int64_t t)
{
    char err[600];
    view_t *v = out->v;
    if (!v->fixed)
        fit_panel(v, out->o->panel_w, out->o->panel_h);
    /* Behind (more input already waiting): draw at most every 100 ms, so that a slow display
     * never holds the pipe; otherwise draw every picture. */
    int show = 0;
    if (out->win) {
        long long now = avf_wall_us();
        struct pollfd pfd = {0, POLLIN, 0};
        int waiting = poll(&pfd, 1, 0) > 0;
        show = !waiting || now - out->last_show_us >= LATE_US;
        if (show)
            out->last_show_us = now;
    }
    long slots = 0;
    if (out->o->out) {
        double fps = out->o->fps;
        while ((double)(t - out->t0) >= ((double)out->slot - 0.5) * 1e6 / fps)
            out->slot++, slots++;
        if (slots && !out->mp4)
            open_mp4(out);
    }
    if (!show && !slots)
        return;
    compose_picture(v, t);
    for (long k = 0; k < slots; k++)
        if (ui_mp4_picture(out->mp4, v->canvas, err, sizeof err)) {
            cli_die(EXIT_RUNTIME, "--out %s: %s", out->o->out, err);
        }
    if (show) {
        if (!ui_window_show(out->win, v->cw, v->ch, v->canvas, 1)) {
            ui_window_close(out->win);
            out->win = NULL;
        }
        out->last_pump_us = avf_wall_us();
    }
}

static void check_audio(const frame_t *f, long n)
{
    frame_audio_t a;
    CLI_DECODE(audio, f, &a, "stdin");
    int ok = finite_all(a.samples, a.n_samples);
    frame_audio_release(&a);
    if (!ok)
        cli_die(EXIT_RUNTIME, "input frame %ld: AUDIO samples are not finite", n);
}

/* where: the input's name in a message. */
static void take_audio(out_t *out, const frame_t *f, long n, int to_mp4, const char *where)
{
    char err[600];
    frame_audio_t a;
    CLI_DECODE(audio, f, &a, where);
    if (!finite_all(a.samples, a.n_samples))
        cli_die(EXIT_RUNTIME, "input frame %ld: AUDIO samples are not finite", n);
    audio_level(out->v, &a);
    if (to_mp4 && a.n_samples) {
        if (a.sample_rate != 16000)
            cli_die(EXIT_RUNTIME, "AUDIO frame %ld at %u Hz: the pipe's sound is 16000 Hz "
                    "(wav2frames and kinect-grab resample it)", n, a.sample_rate);
        if (f->t_us < out->t0) { /* sound from before the pictures start */
            frame_audio_release(&a);
            return;
        }
        if (f->t_us - out->t0 > 3600LL * 1000000)
            cli_die(EXIT_RUNTIME, "AUDIO frame %ld at t %lld us is more than an hour after the "
                    "stream's start (%lld us): a broken clock?", n, (long long)f->t_us,
                    (long long)out->t0);
        int64_t at = (f->t_us - out->t0) * 16000 / 1000000;
        if (!out->mp4) { /* the picture size is not known before the first picture: keep it */
            if (!out->early)
                out->early_at = at;
            size_t need = (size_t)(at - out->early_at) + a.n_samples;
            if (at < out->early_at || need > (size_t)16000 * 600)
                cli_die(EXIT_RUNTIME, "AUDIO frame %ld: more than 10 minutes of sound before "
                        "the first picture", n);
            out->early = cli_grow(out->early, &out->early_cap, need, sizeof *out->early,
                                  "for the sound");
            if (need > out->early_n) {
                memset(out->early + out->early_n, 0, (need - out->early_n) * sizeof *out->early);
                out->early_n = need;
            }
            memcpy(out->early + (at - out->early_at), a.samples, a.n_samples * sizeof *a.samples);
            frame_audio_release(&a);
            return;
        }
        if (ui_mp4_audio(out->mp4, at, a.samples, a.n_samples, err, sizeof err)) {
            cli_die(EXIT_RUNTIME, "--out %s: %s", out->o->out, err);
        }
    }
    frame_audio_release(&a);
}

int main(int argc, char **argv)
{
    cli_init("view");
    options o = parse_cmdline(argc, argv);
    char err[600];
    ui_window_t *win = NULL;
    if (!o.no_window) {
        win = ui_window_open(o.title, err, sizeof err);
        if (!win && !o.out)
            cli_die(EXIT_RUNTIME, "%s: run it on a desktop, or write a file with --out "
                    "FILE.mp4", err);
    }
    if (o.out && ui_mp4_check(o.out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--out %s: %s", o.out, err);
    atexit(abort_open_mp4);
    view_t v = {0};
    v.m = cli_face_model(o.model, NULL);
    v.nv = ml_n_vertices(v.m), v.ni = ml_n_id(v.m), v.ne = ml_n_exp(v.m);
    v.tri = ml_triangles(v.m, &v.nt);
    v.verts = malloc((3 * (size_t)v.nv + 1) * sizeof *v.verts);
    v.neutral = malloc((3 * (size_t)v.nv + 1) * sizeof *v.neutral);
    v.mat_id = calloc(v.ni + 1, sizeof *v.mat_id);
    v.mat = malloc(v.nv + 1);
    if (!v.verts || !v.neutral || !v.mat_id || !v.mat)
        cli_die(EXIT_RUNTIME, "out of memory");

    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    out_t out = {&o, &v, win, NULL, 0, 0, 0, 0, NULL, 0, 0, 0};
    int64_t pending = INT64_MIN, last = INT64_MIN;
    int started = 0;
    long n = 0;
    for (;;) {
        /* Between pictures the window still wants its events (it is laid out and painted
         * then): at most every 30 ms, when a frame comes. */
        if (out.win && avf_wall_us() - out.last_pump_us >= 30000) {
            if (!ui_window_pump(out.win, 1)) {
                ui_window_close(out.win);
                out.win = NULL;
            }
            out.last_pump_us = avf_wall_us();
        }
        int got = cli_read(rd, &f);
        if (got) {
            if (f.type == FRAME_AUDIO)
                check_audio(&f, n);
            else
                absorb(&v, &f, n, 0);
            cli_check_write(wr, frame_write_frame(wr, &f), "frame");
            cli_flush(wr);
            if (!started)
                out.t0 = f.t_us, started = 1;
        }
        /* A video time is complete at its FACE, or when a later one starts, or at the end. */
        int video = got && is_video_type(f.type);
        if (pending != INT64_MIN && (!got || f.type == FRAME_END || (video && f.t_us > pending))) {
            emit(&out, pending);
            last = pending, pending = INT64_MIN;
        }
        if (!got)
            break;
        if (f.type == FRAME_AUDIO)
            take_audio(&out, &f, n, o.out && !o.sound, "stdin");
        else
            absorb(&v, &f, n, 1);
        n++;
        if (video && f.t_us > last) {
            pending = f.t_us;
            if (f.type == FRAME_FACE) {
                emit(&out, pending);
                last = pending, pending = INT64_MIN;
            }
        }
    }
    cli_close_writer(wr);
    if (out.mp4 && o.sound) {
        FILE *fp = fopen(o.sound, "rb");
        if (!fp) {
            cli_die(EXIT_RUNTIME, "--sound %s: cannot open it: %s", o.sound, strerror(errno));
        }
        frame_reader_t *sr = cli_reader_open(fileno(fp), o.sound);
        long k = 0;
        while (cli_read(sr, &f))
            if (f.type == FRAME_AUDIO)
                take_audio(&out, &f, k++, 1, o.sound);
        cli_reader_close(sr);
        fclose(fp);
    }
    g_open_mp4 = NULL; /* ui_mp4_close frees it whatever happens */
    if (out.mp4 && ui_mp4_close(out.mp4, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--out %s: %s", o.out, err);
    if (o.out && !out.mp4)
        cli_die(EXIT_RUNTIME, "--out %s: the stream had no frames to draw", o.out);
    ui_window_close(out.win);
    cli_reader_close(rd);
    frame_free(&f);
    if (v.have_fit)
        frame_fit_release(&v.fit);
    if (v.have_face)
        frame_face_release(&v.face);
    render_destroy(v.r);
    ml_free(v.m);
    free(v.verts), free(v.neutral), free(v.mat_id), free(v.mat), free(v.color), free(v.depth);
    free(v.canvas), free(v.lm), free(v.lm_conf), free(out.early);
    return EXIT_OK;
}
