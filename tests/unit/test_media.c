/* lib/media against files whose content and timing we know: the test writes them itself with
 * FFmpeg's encoders and muxer (NUT container; rawvideo RGB24 and PCM s16, so pixels and
 * sample positions survive exactly), with the streams starting at different container times.
 * Then the GRID clips of ../shared/av-real (AVFACE_ROOT/../shared/av-real) when present, a
 * truncated copy, and the error cases. Tolerances are stated at each check. */
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/channel_layout.h>
#include <libavutil/log.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "media/media.h"

#define W 64
#define H 48
#define NFRAMES 30        /* 1.2 s at 25 fps */
#define SRC_RATE 44100
#define V_START_S 0.4     /* container time of the first video frame (a whole frame period) */
#define A_START_S 0.7     /* ... and of the first audio sample */
#define A_SECONDS 1.0
#define CLICK_S 1.5       /* container time of a one-sample click in the left channel */

static char dir[64], synth_path[128];
/* When nonzero, the audio timestamps jump by this much 0.3 s into the audio (the samples run
 * on): a gap (> 0) or an overlap (< 0) in the container's audio. */
static double audio_jump_s;

static uint8_t pixel(int frame, int x, int y, int c)
{
    return (uint8_t)(c == 0 ? 8 * frame : c == 1 ? 4 * x : 5 * y);
}

/* Encode one frame (NULL = flush) and mux its packets. 0 or negative AVERROR. */
static int encode(AVFormatContext *oc, AVCodecContext *enc, AVStream *st, AVFrame *f)
{
    int rc = avcodec_send_frame(enc, f);
    if (rc < 0)
        return rc;
    AVPacket *pkt = av_packet_alloc();
    while ((rc = avcodec_receive_packet(enc, pkt)) == 0) {
        av_packet_rescale_ts(pkt, enc->time_base, st->time_base);
        pkt->stream_index = st->index;
        if ((rc = av_interleaved_write_frame(oc, pkt)) < 0)
            break;
    }
    av_packet_free(&pkt);
    return rc == AVERROR(EAGAIN) || rc == AVERROR_EOF ? 0 : rc;
}

static AVCodecContext *open_encoder(enum AVCodecID id, AVFormatContext *oc, AVStream **st,
                                    int audio)
{
    const AVCodec *c = avcodec_find_encoder(id);
    if (!c)
        return NULL;
    AVCodecContext *e = avcodec_alloc_context3(c);
    if (audio) {
        e->sample_fmt = AV_SAMPLE_FMT_S16;
        e->sample_rate = SRC_RATE;
        AVChannelLayout st2 = AV_CHANNEL_LAYOUT_STEREO;
        av_channel_layout_copy(&e->ch_layout, &st2);
        e->time_base = (AVRational){1, SRC_RATE};
    } else {
        e->pix_fmt = AV_PIX_FMT_RGB24;
        e->width = W;
        e->height = H;
        e->time_base = (AVRational){1, 25};
        e->framerate = (AVRational){25, 1};
    }
    if (avcodec_open2(e, c, NULL) < 0)
        return NULL;
    *st = avformat_new_stream(oc, NULL);
    avcodec_parameters_from_context((*st)->codecpar, e);
    (*st)->time_base = e->time_base;
    return e;
}

/* A NUT file: video frames whose pixels are pixel(), from V_START_S; stereo PCM from A_START_S:
 * left = 0.5 sin(440 Hz) + a 0.9 click at CLICK_S, right = right_gain * the same tone.
 * with_video = 0 writes audio only. 0 on success. */
