/* BlazeFace detection, face mesh and tracking (facedet.h). */
#include "facedet/facedet.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cnn/cnn.h"
#include "tflite/tflite.h"
#include "util/clock.h"
#include "util/err.h"

#define DET_SIZE 128
#define DET_ANCHORS 896
#define DET_COORDS 16
#define MESH_SIZE 192
#define MIN_DET_SCORE 0.5f
#define NMS_IOU 0.3f
#define ROI_SCALE 1.5f

struct facedet {
    cnn_net_t *det, *mesh;
    int det_boxes_out, det_scores_out; /* output indices of the detector */
    int mesh_pts_out, mesh_score_out;
    int mesh_lips_out;                 /* the attention mesh's refined lips, -1 when none */
    int refine_lips;
    int mesh_eye_out[2];               /* output_left_eye, output_right_eye; -1 when not built */
    char *mesh_path;                   /* to rebuild the net with the eye outputs */
    float anchors[DET_ANCHORS][2];     /* centres in [0,1] of the 128x128 input */
    float *cand;                       /* DET_ANCHORS x (1 + DET_COORDS) scratch */
};

static float sigmoid(float x)
{
    if (x > 100) x = 100;
    if (x < -100) x = -100;
    return 1.0f / (1.0f + expf(-x));
}

/* SSD anchors of the short-range detector: layers of equal stride share one feature map, each
 * layer adding 2 anchors a cell (its scale and the interpolated one); with fixed anchor size
 * only the centres matter. */
static void make_anchors(float (*a)[2])
{
    static const int strides[] = {8, 16, 16, 16};
    int n = 0, nl = 4;
    for (int l = 0; l < nl;) {
        int per_cell = 0, l2 = l;
        while (l2 < nl && strides[l2] == strides[l]) {
            per_cell += 2;
            l2++;
        }
        int fm = (DET_SIZE + strides[l] - 1) / strides[l];
        for (int y = 0; y < fm; y++)
            for (int x = 0; x < fm; x++)
                for (int k = 0; k < per_cell; k++) {
                    a[n][0] = (x + 0.5f) / fm;
                    a[n][1] = (y + 0.5f) / fm;
                    n++;
                }
        l = l2;
    }
}

/* mesh: only the outputs facedet reads are computed (the mesh, the presence score, the
 * attention mesh's lips, and its two eyes when eyes is set; never the irises). */
static int load_net(const char *path, int mesh, int eyes, cnn_net_t **net, char *err,
                    size_t errsz)
{
    tfl_model_t m;
    tfl_init(&m);
    char why[400];
    int rc = tfl_load(path, &m, why, sizeof why);
    /* The loader's and the runner's codes are lib/util/err.h's: passed up as they are. */
    if (rc)
        return err_fail(err, errsz, rc, "%s: %s", path, why);
    uint8_t want[16];
    int some = mesh && m.n_outputs <= 16;
    for (int i = 0; some && i < m.n_outputs; i++) {
        int64_t n = tfl_tensor_elements(&m.tensors[m.outputs[i]]);
        want[i] = n == FACEDET_N_MESH * 3 || n == 1 || n == FACEDET_N_LIPS * 2 ||
                  (eyes && n == FACEDET_N_EYE * 2);
    }
    rc = cnn_create_some(&m, some ? want : NULL, net, why, sizeof why);
    tfl_free(&m);
    if (rc)
        return err_fail(err, errsz, rc, "%s: %s", path, why);
    return FACEDET_OK;
}

static int find_output(const cnn_net_t *net, size_t count)
{
    for (int i = 0; i < cnn_n_outputs(net); i++)
        if (cnn_output_shape(net, i).count == count)
            return i;
    return -1;
}

/* The two eye outputs have the same shape: told apart by their tensor names. */
static int find_named_output(const cnn_net_t *net, const char *name, size_t count)
{
    for (int i = 0; i < cnn_n_outputs(net); i++) {
        cnn_shape_t s = cnn_output_shape(net, i);
        if (s.count == count && s.name && !strcmp(s.name, name))
            return i;
    }
    return -1;
}

