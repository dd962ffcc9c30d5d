/* libFuzzer target: the TFLite reader on arbitrary bytes; whatever it accepts must point only
 * inside the bytes it was given, and the supported-set check must run on it without harm. */
// fuzz-link: lib/tflite/tflite.c
#include <stdlib.h>
#include <string.h>

#include "tflite/tflite.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* A private, exactly sized and aligned copy: ASan then catches any read past the end. */
    uint8_t *b = malloc(size ? size : 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    char err[256];
    tfl_model_t m;
    if (tfl_parse(b, size, &m, err, sizeof err) != TFL_OK) {
        if (m.tensors || m.operators || m.n_tensors || !err[0])
            abort(); /* a failure leaves the model empty and says why */
        free(b);
        return 0;
    }
    const uint8_t *end = b + size;
    for (int i = 0; i < m.n_tensors; i++) {
        const tfl_tensor_t *t = &m.tensors[i];
        if (t->data && (t->data < b || t->data_len > (size_t)(end - t->data)))
            abort();
        if (t->n_dims < 0 || t->n_dims > TFL_MAX_DIMS)
            abort();
        size_t len = strlen(t->name); /* must stop inside the buffer */
        if (len && ((const uint8_t *)t->name < b || (const uint8_t *)t->name + len >= end))
            abort();
        (void)tfl_tensor_elements(t);
        (void)tfl_type_name(t->type);
    }
    for (int i = 0; i < m.n_operators; i++) {
        const tfl_operator_t *op = &m.operators[i];
        for (int k = 0; k < op->n_inputs; k++)
            if (op->inputs[k] < -1 || op->inputs[k] >= m.n_tensors)
                abort();
        for (int k = 0; k < op->n_outputs; k++)
            if (op->outputs[k] < 0 || op->outputs[k] >= m.n_tensors)
                abort();
        if (op->opt.n_new_shape > TFL_MAX_DIMS)
            abort();
        (void)strlen(op->custom_code);
        (void)tfl_op_name(op->opcode);
    }
    for (int i = 0; i < m.n_inputs; i++)
        if (m.inputs[i] < 0 || m.inputs[i] >= m.n_tensors)
            abort();
    for (int i = 0; i < m.n_outputs; i++)
        if (m.outputs[i] < 0 || m.outputs[i] >= m.n_tensors)
            abort();
    (void)strlen(m.description);
    if (tfl_check_supported(&m, err, sizeof err) != TFL_OK && !err[0])
        abort();
    tfl_free(&m);
    free(b);
    return 0;
}
