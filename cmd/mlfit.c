/* mlfit: COLOR, DEPTH, LANDMARKS -> FIT (paper Sec. 5.1 visual tracking; c^v of Eq. 2).
 * Landmarks of point set 0 (iBUG 68), 1 (MediaPipe 468, through data/face-mediapipe.map), 2
 * (MediaPipe 468 with facemark --refine-lips's lips, through data/face-mediapipe-lips.map) or 3
 * (set 2 and facemark --refine-eyes's refined eyes: fitted as set 2, the eyes give eyeBlink,
 * lib/fit/blink.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/camera_check.h"
#include "common/cli.h"
#include "common/face_model.h"
#include "common/opts.h"
#include "fit/blink.h"
#include "fit/fit.h"
#include "frame/sync.h"
#include "frame_schema.h"
#include "model/model.h"
#include "util/clock.h"

typedef struct {
    const char *model, *w_id, *map, *map_lips, *cv_model, *cue_trace, *mouth_prior,
        *pose_oracle, *exp_map, *exp_map_lips, *cv_model_lips;
    int drop, stats, depth_sigma_given;
    double depth_sigma_mm;
    fit_opts_t fit; /* the tracker's options, parsed in place */
    fit_blink_params_t blink; /* point set 3's eyeBlink (lib/fit/blink.h) */
} options;

