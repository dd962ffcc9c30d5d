/* lib/image's private joints behind image_png_read_*: the JPEG file reader (jpeg_read.c) for
 * files with the JPEG signature, and the OpenCV reader (cv_image.cpp) for other files that are
 * not PNG; same contracts and size budget as the public readers in image.h. */
#ifndef AVFACE_IMAGE_INTERNAL_H
#define AVFACE_IMAGE_INTERNAL_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Decode the JPEG file open at fp (from its current offset; path names it in messages) as 8-bit
 * RGB into *rgb (malloc'd, caller frees; NULL on failure). The header's size is checked
 * (image_check_size) before decoding. Strict: the first warning of libjpeg (a premature end,
 * corrupt data) refuses the file, with libjpeg's text as the reason (jpeg_read.c says why).
 * IMAGE_OK, IMAGE_EFORMAT (damaged, CMYK, too large), IMAGE_ENOMEM. fp stays open. */
int image_jpeg_read_rgb(FILE *fp, const char *path, int *width, int *height, uint8_t **rgb,
                        char *err, size_t errsz);

int image_cv_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                      size_t errsz);
int image_cv_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                      size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
