/* The recording writer behind a thread (recording.h, recording_queue_*): kinect-grab --record
 * hands each frame over by copy and carries on capturing while PNG and EXR are encoded (issue
 * 11: 15-25 ms a frame inside the capture loop). The queue is bounded in bytes; when it is full
 * the capture side waits (nothing is dropped) and the wait is counted. */
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "frame/frame.h"
#include "recording/recording.h"
#include "util/clock.h"
#include "util/err.h"

enum { OP_CAMERA, OP_VIDEO, OP_AUDIO, OP_DEPTH };

typedef struct op {
    struct op *next;
    int kind;
    int64_t t_us;
    image_intrinsics_t intr;   /* OP_CAMERA, OP_DEPTH */
    int have_intr;             /* OP_DEPTH */
    uint8_t *rgb;              /* OP_VIDEO: into data */
    uint16_t *depth_mm;        /* OP_VIDEO: into data, or NULL */
    float *x;                  /* OP_AUDIO: into data */
    size_t n, bytes;
    unsigned char data[];
} op_t;

struct recording_queue {
    recording_writer_t *w;
    pthread_t thread;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    op_t *head, *tail;
    size_t bytes, max_bytes;
    int width, height; /* the camera, once set */
    int closing, failed, rc;
    char err[1400];
    recording_queue_stats_t st;
};

static void *writer(void *arg)
{
    recording_queue_t *q = arg;
    char err[1400];
    for (;;) {
        pthread_mutex_lock(&q->mu);
        while (!q->head && !q->closing)
            pthread_cond_wait(&q->cv, &q->mu);
        op_t *o = q->head;
        if (!o) { /* closing and drained */
            pthread_mutex_unlock(&q->mu);
            return NULL;
        }
        int failed = q->failed;
        pthread_mutex_unlock(&q->mu);
        int rc = 0;
        err[0] = 0;
        if (!failed) { /* after an error the rest is only freed: the files end where it was */
            if (o->kind == OP_CAMERA)
                rc = recording_writer_camera(q->w, &o->intr, err, sizeof err);
            else if (o->kind == OP_DEPTH)
                rc = recording_writer_depth(q->w, o->t_us, o->depth_mm,
                                            o->have_intr ? &o->intr : NULL, err, sizeof err);
            else if (o->kind == OP_VIDEO)
                rc = recording_writer_video(q->w, o->t_us, o->rgb, o->depth_mm, err,
                                            sizeof err);
            else
                rc = recording_writer_audio(q->w, o->t_us, o->x, o->n, err, sizeof err);
        }
        pthread_mutex_lock(&q->mu);
        q->head = o->next;
        if (!q->head)
            q->tail = NULL;
        q->bytes -= o->bytes;
        if (rc && !q->failed) {
            q->failed = 1, q->rc = rc;
            memcpy(q->err, err, sizeof err);
        }
        pthread_cond_broadcast(&q->cv);
        pthread_mutex_unlock(&q->mu);
        free(o);
    }
}

recording_queue_t *recording_queue_new(recording_writer_t *w, size_t max_bytes, char *err,
                                       size_t errsz)
{
    recording_queue_t *q = calloc(1, sizeof *q);
    if (!q) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    q->w = w, q->max_bytes = max_bytes;
    pthread_mutex_init(&q->mu, NULL);
    pthread_cond_init(&q->cv, NULL);
    /* The thread starts with every signal blocked: SIGINT/SIGTERM reach the capture loop,
     * whose blocked device read they interrupt. */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    int bad = pthread_create(&q->thread, NULL, writer, q);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (bad) {
        pthread_cond_destroy(&q->cv);
        pthread_mutex_destroy(&q->mu);
        free(q);
        err_set(err, errsz, "cannot start the recording's writer thread");
        return NULL;
    }
    return q;
}

/* Append o (bytes counted), waiting while the queue is over its bound; the writer's first
 * error instead, once it has one. */
static int push(recording_queue_t *q, op_t *o, char *err, size_t errsz)
{
    pthread_mutex_lock(&q->mu);
    /* an item bigger than the bound still goes in alone */
    if (!q->failed && q->head && q->bytes + o->bytes > q->max_bytes) {
        double t0 = avf_wall_ms();
        q->st.waits++;
        while (!q->failed && q->head && q->bytes + o->bytes > q->max_bytes)
            pthread_cond_wait(&q->cv, &q->mu);
        double dt = avf_wall_ms() - t0;
        q->st.wait_ms += dt;
        if (dt > q->st.max_wait_ms)
            q->st.max_wait_ms = dt;
    }
    if (q->failed) {
        int rc = q->rc;
        err_set(err, errsz, "%s", q->err);
        pthread_mutex_unlock(&q->mu);
        free(o);
        return rc;
    }
    o->next = NULL;
    if (q->tail)
        q->tail->next = o;
    else
        q->head = o;
    q->tail = o;
    q->bytes += o->bytes;
    q->st.items++;
    if (q->bytes > q->st.max_bytes)
        q->st.max_bytes = q->bytes;
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
    return RECORDING_OK;
}

