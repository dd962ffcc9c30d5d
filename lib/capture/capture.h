/* Capture sources behind one interface (issue 11): a source yields COLOR, DEPTH and AUDIO items
 * in non-decreasing time on one monotonic capture clock; one merge loop interleaves any number of
 * sources by timestamp; live audio is stamped by a drift estimator that fits the sound card's
 * sample clock against the capture clock (the paper's Sec. 6.1 set-up: a Kinect's RGB-D stream
 * and its microphone, aligned before PLP and landmark features are paired in Sec. 5.3-5.4).
 *
 * Sources: recording directory replay, media file replay, Kinect for Xbox 360 (libfreenect),
 * V4L2 cameras (YUYV, MJPEG, Z16 depth) and ALSA microphones. Each live backend calls its
 * system library only through an ops table (capture_v4l2_sys_t, capture_alsa_sys_t,
 * capture_freenect_sys_t) collected in a capture_env_t; capture_env_real() gives the real ones
 * and capture_env_fake() a scripted fake of each (devices present, formats, and the faults
 * not found / no permission / busy / disconnected after N frames) on a virtual clock, so every
 * device path runs without hardware.
 *
 * lib/ convention: 0 or a negative CAPTURE_E* code with a one-line message (with the fix) in
 * err; nothing printed. */
#ifndef AVFACE_CAPTURE_H
#define AVFACE_CAPTURE_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define CAPTURE_OK AVF_OK
#define CAPTURE_ENOTFOUND AVF_ENOTFOUND     /* no such device */
#define CAPTURE_EPERM AVF_EPERM             /* no permission (message names the udev rule) */
#define CAPTURE_EBUSY AVF_EBUSY             /* another program has it */
#define CAPTURE_EDISCONNECT AVF_EDISCONNECT /* unplugged or stopped sending mid-stream */
#define CAPTURE_EFORMAT AVF_EFORMAT         /* bad data (a recording, a frame) or no usable format */
#define CAPTURE_EIO AVF_EIO
#define CAPTURE_ENOMEM AVF_ENOMEM
#define CAPTURE_EARG AVF_EARG
#define CAPTURE_EORDER AVF_EORDER           /* a source's timestamps went backwards */

/* The rate of every AUDIO item (16 kHz mono, the pipe's). */
#define CAPTURE_AUDIO_RATE 16000

typedef enum { CAPTURE_COLOR = 1, CAPTURE_DEPTH = 2, CAPTURE_AUDIO = 3 } capture_kind_t;

/* One captured item. Pixel and sample pointers belong to the source and stay valid until the
 * next call of that source's next (or its close). Intrinsics are pixels, 0 when unknown. */
typedef struct {
    capture_kind_t kind;
    int64_t t_us;               /* exposure time / first sample's time, capture clock */
    int width, height;          /* COLOR, DEPTH */
    float fx, fy, cx, cy;
    const uint8_t *rgb;         /* COLOR: width*height*3 */
    const uint16_t *depth_mm;   /* DEPTH: width*height, 0 = no reading */
    const float *samples;       /* AUDIO: 16 kHz mono, [-1, 1] */
    uint32_t n_samples;
} capture_item_t;

/* A source implementation: next returns 1 with an item, 0 at the end, < 0 on error. */
typedef struct {
    int (*next)(void *self, capture_item_t *item, char *err, size_t errsz);
    void (*close)(void *self);
    /* Optional (NULL): a one-line warning about what was read so far (damaged input skipped),
     * 1 when one was written into buf. */
    int (*warning)(void *self, char *buf, size_t bufsz);
} capture_source_ops_t;

typedef struct capture_source capture_source_t;

/* Wrap an implementation (self is closed with ops->close by capture_close). name is used in
 * messages. NULL on allocation failure (self is then closed). */
capture_source_t *capture_source_new(const capture_source_ops_t *ops, void *self,
                                     const char *name);
/* The next item: 1, 0 at the end, < 0 with err. Checks that times never decrease within the
 * source (CAPTURE_EORDER otherwise). */
int capture_next(capture_source_t *s, capture_item_t *item, char *err, size_t errsz);
const char *capture_source_name(const capture_source_t *s);
void capture_close(capture_source_t *s);
/* The implementation behind a source (for wrappers such as the read-ahead below). */
const capture_source_ops_t *capture_source_ops(const capture_source_t *s);
void *capture_source_self(const capture_source_t *s);

/* Read source inner ahead on a thread of its own, up to n_items (1..1024) items, each copied
 * (pixels, samples) into the wrapper's own buffers; the returned source yields the same items,
 * errors and end as inner, and owns inner (closed with it; close waits for a read in
 * progress). For sources whose next does slow work (a replay decoding PNG/EXR) so that the
 * merge loop never waits for it while another source's items fall due. The inner source must
 * not share unlocked state with another source read at the same time (two replay sources of
 * one recording directory are independent; the two of one media file are not). NULL with err
 * on failure (inner is closed). */
capture_source_t *capture_prefetch_new(capture_source_t *inner, int n_items, char *err,
                                       size_t errsz);

