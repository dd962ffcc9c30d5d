/* tts-label: prompts -> synthetic speech as AUDIO frames with exact phone LABEL frames, the
 * labelled training data of the acoustic model (paper Sec. 4.1), optionally augmented. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "audio/audio_file.h"
#include "audio/resample.h"
#include "augment/augment.h"
#include "common/augment_opts.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "phone/phone.h"
#include "tts/prompts.h"
#include "tts/tts.h"
#include "util/rng.h"

typedef struct {
    int espeak;
    const char *engine, *voice;
    int text_lines;
    long count;
    long chunk;
    double gap;
    augment_opts_t aug;
    int verbose;
    const char *path;
} options;

static void prompts_arg(void *opts, const char *opt, const char *arg)
{
    options *o = opts;
    (void)opt;
    if (o->path)
        cli_usage_error("one prompts file, got '%s' after '%s'", arg, o->path);
    o->path = arg;
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--engine", "E", CLI_STR, engine, 0, 0, "flite (default) or espeak"),
    OPT("--voice", "V", CLI_STR, voice, 0, 0,
        "flite: kal kal16 awb rms slt (default slt); espeak: en-us (default),\n"
        "en-gb, en-us-nyc, en-gb-scotland, en-029, ... with variants (en-us+f3)"),
    OPT("--text-lines", NULL, CLI_FLAG, text_lines, 0, 0,
        "PROMPTS holds one utterance per line, not festival ( id \"text\" ) lines"),
    OPT("--count", "N", CLI_LONG, count, 1, 1L << 40, "stop after N prompts (default all)"),
    OPT("--chunk", "N", CLI_LONG, chunk, 1, 160000,
        "samples per AUDIO frame (default 160 = 10 ms; 1..160000)"),
    OPT("--gap", "S", CLI_DOUBLE, gap, 0, 60,
        "seconds of silence (labelled sil) between utterances (default 0.3)"),
    CLI_OPT_TEXT(NULL, "Augmentation (applied per utterance in this order; see "
                       "lib/augment/augment.h):"),
    AUGMENT_OPTS_TABLE(options, aug),
    OPT("-v, --verbose", NULL, CLI_FLAG, verbose, 0, 0,
        "one line per utterance on stderr (id, length, settings)"),
    CLI_OPT_ARGS(prompts_arg),
};
static const cli_cmd_t cmdline = {
    "tts-label: synthesise prompts into AUDIO frames (16 kHz mono) with a LABEL frame per phone.\n"
    "Usage: tts-label [options] [PROMPTS|-]\n",
    opt_table, CLI_NOPTS(opt_table), 20,
    "Utterances follow each other on one clock from t = 0: LABEL frames (state 0, at the phone's\n"
    "start) tile the audio exactly, each before the AUDIO frames it starts in; the stream ends\n"
    "with END. Each utterance is written as soon as it is synthesised (lookahead: one\n"
    "utterance). Phone set and engine mappings: schemas/phones.md.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.engine = "flite";
    o.count = -1;
    o.chunk = 160;
    o.gap = 0.3;
    augment_opts_init(&o.aug);
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (!strcmp(o.engine, "espeak"))
        o.espeak = 1;
    else if (strcmp(o.engine, "flite"))
        cli_usage_error("--engine wants flite or espeak, got '%s'", o.engine);
    if (!o.voice)
        o.voice = o.espeak ? "en-us" : "slt";
    if (!o.path)
        o.path = "-";
    return o;
}

/* ---- prompts ---- */

/* Next prompt into *out (lib/tts/prompts). 1 = got one, 0 = end; a malformed line is fatal. */
static int next_prompt(tts_prompts_t *p, tts_prompt_t *out)
{
    char err[512];
    int rc = tts_prompts_next(p, out, err, sizeof err);
    if (rc < 0)
        cli_die(EXIT_RUNTIME, "%s", err);
    return rc;
}

/* ---- one utterance on the 16 kHz clock ---- */

typedef struct {
    int phone;
    size_t end; /* sample index (exclusive) within the utterance */
} seg_t;