/* mlfit reads frames on stdin: any other argument is an unknown option, as a mistyped one. */
static void no_positional(void *opts, const char *opt, const char *arg)
{
    (void)opts, (void)opt;
    cli_usage_error("unknown option '%s'", arg);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--map", "FILE", CLI_STR, map, 0, 0,
        "MediaPipe -> face model map for point set 1 (default\n"
        "$AVFACE_ROOT/data/face-mediapipe.map; read at the first such frame)"),
    OPT("--map-lips", "FILE", CLI_STR, map_lips, 0, 0,
        "the map for point set 2, the mesh with facemark --refine-lips's\n"
        "refined lips (default $AVFACE_ROOT/data/face-mediapipe-lips.map, made\n"
        "by mlcorrespond --refine-lips; read at the first such frame)"),
    OPT("--no-depth", NULL, CLI_SET, fit.use_depth, 0, 0,
        "colour-only: ignore DEPTH frames, fit the 2D landmarks under\n"
        "perspective (lower c^v); also the mode when no DEPTH arrives"),
    OPT("--w-id", "a,b,...", CLI_STR, w_id, 0, 0,
        "known identity weights (the first ones, the rest 0): no identity fit"),
    OPT("--id-frames", "N", CLI_INT, fit.id_frames, 1, 1000,
        "neutral frames at the start for the identity fit (default 3)"),
    OPT("--iterations", "N", CLI_INT, fit.iterations, 1, 100,
        "pose/expression alternations per frame (default 4)"),
    OPT("--id-reg", "L", CLI_FLOAT, fit.id_reg, 0, 1e6,
        "Tikhonov weight on the identity weights (default 0.1; half of it\n"
        "without depth)"),
    OPT("--exp-reg", "L", CLI_FLOAT, fit.exp_reg, 0, 1e6,
        "Tikhonov weight on the expression weights (default 5; colour-only\n"
        "--exp-reg-2d)"),
    OPT("--smooth", "L", CLI_FLOAT, fit.smooth, 0, 1e6,
        "temporal weight on the change of expression weights (default 1)"),
    OPT("--sym-reg", "L", CLI_FLOAT, fit.sym_reg, 0, 1e6,
        "prior on left/right differences of paired shapes (default 10)"),
    OPT("--pair-reg", "L", CLI_FLOAT, fit.pair_reg, 0, 1e6,
        "prior against opposing shapes both active, e.g. mouthLeft and\n"
        "mouthRight (default 2)"),
    OPT("--free-close", NULL, CLI_SET, fit.close_le_jaw, 0, 0,
        "let mouthClose exceed jawOpen (default: mouthClose <= jawOpen, as\n"
        "on real faces: alone it pushes the lips into each other)"),
    OPT("--occ-trust", "F", CLI_FLOAT, fit.occ_trust, 0, 1,
        "fraction of the mouth seen below which the mouth expression is\n"
        "held (default 0.75; 0 = never hold)"),
    OPT("--hold-decay", "F", CLI_FLOAT, fit.hold_decay, 0, 1,
        "per frame, a held mouth relaxes by this factor towards the rest\n"
        "expression (default 0.95, about 0.7 s at 30 fps)"),
    OPT("--max-step", "W", CLI_FLOAT, fit.max_step, 0, 1,
        "largest change of an expression weight per frame (default 0.3;\n"
        "0 = none)"),
    OPT("--id-joint", "N", CLI_INT, fit.id_joint, 0, 20,
        "identity frames: N passes fitting the expression and the identity\n"
        "with it, for a speaker who does not start neutral (default 4; 0 =\n"
        "the paper's neutral-start identity fit)"),
    OPT("--id-closed", "G", CLI_FLOAT, fit.id_closed, 0, 1,
        "if the identity frames' lips were apart (the detector's inner-lip\n"
        "gap over the mouth width >= G), fit the identity again, once, on\n"
        "the first later frames whose gap is below G (a speaker who starts\n"
        "mid-word; default 0.06; 0 = off)"),
    OPT("--id-closed-run", "N", CLI_INT, fit.id_closed_run, 1, 1000,
        "with --id-closed: a later frame counts as closed after N closed\n"
        "frames in a row (a pause rather than a bilabial; default 3)"),
    OPT("--id-open", "G", CLI_FLOAT, fit.id_open, 0, 1,
        "with --id-closed: the identity frames' lips count as apart at a gap\n"
        ">= G (default 0.15; 0: the --id-closed G)"),
    CLI_OPT_SHOWN(options, "--id-joint-pairs", "N", CLI_INT, fit.id_joint_pairs, 0, 2,
                  "--id-joint-pairs N ",
                  "in those passes opposing pairs (mouthLeft/Right, jawLeft/Right,\n"
                  "mouthSmile/Frown; 2: also jawOpen/mouthClose) count by their\n"
                  "difference only, what both share is left to the identity (a wider\n"
                  "mouth, a longer chin: no bias at rest); 0 = the whole expression\n"
                  "(default 2)"),
    CLI_OPT_SHOWN(options, "--mouth-prior", "FILE", CLI_STR, mouth_prior, 0, 0,
                  "--mouth-prior FILE ",
                  "the learned prior on the mouth and jaw weights (default\n"
                  "$AVFACE_ROOT/data/fit-mouth-prior.txt, made by\n"
                  "scripts/train-mouth-prior from the true weights of renders of both\n"
                  "coarticulation models); 'none': no prior"),
    OPT("--prior-reg", "L", CLI_FLOAT, fit.prior_reg, 0, 1e6,
        "its weight with depth (default 10; 0 = off)"),
    OPT("--prior-adapt", "K", CLI_FLOAT, fit.prior_adapt, 0, 100,
        "the prior's mean pulls by K times the last frame's mouth activity\n"
        "over the mean's, at most fully: a resting mouth is not pulled open\n"
        "(default 2; 0 = always fully)"),
    OPT("--prior-reg-2d", "L", CLI_FLOAT, fit.prior_reg_2d, 0, 1e6,
        "its weight colour-only (default 0: off; 30 with --exp-reg-2d 2\n"
        "lowers the mouth error on other looks but biases the rest face)"),
    OPT("--exp-reg-2d", "L", CLI_FLOAT, fit.exp_reg_2d, 0, 1e6,
        "colour-only: the --exp-reg weight (default: --exp-reg)"),
    CLI_OPT_SHOWN(options, "--exp-map-2d", "FILE", CLI_STR, exp_map, 0, 0,
                  "--exp-map-2d FILE ",
                  "colour-only: the FIT's weights (and lip vector) are C w + c, the\n"
                  "map of FILE ('map OUT IN C', 'offset OUT V' lines; default\n"
                  "$AVFACE_ROOT/data/fit-map-2d.txt, made by scripts/train-fit-map\n"
                  "from tuning renders: the pucker and the scale the 2D fit misses,\n"
                  "read off the weights it fits; c^v and the tracking keep the\n"
                  "fitted ones; adopted by bench.d/fit-colour11.sh); 'none': off"),
    OPT("--exp-map-2d-lips", "FILE", CLI_STR, exp_map_lips, 0, 0,
        "colour-only, point set 2: its own output map (default\n"
        "$AVFACE_ROOT/data/fit-map-2d-lips.txt, made by scripts/train-fit-map\n"
        "on facemark --refine-lips fits); 'none': off"),
    OPT("--exp-gain-2d", "K", CLI_FLOAT, fit.exp_gain_2d, 0, 10,
        "colour-only: the FIT's mouth weights (and lip vector) are the\n"
        "fitted ones times K, at most 1 (the 2D fit's mouth is too small;\n"
        "c^v and the tracking keep the fitted ones; default 1: off)"),
    OPT("--lip-wt-2d", "W", CLI_FLOAT, fit.lip_wt_2d, 0, 100,
        "colour-only: weight of the mouth landmarks (default 1)"),
    OPT("--lip-wt", "W", CLI_FLOAT, fit.lip_wt, 0, 100,
        "with depth: weight of the mouth landmarks (default 1)"),
    OPT("--depth-wt", "W", CLI_FLOAT, fit.depth_wt, 0, 100,
        "with depth: weight of the depth samples against the landmarks per\n"
        "frame (default 0.5)"),
    OPT("--mouth-depth-wt", "W", CLI_FLOAT, fit.mouth_depth_wt, 0, 1000,
        "with depth: depth samples on the lips count this many times more\n"
        "(default 4)"),
    OPT("--pose-depth-wt", "W", CLI_FLOAT, fit.pose_depth_wt, 0, 100,
        "with depth: --depth-wt in the pose half of each alternation only\n"
        "(default: --depth-wt)"),
    OPT("--cv-recover", "N", CLI_INT, fit.cv_recover, 0, 1000,
        "c^v ramps up over N frames after a held mouth or a re-initialised\n"
        "pose, while the expression converges (default 20; 0 = off)"),
    /* in mm, the tracker's field in cm: converted after the parse when given */
    {"--depth-sigma-mm", "S", CLI_DOUBLE, offsetof(options, depth_sigma_mm), 0.01, 100,
     "depth noise at 1 m for c^v, growing as distance^2 (default 1.5)", NULL,
     "--depth-sigma-mm S ", NULL, 1 + offsetof(options, depth_sigma_given)},
    OPT("--cv-model", "FILE", CLI_STR, cv_model, 0, 0,
        "the learned c^v (default $AVFACE_ROOT/data/fit-cv.txt, made by\n"
        "scripts/train-cv): a logistic model on the mouth misfit (Eq. 2),\n"
        "the mouth seen, the detector's mouth confidences, pose and\n"
        "recovery, so that c^v is the probability that the fitted mouth is\n"
        "right; 'none': Eq. 2 times the mouth seen, ramped by --cv-recover"),
    OPT("--cv-model-lips", "FILE", CLI_STR, cv_model_lips, 0, 0,
        "point set 2 (facemark --refine-lips): its own learned c^v (default\n"
        "$AVFACE_ROOT/data/fit-cv-lips.txt when that file exists, else\n"
        "--cv-model's; made by FACEMARK_OPTS=--refine-lips scripts/train-cv);\n"
        "'none': Eq. 2 alone"),
    OPT("--pose-oracle", "FILE", CLI_STR, pose_oracle, 0, 0,
        "diagnosis: the pose is not fitted but read from FILE, lines 't_us\n"
        "qw qx qy qz tx ty tz' (model to camera, cm; e.g. avsynth's truth,\n"
        "test_fit --true-pose), interpolated to each frame's time"),
    OPT("--blink-open", "R", CLI_FLOAT, blink.open, 0.02, 1,
        "point set 3 (facemark --refine-eyes): an open eye's aperture ratio\n"
        "(lid gap over eye width, pose-corrected), the per-user reference's\n"
        "start (default 0.27)"),
    OPT("--blink-start", "F", CLI_FLOAT, blink.start, 0, 2,
        "eyeBlink rises from 0 when the ratio falls below F x the reference\n"
        "(default 0.8)"),
    OPT("--blink-full", "F", CLI_FLOAT, blink.full, 0, 2,
        "... and is 1 at F x the reference, linear between (default 0.5;\n"
        "below --blink-start)"),
    OPT("--blink-adapt", "A", CLI_FLOAT, blink.adapt, 0, 0.5,
        "per-frame relative step of the reference's causal quantile tracker\n"
        "(eyes differ in size; default 0.03, fed only with eyes not closing;\n"
        "0 = the fixed --blink-open)"),
    OPT("--blink-percentile", "P", CLI_FLOAT, blink.pct, 0.01, 0.99,
        "the quantile of the open eye's ratio the reference tracks (default\n"
        "0.5)"),
    OPT("--cue-trace", "FILE", CLI_STR, cue_trace, 0, 0,
        "one line per FIT: t_us tracked c^v and the model's cues"),
    OPT("--drop-input", NULL, CLI_FLAG, drop, 0, 0,
        "do not pass the COLOR, DEPTH and LANDMARKS frames on"),
    OPT("--stats", NULL, CLI_FLAG, stats, 0, 0,
        "at the end, one line on stderr: frames, tracked, and the fit's\n"
        "CPU ms per frame (after the first; frame I/O excluded), and the\n"
        "same over the tracked frames after the identity frames"),
    CLI_OPT_ARGS(no_positional),
};
#undef OPT

