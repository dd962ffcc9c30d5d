/* The recording directory (schemas/recording.md), read and written in one place: what avsynth
 * writes, what `kinect-grab --replay DIR` reads and what `kinect-grab --record DIR` saves.
 *
 *   camera.json   one-line intrinsics (lib/image image_intrinsics_read/_write)
 *   video.txt     "index t_us color depth" per frame, '#' comments; depth may be "-" (a colour-
 *                 only camera), or color "-" (a depth camera's own frame at its own time, e.g.
 *                 a V4L2 Z16 node: its EXR keeps that camera's intrinsics), not both; t_us
 *                 never decreases; paths are relative, inside the directory
 *   color/NNNNNN.png  8-bit RGB, the size camera.json states
 *   depth/NNNNNN.exr  depth in metres (lib/image), the same size
 *   audio.wav     the sound; its first sample is t = 0 unless audio.txt says otherwise
 *   audio.txt     optional (written by --record): "first_sample t_us" per AUDIO chunk as it was
 *                 captured (drift-corrected times), so that a replay gives the chunks and their
 *                 times exactly; without it chunks are fixed-size and t = sample / 16 kHz
 *
 * Reading is defensive (issue 12): every image's header is read and its size checked against
 * camera.json and the 64 MiB frame limit before any pixel is decoded; `..`, absolute paths and
 * symlinks that leave the directory are refused; video.txt must be a regular file; decreasing
 * timestamps are an error; time arithmetic saturates instead of overflowing.
 *
 * lib/ convention: 0 / RECORDING_E* (< 0) with a one-line message in err; nothing printed. */
#ifndef AVFACE_RECORDING_H
#define AVFACE_RECORDING_H

#include <stddef.h>
#include <stdint.h>

#include "image/image.h"
#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define RECORDING_OK AVF_OK
#define RECORDING_EIO AVF_EIO         /* missing or unreadable file */
#define RECORDING_EFORMAT AVF_EFORMAT /* a malformed line or image */
#define RECORDING_ENOMEM AVF_ENOMEM
#define RECORDING_ETOOBIG AVF_ETOOBIG /* an image over the frame limit */
#define RECORDING_EPATH AVF_EPATH     /* a path leaving the directory */
#define RECORDING_EORDER AVF_EORDER   /* timestamps decreasing */
#define RECORDING_EARG AVF_EARG

/* Flags of recording_open. */
enum { RECORDING_VIDEO = 1, RECORDING_AUDIO = 2, RECORDING_REPLACE = 4 };

typedef struct recording recording_t;

/* One video entry as returned by recording_next_video: pixels owned by the reader, valid until
 * the next call or recording_close; depth_mm NULL when the entry has no depth ("-"). */
typedef struct {
    long index;
    int64_t t_us;
    int width, height;
    const uint8_t *rgb;         /* NULL for a depth-only entry (colour "-") */
    const uint16_t *depth_mm;
    /* A depth-only entry: the depth camera's intrinsics from its EXR (zeros when it has none,
     * and for entries with a colour image, whose depth is registered to camera.json's). */
    image_intrinsics_t depth_intr;
} recording_video_t;

/* Open recording directory dir for the streams in flags (RECORDING_VIDEO: camera.json and
 * video.txt, all of whose entries and image headers are checked now so that a bad or
 * unrendered recording fails before any output; RECORDING_AUDIO: audio.wav, and audio.txt when
 * present). audio_chunk: samples per
 * chunk without audio.txt. NULL on failure with the reason in err (naming the file and what
 * to do). */
recording_t *recording_open(const char *dir, unsigned flags, long audio_chunk, char *err,
                            size_t errsz);
void recording_close(recording_t *r);

/* Whether dir holds a sound track (audio.wav exists; it may still be unreadable). */
int recording_has_audio(const char *dir);

/* The camera.json intrinsics (zeros when video was not opened). */
const image_intrinsics_t *recording_intrinsics(const recording_t *r);

/* Timestamp of the next video entry without decoding it: 1 and *t_us, 0 at the end (or
 * without video). */
int recording_peek_video(const recording_t *r, int64_t *t_us);
/* Decode the next video entry into *v: 1, 0 at the end, or < 0 (RECORDING_EFORMAT for a bad
 * line, RECORDING_EORDER for a timestamp before the previous one, RECORDING_EPATH,
 * RECORDING_ETOOBIG, RECORDING_EIO) with file:line in err. */
int recording_next_video(recording_t *r, recording_video_t *v, char *err, size_t errsz);

/* Next audio chunk: up to max samples (16 kHz mono) into out and its first sample's time into
 * *t_us. Returns the count, 0 at the end, < 0 on a read error or a bad audio.txt. */
long recording_next_audio(recording_t *r, float *out, size_t max, int64_t *t_us, char *err,
                          size_t errsz);

/* dir/rel into out when rel is a relative path whose target stays inside dir after resolving
 * symlinks and `..` (the target must exist). RECORDING_EPATH or RECORDING_EIO otherwise. For
 * programs reading other files of a recording (facemark --simulate: truth.frames,
 * identity.txt). */
int recording_path(const char *dir, const char *rel, char *out, size_t outsz, char *err,
                   size_t errsz);

/* Image file formats of a recording. */
enum { RECORDING_PNG = 1, RECORDING_EXR = 2 };

/* Width, height and format (RECORDING_PNG or RECORDING_EXR, when format is not NULL) from an
 * image file's header without decoding it: PNG (IHDR) or OpenEXR (data window).
 * RECORDING_EFORMAT for anything else. */