int facedet_open(const char *detector_path, const char *mesh_path, facedet_t **out, char *err,
                 size_t errsz)
{
    if (!out || !detector_path || !mesh_path)
        return err_fail(err, errsz, FACEDET_EARG, "facedet_open: missing argument");
    *out = NULL;
    facedet_t *fd = calloc(1, sizeof *fd);
    if (!fd || !(fd->cand = malloc(sizeof(float) * DET_ANCHORS * (1 + DET_COORDS)))) {
        free(fd);
        return err_fail(err, errsz, FACEDET_ENOMEM, "out of memory");
    }
    fd->mesh_eye_out[0] = fd->mesh_eye_out[1] = -1;
    if (!(fd->mesh_path = strdup(mesh_path))) {
        facedet_close(fd);
        return err_fail(err, errsz, FACEDET_ENOMEM, "out of memory");
    }
    int rc = load_net(detector_path, 0, 0, &fd->det, err, errsz);
    if (!rc)
        rc = load_net(mesh_path, 1, 0, &fd->mesh, err, errsz);
    if (!rc) {
        fd->det_boxes_out = find_output(fd->det, DET_ANCHORS * DET_COORDS);
        fd->det_scores_out = find_output(fd->det, DET_ANCHORS);
        fd->mesh_pts_out = find_output(fd->mesh, FACEDET_N_MESH * 3);
        fd->mesh_score_out = find_output(fd->mesh, 1);
        fd->mesh_lips_out = find_output(fd->mesh, FACEDET_N_LIPS * 2);
        if (cnn_n_inputs(fd->det) != 1 ||
            cnn_input_shape(fd->det, 0).count != DET_SIZE * DET_SIZE * 3 ||
            fd->det_boxes_out < 0 || fd->det_scores_out < 0)
            rc = err_fail(err, errsz, FACEDET_EFORMAT,
                          "%s: not the face detector (want input 1x128x128x3, outputs 896x16 and "
                          "896)", detector_path);
        else if (cnn_n_inputs(fd->mesh) != 1 ||
                 cnn_input_shape(fd->mesh, 0).count != MESH_SIZE * MESH_SIZE * 3 ||
                 fd->mesh_pts_out < 0 || fd->mesh_score_out < 0)
            rc = err_fail(err, errsz, FACEDET_EFORMAT,
                          "%s: not the face mesh (want input 1x192x192x3, outputs 1404 and 1)",
                          mesh_path);
    }
    if (rc) {
        facedet_close(fd);
        return rc;
    }
    make_anchors(fd->anchors);
    *out = fd;
    return FACEDET_OK;
}

void facedet_close(facedet_t *fd)
{
    if (!fd)
        return;
    cnn_destroy(fd->det);
    cnn_destroy(fd->mesh);
    free(fd->cand);
    free(fd->mesh_path);
    free(fd);
}

/* Resample the image into an n x n float RGB tensor: output pixel (i,j)'s centre is the image
 * point o + (j+0.5) ex + (i+0.5) ey; bilinear; values pixel/255*gain + bias. Outside the
 * image: black when zero_border, else the nearest border pixel. */
static void sample(const uint8_t *rgb, int w, int h, float *dst, int n, const float o[2],
                   const float ex[2], const float ey[2], float gain, float bias, int zero_border)
{
    float k = gain / 255.0f;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            float px = o[0] + (j + 0.5f) * ex[0] + (i + 0.5f) * ey[0] - 0.5f;
            float py = o[1] + (j + 0.5f) * ex[1] + (i + 0.5f) * ey[1] - 0.5f;
            float *d = dst + ((size_t)i * n + j) * 3;
            if (zero_border && (px < -0.5f || py < -0.5f || px > w - 0.5f || py > h - 0.5f)) {
                d[0] = d[1] = d[2] = bias;
                continue;
            }
            if (px < 0) px = 0;
            if (py < 0) py = 0;
            if (px > w - 1) px = (float)(w - 1);
            if (py > h - 1) py = (float)(h - 1);
            int x0 = (int)px, y0 = (int)py;
            int x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
            float fx = px - x0, fy = py - y0;
            const uint8_t *a = rgb + ((size_t)y0 * w + x0) * 3, *b = rgb + ((size_t)y0 * w + x1) * 3;
            const uint8_t *c = rgb + ((size_t)y1 * w + x0) * 3, *e = rgb + ((size_t)y1 * w + x1) * 3;
            for (int ch = 0; ch < 3; ch++) {
                float top = a[ch] + (b[ch] - a[ch]) * fx, bot = c[ch] + (e[ch] - c[ch]) * fx;
                d[ch] = (top + (bot - top) * fy) * k + bias;
            }
        }
}

static float iou(const float *a, const float *b) /* boxes as x0,y0,x1,y1 */
{
    float iw = fminf(a[2], b[2]) - fmaxf(a[0], b[0]), ih = fminf(a[3], b[3]) - fmaxf(a[1], b[1]);
    if (iw <= 0 || ih <= 0)
        return 0;
    float inter = iw * ih;
    float u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    return u > 0 ? inter / u : 0;
}