static const cli_cmd_t cmdline = {
    "mlfit: fit the multilinear face model to each video frame's landmarks and depth.\n"
    "Usage: mlfit [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "The first --id-frames frames with a face must be neutral: they fix the identity by ICP\n"
    "against their depth (Sec. 5.1), averaged. Each LANDMARKS frame (point set 0, iBUG 68, or\n"
    "1, MediaPipe 468: points on the model's triangles, the 11 outline points left out)\n"
    "with the COLOR frame of its time gives one FIT frame after it, using the DEPTH frame of\n"
    "that time when there is one: pose, w_id, w_exp in [0, 1], the lip vector v_t (mouth\n"
    "vertices on the neutral identity) and c^v = exp(-sum ||v_fit - v_depth||^2) over the lip\n"
    "vertices (Eq. 2, cm; v_fit on the fitted mesh, v_depth the nearest depth point). A lost\n"
    "face (score 0) gives tracked 0, c^v 0 and the last pose; the next face re-initialises.\n"
    "Point set 3 (facemark --refine-eyes: set 2's 468 points, then 2 x 71 refined eye points)\n"
    "is fitted exactly as set 2 from its first 468 points; after the solve, w_exp's\n"
    "eyeBlink_L and eyeBlink_R (the subject's left and right eye) are replaced by each eye's\n"
    "aperture ratio mapped to [0, 1] (--blink-*; no face or eye confidence < 0.5: the last\n"
    "value, decaying to open); no other weight changes.\n"
    "Every input frame passes through (see --drop-input). No lookahead: a FIT follows its\n"
    "LANDMARKS frame at once.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    fit_opts_default(&o.fit);
    fit_blink_default_params(&o.blink);
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (!(o.blink.full < o.blink.start))
        cli_usage_error("--blink-full %g must be below --blink-start %g", o.blink.full,
                        o.blink.start);
    if (o.depth_sigma_given)
        o.fit.depth_sigma_cm = (float)(o.depth_sigma_mm / 10.0);
    return o;
}

