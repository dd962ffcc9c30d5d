/* dnn-align: PSPP frames + transcript -> phone-state LABEL frames by forced alignment (paper
 * Sec. 4.1: the DNN's training labels come from forced alignment). Offline per utterance. */
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <fcntl.h>

#include "align/align.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "tts/tts.h"
#include "phone/phone.h"

typedef struct {
    const char *text, *text_file, *transcripts, *utt, *classes, *priors, *merge;
    int phones, keep_pspp, verbose, show_phones, skip_failures, drop_labels;
    int sil_between, sil_ends; /* indices into sil_modes */
    align_config_t cfg;
} options;

/* --sil-between / --sil-ends, in the order of their choices. */
static const align_sil_t sil_modes[] = {ALIGN_SIL_OPTIONAL, ALIGN_SIL_NONE, ALIGN_SIL_REQUIRED};
#define SIL_CHOICES "optional|none|required"

static void default_classes(void *o, const char *opt, const char *val)
{
    (void)o, (void)opt, (void)val;
    char nm[16];
    for (int c = 0; c < PHONE_COUNT * ALIGN_STATES; c++) {
        phoneset_class_name(c / ALIGN_STATES, c % ALIGN_STATES + 1, nm, sizeof nm);
        printf("%s\n", nm);
    }
    exit(EXIT_OK);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--text", "TEXT", CLI_STR, text, 0, 0, "the transcript of the (one) utterance"),
    OPT("--text-file", "FILE", CLI_STR, text_file, 0, 0,
        "one transcript per line; the k-th non-empty line for the k-th\n"
        "utterance of the stream"),
    OPT("--transcripts", "DIR", CLI_STR, transcripts, 0, 0,
        "DIR/ID.txt files (../shared/speech/cathy): with --utt ID that one,\n"
        "else the k-th .txt file in name order for the k-th utterance"),
    OPT("--utt", "ID", CLI_STR, utt, 0, 0, "the utterance's id for --transcripts"),
    OPT("--phones", NULL, CLI_FLAG, phones, 0, 0,
        "whole-phone labels (state 0) instead of state labels (1..3)"),
    OPT("--classes", "FILE", CLI_STR, classes, 0, 0,
        "class names in PSPP order, one per line as PHONE_STATE or PHONE\n"
        "(bin/dnn-pspp --classes > FILE); default: 120 classes are the 40\n"
        "phones of schemas/phones.md x 3 states in order, 40 are the phones"),
    OPT("--priors", "P", CLI_STR, priors, 0, 0,
        "uniform (default), mean (the utterance's mean posterior per\n"
        "class), or a FILE of one prior per class, one per line; frame\n"
        "scores are log posterior - log prior"),
    OPT("--self-loop", "P", CLI_DOUBLE, cfg.self_loop, 0.01, 0.99,
        "probability of staying in an HMM state (default 0.6; 0.01..0.99)"),
    OPT("--sil-prob", "P", CLI_DOUBLE, cfg.sil_prob, 0.001, 0.999,
        "probability of an optional silence being taken (default 0.3)"),
    CLI_OPT_CHOICE(options, "--sil-between", "M", sil_between, SIL_CHOICES,
                   "silence between words: optional (default), none, required"),
    CLI_OPT_CHOICE(options, "--sil-ends", "M", sil_ends, SIL_CHOICES,
                   "silence at both ends: optional (default), none, required"),
    OPT("--acoustic-scale", "X", CLI_DOUBLE, cfg.acoustic_scale, 0.001, 100,
        "weight of the frame scores against the transitions (default 1)"),
    OPT("--beam", "B", CLI_DOUBLE, cfg.beam, 0, 1e6,
        "prune paths more than B below the frame's best (default 0: none)"),
    OPT("--keep-pspp", NULL, CLI_FLAG, keep_pspp, 0, 0,
        "pass the PSPP frames through too (default: consumed)"),
    OPT("--merge", "FILE", CLI_STR, merge, 0, 0,
        "a second frame stream (e.g. the utterances' PLP frames) merged\n"
        "into the output by t_us, utterance by utterance (its END frames\n"
        "are dropped): with it the output trains bin/dnn-train"),
    CLI_OPT_CALL("--default-classes", NULL, default_classes,
                 "print the default 120 class names in order (as --classes reads\n"
                 "them) and exit"),
    OPT("--show-phones", NULL, CLI_FLAG, show_phones, 0, 0,
        "print the transcript's phones (one word per line) and exit"),
    OPT("--drop-labels", NULL, CLI_FLAG, drop_labels, 0, 0,
        "drop the LABEL frames of the input and of --merge (re-aligning a\n"
        "labelled stream)"),
    OPT("--skip-failures", NULL, CLI_FLAG, skip_failures, 0, 0,
        "an utterance that cannot be aligned is written without labels\n"
        "(a warning on stderr) instead of ending the run (exit 1)"),
    OPT("-v, --verbose", NULL, CLI_FLAG, verbose, 0, 0,
        "one line per utterance on stderr: frames, phones, score/frame"),
    CLI_OPT_NO_ARGS("dnn-align reads frames on stdin"),
};
static const cli_cmd_t cmdline = {
    "dnn-align: forced-align transcripts on PSPP posteriors into phone-state LABEL frames.\n"
    "Usage: dnn-align [options] (--text TEXT | --text-file FILE | --transcripts DIR)\n",
    opt_table, CLI_NOPTS(opt_table), 23,
    "Reads frames on stdin, writes frames on stdout. An utterance is the frames up to an END\n"
    "frame (or the end of input). Offline: nothing of an utterance is written before its END\n"
    "has arrived, as the best path is only known then (lookahead: one whole utterance), and\n"
    "the utterance is held in memory (its frames, and T x states bytes of back-pointers).\n"
    "As in paper Sec. 4.1, labels come from forced alignment: the transcript becomes phones by\n"
    "flite's lexicon and letter-to-sound rules; each phone is a left-to-right HMM of 3 states,\n"
    "at least one frame each, with optional silence between words and at the ends; Viterbi\n"
    "over log posterior - log prior finds the best path. LABEL frames tile the PSPP frames'\n"
    "span exactly: PSPP frame i covers the midpoints between its t_us and its neighbours'\n"
    "(half a frame step before the first and after the last). They are written in time order,\n"
    "each before the first passed-through frame at or after its t_us, and END last.\n"
    "Every frame other than PSPP passes through unchanged, in order.\n"
    "Errors (exit 1): a transcript too long for the audio (fewer frames than 3 per phone),\n"
    "a phone the classes lack, PSPP frames not in time order, class counts that change.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.priors = "uniform";
    align_config_default(&o.cfg);
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    int n_src = !!o.text + !!o.text_file + !!o.transcripts;
    if (n_src == 0)
        cli_usage_error("no transcript: give --text, --text-file or --transcripts");
    if (n_src > 1)
        cli_usage_error("give only one of --text, --text-file and --transcripts");
    if (o.utt && !o.transcripts)
        cli_usage_error("--utt %s needs --transcripts DIR", o.utt);
    return o;
}

