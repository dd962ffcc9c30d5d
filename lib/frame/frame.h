/* Frame stream: length-prefixed binary frames over pipes (schemas/README.md has the layout).
 *
 * A reader pulls whole frames from a file descriptor, coping with short reads, and validates
 * magic, version, payload length (bounded before allocating) and CRC. A writer assembles a
 * header, numbers frames 0, 1, 2 … in its own stream, and writes complete frames; it buffers
 * until frame_writer_flush(), which every program calls once it has emitted the results of one
 * input frame, so downstream stages see them at once (real time) without a syscall per frame.
 *
 * lib/ never prints or exits: functions return FRAME_OK (0) or a negative FRAME_E* code and the
 * reader/writer keeps a message (frame_reader_error / frame_writer_error) for the caller. The
 * error codes are lib/util/err.h's AVF_E... (truncation, bad magic, CRC and schema mismatches
 * are all AVF_EFORMAT: the message says which); FRAME_EOF, FRAME_EPIPE and FRAME_ENOEND are
 * the stream's own statuses, which steer how a program ends, outside that set. */
#ifndef AVFACE_FRAME_H
#define AVFACE_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#define FRAME_MAGIC "AVFR"
#define FRAME_VERSION 1
#define FRAME_HEADER_SIZE 32
#define FRAME_MAX_PAYLOAD (64u << 20) /* 64 MiB: a 4K RGB image fits, garbage lengths do not */

#define FRAME_OK AVF_OK
#define FRAME_EIO AVF_EIO          /* read()/write() failed (errno kept in the message) */
#define FRAME_ETRUNC AVF_EFORMAT   /* stream ended inside a frame */
#define FRAME_EMAGIC AVF_EFORMAT   /* bad magic or unsupported version */
#define FRAME_ETOOBIG AVF_ETOOBIG  /* payload length over FRAME_MAX_PAYLOAD */
#define FRAME_ECRC AVF_EFORMAT     /* payload CRC mismatch */
#define FRAME_ENOMEM AVF_ENOMEM
#define FRAME_ESCHEMA AVF_EFORMAT  /* payload does not match its type's schema; frame_sync: out of order */
/* The stream's statuses (not in err.h's set, and never equal to one of its codes). */
enum {
    FRAME_EOF = 1,        /* frame_read: clean end of stream between frames */
    FRAME_EPIPE = -100,   /* downstream closed the pipe: exit quietly */
    FRAME_ENOEND = -101,  /* frame_read: stream ended between frames, but not after an END */
};

/* The END frame's type number and payload size (schemas/end.frame: u64 frames). The reader
 * checks END frames itself, since they decide how a stream ends; test_frame checks these
 * against the generated FRAME_END. */
#define FRAME_TYPE_END 12
#define FRAME_END_PAYLOAD 8

/* One frame. The payload buffer is owned by the frame and reused across frame_read() calls;
 * frame_free() releases it. */
typedef struct {
    uint16_t type;
    uint64_t seq;
    int64_t t_us;
    uint32_t len;
    uint32_t crc;   /* payload CRC as frame_read verified it ... */
    int crc_valid;  /* ... when set (only frame_read sets it; frame_init clears it) */
    uint8_t *payload;
    size_t cap;
} frame_t;

void frame_init(frame_t *f);
void frame_free(frame_t *f);
/* Make room for len payload bytes (contents kept up to the old length). 0 or FRAME_ENOMEM. */
int frame_reserve(frame_t *f, size_t len);

typedef struct frame_reader frame_reader_t;

/* Reader on fd (not closed by frame_reader_close). name is used in messages ("stdin").
 * Returns NULL only on allocation failure. */
frame_reader_t *frame_reader_open(int fd, const char *name);
void frame_reader_close(frame_reader_t *r);
/* Read the next frame into f (its payload buffer is grown as needed).
 * Returns FRAME_OK, FRAME_EOF at a clean end, or a negative code; the message then says what
 * and at which byte offset of the stream.
 *
 * A clean end is end of input right after an END frame (several ENDs, one per concatenated
 * utterance, are fine: only the last frame counts). End of input after any other frame, or
 * before any frame at all, returns FRAME_ENOEND with "input ended without END (upstream
 * stopped?)": a producer that died or was killed between two frames looks exactly like one that
 * finished, except for the missing END. A consumer writes out what it has and exits 1; calling
 * frame_read again then returns FRAME_EOF. An END frame whose payload is not the 8 bytes of
 * schemas/end.frame is FRAME_ESCHEMA. */
int frame_read(frame_reader_t *r, frame_t *f);
/* Accept end of input without END as a clean FRAME_EOF (for inspecting saved streams that may
 * be cut, e.g. framecat --count): frame_reader_ended_without_end then says whether it was. */
void frame_reader_allow_no_end(frame_reader_t *r);
/* 1 once frame_read has met end of input not preceded by an END frame, else 0. */
int frame_reader_ended_without_end(const frame_reader_t *r);
const char *frame_reader_error(const frame_reader_t *r);
/* Byte offset of the next unread byte of the stream. */
uint64_t frame_reader_offset(const frame_reader_t *r);
/* Frames successfully read so far. */
uint64_t frame_reader_count(const frame_reader_t *r);

typedef struct frame_writer frame_writer_t;

/* Writer on fd (not closed by frame_writer_close). Ignores SIGPIPE process-wide so that a
 * closed pipe surfaces as FRAME_EPIPE. Returns NULL only on allocation failure. */
frame_writer_t *frame_writer_open(int fd);
/* Flushes, then frees. Returns the flush result. */
int frame_writer_close(frame_writer_t *w);
/* Append one frame with the next sequence number. Returns FRAME_OK, FRAME_EPIPE, FRAME_EIO,
 * FRAME_ETOOBIG. The frame is either written whole or not at all as far as the caller sees:
 * the buffer is only handed to write() in whole frames. */
int frame_write(frame_writer_t *w, uint16_t type, int64_t t_us, const void *payload, uint32_t len);
/* Two-step write for encoders that build the payload in place: begin returns room for len
 * payload bytes inside the writer's buffer (NULL on failure: see frame_writer_error), commit
 * stamps the header. Nothing reaches the fd between the two calls. */
uint8_t *frame_write_begin(frame_writer_t *w, uint32_t len);
int frame_write_commit(frame_writer_t *w, uint16_t type, int64_t t_us, uint32_t len);
/* Pass a frame through unchanged but for its sequence number. When f came from frame_read
 * (crc_valid) its verified CRC is reused, so passing images on costs no checksum: the payload
 * must not have been changed since (write a changed payload with frame_write). Payloads of
 * 64 KiB and more (here and in frame_write) skip the buffer: what is buffered is flushed and the
 * frame goes out at once in one writev, without a copy. */
int frame_write_frame(frame_writer_t *w, const frame_t *f);
int frame_writer_flush(frame_writer_t *w);
const char *frame_writer_error(const frame_writer_t *w);
/* Set the message frame_writer_error returns (for encoders on top of the writer, so the caller
 * reports one reason whichever layer failed). Does not change the writer's state. */
void frame_writer_set_error(frame_writer_t *w, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
uint64_t frame_writer_count(const frame_writer_t *w);

#endif
