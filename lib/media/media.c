/* Media file source on FFmpeg (libavformat demux, libavcodec decode, libswscale to RGB24,
 * libswresample to 16 kHz mono float). See media.h for the contract. */
#include "media/media.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/pixdesc.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image/image.h"
#include "util/err.h"

/* FIFO of undecoded packets of one stream, met while demuxing for the other one. */
typedef struct {
    AVPacket **p;
    int head, n, cap;
    size_t bytes;
} pkt_queue_t;

typedef struct {
    int index; /* stream index in the container, -1 when the stream is not used */
    AVStream *st;
    AVCodecContext *dec;
    pkt_queue_t q;
    int flushed; /* the decoder was sent its end-of-stream packet */
    int64_t next_dts_us; /* predicted dts of the next packet, relative clock; INT64_MIN = none */
} stream_t;

#define MEDIA_DISCONT_BACK_US 100000LL     /* a dts this far behind its prediction: a jump */
#define MEDIA_DISCONT_FWD_US 10000000LL    /* ... or this far ahead (as ffmpeg's CLI does) */
#define MEDIA_AUDIO_SLACK_US 20000LL       /* audio timestamp error tolerated before filling
                                              a gap with silence or dropping an overlap */
#define MEDIA_MAX_CHANNELS 64
/* Audio sample rates a microphone or a recording gives (8 kHz telephone .. 384 kHz studio, with
 * room below): a damaged header claiming 1 GHz (found by the fuzz target's long run, session 18)
 * made the resampler to 16 kHz take 13 s on a 13 KB file. */
#define MEDIA_MIN_RATE 1000
#define MEDIA_MAX_RATE 384000
#define MEDIA_SILENCE_CHUNK 4096

struct media {
    char path[1024];
    AVFormatContext *fmt;
    AVPacket *pkt;
    AVFrame *frame;
    stream_t v, a;
    int demux_eof;
    int64_t origin_us;
    int ts_discont;       /* the format may jump timestamps (MPEG-PS/TS): re-stitch them */
    int64_t ts_offset_us; /* added to every packet after a jump */
    long discontinuities;
    long corrupt_packets;
    double first_corrupt_s;
    /* video */
    struct SwsContext *sws;
    uint8_t *rgb;
    size_t rgb_cap;
    int64_t last_v_us, v_period_us;
    int have_last_v;
    long dropped;
    uint32_t max_pixels; /* media_opts_t's budget of one picture */
    /* audio: resampled samples not yet delivered */
    AVFrame *aframe;    /* a decoded audio frame waiting to be resampled (a_pending) */
    int a_pending, a_skip;
    int64_t a_silence;  /* input samples of silence still to feed for a gap */
    int64_t a_in_samples; /* input samples fed since a_t0_us (silence included) */
    int a_rate, a_channels, a_format;
    uint8_t **silence;  /* MEDIA_SILENCE_CHUNK silent input samples */
    long gaps_filled, overlaps_dropped;
    SwrContext *swr;
    float *fifo;
    size_t fifo_cap, fifo_head, fifo_n;
    int a_started, a_done;
    int64_t a_t0_us, a_delivered;
};

/* ---- FFmpeg's log (media.h) ---- */

/* FFmpeg's log: nothing reaches stderr; the last line at error level or worse since the
 * last reason was composed is kept (one line, this thread), because FFmpeg's error codes are
 * coarse ("Invalid data found when processing input") and its log says what was wrong
 * ("moov atom not found"). */
static _Thread_local char log_last[200];

static void log_keep(void *avcl, int level, const char *fmt, va_list vl)
{
    (void)avcl;
    if (level > AV_LOG_ERROR)
        return;
    char line[sizeof log_last];
    vsnprintf(line, sizeof line, fmt, vl);
    err_one_line(line); /* a library's text: control bytes shown as '?' */
    size_t n = strlen(line);
    while (n && (line[n - 1] == ' ' || line[n - 1] == '?'))
        line[--n] = 0; /* its trailing newline, now '?' */
    if (n)
        memcpy(log_last, line, n + 1);
}

static void media_log_capture(void)
{
    av_log_set_callback(log_keep);
}

/* ": <FFmpeg's last logged error>" into buf ("" when it logged none), and forget it. */
static const char *ffmpeg_said(char *buf, size_t n)
{
    if (log_last[0])
        snprintf(buf, n, ": %s", log_last);
    else if (n)
        buf[0] = 0;
    log_last[0] = 0;
    return buf;
}

