/* libFuzzer target: wav2frames' input path (libsndfile parse, downmix, libsoxr resampling)
 * on arbitrary file bytes. */
// fuzz-link: lib/audio/audio_file.c -lsndfile -lsoxr
// fuzz-max-len: 16384
/* 16 KiB: every container's header and chunks, and two of the reader's 4096-frame blocks of
 * 16-bit mono; larger inputs only add samples to convert and resample (a 64 KiB 8 kHz stereo
 * WAV took 6.2 ms an execution against 2.6 ms at 16 KiB, and long runs grow inputs to the cap). */
#include <math.h>
#include <stdlib.h>

#include "audio/audio_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[256];
    audio_file_opts_t o = {size > 0 ? (int)(data[0] % 3) - 1 : -1};
    audio_file_t *a = audio_file_open_memory(data, size, &o, err, sizeof err);
    if (!a)
        return 0;
    float buf[1000];
    long total = 0, n;
    /* Bounded: a header may claim hours of audio; the fuzzer wants speed. */
    while (total < 2000000 && (n = audio_file_read(a, buf, 1000, err, sizeof err)) > 0) {
        for (long i = 0; i < n; i++)
            if (!isfinite(buf[i]))
                abort(); /* NaN must be reported, never passed on */
        total += n;
    }
    audio_file_close(a);
    return 0;
}