static int write_synthetic_at(const char *path, int with_video, float right_gain,
                              double v_start, double a_start)
{
    AVFormatContext *oc = NULL;
    if (avformat_alloc_output_context2(&oc, NULL, "nut", path) < 0)
        return -1;
    AVStream *vs = NULL, *as = NULL;
    AVCodecContext *ve = with_video ? open_encoder(AV_CODEC_ID_RAWVIDEO, oc, &vs, 0) : NULL;
    AVCodecContext *ae = open_encoder(AV_CODEC_ID_PCM_S16LE, oc, &as, 1);
    if ((with_video && !ve) || !ae || avio_open(&oc->pb, path, AVIO_FLAG_WRITE) < 0 ||
        avformat_write_header(oc, NULL) < 0)
        return -1;
    AVFrame *f = av_frame_alloc();
    long n_audio = (long)(A_SECONDS * SRC_RATE), a_done = 0;
    long click = (long)lround((CLICK_S - a_start) * SRC_RATE);
    int v_done = with_video ? 0 : NFRAMES;
    int rc = 0;
    while (!rc && (v_done < NFRAMES || a_done < n_audio)) {
        double tv = v_start + v_done / 25.0, ta = a_start + (double)a_done / SRC_RATE;
        av_frame_unref(f);
        if (v_done < NFRAMES && (a_done >= n_audio || tv <= ta)) {
            f->format = AV_PIX_FMT_RGB24;
            f->width = W;
            f->height = H;
            av_frame_get_buffer(f, 0);
            for (int y = 0; y < H; y++)
                for (int x = 0; x < W; x++)
                    for (int c = 0; c < 3; c++)
                        f->data[0][y * f->linesize[0] + 3 * x + c] = pixel(v_done, x, y, c);
            f->pts = lround(v_start * 25) + v_done;
            rc = encode(oc, ve, vs, f);
            v_done++;
        } else {
            int n = n_audio - a_done < 1024 ? (int)(n_audio - a_done) : 1024;
            f->format = AV_SAMPLE_FMT_S16;
            f->sample_rate = SRC_RATE;
            AVChannelLayout st2 = AV_CHANNEL_LAYOUT_STEREO;
            av_channel_layout_copy(&f->ch_layout, &st2);
            f->nb_samples = n;
            av_frame_get_buffer(f, 0);
            int16_t *s = (int16_t *)f->data[0];
            for (int i = 0; i < n; i++) {
                long k = a_done + i;
                double tone = 0.5 * sin(2 * M_PI * 440.0 * (double)k / SRC_RATE);
                double left = tone + (k == click ? 0.45 : 0.0);
                s[2 * i] = (int16_t)lrint(32767.0 * left);
                s[2 * i + 1] = (int16_t)lrint(32767.0 * right_gain * tone);
            }
            f->pts = lround(a_start * SRC_RATE) + a_done +
                     (a_done >= 0.3 * SRC_RATE ? lround(audio_jump_s * SRC_RATE) : 0);
            rc = encode(oc, ae, as, f);
            a_done += n;
        }
    }
    if (!rc && ve)
        rc = encode(oc, ve, vs, NULL);
    if (!rc)
        rc = encode(oc, ae, as, NULL);
    if (!rc)
        rc = av_write_trailer(oc);
    av_frame_free(&f);
    avcodec_free_context(&ve);
    avcodec_free_context(&ae);
    avio_closep(&oc->pb);
    avformat_free_context(oc);
    return rc < 0 ? -1 : 0;
}

static int write_synthetic(const char *path, int with_video, float right_gain)
{
    return write_synthetic_at(path, with_video, right_gain, V_START_S, A_START_S);
}

/* Pixels exact (rawvideo RGB24 in and out), frame times 40 ms apart from 0: the video starts
 * first, so it defines the origin. */
static void test_video_pixels_and_times(void)
{
    char err[512];
    media_t *m = media_open(synth_path, NULL, err, sizeof err);
    if (!m)
        printf("  %s\n", err);
    CHECK(m);
    media_info_t info;
    media_get_info(m, &info);
    CHECK(info.has_video && info.has_audio && info.width == W && info.height == H);
    CHECK(info.src_rate == SRC_RATE && info.src_channels == 2);
    CHECK_NEAR(info.fps, 25.0, 1e-9);
    media_video_t v;
    int n = 0, rc, bad = 0;
    while ((rc = media_video_next(m, &v, err, sizeof err)) == 1) {
        CHECK(v.width == W && v.height == H);
        CHECK(v.t_us == (int64_t)n * 40000);
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++)
                for (int c = 0; c < 3; c++)
                    bad += v.rgb[(y * W + x) * 3 + c] != pixel(n, x, y, c);
        n++;
    }
    CHECK(rc == 0);
    CHECK(n == NFRAMES);
    CHECK(bad == 0);
    media_stats_t st;
    media_get_stats(m, &st);
    CHECK(st.dropped_frames == 0);
    media_close(m);
}