int facedet_detect(facedet_t *fd, const uint8_t *rgb, int width, int height,
                   facedet_box_t *best, char *err, size_t errsz)
{
    if (!fd || !rgb || !best || width <= 0 || height <= 0)
        return err_fail(err, errsz, FACEDET_EARG, "facedet_detect: bad arguments");
    /* Letterbox: scale s, content centred with bars of (128 - size*s)/2. */
    float s = fminf((float)DET_SIZE / width, (float)DET_SIZE / height);
    float ox = (DET_SIZE - width * s) / 2, oy = (DET_SIZE - height * s) / 2;
    float o[2] = {-ox / s, -oy / s}, ex[2] = {1 / s, 0}, ey[2] = {0, 1 / s};
    sample(rgb, width, height, cnn_input(fd->det, 0), DET_SIZE, o, ex, ey, 2.0f, -1.0f, 1);
    char why[256];
    if (cnn_run(fd->det, why, sizeof why))
        return err_fail(err, errsz, FACEDET_ERUN, "face detector: %s", why);
    const float *reg = cnn_output(fd->det, fd->det_boxes_out);
    const float *cls = cnn_output(fd->det, fd->det_scores_out);

    /* Candidates: score, then box x0,y0,x1,y1 and keypoints in [0,1] letterbox units. */
    int nc = 0;
    const int stride = 1 + 4 + 2 * FACEDET_N_KEYPOINTS;
    for (int i = 0; i < DET_ANCHORS; i++) {
        float sc = sigmoid(cls[i]);
        if (sc < MIN_DET_SCORE)
            continue;
        const float *r = reg + (size_t)i * DET_COORDS;
        float *c = fd->cand + (size_t)nc * stride;
        float cx = r[0] / DET_SIZE + fd->anchors[i][0], cy = r[1] / DET_SIZE + fd->anchors[i][1];
        float bw = r[2] / DET_SIZE, bh = r[3] / DET_SIZE;
        c[0] = sc;
        c[1] = cx - bw / 2;
        c[2] = cy - bh / 2;
        c[3] = cx + bw / 2;
        c[4] = cy + bh / 2;
        for (int k = 0; k < FACEDET_N_KEYPOINTS; k++) {
            c[5 + 2 * k] = r[4 + 2 * k] / DET_SIZE + fd->anchors[i][0];
            c[6 + 2 * k] = r[5 + 2 * k] / DET_SIZE + fd->anchors[i][1];
        }
        nc++;
    }
    if (!nc)
        return 0;
    /* Weighted NMS, first cluster only: the top candidate and everything overlapping it
     * (IoU > 0.3), averaged with score weights; the cluster keeps the top score. */
    int top = 0;
    for (int i = 1; i < nc; i++)
        if (fd->cand[(size_t)i * stride] > fd->cand[(size_t)top * stride])
            top = i;
    const float *t = fd->cand + (size_t)top * stride;
    double acc[16] = {0}, wsum = 0;
    for (int i = 0; i < nc; i++) {
        const float *c = fd->cand + (size_t)i * stride;
        if (i != top && iou(c + 1, t + 1) <= NMS_IOU)
            continue;
        for (int k = 1; k < stride; k++)
            acc[k - 1] += c[0] * c[k];
        wsum += c[0];
    }
    float v[16];
    for (int k = 0; k < stride - 1; k++)
        v[k] = (float)(acc[k] / wsum);
    /* Back from letterbox units to image pixels. */
#define TO_X(u) (((u) * DET_SIZE - ox) / s)
#define TO_Y(u) (((u) * DET_SIZE - oy) / s)
    best->score = t[0];
    best->x0 = TO_X(v[0]);
    best->y0 = TO_Y(v[1]);
    best->x1 = TO_X(v[2]);
    best->y1 = TO_Y(v[3]);
    for (int k = 0; k < FACEDET_N_KEYPOINTS; k++) {
        best->kp[k][0] = TO_X(v[4 + 2 * k]);
        best->kp[k][1] = TO_Y(v[5 + 2 * k]);
    }
#undef TO_X
#undef TO_Y
    return 1;
}