/* ---- transcripts ---- */

static char *read_file(const char *path, const char *what)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        cli_die(EXIT_RUNTIME, "cannot open %s '%s': %s", what, path, strerror(errno));
    size_t n = 0, cap = 4096;
    char *s = malloc(cap);
    size_t got;
    while (s && (got = fread(s + n, 1, cap - n - 1, f)) > 0) {
        n += got;
        if (n + 1 == cap) {
            char *t = realloc(s, cap *= 2);
            if (!t)
                free(s);
            s = t;
        }
    }
    if (!s)
        cli_die(EXIT_RUNTIME, "out of memory reading '%s'", path);
    int bad = ferror(f);
    fclose(f);
    if (bad)
        cli_die(EXIT_RUNTIME, "cannot read %s '%s'", what, path);
    s[n] = 0;
    return s;
}

/* The transcripts of a file (align_transcripts_read_fp: whole lines, none too long, no NUL
 * or control byte), what names it in messages. */
static char **read_transcripts(const char *path, const char *what, int first_only, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        cli_die(EXIT_RUNTIME, "cannot open %s '%s': %s", what, path, strerror(errno));
    char **items, err[512];
    int rc = align_transcripts_read_fp(f, path, first_only, &items, n, err, sizeof err);
    fclose(f);
    if (rc == AVF_EIO)
        cli_die(EXIT_RUNTIME, "cannot read %s '%s'", what, path);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s %s", what, err);
    return items;
}

