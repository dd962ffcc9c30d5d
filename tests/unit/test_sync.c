/* lib/frame/sync: at-or-before matching across interleaved types, exact-time ties, history
 * (back), out-of-order rejection, the ready rule (later frame / END / max wait). */
#include <string.h>

#include "check.h"
#include "frame/sync.h"
#include "frame_schema.h"

/* A frame of type at t whose 4-byte payload is tag (to tell copies apart). */
static frame_t mk(uint16_t type, int64_t t, uint32_t tag)
{
    static uint8_t buf[4];
    memcpy(buf, &tag, 4);
    frame_t f;
    frame_init(&f);
    f.type = type, f.t_us = t, f.len = 4, f.payload = buf, f.cap = 4;
    return f;
}

static uint32_t tag_of(const frame_t *f)
{
    uint32_t v;
    memcpy(&v, f->payload, 4);
    return v;
}

static int push(frame_sync_t *s, uint16_t type, int64_t t, uint32_t tag)
{
    frame_t f = mk(type, t, tag);
    return frame_sync_push(s, &f);
}

/* plp-extract writes a PLP of time <= t after a FIT at t: the FIT's match must wait for it. */
static void test_late_secondary_after_later_primary(void)
{
    frame_sync_t *s = frame_sync_new(100000);
    CHECK(s && frame_sync_track(s, FRAME_PSPP, 4) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 0, 100) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 10000, 110) == FRAME_OK);
    /* FIT at 33333 arrives; PSPP up to 30000 not yet. */
    frame_sync_note_event(s, 33333);
    CHECK(!frame_sync_ready(s, FRAME_PSPP, 33333));
    CHECK(tag_of(frame_sync_at(s, FRAME_PSPP, 33333, 0)) == 110); /* provisional */
    CHECK(push(s, FRAME_PSPP, 20000, 120) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 30000, 130) == FRAME_OK);
    CHECK(!frame_sync_ready(s, FRAME_PSPP, 33333)); /* 30000 is not later than the event */
    CHECK(push(s, FRAME_PSPP, 40000, 140) == FRAME_OK);
    CHECK(frame_sync_ready(s, FRAME_PSPP, 33333));
    const frame_t *m = frame_sync_at(s, FRAME_PSPP, 33333, 0);
    CHECK(m && m->t_us == 30000 && tag_of(m) == 130);
    frame_sync_free(s);
}

static void test_exact_time_matches(void)
{
    frame_sync_t *s = frame_sync_new(0);
    CHECK(frame_sync_track(s, FRAME_COLOR, 1) == FRAME_OK);
    CHECK(push(s, FRAME_COLOR, 5000, 1) == FRAME_OK);
    const frame_t *m = frame_sync_at(s, FRAME_COLOR, 5000, 0);
    CHECK(m && m->t_us == 5000 && m->type == FRAME_COLOR);
    CHECK(frame_sync_at(s, FRAME_COLOR, 4999, 0) == NULL); /* nothing at or before */
    /* Two frames of the same time: the one pushed last wins. */
    CHECK(frame_sync_track(s, FRAME_DEPTH, 2) == FRAME_OK);
    CHECK(push(s, FRAME_DEPTH, 5000, 7) == FRAME_OK);
    CHECK(push(s, FRAME_DEPTH, 5000, 8) == FRAME_OK);
    CHECK(tag_of(frame_sync_at(s, FRAME_DEPTH, 5000, 0)) == 8);
    CHECK(tag_of(frame_sync_at(s, FRAME_DEPTH, 5000, 1)) == 7);
    frame_sync_free(s);
}

static void test_history_back(void)
{
    frame_sync_t *s = frame_sync_new(0);
    CHECK(frame_sync_track(s, FRAME_PSPP, 3) == FRAME_OK);
    for (int k = 0; k < 6; k++)
        CHECK(push(s, FRAME_PSPP, k * 10000, (uint32_t)k) == FRAME_OK);
    /* Kept: 30000, 40000, 50000 (3 of them). */
    CHECK(tag_of(frame_sync_at(s, FRAME_PSPP, 45000, 0)) == 4);
    CHECK(tag_of(frame_sync_at(s, FRAME_PSPP, 45000, 1)) == 3);
    CHECK(frame_sync_at(s, FRAME_PSPP, 45000, 2) == NULL); /* 20000 fell out of the ring */
    CHECK(tag_of(frame_sync_at(s, FRAME_PSPP, 99999, 2)) == 3);
    CHECK(frame_sync_at(s, FRAME_PSPP, 99999, 3) == NULL);
    CHECK(frame_sync_at(s, FRAME_PSPP, 29999, 0) == NULL); /* older than anything kept */
    CHECK(frame_sync_at(s, FRAME_FIT, 99999, 0) == NULL);  /* untracked */
    frame_sync_free(s);
}

