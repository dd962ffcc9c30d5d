/* dnn-pspp: PLP frames -> PSPP frames through the DNN acoustic model (paper Sec. 4.1, 5.2). */
#include <cblas.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "dnn/dnn.h"
#include "dnn/silence.h"
#include "phone/phone.h"
#include "frame_schema.h"
#include "util/clock.h"

typedef struct {
    const char *model;
    const char *ensemble;
    const char *ensemble_silence;
    int classes;
    int stats;
    const char *random_net;
    int silence_score, silence_head;
    const char *silence_weights, *silence_trace, *silence_head_weights;
    double smooth;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--model", "FILE", CLI_STR, model, 0, 0,
        "acoustic model (default data/acoustic.model in the current\n"
        "directory, else ../data/acoustic.model beside this program)"),
    OPT("--ensemble", "LIST", CLI_STR, ensemble, 0, 0,
        "more acoustic models, comma separated: the posteriors written are\n"
        "the mean of --model's and theirs (the same classes, coefficients\n"
        "and lookahead; a causal model may have any past; issue 16, session\n"
        "17; at most 7 more)"),
    OPT("--ensemble-silence", "WHICH", CLI_STR, ensemble_silence, 0, 0,
        "with --ensemble, where the silence element comes from: 'mean' (the\n"
        "default: the summed sil posterior of the mean) or 'first' (--model's\n"
        "own, and --silence-score/--silence-head read its posterior alone):\n"
        "the phones are the ensemble's, speech/silence exactly --model's"),
    OPT("--classes", NULL, CLI_FLAG, classes, 0, 0,
        "print the model's class names in output order, one per line\n"
        "(PHONE_STATE, e.g. aa_1, sil_2), and exit"),
    OPT("--stats", NULL, CLI_FLAG, stats, 0, 0,
        "at the end, print frames and forward-pass ms per frame on stderr"),
    OPT("--random-net", "LIST", CLI_STR, random_net, 0, 0,
        "benchmark aid: instead of a model, a causal network of random\n"
        "weights with these widths after the 143 inputs, the last being the\n"
        "classes (e.g. 2048x7,9304: the paper's size); 'x' repeats a width"),
    OPT("--posterior-smooth", "X", CLI_DOUBLE, smooth, 0, 0.9,
        "the posteriors written are a causal exponential average, a_t = X\n"
        "a_{t-1} + (1 - X) p_t, restarted at END (0 = off, the default; the\n"
        "silence element stays the plain or scored one; issue 16, chosen on\n"
        "the dev set: 0.25)"),
    OPT("--silence-score", NULL, CLI_FLAG, silence_score, 0, 0,
        "PSPP silence = a calibrated score instead of the summed sil\n"
        "posterior: the posterior with the window's energy above a causal\n"
        "noise floor, its level within the stream's range (now and the\n"
        "highest over the last 0.2 s), its periodicity and an onset gate\n"
        "(silence until the first onset), causal (lib/dnn/silence.h); reads\n"
        "the AUDIO frames (plp-extract --keep-audio) and consumes them"),
    OPT("--silence-weights", "LIST", CLI_STR, silence_weights, 0, 0,
        "tuning aid: bias,w_post,w_snr,w_per,rise_db,hold of the score, and\n"
        "optionally w_level,w_gate,gate_db,gate_frames and then\n"
        "w_recent,recent_frames (six numbers: no level, no onset gate; ten:\n"
        "no recent level; default the fitted ones of lib/dnn/silence.c)"),
    OPT("--silence-trace", "FILE", CLI_STR, silence_trace, 0, 0,
        "tuning aid: per PSPP frame a line 't_us posterior snr_db\n"
        "periodicity energy_db floor_db score level pre_onset recent' into\n"
        "FILE (with --silence-head, then the head's 30 features)"),
    OPT("--silence-head", NULL, CLI_FLAG, silence_head, 0, 0,
        "--silence-score with the silence head instead of the hand-shaped\n"
        "score: a small network (one tanh layer) over causal cues of this\n"
        "and the previous windows (the posterior, its recent max and mean,\n"
        "the level and its recent max/mean/min, periodicity, onset gate,\n"
        "...; 30 cues, the default head reads the first 18), trained on\n"
        "speech/non-speech of cathy's training split in noise\n"
        "(lib/dnn/silence.h, scripts/acoustic-silence-head; issue 16)"),
    OPT("--silence-head-weights", "LIST", CLI_STR, silence_head_weights, 0, 0,
        "tuning aid: the head's weights (lib/dnn/silence.h): 31 numbers, a\n"
        "logistic regression (bias and 30 weights), or H x 32 + 1 for H\n"
        "hidden units; 'v1:' then 19 or H x 20 + 1 numbers: session 9's\n"
        "layout of 18 features; 'v2:' then 25 or H x 26 + 1: session 10's\n"
        "of 24 (default the fitted ones of lib/dnn/silence.c)"),
};
static const cli_cmd_t cmdline = {
    "dnn-pspp: turn PLP frames into phone-state posteriors (PSPP, paper Sec. 4.1 and 5.2).\n"
    "Usage: dnn-pspp [options]\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Reads frames on stdin, writes frames on stdout: one PSPP frame per PLP frame, with the\n"
    "PLP frame's t_us, written and flushed as soon as its context is complete. A causal\n"
    "model has no lookahead (current + 10 previous frames; N with dnn-train --context\n"
    "causal-N): each PSPP follows its PLP frame at once. A two-sided model (+-5 frames)\n"
    "needs 5 frames (50 ms) of lookahead: its PSPP frames come 5 PLP frames late, and at\n"
    "END the last 5 are completed by repeating the last frame. At a stream's start the\n"
    "first frame stands in for the missing history.\n"
    "PSPP silence = summed posterior of the sil states (audio confidence c^a: speech when\n"
    "silence < 0.4). PLP frames are consumed (they must be normalised, as plp-extract writes\n"
    "them by default); every other frame passes through unchanged, in order. END restarts\n"
    "the context.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (dnn-pspp reads frames on stdin)", argv[pos[0]]);
    return o;
}