void facedet_roi_from_box(const facedet_box_t *box, facedet_roi_t *roi)
{
    roi->cx = (box->x0 + box->x1) / 2;
    roi->cy = (box->y0 + box->y1) / 2;
    roi->size = fmaxf(box->x1 - box->x0, box->y1 - box->y0) * ROI_SCALE;
    /* Keypoint 0 is the subject's right eye (image left), 1 the left eye. */
    roi->angle = atan2f(box->kp[1][1] - box->kp[0][1], box->kp[1][0] - box->kp[0][0]);
}

/* The next frame's ROI from landmarks: axes from the eye corners 33 -> 263, centre and side
 * (1.5x) from the points' extent along those axes. */
static void facedet_roi_from_mesh(const facedet_mesh_t *mesh, facedet_roi_t *roi)
{
    const float *r = mesh->pts[FACEDET_MESH_RIGHT_EYE_OUTER], *l = mesh->pts[FACEDET_MESH_LEFT_EYE_OUTER];
    float a = atan2f(l[1] - r[1], l[0] - r[0]), ca = cosf(a), sa = sinf(a);
    float umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (int i = 0; i < FACEDET_N_MESH; i++) {
        float x = mesh->pts[i][0], y = mesh->pts[i][1];
        float u = x * ca + y * sa, v = -x * sa + y * ca;
        umin = fminf(umin, u);
        umax = fmaxf(umax, u);
        vmin = fminf(vmin, v);
        vmax = fmaxf(vmax, v);
    }
    float uc = (umin + umax) / 2, vc = (vmin + vmax) / 2;
    roi->cx = uc * ca - vc * sa;
    roi->cy = uc * sa + vc * ca;
    roi->size = fmaxf(umax - umin, vmax - vmin) * ROI_SCALE;
    roi->angle = a;
}

void facedet_box_from_mesh(const facedet_mesh_t *mesh, facedet_box_t *box)
{
    box->x0 = box->y0 = INFINITY;
    box->x1 = box->y1 = -INFINITY;
    for (int i = 0; i < FACEDET_N_MESH; i++) {
        box->x0 = fminf(box->x0, mesh->pts[i][0]);
        box->x1 = fmaxf(box->x1, mesh->pts[i][0]);
        box->y0 = fminf(box->y0, mesh->pts[i][1]);
        box->y1 = fmaxf(box->y1, mesh->pts[i][1]);
    }
    box->score = mesh->presence;
    /* The detector's keypoints from the mesh: eye centres, nose tip, mouth centre; the ear
     * tragions have no mesh point, the face's side extremes (234, 454) stand in. */
    static const int pairs[FACEDET_N_KEYPOINTS][2] = {
        {FACEDET_MESH_RIGHT_EYE_OUTER, FACEDET_MESH_RIGHT_EYE_INNER},
        {FACEDET_MESH_LEFT_EYE_OUTER, FACEDET_MESH_LEFT_EYE_INNER},
        {FACEDET_MESH_NOSE_TIP, FACEDET_MESH_NOSE_TIP},
        {FACEDET_MESH_UPPER_LIP, FACEDET_MESH_LOWER_LIP},
        {234, 234},
        {454, 454},
    };
    for (int k = 0; k < FACEDET_N_KEYPOINTS; k++)
        for (int c = 0; c < 2; c++)
            box->kp[k][c] = (mesh->pts[pairs[k][0]][c] + mesh->pts[pairs[k][1]][c]) / 2;
}

