/* Unit tests for lib/dnn: forward pass against a hand-computed network, gradients against
 * finite differences (hard labels and soft targets), the soft-target loss by hand and as the
 * hard one at one-hot targets, training a separable toy problem, model file round trip,
 * corrupt and truncated files, context stacking (offline = streaming, causal never looks ahead). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "dnn/dnn.h"
#include "util/rng.h"

void openblas_set_num_threads(int n);

static char tmpdir[256];

static const char *tpath(const char *name)
{
    static char buf[4][512];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

/* 1 feature, no context: 1 -> 2 (ReLU) -> 2 softmax, every value by hand. */
static dnn_t *tiny(void)
{
    int dims[3] = {1, 2, 2};
    dnn_t *n;
    if (!(n = dnn_create(2, dims, DNN_RELU, 1, 0, 0, NULL, 0)))
        return NULL;
    n->W[0][0] = 2.0f;  /* h0 = relu(2x + 1) */
    n->W[0][1] = -1.0f; /* h1 = relu(-x + 0.5) */
    n->b[0][0] = 1.0f;
    n->b[0][1] = 0.5f;
    n->W[1][0] = 1.0f; /* z0 = h0 - h1 */
    n->W[1][1] = -1.0f;
    n->W[1][2] = 0.0f; /* z1 = 2 h1 + 0.25 */
    n->W[1][3] = 2.0f;
    n->b[1][1] = 0.25f;
    n->in_mean[0] = 1.0f; /* x' = (x - 1) * 0.5 */
    n->in_istd[0] = 0.5f;
    return n;
}

static void test_forward_hand_computed(void)
{
    dnn_t *n = tiny();
    CHECK(n);
    dnn_work_t *w = dnn_work_new(n, 4);
    CHECK(w);
    float x[3] = {3.0f, -1.0f, 1.0f}, post[6];
    CHECK(dnn_forward(n, w, x, 3, post) == 0); /* batched (sgemm) */
    float single[2];
    for (int r = 0; r < 3; r++) {
        double xn = (x[r] - 1.0) * 0.5;
        double h0 = fmax(0, 2 * xn + 1), h1 = fmax(0, -xn + 0.5);
        double z0 = h0 - h1, z1 = 2 * h1 + 0.25;
        double p0 = exp(z0) / (exp(z0) + exp(z1));
        CHECK_NEAR(post[2 * r], p0, 1e-6);
        CHECK_NEAR(post[2 * r + 1], 1 - p0, 1e-6);
        CHECK(dnn_forward(n, w, &x[r], 1, single) == 0); /* one frame (sgemv) */
        CHECK_NEAR(single[0], p0, 1e-6);
    }
    CHECK(dnn_forward(n, w, x, 5, post) == DNN_EINVAL);
    dnn_work_free(w);
    dnn_free(n);
}

/* Softmax of large logits (biases 1000 and 999, zero weights): the posteriors are those of
 * logits 1 and 0, e / (1 + e) = 0.7310586 and 0.2689414, finite -- on both forward paths. */
static void test_softmax_large_logits(void)
{
    int dims[2] = {1, 3};
    dnn_t *n;
    CHECK((n = dnn_create(1, dims, DNN_RELU, 1, 0, 0, NULL, 0)) != NULL);
    n->b[0][0] = 1000, n->b[0][1] = 999, n->b[0][2] = -1000;
    dnn_work_t *w = dnn_work_new(n, 2);
    float x[2] = {0.5f, -2.0f}, post[6];
    CHECK(dnn_forward(n, w, x, 2, post) == 0);
    for (int r = 0; r < 2; r++) {
        CHECK_NEAR(post[3 * r], 0.7310586, 1e-6);
        CHECK_NEAR(post[3 * r + 1], 0.2689414, 1e-6);
        CHECK(post[3 * r + 2] >= 0 && post[3 * r + 2] < 1e-30);
    }
    CHECK(dnn_forward(n, w, x, 1, post) == 0);
    CHECK_NEAR(post[0], 0.7310586, 1e-6);
    dnn_work_free(w);
    dnn_free(n);
}

/* The worked-by-hand tests' network: one layer, 1 input -> 2 classes, W = (0.5, -0.5), b = 0,
 * and a trainer for one row in *t; NULL (and *t NULL) when either cannot be made. */
