/* Fully connected acoustic model: network, forward pass, context stacking, SGD training
 * (paper Sec. 4.1: 13 static PLP x 11 frames, no lookahead, softmax over phone states). */
#include "dnn.h"

#include <cblas.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/crc32.h"
#include "util/rng.h"
#include "util/err.h"

static int check_shape(int n_layers, const int *dims, int activation, int n_feat, int back,
                       int fwd)
{
    if (n_layers < 1 || n_layers > DNN_MAX_LAYERS)
        return 0;
    if (activation != DNN_RELU && activation != DNN_SIGMOID)
        return 0;
    if (n_feat < 1 || n_feat > DNN_MAX_FEAT || back < 0 || back > DNN_MAX_CONTEXT || fwd < 0 ||
        fwd > DNN_MAX_CONTEXT)
        return 0;
    for (int l = 0; l <= n_layers; l++)
        if (dims[l] < 1 || dims[l] > DNN_MAX_DIM)
            return 0;
    if (dims[0] != n_feat * (back + 1 + fwd))
        return 0;
    if (dims[n_layers] < 2)
        return 0;
    if (dnn_param_count(n_layers, dims) > DNN_MAX_PARAMS)
        return 0;
    return 1;
}

long dnn_param_count(int n_layers, const int *dims)
{
    long n = 0;
    for (int l = 0; l < n_layers; l++)
        n += (long)dims[l] * dims[l + 1] + dims[l + 1];
    return n;
}

double dnn_train_bytes(int n_layers, const int *dims, int batch, int resume)
{
    double params = (double)dnn_param_count(n_layers, dims);
    double all = 0, wide = 0;
    for (int l = 0; l <= n_layers; l++) {
        all += dims[l];
        if (dims[l] > wide)
            wide = dims[l];
    }
    double floats = (resume ? 6 : 4) * params + (double)batch * (all + 4 * wide);
    return floats * sizeof(float);
}

/* A float array of a loaded model, named for error messages (layer -1: not per layer). */
typedef struct {
    const char *name;
    int layer;
    const float *x;
    size_t n;
} field_t;

/* The index of the first non-finite value of x[0..n), or -1. */
static long first_nonfinite(const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return (long)i;
    return -1;
}