/* Audio: first sample at A_START_S - V_START_S = 300 ms on the relative clock; chunks full and
 * contiguous; the click lands at its sample position within 1 sample (62.5 us) after the
 * 44.1 -> 16 kHz resampler; the count of samples is A_SECONDS * 16000 within 2 samples. */
static void test_audio_start_click_and_count(void)
{
    char err[512];
    media_opts_t o = {0, 1, 0};
    media_t *m = media_open(synth_path, &o, err, sizeof err);
    CHECK(m);
    media_video_t v;
    CHECK(media_video_next(m, &v, err, sizeof err) == MEDIA_EFORMAT);
    float buf[333], peak = 0;
    int64_t t, t_first = -1, t_next = -1, peak_t = -1;
    long total = 0, n;
    int short_chunks = 0;
    while ((n = media_audio_next(m, buf, 333, &t, err, sizeof err)) > 0) {
        if (t_first < 0)
            t_first = t;
        if (t_next >= 0)
            CHECK(llabs((long long)(t - t_next)) <= 1);
        short_chunks += n < 333;
        for (long i = 0; i < n; i++) {
            /* the tone is averaged with its copy on the right: 0.5 amplitude; the click adds 0.225 */
            float tone = (float)(0.5 * sin(2 * M_PI * 440.0 * ((double)(t - t_first) / 1e6 + i / 16000.0)));
            if (fabsf(buf[i] - tone) > peak) {
                peak = fabsf(buf[i] - tone);
                peak_t = t + i * 1000000 / 16000;
            }
        }
        total += n;
        t_next = t + n * 1000000 / 16000;
    }
    CHECK(n == 0);
    CHECK(short_chunks <= 1);
    if (t_first != (int64_t)lround((A_START_S - V_START_S) * 1e6))
        printf("  t_first %lld peak_t %lld total %ld\n", (long long)t_first, (long long)peak_t, total);
    CHECK(t_first == (int64_t)lround((A_START_S - V_START_S) * 1e6));
    CHECK_NEAR((double)total, A_SECONDS * 16000, 2);
    CHECK_NEAR((double)peak_t, (CLICK_S - V_START_S) * 1e6, 62.5);
    media_close(m);
}

/* Downmix is the average: right = -left tone cancels it, leaving the click (halved). */
static void test_downmix_average(void)
{
    char err[512], path[160];
    snprintf(path, sizeof path, "%s/cancel.nut", dir);
    CHECK(write_synthetic(path, 0, -1.0f) == 0);
    media_opts_t o = {0, 1, 0};
    media_t *m = media_open(path, &o, err, sizeof err);
    CHECK(m);
    float buf[160];
    int64_t t;
    long n;
    double rest = 0, peak = 0;
    while ((n = media_audio_next(m, buf, 160, &t, err, sizeof err)) > 0)
        for (long i = 0; i < n; i++) {
            double a = fabs(buf[i]);
            int64_t ts = t + i * 1000000 / 16000;
            if (llabs((long long)(ts - (int64_t)((CLICK_S - A_START_S) * 1e6))) < 2000)
                peak = a > peak ? a : peak;
            else
                rest = a > rest ? a : rest;
        }
    /* s16 rounding of the two channels: residue 1/32767; the resampler's ringing of the click
       is confined to +-2 ms. The band-limited click keeps roughly 16/44.1 of 0.225. */
    CHECK(rest < 2e-4);
    CHECK(peak > 0.05);
    media_close(m);
}

