/* render: FIT/FACE frames (pose + weights) -> rendered COLOR + DEPTH frames or PNG/EXR files. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "actor/appearance.h"
#include "common/cli.h"
#include "common/opts.h"
#include "common/face_model.h"
#include "frame_schema.h"
#include "image/image.h"
#include "model/model.h"
#include "render/render.h"

typedef struct {
    const char *model, *w_id, *png_dir, *exr_dir;
    int width, height, frames;
    double fx, fy, cx, cy, wall_cm;
} options;


#define OPT(...) CLI_OPT(options, __VA_ARGS__)
#define OPT_SHOWN(...) CLI_OPT_SHOWN(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--width", "N", CLI_INT, width, 1, 16384, "image width (default 640)"),
    OPT("--height", "N", CLI_INT, height, 1, 16384, "image height (default 480)"),
    OPT_SHOWN("--fx", "F", CLI_DOUBLE, fx, 1e-3, 1e6, "--fx F, --fy F",
              "focal lengths in px (default 525 each, Kinect v1 at 640x480)"),
    OPT("--fy", "F", CLI_DOUBLE, fy, 1e-3, 1e6, NULL),
    OPT_SHOWN("--cx", "F", CLI_DOUBLE, cx, -1e6, 1e6, "--cx F, --cy F",
              "principal point in px (default width/2, height/2)"),
    OPT("--cy", "F", CLI_DOUBLE, cy, -1e6, 1e6, NULL),
    OPT("--w-id", "a,b,...", CLI_STR, w_id, 0, 0,
        "identity weights for FACE frames (the first ones, the rest 0;\n"
        "default the average identity); FIT frames carry their own"),
    OPT("--wall-cm", "D", CLI_DOUBLE, wall_cm, 0, 1e5,
        "textured wall at D cm behind the camera's view (default 150;\n"
        "0 = black background, no depth)"),
    OPT("--png-dir", "DIR", CLI_STR, png_dir, 0, 0,
        "write DIR/NNNNNN.png (RGB) per rendered frame, N from 0"),
    OPT("--exr-dir", "DIR", CLI_STR, exr_dir, 0, 0,
        "write DIR/NNNNNN.exr (depth: channel Z, float metres, 0 = none)"),
    OPT("--frames", NULL, CLI_FLAG, frames, 0, 0,
        "emit COLOR/DEPTH frames even with --png-dir/--exr-dir"),
};
static const cli_cmd_t cmdline = {
    "render: draw the face of each FIT or FACE frame as a Kinect-like RGB-D camera sees it.\n"
    "Usage: render [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Every input frame passes through unchanged; after each FACE frame and each tracked FIT\n"
    "frame (tracked = 1) come a COLOR and a DEPTH frame with its timestamp, unless files are\n"
    "written instead. Depth is mm along the optical axis, 0 = no reading (Kinect range\n"
    "400-8000 mm). No lookahead: output follows input frame by frame.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.width = 640;
    o.height = 480;
    o.fx = o.fy = 525;
    o.cx = o.cy = -1;
    o.wall_cm = 150;
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unknown option '%s'", argv[pos[0]]);
    if (o.cx < 0)
        o.cx = o.width / 2.0;
    if (o.cy < 0)
        o.cy = o.height / 2.0;
    if (!o.png_dir && !o.exr_dir)
        o.frames = 1;
    /* Before any allocation: the image must fit one COLOR frame (16384x16384 would take 3 GB
     * and half a minute before the writer refused it). */
    char err[256];
    if (image_check_size("--width x --height", o.width, o.height, err, sizeof err))
        cli_usage_error("%s; make them smaller", err);
    return o;
}

static void check_dir(const char *dir, const char *opt)
{
    struct stat st;
    if (dir && (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)))
        cli_die(EXIT_RUNTIME, "%s '%s' is not a directory (create it first)", opt, dir);
}

/* The model, the renderer and the buffers a rendered frame needs. */
typedef struct {
    const options *o;
    ml_model_t *m;
    const char *mpath;
    uint32_t NV, NI, NE, NT;
    const uint32_t *tri;
    float *w_id, *verts;
    uint8_t *mat;
    float *mat_id; /* the identity mat was derived for */
    int have_mat;
    render_camera_t cam;
    render_t *r;
    render_background_t bg;
    uint16_t *depth;
    long n_out;
} scene_t;

static void scene_open(scene_t *s, const options *o)
{
    char err[512];
    s->o = o;
    s->m = cli_face_model(o->model, &s->mpath);
    s->NV = ml_n_vertices(s->m), s->NI = ml_n_id(s->m), s->NE = ml_n_exp(s->m);
    s->tri = ml_triangles(s->m, &s->NT);
    s->w_id = calloc(s->NI + 1, sizeof *s->w_id);
    s->verts = malloc((3 * (size_t)s->NV + 1) * sizeof *s->verts);
    s->mat = malloc(s->NV + 1);
    /* Materials follow the identity's neutral mesh; re-derived when a FIT frame changes it. */
    s->mat_id = malloc((s->NI + 1) * sizeof *s->mat_id);
    if (!s->w_id || !s->verts || !s->mat || !s->mat_id)
        cli_die(EXIT_RUNTIME, "out of memory");
    if (o->w_id)
        cli_parse_float_list("--w-id", o->w_id, s->w_id, s->NI, -100, 100);
    s->cam = render_camera_kinect(o->width, o->height);
    s->cam.fx = (float)o->fx;
    s->cam.fy = (float)o->fy;
    s->cam.cx = (float)o->cx;
    s->cam.cy = (float)o->cy;
    if (!(s->r = render_create(&s->cam, err, sizeof err)))
        cli_die(EXIT_RUNTIME, "%s", err);
    s->bg = render_background_default();
    s->bg.wall_depth_cm = (float)o->wall_cm;
    if (o->wall_cm <= 0)
        s->bg.color[0] = s->bg.color[1] = s->bg.color[2] = 0;
    size_t npx = (size_t)o->width * o->height;
    if (!(s->depth = malloc(npx * sizeof *s->depth + 1)))
        cli_die(EXIT_RUNTIME, "out of memory for a %dx%d image", o->width, o->height);
}