dnn_t *dnn_create(int n_layers, const int *dims, int activation, int n_feat, int ctx_back,
                  int ctx_fwd, char *err, size_t errsz)
{
    if (!check_shape(n_layers, dims, activation, n_feat, ctx_back, ctx_fwd)) {
        err_set(err, errsz, "invalid network shape (layers, widths, activation, features or "
                "context outside the DNN_MAX_* limits, or inputs != features x frames)");
        return NULL;
    }
    dnn_t *net = calloc(1, sizeof *net);
    if (!net) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    net->n_layers = n_layers;
    memcpy(net->dims, dims, sizeof(int) * (size_t)(n_layers + 1));
    net->activation = activation;
    net->n_feat = n_feat;
    net->ctx_back = ctx_back;
    net->ctx_fwd = ctx_fwd;
    int ok = 1;
    net->in_mean = calloc((size_t)dims[0], sizeof(float));
    net->in_istd = malloc(sizeof(float) * (size_t)dims[0]);
    net->names = calloc((size_t)dims[n_layers], sizeof *net->names);
    ok = net->in_mean && net->in_istd && net->names;
    for (int l = 0; ok && l < n_layers; l++) {
        net->W[l] = calloc((size_t)dims[l + 1] * (size_t)dims[l], sizeof(float));
        net->b[l] = calloc((size_t)dims[l + 1], sizeof(float));
        ok = net->W[l] && net->b[l];
    }
    if (!ok) {
        dnn_free(net);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    for (int i = 0; i < dims[0]; i++)
        net->in_istd[i] = 1.0f;
    for (int i = 0; i < dims[n_layers]; i++)
        snprintf(net->names[i], sizeof net->names[i], "c%d", i);
    return net;
}

void dnn_free(dnn_t *net)
{
    if (!net)
        return;
    for (int l = 0; l < net->n_layers; l++) {
        free(net->W[l]);
        free(net->b[l]);
    }
    free(net->in_mean);
    free(net->in_istd);
    free(net->names);
    free(net);
}

void dnn_set_name(dnn_t *net, int i, const char *name)
{
    if (i < 0 || i >= dnn_classes(net))
        return;
    snprintf(net->names[i], sizeof net->names[i], "%s", name);
}

int dnn_classes(const dnn_t *net) { return net->dims[net->n_layers]; }
int dnn_inputs(const dnn_t *net) { return net->dims[0]; }

void dnn_init_random(dnn_t *net, uint64_t seed)
{
    rng_t r;
    rng_seed(&r, seed);
    for (int l = 0; l < net->n_layers; l++) {
        int in = net->dims[l], out = net->dims[l + 1];
        /* He for ReLU keeps activations' variance layer to layer; Glorot for sigmoid. */
        double sd = net->activation == DNN_RELU && l + 1 < net->n_layers
                        ? sqrt(2.0 / in)
                        : sqrt(2.0 / (in + out));
        for (size_t i = 0; i < (size_t)in * (size_t)out; i++)
            net->W[l][i] = (float)(sd * rng_normal(&r));
        /* Small positive ReLU biases keep units alive at the start. */
        for (int i = 0; i < out; i++)
            net->b[l][i] = net->activation == DNN_RELU && l + 1 < net->n_layers ? 0.01f : 0.0f;
    }
}

int dnn_copy_weights(dnn_t *dst, const dnn_t *src)
{
    if (dst->n_layers != src->n_layers)
        return DNN_EINVAL;
    for (int l = 0; l <= src->n_layers; l++)
        if (dst->dims[l] != src->dims[l])
            return DNN_EINVAL;
    for (int l = 0; l < src->n_layers; l++) {
        memcpy(dst->W[l], src->W[l], sizeof(float) * (size_t)src->dims[l] * src->dims[l + 1]);
        memcpy(dst->b[l], src->b[l], sizeof(float) * (size_t)src->dims[l + 1]);
    }
    memcpy(dst->in_mean, src->in_mean, sizeof(float) * (size_t)src->dims[0]);
    memcpy(dst->in_istd, src->in_istd, sizeof(float) * (size_t)src->dims[0]);
    return DNN_OK;
}

int dnn_mix_weights(dnn_t *dst, const dnn_t *src, double alpha, char *err, size_t errsz)
{
    if (!(alpha >= 0 && alpha <= 1)) {
        snprintf(err, errsz, "mixing weight %g is outside 0..1", alpha);
        return DNN_EINVAL;
    }
    int same = dst->n_layers == src->n_layers && dst->activation == src->activation &&
               dst->n_feat == src->n_feat && dst->ctx_back == src->ctx_back &&
               dst->ctx_fwd == src->ctx_fwd;
    for (int l = 0; same && l <= src->n_layers; l++)
        same = dst->dims[l] == src->dims[l];
    if (!same) {
        snprintf(err, errsz, "the networks differ in widths, context or activation");
        return DNN_EINVAL;
    }
    size_t n0 = (size_t)src->dims[0];
    if (memcmp(dst->in_mean, src->in_mean, sizeof(float) * n0) ||
        memcmp(dst->in_istd, src->in_istd, sizeof(float) * n0)) {
        snprintf(err, errsz, "the networks' input normalisations differ (mix only a model and a "
                             "fine-tune of it: dnn-train --init)");
        return DNN_EINVAL;
    }
    float a = (float)alpha, b = 1.0f - a;
    for (int l = 0; l < src->n_layers; l++) {
        size_t nw = (size_t)src->dims[l] * src->dims[l + 1], nb = (size_t)src->dims[l + 1];
        for (size_t i = 0; i < nw; i++)
            dst->W[l][i] = b * dst->W[l][i] + a * src->W[l][i];
        for (size_t i = 0; i < nb; i++)
            dst->b[l][i] = b * dst->b[l][i] + a * src->b[l][i];
    }
    return DNN_OK;
}

int dnn_shift_silence(dnn_t *net, double bias)
{
    int n = 0, K = dnn_classes(net);
    float *b = net->b[net->n_layers - 1];
    for (int i = 0; i < K; i++)
        if (!strcmp(net->names[i], "sil") || !strncmp(net->names[i], "sil_", 4)) {
            b[i] += (float)bias;
            n++;
        }
    return n;
}

/* ---- file format (schemas/acoustic-model.md) ---- */

#define MAGIC "AVDNNMDL"
#define VERSION 1u

typedef struct {
    FILE *f;
    uint32_t crc;
    int failed;
} wr_t;

static void wr(wr_t *w, const void *p, size_t n)
{
    if (w->failed)
        return;
    if (fwrite(p, 1, n, w->f) != n)
        w->failed = 1;
    w->crc = avf_crc32_update(w->crc, p, n);
}

static void wr_u32(wr_t *w, uint32_t v)
{
    uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    wr(w, b, 4);
}

static void wr_f32s(wr_t *w, const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &x[i], 4);
        wr_u32(w, u);
    }
}