/* The downmix by absolute values (a cancelling pair cannot tell an average from a sum): left
 * = 0.5 sin(440 Hz), right = 0.25 sin(440 Hz) average to 0.375 sin(440 Hz) (a sum would be
 * 0.75). 440 Hz is far inside the resampler's passband: amplitude = sqrt(2) RMS over whole
 * periods away from the click and the edges. */
static void test_downmix_absolute_level(void)
{
    char err[512], path[160];
    snprintf(path, sizeof path, "%s/half.nut", dir);
    CHECK(write_synthetic(path, 0, 0.5f) == 0);
    media_opts_t o = {0, 1, 0};
    media_t *m = media_open(path, &o, err, sizeof err);
    CHECK(m);
    float buf[160];
    int64_t t;
    long n;
    double ss = 0;
    long cnt = 0;
    /* 0.1 .. 0.7 s after the audio's start: 264 periods of 440 Hz, the click (0.8 s) outside */
    while ((n = media_audio_next(m, buf, 160, &t, err, sizeof err)) > 0)
        for (long i = 0; i < n; i++) {
            double ts = (double)(t + i * 1000000 / 16000) / 1e6;
            if (ts >= 0.1 && ts < 0.1 + 264 / 440.0)
                ss += (double)buf[i] * buf[i], cnt++;
        }
    CHECK(n == 0 && cnt > 9000);
    CHECK_NEAR(sqrt(2 * ss / cnt), 0.375, 0.005);
    media_close(m);
}

/* Audio before video in the container: the audio defines the origin, the video keeps its
 * offset, with both streams opened or only one. */
static void test_audio_first(void)
{
    char err[512], path[160];
    snprintf(path, sizeof path, "%s/late_video.nut", dir);
    CHECK(write_synthetic_at(path, 1, 1.0f, 0.8, 0.2) == 0);
    for (int only = 0; only < 3; only++) {
        media_opts_t o = {only != 2, only != 1, 0};
        media_t *m = media_open(path, &o, err, sizeof err);
        CHECK(m);
        media_video_t v;
        float buf[100];
        int64_t t = -1;
        if (o.want_video) {
            CHECK(media_video_next(m, &v, err, sizeof err) == 1);
            CHECK(v.t_us == 600000);
        }
        if (o.want_audio) {
            CHECK(media_audio_next(m, buf, 100, &t, err, sizeof err) == 100);
            CHECK(t == 0);
        }
        media_close(m);
    }
}

/* A gap in the container's audio becomes silence: the click keeps its container time within
 * 1 output sample, and the count of samples follows the timeline. (Overlaps, dropped by the
 * same code, cannot be written: muxers refuse non-increasing timestamps.) */
static void test_audio_gap_filled(void)
{
    double jump = 0.25;
    char err[512], path[160];
    snprintf(path, sizeof path, "%s/jump.nut", dir);
    audio_jump_s = jump;
    int wrc = write_synthetic_at(path, 0, -1.0f, V_START_S, A_START_S);
    audio_jump_s = 0;
    CHECK(wrc == 0);
    media_opts_t o = {0, 1, 0};
    media_t *m = media_open(path, &o, err, sizeof err);
    CHECK(m);
    float buf[160], peak = 0;
    int64_t t, peak_t = -1, t_next = -1;
    long n, total = 0;
    while ((n = media_audio_next(m, buf, 160, &t, err, sizeof err)) > 0) {
        if (t_next >= 0)
            CHECK(llabs((long long)(t - t_next)) <= 1);
        for (long i = 0; i < n; i++)
            if (fabsf(buf[i]) > peak) {
                peak = fabsf(buf[i]);
                peak_t = t + i * 1000000 / 16000;
            }
        total += n;
        t_next = t + n * 1000000 / 16000;
    }
    media_stats_t st;
    media_get_stats(m, &st);
    media_close(m);
    CHECK(n == 0);
    CHECK(st.audio_gaps_filled == 1 && st.audio_overlaps_dropped == 0);
    /* no video in this file: the clock starts at the audio */
    CHECK_NEAR((double)total, (A_SECONDS + jump) * 16000, 2);
    CHECK_NEAR((double)peak_t, (CLICK_S + jump - A_START_S) * 1e6, 62.5);
}

