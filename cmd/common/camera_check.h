/* Input checks that the camera-consuming programs (facemark, mlfit) share (issue 12): a frame
 * whose intrinsics or landmark values are not finite, or absurd, is refused with one line
 * naming the frame and the field, before anything of it is passed on. */
#ifndef AVFACE_CLI_CAMERA_CHECK_H
#define AVFACE_CLI_CAMERA_CHECK_H

#include <stdint.h>

#include "frame/frame.h"

/* Largest focal length or principal-point coordinate accepted, px: a 64 MiB frame cannot hold
 * an image wide enough for more to mean anything. */
#define CLI_MAX_INTRINSIC_PX 1e6

/* Exits 1 with "PROG: input frame N: TYPE field F is V (...)" unless fx, fy, cx, cy are finite
 * and within +-CLI_MAX_INTRINSIC_PX, and fx, fy are > 0 (or both exactly 0 when allow_zero:
 * "no intrinsics", which the caller handles). */
void cli_check_intrinsics(long frame, const char *type, float fx, float fy, float cx, float cy,
                          int allow_zero);

/* Decode DEPTH frame f (input frame n) and check it and its intrinsics (0 allowed) as above;
 * exits 1 with one line on a bad one. */
void cli_check_depth_frame(const frame_t *f, long n);

/* Exits 1 with "PROG: input frame N: LANDMARKS field F[i] is V (...)" unless the score, box,
 * every point coordinate and every confidence are finite, the score and confidences in [0, 1]
 * and the coordinates within +-CLI_MAX_INTRINSIC_PX. */
void cli_check_landmarks(long frame, float score, const float box[4], uint32_t n_points,
                         const float *points, const float *confidence);

#endif