int dnn_save(const dnn_t *net, const char *path, char *err, size_t errsz)
{
    FILE *f = fopen(path, "wb");
    if (!f) {
        err_set(err, errsz, "cannot create '%s': %m", path);
        return DNN_EIO;
    }
    wr_t w = {f, 0, 0};
    wr(&w, MAGIC, 8);
    wr_u32(&w, VERSION);
    wr_u32(&w, (uint32_t)net->n_feat);
    wr_u32(&w, (uint32_t)net->ctx_back);
    wr_u32(&w, (uint32_t)net->ctx_fwd);
    wr_u32(&w, (uint32_t)net->activation);
    wr_u32(&w, (uint32_t)net->n_layers);
    for (int l = 0; l <= net->n_layers; l++)
        wr_u32(&w, (uint32_t)net->dims[l]);
    for (int i = 0; i < dnn_classes(net); i++) {
        uint8_t name[DNN_MAX_NAME + 1] = {0};
        memcpy(name, net->names[i], strlen(net->names[i]));
        wr(&w, name, sizeof name);
    }
    wr_f32s(&w, net->in_mean, (size_t)net->dims[0]);
    wr_f32s(&w, net->in_istd, (size_t)net->dims[0]);
    for (int l = 0; l < net->n_layers; l++) {
        wr_f32s(&w, net->W[l], (size_t)net->dims[l] * net->dims[l + 1]);
        wr_f32s(&w, net->b[l], (size_t)net->dims[l + 1]);
    }
    uint32_t crc = w.crc;
    wr_u32(&w, crc);
    int bad = w.failed;
    if (fclose(f))
        bad = 1;
    if (bad) {
        err_set(err, errsz, "cannot write '%s': %m", path);
        return DNN_EIO;
    }
    return DNN_OK;
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void get_f32s(const uint8_t *p, float *x, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        uint32_t u = get_u32(p + 4 * i);
        memcpy(&x[i], &u, 4);
    }
}

