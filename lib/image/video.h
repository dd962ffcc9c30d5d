/* Video files frame by frame as 8-bit RGB, through OpenCV's VideoCapture (FFmpeg backend):
 * lib/image/cv_video.cpp. Only the pictures; sound is not read here.
 *
 * lib/ convention: functions return IMAGE_OK (0) / 1, or a negative IMAGE_E* code (image.h)
 * with a one-line message in err (errsz bytes); nothing is printed. */
#ifndef AVFACE_VIDEO_H
#define AVFACE_VIDEO_H

#include <stddef.h>
#include <stdint.h>

#include "image/image.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct image_video image_video_t;

/* Open a video file, or an image sequence given as a printf pattern ("color/%06d.png"). *v is a new handle (image_video_close); *width, *height the frame size,
 * *fps the nominal frame rate (0 when the container gives none). IMAGE_OK, IMAGE_EIO (missing
 * or not a video OpenCV can decode), IMAGE_ENOMEM. */
int image_video_open(const char *path, image_video_t **v, int *width, int *height, double *fps,
                     char *err, size_t errsz);
/* Decode the next frame into rgb (caller's width*height*3 bytes, rows top to bottom).
 * Returns 1 for a frame, 0 at the end of the file, IMAGE_EFORMAT when a frame's size
 * changes. */
int image_video_next_rgb(image_video_t *v, uint8_t *rgb, char *err, size_t errsz);
/* Close the file and free the handle; NULL is a no-op. */
void image_video_close(image_video_t *v);

#ifdef __cplusplus
}
#endif

#endif