/* The reason for FFmpeg error rc: its text, and what FFmpeg logged about it, if anything. */
static const char *av_reason(int rc, char *buf, size_t n)
{
    char text[AV_ERROR_MAX_STRING_SIZE], said[sizeof log_last + 4];
    if (av_strerror(rc, text, sizeof text) < 0)
        snprintf(text, sizeof text, "FFmpeg error %d", rc);
    ffmpeg_said(said, sizeof said);
    snprintf(buf, n, "%s%s", text, said);
    return buf;
}

static int queue_push(pkt_queue_t *q, AVPacket *src)
{
    if (q->bytes + (size_t)src->size > MEDIA_MAX_QUEUED_BYTES)
        return MEDIA_EINTERLEAVE;
    if (q->n == q->cap) {
        if (q->cap >= MEDIA_MAX_QUEUED)
            return MEDIA_EINTERLEAVE;
        int cap = q->cap ? q->cap * 2 : 16;
        AVPacket **p = malloc(sizeof *p * (size_t)cap);
        if (!p)
            return MEDIA_ENOMEM;
        for (int i = 0; i < q->n; i++)
            p[i] = q->p[(q->head + i) % q->cap];
        free(q->p);
        q->p = p;
        q->head = 0;
        q->cap = cap;
    }
    AVPacket *pk = av_packet_alloc();
    if (!pk)
        return MEDIA_ENOMEM;
    av_packet_move_ref(pk, src);
    q->p[(q->head + q->n) % q->cap] = pk;
    q->n++;
    q->bytes += (size_t)pk->size;
    return 0;
}

static AVPacket *queue_pop(pkt_queue_t *q)
{
    if (!q->n)
        return NULL;
    AVPacket *pk = q->p[q->head];
    q->head = (q->head + 1) % q->cap;
    q->n--;
    q->bytes -= (size_t)pk->size;
    return pk;
}

static void queue_free(pkt_queue_t *q)
{
    AVPacket *pk;
    while ((pk = queue_pop(q)))
        av_packet_free(&pk);
    free(q->p);
    q->p = NULL;
    q->cap = 0;
}

/* Formats that allow timestamp jumps (concatenated program streams, broadcast captures): a
 * packet whose dts is far from its stream's prediction moves the whole file's offset so the
 * clock runs on; the other stream's packets after the joint then fit their predictions. */
static void stitch_timestamps(media_t *m, stream_t *s, AVPacket *pk)
{
    AVRational tb = s->st->time_base;
    int64_t ts = pk->dts != AV_NOPTS_VALUE ? pk->dts : pk->pts;
    if (ts == AV_NOPTS_VALUE)
        return;
    int64_t t = av_rescale_q(ts, tb, AV_TIME_BASE_Q) + m->ts_offset_us;
    if (m->ts_discont && s->next_dts_us != INT64_MIN) {
        int64_t delta = t - s->next_dts_us;
        if (delta < -MEDIA_DISCONT_BACK_US || delta > MEDIA_DISCONT_FWD_US) {
            m->ts_offset_us -= delta;
            t -= delta;
            m->discontinuities++;
        }
    }
    s->next_dts_us = t + (pk->duration > 0 ? av_rescale_q(pk->duration, tb, AV_TIME_BASE_Q) : 0);
    if (m->ts_offset_us) {
        int64_t shift = av_rescale_q(m->ts_offset_us, AV_TIME_BASE_Q, tb);
        if (pk->pts != AV_NOPTS_VALUE)
            pk->pts += shift;
        if (pk->dts != AV_NOPTS_VALUE)
            pk->dts += shift;
    }
}

