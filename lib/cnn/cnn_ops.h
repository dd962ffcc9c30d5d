/* MediaPipe's TFLite custom operators, in C for lib/cnn (which runs them between XNNPACK
 * segments), written for avface from the operators' definitions in MediaPipe's
 * mediapipe/util/tflite/operations/ (version 2 of each, which the attention face mesh
 * face_landmark_with_attention.tflite uses), and their options: FlexBuffers maps (flexbuf.h).
 *
 * Matrices are 4x4, row-major, as the operators write and read them; only rows 0 and 1 carry
 * the 2-D affine map (x' = m0 x + m1 y + m3, y' = m4 x + m5 y + m7).
 *
 * Landmarks2TransformMatrix (v2): landmarks [1,N,3] -> [1,4,4]. The rotation r = target_rotation
 * - atan2(y_right - y_left, x_right - x_left) of two landmarks; the subset's landmarks rotated by
 * r, their bounding box (w, h, centre c rotated back by -r); the matrix maps a crop pixel (x, y)
 * of an output_width x output_height crop to landmark coordinates:
 * T = shift(c) . rot(-r) . scale(scale_x w / output_width, scale_y h / output_height) .
 * shift(-output_width / 2, -output_height / 2). Options: subset_idxs (ints, read as pairs; an odd
 * last one pairs with itself, which changes nothing here), left_rotation_idx, right_rotation_idx,
 * target_rotation_radians, output_height, output_width, scale_x, scale_y — all required.
 *
 * TransformTensorBilinear (v2): a feature map [1,H,W,C] and a matrix -> [1,oh,ow,C]: output
 * pixel (x, y) samples the map bilinearly at T (x + 0.5, y + 0.5) - 0.5 (the align-corners
 * correction of v2), zero where that point lies outside [0, W-1] x [0, H-1]; a neighbour past the
 * last row or column reads 0. Options: output_height, output_width (both required).
 *
 * TransformLandmarks (v2): landmarks [1,N,D] (D 2 or 3) and a matrix -> [1,N,D]: (x, y) mapped
 * by T, z kept. No options (an empty map is accepted).
 *
 * Option parsers refuse an unknown key, a missing or ill-typed one, an out-of-range value or a
 * buffer that is not a FlexBuffers map, with a one-line reason (lib convention: a negative
 * CNN_E* code, nothing printed). The kernels trust their (checked) arguments. */
#ifndef AVFACE_CNN_OPS_H
#define AVFACE_CNN_OPS_H

#include <stddef.h>
#include <stdint.h>

#define CNN_L2T_MAX_SUBSET 1024 /* landmark indices of a Landmarks2TransformMatrix subset */
#define CNN_OP_MAX_SIDE 4096    /* largest output_height/output_width accepted */

typedef struct {
    int left, right;            /* rotation landmarks */
    float target_rotation;      /* radians */
    int out_w, out_h;
    float scale_x, scale_y;
    int n_subset;
    int32_t subset[CNN_L2T_MAX_SUBSET];
} cnn_l2t_t;

int cnn_l2t_options(const uint8_t *opt, size_t len, cnn_l2t_t *o, char *err, size_t errsz);
/* Largest landmark index the options read (for the input shape check). */
int cnn_l2t_max_index(const cnn_l2t_t *o);
/* lm: N x 3 floats, N > cnn_l2t_max_index. */
void cnn_l2t(const cnn_l2t_t *o, const float *lm, float m[16]);

int cnn_ttb_options(const uint8_t *opt, size_t len, int *out_h, int *out_w, char *err,
                    size_t errsz);
void cnn_ttb(const float *in, int h, int w, int c, const float m[16], float *out, int oh, int ow);

int cnn_tl_options(const uint8_t *opt, size_t len, char *err, size_t errsz);
void cnn_tl(const float *in, int n, int d, const float m[16], float *out);

#endif
