/* TIFF files through libtiff: the project's TIFF reader, for files with a TIFF signature (routed
 * here by png_read.c ahead of OpenCV). Contract in internal.h.
 *
 * Not through OpenCV: OpenCV's TIFF decoder sizes its strip buffer from the file's own fields
 * (rows per strip, bits per sample) after the image itself is allocated, with new[] where no
 * allocator of ours can see it: a 309-byte TIFF of 20000x2 pixels had it ask for 2.6 GB
 * (fuzz_cv_image, session 21). Here the size is checked (image_check_size) from the first
 * directory before any pixel is allocated, every single allocation libtiff makes is capped
 * (TIFF_MAX_ALLOC), libtiff's errors become the one-line reason (its first message: the cause;
 * the ones after it are consequences) and its warnings are dropped, per file, not through
 * libtiff's process-wide handlers. The file is read, not memory-mapped ("m"): a recording
 * truncated while it is read would be SIGBUS through a mapping.
 *
 * Only the first image of a multi-page file is read. 8-bit RGB: every photometric
 * interpretation and compression libtiff's RGBA interface converts (grey, palette, RGB, YCbCr,
 * CMYK, 16-bit scaled to 8, alpha dropped), as OpenCV's IMREAD_COLOR gave. 16-bit: one 16-bit
 * unsigned sample per pixel, min-is-black (a depth map), strips or tiles, exactly. */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

#include "image/image.h"
#include "image/internal.h"
#include "util/err.h"

/* Cap on any one buffer libtiff allocates (a strip, a tile, a directory's arrays). A strip of a
 * whole IMAGE_MAX_PIXELS image of four 16-bit samples is 179 MB; real files' strips and tiles are
 * far smaller. */
#define TIFF_MAX_ALLOC ((tmsize_t)256 << 20)

typedef struct {
    char msg[256];
} tiff_ctx_t;

static int on_error(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif, (void)module;
    tiff_ctx_t *c = user;
    if (!c->msg[0]) {
        vsnprintf(c->msg, sizeof c->msg, fmt, ap);
        err_one_line(c->msg); /* a library's message, kept for a one-line error */
    }
    return 1; /* handled: not passed on to libtiff's global handler (stderr) */
}

static int on_warning(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif, (void)user, (void)module, (void)fmt, (void)ap;
    return 1; /* dropped, not printed */
}

static const char *reason(const tiff_ctx_t *c)
{
    return c->msg[0] ? c->msg : "libtiff gave no reason";
}

/* The first image as 8-bit RGB through libtiff's RGBA interface. */
static int read_rgb(TIFF *tif, const tiff_ctx_t *ctx, const char *path, uint32_t w, uint32_t h,
                    uint8_t **out, char *err, size_t errsz)
{
    char why[1024] = "";
    if (!TIFFRGBAImageOK(tif, why)) {
        err_one_line(why);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is a TIFF libtiff cannot convert to "
                        "RGB: %s", path, why[0] ? why : reason(ctx));
    }
    size_t n = (size_t)w * h;
    uint32_t *raster = malloc(n * sizeof *raster);
    uint8_t *rgb = malloc(n * 3);
    if (!raster || !rgb) {
        free(raster), free(rgb);
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'", path);
    }
    /* stop at the first damaged strip or tile (1): a partly grey image is refused, not used */
    if (!TIFFReadRGBAImageOriented(tif, w, h, raster, ORIENTATION_TOPLEFT, 1)) {
        free(raster), free(rgb);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a readable TIFF: %s", path,
                        reason(ctx));
    }
    for (size_t i = 0; i < n; i++) {
        rgb[3 * i] = (uint8_t)TIFFGetR(raster[i]);
        rgb[3 * i + 1] = (uint8_t)TIFFGetG(raster[i]);
        rgb[3 * i + 2] = (uint8_t)TIFFGetB(raster[i]);
    }
    free(raster);
    *out = rgb;
    return IMAGE_OK;
}