/* Read one packet and queue it on its stream. 1 = read one, 0 = end of file, < 0 = error. */
static int demux_one(media_t *m, char *err, size_t errsz)
{
    int rc = av_read_frame(m->fmt, m->pkt);
    if (rc == AVERROR_EOF || (rc < 0 && m->fmt->pb && avio_feof(m->fmt->pb))) {
        m->demux_eof = 1;
        return 0;
    }
    if (rc < 0) {
        char why[256];
        err_set(err, errsz, "%s: read error: %s", m->path, av_reason(rc, why, sizeof why));
        return MEDIA_EIO;
    }
    stream_t *s = m->pkt->stream_index == m->v.index   ? &m->v
                  : m->pkt->stream_index == m->a.index ? &m->a
                                                       : NULL;
    if (!s) {
        av_packet_unref(m->pkt);
        return 1;
    }
    stitch_timestamps(m, s, m->pkt);
    rc = queue_push(&s->q, m->pkt);
    av_packet_unref(m->pkt);
    if (rc == MEDIA_EINTERLEAVE)
        err_set(err, errsz, "%s: over %d %s packets or %d MiB before the next %s packet: the "
                "streams are too badly interleaved to read in step", m->path, MEDIA_MAX_QUEUED,
                s == &m->v ? "video" : "audio", MEDIA_MAX_QUEUED_BYTES >> 20,
                s == &m->v ? "audio" : "video");
    else if (rc)
        err_set(err, errsz, "%s: out of memory queueing packets", m->path);
    return rc ? rc : 1;
}

/* Next decoded frame of stream s into frame: 1 = frame, 0 = stream ended, < 0 = error. */
static int decode_next(media_t *m, stream_t *s, AVFrame *frame, const char *kind, char *err,
                       size_t errsz)
{
    char why[256];
    for (;;) {
        int rc = avcodec_receive_frame(s->dec, frame);
        if (rc == 0)
            return 1;
        if (rc == AVERROR_EOF)
            return 0;
        if (rc != AVERROR(EAGAIN)) {
            err_set(err, errsz, "%s: corrupt %s data (truncated file?): %s", m->path, kind,
                    av_reason(rc, why, sizeof why));
            return MEDIA_EDECODE;
        }
        if (!s->q.n && !m->demux_eof) {
            rc = demux_one(m, err, errsz);
            if (rc < 0)
                return rc;
            continue;
        }
        AVPacket *pk = queue_pop(&s->q);
        if (!pk && s->flushed)
            return 0;
        rc = avcodec_send_packet(s->dec, pk);
        if (pk) {
            double t = pk->pts == AV_NOPTS_VALUE ? -1.0
                       : av_q2d(s->st->time_base) * (double)pk->pts -
                             (double)m->origin_us * 1e-6;
            av_packet_free(&pk);
            /* A packet the decoder rejects is skipped: video loses that frame, audio gets
             * the gap filled with silence (media_audio_next), and the count is kept. */
            if (rc < 0 && rc != AVERROR(EAGAIN)) {
                if (!m->corrupt_packets++)
                    m->first_corrupt_s = t;
            }
        } else {
            s->flushed = 1;
        }
    }
}

/* A picture's size against lib/image's budget (IMAGE_MAX_PIXELS, IMAGE_MAX_SIDE) and the
 * caller's (media_opts_t max_pixels). */
static int check_pixels(const media_t *m, long long width, long long height, char *err,
                        size_t errsz)
{
    if (image_check_size(m->path, width, height, err, errsz))
        return MEDIA_EFORMAT;
    if (width * height > (long long)m->max_pixels)
        return err_fail(err, errsz, MEDIA_EFORMAT,
                        "'%s' is %lldx%lld pixels: over this reader's limit of %u pixels", m->path,
                        width, height, m->max_pixels);
    return 0;
}