static dnn_t *by_hand_net(dnn_trainer_t **t)
{
    int dims[2] = {1, 2};
    dnn_t *n = dnn_create(1, dims, DNN_RELU, 1, 0, 0, NULL, 0);
    *t = NULL;
    if (!n)
        return NULL;
    n->W[0][0] = 0.5f, n->W[0][1] = -0.5f;
    if (!(*t = dnn_trainer_new(n, 1))) {
        dnn_free(n);
        return NULL;
    }
    return n;
}

/* Two SGD steps of a one-layer softmax regression worked out by hand (lib/dnn/dnn.h: v =
 * momentum v - lr (g + l2 W), W += v; biases without decay). W = (0.5, -0.5), b = 0, x = 2,
 * y = 0: z = (1, -1), p0 = 1 / (1 + e^-2), g_z = (p0 - 1, 1 - p0), g_W = 2 g_z, g_b = g_z. */
static void test_train_step_by_hand(void)
{
    dnn_trainer_t *t;
    dnn_t *n = by_hand_net(&t);
    CHECK(n);
    const double lr = 0.1, mom = 0.9, l2 = 0.01;
    double W[2] = {0.5, -0.5}, b[2] = {0, 0}, vW[2] = {0, 0}, vb[2] = {0, 0};
    float x = 2.0f;
    int y = 0;
    for (int step = 0; step < 2; step++) {
        double z0 = W[0] * 2 + b[0], z1 = W[1] * 2 + b[1];
        double p0 = 1 / (1 + exp(z1 - z0));
        double gz[2] = {p0 - 1, 1 - p0};
        double loss;
        CHECK(dnn_train_step(n, t, &x, &y, 1, (float)lr, (float)mom, (float)l2, &loss, NULL) == 0);
        CHECK_NEAR(loss, -log(p0), 1e-6);
        for (int k = 0; k < 2; k++) {
            vW[k] = mom * vW[k] - lr * (2 * gz[k] + l2 * W[k]);
            W[k] += vW[k];
            vb[k] = mom * vb[k] - lr * gz[k];
            b[k] += vb[k];
            CHECK_NEAR(n->W[0][k], W[k], 1e-6);
            CHECK_NEAR(n->b[0][k], b[k], 1e-6);
        }
    }
    /* the first step alone, by hand: W0 = 0.5 - 0.1 (2 (p0 - 1) + 0.005) = 0.5233406 */
    CHECK_NEAR(0.5 - 0.1 * (2 * (1 / (1 + exp(-2.0)) - 1) + 0.005), 0.5233406, 1e-7);
    dnn_trainer_free(t);
    dnn_free(n);
}

/* The loss against labels y, or with q against those soft targets. */
static double loss_of(dnn_t *n, dnn_trainer_t *t, const float *x, const int *y, const float *q,
                      int m)
{
    double l;
    if (q)
        dnn_loss_grad_soft(n, t, x, q, NULL, m, &l, NULL);
    else
        dnn_loss_grad(n, t, x, y, m, &l, NULL);
    return l;
}

/* Analytic gradients against central differences of the loss, on hard labels or (soft) on
 * random target distributions. */