static dnn_sil_config_t silence_config(const char *list)
{
    dnn_sil_config_t c = dnn_sil_default_config();
    char err[512];
    if (list && dnn_sil_config_parse(list, strlen(list), &c, err, sizeof err))
        cli_usage_error("--silence-weights %s", err);
    return c;
}

static dnn_t *random_net(const char *spec)
{
    int dims[DNN_MAX_LAYERS + 1] = {143};
    int L = 0;
    const char *p = spec;
    while (*p) {
        char *end;
        long w = strtol(p, &end, 10), rep = 1;
        if (end == p || w < 1 || w > DNN_MAX_DIM)
            cli_usage_error("--random-net wants widths like 2048x7,9304, got '%s'", spec);
        if (*end == 'x') {
            p = end + 1;
            rep = strtol(p, &end, 10);
            if (end == p || rep < 1)
                cli_usage_error("--random-net wants widths like 2048x7,9304, got '%s'", spec);
        }
        if (*end && *end != ',')
            cli_usage_error("--random-net wants widths like 2048x7,9304, got '%s'", spec);
        for (long r = 0; r < rep; r++) {
            if (L == DNN_MAX_LAYERS)
                cli_usage_error("--random-net: at most %d layers", DNN_MAX_LAYERS);
            dims[++L] = (int)w;
        }
        p = *end ? end + 1 : end;
    }
    if (L < 1 || dims[L] < 2)
        cli_usage_error("--random-net needs at least the class count (>= 2), got '%s'", spec);
    if (dnn_param_count(L, dims) > DNN_MAX_PARAMS)
        cli_usage_error("--random-net '%s' has %ld weights, at most %ld: give smaller widths",
                        spec, dnn_param_count(L, dims), DNN_MAX_PARAMS);
    dnn_t *net = dnn_create(L, dims, DNN_RELU, 13, 10, 0, NULL, 0);
    if (!net)
        cli_die(EXIT_RUNTIME, "cannot allocate the --random-net network '%s'", spec);
    dnn_init_random(net, 1);
    return net;
}

#define MAX_MEMBERS 8 /* --model and at most 7 --ensemble models */

/* One network of the ensemble: its weights, forward buffers, context stacker and the stacked
 * input of the frame being emitted. */
typedef struct {
    dnn_t *net;
    dnn_work_t *work;
    dnn_ctx_t *ctx;
    float *x;
} member_t;

