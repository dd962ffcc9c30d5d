/* Visual tracking (paper Sec. 5.1): the multilinear face model fitted to sparse 2D landmarks
 * lifted to 3D through a registered depth image, after an identity fit to the depth of the
 * first neutral frame; the lip performance vector v_t (Sec. 3) and the visual confidence c^v_t
 * of Eq. 2 (Sec. 5.3). Also the camera/depth geometry the simulated landmark detector shares.
 *
 * Conventions (schemas/README.md): camera coordinates in cm, +x right, +y up, +z towards the
 * viewer (the camera looks down -z); a camera point (x, y, z) projects to
 * u = cx + fx x / -z, v = cy - fy y / -z (pixels, origin at the top-left corner of the
 * top-left pixel, so pixel (i, j) covers [i, i+1) x [j, j+1)). Poses map model to camera
 * coordinates: p = R(q) m + T, q = (w, x, y, z).
 *
 * lib/ convention: nothing is printed; functions return 0 or a negative AVF_E* code of
 * util/err.h (FIT_E* below are its names here) with a message in the caller's err buffer. */
#ifndef AVFACE_FIT_H
#define AVFACE_FIT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "util/err.h"
#include "util/quat.h" /* quat_rotate, quat_mul: the pose algebra fit uses */

#include "correspond/correspond.h"
#include "model/model.h"

#define FIT_OK AVF_OK
#define FIT_EARG AVF_EARG       /* bad argument (sizes, intrinsics, point set) */
#define FIT_ENOMEM AVF_ENOMEM
#define FIT_EMODEL AVF_EMODEL   /* the face model lacks a vertex set the fit needs */
#define FIT_EIO AVF_EIO         /* a model file cannot be opened */
#define FIT_EFORMAT AVF_EFORMAT /* a model file's line is not what it should be */

/* ---- geometry ---------------------------------------------------------------------------- */

/* Pinhole intrinsics of an image (colour or depth), pixels. */
typedef struct {
    int width, height;
    float fx, fy, cx, cy;
} fit_camera_t;

/* A depth image registered to the colour camera (borrowed: mm is not copied): distance along
 * the optical axis in mm, 0 = no reading, row-major, its own intrinsics (it may differ in size
 * from the colour image; registration means both share the viewpoint). */
typedef struct {
    fit_camera_t cam;
    const uint16_t *mm;
} fit_depth_t;

/* Angle in degrees of the rotation between unit quaternions a and b (0..180). */
double fit_quat_angle_deg(const float a[4], const float b[4]);

/* Project camera point p: uv gets the pixel position. Returns 1 if p is in front of the
 * camera (z < 0), else 0 (uv is then left unchanged). */
int fit_project(const fit_camera_t *c, const float p[3], float uv[2]);

/* Depth (cm, positive distance along the axis) seen at colour pixel position (u, v) in camera
 * colour: the median of the non-zero readings in the (2 radius + 1)^2 window of depth pixels
 * around it (robust to holes and single outliers). Returns 1 with *dist_cm set, or 0 when the
 * window has no reading or lies outside the depth image. */
int fit_depth_at(const fit_depth_t *d, const fit_camera_t *colour, float u, float v, int radius,
                 float *dist_cm);

/* The camera point of colour pixel (u, v) at distance dist_cm (the inverse of fit_project). */
void fit_backproject(const fit_camera_t *colour, float u, float v, float dist_cm, float p[3]);

/* Jawline landmarks 0-16 follow the visible contour as the head turns: for each jaw landmark
 * i (except the chin, 8) pick, from the landmark vertex and its contour substitute
 * (ml_contour: 0-7 then 9-16), the one projecting farther from the nose bridge (landmark 27)
 * horizontally in the image — the silhouette a detector sees. lm_cam holds the 68 landmark
 * vertices and contour_cam the n_right + n_left substitutes, camera coordinates. use[i] gets
 * 1 where the substitute wins (use[] has 17 entries; entries without a substitute get 0). */
