/* facemark: COLOR -> LANDMARKS (paper Sec. 5.1, the sparse feature points of Fig. 3c).
 * The default detector is the real one: MediaPipe's face detector and 468-point face mesh
 * (lib/facedet), tracked from the previous frame's landmarks and re-detected when lost; all
 * 468 points are passed on (point set 1; mlfit maps them onto the model through
 * data/face-mediapipe.map), or the iBUG 68 picked from them through that map (--points 68);
 * --refine-lips (point set 2) and --refine-eyes (set 3: set 2's 468 and the attention mesh's
 * 2 x 71 refined eye points, for mlfit's eyeBlink) run MediaPipe's attention mesh. The networks give no per-point
 * confidence, so it is the face presence score, lowered for the outline points the detector
 * slides along the silhouette, and 0 where a DEPTH frame of the same time shows something much
 * nearer than the face (an occluder), so mlfit's c^v falls under occlusion. Without a DEPTH
 * frame (a webcam) the mouth points' confidence is lowered instead by lib/facedet/occlusion's
 * colour cue (an online appearance model of the lip ring; issue 10 items 2-3).
 * The simulated detector for synthetic recordings (the ground truth's landmark vertices
 * projected, so that mlfit can be measured without detector error) is its own program,
 * facemark-sim; both run the stage of cmd/common/landmark_stage. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/cli.h"
#include "common/landmark_stage.h"
#include "common/opts.h"
#include "correspond/correspond.h"
#include "facedet/facedet.h"
#include "facedet/occlusion.h"
#include "fit/fit.h"
#include "frame_schema.h"
#include "model/model.h"
#include "util/clock.h"

typedef struct {
    const char *models, *map, *occ_trace, *mesh_trace;
    double outline_conf, occluder_cm, occ_z_on, occ_z_off;
    long points, occ_learn;
    int no_occlusion, refine_lips, attention_mesh, refine_eyes;
} options;

static void opt_points(void *op, const char *opt, const char *val)
{
    options *o = op;
    o->points = cli_parse_long(opt, val, 68, 468);
    if (o->points != 68 && o->points != 468)
        cli_usage_error("--points must be 68 or 468, not %ld", o->points);
}

/* --occlusion-z A:B, 0 < A < B <= 1000. */
static void opt_occlusion_z(void *op, const char *opt, const char *v)
{
    options *o = op;
    char *e1, *e2 = NULL;
    (void)opt;
    o->occ_z_on = strtod(v, &e1);
    if (*e1 == ':')
        o->occ_z_off = strtod(e1 + 1, &e2);
    if (*e1 != ':' || !e2 || e2 == e1 + 1 || *e2 || !(o->occ_z_on > 0) ||
        !(o->occ_z_off > o->occ_z_on) || o->occ_z_off > 1000)
        cli_usage_error("--occlusion-z wants A:B with 0 < A < B <= 1000 (e.g. 3:4.5), "
                        "not '%s'", v);
}

/* An option of the simulated detector, now facemark-sim's (issue 13): one line naming it. */
static void opt_moved(void *op, const char *opt, const char *val)
{
    (void)op, (void)val;
    cli_die(EXIT_USAGE, "%s is facemark-sim's option: the simulated detector is its own program "
            "now (facemark-sim DIR [options] < FRAMES > FRAMES; see facemark-sim --help)", opt);
}

