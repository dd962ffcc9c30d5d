#include "common/landmark_stage.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "common/camera_check.h"
#include "common/cli.h"
#include "frame/sync.h"

static void emit(frame_writer_t *wr, landmark_detect_fn detect, void *ctx, int64_t t_us,
                 const frame_color_t *c, const frame_depth_t *d)
{
    char err[256];
    frame_landmarks_t lm;
    detect(ctx, t_us, c, d, &lm);
    /* Never a non-finite value in a frame (issue 12): a detector output that is not finite is
     * no face. */
    int ok = isfinite(lm.score);
    for (uint32_t i = 0; ok && i < lm.n_points; i++)
        ok = isfinite(lm.points[2 * i]) && isfinite(lm.points[2 * i + 1]) &&
             isfinite(lm.confidence[i]);
    for (int k = 0; ok && k < 4; k++)
        ok = isfinite(lm.box[k]);
    if (!ok)
        memset(&lm, 0, sizeof lm);
    cli_check_write(wr, frame_landmarks_write(wr, t_us, &lm, err, sizeof err), "LANDMARKS");
}

/* The LANDMARKS frame of the COLOR frame at t_us, with the DEPTH frame of exactly that time
 * when sync holds one; releases the colour image. */
static void emit_matched(frame_writer_t *wr, landmark_detect_fn detect, void *ctx,
                         const frame_sync_t *sync, int64_t t_us, frame_color_t *colour)
{
    const frame_t *df = frame_sync_at(sync, FRAME_DEPTH, t_us, 0);
    if (df && df->t_us == t_us) {
        frame_depth_t d;
        CLI_DECODE(depth, df, &d, "stdin");
        emit(wr, detect, ctx, t_us, colour, &d);
        frame_depth_release(&d);
    } else {
        emit(wr, detect, ctx, t_us, colour, NULL);
    }
    frame_color_release(colour);
}

void landmark_stage_run(landmark_detect_fn detect, void *ctx)
{
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    frame_color_t colour = {0};
    /* The DEPTH frame of a COLOR frame's time, matched by lib/frame/sync (exact time). */
    frame_sync_t *sync = frame_sync_new(0);
    if (!sync || frame_sync_track(sync, FRAME_DEPTH, 1))
        cli_die(EXIT_RUNTIME, "out of memory");
    int pending = 0; /* a COLOR frame waits for a DEPTH frame of its time */
    int64_t pending_t = 0;
    long n_in = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        if (f.type == FRAME_DEPTH)
            cli_check_depth_frame(&f, n_in - 1); /* before it is passed on or used */
        if (frame_sync_push(sync, &f) == FRAME_ENOMEM)
            cli_die(EXIT_RUNTIME, "out of memory");
        if (pending && f.type == FRAME_DEPTH && f.t_us == pending_t) {
            cli_check_write(wr, frame_write_frame(wr, &f), "frame");
            emit_matched(wr, detect, ctx, sync, pending_t, &colour);
            pending = 0;
            cli_flush(wr);
            continue;
        }
        if (pending) {
            emit_matched(wr, detect, ctx, sync, pending_t, &colour);
            pending = 0;
        }
        /* A COLOR frame is checked before it is passed on (issue 12: never forward a bad
         * one). */
        if (f.type == FRAME_COLOR) {
            char where[48];
            snprintf(where, sizeof where, "input frame %ld", n_in - 1);
            CLI_DECODE(color, &f, &colour, where);
            cli_check_intrinsics(n_in - 1, "COLOR", colour.fx, colour.fy, colour.cx, colour.cy, 1);
            pending = 1;
            pending_t = f.t_us;
        }
        cli_check_write(wr, frame_write_frame(wr, &f), "frame");
        cli_flush(wr);
    }
    if (pending)
        emit_matched(wr, detect, ctx, sync, pending_t, &colour);
    frame_sync_free(sync);
    cli_close_writer(wr);
    cli_reader_close(rd);
    frame_free(&f);
}