void fit_jaw_choose(const fit_camera_t *c, const float *lm_cam, const float *contour_cam,
                    uint32_t n_right, uint32_t n_left, uint8_t use[17]);

/* ---- the tracker -------------------------------------------------------------------------- */

/* The per-frame cues the calibrated c^v is computed from (fit_result_t.cues; mlfit
 * --cue-trace writes them for scripts/train-cv), in this order. */
enum {
    FIT_CUE_EQ2,      /* Eq. 2 on the mouth residuals (visual_confidence), before the mouth
                         seen and the recovery ramp */
    FIT_CUE_EXCESS,   /* -log of it, capped at 10: the mouth misfit beyond the noise, in tol^2 */
    FIT_CUE_SEEN,     /* fraction of the mouth seen (mouth_seen) */
    FIT_CUE_LM_CONF,  /* mean detector confidence of the mouth landmarks */
    FIT_CUE_LM_MIN,   /* smallest of them */
    FIT_CUE_YAW,      /* |yaw| of the fitted pose / 45 deg */
    FIT_CUE_RECOVER,  /* frames since a hold or re-initialisation / cv_recover, capped at 1 */
    FIT_CUE_STEP,     /* sum of |change| of the mouth expression weights since the last frame */
    FIT_CUE_FIT_ERR,  /* RMS landmark residual, cm */
    FIT_CUE_FRONT,    /* RGB-D: fraction of the face's depth samples nearer than the model by
                         front_cm (an occluder near the face); 0 colour-only */
    FIT_CUE_PREV_CONF,/* the previous frame's mean mouth-landmark confidence (an occluder
                         arriving lowers it over several frames) */
    FIT_CUE_HELD,     /* 1 when the mouth is held */
    FIT_CUE_ACTIVITY, /* sum of the fitted mouth expression weights: the farther the mouth is
                         from rest, the likelier a misfit (measured on the tuning renders) */
    FIT_N_CUES
};

/* A logistic c^v: c^v = 1 / (1 + exp(-(bias + sum_k w[k] cue_k))), one set of weights for
 * RGB-D frames (mode 0) and one for colour-only frames (mode 1); trained by scripts/train-cv
 * on avsynth renders with known truth (label: mouth Avd < 0.25 cm on a frame outside the
 * occlusion windows), so c^v reads as the probability that the mouth fit is right. Opaque
 * (lib/fit/models_int.h). */
typedef struct fit_cv_model fit_cv_model_t;

/* The cue names as the model file spells them ("eq2", "excess", ...); NULL out of range. */
const char *fit_cue_name(int k);

/* Read a c^v model (data/fit-cv.txt, its header comment): lines "mode rgbd|colour",
 * "bias B", "CUE W" (cue names of fit_cue_name), '#' comments; cues not named weigh 0. Both
 * modes must be given. The model, the caller's (fit_cv_free), or NULL with err saying why:
 * "cannot open the c^v model 'PATH'", a format error naming the file and line (a data line
 * over 255 bytes among them; comments may be of any length), out of memory. */
fit_cv_model_t *fit_cv_load(const char *path, char *err, size_t errsz);
/* The same from fp (read to its end, not closed; the fuzz target's way in); path names it in
 * the messages. Also for fit_prior_load_fp and fit_exp_map_load_fp. */
fit_cv_model_t *fit_cv_load_fp(FILE *fp, const char *path, char *err, size_t errsz);
void fit_cv_free(fit_cv_model_t *m);

/* A Gaussian prior on the expression weights (lib/fit/prior.c, data/fit-mouth-prior.txt made
 * by scripts/train-mouth-prior): mean (n_exp) and precision (n_exp x n_exp), in the model's
 * expression order. Opaque (lib/fit/models_int.h). */
typedef struct fit_prior fit_prior_t;