typedef struct {
    /* member 0 is --model, 1.. the --ensemble models; their posteriors are averaged into
     * post */
    member_t mem[MAX_MEMBERS];
    int n_members;
    dnn_t *net;  /* mem[0].net: the classes, the PLP layout and the lookahead of every member */
    float *post, *m_post;
    /* --ensemble-silence first: member 0's own posterior, which the silence element and the
     * silence score's posterior cues read instead of the mean */
    float *post0;
    int *sil;      /* class indices of the silence states */
    int n_sil;
    int64_t *t_ring; /* t_us of the frames waiting for their lookahead */
    long pushed, emitted;
    double fwd_s;
    long n_fwd;
    dnn_sil_t *score; /* --silence-score, else NULL */
    FILE *trace;      /* --silence-trace, else NULL */
    int head;         /* --silence-head: the trace has the head's features too */
    double smooth;    /* --posterior-smooth */
    float *avg;       /* its running average of the posteriors */
} pspp_t;

static void emit(frame_writer_t *w, pspp_t *s)
{
    double t0 = avf_wall_s();
    dnn_forward(s->net, s->mem[0].work, s->mem[0].x, 1, s->post);
    int K = dnn_classes(s->net);
    if (s->post0)
        memcpy(s->post0, s->post, sizeof(float) * (size_t)K);
    if (s->n_members > 1) {
        /* an ensemble (issue 16): the arithmetic mean of the members' posteriors, which still
         * sums to 1 */
        for (int m = 1; m < s->n_members; m++) {
            dnn_forward(s->mem[m].net, s->mem[m].work, s->mem[m].x, 1, s->m_post);
            for (int i = 0; i < K; i++)
                s->post[i] += s->m_post[i];
        }
        for (int i = 0; i < K; i++)
            s->post[i] /= (float)s->n_members;
    }
    s->fwd_s += avf_wall_s() - t0;
    s->n_fwd++;
    /* The posterior speech/silence is read from: the mean, or --model's own. */
    const float *sp = s->post0 ? s->post0 : s->post;
    float sil = 0;
    for (int i = 0; i < s->n_sil; i++)
        sil += sp[s->sil[i]];
    int span = s->net->ctx_fwd + 1;
    int64_t t_us = s->t_ring[s->emitted % span];
    if (s->score) {
        double score;
        dnn_sil_cues_t c;
        char e[256];
        /* The posterior's shape for the head's f19, f20: the largest non-silence class and
         * the normalised entropy. */
        double top = 0, ent = 0;
        for (int i = 0, j = 0; i < K; i++) {
            double v = sp[i];
            if (v > 0)
                ent -= v * log(v);
            while (j < s->n_sil && s->sil[j] < i)
                j++;
            if ((j == s->n_sil || s->sil[j] != i) && v > top)
                top = v;
        }
        dnn_sil_set_post_stats(s->score, top, K > 1 ? ent / log(K) : 0);
        if (dnn_sil_next(s->score, sil, &score, &c, e, sizeof e))
            cli_die(EXIT_RUNTIME, "PLP frame at t_us=%lld: %s: --silence-score reads the AUDIO "
                    "frames too (plp-extract --keep-audio)", (long long)t_us, e);
        if (s->trace) {
            fprintf(s->trace, "%lld %.5f %.3f %.4f %.3f %.3f %.5f %.4f %d %.4f",
                    (long long)t_us, c.post, c.snr_db, c.periodicity, c.energy_db, c.floor_db,
                    c.score, c.level, c.pre_onset, c.recent);
            for (int i = 1; s->head && i <= DNN_SIL_HEAD_FEATS; i++)
                fprintf(s->trace, " %.6g", c.head[i]);
            fputc('\n', s->trace);
        }
        sil = (float)score;
    }
    /* --posterior-smooth (paper Sec. 4.1's causal constraint: only this and earlier frames): a
     * one-pole average of the posteriors, from the stream's first frame. */
    const float *post = s->post;
    if (s->smooth > 0) {
        float a = (float)s->smooth;
        for (int i = 0; i < K; i++)
            s->avg[i] = s->emitted ? a * s->avg[i] + (1 - a) * s->post[i] : s->post[i];
        post = s->avg;
    }
    frame_pspp_t out = {sil, (uint32_t)dnn_classes(s->net), (float *)post};
    char err[256] = "";
    int rc = frame_pspp_write(w, t_us, &out, err, sizeof err);
    s->emitted++;
    if (rc == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "internal: cannot encode PSPP frame: %s", err);
    cli_check_write(w, rc, "PSPP frame");
}