static void gradcheck(int activation, int soft)
{
    int dims[4] = {6, 5, 4, 3}; /* 2 features x (1 back + current + 1 ahead) */
    dnn_t *n;
    CHECK((n = dnn_create(3, dims, activation, 2, 1, 1, NULL, 0)) != NULL);
    dnn_init_random(n, 7);
    rng_t r, r0;
    rng_seed(&r, 3);
    rng_seed(&r0, 4);
    for (int l = 0; l < 3; l++)
        for (int i = 0; i < dims[l + 1]; i++)
            n->b[l][i] = (float)(0.1 * rng_normal(&r));
    for (int i = 0; i < 6; i++) {
        n->in_mean[i] = 0.1f * (float)i;
        n->in_istd[i] = 0.8f + 0.05f * (float)i;
    }
    float x[5 * 6];
    int y[5];
    for (int i = 0; i < 30; i++)
        x[i] = (float)rng_normal(&r);
    for (int i = 0; i < 5; i++)
        y[i] = i % 3;
    /* soft targets: every class some mass, rows normalised */
    float qbuf[5 * 3], *q = soft ? qbuf : NULL;
    for (int r = 0; r < 5; r++) {
        double s = 0;
        for (int i = 0; i < 3; i++)
            s += qbuf[3 * r + i] = 0.05f + (float)rng_uniform(&r0);
        for (int i = 0; i < 3; i++)
            qbuf[3 * r + i] = (float)(qbuf[3 * r + i] / s);
    }
    dnn_trainer_t *t = dnn_trainer_new(n, 5);
    CHECK(t);
    double l0;
    CHECK((soft ? dnn_loss_grad_soft(n, t, x, q, NULL, 5, &l0, NULL)
                : dnn_loss_grad(n, t, x, y, 5, &l0, NULL)) == 0);
    /* Copy the analytic gradients before the probes overwrite them. */
    float *gw[3], *gb[3];
    for (int l = 0; l < 3; l++) {
        size_t nw = (size_t)dims[l] * dims[l + 1];
        gw[l] = malloc(sizeof(float) * nw);
        gb[l] = malloc(sizeof(float) * (size_t)dims[l + 1]);
        memcpy(gw[l], dnn_trainer_grad_w(t, l), sizeof(float) * nw);
        memcpy(gb[l], dnn_trainer_grad_b(t, l), sizeof(float) * (size_t)dims[l + 1]);
    }
    const float h = 2e-3f;
    double worst = 0;
    for (int l = 0; l < 3; l++) {
        size_t nw = (size_t)dims[l] * dims[l + 1];
        for (size_t i = 0; i < nw + (size_t)dims[l + 1]; i++) {
            float *p = i < nw ? &n->W[l][i] : &n->b[l][i - nw];
            float g = i < nw ? gw[l][i] : gb[l][i - nw];
            float keep = *p;
            *p = keep + h;
            double lp = loss_of(n, t, x, y, q, 5);
            *p = keep - h;
            double lm = loss_of(n, t, x, y, q, 5);
            *p = keep;
            double num = (lp - lm) / (2 * h);
            double err = fabs(num - g) / fmax(1e-3, fabs(num) + fabs(g));
            worst = err > worst ? err : worst;
        }
    }
    for (int l = 0; l < 3; l++) {
        free(gw[l]);
        free(gb[l]);
    }
    dnn_trainer_free(t);
    dnn_free(n);
    /* float32 central differences: relative agreement to a few 1e-3 (ReLU kinks aside). */
    if (worst >= 2e-2)
        printf("  worst relative gradient error %g\n", worst);
    CHECK(worst < 2e-2);
}

static void test_gradient_relu(void) { gradcheck(DNN_RELU, 0); }
static void test_gradient_sigmoid(void) { gradcheck(DNN_SIGMOID, 0); }
static void test_soft_gradient_relu(void) { gradcheck(DNN_RELU, 1); }
static void test_soft_gradient_sigmoid(void) { gradcheck(DNN_SIGMOID, 1); }

/* Soft targets by hand (lib/dnn/dnn.h: loss -sum q log p, gradient at the logits p - q): the
 * softmax regression of test_train_step_by_hand, W = (0.5, -0.5), x = 2, on q = (0.3, 0.7):
 * z = (1, -1), p0 = 1 / (1 + e^-2) = 0.8807971, loss = -(0.3 log p0 + 0.7 log (1 - p0)) =
 * 1.5269280, g_z = (p0 - 0.3, 0.3 - p0), g_W = 2 g_z, g_b = g_z; the arg max of p (class 0)
 * is not that of q (class 1), and a step moves W as v = -lr (g + l2 W). */
static void test_soft_by_hand(void)
{
    dnn_trainer_t *t;
    dnn_t *n = by_hand_net(&t);
    CHECK(n);
    float x = 2.0f, q[2] = {0.3f, 0.7f};
    double loss, p0 = 1 / (1 + exp(-2.0));
    int correct = -1, y = 0;
    CHECK(dnn_loss_grad_soft(n, t, &x, q, NULL, 1, &loss, &correct) == 0);
    CHECK_NEAR(p0, 0.8807971, 1e-7);
    CHECK_NEAR(loss, 1.5269280, 1e-6);
    CHECK_NEAR(loss, -(0.3 * log(p0) + 0.7 * log(1 - p0)), 1e-6);
    CHECK(correct == 0); /* against arg max q */
    CHECK_NEAR(dnn_trainer_grad_w(t, 0)[0], 2 * (p0 - 0.3), 1e-6);
    CHECK_NEAR(dnn_trainer_grad_w(t, 0)[1], 2 * (0.3 - p0), 1e-6);
    CHECK_NEAR(dnn_trainer_grad_b(t, 0)[0], p0 - 0.3, 1e-6);
    CHECK_NEAR(dnn_trainer_grad_b(t, 0)[1], 0.3 - p0, 1e-6);
    CHECK(dnn_loss_grad_soft(n, t, &x, q, &y, 1, &loss, &correct) == 0);
    CHECK(correct == 1); /* against the label */
    CHECK(dnn_train_step_soft(n, t, &x, q, NULL, 1, 0.1f, 0.9f, 0.01f, &loss, NULL) == 0);
    CHECK_NEAR(n->W[0][0], 0.5 - 0.1 * (2 * (p0 - 0.3) + 0.01 * 0.5), 1e-6);
    CHECK_NEAR(n->W[0][1], -0.5 - 0.1 * (2 * (0.3 - p0) - 0.01 * 0.5), 1e-6);
    CHECK_NEAR(n->b[0][0], -0.1 * (p0 - 0.3), 1e-6);
    dnn_trainer_free(t);
    dnn_free(n);
}