static op_t *new_op(int kind, size_t data_bytes, char *err, size_t errsz)
{
    op_t *o = calloc(1, sizeof *o + data_bytes);
    if (!o)
        err_set(err, errsz, "out of memory (%zu bytes for the recording's queue)", data_bytes);
    else
        o->kind = kind, o->bytes = sizeof *o + data_bytes;
    return o;
}

int recording_queue_camera(recording_queue_t *q, const image_intrinsics_t *intr, char *err,
                           size_t errsz)
{
    if (q->width)
        return err_fail(err, errsz, RECORDING_EARG, "the recording's camera is already set");
    if (!recording_size_fits(intr->width, intr->height, 3))
        return err_fail(err, errsz, RECORDING_ETOOBIG, "camera size %dx%d is over the %u MiB "
                        "frame limit", intr->width, intr->height, FRAME_MAX_PAYLOAD >> 20);
    op_t *o = new_op(OP_CAMERA, 0, err, errsz);
    if (!o)
        return RECORDING_ENOMEM;
    o->intr = *intr;
    q->width = intr->width, q->height = intr->height;
    return push(q, o, err, errsz);
}

int recording_queue_video(recording_queue_t *q, int64_t t_us, const uint8_t *rgb,
                          const uint16_t *depth_mm, char *err, size_t errsz)
{
    if (!q->width)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no camera yet");
    size_t px = (size_t)q->width * (size_t)q->height;
    size_t depth_at = (px * 3 + 7) & ~(size_t)7;
    op_t *o = new_op(OP_VIDEO, depth_at + (depth_mm ? px * sizeof *depth_mm : 0), err, errsz);
    if (!o)
        return RECORDING_ENOMEM;
    o->t_us = t_us;
    o->rgb = o->data;
    memcpy(o->rgb, rgb, px * 3);
    if (depth_mm) {
        o->depth_mm = (uint16_t *)(void *)(o->data + depth_at);
        memcpy(o->depth_mm, depth_mm, px * sizeof *depth_mm);
    }
    return push(q, o, err, errsz);
}

int recording_queue_depth(recording_queue_t *q, int64_t t_us, const uint16_t *depth_mm,
                          const image_intrinsics_t *intr, char *err, size_t errsz)
{
    if (!q->width)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no camera yet");
    size_t px = (size_t)q->width * (size_t)q->height;
    op_t *o = new_op(OP_DEPTH, px * sizeof *depth_mm, err, errsz);
    if (!o)
        return RECORDING_ENOMEM;
    o->t_us = t_us;
    if (intr)
        o->intr = *intr, o->have_intr = 1;
    o->depth_mm = (uint16_t *)(void *)o->data;
    memcpy(o->depth_mm, depth_mm, px * sizeof *depth_mm);
    return push(q, o, err, errsz);
}

int recording_queue_audio(recording_queue_t *q, int64_t t_us, const float *x, size_t n,
                          char *err, size_t errsz)
{
    op_t *o = new_op(OP_AUDIO, n * sizeof *x, err, errsz);
    if (!o)
        return RECORDING_ENOMEM;
    o->t_us = t_us, o->n = n;
    o->x = (float *)(void *)o->data;
    memcpy(o->x, x, n * sizeof *x);
    return push(q, o, err, errsz);
}

int recording_queue_close(recording_queue_t *q, recording_queue_stats_t *st, char *err,
                          size_t errsz)
{
    if (!q)
        return RECORDING_OK;
    pthread_mutex_lock(&q->mu);
    q->closing = 1;
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
    pthread_join(q->thread, NULL); /* every queued frame written (or freed after an error) */
    int rc = q->failed ? q->rc : RECORDING_OK;
    if (rc)
        err_set(err, errsz, "%s", q->err);
    char e2[1400];
    int rc2 = recording_writer_close(q->w, e2, sizeof e2);
    if (rc2 && !rc) {
        rc = rc2;
        err_set(err, errsz, "%s", e2);
    }
    if (st)
        *st = q->st;
    pthread_cond_destroy(&q->cv);
    pthread_mutex_destroy(&q->mu);
    free(q);
    return rc;
}
