/* CNN inference: a TFLite model (lib/tflite) run by XNNPACK's subgraph API, single-threaded.
 *
 * cnn_create() turns the model's main subgraph into one XNNPACK subgraph: fp16 constants
 * (DEQUANTIZE of FLOAT16 weights) are expanded to fp32 once, here; CONV_2D filters stay OHWI
 * and DEPTHWISE_CONV_2D filters [1,H,W,C*M], which is also what XNNPACK takes; activations are
 * NHWC in both; SAME padding is turned into explicit top/left/bottom/right amounts (TFLite's
 * rule: total max((out-1)*stride + (k-1)*dilation + 1 - in, 0), the odd one at the
 * bottom/right); fused activations become the node's clamp range; PAD takes its constant
 * paddings tensor; PRELU slopes become 1-D [C]. Every operator's output must have exactly the
 * shape TFLite's rules give from its inputs (batch and channels included; ADD's the broadcast of
 * its inputs'), since XNNPACK writes that much whatever the output says; an operator may not
 * write a constant; a result no operator reads is still computed, into a buffer of its own.
 *
 * Host operators: Debian's XNNPACK (2022) has no concatenation node, so CONCATENATION runs here
 * in C, and so do MUL (NumPy broadcast), STRIDED_SLICE (constant begin/end/strides, begin and end
 * masks; no ellipsis, new-axis or shrink masks) and MediaPipe's custom operators of the attention
 * face mesh (cnn_ops.h: Landmarks2TransformMatrix, TransformTensorBilinear, TransformLandmarks,
 * version 2, their FlexBuffers options checked; any other custom name is refused), and the
 * RESHAPEs whose results only feed host operators or leave the model. The net is an ordered
 * sequence of segments: XNNPACK runtimes with host operators between them. An XNNPACK operator
 * runs in the first segment after all it reads exists (a host result is there for the segment
 * after the one its host operator follows); a host operator runs right after the last segment
 * that makes one of its inputs (or before the first). A tensor one segment makes and a later
 * segment or a host operator reads is an external output of the first and an external input of
 * the later; host results are external inputs. A model with host operators only at its end is
 * one segment, as before (MediaPipe's plain mesh and detector: byte-identical results).
 * Every host operator's output shape is checked against what its inputs and options make, as
 * for the XNNPACK nodes; a host operator reads only FLOAT32 data made before it.
 *
 * XNNPACK is initialised by the first cnn_create() and stays so for the life of the process.
 * A net runs on the calling thread only (no thread pool); one net must not run on two threads
 * at once.
 *
 * Ownership: the net copies every constant it uses, so the tfl_model_t may be freed once
 * cnn_create() returns. Input and output buffers belong to the net.
 *
 * lib/ convention: functions return CNN_OK (0) or a negative CNN_E* code with a one-line reason
 * in err (errsz bytes, may be NULL/0); nothing is printed. */
#ifndef AVFACE_CNN_H
#define AVFACE_CNN_H

#include <stddef.h>

#include "tflite/tflite.h"
#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define CNN_OK AVF_OK
#define CNN_EARG AVF_EARG                 /* bad argument (index out of range, NULL) */
#define CNN_EUNSUPPORTED AVF_EUNSUPPORTED /* an operator, type or shape this runner cannot handle */
#define CNN_EXNN AVF_EEXTERNAL            /* XNNPACK refused (its status is in the message) */
#define CNN_ENOMEM AVF_ENOMEM

/* The memory budget of one net (issue 12): the elements of all its tensors (activations and
 * constants, fp32) together, checked from the model's shapes before anything is allocated:
 * 2^27 floats = 512 MiB. MediaPipe's face landmark model holds 4.6 M, its detector 2.7 M, the
 * attention mesh 6.3 M (24 MiB). A build may lower it (-DCNN_MAX_ELEMENTS=N, a multiple of
 * 2^20: the refusal names N >> 20 M values); only the fuzz target tests/fuzz/fuzz_cnn.c does,
 * so that its executions stay cheap. The product and the unit tests use this value. */
#ifndef CNN_MAX_ELEMENTS
#define CNN_MAX_ELEMENTS (1u << 27)
#endif

typedef struct cnn_net cnn_net_t;

typedef struct {
    const char *name;          /* the TFLite tensor name (owned by the net) */
    int n_dims;
    int dims[TFL_MAX_DIMS];
    size_t count;              /* elements */
} cnn_shape_t;

/* Build the net (its XNNPACK runtimes and host operators) for model m (tfl_check_supported is called first; its message is
 * passed on). Every model input and output must be FLOAT32 with a fully known shape.
 * On success *out is a new net (cnn_destroy); returns CNN_OK, CNN_EUNSUPPORTED naming the
 * operator index and what is wrong (or the tensors over CNN_MAX_ELEMENTS), CNN_EXNN with the failing XNNPACK call, or CNN_ENOMEM;
 * on failure *out is NULL. */
int cnn_create(const tfl_model_t *m, cnn_net_t **out, char *err, size_t errsz);

/* As cnn_create, but only the model outputs i with want[i] set (want has cnn_n_outputs entries;
 * NULL: all) are computed, with the operators they need; the operators only other outputs need
 * are not run, and those outputs' buffers stay zero (the attention mesh without its eye and iris
 * sub-networks). The whole file is still checked (tfl_check_supported, the data-flow rules);
 * the operators not run are not planned, so their options and shapes are not checked. */
int cnn_create_some(const tfl_model_t *m, const uint8_t *want, cnn_net_t **out, char *err,
                    size_t errsz);

/* Release everything the net owns; NULL is a no-op. */
void cnn_destroy(cnn_net_t *net);

int cnn_n_inputs(const cnn_net_t *net);
int cnn_n_outputs(const cnn_net_t *net);
/* Shape of model input/output i (0 <= i < count); a zero shape for a bad index. */
cnn_shape_t cnn_input_shape(const cnn_net_t *net, int i);
cnn_shape_t cnn_output_shape(const cnn_net_t *net, int i);

/* The net's buffer for input i (NHWC, shape as cnn_input_shape), to fill before cnn_run;
 * NULL for a bad index. It stays valid for the net's life. */
float *cnn_input(cnn_net_t *net, int i);
/* The net's buffer holding output i after cnn_run (row-major in the TFLite shape); NULL for
 * a bad index. Overwritten by the next cnn_run. */
const float *cnn_output(const cnn_net_t *net, int i);

/* Run the model on the current input buffers: each segment, then the host operators after it.
 * CNN_OK or CNN_EXNN. */
int cnn_run(cnn_net_t *net, char *err, size_t errsz);

/* IEEE 754 binary16 bit pattern to float (all values, subnormals, inf, NaN). */
float cnn_half_to_float(unsigned short h);

#endif