static frame_plp_t g_plp;
static frame_audio_t g_audio;
static pspp_t g_s;

static void consume_plp(frame_writer_t *w, pspp_t *s, const frame_t *f)
{
    char err[256];
    if (frame_plp_decode(f, &g_plp, err, sizeof err))
        cli_die(EXIT_RUNTIME, "PLP frame at t_us=%lld: %s", (long long)f->t_us, err);
    if ((int)g_plp.n_coeffs != s->net->n_feat)
        cli_die(EXIT_RUNTIME, "PLP frame at t_us=%lld has %u coefficients, the model wants %d",
                (long long)f->t_us, g_plp.n_coeffs, s->net->n_feat);
    if (!g_plp.normalised)
        cli_die(EXIT_RUNTIME,
                "PLP frame at t_us=%lld is not normalised (plp-extract --no-norm?); the model "
                "was trained on normalised PLP: drop --no-norm",
                (long long)f->t_us);
    for (int j = 0; j < s->net->n_feat; j++)
        if (!isfinite(g_plp.coeffs[j]))
            cli_die(EXIT_RUNTIME,
                    "PLP frame at t_us=%lld: coefficient c%d is %s (plp-extract never writes "
                    "one: a corrupt stream?)",
                    (long long)f->t_us, j, isnan(g_plp.coeffs[j]) ? "NaN" : "infinite");
    s->t_ring[s->pushed % (s->net->ctx_fwd + 1)] = f->t_us;
    s->pushed++;
    /* every member has the same lookahead, so all are ready on the same frame */
    int ready = 0;
    for (int m = 0; m < s->n_members; m++)
        ready = dnn_ctx_push(s->mem[m].ctx, g_plp.coeffs, s->mem[m].x);
    if (ready)
        emit(w, s);
    frame_plp_release(&g_plp);
}

/* --silence-score: the samples of an AUDIO frame (16 kHz, finite) into the scorer. */
static void consume_audio(pspp_t *s, const frame_t *f)
{
    char err[256];
    if (frame_audio_decode(f, &g_audio, err, sizeof err))
        cli_die(EXIT_RUNTIME, "AUDIO frame at t_us=%lld: %s", (long long)f->t_us, err);
    if (g_audio.sample_rate != 16000)
        cli_die(EXIT_RUNTIME, "AUDIO frame at t_us=%lld has sample rate %u Hz, want 16000 (as "
                "plp-extract: resample with wav2frames)", (long long)f->t_us,
                g_audio.sample_rate);
    for (uint32_t i = 0; i < g_audio.n_samples; i++)
        if (!isfinite(g_audio.samples[i]))
            cli_die(EXIT_RUNTIME, "AUDIO frame at t_us=%lld: sample %u of %u is NaN or infinite "
                    "(fix the source)", (long long)f->t_us, i, g_audio.n_samples);
    if (dnn_sil_push_audio(s->score, g_audio.samples, g_audio.n_samples))
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_audio_release(&g_audio);
}

/* --silence-head-weights: DNN_SIL_HEAD_WEIGHTS(H) numbers into w (at most max), H into
 * *hidden, the layout (0, 'v1:' 1, 'v2:' 2) into *v1. */
static void head_weights(const char *list, double *w, int max, int *hidden, int *v1)
{
    char err[512];
    if (dnn_sil_head_parse(list, strlen(list), w, max, hidden, v1, err, sizeof err))
        cli_usage_error("--silence-head-weights %s", err);
}

/* The next input waiting for its lookahead at a stream's end, for every member at once. */
static int flush_members(pspp_t *s)
{
    int more = 0;
    for (int m = 0; m < s->n_members; m++)
        more = dnn_ctx_flush(s->mem[m].ctx, s->mem[m].x);
    return more;
}