/* facemark takes no positional argument: as any other stray argument, "unknown option". */
static void opt_positional(void *op, const char *opt, const char *val)
{
    (void)op, (void)opt;
    cli_usage_error("unknown option '%s'", val);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    CLI_OPT_CALL("--points", "N", opt_points,
                 "468 (default): point set 1, the whole mesh (mlfit places each point\n"
                 "on the model through the map: the more accurate fit); 68: point\n"
                 "set 0, the iBUG 68 landmarks, each the mesh point the map names\n"
                 "for it (the set facemark-sim gives)"),
    OPT("--models", "DIR", CLI_STR, models, 0, 0,
        "face_detection_short_range.tflite and face_landmark.tflite (and\n"
        "face_landmark_with_attention.tflite for --refine-lips; default\n"
        "$AVFACE_MODELS, else $AVFACE_ROOT/build/models, else build/models;\n"
        "scripts/fetch-face-models)"),
    OPT("--refine-lips", NULL, CLI_FLAG, refine_lips, 0, 0,
        "run MediaPipe's attention mesh (face_landmark_with_attention.tflite\n"
        "in the models directory) instead of the plain one, and replace the\n"
        "x, y of the mesh's 80 lip points with its refined lips (z stays the\n"
        "mesh's): point set 2, which mlfit maps through its own map (they sit\n"
        "elsewhere on the lips than the plain mesh's points; default off)"),
    OPT("--refine-eyes", NULL, CLI_FLAG, refine_eyes, 0, 0,
        "with --refine-lips: also run the attention mesh's two eye\n"
        "sub-networks and append their refined points after the 468, which\n"
        "stay exactly --refine-lips's: point set 3 = 468 + 71 of the model's\n"
        "output_left_eye + 71 of output_right_eye (eyelids and brow; the\n"
        "plain mesh's lids barely move at a blink), from which mlfit reads\n"
        "eyeBlink_L/_R (default off)"),
    OPT("--attention-mesh", NULL, CLI_FLAG, attention_mesh, 0, 0,
        "run the attention mesh but keep its own 468 points (no lip refinement;\n"
        "for comparisons)"),
    OPT("--map", "FILE", CLI_STR, map, 0, 0,
        "MediaPipe -> face model map (default\n$AVFACE_ROOT/data/face-mediapipe.map; "
        "with --refine-lips\n$AVFACE_ROOT/data/face-mediapipe-lips.map)"),
    OPT("--outline-conf", "F", CLI_DOUBLE, outline_conf, 0, 1,
        "confidence factor of the outline points (map err_px > 10: the\n"
        "detector slides them along the silhouette) and of iBUG landmarks\n"
        "whose stand-in point is over 1 cm from them (default 0.3)"),
    OPT("--occluder-cm", "D", CLI_DOUBLE, occluder_cm, 0, 1000,
        "with a DEPTH frame of the same time: a point whose depth is nearer\n"
        "than the median over the face's points by more than D gets\n"
        "confidence 0 (an occluder; default 4)"),
    OPT("--no-occlusion", NULL, CLI_FLAG, no_occlusion, 0, 0,
        "without a DEPTH frame, keep the mouth points' confidence (no colour\n"
        "occlusion cue). The cue (default on, colour-only frames only): the\n"
        "colour contrast between the lips and the skin just outside them at\n"
        "20 places round the mouth (a log ratio per channel, so a change of\n"
        "light cancels), against a model learned on the first\n"
        "--occlusion-learn tracked frames of the session (keep the mouth\n"
        "clear then) and adapted slowly on clear frames; mouth points where\n"
        "the contrast departs from it get a lower confidence, 0 when far off\n"
        "(an occluder of any colour, skin included)"),
    CLI_OPT_SHOWN(options, "--occlusion-learn", "N", CLI_LONG, occ_learn, 1, 100000,
                  "--occlusion-learn N  ", "frames learned before the cue scores (default 20)"),
    CLI_OPT_CALL("--occlusion-z", "A:B", opt_occlusion_z,
                 "ring z-score where the mouth confidence starts to fall / reaches 0\n"
                 "(default 3:4.5)"),
    CLI_OPT_SHOWN(options, "--occlusion-trace", "FILE", CLI_STR, occ_trace, 0, 0,
                  "--occlusion-trace FILE  ",
                  "one line per LANDMARKS frame without depth: t_us, scored (0 =\n"
                  "learning, off or no face), mean ring z, occluded fraction of the ring,\n"
                  "mean confidence factor of the 20 outer-lip points, the cue's\n"
                  "CPU time (us)"),
    CLI_OPT_SHOWN(options, "--mesh-trace", "FILE", CLI_STR, mesh_trace, 0, 0,
                  "--mesh-trace FILE  ",
                  "one line per COLOR frame: t_us, the face presence (0 = no face) and,\n"
                  "with a face, x y z of the 468 mesh points (px; z the mesh's relative\n"
                  "depth, smaller = nearer; scripts/bench.d/fit-meshz.sh)"),
    CLI_OPT_TEXT(NULL, "  Confidence of the other points = the face presence score (the networks "
                       "give none per\n"
                       "  point). score = presence; box = the bounding box of the 468 mesh "
                       "points."),
    /* The simulated detector's spellings, refused with a line naming its program. */
    CLI_OPT_CALL("--simulate", NULL, opt_moved, NULL),
    CLI_OPT_CALL("-m, --model", NULL, opt_moved, NULL),
    CLI_OPT_CALL("--noise-px", NULL, opt_moved, NULL),
    CLI_OPT_CALL("--occlusion-cm", NULL, opt_moved, NULL),
    CLI_OPT_CALL("--min-visible", NULL, opt_moved, NULL),
    CLI_OPT_CALL("--seed", NULL, opt_moved, NULL),
    CLI_OPT_ARGS(opt_positional),
};
static const cli_cmd_t cmdline = {
    "facemark: 2D facial landmarks of each COLOR frame.\n"
    "Usage: facemark [options] < FRAMES > FRAMES\n"
    "Default: the real detector, MediaPipe's face detector and 468-point face mesh (XNNPACK,\n"
    "one thread), tracked from the previous frame's points, re-detected when lost.\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Every input frame passes through. Each COLOR frame is followed by one LANDMARKS frame\n"
    "with its timestamp (schemas/landmarks.frame; point_set 0 = iBUG 68, 1 = MediaPipe 468,\n"
    "2 = MediaPipe 468 with the refined lips of --refine-lips, 3 = set 2's 468 followed by the\n"
    "142 refined eye points of --refine-eyes):\n"
    "score > 0 with the points, or score 0 and no points when no face was found. Lookahead:\n"
    "when a DEPTH frame of the same time follows the COLOR frame it is read (and passed on)\n"
    "first; one of the same time just before it is used too (lib/frame/sync's exact-time\n"
    "match). Exit 1 when the models are missing.\n"
    "The simulated detector of avsynth recordings (ground-truth landmarks, for benchmarks),\n"
    "once facemark --simulate DIR, is its own program: facemark-sim DIR.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    /* The 468-point default: mouth-vertex Avd 0.165 cm against 0.25 cm with the 68
     * (scripts/bench.d/facemark.sh). */
    o.points = 468;
    o.outline_conf = 0.3;
    o.occluder_cm = 4.0;
    o.occ_learn = 20;
    o.occ_z_on = 3;
    o.occ_z_off = 4.5;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    /* Point set 3 extends set 2 so that mlfit fits its first 468 exactly as set 2's. */
    if (o.refine_eyes && !o.refine_lips)
        cli_usage_error("--refine-eyes needs --refine-lips (point set 3 is point set 2's 468 "
                        "points followed by the refined eyes)");
    if (o.refine_eyes && o.points != 468)
        cli_usage_error("--refine-eyes needs the 468-point mesh, not --points %ld", o.points);
    return o;
}