typedef struct {
    char **items; /* transcripts (--text, --text-file) or file paths (--transcripts) */
    size_t n;
    int are_paths;
} transcripts_t;

static void add_item(transcripts_t *t, char *s)
{
    char **p = realloc(t->items, (t->n + 1) * sizeof *p);
    if (!p)
        cli_die(EXIT_RUNTIME, "out of memory");
    t->items = p;
    t->items[t->n++] = s;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static transcripts_t load_transcripts(const options *o)
{
    transcripts_t t = {0};
    if (o->text) {
        add_item(&t, strdup(o->text));
    } else if (o->text_file) {
        t.items = read_transcripts(o->text_file, "transcript file", 0, &t.n);
        if (!t.n)
            cli_die(EXIT_RUNTIME, "transcript file '%s' has no lines", o->text_file);
    } else {
        t.are_paths = 1;
        char path[4096];
        if (o->utt) {
            snprintf(path, sizeof path, "%s/%s.txt", o->transcripts, o->utt);
            if (access(path, R_OK))
                cli_die(EXIT_RUNTIME, "no transcript '%s' for --utt %s: %s", path, o->utt,
                        strerror(errno));
            add_item(&t, strdup(path));
        } else {
            DIR *d = opendir(o->transcripts);
            if (!d)
                cli_die(EXIT_RUNTIME, "cannot open transcript directory '%s': %s",
                        o->transcripts, strerror(errno));
            for (struct dirent *e; (e = readdir(d));) {
                size_t n = strlen(e->d_name);
                if (n > 4 && !strcmp(e->d_name + n - 4, ".txt")) {
                    snprintf(path, sizeof path, "%s/%s", o->transcripts, e->d_name);
                    add_item(&t, strdup(path));
                }
            }
            closedir(d);
            if (!t.n)
                cli_die(EXIT_RUNTIME, "no .txt transcripts in '%s'", o->transcripts);
            qsort(t.items, t.n, sizeof *t.items, cmp_str);
        }
    }
    for (size_t i = 0; i < t.n; i++)
        if (!t.items[i])
            cli_die(EXIT_RUNTIME, "out of memory");
    return t;
}

/* The transcript text of utterance k (caller frees). */
static char *transcript_of(const transcripts_t *t, const options *o, size_t k)
{
    if (k >= t->n) {
        if (o->text || o->utt)
            cli_die(EXIT_RUNTIME,
                    "the stream has a second utterance but %s gives one transcript (use "
                    "--text-file or --transcripts DIR without --utt)",
                    o->text ? "--text" : "--utt");
        cli_die(EXIT_RUNTIME, "utterance %zu has no transcript: '%s' has only %zu", k + 1,
                o->text_file ? o->text_file : o->transcripts, t->n);
    }
    if (!t->are_paths) {
        char *s = strdup(t->items[k]);
        if (!s)
            cli_die(EXIT_RUNTIME, "out of memory");
        return s;
    }
    size_t n;
    char **items = read_transcripts(t->items[k], "transcript", 1, &n);
    char *s = n ? items[0] : strdup("");
    free(items);
    if (!s)
        cli_die(EXIT_RUNTIME, "out of memory");
    return s;
}

/* --show-phones: each transcript's words as phones, one word per line, a blank line after
 * each transcript. */
static void show_phones(const transcripts_t *tr, const options *o)
{
    enum { MAX_PHONES = 4096, MAX_WORDS = 1024 };
    static int phones[MAX_PHONES], word_len[MAX_WORDS];
    char err[512], shown[200];
    for (size_t k = 0; k < tr->n; k++) {
        char *text = transcript_of(tr, o, k);
        text[strcspn(text, "\r\n")] = 0;
        size_t n_ph, n_w;
        if (align_text_words(text, phones, MAX_PHONES, &n_ph, word_len, MAX_WORDS, &n_w, err,
                             sizeof err))
            cli_die(EXIT_RUNTIME, "transcript \"%s\": %s",
                    tts_text_preview(text, shown, sizeof shown), err);
        for (size_t w = 0, p = 0; w < n_w; w++)
            for (int i = 0; i < word_len[w]; i++, p++)
                printf("%s%c", phoneset_name(phones[p]), i + 1 < word_len[w] ? ' ' : '\n');
        if (tr->n > 1)
            putchar('\n');
        free(text);
    }
    exit(EXIT_OK);
}

/* ---- classes and priors ---- */

/* class_of[phone * 3 + state - 1] for n classes, from names or the default order. */
static void class_map(const options *o, uint32_t n, int *class_of)
{
    for (int i = 0; i < PHONE_COUNT * ALIGN_STATES; i++)
        class_of[i] = -1;
    if (!o->classes) {
        if (n == PHONE_COUNT * ALIGN_STATES) {
            for (int i = 0; i < PHONE_COUNT * ALIGN_STATES; i++)
                class_of[i] = i;
        } else if (n == PHONE_COUNT) {
            for (int i = 0; i < PHONE_COUNT * ALIGN_STATES; i++)
                class_of[i] = i / ALIGN_STATES;
        } else {
            cli_die(EXIT_RUNTIME,
                    "PSPP frames have %u classes, not %d or %d: give their names with "
                    "--classes FILE (bin/dnn-pspp --classes > FILE)",
                    n, PHONE_COUNT * ALIGN_STATES, PHONE_COUNT);
        }
        return;
    }
    char *s = read_file(o->classes, "class file");
    uint32_t c = 0;
    for (char *line = strtok(s, "\n"); line; line = strtok(NULL, "\n")) {
        line[strcspn(line, " \t\r")] = 0;
        if (!*line)
            continue;
        int ph, state;
        if (phoneset_parse_class(line, &ph, &state))
            cli_die(EXIT_RUNTIME, "class file '%s' line %u: '%s' is not PHONE or PHONE_STATE "
                    "of schemas/phones.md", o->classes, c + 1, line);
        for (int k = 0; k < ALIGN_STATES; k++)
            if (!state || state == k + 1)
                class_of[ph * ALIGN_STATES + k] = (int)c;
        c++;
    }
    free(s);
    if (c != n)
        cli_die(EXIT_RUNTIME, "class file '%s' names %u classes but the PSPP frames have %u",
                o->classes, c, n);
}

static float *load_priors(const char *path, uint32_t n)
{
    char *s = read_file(path, "prior file");
    float *p = malloc(n * sizeof *p);
    if (!p)
        cli_die(EXIT_RUNTIME, "out of memory");
    uint32_t c = 0;
    char *q = s;
    for (;;) {
        char *end;
        double v = strtod(q, &end);
        if (end == q)
            break;
        if (c < n)
            p[c] = (float)v;
        c++;
        q = end;
    }
    q += strspn(q, " \t\r\n");
    if (*q)
        cli_die(EXIT_RUNTIME, "prior file '%s': '%.20s' after value %u is not a number", path,
                q, c);
    free(s);
    if (c != n)
        cli_die(EXIT_RUNTIME, "prior file '%s' has %u values but the PSPP frames have %u "
                "classes", path, c, n);
    return p;
}

/* ---- one utterance ---- */

typedef struct {
    frame_t *f;
    size_t n, cap;
} frames_t;

static void frames_push(frames_t *b, const frame_t *f)
{
    if (b->n == b->cap) {
        size_t c = b->cap ? 2 * b->cap : 256;
        frame_t *p = realloc(b->f, c * sizeof *p);
        if (!p)
            cli_die(EXIT_RUNTIME, "out of memory buffering the utterance");
        b->f = p, b->cap = c;
    }
    frame_t *g = &b->f[b->n];
    frame_init(g);
    if (frame_reserve(g, f->len ? f->len : 1))
        cli_die(EXIT_RUNTIME, "out of memory buffering the utterance");
    memcpy(g->payload, f->payload, f->len);
    g->type = f->type, g->seq = f->seq, g->t_us = f->t_us, g->len = f->len;
    b->n++;
}

static void frames_clear(frames_t *b)
{
    for (size_t i = 0; i < b->n; i++)
        frame_free(&b->f[i]);
    b->n = 0;
}

typedef phone_label_t label_t;

typedef struct {
    frames_t pass;  /* frames of the utterance to pass through, input order */
    frames_t extra; /* its --merge frames */
    float *post;    /* n_pspp x n_classes */
    int64_t *t_us;  /* of the PSPP frames */
    size_t n_pspp, cap_pspp;
    uint32_t n_classes; /* 0 until the first PSPP frame */
    size_t index;       /* utterance number, from 0 */
    int64_t first_t_us; /* of the utterance's first frame, for messages */
    int have_first;
} utt_t;

/* Room in u for one more frame of nc posteriors. */
static void grow_pspp(utt_t *u, uint32_t nc)
{
    if (u->n_pspp < u->cap_pspp)
        return;
    size_t c = u->cap_pspp ? 2 * u->cap_pspp : 1024;
    float *p = realloc(u->post, c * nc * sizeof *p);
    if (p)
        u->post = p;
    int64_t *t = realloc(u->t_us, c * sizeof *t);
    if (t)
        u->t_us = t;
    if (!p || !t)
        cli_die(EXIT_RUNTIME, "out of memory buffering the utterance (%zu frames)", c);
    u->cap_pspp = c;
}

/* Exit 1 saying why a PSPP frame at t of nc classes cannot join u (add_pspp found it). */
static void pspp_refuse(const utt_t *u, uint32_t nc, int64_t t)
{
    if (nc == 0)
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has no classes", (long long)t);
    if (u->n_classes && nc != u->n_classes)
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has %u classes, earlier ones %u",
                (long long)t, nc, u->n_classes);
    if (u->n_pspp && t <= u->t_us[u->n_pspp - 1])
        cli_die(EXIT_RUNTIME,
                "PSPP frame at t_us=%lld does not follow the previous one (t_us=%lld): "
                "frames must be in time order",
                (long long)t, (long long)u->t_us[u->n_pspp - 1]);
}