/* A member's buffers for one frame at a time. */
static void open_member(member_t *m, dnn_t *net)
{
    m->net = net;
    m->work = dnn_work_new(net, 1);
    m->ctx = dnn_ctx_new(net);
    m->x = malloc(sizeof(float) * (size_t)dnn_inputs(net));
    if (!m->work || !m->ctx || !m->x)
        cli_die(EXIT_RUNTIME, "out of memory");
}

static void close_member(member_t *m)
{
    dnn_work_free(m->work);
    dnn_ctx_free(m->ctx);
    free(m->x);
    dnn_free(m->net);
}

/* --ensemble LIST: load each model and check that it can be averaged with --model's: the same
 * classes in the same order, the same coefficients per frame and the same lookahead. */
static void open_members(pspp_t *s, const char *list)
{
    open_member(&s->mem[0], s->net);
    s->n_members = 1;
    if (!list)
        return;
    char *copy = strdup(list);
    if (!copy)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (char *save = NULL, *path = strtok_r(copy, ",", &save); path;
         path = strtok_r(NULL, ",", &save)) {
        if (s->n_members == MAX_MEMBERS)
            cli_usage_error("--ensemble: at most %d models besides --model, got more in '%.80s'",
                            MAX_MEMBERS - 1, list);
        char err[PATH_MAX + 256];
        dnn_t *net;
        if (dnn_load(path, &net, err, sizeof err))
            cli_die(EXIT_RUNTIME, "--ensemble: %s", err);
        int K = dnn_classes(s->net), same = dnn_classes(net) == K;
        for (int i = 0; same && i < K; i++)
            same = !strcmp(net->names[i], s->net->names[i]);
        if (!same)
            cli_die(EXIT_RUNTIME, "--ensemble: '%s' has other classes than the --model (%d, "
                    "want the same %d in the same order)", path, dnn_classes(net), K);
        if (net->n_feat != s->net->n_feat || net->ctx_fwd != s->net->ctx_fwd)
            cli_die(EXIT_RUNTIME, "--ensemble: '%s' reads %d coefficients with %d frames of "
                    "lookahead, the --model %d with %d: give models of one kind (causal with "
                    "causal)", path, net->n_feat, net->ctx_fwd, s->net->n_feat,
                    s->net->ctx_fwd);
        open_member(&s->mem[s->n_members++], net);
    }
    free(copy);
    if (s->n_members == 1)
        cli_usage_error("--ensemble wants model files, comma separated, got '%s'", list);
    if (!(s->m_post = malloc(sizeof(float) * (size_t)dnn_classes(s->net))))
        cli_die(EXIT_RUNTIME, "out of memory");
}

static void open_score(pspp_t *s, const options *o)
{
    if (o->silence_head_weights && !o->silence_head)
        cli_usage_error("--silence-head-weights goes with --silence-head");
    if (!o->silence_score && !o->silence_head) {
        if (o->silence_weights || o->silence_trace)
            cli_usage_error("--silence-weights and --silence-trace go with --silence-score");
        return;
    }
    dnn_sil_config_t cfg = silence_config(o->silence_weights);
    char err[256];
    if (!(s->score = dnn_sil_new(&cfg, err, sizeof err)))
        cli_usage_error("--silence-weights: %s", err);
    if (o->silence_head) {
        static double w[DNN_SIL_HEAD_WEIGHTS(DNN_SIL_HEAD_MAX_HIDDEN)];
        int hidden = 0, v1 = 0;
        if (o->silence_head_weights)
            head_weights(o->silence_head_weights, w, (int)(sizeof w / sizeof *w), &hidden, &v1);
        if ((v1 == 1 ? dnn_sil_set_head_v1 : v1 == 2 ? dnn_sil_set_head_v2 : dnn_sil_set_head)(
                s->score, o->silence_head_weights ? w : NULL, hidden, err, sizeof err))
            cli_usage_error("--silence-head-weights: %s", err);
        s->head = 1;
    }
    if (o->silence_trace && !(s->trace = fopen(o->silence_trace, "w")))
        cli_die(EXIT_RUNTIME, "cannot write --silence-trace '%s': %s", o->silence_trace,
                strerror(errno));
}

