/* dnn-train: PLP + LABEL frame streams -> acoustic model file (paper Sec. 4.1). Offline.
 * --teacher distils other models into the one trained (issue 16: a causal student learning
 * from an ensemble, and from two-sided models that a real-time model cannot be; Hinton, Vinyals
 * and Dean, "Distilling the Knowledge in a Neural Network", 2015, at temperature 1). */
#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <errno.h>
#include <fcntl.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "dnn/dnn.h"
#include "frame_schema.h"
#include "phone/phone.h"
#include "util/clock.h"
#include "util/rng.h"

#define DNN_TRAIN_MAX_TEACHERS 8 /* --teacher models (an ensemble's members) */

typedef struct {
    const char *output;
    int hidden[DNN_MAX_LAYERS];
    int n_hidden;
    int activation;
    int two_sided;
    int causal_back; /* frames before the current one of a causal model (default 10) */
    int epochs;
    long epoch_frames;
    double lr, lr_decay, momentum, l2, val_frac;
    int batch, patience;
    long seed;
    const char *checkpoint;
    const char *init;
    int resume;
    const char *teacher[DNN_TRAIN_MAX_TEACHERS]; /* --teacher's files, in teacher_list */
    int n_teachers;
    char *teacher_list;
    double teacher_weight;
    int teacher_weight_given;
    char **files;
    int n_files;
} options;

static void parse_hidden(void *opts, const char *opt, const char *v)
{
    options *o = opts;
    (void)opt;
    o->n_hidden = 0;
    const char *p = v;
    while (*p) {
        char *end;
        long n = strtol(p, &end, 10);
        if (end == p || n < 1 || n > DNN_MAX_DIM || (*end && *end != ','))
            cli_usage_error("--hidden wants widths like 512,512,512 (1..%d each), got '%s'",
                            DNN_MAX_DIM, v);
        if (o->n_hidden == DNN_MAX_LAYERS - 1)
            cli_usage_error("--hidden: at most %d layers", DNN_MAX_LAYERS - 1);
        o->hidden[o->n_hidden++] = (int)n;
        p = *end ? end + 1 : end;
    }
    if (!o->n_hidden)
        cli_usage_error("--hidden needs at least one width");
}

static void parse_activation(void *opts, const char *opt, const char *v)
{
    (void)opt;
    if (!strcmp(v, "relu"))
        ((options *)opts)->activation = DNN_RELU;
    else if (!strcmp(v, "sigmoid"))
        ((options *)opts)->activation = DNN_SIGMOID;
    else
        cli_usage_error("--activation wants relu or sigmoid, got '%s'", v);
}

static void parse_context(void *opts, const char *opt, const char *v)
{
    (void)opt;
    options *o = opts;
    char *end = NULL;
    long n = 0;
    if (!strcmp(v, "causal"))
        o->two_sided = 0, o->causal_back = 10;
    else if (!strcmp(v, "two-sided"))
        o->two_sided = 1;
    else if (!strncmp(v, "causal-", 7) && v[7] >= '0' && v[7] <= '9' &&
             (n = strtol(v + 7, &end, 10), *end == 0) && n >= 1 && n <= DNN_MAX_CONTEXT)
        o->two_sided = 0, o->causal_back = (int)n; /* still no lookahead: a longer past */
    else
        cli_usage_error("--context wants causal, causal-N (N previous frames, 1..%d) or "
                        "two-sided, got '%s'",
                        DNN_MAX_CONTEXT, v);
}