static void add_pspp(utt_t *u, const frame_t *f)
{
    frame_pspp_t p;
    CLI_DECODE(pspp, f, &p, "stdin");
    uint32_t nc = p.n_classes;
    if (nc == 0 || (u->n_classes && nc != u->n_classes) ||
        (u->n_pspp && f->t_us <= u->t_us[u->n_pspp - 1])) {
        frame_pspp_release(&p); /* exit with nothing of it held */
        pspp_refuse(u, nc, f->t_us);
    }
    u->n_classes = nc;
    grow_pspp(u, nc);
    memcpy(u->post + u->n_pspp * nc, p.posteriors, nc * sizeof(float));
    u->t_us[u->n_pspp++] = f->t_us;
    frame_pspp_release(&p);
}

/* Boundary i (0..n) between PSPP frames i-1 and i: the midpoint of their times, half a step
 * outside the first and last frames. */
static int64_t boundary(const utt_t *u, size_t i)
{
    const int64_t *t = u->t_us;
    size_t n = u->n_pspp;
    if (n == 1)
        return i == 0 ? t[0] - 5000 : t[0] + 5000; /* one frame: assume the 10 ms PLP step */
    if (i == 0)
        return t[0] - (t[1] - t[0]) / 2;
    if (i == n)
        return t[n - 1] + (t[n - 1] - t[n - 2] + 1) / 2;
    return t[i - 1] + (t[i] - t[i - 1]) / 2;
}

