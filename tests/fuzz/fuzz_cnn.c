/* libFuzzer target: TFLite execution through lib/cnn (issue 12): a mutated model, parsed by
 * lib/tflite and, when the supported-set check and cnn_create accept it, run by XNNPACK on an
 * input filled from the fuzzer's bytes. Whatever is built must stay inside the activation
 * budget (CNN_MAX_ELEMENTS, lowered for this target: below), have the shapes its model states,
 * and run without touching memory outside its buffers (ASan); a rejected model leaves no net
 * and says why in one line.
 * Seeds: the hand-made one-CONV models of tests/fuzz/corpus/tflite (a real 1.2 MB face model
 * runs for tens of ms and would starve the mutator).
 *
 * The budget here is the fuzz budget, not the product's: lib/cnn is built for this target with
 * CNN_MAX_ELEMENTS = 2^21 values (8 MiB; the fuzz-cflags line below, which scripts/fuzz passes
 * to the whole build), so a net over it is refused by the same code (cnn.c size_tensors) before
 * anything is allocated, and this target checks that refusal and everything under it. Why: with
 * the product's 2^27 (512 MiB), mutants soon reach nets of a few hundred MiB that take
 * 2.6-3.8 s an execution under ASan (most of it first touching their buffers), and the rate fell
 * from 17 000/s to under 400/s within 2 minutes (session 14): 10 M runs would take days. The
 * product budget stays: the shipped face models hold 2.7 M (detector), 4.6 M (mesh) and 6.3 M
 * (attention mesh) values (10-24 MiB), their largest tensor 0.4 M, and tests/unit/
 * test_cnn_budget.c checks the product value's boundary. Measured from seed 1 (240-300 s, nice
 * 19, load 3-5, beside another fuzz run): 2^20 (4 MiB) 7.4 M runs, ~30 000/s, cov 912 / ft 2066
 * at 2.7 M runs; 2^21 (8 MiB) 2.4 M runs, 6 500-8 000/s steady, cov 931 / ft 2252 at 2.4 M;
 * 2^22 (16 MiB) 2.7 M runs, falling to 3 000-4 000/s, cov 920 / ft 2245 at 2.7 M. 2^21 reached
 * the coverage of 2^22 at about twice its rate, with a rate that would finish 10 M in a session;
 * 2^20 was faster still but a little lower (one run each: the gap may be chance). */
// fuzz-cflags: -DCNN_MAX_ELEMENTS=2097152u
// fuzz-link: lib/cnn/cnn.c lib/cnn/cnn_ops.c lib/cnn/flexbuf.c lib/tflite/tflite.c -lXNNPACK -lpthread
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cnn/cnn.h"
#include "tflite/tflite.h"

#if CNN_MAX_ELEMENTS != (1u << 21)
#error "fuzz_cnn is built with the fuzz budget (its fuzz-cflags line, read by scripts/fuzz)"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* A private, exactly sized copy: ASan then catches any read past the end. */
    uint8_t *b = malloc(size ? size : 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    char err[256];
    tfl_model_t m;
    if (tfl_parse(b, size, &m, err, sizeof err) != TFL_OK) {
        free(b);
        return 0;
    }
    cnn_net_t *net = (cnn_net_t *)1;
    err[0] = 0;
    int rc = cnn_create(&m, &net, err, sizeof err);
    if (rc != CNN_OK) {
        if (net || !err[0] || strchr(err, '\n'))
            abort(); /* a refusal leaves no net and says why in one line */
    } else {
        size_t total = 0;
        /* each tensor counted once: one that is both an input and an output (or listed twice)
         * is one buffer of the budget (cnn_n_inputs/outputs are the model's lists, in order) */
        uint8_t *counted = calloc((size_t)m.n_tensors, 1);
        if (!counted)
            abort();
        for (int i = 0; i < cnn_n_inputs(net); i++) {
            cnn_shape_t s = cnn_input_shape(net, i);
            float *in = cnn_input(net, i);
            if (!in || !s.count)
                abort();
            total += counted[m.inputs[i]] ? 0 : s.count;
            counted[m.inputs[i]] = 1;
            /* the model's bytes again, as inputs: in[k] = b[(7k + i) % size] / 64 - 2, which
             * repeats every size elements, so the first period is computed (a step, not a
             * division, per element) and copied on (ASan checks every byte a memcpy writes; a
             * 128 M-element input took seconds an execution element by element) */
            size_t j = (size_t)i % size, period = s.count < size ? s.count : size;
            for (size_t k = 0; k < period; k++) {
                in[k] = (float)b[j] / 64.0f - 2.0f;
                j += 7;
                while (j >= size)
                    j -= size;
            }
            for (size_t done = period; done < s.count;) {
                size_t n = done < s.count - done ? done : s.count - done;
                memcpy(in + done, in, n * sizeof *in);
                done += n;
            }
        }
        for (int i = 0; i < cnn_n_outputs(net); i++) {
            cnn_shape_t s = cnn_output_shape(net, i);
            size_t count = 1;
            for (int d = 0; d < s.n_dims; d++)
                count *= (size_t)s.dims[d];
            if (!cnn_output(net, i) || count != s.count)
                abort(); /* the buffer the caller reads is the size the shape states */
            total += counted[m.outputs[i]] ? 0 : s.count;
            counted[m.outputs[i]] = 1;
        }
        free(counted);
        if (total > (size_t)CNN_MAX_ELEMENTS)
            abort();
        if (cnn_run(net, err, sizeof err) == CNN_OK) {
            volatile float sum = 0;
            for (int i = 0; i < cnn_n_outputs(net); i++) {
                const float *o = cnn_output(net, i);
                cnn_shape_t s = cnn_output_shape(net, i);
                float part = 0; /* summed here, stored once: not a volatile access an element */
                for (size_t k = 0; k < s.count; k++)
                    part += isnan(o[k]) ? 0.0f : o[k]; /* every output element is readable */
                sum += part;
            }
            (void)sum;
        }
        cnn_destroy(net);
    }
    tfl_free(&m);
    free(b);
    return 0;
}
