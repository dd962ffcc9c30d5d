/* A source read ahead on its own thread (capture.h, capture_prefetch_new): the item's pixels
 * and samples are copied into a small ring of slots, so the merge loop never waits for a PNG or
 * EXR to decode while another source's items fall due (issue 11: a replayed colour frame took
 * 10-15 ms to decode inside capture_merge_next, which held the sound chunks due meanwhile). */
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "util/err.h"

typedef struct {
    capture_item_t item;
    void *data; /* the item's pixels or samples, owned */
    size_t cap;
} slot_t;

typedef struct {
    capture_source_t *inner;
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    slot_t *slot;
    int n_slots;
    int head, count; /* filled slots, oldest at head */
    int held;        /* the consumer holds the head slot (returned by the last next) */
    int done;        /* the reader stopped: status rc (0 end, < 0 error) */
    int rc;
    int stop;        /* close asked the reader to stop */
    char err[1400];
} prefetch_t;

/* Copy an item's data into slot s (grown as needed): 0, or -1 out of memory. */
static int slot_fill(slot_t *s, const capture_item_t *it)
{
    size_t n = 0;
    const void *src = NULL;
    if (it->kind == CAPTURE_COLOR)
        n = (size_t)it->width * (size_t)it->height * 3, src = it->rgb;
    else if (it->kind == CAPTURE_DEPTH)
        n = (size_t)it->width * (size_t)it->height * sizeof(uint16_t), src = it->depth_mm;
    else
        n = (size_t)it->n_samples * sizeof(float), src = it->samples;
    if (n > s->cap) {
        void *p = realloc(s->data, n);
        if (!p)
            return -1;
        s->data = p, s->cap = n;
    }
    s->item = *it;
    if (src && n)
        memcpy(s->data, src, n);
    s->item.rgb = it->kind == CAPTURE_COLOR ? s->data : NULL;
    s->item.depth_mm = it->kind == CAPTURE_DEPTH ? s->data : NULL;
    s->item.samples = it->kind == CAPTURE_AUDIO ? s->data : NULL;
    return 0;
}

static void *reader(void *arg)
{
    prefetch_t *p = arg;
    char err[1400];
    for (;;) {
        pthread_mutex_lock(&p->mu);
        while (!p->stop && p->count == p->n_slots)
            pthread_cond_wait(&p->cv, &p->mu);
        int stop = p->stop;
        int k = (p->head + p->count) % p->n_slots;
        pthread_mutex_unlock(&p->mu);
        if (stop)
            return NULL;
        capture_item_t it;
        err[0] = 0;
        int rc = capture_next(p->inner, &it, err, sizeof err);
        /* Slot k is free: only this thread writes slots outside [head, head + count). */
        if (rc > 0 && slot_fill(&p->slot[k], &it))
            rc = err_fail(err, sizeof err, CAPTURE_ENOMEM, "out of memory (read-ahead of %s)",
                          capture_source_name(p->inner));
        pthread_mutex_lock(&p->mu);
        if (rc > 0) {
            p->count++;
        } else {
            p->done = 1, p->rc = rc;
            memcpy(p->err, err, sizeof err);
        }
        pthread_cond_broadcast(&p->cv);
        pthread_mutex_unlock(&p->mu);
        if (rc <= 0)
            return NULL;
    }
}

static int prefetch_next(void *self, capture_item_t *item, char *err, size_t errsz)
{
    prefetch_t *p = self;
    pthread_mutex_lock(&p->mu);
    if (p->held) { /* the previous item's data may be reused now */
        p->held = 0;
        p->head = (p->head + 1) % p->n_slots;
        p->count--;
        pthread_cond_broadcast(&p->cv);
    }
    while (!p->count && !p->done)
        pthread_cond_wait(&p->cv, &p->mu);
    int rc;
    if (p->count) {
        *item = p->slot[p->head].item;
        p->held = 1;
        rc = 1;
    } else {
        rc = p->rc;
        if (rc < 0)
            err_set(err, errsz, "%s", p->err);
    }
    pthread_mutex_unlock(&p->mu);
    return rc;
}

static void prefetch_close(void *self)
{
    prefetch_t *p = self;
    pthread_mutex_lock(&p->mu);
    p->stop = 1;
    pthread_cond_broadcast(&p->cv);
    pthread_mutex_unlock(&p->mu);
    pthread_join(p->thread, NULL); /* after the inner next in progress returns */
    capture_close(p->inner);
    for (int i = 0; i < p->n_slots; i++)
        free(p->slot[i].data);
    free(p->slot);
    pthread_cond_destroy(&p->cv);
    pthread_mutex_destroy(&p->mu);
    free(p);
}

/* Warnings belong to the inner source; it is only asked once the reader has stopped. */
static int prefetch_warning(void *self, char *buf, size_t bufsz)
{
    prefetch_t *p = self;
    pthread_mutex_lock(&p->mu);
    int done = p->done;
    pthread_mutex_unlock(&p->mu);
    const capture_source_ops_t *ops = capture_source_ops(p->inner);
    if (!done || !ops->warning)
        return 0;
    return ops->warning(capture_source_self(p->inner), buf, bufsz);
}

static const capture_source_ops_t prefetch_ops = {prefetch_next, prefetch_close,
                                                  prefetch_warning};

capture_source_t *capture_prefetch_new(capture_source_t *inner, int n_items, char *err,
                                       size_t errsz)
{
    if (n_items < 1 || n_items > 1024) {
        capture_close(inner);
        err_set(err, errsz, "read-ahead of %d items: want 1 to 1024", n_items);
        return NULL;
    }
    prefetch_t *p = calloc(1, sizeof *p);
    /* one more slot than asked: the consumer holds one while n_items are read ahead */
    slot_t *slots = calloc((size_t)n_items + 1, sizeof *slots);
    if (!p || !slots) {
        free(p), free(slots);
        capture_close(inner);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    p->inner = inner, p->slot = slots, p->n_slots = n_items + 1;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, NULL);
    /* The thread starts with every signal blocked: SIGINT/SIGTERM reach the capture loop,
     * whose blocked device read they interrupt. */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    int bad = pthread_create(&p->thread, NULL, reader, p);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (bad) {
        pthread_cond_destroy(&p->cv);
        pthread_mutex_destroy(&p->mu);
        free(slots), free(p);
        capture_close(inner);
        err_set(err, errsz, "cannot start the read-ahead thread of %s",
                capture_source_name(inner));
        return NULL;
    }
    char name[200];
    snprintf(name, sizeof name, "%s", capture_source_name(inner));
    capture_source_t *s = capture_source_new(&prefetch_ops, p, name);
    if (!s)
        err_set(err, errsz, "out of memory");
    return s;
}
