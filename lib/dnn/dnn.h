/* Fully connected acoustic model (paper Sec. 4.1): stacked PLP frames -> hidden layers (ReLU or
 * sigmoid) -> softmax over phone-state classes (the PSPP vector a_t of Sec. 5.2). The real-time
 * model stacks the current frame and the 10 before it (13 x 11 = 143 inputs, no lookahead);
 * the comparison model of Sec. 6.1.1 / Table 2 stacks +-5 frames.
 *
 * File format: schemas/acoustic-model.md; dnn_load validates every size before allocating.
 * Forward passes use OpenBLAS (cblas_sgemv for one frame, cblas_sgemm for a batch); training is
 * minibatch SGD with momentum on softmax cross-entropy, against hard labels or soft targets
 * (distillation), deterministic for a seed.
 * Errors: 0 or a negative DNN_E* code (= AVF_E*, lib/util/err.h); functions taking err/errsz leave a message there.
 * Nothing here prints or exits. */
#ifndef AVFACE_DNN_H
#define AVFACE_DNN_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* The module's names for lib/util/err.h's codes (issue 13: one code set). */
enum {
    DNN_OK = AVF_OK,
    DNN_ENOMEM = AVF_ENOMEM,
    DNN_EINVAL = AVF_EARG,      /* bad argument (sizes out of range, ...) */
    DNN_EIO = AVF_EIO,          /* cannot open/read/write the file (errno in the message) */
    DNN_EFORMAT = AVF_EFORMAT,  /* not a model file, unsupported version, bad sizes, truncated,
                                 * CRC, a non-finite value */
};

enum { DNN_RELU = 0, DNN_SIGMOID = 1 };

#define DNN_MAX_LAYERS 16      /* weight layers (hidden + output) */
#define DNN_MAX_DIM 16384      /* any layer width */
#define DNN_MAX_CONTEXT 50     /* frames back or forward */
#define DNN_MAX_FEAT 64        /* coefficients per input frame */
#define DNN_MAX_NAME 31        /* bytes of a class name */
#define DNN_MAX_PARAMS 100000000L /* weights + biases of a network: 400 MB of floats; the
                                   * paper's 143-7x2048-9304 net has 44.5 M (training needs
                                   * about 4 times the model's memory) */

/* A network. Owned by whoever created or loaded it; release with dnn_free. Weight layer l maps
 * dims[l] inputs to dims[l+1] outputs: W[l] is row-major dims[l+1] x dims[l], b[l] dims[l+1]. */
typedef struct {
    int n_layers;     /* weight layers: hidden layers + 1 */
    int dims[DNN_MAX_LAYERS + 1];
    int activation;   /* DNN_RELU or DNN_SIGMOID, for every hidden layer */
    int n_feat;       /* coefficients per frame (13 PLP) */
    int ctx_back;     /* frames before the current one (10 causal, 5 two-sided) */
    int ctx_fwd;      /* frames after it: the lookahead (0 causal, 5 two-sided) */
    float *in_mean;   /* dims[0]: input normalisation x' = (x - mean) * istd */
    float *in_istd;
    float *W[DNN_MAX_LAYERS];
    float *b[DNN_MAX_LAYERS];
    char (*names)[DNN_MAX_NAME + 1]; /* dims[n_layers] class names, e.g. "aa_1" */
} dnn_t;

/* Weights + biases of a network of n_layers weight layers with widths dims[0..n_layers] (no
 * limits checked; widths up to DNN_MAX_DIM cannot overflow). */
long dnn_param_count(int n_layers, const int *dims);

/* What dnn-train allocates, at most, for such a network with minibatches of `batch` frames
 * (issue 12: a size cap from the real allocations, not the file size): 4 copies of every
 * weight and bias (the network, the best sweep's, the trainer's gradient and momentum), 2 more
 * with `resume` (the checkpoint being loaded and its file bytes), the trainer's activations of
 * every layer and two deltas of the widest, and the forward scratch (2 of the widest), per
 * batch frame. In bytes; no limits checked (widths and layers within DNN_MAX_*, batch up to
 * 2^20 cannot overflow). */