static int open_stream(media_t *m, stream_t *s, enum AVMediaType type, const char *kind,
                       char *err, size_t errsz)
{
    const AVCodec *codec = NULL;
    int idx = av_find_best_stream(m->fmt, type, -1, -1, &codec, 0);
    if (idx == AVERROR_STREAM_NOT_FOUND) {
        err_set(err, errsz, "%s has no %s stream%s", m->path, kind,
                type == AVMEDIA_TYPE_AUDIO ? " (a silent video?)" : " (is it a video file?)");
        return MEDIA_EFORMAT;
    }
    if (idx >= 0 && (m->fmt->streams[idx]->disposition & AV_DISPOSITION_ATTACHED_PIC)) {
        err_set(err, errsz, "%s has no video stream, only a cover picture (is it a video "
                "file?)", m->path);
        return MEDIA_EFORMAT;
    }
    if (idx < 0 || !codec) {
        /* av_find_best_stream names no stream when no decoder exists; find it ourselves. */
        const char *name = "?";
        for (unsigned i = 0; i < m->fmt->nb_streams; i++)
            if (m->fmt->streams[i]->codecpar->codec_type == type) {
                name = avcodec_get_name(m->fmt->streams[i]->codecpar->codec_id);
                break;
            }
        err_set(err, errsz, "%s: no decoder for %s codec '%s' in this FFmpeg build", m->path,
                kind, name);
        return MEDIA_ECODEC;
    }
    s->index = idx;
    s->st = m->fmt->streams[idx];
    /* The container's frame size, before a decoder allocates pictures of it (the budget of
     * one COLOR frame, lib/image, or the caller's); each decoded frame is checked again in
     * media_video_next. */
    if (type == AVMEDIA_TYPE_VIDEO && (s->st->codecpar->width || s->st->codecpar->height) &&
        check_pixels(m, s->st->codecpar->width, s->st->codecpar->height, err, errsz))
        return MEDIA_EFORMAT;
    /* ... and the container's sample rate, before a decoder or a resampler is set up for it
     * (each decoded frame's is checked again in setup_resampler) */
    int rate = s->st->codecpar->sample_rate;
    if (type == AVMEDIA_TYPE_AUDIO && rate && (rate < MEDIA_MIN_RATE || rate > MEDIA_MAX_RATE)) {
        err_set(err, errsz, "%s: audio at %d Hz is not supported (%d..%d Hz; a damaged file?)",
                m->path, rate, MEDIA_MIN_RATE, MEDIA_MAX_RATE);
        return MEDIA_EFORMAT;
    }
    s->dec = avcodec_alloc_context3(codec);
    if (!s->dec) {
        err_set(err, errsz, "%s: out of memory", m->path);
        return MEDIA_ENOMEM;
    }
    char why[256];
    int rc = avcodec_parameters_to_context(s->dec, s->st->codecpar);
    if (rc >= 0) {
        s->dec->pkt_timebase = s->st->time_base;
        s->dec->thread_count = 1; /* the pipe runs one process per core */
        /* a picture over the budget later in the stream (a damaged header of a raw
         * elementary stream claiming 4000x4000: 16-22 MB buffers and 0.4 s a frame before this)
         * is refused in FFmpeg's ff_set_dimensions, before its buffers exist: that packet is
         * counted undecodable (media_get_stats), as any damaged one */
        s->dec->max_pixels = m->max_pixels;
        rc = avcodec_open2(s->dec, codec, NULL);
    }
    if (rc < 0) {
        err_set(err, errsz, "%s: cannot open the %s decoder '%s': %s", m->path, kind,
                codec->name, av_reason(rc, why, sizeof why));
        return MEDIA_ECODEC;
    }
    return 0;
}

/* avformat_find_stream_info with its probing decoders on one thread, as the decoders we open
 * (the pipe runs one process per core; FFmpeg's default starts a thread pool per stream for a
 * few probe packets: per clip, and per input of the fuzz target). Not with our picture budget:
 * a probe decoder that refuses a picture leaves the stream's size unknown (0 x 0), and the
 * budget is then checked on that size in open_stream, with a clear message. */
static int find_stream_info(AVFormatContext *fmt)
{
    unsigned n = fmt->nb_streams;
    AVDictionary **opts = n ? av_calloc(n, sizeof *opts) : NULL;
    if (n && !opts)
        return AVERROR(ENOMEM);
    for (unsigned i = 0; i < n; i++) {
        av_dict_set(&opts[i], "threads", "1", 0);
    }
    int rc = avformat_find_stream_info(fmt, opts);
    for (unsigned i = 0; i < n; i++)
        av_dict_free(&opts[i]);
    av_free(opts);
    return rc;
}

