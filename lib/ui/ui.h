/* Showing frames to a person: an OpenCV highgui window, drawing on RGB images, and an MP4
 * writer with sound (bin/view). The window and drawing are in ui_cv.cpp, the only C++ here
 * besides lib/image; the MP4 writer runs the ffmpeg program (Debian's ffmpeg) in ui_mp4.c.
 *
 * Images are width*height RGB triples, rows top to bottom, 8-bit sRGB, caller-owned.
 * lib/ convention: nothing is printed; failures return a negative AVF_E* code (util/err.h; or NULL) with a
 * one-line message in the caller's err buffer. */
#ifndef AVFACE_UI_H
#define AVFACE_UI_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ui_window ui_window_t;

/* Open a resizable window titled title on the X display ($DISPLAY). Returns NULL with
 * a message in err when DISPLAY is unset or the display cannot be opened. */
ui_window_t *ui_window_open(const char *title, char *err, size_t errsz);
/* Show image rgb (width x height) and handle window events for up to wait_ms (>= 1).
 * Returns 1 while the window is open, 0 once the person closed it (window close button, q or
 * Esc): the caller stops showing but may carry on. */
int ui_window_show(ui_window_t *w, int width, int height, const uint8_t *rgb, int wait_ms);
/* Handle window events (repaints, keys, closing) for up to wait_ms without a new image: call
 * it now and then between pictures. Returns as ui_window_show. */
int ui_window_pump(ui_window_t *w, int wait_ms);
void ui_window_close(ui_window_t *w);

/* Drawing on an RGB image (clipped to it; colours as {r, g, b}). */
void ui_fill_rect(uint8_t *rgb, int width, int height, int x, int y, int w, int h,
                  const uint8_t color[3]);
void ui_circle(uint8_t *rgb, int width, int height, float x, float y, int radius,
               const uint8_t color[3]);
/* Text of height about scale * 22 px with its baseline's left end at (x, y). */
void ui_text(uint8_t *rgb, int width, int height, int x, int y, double scale, const char *text,
             const uint8_t color[3]);
/* Copy src (sw x sh) into dst (dw x dh) at (dx, dy) scaled to fit dw2 x dh2 (bilinear). */
void ui_blit(uint8_t *dst, int dw, int dh, int dx, int dy, int dw2, int dh2, const uint8_t *src,
             int sw, int sh);

typedef struct ui_mp4 ui_mp4_t;

/* Before any frame is taken: can an MP4 be written at path (its directory exists and is
 * writable, the ffmpeg program runs)? 0, or AVF_EIO with the reason in err. */
int ui_mp4_check(const char *path, char *err, size_t errsz);

/* An H.264 MP4 at path of width x height (even) images at fps, with 16 kHz mono sound: the
 * pictures go to an ffmpeg process as they come, the sound to a temporary file beside path;
 * ui_mp4_close muxes them into path. NULL with the reason in err (ffmpeg missing, path's
 * directory not writable, odd size). */
ui_mp4_t *ui_mp4_open(const char *path, int width, int height, double fps, char *err,
                      size_t errsz);
/* Append one picture. 0 or AVF_EIO (ffmpeg stopped: its first message in err). */
int ui_mp4_picture(ui_mp4_t *m, const uint8_t *rgb, char *err, size_t errsz);
/* Sound samples (full scale, [-1, 1]) placed at sample index at (16 kHz from the video's
 * start): a gap before them is filled with silence, an overlap is cut off. 0 or AVF_EIO. */
int ui_mp4_audio(ui_mp4_t *m, int64_t at, const float *samples, size_t n, char *err,
                 size_t errsz);
/* Finish: wait for the encoder, mux picture and sound into path (sound left out when none
 * came), remove the temporaries. Frees m whatever happens. 0 or AVF_EIO. */
int ui_mp4_close(ui_mp4_t *m, char *err, size_t errsz);
/* Remove the temporaries and the unfinished file, stop ffmpeg, free m (error exits). */
void ui_mp4_abort(ui_mp4_t *m);

#ifdef __cplusplus
}
#endif

#endif
