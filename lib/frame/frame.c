/* Frame reader and writer (contract in frame.h). */
#include "frame.h"

#include <errno.h>
#include <stddef.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/uio.h>
#include <unistd.h>

#include "util/crc32.h"

void frame_init(frame_t *f) { memset(f, 0, sizeof *f); }

void frame_free(frame_t *f)
{
    free(f->payload);
    frame_init(f);
}

int frame_reserve(frame_t *f, size_t len)
{
    if (len <= f->cap)
        return FRAME_OK;
    size_t cap = f->cap ? f->cap : 256;
    while (cap < len)
        cap *= 2;
    uint8_t *p = realloc(f->payload, cap);
    if (!p)
        return FRAME_ENOMEM;
    f->payload = p;
    f->cap = cap;
    return FRAME_OK;
}

static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}
static void put_u64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t get_u64(const uint8_t *p) { return (uint64_t)get_u32(p) | ((uint64_t)get_u32(p + 4) << 32); }

/* ---- reader ---- */

#define READ_BUF 65536

struct frame_reader {
    int fd;
    char name[64];
    size_t pos, end;     /* unread bytes are buf[pos..end) */
    uint64_t offset;     /* stream offset of buf[pos] */
    uint64_t count;
    int last_was_end;  /* the last frame read was an END */
    int allow_no_end;  /* frame_reader_allow_no_end */
    int no_end;        /* end of input met without a preceding END */
    char err[256];
    uint8_t buf[READ_BUF];  /* last: frame_reader_open zeroes only the fields before it */
};

frame_reader_t *frame_reader_open(int fd, const char *name)
{
    /* The 64 KiB buffer is left unzeroed (only bytes read() filled are ever looked at):
     * zeroing it cost a fuzz target 300 us an input in page faults, more than the parse. */
    frame_reader_t *r = malloc(sizeof *r);
    if (!r)
        return NULL;
    memset(r, 0, offsetof(frame_reader_t, buf));
    r->fd = fd;
    snprintf(r->name, sizeof r->name, "%s", name ? name : "input");
    return r;
}

void frame_reader_close(frame_reader_t *r) { free(r); }
void frame_reader_allow_no_end(frame_reader_t *r) { r->allow_no_end = 1; }
int frame_reader_ended_without_end(const frame_reader_t *r) { return r->no_end; }
const char *frame_reader_error(const frame_reader_t *r) { return r->err; }
uint64_t frame_reader_offset(const frame_reader_t *r) { return r->offset; }
uint64_t frame_reader_count(const frame_reader_t *r) { return r->count; }

static int rfail(frame_reader_t *r, int code, uint64_t at, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = snprintf(r->err, sizeof r->err, "%s: byte %llu: ", r->name, (unsigned long long)at);
    vsnprintf(r->err + n, sizeof r->err - (size_t)n, fmt, ap);
    va_end(ap);
    return code;
}

/* Copy exactly n bytes into dst (or discard if dst is NULL). Returns the number copied: fewer
 * than n only at end of stream; -1 on a read error (message set). */
static long read_exact(frame_reader_t *r, uint8_t *dst, size_t n)
{
    size_t got = 0;
    while (got < n) {
        if (r->pos == r->end) {
            /* Large payloads (images) go straight from the pipe into dst: one copy fewer. */
            int direct = dst && n - got >= READ_BUF;
            ssize_t k = direct ? read(r->fd, dst + got, n - got) : read(r->fd, r->buf, READ_BUF);
            if (k < 0) {
                if (errno == EINTR)
                    continue;
                rfail(r, FRAME_EIO, r->offset, "read failed: %s", strerror(errno));
                return -1;
            }
            if (k == 0)
                break;
            if (direct) {
                got += (size_t)k;
                r->offset += (uint64_t)k;
                continue;
            }
            r->pos = 0;
            r->end = (size_t)k;
        }
        size_t take = r->end - r->pos;
        if (take > n - got)
            take = n - got;
        if (dst)
            memcpy(dst + got, r->buf + r->pos, take);
        r->pos += take;
        r->offset += take;
        got += take;
    }
    return (long)got;
}

