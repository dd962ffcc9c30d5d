/* libFuzzer target: the memory-buffer JPEG decoder as lib/capture/v4l2.c calls it for a webcam's
 * MJPEG frames, image_jpeg_decode_frame with the negotiated size (16x12, the seeds' size) into
 * the caller's buffer. A frame of another size, or one libjpeg cannot decode, must be refused
 * with a single printable line; one it decodes past (corrupt data, counted as warnings) must fill
 * every byte of the buffer, and nothing else: the buffer is malloc'd at exactly 16*12*3 bytes
 * for ASan, and decoded twice over two different fillings, which must agree. */
// fuzz-link: lib/image/jpeg_read.c lib/image/png_read.c -lpng -ljpeg
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_support.h"

enum { W = 16, H = 12, N = W * H * 3 };

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *a = malloc(N), *b = malloc(N);
    if (!a || !b)
        abort();
    memset(a, 0x00, N);
    memset(b, 0xff, N);
    char err[512];
    int warnings = -1;
    err[0] = 0;
    int rc = image_jpeg_decode_frame(data, size, "the frame", W, H, a, &warnings, err, sizeof err);
    if (rc > 0 || warnings < 0)
        abort();
    if (rc == IMAGE_OK) {
        if (image_jpeg_decode_frame(data, size, "the frame", W, H, b, NULL, err, sizeof err) ||
            memcmp(a, b, N))
            abort(); /* bytes left unwritten, or a decode that depends on more than its input */
    } else {
        if (rc != IMAGE_EFORMAT && rc != IMAGE_ENOMEM)
            abort();
        fuzz_check_one_line(err);
    }
    free(a);
    free(b);
    return 0;
}