/* ---- the one merge-by-timestamp loop ---- */
typedef struct capture_merge capture_merge_t;
struct capture_clock; /* below */
/* Merge n sources (owned by the merge from now on, closed by capture_merge_close). */
capture_merge_t *capture_merge_new(capture_source_t **src, int n, char *err, size_t errsz);
/* The earliest pending item over all sources (ties: AUDIO first, then the order sources were
 * given), reading one item ahead per source. 1, 0 when every source has ended, < 0 with err
 * (the failing source's message); *which gets the source index when not NULL. */
int capture_merge_next(capture_merge_t *m, capture_item_t *item, int *which, char *err,
                       size_t errsz);
void capture_merge_close(capture_merge_t *m);
/* Pace the merge to clock c (replay at capture speed; NULL = as fast as read): each item is
 * returned when a device would have delivered it -- a video frame at its time, a sound chunk
 * once its last sample was captured (t_us + n_samples / 16 kHz) -- choosing between the
 * sources by that due time (ties: AUDIO first, then source order), so within a source the
 * order is kept and across sources items leave in delivery order. Pacing here rather than
 * inside each source's next keeps one source's wait for its next item (a video frame 33 ms on)
 * from holding back the items of the others due before it (the audio chunks in between:
 * issue 11's latency). c must outlive the merge. */
void capture_merge_set_pace(capture_merge_t *m, const struct capture_clock *c);
/* The first source warning (see capture_source_ops_t.warning): 1 with it in buf, else 0. */
int capture_merge_warning(const capture_merge_t *m, char *buf, size_t bufsz);

/* ---- one monotonic capture clock ---- */
typedef struct capture_clock {
    int64_t (*now_ns)(void *user); /* a monotonic clock in ns (CLOCK_MONOTONIC for real) */
    void (*sleep_until_ns)(void *user, int64_t t_ns);
    void *user;
    int64_t origin_ns;             /* capture time 0 */
} capture_clock_t;

/* The real clock (CLOCK_MONOTONIC) with time 0 now. */
capture_clock_t capture_clock_real(void);
/* Capture time now, µs. */
int64_t capture_clock_now_us(const capture_clock_t *c);
/* A CLOCK_MONOTONIC time (ns; e.g. a V4L2 buffer timestamp) on the capture clock, µs. */
int64_t capture_clock_from_ns(const capture_clock_t *c, int64_t mono_ns);
/* Sleep until capture time t_us (--realtime replay pacing); overflow-safe (a time near
 * INT64_MAX never wraps into the past). Returns at once for times already passed. */
void capture_clock_sleep_until(const capture_clock_t *c, int64_t t_us);

/* ---- audio/video alignment: the sound card's clock against the capture clock ---- */
typedef struct {
    double nominal_rate;      /* Hz the card was asked for */
    double n, sx, sy, sxx, sxy; /* least squares of observed time (s) on sample index */
    double x0, y0;            /* the first observation (numerical centring) */
    int64_t last_t_us;        /* the last stamp given (stamps strictly increase) */
    int have_last;
} capture_drift_t;

void capture_drift_init(capture_drift_t *d, double nominal_rate);
/* A chunk of n samples starting at sample index first was observed complete (its last sample
 * captured) at capture time end_us (read time minus what the card still buffers). Returns the
 * time stamp of the chunk's first sample from the fitted line time = a + index / rate, which
 * corrects the card's rate error instead of accumulating it; strictly increasing. */
int64_t capture_drift_stamp(capture_drift_t *d, uint64_t first, uint32_t n, int64_t end_us);
/* The measured rate error of the card against the capture clock, parts per million (positive:
 * the card runs fast), 0 until two seconds of sound have been seen. */
double capture_drift_ppm(const capture_drift_t *d);

/* ---- the system layers, one ops table per backend ---- */
struct pollfd;
typedef struct {
    int (*open)(const char *path, int flags);
    int (*close)(int fd);
    int (*ioctl)(int fd, unsigned long request, void *arg);
    void *(*mmap)(void *addr, size_t len, int prot, int flags, int fd, long offset);
    int (*munmap)(void *addr, size_t len);
    int (*poll)(struct pollfd *fds, unsigned long nfds, int timeout_ms);
    /* Device nodes present (/dev/video*), sorted, at most max; returns the count. */
    int (*list)(char (*paths)[64], int max);
    void *user;
} capture_v4l2_sys_t;

/* ALSA's pcm capture calls the backend uses (an opaque pcm handle). Return values follow
 * alsa-lib: >= 0 ok, negative errno. */
typedef struct {
    int (*open)(void **pcm, const char *name);
    int (*set_params)(void *pcm, unsigned rate, unsigned channels, unsigned latency_us);
    long (*readi)(void *pcm, int16_t *buf, unsigned long frames);
    int (*delay)(void *pcm, long *frames);
    int (*recover)(void *pcm, int err);
    int (*close)(void *pcm);
    /* Capture devices: writes "hw:N" ids and names, returns the count. */
    int (*list)(char (*ids)[32], char (*names)[96], int max);
    void *user;
} capture_alsa_sys_t;