/* Read a mouth prior for model m: lines "mean NAME V" and "prec NAME1 NAME2 V" (expression
 * names of m; a pair given once sets both entries; every V finite within +-1e4), '#'
 * comments. The prior, the caller's (fit_prior_free), or NULL with err saying why: "cannot
 * open the mouth prior 'PATH'", a format error naming the file and line (unknown name, bad
 * line or value, no precision), out of memory. */
fit_prior_t *fit_prior_load(const char *path, const ml_model_t *m, char *err, size_t errsz);
fit_prior_t *fit_prior_load_fp(FILE *fp, const char *path, const ml_model_t *m, char *err,
                               size_t errsz);
void fit_prior_free(fit_prior_t *p);

typedef struct {
    int use_depth;        /* 1: lift landmarks and fit depth when a depth image is given */
    int id_frames;        /* first neutral frames whose identity estimates are averaged */
    int id_iterations;    /* alternations pose <-> identity in the identity fit (Sec. 5.1) */
    int iterations;       /* alternations pose <-> expression per frame */
    float id_reg;         /* Tikhonov weight on ||w_id||^2 (cm^2 per unit weight^2) */
    float exp_reg;        /* Tikhonov weight on ||w_exp||^2 */
    float smooth;         /* temporal weight on ||w_exp - w_exp(t-1)||^2 */
    float reject_cm;      /* landmark depth vs model prediction disagreement that drops the
                             3D term (colour/depth misregistration, occluders) */
    float min_score;      /* LANDMARKS score below this = face lost */
    /* c^v (Eq. 2, see visual_confidence in track.c for the scale): */
    float depth_sigma_cm; /* depth noise sigma at 1 m, growing as distance^2 (Kinect-like;
                             avsynth's default 1.5 mm) */
    float cv_tol_cm;      /* RMS lip misfit beyond the noise at which c^v = 1/e (RGB-D) */
    float lm_sigma_px;    /* colour-only: landmark noise sigma per coordinate, px */
    float cv_tol_2d_cm;   /* colour-only: RMS lip-landmark misfit beyond the noise at which
                             c^v = 1/e */
    /* Mouth occlusion (issue 14): */
    float front_cm;       /* depth nearer than the model by more = an occluder: no weight */
    float occ_trust;      /* fraction of the mouth seen (not behind an occluder, landmark
                             confident) below which the mouth expression is held */
    float hold_decay;     /* per frame, the held mouth expression relaxes towards the rest
                             expression: w = hold_decay w + (1 - hold_decay) rest (0.95 = about
                             0.7 s at 30 fps) */
    float hold_mean;      /* the rest expression: hold_mean times the user's running mean of
                             confident expressions (time constant 50 confident frames; 0 =
                             neutral) */
    float conf_cv;        /* c^v at or above which a frame's expression is "confident" and
                             becomes the one held under occlusion */
    float max_step;       /* largest change of an expression weight per frame (0 = none) */
    /* Priors of the expression solve (issue 10 item 1), weights per unit weight^2: */
    float sym_reg;        /* (w_X_L - w_X_R)^2 for every left/right pair */
    float pair_reg;       /* w_a w_b for opposing pairs (mouthLeft/Right, jawLeft/Right,
                             mouthSmile_X/mouthFrown_X): not both active */
    int close_le_jaw;     /* 1: mouthClose <= jawOpen. ARKit's mouthClose closes the lips of an
                             open jaw; alone it pushes the lips into each other (ICT: the inner
                             lip centres 3.8 cm through each other at mouthClose 1). Real faces
                             and every avsynth/database frame obey it; without it a real mouth
                             that closes tighter than the model's neutral (GRID id2_vcd_swwp2s)
                             is fitted as mouthClose/mouthRollLower at jawOpen 0 */
    int id_joint;         /* identity frames: passes that fit the expression at the identity
                             estimate and estimate the identity again with it (0 = the
                             paper's neutral-expression identity fit; for speakers who do not
                             start neutral) */
    float id_closed;      /* > 0: when the identity frames' lips were apart (the detector's
                             inner-lip gap over the mouth width >= this on one of them, or the
                             lip points unseen: a speaker who
                             starts mid-word, where the joint passes leave part of the open
                             mouth in w_id), the identity is fitted again, once, on the first
                             id_frames later frames whose gap is below it with the lip points
                             seen (0 = off, the default) */
    int id_closed_run;    /* id_closed: the lips closed this many frames in a row before a
                             later frame counts as closed (a pause, not a bilabial; default 1) */
    float id_open;        /* id_closed: the identity frames' lips count as apart at or over this
                             gap (0 = id_closed itself: a wider margin refits only after a
                             wide-open start) */
    int id_joint_keep;    /* 1: an identity frame's output expression is the joint passes'
                             (0: neutral-start fit from 0, as without passes) */
    int id_joint_pairs;   /* joint passes: 1 opposing pairs (pair_reg's) enter the offset by
                             their difference only, what both share (mouthLeft + mouthRight:
                             a wider mouth) is left to the identity; 2 also jawOpen and
                             mouthClose (a longer chin); 0 the whole expression */
    float lip_wt_2d;      /* colour-only: weight of the mouth landmarks against the others */
    float lip_wt;         /* with depth: the same (the detector's lip contour against the depth
                             samples on the lips, which do not share its look-dependent
                             compression of the mouth's motion) */
    float depth_wt;       /* with depth: weight of the depth samples against the landmarks in
                             the per-frame pose/expression alternations (Sec. 5.1) */
    float mouth_depth_wt; /* with depth: depth samples on the lip vertices count this much
                             more than elsewhere on the face */
    float pose_depth_wt;  /* with depth: depth_wt in the pose half of each alternation only
                             (< 0: depth_wt), so the rigid fit can lean on the depth more than
                             on the detector's points */
    float exp_reg_2d;     /* colour-only: exp_reg instead (< 0: exp_reg) */
    const fit_prior_t *mouth_prior; /* borrowed; NULL: none. Its n_exp must be the model's */
    float prior_reg;      /* weight of the mouth prior's (w - mean)' P (w - mean) (RGB-D) */
    float prior_reg_2d;   /* the same colour-only */
    float prior_adapt;    /* > 0: the prior's mean scaled by this times the last frame's mouth
                             activity relative to the mean's (at most 1): no pull open at
                             rest; 0: the whole mean always */
    float exp_gain_2d;    /* colour-only (issue 10, session 11): the FIT's mouth expression
                             weights (and so its lip vector) are the fitted ones times this,
                             at most 1 — the 2D solve's weights are too small (slope of fitted
                             on true 0.4-0.9 for jawOpen, ~0 for pucker with the detector's
                             compressed lip motion); through 0, so a mouth at rest stays at
                             rest. The tracker's own state (smoothing, hold, c^v's cues) keeps
                             the fitted weights. 1 = off */
    const float *exp_map_2d; /* colour-only (issue 10, session 11), borrowed, NULL = none: an
                             ml_n_exp x ml_n_exp matrix C (row-major) then ml_n_exp offsets c
                             (fit_exp_map_load), and the FIT's weights are C w + c clipped to
                             [0, 1] (mouthClose <= jawOpen kept) instead of the fitted w: a
                             linear correction learned on tuning renders
                             (scripts/train-fit-map: w + M (w - r), anchored at the fit's
                             weights at rest r, so a resting mouth keeps the fit's weights),
                             e.g. the pucker the detector's lips do not show, read off the
                             weights that do move; before exp_gain_2d */
    const fit_cv_model_t *cv_model; /* borrowed; NULL: c^v = Eq. 2 times the mouth seen with
                             the cv_recover ramp (the form before the learned model) */
    int cv_recover;       /* c^v ramps from 0 to its value over this many frames after the
                             mouth was held or the pose re-initialised after a loss (0 = no
                             ramp): the expression is still converging then */
} fit_opts_t;

