/* libFuzzer target: the frame-content checks facemark and mlfit share (cmd/common/
 * camera_check: intrinsics of COLOR/DEPTH frames, LANDMARKS scores, boxes, points and
 * confidences), on the frames of an arbitrary stream as those programs read them: each frame
 * decoded by the generated codec, then checked. cli_die is replaced by one that checks the
 * message is the one-line "input frame N: TYPE field F..." and jumps back. Whatever passes
 * must be what the consumers rely on: finite values within +-1e6 px, focal lengths > 0 (or
 * both 0: "no intrinsics"), score and confidences in [0, 1]. */
// fuzz-link: cmd/common/camera_check.c
// fuzz-max-len: 16384
/* 16 KiB: the checks read fixed fields (intrinsics, score, box) and loop over points; the
 * largest real frame checked, a 468-point MediaPipe LANDMARKS frame (32 + 5644 bytes), fits
 * with several COLOR/DEPTH frames of small images (their checks do not depend on the image
 * size). Inputs over 60000 bytes were returned unread by the size check below anyway. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/camera_check.h"
#include "common/cli.h"
#include "frame_schema.h"

static jmp_buf die_jump;

_Noreturn void cli_die(int code, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (code != EXIT_RUNTIME || strncmp(msg, "input frame ", 12) || strchr(msg, '\n') ||
        msg[strlen(msg) - 1] == ' ')
        abort();
    longjmp(die_jump, 1);
}

static int ok_px(float v) { return fabsf(v) <= CLI_MAX_INTRINSIC_PX; }

static void intrinsics_ok(float fx, float fy, float cx, float cy)
{
    if (!ok_px(fx) || !ok_px(fy) || !ok_px(cx) || !ok_px(cy))
        abort();
    if (!(fx == 0 && fy == 0) && !(fx > 0 && fy > 0))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int pfd[2];
    if (size > 60000 || pipe(pfd))
        return 0;
    if (write(pfd[1], data, size) != (ssize_t)size)
        abort();
    close(pfd[1]);
    frame_reader_t *r = frame_reader_open(pfd[0], "fuzz");
    frame_t f;
    frame_init(&f);
    char err[256];
    long n = 0;
    while (frame_read(r, &f) == FRAME_OK) {
        n++;
        if (setjmp(die_jump))
            continue; /* refused, in one line */
        if (f.type == FRAME_DEPTH) {
            cli_check_depth_frame(&f, n);
            frame_depth_t d;
            if (frame_depth_decode(&f, &d, err, sizeof err))
                abort(); /* the check decoded it */
            intrinsics_ok(d.fx, d.fy, d.cx, d.cy);
            frame_depth_release(&d);
        } else if (f.type == FRAME_COLOR) {
            frame_color_t c;
            if (frame_color_decode(&f, &c, err, sizeof err))
                continue;
            float fx = c.fx, fy = c.fy, cx = c.cx, cy = c.cy;
            frame_color_release(&c);
            cli_check_intrinsics(n, "COLOR", fx, fy, cx, cy, 1);
            intrinsics_ok(fx, fy, cx, cy);
        } else if (f.type == FRAME_LANDMARKS) {
            static frame_landmarks_t lm; /* static: a refusal jumps past the release */
            frame_landmarks_release(&lm);
            memset(&lm, 0, sizeof lm);
            if (frame_landmarks_decode(&f, &lm, err, sizeof err))
                continue;
            cli_check_landmarks(n, lm.score, lm.box, lm.n_points, lm.points, lm.confidence);
            if (!(lm.score >= 0 && lm.score <= 1))
                abort();
            for (int k = 0; k < 4; k++)
                if (!ok_px(lm.box[k]))
                    abort();
            for (uint32_t i = 0; i < lm.n_points; i++)
                if (!ok_px(lm.points[2 * i]) || !ok_px(lm.points[2 * i + 1]) ||
                    !(lm.confidence[i] >= 0 && lm.confidence[i] <= 1))
                    abort();
            frame_landmarks_release(&lm);
            memset(&lm, 0, sizeof lm);
        }
    }
    frame_free(&f);
    frame_reader_close(r);
    close(pfd[0]);
    return 0;
}
