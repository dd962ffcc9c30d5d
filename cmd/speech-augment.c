/* speech-augment: perturb recorded, labelled speech (AUDIO + LABEL frames) for acoustic-model
 * training, utterance by utterance, with the augmentations tts-label applies to synthetic
 * speech (paper Sec. 4.1 trains on many speakers and conditions; our one real speaker is
 * widened this way). LABEL spans are retimed to the perturbed audio. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "augment/augment.h"
#include "common/augment_opts.h"
#include "common/cli.h"
#include "frame_schema.h"
#include "util/rng.h"

typedef struct {
    augment_opts_t aug;
    double max_seconds;
    double lead_in;
    const char *noise_file;
    int verbose;
} options;

static void no_files(void *o, const char *opt, const char *arg)
{
    (void)o, (void)opt;
    cli_usage_error("no file arguments: frames come on stdin, got '%s'", arg);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    CLI_OPT_TEXT(NULL, "Augmentation (applied per utterance in this order; see "
                       "lib/augment/augment.h):"),
    AUGMENT_OPTS_TABLE(options, aug),
    OPT("--lead-in", "S", CLI_DOUBLE, lead_in, 0, 30,
        "put S seconds of silence (0..30) before each utterance's speech,\n"
        "labelled sil, before the room stage (so reverb, noise and gain reach\n"
        "it; the SNR is still that of the speech): a stream's start before\n"
        "anyone speaks"),
    CLI_OPT_SHOWN(options, "--noise-file", "FILE", CLI_STR, noise_file, 0, 0,
                  "--noise-file FILE ",
                  "the noise of --noise-snr (or --augment-random) is this recording\n"
                  "(any file wav2frames reads, at most 600 s), looped, from a random\n"
                  "point per utterance, instead of white or pink noise"),
    OPT("--max-seconds", "S", CLI_DOUBLE, max_seconds, 1, 3600,
        "longest utterance held (default 600; 1..3600)"),
    OPT("-v, --verbose", NULL, CLI_FLAG, verbose, 0, 0,
        "one line per utterance on stderr (length, settings)"),
    CLI_OPT_ARGS(no_files),
};
static const cli_cmd_t cmdline = {
    "speech-augment: perturb recorded speech for acoustic-model training: each utterance's\n"
    "AUDIO is sped up or slowed, pitch-shifted, VTLP-warped, reverberated, noised and scaled\n"
    "as tts-label does to synthetic speech, and its LABEL frames are retimed to match.\n"
    "Usage: speech-augment [options] < AUDIO+LABEL frames > AUDIO+LABEL frames\n",
    opt_table, CLI_NOPTS(opt_table), 20,
    "An utterance is the frames up to an END frame (or the end of input); its AUDIO must be\n"
    "16 kHz mono as wav2frames writes it. Offline per utterance: an utterance is held in\n"
    "memory and written when its END arrives (lookahead: one utterance), as 10 ms AUDIO\n"
    "frames on a clock starting at its first AUDIO frame's t_us, then END. With --speed F\n"
    "every timestamp after that start is divided by F (labels keep tiling the audio); other\n"
    "frame types pass through retimed, in timestamp order.\n"
    "Example (labels from a forced alignment, then augmented PLP for dnn-train):\n"
    "  dnn-pspp <u.plp | dnn-align --utt ID --transcripts DIR --merge u.audio |\n"
    "    speech-augment --augment-random --seed 3 | plp-extract > u-aug.frames\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {.max_seconds = 600};
    augment_opts_init(&o.aug);
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    return o;
}

/* A non-AUDIO frame of the utterance, kept whole (LABELs are retimed by their span). */
typedef struct {
    frame_t f;
    int64_t t_us;
    size_t order; /* arrival, to keep equal timestamps in input order */
} held_t;

typedef struct {
    float *x;
    size_t n, cap;
    int64_t t0; /* the first AUDIO frame's t_us; INT64_MIN before one arrived */
    int64_t lead_us; /* --lead-in: every time from t0 on moves this much later */
    held_t *held;
    size_t n_held, held_cap;
} utt_t;