static void test_copies_survive_reader_buffer_reuse(void)
{
    frame_sync_t *s = frame_sync_new(0);
    CHECK(frame_sync_track(s, FRAME_MOUTH, 2) == FRAME_OK);
    uint8_t buf[4] = {1, 2, 3, 4};
    frame_t f;
    frame_init(&f);
    f.type = FRAME_MOUTH, f.t_us = 10, f.len = 4, f.payload = buf, f.cap = 4;
    CHECK(frame_sync_push(s, &f) == FRAME_OK);
    buf[0] = 9; /* the reader reuses its buffer */
    const frame_t *m = frame_sync_at(s, FRAME_MOUTH, 10, 0);
    CHECK(m && m->len == 4 && m->payload[0] == 1 && m->payload != buf);
    frame_sync_free(s);
}

static void test_out_of_order_within_type_rejected(void)
{
    frame_sync_t *s = frame_sync_new(0);
    CHECK(frame_sync_track(s, FRAME_PSPP, 4) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 20000, 1) == FRAME_OK);
    CHECK(push(s, FRAME_PSPP, 10000, 2) == FRAME_ESCHEMA);
    /* The rejected frame is not kept. */
    CHECK(frame_sync_at(s, FRAME_PSPP, 15000, 0) == NULL);
    CHECK(tag_of(frame_sync_at(s, FRAME_PSPP, 20000, 0)) == 1);
    /* Another type at an older time is fine: order is per type. */
    CHECK(frame_sync_track(s, FRAME_FIT, 1) == FRAME_OK);
    CHECK(push(s, FRAME_FIT, 5000, 3) == FRAME_OK);
    /* Untracked frames are ignored, whatever their time. */
    CHECK(push(s, FRAME_COLOR, -5, 4) == FRAME_OK);
    frame_sync_free(s);
}

static void test_end_makes_ready(void)
{
    frame_sync_t *s = frame_sync_new(1000000);
    CHECK(frame_sync_track(s, FRAME_MOUTH, 1) == FRAME_OK);
    CHECK(frame_sync_track(s, FRAME_PSPP, 1) == FRAME_OK);
    frame_sync_note_event(s, 50000);
    CHECK(!frame_sync_ready(s, FRAME_MOUTH, 50000));
    CHECK(!frame_sync_ready(s, FRAME_PSPP, 50000));
    CHECK(push(s, FRAME_END, 60000, 0) == FRAME_OK);
    CHECK(frame_sync_ready(s, FRAME_MOUTH, 50000));
    CHECK(frame_sync_ready(s, FRAME_PSPP, 50000));
    CHECK(frame_sync_at(s, FRAME_MOUTH, 50000, 0) == NULL); /* ready, with nothing */
    frame_sync_free(s);
}

static void test_max_wait(void)
{
    frame_sync_t *s = frame_sync_new(100000);
    CHECK(frame_sync_track(s, FRAME_MOUTH, 2) == FRAME_OK);
    frame_sync_note_event(s, 0);
    CHECK(!frame_sync_ready(s, FRAME_MOUTH, 0));
    frame_sync_note_event(s, 100000); /* exactly max_wait later: still waiting */
    CHECK(!frame_sync_ready(s, FRAME_MOUTH, 0));
    frame_sync_note_event(s, 100001);
    CHECK(frame_sync_ready(s, FRAME_MOUTH, 0));
    CHECK(!frame_sync_ready(s, FRAME_MOUTH, 33333)); /* a later event still waits */
    /* An older event noted late does not move the clock back. */
    frame_sync_note_event(s, 50);
    CHECK(frame_sync_ready(s, FRAME_MOUTH, 0));
    frame_sync_free(s);
}

int main(void)
{
    RUN(test_late_secondary_after_later_primary);
    RUN(test_exact_time_matches);
    RUN(test_history_back);
    RUN(test_copies_survive_reader_buffer_reuse);
    RUN(test_out_of_order_within_type_rejected);
    RUN(test_end_makes_ready);
    RUN(test_max_wait);
    CHECK_EXIT();
}
