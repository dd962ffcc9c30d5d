/* pspp-eval: PSPP + LABEL streams -> frame-level phone accuracy (paper Sec. 6.1.1, Table 2). */
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "dnn/dnn.h"
#include "frame_schema.h"
#include "phone/phone.h"

typedef struct {
    const char *model;
    int confusion;
    const char *name;
    char **files;
    int n_files;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--model", "FILE", CLI_STR, model, 0, 0,
        "the acoustic model that wrote the PSPP, for its class names (default:\n"
        "data/acoustic.model as dnn-pspp finds it; without one, 120 classes are\n"
        "taken as the phones of schemas/phones.md x 3 states, in that order)"),
    OPT("--confusion", NULL, CLI_FLAG, confusion, 0, 0,
        "after each input's line, its phone confusion matrix: one row per true\n"
        "phone (frames), one column per decided phone, tab separated"),
    OPT("--name", "NAME", CLI_STR, name, 0, 0, "the name printed for stdin (default stdin)"),
};
static const cli_cmd_t cmdline = {
    "pspp-eval: score PSPP frames against LABEL frames: frame-level phone accuracy (states\n"
    "merged to phones, silence included), as in the paper's Table 2.\n"
    "Usage: pspp-eval [options] [FILE...]\n",
    opt_table, CLI_NOPTS(opt_table), 17,
    "Reads each FILE (or stdin) as a frame stream holding PSPP frames (dnn-pspp) and the\n"
    "LABEL frames of the same speech (tts-label, dnn-align; plp-extract and dnn-pspp pass\n"
    "them through). A PSPP frame is scored against the LABEL span holding its t_us; frames\n"
    "outside every span are not counted. The decided phone is the one with the largest\n"
    "summed state posterior. Also scores speech/silence detection as lipregress uses it:\n"
    "speech when the PSPP silence element is below 0.4. Prints one JSON line per input on\n"
    "stdout: {\"input\", \"frames\", \"phone_accuracy\", \"state_accuracy\" (the arg-max class\n"
    "against the state the labels give, or the third of a whole-phone span, as dnn-train\n"
    "labels it), \"silence_detection\"}; then a line for all inputs together when\n"
    "there are several. Exit 1 on a stream without any scored frame.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {NULL, 0, "stdin", NULL, 0};
    o.files = cli_opts_parse_files(&cmdline, argc, argv, &o, &o.n_files);
    return o;
}

typedef struct {
    int64_t t_us;
    uint32_t dur, state;
    int phone;
} span_t;

typedef struct {
    int64_t t_us;
    int phone, cls;
    int speech; /* silence element < 0.4 */
} decision_t;

typedef struct {
    long frames, phone_hit, state_frames, state_hit, sil_hit;
    long conf[PHONE_COUNT][PHONE_COUNT];
} score_t;

typedef struct {
    int n_classes;
    int *phone_of; /* class -> phone id */
    int *state_of; /* class -> 1..3, 0 when the class is a whole phone */
    span_t *spans;
    size_t n_spans, cap_spans;
    decision_t *dec;
    size_t n_dec, cap_dec;
} eval_t;

static int cmp_span(const void *a, const void *b)
{
    const span_t *x = a, *y = b;
    return x->t_us < y->t_us ? -1 : x->t_us > y->t_us;
}

/* Score the decisions of one utterance against its spans. */
static void flush_utt(eval_t *e, score_t *s)
{
    if (e->n_spans)
        qsort(e->spans, e->n_spans, sizeof *e->spans, cmp_span);
    for (size_t i = 0; i < e->n_dec; i++) {
        const decision_t *d = &e->dec[i];
        size_t lo = 0, hi = e->n_spans;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (e->spans[mid].t_us <= d->t_us)
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo == 0)
            continue;
        const span_t *sp = &e->spans[lo - 1];
        if (d->t_us >= sp->t_us + (int64_t)sp->dur)
            continue;
        s->frames++;
        s->phone_hit += d->phone == sp->phone;
        s->sil_hit += d->speech == (sp->phone != PHONE_SIL);
        s->conf[sp->phone][d->phone]++;
        /* The state as dnn-train labels it: given, or the third of the phone's span. */
        int st = (int)sp->state;
        if (!st && sp->dur) {
            st = 1 + (int)((d->t_us - sp->t_us) * 3 / (int64_t)sp->dur);
            st = st > 3 ? 3 : st;
        }
        if (e->state_of[d->cls]) {
            s->state_frames++;
            s->state_hit += e->phone_of[d->cls] == sp->phone && e->state_of[d->cls] == st;
        }
    }
    e->n_spans = e->n_dec = 0;
}

static frame_pspp_t g_pspp;
static frame_label_t g_label;