static void hold(utt_t *u, const frame_t *f)
{
    u->held = cli_grow(u->held, &u->held_cap, u->n_held + 1, sizeof *u->held,
            "holding an utterance");
    held_t *h = &u->held[u->n_held++];
    frame_init(&h->f);
    if (frame_reserve(&h->f, f->len))
        cli_die(EXIT_RUNTIME, "out of memory holding an utterance");
    h->f.type = f->type;
    h->f.t_us = f->t_us;
    h->f.len = f->len;
    if (f->len)
        memcpy(h->f.payload, f->payload, f->len);
    h->t_us = f->t_us;
    h->order = u->n_held - 1;
}

/* Time t of the input clock on the output clock: start kept, the rest divided by speed, and
 * everything from the start on after the lead-in. */
static int64_t retime(const utt_t *u, int64_t t, double speed)
{
    if (u->t0 == INT64_MIN || t < u->t0)
        return t;
    return u->t0 + u->lead_us + (int64_t)llround((double)(t - u->t0) / speed);
}

/* --noise-file, read once. */
static float *g_noise;
static size_t g_noise_n;

static void load_noise(const char *path)
{
    char err[512];
    audio_file_opts_t ao = {-1};
    audio_file_t *a = audio_file_open(path, &ao, err, sizeof err);
    if (!a)
        cli_die(EXIT_RUNTIME, "--noise-file: %s", err);
    size_t cap = 0, max = 600 * (size_t)AUDIO_PIPE_RATE;
    for (;;) {
        g_noise = cli_grow(g_noise, &cap, g_noise_n + 16000, sizeof *g_noise, "reading --noise-file");
        long got = audio_file_read(a, g_noise + g_noise_n, 16000, err, sizeof err);
        if (got < 0)
            cli_die(EXIT_RUNTIME, "--noise-file '%s': %s", path, err);
        if (got == 0)
            break;
        g_noise_n += (size_t)got;
        if (g_noise_n > max)
            cli_die(EXIT_RUNTIME, "--noise-file '%s' is longer than 600 s: cut it", path);
    }
    audio_file_close(a);
    double e = 0;
    for (size_t i = 0; i < g_noise_n; i++)
        e += (double)g_noise[i] * g_noise[i];
    if (!(e > 0))
        cli_die(EXIT_RUNTIME, "--noise-file '%s' is empty or silent: give a noise recording", path);
}

/* The room stage when a lead-in or a noise file is involved: the lead-in (lead samples of
 * silence) is put before x[0..n) (*x grown), then reverb over the whole, noise at the SNR of the
 * speech part, gain, as augment_apply_room does. */
static int room_with_lead(const augment_settings_t *s, float **x, size_t *n, size_t *cap,
                          size_t lead, rng_t *rng, const char **what)
{
    if (lead) {
        *x = cli_grow(*x, cap, *n + lead, sizeof **x, "holding an utterance");
        memmove(*x + lead, *x, sizeof **x * *n);
        memset(*x, 0, sizeof **x * lead);
        *n += lead;
    }
    augment_settings_t reverb_only = *s;
    reverb_only.noise = 0;
    reverb_only.gain = 0;
    int rc = augment_apply_room(&reverb_only, *x, *n, *n, rng, what);
    if (rc)
        return rc;
    if (s->noise && *n > lead) {
        if (g_noise)
            rc = augment_mix(*x, *n, lead, *n, g_noise, g_noise_n,
                             (size_t)(rng_u64(rng) % g_noise_n), s->snr);
        else
            rc = augment_noise_ref(*x, *n, lead, *n, s->snr, s->pink, rng);
        if (rc) {
            *what = "--noise-snr";
            return rc;
        }
    }
    if (s->gain != 0)
        augment_gain(*x, *n, s->gain);
    return 0;
}