static void test_errors(void)
{
    char err[512], path[160];
    media_opts_t both = {1, 1, 0};
    CHECK(!media_open("/nonexistent/x.mpg", &both, err, sizeof err));
    CHECK(strstr(err, "cannot open '/nonexistent/x.mpg'"));
    snprintf(path, sizeof path, "%s/audio.nut", dir);
    CHECK(write_synthetic(path, 0, 1.0f) == 0);
    CHECK(!media_open(path, &both, err, sizeof err));
    CHECK(strstr(err, "has no video stream"));
    snprintf(path, sizeof path, "%s/noise.bin", dir);
    FILE *f = fopen(path, "wb");
    CHECK(f);
    unsigned s = 12345;
    for (int i = 0; i < 20000; i++) {
        s = s * 1103515245u + 12345u;
        fputc((int)(s >> 24), f);
    }
    fclose(f);
    CHECK(!media_open(path, &both, err, sizeof err));
    CHECK(strstr(err, "not a media file"));
    snprintf(path, sizeof path, "%s/notes.txt", dir);
    f = fopen(path, "w");
    CHECK(f);
    fputs("not a video\n", f);
    fclose(f);
    CHECK(!media_open(path, &both, err, sizeof err));
    CHECK(strstr(err, "not a media file"));
    /* an MP4 without its index (moov box; a recording cut before the muxer wrote it): FFmpeg's
     * error code says only "invalid data", its log says why, and that becomes the reason, one
     * line; the next file's error does not repeat it */
    static const unsigned char mp4[] = {0, 0, 0, 24, 'f', 't', 'y', 'p', 'i', 's', 'o', 'm', 0, 0,
                                        2, 0, 'i', 's', 'o', 'm', 'm', 'p', '4', '1', 0, 0, 0, 16,
                                        'm', 'd', 'a', 't', 1, 2, 3, 4, 5, 6, 7, 8};
    snprintf(path, sizeof path, "%s/cut.mp4", dir);
    f = fopen(path, "wb");
    CHECK(f && fwrite(mp4, 1, sizeof mp4, f) == sizeof mp4);
    fclose(f);
    CHECK(!media_open(path, &both, err, sizeof err));
    const char *said = strstr(err, "is not a media file FFmpeg can read: ");
    CHECK(said && strstr(said, "moov") && !strchr(err, '\n'));
    snprintf(path, sizeof path, "%s/noise.bin", dir);
    CHECK(!media_open(path, &both, err, sizeof err));
    CHECK(strstr(err, "not a media file") && !strstr(err, "moov"));
    /* an error FFmpeg logged before a file is opened (a concealed decode error of an earlier
     * clip, never part of an error) is not that file's reason */
    av_log(NULL, AV_LOG_ERROR, "stale message of another file\n");
    CHECK(!media_open(path, &both, err, sizeof err));
    CHECK(strstr(err, "not a media file") && !strstr(err, "stale"));
}

/* count_frames PATH MAX_PIXELS: video frames media_video_next returns (-1 when media_open
 * refuses, -2 - n when the n-th call fails), the error in err. */
static int count_frames(const char *path, uint32_t max_pixels, char *err, size_t errsz)
{
    media_opts_t o = {1, 0, max_pixels};
    err[0] = 0;
    media_t *m = media_open(path, &o, err, errsz);
    if (!m)
        return -1;
    media_video_t v;
    int n = 0, rc;
    while ((rc = media_video_next(m, &v, err, errsz)) == 1)
        n++;
    media_close(m);
    return rc < 0 ? -2 - n : n;
}

/* media_opts_t max_pixels: a W x H clip opens with a budget of W x H and is refused with one
 * under it, before any frame; so is a raw MPEG-4 elementary stream, whose size only the
 * probing decoder reads from the stream itself (never a frame over the budget). */
