/* Image files: 8-bit RGB and 16-bit grey PNG through libpng, JPEG through libjpeg (files and
 * webcams' MJPEG frames, jpeg_read.c), other images through OpenCV (lib/image/cv_image.cpp, the
 * only C++ here), depth EXR through OpenEXR's C API, and the camera intrinsics that go with
 * them.
 *
 * Depth EXR layout (what image_exr_write_depth writes and image_exr_read_depth expects): one
 * scanline part, a single channel "Z" of 32-bit FLOAT holding the distance along the optical
 * axis in METRES, 0 where there is no reading, ZIP compression, and float attributes fx, fy, cx,
 * cy (pixels) when intrinsics are given. The reader also accepts HALF or UINT "Z" channels (and
 * a lone "Y" or "R" channel if there is no "Z").
 *
 * lib/ convention: functions return IMAGE_OK (0) or a negative IMAGE_E* code (lib/util/err.h's
 * AVF_E... values) with a one-line
 * message in err (errsz bytes); nothing is printed. Pixel buffers returned by readers are
 * malloc'd and owned by the caller (free()). */
#ifndef AVFACE_IMAGE_H
#define AVFACE_IMAGE_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IMAGE_OK AVF_OK
#define IMAGE_EIO AVF_EIO
#define IMAGE_EFORMAT AVF_EFORMAT
#define IMAGE_ENOMEM AVF_ENOMEM
#define IMAGE_EARG AVF_EARG

/* The memory budget of one image: what fits one COLOR frame (24 header bytes + 3 per pixel in
 * a 64 MiB payload, lib/frame FRAME_MAX_PAYLOAD; about 4729x4729), and at most IMAGE_MAX_SIDE
 * on a side. Readers check the size in the file's header against it before allocating any
 * pixel; writers and renderers before allocating theirs. */
#define IMAGE_MAX_PIXELS ((uint32_t)(((64u << 20) - 24u) / 3u))
#define IMAGE_MAX_SIDE 16384
/* IMAGE_OK when a width x height image fits the budget, else IMAGE_EFORMAT with "'what' is
 * WxH pixels: over the limit..." in err (what: a path or "--width x --height"). */
int image_check_size(const char *what, long long width, long long height, char *err,
                     size_t errsz);

/* Pinhole intrinsics in pixels (schemas/README.md image coordinates). */
typedef struct {
    int width, height;
    float fx, fy, cx, cy;
} image_intrinsics_t;

/* Write width*height RGB triples (rows top to bottom) as an 8-bit PNG. IMAGE_OK, IMAGE_EARG
 * (sizes) or IMAGE_EIO. */
int image_png_write_rgb(const char *path, int width, int height, const uint8_t *rgb,
                        char *err, size_t errsz);
/* Read a PNG (libpng), a JPEG (libjpeg, told by its FF D8 FF signature) or any other image
 * OpenCV reads as 8-bit RGB: *rgb (caller frees) of (*width)*(*height)*3 bytes. Grey, palette
 * and 16-bit images are converted, alpha dropped; CMYK JPEGs are refused. The header's size is
 * checked (image_check_size) before decoding. A JPEG with corrupt or missing data is refused
 * (libjpeg's first warning is the reason), not returned with grey rows. IMAGE_OK, IMAGE_EIO
 * (missing/unreadable), IMAGE_EFORMAT (not an image, damaged, too large; libpng's or libjpeg's
 * reason in the message), IMAGE_ENOMEM. Nothing is printed, the libraries' warnings included. */
int image_png_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                       size_t errsz);
/* 16-bit single-channel PNG (e.g. depth in mm), written and read exactly. The reader rejects
 * images that are not 16-bit single-channel with IMAGE_EFORMAT (every JPEG among them). */
int image_png_write_u16(const char *path, int width, int height, const uint16_t *v, char *err,
                        size_t errsz);
int image_png_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                       size_t errsz);

/* Decode one JPEG held in memory, jpeg[0..len) (a webcam's MJPEG frame; one without Huffman
 * tables decodes, libjpeg-turbo supplies the standard ones), of exactly width x height pixels,
 * as 8-bit RGB into rgb (the caller's, width*height*3 bytes; grey repeated into RGB). The header
 * is read first: a JPEG of another size is refused before a pixel is decoded. Corrupt data
 * libjpeg can decode past (a lost packet, extraneous bytes) is not an error: the frame decodes
 * (unreadable parts grey) and *warnings, when not NULL, counts libjpeg's warnings. what names
 * the data in messages ("/dev/video0's MJPEG frame"). IMAGE_OK, IMAGE_EARG (no data or buffer,
 * a size outside the image budget), IMAGE_EFORMAT (not a JPEG, damaged past decoding, another
 * size, CMYK; libjpeg's reason in the message), IMAGE_ENOMEM. Nothing is printed. */
int image_jpeg_decode_frame(const uint8_t *jpeg, size_t len, const char *what, int width,
                            int height, uint8_t *rgb, int *warnings, char *err, size_t errsz);

/* Write a depth EXR (layout above) from metres (0 = no reading). intr may be NULL; its width
 * and height are ignored. IMAGE_OK, IMAGE_EARG, IMAGE_EIO. */
int image_exr_write_depth(const char *path, int width, int height, const float *depth_m,
                          const image_intrinsics_t *intr, char *err, size_t errsz);
/* Read a depth EXR: *depth_m (caller frees), width*height metres. When intr is not NULL it gets
 * the size and the fx/fy/cx/cy attributes (0 where absent). The data window is checked
 * (image_check_size) before allocating. IMAGE_OK, IMAGE_EIO, IMAGE_EFORMAT (no usable
 * channel, tiled or deep file, too large), IMAGE_ENOMEM. */
int image_exr_read_depth(const char *path, int *width, int *height, float **depth_m,
                         image_intrinsics_t *intr, char *err, size_t errsz);
/* The same from/to Kinect-like millimetres (uint16, 0 = no reading): metres = mm / 1000 on
 * writing; on reading round(1000 m), with non-finite, negative or zero values giving 0 and
 * values over 65.535 m giving 65535. mm -> EXR -> mm is exact. */
int image_exr_write_depth_mm(const char *path, int width, int height, const uint16_t *mm,
                             const image_intrinsics_t *intr, char *err, size_t errsz);
int image_exr_read_depth_mm(const char *path, int *width, int *height, uint16_t **mm,
                            image_intrinsics_t *intr, char *err, size_t errsz);

/* Intrinsics as a one-line JSON object {"width":..,"height":..,"fx":..,"fy":..,"cx":..,"cy":..}
 * (the camera file of a recording directory). The reader takes those keys in any order, with
 * any whitespace, and fails with IMAGE_EFORMAT naming the first missing or bad key. */
int image_intrinsics_write(const char *path, const image_intrinsics_t *intr, char *err,
                           size_t errsz);
int image_intrinsics_read(const char *path, image_intrinsics_t *intr, char *err, size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