media_t *media_open(const char *path, const media_opts_t *opts, char *err, size_t errsz)
{
    media_opts_t o = opts ? *opts : (media_opts_t){1, 1, 0};
    media_log_capture();
    log_last[0] = 0; /* nothing logged before this file is about it */
    media_t *m = calloc(1, sizeof *m);
    if (!m) {
        err_set(err, errsz, "%s: out of memory", path);
        return NULL;
    }
    snprintf(m->path, sizeof m->path, "%s", path);
    m->max_pixels = o.max_pixels && o.max_pixels < IMAGE_MAX_PIXELS ? o.max_pixels
                                                                    : IMAGE_MAX_PIXELS;
    m->v.index = m->a.index = -1;
    m->v.next_dts_us = m->a.next_dts_us = INT64_MIN;
    char why[256];
    int rc = avformat_open_input(&m->fmt, path, NULL, NULL);
    if (rc < 0) {
        /* File-system errors say what to fix; anything else means the bytes are no media
         * (a probe that half-matched a container on garbage fails with EINVAL, not
         * AVERROR_INVALIDDATA). */
        if (rc == AVERROR(ENOENT) || rc == AVERROR(EACCES) || rc == AVERROR(EISDIR) ||
            rc == AVERROR(ENOMEM))
            err_set(err, errsz, "cannot open '%s': %s", path, av_reason(rc, why, sizeof why));
        else if (rc == AVERROR_INVALIDDATA)
            err_set(err, errsz, "%s is not a media file FFmpeg can read%s", path,
                    ffmpeg_said(why, sizeof why));
        else
            err_set(err, errsz, "%s is not a media file FFmpeg can read (%s)", path,
                    av_reason(rc, why, sizeof why));
        goto fail;
    }
    /* FFmpeg's tty demuxer takes any .txt/.nfo/... file as "video" of rendered text. */
    if (!strcmp(m->fmt->iformat->name, "tty")) {
        err_set(err, errsz, "%s is a text file, not a media file", path);
        goto fail;
    }
    rc = find_stream_info(m->fmt);
    if (rc < 0) {
        err_set(err, errsz, "%s: cannot read stream information: %s", path,
                av_reason(rc, why, sizeof why));
        goto fail;
    }
    if (o.want_video && open_stream(m, &m->v, AVMEDIA_TYPE_VIDEO, "video", err, errsz))
        goto fail;
    if (o.want_audio && open_stream(m, &m->a, AVMEDIA_TYPE_AUDIO, "audio", err, errsz))
        goto fail;
    if (m->v.index < 0 && m->a.index < 0) {
        err_set(err, errsz, "%s: neither video nor audio asked for", path);
        goto fail;
    }
    m->ts_discont = (m->fmt->iformat->flags & AVFMT_TS_DISCONT) != 0;
    m->pkt = av_packet_alloc();
    m->frame = av_frame_alloc();
    m->aframe = av_frame_alloc();
    if (!m->pkt || !m->frame || !m->aframe) {
        err_set(err, errsz, "%s: out of memory", path);
        goto fail;
    }
    /* The clock's origin: the earlier start of the file's video and audio streams (whether in
     * use or not, so leaving one out does not move the other on the clock). */
    int64_t origin = INT64_MAX;
    enum AVMediaType types[2] = {AVMEDIA_TYPE_VIDEO, AVMEDIA_TYPE_AUDIO};
    for (int i = 0; i < 2; i++) {
        int idx = av_find_best_stream(m->fmt, types[i], -1, -1, NULL, 0);
        const AVStream *st = idx >= 0 ? m->fmt->streams[idx] : NULL;
        if (st && st->start_time != AV_NOPTS_VALUE) {
            int64_t t = av_rescale_q(st->start_time, st->time_base, AV_TIME_BASE_Q);
            if (t < origin)
                origin = t;
        }
    }
    if (origin == INT64_MAX)
        origin = m->fmt->start_time != AV_NOPTS_VALUE ? m->fmt->start_time : 0;
    m->origin_us = origin;
    m->v_period_us = 40000;
    if (m->v.index >= 0) {
        AVRational fr = m->v.st->avg_frame_rate.num ? m->v.st->avg_frame_rate
                                                   : m->v.st->r_frame_rate;
        /* over 1000 frames/s is a damaged header (a period of 0 us once gave two frames one
         * time stamp: the fuzz target's long run, session 18): the default, as when unknown */
        if (fr.num > 0 && fr.den > 0 && av_rescale(1000000, fr.den, fr.num) >= 1000)
            m->v_period_us = av_rescale(1000000, fr.den, fr.num);
    }
    return m;
fail:
    media_close(m);
    return NULL;
}

void media_close(media_t *m)
{
    if (!m)
        return;
    stream_t *ss[2] = {&m->v, &m->a};
    for (int i = 0; i < 2; i++) {
        queue_free(&ss[i]->q);
        avcodec_free_context(&ss[i]->dec);
    }
    avformat_close_input(&m->fmt);
    av_packet_free(&m->pkt);
    av_frame_free(&m->frame);
    av_frame_free(&m->aframe);
    if (m->silence)
        av_freep(&m->silence[0]);
    av_freep(&m->silence);
    sws_freeContext(m->sws);
    swr_free(&m->swr);
    free(m->rgb);
    free(m->fifo);
    free(m);
}

static void copy_name(char *dst, size_t n, const char *src)
{
    snprintf(dst, n, "%s", src ? src : "");
}

