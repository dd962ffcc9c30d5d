/* JPEG decoding through libjpeg(-turbo): the one JPEG decoder of the project, for JPEG files
 * (routed here by png_read.c ahead of OpenCV) and for webcams' MJPEG frames (lib/capture/v4l2.c).
 * Contracts in image.h (frames) and internal.h (files).
 *
 * Not through OpenCV: OpenCV decodes a whole image before anyone can look at its size (a 339-byte
 * file claiming 4700x4700 pixels took 0.6 s and 250 MB before it could be refused), and it leaves
 * libjpeg's warnings ("Premature end of JPEG file", "Corrupt JPEG data: ...") on stderr. Here the
 * header is read first and its size checked before a pixel is decoded, libjpeg's errors end the
 * decode by longjmp with its own formatted text as the reason, and it prints nothing.
 *
 * Warnings (corrupt data libjpeg decodes past, filling what it cannot read with grey):
 * - a FILE is refused at the first one, with its text as the reason. A file is read at leisure
 *   and a truncated or damaged one is a damaged recording or a bad download: fitting a face to
 *   its grey rows would be silently wrong, and stopping at once also stops the work on a short
 *   file that claims a large size.
 * - a FRAME (MJPEG) decodes anyway and the warnings are only counted. Webcams over USB deliver
 *   the odd frame with extraneous bytes or a lost packet; refusing it would end a live capture
 *   (a frame error ends the source), where the next frame, 33 ms later, is whole again. Its size
 *   is the negotiated one, so the work is bounded.
 *
 * Colour: YCbCr, RGB and grey JPEGs become RGB (grey repeated, as OpenCV's IMREAD_COLOR did).
 * CMYK and YCCK (Adobe print files) are refused: a right conversion needs the file's ICC profile
 * and Adobe's inverted-ink convention, and a wrong one gives plausible but false colours. */
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
/* jpeglib.h needs stdio.h (FILE, size_t) first */
#include <jpeglib.h>

#include "image/image.h"
#include "image/internal.h"
#include "util/err.h"

/* Bound on a progressive JPEG's scans: each scan is a pass over the whole image, so a few kB of
 * empty scans could keep the decoder busy for minutes. Encoders' progressive scripts have about
 * ten (libjpeg's default for YCbCr: 10); ten times that is refused. */
#define JPEG_MAX_SCANS 100

typedef struct {
    struct jpeg_error_mgr mgr; /* first: libjpeg's err pointer is this struct */
    struct jpeg_progress_mgr progress;
    jmp_buf jump;
    int strict;   /* a warning ends the decode (files) */
    int warnings; /* counted when not strict (frames) */
    char msg[JMSG_LENGTH_MAX];
} jpeg_ctx_t;

static void on_error(j_common_ptr c)
{
    jpeg_ctx_t *x = (jpeg_ctx_t *)c->err;
    (*c->err->format_message)(c, x->msg);
    err_one_line(x->msg);
    longjmp(x->jump, 1);
}

/* level < 0: a warning (corrupt data); level >= 0: trace messages, never wanted. */
static void on_message(j_common_ptr c, int level)
{
    jpeg_ctx_t *x = (jpeg_ctx_t *)c->err;
    if (level >= 0)
        return;
    x->warnings++;
    if (x->strict)
        on_error(c);
}

static void on_output(j_common_ptr c) { (void)c; }

static void on_progress(j_common_ptr c)
{
    jpeg_ctx_t *x = (jpeg_ctx_t *)c->err;
    j_decompress_ptr d = (j_decompress_ptr)c;
    if (d->input_scan_number > JPEG_MAX_SCANS) {
        snprintf(x->msg, sizeof x->msg, "more than %d scans", JPEG_MAX_SCANS);
        longjmp(x->jump, 1);
    }
}

/* Where the bytes come from: a FILE (fp) or memory (data, len). */
typedef struct {
    FILE *fp;
    const uint8_t *data;
    size_t len;
} jpeg_src_t;

/* What a decode is for: messages name the data as q what q ("'x.jpg'" or "the MJPEG frame");
 * want_w x want_h is the size it must have (0: any within the budget); into, when not NULL,
 * is the caller's buffer of want_w*want_h*3 bytes, else the pixels are malloc'd into *out. */
typedef struct {
    const char *what, *q;
    int strict, want_w, want_h;
    uint8_t *into;
} jpeg_job_t;

