/* wav2frames: audio file -> AUDIO frames (16 kHz mono), then END. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"

typedef struct {
    long chunk;
    int channel;
    long start_us;
    int realtime;
    const char *path;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--chunk", "N", CLI_LONG, chunk, 1, 160000,
        "samples per AUDIO frame (default 160 = 10 ms; 1..160000)"),
    OPT("--channel", "C", CLI_INT, channel, 0, 255,
        "take channel C (0-based) instead of averaging all channels"),
    OPT("--start-us", "T", CLI_LONG, start_us, -(double)(1LL << 53), (double)(1LL << 53),
        "timestamp of the first sample in microseconds (default 0)"),
    OPT("--realtime", NULL, CLI_FLAG, realtime, 0, 0,
        "pace output at the audio's own speed (as a microphone would)"),
};
static const cli_cmd_t cmdline = {
    "wav2frames: turn a WAV, FLAC or other audio file into AUDIO frames (16 kHz mono).\n"
    "Usage: wav2frames [options] FILE|-\n",
    opt_table, CLI_NOPTS(opt_table), 18,
    "Any sample rate and channel count libsndfile reads; resampled with libsoxr (HQ).\n"
    "Timestamps come from the sample index: frame k starts at T + k*N/16000 s. Ends with an\n"
    "END frame. Streams: frames are written as the file is read.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {160, -1, 0, 0, NULL};
    int pos[2];
    int n = cli_opts_parse(&cmdline, argc, argv, &o, pos, 2);
    if (n > 1)
        cli_usage_error("one input file, got '%s' after '%s'", argv[pos[1]], argv[pos[0]]);
    if (!n)
        cli_usage_error("no input file (give a WAV/FLAC path, or - for stdin)");
    o.path = argv[pos[0]];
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
    if (!buf)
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
