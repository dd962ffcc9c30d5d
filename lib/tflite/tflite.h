/* TensorFlow Lite model files: a reader of the TFLite flatbuffer schema (tensorflow/lite/
 * schema/schema.fbs, file identifier "TFL3"), written for avface so that facemark can hand
 * MediaPipe's face detector and face mesh CNNs to XNNPACK without TensorFlow.
 *
 * What is read: the main subgraph (subgraph 0) — its tensors (name, element type, shape,
 * constant data), its operators in execution order (builtin code, input/output tensor
 * indices, the builtin options of the operators avface can run) and its input/output tensors.
 * Quantisation parameters, signatures, metadata and further subgraphs are not read.
 *
 * Hostile files: every offset, vtable, vector length and string is checked against the buffer
 * before it is followed, every tensor/buffer/opcode index against its table, and int32
 * vectors must be 4-byte aligned as every flatbuffer writer leaves them; anything else fails
 * with TFL_EFORMAT. Memory is a fixed amount per tensor and per operator entry of the file
 * (a few dozen bytes for each 4-byte entry), never per shared or repeated vector.
 *
 * Zero copy: tensor names, int32 index vectors and constant tensor data point into the model
 * bytes, which tfl_parse() borrows from the caller and tfl_load() owns.
 *
 * lib/ convention: functions return TFL_OK (0) or a negative TFL_E* code and write a one-line
 * reason into the caller's err buffer (errsz bytes, may be NULL/0); nothing is printed. */
#ifndef AVFACE_TFLITE_H
#define AVFACE_TFLITE_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* lib/util/err.h's codes under this module's names. */
#define TFL_OK AVF_OK
#define TFL_EIO AVF_EIO                   /* open/read failed (errno text in the message) */
#define TFL_EFORMAT AVF_EFORMAT           /* not a TFLite flatbuffer, truncated, or inconsistent */
#define TFL_ENOMEM AVF_ENOMEM
#define TFL_EUNSUPPORTED AVF_EUNSUPPORTED /* valid model that avface cannot run (tfl_check_supported) */

/* TensorType of schema.fbs (values as stored). */
enum {
    TFL_FLOAT32 = 0, TFL_FLOAT16 = 1, TFL_INT32 = 2, TFL_UINT8 = 3, TFL_INT64 = 4,
    TFL_STRING = 5, TFL_BOOL = 6, TFL_INT16 = 7, TFL_COMPLEX64 = 8, TFL_INT8 = 9,
    TFL_FLOAT64 = 10, TFL_COMPLEX128 = 11, TFL_UINT64 = 12, TFL_RESOURCE = 13,
    TFL_VARIANT = 14, TFL_UINT32 = 15, TFL_UINT16 = 16, TFL_INT4 = 17, TFL_BFLOAT16 = 18,
};

/* BuiltinOperator codes of the operators avface runs (schema.fbs values). */
enum {
    TFL_OP_ADD = 0,
    TFL_OP_CONCATENATION = 2,
    TFL_OP_CONV_2D = 3,
    TFL_OP_DEPTHWISE_CONV_2D = 4,
    TFL_OP_DEQUANTIZE = 6,
    TFL_OP_MAX_POOL_2D = 17,
    TFL_OP_MUL = 18,
    TFL_OP_RELU = 19,
    TFL_OP_RESHAPE = 22,
    TFL_OP_CUSTOM = 32,
    TFL_OP_PAD = 34,
    TFL_OP_STRIDED_SLICE = 45,
    TFL_OP_PRELU = 54,
};

/* BuiltinOptions union member numbers (the operator's options_type). */
enum {
    TFL_OPT_NONE = 0, TFL_OPT_CONV_2D = 1, TFL_OPT_DEPTHWISE_CONV_2D = 2, TFL_OPT_POOL_2D = 5,
    TFL_OPT_CONCATENATION = 10, TFL_OPT_ADD = 11, TFL_OPT_RESHAPE = 17, TFL_OPT_MUL = 21,
    TFL_OPT_PAD = 22, TFL_OPT_STRIDED_SLICE = 32, TFL_OPT_DEQUANTIZE = 38,
};

enum { TFL_PAD_SAME = 0, TFL_PAD_VALID = 1 };
enum { TFL_ACT_NONE = 0, TFL_ACT_RELU = 1, TFL_ACT_RELU_N1_TO_1 = 2, TFL_ACT_RELU6 = 3,
       TFL_ACT_TANH = 4, TFL_ACT_SIGN_BIT = 5 };

#define TFL_MAX_DIMS 8 /* tensors and reshape targets of higher rank are rejected */

typedef struct {
    const char *name;     /* NUL-terminated, "" when the file names none */
    int type;             /* TFL_FLOAT32 ... (an unknown value is kept as read) */
    int n_dims;           /* 0 for a scalar or when the file gives no shape */
    int32_t dims[TFL_MAX_DIMS]; /* as stored; may be -1 (unknown) or any value in a bad file */
    uint32_t buffer;      /* index into the model's buffers (0: none) */
    const uint8_t *data;  /* constant contents (little-endian), NULL when none */
    size_t data_len;      /* bytes at data */
    int is_variable;
} tfl_tensor_t;

