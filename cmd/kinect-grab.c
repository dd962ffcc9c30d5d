/* kinect-grab: the capture source — COLOR, DEPTH and AUDIO frames from live devices (a Kinect,
 * V4L2 cameras, ALSA microphones), a recording directory or a video file, merged in timestamp
 * order on one capture clock (lib/capture), optionally saved as a recording (lib/recording). */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "audio/audio_file.h"
#include "capture/capture.h"
#include "common/cli.h"
#include "common/opts.h"
#include "image/image.h"
#include "util/err.h"
#include "frame_schema.h"
#include "recording/recording.h"

#define MAX_SOURCES 8
#define READ_AHEAD 4 /* items decoded ahead per replayed source */

/* Ctrl-C or kill ends a live session like its end: END written, recording closed, exit 0. */
static volatile sig_atomic_t g_stop;
static void on_stop(int sig) { (void)sig, g_stop = 1; }
static void catch_stop(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop; /* no SA_RESTART: a blocked device read returns EINTR */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

typedef struct {
    const char *replay, *record;
    cli_list_t devices;
    int list, realtime, no_audio, no_video, width, height;
    long chunk;
    double fov_deg, fps, duration;
} options;

static void size_opt(void *opts, const char *opt, const char *v)
{
    options *o = opts;
    char why[256], q[64];
    (void)opt;
    if (cli_size_parse(v, 16, 8192, IMAGE_MAX_PIXELS, &o->width, &o->height, why, sizeof why))
        cli_usage_error("--size '%s': want WxH, e.g. 640x480 (16 to 8192 each): %s",
                        err_quote(v, strlen(v), q, sizeof q), why);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
#define OPT_SHOWN(...) CLI_OPT_SHOWN(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    CLI_OPT_TEXT("(no source)", "live: the first Kinect, else the first V4L2 camera, plus the default\n"
                                "microphone when there is a capture card"),
    CLI_OPT_LIST(options, "--device", "SPEC", devices, MAX_SOURCES,
                 "a live device (repeatable; frames of all are merged by time):\n"
                 "  kinect[:N]        Kinect for Xbox 360 (1414/1473, libfreenect):\n"
                 "                    640x480 COLOR and DEPTH registered to it, the\n"
                 "                    device's focal length; tilt and LED left alone\n"
                 "  v4l2:/dev/videoN  a V4L2 camera: YUYV or MJPEG -> COLOR, a Z16\n"
                 "                    depth node -> DEPTH\n"
                 "  alsa:NAME         an ALSA microphone -> AUDIO (alsa:default,\n"
                 "                    alsa:hw:1, the Kinect's array as its hw:N)"),
    OPT("--list", NULL, CLI_FLAG, list, 0, 0,
        "the devices found, one per line as SPEC  description (or how to get\n"
        "one working when none is), then exit"),
    OPT("--record", "DIR", CLI_STR, record, 0, 0,
        "also save the session as a recording directory (a new DIR; the layout\n"
        "--replay reads, with audio.txt keeping the chunk times) so that it\n"
        "replays frame for frame; COLOR without DEPTH gets depth '-', a\n"
        "depth camera's own frames (a Z16 node) colour '-'; images are\n"
        "encoded on a thread of their own (the capture waits, and says so at\n"
        "the end, only when the disk falls 64 MiB behind)"),
    OPT("--duration", "S", CLI_DOUBLE, duration, 0.001, 1e7,
        "live: stop after S seconds of capture time (default: until Ctrl-C or\n"
        "SIGTERM, which end the stream with END and exit 0)"),
    CLI_OPT_CALL("--size", "WxH", size_opt,
                 "live V4L2 size wanted (default 640x480); --fps F (default 30)"),
    OPT("--fps", "F", CLI_DOUBLE, fps, 1.0, 240.0, NULL),
    OPT_SHOWN("--replay", "DIR|FILE", CLI_STR, replay, 0, 0, "--replay DIR",
              "replay a recording directory (schemas/recording.md: camera.json,\n"
              "video.txt, color/*.png, depth/*.exr, audio.wav), e.g. from avsynth"),
    CLI_OPT_TEXT("--replay FILE",
                 "replay a video file with sound (anything FFmpeg reads, e.g. the GRID\n"
                 ".mpg clips): COLOR and AUDIO frames only, no DEPTH; the clock starts\n"
                 "at the earlier stream's first frame/sample, the file's offset between\n"
                 "the streams is kept; FILE '-' reads stdin (streamable formats such\n"
                 "as MPEG-PS/TS; not MP4, whose index may sit at the end)"),
    OPT("--fov", "DEG", CLI_DOUBLE, fov_deg, 0.0, 170.0,
        "FILE and webcams: horizontal field of view of the camera, giving the\n"
        "COLOR intrinsics fx = fy = (w/2)/tan(DEG/2), cx = w/2, cy = h/2\n"
        "(default 60, a typical webcam); --fov 0 writes fx = fy = 0 (unknown)"),
    OPT("--realtime", NULL, CLI_FLAG, realtime, 0, 0,
        "replay: pace frames at capture speed, each when a device would have\n"
        "delivered it: a video frame at its time, a sound chunk once its last\n"
        "sample is captured (default: as fast as the pipe takes them)"),
    OPT_SHOWN("--audio-chunk", "N", CLI_LONG, chunk, 1, 16000, "--audio-chunk N ",
              "samples per AUDIO frame (default 160 = 10 ms)"),
    OPT_SHOWN("--no-audio", NULL, CLI_FLAG, no_audio, 0, 0, "--no-audio / --no-video   ",
              "leave a stream out"),
    OPT("--no-video", NULL, CLI_FLAG, no_video, 0, 0, NULL),
    CLI_OPT_NO_ARGS("a recording goes after --replay"),
};
static const cli_cmd_t cmdline = {
    "kinect-grab: the capture source: COLOR, DEPTH and AUDIO frames in timestamp order.\n"
    "Usage: kinect-grab [--device SPEC]... | --replay DIR|FILE | --list   [options]\n",
    opt_table, CLI_NOPTS(opt_table), 18,
    "Frames are merged by timestamp (audio first on ties); ends with END. Video frames carry\n"
    "their exposure time, audio frames their first sample's time, on one monotonic clock; a\n"
    "live microphone's times come from a fit of its sample clock against that clock, which\n"
    "corrects the sound card's rate error. A device lost mid-stream ends the stream with END\n"
    "and exit 1, after everything captured (and recorded) so far. Memory is flat: one image\n"
    "at a time. AVFACE_FAKE_DEVICES=SCENARIO replaces the device layer with scripted fakes\n"
    "for tests (lib/capture/capture.h: e.g. kinect,alsa or v4l2:mjpeg!disconnect@5).\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.chunk = 160, o.fov_deg = 60.0, o.fps = 30, o.width = 640, o.height = 480;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (o.replay && o.devices.n)
        cli_usage_error("--replay and --device together: replay a recording or capture live, "
                        "not both");
    if (o.no_audio && o.no_video)
        cli_usage_error("--no-audio and --no-video together leave nothing to replay or capture");
    return o;
}

