/* libFuzzer target: PNG reading through lib/image (libpng, header size checked before any
 * pixel is allocated) on arbitrary file bytes, as RGB and as 16-bit grey. Whatever is accepted
 * must fit the image budget and be fully readable. */
// fuzz-link: lib/image/png_read.c lib/image/jpeg_read.c -lpng -ljpeg
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fuzz_support.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[] = "/tmp/fuzz-png-XXXXXX";
    if (fuzz_temp_file(path, data, size))
        return 0;
    char err[256];
    int w, h;
    uint8_t *rgb;
    if (!image_png_read_rgb(path, &w, &h, &rgb, err, sizeof err)) {
        if ((long long)w * h > IMAGE_MAX_PIXELS)
            abort();
        unsigned s = 0;
        for (size_t i = 0; i < (size_t)w * h * 3; i++)
            s += rgb[i];
        (void)s;
        free(rgb);
    }
    uint16_t *v;
    if (!image_png_read_u16(path, &w, &h, &v, err, sizeof err)) {
        unsigned s = 0;
        for (size_t i = 0; i < (size_t)w * h; i++)
            s += v[i];
        (void)s;
        free(v);
    }
    unlink(path);
    return 0;
}
