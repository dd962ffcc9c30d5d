/* Replay sources: a recording directory (lib/recording) and a media file (lib/media), each as a
 * video source and an audio source for the merge loop. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "capture/capture.h"
#include "media/media.h"
#include "recording/recording.h"
#include "util/err.h"

/* ---- recording directory ---- */

typedef struct {
    recording_t *rec;
    const capture_clock_t *pace;
    recording_video_t v;
    int depth_pending;
    float *buf;
    long chunk;
} rec_src_t;

static int rec_video_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    rec_src_t *s = self;
    const image_intrinsics_t *in = recording_intrinsics(s->rec);
    memset(it, 0, sizeof *it);
    it->fx = in->fx, it->fy = in->fy, it->cx = in->cx, it->cy = in->cy;
    if (s->depth_pending) {
        s->depth_pending = 0;
        it->kind = CAPTURE_DEPTH, it->t_us = s->v.t_us;
        it->width = s->v.width, it->height = s->v.height, it->depth_mm = s->v.depth_mm;
        return 1;
    }
    int rc = recording_next_video(s->rec, &s->v, err, errsz);
    if (rc <= 0)
        return rc < 0 ? rc : 0; /* lib/recording's codes are capture's (lib/util/err.h) */
    if (s->pace)
        capture_clock_sleep_until(s->pace, s->v.t_us);
    if (!s->v.rgb) { /* a depth camera's own frame, with its own intrinsics when recorded */
        const image_intrinsics_t *d = &s->v.depth_intr;
        if (d->fx > 0)
            it->fx = d->fx, it->fy = d->fy, it->cx = d->cx, it->cy = d->cy;
        it->kind = CAPTURE_DEPTH, it->t_us = s->v.t_us;
        it->width = s->v.width, it->height = s->v.height, it->depth_mm = s->v.depth_mm;
        return 1;
    }
    it->kind = CAPTURE_COLOR, it->t_us = s->v.t_us;
    it->width = s->v.width, it->height = s->v.height, it->rgb = s->v.rgb;
    s->depth_pending = s->v.depth_mm != NULL;
    return 1;
}

static int rec_audio_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    rec_src_t *s = self;
    int64_t t;
    long n = recording_next_audio(s->rec, s->buf, (size_t)s->chunk * 64, &t, err, errsz);
    if (n <= 0)
        return n < 0 ? (int)n : 0;
    if (s->pace)
        capture_clock_sleep_until(s->pace, t);
    memset(it, 0, sizeof *it);
    it->kind = CAPTURE_AUDIO, it->t_us = t, it->samples = s->buf, it->n_samples = (uint32_t)n;
    return 1;
}

static void rec_close(void *self)
{
    rec_src_t *s = self;
    recording_close(s->rec);
    free(s->buf);
    free(s);
}

static const capture_source_ops_t rec_video_ops = {rec_video_next, rec_close, NULL};
static const capture_source_ops_t rec_audio_ops = {rec_audio_next, rec_close, NULL};

int capture_open_recording(const char *dir, int want_video, int want_audio, long audio_chunk,
                           const capture_clock_t *realtime, capture_source_t **out, char *err,
                           size_t errsz)
{
    int n = 0;
    if (audio_chunk <= 0)
        audio_chunk = 160;
    /* A recording of a camera alone (no audio.wav) replays its video when video is wanted. */
    if (want_video && want_audio && !recording_has_audio(dir))
        want_audio = 0;
    for (int k = 0; k < 2; k++) {
        if (!(k ? want_audio : want_video))
            continue;
        rec_src_t *s = calloc(1, sizeof *s);
        if (!s)
            goto nomem;
        s->chunk = audio_chunk, s->pace = realtime;
        s->rec = recording_open(dir, k ? RECORDING_AUDIO : RECORDING_VIDEO, audio_chunk, err,
                                errsz);
        if (!s->rec) {
            free(s);
            goto fail;
        }
        /* audio.txt chunks may be longer than --audio-chunk: room for 64 of them */
        if (k && !(s->buf = malloc(sizeof(float) * (size_t)audio_chunk * 64))) {
            rec_close(s);
            goto nomem;
        }
        char name[4200];
        snprintf(name, sizeof name, "%s (%s)", dir, k ? "audio" : "video");
        if (!(out[n] = capture_source_new(k ? &rec_audio_ops : &rec_video_ops, s, name)))
            goto nomem;
        n++;
    }
    return n;
nomem:
    err_set(err, errsz, "out of memory");
fail:
    while (n > 0)
        capture_close(out[--n]);
    return CAPTURE_ENOMEM;
}

/* ---- media file ---- */

typedef struct {
    media_t *m;
    int refs;
    char path[4096];
} media_shared_t;

typedef struct {
    media_shared_t *sh;
    const capture_clock_t *pace;
    double tan_half; /* tan(fov/2), 0 = unknown intrinsics */
    float *buf;
    long chunk;
} media_src_t;

static int media_rc(int rc, const char *e, char *err, size_t errsz)
{
    if (rc == MEDIA_EINTERLEAVE)
        return err_fail(err, errsz, CAPTURE_EFORMAT, "%s (--no-audio or --no-video reads one "
                        "stream alone)", e);
    return err_fail(err, errsz, CAPTURE_EFORMAT, "%s", e);
}