static void write_label(frame_writer_t *w, const label_t *l)
{
    const char *name = phoneset_name(l->phone);
    frame_label_t fl = {l->dur, l->state, (uint32_t)strlen(name), (char *)name};
    char err[256] = "";
    int rc = frame_label_write(w, l->t_us, &fl, err, sizeof err);
    if (rc == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "internal: cannot encode LABEL frame: %s", err);
    cli_check_write(w, rc, "LABEL frame");
}

/* Align the utterance; fills *labels (caller frees) in time order. */
static size_t align_utterance(const options *o, const transcripts_t *tr, utt_t *u,
                              label_t **labels)
{
    char err[512];
    static int class_of[PHONE_COUNT * ALIGN_STATES];
    static uint32_t mapped_for;
    if (mapped_for != u->n_classes) {
        class_map(o, u->n_classes, class_of);
        mapped_for = u->n_classes;
    }
    char *text = transcript_of(tr, o, u->index), shown[200];
    enum { MAX_PHONES = 4096, MAX_WORDS = 1024 };
    static int phones[MAX_PHONES], word_len[MAX_WORDS];
    static align_unit_t units[2 * MAX_PHONES + 2];
    size_t n_ph, n_w, n_units;
    text[strcspn(text, "\r\n")] = 0;
    if (align_text_words(text, phones, MAX_PHONES, &n_ph, word_len, MAX_WORDS, &n_w, err,
                         sizeof err)) {
        if (!o->skip_failures)
            cli_die(EXIT_RUNTIME, "utterance %zu: transcript \"%s\": %s", u->index + 1,
                    tts_text_preview(text, shown, sizeof shown), err);
        cli_warn("utterance %zu left unlabelled: transcript \"%s\": %s", u->index + 1,
                 tts_text_preview(text, shown, sizeof shown), err);
        free(text);
        *labels = NULL;
        return 0;
    }
    if (align_units_build(phones, word_len, n_w, sil_modes[o->sil_ends],
                          sil_modes[o->sil_between], units, sizeof units / sizeof *units,
                          &n_units, err, sizeof err))
        cli_die(EXIT_RUNTIME, "utterance %zu: %s", u->index + 1, err);
    size_t T = u->n_pspp, C = u->n_classes;
    float *scores = malloc(T * C * sizeof *scores);
    align_seg_t *segs = malloc(T * sizeof *segs);
    label_t *lab = malloc(T * sizeof *lab);
    if (!scores || !segs || !lab)
        cli_die(EXIT_RUNTIME, "out of memory (%zu frames)", T);
    static float *prior; /* --priors FILE, read at the first utterance */
    align_prior_t pm = ALIGN_PRIOR_UNIFORM;
    if (!strcmp(o->priors, "mean")) {
        pm = ALIGN_PRIOR_MEAN;
    } else if (strcmp(o->priors, "uniform")) {
        pm = ALIGN_PRIOR_GIVEN;
        if (!prior)
            prior = load_priors(o->priors, u->n_classes);
    }
    if (align_scores(u->post, T, C, pm, prior, 1e-10, scores, err, sizeof err))
        cli_die(EXIT_RUNTIME, "utterance %zu: %s", u->index + 1, err);
    size_t n_segs;
    double lp;
    int rc = align_viterbi(scores, T, C, class_of, units, n_units, &o->cfg, segs, T, &n_segs,
                           &lp, err, sizeof err);
    if (rc && !o->skip_failures)
        cli_die(EXIT_RUNTIME, "utterance %zu (t_us=%lld, \"%s\"): %s%s", u->index + 1,
                (long long)u->t_us[0], tts_text_preview(text, shown, sizeof shown), err,
                rc == ALIGN_ETOOSHORT ? " (wrong transcript for this audio?)" : "");
    if (rc) {
        cli_warn("utterance %zu left unlabelled (\"%s\"): %s", u->index + 1,
                 tts_text_preview(text, shown, sizeof shown), err);
        n_segs = 0;
    }
    size_t n = 0;
    for (size_t i = 0; i < n_segs; i++) {
        const align_seg_t *s = &segs[i];
        /* Whole phones: merge the unit's states into one span. */
        if (o->phones && n > 0 && i > 0 && segs[i - 1].unit == s->unit) {
            lab[n - 1].dur = (uint32_t)(boundary(u, (size_t)(s->start + s->n_frames)) -
                                        lab[n - 1].t_us);
            continue;
        }
        int64_t a = boundary(u, (size_t)s->start), b = boundary(u, (size_t)(s->start + s->n_frames));
        lab[n++] = (label_t){a, (uint32_t)(b - a), o->phones ? 0u : (uint32_t)s->state, s->phone};
    }
    if (o->verbose && !rc)
        fprintf(stderr, "dnn-align: utterance %zu: %zu frames, %zu words, %zu phones, %zu "
                "labels, log score/frame %.3f\n", u->index + 1, T, n_w, n_ph, n, lp / (double)T);
    free(scores);
    free(segs);
    free(text);
    *labels = lab;
    return n;
}