/* A random 3-layer network, its inputs and labels, for the one-hot comparisons. */
static dnn_t *soft_net(float *x, int *y, int m, int K)
{
    int dims[4] = {6, 7, 5, K};
    dnn_t *n = dnn_create(3, dims, DNN_RELU, 2, 1, 1, NULL, 0);
    if (!n)
        return NULL;
    dnn_init_random(n, 9);
    rng_t r;
    rng_seed(&r, 21);
    for (int i = 0; i < 6 * m; i++)
        x[i] = (float)rng_normal(&r);
    for (int i = 0; i < m; i++)
        y[i] = (int)(rng_u64(&r) % (uint64_t)K);
    return n;
}

/* q = one-hot(y) is the hard loss: the same loss, hit count and every gradient bit for bit,
 * and the same weights after steps (dnn-train --teacher-weight 0 must equal plain training). */
static void test_soft_onehot_is_hard(void)
{
    enum { M = 9, K = 4 };
    float x[6 * M], q[M * K];
    int y[M];
    dnn_t *a = soft_net(x, y, M, K), *b = soft_net(x, y, M, K);
    CHECK(a && b);
    for (int r = 0; r < M; r++)
        for (int i = 0; i < K; i++)
            q[r * K + i] = i == y[r] ? 1.0f : 0.0f;
    dnn_trainer_t *ta = dnn_trainer_new(a, M), *tb = dnn_trainer_new(b, M);
    CHECK(ta && tb);
    double la, lb;
    int ca, cb;
    CHECK(dnn_loss_grad(a, ta, x, y, M, &la, &ca) == 0);
    CHECK(dnn_loss_grad_soft(b, tb, x, q, y, M, &lb, &cb) == 0);
    CHECK(memcmp(&la, &lb, sizeof la) == 0 && ca == cb);
    for (int l = 0; l < 3; l++) {
        CHECK(!memcmp(dnn_trainer_grad_w(ta, l), dnn_trainer_grad_w(tb, l),
                      sizeof(float) * (size_t)a->dims[l] * a->dims[l + 1]));
        CHECK(!memcmp(dnn_trainer_grad_b(ta, l), dnn_trainer_grad_b(tb, l),
                      sizeof(float) * (size_t)a->dims[l + 1]));
    }
    /* without y the hits are against arg max q: the labels again */
    CHECK(dnn_loss_grad_soft(b, tb, x, q, NULL, M, &lb, &cb) == 0 && cb == ca);
    for (int s = 0; s < 5; s++) {
        CHECK(dnn_train_step(a, ta, x, y, M, 0.05f, 0.9f, 1e-3f, &la, NULL) == 0);
        CHECK(dnn_train_step_soft(b, tb, x, q, y, M, 0.05f, 0.9f, 1e-3f, &lb, NULL) == 0);
        CHECK(memcmp(&la, &lb, sizeof la) == 0);
    }
    for (int l = 0; l < 3; l++)
        CHECK(!memcmp(a->W[l], b->W[l], sizeof(float) * (size_t)a->dims[l] * a->dims[l + 1]) &&
              !memcmp(a->b[l], b->b[l], sizeof(float) * (size_t)a->dims[l + 1]));
    dnn_trainer_free(ta);
    dnn_trainer_free(tb);
    dnn_free(a);
    dnn_free(b);
}

