/* libFuzzer target: the acoustic model loader (schemas/acoustic-model.md) on arbitrary bytes.
 * The trailing CRC is fixed up first so that mutated inputs reach the structural checks behind
 * it. Whatever the loader accepts must run safely: the streaming stacker and a forward pass. */
// fuzz-link: lib/dnn/*.c lib/util/rng.c lib/util/quat.c lib/util/geom.c -lopenblas
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "dnn/dnn.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *b = malloc(size + 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    if (size >= 4) {
        uint32_t c = (uint32_t)crc32(0, b, (uInt)(size - 4));
        memcpy(b + size - 4, &c, 4); /* little-endian hosts, as the format */
    }
    dnn_t *net = NULL;
    char err[256];
    if (dnn_load_mem(b, size, &net, err, sizeof err) == 0) {
        dnn_work_t *w = dnn_work_new(net, 1);
        dnn_ctx_t *c = dnn_ctx_new(net);
        float *frame = calloc((size_t)net->n_feat, sizeof(float));
        float *x = calloc((size_t)dnn_inputs(net), sizeof(float));
        float *post = calloc((size_t)dnn_classes(net), sizeof(float));
        if (w && c && frame && x && post) {
            for (int i = 0; i < 3; i++)
                if (dnn_ctx_push(c, frame, x))
                    dnn_forward(net, w, x, 1, post);
            while (dnn_ctx_flush(c, x))
                dnn_forward(net, w, x, 1, post);
        }
        free(frame);
        free(x);
        free(post);
        dnn_ctx_free(c);
        dnn_work_free(w);
        dnn_free(net);
    }
    free(b);
    return 0;
}