int facedet_mesh(facedet_t *fd, const uint8_t *rgb, int width, int height,
                 const facedet_roi_t *roi, facedet_mesh_t *mesh, char *err, size_t errsz)
{
    if (!fd || !rgb || !roi || !mesh || width <= 0 || height <= 0 || !(roi->size > 0) ||
        !isfinite(roi->cx) || !isfinite(roi->cy) || !isfinite(roi->angle))
        return err_fail(err, errsz, FACEDET_EARG, "facedet_mesh: bad arguments");
    float ca = cosf(roi->angle), sa = sinf(roi->angle), half = roi->size / 2;
    float step = roi->size / MESH_SIZE;
    float o[2] = {roi->cx - half * ca + half * sa, roi->cy - half * sa - half * ca};
    float ex[2] = {ca * step, sa * step}, ey[2] = {-sa * step, ca * step};
    sample(rgb, width, height, cnn_input(fd->mesh, 0), MESH_SIZE, o, ex, ey, 1.0f, 0.0f, 0);
    char why[256];
    if (cnn_run(fd->mesh, why, sizeof why))
        return err_fail(err, errsz, FACEDET_ERUN, "face mesh: %s", why);
    const float *p = cnn_output(fd->mesh, fd->mesh_pts_out);
    for (int i = 0; i < FACEDET_N_MESH; i++) {
        float u = p[3 * i], v = p[3 * i + 1];
        mesh->pts[i][0] = o[0] + u * ex[0] + v * ey[0];
        mesh->pts[i][1] = o[1] + u * ex[1] + v * ey[1];
        mesh->pts[i][2] = p[3 * i + 2] * step;
    }
    mesh->n_lips = 0;
    if (fd->mesh_lips_out >= 0) {
        const float *q = cnn_output(fd->mesh, fd->mesh_lips_out);
        mesh->n_lips = FACEDET_N_LIPS;
        for (int i = 0; i < FACEDET_N_LIPS; i++) {
            float u = q[2 * i], v = q[2 * i + 1];
            mesh->lips[i][0] = o[0] + u * ex[0] + v * ey[0];
            mesh->lips[i][1] = o[1] + u * ex[1] + v * ey[1];
            if (fd->refine_lips) {
                mesh->pts[facedet_lip_index[i]][0] = mesh->lips[i][0];
                mesh->pts[facedet_lip_index[i]][1] = mesh->lips[i][1];
            }
        }
    }
    /* The refined eyes are in the same 192 x 192 crop coordinates as the mesh and the lips. */
    mesh->n_eye = 0;
    if (fd->mesh_eye_out[0] >= 0) {
        mesh->n_eye = FACEDET_N_EYE;
        for (int e = 0; e < 2; e++) {
            const float *q = cnn_output(fd->mesh, fd->mesh_eye_out[e]);
            for (int i = 0; i < FACEDET_N_EYE; i++) {
                float u = q[2 * i], v = q[2 * i + 1];
                mesh->eye[e][i][0] = o[0] + u * ex[0] + v * ey[0];
                mesh->eye[e][i][1] = o[1] + u * ex[1] + v * ey[1];
            }
        }
    }
    mesh->presence = sigmoid(cnn_output(fd->mesh, fd->mesh_score_out)[0]);
    mesh->roi = *roi;
    return FACEDET_OK;
}

/* Mesh point of each refined lip point: MediaPipe's refinement table (the lips entry of
 * tensors_to_face_landmarks_with_attention.pbtxt; also the model's own lips-crop subset, read
 * in test_cnn_ops), in its groups: the outer, inner, semi-outer and semi-inner rings, each lower
 * then upper (the upper without the corners). test_facedet_attention checks on a real face that
 * every refined point lies nearer its own mesh point than its table neighbours'. */
const int facedet_lip_index[FACEDET_N_LIPS] = {
    61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291, /* lower outer */
    185, 40, 39, 37, 0, 267, 269, 270, 409,            /* upper outer, no corners */
    78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308,  /* lower inner */
    191, 80, 81, 82, 13, 312, 311, 310, 415,           /* upper inner, no corners */
    76, 77, 90, 180, 85, 16, 315, 404, 320, 307, 306,  /* lower semi-outer */
    184, 74, 73, 72, 11, 302, 303, 304, 408,           /* upper semi-outer */
    62, 96, 89, 179, 86, 15, 316, 403, 319, 325, 292,  /* lower semi-inner */
    183, 42, 41, 38, 12, 268, 271, 272, 407,           /* upper semi-inner */
};

int facedet_has_lips(const facedet_t *fd) { return fd && fd->mesh_lips_out >= 0; }

int facedet_set_refine_lips(facedet_t *fd, int on, char *err, size_t errsz)
{
    if (!fd || (on && fd->mesh_lips_out < 0))
        return err_fail(err, errsz, FACEDET_EARG,
                        "the face mesh model has no refined lips output (1x1x1x160): use "
                        "face_landmark_with_attention.tflite");
    fd->refine_lips = on != 0;
    return FACEDET_OK;
}

