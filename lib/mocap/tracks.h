/* Checks and repairs of a session's marker tracks before the reconstruction of paper Sec. 4.2
 * (mocap_frame): what an optical capture gets wrong — non-finite coordinates, markers not
 * seen (C3D residual < 0), labels swapped between two markers, single-frame glitches — is
 * found here, repaired where a repair is safe (short gaps interpolated, swapped labels
 * swapped back), invalidated where it is not, and every repair is reported to the caller
 * (marker, frame range, what was done) so that nothing is changed silently.
 *
 * Tracks: pos[(f * n_markers + i) * 3 + c], cm, n_frames frames at rate_hz; modified in place.
 * valid[f * n_markers + i] is written: 1 = usable position after the repairs. Non-finite
 * coordinates that are not filled are set to 0 (still invalid), so no NaN leaves here.
 *
 * lib/ convention: 0 or a negative TRACKS_E* code with the message in err; nothing printed. */
#ifndef AVFACE_MOCAP_TRACKS_H
#define AVFACE_MOCAP_TRACKS_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define TRACKS_OK AVF_OK
#define TRACKS_EARG AVF_EARG     /* sizes, options */
#define TRACKS_ENOMEM AVF_ENOMEM

typedef struct {
    uint32_t max_gap_frames; /* fill invalid runs up to this long (default 10 = 100 ms) */
    int cubic;               /* 1 = cubic Hermite fill from two neighbours per side (default),
                                0 = linear */
    float max_speed_cm_s;    /* faster than this from the last accepted position = a jump
                                (default 300: 3 cm in 10 ms) */
    float swap_min_cm;       /* a swap needs both markers to move at least this far from
                                their own last position (default 0.5; below it is noise) */
    uint32_t min_valid;      /* frames with fewer valid markers are skipped (default 6) */
} tracks_opts_t;

void tracks_opts_default(tracks_opts_t *o);

/* What a report says was done. */
typedef enum {
    TRACKS_NONFINITE = 1, /* NaN/Inf coordinates -> invalid */
    TRACKS_JUMP,          /* speed over the bound -> invalid for these frames */
    TRACKS_SWAP,          /* labels of marker and other swapped in these frames -> swapped back */
    TRACKS_FILLED,        /* invalid run (not seen, non-finite or jump) interpolated */
    TRACKS_GAP_KEPT,      /* invalid run too long or at an end -> left invalid */
    TRACKS_SKIPPED,       /* frames with fewer than min_valid valid markers (marker = UINT32_MAX) */
} tracks_kind_t;

typedef struct {
    tracks_kind_t kind;
    uint32_t marker;      /* index into the tracks (UINT32_MAX for TRACKS_SKIPPED) */
    uint32_t other;       /* TRACKS_SWAP: the other marker; else UINT32_MAX */
    uint32_t first, count; /* frame range */
} tracks_repair_t;

/* A short phrase for kind ("non-finite coordinates, invalidated", ...). */
const char *tracks_kind_name(tracks_kind_t kind);

/* Called once per repair, in no particular order across markers. */
typedef void (*tracks_report_fn)(const tracks_repair_t *r, void *user);

typedef struct {
    uint32_t nonfinite, jumps, swaps, filled, gaps_kept; /* reports of each kind */
    uint32_t frames_skipped;                             /* frames with < min_valid valid */
    uint64_t samples_invalid;                            /* marker samples left invalid */
} tracks_stats_t;

/* Check and repair the tracks, in this order: (1) non-finite coordinates and residual < 0
 * (residual may be NULL: every finite sample counts as seen) -> invalid; (2) frame by frame,
 * swapped labels: markers i, j each closer to the other's last accepted position than to
 * their own, both moved >= swap_min_cm -> the two tracks are exchanged from this frame on
 * (a later swap back ends the range); (3) jumps: a sample farther from the marker's last
 * accepted position than max_speed * elapsed time -> invalid; (4) invalid runs of at most
 * max_gap_frames with valid samples on both sides -> interpolated and valid; longer runs and
 * runs at either end stay invalid; (5) frames with fewer than min_valid valid markers are
 * counted and, when frame_ok is not NULL, flagged 0 there (frame_ok[n_frames], else 1).
 * Each repair goes to report (may be NULL) and into *stats (may be NULL).
 * Returns TRACKS_OK, TRACKS_EARG (sizes, rate, options), TRACKS_ENOMEM. */
int tracks_repair(float *pos, uint8_t *valid, const float *residual, uint32_t n_frames,
                  uint32_t n_markers, float rate_hz, const tracks_opts_t *o,
                  tracks_report_fn report, void *user, uint8_t *frame_ok,
                  tracks_stats_t *stats, char *err, size_t errsz);

#endif