/* Targets that are no distribution are refused, nothing changed: a negative, NaN or infinite
 * value, a row summing to 1 +- 1e-3 (DNN_SOFT_TOL is 1e-4), a label outside the classes; a
 * row off by 1e-5 (float rounding of a mean of posteriors) is taken. */
static void test_soft_rejects(void)
{
    enum { M = 3, K = 4 };
    float x[6 * M], q[M * K];
    int y[M];
    dnn_t *n = soft_net(x, y, M, K);
    CHECK(n);
    dnn_trainer_t *t = dnn_trainer_new(n, M);
    CHECK(t);
    for (int i = 0; i < M * K; i++)
        q[i] = 0.25f;
    double loss = 0;
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M, &loss, NULL) == 0);
    float g0 = dnn_trainer_grad_w(t, 0)[0], w0 = n->W[0][0];
    const float bad[] = {-0.01f, NAN, INFINITY, -INFINITY};
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        q[K + 1] = bad[k]; /* row 1 */
        q[K + 2] = 0.5f - (isfinite(bad[k]) ? bad[k] : 0); /* still sums to 1 when finite */
        CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M, &loss, NULL) == DNN_EINVAL);
        CHECK(dnn_train_step_soft(n, t, x, q, NULL, M, 0.1f, 0, 0, &loss, NULL) == DNN_EINVAL);
        q[K + 1] = q[K + 2] = 0.25f;
    }
    q[2 * K] = 0.25f + 1e-3f;
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M, &loss, NULL) == DNN_EINVAL);
    q[2 * K] = 0.25f - 1e-3f;
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M, &loss, NULL) == DNN_EINVAL);
    CHECK(dnn_trainer_grad_w(t, 0)[0] == g0 && n->W[0][0] == w0);
    q[2 * K] = 0.25f + 1e-5f;
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M, &loss, NULL) == 0);
    q[2 * K] = 0.25f;
    y[1] = K;
    CHECK(dnn_loss_grad_soft(n, t, x, q, y, M, &loss, NULL) == DNN_EINVAL);
    y[1] = -1;
    CHECK(dnn_loss_grad_soft(n, t, x, q, y, M, &loss, NULL) == DNN_EINVAL);
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, M + 1, &loss, NULL) == DNN_EINVAL);
    CHECK(dnn_loss_grad_soft(n, t, x, q, NULL, 0, &loss, NULL) == DNN_EINVAL);
    dnn_trainer_free(t);
    dnn_free(n);
}

/* Four Gaussian blobs in 2-D, one class each: SGD must separate them completely. */
static void test_train_separable(void)
{
    int dims[3] = {2, 16, 4};
    dnn_t *n;
    CHECK((n = dnn_create(2, dims, DNN_RELU, 2, 0, 0, NULL, 0)) != NULL);
    dnn_init_random(n, 1);
    dnn_trainer_t *t = dnn_trainer_new(n, 32);
    dnn_work_t *w = dnn_work_new(n, 400);
    CHECK(t && w);
    enum { N = 400 };
    static float x[N * 2];
    static int y[N];
    rng_t r;
    rng_seed(&r, 11);
    const float cx[4] = {-2, 2, -2, 2}, cy[4] = {-2, -2, 2, 2};
    for (int i = 0; i < N; i++) {
        y[i] = i % 4;
        x[2 * i] = cx[y[i]] + 0.4f * (float)rng_normal(&r);
        x[2 * i + 1] = cy[y[i]] + 0.4f * (float)rng_normal(&r);
    }
    for (int e = 0; e < 20; e++)
        for (int b = 0; b < N; b += 32) {
            int m = N - b < 32 ? N - b : 32;
            CHECK(dnn_train_step(n, t, x + 2 * b, y + b, m, 0.1f, 0.9f, 0, NULL, NULL) == 0);
        }
    static float post[N * 4];
    CHECK(dnn_forward(n, w, x, N, post) == 0);
    int hit = 0;
    for (int i = 0; i < N; i++) {
        int best = 0;
        for (int k = 1; k < 4; k++)
            best = post[4 * i + k] > post[4 * i + best] ? k : best;
        hit += best == y[i];
    }
    CHECK(hit >= N - 2);
    dnn_work_free(w);
    dnn_trainer_free(t);
    dnn_free(n);
}

