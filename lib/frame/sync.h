/* Timestamp matching for programs that combine frames of several types (lipregress: PSPP at
 * 100 Hz + FIT at 30 Hz; compose: FIT + MOUTH; avdb-build: PSPP + MARKERS; mlfit: COLOR +
 * DEPTH + LANDMARKS). One rule, after FFmpeg's framesync: for an event at time t, a secondary
 * type contributes its frame with the nearest timestamp at or before t (and, on request, the
 * ones before that). The ordering rules are in schemas/README.md ("Matching frames by time").
 *
 * Streams are in timestamp order per type but not across types: plp-extract writes a PLP
 * frame (time = its window centre) up to ~12.5 ms plus one audio chunk after a video frame of
 * a later time. So a match for t is final only once a frame of that type later than t has
 * arrived, the type has ended (END), or the event has waited max_wait_us of stream time (a
 * later event of the primary type more than max_wait_us after t has arrived) — then the
 * match is made with what is there (possibly nothing). frame_sync_ready() says which.
 *
 * The helper copies the payloads of the frames it keeps (history per type, ring buffer);
 * memory is bounded by the history lengths. lib/ convention: FRAME_OK or a negative FRAME_E*;
 * nothing is printed. */
#ifndef AVFACE_FRAME_SYNC_H
#define AVFACE_FRAME_SYNC_H

#include <stdint.h>

#include "frame/frame.h"

typedef struct frame_sync frame_sync_t;

/* A matcher; max_wait_us bounds how long (in stream time) an event waits for a late type.
 * NULL on allocation failure. */
frame_sync_t *frame_sync_new(int64_t max_wait_us);
void frame_sync_free(frame_sync_t *s);

/* Keep the last `history` (>= 1) frames of type. FRAME_OK or FRAME_ENOMEM. */
int frame_sync_track(frame_sync_t *s, uint16_t type, unsigned history);

/* Offer a frame read from the stream: tracked types are copied into their history (a frame
 * older than the newest kept of its type is rejected with FRAME_ESCHEMA: out of order within
 * a type); END marks every type ended. Untracked frames are ignored. Returns FRAME_OK. */
int frame_sync_push(frame_sync_t *s, const frame_t *f);

/* Note the time of the newest primary event seen (for the max_wait rule). */
void frame_sync_note_event(frame_sync_t *s, int64_t t_us);

/* 1 when the match of type for an event at t is final (see above), else 0. */
int frame_sync_ready(const frame_sync_t *s, uint16_t type, int64_t t_us);

/* The kept frame of type with the largest t_us <= t (back = 0), or the back-th frame before
 * that one (back = 1, 2, ... for the f backward neighbours of Eq. 1). NULL when there is none
 * (nothing at or before t, or not enough history). The frame lives until the next push. */
const frame_t *frame_sync_at(const frame_sync_t *s, uint16_t type, int64_t t_us, unsigned back);

#endif