static int decode(const jpeg_src_t *src, const jpeg_job_t *job, int *width, int *height,
                  uint8_t **out, int *warnings, char *err, size_t errsz)
{
    struct jpeg_decompress_struct d;
    jpeg_ctx_t x;
    memset(&d, 0, sizeof d);
    d.err = jpeg_std_error(&x.mgr);
    x.mgr.error_exit = on_error;
    x.mgr.emit_message = on_message;
    x.mgr.output_message = on_output;
    x.progress.progress_monitor = on_progress;
    x.strict = job->strict;
    x.warnings = 0;
    x.msg[0] = 0;
    /* Set before setjmp and read after a longjmp: volatile keeps its value. */
    uint8_t *volatile pixels = NULL;
    int code = IMAGE_OK;
    if (setjmp(x.jump)) {
        code = err_fail(err, errsz, IMAGE_EFORMAT, "%s%s%s is not a readable JPEG: %s", job->q,
                        job->what, job->q, x.msg);
        goto done;
    }
    jpeg_create_decompress(&d);
    d.progress = &x.progress;
    if (src->fp)
        jpeg_stdio_src(&d, src->fp);
    else
        jpeg_mem_src(&d, src->data, (unsigned long)src->len);
    jpeg_read_header(&d, TRUE);
    long long w = d.image_width, h = d.image_height;
    if (job->want_w && (w != job->want_w || h != job->want_h)) {
        code = err_fail(err, errsz, IMAGE_EFORMAT, "%s%s%s is %lldx%lld pixels, not the expected "
                        "%dx%d", job->q, job->what, job->q, w, h, job->want_w, job->want_h);
        goto done;
    }
    if (!job->want_w && (code = image_check_size(job->what, w, h, err, errsz)))
        goto done;
    switch (d.jpeg_color_space) {
    case JCS_GRAYSCALE:
    case JCS_YCbCr:
    case JCS_RGB:
        break;
    case JCS_CMYK:
    case JCS_YCCK:
        code = err_fail(err, errsz, IMAGE_EFORMAT, "%s%s%s is a %s JPEG: only RGB, YCbCr and "
                        "grey are read (convert it to RGB first)", job->q, job->what, job->q,
                        d.jpeg_color_space == JCS_CMYK ? "CMYK" : "YCCK");
        goto done;
    default:
        code = err_fail(err, errsz, IMAGE_EFORMAT, "%s%s%s is a JPEG of %d components in no "
                        "known colour space", job->q, job->what, job->q, d.num_components);
        goto done;
    }
    d.out_color_space = JCS_RGB;
    jpeg_start_decompress(&d);
    if (d.output_width != w || d.output_height != h || d.output_components != 3) {
        code = err_fail(err, errsz, IMAGE_EFORMAT, "%s%s%s: libjpeg gave %ux%u x %d, not %lldx%lld "
                        "RGB", job->q, job->what, job->q, d.output_width, d.output_height,
                        d.output_components, w, h);
        goto done;
    }
    size_t row_bytes = (size_t)w * 3;
    uint8_t *px = job->into;
    if (!px) {
        /* The first row into a row of libjpeg's pool (freed with d) before the image's buffer:
         * it decodes the first MCU row, so a short file claiming a large size within the
         * budget (4700x4700 from 700 bytes) meets its end there and is refused (strict) before
         * 66 MB are allocated. */
        JSAMPARRAY first = (*d.mem->alloc_sarray)((j_common_ptr)&d, JPOOL_IMAGE,
                                                  (JDIMENSION)row_bytes, 1);
        jpeg_read_scanlines(&d, first, 1);
        px = pixels = malloc(row_bytes * (size_t)h);
        if (!px) {
            code = err_fail(err, errsz, IMAGE_ENOMEM, "out of memory for %s%s%s (%lldx%lld)",
                            job->q, job->what, job->q, w, h);
            goto done;
        }
        memcpy(px, first[0], row_bytes);
    }
    while (d.output_scanline < d.output_height) {
        JSAMPROW row = px + (size_t)d.output_scanline * row_bytes;
        jpeg_read_scanlines(&d, &row, 1);
    }
    jpeg_finish_decompress(&d);
    *width = (int)w;
    *height = (int)h;
    if (out)
        *out = pixels;
    pixels = NULL;
done:
    free(pixels);
    jpeg_destroy_decompress(&d);
    if (warnings)
        *warnings = x.warnings;
    return code;
}

int image_jpeg_read_rgb(FILE *fp, const char *path, int *width, int *height, uint8_t **rgb,
                        char *err, size_t errsz)
{
    *rgb = NULL;
    jpeg_src_t src = {fp, NULL, 0};
    jpeg_job_t job = {path, "'", 1, 0, 0, NULL};
    return decode(&src, &job, width, height, rgb, NULL, err, errsz);
}

int image_jpeg_decode_frame(const uint8_t *jpeg, size_t len, const char *what, int width,
                            int height, uint8_t *rgb, int *warnings, char *err, size_t errsz)
{
    if (warnings)
        *warnings = 0;
    if (!jpeg || !rgb || !what || width < 1 || height < 1 || width > IMAGE_MAX_SIDE ||
        height > IMAGE_MAX_SIDE || (long long)width * height > (long long)IMAGE_MAX_PIXELS)
        return err_fail(err, errsz, IMAGE_EARG, "image_jpeg_decode_frame: no data, no buffer or "
                        "an expected size of %dx%d outside the image budget", width, height);
    jpeg_src_t src = {NULL, jpeg, len};
    jpeg_job_t job = {what, "", 0, width, height, rgb};
    int w, h;
    return decode(&src, &job, &w, &h, NULL, warnings, err, errsz);
}