/* ---- the real detector ----------------------------------------------------------------------- */

/* Outline points: the map's reprojection error says the detector slides them along the
 * silhouette (schemas/facemodel-mediapipe.md: above 10 px for exactly those). */
#define OUTLINE_ERR_PX 10.0f
/* An iBUG landmark whose stand-in mesh point is farther than this from it on the mean face
 * (the high jaw points 1 and 2, 3.3 and 1.1 cm) is trusted as little as an outline point. */
#define IBUG_FAR_CM 1.0f

/* The most points of a LANDMARKS frame: point set 3's 468 + 2 x 71. */
#define N_OUT (CORR_N_POINTS + 2 * FACEDET_N_EYE)

typedef struct {
    const options *o;
    facedet_t *fd;
    facedet_track_t track;
    corr_map_t map;
    float pts[2 * N_OUT], conf[N_OUT], all_conf[CORR_N_POINTS];
    float all[2 * CORR_N_POINTS], depth[CORR_N_POINTS], sorted[CORR_N_POINTS];
    occl_t occ;                      /* the colour occlusion cue's model */
    float occ_factor[CORR_N_POINTS];
    FILE *trace;                     /* --occlusion-trace */
    FILE *mtrace;                    /* --mesh-trace */
} real_t;

/* The 20 outer-lip mesh points (the cue's ring), for the trace's mean factor. */
static const int outer_lip[20] = {61,  185, 40,  39,  37,  0,   267, 269, 270, 409,
                                  291, 375, 321, 405, 314, 17,  84,  181, 91,  146};

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Confidence 0 for the points whose depth is much nearer than the median over the face's
 * (non-outline) points: something in front of the face. */
