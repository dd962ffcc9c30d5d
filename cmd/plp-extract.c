/* plp-extract: AUDIO frames -> PLP frames (paper Sec. 4.1), everything else passed through. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "plp/plp.h"

typedef struct {
    int norm_window; /* 0: --no-norm */
    int warmup_frames;
    double c0_floor;
    int keep_audio, no_norm;
} options;

#define STR_(x) #x
#define STR(x) STR_(x)
#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--window-frames", "N", CLI_INT, norm_window, 1, PLP_MAX_NORM_WINDOW,
        "rolling mean-variance normalisation over the current frame and the\n"
        "N-1 before it (default 300 = 3 s; 1..100000)"),
    OPT("--warmup-frames", "N", CLI_INT, warmup_frames, 0, PLP_MAX_NORM_WINDOW,
        "warm start of the normalisation: at a stream's start a prior (typical\n"
        "speech statistics, lib/plp/plp.h) worth N frames is pooled with the\n"
        "frames so far, fading out as the window fills (default 100; 0 = none)"),
    OPT("--c0-floor", "D", CLI_DOUBLE, c0_floor, 0, PLP_MAX_C0_FLOOR,
        "warm start: c0's prior mean is at least the lowest c0 of the stream\n"
        "so far + D (lib/plp/plp.h), so that a stream starting with the room\n"
        "alone normalises it as quieter than speech (default " STR(PLP_DEFAULT_C0_FLOOR)
        "; 0 = off,\nthe frames' own mean; 0..20)"),
    OPT("--no-norm", NULL, CLI_FLAG, no_norm, 0, 0,
        "write the raw cepstra (PLP field normalised = 0)"),
    OPT("--keep-audio", NULL, CLI_FLAG, keep_audio, 0, 0,
        "pass AUDIO frames on too, each before the PLP frames it completes\n"
        "(for dnn-pspp --silence-score, which reads both)"),
};
static const cli_cmd_t cmdline = {
    "plp-extract: turn AUDIO frames into 13 PLP cepstra c0..c12 per 10 ms (Hermansky 1990).\n"
    "Usage: plp-extract [options]\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Reads frames on stdin, writes frames on stdout. AUDIO must be 16 kHz mono (wav2frames\n"
    "makes it); any chunk size, the output does not depend on it. Each 25 ms window, every\n"
    "10 ms: pre-emphasis 0.97, Hamming, 512-point power spectrum, 21 Bark critical bands,\n"
    "equal loudness, cube root, order-12 all-pole model; c0 = ln of the model gain, no\n"
    "liftering. PLP t_us is the window centre, counted in samples from the first AUDIO frame.\n"
    "Causal: no lookahead beyond the 25 ms window, and the normalisation uses only the current\n"
    "and past frames. A PLP frame is written as soon as its window's last sample has arrived,\n"
    "right after that AUDIO frame; output is flushed after every input frame.\n"
    "AUDIO frames are consumed (unless --keep-audio); every other frame passes through\n"
    "unchanged, in order. END passes after the last PLP frame (a trailing part-window is\n"
    "dropped) and starts a new stream.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {PLP_DEFAULT_NORM_WINDOW, PLP_DEFAULT_WARMUP, PLP_DEFAULT_C0_FLOOR, 0, 0};
    /* This program's own wording for a value option given last (its tests and users know it). */
    const char *last = argc > 1 ? argv[argc - 1] : "";
    for (size_t k = 0; k < CLI_NOPTS(opt_table); k++)
        if (opt_table[k].arg && !strcmp(last, opt_table[k].name))
            cli_usage_error("%s needs a value", last);
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (plp-extract reads frames on stdin)", argv[pos[0]]);
    if (o.no_norm)
        o.norm_window = 0;
    return o;
}

/* Per-stream state: the extractor and the time origin of its sample count. */
typedef struct {
    plp_t *plp;
    int started;
    int64_t t0_us;
} stream_t;