/* Replay sources for a directory or a media file. */
static int open_replay(const options *o, const capture_clock_t *pace, capture_source_t **src)
{
    char err[1400];
    struct stat sb;
    int n;
    /* A directory is a recording; anything else that exists (or "-") is a media file. A
     * missing path falls through to the directory reader, whose message asks whether it is. */
    if (!strcmp(o->replay, "-") || (!stat(o->replay, &sb) && !S_ISDIR(sb.st_mode))) {
        capture_opts_t co = {0, 0, 0, o->fov_deg, o->chunk};
        n = capture_open_media(o->replay, !o->no_video, !o->no_audio, &co, pace, src, err,
                               sizeof err);
    } else {
        n = capture_open_recording(o->replay, !o->no_video, !o->no_audio, o->chunk, pace, src,
                                   err, sizeof err);
        /* Each of a directory's two sources decodes ahead on its own thread (PNG/EXR take
         * 10-15 ms a frame), so that the merge hands out every item when it is due. */
        for (int i = 0; i < n; i++)
            if (!(src[i] = capture_prefetch_new(src[i], READ_AHEAD, err, sizeof err))) {
                for (int k = 0; k < n; k++)
                    if (k != i)
                        capture_close(src[k]);
                cli_die(EXIT_RUNTIME, "%s", err);
            }
    }
    if (n < 0)
        cli_die(EXIT_RUNTIME, "%s", err);
    return n;
}