/* Builtin options of the operators avface runs; fields an operator lacks keep the defaults
 * below. Defaults are schema.fbs's: padding SAME, strides 0, dilations 1, activation NONE. */
typedef struct {
    int padding;          /* TFL_PAD_* */
    int stride_w, stride_h;
    int dilation_w, dilation_h;
    int filter_w, filter_h; /* MAX_POOL_2D */
    int depth_multiplier;   /* DEPTHWISE_CONV_2D */
    int activation;         /* TFL_ACT_* fused after the operator */
    int axis;               /* CONCATENATION */
    int n_new_shape;        /* RESHAPE options' new_shape; -1 when the options give none */
    int32_t new_shape[TFL_MAX_DIMS];
    int begin_mask, end_mask, ellipsis_mask, new_axis_mask, shrink_axis_mask, offset; /* STRIDED_SLICE */
} tfl_options_t;

typedef struct {
    int opcode;           /* BuiltinOperator (TFL_OP_*; any other value as read) */
    int opcode_version;
    const char *custom_code; /* name of a CUSTOM operator, "" otherwise */
    int n_inputs, n_outputs;
    const int32_t *inputs;   /* tensor indices, -1 for an omitted optional input */
    const int32_t *outputs;  /* tensor indices, each in [0, n_tensors) */
    int options_type;        /* TFL_OPT_* union member stored in the file (0: none) */
    tfl_options_t opt;       /* decoded for the option types listed in TFL_OPT_* */
    const uint8_t *custom_options; /* a CUSTOM operator's options bytes (flexbuffers as MediaPipe
                                    * writes them; not decoded here), NULL when none */
    size_t custom_options_len;
} tfl_operator_t;

typedef struct {
    uint32_t version;        /* schema version (3 for current files) */
    const char *description; /* "" when absent */
    int n_subgraphs;         /* only subgraph 0 is described below */
    int n_buffers;
    int n_tensors;
    tfl_tensor_t *tensors;
    int n_operators;
    tfl_operator_t *operators;
    int n_inputs, n_outputs;
    const int32_t *inputs;   /* tensor indices of the subgraph's inputs */
    const int32_t *outputs;
    /* private */
    uint8_t *owned_;         /* the file bytes when tfl_load() read them */
    size_t size_;
} tfl_model_t;

/* Zero *m. */
void tfl_init(tfl_model_t *m);

/* Parse the len bytes at buf as a TFLite model into *m (which must be initialised or zeroed).
 * The model borrows buf: tensor names, index vectors and constant data point into it, so buf
 * must stay unchanged and alive until tfl_free(m). buf must be 4-byte aligned (malloc/mmap).
 * Returns TFL_OK, TFL_EFORMAT (the first problem found, with its byte offset where one
 * applies) or TFL_ENOMEM; on failure *m is left empty. */
int tfl_parse(const void *buf, size_t len, tfl_model_t *m, char *err, size_t errsz);

/* Read the file at path and parse it; the model owns the bytes. Returns as tfl_parse, or
 * TFL_EIO when the file cannot be read. */
int tfl_load(const char *path, tfl_model_t *m, char *err, size_t errsz);

/* Release what tfl_parse/tfl_load allocated and zero *m. Safe on an initialised model. */
void tfl_free(tfl_model_t *m);

/* Check that avface can run the model: every operator is one of ADD, CONCATENATION, CONV_2D,
 * DEPTHWISE_CONV_2D, DEQUANTIZE, MAX_POOL_2D, MUL, PAD, PRELU, RELU, RESHAPE, STRIDED_SLICE or
 * one of MediaPipe's custom operators Landmarks2TransformMatrix, TransformTensorBilinear and
 * TransformLandmarks (their options are checked by lib/cnn, which runs them) with the inputs and
 * outputs it needs, sane options (strides, dilations and pool sizes >= 1, a fused activation
 * that is a clamp) and the options table its opcode calls for; every constant tensor's data
 * size matches its type and shape. Returns TFL_OK, or TFL_EUNSUPPORTED naming the first
 * offending operator (index, opcode name and number) and what is wrong. */
int tfl_check_supported(const tfl_model_t *m, char *err, size_t errsz);

/* Name of a BuiltinOperator code ("CONV_2D"); "?" for codes above ROUND (116) or unknown —
 * messages print the number too. */
const char *tfl_op_name(int opcode);
/* Name of a TensorType ("FLOAT16"), "?" when unknown. */
const char *tfl_type_name(int type);
/* "SAME"/"VALID" and "NONE"/"RELU"/... ("?" for values outside the schema). */
const char *tfl_padding_name(int padding);
const char *tfl_activation_name(int activation);

/* Element count of t's shape: 1 for a scalar; -1 when a dimension is negative or the product
 * overflows int64. */
int64_t tfl_tensor_elements(const tfl_tensor_t *t);

#endif
