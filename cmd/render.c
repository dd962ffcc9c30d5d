/* render: FIT/FACE frames (pose + weights) -> rendered COLOR + DEPTH frames or PNG/EXR files. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "actor/appearance.h"
#include "common/cli.h"
#include "common/face_model.h"
#include "frame_schema.h"
#include "image/image.h"
#include "model/model.h"
#include "render/render.h"

static const char usage[] =
    "render: draw the face of each FIT or FACE frame as a Kinect-like RGB-D camera sees it.\n"
    "Usage: render [options] < FRAMES > FRAMES\n"
    "  -m, --model FILE   face model (default $AVFACE_ROOT/data/face.model)\n"
    "  --width N          image width (default 640)\n"
    "  --height N         image height (default 480)\n"
    "  --fx F, --fy F     focal lengths in px (default 525 each, Kinect v1 at 640x480)\n"
    "  --cx F, --cy F     principal point in px (default width/2, height/2)\n"
    "  --w-id a,b,...     identity weights for FACE frames (the first ones, the rest 0;\n"
    "                     default the average identity); FIT frames carry their own\n"
    "  --wall-cm D        textured wall at D cm behind the camera's view (default 150;\n"
    "                     0 = black background, no depth)\n"
    "  --png-dir DIR      write DIR/NNNNNN.png (RGB) per rendered frame, N from 0\n"
    "  --exr-dir DIR      write DIR/NNNNNN.exr (depth: channel Z, float metres, 0 = none)\n"
    "  --frames           emit COLOR/DEPTH frames even with --png-dir/--exr-dir\n"
    "  -h, --help         this text\n"
    "Every input frame passes through unchanged; after each FACE frame and each tracked FIT\n"
    "frame (tracked = 1) come a COLOR and a DEPTH frame with its timestamp, unless files are\n"
    "written instead. Depth is mm along the optical axis, 0 = no reading (Kinect range\n"
    "400-8000 mm). No lookahead: output follows input frame by frame.\n";

typedef struct {
    const char *model, *w_id, *png_dir, *exr_dir;
    int width, height, frames;
    double fx, fy, cx, cy, wall_cm;
} options;


static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.width = 640;
    o.height = 480;
    o.fx = o.fy = 525;
    o.cx = o.cy = -1;
    o.wall_cm = 150;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "-m") || !strcmp(a, "--model")) {
            o.model = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--width")) {
            o.width = (int)cli_parse_long(a, cli_need_arg(argc, argv, &i), 1, 16384);
        } else if (!strcmp(a, "--height")) {
            o.height = (int)cli_parse_long(a, cli_need_arg(argc, argv, &i), 1, 16384);
        } else if (!strcmp(a, "--fx")) {
            o.fx = cli_parse_double(a, cli_need_arg(argc, argv, &i), 1e-3, 1e6);
        } else if (!strcmp(a, "--fy")) {
            o.fy = cli_parse_double(a, cli_need_arg(argc, argv, &i), 1e-3, 1e6);
        } else if (!strcmp(a, "--cx")) {
            o.cx = cli_parse_double(a, cli_need_arg(argc, argv, &i), -1e6, 1e6);
        } else if (!strcmp(a, "--cy")) {
            o.cy = cli_parse_double(a, cli_need_arg(argc, argv, &i), -1e6, 1e6);
        } else if (!strcmp(a, "--w-id")) {
            o.w_id = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--wall-cm")) {
            o.wall_cm = cli_parse_double(a, cli_need_arg(argc, argv, &i), 0, 1e5);
        } else if (!strcmp(a, "--png-dir")) {
            o.png_dir = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--exr-dir")) {
            o.exr_dir = cli_need_arg(argc, argv, &i);
        } else if (!strcmp(a, "--frames")) {
            o.frames = 1;
        } else {
            cli_usage_error("unknown option '%s'", a);
        }
    }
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

int main(int argc, char **argv)
{
    cli_init("render");
    options o = parse_cmdline(argc, argv);
    check_dir(o.png_dir, "--png-dir");
    check_dir(o.exr_dir, "--exr-dir");
    char err[512];
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    uint32_t NV = ml_n_vertices(m), NI = ml_n_id(m), NE = ml_n_exp(m), NT;
    const uint32_t *tri = ml_triangles(m, &NT);
    float *w_id = calloc(NI + 1, sizeof *w_id), *verts = malloc((3 * (size_t)NV + 1) * sizeof *verts);
    uint8_t *mat = malloc(NV + 1);
    if (!w_id || !verts || !mat)
        cli_die(EXIT_RUNTIME, "out of memory");
    if (o.w_id)
        cli_parse_float_list("--w-id", o.w_id, w_id, NI, -100, 100);

    render_camera_t cam = render_camera_kinect(o.width, o.height);
    cam.fx = (float)o.fx;
    cam.fy = (float)o.fy;
    cam.cx = (float)o.cx;
    cam.cy = (float)o.cy;
    render_t *r = render_create(&cam, err, sizeof err);
    if (!r)
        cli_die(EXIT_RUNTIME, "%s", err);
    render_background_t bg = render_background_default();
    bg.wall_depth_cm = (float)o.wall_cm;
    if (o.wall_cm <= 0)
        bg.color[0] = bg.color[1] = bg.color[2] = 0;
    size_t npx = (size_t)o.width * o.height;
    uint16_t *depth = malloc(npx * sizeof *depth + 1);
    if (!depth)
        cli_die(EXIT_RUNTIME, "out of memory for a %dx%d image", o.width, o.height);

    /* Materials follow the identity's neutral mesh; re-derived when a FIT frame changes it. */
    float *mat_id = malloc((NI + 1) * sizeof *mat_id);
    if (!mat_id)
        cli_die(EXIT_RUNTIME, "out of memory");
    int have_mat = 0;

    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    if (!rd || !wr)
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_t f;
    frame_init(&f);
    long n_in = 0, n_out = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        cli_check_write(wr, frame_write_frame(wr, &f), "frame");
        render_pose_t pose;
        const float *wexp = NULL, *wid = w_id;
        frame_fit_t fit = {0};
        frame_face_t face = {0};
        int draw = 0;
        if (f.type == FRAME_FIT) {
            if (frame_fit_decode(&f, &fit, err, sizeof err))
                cli_die(EXIT_RUNTIME, "input frame %ld: bad FIT frame: %s", n_in - 1, err);
            if (fit.n_exp != NE || fit.n_id != NI)
                cli_die(EXIT_RUNTIME, "FIT frame %ld has %u identity and %u expression weights, "
                        "the model %u and %u: a different model? (pass it with -m)", n_in - 1,
                        fit.n_id, fit.n_exp, NI, NE);
            draw = fit.tracked != 0;
            memcpy(pose.rotation, fit.rotation, sizeof pose.rotation);
            memcpy(pose.translation, fit.translation, sizeof pose.translation);
            wexp = fit.w_exp;
            wid = fit.w_id;
        } else if (f.type == FRAME_FACE) {
            if (frame_face_decode(&f, &face, err, sizeof err))
                cli_die(EXIT_RUNTIME, "input frame %ld: bad FACE frame: %s", n_in - 1, err);
            if (face.n_exp != NE)
                cli_die(EXIT_RUNTIME, "FACE frame %ld has %u expression weights, the model %u: "
                        "a different model? (pass it with -m)", n_in - 1, face.n_exp, NE);
            draw = 1;
            memcpy(pose.rotation, face.rotation, sizeof pose.rotation);
            memcpy(pose.translation, face.translation, sizeof pose.translation);
            wexp = face.w_exp;
        }
        if (draw) {
            if (!have_mat || memcmp(mat_id, wid, NI * sizeof *wid)) {
                if (ml_eval(m, wid, NULL, verts))
                    cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
                if (actor_vertex_materials(m, verts, mat))
                    cli_die(EXIT_RUNTIME, "the face model '%s' has no landmarks to place lips "
                            "and brows", mpath);
                memcpy(mat_id, wid, NI * sizeof *wid);
                have_mat = 1;
            }
            if (ml_eval(m, wid, wexp, verts))
                cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
            render_clear(r, &bg);
            render_mesh_t mesh = {0};
            mesh.n_vertices = (int)NV;
            mesh.vertices = verts;
            mesh.n_triangles = (int)NT;
            mesh.triangles = (const int32_t *)tri;
            mesh.vertex_material = mat;
            if (render_draw_mesh(r, &mesh, &pose, err, sizeof err))
                cli_die(EXIT_RUNTIME, "input frame %ld: %s", n_in - 1, err);
            render_depth_mm(r, depth);
            image_intrinsics_t intr = {o.width, o.height, cam.fx, cam.fy, cam.cx, cam.cy};
            char path[4096];
            if (o.png_dir) {
                snprintf(path, sizeof path, "%s/%06ld.png", o.png_dir, n_out);
                if (image_png_write_rgb(path, o.width, o.height, render_rgb(r), err, sizeof err))
                    cli_die(EXIT_RUNTIME, "%s", err);
            }
            if (o.exr_dir) {
                snprintf(path, sizeof path, "%s/%06ld.exr", o.exr_dir, n_out);
                if (image_exr_write_depth_mm(path, o.width, o.height, depth, &intr, err, sizeof err))
                    cli_die(EXIT_RUNTIME, "%s", err);
            }
            if (o.frames) {
                frame_color_t c = {(uint32_t)o.width, (uint32_t)o.height, cam.fx, cam.fy, cam.cx,
                                   cam.cy, (uint8_t *)render_rgb(r)};
                frame_depth_t d = {(uint32_t)o.width, (uint32_t)o.height, cam.fx, cam.fy, cam.cx,
                                   cam.cy, depth};
                cli_check_write(wr, frame_color_write(wr, f.t_us, &c, err, sizeof err), "COLOR");
                cli_check_write(wr, frame_depth_write(wr, f.t_us, &d, err, sizeof err), "DEPTH");
            }
            n_out++;
        }
        if (f.type == FRAME_FIT)
            frame_fit_release(&fit);
        else if (f.type == FRAME_FACE)
            frame_face_release(&face);
        cli_flush(wr);
    }
    cli_close_writer(wr);
    frame_reader_close(rd);
    frame_free(&f);
    render_destroy(r);
    ml_free(m);
    free(w_id), free(verts), free(mat), free(mat_id), free(depth);
    return EXIT_OK;
}