int frame_read(frame_reader_t *r, frame_t *f)
{
    uint8_t h[FRAME_HEADER_SIZE];
    uint64_t start = r->offset;
    long got = read_exact(r, h, sizeof h);
    if (got < 0)
        return FRAME_EIO;
    if (got == 0) {
        if (r->last_was_end || r->no_end || r->allow_no_end) {
            r->no_end |= !r->last_was_end;
            return FRAME_EOF;
        }
        r->no_end = 1;
        if (r->count == 0)
            return rfail(r, FRAME_ENOEND, start,
                         "input ended without END (upstream stopped?): no frames at all");
        return rfail(r, FRAME_ENOEND, start,
                     "input ended without END (upstream stopped?) after %llu frames",
                     (unsigned long long)r->count);
    }
    /* Judge the magic first: a short non-frame file is "not frames", not "truncated". */
    if (got >= 4 && memcmp(h, FRAME_MAGIC, 4) != 0)
        return rfail(r, FRAME_EMAGIC, start,
                     "not an avface frame (magic %02x%02x%02x%02x, want \"AVFR\"); is this raw "
                     "audio? convert it with wav2frames",
                     h[0], h[1], h[2], h[3]);
    if (got < (long)sizeof h)
        return rfail(r, FRAME_ETRUNC, start,
                     "truncated frame header (%ld of %d bytes); the stream was cut short", got,
                     FRAME_HEADER_SIZE);
    if (memcmp(h, FRAME_MAGIC, 4) != 0)
        return rfail(r, FRAME_EMAGIC, start,
                     "not an avface frame (magic %02x%02x%02x%02x, want \"AVFR\"); is this raw "
                     "audio? convert it with wav2frames",
                     h[0], h[1], h[2], h[3]);
    uint16_t version = get_u16(h + 4);
    if (version != FRAME_VERSION)
        return rfail(r, FRAME_EMAGIC, start, "frame version %u, this build reads %u", version,
                     FRAME_VERSION);
    uint32_t len = get_u32(h + 8);
    if (len > FRAME_MAX_PAYLOAD)
        return rfail(r, FRAME_ETOOBIG, start, "payload length %u over the %u-byte limit", len,
                     FRAME_MAX_PAYLOAD);
    if (frame_reserve(f, len ? len : 1) != FRAME_OK)
        return rfail(r, FRAME_ENOMEM, start, "out of memory for a %u-byte payload", len);
    got = read_exact(r, f->payload, len);
    if (got < 0)
        return FRAME_EIO;
    if ((uint32_t)got < len)
        return rfail(r, FRAME_ETRUNC, start, "truncated frame: payload has %ld of %u bytes", got,
                     len);
    uint32_t crc = get_u32(h + 12);
    uint32_t actual = avf_crc32(f->payload, len);
    if (crc != actual)
        return rfail(r, FRAME_ECRC, start, "payload CRC %08x does not match header %08x (corrupt frame)",
                     actual, crc);
    uint16_t type = get_u16(h + 6);
    if (type == FRAME_TYPE_END && len != FRAME_END_PAYLOAD)
        return rfail(r, FRAME_ESCHEMA, start, "END frame with a %u-byte payload, want %d", len,
                     FRAME_END_PAYLOAD);
    r->last_was_end = type == FRAME_TYPE_END;
    f->type = type;
    f->len = len;
    f->crc = crc;
    f->crc_valid = 1;
    f->seq = get_u64(h + 16);
    f->t_us = (int64_t)get_u64(h + 24);
    r->count++;
    return FRAME_OK;
}

/* ---- writer ---- */

struct frame_writer {
    int fd;
    uint8_t *buf;
    size_t len, cap;
    uint64_t seq;
    int failed; /* sticky: after EPIPE/EIO nothing more is written */
    char err[256];
};

frame_writer_t *frame_writer_open(int fd)
{
    frame_writer_t *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->fd = fd;
    signal(SIGPIPE, SIG_IGN);
    return w;
}

const char *frame_writer_error(const frame_writer_t *w) { return w->err; }

void frame_writer_set_error(frame_writer_t *w, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(w->err, sizeof w->err, fmt, ap);
    va_end(ap);
}
uint64_t frame_writer_count(const frame_writer_t *w) { return w->seq; }

/* Write the n buffers whole (writev, again after a short write); the sticky failure code and
 * its message on a closed pipe or a write error. */
static int write_all(frame_writer_t *w, struct iovec *iov, int n)
{
    while (n > 0) {
        ssize_t k = writev(w->fd, iov, n);
        if (k < 0) {
            if (errno == EINTR)
                continue;
            if (errno == EPIPE) {
                snprintf(w->err, sizeof w->err, "output pipe closed");
                return w->failed = FRAME_EPIPE;
            }
            snprintf(w->err, sizeof w->err, "write failed: %s", strerror(errno));
            return w->failed = FRAME_EIO;
        }
        size_t left = (size_t)k;
        while (n > 0 && left >= iov->iov_len) {
            left -= iov->iov_len;
            iov++;
            n--;
        }
        if (n > 0) {
            iov->iov_base = (uint8_t *)iov->iov_base + left;
            iov->iov_len -= left;
        }
    }
    return FRAME_OK;
}

int frame_writer_flush(frame_writer_t *w)
{
    if (w->failed)
        return w->failed;
    struct iovec iov = {w->buf, w->len};
    int rc = write_all(w, &iov, w->len ? 1 : 0);
    if (rc != FRAME_OK)
        return rc;
    w->len = 0;
    return FRAME_OK;
}