/* Write the utterance: passed-through and merged frames in their order, merged by t_us, each
 * LABEL before the first of them at or after its time; then END (if any). */
static void flush_utterance(frame_writer_t *w, const options *o, const transcripts_t *tr,
                            utt_t *u, const frame_t *end)
{
    label_t *lab = NULL;
    size_t n_lab = 0;
    if (u->n_pspp)
        n_lab = align_utterance(o, tr, u, &lab);
    size_t i = 0, j = 0, k = 0;
    while (i < u->pass.n || j < u->extra.n) {
        const frame_t *f;
        if (j >= u->extra.n || (i < u->pass.n && u->pass.f[i].t_us <= u->extra.f[j].t_us))
            f = &u->pass.f[i++];
        else
            f = &u->extra.f[j++];
        while (k < n_lab && lab[k].t_us <= f->t_us)
            write_label(w, &lab[k++]);
        cli_check_write(w, frame_write_frame(w, f), "frame");
    }
    while (k < n_lab)
        write_label(w, &lab[k++]);
    if (end)
        cli_check_write(w, frame_write_frame(w, end), "END frame");
    cli_flush(w);
    free(lab);
    frames_clear(&u->pass);
    frames_clear(&u->extra);
    if (u->n_pspp)
        u->index++;
    u->n_pspp = 0;
}