/* The same seed gives bit-identical weights after training. */
static void test_deterministic(void)
{
    float sum[2];
    for (int k = 0; k < 2; k++) {
        int dims[3] = {4, 8, 3};
        dnn_t *n;
        CHECK((n = dnn_create(2, dims, DNN_RELU, 2, 1, 0, NULL, 0)) != NULL);
        dnn_init_random(n, 5);
        dnn_trainer_t *t = dnn_trainer_new(n, 8);
        float x[32];
        int y[8];
        for (int i = 0; i < 32; i++)
            x[i] = sinf((float)i);
        for (int i = 0; i < 8; i++)
            y[i] = i % 3;
        for (int s = 0; s < 10; s++)
            dnn_train_step(n, t, x, y, 8, 0.05f, 0.9f, 1e-4f, NULL, NULL);
        sum[k] = 0;
        for (int i = 0; i < 32; i++)
            sum[k] += n->W[0][i] * (float)(i + 1);
        dnn_trainer_free(t);
        dnn_free(n);
    }
    CHECK(sum[0] == sum[1]);
}

static dnn_t *causal_net(void)
{
    int dims[4] = {13 * 11, 16, 16, 6};
    dnn_t *n;
    if (!(n = dnn_create(3, dims, DNN_RELU, 13, 10, 0, NULL, 0)))
        return NULL;
    dnn_init_random(n, 9);
    const char *names[6] = {"sil_1", "sil_2", "sil_3", "aa_1", "aa_2", "aa_3"};
    for (int i = 0; i < 6; i++)
        dnn_set_name(n, i, names[i]);
    for (int i = 0; i < dims[0]; i++) {
        n->in_mean[i] = 0.01f * (float)(i % 13);
        n->in_istd[i] = 1.5f;
    }
    return n;
}

static int read_file(const char *path, uint8_t **buf, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    *len = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    *buf = malloc(*len);
    size_t got = fread(*buf, 1, *len, f);
    fclose(f);
    return got == *len ? 0 : -1;
}

static void test_file_round_trip(void)
{
    dnn_t *n = causal_net();
    CHECK(n);
    char err[256];
    CHECK(dnn_save(n, tpath("m.model"), err, sizeof err) == 0);
    dnn_t *m;
    CHECK(dnn_load(tpath("m.model"), &m, err, sizeof err) == 0);
    CHECK(m->n_layers == 3 && m->dims[0] == 143 && m->dims[3] == 6);
    CHECK(m->ctx_back == 10 && m->ctx_fwd == 0 && m->n_feat == 13);
    CHECK(!strcmp(m->names[4], "aa_2"));
    for (int l = 0; l < 3; l++)
        CHECK(!memcmp(n->W[l], m->W[l], sizeof(float) * (size_t)n->dims[l] * n->dims[l + 1]));
    CHECK(!memcmp(n->in_istd, m->in_istd, sizeof(float) * 143));
    dnn_free(m);
    dnn_free(n);
}

static void test_corrupt_rejected(void)
{
    dnn_t *n = causal_net();
    CHECK(n);
    char err[256];
    CHECK(dnn_save(n, tpath("c.model"), err, sizeof err) == 0);
    dnn_free(n);
    uint8_t *b;
    size_t len;
    CHECK(read_file(tpath("c.model"), &b, &len) == 0);
    dnn_t *m = NULL;
    /* Truncated anywhere, including inside the header. */
    size_t cuts[] = {0, 4, 20, 40, len / 2, len - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof *cuts; i++) {
        CHECK(dnn_load_mem(b, cuts[i], &m, err, sizeof err) == DNN_EFORMAT);
        CHECK(m == NULL);
    }
    CHECK(strstr(err, "truncated"));
    /* A flipped weight byte: CRC. */
    b[len - 100] ^= 0x40;
    CHECK(dnn_load_mem(b, len, &m, err, sizeof err) == DNN_EFORMAT);
    CHECK(strstr(err, "CRC"));
    b[len - 100] ^= 0x40;
    CHECK(dnn_load_mem(b, len, &m, err, sizeof err) == 0);
    dnn_free(m);
    m = NULL;
    /* A huge layer width is refused before any allocation. */
    uint8_t *h = malloc(len);
    memcpy(h, b, len);
    h[36 + 4] = 0xff, h[36 + 5] = 0xff, h[36 + 6] = 0xff, h[36 + 7] = 0x7f;
    CHECK(dnn_load_mem(h, len, &m, err, sizeof err) == DNN_EFORMAT);
    /* Bad magic, version. */
    memcpy(h, b, len);
    h[0] = 'X';
    CHECK(dnn_load_mem(h, len, &m, err, sizeof err) == DNN_EFORMAT);
    memcpy(h, b, len);
    h[8] = 9;
    CHECK(dnn_load_mem(h, len, &m, err, sizeof err) == DNN_EFORMAT);
    CHECK(strstr(err, "version"));
    CHECK(dnn_load(tpath("missing.model"), &m, err, sizeof err) == DNN_EIO);
    free(h);
    free(b);
}