/* Decode and check one COLOR or DEPTH frame (exits 1 with one line on a bad one); a COLOR
 * frame's intrinsics go to *cam. */
static void check_image(const frame_t *f, long n, fit_camera_t *cam)
{
    char err[512];
    if (f->type == FRAME_COLOR) {
        frame_color_t c;
        if (frame_color_decode(f, &c, err, sizeof err))
            cli_die(EXIT_RUNTIME, "input frame %ld: bad COLOR frame: %s", n, err);
        float fx = c.fx, fy = c.fy, cx = c.cx, cy = c.cy;
        *cam = (fit_camera_t){(int)c.width, (int)c.height, fx, fy, cx, cy};
        frame_color_release(&c);
        cli_check_intrinsics(n, "COLOR", fx, fy, cx, cy, 1);
        if (!(fx > 0 && fy > 0))
            cli_die(EXIT_RUNTIME, "input frame %ld: COLOR frame without intrinsics (fx, "
                    "fy = 0): mlfit needs a calibrated camera", n);
    } else {
        cli_check_depth_frame(f, n);
    }
}

/* Whether every float of a FIT frame is finite (issue 12: none is ever written otherwise). */
static int all_finite(const float *v, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (!isfinite(v[k]))
            return 0;
    return 1;
}

static int fit_finite(const frame_fit_t *o)
{
    return isfinite(o->c_visual) && isfinite(o->fit_error) && all_finite(o->rotation, 4) &&
           all_finite(o->translation, 3) && all_finite(o->w_id, o->n_id) &&
           all_finite(o->w_exp, o->n_exp) && all_finite(o->lip, 3 * (size_t)o->n_lip);
}