/* --teacher A,B,...: the file names (last use wins, like --hidden). */
static void parse_teacher(void *opts, const char *opt, const char *v)
{
    (void)opt;
    options *o = opts;
    free(o->teacher_list);
    if (!(o->teacher_list = strdup(v)))
        cli_die(EXIT_RUNTIME, "out of memory");
    o->n_teachers = 0;
    for (char *p = o->teacher_list;; p++) {
        char *end = strchr(p, ',');
        if (end)
            *end = 0;
        if (!*p)
            cli_usage_error("--teacher wants model files, comma separated, got '%s'", v);
        if (o->n_teachers == DNN_TRAIN_MAX_TEACHERS)
            cli_usage_error("--teacher: at most %d models, got more in '%.80s'",
                            DNN_TRAIN_MAX_TEACHERS, v);
        o->teacher[o->n_teachers++] = p;
        if (!end)
            break;
        p = end;
    }
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-o, --output", "FILE", CLI_STR, output, 0, 0,
        "model file to write (schemas/acoustic-model.md); required"),
    CLI_OPT_CALL("--hidden", "LIST", parse_hidden,
                 "hidden layer widths, comma separated (default 384,384,384)"),
    CLI_OPT_CALL("--activation", "A", parse_activation, "relu (default) or sigmoid"),
    CLI_OPT_CALL("--context", "C", parse_context,
                 "causal: current + 10 previous frames, no lookahead (default; 143\n"
                 "inputs); causal-N: current + N previous frames (1..50; 13 (N + 1)\n"
                 "inputs); two-sided: +-5 frames (the comparison model, 5 frames\n"
                 "= 50 ms lookahead)"),
    OPT("--epochs", "N", CLI_INT, epochs, 1, 1000, "most data sweeps (default 12; 1..1000)"),
    OPT("--epoch-frames", "N", CLI_LONG, epoch_frames, 1, 1099511627776.0,
        "frames per sweep, a fresh random subset each time (default all)"),
    OPT("--lr", "X", CLI_DOUBLE, lr, 1e-7, 10,
        "initial learning rate (default 0.02), halved whenever the\n"
        "validation accuracy does not improve"),
    OPT("--lr-decay", "X", CLI_DOUBLE, lr_decay, 0.01, 1,
        "multiply the learning rate by X after every sweep (default 1)"),
    OPT("--momentum", "X", CLI_DOUBLE, momentum, 0, 0.999, "(default 0.9)"),
    OPT("--l2", "X", CLI_DOUBLE, l2, 0, 1, "weight decay (default 1e-5)"),
    OPT("--batch", "N", CLI_INT, batch, 1, 8192, "minibatch frames (default 256)"),
    OPT("--val-frac", "X", CLI_DOUBLE, val_frac, 0, 0.5,
        "fraction of utterances held out for validation (default 0.05)"),
    OPT("--patience", "N", CLI_INT, patience, 1, 1000,
        "stop after N sweeps without a better validation accuracy (default 3)"),
    OPT("--seed", "N", CLI_LONG, seed, 0, 4611686018427387904.0,
        "initial weights, validation split and shuffling (default 1)"),
    OPT("--checkpoint", "FILE", CLI_STR, checkpoint, 0, 0,
        "after every sweep write FILE (current weights), FILE.best and\n"
        "FILE.state (momentum, learning rate, sweep)"),
    OPT("--resume", NULL, CLI_FLAG, resume, 0, 0, "continue from --checkpoint FILE (same options)"),
    OPT("--init", "MODEL", CLI_STR, init, 0, 0,
        "start from MODEL's weights and input normalisation instead of\n"
        "random ones (fine-tuning, a further align -> retrain round); it\n"
        "must have the options' --hidden, --context and --activation"),
    CLI_OPT_CALL("--teacher", "A[,B...]", parse_teacher,
                 "distil: train on these models' mean posteriors of each frame (at\n"
                 "most 8; the student's 120 classes and 13 coefficients a frame).\n"
                 "Each teacher stacks its own context of the frame from the same\n"
                 "utterance, lookahead included: training is offline, so a\n"
                 "two-sided teacher may teach a causal student. Validation and the\n"
                 "best sweep stay on the labels; the sweep's loss is against the\n"
                 "targets. Costs a forward pass of each teacher per training frame"),
    CLI_OPT_GIVEN(options, "--teacher-weight", "W", CLI_DOUBLE, teacher_weight, 0, 1,
                  teacher_weight_given,
                  "with --teacher, the targets are W x the teachers' mean + (1 - W) x\n"
                  "the one-hot label (default 1: the teachers alone; 0: the labels,\n"
                  "plain training)"),
};
static const cli_cmd_t cmdline = {
    "dnn-train: train the DNN acoustic model (PLP context -> phone-state posteriors, paper\n"
    "Sec. 4.1) from labelled PLP streams. An offline program: it reads all its input first.\n"
    "Usage: dnn-train [options] -o MODEL [FILE...]\n",
    opt_table, CLI_NOPTS(opt_table), 23,
    "Input: frame files given as arguments, or stdin. Each END frame or file ends an\n"
    "utterance, and so does the middle of a sil span of 250 ms or more. A PLP frame's class\n"
    "is the phone of the LABEL span holding its t_us and the state given by the LABEL\n"
    "(1..3), or for a whole-phone LABEL (state 0) the third of the span it falls in; PLP\n"
    "frames outside every span are context only. Classes: the 40 phones of\n"
    "schemas/phones.md x 3 states, named PHONE_STATE (sil_1 .. zh_3). Validation holds out\n"
    "whole utterances; the best sweep by validation frame accuracy is written. Deterministic\n"
    "for a seed (OpenBLAS runs on one thread). Progress on stderr: a bar with frames/s and\n"
    "ETA on a terminal, one line per sweep otherwise.\n"};

/* Inputs of the network --context asks for: 13 PLP coefficients for each stacked frame
 * (causal: current + causal_back previous; two-sided: +-5). */
static int stacked_inputs(const options *o)
{
    return 13 * (o->two_sided ? 11 : o->causal_back + 1);
}

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.hidden[0] = o.hidden[1] = o.hidden[2] = 384;
    o.n_hidden = 3;
    o.epochs = 12;
    o.lr = 0.02;
    o.lr_decay = 1;
    o.momentum = 0.9;
    o.l2 = 1e-5;
    o.val_frac = 0.05;
    o.batch = 256;
    o.patience = 3;
    o.seed = 1;
    o.causal_back = 10;
    o.teacher_weight = 1;
    o.files = cli_opts_parse_files(&cmdline, argc, argv, &o, &o.n_files);
    if (!o.output)
        cli_usage_error("no output file: give -o MODEL");
    /* The stacked input's size; checked before anything allocates. */
    int dims[DNN_MAX_LAYERS + 1] = {stacked_inputs(&o)};
    for (int l = 0; l < o.n_hidden; l++)
        dims[l + 1] = o.hidden[l];
    dims[o.n_hidden + 1] = PHONE_COUNT * 3;
    if (dnn_param_count(o.n_hidden + 1, dims) > DNN_MAX_PARAMS)
        cli_usage_error("--hidden: that network has %ld weights, at most %ld: give smaller widths",
                        dnn_param_count(o.n_hidden + 1, dims), DNN_MAX_PARAMS);
    double need = dnn_train_bytes(o.n_hidden + 1, dims, o.batch, o.resume);
    if (need > DNN_TRAIN_MAX_BYTES)
        cli_usage_error("--hidden with --batch %d: training would allocate %.0f MB (%ld weights, "
                        "%d copies, and the batch's activations), at most %.0f MB: give smaller "
                        "widths or a smaller --batch", o.batch, need / (1024 * 1024),
                        dnn_param_count(o.n_hidden + 1, dims), o.resume ? 6 : 4,
                        DNN_TRAIN_MAX_BYTES / (1024 * 1024));
    if (o.resume && !o.checkpoint)
        cli_usage_error("--resume needs --checkpoint FILE");
    if (o.teacher_weight_given && !o.n_teachers)
        cli_usage_error("--teacher-weight goes with --teacher (the weight of its posteriors)");
    return o;
}

