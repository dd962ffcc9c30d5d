/* kinect-grab: the capture source — COLOR, DEPTH and AUDIO frames from a recording directory,
 * COLOR and AUDIO frames from a video file with sound (or, later, a live Kinect), in timestamp
 * order. */
#include <errno.h>
#include <libfreenect.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "audio/audio_file.h"
#include "common/cli.h"
#include "frame_schema.h"
#include "image/image.h"
#include "media/media.h"

static const char usage[] =
    "kinect-grab: the capture source: COLOR, DEPTH and AUDIO frames in timestamp order.\n"
    "Usage: kinect-grab --replay DIR|FILE [options]\n"
    "  --replay DIR    replay a recording directory (schemas/recording.md: camera.json,\n"
    "                  video.txt, color/*.png, depth/*.exr, audio.wav), e.g. from avsynth\n"
    "  --replay FILE   replay a video file with sound (anything FFmpeg reads, e.g. the GRID\n"
    "                  .mpg clips): COLOR and AUDIO frames only, no DEPTH; the clock starts\n"
    "                  at the earlier stream's first frame/sample, the file's offset between\n"
    "                  the streams is kept; FILE '-' reads stdin (streamable formats such\n"
    "                  as MPEG-PS/TS; not MP4, whose index may sit at the end)\n"
    "  --fov DEG       FILE only: horizontal field of view of the unknown camera, giving the\n"
    "                  COLOR intrinsics fx = fy = (w/2)/tan(DEG/2), cx = w/2, cy = h/2\n"
    "                  (default 60, a typical webcam); --fov 0 writes fx = fy = 0 (unknown)\n"
    "  --realtime      pace frames at capture speed (default: as fast as the pipe takes them)\n"
    "  --audio-chunk N samples per AUDIO frame (default 160 = 10 ms)\n"
    "  --no-audio / --no-video   leave a stream out\n"
    "  -h, --help      this text\n"
    "Frames are merged by timestamp (audio first on ties); ends with END. Video frames carry\n"
    "their exposure time, audio frames their first sample's time, on one clock. Memory is flat:\n"
    "one image is read at a time (a FILE: one decoded frame and a bounded packet queue).\n"
    "Without --replay it looks for a Kinect (libfreenect).\n";

typedef struct {
    const char *replay;
    int realtime, no_audio, no_video;
    long chunk;
    double fov_deg;
} options;

static options parse_cmdline(int argc, char **argv)
{
    options o = {NULL, 0, 0, 0, 160, 60.0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "--replay") && v) {
            o.replay = argv[++i];
        } else if (!strcmp(a, "--realtime")) {
            o.realtime = 1;
        } else if (!strcmp(a, "--no-audio")) {
            o.no_audio = 1;
        } else if (!strcmp(a, "--no-video")) {
            o.no_video = 1;
        } else if (!strcmp(a, "--audio-chunk") && v) {
            o.chunk = cli_parse_long(a, argv[++i], 1, 16000);
        } else if (!strcmp(a, "--fov") && v) {
            o.fov_deg = cli_parse_double(a, argv[++i], 0.0, 170.0);
        } else if (a[0] == '-') {
            cli_bad_option(a, "--replay --audio-chunk --fov");
        } else {
            cli_usage_error("unexpected argument '%s' (a recording goes after --replay)", a);
        }
    }
    return o;
}

/* No recording given: say whether a device is there. Live capture is not built yet. */
static void live(void)
{
    freenect_context *ctx;
    if (freenect_init(&ctx, NULL) < 0)
        cli_die(EXIT_RUNTIME, "cannot initialise libfreenect (USB access?); use --replay DIR");
    freenect_set_log_level(ctx, FREENECT_LOG_FATAL);
    int n = freenect_num_devices(ctx);
    freenect_shutdown(ctx);
    if (n <= 0)
        cli_die(EXIT_RUNTIME, "no Kinect found (is it plugged in and powered?); replay a "
                              "recording with --replay DIR");
    cli_die(EXIT_RUNTIME, "found %d Kinect device%s, but live capture is not implemented yet; "
                          "use --replay DIR", n, n == 1 ? "" : "s");
}

