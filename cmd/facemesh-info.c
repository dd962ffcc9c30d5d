/* facemesh-info: run the face detector and the 468-point face mesh on an image (or every frame
 * of a video, tracking) and print what was found and how long it took. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/cli.h"
#include "common/opts.h"
#include "facedet/facedet.h"
#include "image/image.h"
#include "media/media.h"
#include "util/clock.h"

typedef struct {
    const char *image, *video, *out, *models;
    int repeat;
    int no_track;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--out", "FILE.png", CLI_STR, out, 0, 0,
        "write the image with the box (red), detector keypoints (blue) and mesh\n"
        "points (green); with --video, the last frame that had a face"),
    OPT("--video", "FILE", CLI_STR, video, 0, 0,
        "track through every frame of a video (mesh from the previous frame's\n"
        "landmarks, re-detection when lost) and print the found rate and the\n"
        "mean time per frame"),
    OPT("--no-track", NULL, CLI_FLAG, no_track, 0, 0,
        "with --video: detect afresh on every frame (the detector's own rate)"),
    OPT("--repeat", "N", CLI_INT, repeat, 1, 100000,
        "run the networks N times on an image and report the mean time (1)"),
    OPT("--models", "DIR", CLI_STR, models, 0, 0,
        "where face_detection_short_range.tflite and face_landmark.tflite are\n"
        "(default $AVFACE_MODELS or build/models; scripts/fetch-face-models)"),
};
static const cli_cmd_t cmdline = {
    "facemesh-info: find a face in an image with MediaPipe's face detector and 468-point face\n"
    "mesh (XNNPACK, one thread) and print the box, the scores and the time each network took.\n"
    "Usage: facemesh-info [options] IMAGE.png\n"
    "       facemesh-info [options] --video CLIP.mpg\n"
    "IMAGE: PNG, JPEG, TIFF, BMP, WebP, netpbm, Sun raster, Radiance HDR or JPEG 2000; CLIP: any\n"
    "video FFmpeg reads.\n",
    opt_table, CLI_NOPTS(opt_table), 20,
    "Image output lines: 'image', 'face' (box x0 y0 x1 y1, width, detector score, keypoints) or\n"
    "'face: none', 'mesh' (presence, ROI centre/size/angle, eye/nose/mouth points), 'timing'.\n"
    "Video output: 'video', then 'frames N found N rate R detections N', 'timing' (ms a frame,\n"
    "detector ms a run, mesh ms a frame).\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {NULL, NULL, NULL, NULL, 1, 0};
    int pos[2];
    int n = cli_opts_parse(&cmdline, argc, argv, &o, pos, 2);
    if (n > 1)
        cli_usage_error("one image at most, got '%s' after '%s'", argv[pos[1]], argv[pos[0]]);
    if (n)
        o.image = argv[pos[0]];
    if (!o.image == !o.video)
        cli_usage_error(o.image ? "give an image or --video, not both"
                                : "no image given (or --video CLIP)");
    if (!o.models) {
        o.models = getenv("AVFACE_MODELS");
        if (!o.models || !*o.models)
            o.models = "build/models";
    }
    return o;
}

static void dot(uint8_t *rgb, int w, int h, float x, float y, int r, uint8_t cr, uint8_t cg,
                uint8_t cb)
{
    int cx = (int)floorf(x), cy = (int)floorf(y);
    for (int j = cy - r; j <= cy + r; j++)
        for (int i = cx - r; i <= cx + r; i++)
            if (i >= 0 && j >= 0 && i < w && j < h) {
                uint8_t *p = rgb + ((size_t)j * w + i) * 3;
                p[0] = cr;
                p[1] = cg;
                p[2] = cb;
            }
}

static void draw(uint8_t *rgb, int w, int h, const facedet_result_t *res)
{
    const facedet_box_t *b = &res->box;
    int steps = 200;
    for (int k = 0; k <= steps; k++) {
        float t = (float)k / steps;
        float x = b->x0 + (b->x1 - b->x0) * t, y = b->y0 + (b->y1 - b->y0) * t;
        dot(rgb, w, h, x, b->y0, 0, 255, 0, 0);
        dot(rgb, w, h, x, b->y1, 0, 255, 0, 0);
        dot(rgb, w, h, b->x0, y, 0, 255, 0, 0);
        dot(rgb, w, h, b->x1, y, 0, 255, 0, 0);
    }
    if (res->found)
        for (int i = 0; i < FACEDET_N_MESH; i++)
            dot(rgb, w, h, res->mesh.pts[i][0], res->mesh.pts[i][1], 0, 0, 255, 0);
    for (int k = 0; k < FACEDET_N_KEYPOINTS; k++)
        dot(rgb, w, h, b->kp[k][0], b->kp[k][1], 1, 0, 80, 255);
}

static void write_png(const char *path, int w, int h, const uint8_t *rgb)
{
    char err[512];
    if (image_png_write_rgb(path, w, h, rgb, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--out %s: %s", path, err);
}

static int run_image(const options *o, facedet_t *fd)
{
    char err[512];
    int w, h;
    uint8_t *rgb;
    if (image_png_read_rgb(o->image, &w, &h, &rgb, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    printf("image: %s %dx%d\n", o->image, w, h);
    facedet_result_t res;
    memset(&res, 0, sizeof res);
    double det_ms = 0, mesh_ms = 0;
    int found = 0;
    for (int r = 0; r < o->repeat; r++) {
        double t0 = avf_wall_ms();
        found = facedet_detect(fd, rgb, w, h, &res.box, err, sizeof err);
        det_ms += avf_wall_ms() - t0;
        if (found < 0)
            cli_die(EXIT_RUNTIME, "%s", err);
        if (!found)
            break;
        facedet_roi_t roi;
        facedet_roi_from_box(&res.box, &roi);
        t0 = avf_wall_ms();
        if (facedet_mesh(fd, rgb, w, h, &roi, &res.mesh, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
        mesh_ms += avf_wall_ms() - t0;
    }
    if (!found) {
        printf("face: none\n");
        printf("timing: detector %.2f ms\n", det_ms / o->repeat);
    } else {
        const facedet_box_t *b = &res.box;
        res.found = res.mesh.presence >= FACEDET_MIN_PRESENCE;
        printf("face: box %.1f %.1f %.1f %.1f width %.1f score %.3f keypoints", b->x0, b->y0,
               b->x1, b->y1, b->x1 - b->x0, b->score);
        for (int k = 0; k < FACEDET_N_KEYPOINTS; k++)
            printf(" %.1f,%.1f", b->kp[k][0], b->kp[k][1]);
        printf("\n");
        const facedet_mesh_t *m = &res.mesh;
        printf("mesh: presence %.3f%s roi %.1f %.1f size %.1f angle %.1f deg", m->presence,
               res.found ? "" : " (below 0.5: no face)", m->roi.cx, m->roi.cy, m->roi.size,
               m->roi.angle * 180 / M_PI);
        static const struct { const char *name; int i; } pts[] = {
            {"right_eye", FACEDET_MESH_RIGHT_EYE_OUTER}, {"left_eye", FACEDET_MESH_LEFT_EYE_OUTER},
            {"nose", FACEDET_MESH_NOSE_TIP}, {"upper_lip", FACEDET_MESH_UPPER_LIP},
            {"lower_lip", FACEDET_MESH_LOWER_LIP}, {"chin", FACEDET_MESH_CHIN}};
        for (size_t k = 0; k < sizeof pts / sizeof pts[0]; k++)
            printf(" %s %.1f,%.1f", pts[k].name, m->pts[pts[k].i][0], m->pts[pts[k].i][1]);
        printf("\n");
        printf("timing: detector %.2f ms, mesh %.2f ms (mean of %d)\n", det_ms / o->repeat,
               mesh_ms / o->repeat, o->repeat);
    }
    if (o->out) {
        if (found)
            draw(rgb, w, h, &res);
        write_png(o->out, w, h, rgb);
    }
    free(rgb);
    return EXIT_OK;
}

/* The clip through lib/media (video only). Its frame size is the first frame's (the
 * container's when it has none); a frame of another size is refused. Frames are the handle's,
 * so the one kept for --out is copied before drawing on it. */