static void write_held(frame_writer_t *w, const utt_t *u, held_t *h, double speed)
{
    char err[512];
    if (h->f.type == FRAME_LABEL) {
        frame_label_t l;
        if (frame_label_decode(&h->f, &l, err, sizeof err))
            cli_die(EXIT_RUNTIME, "bad LABEL frame at t_us %lld: %s", (long long)h->f.t_us, err);
        /* Both ends retimed, so adjacent spans still tile the audio exactly. */
        int64_t a = retime(u, h->f.t_us, speed);
        int64_t b = retime(u, h->f.t_us + (int64_t)l.duration_us, speed);
        l.duration_us = (uint32_t)(b - a);
        cli_check_write(w, frame_label_write(w, a, &l, err, sizeof err), "LABEL frame");
        frame_label_release(&l);
    } else {
        h->f.t_us = retime(u, h->f.t_us, speed);
        h->f.crc_valid = 0;
        cli_check_write(w, frame_write_frame(w, &h->f), "frame");
    }
}

static void flush_utterance(frame_writer_t *w, const options *o, rng_t *rng, utt_t *u,
                            int64_t end_t, long index)
{
    augment_settings_t s = augment_opts_draw(&o->aug, rng);
    rng_t urng; /* each utterance's own noise and room, from one draw of the master */
    rng_seed(&urng, rng_u64(rng));
    const char *what = "";
    int rc = 0;
    size_t n_in = u->n;
    if (u->n) {
        float *before = u->x;
        rc = augment_apply_voice(&s, &u->x, &u->n, &what);
        if (u->x != before) /* --speed replaced the buffer: its capacity is its length */
            u->cap = u->n;
        size_t lead = (size_t)llround(o->lead_in * AUDIO_PIPE_RATE);
        if (!rc && (lead || g_noise))
            rc = room_with_lead(&s, &u->x, &u->n, &u->cap, lead, &urng, &what);
        else if (!rc)
            rc = augment_apply_room(&s, u->x, u->n, u->n, &urng, &what);
        if (!rc && lead)
            u->lead_us = (int64_t)lead * 125 / 2;
    }
    if (rc == AUGMENT_EINVAL && !strcmp(what, "--noise-snr")) {
        /* A silent utterance has no level to set noise against: keep it noise-free. */
        s.noise = 0;
        if (o->verbose)
            fprintf(stderr, "speech-augment: utterance %ld is silent: no noise added\n", index);
        rc = 0;
    }
    if (rc)
        cli_die(EXIT_RUNTIME, "utterance %ld: %s failed (%s)", index, what,
                rc == AUGMENT_ENOMEM ? "out of memory" : "invalid input");
    if (o->verbose)
        fprintf(stderr,
                "speech-augment: utterance %ld %.2f s -> %.2f s: speed %.3f pitch %+.2f vtlp %.3f "
                "reverb %s noise %s %.1f dB gain %+.1f dB\n",
                index, (double)n_in / AUDIO_PIPE_RATE, (double)u->n / AUDIO_PIPE_RATE, s.speed,
                s.pitch, s.vtlp, s.reverb ? "on" : "off",
                s.noise ? (g_noise ? "file" : s.pink ? "pink" : "white") : "off", s.snr, s.gain);
    /* Output: 10 ms AUDIO frames from t0, held frames merged in by (retimed) t_us, each before
     * the AUDIO frame it falls in starts after. */
    char err[512];
    size_t next = 0;
    int64_t t0 = u->t0 == INT64_MIN ? 0 : u->t0;
    if (u->lead_us) {
        /* The lead-in's label first (frames held from before the audio start stay ahead). */
        while (next < u->n_held && u->held[next].t_us < u->t0)
            write_held(w, u, &u->held[next++], s.speed);
        frame_label_t sil = {(uint32_t)u->lead_us, 0, 3, (char *)"sil"};
        cli_check_write(w, frame_label_write(w, t0, &sil, err, sizeof err), "LABEL frame");
    }
    for (size_t off = 0; off < u->n; off += 160) {
        size_t n = u->n - off < 160 ? u->n - off : 160;
        int64_t t = t0 + (int64_t)(off * 125 / 2); /* 62.5 us per sample */
        while (next < u->n_held && retime(u, u->held[next].t_us, s.speed) <= t)
            write_held(w, u, &u->held[next++], s.speed);
        frame_audio_t fa = {AUDIO_PIPE_RATE, (uint32_t)n, u->x + off};
        cli_check_write(w, frame_audio_write(w, t, &fa, err, sizeof err), "AUDIO frame");
    }
    while (next < u->n_held)
        write_held(w, u, &u->held[next++], s.speed);
    int64_t t_end = u->n ? t0 + (int64_t)(u->n * 125 / 2) : retime(u, end_t, s.speed);
    frame_end_t end = {frame_writer_count(w)};
    cli_check_write(w, frame_end_write(w, t_end, &end, err, sizeof err), "END frame");
    cli_flush(w);
    for (size_t i = 0; i < u->n_held; i++)
        frame_free(&u->held[i].f);
    u->n = u->n_held = 0;
    u->t0 = INT64_MIN;
    u->lead_us = 0;
}