int dnn_load_mem(const void *buf, size_t len, dnn_t **out, char *err, size_t errsz)
{
    const uint8_t *p = buf;
    *out = NULL;
    size_t fixed = 8 + 4 * 7;
    if (len < fixed || memcmp(p, MAGIC, 8)) {
        err_set(err, errsz, "not an avface acoustic model (magic %s missing)", MAGIC);
        return DNN_EFORMAT;
    }
    uint32_t version = get_u32(p + 8);
    if (version != VERSION) {
        err_set(err, errsz, "acoustic model version %u, this build reads %u", version, VERSION);
        return DNN_EFORMAT;
    }
    uint32_t n_feat = get_u32(p + 12), back = get_u32(p + 16), fwd = get_u32(p + 20);
    uint32_t act = get_u32(p + 24), n_layers = get_u32(p + 28);
    if (n_layers < 1 || n_layers > DNN_MAX_LAYERS) {
        err_set(err, errsz, "acoustic model has %u weight layers (1..%d)", n_layers,
                DNN_MAX_LAYERS);
        return DNN_EFORMAT;
    }
    size_t off = 32;
    if (len < off + 4 * (n_layers + 1)) {
        err_set(err, errsz, "acoustic model truncated in its header (%zu bytes)", len);
        return DNN_EFORMAT;
    }
    int dims[DNN_MAX_LAYERS + 1];
    for (uint32_t l = 0; l <= n_layers; l++) {
        uint32_t d = get_u32(p + off + 4 * l);
        dims[l] = d > DNN_MAX_DIM ? 0 : (int)d;
    }
    off += 4 * (n_layers + 1);
    if (n_feat > DNN_MAX_FEAT || back > DNN_MAX_CONTEXT || fwd > DNN_MAX_CONTEXT ||
        !check_shape((int)n_layers, dims, (int)act, (int)n_feat, (int)back, (int)fwd)) {
        if (dnn_param_count((int)n_layers, dims) > DNN_MAX_PARAMS)
            err_set(err, errsz, "acoustic model has %ld weights, more than the %ld allowed",
                    dnn_param_count((int)n_layers, dims), DNN_MAX_PARAMS);
        else
            err_set(err, errsz,
                    "acoustic model header is inconsistent (features %u, context -%u..+%u, "
                    "activation %u, inputs %d)",
                    n_feat, back, fwd, act, dims[0]);
        return DNN_EFORMAT;
    }
    /* Every size is bounded now; the exact length follows from them. */
    size_t classes = (size_t)dims[n_layers];
    size_t floats = 2 * (size_t)dims[0];
    for (uint32_t l = 0; l < n_layers; l++)
        floats += (size_t)dims[l] * dims[l + 1] + (size_t)dims[l + 1];
    size_t want = off + classes * (DNN_MAX_NAME + 1) + 4 * floats + 4;
    if (len != want) {
        err_set(err, errsz, "acoustic model is %zu bytes, its header implies %zu (%s)", len, want,
                len < want ? "truncated" : "trailing bytes");
        return DNN_EFORMAT;
    }
    uint32_t crc = get_u32(p + len - 4);
    if (avf_crc32_update(0, p, len - 4) != crc) {
        err_set(err, errsz, "acoustic model CRC mismatch (corrupt file)");
        return DNN_EFORMAT;
    }
    /* The shape was checked above: dnn_create can only run out of memory. */
    dnn_t *net = dnn_create((int)n_layers, dims, (int)act, (int)n_feat, (int)back, (int)fwd,
                            NULL, 0);
    if (!net) {
        err_set(err, errsz, "out of memory loading the acoustic model");
        return DNN_ENOMEM;
    }
    for (size_t i = 0; i < classes; i++) {
        const uint8_t *nm = p + off + i * (DNN_MAX_NAME + 1);
        if (nm[DNN_MAX_NAME] != 0 || nm[0] == 0) {
            err_set(err, errsz, "acoustic model class %zu has an empty or unterminated name", i);
            dnn_free(net);
            return DNN_EFORMAT;
        }
        memcpy(net->names[i], nm, DNN_MAX_NAME + 1);
    }
    off += classes * (DNN_MAX_NAME + 1);
    get_f32s(p + off, net->in_mean, (size_t)dims[0]);
    off += 4 * (size_t)dims[0];
    get_f32s(p + off, net->in_istd, (size_t)dims[0]);
    off += 4 * (size_t)dims[0];
    for (uint32_t l = 0; l < n_layers; l++) {
        size_t nw = (size_t)dims[l] * dims[l + 1];
        get_f32s(p + off, net->W[l], nw);
        off += 4 * nw;
        get_f32s(p + off, net->b[l], (size_t)dims[l + 1]);
        off += 4 * (size_t)dims[l + 1];
    }
    /* A CRC only proves the bytes are as written: a diverged training run writes NaN weights
     * with a good CRC, and they would turn every posterior into NaN. */
    field_t fields[2 + 2 * DNN_MAX_LAYERS];
    int nf = 0;
    fields[nf++] = (field_t){"input mean", -1, net->in_mean, (size_t)dims[0]};
    fields[nf++] = (field_t){"input inverse std", -1, net->in_istd, (size_t)dims[0]};
    for (uint32_t l = 0; l < n_layers; l++) {
        fields[nf++] = (field_t){"W", (int)l, net->W[l], (size_t)dims[l] * dims[l + 1]};
        fields[nf++] = (field_t){"b", (int)l, net->b[l], (size_t)dims[l + 1]};
    }
    for (int k = 0; k < nf; k++) {
        long i = first_nonfinite(fields[k].x, fields[k].n);
        if (i < 0)
            continue;
        char where[32] = "";
        if (fields[k].layer >= 0)
            snprintf(where, sizeof where, "[%d]", fields[k].layer);
        err_set(err, errsz, "acoustic model %s%s element %ld is %s (a diverged training run?)",
                fields[k].name, where, i, isnan(fields[k].x[i]) ? "NaN" : "infinite");
        dnn_free(net);
        return DNN_EFORMAT;
    }
    *out = net;
    return DNN_OK;
}