typedef struct {
    float *x;
    size_t n;
    seg_t *seg;
    size_t n_seg;
} utt16_t;

static void push_seg(utt16_t *u, int phone, size_t end)
{
    size_t start = u->n_seg ? u->seg[u->n_seg - 1].end : 0;
    if (end <= start)
        return;
    if (u->n_seg && phone == PHONE_SIL && u->seg[u->n_seg - 1].phone == PHONE_SIL) {
        u->seg[u->n_seg - 1].end = end;
        return;
    }
    u->seg[u->n_seg++] = (seg_t){phone, end};
}

static void augment_check(int rc, const char *what, const char *id)
{
    if (rc)
        cli_die(EXIT_RUNTIME, "prompt %s: %s failed (%s)", id, what,
                rc == AUGMENT_ENOMEM ? "out of memory" : "invalid input");
}

/* Synthesise, move to 16 kHz, augment; gap_s of silence appended (before reverb and noise,
 * so the room and the noise carry on through the pause as they would in a recording). */
static void make_utterance(const options *o, const augment_settings_t *s, rng_t *rng, const char *id,
                           const char *text, double gap_s, utt16_t *out)
{
    char err[512];
    tts_utt_t t;
    int rc = o->espeak ? tts_espeak_synth(o->voice, text, &t, err, sizeof err)
                       : tts_flite_synth(o->voice, text, &t, err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
    size_t n16 = 0;
    float *x = NULL;
    if (audio_resample(t.samples, t.n_samples, t.rate, AUDIO_PIPE_RATE, &x, &n16, err,
                       sizeof err) || n16 == 0)
        cli_die(EXIT_RUNTIME, "prompt %s: resampling to 16 kHz failed", id);
    double dur_native = (double)t.n_samples / t.rate;
    const char *what = "";
    augment_check(augment_apply_voice(s, &x, &n16, &what), what, id);
    size_t n_gap = (size_t)(gap_s * AUDIO_PIPE_RATE + 0.5);
    float *xg = realloc(x, (n16 + n_gap) * sizeof *x);
    out->seg = malloc((t.n_phones + 2) * sizeof *out->seg);
    if (!xg || !out->seg)
        cli_die(EXIT_RUNTIME, "out of memory");
    x = xg;
    memset(x + n16, 0, n_gap * sizeof *x);
    /* phone ends scaled from the engine's clock to the samples actually produced */
    out->n_seg = 0;
    out->x = x;
    out->n = n16 + n_gap;
    double scale = (double)n16 / dur_native;
    for (size_t i = 0; i < t.n_phones; i++) {
        size_t e = i + 1 == t.n_phones ? n16 : (size_t)(t.phones[i].end_s * scale + 0.5);
        if (e > n16)
            e = n16;
        push_seg(out, t.phones[i].phone, e);
    }
    push_seg(out, PHONE_SIL, n16); /* if the engine's phones stopped short */
    push_seg(out, PHONE_SIL, out->n);
    tts_utt_free(&t);
    augment_check(augment_apply_room(s, x, out->n, n16, rng, &what), what, id);
}

/* Sample index -> µs on the pipe clock, exactly (62.5 µs per sample). */
static long long sample_time_us(unsigned long long idx) { return (long long)(idx * 125ULL / 2ULL); }

/* The LABEL frame of segment s (from sample start to its end, utterance start base); returns
 * its end, where the next segment starts. */
static size_t write_label(frame_writer_t *w, const seg_t *s, unsigned long long base,
                          size_t start)
{
    char err[512];
    long long t0 = sample_time_us(base + start), t1 = sample_time_us(base + s->end);
    const char *name = phoneset_name(s->phone);
    frame_label_t fl = {(uint32_t)(t1 - t0), 0, (uint32_t)strlen(name), (char *)name};
    cli_check_write(w, frame_label_write(w, t0, &fl, err, sizeof err), "LABEL frame");
    return s->end;
}

static void write_utterance(frame_writer_t *w, const options *o, const utt16_t *u,
                            unsigned long long base)
{
    char err[512];
    size_t next_seg = 0, seg_start = 0;
    for (size_t off = 0; off < u->n; off += (size_t)o->chunk) {
        size_t n = u->n - off < (size_t)o->chunk ? u->n - off : (size_t)o->chunk;
        long long t = sample_time_us(base + off);
        /* labels that start at or before this chunk's first sample go first; a label starting
         * inside the chunk follows it (timestamp order) */
        while (next_seg < u->n_seg && sample_time_us(base + seg_start) <= t)
            seg_start = write_label(w, &u->seg[next_seg++], base, seg_start);
        frame_audio_t fa = {AUDIO_PIPE_RATE, (uint32_t)n, u->x + off};
        cli_check_write(w, frame_audio_write(w, t, &fa, err, sizeof err), "AUDIO frame");
        /* labels starting inside this chunk */
        while (next_seg < u->n_seg && seg_start < off + n)
            seg_start = write_label(w, &u->seg[next_seg++], base, seg_start);
    }
    cli_flush(w);
}

int main(int argc, char **argv)
{
    cli_init("tts-label");
    options o = parse_cmdline(argc, argv);
    if (!o.espeak) {
        int known = 0;
        for (int i = 0; tts_flite_voices[i]; i++)
            known |= !strcmp(tts_flite_voices[i], o.voice);
        if (!known)
            cli_die(EXIT_RUNTIME, "unknown flite voice '%s' (have kal, kal16, awb, rms, slt; "
                                  "or --engine espeak)",
                    o.voice);
    }
    static tts_prompts_t p; /* its line buffer: 4 KB, off the stack */
    p = (tts_prompts_t){.path = o.path, .text_lines = o.text_lines,
                        .not_festival_hint = " (plain text? use --text-lines)"};
    p.fp = strcmp(o.path, "-") ? fopen(o.path, "r") : stdin;
    if (!p.fp)
        cli_die(EXIT_RUNTIME, "cannot open prompts '%s'", o.path);
    frame_writer_t *w = cli_writer_open(1);
    rng_t rng;
    rng_seed(&rng, o.aug.seed);
    static tts_prompt_t pr[2]; /* this utterance and the next: 8 KB, off the stack */
    int cur = 0;
    int have = next_prompt(&p, &pr[cur]);
    if (!have)
        cli_die(EXIT_RUNTIME, "no prompts in '%s' (want %s)", o.path,
                o.text_lines ? "non-empty lines" : "( id \"text\" ) lines");
    unsigned long long clock = 0;
    long done = 0;
    while (have) {
        int more = (o.count < 0 || done + 1 < o.count) &&
                   next_prompt(&p, &pr[!cur]);
        augment_settings_t s = augment_opts_draw(&o.aug, &rng);
        rng_t urng; /* each utterance's own noise and room, from one draw of the master */
        rng_seed(&urng, rng_u64(&rng));
        utt16_t u;
        make_utterance(&o, &s, &urng, pr[cur].id, pr[cur].text, more ? o.gap : 0, &u);
        write_utterance(w, &o, &u, clock);
        if (o.verbose)
            fprintf(stderr,
                    "tts-label: %s %.2f s at %.2f s: speed %.3f pitch %+.2f vtlp %.3f "
                    "reverb %s noise %s %.1f dB gain %+.1f dB\n",
                    pr[cur].id, (double)u.n / AUDIO_PIPE_RATE, (double)clock / AUDIO_PIPE_RATE,
                    s.speed, s.pitch, s.vtlp, s.reverb ? "on" : "off",
                    s.noise ? (s.pink ? "pink" : "white") : "off", s.snr, s.gain);
        clock += u.n;
        free(u.x);
        free(u.seg);
        done++;
        have = more;
        cur = !cur;
    }
    frame_end_t end = {frame_writer_count(w)};
    char err[512];
    cli_check_write(w, frame_end_write(w, sample_time_us(clock), &end, err, sizeof err),
                    "END frame");
    cli_close_writer(w);
    if (p.fp != stdin)
        fclose(p.fp);
    return EXIT_OK;
}