/* The first image as 16-bit single-channel samples (libtiff returns them in host byte order). */
static int read_u16(TIFF *tif, const tiff_ctx_t *ctx, const char *path, uint32_t w, uint32_t h,
                    uint16_t **out, char *err, size_t errsz)
{
    uint16_t spp = 1, bps = 1, fmt = SAMPLEFORMAT_UINT, photometric = PHOTOMETRIC_MINISBLACK;
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &fmt);
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
    if (spp != 1 || bps != 16 || fmt != SAMPLEFORMAT_UINT || photometric != PHOTOMETRIC_MINISBLACK)
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a 16-bit single-channel image "
                        "(a TIFF of %u samples of %u bits, sample format %u, photometric %u)",
                        path, spp, bps, fmt, photometric);
    uint16_t *v = malloc((size_t)w * h * sizeof *v);
    if (!v)
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'", path);
    int ok = 1;
    if (TIFFIsTiled(tif)) {
        uint32_t tw = 0, th = 0;
        TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw);
        TIFFGetField(tif, TIFFTAG_TILELENGTH, &th);
        tmsize_t tsize = TIFFTileSize(tif);
        uint16_t *tile = NULL;
        /* a tile no larger than the image or 1 M pixels (encoders' default 256x256 tiles on a
         * small image are fine; a 16384x16384 tile on a 1x1 image would be 512 MB) */
        uint64_t tile_max = (uint64_t)w * h > (1u << 20) ? (uint64_t)w * h : (1u << 20);
        if (tw < 1 || th < 1 || (uint64_t)tw * th > tile_max ||
            tsize != (tmsize_t)tw * th * 2 || !(tile = malloc((size_t)tsize)))
            ok = 0;
        for (uint32_t y0 = 0; ok && y0 < h; y0 += th)
            for (uint32_t x0 = 0; ok && x0 < w; x0 += tw) {
                if (TIFFReadTile(tif, tile, x0, y0, 0, 0) < 0) {
                    ok = 0;
                    break;
                }
                uint32_t cw = w - x0 < tw ? w - x0 : tw, ch = h - y0 < th ? h - y0 : th;
                for (uint32_t y = 0; y < ch; y++)
                    memcpy(v + (size_t)(y0 + y) * w + x0, tile + (size_t)y * tw, cw * 2u);
            }
        free(tile);
    } else if (TIFFScanlineSize(tif) != (tmsize_t)w * 2) {
        ok = 0;
    } else {
        for (uint32_t y = 0; ok && y < h; y++)
            ok = TIFFReadScanline(tif, v + (size_t)y * w, y, 0) >= 0;
    }
    if (!ok) {
        free(v);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a readable TIFF: %s", path,
                        reason(ctx));
    }
    *out = v;
    return IMAGE_OK;
}

int image_tiff_read(const char *path, int want16, int *width, int *height, void **out,
                    char *err, size_t errsz)
{
    *out = NULL;
    tiff_ctx_t ctx = {{0}};
    TIFFOpenOptions *opts = TIFFOpenOptionsAlloc();
    if (!opts)
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'", path);
    TIFFOpenOptionsSetMaxSingleMemAlloc(opts, TIFF_MAX_ALLOC);
    TIFFOpenOptionsSetErrorHandlerExtR(opts, on_error, &ctx);
    TIFFOpenOptionsSetWarningHandlerExtR(opts, on_warning, &ctx);
    TIFF *tif = TIFFOpenExt(path, "rm", opts);
    TIFFOpenOptionsFree(opts);
    if (!tif)
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a readable TIFF: %s", path,
                        reason(&ctx));
    uint32_t w = 0, h = 0;
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h);
    int rc = image_check_size(path, w, h, err, errsz);
    uint8_t *rgb = NULL;
    uint16_t *v = NULL;
    if (rc == IMAGE_OK)
        rc = want16 ? read_u16(tif, &ctx, path, w, h, &v, err, errsz)
                    : read_rgb(tif, &ctx, path, w, h, &rgb, err, errsz);
    if (rc == IMAGE_OK) {
        *width = (int)w;
        *height = (int)h;
        *out = want16 ? (void *)v : (void *)rgb;
    }
    TIFFClose(tif);
    return rc;
}