int dnn_load(const char *path, dnn_t **out, char *err, size_t errsz)
{
    *out = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) {
        err_set(err, errsz, "cannot open acoustic model '%s': %m", path);
        return DNN_EIO;
    }
    long n = -1;
    if (fseek(f, 0, SEEK_END) == 0)
        n = ftell(f);
    if (n < 0 || fseek(f, 0, SEEK_SET)) {
        err_set(err, errsz, "cannot read acoustic model '%s': %m", path);
        fclose(f);
        return DNN_EIO;
    }
    uint8_t *buf = malloc(n ? (size_t)n : 1);
    if (!buf) {
        fclose(f);
        err_set(err, errsz, "out of memory reading '%s' (%ld bytes)", path, n);
        return DNN_ENOMEM;
    }
    size_t got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    if (got != (size_t)n) {
        free(buf);
        err_set(err, errsz, "cannot read acoustic model '%s'", path);
        return DNN_EIO;
    }
    char e2[200] = "";
    int rc = dnn_load_mem(buf, (size_t)n, out, e2, sizeof e2);
    free(buf);
    if (rc)
        err_set(err, errsz, "%s: %s", path, e2);
    return rc;
}

/* ---- forward pass ---- */

struct dnn_work {
    int max_batch;
    int widest;
    float *a, *bufb; /* ping-pong activations, max_batch x widest */
};

static int widest(const dnn_t *net)
{
    int m = 0;
    for (int l = 0; l <= net->n_layers; l++)
        if (net->dims[l] > m)
            m = net->dims[l];
    return m;
}

dnn_work_t *dnn_work_new(const dnn_t *net, int max_batch)
{
    if (max_batch < 1)
        return NULL;
    dnn_work_t *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    w->max_batch = max_batch;
    w->widest = widest(net);
    size_t n = (size_t)max_batch * w->widest;
    w->a = malloc(sizeof(float) * n);
    w->bufb = malloc(sizeof(float) * n);
    if (!w->a || !w->bufb) {
        dnn_work_free(w);
        return NULL;
    }
    return w;
}

void dnn_work_free(dnn_work_t *w)
{
    if (!w)
        return;
    free(w->a);
    free(w->bufb);
    free(w);
}

static void activate(int act, float *x, size_t n)
{
    if (act == DNN_RELU) {
        for (size_t i = 0; i < n; i++)
            x[i] = x[i] > 0 ? x[i] : 0;
    } else {
        for (size_t i = 0; i < n; i++)
            x[i] = 1.0f / (1.0f + expf(-x[i]));
    }
}

static void softmax_rows(float *x, int n, int k)
{
    for (int r = 0; r < n; r++) {
        float *v = x + (size_t)r * k;
        float m = v[0];
        for (int i = 1; i < k; i++)
            m = v[i] > m ? v[i] : m;
        double s = 0;
        for (int i = 0; i < k; i++) {
            v[i] = expf(v[i] - m);
            s += v[i];
        }
        float inv = (float)(1.0 / s);
        for (int i = 0; i < k; i++)
            v[i] *= inv;
    }
}

static void normalise(const dnn_t *net, const float *x, int n, float *out)
{
    int d = net->dims[0];
    for (int r = 0; r < n; r++)
        for (int i = 0; i < d; i++)
            out[(size_t)r * d + i] =
                (x[(size_t)r * d + i] - net->in_mean[i]) * net->in_istd[i];
}

/* One layer for n rows: out = act(in W^T + b). */
static void layer_forward(const dnn_t *net, int l, const float *in, int n, float *out)
{
    int din = net->dims[l], dout = net->dims[l + 1];
    if (n == 1) {
        memcpy(out, net->b[l], sizeof(float) * (size_t)dout);
        cblas_sgemv(CblasRowMajor, CblasNoTrans, dout, din, 1.0f, net->W[l], din, in, 1, 1.0f,
                    out, 1);
    } else {
        for (int r = 0; r < n; r++)
            memcpy(out + (size_t)r * dout, net->b[l], sizeof(float) * (size_t)dout);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, n, dout, din, 1.0f, in, din,
                    net->W[l], din, 1.0f, out, dout);
    }
    if (l + 1 < net->n_layers)
        activate(net->activation, out, (size_t)n * dout);
}

