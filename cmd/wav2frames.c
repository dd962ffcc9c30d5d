/* wav2frames: audio file -> AUDIO frames (16 kHz mono), then END. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "common/cli.h"
#include "frame_schema.h"

static const char usage[] =
    "wav2frames: turn a WAV, FLAC or other audio file into AUDIO frames (16 kHz mono).\n"
    "Usage: wav2frames [options] FILE|-\n"
    "  --chunk N       samples per AUDIO frame (default 160 = 10 ms; 1..160000)\n"
    "  --channel C     take channel C (0-based) instead of averaging all channels\n"
    "  --start-us T    timestamp of the first sample in microseconds (default 0)\n"
    "  --realtime      pace output at the audio's own speed (as a microphone would)\n"
    "  -h, --help      this text\n"
    "Any sample rate and channel count libsndfile reads; resampled with libsoxr (HQ).\n"
    "Timestamps come from the sample index: frame k starts at T + k*N/16000 s. Ends with an\n"
    "END frame. Streams: frames are written as the file is read.\n";

typedef struct {
    long chunk;
    int channel;
    long long start_us;
    int realtime;
    const char *path;
} options;

static options parse_cmdline(int argc, char **argv)
{
    options o = {160, -1, 0, 0, NULL};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *next = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "--chunk") && next) {
            o.chunk = cli_parse_long(a, argv[++i], 1, 160000);
        } else if (!strcmp(a, "--channel") && next) {
            o.channel = (int)cli_parse_long(a, argv[++i], 0, 255);
        } else if (!strcmp(a, "--start-us") && next) {
            o.start_us = cli_parse_long(a, argv[++i], -(1L << 53), 1L << 53);
        } else if (!strcmp(a, "--realtime")) {
            o.realtime = 1;
        } else if (a[0] == '-' && a[1]) {
            cli_bad_option(a, "--chunk --channel --start-us");
        } else if (o.path) {
            cli_usage_error("one input file, got '%s' after '%s'", a, o.path);
        } else {
            o.path = a;
        }
    }
    if (!o.path)
        cli_usage_error("no input file (give a WAV/FLAC path, or - for stdin)");
    return o;
}

/* Sample index -> µs, exactly: 16 kHz means 62.5 µs per sample. */
static long long sample_time_us(long long start_us, unsigned long long idx)
{
    return start_us + (long long)((idx * 125ULL) / 2ULL);
}

int main(int argc, char **argv)
{
    cli_init("wav2frames");
    options o = parse_cmdline(argc, argv);
    char err[512];
    audio_file_opts_t ao = {o.channel};
    audio_file_t *a = audio_file_open(o.path, &ao, err, sizeof err);
    if (!a)
        cli_die(EXIT_RUNTIME, "%s", err);
    frame_writer_t *w = cli_writer_open(1);
    float *buf = malloc(sizeof(float) * (size_t)o.chunk);
    if (!w || !buf)
        cli_die(EXIT_RUNTIME, "out of memory");
    unsigned long long idx = 0;
    frame_audio_t fa = {AUDIO_PIPE_RATE, 0, buf};
    for (;;) {
        long n = audio_file_read(a, buf, (size_t)o.chunk, err, sizeof err);
        if (n < 0)
            cli_die(EXIT_RUNTIME, "%s: %s", o.path, err);
        if (n == 0)
            break;
        long long t = sample_time_us(o.start_us, idx);
        if (o.realtime)
            cli_pace_until(t - o.start_us);
        fa.n_samples = (uint32_t)n;
        cli_check_write(w, frame_audio_write(w, t, &fa, err, sizeof err), "AUDIO frame");
        cli_flush(w);
        idx += (unsigned long long)n;
    }
    frame_end_t end = {frame_writer_count(w)};
    cli_check_write(w, frame_end_write(w, sample_time_us(o.start_us, idx), &end, err, sizeof err),
                    "END frame");
    cli_close_writer(w);
    audio_file_close(a);
    free(buf);
    return EXIT_OK;
}