/* A tracker with the options' identity (--w-id) fixed when given: one per session. */
static fit_tracker_t *new_tracker(const ml_model_t *m, const options *o)
{
    char err[512];
    fit_tracker_t *tr = fit_tracker_new(m, &o->fit, err, sizeof err);
    if (!tr)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (o->w_id) {
        float *w = calloc(ml_n_id(m) + 1, sizeof *w);
        if (!w)
            cli_die(EXIT_RUNTIME, "out of memory");
        cli_parse_float_list("--w-id", o->w_id, w, ml_n_id(m), -100, 100);
        if (fit_tracker_set_identity(tr, w))
            cli_die(EXIT_RUNTIME, "out of memory");
        free(w);
    }
    return tr;
}

/* The COLOR and DEPTH matcher of one session (exact time: facemark stamps LANDMARKS with its
 * COLOR frame's time). */
static frame_sync_t *new_sync(void)
{
    frame_sync_t *sync = frame_sync_new(0);
    if (!sync || frame_sync_track(sync, FRAME_COLOR, 1) || frame_sync_track(sync, FRAME_DEPTH, 1))
        cli_die(EXIT_RUNTIME, "out of memory");
    return sync;
}

/* The state of the loop: the session's tracker and matcher, and the run's counters. */
typedef struct {
    const options *o;
    const ml_model_t *m;
    fit_tracker_t *tr;
    frame_sync_t *sync;
    frame_writer_t *wr;
    FILE *cues; /* --cue-trace */
    fit_pose_table_t poses; /* --pose-oracle (n 0: none) */
    fit_camera_t cam;
    uint64_t used_colour_seq; /* one FIT per COLOR/LANDMARKS pair */
    int warned, warned_order, map_set; /* map_set: the point set (1, 2, 3) whose map is in use */
    fit_blink_t blink;   /* point set 3's eyes */
    int blink_l, blink_r; /* the model's eyeBlink_L, eyeBlink_R (-1: none) */
    long n_fit, n_tracked, n_steady; /* n_steady: fitted frames after the identity frames */
    double cpu_ms, cpu_steady_ms;
} loop_t;

/* A session ended (schemas/README.md: the next one restarts the clock): the next starts as if
 * alone — new tracker (identity, smoothing, hold), matcher, camera. */
static void new_session(loop_t *L)
{
    frame_sync_free(L->sync);
    L->sync = new_sync();
    fit_tracker_free(L->tr);
    L->tr = new_tracker(L->m, L->o);
    L->used_colour_seq = UINT64_MAX, L->map_set = 0;
    memset(&L->cam, 0, sizeof L->cam);
    fit_blink_init(&L->blink, &L->o->blink);
}

/* Point sets 1 and 2 need their mesh map (and set 2 its own colour-only output map and c^v
 * model): loaded at the session's first such frame. */