int dnn_forward(const dnn_t *net, dnn_work_t *w, const float *x, int n, float *post)
{
    if (n < 1 || n > w->max_batch)
        return DNN_EINVAL;
    normalise(net, x, n, w->a);
    float *in = w->a, *out = w->bufb;
    for (int l = 0; l < net->n_layers; l++) {
        float *dst = l + 1 == net->n_layers ? post : out;
        layer_forward(net, l, in, n, dst);
        float *t = in;
        in = dst;
        out = t;
    }
    softmax_rows(post, n, dnn_classes(net));
    return DNN_OK;
}

/* ---- context stacking (Sec. 4.1: current + 10 previous frames, no lookahead) ---- */

void dnn_stack(const dnn_t *net, const float *feats, int n_frames, int t, float *out)
{
    int k = 0;
    for (int d = -net->ctx_back; d <= net->ctx_fwd; d++, k++) {
        int s = t + d;
        s = s < 0 ? 0 : s >= n_frames ? n_frames - 1 : s;
        memcpy(out + (size_t)k * net->n_feat, feats + (size_t)s * net->n_feat,
               sizeof(float) * (size_t)net->n_feat);
    }
}

struct dnn_ctx {
    int n_feat, back, fwd, span;
    float *ring;   /* span frames: the last `span` pushed, slot = index % span */
    long pushed;   /* frames pushed this stream */
    long emitted;  /* frames whose stacked input has been given out */
};

dnn_ctx_t *dnn_ctx_new(const dnn_t *net)
{
    dnn_ctx_t *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->n_feat = net->n_feat;
    c->back = net->ctx_back;
    c->fwd = net->ctx_fwd;
    c->span = c->back + 1 + c->fwd;
    c->ring = calloc((size_t)c->span * c->n_feat, sizeof(float));
    if (!c->ring) {
        free(c);
        return NULL;
    }
    return c;
}

void dnn_ctx_free(dnn_ctx_t *c)
{
    if (!c)
        return;
    free(c->ring);
    free(c);
}

void dnn_ctx_reset(dnn_ctx_t *c)
{
    c->pushed = 0;
    c->emitted = 0;
}

/* Stack frame t with indices clamped to [0, last]: the ring holds frames last - span + 1 ..
 * last, which covers every index a frame t >= last - fwd needs. */
static void ctx_emit(const dnn_ctx_t *c, long t, long last, float *out)
{
    int k = 0;
    for (long d = -c->back; d <= c->fwd; d++, k++) {
        long s = t + d;
        s = s < 0 ? 0 : s > last ? last : s;
        memcpy(out + (size_t)k * c->n_feat, c->ring + (size_t)(s % c->span) * c->n_feat,
               sizeof(float) * (size_t)c->n_feat);
    }
}

int dnn_ctx_push(dnn_ctx_t *c, const float *frame, float *out)
{
    memcpy(c->ring + (size_t)(c->pushed % c->span) * c->n_feat, frame,
           sizeof(float) * (size_t)c->n_feat);
    c->pushed++;
    long t = c->pushed - 1 - c->fwd;
    if (t < 0)
        return 0;
    ctx_emit(c, t, c->pushed - 1, out);
    c->emitted = t + 1;
    return 1;
}

int dnn_ctx_flush(dnn_ctx_t *c, float *out)
{
    if (c->pushed == 0 || c->emitted >= c->pushed)
        return 0;
    ctx_emit(c, c->emitted, c->pushed - 1, out);
    c->emitted++;
    return 1;
}

/* ---- training: minibatch SGD with momentum, softmax cross-entropy (hard or soft targets) ---- */

struct dnn_trainer {
    int max_batch;
    int n_layers;
    float *act[DNN_MAX_LAYERS + 1]; /* act[0] normalised input, act[l] layer l output */
    float *delta, *delta2;          /* max_batch x widest */
    float *gW[DNN_MAX_LAYERS], *gb[DNN_MAX_LAYERS];
    float *vW[DNN_MAX_LAYERS], *vb[DNN_MAX_LAYERS];
    float *state; /* one block holding every vW / vb */
    size_t state_n;
};

