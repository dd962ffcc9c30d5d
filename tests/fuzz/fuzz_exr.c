/* libFuzzer target: depth EXR reading through lib/image (OpenEXR's C API; data window checked
 * against the image budget before allocating) on arbitrary file bytes. Intrinsics it returns
 * must be finite (a NaN attribute reads as 0, unknown). */
// fuzz-link: lib/image/exr_depth.c lib/image/png_read.c lib/image/jpeg_read.c -lpng -ljpeg -lOpenEXRCore-3_1 -lImath-3_1
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fuzz_support.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[] = "/tmp/fuzz-exr-XXXXXX";
    if (fuzz_temp_file(path, data, size))
        return 0;
    char err[256];
    int w, h;
    uint16_t *mm;
    image_intrinsics_t in;
    if (!image_exr_read_depth_mm(path, &w, &h, &mm, &in, err, sizeof err)) {
        if ((long long)w * h > IMAGE_MAX_PIXELS)
            abort();
        if (!isfinite(in.fx) || !isfinite(in.fy) || !isfinite(in.cx) || !isfinite(in.cy))
            abort();
        unsigned s = 0;
        for (size_t i = 0; i < (size_t)w * h; i++)
            s += mm[i];
        (void)s;
        free(mm);
    }
    unlink(path);
    return 0;
}
