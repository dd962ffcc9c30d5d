/* libFuzzer target: image files that are not PNG (JPEG, BMP, TIFF, WebP, netpbm...) through
 * lib/image's public readers, image_png_read_rgb and image_png_read_u16, which hand JPEGs to
 * jpeg_read.c (libjpeg, strict: the first warning refuses the file), TIFFs to tiff_read.c
 * (libtiff), the formats of png_read.c's opencv_format to the OpenCV fallback (cv_image.cpp,
 * C++) and refuse the rest: what kinect-grab --replay (lib/recording) and facemesh-info
 * read as colour frames. The 16-bit reader refuses every JPEG. The input is an in-memory file (memfd), read by path.
 * Whatever is accepted must keep image.h's promises: a size within the budget (sides at most
 * IMAGE_MAX_SIDE, at most IMAGE_MAX_PIXELS pixels), a buffer of exactly that many pixels (every
 * byte read, so that ASan sees a short one); every refusal a single printable line. */
// fuzz-link: lib/image/png_read.c lib/image/jpeg_read.c lib/image/tiff_read.c lib/image/cv_image.cpp -lpng -ljpeg -ltiff -lopencv_imgcodecs -lopencv_imgproc -lopencv_core
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define FUZZ_REAL_CV_IMAGE
#include "fuzz_support.h"

/* One reader's result: only IMAGE_OK or a negative IMAGE_E* code; on success a picture within
 * the limits image.h states and a buffer of its bytes (each read, so that ASan sees them all),
 * freed; on failure no buffer and a one-line printable message (the path is ours). */
static void check_read(int rc, int w, int h, void *buf, size_t bytes_per_pixel, const char *err)
{
    if (rc > 0)
        abort();
    if (rc != IMAGE_OK) {
        if (buf)
            abort();
        fuzz_check_one_line(err);
        return;
    }
    if (w < 1 || h < 1 || w > IMAGE_MAX_SIDE || h > IMAGE_MAX_SIDE ||
        (long long)w * h > (long long)IMAGE_MAX_PIXELS || !buf)
        abort();
    unsigned s = 0;
    const uint8_t *p = buf;
    for (size_t i = 0; i < (size_t)w * h * bytes_per_pixel; i++)
        s += p[i];
    (void)s;
    free(buf);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[64];
    int fd = fuzz_memfd(data, size, path, sizeof path);
    if (fd < 0)
        return 0;
    char err[512];
    int w = 0, h = 0;
    uint8_t *rgb = NULL;
    err[0] = 0;
    int rc = image_png_read_rgb(path, &w, &h, &rgb, err, sizeof err);
    check_read(rc, w, h, rgb, 3, err);
    uint16_t *v = NULL;
    err[0] = 0;
    rc = image_png_read_u16(path, &w, &h, &v, err, sizeof err);
    check_read(rc, w, h, v, 2, err);
    close(fd);
    return 0;
}