void fit_opts_default(fit_opts_t *o);

/* One frame's detector output (borrowed). point_set 0: the iBUG 68 landmarks (the model's
 * landmark vertices, jaw 0-16 sliding to the contour substitutes); point_set 1: MediaPipe's
 * 468 face-mesh points, each a barycentric point on a model triangle through the mesh map
 * (fit_tracker_set_mesh_map), the outline points (map err_px > 10) left out. (The stream's
 * point sets 2 and 3 come here as 1 through their own map; set 3's eye points are not passed:
 * cmd/mlfit reads them with lib/fit/blink.h after the solve.) */
typedef struct {
    uint32_t point_set;
    float score; /* 0 = no face */
    uint32_t n_points;
    const float *points;     /* n_points x (u, v), colour pixels */
    const float *confidence; /* n_points, 0 = not seen */
} fit_landmarks_t;

typedef struct {
    int tracked;          /* 1 fitted this frame, 0 lost (pose and weights are the last ones) */
    int identity_fitted;  /* 1 on the frame whose depth fixed w_id */
    float rotation[4], translation[3];
    float c_visual;       /* Eq. 2 */
    int mouth_held;       /* 1: too little of the mouth was trustworthy (an occluder), the
                             expression of the mouth is the last confident one relaxing towards
                             neutral, not fitted */
    float mouth_seen;     /* fraction of the mouth seen (1 clear, 0 all behind an occluder) */
    float fit_error;      /* RMS landmark residual, cm */
    float cues[FIT_N_CUES]; /* this frame's c^v cues (0 when not tracked) */
    const float *w_id;    /* ml_n_id floats; the tracker owns it, valid until the next call */
    const float *w_exp;   /* ml_n_exp floats in [0, 1] */
    const float *lip;     /* n_lip x 3: v_t, mouth vertices of w_exp on the neutral identity */
    uint32_t n_lip;
} fit_result_t;