typedef struct {
    FILE *list;
    char dir[4096];
    long index;
    long long t_us;
    char color[1024], depth[1024];
    int have;
    int line;
} video_list_t;

/* Next line of video.txt: "index t_us color_path depth_path". */
static int next_video(video_list_t *v)
{
    char line[2600];
    v->have = 0;
    while (fgets(line, sizeof line, v->list)) {
        v->line++;
        if (line[0] == '#' || line[0] == '\n')
            continue;
        if (sscanf(line, "%ld %lld %1023s %1023s", &v->index, &v->t_us, v->color, v->depth) != 4)
            cli_die(EXIT_RUNTIME, "%s/video.txt:%d: want \"index t_us color depth\"", v->dir, v->line);
        v->have = 1;
        return 1;
    }
    return 0;
}

static void emit_video(frame_writer_t *w, const video_list_t *v, const image_intrinsics_t *in)
{
    char path[6000], err[512];
    int wd, ht;
    uint8_t *rgb;
    snprintf(path, sizeof path, "%s/%s", v->dir, v->color);
    if (image_png_read_rgb(path, &wd, &ht, &rgb, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (recording incomplete? was it rendered with avsynth --render?)", err);
    if (wd != in->width || ht != in->height)
        cli_die(EXIT_RUNTIME, "%s is %dx%d but camera.json says %dx%d", path, wd, ht, in->width, in->height);
    frame_color_t c = {(uint32_t)wd, (uint32_t)ht, in->fx, in->fy, in->cx, in->cy, rgb};
    cli_check_write(w, frame_color_write(w, v->t_us, &c, err, sizeof err), "COLOR frame");
    free(rgb);
    uint16_t *mm;
    snprintf(path, sizeof path, "%s/%s", v->dir, v->depth);
    if (image_exr_read_depth_mm(path, &wd, &ht, &mm, NULL, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (wd != in->width || ht != in->height)
        cli_die(EXIT_RUNTIME, "%s is %dx%d but camera.json says %dx%d", path, wd, ht, in->width, in->height);
    frame_depth_t d = {(uint32_t)wd, (uint32_t)ht, in->fx, in->fy, in->cx, in->cy, mm};
    cli_check_write(w, frame_depth_write(w, v->t_us, &d, err, sizeof err), "DEPTH frame");
    free(mm);
}

/* A read error from lib/media, with the option that avoids it where there is one. */
static _Noreturn void die_media(int rc, const char *err)
{
    if (rc == MEDIA_EINTERLEAVE)
        cli_die(EXIT_RUNTIME, "%s (--no-audio or --no-video reads one stream alone)", err);
    cli_die(EXIT_RUNTIME, "%s", err);
}

/* Replay a video file: COLOR and AUDIO frames merged by timestamp, audio first on ties. */
static void replay_file(const options *o)
{
    char err[1200];
    media_opts_t mo = {!o->no_video, !o->no_audio};
    /* FFmpeg's name for standard input; only streamable formats (MPEG-PS/TS, ...) read there. */
    const char *path = strcmp(o->replay, "-") ? o->replay : "pipe:0";
    media_t *m = media_open(path, &mo, err, sizeof err);
    if (!m) {
        /* Would one stream alone do? Then say which option gets it (a seekable file only). */
        char e2[1200];
        media_opts_t one[2] = {{1, 0}, {0, 1}};
        for (int i = 0; i < 2 && mo.want_audio && mo.want_video && strcmp(o->replay, "-"); i++) {
            media_t *m1 = media_open(path, &one[i], e2, sizeof e2);
            if (m1) {
                media_close(m1);
                cli_die(EXIT_RUNTIME, "%s; use %s to replay the %s alone", err,
                        i ? "--no-video" : "--no-audio", i ? "sound" : "pictures");
            }
        }
        cli_die(EXIT_RUNTIME, "%s", err);
    }
    frame_writer_t *w = cli_writer_open(1);
    float *buf = malloc(sizeof(float) * (size_t)o->chunk);
    if (!w || !buf)
        cli_die(EXIT_RUNTIME, "out of memory");
    media_video_t vf = {0};
    int have_v = 0;
    long n_audio = 0;
    int64_t t_audio = 0, t_last = 0;
    if (!o->no_video && (have_v = media_video_next(m, &vf, err, sizeof err)) < 0)
        die_media(have_v, err);
    if (!o->no_audio && (n_audio = media_audio_next(m, buf, (size_t)o->chunk, &t_audio, err,
                                                    sizeof err)) < 0)
        die_media((int)n_audio, err);
    double tan_half = tan(o->fov_deg * M_PI / 360.0);
    while (n_audio > 0 || have_v) {
        if (n_audio > 0 && (!have_v || t_audio <= vf.t_us)) {
            if (o->realtime)
                cli_pace_until(t_audio);
            frame_audio_t fa = {AUDIO_PIPE_RATE, (uint32_t)n_audio, buf};
            cli_check_write(w, frame_audio_write(w, t_audio, &fa, err, sizeof err), "AUDIO frame");
            int64_t t_end = t_audio + (int64_t)n_audio * 1000000 / AUDIO_PIPE_RATE;
            if (t_end > t_last)
                t_last = t_end;
            n_audio = media_audio_next(m, buf, (size_t)o->chunk, &t_audio, err, sizeof err);
            if (n_audio < 0)
                die_media((int)n_audio, err);
        } else {
            if (o->realtime)
                cli_pace_until(vf.t_us);
            float f = o->fov_deg > 0 ? (float)(0.5 * vf.width / tan_half) : 0.0f;
            frame_color_t c = {(uint32_t)vf.width, (uint32_t)vf.height, f, f,
                               0.5f * (float)vf.width, 0.5f * (float)vf.height,
                               (uint8_t *)vf.rgb};
            cli_check_write(w, frame_color_write(w, vf.t_us, &c, err, sizeof err), "COLOR frame");
            if (vf.t_us + 1 > t_last)
                t_last = vf.t_us + 1;
            if ((have_v = media_video_next(m, &vf, err, sizeof err)) < 0)
                die_media(have_v, err);
        }
        cli_flush(w);
    }
    frame_end_t end = {frame_writer_count(w)};
    cli_check_write(w, frame_end_write(w, t_last, &end, err, sizeof err), "END frame");
    cli_close_writer(w);
    media_stats_t st;
    media_get_stats(m, &st);
    if (st.dropped_frames || st.corrupt_packets) {
        char what[200] = "", pk[120] = "";
        if (st.dropped_frames)
            snprintf(what, sizeof what, "%ld corrupt video frame%s", st.dropped_frames,
                     st.dropped_frames == 1 ? "" : "s");
        if (st.corrupt_packets)
            snprintf(pk, sizeof pk, "%s%ld undecodable packet%s (the first at %.3f s)",
                     st.dropped_frames ? " and " : "", st.corrupt_packets,
                     st.corrupt_packets == 1 ? "" : "s", st.first_corrupt_s);
        cli_warn("%s: skipped %s%s; the file is damaged or truncated", o->replay, what, pk);
    }
    media_close(m);
    free(buf);
}

int main(int argc, char **argv)
{
    cli_init("kinect-grab");
    options o = parse_cmdline(argc, argv);
    if (!o.replay)
        live();
    /* A directory is a recording; anything else that exists (or "-") is a media file. A
     * missing path falls through to the directory reader, whose message asks whether it is. */
    struct stat sb;
    if (!strcmp(o.replay, "-") || (!stat(o.replay, &sb) && !S_ISDIR(sb.st_mode))) {
        if (o.no_audio && o.no_video)
            cli_usage_error("--no-audio and --no-video together leave nothing to replay");
        replay_file(&o);
        return EXIT_OK;
    }
    char path[4200], err[512];
    image_intrinsics_t intr = {0};
    video_list_t v = {0};
    snprintf(v.dir, sizeof v.dir, "%s", o.replay);
    if (!o.no_video) {
        snprintf(path, sizeof path, "%s/camera.json", o.replay);
        if (image_intrinsics_read(path, &intr, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s (is '%s' a recording directory?)", err, o.replay);
        snprintf(path, sizeof path, "%s/video.txt", o.replay);
        v.list = fopen(path, "r");
        if (!v.list)
            cli_die(EXIT_RUNTIME, "cannot open '%s': %s (is '%s' a recording directory?)", path,
                    strerror(errno), o.replay);
        /* Check the first images now, so an unrendered recording fails before any output. */
        if (next_video(&v)) {
            char c[6000], d[6000];
            snprintf(c, sizeof c, "%s/%s", v.dir, v.color);
            snprintf(d, sizeof d, "%s/%s", v.dir, v.depth);
            if (access(c, R_OK) || access(d, R_OK))
                cli_die(EXIT_RUNTIME, "cannot read '%s' (recording incomplete? was it rendered "
                                      "with avsynth --render?)", access(c, R_OK) ? c : d);
        }
    }
    audio_file_t *a = NULL;
    if (!o.no_audio) {
        snprintf(path, sizeof path, "%s/audio.wav", o.replay);
        audio_file_opts_t ao = {-1};
        a = audio_file_open(path, &ao, err, sizeof err);
        if (!a)
            cli_die(EXIT_RUNTIME, "%s", err);
    }
    frame_writer_t *w = cli_writer_open(1);
    float *buf = malloc(sizeof(float) * (size_t)o.chunk);
    if (!w || !buf)
        cli_die(EXIT_RUNTIME, "out of memory");
    unsigned long long idx = 0;
    long n_audio = 0;
    long long t_audio = 0, t_last = 0;
    if (a) {
        n_audio = audio_file_read(a, buf, (size_t)o.chunk, err, sizeof err);
        if (n_audio < 0)
            cli_die(EXIT_RUNTIME, "%s/audio.wav: %s", o.replay, err);
    }
    for (;;) {
        int audio_ready = a && n_audio > 0;
        if (!audio_ready && !v.have)
            break;
        t_audio = (long long)(idx * 125ULL / 2ULL);
        if (audio_ready && (!v.have || t_audio <= v.t_us)) {
            if (o.realtime)
                cli_pace_until(t_audio);
            frame_audio_t fa = {AUDIO_PIPE_RATE, (uint32_t)n_audio, buf};
            cli_check_write(w, frame_audio_write(w, t_audio, &fa, err, sizeof err), "AUDIO frame");
            idx += (unsigned long long)n_audio;
            t_last = (long long)(idx * 125ULL / 2ULL);
            n_audio = audio_file_read(a, buf, (size_t)o.chunk, err, sizeof err);
            if (n_audio < 0)
                cli_die(EXIT_RUNTIME, "%s/audio.wav: %s", o.replay, err);
        } else {
            if (o.realtime)
                cli_pace_until(v.t_us);
            emit_video(w, &v, &intr);
            if (v.t_us + 1 > t_last)
                t_last = v.t_us + 1;
            next_video(&v);
        }
        cli_flush(w);
    }
    frame_end_t end = {frame_writer_count(w)};
    cli_check_write(w, frame_end_write(w, t_last, &end, err, sizeof err), "END frame");
    cli_close_writer(w);
    if (v.list)
        fclose(v.list);
    audio_file_close(a);
    free(buf);
    return EXIT_OK;
}