/* libfreenect's calls (opaque context and device handles). */
typedef struct capture_freenect_sys capture_freenect_sys_t;

typedef struct {
    const capture_v4l2_sys_t *v4l2;
    const capture_alsa_sys_t *alsa;
    const capture_freenect_sys_t *freenect;
    capture_clock_t clock;
    void *fake; /* the fake's state (capture_env_free) */
} capture_env_t;

/* The real system: libc/V4L2 ioctls, alsa-lib, libfreenect, CLOCK_MONOTONIC from now. */
capture_env_t capture_env_real(void);
/* A scripted fake: scenario is a comma-separated list of devices, each
 *   BACKEND[:FORMAT][!FAULT[@N]]
 * BACKEND v4l2 (nodes /dev/video0, 1, ... in order; FORMAT yuyv (default), mjpeg or z16),
 * alsa (cards hw:0, 1, ...; FORMAT a drift in ppm, e.g. alsa:+300), kinect (devices 0, 1, ...).
 * FAULT notfound | perm | busy | disconnect (after N frames or audio chunks, default 10).
 * Frames are synthetic patterns on a virtual clock that advances as devices are waited on.
 * 0, or CAPTURE_EARG naming the bad item. Free with capture_env_free. */
int capture_env_fake(const char *scenario, capture_env_t *env, char *err, size_t errsz);
void capture_env_free(capture_env_t *env);

/* ---- sources ---- */
typedef struct {
    int width, height;  /* wanted video size (0: 640x480) */
    double fps;         /* wanted rate (0: 30) */
    double fov_deg;     /* webcam intrinsics from a field of view (0: unknown, fx = 0) */
    long audio_chunk;   /* samples per AUDIO item (0: 160) */
} capture_opts_t;

/* Replay a recording directory (lib/recording): a video source (COLOR and DEPTH) and an audio
 * source, either may be skipped (want_*); without audio.wav (a camera recorded alone) only
 * the video source when video is wanted. Writes up to 2 sources into out, returns how many
 * (>= 0) or < 0 with err. realtime: pace items to the clock. */
int capture_open_recording(const char *dir, int want_video, int want_audio, long audio_chunk,
                           const capture_clock_t *realtime, capture_source_t **out, char *err,
                           size_t errsz);
/* Replay a media file (lib/media; "-" = stdin): COLOR and/or AUDIO sources sharing one
 * demuxer; COLOR intrinsics from opts->fov_deg. Same returns as capture_open_recording. */
int capture_open_media(const char *path, int want_video, int want_audio,
                       const capture_opts_t *opts, const capture_clock_t *realtime,
                       capture_source_t **out, char *err, size_t errsz);

/* A device by spec: "kinect[:N]" (libfreenect: COLOR and registered DEPTH, the device's
 * intrinsics), "v4l2:/dev/videoN" or "/dev/videoN" (COLOR from YUYV/MJPEG, DEPTH from Z16),
 * "alsa:NAME" (AUDIO from an ALSA capture device, e.g. alsa:default, alsa:hw:1). One source
 * in *out, or < 0: CAPTURE_ENOTFOUND, CAPTURE_EPERM, CAPTURE_EBUSY with the fix in err,
 * CAPTURE_EARG for a spec that names no backend. */
int capture_open_device(const capture_env_t *env, const char *spec, const capture_opts_t *opts,
                        capture_source_t **out, char *err, size_t errsz);

/* Devices found, one line each "SPEC  description" into buf (terminated); when none, a
 * paragraph on how to get one working. Returns the number of devices. */
int capture_list_devices(const capture_env_t *env, char *buf, size_t bufsz);

/* The default live set-up when no device is named: the first Kinect, else the first V4L2
 * camera; plus a microphone when a capture card exists (a card named Kinect, else
 * alsa:default). Specs into specs[0..max), returns the count (0: nothing found). */
int capture_default_devices(const capture_env_t *env, char (*specs)[128], int max);

/* Internal: the backends (v4l2.c, alsa.c, kinect.c), called by the dispatch above. */
int capture_open_v4l2(const capture_env_t *env, const char *path, const capture_opts_t *o,
                      capture_source_t **out, char *err, size_t errsz);
int capture_open_alsa(const capture_env_t *env, const char *name, const capture_opts_t *o,
                      capture_source_t **out, char *err, size_t errsz);
int capture_open_kinect(const capture_env_t *env, int index, const capture_opts_t *o,
                        capture_source_t **out, char *err, size_t errsz);
/* Append a printf-formatted line to a --list buffer at *used (dropped when it does not fit). */
void capture_list_append(char *buf, size_t bufsz, size_t *used, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
int capture_list_v4l2(const capture_env_t *env, char *buf, size_t bufsz, size_t *used);
int capture_list_alsa(const capture_env_t *env, char *buf, size_t bufsz, size_t *used);
int capture_list_kinect(const capture_env_t *env, char *buf, size_t bufsz, size_t *used);

#endif