typedef struct fit_tracker fit_tracker_t;

/* A tracker for model m (borrowed: it must outlive the tracker). NULL on failure with err
 * set (the model lacks landmarks / mouth vertices, out of memory). */
fit_tracker_t *fit_tracker_new(const ml_model_t *m, const fit_opts_t *o, char *err, size_t errsz);
void fit_tracker_free(fit_tracker_t *t);

/* Fit one video frame: landmarks lm on the colour image with intrinsics colour, and the
 * registered depth (NULL: colour-only, fit to the 2D landmarks under perspective with lower
 * c^v). Later frames fit pose and expression. A lost face (score below min_score, or too few points) gives
 * tracked 0, c_visual 0 and the last pose; the next detection re-initialises the pose. When
 * an occluder hides the mouth (RGB-D: depth nearer than the face, or landmarks the detector
 * zeroed) the mouth expression is held (mouth_held 1) and c^v falls with the mouth seen.
 * The first opts.id_frames frames with a face fit the identity (their estimates averaged),
 * so the user must hold a neutral expression for them (0.1 s at 30 fps by default).
 * Returns 0, FIT_EARG (point set or sizes not supported, point set 1 without a mesh map) or
 * FIT_ENOMEM; *res points into the
 * tracker. */
int fit_tracker_frame(fit_tracker_t *t, const fit_camera_t *colour, const fit_landmarks_t *lm,
                      const fit_depth_t *depth, fit_result_t *res, char *err, size_t errsz);

/* Use point set 1 (MediaPipe 468) through map (copied), which corr_check_model must accept for
 * the tracker's model; call before the first frame. The triangles' corner vertices join the
 * tracker's vertex sets. Returns 0, FIT_EMODEL (map for another topology, err says what
 * differs), FIT_EARG (frames already fitted) or FIT_ENOMEM. */
int fit_tracker_set_mesh_map(fit_tracker_t *t, const corr_map_t *map, char *err, size_t errsz);

/* Replace fit_opts_t.exp_map_2d (borrowed, NULL = none) for the frames that follow: the
 * colour-only output map belongs to the detector (mlfit: point set 2's own map). */
void fit_tracker_set_exp_map_2d(fit_tracker_t *t, const float *map);