dnn_trainer_t *dnn_trainer_new(const dnn_t *net, int max_batch)
{
    if (max_batch < 1)
        return NULL;
    dnn_trainer_t *t = calloc(1, sizeof *t);
    if (!t)
        return NULL;
    t->max_batch = max_batch;
    t->n_layers = net->n_layers;
    int ok = 1;
    for (int l = 0; ok && l <= net->n_layers; l++)
        ok = (t->act[l] = malloc(sizeof(float) * (size_t)max_batch * net->dims[l])) != NULL;
    size_t wd = (size_t)widest(net) * max_batch;
    ok = ok && (t->delta = malloc(sizeof(float) * wd)) && (t->delta2 = malloc(sizeof(float) * wd));
    size_t n = 0;
    for (int l = 0; l < net->n_layers; l++)
        n += (size_t)net->dims[l] * net->dims[l + 1] + net->dims[l + 1];
    t->state_n = n;
    ok = ok && (t->state = calloc(n, sizeof(float)));
    size_t off = 0;
    for (int l = 0; ok && l < net->n_layers; l++) {
        size_t nw = (size_t)net->dims[l] * net->dims[l + 1];
        t->vW[l] = t->state + off;
        off += nw;
        t->vb[l] = t->state + off;
        off += (size_t)net->dims[l + 1];
        ok = (t->gW[l] = malloc(sizeof(float) * nw)) &&
             (t->gb[l] = malloc(sizeof(float) * (size_t)net->dims[l + 1]));
    }
    if (!ok) {
        dnn_trainer_free(t);
        return NULL;
    }
    return t;
}

void dnn_trainer_free(dnn_trainer_t *t)
{
    if (!t)
        return;
    for (int l = 0; l <= t->n_layers; l++)
        free(t->act[l]);
    for (int l = 0; l < t->n_layers; l++) {
        free(t->gW[l]);
        free(t->gb[l]);
    }
    free(t->delta);
    free(t->delta2);
    free(t->state);
    free(t);
}

const float *dnn_trainer_grad_w(const dnn_trainer_t *t, int l) { return t->gW[l]; }
const float *dnn_trainer_grad_b(const dnn_trainer_t *t, int l) { return t->gb[l]; }
size_t dnn_trainer_state_size(const dnn_trainer_t *t) { return t->state_n; }
float *dnn_trainer_state(dnn_trainer_t *t) { return t->state; }

/* Targets of the output layer: hard labels (q NULL: row r is one-hot at y[r]) or soft ones (q:
 * n x K distributions; y then only counts hits and may be NULL: hits against arg max q). The
 * callers have checked y and q. One code path, so that q = one-hot gives the hard loss and
 * gradient bit for bit (issue 16: dnn-train --teacher-weight 0 is plain training). */
static int loss_grad(const dnn_t *net, dnn_trainer_t *t, const float *x, const int *y,
                     const float *q, int n, double *loss, int *correct)
{
    int L = net->n_layers, K = dnn_classes(net);
    normalise(net, x, n, t->act[0]);
    for (int l = 0; l < L; l++)
        layer_forward(net, l, t->act[l], n > 1 ? n : 1, t->act[l + 1]);
    float *p = t->act[L];
    softmax_rows(p, n, K);
    double ce = 0;
    int hit = 0;
    /* Output delta of mean softmax cross-entropy against targets q: (p - q) / n. */
    float *delta = t->delta, *next = t->delta2;
    float inv_n = 1.0f / (float)n;
    for (int r = 0; r < n; r++) {
        const float *pr = p + (size_t)r * K;
        int best = 0;
        for (int i = 1; i < K; i++)
            if (pr[i] > pr[best])
                best = i;
        const float *qr = q ? q + (size_t)r * K : NULL;
        int want = y ? y[r] : 0;
        if (!y)
            for (int i = 1; i < K; i++)
                want = qr[i] > qr[want] ? i : want;
        hit += best == want;
        for (int i = 0; i < K; i++) {
            float qi = qr ? qr[i] : i == y[r] ? 1.0f : 0.0f;
            /* 0 log p is 0: a class without target mass costs no log (one-hot rows: one) */
            if (qi != 0)
                ce -= qi * log(pr[i] > 1e-30f ? pr[i] : 1e-30f);
            delta[(size_t)r * K + i] = (pr[i] - qi) * inv_n;
        }
    }
    for (int l = L - 1; l >= 0; l--) {
        int din = net->dims[l], dout = net->dims[l + 1];
        /* gW = delta^T act[l]  (dout x din), gb = column sums of delta. */
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, dout, din, n, 1.0f, delta, dout,
                    t->act[l], din, 0.0f, t->gW[l], din);
        for (int i = 0; i < dout; i++)
            t->gb[l][i] = 0;
        for (int r = 0; r < n; r++)
            for (int i = 0; i < dout; i++)
                t->gb[l][i] += delta[(size_t)r * dout + i];
        if (l == 0)
            break;
        /* delta_prev = (delta W) * act'(act[l]). */
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, n, din, dout, 1.0f, delta, dout,
                    net->W[l], din, 0.0f, next, din);
        const float *a = t->act[l];
        size_t m = (size_t)n * din;
        if (net->activation == DNN_RELU) {
            for (size_t i = 0; i < m; i++)
                next[i] = a[i] > 0 ? next[i] : 0;
        } else {
            for (size_t i = 0; i < m; i++)
                next[i] *= a[i] * (1 - a[i]);
        }
        float *s = delta;
        delta = next;
        next = s;
    }
    if (loss)
        *loss = ce / n;
    if (correct)
        *correct = hit;
    return DNN_OK;
}

