/* lib/image's private joints: the OpenCV reader behind image_png_read_* for files that are not
 * PNG (cv_image.cpp), same contracts and size budget as the public readers in image.h. */
#ifndef AVFACE_IMAGE_INTERNAL_H
#define AVFACE_IMAGE_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

int image_cv_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                      size_t errsz);
int image_cv_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                      size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
