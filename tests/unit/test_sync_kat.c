/* lib/frame/sync's ready rule at its boundary (sync.h: "a match for t is final only once a
 * frame of that type later than t has arrived", END, or the bounded wait): a frame exactly
 * at t does not make the match final -- a second frame with the same timestamp may still
 * arrive, and the at-or-before match is then that newer one. */
#include <string.h>

#include "check.h"
#include "frame/sync.h"
#include "frame_schema.h"

static int push(frame_sync_t *s, uint16_t type, int64_t t, uint32_t tag)
{
    static uint8_t buf[4];
    memcpy(buf, &tag, 4);
    frame_t f;
    frame_init(&f);
    f.type = type, f.t_us = t, f.len = 4, f.payload = buf, f.cap = 4;
    return frame_sync_push(s, &f);
}

static uint32_t tag_of(const frame_t *f)
{
    uint32_t v;
    memcpy(&v, f->payload, 4);
    return v;
}

static void test_frame_at_t_is_not_final(void)
{
    frame_sync_t *s = frame_sync_new(100000);
    CHECK(s && frame_sync_track(s, FRAME_PSPP, 4) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 20000, 1) == FRAME_OK);
    CHECK(frame_sync_ready(s, FRAME_PSPP, 20000) == 0); /* only a frame at t, not later */
    CHECK(frame_sync_ready(s, FRAME_PSPP, 19999) == 1); /* a frame later than 19999 */
    CHECK(push(s, FRAME_PSPP, 20000, 2) == FRAME_OK);   /* same time: allowed, newer */
    CHECK(frame_sync_ready(s, FRAME_PSPP, 20000) == 0);
    const frame_t *f = frame_sync_at(s, FRAME_PSPP, 20000, 0);
    CHECK(f && tag_of(f) == 2);
    CHECK(push(s, FRAME_PSPP, 20001, 3) == FRAME_OK);
    CHECK(frame_sync_ready(s, FRAME_PSPP, 20000) == 1);
    f = frame_sync_at(s, FRAME_PSPP, 20000, 0);
    CHECK(f && tag_of(f) == 2);
    /* the bounded wait at its boundary: an event exactly max_wait after t does not yet end
     * the wait for t, one a microsecond later does */
    frame_sync_note_event(s, 200000);
    CHECK(frame_sync_ready(s, FRAME_PSPP, 100000) == 0);
    CHECK(frame_sync_ready(s, FRAME_PSPP, 99999) == 1);
    frame_sync_free(s);
}

int main(void)
{
    RUN(test_frame_at_t_is_not_final);
    CHECK_EXIT();
}