static int media_video_src_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    media_src_t *s = self;
    media_video_t vf;
    char e[1200];
    int rc = media_video_next(s->sh->m, &vf, e, sizeof e);
    if (rc <= 0)
        return rc < 0 ? media_rc(rc, e, err, errsz) : 0;
    if (s->pace)
        capture_clock_sleep_until(s->pace, vf.t_us);
    memset(it, 0, sizeof *it);
    float f = s->tan_half > 0 ? (float)(0.5 * vf.width / s->tan_half) : 0.0f;
    it->kind = CAPTURE_COLOR, it->t_us = vf.t_us, it->width = vf.width, it->height = vf.height;
    it->fx = it->fy = f, it->cx = 0.5f * (float)vf.width, it->cy = 0.5f * (float)vf.height;
    it->rgb = vf.rgb;
    return 1;
}

static int media_audio_src_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    media_src_t *s = self;
    int64_t t;
    char e[1200];
    long n = media_audio_next(s->sh->m, s->buf, (size_t)s->chunk, &t, e, sizeof e);
    if (n <= 0)
        return n < 0 ? media_rc((int)n, e, err, errsz) : 0;
    if (s->pace)
        capture_clock_sleep_until(s->pace, t);
    memset(it, 0, sizeof *it);
    it->kind = CAPTURE_AUDIO, it->t_us = t, it->samples = s->buf, it->n_samples = (uint32_t)n;
    return 1;
}

static void media_src_close(void *self)
{
    media_src_t *s = self;
    if (--s->sh->refs == 0) {
        media_close(s->sh->m);
        free(s->sh);
    }
    free(s->buf);
    free(s);
}

/* What the demuxer skipped (damaged or truncated file), once, from the video side. */
static int media_warning(void *self, char *buf, size_t bufsz)
{
    media_src_t *s = self;
    media_stats_t st;
    media_get_stats(s->sh->m, &st);
    if (!st.dropped_frames && !st.corrupt_packets)
        return 0;
    char what[200] = "", pk[120] = "";
    if (st.dropped_frames)
        snprintf(what, sizeof what, "%ld corrupt video frame%s", st.dropped_frames,
                 st.dropped_frames == 1 ? "" : "s");
    if (st.corrupt_packets)
        snprintf(pk, sizeof pk, "%s%ld undecodable packet%s (the first at %.3f s)",
                 st.dropped_frames ? " and " : "", st.corrupt_packets,
                 st.corrupt_packets == 1 ? "" : "s", st.first_corrupt_s);
    snprintf(buf, bufsz, "%s: skipped %s%s; the file is damaged or truncated", s->sh->path,
             what, pk);
    return 1;
}

static const capture_source_ops_t media_video_ops = {media_video_src_next, media_src_close,
                                                     media_warning};
static const capture_source_ops_t media_audio_ops = {media_audio_src_next, media_src_close,
                                                     media_warning};

int capture_open_media(const char *path, int want_video, int want_audio,
                       const capture_opts_t *opts, const capture_clock_t *realtime,
                       capture_source_t **out, char *err, size_t errsz)
{
    char e[1200];
    media_opts_t mo = {want_video, want_audio, 0};
    /* FFmpeg's name for standard input; only streamable formats (MPEG-PS/TS, ...) read there. */
    int is_stdin = !strcmp(path, "-");
    const char *p = is_stdin ? "pipe:0" : path;
    media_t *m = media_open(p, &mo, e, sizeof e);
    if (!m) {
        /* Would one stream alone do? Then say which option gets it (a seekable file only). */
        media_opts_t one[2] = {{1, 0, 0}, {0, 1, 0}};
        for (int i = 0; i < 2 && want_audio && want_video && !is_stdin; i++) {
            char e2[1200];
            media_t *m1 = media_open(p, &one[i], e2, sizeof e2);
            if (m1) {
                media_close(m1);
                return err_fail(err, errsz, CAPTURE_EFORMAT, "%s; use %s to replay the %s "
                                "alone", e, i ? "--no-video" : "--no-audio",
                                i ? "sound" : "pictures");
            }
        }
        return err_fail(err, errsz, CAPTURE_EFORMAT, "%s", e);
    }
    media_shared_t *sh = calloc(1, sizeof *sh);
    if (!sh) {
        media_close(m);
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    }
    sh->m = m;
    snprintf(sh->path, sizeof sh->path, "%s", path);
    /* This function holds a reference while it builds the sources, so that a source closed on
     * failure never frees the demuxer under it. */
    sh->refs = 1;
    int n = 0, ok = 1;
    long chunk = opts && opts->audio_chunk > 0 ? opts->audio_chunk : 160;
    double fov = opts ? opts->fov_deg : 60.0;
    for (int k = 0; k < 2 && ok; k++) {
        if (!(k ? want_audio : want_video))
            continue;
        media_src_t *s = calloc(1, sizeof *s);
        if (!s || (k && !(s->buf = malloc(sizeof(float) * (size_t)chunk)))) {
            free(s);
            ok = 0;
            break;
        }
        s->sh = sh, s->pace = realtime, s->chunk = chunk;
        s->tan_half = fov > 0 ? tan(fov * M_PI / 360.0) : 0;
        sh->refs++;
        char name[4200];
        snprintf(name, sizeof name, "%s (%s)", path, k ? "audio" : "video");
        if (!(out[n] = capture_source_new(k ? &media_audio_ops : &media_video_ops, s, name)))
            ok = 0;
        else
            n++;
    }
    if (!ok)
        while (n > 0)
            capture_close(out[--n]);
    if (--sh->refs == 0) {
        media_close(sh->m);
        free(sh);
    }
    if (!ok)
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    return n;
}