static int run_video(const options *o, facedet_t *fd)
{
    char err[512];
    media_opts_t mo = {.want_video = 1};
    media_t *m = media_open(o->video, &mo, err, sizeof err);
    if (!m)
        cli_die(EXIT_RUNTIME, "--video: %s", err);
    media_info_t info;
    media_get_info(m, &info);
    media_video_t f = {0};
    long frames = 0;
    int rc = media_video_next(m, &f, err, sizeof err);
    if (rc < 0)
        cli_die(EXIT_RUNTIME, "--video %s: frame %ld: %s", o->video, frames, err);
    int w = rc ? f.width : info.width, h = rc ? f.height : info.height;
    if (w <= 0 || h <= 0)
        cli_die(EXIT_RUNTIME, "--video: '%s': no frame size", o->video);
    uint8_t *keep = o->out ? malloc((size_t)w * h * 3) : NULL;
    if (o->out && !keep)
        cli_die(EXIT_RUNTIME, "out of memory for %dx%d frames", w, h);
    printf("video: %s %dx%d %.2f fps\n", o->video, w, h, info.fps);
    facedet_track_t tr;
    facedet_track_reset(&tr);
    long found = 0, detections = 0, kept = 0;
    double total_ms = 0, det_ms = 0, mesh_ms = 0;
    for (; rc == 1; rc = media_video_next(m, &f, err, sizeof err)) {
        if (f.width != w || f.height != h) {
            snprintf(err, sizeof err, "video frame size changed from %dx%d to %dx%d", w, h,
                     f.width, f.height);
            rc = MEDIA_EFORMAT;
            break;
        }
        facedet_result_t res;
        if (o->no_track)
            facedet_track_reset(&tr);
        double t0 = avf_wall_ms();
        int found_here = facedet_track(fd, &tr, f.rgb, w, h, &res, err, sizeof err);
        total_ms += avf_wall_ms() - t0;
        if (found_here < 0)
            cli_die(EXIT_RUNTIME, "frame %ld: %s", frames, err);
        frames++;
        found += found_here;
        detections += res.detected;
        det_ms += res.detect_ms;
        mesh_ms += res.mesh_ms;
        if (found_here && keep) {
            memcpy(keep, f.rgb, (size_t)w * h * 3);
            draw(keep, w, h, &res);
            kept = 1;
        }
    }
    if (rc < 0)
        cli_die(EXIT_RUNTIME, "--video %s: frame %ld: %s", o->video, frames, err);
    media_close(m);
    printf("frames %ld found %ld rate %.4f detections %ld\n", frames, found,
           frames ? (double)found / frames : 0.0, detections);
    printf("timing: %.2f ms a frame, detector %.2f ms a run, mesh %.2f ms a frame\n",
           frames ? total_ms / frames : 0.0, detections ? det_ms / detections : 0.0,
           frames ? mesh_ms / frames : 0.0);
    if (o->out) {
        if (!kept)
            cli_die(EXIT_RUNTIME, "--out %s: no frame had a face", o->out);
        write_png(o->out, w, h, keep);
    }
    free(keep);
    return EXIT_OK;
}

int main(int argc, char **argv)
{
    cli_init("facemesh-info");
    options o = parse_cmdline(argc, argv);
    char det[1024], mesh[1024], err[1024];
    snprintf(det, sizeof det, "%s/face_detection_short_range.tflite", o.models);
    snprintf(mesh, sizeof mesh, "%s/face_landmark.tflite", o.models);
    facedet_t *fd;
    int rc = facedet_open(det, mesh, &fd, err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s%s", err,
                rc == FACEDET_EIO ? " (run scripts/fetch-face-models, or give --models DIR)" : "");
    rc = o.video ? run_video(&o, fd) : run_image(&o, fd);
    facedet_close(fd);
    return rc;
}