static void test_max_pixels(void)
{
    char err[512], path[160], cmd[400];
    CHECK(count_frames(synth_path, W * H, err, sizeof err) == NFRAMES);
    CHECK(count_frames(synth_path, W * H - 1, err, sizeof err) == -1);
    CHECK(strstr(err, "is 64x48 pixels: over this reader's limit of 3071 pixels"));
    snprintf(path, sizeof path, "%s/es.m4v", dir);
    snprintf(cmd, sizeof cmd, "ffmpeg -nostdin -loglevel error -y -f lavfi -i testsrc=size=64x48:rate=10 "
             "-frames:v 3 -c:v mpeg4 %s", path);
    if (system(cmd) != 0) {
        printf("  SKIP elementary stream: no ffmpeg program to write %s\n", path);
        return;
    }
    CHECK(count_frames(path, 0, err, sizeof err) == 3);
    int n = count_frames(path, 64 * 48 - 1, err, sizeof err);
    CHECK(n == -1 || n == -2);
    CHECK(strstr(err, "es.m4v"));
}

/* write_wav PATH RATE: a 16-bit mono WAV header claiming RATE Hz, then 4000 samples of a tone. */
static int write_wav(const char *path, uint32_t rate)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    uint32_t n = 4000, data = n * 2, byte_rate = rate * 2;
    unsigned char h[44] = "RIFF\0\0\0\0WAVEfmt \x10\0\0\0\x01\0\x01\0";
    uint32_t riff = 36 + data;
    memcpy(h + 4, &riff, 4);
    memcpy(h + 24, &rate, 4);
    memcpy(h + 28, &byte_rate, 4);
    h[32] = 2, h[34] = 16;
    memcpy(h + 36, "data", 4);
    memcpy(h + 40, &data, 4);
    fwrite(h, 1, sizeof h, f);
    for (uint32_t i = 0; i < n; i++) {
        int16_t v = (int16_t)(8000 * sin(0.05 * i));
        fwrite(&v, 2, 1, f);
    }
    return fclose(f);
}

/* Sample rates outside 1000..384000 Hz are refused at media_open, before any resampler: a
 * damaged AVI header claiming 1 040 197 504 Hz took 13 s through the 16 kHz resampler (the
 * fuzz target's long run, session 18); 8 kHz (telephone) and 384 kHz open. */
static void test_sample_rate_range(void)
{
    char err[512], path[160];
    media_opts_t o = {0, 1, 0};
    const uint32_t ok[] = {8000, 384000}, bad[] = {1040197504u, 999, 384001};
    for (int k = 0; k < 2; k++) {
        snprintf(path, sizeof path, "%s/rate-ok-%d.wav", dir, k);
        CHECK(write_wav(path, ok[k]) == 0);
        media_t *m = media_open(path, &o, err, sizeof err);
        if (!m)
            printf("  %u Hz refused: %s\n", ok[k], err);
        CHECK(m);
        float buf[160];
        int64_t t;
        CHECK(m && media_audio_next(m, buf, 160, &t, err, sizeof err) > 0);
        media_close(m);
    }
    for (int k = 0; k < 3; k++) {
        snprintf(path, sizeof path, "%s/rate-bad-%d.wav", dir, k);
        CHECK(write_wav(path, bad[k]) == 0);
        CHECK(!media_open(path, &o, err, sizeof err));
        char want[64];
        snprintf(want, sizeof want, "audio at %u Hz is not supported (1000..384000 Hz", bad[k]);
        CHECK(strstr(err, want));
    }
}

/* Cut the synthetic file mid-stream: whole frames up to the cut, then the end or an error;
 * never a frame with garbage. */
