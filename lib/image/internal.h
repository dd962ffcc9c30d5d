/* lib/image's private joints behind image_png_read_*: the JPEG file reader (jpeg_read.c) for
 * files with the JPEG signature, the TIFF reader (tiff_read.c) for TIFF signatures, and the
 * OpenCV reader (cv_image.cpp) for the other formats png_read.c's opencv_format names; same
 * contracts and size budget as the public readers in image.h. */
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

/* Decode the first image of the TIFF file at path: 8-bit RGB (want16 = 0) or 16-bit
 * single-channel min-is-black samples (want16 = 1) into *out (malloc'd, caller frees; NULL on
 * failure). The size is checked (image_check_size) before any pixel is allocated; libtiff's
 * allocations are capped and its first error is the reason. IMAGE_OK, IMAGE_EFORMAT (damaged,
 * too large, not 16-bit grey for want16), IMAGE_ENOMEM. */
int image_tiff_read(const char *path, int want16, int *width, int *height, void **out,
                    char *err, size_t errsz);

int image_cv_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                      size_t errsz);
int image_cv_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                      size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
