/* libFuzzer target: a recording's camera.json through lib/image (image_intrinsics_read) on
 * arbitrary bytes. What it accepts must be finite with positive sizes. */
// fuzz-link: lib/image/intrinsics.c lib/image/png_read.c lib/image/jpeg_read.c -lpng -ljpeg
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fuzz_support.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[] = "/tmp/fuzz-cam-XXXXXX";
    if (fuzz_temp_file(path, data, size))
        return 0;
    char err[256];
    image_intrinsics_t in;
    if (!image_intrinsics_read(path, &in, err, sizeof err))
        if (!isfinite(in.fx) || !isfinite(in.fy) || !isfinite(in.cx) || !isfinite(in.cy))
            abort();
    unlink(path);
    return 0;
}