/* The streaming stacker equals offline stacking, frame by frame, both context kinds. */
static void test_streaming_equals_offline(void)
{
    for (int two = 0; two < 2; two++) {
        int back = two ? 5 : 10, fwd = two ? 5 : 0;
        int dims[3] = {13 * (back + 1 + fwd), 4, 3};
        dnn_t *n;
        CHECK((n = dnn_create(2, dims, DNN_RELU, 13, back, fwd, NULL, 0)) != NULL);
        enum { T = 23 };
        float feats[T * 13];
        for (int i = 0; i < T * 13; i++)
            feats[i] = (float)i;
        dnn_ctx_t *c = dnn_ctx_new(n);
        float a[13 * 11], b[13 * 11];
        int t = 0;
        for (int i = 0; i < T; i++)
            if (dnn_ctx_push(c, feats + 13 * i, a)) {
                dnn_stack(n, feats, T, t++, b);
                CHECK(!memcmp(a, b, sizeof(float) * (size_t)dims[0]));
            }
        CHECK(t == T - fwd);
        while (dnn_ctx_flush(c, a)) {
            dnn_stack(n, feats, T, t++, b);
            CHECK(!memcmp(a, b, sizeof(float) * (size_t)dims[0]));
        }
        CHECK(t == T);
        dnn_ctx_free(c);
        dnn_free(n);
    }
}

/* Sec. 4.1: no lookahead. Changing frames after t never changes frame t's posteriors. */
static void test_causal_ignores_future(void)
{
    dnn_t *n = causal_net();
    CHECK(n);
    dnn_work_t *w = dnn_work_new(n, 1);
    enum { T = 30 };
    float feats[T * 13], x[143], p1[T][6], p2[6];
    rng_t r;
    rng_seed(&r, 2);
    for (int i = 0; i < T * 13; i++)
        feats[i] = (float)rng_normal(&r);
    dnn_ctx_t *c = dnn_ctx_new(n);
    for (int t = 0; t < T; t++) {
        CHECK(dnn_ctx_push(c, feats + 13 * t, x) == 1); /* ready at once: no lookahead */
        dnn_forward(n, w, x, 1, p1[t]);
    }
    for (int t = 0; t < T; t++) {
        float g[T * 13];
        memcpy(g, feats, sizeof g);
        for (int i = (t + 1) * 13; i < T * 13; i++)
            g[i] = (float)rng_normal(&r) * 5;
        dnn_stack(n, g, T, t, x);
        dnn_forward(n, w, x, 1, p2);
        CHECK(!memcmp(p1[t], p2, sizeof p2));
    }
    /* ... while changing a past frame does (the network sees its context). */
    feats[13 * 20] += 3;
    dnn_stack(n, feats, T, 25, x);
    dnn_forward(n, w, x, 1, p2);
    CHECK(memcmp(p1[25], p2, sizeof p2));
    dnn_ctx_free(c);
    dnn_work_free(w);
    dnn_free(n);
}

int main(void)
{
    openblas_set_num_threads(1);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/test_dnn.XXXXXX");
    if (!mkdtemp(tmpdir))
        return 1;
    RUN(test_forward_hand_computed);
    RUN(test_softmax_large_logits);
    RUN(test_train_step_by_hand);
    RUN(test_gradient_relu);
    RUN(test_gradient_sigmoid);
    RUN(test_soft_gradient_relu);
    RUN(test_soft_gradient_sigmoid);
    RUN(test_soft_by_hand);
    RUN(test_soft_onehot_is_hard);
    RUN(test_soft_rejects);
    RUN(test_train_separable);
    RUN(test_deterministic);
    RUN(test_file_round_trip);
    RUN(test_corrupt_rejected);
    RUN(test_streaming_equals_offline);
    RUN(test_causal_ignores_future);
    unlink(tpath("m.model"));
    unlink(tpath("c.model"));
    rmdir(tmpdir);
    CHECK_EXIT();
}