double dnn_train_bytes(int n_layers, const int *dims, int batch, int resume);
/* The cap dnn-train holds dnn_train_bytes to, so that with its input data (about 3 times a
 * 10 MB input) it stays under 1 GB. */
#define DNN_TRAIN_MAX_BYTES (900.0 * 1024 * 1024)

/* A network with the given widths (dims[0] must be n_feat * (ctx_back + 1 + ctx_fwd)), zero
 * weights, identity normalisation and class names "c0", "c1", ...; the caller's (dnn_free).
 * NULL when a size is out of the DNN_MAX_* limits (DNN_MAX_PARAMS included, checked before
 * allocating) or out of memory, the reason in err (may be NULL). */
dnn_t *dnn_create(int n_layers, const int *dims, int activation, int n_feat, int ctx_back,
                  int ctx_fwd, char *err, size_t errsz);
void dnn_free(dnn_t *net);
/* Set class name i (truncated to DNN_MAX_NAME bytes). */
void dnn_set_name(dnn_t *net, int i, const char *name);
/* Random initial weights for ReLU (He) or sigmoid (Glorot) layers, zero biases; deterministic
 * for a seed. */
void dnn_init_random(dnn_t *net, uint64_t seed);
/* Number of classes (output width) and of input values. */
int dnn_classes(const dnn_t *net);
int dnn_inputs(const dnn_t *net);

/* Serialise to path (schemas/acoustic-model.md). DNN_EIO with the message in err. */
int dnn_save(const dnn_t *net, const char *path, char *err, size_t errsz);
/* Load a model with one call; validates magic, version, sizes (against the limits and the
 * file length, before allocating), the CRC, and that every normalisation value, weight and bias
 * is finite (the message names the first bad field, e.g. "W[2] element 17 is NaN"). *out is
 * the caller's. DNN_EIO / DNN_EFORMAT / DNN_ENOMEM with the message in err. */
int dnn_load(const char *path, dnn_t **out, char *err, size_t errsz);
/* The same from a buffer (the file's bytes); buf stays the caller's. */
int dnn_load_mem(const void *buf, size_t len, dnn_t **out, char *err, size_t errsz);

/* Scratch for forward passes of up to max_batch frames (one per thread). */
typedef struct dnn_work dnn_work_t;
dnn_work_t *dnn_work_new(const dnn_t *net, int max_batch);
void dnn_work_free(dnn_work_t *w);

/* Posteriors of n (<= max_batch) stacked raw input vectors x (n x dims[0], row-major; the
 * normalisation is applied here) into post (n x classes, each row sums to 1). n == 1 takes the
 * matrix-vector path. Returns 0 or DNN_EINVAL (n out of range). */
int dnn_forward(const dnn_t *net, dnn_work_t *w, const float *x, int n, float *post);

/* Stack the context of frame t of an utterance of n_frames frames (feats: n_frames x n_feat):
 * frames t - ctx_back .. t + ctx_fwd, oldest first, indices clamped to [0, n_frames - 1] (the
 * first and last frames repeat at the edges). out holds dims[0] values. */
void dnn_stack(const dnn_t *net, const float *feats, int n_frames, int t, float *out);

/* Streaming stacker: push frames one at a time; once a frame's context is complete (at once for
 * a causal model, ctx_fwd frames later for a two-sided one) its stacked input is ready. At the
 * start of a stream the first frame repeats backwards; dnn_ctx_flush repeats the last frame
 * forwards for the lookahead at the end. Results equal dnn_stack's. */
typedef struct dnn_ctx dnn_ctx_t;
dnn_ctx_t *dnn_ctx_new(const dnn_t *net);
void dnn_ctx_free(dnn_ctx_t *c);
/* Forget the stream (next push starts a new one). */
void dnn_ctx_reset(dnn_ctx_t *c);
/* Push one frame (n_feat values). Returns 1 and fills out (dims[0]) when the stacked input of
 * frame (pushed - 1 - ctx_fwd) is ready, else 0. */
int dnn_ctx_push(dnn_ctx_t *c, const float *frame, float *out);
/* At the end of a stream: returns 1 and fills out with the next frame still waiting for its
 * lookahead (the last frame repeated), 0 when none is left. Causal models never have one. */
