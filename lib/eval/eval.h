/* Evaluation of tracked faces against ground truth or a reference stream (paper Sec. 6.1,
 * Tables 1-3, Figs. 6 and 8): the mouth vertices of the face model on the neutral identity
 * for the evaluated and the true expression weights, and from them
 *   Avd  mean over frames of the mean vertex distance (cm);
 *   Cor  mean over mouth vertices and axes of the Pearson correlation of the estimated and
 *        the true trajectory over time (trajectories whose true std is below
 *        EVAL_MIN_STD_CM are skipped and counted; an estimate without variance has r = 0);
 *   the lip opening (the distance between the upper and the lower inner-lip vertex at the
 *        mouth centre, eval_lip_pair) and its correlation and mean absolute error.
 * Also the segment helpers (head yaw of a pose, occlusion ranges of a recording.txt) and a
 * plot of the error over time into an RGB buffer.
 *
 * lib/ convention: 0 or a negative EVAL_E* code with a message in the caller's err buffer;
 * nothing is printed. */
#ifndef AVFACE_EVAL_H
#define AVFACE_EVAL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "model/model.h"
#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define EVAL_OK AVF_OK
#define EVAL_EARG AVF_EARG
#define EVAL_ENOMEM AVF_ENOMEM
#define EVAL_EIO AVF_EIO
#define EVAL_EFORMAT AVF_EFORMAT

#define EVAL_MIN_STD_CM 1e-3

/* The lip-opening pair, as indices into ml_mouth_vertices: among the mouth vertices on the
 * midline (|x| < 0.1 cm on the neutral face), the pair (upper above lower) whose distance grows
 * most under jawOpen = 1; among pairs within 5 % of that growth, the one closest together on
 * the neutral face (the inner lip centres; ICT: vertices 5533 and 5517). EVAL_EARG when the
 * model has no jawOpen or fewer than two midline mouth vertices. */
int eval_lip_pair(const ml_model_t *m, uint32_t *upper, uint32_t *lower, char *err,
                  size_t errsz);

/* Head yaw in degrees (rotation about the camera's +y axis; + = the face turns towards +x)
 * of a unit quaternion (w, x, y, z) mapping model to camera coordinates: the angle of the
 * model's forward axis +z in the camera's x-z plane. */
double eval_yaw_deg(const float q[4]);

/* Occlusion time ranges of an avsynth recording.txt (schemas/recording.md): every line
 * "occlude T0 T1 [shape]" (seconds) gives [T0, T1) in µs in (*t0)[k], (*t1)[k]; *n the count
 * (0 with NULL arrays when there is none). The caller frees *t0 and *t1. EVAL_EIO when the
 * file cannot be read, EVAL_EFORMAT for a malformed occlude line (err names the line). */
int eval_read_occlusions(const char *path, int64_t **t0, int64_t **t1, size_t *n, char *err,
                         size_t errsz);
/* The same from fp (read to its end, not closed; the fuzz target's way in); path names it in
 * the messages. Lines of any length; an occlude line with a NUL byte or longer than 511 bytes
 * is malformed. */
int eval_read_occlusions_fp(FILE *fp, const char *path, int64_t **t0, int64_t **t1, size_t *n,
                            char *err, size_t errsz);

/* Running sums of one segment's metrics over frames of n_vert vertices. */
typedef struct eval_acc eval_acc_t;
eval_acc_t *eval_acc_new(size_t n_vert);
void eval_acc_free(eval_acc_t *a);
/* Add one frame: est and truth are 3 * n_vert floats (cm), open_* the lip openings (cm). */
void eval_acc_add(eval_acc_t *a, const float *est, const float *truth, double open_est,
                  double open_true);

typedef struct {
    size_t frames;
    double avd_cm;          /* NAN when frames = 0 */
    double cor;             /* NAN when no trajectory had enough true variance */
    size_t cor_used;        /* trajectories averaged into cor */
    size_t cor_skipped;     /* trajectories with true std < EVAL_MIN_STD_CM */
    double open_cor;        /* NAN when the true opening has std < EVAL_MIN_STD_CM */
    double open_mae_cm;     /* mean |open_est - open_true|; NAN when frames = 0 */
    double open_true_mean_cm, open_est_mean_cm;
} eval_result_t;
void eval_acc_result(const eval_acc_t *a, eval_result_t *r);

/* Mean distance (cm) between corresponding vertices of a and b (3 * n floats each). */
double eval_mean_distance(const float *a, const float *b, size_t n);

/* Pearson correlation from running sums; NAN when the y (truth) std is below min_std; 0 when
 * only x (estimate) has no variance. */
double eval_pearson(double n, double sx, double sy, double sxx, double syy, double sxy,
                    double min_std);

/* Plots over time into rgb (width x height RGB triples, rows top to bottom) on the axes
 * [t_lo, t_hi] x [0, v_hi]. eval_plot_frame paints the white background, the spans
 * [t0, t1) shaded in their colour, and grey horizontal grid lines every grid_step of the value
 * axis (none when grid_step <= 0); eval_plot_curve draws (t[i], v[i]), i < n, as connected line
 * segments (values above v_hi drawn at the top; non-finite values break the line). Both return
 * EVAL_EARG for a bad size or an empty axis range. */
typedef struct {
    int64_t t0, t1;
    uint8_t rgb[3];
} eval_span_t;
int eval_plot_frame(uint8_t *rgb, int width, int height, int64_t t_lo, int64_t t_hi,
                    double v_hi, double grid_step, const eval_span_t *spans, size_t n_spans);
int eval_plot_curve(uint8_t *rgb, int width, int height, int64_t t_lo, int64_t t_hi,
                    double v_hi, const int64_t *t, const double *v, size_t n,
                    const uint8_t colour[3]);

#endif