static void test_truncated(void)
{
    char err[512], path[160], cmd[400];
    snprintf(path, sizeof path, "%s/cut.nut", dir);
    snprintf(cmd, sizeof cmd, "head -c 150000 %s > %s", synth_path, path);
    CHECK(system(cmd) == 0);
    media_t *m = media_open(path, NULL, err, sizeof err);
    CHECK(m);
    media_video_t v;
    int n = 0, rc, bad = 0;
    while ((rc = media_video_next(m, &v, err, sizeof err)) == 1) {
        for (int i = 0; i < W * H * 3; i++)
            bad += v.rgb[i] != pixel(n, (i / 3) % W, i / 3 / W, i % 3);
        n++;
    }
    CHECK(rc == 0 || (rc < 0 && strstr(err, "cut.nut")));
    CHECK(n > 5 && n < NFRAMES);
    CHECK(bad == 0);
    float buf[160];
    int64_t t;
    long k;
    while ((k = media_audio_next(m, buf, 160, &t, err, sizeof err)) > 0)
        ;
    CHECK(k == 0 || strstr(err, "cut.nut"));
    media_close(m);
}

/* The GRID clips: 75 frames 360x288, 40 ms apart; 2.978 s of audio (114 MP2 frames of 1152
 * samples at 44.1 kHz) within 10 ms; both start at 0. */
static void test_grid_clips(void)
{
    const char *clips[] = {"bbaf2n", "brbk7n", "id2_vcd_swwp2s"};
    char path[1024], err[1200], rel[64];
    for (int c = 0; c < 3; c++) {
        snprintf(rel, sizeof rel, "av-real/%s.mpg", clips[c]);
        if (!check_shared_path(rel, path, sizeof path))
            SKIP("no GRID clip %s (the shared data directory, $AVFACE_SHARED)", path);
    }
    for (int c = 0; c < 3; c++) {
        snprintf(rel, sizeof rel, "av-real/%s.mpg", clips[c]);
        check_shared_path(rel, path, sizeof path);
        media_t *m = media_open(path, NULL, err, sizeof err);
        CHECK(m);
        media_info_t info;
        media_get_info(m, &info);
        CHECK(!strcmp(info.video_codec, "mpeg1video") && !strcmp(info.audio_codec, "mp2"));
        media_video_t v;
        int n = 0, rc;
        double mean = 0;
        while ((rc = media_video_next(m, &v, err, sizeof err)) == 1) {
            CHECK(v.width == 360 && v.height == 288 && v.t_us == (int64_t)n * 40000);
            for (int i = 0; i < 360 * 288 * 3; i += 97)
                mean += v.rgb[i];
            n++;
        }
        CHECK(rc == 0 && n == 75);
        mean /= 75.0 * (360 * 288 * 3 / 97 + 1);
        CHECK(mean > 40 && mean < 220); /* a lit face, not a blank or garbage image */
        float buf[160];
        int64_t t, t0 = -1;
        long k, total = 0;
        while ((k = media_audio_next(m, buf, 160, &t, err, sizeof err)) > 0) {
            if (t0 < 0)
                t0 = t;
            total += k;
        }
        CHECK(k == 0 && t0 == 0);
        CHECK_NEAR(total / 16000.0, 2.978, 0.010);
        media_close(m);
    }
}

int main(void)
{
    snprintf(dir, sizeof dir, "/tmp/test_media.XXXXXX");
    if (!mkdtemp(dir))
        return 1;
    snprintf(synth_path, sizeof synth_path, "%s/synth.nut", dir);
    if (write_synthetic(synth_path, 1, 1.0f)) {
        printf("FAIL write_synthetic: cannot write %s with FFmpeg's encoders\n", synth_path);
        return 1;
    }
    RUN(test_video_pixels_and_times);
    RUN(test_audio_start_click_and_count);
    RUN(test_downmix_average);
    RUN(test_downmix_absolute_level);
    RUN(test_audio_first);
    RUN(test_audio_gap_filled);
    RUN(test_errors);
    RUN(test_max_pixels);
    RUN(test_sample_rate_range);
    RUN(test_truncated);
    RUN(test_grid_clips);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd))
        return 1;
    CHECK_EXIT();
}
