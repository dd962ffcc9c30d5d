/* PNG reading through libpng (contract in image.h). Not through OpenCV: OpenCV decodes a whole
 * image before anyone can look at its size (a 1.2 MB file can claim 20000x20000 pixels, 1.2 GB
 * of RGB), and its libpng handlers print "libpng warning/error" lines on stderr. Here the header
 * is read first and the size checked against IMAGE_MAX_PIXELS before a pixel is allocated, and
 * libpng's messages become the one-line error. JPEG files go to jpeg_read.c for the same
 * reasons (OpenCV leaves libjpeg's warnings on stderr), TIFF files to tiff_read.c (libtiff); the
 * other formats named in opencv_format to OpenCV (cv_image.cpp), which gets the same pixel
 * limit; anything else is refused here. */
#include "image/image.h"

#include <errno.h>
#include <png.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "image/internal.h"
#include "util/err.h"

/* Bound on one ancillary chunk (iCCP, zTXt...): a decompression bomb in a text chunk is refused
 * by libpng rather than inflated. Real profiles and texts are a few kB. */
#define PNG_CHUNK_MAX (8u << 20)

typedef struct {
    jmp_buf jb;
    char msg[200];
} png_ctx_t;

static void on_error(png_structp p, png_const_charp m)
{
    png_ctx_t *c = png_get_error_ptr(p);
    snprintf(c->msg, sizeof c->msg, "%s", m ? m : "libpng error");
    err_one_line(c->msg); /* a library's message, kept for a one-line error */
    longjmp(c->jb, 1);
}

/* Warnings (a known-bad sRGB profile, a CRC error in an ancillary chunk) are not errors: the
 * image decodes. They are dropped, not printed. */
static void on_warning(png_structp p, png_const_charp m)
{
    (void)p, (void)m;
}

int image_check_size(const char *path, long long width, long long height, char *err,
                     size_t errsz)
{
    if (width < 1 || height < 1)
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' has no pixels (%lldx%lld)", path, width,
                        height);
    if (width > IMAGE_MAX_SIDE || height > IMAGE_MAX_SIDE ||
        width * height > (long long)IMAGE_MAX_PIXELS)
        return err_fail(err, errsz, IMAGE_EFORMAT,
                        "'%s' is %lldx%lld pixels: over the limit of one 64 MiB frame (%u pixels, "
                        "about 4729x4729; sides at most %d)",
                        path, width, height, IMAGE_MAX_PIXELS, IMAGE_MAX_SIDE);
    return IMAGE_OK;
}

enum { KIND_PNG, KIND_JPEG, KIND_TIFF, KIND_OPENCV, KIND_UNKNOWN };

/* The formats handed to OpenCV, by the signatures its own decoders check (OpenCV 4.6
 * imgcodecs, loadsave.cpp: the first decoder whose signature matches decodes the file). Only
 * these: Debian's OpenCV also decodes DICOM through GDCM, which asserts (abort) on damaged
 * files (two 200-byte inputs, fuzz_cv_image, session 21) and is no format of a camera or a
 * recording; OpenEXR colour is not read here either (depth EXRs have their own reader, exr.c);
 * TIFF has its own reader (tiff_read.c says why).
 * A file with "DICM" at byte 128 is refused whatever it starts with, because OpenCV tries
 * GDCM before JPEG 2000 and before anything its earlier decoders refuse. */
static int opencv_format(const unsigned char *s, size_t n)
{
    static const unsigned char jp2[12] = {0, 0, 0, 12, 'j', 'P', ' ', ' ', 13, 10, 0x87, 10};
    static const unsigned char sun[4] = {0x59, 0xa6, 0x6a, 0x95};
    if (n >= 132 && !memcmp(s + 128, "DICM", 4))
        return 0;
    if (n >= 2 && !memcmp(s, "BM", 2)) /* BMP */
        return 1;
    if ((n >= 6 && !memcmp(s, "#?RGBE", 6)) || (n >= 10 && !memcmp(s, "#?RADIANCE", 10)))
        return 1; /* Radiance HDR */
    if (n >= 12 && !memcmp(s, "RIFF", 4) && !memcmp(s + 8, "WEBP", 4))
        return 1;
    if (n >= 4 && !memcmp(s, sun, 4)) /* Sun raster */
        return 1;
    /* netpbm: P1-P6 (PBM, PGM, PPM), P7 (PAM), PF/Pf (PFM), then whitespace */
    if (n >= 3 && s[0] == 'P' && ((s[1] >= '1' && s[1] <= '7') || s[1] == 'F' || s[1] == 'f') &&
        (s[2] == ' ' || s[2] == '\t' || s[2] == '\n' || s[2] == '\r'))
        return 1;
    if ((n >= 12 && !memcmp(s, jp2, 12)) || (n >= 4 && !memcmp(s, "\xff\x4f\xff\x51", 4)))
        return 1; /* JPEG 2000: the JP2 signature box, or a bare codestream (SOC, SIZ) */
    return 0;
}

/* What fp starts with. A PNG leaves fp after its 8-byte signature (libpng goes on from
 * there); anything else may have been read further. JPEG: SOI then a marker. */
static int file_kind(FILE *fp)
{
    unsigned char sig[132];
    size_t n = fread(sig, 1, 8, fp);
    if (n == 8 && !png_sig_cmp(sig, 0, 8))
        return KIND_PNG;
    if (n == 8)
        n += fread(sig + 8, 1, sizeof sig - 8, fp);
    if (n >= 3 && sig[0] == 0xff && sig[1] == 0xd8 && sig[2] == 0xff)
        return KIND_JPEG;
    /* TIFF, little- or big-endian, classic or BigTIFF */
    if (n >= 4 && (!memcmp(sig, "II*\0", 4) || !memcmp(sig, "MM\0*", 4) ||
                   !memcmp(sig, "II+\0", 4) || !memcmp(sig, "MM\0+", 4)))
        return KIND_TIFF;
    return opencv_format(sig, n) ? KIND_OPENCV : KIND_UNKNOWN;
}