int frame_writer_close(frame_writer_t *w)
{
    if (!w)
        return FRAME_OK;
    int rc = frame_writer_flush(w);
    free(w->buf);
    free(w);
    return rc;
}

/* Frames are appended to the buffer whole; the buffer is written out when a flush is asked for
 * or when it passes this size, so memory stays bounded even if a program never flushes. */
#define WRITE_SOFT_LIMIT (1u << 20)

/* Payloads this large bypass the buffer: the buffered frames are flushed, then the header and
 * the payload go out in one writev -- one copy fewer for the images every stage passes on
 * (an RGB-D frame is 1.5 MB). Order and sequence numbers are as through the buffer. */
#define WRITE_DIRECT_MIN (1u << 16)

static void stamp_header(uint8_t *h, uint16_t type, uint32_t len, uint32_t crc, uint64_t seq,
                         int64_t t_us)
{
    memcpy(h, FRAME_MAGIC, 4);
    put_u16(h + 4, FRAME_VERSION);
    put_u16(h + 6, type);
    put_u32(h + 8, len);
    put_u32(h + 12, crc);
    put_u64(h + 16, seq);
    put_u64(h + 24, (uint64_t)t_us);
}

static int write_direct(frame_writer_t *w, uint16_t type, int64_t t_us, const void *payload,
                        uint32_t len, uint32_t crc)
{
    int rc = frame_writer_flush(w);
    if (rc != FRAME_OK)
        return rc;
    uint8_t h[FRAME_HEADER_SIZE];
    stamp_header(h, type, len, crc, w->seq, t_us);
    struct iovec iov[2] = {{h, sizeof h}, {(void *)payload, len}};
    rc = write_all(w, iov, 2);
    if (rc != FRAME_OK)
        return rc;
    w->seq++;
    return FRAME_OK;
}

int frame_write(frame_writer_t *w, uint16_t type, int64_t t_us, const void *payload, uint32_t len)
{
    if (len >= WRITE_DIRECT_MIN && len <= FRAME_MAX_PAYLOAD && !w->failed)
        return write_direct(w, type, t_us, payload, len, avf_crc32(payload, len));
    uint8_t *dst = frame_write_begin(w, len);
    if (!dst)
        return w->failed ? w->failed : (len > FRAME_MAX_PAYLOAD ? FRAME_ETOOBIG : FRAME_ENOMEM);
    if (len)
        memcpy(dst, payload, len);
    return frame_write_commit(w, type, t_us, len);
}

uint8_t *frame_write_begin(frame_writer_t *w, uint32_t len)
{
    if (w->failed)
        return NULL;
    if (len > FRAME_MAX_PAYLOAD) {
        snprintf(w->err, sizeof w->err, "payload length %u over the %u-byte limit", len,
                 FRAME_MAX_PAYLOAD);
        return NULL;
    }
    size_t need = w->len + FRAME_HEADER_SIZE + len;
    if (need > w->cap) {
        size_t cap = w->cap ? w->cap : 4096;
        while (cap < need)
            cap *= 2;
        uint8_t *b = realloc(w->buf, cap);
        if (!b) {
            snprintf(w->err, sizeof w->err, "out of memory for a %u-byte frame", len);
            return NULL;
        }
        w->buf = b;
        w->cap = cap;
    }
    return w->buf + w->len + FRAME_HEADER_SIZE;
}

/* Stamp the header of the frame whose payload sits after the buffered bytes. */
static int commit_with_crc(frame_writer_t *w, uint16_t type, int64_t t_us, uint32_t len,
                           uint32_t crc)
{
    stamp_header(w->buf + w->len, type, len, crc, w->seq, t_us);
    w->len += FRAME_HEADER_SIZE + len;
    w->seq++;
    if (w->len >= WRITE_SOFT_LIMIT)
        return frame_writer_flush(w);
    return FRAME_OK;
}

int frame_write_commit(frame_writer_t *w, uint16_t type, int64_t t_us, uint32_t len)
{
    return commit_with_crc(w, type, t_us, len,
                           avf_crc32(w->buf + w->len + FRAME_HEADER_SIZE, len));
}

int frame_write_frame(frame_writer_t *w, const frame_t *f)
{
    if (f->len >= WRITE_DIRECT_MIN && f->len <= FRAME_MAX_PAYLOAD && !w->failed)
        return write_direct(w, f->type, f->t_us, f->payload, f->len,
                            f->crc_valid ? f->crc : avf_crc32(f->payload, f->len));
    uint8_t *dst = frame_write_begin(w, f->len);
    if (!dst)
        return w->failed ? w->failed : FRAME_ENOMEM;
    if (f->len)
        memcpy(dst, f->payload, f->len);
    return commit_with_crc(w, f->type, f->t_us, f->len,
                           f->crc_valid ? f->crc : avf_crc32(f->payload, f->len));
}
