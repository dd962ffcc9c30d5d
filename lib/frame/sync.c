/* Timestamp matching (contract in sync.h; the rules in schemas/README.md, "Matching frames by
 * time"). After FFmpeg's framesync: a secondary type contributes its newest frame at or before
 * the event's time. Each tracked type keeps a ring of copied frames so that the stream reader's
 * one frame buffer can be reused at once. */
#include "frame/sync.h"

#include <stdlib.h>
#include <string.h>

#include "frame_schema.h"

typedef struct {
    uint16_t type;
    unsigned cap;  /* ring slots */
    unsigned n;    /* frames kept (<= cap) */
    unsigned head; /* slot the next frame goes to */
    frame_t *ring;
} hist_t;

struct frame_sync {
    int64_t max_wait_us;
    int have_event;
    int64_t last_event_us;
    int ended;
    unsigned n_types;
    hist_t *types;
};

frame_sync_t *frame_sync_new(int64_t max_wait_us)
{
    frame_sync_t *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->max_wait_us = max_wait_us < 0 ? 0 : max_wait_us;
    return s;
}

void frame_sync_free(frame_sync_t *s)
{
    if (!s)
        return;
    for (unsigned i = 0; i < s->n_types; i++) {
        for (unsigned k = 0; k < s->types[i].cap; k++)
            frame_free(&s->types[i].ring[k]);
        free(s->types[i].ring);
    }
    free(s->types);
    free(s);
}

static hist_t *find(const frame_sync_t *s, uint16_t type)
{
    for (unsigned i = 0; i < s->n_types; i++)
        if (s->types[i].type == type)
            return &s->types[i];
    return NULL;
}

/* The i-th newest kept frame (i = 0 the newest); i < h->n. */
static frame_t *nth_newest(const hist_t *h, unsigned i)
{
    return &h->ring[(h->head + h->cap - 1 - i) % h->cap];
}

int frame_sync_track(frame_sync_t *s, uint16_t type, unsigned history)
{
    if (history < 1)
        history = 1;
    frame_t *ring = calloc(history, sizeof *ring);
    if (!ring)
        return FRAME_ENOMEM;
    hist_t *h = find(s, type);
    if (h) {
        /* Re-tracking with another length starts the type's history afresh. */
        for (unsigned k = 0; k < h->cap; k++)
            frame_free(&h->ring[k]);
        free(h->ring);
    } else {
        hist_t *t = realloc(s->types, (s->n_types + 1) * sizeof *t);
        if (!t) {
            free(ring);
            return FRAME_ENOMEM;
        }
        s->types = t;
        h = &s->types[s->n_types++];
    }
    for (unsigned k = 0; k < history; k++)
        frame_init(&ring[k]);
    *h = (hist_t){type, history, 0, 0, ring};
    return FRAME_OK;
}

int frame_sync_push(frame_sync_t *s, const frame_t *f)
{
    if (f->type == FRAME_END) {
        s->ended = 1;
        return FRAME_OK;
    }
    hist_t *h = find(s, f->type);
    if (!h)
        return FRAME_OK;
    /* Equal timestamps are kept (the later one wins a lookup); an older one would break the
     * at-or-before search, which relies on each ring being sorted. */
    if (h->n && f->t_us < nth_newest(h, 0)->t_us)
        return FRAME_ESCHEMA;
    frame_t *slot = &h->ring[h->head];
    if (frame_reserve(slot, f->len))
        return FRAME_ENOMEM;
    if (f->len)
        memcpy(slot->payload, f->payload, f->len);
    slot->type = f->type;
    slot->seq = f->seq;
    slot->t_us = f->t_us;
    slot->len = f->len;
    slot->crc = f->crc;
    slot->crc_valid = f->crc_valid; /* the copy is byte-identical, so a verified CRC stays so */
    h->head = (h->head + 1) % h->cap;
    if (h->n < h->cap)
        h->n++;
    return FRAME_OK;
}

void frame_sync_note_event(frame_sync_t *s, int64_t t_us)
{
    if (!s->have_event || t_us > s->last_event_us)
        s->last_event_us = t_us;
    s->have_event = 1;
}

int frame_sync_ready(const frame_sync_t *s, uint16_t type, int64_t t_us)
{
    if (s->ended)
        return 1;
    const hist_t *h = find(s, type);
    if (!h)
        return 1; /* untracked: nothing will ever be kept, so waiting gains nothing */
    if (h->n && nth_newest(h, 0)->t_us > t_us)
        return 1;
    if (s->have_event && s->last_event_us - t_us > s->max_wait_us)
        return 1;
    return 0;
}

const frame_t *frame_sync_at(const frame_sync_t *s, uint16_t type, int64_t t_us, unsigned back)
{
    const hist_t *h = find(s, type);
    if (!h)
        return NULL;
    for (unsigned i = 0; i < h->n; i++) {
        const frame_t *f = nth_newest(h, i);
        if (f->t_us <= t_us)
            return back < h->n - i ? nth_newest(h, i + back) : NULL;
    }
    return NULL;
}