void media_get_info(const media_t *m, media_info_t *info)
{
    memset(info, 0, sizeof *info);
    copy_name(info->container, sizeof info->container, m->fmt->iformat->name);
    info->duration_us = m->fmt->duration != AV_NOPTS_VALUE ? m->fmt->duration : -1;
    if (m->v.index >= 0) {
        const AVCodecParameters *p = m->v.st->codecpar;
        info->has_video = 1;
        info->width = p->width;
        info->height = p->height;
        info->fps = 1e6 / (double)m->v_period_us;
        copy_name(info->video_codec, sizeof info->video_codec, avcodec_get_name(p->codec_id));
    }
    if (m->a.index >= 0) {
        const AVCodecParameters *p = m->a.st->codecpar;
        info->has_audio = 1;
        info->src_rate = p->sample_rate;
        info->src_channels = p->ch_layout.nb_channels;
        copy_name(info->audio_codec, sizeof info->audio_codec, avcodec_get_name(p->codec_id));
    }
}

static int64_t frame_time_us(const media_t *m, const stream_t *s, const AVFrame *f)
{
    int64_t ts = f->best_effort_timestamp;
    if (ts == AV_NOPTS_VALUE)
        ts = f->pts;
    if (ts == AV_NOPTS_VALUE)
        return INT64_MIN;
    return av_rescale_q(ts, s->st->time_base, AV_TIME_BASE_Q) - m->origin_us;
}

int media_video_next(media_t *m, media_video_t *out, char *err, size_t errsz)
{
    if (m->v.index < 0) {
        err_set(err, errsz, "%s: video was not opened", m->path);
        return MEDIA_EFORMAT;
    }
    for (;;) {
        int rc = decode_next(m, &m->v, m->frame, "video", err, errsz);
        if (rc <= 0)
            return rc;
        AVFrame *f = m->frame;
        int64_t t = frame_time_us(m, &m->v, f);
        if (t == INT64_MIN)
            t = m->have_last_v ? m->last_v_us + m->v_period_us : 0;
        else if (m->have_last_v && t <= m->last_v_us)
            t = m->last_v_us + 1; /* broken timestamps must not reorder the pipe */
        if ((f->flags & AV_FRAME_FLAG_CORRUPT) || f->decode_error_flags || f->width <= 0 ||
            f->height <= 0) {
            m->dropped++;
            av_frame_unref(f);
            continue;
        }
        if (check_pixels(m, f->width, f->height, err, errsz)) {
            av_frame_unref(f);
            return MEDIA_EFORMAT;
        }
        size_t need = (size_t)f->width * (size_t)f->height * 3;
        if (need + 64 > m->rgb_cap) {
            uint8_t *p = realloc(m->rgb, need + 64); /* slack for SIMD row writes */
            if (!p) {
                av_frame_unref(f);
                err_set(err, errsz, "%s: out of memory for a %dx%d image", m->path, f->width,
                        f->height);
                return MEDIA_ENOMEM;
            }
            m->rgb = p;
            m->rgb_cap = need + 64;
        }
        m->sws = sws_getCachedContext(m->sws, f->width, f->height, f->format, f->width,
                                      f->height, AV_PIX_FMT_RGB24,
                                      SWS_BILINEAR | SWS_ACCURATE_RND, NULL, NULL, NULL);
        if (!m->sws) {
            err_set(err, errsz, "%s: cannot convert pixel format '%s' to RGB", m->path,
                    av_get_pix_fmt_name(f->format) ? av_get_pix_fmt_name(f->format) : "?");
            av_frame_unref(f);
            return MEDIA_ECODEC;
        }
        uint8_t *dst[4] = {m->rgb, NULL, NULL, NULL};
        int dst_stride[4] = {f->width * 3, 0, 0, 0};
        sws_scale(m->sws, (const uint8_t *const *)f->data, f->linesize, 0, f->height, dst,
                  dst_stride);
        out->width = f->width;
        out->height = f->height;
        out->t_us = t;
        out->rgb = m->rgb;
        m->last_v_us = t;
        m->have_last_v = 1;
        av_frame_unref(f);
        return 1;
    }
}

static int fifo_reserve(media_t *m, size_t extra)
{
    if (m->fifo_head) {
        memmove(m->fifo, m->fifo + m->fifo_head, m->fifo_n * sizeof *m->fifo);
        m->fifo_head = 0;
    }
    if (m->fifo_n + extra <= m->fifo_cap)
        return 0;
    size_t cap = m->fifo_n + extra;
    float *p = realloc(m->fifo, cap * sizeof *p);
    if (!p)
        return MEDIA_ENOMEM;
    m->fifo = p;
    m->fifo_cap = cap;
    return 0;
}