static void eval_stream(eval_t *e, int fd, const char *name, score_t *s)
{
    frame_reader_t *r = cli_reader_open(fd, name);
    frame_t f;
    frame_init(&f);
    while (cli_read(r, &f)) {
        if (f.type == FRAME_PSPP) {
            CLI_DECODE(pspp, &f, &g_pspp, name);
            if ((int)g_pspp.n_classes != e->n_classes)
                cli_die(EXIT_RUNTIME,
                        "%s: PSPP frame at t_us=%lld has %u classes, the model %d (give the "
                        "--model that wrote it)",
                        name, (long long)f.t_us, g_pspp.n_classes, e->n_classes);
            double ph[PHONE_COUNT] = {0};
            int best = 0;
            for (int i = 0; i < e->n_classes; i++) {
                ph[e->phone_of[i]] += g_pspp.posteriors[i];
                best = g_pspp.posteriors[i] > g_pspp.posteriors[best] ? i : best;
            }
            int bp = 0;
            for (int p = 1; p < PHONE_COUNT; p++)
                bp = ph[p] > ph[bp] ? p : bp;
            e->dec = cli_grow(e->dec, &e->cap_dec, e->n_dec + 1, sizeof *e->dec,
                    "reading the streams");
            e->dec[e->n_dec++] = (decision_t){f.t_us, bp, best, g_pspp.silence < PHONE_SILENCE_THRESHOLD};
            frame_pspp_release(&g_pspp);
        } else if (f.type == FRAME_LABEL) {
            CLI_DECODE(label, &f, &g_label, name);
            char nm[64];
            snprintf(nm, sizeof nm, "%.*s", (int)g_label.name_len, g_label.name);
            int p = phoneset_id(nm);
            if (p < 0)
                cli_die(EXIT_RUNTIME, "%s: LABEL at t_us=%lld names '%s', not a phone of "
                        "schemas/phones.md", name, (long long)f.t_us, nm);
            e->spans = cli_grow(e->spans, &e->cap_spans, e->n_spans + 1, sizeof *e->spans,
                    "reading the streams");
            e->spans[e->n_spans++] = (span_t){f.t_us, g_label.duration_us, g_label.state, p};
            frame_label_release(&g_label);
        } else if (f.type == FRAME_END) {
            flush_utt(e, s);
        }
    }
    flush_utt(e, s);
    frame_free(&f);
    cli_reader_close(r);
}

static void json_string(const char *s)
{
    putchar('"');
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            putchar('\\');
        if ((unsigned char)*s >= 0x20)
            putchar(*s);
    }
    putchar('"');
}

static void report(const char *name, const score_t *s, int confusion)
{
    printf("{\"input\":");
    json_string(name);
    printf(",\"frames\":%ld,\"phone_accuracy\":%.4f,\"state_accuracy\":", s->frames,
           s->frames ? (double)s->phone_hit / s->frames : 0.0);
    if (s->state_frames)
        printf("%.4f", (double)s->state_hit / s->state_frames);
    else
        printf("null");
    printf(",\"silence_detection\":%.4f}\n", s->frames ? (double)s->sil_hit / s->frames : 0.0);
    if (confusion) {
        printf("truth\\decided");
        for (int p = 0; p < PHONE_COUNT; p++)
            printf("\t%s", phoneset_name(p));
        printf("\n");
        for (int t = 0; t < PHONE_COUNT; t++) {
            printf("%s", phoneset_name(t));
            for (int p = 0; p < PHONE_COUNT; p++)
                printf("\t%ld", s->conf[t][p]);
            printf("\n");
        }
    }
    fflush(stdout);
}


static void class_table(eval_t *e, const options *o)
{
    char err[PATH_MAX + 256];
    /* Without a model file anywhere, the default 40 phones x 3 states order is assumed. */
    const char *path = o->model ? o->model : cli_root_path("data/acoustic.model");
    if (!o->model && access(path, F_OK) != 0)
        path = NULL;
    dnn_t *net = NULL;
    if (path && dnn_load(path, &net, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    e->n_classes = net ? dnn_classes(net) : PHONE_COUNT * 3;
    e->phone_of = malloc(sizeof(int) * (size_t)e->n_classes);
    e->state_of = malloc(sizeof(int) * (size_t)e->n_classes);
    if (!e->phone_of || !e->state_of)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (int i = 0; i < e->n_classes; i++) {
        if (!net) {
            e->phone_of[i] = i / 3;
            e->state_of[i] = i % 3 + 1;
            continue;
        }
        if (phoneset_parse_class(net->names[i], &e->phone_of[i], &e->state_of[i]))
            cli_die(EXIT_RUNTIME, "%s: class '%s' is not PHONE or PHONE_STATE of "
                    "schemas/phones.md", path, net->names[i]);
    }
    dnn_free(net);
}

int main(int argc, char **argv)
{
    cli_init("pspp-eval");
    options o = parse_cmdline(argc, argv);
    eval_t e = {0};
    class_table(&e, &o);
    score_t *total = calloc(1, sizeof *total), *s = calloc(1, sizeof *s);
    if (!total || !s)
        cli_die(EXIT_RUNTIME, "out of memory");
    int n = o.n_files ? o.n_files : 1, status = EXIT_OK;
    for (int i = 0; i < n; i++) {
        const char *path = o.n_files ? o.files[i] : "-";
        const char *name = strcmp(path, "-") ? path : o.name;
        int fd = strcmp(path, "-") ? open(path, O_RDONLY) : 0;
        if (fd < 0)
            cli_die(EXIT_RUNTIME, "cannot open '%s': %m", path);
        memset(s, 0, sizeof *s);
        eval_stream(&e, fd, name, s);
        if (fd)
            close(fd);
        if (!s->frames) {
            cli_warn("%s: no PSPP frame inside a LABEL span (pipe LABEL frames along with "
                     "the speech)", name);
            status = EXIT_RUNTIME;
            continue;
        }
        report(name, s, o.confusion);
        total->frames += s->frames;
        total->phone_hit += s->phone_hit;
        total->state_frames += s->state_frames;
        total->state_hit += s->state_hit;
        total->sil_hit += s->sil_hit;
        for (int t = 0; t < PHONE_COUNT; t++)
            for (int p = 0; p < PHONE_COUNT; p++)
                total->conf[t][p] += s->conf[t][p];
    }
    if (n > 1 && total->frames)
        report("all", total, o.confusion);
    free(total);
    free(s);
    free(e.phone_of);
    free(e.state_of);
    free(e.spans);
    free(e.dec);
    free(o.files);
    return status;
}