int main(int argc, char **argv)
{
    cli_init("dnn-pspp");
    options o = parse_cmdline(argc, argv);
    if (o.ensemble_silence && strcmp(o.ensemble_silence, "mean") &&
        strcmp(o.ensemble_silence, "first"))
        cli_usage_error("--ensemble-silence wants 'mean' or 'first', got '%.40s'",
                        o.ensemble_silence);
    if (o.ensemble_silence && !o.ensemble)
        cli_usage_error("--ensemble-silence goes with --ensemble (one model has one silence)");
    if (o.random_net) {
        g_s.net = random_net(o.random_net);
    } else {
        char err[PATH_MAX + 256];
        const char *path = o.model ? o.model : cli_root_path("data/acoustic.model");
        if (dnn_load(path, &g_s.net, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s%s", err,
                    o.model ? "" : " (train one with scripts/train-acoustic or give --model)");
    }
    int K = dnn_classes(g_s.net);
    if (o.classes) {
        for (int i = 0; i < K; i++)
            printf("%s\n", g_s.net->names[i]);
        dnn_free(g_s.net);
        return EXIT_OK;
    }
    g_s.post = malloc(sizeof(float) * (size_t)K);
    g_s.sil = malloc(sizeof(int) * (size_t)K);
    g_s.t_ring = malloc(sizeof(int64_t) * (size_t)(g_s.net->ctx_fwd + 1));
    g_s.smooth = o.smooth;
    g_s.avg = malloc(sizeof(float) * (size_t)K);
    if (!g_s.post || !g_s.sil || !g_s.t_ring || !g_s.avg)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (int i = 0; i < K; i++) {
        int ph, st;
        if (!phoneset_parse_class(g_s.net->names[i], &ph, &st) && ph == PHONE_SIL)
            g_s.sil[g_s.n_sil++] = i;
    }
    if (o.ensemble && o.random_net)
        cli_usage_error("--ensemble goes with a model file, not --random-net");
    open_members(&g_s, o.ensemble);
    if (o.ensemble_silence && !strcmp(o.ensemble_silence, "first") &&
        !(g_s.post0 = malloc(sizeof(float) * (size_t)K)))
        cli_die(EXIT_RUNTIME, "out of memory");
    open_score(&g_s, &o);

    frame_reader_t *r = cli_reader_open(0, "stdin");
    frame_writer_t *w = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    while (cli_read(r, &f)) {
        if (f.type == FRAME_PLP) {
            consume_plp(w, &g_s, &f);
        } else if (f.type == FRAME_AUDIO && g_s.score) {
            consume_audio(&g_s, &f);
        } else {
            if (f.type == FRAME_END) {
                /* The lookahead of the stream's last frames: repeat the last frame. */
                while (flush_members(&g_s))
                    emit(w, &g_s);
                for (int m = 0; m < g_s.n_members; m++)
                    dnn_ctx_reset(g_s.mem[m].ctx);
                if (g_s.score)
                    dnn_sil_reset(g_s.score);
                g_s.pushed = g_s.emitted = 0;
            }
            cli_check_write(w, frame_write_frame(w, &f), "frame");
        }
        cli_flush(w);
    }
    while (flush_members(&g_s))
        emit(w, &g_s);
    cli_close_writer(w);
    if (o.stats)
        fprintf(stderr, "dnn-pspp: %ld frames, %.4f ms per frame (forward pass, network %d",
                g_s.n_fwd, g_s.n_fwd ? 1e3 * g_s.fwd_s / g_s.n_fwd : 0.0, g_s.net->dims[0]);
    if (o.stats) {
        for (int l = 1; l <= g_s.net->n_layers; l++)
            fprintf(stderr, "-%d", g_s.net->dims[l]);
        fprintf(stderr, ")%s\n", g_s.n_members > 1 ? ", all members of the ensemble" : "");
    }
    frame_free(&f);
    cli_reader_close(r);
    free(g_s.post);
    free(g_s.post0);
    free(g_s.avg);
    free(g_s.sil);
    free(g_s.t_ring);
    dnn_sil_free(g_s.score);
    if (g_s.trace && fclose(g_s.trace))
        cli_die(EXIT_RUNTIME, "cannot write --silence-trace '%s': %s", o.silence_trace,
                strerror(errno));
    for (int m = 0; m < g_s.n_members; m++)
        close_member(&g_s.mem[m]);
    free(g_s.m_post);
    return EXIT_OK;
}