static int setup_resampler(media_t *m, const AVFrame *f, char *err, size_t errsz)
{
    AVChannelLayout in = {0}, mono = AV_CHANNEL_LAYOUT_MONO;
    int nch = f->ch_layout.nb_channels;
    if (nch <= 0 || nch > MEDIA_MAX_CHANNELS || f->sample_rate < MEDIA_MIN_RATE ||
        f->sample_rate > MEDIA_MAX_RATE) {
        err_set(err, errsz, "%s: audio with %d channels at %d Hz is not supported (1..%d "
                "channels at %d..%d Hz; a damaged file?)", m->path, nch, f->sample_rate,
                MEDIA_MAX_CHANNELS, MEDIA_MIN_RATE, MEDIA_MAX_RATE);
        return MEDIA_ECODEC;
    }
    if (f->ch_layout.order == AV_CHANNEL_ORDER_UNSPEC)
        av_channel_layout_default(&in, nch);
    else if (av_channel_layout_copy(&in, &f->ch_layout) < 0)
        return MEDIA_ENOMEM;
    int rc = swr_alloc_set_opts2(&m->swr, &mono, AV_SAMPLE_FMT_FLT, MEDIA_AUDIO_RATE, &in,
                                 f->format, f->sample_rate, 0, NULL);
    /* Downmix = the plain average of the channels, as lib/audio does for sound files. */
    double *mix = rc >= 0 ? malloc(sizeof *mix * (size_t)nch) : NULL;
    if (mix) {
        for (int i = 0; i < nch; i++)
            mix[i] = 1.0 / nch;
        rc = swr_set_matrix(m->swr, mix, nch);
        free(mix);
    } else if (rc >= 0) {
        rc = AVERROR(ENOMEM);
    }
    if (rc >= 0)
        rc = swr_init(m->swr);
    if (rc >= 0 && av_samples_alloc_array_and_samples(&m->silence, NULL, nch, MEDIA_SILENCE_CHUNK,
                                                      f->format, 0) < 0)
        rc = AVERROR(ENOMEM);
    if (rc >= 0)
        av_samples_set_silence(m->silence, 0, MEDIA_SILENCE_CHUNK, nch, f->format);
    av_channel_layout_uninit(&in);
    if (rc < 0) {
        char why[256];
        err_set(err, errsz, "%s: cannot resample %d Hz %d-channel audio to 16 kHz mono: %s",
                m->path, f->sample_rate, nch, av_reason(rc, why, sizeof why));
        return MEDIA_ECODEC;
    }
    m->a_rate = f->sample_rate;
    m->a_channels = nch;
    m->a_format = f->format;
    return 0;
}

/* Resample n input samples (in = NULL: drain the resampler) onto the FIFO's tail. */
static int resample_into_fifo(media_t *m, const uint8_t **in, int n, char *err, size_t errsz)
{
    int room = swr_get_out_samples(m->swr, in ? n : 0);
    if (room < 0)
        room = 0;
    room += 32;
    if (fifo_reserve(m, (size_t)room)) {
        err_set(err, errsz, "%s: out of memory resampling audio", m->path);
        return MEDIA_ENOMEM;
    }
    uint8_t *dst = (uint8_t *)(m->fifo + m->fifo_n);
    int got = swr_convert(m->swr, &dst, room, in, in ? n : 0);
    if (got < 0) {
        char why[256];
        err_set(err, errsz, "%s: resampling failed: %s", m->path, av_reason(got, why, sizeof why));
        return MEDIA_EDECODE;
    }
    m->fifo_n += (size_t)got;
    return 0;
}

/* A decoded audio frame arrived: check it matches the resampler, and compare its timestamp
 * with where the samples fed so far end; a gap beyond the slack becomes silence to feed
 * first, an overlap beyond it samples to skip (keeping audio on the video's clock). */