/* Fail before reading and training (which can take an hour), not after, when the model
 * could not be written: an existing file must be writable, a new one creatable (tried with
 * O_EXCL and removed again, so nothing is left behind). */
static void check_output_writable(const char *path)
{
    struct stat st;
    if (stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode))
            cli_die(EXIT_RUNTIME, "-o '%s' is a directory: give a model file name", path);
        if (access(path, W_OK))
            cli_die(EXIT_RUNTIME, "cannot write -o '%s': %s (choose a writable path)", path,
                    strerror(errno));
        return;
    }
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0)
        cli_die(EXIT_RUNTIME, "cannot create -o '%s': %s (does its directory exist and is it "
                "writable?)", path, strerror(errno));
    close(fd);
    unlink(path);
}

/* ---- the labelled corpus ---- */

typedef phone_label_t label_t;

typedef struct {
    float *feats; /* n x 13 */
    int *cls;     /* n: class or -1 */
    size_t n, cap, cls_cap;
    size_t *seg_start; /* utterance u spans frames seg_start[u] .. seg_start[u + 1] */
    size_t n_seg, seg_cap;
    int64_t *t_us; /* of the current utterance's frames */
    size_t t_cap;
    label_t *labels; /* of the current utterance */
    size_t n_lab, lab_cap;
} corpus_t;

static int cmp_label(const void *a, const void *b)
{
    const label_t *x = a, *y = b;
    return x->t_us < y->t_us ? -1 : x->t_us > y->t_us;
}

/* The centre of sil spans at least this long splits a stream into utterances for the
 * validation split (tts-label writes utterances on one clock with 0.3 s sil gaps). */
#define SPLIT_SIL_US 250000

static void cut_segment(corpus_t *c, size_t at)
{
    c->seg_start = cli_grow(c->seg_start, &c->seg_cap, c->n_seg + 2, sizeof(size_t),
            "reading the training data");
    c->n_seg++;
    c->seg_start[c->n_seg] = at;
}

/* Close the current stream segment: give each of its frames its class, and split it into
 * utterances at END (the caller) and in the middle of long silences. */
static void end_utterance(corpus_t *c)
{
    size_t first = c->seg_start[c->n_seg];
    if (c->n == first) {
        c->n_lab = 0;
        return;
    }
    if (c->n_lab)
        qsort(c->labels, c->n_lab, sizeof *c->labels, cmp_label);
    const label_t *prev = NULL;
    for (size_t i = first; i < c->n; i++) {
        int64_t t = c->t_us[i - first];
        /* The last label starting at or before t. */
        size_t lo = 0, hi = c->n_lab;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (c->labels[mid].t_us <= t)
                lo = mid + 1;
            else
                hi = mid;
        }
        c->cls[i] = -1;
        if (lo == 0)
            continue;
        const label_t *l = &c->labels[lo - 1];
        if (t >= l->t_us + (int64_t)l->dur)
            continue;
        int state = (int)l->state;
        if (state == 0) {
            state = 1 + (int)((t - l->t_us) * 3 / (int64_t)l->dur);
            state = state > 3 ? 3 : state;
        }
        c->cls[i] = l->phone * 3 + state - 1;
        /* First frame past the centre of a long silence inside the stream: a new utterance. */
        if (l->phone == PHONE_SIL && l->dur >= SPLIT_SIL_US && l != prev &&
            t >= l->t_us + (int64_t)l->dur / 2 && i > c->seg_start[c->n_seg] &&
            l->t_us > c->t_us[0] && l->t_us + (int64_t)l->dur < c->t_us[c->n - 1 - first]) {
            cut_segment(c, i);
            prev = l;
        }
    }
    c->n_lab = 0;
    cut_segment(c, c->n);
}

static frame_plp_t g_plp;
static frame_label_t g_label;