/* The --merge stream's frames up to its next END (dropped) or its end. */
static void read_merge(frame_reader_t *m, frame_t *f, utt_t *u, int drop_labels)
{
    if (!m)
        return;
    while (cli_read(m, f)) {
        if (f->type == FRAME_END)
            return;
        if (!(drop_labels && f->type == FRAME_LABEL))
            frames_push(&u->extra, f);
    }
}

int main(int argc, char **argv)
{
    cli_init("dnn-align");
    options o = parse_cmdline(argc, argv);
    transcripts_t tr = load_transcripts(&o);
    if (o.show_phones)
        show_phones(&tr, &o);
    frame_reader_t *m = NULL;
    int mfd = -1;
    if (o.merge) {
        mfd = open(o.merge, O_RDONLY);
        if (mfd < 0)
            cli_die(EXIT_RUNTIME, "cannot open --merge stream '%s': %s", o.merge,
                    strerror(errno));
        m = cli_reader_open(mfd, o.merge);
    }
    frame_reader_t *r = cli_reader_open(0, "stdin");
    frame_writer_t *w = cli_writer_open(1);
    frame_t f, mf;
    frame_init(&f);
    frame_init(&mf);
    utt_t u = {0};
    int pending = 0; /* frames of the current utterance have been read */
    while (cli_read(r, &f)) {
        if (f.type == FRAME_END) {
            read_merge(m, &mf, &u, o.drop_labels);
            flush_utterance(w, &o, &tr, &u, &f);
            pending = 0;
            continue;
        }
        pending = 1;
        if (f.type == FRAME_PSPP) {
            add_pspp(&u, &f);
            if (o.keep_pspp)
                frames_push(&u.pass, &f);
        } else if (!(o.drop_labels && f.type == FRAME_LABEL)) {
            frames_push(&u.pass, &f);
        }
    }
    if (pending) {
        read_merge(m, &mf, &u, o.drop_labels);
        flush_utterance(w, &o, &tr, &u, NULL);
    }
    cli_close_writer(w);
    frame_free(&f);
    frame_free(&mf);
    cli_reader_close(r);
    if (m)
        cli_reader_close(m);
    if (mfd >= 0)
        close(mfd);
    for (size_t i = 0; i < tr.n; i++)
        free(tr.items[i]);
    free(tr.items);
    free(u.pass.f);
    free(u.extra.f);
    free(u.post);
    free(u.t_us);
    return EXIT_OK;
}