/* Replace fit_opts_t.cv_model (borrowed, NULL = Eq. 2 alone) for the frames that follow: the
 * learned c^v belongs to the detector's cues (mlfit: point set 2's own model). */
void fit_tracker_set_cv_model(fit_tracker_t *t, const fit_cv_model_t *m);

/* Identity weights to use instead of fitting them (e.g. a known user): the next frames skip
 * the identity fit. w has ml_n_id floats. Returns 0 or FIT_ENOMEM. */
int fit_tracker_set_identity(fit_tracker_t *t, const float *w);

/* Read a colour-only output map for model m (fit_opts_t.exp_map_2d; data/fit-map-2d.txt, made
 * by scripts/train-fit-map): lines "map OUT IN C" (expression names of m) set entry (OUT, IN)
 * of a matrix that is the identity in every row no line names, "offset OUT V" the offset of
 * OUT (default 0); '#' comments. The ml_n_exp^2 + ml_n_exp floats (matrix, offsets; the
 * caller frees them), or NULL with err saying why: "cannot open the output map 'PATH'", a
 * format error naming the file and line, out of memory. */
float *fit_exp_map_load(const char *path, const ml_model_t *m, char *err, size_t errsz);
float *fit_exp_map_load_fp(FILE *fp, const char *path, const ml_model_t *m, char *err,
                           size_t errsz);

/* A diagnostic oracle (issue 10: split the fit's error into pose and expression): the next
 * fit_tracker_frame uses pose (q, T) (model to camera, fit.h's conventions, e.g. avsynth's
 * true pose) as it is — no pose initialisation or pose step in that frame, identity frames
 * included; the expression (and identity) are fitted at it. Once per frame; a frame without
 * it fits its pose as usual. */
void fit_tracker_fix_pose(fit_tracker_t *t, const float q[4], const float T[3]);

/* mlfit --pose-oracle's table of poses by time (issue 10's error split; lib/fit/posetab.c):
 * n lines, times t (us, increasing) and p (7 a line: qw qx qy qz tx ty tz, q unit). */
typedef struct {
    size_t n;
    int64_t *t;
    float *p;
} fit_pose_table_t;

/* The bounds of a pose line: |t_us| (so that any two times' difference fits an int64), |T|
 * (cm), and how far the quaternion's norm may be from 1 (it is normalised). */
#define FIT_POSE_MAX_T_US 1000000000000000000LL
#define FIT_POSE_MAX_T 1e5
#define FIT_POSE_NORM_TOL 0.01

/* Read a pose table (what `test_fit --true-pose` and the FACE frames' truth give): lines
 * "t_us qw qx qy qz tx ty tz", times increasing, '#' comments (anywhere on a line), blank
 * lines. 0 with *pt filled (the caller's: fit_pose_table_free), or with *pt empty and err
 * saying why: FIT_EIO "cannot open the pose oracle 'PATH'" or a read error; FIT_EFORMAT
 * "'PATH' line N: want 't_us qw qx qy qz tx ty tz', times increasing" (with what is wrong:
 * the count of fields, a field that is not a number, quoted with its bytes escaped, a time out
 * of order or beyond FIT_POSE_MAX_T_US), a non-finite or out-of-range value, a quaternion whose
 * norm is not 1 within FIT_POSE_NORM_TOL, a line over 511 bytes or with a NUL byte, "'PATH':
 * no pose"; FIT_ENOMEM. */
int fit_pose_table_load(const char *path, fit_pose_table_t *pt, char *err, size_t errsz);
/* The same from fp (read to its end, not closed); path names it in the messages. */
int fit_pose_table_load_fp(FILE *fp, const char *path, fit_pose_table_t *pt, char *err,
                           size_t errsz);
/* The pose at t_us: linear between the lines around it (quaternions nlerp), held beyond. */
void fit_pose_table_at(const fit_pose_table_t *pt, int64_t t_us, float q[4], float T[3]);
void fit_pose_table_free(fit_pose_table_t *pt);

#endif