static void set_map(loop_t *L, uint32_t point_set_in)
{
    uint32_t point_set = point_set_in == 3 ? 2 : point_set_in; /* set 3 is set 2 plus the eyes */
    static corr_map_t map;
    static float *exp_map_lips;
    char err[512];
    const char *mp = point_set == 2 ? (L->o->map_lips ? L->o->map_lips
                                                      : cli_root_path("data/face-mediapipe-lips.map"))
                                    : (L->o->map ? L->o->map : cli_root_path("data/face-mediapipe.map"));
    if (corr_load(mp, &map, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (point set %u needs the map: %s FILE; make "
                "face-mediapipe-map rebuilds it)", err, point_set,
                point_set == 2 ? "--map-lips" : "--map");
    if (fit_tracker_set_mesh_map(L->tr, &map, err, sizeof err))
        cli_die(EXIT_RUNTIME, "'%s': %s", mp, err);
    if (point_set == 2) {
        const char *xp = L->o->exp_map_lips ? L->o->exp_map_lips
                                            : cli_root_path("data/fit-map-2d-lips.txt");
        if (!exp_map_lips && strcmp(xp, "none") &&
            !(exp_map_lips = fit_exp_map_load(xp, L->m, err, sizeof err)))
            cli_die(EXIT_RUNTIME, "%s (--exp-map-2d-lips FILE, or none; scripts/train-fit-map "
                    "makes one)", err);
        fit_tracker_set_exp_map_2d(L->tr, exp_map_lips);  /* stays for the process's life */
        /* its own c^v model: --cv-model-lips, else data/fit-cv-lips.txt if there, else set 1's */
        static fit_cv_model_t *cv_lips;
        static int cv_lips_read;
        const char *cp = L->o->cv_model_lips;
        if (!cp && access(cli_root_path("data/fit-cv-lips.txt"), F_OK) == 0)
            cp = cli_root_path("data/fit-cv-lips.txt");
        if (cp && !cv_lips_read && strcmp(cp, "none") && !(cv_lips = fit_cv_load(cp, err, sizeof err)))
            cli_die(EXIT_RUNTIME, "%s (--cv-model-lips FILE, or none for Eq. 2 alone; "
                    "FACEMARK_OPTS=--refine-lips scripts/train-cv makes one)", err);
        cv_lips_read = 1;
        if (cp)
            fit_tracker_set_cv_model(L->tr, cv_lips); /* NULL for none; stays for the process's life */
    }
    L->map_set = (int)point_set_in;
}

/* The model's expression called name, or -1. */
static int find_exp(const ml_model_t *m, const char *name)
{
    for (uint32_t i = 0; i < ml_n_exp(m); i++)
        if (!strcmp(ml_expr_name(m, i), name))
            return (int)i;
    return -1;
}

/* Write the FIT of result r at time t_us (and its cues to --cue-trace); blink: point set 3's
 * eyeBlink_L, eyeBlink_R in place of the fit's, or NULL. */
static void write_fit(loop_t *L, int64_t t_us, const fit_result_t *r, const float *blink, long n)
{
    char err[512];
    frame_fit_t out = {0};
    float w[256];
    out.tracked = (uint32_t)r->tracked;
    memcpy(out.rotation, r->rotation, sizeof out.rotation);
    memcpy(out.translation, r->translation, sizeof out.translation);
    out.c_visual = r->c_visual;
    out.fit_error = r->fit_error;
    out.n_id = ml_n_id(L->m), out.w_id = (float *)r->w_id;
    out.n_exp = ml_n_exp(L->m), out.w_exp = (float *)r->w_exp;
    if (blink && out.n_exp <= 256) {
        /* a copy: the tracker keeps its own weights (the next frame's start), untouched */
        memcpy(w, r->w_exp, out.n_exp * sizeof *w);
        if (L->blink_l >= 0)
            w[L->blink_l] = blink[0];
        if (L->blink_r >= 0)
            w[L->blink_r] = blink[1];
        out.w_exp = w;
    }
    out.n_lip = r->n_lip, out.lip = (float *)r->lip;
    if (!fit_finite(&out))
        cli_die(EXIT_RUNTIME, "input frame %ld: the fit gave a non-finite value (not "
                "written); check the LANDMARKS and COLOR frames before it", n);
    cli_check_write(L->wr, frame_fit_write(L->wr, t_us, &out, err, sizeof err), "FIT");
    if (L->cues) {
        fprintf(L->cues, "%lld %d %.5f", (long long)t_us, r->tracked, r->c_visual);
        for (int k = 0; k < FIT_N_CUES; k++)
            fprintf(L->cues, " %.5g", r->cues[k]);
        fputc('\n', L->cues);
    }
}

/* One LANDMARKS frame f (decoded: lm, input frame n): fit it with the COLOR (and DEPTH) of its
 * time and write the FIT. */
static void fit_frame(loop_t *L, const frame_t *f, const frame_landmarks_t *lm, long n)
{
    char err[512];
    const frame_t *cf = frame_sync_at(L->sync, FRAME_COLOR, f->t_us, 0);
    if (!cf || cf->t_us != f->t_us || cf->seq == L->used_colour_seq) {
        if (!L->warned)
            cli_warn("LANDMARKS at %lld us has no COLOR frame of its time: skipped "
                     "(warned once)", (long long)f->t_us);
        L->warned = 1;
        return;
    }
    L->used_colour_seq = cf->seq;
    uint32_t ps = lm->point_set;
    if (ps > 3 && lm->n_points)
        cli_die(EXIT_RUNTIME, "LANDMARKS at %lld us: landmark point set %u not 0 (iBUG 68), 1 "
                "(MediaPipe 468), 2 (MediaPipe 468 with refined lips) or 3 (set 2 with the "
                "refined eyes)", (long long)f->t_us, ps);
    if (ps == 2 && lm->n_points && lm->n_points != 468)
        cli_die(EXIT_RUNTIME, "LANDMARKS at %lld us: point set 2 needs 468 landmarks, not %u",
                (long long)f->t_us, lm->n_points);
    if (ps == 3 && lm->n_points && lm->n_points != 468 + 2 * FACEDET_N_EYE)
        cli_die(EXIT_RUNTIME, "LANDMARKS at %lld us: point set 3 needs %d landmarks (468 + 2 x "
                "%d eye points), not %u", (long long)f->t_us, 468 + 2 * FACEDET_N_EYE,
                FACEDET_N_EYE, lm->n_points);
    if (ps >= 1 && ps <= 3 && lm->n_points) {
        if (!L->map_set)
            set_map(L, ps);
        else if ((uint32_t)L->map_set != ps)
            cli_die(EXIT_RUNTIME, "LANDMARKS at %lld us: point set %u after point set %d in one "
                    "session (one detector per stream; an END between them starts a new session)",
                    (long long)f->t_us, ps, L->map_set);
    }
    /* point set 2 is the mesh (set 1's geometry) through its own map; set 3 is set 2 and its
     * eyes: the fit sees exactly set 2's 468 points */
    fit_landmarks_t in = {ps >= 2 ? 1 : ps, lm->score, ps == 3 && lm->n_points ? 468 : lm->n_points,
                          lm->points, lm->confidence};
    const frame_t *df = !L->o->fit.use_depth ? NULL : frame_sync_at(L->sync, FRAME_DEPTH, f->t_us, 0);
    frame_depth_t depth = {0};
    int have_depth = df && df->t_us == f->t_us;
    if (have_depth && frame_depth_decode(df, &depth, err, sizeof err))
        cli_die(EXIT_RUNTIME, "DEPTH frame at %lld us: %s", (long long)df->t_us, err);
    fit_depth_t dep = {{(int)depth.width, (int)depth.height, depth.fx, depth.fy, depth.cx,
                        depth.cy}, depth.depth_mm};
    fit_result_t r;
    if (L->poses.n) {
        float q[4], T[3];
        fit_pose_table_at(&L->poses, f->t_us, q, T);
        fit_tracker_fix_pose(L->tr, q, T);
    }
    double t0 = avf_thread_cpu_s();
    if (fit_tracker_frame(L->tr, &L->cam, &in, have_depth ? &dep : NULL, &r, err, sizeof err))
        cli_die(EXIT_RUNTIME, "input frame %ld: %s", n, err);
    double ms = (avf_thread_cpu_s() - t0) * 1e3;
    if (L->n_fit++)
        L->cpu_ms += ms;
    if (r.tracked && !r.identity_fitted)
        L->n_steady++, L->cpu_steady_ms += ms;
    L->n_tracked += r.tracked;
    float blink[2], *bp = NULL;
    if (ps == 3) {
        /* after the solve, from the refined eyes (lib/fit/blink.h): output_left_eye is the
         * subject's right eye, so it gives eyeBlink_R */
        float b[2];
        int seen = lm->n_points && r.tracked;
        fit_blink_frame(&L->blink, seen ? (const float(*)[2])(lm->points + 2 * 468) : NULL,
                        seen ? lm->confidence + 468 : NULL, seen ? r.rotation : NULL, b);
        blink[0] = b[1], blink[1] = b[0];
        bp = blink;
    }
    write_fit(L, f->t_us, &r, bp, n);
    if (have_depth)
        frame_depth_release(&depth);
}

/* A COLOR or DEPTH frame into the matcher (a COLOR's intrinsics c_cam become the camera's). */
static void push_image(loop_t *L, const frame_t *f, const fit_camera_t *c_cam)
{
    int rc = frame_sync_push(L->sync, f);
    if (rc == FRAME_ESCHEMA) {
        if (!L->warned_order)
            cli_warn("%s frame at %lld us is older than the previous one: ignored (warned once)",
                     f->type == FRAME_COLOR ? "COLOR" : "DEPTH", (long long)f->t_us);
        L->warned_order = 1;
    } else if (rc) {
        cli_die(EXIT_RUNTIME, "out of memory");
    } else if (f->type == FRAME_COLOR) {
        L->cam = *c_cam; /* the intrinsics of the newest COLOR, the one sync keeps */
    }
}

int main(int argc, char **argv)
{
    cli_init("mlfit");
    options o = parse_cmdline(argc, argv);
    char err[512];
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    fit_cv_model_t *cvm = NULL;
    if (strcmp(o.cv_model ? o.cv_model : "", "none")) {
        const char *cp = o.cv_model ? o.cv_model : cli_root_path("data/fit-cv.txt");
        if (!(cvm = fit_cv_load(cp, err, sizeof err)))
            cli_die(EXIT_RUNTIME, "%s (--cv-model FILE, or none for Eq. 2 alone; scripts/train-cv "
                    "rebuilds data/fit-cv.txt)", err);
        o.fit.cv_model = cvm;
    }
    fit_prior_t *prior = NULL;
    if (strcmp(o.mouth_prior ? o.mouth_prior : "", "none")) {
        const char *pp = o.mouth_prior ? o.mouth_prior : cli_root_path("data/fit-mouth-prior.txt");
        if (!(prior = fit_prior_load(pp, m, err, sizeof err)))
            cli_die(EXIT_RUNTIME, "%s (--mouth-prior FILE, or none; scripts/train-mouth-prior "
                    "makes one)", err);
        o.fit.mouth_prior = prior;
    }
    float *exp_map = NULL;
    if (strcmp(o.exp_map ? o.exp_map : "", "none")) {
        const char *xp = o.exp_map ? o.exp_map : cli_root_path("data/fit-map-2d.txt");
        if (!(exp_map = fit_exp_map_load(xp, m, err, sizeof err)))
            cli_die(EXIT_RUNTIME, "%s (--exp-map-2d FILE, or none; scripts/train-fit-map "
                    "makes one)", err);
        o.fit.exp_map_2d = exp_map;
    }
    loop_t L;
    memset(&L, 0, sizeof L);
    L.o = &o, L.m = m, L.tr = new_tracker(m, &o), L.sync = new_sync();
    fit_blink_init(&L.blink, &o.blink);
    L.blink_l = find_exp(m, "eyeBlink_L"), L.blink_r = find_exp(m, "eyeBlink_R");
    L.wr = cli_writer_open(1);
    L.used_colour_seq = UINT64_MAX;
    char perr[512];
    if (o.pose_oracle && fit_pose_table_load(o.pose_oracle, &L.poses, perr, sizeof perr))
        cli_die(EXIT_RUNTIME, "%s", perr);
    if (o.cue_trace && !(L.cues = fopen(o.cue_trace, "w")))
        cli_die(EXIT_RUNTIME, "cannot write the cue trace '%s'", o.cue_trace);
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_t f;
    frame_init(&f);
    long n_in = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        int consumed = f.type == FRAME_COLOR || f.type == FRAME_DEPTH || f.type == FRAME_LANDMARKS;
        /* Every frame mlfit reads is checked before it is passed on (issue 12: a bad frame is
         * reported where it is, and never forwarded). */
        frame_landmarks_t lm;
        fit_camera_t c_cam = L.cam;
        int image = f.type == FRAME_COLOR || (f.type == FRAME_DEPTH && o.fit.use_depth);
        if (image)
            check_image(&f, n_in - 1, &c_cam);
        if (f.type == FRAME_LANDMARKS) {
            if (frame_landmarks_decode(&f, &lm, err, sizeof err))
                cli_die(EXIT_RUNTIME, "input frame %ld: bad LANDMARKS frame: %s", n_in - 1, err);
            cli_check_landmarks(n_in - 1, lm.score, lm.box, lm.n_points, lm.points,
                                lm.confidence);
        }
        if (!(consumed && o.drop))
            cli_check_write(L.wr, frame_write_frame(L.wr, &f), "frame");
        if (f.type == FRAME_END) {
            new_session(&L);
        } else if (image) {
            push_image(&L, &f, &c_cam);
        } else if (f.type == FRAME_LANDMARKS) {
            fit_frame(&L, &f, &lm, n_in - 1);
            frame_landmarks_release(&lm);
        }
        cli_flush(L.wr);
    }
    cli_close_writer(L.wr);
    if (L.cues && fclose(L.cues))
        cli_die(EXIT_RUNTIME, "cannot write the cue trace '%s'", o.cue_trace);
    if (o.stats)
        fprintf(stderr, "mlfit: %ld FIT frames, %ld tracked, fit %.3f ms per frame (%.3f on the "
                "tracked frames after the identity frames)\n", L.n_fit, L.n_tracked,
                L.n_fit > 1 ? L.cpu_ms / (double)(L.n_fit - 1) : 0.0,
                L.n_steady ? L.cpu_steady_ms / (double)L.n_steady : 0.0);
    cli_reader_close(rd);
    frame_free(&f);
    frame_sync_free(L.sync);
    fit_tracker_free(L.tr);
    fit_pose_table_free(&L.poses);
    fit_prior_free(prior);
    free(exp_map);
    fit_cv_free(cvm);
    ml_free(m);
    return EXIT_OK;
}