int recording_image_size(const char *path, int *width, int *height, int *format, char *err,
                         size_t errsz);

/* Whether an image of width x height with bytes_per_pixel fits one frame (FRAME_MAX_PAYLOAD). */
int recording_size_fits(int width, int height, int bytes_per_pixel);

/* Saturating a + b (timestamps near INT64_MAX). */
int64_t recording_add_sat(int64_t a, int64_t b);

typedef struct recording_writer recording_writer_t;

/* Create (or reuse) directory dir and start a recording: camera.json from intr and an empty
 * video.txt when intr is not NULL; with RECORDING_AUDIO in flags, audio.wav (16 kHz mono
 * 16-bit) and audio.txt from the first audio chunk on (a session without sound has neither). Without RECORDING_REPLACE a dir that already holds those files is refused
 * (a recording is never overwritten by accident); with it they are removed first (avsynth
 * regenerating a synthetic take). Files are never written through a symlink, and a symlink
 * at dir is refused. NULL on failure with the reason in err. */
recording_writer_t *recording_writer_open(const char *dir, const image_intrinsics_t *intr,
                                          unsigned flags, char *err, size_t errsz);

/* Set the camera of a writer opened without one (live capture learns it from the first
 * frame): writes camera.json and starts video.txt. RECORDING_EARG when already set. */
int recording_writer_camera(recording_writer_t *w, const image_intrinsics_t *intr, char *err,
                            size_t errsz);

/* Append the video.txt line of frame index at t_us naming color/NNNNNN.png and (with_depth)
 * depth/NNNNNN.exr, without writing images (avsynth lists every frame before rendering); with
 * with_depth = RECORDING_DEPTH_ONLY the depth image alone (colour "-"). The line is flushed.
 * RECORDING_EORDER when t_us is before the previous line's. */
enum { RECORDING_DEPTH_ONLY = 2 };
int recording_writer_list(recording_writer_t *w, long index, int64_t t_us, int with_depth,
                          char *err, size_t errsz);
/* Write the images of frame index (rgb width*height*3 from camera.json's size; depth_mm may be
 * NULL). */
int recording_writer_images(recording_writer_t *w, long index, const uint8_t *rgb,
                            const uint16_t *depth_mm, char *err, size_t errsz);
/* A live frame: its images, then its video.txt line (so the list only ever names complete
 * frames), with the next index. */
int recording_writer_video(recording_writer_t *w, int64_t t_us, const uint8_t *rgb,
                           const uint16_t *depth_mm, char *err, size_t errsz);
/* A depth-only frame (a depth camera's own node, at its own time: colour "-" in video.txt):
 * depth_mm of camera.json's size, its EXR keeping intr's focal length and centre (camera.json's
 * when intr is NULL). RECORDING_EFORMAT when intr's size is not camera.json's,
 * RECORDING_EORDER when t_us is before the previous frame's. */
int recording_writer_depth(recording_writer_t *w, int64_t t_us, const uint16_t *depth_mm,
                           const image_intrinsics_t *intr, char *err, size_t errsz);
/* Append an audio chunk captured at t_us (its first sample's time): samples to audio.wav
 * (rounded to 16 bits; the header is kept current so a killed session stays readable) and its
 * audio.txt line. */
int recording_writer_audio(recording_writer_t *w, int64_t t_us, const float *x, size_t n,
                           char *err, size_t errsz);
/* Flush and close everything; 0 or < 0 with the reason (the writer is freed either way). */
int recording_writer_close(recording_writer_t *w, char *err, size_t errsz);

/* A writer on its own thread (live capture: PNG and EXR encoding off the capture loop). Each
 * call copies its frame into a queue bounded at max_bytes and returns; when the queue is full
 * the call waits for the writer (nothing is dropped; the waits are counted). The writer thread
 * calls recording_writer_camera/_video/_audio in the order given; its first error is returned
 * by the next call (and by close), after which nothing more is written: the files end at the
 * last frame written whole. The queue owns w from now on. NULL with err on failure (w is
 * still the caller's then). */
typedef struct recording_queue recording_queue_t;
typedef struct {
    long items;         /* frames and chunks handed over */
    long waits;         /* calls that found the queue full and waited for the writer */
    double wait_ms;     /* the time they waited in all */
    double max_wait_ms; /* the longest such wait */
    size_t max_bytes;   /* the most the queue held */
} recording_queue_stats_t;
recording_queue_t *recording_queue_new(recording_writer_t *w, size_t max_bytes, char *err,
                                       size_t errsz);
/* As recording_writer_camera / _video (rgb and depth_mm of the camera's size; depth_mm may be
 * NULL) / _audio, through the queue. */
int recording_queue_camera(recording_queue_t *q, const image_intrinsics_t *intr, char *err,
                           size_t errsz);
int recording_queue_video(recording_queue_t *q, int64_t t_us, const uint8_t *rgb,
                          const uint16_t *depth_mm, char *err, size_t errsz);
int recording_queue_audio(recording_queue_t *q, int64_t t_us, const float *x, size_t n,
                          char *err, size_t errsz);
/* As recording_writer_depth, through the queue (intr is copied; NULL = camera.json's). */
int recording_queue_depth(recording_queue_t *q, int64_t t_us, const uint16_t *depth_mm,
                          const image_intrinsics_t *intr, char *err, size_t errsz);
/* Write everything still queued, stop the thread and close the writer (recording_writer_close);
 * the statistics into *st when not NULL. 0 or the first error (q is freed either way). */
int recording_queue_close(recording_queue_t *q, recording_queue_stats_t *st, char *err,
                          size_t errsz);

#endif
