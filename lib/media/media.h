/* Media file source: demux and decode a video file with sound (anything FFmpeg's libavformat
 * and libavcodec read: MPEG-1/2 program streams, AVI, MP4, MKV, ...) into what the pipe
 * carries: video frames as packed 8-bit RGB with their presentation time, and audio as 16 kHz
 * mono float chunks (libswresample; channels averaged) with their first sample's time.
 *
 * One clock: both streams' container timestamps are made relative to the earlier stream's
 * start, so the first frame or sample of whichever stream starts first is at t = 0 and the
 * offset between the streams that the file records is kept (also when only one is opened).
 *
 * Streaming: the two streams are read independently (media_video_next, media_audio_next); a
 * packet of the other stream met while demuxing is queued undecoded. Memory is flat: one
 * decoded image, audio samples for one chunk, and packet queues bounded by MEDIA_MAX_QUEUED
 * and MEDIA_MAX_QUEUED_BYTES (a file whose streams are interleaved worse than that is
 * reported with MEDIA_EINTERLEAVE, not buffered; reading one stream only avoids it).
 *
 * The library never prints: FFmpeg's own log is silenced (av_log level quiet, process-wide)
 * when the first file is opened. Functions return 0/1 or a negative MEDIA_E* code and leave a
 * one-line reason (naming the file) in err. */
#ifndef AVFACE_MEDIA_H
#define AVFACE_MEDIA_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#define MEDIA_AUDIO_RATE 16000
#define MEDIA_MAX_QUEUED 4096 /* packets of one stream held while reading the other ... */
#define MEDIA_MAX_QUEUED_BYTES (64 << 20) /* ... and their bytes */

/* lib/util/err.h's codes under this module's names. */
#define MEDIA_EIO AVF_EIO                 /* cannot open or read the file */
#define MEDIA_EFORMAT AVF_EFORMAT         /* not a media file, or a stream we need is missing */
#define MEDIA_ECODEC AVF_EUNSUPPORTED     /* no decoder for the stream's codec in this FFmpeg build */
#define MEDIA_EDECODE AVF_EFORMAT         /* corrupt data the decoder rejects */
#define MEDIA_ENOMEM AVF_ENOMEM
#define MEDIA_EINTERLEAVE AVF_ETOOBIG     /* queue bound exceeded: streams too far apart in the file */

typedef struct media media_t;

typedef struct {
    int want_video; /* nonzero: the file must have a video stream (else MEDIA_EFORMAT) */
    int want_audio; /* nonzero: the file must have an audio stream (else MEDIA_EFORMAT) */
    /* the largest picture, in pixels, that media_video_next may return and our decoder may
     * allocate (0: IMAGE_MAX_PIXELS, one COLOR frame; at most that): a stream whose size is
     * over it is refused by media_open; FFmpeg's decoder is told it (max_pixels), so a
     * damaged header later in the stream claiming a larger picture is refused before its
     * buffers exist (an undecodable packet, media_get_stats) */
    uint32_t max_pixels;
} media_opts_t;

typedef struct {
    int has_video, has_audio;
    int width, height;          /* video size as the container states it (frames may differ) */
    double fps;                 /* nominal frame rate, 0 if unknown */
    int src_rate, src_channels; /* audio as stored */
    char container[32], video_codec[32], audio_codec[32]; /* FFmpeg short names, "" if none */
    int64_t duration_us;        /* container duration, -1 if unknown */
} media_info_t;

typedef struct {
    int width, height;
    int64_t t_us;        /* presentation time on the relative clock */
    const uint8_t *rgb;  /* width*height*3 bytes, rows top to bottom; owned by the handle,
                            valid until the next media_video_next or media_close */
} media_video_t;

/* FFmpeg's log is captured from the first media_open on: no FFmpeg message reaches stderr, and
 * the last one at error level or worse becomes part of the error message it explains. */

/* Open path and set up decoders for the streams opts asks for (NULL opts = both). Streams not
 * wanted are neither decoded nor queued. Returns NULL on failure with the reason in err:
 * a file that is not media, lacks a wanted stream, or uses a codec with no decoder here. */
media_t *media_open(const char *path, const media_opts_t *opts, char *err, size_t errsz);
void media_close(media_t *m);

/* Properties of the open file (the streams in use only). */
void media_get_info(const media_t *m, media_info_t *info);

/* Decode the next video frame into *out (see media_video_t for ownership). Returns 1 with a
 * frame, 0 at the end of the video stream (decoder drained), or a negative MEDIA_E* code.
 * Frames the decoder flags as corrupt (typically the last one of a truncated file) and
 * packets it rejects are skipped and counted (media_get_stats), never returned half-filled. Timestamps are the decoder's best-effort
 * presentation times; a frame without one is placed one frame period after the last, and
 * one not after the last is moved 1 us after it (times strictly increase). */
int media_video_next(media_t *m, media_video_t *out, char *err, size_t errsz);

/* Read up to max 16 kHz mono samples into out (caller-owned) and their first sample's time
 * into *t_us. Returns the count (< max only at the end of the stream), 0 at the end, or a
 * negative MEDIA_E* code. Sample times follow the count of samples delivered from the first
 * decoded audio frame's timestamp; where a later frame's timestamp is more than 20 ms after
 * the samples so far end, the gap is filled with silence, and where it is more than 20 ms
 * before, the overlap is dropped, so audio stays on the clock the video frames use. */
long media_audio_next(media_t *m, float *out, size_t max, int64_t *t_us, char *err,
                      size_t errsz);

typedef struct {
    long dropped_frames;         /* video frames skipped, flagged corrupt by the decoder */
    long corrupt_packets;        /* packets the decoder rejected, skipped */
    double first_corrupt_s;      /* the first one's time on the relative clock (-1 unknown) */
    long discontinuities;        /* timestamp jumps re-stitched (formats that allow them:
                                    MPEG-PS/TS; a dts > 100 ms behind or 10 s ahead of its
                                    stream's prediction) */
    long audio_gaps_filled;      /* gaps filled with silence (media_audio_next) */
    long audio_overlaps_dropped; /* overlaps dropped */
} media_stats_t;

/* Counts of the repairs made so far, for a caller that wants to report them. */
void media_get_stats(const media_t *m, media_stats_t *st);

#endif
