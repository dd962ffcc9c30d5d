/* The per-execution cost of a fuzz target (issue 12: long runs of slow targets take hours):
 * scripts/fuzz with FUZZ_TIME=N links a target against this main instead of libFuzzer's and
 * runs it as `TARGET N SEED...`: each seed once to warm up, then N times, each run on a copy of
 * exactly its size (as libFuzzer hands inputs over, so ASan still sees an overread), and
 * prints "MICROSECONDS us/exec BYTES B SEED" per seed. Same sanitizers as the fuzz build; the
 * figure is that build's, on whatever else the machine is doing. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
    if (argc < 3 || atoi(argv[1]) < 1) {
        fprintf(stderr, "usage: %s N SEED... (run each seed N times, print us/exec)\n", argv[0]);
        return 2;
    }
    if (LLVMFuzzerInitialize)
        LLVMFuzzerInitialize(&argc, &argv);
    int n = atoi(argv[1]);
    for (int k = 2; k < argc; k++) {
        FILE *f = fopen(argv[k], "rb");
        if (!f || fseek(f, 0, SEEK_END)) {
            fprintf(stderr, "%s: cannot read '%s'\n", argv[0], argv[k]);
            return 1;
        }
        long len = ftell(f);
        rewind(f);
        uint8_t *seed = malloc((size_t)len + 1);
        if (!seed || fread(seed, 1, (size_t)len, f) != (size_t)len)
            return 1;
        fclose(f);
        double t = 0;
        for (int i = 0; i <= n; i++) {
            uint8_t *copy = malloc(len ? (size_t)len : 1);
            if (!copy)
                return 1;
            memcpy(copy, seed, (size_t)len);
            double t0 = now_s();
            LLVMFuzzerTestOneInput(copy, (size_t)len);
            if (i) /* the first run warms up (caches, one-time set-up) */
                t += now_s() - t0;
            free(copy);
        }
        printf("%10.1f us/exec %8ld B %s\n", t / n * 1e6, len, argv[k]);
        fflush(stdout);
        free(seed);
    }
    return 0;
}
