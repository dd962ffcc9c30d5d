/* dnn-pspp: PLP frames -> PSPP frames through the DNN acoustic model (paper Sec. 4.1, 5.2). */
#include <cblas.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/cli.h"
#include "dnn/dnn.h"
#include "frame_schema.h"

void openblas_set_num_threads(int n);

static const char usage[] =
    "dnn-pspp: turn PLP frames into phone-state posteriors (PSPP, paper Sec. 4.1 and 5.2).\n"
    "Usage: dnn-pspp [options]\n"
    "  --model FILE       acoustic model (default data/acoustic.model in the current\n"
    "                     directory, else ../data/acoustic.model beside this program)\n"
    "  --classes          print the model's class names in output order, one per line\n"
    "                     (PHONE_STATE, e.g. aa_1, sil_2), and exit\n"
    "  --stats            at the end, print frames and forward-pass ms per frame on stderr\n"
    "  --random-net LIST  benchmark aid: instead of a model, a causal network of random\n"
    "                     weights with these widths after the 143 inputs, the last being the\n"
    "                     classes (e.g. 2048x7,9304: the paper's size); 'x' repeats a width\n"
    "  -h, --help         this text\n"
    "Reads frames on stdin, writes frames on stdout: one PSPP frame per PLP frame, with the\n"
    "PLP frame's t_us, written and flushed as soon as its context is complete. The causal\n"
    "model (current + 10 previous frames) has no lookahead: each PSPP follows its PLP frame\n"
    "at once. A two-sided model (+-5 frames) needs 5 frames (50 ms) of lookahead: its PSPP\n"
    "frames come 5 PLP frames late, and at END the last 5 are completed by repeating the\n"
    "last frame. At a stream's start the first frame stands in for the missing history.\n"
    "PSPP silence = summed posterior of the sil states (audio confidence c^a: speech when\n"
    "silence < 0.4). PLP frames are consumed (they must be normalised, as plp-extract writes\n"
    "them by default); every other frame passes through unchanged, in order. END restarts\n"
    "the context.\n";

typedef struct {
    const char *model;
    int classes;
    int stats;
    const char *random_net;
} options;

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (!strcmp(a, "--model") && i + 1 < argc) {
            o.model = argv[++i];
        } else if (!strcmp(a, "--random-net") && i + 1 < argc) {
            o.random_net = argv[++i];
        } else if (!strcmp(a, "--classes")) {
            o.classes = 1;
        } else if (!strcmp(a, "--stats")) {
            o.stats = 1;
        } else if (a[0] == '-') {
            cli_bad_option(a, "--model --random-net");
        } else {
            cli_usage_error("unexpected argument '%s' (dnn-pspp reads frames on stdin)", a);
        }
    }
    return o;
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
    dnn_t *net;
    if (dnn_create(&net, L, dims, DNN_RELU, 13, 10, 0))
        cli_die(EXIT_RUNTIME, "cannot allocate the --random-net network '%s'", spec);
    dnn_init_random(net, 1);
    return net;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

typedef struct {
    dnn_t *net;
    dnn_work_t *work;
    dnn_ctx_t *ctx;
    float *x, *post;
    int *sil;      /* class indices of the silence states */
    int n_sil;
    int64_t *t_ring; /* t_us of the frames waiting for their lookahead */
    long pushed, emitted;
    double fwd_s;
    long n_fwd;
} pspp_t;

static void emit(frame_writer_t *w, pspp_t *s)
{
    double t0 = now_s();
    dnn_forward(s->net, s->work, s->x, 1, s->post);
    s->fwd_s += now_s() - t0;
    s->n_fwd++;
    float sil = 0;
    for (int i = 0; i < s->n_sil; i++)
        sil += s->post[s->sil[i]];
    int span = s->net->ctx_fwd + 1;
    frame_pspp_t out = {sil, (uint32_t)dnn_classes(s->net), s->post};
    char err[256] = "";
    int rc = frame_pspp_write(w, s->t_ring[s->emitted % span], &out, err, sizeof err);
    s->emitted++;
    if (rc == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "internal: cannot encode PSPP frame: %s", err);
    cli_check_write(w, rc, "PSPP frame");
}

static frame_plp_t g_plp;
/* File scope, so that what they hold stays reachable when an error exits from inside the
 * loop (no false leak under LeakSanitizer). */
frame_reader_t *g_reader; /* not static: an unread static may be optimised away */
frame_writer_t *g_writer;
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
    if (dnn_ctx_push(s->ctx, g_plp.coeffs, s->x))
        emit(w, s);
    frame_plp_release(&g_plp);
}

int main(int argc, char **argv)
{
    cli_init("dnn-pspp");
    options o = parse_cmdline(argc, argv);
    openblas_set_num_threads(1);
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
    g_s.work = dnn_work_new(g_s.net, 1);
    g_s.ctx = dnn_ctx_new(g_s.net);
    g_s.x = malloc(sizeof(float) * (size_t)dnn_inputs(g_s.net));
    g_s.post = malloc(sizeof(float) * (size_t)K);
    g_s.sil = malloc(sizeof(int) * (size_t)K);
    g_s.t_ring = malloc(sizeof(int64_t) * (size_t)(g_s.net->ctx_fwd + 1));
    if (!g_s.work || !g_s.ctx || !g_s.x || !g_s.post || !g_s.sil || !g_s.t_ring)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (int i = 0; i < K; i++)
        if (!strcmp(g_s.net->names[i], "sil") || !strncmp(g_s.net->names[i], "sil_", 4))
            g_s.sil[g_s.n_sil++] = i;

    frame_reader_t *r = g_reader = cli_reader_open(0, "stdin");
    frame_writer_t *w = g_writer = cli_writer_open(1);
    if (!r || !w)
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_t f;
    frame_init(&f);
    while (cli_read(r, &f)) {
        if (f.type == FRAME_PLP) {
            consume_plp(w, &g_s, &f);
        } else {
            if (f.type == FRAME_END) {
                /* The lookahead of the stream's last frames: repeat the last frame. */
                while (dnn_ctx_flush(g_s.ctx, g_s.x))
                    emit(w, &g_s);
                dnn_ctx_reset(g_s.ctx);
                g_s.pushed = g_s.emitted = 0;
            }
            cli_check_write(w, frame_write_frame(w, &f), "frame");
        }
        cli_flush(w);
    }
    while (dnn_ctx_flush(g_s.ctx, g_s.x))
        emit(w, &g_s);
    cli_close_writer(w);
    if (o.stats)
        fprintf(stderr, "dnn-pspp: %ld frames, %.4f ms per frame (forward pass, network %d",
                g_s.n_fwd, g_s.n_fwd ? 1e3 * g_s.fwd_s / g_s.n_fwd : 0.0, g_s.net->dims[0]);
    if (o.stats) {
        for (int l = 1; l <= g_s.net->n_layers; l++)
            fprintf(stderr, "-%d", g_s.net->dims[l]);
        fprintf(stderr, ")\n");
    }
    frame_free(&f);
    frame_reader_close(r);
    free(g_s.x);
    free(g_s.post);
    free(g_s.sil);
    free(g_s.t_ring);
    dnn_ctx_free(g_s.ctx);
    dnn_work_free(g_s.work);
    dnn_free(g_s.net);
    return EXIT_OK;
}