static void mark_occluded(real_t *r, const fit_camera_t *cam, const fit_depth_t *dep)
{
    int n = 0;
    for (int i = 0; i < CORR_N_POINTS; i++) {
        float d;
        r->depth[i] = fit_depth_at(dep, cam, r->all[2 * i], r->all[2 * i + 1], 1, &d) ? d : 0;
        if (r->depth[i] > 0 && r->map.point[i].err_px <= OUTLINE_ERR_PX)
            r->sorted[n++] = r->depth[i];
    }
    if (n < 10)
        return; /* too little depth on the face to judge */
    qsort(r->sorted, (size_t)n, sizeof *r->sorted, cmp_float);
    float median = r->sorted[n / 2];
    for (int i = 0; i < CORR_N_POINTS; i++)
        if (r->depth[i] > 0 && r->depth[i] < median - (float)r->o->occluder_cm)
            r->all_conf[i] = 0;
}

/* The detector of landmark_stage_run: the face mesh tracked onto this frame, its points'
 * confidences lowered for the outline, an occluder in the DEPTH frame or the colour cue. */
static void real_detect(void *ctx, int64_t t_us, const frame_color_t *c, const frame_depth_t *d,
                        frame_landmarks_t *lm)
{
    real_t *r = ctx;
    char err[512];
    facedet_result_t res;
    memset(lm, 0, sizeof *lm);
    lm->point_set = r->o->points == 468 ? (r->o->refine_eyes ? 3 : r->o->refine_lips ? 2 : 1) : 0;
    int found = facedet_track(r->fd, &r->track, c->rgb, (int)c->width, (int)c->height, &res, err,
                              sizeof err);
    if (found < 0)
        cli_die(EXIT_RUNTIME, "frame at %lld us: %s", (long long)t_us, err);
    if (r->mtrace) {
        fprintf(r->mtrace, "%lld %.4f", (long long)t_us, found ? res.mesh.presence : 0.0);
        for (int i = 0; found && i < CORR_N_POINTS; i++)
            fprintf(r->mtrace, " %.3f %.3f %.3f", res.mesh.pts[i][0], res.mesh.pts[i][1],
                    res.mesh.pts[i][2]);
        fputc('\n', r->mtrace);
    }
    if (!found) {
        if (r->trace && !(d && d->fx > 0))
            fprintf(r->trace, "%lld 0 0 0 1 0\n", (long long)t_us);
        return;
    }
    float presence = res.mesh.presence;
    for (int i = 0; i < CORR_N_POINTS; i++) {
        r->all[2 * i] = res.mesh.pts[i][0];
        r->all[2 * i + 1] = res.mesh.pts[i][1];
        r->all_conf[i] = presence * (r->map.point[i].err_px > OUTLINE_ERR_PX
                                         ? (float)r->o->outline_conf : 1.0f);
    }
    if (d && d->fx > 0 && c->fx > 0) {
        fit_camera_t cam = {(int)c->width, (int)c->height, c->fx, c->fy, c->cx, c->cy};
        fit_depth_t dep = {{(int)d->width, (int)d->height, d->fx, d->fy, d->cx, d->cy},
                           d->depth_mm};
        mark_occluded(r, &cam, &dep);
    } else if (!r->o->no_occlusion) {
        /* Colour only: the lip-ring appearance cue (lib/facedet/occlusion.h). */
        occl_result_t occ;
        double c0 = avf_thread_cpu_s();
        if (occl_frame(&r->occ, c->rgb, (int)c->width, (int)c->height,
                       (const float(*)[3])res.mesh.pts, r->occ_factor, &occ) == OCCL_OK)
            for (int i = 0; i < CORR_N_POINTS; i++)
                r->all_conf[i] *= r->occ_factor[i];
        double us = 1e6 * (avf_thread_cpu_s() - c0);
        if (r->trace) {
            double sum = 0;
            for (int k = 0; k < 20; k++)
                sum += r->occ_factor[outer_lip[k]];
            fprintf(r->trace, "%lld %d %.3f %.3f %.3f %.1f\n", (long long)t_us, occ.scored,
                    occ.score, occ.occluded_fraction, sum / 20,
                    us);
        }
    } else if (r->trace) {
        fprintf(r->trace, "%lld 0 0 0 1 0\n", (long long)t_us);
    }
    if (lm->point_set >= 1) {
        memcpy(r->pts, r->all, sizeof r->all);
        memcpy(r->conf, r->all_conf, sizeof r->all_conf);
        lm->n_points = CORR_N_POINTS;
        if (lm->point_set == 3) {
            /* The eyes after the 468, in the model's output order; their confidence is the
             * face presence (no occlusion cue looks at the eyes). A non-finite eye point (the
             * stage would drop the whole frame, mouth included) becomes the mesh's nose tip
             * at confidence 0, so the 468 stay --refine-lips's whatever the eyes give. */
            for (int e = 0; e < 2; e++)
                for (int i = 0; i < FACEDET_N_EYE; i++) {
                    int k = CORR_N_POINTS + e * FACEDET_N_EYE + i;
                    float x = res.mesh.eye[e][i][0], y = res.mesh.eye[e][i][1];
                    int ok = isfinite(x) && isfinite(y);
                    r->pts[2 * k] = ok ? x : r->all[2 * FACEDET_MESH_NOSE_TIP];
                    r->pts[2 * k + 1] = ok ? y : r->all[2 * FACEDET_MESH_NOSE_TIP + 1];
                    r->conf[k] = ok ? presence : 0;
                }
            lm->n_points = N_OUT;
        }
    } else {
        for (int k = 0; k < CORR_N_IBUG; k++) {
            uint32_t i = r->map.ibug[k];
            r->pts[2 * k] = r->all[2 * i];
            r->pts[2 * k + 1] = r->all[2 * i + 1];
            r->conf[k] = r->all_conf[i];
            if (r->map.ibug_dist_cm[k] > IBUG_FAR_CM)
                r->conf[k] *= (float)r->o->outline_conf;
        }
        lm->n_points = CORR_N_IBUG;
    }
    lm->score = presence;
    facedet_box_t box; /* the mesh's extent, whether detected or tracked this frame */
    facedet_box_from_mesh(&res.mesh, &box);
    lm->box[0] = box.x0, lm->box[1] = box.y0;
    lm->box[2] = box.x1 - box.x0, lm->box[3] = box.y1 - box.y0;
    lm->points = r->pts;
    lm->confidence = r->conf;
}