static int accept_audio_frame(media_t *m, AVFrame *f, char *err, size_t errsz)
{
    int rc;
    if (!m->swr && (rc = setup_resampler(m, f, err, errsz)) < 0)
        return rc;
    if (f->sample_rate != m->a_rate || f->ch_layout.nb_channels != m->a_channels ||
        f->format != m->a_format) {
        err_set(err, errsz, "%s: the audio changes format mid-stream (%d Hz %d ch -> %d Hz %d "
                "ch), which is not supported", m->path, m->a_rate, m->a_channels,
                f->sample_rate, f->ch_layout.nb_channels);
        return MEDIA_ECODEC;
    }
    int64_t t = frame_time_us(m, &m->a, f);
    m->a_skip = 0;
    if (!m->a_started) {
        m->a_t0_us = t == INT64_MIN ? 0 : t;
        m->a_started = 1;
    } else if (t != INT64_MIN) {
        int64_t fed_end = m->a_t0_us + av_rescale(m->a_in_samples, 1000000, m->a_rate);
        int64_t gap = t - fed_end;
        if (gap > MEDIA_AUDIO_SLACK_US) {
            m->a_silence = av_rescale(gap, m->a_rate, 1000000);
            m->gaps_filled++;
        } else if (gap < -MEDIA_AUDIO_SLACK_US) {
            int64_t k = av_rescale(-gap, m->a_rate, 1000000);
            m->a_skip = k < f->nb_samples ? (int)k : f->nb_samples;
            m->overlaps_dropped++;
        }
    }
    m->a_pending = 1;
    return 0;
}

/* Feed the pending silence, or else the pending frame (minus its skipped head). */
static int feed_pending(media_t *m, char *err, size_t errsz)
{
    if (m->a_silence > 0) {
        int k = m->a_silence < MEDIA_SILENCE_CHUNK ? (int)m->a_silence : MEDIA_SILENCE_CHUNK;
        int rc = resample_into_fifo(m, (const uint8_t **)m->silence, k, err, errsz);
        m->a_silence -= k;
        m->a_in_samples += k;
        return rc;
    }
    AVFrame *f = m->aframe;
    const uint8_t *in[MEDIA_MAX_CHANNELS];
    int bps = av_get_bytes_per_sample(f->format);
    int planar = av_sample_fmt_is_planar(f->format);
    int n = f->nb_samples - m->a_skip;
    for (int c = 0; c < (planar ? m->a_channels : 1); c++)
        in[c] = f->extended_data[c] + (size_t)m->a_skip * (size_t)bps *
                                          (size_t)(planar ? 1 : m->a_channels);
    int rc = n > 0 ? resample_into_fifo(m, in, n, err, errsz) : 0;
    m->a_in_samples += n > 0 ? n : 0;
    m->a_pending = 0;
    av_frame_unref(f);
    return rc;
}

long media_audio_next(media_t *m, float *out, size_t max, int64_t *t_us, char *err,
                      size_t errsz)
{
    if (m->a.index < 0) {
        err_set(err, errsz, "%s: audio was not opened", m->path);
        return MEDIA_EFORMAT;
    }
    while (m->fifo_n < max && !m->a_done) {
        int rc;
        if (m->a_pending) {
            if ((rc = feed_pending(m, err, errsz)) < 0)
                return rc;
            continue;
        }
        rc = decode_next(m, &m->a, m->aframe, "audio", err, errsz);
        if (rc < 0)
            return rc;
        if (rc == 0) {
            if (m->swr && (rc = resample_into_fifo(m, NULL, 0, err, errsz)) < 0)
                return rc;
            m->a_done = 1;
            break;
        }
        if ((rc = accept_audio_frame(m, m->aframe, err, errsz)) < 0) {
            av_frame_unref(m->aframe);
            return rc;
        }
    }
    size_t n = m->fifo_n < max ? m->fifo_n : max;
    if (n) /* an empty FIFO may not be allocated yet (no audio decoded): no pointer arithmetic */
        memcpy(out, m->fifo + m->fifo_head, n * sizeof *out);
    m->fifo_head += n;
    m->fifo_n -= n;
    *t_us = m->a_t0_us + av_rescale(m->a_delivered, 1000000, MEDIA_AUDIO_RATE);
    m->a_delivered += (int64_t)n;
    return (long)n;
}

void media_get_stats(const media_t *m, media_stats_t *st)
{
    st->dropped_frames = m->dropped;
    st->corrupt_packets = m->corrupt_packets;
    st->first_corrupt_s = m->first_corrupt_s;
    st->discontinuities = m->discontinuities;
    st->audio_gaps_filled = m->gaps_filled;
    st->audio_overlaps_dropped = m->overlaps_dropped;
}