/* The JPEG at fp for a reader of 8-bit RGB (want16 = 0); refused by the 16-bit one. */
static int read_jpeg(FILE *fp, const char *path, int want16, int *width, int *height,
                     void **out, char *err, size_t errsz)
{
    if (want16)
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is a JPEG (8-bit colour or grey), not "
                        "a 16-bit single-channel image", path);
    if (fseek(fp, 0, SEEK_SET))
        return err_fail(err, errsz, IMAGE_EIO, "cannot read '%s': %s", path, strerror(errno));
    uint8_t *rgb;
    int rc = image_jpeg_read_rgb(fp, path, width, height, &rgb, err, errsz);
    *out = rgb;
    return rc;
}

/* Decode path into *out as RGB (want16 = 0) or 16-bit grey (want16 = 1). Returns IMAGE_OK,
 * IMAGE_EIO, IMAGE_EFORMAT, IMAGE_ENOMEM, or 1 when the file is one of OpenCV's formats. */
static int read_png(const char *path, int want16, int *width, int *height, void **out,
                    char *err, size_t errsz)
{
    *out = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return err_fail(err, errsz, IMAGE_EIO, "cannot open '%s': %s", path, strerror(errno));
    int kind = file_kind(fp);
    if (kind != KIND_PNG) {
        int rc = kind == KIND_JPEG ? read_jpeg(fp, path, want16, width, height, out, err, errsz)
                 : kind == KIND_TIFF ? image_tiff_read(path, want16, width, height, out, err, errsz)
                 : kind == KIND_OPENCV
                     ? 1
                     : err_fail(err, errsz, IMAGE_EFORMAT,
                                "'%s' is not an image avface reads (PNG, JPEG, BMP, TIFF, WebP, "
                                "netpbm, Sun raster, Radiance HDR or JPEG 2000)", path);
        fclose(fp);
        return rc;
    }
    png_ctx_t ctx;
    ctx.msg[0] = 0;
    png_structp p = png_create_read_struct(PNG_LIBPNG_VER_STRING, &ctx, on_error, on_warning);
    png_infop info = p ? png_create_info_struct(p) : NULL;
    if (!info) {
        png_destroy_read_struct(&p, NULL, NULL);
        fclose(fp);
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'", path);
    }
    /* Set before setjmp and only read after a longjmp: volatile keeps their values. */
    uint8_t *volatile pixels = NULL;
    png_bytep *volatile rows = NULL;
    int code = IMAGE_OK;
    if (setjmp(ctx.jb)) {
        code = err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a readable PNG: %s", path,
                        ctx.msg);
        goto done;
    }
    png_init_io(p, fp);
    png_set_sig_bytes(p, 8);
    png_set_chunk_malloc_max(p, PNG_CHUNK_MAX);
    png_read_info(p, info);
    png_uint_32 w = png_get_image_width(p, info), h = png_get_image_height(p, info);
    int depth = png_get_bit_depth(p, info), type = png_get_color_type(p, info);
    if ((code = image_check_size(path, w, h, err, errsz)))
        goto done;
    size_t elem;
    if (want16) {
        if (depth != 16 || type != PNG_COLOR_TYPE_GRAY) {
            code = err_fail(err, errsz, IMAGE_EFORMAT,
                            "'%s' is not a 16-bit single-channel image (%d-bit, PNG colour "
                            "type %d)", path, depth, type);
            goto done;
        }
        png_set_swap(p); /* PNG samples are big-endian */
        elem = 2;
    } else {
        /* What OpenCV's IMREAD_COLOR gave: palette and low-bit grey expanded, 16 bits cut to
         * their high byte, grey repeated into RGB, alpha dropped. */
        png_set_expand(p);
        png_set_strip_16(p);
        png_set_strip_alpha(p);
        png_set_gray_to_rgb(p);
        elem = 3;
    }
    png_set_interlace_handling(p);
    png_read_update_info(p, info);
    if (png_get_rowbytes(p, info) != (size_t)w * elem) {
        code = err_fail(err, errsz, IMAGE_EFORMAT, "'%s': unexpected PNG row layout", path);
        goto done;
    }
    pixels = malloc((size_t)w * h * elem);
    rows = malloc(sizeof(png_bytep) * h);
    if (!pixels || !rows) {
        code = err_fail(err, errsz, IMAGE_ENOMEM, "out of memory for '%s' (%ux%u)", path,
                        (unsigned)w, (unsigned)h);
        goto done;
    }
    for (png_uint_32 y = 0; y < h; y++)
        rows[y] = pixels + (size_t)y * w * elem;
    png_read_image(p, rows);
    *width = (int)w;
    *height = (int)h;
    *out = pixels;
    pixels = NULL;
done:
    free(pixels);
    free(rows);
    png_destroy_read_struct(&p, &info, NULL);
    fclose(fp);
    return code;
}

int image_png_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                       size_t errsz)
{
    void *px;
    int rc = read_png(path, 0, width, height, &px, err, errsz);
    if (rc == 1)
        return image_cv_read_rgb(path, width, height, rgb, err, errsz);
    *rgb = px;
    return rc;
}

int image_png_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                       size_t errsz)
{
    void *px;
    int rc = read_png(path, 1, width, height, &px, err, errsz);
    if (rc == 1)
        return image_cv_read_u16(path, width, height, v, err, errsz);
    *v = px;
    return rc;
}