/* Live sources: the named devices, else the default set-up. */
static int open_live(const options *o, const capture_env_t *env, capture_source_t **src)
{
    char err[1400], specs[MAX_SOURCES][128];
    int n_specs = 0;
    for (int i = 0; i < o->devices.n; i++)
        snprintf(specs[n_specs++], sizeof specs[0], "%s", o->devices.v[i]);
    if (!n_specs) {
        n_specs = capture_default_devices(env, specs, MAX_SOURCES);
        if (!n_specs)
            cli_die(EXIT_RUNTIME, "no Kinect found, nor any V4L2 camera (plugged in? a Kinect "
                                  "needs its mains adapter); kinect-grab --list says how to get "
                                  "one working; --replay DIR replays a recording");
    }
    capture_opts_t co = {o->width, o->height, o->fps, o->fov_deg, o->chunk};
    int n = 0;
    for (int i = 0; i < n_specs; i++) {
        int is_audio = !strncmp(specs[i], "alsa:", 5);
        if ((is_audio && o->no_audio) || (!is_audio && o->no_video))
            continue;
        int rc = capture_open_device(env, specs[i], &co, &src[n], err, sizeof err);
        if (rc < 0) {
            while (n > 0)
                capture_close(src[--n]);
            if (rc == CAPTURE_EARG) /* a spec naming no backend is a usage error */
                cli_usage_error("--device: %s", err);
            cli_die(EXIT_RUNTIME, "%s", err);
        }
        /* A real device is read on a thread of its own, so that its driver's buffers are
         * drained while the merge waits for another device (the microphone's 40 ms buffer
         * would overrun behind a 33 ms camera frame); the sound gets 2.5 s of room. The
         * scripted fakes share one virtual clock and stay on this thread. */
        if (!env->fake &&
            !(src[n] = capture_prefetch_new(src[n], is_audio ? 256 : READ_AHEAD, err,
                                            sizeof err))) {
            while (n > 0)
                capture_close(src[--n]);
            cli_die(EXIT_RUNTIME, "%s", err);
        }
        n++;
    }
    if (!n)
        cli_die(EXIT_RUNTIME, "--no-audio/--no-video left none of the devices (%s...)", specs[0]);
    return n;
}

/* --record: the writer, opened at the first frame, on its own thread (lib/recording's queue:
 * PNG/EXR encoding off the capture loop, bounded, nothing dropped); COLOR waits for the DEPTH
 * of its pair. */
#define RECORD_QUEUE_BYTES (64u << 20) /* ~40 frames of 640x480 RGB-D, 1.4 s at 30 fps */
typedef struct {
    recording_queue_t *w;
    const char *dir;
    int have_color, with_audio, camera_set, width, height;
    int64_t t_color;
    uint8_t *rgb;
    size_t rgb_cap;
} recorder_t;

static void rec_check(recorder_t *r, int rc, const char *err)
{
    if (rc)
        cli_die(EXIT_RUNTIME, "--record %s: %s", r->dir, err);
}

static void rec_flush_color(recorder_t *r, const uint16_t *depth)
{
    char err[1400];
    if (!r->have_color)
        return;
    r->have_color = 0;
    rec_check(r, recording_queue_video(r->w, r->t_color, r->rgb, depth, err, sizeof err), err);
}

