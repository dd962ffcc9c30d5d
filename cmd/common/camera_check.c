#include "common/camera_check.h"

#include <math.h>
#include <stdio.h>

#include "common/cli.h"
#include "frame_schema.h"

static void bad(long frame, const char *type, const char *field, long idx, float v,
                const char *want)
{
    char at[32] = "";
    if (idx >= 0)
        snprintf(at, sizeof at, "[%ld]", idx);
    if (isfinite(v))
        cli_die(EXIT_RUNTIME, "input frame %ld: %s field %s%s is %g (%s)", frame, type, field, at,
                (double)v, want);
    cli_die(EXIT_RUNTIME, "input frame %ld: %s field %s%s is %s (%s)", frame, type, field, at,
            isnan(v) ? "NaN" : v > 0 ? "+Inf" : "-Inf", want);
}

void cli_check_intrinsics(long frame, const char *type, float fx, float fy, float cx, float cy,
                          int allow_zero)
{
    const char *names[4] = {"fx", "fy", "cx", "cy"};
    float v[4] = {fx, fy, cx, cy};
    for (int k = 0; k < 4; k++)
        if (!(fabsf(v[k]) <= CLI_MAX_INTRINSIC_PX))
            bad(frame, type, names[k], -1, v[k],
                "intrinsics must be finite pixels within +-1e6; fix the camera calibration");
    if (allow_zero && fx == 0 && fy == 0)
        return;
    for (int k = 0; k < 2; k++)
        if (!(v[k] > 0))
            bad(frame, type, names[k], -1, v[k], "the focal length must be > 0");
}

void cli_check_landmarks(long frame, float score, const float box[4], uint32_t n_points,
                         const float *points, const float *confidence)
{
    if (!(score >= 0 && score <= 1))
        bad(frame, "LANDMARKS", "score", -1, score, "a detector score lies in [0, 1]");
    for (int k = 0; k < 4; k++)
        if (!(fabsf(box[k]) <= CLI_MAX_INTRINSIC_PX))
            bad(frame, "LANDMARKS", "box", k, box[k], "pixels, finite");
    for (uint32_t i = 0; i < 2 * n_points; i++)
        if (!(fabsf(points[i]) <= CLI_MAX_INTRINSIC_PX))
            bad(frame, "LANDMARKS", "points", (long)i, points[i], "pixels, finite");
    for (uint32_t i = 0; i < n_points; i++)
        if (!(confidence[i] >= 0 && confidence[i] <= 1))
            bad(frame, "LANDMARKS", "confidence", (long)i, confidence[i], "lies in [0, 1]");
}

void cli_check_depth_frame(const frame_t *f, long n)
{
    char err[256];
    frame_depth_t d;
    if (frame_depth_decode(f, &d, err, sizeof err))
        cli_die(EXIT_RUNTIME, "input frame %ld: bad DEPTH frame: %s", n, err);
    float fx = d.fx, fy = d.fy, cx = d.cx, cy = d.cy;
    frame_depth_release(&d);
    cli_check_intrinsics(n, "DEPTH", fx, fy, cx, cy, 1);
}