int dnn_loss_grad(const dnn_t *net, dnn_trainer_t *t, const float *x, const int *y, int n,
                  double *loss, int *correct)
{
    int K = dnn_classes(net);
    if (n < 1 || n > t->max_batch || t->n_layers != net->n_layers)
        return DNN_EINVAL;
    for (int r = 0; r < n; r++)
        if (y[r] < 0 || y[r] >= K)
            return DNN_EINVAL;
    return loss_grad(net, t, x, y, NULL, n, loss, correct);
}

int dnn_loss_grad_soft(const dnn_t *net, dnn_trainer_t *t, const float *x, const float *q,
                       const int *y, int n, double *loss, int *correct)
{
    int K = dnn_classes(net);
    if (n < 1 || n > t->max_batch || t->n_layers != net->n_layers)
        return DNN_EINVAL;
    for (int r = 0; r < n; r++) {
        if (y && (y[r] < 0 || y[r] >= K))
            return DNN_EINVAL;
        const float *qr = q + (size_t)r * K;
        double s = 0;
        for (int i = 0; i < K; i++) {
            /* !(q >= 0) is also NaN; +inf fails the sum */
            if (!(qr[i] >= 0) || !isfinite(qr[i]))
                return DNN_EINVAL;
            s += qr[i];
        }
        if (fabs(s - 1) > DNN_SOFT_TOL)
            return DNN_EINVAL;
    }
    return loss_grad(net, t, x, y, q, n, loss, correct);
}

/* v = momentum v - lr (g + l2 W); W += v (biases: no decay), with the trainer's last
 * gradient. */
static void sgd_update(dnn_t *net, dnn_trainer_t *t, float lr, float momentum, float l2)
{
    for (int l = 0; l < net->n_layers; l++) {
        size_t nw = (size_t)net->dims[l] * net->dims[l + 1];
        float *W = net->W[l], *v = t->vW[l];
        const float *g = t->gW[l];
        for (size_t i = 0; i < nw; i++) {
            v[i] = momentum * v[i] - lr * (g[i] + l2 * W[i]);
            W[i] += v[i];
        }
        float *b = net->b[l], *vb = t->vb[l];
        for (int i = 0; i < net->dims[l + 1]; i++) {
            vb[i] = momentum * vb[i] - lr * t->gb[l][i];
            b[i] += vb[i];
        }
    }
}

int dnn_train_step(dnn_t *net, dnn_trainer_t *t, const float *x, const int *y, int n, float lr,
                   float momentum, float l2, double *loss, int *correct)
{
    int rc = dnn_loss_grad(net, t, x, y, n, loss, correct);
    if (rc)
        return rc;
    sgd_update(net, t, lr, momentum, l2);
    return DNN_OK;
}

int dnn_train_step_soft(dnn_t *net, dnn_trainer_t *t, const float *x, const float *q,
                        const int *y, int n, float lr, float momentum, float l2,
                        double *loss, int *correct)
{
    int rc = dnn_loss_grad_soft(net, t, x, q, y, n, loss, correct);
    if (rc)
        return rc;
    sgd_update(net, t, lr, momentum, l2);
    return DNN_OK;
}