static void rec_item(recorder_t *r, const capture_item_t *it)
{
    char err[1400];
    if (!r->w) {
        recording_writer_t *w = recording_writer_open(r->dir, NULL,
                                                      r->with_audio ? RECORDING_AUDIO : 0, err,
                                                      sizeof err);
        if (!w)
            cli_die(EXIT_RUNTIME, "--record: %s", err);
        if (!(r->w = recording_queue_new(w, RECORD_QUEUE_BYTES, err, sizeof err))) {
            recording_writer_close(w, NULL, 0);
            cli_die(EXIT_RUNTIME, "--record: %s", err);
        }
    }
    if (it->kind == CAPTURE_DEPTH && r->have_color && it->t_us == r->t_color) {
        rec_flush_color(r, it->depth_mm);
        return;
    }
    rec_flush_color(r, NULL);
    if (it->kind == CAPTURE_AUDIO) {
        rec_check(r, recording_queue_audio(r->w, it->t_us, it->samples, it->n_samples, err,
                                           sizeof err), err);
    } else if (it->kind == CAPTURE_COLOR) {
        if (!r->camera_set) {
            image_intrinsics_t in = {it->width, it->height, it->fx, it->fy, it->cx, it->cy};
            rec_check(r, recording_queue_camera(r->w, &in, err, sizeof err), err);
            r->camera_set = 1;
        } else if (it->width != r->width || it->height != r->height) {
            cli_die(EXIT_RUNTIME, "--record %s: COLOR frames of %dx%d and %dx%d (record one "
                    "camera at a time)", r->dir, r->width, r->height, it->width, it->height);
        }
        r->width = it->width, r->height = it->height;
        size_t need = (size_t)it->width * (size_t)it->height * 3;
        r->rgb = cli_grow(r->rgb, &r->rgb_cap, need, 1, "recorded colour frame");
        memcpy(r->rgb, it->rgb, need);
        r->have_color = 1, r->t_color = it->t_us;
    } else {
        /* A depth camera's own frame (a V4L2 Z16 node: its own times and intrinsics): a
         * depth-only line. A depth camera alone sets the recording's camera. */
        image_intrinsics_t in = {it->width, it->height, it->fx, it->fy, it->cx, it->cy};
        if (!r->camera_set) {
            rec_check(r, recording_queue_camera(r->w, &in, err, sizeof err), err);
            r->camera_set = 1, r->width = it->width, r->height = it->height;
        } else if (it->width != r->width || it->height != r->height) {
            cli_die(EXIT_RUNTIME, "--record %s: DEPTH frames of %dx%d beside frames of %dx%d "
                    "(a recording holds one size: record the depth camera alone, or ask both "
                    "for one size with --size)", r->dir, it->width, it->height, r->width,
                    r->height);
        }
        rec_check(r, recording_queue_depth(r->w, it->t_us, it->depth_mm, &in, err, sizeof err),
                  err);
    }
}

static void rec_close(recorder_t *r)
{
    char err[1400];
    if (!r->w)
        return;
    rec_flush_color(r, NULL);
    recording_queue_stats_t st;
    rec_check(r, recording_queue_close(r->w, &st, err, sizeof err), err);
    r->w = NULL;
    /* The queue never drops: a writer slower than the camera makes the capture wait, which a
     * live device feels as lost time. Said once, with the figures. */
    if (st.waits)
        cli_warn("--record %s: the writer fell behind %ld time%s (capture waited %.0f ms in "
                 "all, %.0f ms at most, with %.0f MiB queued); nothing was lost, but a live "
                 "device may have dropped frames meanwhile (a faster disk helps)", r->dir,
                 st.waits, st.waits == 1 ? "" : "s", st.wait_ms, st.max_wait_ms,
                 (double)st.max_bytes / (1 << 20));
    free(r->rgb);
    r->rgb = NULL, r->rgb_cap = 0;
}

