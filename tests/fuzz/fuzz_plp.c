/* libFuzzer target: the PLP extractor on arbitrary bytes taken as float samples, pushed in
 * arbitrary chunks. Any input must give finite frames or PLP_ENONFINITE, never a crash, a NaN
 * out or a frame count other than the sample count implies. */
// fuzz-link: lib/plp/plp.c
// fuzz-max-len: 32770
/* 32770 bytes: 8192 samples, 49 frames, past the longest normalisation window drawn (37 frames)
 * and its re-sum; longer inputs only cost more FFTs per execution (the default cap of 64 KiB
 * doubled them in long runs, where inputs grow to the cap). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "plp/plp.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2)
        return 0;
    /* Byte 0: configuration (no-norm or a small window, so the ring wraps and re-sums).
     * Byte 1: seed of the chunk sizes. The rest: samples. */
    plp_config_t cfg = {data[0] % 8 == 0 ? 0 : 1 + data[0] % 37, data[0] % 3 == 0 ? 0 : data[0] % 41};
    uint32_t s = data[1] * 2654435761u + 1;
    data += 2;
    size -= 2;
    size_t n = size / sizeof(float);
    float *x = malloc(sizeof(float) * (n ? n : 1));
    memcpy(x, data, n * sizeof(float));
    plp_t *p = plp_open(&cfg, NULL, 0);
    if (!p)
        abort();
    size_t off = 0;
    int64_t frames = 0;
    int stopped = 0;
    while (off < n && !stopped) {
        s = s * 1664525u + 1013904223u;
        size_t len = (s >> 20) % 500;
        if (len > n - off)
            len = n - off;
        size_t done = 0;
        while (done < len) {
            size_t used;
            int rc = plp_push(p, x + off + done, len - done, &used);
            done += used;
            plp_frame_t fr;
            while (plp_pull(p, &fr)) {
                if (fr.index != frames++ || fr.normalised != (cfg.norm_window > 0))
                    abort();
                for (int j = 0; j < PLP_NCEPS; j++)
                    if (!isfinite(fr.coeffs[j]))
                        abort();
            }
            if (rc == PLP_ENONFINITE) {
                if (isfinite(x[off + done]))
                    abort();
                stopped = 1;
                break;
            }
            if (rc)
                abort();
        }
        off += done;
    }
    uint64_t total = plp_samples(p);
    if (total != off)
        abort();
    if ((int64_t)(total < PLP_WINDOW ? 0 : 1 + (total - PLP_WINDOW) / PLP_HOP) != frames)
        abort();
    plp_close(p);
    free(x);
    return 0;
}
