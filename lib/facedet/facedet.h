/* Face detection and the 468-point face mesh on RGB images: MediaPipe's BlazeFace short-range
 * detector (face_detection_short_range.tflite) and face mesh (face_landmark.tflite), run by
 * lib/cnn on XNNPACK.
 *
 * Coordinates are image pixels: x right, y down, (0,0) the top-left corner of the top-left
 * pixel (so pixel (i,j) covers [j,j+1) x [i,i+1)). Images are 8-bit RGB, rows top to bottom,
 * width*3 bytes a row, in caller-owned buffers.
 *
 * Detector: the image is letterboxed into 128x128 (aspect kept, black bars), scaled to
 * [-1,1]; the 896 SSD anchors (strides 8,16,16,16; 2 anchors a cell at stride 8, 6 at 16) give
 * a sigmoid score, a box and 6 keypoints each (offsets from the anchor centre in 128-pixel
 * units); candidates scoring >= 0.5 are merged by weighted non-maximum suppression
 * (IoU > 0.3) and the best cluster is the face.
 *
 * Mesh: a square region of interest (ROI) — for a detection the box enlarged 1.5x around its
 * centre and turned so the eyes are level; when tracking, the same from the previous
 * landmarks — is resampled to 192x192 in [0,1] and the mesh network gives 468 points (x, y
 * in the ROI, z relative depth in the same scale) and a face-presence logit.
 *
 * Mesh point indices (MediaPipe's canonical face mesh, "right" = the subject's right, which
 * appears on the image's left): 33/133 right eye outer/inner corner, 263/362 left eye
 * outer/inner corner, 1 nose tip, 13/14 inner upper/lower lip, 61/291 mouth corners,
 * 10 forehead top, 152 chin.
 *
 * lib/ convention: functions return FACEDET_OK (0) / counts, or a negative AVF_E* code
 * (lib/util/err.h; FACEDET_E* are its names here) with a one-line reason in err (errsz bytes,
 * may be NULL/0); nothing is printed. */
#ifndef AVFACE_FACEDET_H
#define AVFACE_FACEDET_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define FACEDET_OK AVF_OK
#define FACEDET_EIO AVF_EIO                   /* a model file cannot be read */
#define FACEDET_EFORMAT AVF_EFORMAT           /* a model is not the expected network (shapes) or
                                                 not TFLite */
#define FACEDET_EUNSUPPORTED AVF_EUNSUPPORTED /* an operator the CNN runner lacks */
#define FACEDET_ENOMEM AVF_ENOMEM
#define FACEDET_EARG AVF_EARG
#define FACEDET_ERUN AVF_EEXTERNAL            /* XNNPACK failed while running */

#define FACEDET_N_MESH 468
#define FACEDET_N_LIPS 80 /* the attention mesh's refined lip points */
#define FACEDET_N_EYE 71  /* the attention mesh's refined points per eye (eyelids, brow) */
#define FACEDET_N_KEYPOINTS 6 /* right eye, left eye, nose tip, mouth, right ear, left ear */
#define FACEDET_MIN_PRESENCE 0.5f

enum {
    FACEDET_MESH_RIGHT_EYE_OUTER = 33, FACEDET_MESH_RIGHT_EYE_INNER = 133,
    FACEDET_MESH_LEFT_EYE_OUTER = 263, FACEDET_MESH_LEFT_EYE_INNER = 362,
    FACEDET_MESH_NOSE_TIP = 1, FACEDET_MESH_UPPER_LIP = 13, FACEDET_MESH_LOWER_LIP = 14,
    FACEDET_MESH_MOUTH_RIGHT = 61, FACEDET_MESH_MOUTH_LEFT = 291, FACEDET_MESH_FOREHEAD = 10,
    FACEDET_MESH_CHIN = 152,
};

typedef struct {
    float x0, y0, x1, y1;                 /* box, image pixels */
    float score;                          /* detector confidence in [0,1] */
    float kp[FACEDET_N_KEYPOINTS][2];     /* keypoints, image pixels */
} facedet_box_t;

/* A square crop: centre, side (pixels) and the direction of its x axis in the image,
 * (cos angle, sin angle) with y down. */
typedef struct {
    float cx, cy, size, angle;
} facedet_roi_t;

typedef struct {
    float pts[FACEDET_N_MESH][3]; /* x, y image pixels; z relative depth in pixels (smaller =
                                     nearer the camera), 0 near the face's centre plane */
    float presence;               /* sigmoid of the face-presence output, [0,1] */
    int n_lips;                   /* FACEDET_N_LIPS when the model gave refined lips, else 0 */
    float lips[FACEDET_N_LIPS][2];/* the refined lip points, image pixels (facedet_lip_index
                                     order), whether or not they replaced the mesh's */
    int n_eye;                    /* FACEDET_N_EYE when facedet_set_refine_eyes is on, else 0 */
    float eye[2][FACEDET_N_EYE][2]; /* the refined eyes, image pixels: [0] the model's
                                     output_left_eye, [1] output_right_eye (FACEDET_EYE_*) */
    facedet_roi_t roi;            /* the crop these came from */
} facedet_mesh_t;

typedef struct facedet facedet_t;

/* Load both models and build their XNNPACK runtimes (single-threaded). The shapes are checked:
 * detector 1x128x128x3 -> 1x896x16 regressors + 1x896x1 scores; mesh 1x192x192x3 -> 1404
 * landmark values + 1 score. *out is a new handle (facedet_close) or NULL on failure.
 * Returns FACEDET_OK or FACEDET_EIO / EFORMAT / EUNSUPPORTED / ENOMEM, or the CNN runner's
 * own refusal (lib/cnn: AVF_ETOOBIG over its memory budget, AVF_EEXTERNAL from XNNPACK). */
