/* libFuzzer target: dnn-train's --resume (issue 12): the checkpoint it reads back — FILE and
 * FILE.best (acoustic models, schemas/acoustic-model.md) and FILE.state (the training state:
 * a header, then the trainer's momentum floats) — through dnn-train's own load_checkpoint, on
 * a small network (13 inputs, 8 hidden, 6 classes). The input is cut at each "\n|~|\n" into
 * FILE, FILE.best and FILE.state, and the CRC at the end of each model part is fixed up so that
 * mutations reach the checks behind it. dnn-train.c is compiled into this target with its main
 * renamed; its cli_die is replaced by one that checks the message is one line and jumps back
 * (the process would exit there, so what it still held is not a leak: -detect_leaks=0).
 *
 * CHECK_VALUES: whether what --resume accepts is also checked to be usable (a finite, positive
 * learning rate, a finite best accuracy, finite momentum, counters that fit an int): dnn-train's
 * load_checkpoint refuses the rest since session 5 (a .state with lr NaN used to be accepted and
 * the run died "training diverged ... than nan"; best_acc NaN silently stopped the choice of
 * the best model). */
// fuzz-link: lib/dnn/*.c lib/phone/*.c lib/util/rng.c lib/util/quat.c lib/util/geom.c -lopenblas
// fuzz-flags: -detect_leaks=0
#define CHECK_VALUES 1

#include <setjmp.h>
#include <stdarg.h>
#include <cblas.h>
#include <zlib.h>

#include "fuzz_support.h"

#define main dnn_train_main
#include "../../cmd/dnn-train.c"
#undef main

static jmp_buf die_jump;

/* -detect_leaks=0 stops libFuzzer's per-input leak check, not LeakSanitizer's at exit, which
 * then reported everything the cli_die jumps had abandoned (a network load_checkpoint held
 * when check_same_shape refused it) as a leak: a 10 M-run long run, 0 crashes in its inputs,
 * failed at exit with 72 MB "leaked" in 407 k allocations (session 9). The real program exits
 * at that point, so the exit check is off too. */
int __lsan_is_turned_off(void) { return 1; }

_Noreturn void cli_die(int code, const char *fmt, ...)
{
    char msg[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (code != EXIT_RUNTIME || !msg[0] || strchr(msg, '\n'))
        abort(); /* a bad checkpoint is a runtime error, said in one line */
    longjmp(die_jump, 1);
}

/* The rest of the command-line layer is not reached from load_checkpoint. */
_Noreturn void cli_usage_error(const char *fmt, ...) { (void)fmt; abort(); }
void cli_init(const char *prog) { (void)prog; abort(); }
void *cli_grow(void *p, size_t *cap, size_t need, size_t elem, const char *what)
{
    (void)p, (void)cap, (void)need, (void)elem, (void)what;
    abort();
}
double cli_parse_double(const char *opt, const char *v, double lo, double hi)
{
    (void)opt, (void)v, (void)lo, (void)hi;
    abort();
}
long cli_parse_long(const char *opt, const char *v, long lo, long hi)
{
    (void)opt, (void)v, (void)lo, (void)hi;
    abort();
}
int cli_read(frame_reader_t *r, frame_t *f) { (void)r, (void)f; abort(); }
frame_reader_t *cli_reader_open(int fd, const char *name) { (void)fd, (void)name; abort(); }

static char path[64];

/* dnn-train's cli_init runs OpenBLAS on one thread; without it every tiny product of
 * dnn_forward/dnn_train_step woke OpenBLAS's thread pool (per input, on a shared machine). */
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    openblas_set_num_threads(1);
    return 0;
}

static void put(const char *suffix, const uint8_t *p, size_t n, int is_model)
{
    char name[96];
    snprintf(name, sizeof name, "%s%s", path, suffix);
    uint8_t *b = malloc(n ? n : 1);
    if (!b)
        abort();
    memcpy(b, p, n);
    if (is_model && n >= 4) {
        uint32_t c = (uint32_t)crc32(0, b, (uInt)(n - 4));
        memcpy(b + n - 4, &c, 4); /* little-endian hosts, as the format */
    }
    FILE *f = fopen(name, "wb");
    if (!f || (n && fwrite(b, 1, n, f) != n))
        abort();
    fclose(f);
    free(b);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!path[0]) {
        char d[] = "/dev/shm/fuzz-ckpt-XXXXXX", d2[] = "/tmp/fuzz-ckpt-XXXXXX";
        char *dir = mkdtemp(d);
        if (!dir)
            dir = mkdtemp(d2);
        if (!dir)
            abort();
        snprintf(path, sizeof path, "%s/ckpt", dir);
    }
    const uint8_t *at = data, *part;
    size_t n;
    static const char *const suffix[3] = {"", ".best", ".state"};
    for (int k = 0; k < 3; k++) /* an absent part is an empty file */
        if (fuzz_next_part(&at, data + size, &part, &n))
            put(suffix[k], part, n, k < 2);
        else
            put(suffix[k], data, 0, 0);

    static const int dims[3] = {13, 8, 6};
    dnn_t *net = dnn_create(2, dims, DNN_RELU, 13, 0, 0, NULL, 0);
    dnn_t *best = dnn_create(2, dims, DNN_RELU, 13, 0, 0, NULL, 0);
    if (!net || !best)
        abort();
    dnn_trainer_t *tr = dnn_trainer_new(net, 4);
    if (!tr)
        abort();
    options o = {0};
    o.checkpoint = path;
    o.resume = 1;
    ckpt_head_t h = {CKPT_MAGIC, 0, 0, 0.01, -1, dnn_trainer_state_size(tr)};
    if (!setjmp(die_jump)) {
        load_checkpoint(&o, net, best, tr, &h);
        /* accepted: the weights run (finite, though huge ones may still overflow to Inf in
         * the posteriors, which dnn-pspp's writer refuses), and (CHECK_VALUES) the state is
         * usable too */
        float x[4 * 13] = {0}, post[4 * 6];
        int y[4] = {0, 1, 2, 5};
        dnn_work_t *w = dnn_work_new(best, 4);
        if (!w || dnn_forward(best, w, x, 4, post))
            abort();
        dnn_work_free(w);
        if (CHECK_VALUES) {
            const float *m = dnn_trainer_state(tr);
            for (size_t i = 0; i < dnn_trainer_state_size(tr); i++)
                if (!isfinite(m[i]))
                    abort();
            if (!isfinite(h.lr) || h.lr <= 0 || !isfinite(h.best_acc) ||
                h.epochs_done > INT32_MAX || h.bad > INT32_MAX)
                abort();
        }
        double loss;
        int correct;
        dnn_train_step(net, tr, x, y, 4, (float)h.lr, 0.9f, 0, &loss, &correct);
    }
    dnn_trainer_free(tr);
    dnn_free(net);
    dnn_free(best);
    return 0;
}