static void scene_close(scene_t *s)
{
    render_destroy(s->r);
    ml_free(s->m);
    free(s->w_id), free(s->verts), free(s->mat), free(s->mat_id), free(s->depth);
}

/* Draw the face (identity wid, expression wexp) at pose and write it out: PNG, EXR and/or
 * COLOR + DEPTH frames at t_us. n_in names the input frame in a message. */
static void scene_draw(scene_t *s, const float *wid, const float *wexp, const render_pose_t *pose,
                       int64_t t_us, long n_in, frame_writer_t *wr)
{
    const options *o = s->o;
    char err[512];
    if (!s->have_mat || memcmp(s->mat_id, wid, s->NI * sizeof *wid)) {
        if (ml_eval(s->m, wid, NULL, s->verts))
            cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
        if (actor_vertex_materials(s->m, s->verts, s->mat))
            cli_die(EXIT_RUNTIME, "the face model '%s' has no landmarks to place lips "
                    "and brows", s->mpath);
        memcpy(s->mat_id, wid, s->NI * sizeof *wid);
        s->have_mat = 1;
    }
    if (ml_eval(s->m, wid, wexp, s->verts))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
    render_clear(s->r, &s->bg);
    render_mesh_t mesh = {0};
    mesh.n_vertices = (int)s->NV;
    mesh.vertices = s->verts;
    mesh.n_triangles = (int)s->NT;
    mesh.triangles = (const int32_t *)s->tri;
    mesh.vertex_material = s->mat;
    if (render_draw_mesh(s->r, &mesh, pose, err, sizeof err))
        cli_die(EXIT_RUNTIME, "input frame %ld: %s", n_in, err);
    render_depth_mm(s->r, s->depth);
    const render_camera_t *cam = &s->cam;
    image_intrinsics_t intr = {o->width, o->height, cam->fx, cam->fy, cam->cx, cam->cy};
    char path[4096];
    if (o->png_dir) {
        snprintf(path, sizeof path, "%s/%06ld.png", o->png_dir, s->n_out);
        if (image_png_write_rgb(path, o->width, o->height, render_rgb(s->r), err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
    }
    if (o->exr_dir) {
        snprintf(path, sizeof path, "%s/%06ld.exr", o->exr_dir, s->n_out);
        if (image_exr_write_depth_mm(path, o->width, o->height, s->depth, &intr, err,
                                     sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
    }
    if (o->frames) {
        frame_color_t c = {(uint32_t)o->width, (uint32_t)o->height, cam->fx, cam->fy, cam->cx,
                           cam->cy, (uint8_t *)render_rgb(s->r)};
        frame_depth_t d = {(uint32_t)o->width, (uint32_t)o->height, cam->fx, cam->fy, cam->cx,
                           cam->cy, s->depth};
        cli_check_write(wr, frame_color_write(wr, t_us, &c, err, sizeof err), "COLOR");
        cli_check_write(wr, frame_depth_write(wr, t_us, &d, err, sizeof err), "DEPTH");
    }
    s->n_out++;
}

int main(int argc, char **argv)
{
    cli_init("render");
    options o = parse_cmdline(argc, argv);
    check_dir(o.png_dir, "--png-dir");
    check_dir(o.exr_dir, "--exr-dir");
    scene_t s = {0};
    scene_open(&s, &o);
    const uint32_t NI = s.NI, NE = s.NE;
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    long n_in = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        cli_check_write(wr, frame_write_frame(wr, &f), "frame");
        render_pose_t pose;
        if (f.type == FRAME_FIT) {
            frame_fit_t fit;
            CLI_DECODE(fit, &f, &fit, "stdin");
            if (fit.n_exp != NE || fit.n_id != NI)
                cli_die(EXIT_RUNTIME, "FIT frame %ld has %u identity and %u expression weights, "
                        "the model %u and %u: a different model? (pass it with -m)", n_in - 1,
                        fit.n_id, fit.n_exp, NI, NE);
            memcpy(pose.rotation, fit.rotation, sizeof pose.rotation);
            memcpy(pose.translation, fit.translation, sizeof pose.translation);
            if (fit.tracked)
                scene_draw(&s, fit.w_id, fit.w_exp, &pose, f.t_us, n_in - 1, wr);
            frame_fit_release(&fit);
        } else if (f.type == FRAME_FACE) {
            frame_face_t face;
            CLI_DECODE(face, &f, &face, "stdin");
            if (face.n_exp != NE)
                cli_die(EXIT_RUNTIME, "FACE frame %ld has %u expression weights, the model %u: "
                        "a different model? (pass it with -m)", n_in - 1, face.n_exp, NE);
            memcpy(pose.rotation, face.rotation, sizeof pose.rotation);
            memcpy(pose.translation, face.translation, sizeof pose.translation);
            scene_draw(&s, s.w_id, face.w_exp, &pose, f.t_us, n_in - 1, wr);
            frame_face_release(&face);
        }
        cli_flush(wr);
    }
    cli_close_writer(wr);
    cli_reader_close(rd);
    frame_free(&f);
    scene_close(&s);
    return EXIT_OK;
}
