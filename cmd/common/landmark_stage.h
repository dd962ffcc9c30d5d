/* The COLOR -> LANDMARKS stage that facemark (the real detector) and facemark-sim (ground-truth
 * landmarks of an avsynth recording) share: one frame loop, one DEPTH matching rule and one
 * output check, the detector a callback (paper Sec. 5.1, the sparse feature points). */
#ifndef AVFACE_CLI_LANDMARK_STAGE_H
#define AVFACE_CLI_LANDMARK_STAGE_H

#include <stdint.h>

#include "frame_schema.h"

/* A detector: one COLOR frame at t_us (and the DEPTH frame of exactly that time, or NULL) to
 * one LANDMARKS payload in *lm, whose points/confidence arrays the detector owns until its
 * next call; score 0 and no points when there is no face. It exits (cli_die) on a runtime
 * error. */
typedef void (*landmark_detect_fn)(void *ctx, int64_t t_us, const frame_color_t *colour,
                                   const frame_depth_t *depth, frame_landmarks_t *lm);

/* Run the stage from stdin to stdout until END of input: every input frame passes through
 * (COLOR and DEPTH checked first: cli_check_intrinsics, cli_check_depth_frame, issue 12); each
 * COLOR frame is followed by one LANDMARKS frame with its timestamp, written once a DEPTH
 * frame of the same time that follows it has been passed on, or as soon as the next frame
 * shows there is none (a DEPTH frame of that time just before it is used too: lib/frame/sync's
 * exact-time match). A detector output with a non-finite value is written as no face (issue
 * 12). Exits 1 with one line on a bad input frame or a failed write; returns at the end of a
 * clean stream, with everything flushed and closed. */
void landmark_stage_run(landmark_detect_fn detect, void *ctx);

#endif