static void read_stream(corpus_t *c, int fd, const char *name)
{
    frame_reader_t *r = cli_reader_open(fd, name);
    frame_t f;
    frame_init(&f);
    char err[256];
    while (cli_read(r, &f)) {
        if (f.type == FRAME_PLP) {
            if (frame_plp_decode(&f, &g_plp, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s: PLP frame at t_us=%lld: %s", name,
                        (long long)f.t_us, err);
            if (g_plp.n_coeffs != 13)
                cli_die(EXIT_RUNTIME, "%s: PLP frame at t_us=%lld has %u coefficients, want 13",
                        name, (long long)f.t_us, g_plp.n_coeffs);
            for (int j = 0; j < 13; j++)
                if (!isfinite(g_plp.coeffs[j]))
                    cli_die(EXIT_RUNTIME,
                            "%s: PLP frame at t_us=%lld: coefficient c%d is %s (plp-extract "
                            "never writes one: a corrupt stream?)",
                            name, (long long)f.t_us, j, isnan(g_plp.coeffs[j]) ? "NaN" : "infinite");
            c->feats = cli_grow(c->feats, &c->cap, c->n + 1, 13 * sizeof(float),
                    "reading the training data");
            c->cls = cli_grow(c->cls, &c->cls_cap, c->n + 1, sizeof(int),
                    "reading the training data");
            memcpy(c->feats + c->n * 13, g_plp.coeffs, 13 * sizeof(float));
            size_t k = c->n - c->seg_start[c->n_seg];
            c->t_us = cli_grow(c->t_us, &c->t_cap, k + 1, sizeof(int64_t),
                    "reading the training data");
            c->t_us[k] = f.t_us;
            c->n++;
            frame_plp_release(&g_plp);
        } else if (f.type == FRAME_LABEL) {
            if (frame_label_decode(&f, &g_label, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s: LABEL frame at t_us=%lld: %s", name,
                        (long long)f.t_us, err);
            char nm[64];
            snprintf(nm, sizeof nm, "%.*s", (int)g_label.name_len, g_label.name);
            int ph = phoneset_id(nm);
            if (ph < 0)
                cli_die(EXIT_RUNTIME,
                        "%s: LABEL at t_us=%lld names phone '%s', not in schemas/phones.md",
                        name, (long long)f.t_us, nm);
            if (g_label.state > 3)
                cli_die(EXIT_RUNTIME, "%s: LABEL at t_us=%lld has state %u, want 0..3", name,
                        (long long)f.t_us, g_label.state);
            c->labels = cli_grow(c->labels, &c->lab_cap, c->n_lab + 1, sizeof(label_t),
                    "reading the training data");
            c->labels[c->n_lab++] =
                (label_t){f.t_us, g_label.duration_us, g_label.state, ph};
            frame_label_release(&g_label);
        } else if (f.type == FRAME_END) {
            end_utterance(c);
        }
    }
    end_utterance(c);
    frame_free(&f);
    cli_reader_close(r);
}

static void read_all(corpus_t *c, const options *o)
{
    c->seg_start = cli_grow(NULL, &c->seg_cap, 2, sizeof(size_t), "reading the training data");
    c->seg_start[0] = 0;
    if (o->n_files == 0) {
        read_stream(c, 0, "stdin");
        return;
    }
    for (int i = 0; i < o->n_files; i++) {
        const char *p = o->files[i];
        int fd = strcmp(p, "-") ? open(p, O_RDONLY) : 0;
        if (fd < 0)
            cli_die(EXIT_RUNTIME, "cannot open '%s': %m", p);
        read_stream(c, fd, p);
        if (fd)
            close(fd);
    }
}

/* ---- progress ---- */

static void fmt_time(char *b, size_t n, double s)
{
    long t = (long)(s + 0.5);
    if (t >= 3600)
        snprintf(b, n, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
    else
        snprintf(b, n, "%ld:%02ld", t / 60, t % 60);
}

static void progress_bar(int epoch, int epochs, size_t done, size_t total, double rate,
                         double eta)
{
    char bar[31];
    int fill = total ? (int)(30.0 * done / total) : 30;
    for (int i = 0; i < 30; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[30] = 0;
    char e[32];
    fmt_time(e, sizeof e, eta);
    fprintf(stderr, "\rdnn-train: sweep %d/%d [%s] %3d%% %7.0f frames/s ETA %s ", epoch, epochs,
            bar, total ? (int)(100.0 * done / total) : 100, rate, e);
    fflush(stderr);
}

/* ---- checkpoints ---- */

#define CKPT_MAGIC "AVDNNCKP"
typedef struct {
    char magic[8];
    uint32_t epochs_done, bad;
    double lr, best_acc;
    uint64_t n_state;
} ckpt_head_t;

static void save_checkpoint(const options *o, const dnn_t *net, const dnn_t *best,
                            dnn_trainer_t *tr, const ckpt_head_t *h)
{
    char path[4096], err[512];
    if (dnn_save(net, o->checkpoint, err, sizeof err))
        cli_die(EXIT_RUNTIME, "checkpoint: %s", err);
    snprintf(path, sizeof path, "%s.best", o->checkpoint);
    if (dnn_save(best, path, err, sizeof err))
        cli_die(EXIT_RUNTIME, "checkpoint: %s", err);
    snprintf(path, sizeof path, "%s.state", o->checkpoint);
    FILE *f = fopen(path, "wb");
    if (!f)
        cli_die(EXIT_RUNTIME, "cannot create checkpoint '%s': %m", path);
    size_t n = dnn_trainer_state_size(tr);
    int ok = fwrite(h, sizeof *h, 1, f) == 1 &&
             fwrite(dnn_trainer_state(tr), sizeof(float), n, f) == n;
    if (fclose(f) || !ok)
        cli_die(EXIT_RUNTIME, "cannot write checkpoint '%s': %m", path);
}

static void check_same_shape(const dnn_t *a, const dnn_t *b, const char *what)
{
    int same = a->n_layers == b->n_layers && a->ctx_back == b->ctx_back &&
               a->ctx_fwd == b->ctx_fwd && a->activation == b->activation;
    for (int l = 0; same && l <= a->n_layers; l++)
        same = a->dims[l] == b->dims[l];
    if (!same)
        cli_die(EXIT_RUNTIME,
                "%s does not match the options' network (same --hidden, --context, "
                "--activation as the run that wrote it)",
                what);
}

static void load_checkpoint(const options *o, dnn_t *net, dnn_t *best, dnn_trainer_t *tr,
                            ckpt_head_t *h)
{
    char path[4096], err[512];
    dnn_t *tmp;
    if (dnn_load(o->checkpoint, &tmp, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--resume: %s", err);
    check_same_shape(net, tmp, o->checkpoint);
    dnn_copy_weights(net, tmp);
    dnn_free(tmp);
    snprintf(path, sizeof path, "%s.best", o->checkpoint);
    if (dnn_load(path, &tmp, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--resume: %s", err);
    check_same_shape(best, tmp, path);
    dnn_copy_weights(best, tmp);
    dnn_free(tmp);
    snprintf(path, sizeof path, "%s.state", o->checkpoint);
    FILE *f = fopen(path, "rb");
    if (!f)
        cli_die(EXIT_RUNTIME, "--resume: cannot open '%s': %m", path);
    size_t n = dnn_trainer_state_size(tr);
    int ok = fread(h, sizeof *h, 1, f) == 1 && !memcmp(h->magic, CKPT_MAGIC, 8) &&
             h->n_state == n && fread(dnn_trainer_state(tr), sizeof(float), n, f) == n;
    fclose(f);
    if (!ok)
        cli_die(EXIT_RUNTIME, "--resume: '%s' is not a checkpoint of this network", path);
    /* What the header and the momentum hold must be usable, not only the right size: a NaN
     * learning rate would end the run as "diverged", a NaN best accuracy would silently stop
     * the choice of the best model, counters past INT_MAX would wrap (issue 12). */
    const char *bad = NULL;
    if (!isfinite(h->lr) || h->lr <= 0 || h->lr > 10)
        bad = "a learning rate that is not in (0, 10]";
    else if (!isfinite(h->best_acc) || h->best_acc < -1 || h->best_acc > 1)
        bad = "a best accuracy outside [-1, 1]";
    else if (h->epochs_done > INT32_MAX || h->bad > INT32_MAX)
        bad = "an epoch counter past 2^31";
    else {
        const float *m = dnn_trainer_state(tr);
        for (size_t i = 0; i < n && !bad; i++)
            if (!isfinite(m[i]))
                bad = "a non-finite momentum value";
    }
    if (bad)
        cli_die(EXIT_RUNTIME, "--resume: '%s' holds %s; delete the checkpoint to train afresh",
                path, bad);
}

/* ---- training ---- */

/* The inputs of frames idx[0..n) for net: each frame's context as net stacks it (its own
 * ctx_back and ctx_fwd), from the frame's utterance. */
static void stack_rows(const dnn_t *net, const corpus_t *c, const size_t *seg_of,
                       const size_t *idx, int n, float *x)
{
    int d = dnn_inputs(net);
    for (int r = 0; r < n; r++) {
        size_t i = idx[r];
        size_t u = seg_of[i];
        size_t s0 = c->seg_start[u];
        int len = (int)(c->seg_start[u + 1] - s0);
        dnn_stack(net, c->feats + s0 * 13, len, (int)(i - s0), x + (size_t)r * d);
    }
}

static void fill_batch(const dnn_t *net, const corpus_t *c, const size_t *seg_of,
                       const size_t *idx, int n, float *x, int *y)
{
    stack_rows(net, c, seg_of, idx, n, x);
    for (int r = 0; r < n; r++)
        y[r] = c->cls[idx[r]];
}

/* ---- distillation (--teacher) ---- */

/* The teachers and their minibatch buffers: nothing per corpus frame, their posteriors are
 * computed batch by batch as the student trains. */
typedef struct {
    int n;
    float weight;
    dnn_t *net[DNN_TRAIN_MAX_TEACHERS];
    dnn_work_t *work[DNN_TRAIN_MAX_TEACHERS];
    float *x[DNN_TRAIN_MAX_TEACHERS]; /* batch x the teacher's inputs */
    float *post;                      /* batch x classes: one teacher's posteriors */
    float *q;                         /* batch x classes: the targets */
} teachers_t;

/* What a teacher adds to training's memory (dnn_train_bytes' terms): its weights, and per
 * batch frame its forward scratch, its stacked inputs and the targets' two buffers (shared by
 * the teachers: counted with each, a bound). */
static double teacher_bytes(const dnn_t *t, int batch)
{
    int wide = 0;
    for (int l = 0; l <= t->n_layers; l++)
        wide = t->dims[l] > wide ? t->dims[l] : wide;
    double floats = (double)dnn_param_count(t->n_layers, t->dims) +
                    (double)batch * (2.0 * wide + dnn_inputs(t) + 2.0 * dnn_classes(t));
    return floats * sizeof(float);
}

/* Load the --teacher models before any data is read, and refuse one whose posteriors cannot be
 * the student's targets: other classes (count or names, in order) or other coefficients per
 * frame. Their contexts may differ from the student's and from each other's. */
static void load_teachers(const options *o, teachers_t *tc)
{
    tc->n = o->n_teachers;
    tc->weight = (float)o->teacher_weight;
    if (!tc->n)
        return;
    int K = PHONE_COUNT * PHONE_STATES;
    int dims[DNN_MAX_LAYERS + 1] = {stacked_inputs(o)};
    for (int l = 0; l < o->n_hidden; l++)
        dims[l + 1] = o->hidden[l];
    dims[o->n_hidden + 1] = K;
    double need = dnn_train_bytes(o->n_hidden + 1, dims, o->batch, o->resume);
    for (int k = 0; k < tc->n; k++) {
        const char *path = o->teacher[k];
        char err[4096 + 256];
        dnn_t *t;
        if (dnn_load(path, &t, err, sizeof err))
            cli_die(EXIT_RUNTIME, "--teacher: %s", err);
        tc->net[k] = t;
        if (dnn_classes(t) != K)
            cli_die(EXIT_USAGE, "--teacher %s: other classes (%d, the student has %d); give a "
                    "model of the %d PHONE_STATE classes (one dnn-train wrote)", path,
                    dnn_classes(t), K, K);
        for (int i = 0; i < K; i++) {
            char nm[DNN_MAX_NAME + 1];
            phoneset_class_name(i / PHONE_STATES, i % PHONE_STATES + 1, nm, sizeof nm);
            if (strcmp(t->names[i], nm))
                cli_die(EXIT_USAGE, "--teacher %s: other class names (class %d is '%s', the "
                        "student's '%s'); give a model of the PHONE_STATE classes in the order "
                        "of schemas/phones.md (one dnn-train wrote)", path, i, t->names[i], nm);
        }
        if (t->n_feat != 13)
            cli_die(EXIT_USAGE, "--teacher %s: other coefficients per frame (%d, the student "
                    "reads 13); give a model of 13 PLP coefficients", path, t->n_feat);
        need += teacher_bytes(t, o->batch);
        if (need > DNN_TRAIN_MAX_BYTES)
            cli_die(EXIT_USAGE, "--teacher %s: training with the teachers up to it would "
                    "allocate %.0f MB, at most %.0f MB; give fewer or smaller teachers or a "
                    "smaller --batch than %d", path, need / (1024 * 1024),
                    DNN_TRAIN_MAX_BYTES / (1024 * 1024), o->batch);
        tc->work[k] = dnn_work_new(t, o->batch);
        tc->x[k] = malloc(sizeof(float) * (size_t)o->batch * (size_t)dnn_inputs(t));
        if (!tc->work[k] || !tc->x[k])
            cli_die(EXIT_RUNTIME, "out of memory for the teachers");
    }
    tc->post = malloc(sizeof(float) * (size_t)o->batch * (size_t)K);
    tc->q = malloc(sizeof(float) * (size_t)o->batch * (size_t)K);
    if (!tc->post || !tc->q)
        cli_die(EXIT_RUNTIME, "out of memory for the teachers");
}

static void free_teachers(teachers_t *tc)
{
    for (int k = 0; k < tc->n; k++) {
        dnn_free(tc->net[k]);
        dnn_work_free(tc->work[k]);
        free(tc->x[k]);
    }
    free(tc->post);
    free(tc->q);
}

/* The targets of frames idx[0..n) with labels y: weight x the mean of the teachers' posteriors
 * + (1 - weight) x one-hot(y). Each teacher sees the frame with its own context (its
 * lookahead too), not the student's. */
static void fill_targets(teachers_t *tc, const corpus_t *c, const size_t *seg_of,
                         const size_t *idx, int n, const int *y)
{
    int K = dnn_classes(tc->net[0]);
    size_t nq = (size_t)n * K;
    for (size_t i = 0; i < nq; i++)
        tc->q[i] = 0;
    for (int k = 0; k < tc->n; k++) {
        stack_rows(tc->net[k], c, seg_of, idx, n, tc->x[k]);
        dnn_forward(tc->net[k], tc->work[k], tc->x[k], n, tc->post);
        for (size_t i = 0; i < nq; i++)
            tc->q[i] += tc->post[i];
    }
    float w = tc->weight / (float)tc->n, hard = 1.0f - tc->weight;
    for (int r = 0; r < n; r++)
        for (int i = 0; i < K; i++)
            tc->q[(size_t)r * K + i] = w * tc->q[(size_t)r * K + i] + (i == y[r] ? hard : 0.0f);
}

/* Frame accuracy over idx: states, and phones (states merged). */
static void evaluate(const dnn_t *net, dnn_work_t *w, const corpus_t *c, const size_t *seg_of,
                     const size_t *idx, size_t n, int batch, float *x, int *y, float *post,
                     double *state_acc, double *phone_acc)
{
    size_t hit = 0, phit = 0;
    int K = dnn_classes(net);
    for (size_t b = 0; b < n; b += (size_t)batch) {
        int m = (int)(n - b < (size_t)batch ? n - b : (size_t)batch);
        fill_batch(net, c, seg_of, idx + b, m, x, y);
        dnn_forward(net, w, x, m, post);
        for (int r = 0; r < m; r++) {
            const float *p = post + (size_t)r * K;
            int best = 0;
            for (int i = 1; i < K; i++)
                best = p[i] > p[best] ? i : best;
            /* Phone decision: the phone with the largest summed state posterior. */
            int bp = 0;
            double bs = -1;
            for (int ph = 0; ph < K / 3; ph++) {
                double s = p[3 * ph] + p[3 * ph + 1] + p[3 * ph + 2];
                if (s > bs)
                    bs = s, bp = ph;
            }
            hit += best == y[r];
            phit += bp == y[r] / 3;
        }
    }
    *state_acc = n ? (double)hit / n : 0;
    *phone_acc = n ? (double)phit / n : 0;
}

/* The network and its best-sweep copy, classes named PHONE_STATE (lib/phone), random
 * weights for the seed. */
static void new_networks(const options *o, dnn_t **net, dnn_t **best)
{
    int back = o->two_sided ? 5 : o->causal_back, fwd = o->two_sided ? 5 : 0;
    int dims[DNN_MAX_LAYERS + 1];
    dims[0] = stacked_inputs(o);
    for (int i = 0; i < o->n_hidden; i++)
        dims[i + 1] = o->hidden[i];
    dims[o->n_hidden + 1] = PHONE_COUNT * PHONE_STATES;
    int L = o->n_hidden + 1;
    if (!(*net = dnn_create(L, dims, o->activation, 13, back, fwd, NULL, 0)) ||
        !(*best = dnn_create(L, dims, o->activation, 13, back, fwd, NULL, 0)))
        cli_die(EXIT_RUNTIME, "cannot create the network (out of memory?)");
    for (int ph = 0; ph < PHONE_COUNT; ph++)
        for (int s = 1; s <= PHONE_STATES; s++) {
            char nm[DNN_MAX_NAME + 1];
            phoneset_class_name(ph, s, nm, sizeof nm);
            dnn_set_name(*net, ph * PHONE_STATES + s - 1, nm);
            dnn_set_name(*best, ph * PHONE_STATES + s - 1, nm);
        }
    dnn_init_random(*net, (uint64_t)o->seed);
}

/* The validation split, by utterance: the labelled frames of each side, and every frame's
 * utterance. */
typedef struct {
    size_t *seg_of, *tr_idx, *va_idx;
    size_t n_tr, n_va, seg_va;
} split_t;

static split_t split_validation(const options *o, const corpus_t *c)
{
    split_t sp = {0};
    rng_t rng;
    rng_seed(&rng, (uint64_t)o->seed ^ 0x5eedULL);
    sp.seg_of = malloc(sizeof(size_t) * (c->n ? c->n : 1));
    sp.tr_idx = malloc(sizeof(size_t) * (c->n ? c->n : 1));
    sp.va_idx = malloc(sizeof(size_t) * (c->n ? c->n : 1));
    if (!sp.seg_of || !sp.tr_idx || !sp.va_idx)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (size_t u = 0; u < c->n_seg; u++) {
        int val = c->n_seg > 1 && rng_uniform(&rng) < o->val_frac;
        if (o->val_frac > 0 && c->n_seg > 1 && u == c->n_seg - 1 && sp.seg_va == 0)
            val = 1; /* at least one validation utterance */
        sp.seg_va += val;
        for (size_t i = c->seg_start[u]; i < c->seg_start[u + 1]; i++) {
            sp.seg_of[i] = u;
            if (c->cls[i] < 0)
                continue;
            if (val)
                sp.va_idx[sp.n_va++] = i;
            else
                sp.tr_idx[sp.n_tr++] = i;
        }
    }
    if (sp.n_tr == 0) {
        /* freed first: the arrays live only in this frame, so LeakSanitizer would report
         * them at the exit (or not, depending on what the stack still holds) */
        free(sp.seg_of);
        free(sp.tr_idx);
        free(sp.va_idx);
        cli_die(EXIT_RUNTIME,
                "no labelled PLP frames to train on (%zu frames, none inside a LABEL span)",
                c->n);
    }
    return sp;
}

/* Input normalisation from the training frames (per coefficient, for every context slot), or
 * with --init the model's own (its first layer was trained on inputs scaled that way) and its
 * weights. */
static void start_weights(const options *o, dnn_t *net, const corpus_t *c, const split_t *sp)
{
    double mean[13] = {0}, var[13] = {0};
    for (size_t k = 0; k < sp->n_tr; k++)
        for (int j = 0; j < 13; j++)
            mean[j] += c->feats[sp->tr_idx[k] * 13 + j];
    for (int j = 0; j < 13; j++)
        mean[j] /= (double)sp->n_tr;
    for (size_t k = 0; k < sp->n_tr; k++)
        for (int j = 0; j < 13; j++) {
            double d = c->feats[sp->tr_idx[k] * 13 + j] - mean[j];
            var[j] += d * d;
        }
    for (int i = 0; i < net->dims[0]; i++) {
        int j = i % 13;
        net->in_mean[i] = (float)mean[j];
        net->in_istd[i] = (float)(1.0 / sqrt(var[j] / (double)sp->n_tr + 1e-6));
    }
    if (o->init) {
        char err[512];
        dnn_t *init;
        if (dnn_load(o->init, &init, err, sizeof err))
            cli_die(EXIT_RUNTIME, "--init: %s", err);
        check_same_shape(net, init, o->init);
        dnn_copy_weights(net, init);
        dnn_free(init);
    }
}

/* Minibatch buffers and the trainer. */
typedef struct {
    dnn_trainer_t *tr;
    dnn_work_t *work;
    float *x, *post;
    int *y;
    teachers_t tc;
} batch_t;

/* One sweep over per_epoch training frames in a fresh shuffle from (seed, sweep) alone, so
 * resuming repeats it. Returns the frames done; *loss_sum and *hits accumulate. */
static size_t sweep(const options *o, dnn_t *net, batch_t *bt, const corpus_t *c, split_t *sp,
                    int e, size_t per_epoch, double lr, double *loss_sum, size_t *hits)
{
    rng_t sr;
    rng_seed(&sr, (uint64_t)o->seed * 1000003ULL + (uint64_t)e);
    for (size_t i = sp->n_tr - 1; i > 0; i--) {
        size_t j = (size_t)(rng_u64(&sr) % (i + 1));
        size_t t = sp->tr_idx[i];
        sp->tr_idx[i] = sp->tr_idx[j];
        sp->tr_idx[j] = t;
    }
    int tty = isatty(2);
    double t0 = avf_wall_s(), last = 0;
    size_t done = 0;
    for (size_t b = 0; b < per_epoch; b += (size_t)o->batch) {
        int m = (int)(per_epoch - b < (size_t)o->batch ? per_epoch - b : (size_t)o->batch);
        fill_batch(net, c, sp->seg_of, sp->tr_idx + b, m, bt->x, bt->y);
        double loss;
        int correct, rc;
        if (bt->tc.n) {
            fill_targets(&bt->tc, c, sp->seg_of, sp->tr_idx + b, m, bt->y);
            rc = dnn_train_step_soft(net, bt->tr, bt->x, bt->tc.q, bt->y, m, (float)lr,
                                     (float)o->momentum, (float)o->l2, &loss, &correct);
        } else {
            rc = dnn_train_step(net, bt->tr, bt->x, bt->y, m, (float)lr, (float)o->momentum,
                                (float)o->l2, &loss, &correct);
        }
        /* labels were checked on reading and teachers' posteriors are distributions */
        if (rc)
            cli_die(EXIT_RUNTIME, "training step failed (error %d): a bug", rc);
        if (!isfinite(loss))
            cli_die(EXIT_RUNTIME, "training diverged (loss %g): try a smaller --lr than %g", loss,
                    lr);
        *loss_sum += loss * m;
        *hits += (size_t)correct;
        done += (size_t)m;
        double t = avf_wall_s() - t0;
        if (tty && t - last > 0.5) {
            last = t;
            double rate = done / t;
            progress_bar(e + 1, o->epochs, done, per_epoch, rate, (per_epoch - done) / rate);
        }
    }
    return done;
}

static void report_start(const options *o, const dnn_t *net, const corpus_t *c,
                         const split_t *sp)
{
    fprintf(stderr,
            "dnn-train: %zu utterances, %zu frames (%zu labelled for training, %zu validation "
            "in %zu utterances); network %d",
            c->n_seg, c->n, sp->n_tr, sp->n_va, sp->seg_va, net->dims[0]);
    for (int l = 1; l <= net->n_layers; l++)
        fprintf(stderr, "-%d", net->dims[l]);
    fprintf(stderr, ", %s context (%d previous frames)%s%s%s",
            o->two_sided ? "two-sided" : "causal", net->ctx_back,
            o->resume ? ", resumed" : "", o->init ? ", from " : "", o->init ? o->init : "");
    if (o->n_teachers)
        fprintf(stderr, ", distilled from %d teacher%s (weight %g)", o->n_teachers,
                o->n_teachers > 1 ? "s" : "", o->teacher_weight);
    fputc('\n', stderr);
}

int main(int argc, char **argv)
{
    cli_init("dnn-train");
    options o = parse_cmdline(argc, argv);
    check_output_writable(o.output);
    double t_start = avf_wall_s();
    teachers_t tc = {0};
    load_teachers(&o, &tc);

    corpus_t c = {0};
    read_all(&c, &o);
    if (c.n_seg == 0)
        cli_die(EXIT_RUNTIME, "no PLP frames in the input (pipe speech through plp-extract)");
    dnn_t *net, *best;
    new_networks(&o, &net, &best);
    split_t sp = split_validation(&o, &c);
    start_weights(&o, net, &c, &sp);
    dnn_copy_weights(best, net);

    int L = net->n_layers;
    batch_t bt = {dnn_trainer_new(net, o.batch), dnn_work_new(net, o.batch),
                  malloc(sizeof(float) * (size_t)o.batch * net->dims[0]),
                  malloc(sizeof(float) * (size_t)o.batch * net->dims[L]),
                  malloc(sizeof(int) * (size_t)o.batch), tc};
    if (!bt.tr || !bt.work || !bt.x || !bt.y || !bt.post)
        cli_die(EXIT_RUNTIME, "out of memory for the trainer");

    ckpt_head_t h = {CKPT_MAGIC, 0, 0, o.lr, -1, dnn_trainer_state_size(bt.tr)};
    if (o.resume)
        load_checkpoint(&o, net, best, bt.tr, &h);
    report_start(&o, net, &c, &sp);

    size_t per_epoch = o.epoch_frames && (size_t)o.epoch_frames < sp.n_tr
                           ? (size_t)o.epoch_frames : sp.n_tr;
    double train_time = 0;
    size_t train_frames = 0;
    for (int e = (int)h.epochs_done; e < o.epochs && (int)h.bad < o.patience; e++) {
        double t0 = avf_wall_s(), loss_sum = 0;
        size_t hits = 0;
        size_t done = sweep(&o, net, &bt, &c, &sp, e, per_epoch, h.lr, &loss_sum, &hits);
        double dt = avf_wall_s() - t0;
        train_time += dt;
        train_frames += done;
        double sacc = 0, pacc = 0;
        if (sp.n_va)
            evaluate(net, bt.work, &c, sp.seg_of, sp.va_idx, sp.n_va, o.batch, bt.x, bt.y,
                     bt.post, &sacc, &pacc);
        else
            sacc = (double)hits / done;
        int better = sacc > h.best_acc;
        if (better) {
            h.best_acc = sacc;
            h.bad = 0;
            dnn_copy_weights(best, net);
        } else {
            h.bad++;
            h.lr *= 0.5;
        }
        h.lr *= o.lr_decay;
        h.epochs_done = (uint32_t)(e + 1);
        if (isatty(2))
            fputc('\r', stderr);
        fprintf(stderr,
                "dnn-train: sweep %d/%d loss %.3f train state acc %.1f%%; validation state "
                "%.1f%% phone %.1f%%%s; %.0f frames/s, %.0f s\n",
                e + 1, o.epochs, loss_sum / done, 100.0 * hits / done, 100 * sacc, 100 * pacc,
                better ? " (best)" : "", done / dt, dt);
        if (o.checkpoint)
            save_checkpoint(&o, net, best, bt.tr, &h);
    }
    char err[512];
    if (dnn_save(best, o.output, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    fprintf(stderr,
            "dnn-train: wrote %s (validation state accuracy %.1f%%); training %.0f frames/s, "
            "%.0f s in all\n",
            o.output, 100 * h.best_acc, train_time > 0 ? train_frames / train_time : 0,
            avf_wall_s() - t_start);
    free(bt.x);
    free(bt.y);
    free(bt.post);
    free(sp.seg_of);
    free(sp.tr_idx);
    free(sp.va_idx);
    dnn_work_free(bt.work);
    dnn_trainer_free(bt.tr);
    free_teachers(&bt.tc);
    free(o.teacher_list);
    dnn_free(net);
    dnn_free(best);
    free(c.feats);
    free(c.cls);
    free(c.seg_start);
    free(c.t_us);
    free(c.labels);
    free(o.files);
    return EXIT_OK;
}