static int by_time(const void *a, const void *b)
{
    const held_t *x = a, *y = b;
    if (x->t_us != y->t_us)
        return x->t_us < y->t_us ? -1 : 1;
    return x->order < y->order ? -1 : x->order > y->order;
}

static void sort_held(utt_t *u)
{
    if (u->n_held > 1) /* (qsort must not see a NULL array, even of 0 elements) */
        qsort(u->held, u->n_held, sizeof *u->held, by_time);
}

int main(int argc, char **argv)
{
    cli_init("speech-augment");
    options o = parse_cmdline(argc, argv);
    if (o.noise_file)
        load_noise(o.noise_file);
    frame_reader_t *r = cli_reader_open(0, "stdin");
    frame_writer_t *w = cli_writer_open(1);
    rng_t rng;
    rng_seed(&rng, o.aug.seed);
    utt_t u = {.t0 = INT64_MIN};
    size_t max_samples = (size_t)(o.max_seconds * AUDIO_PIPE_RATE);
    frame_t f;
    frame_init(&f);
    long index = 0;
    int pending = 0; /* frames of an utterance not yet written */
    char err[512];
    while (cli_read(r, &f)) {
        if (f.type == FRAME_END) {
            sort_held(&u);
            flush_utterance(w, &o, &rng, &u, f.t_us, index++);
            pending = 0;
            continue;
        }
        pending = 1;
        if (f.type != FRAME_AUDIO) {
            hold(&u, &f);
            continue;
        }
        frame_audio_t a;
        if (frame_audio_decode(&f, &a, err, sizeof err))
            cli_die(EXIT_RUNTIME, "bad AUDIO frame at t_us %lld: %s", (long long)f.t_us, err);
        if (a.sample_rate != AUDIO_PIPE_RATE)
            cli_die(EXIT_RUNTIME,
                    "AUDIO at %u Hz, want %d Hz (pipe the recording through wav2frames, which "
                    "resamples)",
                    a.sample_rate, AUDIO_PIPE_RATE);
        for (uint32_t i = 0; i < a.n_samples; i++)
            if (!isfinite(a.samples[i]))
                cli_die(EXIT_RUNTIME, "AUDIO frame at t_us %lld holds a NaN or infinite sample",
                        (long long)f.t_us);
        if (u.n + a.n_samples > max_samples)
            cli_die(EXIT_RUNTIME,
                    "utterance %ld runs past %g s without an END frame (cut the recording into "
                    "utterances, or raise --max-seconds)",
                    index, o.max_seconds);
        if (u.t0 == INT64_MIN)
            u.t0 = f.t_us;
        u.x = cli_grow(u.x, &u.cap, u.n + a.n_samples, sizeof *u.x, "holding an utterance");
        memcpy(u.x + u.n, a.samples, sizeof(float) * a.n_samples);
        u.n += a.n_samples;
        frame_audio_release(&a);
    }
    if (pending) {
        sort_held(&u);
        flush_utterance(w, &o, &rng, &u, u.t0 == INT64_MIN ? 0 : u.t0, index++);
    }
    cli_close_writer(w);
    frame_free(&f);
    free(u.x);
    free(u.held);
    free(g_noise);
    return EXIT_OK;
}