int facedet_open(const char *detector_path, const char *mesh_path, facedet_t **out, char *err,
                 size_t errsz);
void facedet_close(facedet_t *fd);

/* Detect the most confident face in the image. Returns 1 with *best filled, 0 when no anchor
 * scores >= 0.5, or FACEDET_EARG / FACEDET_ERUN. */
int facedet_detect(facedet_t *fd, const uint8_t *rgb, int width, int height,
                   facedet_box_t *best, char *err, size_t errsz);

/* The mesh ROI for a detection (box centre, 1.5x the longer side, eyes level). */
void facedet_roi_from_box(const facedet_box_t *box, facedet_roi_t *roi);
/* Axis-aligned bounding box of the mesh points (score = presence, keypoints from the mesh). */
void facedet_box_from_mesh(const facedet_mesh_t *mesh, facedet_box_t *box);

/* The attention mesh (face_landmark_with_attention.tflite, MediaPipe's "refine landmarks" model:
 * the 468 mesh plus 80 refined lip points, eyes and irises from crops of its own features) loads
 * as the mesh model like the plain one. facedet_has_lips: 1 when the mesh model has the 80-point
 * lips output (1x1x1x160). facedet_set_refine_lips(fd, 1) makes facedet_mesh overwrite the x, y
 * of the 80 lip points of the 468 with the refined ones (z stays the mesh's), as MediaPipe's
 * LandmarksRefinementCalculator does; FACEDET_EARG when the model has no lips output. Off by
 * default. facedet_lip_index[i] is the mesh point refined lip i replaces (MediaPipe's
 * tensors_to_face_landmarks_with_attention.pbtxt, which is also the order of the model's own
 * lips crop subset; checked on rendered faces: each refined point lies within a few pixels of
 * its mesh point, tests/unit/test_facedet_attention.c). */
extern const int facedet_lip_index[FACEDET_N_LIPS];
int facedet_has_lips(const facedet_t *fd);
int facedet_set_refine_lips(facedet_t *fd, int on, char *err, size_t errsz);

/* The attention mesh's two refined eyes (outputs output_left_eye and output_right_eye, 71 x 2
 * each: MediaPipe refines the eyelid contours and the brow from its eye crops, where the plain
 * mesh's lids barely move at a blink). facedet_set_refine_eyes(fd, 1) rebuilds the mesh net
 * with the eye sub-networks (lib/cnn computes only the outputs asked for; the mesh, presence
 * and lips outputs stay bit-identical) so that facedet_mesh fills mesh->eye; the 468 points are
 * never changed by it. FACEDET_EARG naming the model when it has no such outputs; the loader's
 * codes when the rebuild fails (the old net is kept then). Turning it off is a no-op.
 * facedet_has_eyes: 1 once the eye outputs are computed. facedet_eye_key[e][k]: the refined
 * point of eye e (the model's output order) at the outer corner, inner corner, upper-lid middle
 * and lower-lid middle (FACEDET_EYE_OUTER..LOWER), measured (facedet.c says how). */
enum { FACEDET_EYE_OUTER, FACEDET_EYE_INNER, FACEDET_EYE_UPPER, FACEDET_EYE_LOWER };
extern const int facedet_eye_key[2][4];
/* Both eyes' outputs share one layout (mirrored), measured as facedet.c says: points 0..15 are
 * the lid contour, 0 the outer corner, 1..7 the lower lid outer to inner, 8 the inner corner,
 * 9..15 the upper lid outer to inner; 16..70 rings further out (a second lid ring, the
 * socket, the brow). */
enum { FACEDET_EYE_OUTER_PT = 0, FACEDET_EYE_INNER_PT = 8, FACEDET_EYE_UPPER_PT = 12,
       FACEDET_EYE_LOWER_PT = 4 };
int facedet_set_refine_eyes(facedet_t *fd, int on, char *err, size_t errsz);
int facedet_has_eyes(const facedet_t *fd);

/* Run the face mesh on the crop roi of the image (pixels outside the image repeat the border).
 * Fills *mesh (points mapped back to image pixels, presence). FACEDET_OK, EARG or ERUN. */
int facedet_mesh(facedet_t *fd, const uint8_t *rgb, int width, int height,
                 const facedet_roi_t *roi, facedet_mesh_t *mesh, char *err, size_t errsz);

/* Frame-to-frame tracking state; zero it (or facedet_track_reset) before the first frame. */
typedef struct {
    int tracking;        /* 1 when roi comes from the previous frame's landmarks */
    facedet_roi_t roi;
} facedet_track_t;

typedef struct {
    int found;           /* 1 when a face with presence >= 0.5 is in mesh/box */
    int detected;        /* 1 when the detector ran on this frame */
    facedet_box_t box;   /* the detection, or the mesh's bounding box when tracked */
    facedet_mesh_t mesh;
    double detect_ms, mesh_ms; /* wall time spent in each network (0 when it did not run) */
} facedet_result_t;

void facedet_track_reset(facedet_track_t *t);

/* One frame of tracking: the mesh on the previous frame's ROI; when there is none, or the
 * presence falls below 0.5, the detector and then the mesh on its ROI. Updates *t (the next
 * ROI, or not tracking when no face). Returns 1 found, 0 not, or FACEDET_EARG / ERUN. */
int facedet_track(facedet_t *fd, facedet_track_t *t, const uint8_t *rgb, int width, int height,
                  facedet_result_t *res, char *err, size_t errsz);

#endif