int dnn_ctx_flush(dnn_ctx_t *c, float *out);

/* Minibatch SGD with momentum on softmax cross-entropy. */
typedef struct dnn_trainer dnn_trainer_t;
dnn_trainer_t *dnn_trainer_new(const dnn_t *net, int max_batch);
void dnn_trainer_free(dnn_trainer_t *t);
/* Mean cross-entropy of the batch (x: n raw stacked inputs, y: n class indices) and its
 * gradient with respect to every weight and bias, kept in the trainer (dnn_trainer_grad).
 * *correct (may be NULL) gets how many rows have the true class as arg max. Returns 0 or
 * DNN_EINVAL (n out of range, a label outside the classes). */
int dnn_loss_grad(const dnn_t *net, dnn_trainer_t *t, const float *x, const int *y, int n,
                  double *loss, int *correct);
/* dnn_loss_grad against soft targets (knowledge distillation, issue 16: a teacher's
 * posteriors): q is n x classes target distributions, row-major, each row >= 0 and summing to
 * 1 within DNN_SOFT_TOL. The loss is the mean over rows of -sum_c q_c log p_c (the class
 * posterior p clamped at 1e-30 as in dnn_loss_grad), its gradient at the logits (p - q) / n;
 * q = one-hot(y) gives dnn_loss_grad's loss and gradients bit for bit. y (may be NULL) only
 * counts: *correct gets how many rows have y[r] as the arg max, or without y the arg max of
 * q[r]. Returns 0 or DNN_EINVAL (n out of range, a label outside the classes, a q value that
 * is negative or not finite, a row whose sum is off 1 by more than DNN_SOFT_TOL), the trainer's
 * gradients then unchanged. */
#define DNN_SOFT_TOL 1e-4
int dnn_loss_grad_soft(const dnn_t *net, dnn_trainer_t *t, const float *x, const float *q,
                       const int *y, int n, double *loss, int *correct);
/* The gradients from the last dnn_loss_grad(_soft): of W[l] (like W[l]) and of b[l]. */
const float *dnn_trainer_grad_w(const dnn_trainer_t *t, int l);
const float *dnn_trainer_grad_b(const dnn_trainer_t *t, int l);
/* One step: dnn_loss_grad, then v = momentum v - lr (g + l2 W); W += v. */
int dnn_train_step(dnn_t *net, dnn_trainer_t *t, const float *x, const int *y, int n, float lr,
                   float momentum, float l2, double *loss, int *correct);
/* The same step on soft targets q (dnn_loss_grad_soft; y may be NULL); nothing changes when
 * it fails. */
int dnn_train_step_soft(dnn_t *net, dnn_trainer_t *t, const float *x, const float *q,
                        const int *y, int n, float lr, float momentum, float l2, double *loss,
                        int *correct);
/* The trainer's momentum buffers (for checkpoints): total floats, and a view of them. */
size_t dnn_trainer_state_size(const dnn_trainer_t *t);
float *dnn_trainer_state(dnn_trainer_t *t);

/* Copy the weights, biases and normalisation of src into dst of the same shape (DNN_EINVAL
 * otherwise). */
int dnn_copy_weights(dnn_t *dst, const dnn_t *src);

/* Weight averaging of two fine-tunes of one model: every weight and bias of dst becomes
 * (1 - alpha) dst + alpha src. The networks must have the same widths, context, activation and
 * input normalisation (a model and a fine-tune of it started with dnn-train --init share it);
 * alpha in [0, 1]. DNN_EINVAL otherwise, dst unchanged, with the mismatch in err. */
int dnn_mix_weights(dnn_t *dst, const dnn_t *src, double alpha, char *err, size_t errsz);

/* Add bias to the output-layer bias of every class named "sil" or "sil_N": the odds of the
 * summed sil posterior (the PSPP silence element) are multiplied by exp(bias), each other
 * class's posterior is scaled by one common factor (their ratios are kept). Returns how many
 * classes were shifted (0 when none is named sil). */
int dnn_shift_silence(dnn_t *net, double bias);

#endif