int facedet_set_refine_eyes(facedet_t *fd, int on, char *err, size_t errsz)
{
    if (!fd)
        return err_fail(err, errsz, FACEDET_EARG, "facedet_set_refine_eyes: no handle");
    if (!on || fd->mesh_eye_out[0] >= 0)
        return FACEDET_OK; /* once built, the eye outputs stay (they change no other output) */
    /* The net was built without the eye sub-networks (lib/cnn's pruning): rebuilt with them.
     * The mesh, presence and lips outputs stay bit-identical (cnn_create_some computes each
     * output by the same operators whatever else is wanted). */
    cnn_net_t *net;
    int rc = load_net(fd->mesh_path, 1, 1, &net, err, errsz);
    if (rc)
        return rc;
    int l = find_named_output(net, "output_left_eye", FACEDET_N_EYE * 2);
    int r = find_named_output(net, "output_right_eye", FACEDET_N_EYE * 2);
    if (l < 0 || r < 0) {
        cnn_destroy(net);
        return err_fail(err, errsz, FACEDET_EARG,
                        "%s has no refined eye outputs (output_left_eye and output_right_eye, "
                        "1x1x1x142 each): use face_landmark_with_attention.tflite",
                        fd->mesh_path);
    }
    cnn_destroy(fd->mesh);
    fd->mesh = net;
    fd->mesh_pts_out = find_output(net, FACEDET_N_MESH * 3);
    fd->mesh_score_out = find_output(net, 1);
    fd->mesh_lips_out = find_output(net, FACEDET_N_LIPS * 2);
    fd->mesh_eye_out[0] = l, fd->mesh_eye_out[1] = r;
    return FACEDET_OK;
}

/* The refined eye points at the corners and lid middles: no table of MediaPipe's was used;
 * measured (session 16) as the refined point nearest each mesh point on open-eye frames,
 * facemark --refine-lips --refine-eyes: the demo take's 389 frames with true eyeBlink < 0.1
 * and GRID bbaf2n's 75 frames. output_left_eye lies on mesh 33/133/159/145 (the subject's
 * right eye, image left in a camera view): 33 -> 0 on 54 % of the frames (its neighbour 9 on
 * the rest, 1.0-1.4 px on average), 133 -> 8 (48 %; 7 and 23 the rest, 0.8 px), 159 -> 12
 * (94-100 %, 1.3-1.5 px), 145 -> 4 (85-90 %; 20, 1.1 px); output_right_eye on
 * 263/362/386/374 (the subject's left eye) likewise 0 (66 %; 16), 8 (50 %; 7), 12 (94-100 %),
 * 4 (85-94 %). The other eye's mesh points are 23-47 px from every point of an output. Laid
 * out along the corner line, 0..15 form a closed contour (1..7 below it, 9..15 above), so the
 * corners are 0 and 8 whichever neighbour the mesh's corner is nearest on a frame;
 * test_facedet_attention checks the table on GRID frames. */
const int facedet_eye_key[2][4] = {
    {FACEDET_EYE_OUTER_PT, FACEDET_EYE_INNER_PT, FACEDET_EYE_UPPER_PT, FACEDET_EYE_LOWER_PT},
    {FACEDET_EYE_OUTER_PT, FACEDET_EYE_INNER_PT, FACEDET_EYE_UPPER_PT, FACEDET_EYE_LOWER_PT},
};

int facedet_has_eyes(const facedet_t *fd) { return fd && fd->mesh_eye_out[0] >= 0; }

void facedet_track_reset(facedet_track_t *t)
{
    memset(t, 0, sizeof *t);
}

int facedet_track(facedet_t *fd, facedet_track_t *t, const uint8_t *rgb, int width, int height,
                  facedet_result_t *res, char *err, size_t errsz)
{
    if (!fd || !t || !res)
        return err_fail(err, errsz, FACEDET_EARG, "facedet_track: bad arguments");
    memset(res, 0, sizeof *res);
    int rc;
    double t0;
    if (t->tracking) {
        t0 = avf_wall_ms();
        rc = facedet_mesh(fd, rgb, width, height, &t->roi, &res->mesh, err, errsz);
        res->mesh_ms += avf_wall_ms() - t0;
        if (rc)
            return rc;
        if (res->mesh.presence >= FACEDET_MIN_PRESENCE) {
            res->found = 1;
            facedet_box_from_mesh(&res->mesh, &res->box);
        }
    }
    if (!res->found) {
        t->tracking = 0;
        res->detected = 1;
        t0 = avf_wall_ms();
        rc = facedet_detect(fd, rgb, width, height, &res->box, err, errsz);
        res->detect_ms = avf_wall_ms() - t0;
        if (rc <= 0)
            return rc;
        facedet_roi_t roi;
        facedet_roi_from_box(&res->box, &roi);
        t0 = avf_wall_ms();
        rc = facedet_mesh(fd, rgb, width, height, &roi, &res->mesh, err, errsz);
        res->mesh_ms += avf_wall_ms() - t0;
        if (rc)
            return rc;
        res->found = res->mesh.presence >= FACEDET_MIN_PRESENCE;
    }
    if (res->found) {
        facedet_roi_from_mesh(&res->mesh, &t->roi);
        t->tracking = 1;
    }
    return res->found;
}