static void write_plp(frame_writer_t *w, const stream_t *s, const plp_frame_t *fr)
{
    /* Window k starts at sample 160 k, i.e. 10 ms * k after the first sample (exact in us). */
    int64_t t_us = s->t0_us + fr->index * (1000000LL * PLP_HOP / PLP_SAMPLE_RATE) +
                   1000000LL * PLP_WINDOW / PLP_SAMPLE_RATE / 2;
    float coeffs[PLP_NCEPS];
    memcpy(coeffs, fr->coeffs, sizeof coeffs);
    frame_plp_t out = {(uint32_t)fr->normalised, PLP_NCEPS, coeffs};
    char err[256] = "";
    int rc = frame_plp_write(w, t_us, &out, err, sizeof err);
    if (rc == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "internal: cannot encode PLP frame: %s", err);
    cli_check_write(w, rc, "PLP frame");
}

/* The AUDIO frame being consumed. File scope, so that its samples stay reachable when an
 * error or a closed pipe exits from inside the loop (no false leak under LeakSanitizer). */
static frame_audio_t g_audio;

static void consume_audio(frame_writer_t *w, stream_t *s, const frame_t *f, int keep)
{
    frame_audio_t *a = &g_audio;
    char err[256];
    if (frame_audio_decode(f, a, err, sizeof err))
        cli_die(EXIT_RUNTIME, "AUDIO frame at t_us=%lld: %s", (long long)f->t_us, err);
    if (a->sample_rate != PLP_SAMPLE_RATE)
        cli_die(EXIT_RUNTIME,
                "AUDIO frame at t_us=%lld has sample rate %u Hz, want %d (resample with "
                "wav2frames)",
                (long long)f->t_us, a->sample_rate, PLP_SAMPLE_RATE);
    /* Check the whole chunk first, so a bad sample stops us before any of its results. */
    for (uint32_t i = 0; i < a->n_samples; i++)
        if (!isfinite(a->samples[i]))
            cli_die(EXIT_RUNTIME,
                    "AUDIO frame at t_us=%lld: sample %u of %u is NaN or infinite (fix the "
                    "source)",
                    (long long)f->t_us, i, a->n_samples);
    if (keep)
        cli_check_write(w, frame_write_frame(w, f), "AUDIO frame");
    if (!s->started) {
        s->started = 1;
        s->t0_us = f->t_us;
    }
    size_t done = 0;
    while (done < a->n_samples) {
        size_t used;
        int rc = plp_push(s->plp, a->samples + done, a->n_samples - done, &used);
        if (rc)
            cli_die(EXIT_RUNTIME, "AUDIO frame at t_us=%lld: %s", (long long)f->t_us,
                    plp_strerror(rc));
        done += used;
        plp_frame_t fr;
        while (plp_pull(s->plp, &fr))
            write_plp(w, s, &fr);
    }
    frame_audio_release(a);
}

int main(int argc, char **argv)
{
    cli_init("plp-extract");
    options o = parse_cmdline(argc, argv);
    plp_config_t cfg = {o.norm_window, o.warmup_frames};
    stream_t s = {NULL, 0, 0};
    char err[256];
    if (!(s.plp = plp_open(&cfg, err, sizeof err)))
        cli_die(EXIT_RUNTIME, "cannot start the PLP extractor: %s", err);
    int rc = plp_set_c0_floor(s.plp, o.c0_floor);
    if (rc)
        cli_die(EXIT_RUNTIME, "cannot start the PLP extractor: %s", plp_strerror(rc));
    frame_reader_t *r = cli_reader_open(0, "stdin");
    frame_writer_t *w = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    while (cli_read(r, &f)) {
        if (f.type == FRAME_AUDIO) {
            consume_audio(w, &s, &f, o.keep_audio);
        } else {
            cli_check_write(w, frame_write_frame(w, &f), "frame");
            if (f.type == FRAME_END) {
                /* A following AUDIO frame belongs to a new source: new time origin, new
                 * normalisation history. */
                plp_reset(s.plp);
                s.started = 0;
            }
        }
        cli_flush(w);
    }
    cli_close_writer(w);
    frame_free(&f);
    cli_reader_close(r);
    plp_close(s.plp);
    return EXIT_OK;
}