static void write_item(frame_writer_t *w, const capture_item_t *it)
{
    char err[512];
    if (it->kind == CAPTURE_AUDIO) {
        frame_audio_t fa = {AUDIO_PIPE_RATE, it->n_samples, (float *)it->samples};
        cli_check_write(w, frame_audio_write(w, it->t_us, &fa, err, sizeof err), "AUDIO frame");
    } else if (it->kind == CAPTURE_COLOR) {
        frame_color_t c = {(uint32_t)it->width, (uint32_t)it->height, it->fx, it->fy, it->cx,
                           it->cy, (uint8_t *)it->rgb};
        cli_check_write(w, frame_color_write(w, it->t_us, &c, err, sizeof err), "COLOR frame");
    } else {
        frame_depth_t d = {(uint32_t)it->width, (uint32_t)it->height, it->fx, it->fy, it->cx,
                           it->cy, (uint16_t *)it->depth_mm};
        cli_check_write(w, frame_depth_write(w, it->t_us, &d, err, sizeof err), "DEPTH frame");
    }
}

int main(int argc, char **argv)
{
    cli_init("kinect-grab");
    options o = parse_cmdline(argc, argv);
    char err[1400];
    capture_env_t env;
    const char *fake = getenv("AVFACE_FAKE_DEVICES");
    if (fake && *fake) {
        if (capture_env_fake(fake, &env, err, sizeof err))
            cli_die(EXIT_USAGE, "AVFACE_FAKE_DEVICES: %s", err);
    } else {
        env = capture_env_real();
    }
    if (o.list) {
        static char buf[16384];
        capture_list_devices(&env, buf, sizeof buf);
        fputs(buf, stdout);
        capture_env_free(&env);
        return EXIT_OK;
    }
    capture_source_t *src[MAX_SOURCES];
    int live = !o.replay;
    /* --realtime replay is paced by the merge, not by each source (capture_merge_set_pace) */
    int n = live ? open_live(&o, &env, src) : open_replay(&o, NULL, src);
    capture_merge_t *m = capture_merge_new(src, n, err, sizeof err);
    if (!m)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (!live && o.realtime)
        capture_merge_set_pace(m, &env.clock);
    recorder_t rec = {0};
    rec.dir = o.record;
    rec.with_audio = !o.no_audio;
    frame_writer_t *w = cli_writer_open(1);
    const int64_t stop_us = o.duration > 0 ? (int64_t)(o.duration * 1e6) : INT64_MAX;
    int64_t t_last = 0;
    int rc;
    capture_item_t it;
    if (live)
        catch_stop();
    while ((rc = capture_merge_next(m, &it, NULL, err, sizeof err)) > 0) {
        if (live && (it.t_us >= stop_us || g_stop))
            break;
        if (o.record)
            rec_item(&rec, &it);
        write_item(w, &it);
        int64_t end = it.kind == CAPTURE_AUDIO
                          ? recording_add_sat(it.t_us, (int64_t)it.n_samples * 1000000 /
                                                           AUDIO_PIPE_RATE)
                          : recording_add_sat(it.t_us, 1);
        if (end > t_last)
            t_last = end;
        cli_flush(w);
    }
    /* Whatever happened, what was captured is kept: the recording is closed and END written. */
    if (o.record)
        rec_close(&rec);
    char warn[600];
    int warned = rc >= 0 && capture_merge_warning(m, warn, sizeof warn);
    /* A lost device ends the stream properly (END, exit 1); bad data cuts it (no END), so
     * that downstream sees that it did not finish. */
    if (rc >= 0 || rc == CAPTURE_EDISCONNECT) {
        frame_end_t end = {frame_writer_count(w)};
        char e2[512];
        cli_check_write(w, frame_end_write(w, t_last, &end, e2, sizeof e2), "END frame");
    }
    cli_close_writer(w);
    capture_merge_close(m);
    capture_env_free(&env);
    if (rc < 0)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (warned)
        cli_warn("%s", warn);
    return EXIT_OK;
}