static void real_open(const options *o, real_t *r)
{
    char det[4096], mesh[4096], err[1024];
    const char *map = o->map ? o->map
                             : cli_root_path(o->refine_lips ? "data/face-mediapipe-lips.map"
                                                            : "data/face-mediapipe.map");
    if (corr_load(map, &r->map, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (give the map with --map; make face-mediapipe-map rebuilds it)",
                err);
    const char *dir = o->models;
    if (!dir) {
        dir = getenv("AVFACE_MODELS");
        if (!dir || !*dir)
            dir = cli_root_path("build/models");
    }
    snprintf(det, sizeof det, "%s/face_detection_short_range.tflite", dir);
    int attention = o->refine_lips || o->attention_mesh;
    snprintf(mesh, sizeof mesh, "%s/%s", dir,
             attention ? "face_landmark_with_attention.tflite" : "face_landmark.tflite");
    int rc = facedet_open(det, mesh, &r->fd, err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s%s", err,
                rc == FACEDET_EIO ? " (run scripts/fetch-face-models, or give --models DIR)" : "");
    if (attention && !facedet_has_lips(r->fd))
        cli_die(EXIT_RUNTIME, "%s: not the attention mesh (no 1x1x1x160 lips output)", mesh);
    if (o->refine_lips && facedet_set_refine_lips(r->fd, 1, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (o->refine_eyes && facedet_set_refine_eyes(r->fd, 1, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    facedet_track_reset(&r->track);
    r->o = o;
    occl_params_t op;
    occl_default_params(&op);
    op.init_frames = (int)o->occ_learn;
    op.z_on = (float)o->occ_z_on, op.z_off = (float)o->occ_z_off;
    occl_init(&r->occ, &op);
    if (o->occ_trace && !(r->trace = fopen(o->occ_trace, "w")))
        cli_die(EXIT_RUNTIME, "cannot write the --occlusion-trace file '%s' (check the path)",
                o->occ_trace);
    if (o->mesh_trace && !(r->mtrace = fopen(o->mesh_trace, "w")))
        cli_die(EXIT_RUNTIME, "cannot write the --mesh-trace file '%s' (check the path)",
                o->mesh_trace);
}

int main(int argc, char **argv)
{
    cli_init("facemark");
    options o = parse_cmdline(argc, argv);
    static real_t real;
    real_open(&o, &real);
    landmark_stage_run(real_detect, &real);
    facedet_close(real.fd);
    if (real.trace)
        fclose(real.trace);
    if (real.mtrace && fclose(real.mtrace))
        cli_die(EXIT_RUNTIME, "cannot write the --mesh-trace file '%s' (disk full?)", o.mesh_trace);
    return EXIT_OK;
}
