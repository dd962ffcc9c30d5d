/* lib/image readers on good and bad files: PNG through libpng (conversions as documented,
 * header size checked before decoding, libpng's messages in the one-line error and never on
 * stderr), JPEG through jpeg_read.c (files strict, MJPEG frames lenient, nothing on stderr), the
 * image budget against the frame limit, EXR data windows, camera.json. PNGs are built here byte
 * by byte from the PNG spec (zlib + CRC), independently of libpng; JPEGs by libjpeg's encoder
 * from images whose pixels are known. */
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <time.h>
#include <zlib.h>
/* jpeglib.h needs stdio.h (FILE, size_t) first */
#include <jpeglib.h>
#include <tiffio.h>

#include "check.h"
#include "frame/frame.h"
#include "image/image.h"

static char dir[] = "/tmp/avface-image-XXXXXX";

static const char *path_of(const char *name)
{
    static char buf[4][256];
    static int k;
    char *p = buf[k = (k + 1) % 4];
    snprintf(p, 256, "%s/%s", dir, name);
    return p;
}

static void put_be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24), p[1] = (uint8_t)(v >> 16), p[2] = (uint8_t)(v >> 8), p[3] = (uint8_t)v;
}

/* Append one chunk (length, type, data, CRC over type+data) to buf at *n. */
static void chunk(uint8_t *buf, size_t *n, const char *type, const uint8_t *data, uint32_t len)
{
    put_be32(buf + *n, len);
    memcpy(buf + *n + 4, type, 4);
    if (len)
        memcpy(buf + *n + 8, data, len);
    uLong c = crc32(0, buf + *n + 4, 4 + len);
    put_be32(buf + *n + 8 + len, (uint32_t)c);
    *n += 12 + len;
}

/* A whole PNG file: IHDR (w, h, depth, colour type), optional PLTE, IDAT of raw (filter bytes
 * included), IEND. Returns its size in buf. */
static size_t make_png(uint8_t *buf, uint32_t w, uint32_t h, int depth, int type,
                       const uint8_t *plte, uint32_t plte_len, const uint8_t *raw, size_t raw_len)
{
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    size_t n = 8;
    memcpy(buf, sig, 8);
    uint8_t ihdr[13] = {0};
    put_be32(ihdr, w);
    put_be32(ihdr + 4, h);
    ihdr[8] = (uint8_t)depth, ihdr[9] = (uint8_t)type;
    chunk(buf, &n, "IHDR", ihdr, 13);
    if (plte)
        chunk(buf, &n, "PLTE", plte, plte_len);
    uint8_t z[4096];
    uLongf zn = sizeof z;
    compress(z, &zn, raw, raw_len);
    chunk(buf, &n, "IDAT", z, (uint32_t)zn);
    chunk(buf, &n, "IEND", NULL, 0);
    return n;
}

static void write_file(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    fwrite(data, 1, n, f);
    fclose(f);
}

/* Run a read with stderr sent to a file; returns the bytes it printed there. */
static long stderr_bytes_during(int (*fn)(const char *), const char *arg, int *rc)
{
    fflush(stderr);
    int saved = dup(2);
    int fd = open(path_of("stderr.txt"), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(fd, 2);
    *rc = fn(arg);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    long n = lseek(fd, 0, SEEK_END);
    close(fd);
    return n;
}

/* What the last read_rgb (or decode_frame) gave: its message, size and, when they fit, pixels. */
static char last_err[512];
static int last_w, last_h;
static uint8_t last_rgb[24 * 16 * 3];
static int read_rgb(const char *path)
{
    uint8_t *rgb = NULL;
    last_w = last_h = 0;
    int rc = image_png_read_rgb(path, &last_w, &last_h, &rgb, last_err, sizeof last_err);
    if (rc == IMAGE_OK && (size_t)last_w * (size_t)last_h * 3 <= sizeof last_rgb)
        memcpy(last_rgb, rgb, (size_t)last_w * (size_t)last_h * 3);
    free(rgb);
    return rc;
}

static void test_budget_is_one_frame(void)
{
    /* a COLOR payload is 24 bytes + 3 per pixel: the budget fits, one pixel more does not */
    CHECK(24 + 3ull * IMAGE_MAX_PIXELS <= FRAME_MAX_PAYLOAD);
    CHECK(24 + 3ull * (IMAGE_MAX_PIXELS + 1) > FRAME_MAX_PAYLOAD);
    char err[256];
    CHECK(image_check_size("x", 4729, 4729, err, sizeof err) == IMAGE_OK);
    CHECK(image_check_size("x", 4730, 4730, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "'x' is 4730x4730 pixels: over the limit") != NULL);
    CHECK(image_check_size("x", 16384, 1, err, sizeof err) == IMAGE_OK);
    CHECK(image_check_size("x", 16385, 1, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(image_check_size("x", 0, 5, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(image_check_size("x", 3, -1, err, sizeof err) == IMAGE_EFORMAT);
}

static void test_png_conversions(void)
{
    uint8_t buf[8192];
    int w, h;
    char err[256];
    uint8_t *rgb;
    /* RGB round trip through the writer (OpenCV) and the reader (libpng): exact */
    uint8_t px[4 * 3 * 3];
    for (size_t i = 0; i < sizeof px; i++)
        px[i] = (uint8_t)(i * 11 + 3);
    CHECK(image_png_write_rgb(path_of("rgb.png"), 4, 3, px, err, sizeof err) == IMAGE_OK);
    CHECK(image_png_read_rgb(path_of("rgb.png"), &w, &h, &rgb, err, sizeof err) == IMAGE_OK);
    CHECK(w == 4 && h == 3 && !memcmp(rgb, px, sizeof px));
    free(rgb);
    /* 8-bit grey 2x1: each value repeated into R, G, B */
    uint8_t grey[] = {0, 10, 200};
    size_t n = make_png(buf, 2, 1, 8, 0, NULL, 0, grey, sizeof grey);
    write_file(path_of("grey.png"), buf, n);
    CHECK(image_png_read_rgb(path_of("grey.png"), &w, &h, &rgb, err, sizeof err) == IMAGE_OK);
    CHECK(w == 2 && h == 1 && rgb[0] == 10 && rgb[1] == 10 && rgb[2] == 10 && rgb[3] == 200 &&
          rgb[5] == 200);
    free(rgb);
    /* palette 2x1 */
    uint8_t plte[6] = {1, 2, 3, 250, 251, 252}, idx[] = {0, 1, 0};
    n = make_png(buf, 2, 1, 8, 3, plte, 6, idx, sizeof idx);
    write_file(path_of("pal.png"), buf, n);
    CHECK(image_png_read_rgb(path_of("pal.png"), &w, &h, &rgb, err, sizeof err) == IMAGE_OK);
    CHECK(rgb[0] == 250 && rgb[1] == 251 && rgb[2] == 252 && rgb[3] == 1 && rgb[5] == 3);
    free(rgb);
    /* 16-bit RGBA 1x1: high bytes, alpha dropped */
    uint8_t rgba16[] = {0, 0x12, 0x34, 0x56, 0x78, 0x9a, 0xbc, 0xde, 0xf0};
    n = make_png(buf, 1, 1, 16, 6, NULL, 0, rgba16, sizeof rgba16);
    write_file(path_of("rgba16.png"), buf, n);
    CHECK(image_png_read_rgb(path_of("rgba16.png"), &w, &h, &rgb, err, sizeof err) == IMAGE_OK);
    CHECK(rgb[0] == 0x12 && rgb[1] == 0x56 && rgb[2] == 0x9a);
    free(rgb);
    /* 16-bit grey: exact with the u16 reader (PNG is big-endian), refused by it when 8-bit */
    uint8_t g16[] = {0, 0x01, 0x02, 0xff, 0xfe};
    n = make_png(buf, 2, 1, 16, 0, NULL, 0, g16, sizeof g16);
    write_file(path_of("g16.png"), buf, n);
    uint16_t *v;
    CHECK(image_png_read_u16(path_of("g16.png"), &w, &h, &v, err, sizeof err) == IMAGE_OK);
    CHECK(w == 2 && v[0] == 0x0102 && v[1] == 0xfffe);
    free(v);
    CHECK(image_png_read_u16(path_of("grey.png"), &w, &h, &v, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "not a 16-bit single-channel image") && v == NULL);
}

static void test_png_bad_files(void)
{
    uint8_t buf[8192];
    int rc;
    /* a 20000x20000 header in 100 bytes: refused from the header, before decoding */
    uint8_t row[2] = {0, 0};
    size_t n = make_png(buf, 20000, 20000, 8, 0, NULL, 0, row, sizeof row);
    write_file(path_of("huge.png"), buf, n);
    CHECK(stderr_bytes_during(read_rgb, path_of("huge.png"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 20000x20000 pixels: over the limit of one 64 MiB frame") != NULL);
    /* a damaged IDAT (CRC wrong): libpng's reason, one line, nothing on stderr */
    uint8_t grey[] = {0, 10, 200};
    n = make_png(buf, 2, 1, 8, 0, NULL, 0, grey, sizeof grey);
    buf[n - 12 - 5] ^= 0xff; /* the last byte of IDAT's CRC */
    write_file(path_of("crc.png"), buf, n);
    CHECK(stderr_bytes_during(read_rgb, path_of("crc.png"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not a readable PNG: ") != NULL && !strchr(last_err, '\n'));
    /* image data cut short */
    n = make_png(buf, 2, 1, 8, 0, NULL, 0, grey, sizeof grey);
    write_file(path_of("cut.png"), buf, 8 + 25 + 10);
    CHECK(stderr_bytes_during(read_rgb, path_of("cut.png"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT && strstr(last_err, "is not a readable PNG") != NULL);
    /* not an image at all: refused before OpenCV, one line naming the formats, nothing printed */
    write_file(path_of("text.png"), "hello, not an image\n", 20);
    CHECK(stderr_bytes_during(read_rgb, path_of("text.png"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT && strstr(last_err, "is not an image avface reads (PNG, JPEG, BMP") != NULL);
    CHECK(!strchr(last_err, '\n'));
    /* missing file */
    CHECK(read_rgb(path_of("absent.png")) == IMAGE_EIO && strstr(last_err, "cannot open"));
}

/* Files that are no PNG but OpenCV reads (netpbm): both readers' fallback gives the pixels
 * exactly, rows in order; a 16-bit grey PGM (big-endian samples) through the u16 reader. */
static void test_opencv_fallback(void)
{
    char err[256];
    const uint8_t ppm[] = "P6\n3 2\n255\n"
                          "\x01\x02\x03\x04\x05\x06\x07\x08\x09"
                          "\x0a\x0b\x0c\x0d\x0e\x0f\x10\x11\x12";
    write_file(path_of("rgb.png"), ppm, sizeof ppm - 1);
    int w = 0, h = 0;
    uint8_t *rgb = NULL;
    CHECK(image_png_read_rgb(path_of("rgb.png"), &w, &h, &rgb, err, sizeof err) == IMAGE_OK);
    CHECK(w == 3 && h == 2 && rgb);
    for (int k = 0; k < 18; k++)
        CHECK(rgb[k] == k + 1);
    free(rgb);
    const uint8_t pgm[] = "P5\n2 2\n65535\n\x01\x02\x03\x04\xff\xfe\x00\x07";
    write_file(path_of("u16.png"), pgm, sizeof pgm - 1);
    uint16_t *v = NULL;
    CHECK(image_png_read_u16(path_of("u16.png"), &w, &h, &v, err, sizeof err) == IMAGE_OK);
    CHECK(w == 2 && h == 2 && v);
    CHECK(v[0] == 0x0102 && v[1] == 0x0304 && v[2] == 0xfffe && v[3] == 0x0007);
    free(v);
    /* the 8-bit PPM is refused by the u16 reader */
    v = NULL;
    CHECK(image_png_read_u16(path_of("rgb.png"), &w, &h, &v, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "not a 16-bit single-channel image") && v == NULL);
}

/* The OpenCV fallback's size budget, from the header before decoding (fuzz_cv_image): OpenCV
 * 4.6 reads its own OPENCV_IO_MAX_IMAGE_PIXELS when it is loaded, default 2^30 pixels, so a
 * 118-byte BMP claiming 30000x30000 had it allocate 2.7 GB and then fail on the missing rows
 * ("not an image OpenCV can read"). Now both readers refuse it with the size, nothing printed.
 * And the 16-bit reader checks the sides too: a 16385x1 16-bit PGM (16385 pixels, within
 * OpenCV's limit) was returned, wider than IMAGE_MAX_SIDE. */
static int read_u16(const char *path)
{
    int w, h;
    uint16_t *v = NULL;
    int rc = image_png_read_u16(path, &w, &h, &v, last_err, sizeof last_err);
    free(v);
    return rc;
}

static void put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24);
}

static void test_opencv_budget(void)
{
    /* BITMAPFILEHEADER + BITMAPINFOHEADER (24-bit, uncompressed) and 64 bytes of pixels */
    uint8_t bmp[118] = {'B', 'M'};
    put_le32(bmp + 2, sizeof bmp);
    put_le32(bmp + 10, 54);
    put_le32(bmp + 14, 40);
    put_le32(bmp + 18, 30000);
    put_le32(bmp + 22, 30000);
    bmp[26] = 1, bmp[28] = 24;
    write_file(path_of("huge.bmp"), bmp, sizeof bmp);
    int rc;
    CHECK(stderr_bytes_during(read_rgb, path_of("huge.bmp"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 30000x30000 pixels: over the limit of one 64 MiB frame") != NULL);
    CHECK(stderr_bytes_during(read_u16, path_of("huge.bmp"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 30000x30000 pixels: over the limit of one 64 MiB frame") != NULL);
    /* over the pixel budget in a buffer of one byte a pixel (grey, 30 MB): refused as well */
    const char big_pgm[] = "P5\n6000 5000\n255\n0123456789abcdef";
    write_file(path_of("big.pgm"), big_pgm, sizeof big_pgm - 1);
    CHECK(stderr_bytes_during(read_u16, path_of("big.pgm"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT && strstr(last_err, "is 6000x5000 pixels: over the limit") != NULL);
    CHECK(read_rgb(path_of("big.pgm")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 6000x5000 pixels: over the limit") != NULL);
    /* the same header at 4000x2000 (within the budget): past the size check, refused by the
     * decoder for its missing rows */
    put_le32(bmp + 18, 4000);
    put_le32(bmp + 22, 2000);
    write_file(path_of("short.bmp"), bmp, sizeof bmp);
    CHECK(read_rgb(path_of("short.bmp")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not an image OpenCV can read") != NULL);
    /* a 16-bit grey PGM one pixel over IMAGE_MAX_SIDE wide */
    static uint8_t pgm[64 + 2 * (IMAGE_MAX_SIDE + 1)];
    int n = snprintf((char *)pgm, 64, "P5\n%d 1\n65535\n", IMAGE_MAX_SIDE + 1);
    write_file(path_of("wide.pgm"), pgm, (size_t)n + 2 * (IMAGE_MAX_SIDE + 1));
    CHECK(read_u16(path_of("wide.pgm")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 16385x1 pixels: over the limit") != NULL);
    /* at IMAGE_MAX_SIDE it is read */
    n = snprintf((char *)pgm, 64, "P5\n%d 1\n65535\n", IMAGE_MAX_SIDE);
    write_file(path_of("side.pgm"), pgm, (size_t)n + 2 * IMAGE_MAX_SIDE);
    CHECK(read_u16(path_of("side.pgm")) == IMAGE_OK);
}

/* Only the formats of lib/image/png_read.c's opencv_format reach OpenCV. Debian's OpenCV also
 * hands files with "DICM" at byte 128 to GDCM, which asserted (SIGABRT) on fuzz_cv_image's
 * 200-byte inputs (session 21): such a file is refused before OpenCV, by both readers, even
 * when it starts like a format OpenCV reads (JPEG 2000 is tried after GDCM), and so is an
 * OpenEXR colour file. A BMP or PPM with bytes at 128 that are not "DICM" still decodes. */
static void test_opencv_formats_only(void)
{
    int rc;
    uint8_t f[200];
    memset(f, 0, sizeof f);
    memcpy(f + 128, "DICM", 4);
    memcpy(f + 132, "\x02\x00\x00\x00UL\x04\x00", 8); /* a group-2 element, as DICOM has */
    write_file(path_of("dicom.img"), f, sizeof f);
    CHECK(stderr_bytes_during(read_rgb, path_of("dicom.img"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT && strstr(last_err, "is not an image avface reads") != NULL);
    CHECK(stderr_bytes_during(read_u16, path_of("dicom.img"), &rc) == 0);
    CHECK(rc == IMAGE_EFORMAT && strstr(last_err, "is not an image avface reads") != NULL);
    static const uint8_t jp2[12] = {0, 0, 0, 12, 'j', 'P', ' ', ' ', 13, 10, 0x87, 10};
    memcpy(f, jp2, sizeof jp2);
    write_file(path_of("jp2-dicom.img"), f, sizeof f);
    CHECK(read_rgb(path_of("jp2-dicom.img")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not an image avface reads") != NULL);
    memset(f, 0, sizeof f);
    memcpy(f, "\x76\x2f\x31\x01\x02\x00\x00\x00", 8); /* OpenEXR's magic and version */
    write_file(path_of("colour.exr"), f, sizeof f);
    CHECK(read_rgb(path_of("colour.exr")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not an image avface reads") != NULL);
    /* a 3x2 PPM padded with comments past byte 132 (not DICM there): decoded */
    char ppm[256];
    int n = snprintf(ppm, sizeof ppm, "P6\n%s\n%s\n3 2\n255\n",
                     "# padding comment padding comment padding comment padding comment pad",
                     "# padding comment padding comment padding comment padding comment pad");
    for (int k = 0; k < 18; k++)
        ppm[n + k] = (char)(k + 1);
    write_file(path_of("padded.ppm"), ppm, (size_t)n + 18);
    CHECK(read_rgb(path_of("padded.ppm")) == IMAGE_OK && last_w == 3 && last_h == 2);
    CHECK(last_rgb[0] == 1 && last_rgb[17] == 18);
}

/* OpenEXR quotes a bad attribute type string, newlines and all: the error stays one line.
 * The depth EXR of a fuzz_recording input ("scanline" and 25 newlines as the type). */
static const uint8_t exr_type_newlines[404] = {
    0x76, 0x2f, 0x31, 0x01, 0x02, 0x00, 0x00, 0x00, 0x74, 0x79, 0x70, 0x65, 0x00, 0x73, 0x74, 0x72,
    0x69, 0x6e, 0x67, 0x00, 0x0d, 0x00, 0x00, 0x00, 0x73, 0x63, 0x61, 0x6e, 0x6c, 0x69, 0x6e, 0x65,
    0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a,
    0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x0a, 0x68, 0x63, 0x6f, 0x6d, 0x70, 0x72, 0x65,
    0x73, 0x73, 0x69, 0x6f, 0x6e, 0x00, 0x63, 0x6f, 0x6d, 0x70, 0x72, 0x65, 0x73, 0x73, 0x69, 0x6f,
    0x6e, 0x00, 0x01, 0x00, 0x00, 0x00, 0x03, 0x64, 0x61, 0x74, 0x61, 0x57, 0x69, 0x6e, 0x64, 0x6f,
    0x77, 0x00, 0x62, 0x6f, 0x78, 0x32, 0x69, 0x00, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x0f, 0x00, 0x00, 0x00, 0x0b, 0x00, 0x00, 0x00, 0x64, 0x69, 0x73, 0x70,
    0x6c, 0x61, 0x79, 0x57, 0x69, 0x6e, 0x64, 0x6f, 0x77, 0x00, 0x62, 0x6f, 0x78, 0x32, 0x69, 0x00,
    0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0f, 0x00, 0x00, 0x00,
    0x0b, 0x00, 0x00, 0x00, 0x6c, 0x69, 0x6e, 0x65, 0x4f, 0x72, 0x64, 0x65, 0x72, 0x00, 0x6c, 0x69,
    0x6e, 0x65, 0x4f, 0x72, 0x64, 0x65, 0x72, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x70, 0x69, 0x78,
    0x65, 0x6c, 0x41, 0x73, 0x70, 0x65, 0x63, 0x74, 0x52, 0x61, 0x74, 0x69, 0x77, 0x43, 0x65, 0x6e,
    0x74, 0x65, 0x72, 0x00, 0x76, 0x32, 0x66, 0x00, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x73, 0x63, 0x72, 0x65, 0x65, 0x6e, 0x57, 0x69, 0x6e, 0x64, 0x6f, 0x77,
    0x57, 0x69, 0x64, 0x74, 0x68, 0x00, 0x66, 0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x80, 0x3f, 0x63, 0x68, 0x61, 0x6e, 0x6e, 0x65, 0x6c, 0x73, 0x00, 0x63, 0x68, 0x6c,
    0x69, 0x73, 0x74, 0x00, 0x13, 0x00, 0x00, 0x00, 0x5a, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01, 0x00,
    0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x66, 0x78, 0x00, 0x66, 0x6c,
    0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x40, 0x03, 0x44, 0x66, 0x79, 0x00, 0x66,
    0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x40, 0x02, 0x44, 0x63, 0x78, 0x00,
    0x66, 0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x41, 0x63, 0x79,
    0x00, 0x66, 0x6c, 0x6f, 0x61, 0x74, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x40, 0x00,
    0x93, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x14, 0x00, 0x00, 0x00,
    0x78, 0x9c, 0x63, 0x70, 0x38, 0x30, 0x0a, 0x07, 0x12, 0xee, 0x77, 0x1c, 0x85, 0x03, 0x08, 0x01,
    0x63, 0xf1, 0x7f, 0xcf,
};

static void test_exr_error_one_line(void)
{
    write_file(path_of("nl.exr"), exr_type_newlines, sizeof exr_type_newlines);
    char err[512];
    int w, h;
    float *m = NULL;
    err[0] = 0;
    CHECK(image_exr_read_depth(path_of("nl.exr"), &w, &h, &m, NULL, err, sizeof err) != IMAGE_OK);
    CHECK(m == NULL && strstr(err, "Invalid type string") && !strchr(err, '\n'));
}

static void test_exr_window_checked(void)
{
    char err[256];
    float d[6] = {1, 1.5f, 0, 2, 2.5f, 3};
    image_intrinsics_t in = {3, 2, 100, 100, 1.5f, 1};
    CHECK(image_exr_write_depth(path_of("d.exr"), 3, 2, d, &in, err, sizeof err) == IMAGE_OK);
    FILE *f = fopen(path_of("d.exr"), "rb");
    uint8_t buf[4096];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    /* dataWindow: name, "box2i", size 16, then xmin ymin xmax ymax (int32 LE) */
    uint8_t *p = memmem(buf, n, "dataWindow\0box2i\0", 17);
    CHECK(p != NULL);
    int32_t big = 19999;
    memcpy(p + 17 + 4 + 8, &big, 4);
    memcpy(p + 17 + 4 + 12, &big, 4);
    write_file(path_of("big.exr"), buf, n);
    int w, h;
    float *m = NULL;
    CHECK(image_exr_read_depth(path_of("big.exr"), &w, &h, &m, NULL, err, sizeof err) ==
          IMAGE_EFORMAT);
    CHECK(m == NULL && strstr(err, "20000x20000 pixels: over the limit") != NULL);
    /* NaN intrinsics attributes read as 0 (unknown), never as NaN */
    in.fx = NAN;
    CHECK(image_exr_write_depth(path_of("nan.exr"), 3, 2, d, &in, err, sizeof err) == IMAGE_OK);
    image_intrinsics_t got;
    CHECK(image_exr_read_depth(path_of("nan.exr"), &w, &h, &m, &got, err, sizeof err) == IMAGE_OK);
    CHECK(got.fx == 0 && got.fy == 100);
    free(m);
}

/* Issue 12: the 16x12 millimetre pattern 400 + 3i + k with a zero every 7th pixel, through
 * EXR and back, for every k of 0..63. For some k (13, 18, 20, 27, 48) zlib's output is exactly
 * the raw chunk's size, and OpenEXR 3.1's ZIP encoder then stored the compressed bytes where
 * its decoder (rightly) reads an uncompressed chunk: every pixel came back as garbage. The
 * PNG path takes the same pattern as a check on the pattern itself. */
static void test_depth_round_trip_every_offset(void)
{
    char err[256];
    enum { W = 16, H = 12 };
    for (int k = 0; k < 64; k++) {
        uint16_t mm[W * H];
        for (int i = 0; i < W * H; i++)
            mm[i] = i % 7 == 0 ? 0 : (uint16_t)(400 + 3 * i + k);
        int w = 0, h = 0;
        uint16_t *v = NULL;
        CHECK(image_exr_write_depth_mm(path_of("rt.exr"), W, H, mm, NULL, err, sizeof err) ==
              IMAGE_OK);
        CHECK(image_exr_read_depth_mm(path_of("rt.exr"), &w, &h, &v, NULL, err, sizeof err) ==
              IMAGE_OK);
        CHECK(w == W && h == H);
        int same = !memcmp(v, mm, sizeof mm);
        free(v);
        if (!same)
            printf("  k=%d: EXR depth read back differs\n", k);
        CHECK(same);
        CHECK(image_png_write_u16(path_of("rt.png"), W, H, mm, err, sizeof err) == IMAGE_OK);
        CHECK(image_png_read_u16(path_of("rt.png"), &w, &h, &v, err, sizeof err) == IMAGE_OK);
        same = w == W && h == H && !memcmp(v, mm, sizeof mm);
        free(v);
        CHECK(same);
    }
}

static void test_camera_json(void)
{
    char err[256];
    image_intrinsics_t in;
    const char *good = "{\"width\":640,\"height\":480,\"fx\":525,\"fy\":525,\"cx\":319.5,\"cy\":239.5}";
    write_file(path_of("cam.json"), good, strlen(good));
    CHECK(image_intrinsics_read(path_of("cam.json"), &in, err, sizeof err) == IMAGE_OK);
    CHECK(in.width == 640 && in.cx == 319.5f);
    const char *huge = "{\"width\":20000,\"height\":20000,\"fx\":525,\"fy\":525,\"cx\":1,\"cy\":1}";
    write_file(path_of("huge.json"), huge, strlen(huge));
    CHECK(image_intrinsics_read(path_of("huge.json"), &in, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "20000x20000 pixels: over the limit") != NULL);
    /* finite as a double, infinite as the float it is stored in */
    const char *inf = "{\"width\":64,\"height\":48,\"fx\":1e39,\"fy\":525,\"cx\":1,\"cy\":1}";
    write_file(path_of("inf.json"), inf, strlen(inf));
    CHECK(image_intrinsics_read(path_of("inf.json"), &in, err, sizeof err) == IMAGE_EFORMAT);
    CHECK(strstr(err, "bad \"fx\"") != NULL);
}

/* ---- JPEG (jpeg_read.c) ---- */

/* The known image: 3x2 tiles of 8x8 pixels, each one flat colour. */
enum { TW = 24, TH = 16 }; /* last_rgb holds it */
static const uint8_t tile_rgb[6][3] = {{255, 0, 0},     {0, 255, 0},   {0, 0, 255},
                                       {255, 255, 255}, {0, 0, 0},     {128, 64, 32}};
static const uint8_t tile_grey[6] = {0, 51, 102, 153, 204, 255};

static int tile_of(int x, int y) { return (y / 8) * 3 + x / 8; }

/* A JPEG of the tiles (components 1: grey, 3: RGB, 4: CMYK) in a malloc'd buffer; its size. */
static size_t make_jpeg(int components, int progressive, uint8_t **out)
{
    struct jpeg_compress_struct c;
    struct jpeg_error_mgr e;
    c.err = jpeg_std_error(&e);
    jpeg_create_compress(&c);
    unsigned char *mem = NULL;
    unsigned long len = 0;
    jpeg_mem_dest(&c, &mem, &len);
    c.image_width = TW, c.image_height = TH, c.input_components = components;
    c.in_color_space = components == 1 ? JCS_GRAYSCALE : components == 3 ? JCS_RGB : JCS_CMYK;
    jpeg_set_defaults(&c);
    jpeg_set_quality(&c, 100, TRUE);
    for (int k = 0; k < c.num_components; k++)
        c.comp_info[k].h_samp_factor = c.comp_info[k].v_samp_factor = 1;
    if (progressive)
        jpeg_simple_progression(&c);
    jpeg_start_compress(&c, TRUE);
    uint8_t row[TW * 4];
    while (c.next_scanline < TH) {
        int y = (int)c.next_scanline;
        for (int x = 0; x < TW; x++)
            for (int k = 0; k < components; k++)
                row[x * components + k] = components == 1 ? tile_grey[tile_of(x, y)]
                                          : k < 3        ? tile_rgb[tile_of(x, y)][k]
                                                         : 0;
        JSAMPROW r = row;
        jpeg_write_scanlines(&c, &r, 1);
    }
    jpeg_finish_compress(&c);
    jpeg_destroy_compress(&c);
    *out = mem;
    return len;
}

/* The offset of the first marker m (0xc0: SOF0...) in a JPEG, or 0. */
static size_t find_marker(const uint8_t *j, size_t n, uint8_t m)
{
    for (size_t i = 2; i + 4 <= n && j[i] == 0xff;) {
        if (j[i + 1] == m)
            return i;
        if (j[i + 1] == 0xda)
            break;
        i += 2 + ((size_t)j[i + 2] << 8 | j[i + 3]);
    }
    return 0;
}

static const uint8_t *frame_data;
static size_t frame_len;
static int last_warnings;
static int decode_frame(const char *what)
{
    last_warnings = -1;
    return image_jpeg_decode_frame(frame_data, frame_len, what, TW, TH, last_rgb,
                                   &last_warnings, last_err, sizeof last_err);
}

static int one_printable_line(const char *s)
{
    if (!*s)
        return 0;
    for (; *s; s++)
        if ((unsigned char)*s < 0x20 || (unsigned char)*s > 0x7e)
            return 0;
    return 1;
}

/* Pixels of last_rgb against the tiles, within tol. */
static int tiles_match(int grey, int tol)
{
    for (int y = 0; y < TH; y++)
        for (int x = 0; x < TW; x++)
            for (int k = 0; k < 3; k++) {
                int want = grey ? tile_grey[tile_of(x, y)] : tile_rgb[tile_of(x, y)][k];
                int got = last_rgb[(y * TW + x) * 3 + k];
                if (abs(got - want) > tol) {
                    printf("  pixel %d,%d channel %d: %d, want %d\n", x, y, k, got, want);
                    return 0;
                }
            }
    return 1;
}

/* j[0..n) as the file dir/name read by image_png_read_rgb, or as a TW x TH frame (name NULL)
 * decoded by image_jpeg_decode_frame into last_rgb, with fd 2 captured: the return code, and in
 * *printed the bytes it put on stderr. */
static int read_jpeg(const uint8_t *j, size_t n, const char *name, long *printed)
{
    int rc;
    if (!name) {
        frame_data = j, frame_len = n;
        memset(last_rgb, 0x55, sizeof last_rgb); /* every byte must be written */
        *printed = stderr_bytes_during(decode_frame, "the frame", &rc);
        return rc;
    }
    write_file(path_of(name), j, n);
    *printed = stderr_bytes_during(read_rgb, path_of(name), &rc);
    return rc;
}

/* Quality 100 quantises by 1 and flat tiles have only DC terms: what is left is YCbCr <-> RGB
 * rounding (a unit or two). Baseline and progressive, file and frame, all the same pixels. */
static void test_jpeg_pixels_right(void)
{
    uint8_t *j;
    long printed;
    for (int prog = 0; prog < 2; prog++) {
        size_t n = make_jpeg(3, prog, &j);
        CHECK(read_jpeg(j, n, "tiles.jpg", &printed) == IMAGE_OK && printed == 0);
        CHECK(last_w == TW && last_h == TH && tiles_match(0, 2));
        CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_OK && printed == 0);
        CHECK(last_warnings == 0 && tiles_match(0, 2));
        free(j);
    }
}

/* Grey JPEGs come back as RGB with the grey repeated (as OpenCV's IMREAD_COLOR gave). */
static void test_jpeg_grey(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(1, 0, &j);
    CHECK(read_jpeg(j, n, "grey.jpg", &printed) == IMAGE_OK && printed == 0);
    CHECK(last_w == TW && last_h == TH && tiles_match(1, 1));
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_OK && tiles_match(1, 1));
    free(j);
}

/* libjpeg's error_exit: a header it refuses ends the decode with its own text as the reason. */
static void test_jpeg_corrupt_refused_silently(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(3, 0, &j);
    size_t sof = find_marker(j, n, 0xc0);
    CHECK(sof > 0);
    j[sof + 4] = 9; /* the sample precision */
    CHECK(read_jpeg(j, n, "prec.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(one_printable_line(last_err));
    CHECK(strstr(last_err, "prec.jpg' is not a readable JPEG: Unsupported JPEG data precision 9"));
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(!strcmp(last_err, "the frame is not a readable JPEG: Unsupported JPEG data precision 9"));
    /* not a JPEG past its signature: refused by us, not handed to OpenCV */
    const uint8_t junk[] = {0xff, 0xd8, 0xff, 'n', 'o', 't', ' ', 'a', ' ', 'j', 'p', 'e', 'g'};
    CHECK(read_jpeg(junk, sizeof junk, "junk.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(one_printable_line(last_err) && strstr(last_err, "is not a readable JPEG: "));
    free(j);
}

/* Corrupt data libjpeg decodes past (its warnings, which OpenCV left on stderr): a file is
 * refused at the first one, a frame decodes and counts them. Here a cut half-way through the
 * scan, and an RST marker planted in it. */
static void test_jpeg_damaged_data(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(3, 0, &j);
    size_t sos = find_marker(j, n, 0xda);
    CHECK(sos > 0 && n > sos + 40);
    size_t cut = sos + (n - sos) / 2;
    CHECK(read_jpeg(j, cut, "cut.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(one_printable_line(last_err) && strstr(last_err, "cut.jpg' is not a readable JPEG: ") &&
          strstr(last_err, "remature end of"));
    CHECK(read_jpeg(j, cut, NULL, &printed) == IMAGE_OK && printed == 0 && last_warnings > 0);
    j[sos + 20] = 0xff, j[sos + 21] = 0xd3;
    CHECK(read_jpeg(j, n, "rst.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(one_printable_line(last_err) && strstr(last_err, "Corrupt JPEG data"));
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_OK && printed == 0 && last_warnings > 0);
    free(j);
}

static void put_be16(uint8_t *p, unsigned v) { p[0] = (uint8_t)(v >> 8), p[1] = (uint8_t)v; }

/* A few hundred bytes claiming a large size: over the budget, refused from the header; within
 * it (4700x4700, 66 MB of RGB), refused at the end of its data in the first rows, at once; as a
 * frame, refused for its size before any decoding. */
static void test_jpeg_huge_claim(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(3, 0, &j);
    size_t sof = find_marker(j, n, 0xc0);
    CHECK(sof > 0);
    put_be16(j + sof + 5, 30000), put_be16(j + sof + 7, 30000);
    CHECK(read_jpeg(j, n, "huge.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(strstr(last_err, "is 30000x30000 pixels: over the limit"));
    put_be16(j + sof + 5, 4700), put_be16(j + sof + 7, 4700);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    CHECK(read_jpeg(j, n, "big.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    CHECK(strstr(last_err, "big.jpg' is not a readable JPEG: "));
    double s = (double)(t1.tv_sec - t0.tv_sec) + (t1.tv_nsec - t0.tv_nsec) * 1e-9;
    CHECK(s < 0.2); /* a whole decode of 4700x4700 takes about a second under ASan */
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(!strcmp(last_err, "the frame is 4700x4700 pixels, not the expected 24x16"));
    free(j);
}

/* Webcams' MJPEG frames carry no Huffman tables (DHT): libjpeg-turbo supplies the standard
 * ones, which libjpeg's encoder uses by default, so the frame without its DHT decodes to the
 * same pixels. */
static void test_jpeg_mjpeg_without_huffman_tables(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(3, 0, &j);
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_OK);
    uint8_t with[sizeof last_rgb];
    memcpy(with, last_rgb, sizeof with);
    size_t d;
    while ((d = find_marker(j, n, 0xc4))) {
        size_t len = 2 + ((size_t)j[d + 2] << 8 | j[d + 3]);
        memmove(j + d, j + d + len, n - d - len);
        n -= len;
    }
    CHECK(read_jpeg(j, n, NULL, &printed) == IMAGE_OK && printed == 0);
    CHECK(last_warnings == 0 && !memcmp(with, last_rgb, sizeof with));
    free(j);
}

/* CMYK is refused rather than converted wrongly; the 16-bit reader refuses every JPEG. */
static void test_jpeg_refused_kinds(void)
{
    uint8_t *j;
    long printed;
    size_t n = make_jpeg(4, 0, &j);
    CHECK(read_jpeg(j, n, "cmyk.jpg", &printed) == IMAGE_EFORMAT && printed == 0);
    CHECK(strstr(last_err, "cmyk.jpg' is a CMYK JPEG"));
    free(j);
    n = make_jpeg(1, 0, &j);
    write_file(path_of("grey.jpg"), j, n);
    free(j);
    int rc;
    CHECK(stderr_bytes_during(read_u16, path_of("grey.jpg"), &rc) == 0 && rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is a JPEG (8-bit colour or grey), not a 16-bit single-channel image"));
}

/* TIFF files go to lib/image/tiff_read.c (libtiff), not OpenCV: OpenCV's TIFF decoder sized a
 * strip buffer from the file's fields with new[], out of any budget (a 309-byte 20000x2 TIFF
 * asked for 2.6 GB; fuzz_cv_image, session 21). The test writes its TIFFs with libtiff. */
static void write_tiff(const char *path, uint32_t w, uint32_t h, uint16_t spp, uint16_t bps,
                       uint16_t compression, uint32_t tile, const void *pixels)
{
    TIFF *t = TIFFOpen(path, "w");
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, spp);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, bps);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, spp == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_COMPRESSION, compression);
    size_t row = (size_t)w * spp * (bps / 8);
    if (tile) {
        TIFFSetField(t, TIFFTAG_TILEWIDTH, tile);
        TIFFSetField(t, TIFFTAG_TILELENGTH, tile);
        size_t px = (size_t)spp * (bps / 8);
        uint8_t *buf = calloc((size_t)tile * tile, px);
        for (uint32_t y0 = 0; y0 < h; y0 += tile)
            for (uint32_t x0 = 0; x0 < w; x0 += tile) {
                memset(buf, 0, (size_t)tile * tile * px);
                for (uint32_t y = y0; y < y0 + tile && y < h; y++)
                    for (uint32_t x = x0; x < x0 + tile && x < w; x++)
                        memcpy(buf + ((size_t)(y - y0) * tile + (x - x0)) * px,
                               (const uint8_t *)pixels + (size_t)y * row + (size_t)x * px, px);
                TIFFWriteTile(t, buf, x0, y0, 0, 0);
            }
        free(buf);
    } else {
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 2);
        for (uint32_t y = 0; y < h; y++)
            TIFFWriteScanline(t, (uint8_t *)pixels + (size_t)y * row, y, 0);
    }
    TIFFClose(t);
}

static void test_tiff_pixels(void)
{
    /* 8-bit RGB, uncompressed and deflate: exact pixels, rows in order, nothing printed */
    uint8_t rgb[5 * 3 * 3];
    for (int k = 0; k < (int)sizeof rgb; k++)
        rgb[k] = (uint8_t)(7 * k + 3);
    write_tiff(path_of("rgb.tif"), 5, 3, 3, 8, COMPRESSION_NONE, 0, rgb);
    write_tiff(path_of("rgb-deflate.tif"), 5, 3, 3, 8, COMPRESSION_ADOBE_DEFLATE, 0, rgb);
    int rc;
    CHECK(stderr_bytes_during(read_rgb, path_of("rgb.tif"), &rc) == 0 && rc == IMAGE_OK);
    CHECK(last_w == 5 && last_h == 3 && !memcmp(last_rgb, rgb, sizeof rgb));
    CHECK(read_rgb(path_of("rgb-deflate.tif")) == IMAGE_OK && !memcmp(last_rgb, rgb, sizeof rgb));
    /* 16-bit grey in strips and in 16x16 tiles (a 20x18 image: partial tiles at the edges):
     * every sample exact through the u16 reader; the 8-bit RGB one refused by it */
    enum { W = 20, H = 18 };
    uint16_t v[W * H];
    for (int k = 0; k < W * H; k++)
        v[k] = (uint16_t)(k * 181 + 40000);
    write_tiff(path_of("u16.tif"), W, H, 1, 16, COMPRESSION_ADOBE_DEFLATE, 0, v);
    write_tiff(path_of("u16-tiled.tif"), W, H, 1, 16, COMPRESSION_NONE, 16, v);
    char err[512];
    for (int tiled = 0; tiled < 2; tiled++) {
        int w = 0, h = 0;
        uint16_t *got = NULL;
        rc = image_png_read_u16(path_of(tiled ? "u16-tiled.tif" : "u16.tif"), &w, &h, &got, err,
                                sizeof err);
        CHECK(rc == IMAGE_OK && w == W && h == H && got && !memcmp(got, v, sizeof v));
        free(got);
    }
    CHECK(read_u16(path_of("rgb.tif")) == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not a 16-bit single-channel image (a TIFF of 3 samples of 8 bits"));
    /* the 16-bit grey one through the RGB reader: grey repeated, the high byte (libtiff's
     * RGBA scaling) */
    CHECK(read_rgb(path_of("u16.tif")) == IMAGE_OK && last_w == W && last_h == H);
    int grey_ok = 1;
    for (int k = 0; k < W * H; k++)
        grey_ok &= last_rgb[3 * k] == v[k] >> 8 && last_rgb[3 * k + 1] == v[k] >> 8 &&
                   last_rgb[3 * k + 2] == v[k] >> 8;
    CHECK(grey_ok);
}

static void test_tiff_bad_files(void)
{
    int rc;
    /* cut short: libtiff's reason in one line, nothing printed (libtiff's own handlers print) */
    uint8_t rgb[64 * 64 * 3];
    for (int k = 0; k < (int)sizeof rgb; k++)
        rgb[k] = (uint8_t)k;
    write_tiff(path_of("big.tif"), 64, 64, 3, 8, COMPRESSION_NONE, 0, rgb);
    FILE *f = fopen(path_of("big.tif"), "rb");
    uint8_t buf[8192];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    CHECK(n == sizeof buf); /* the strips first: the directory, at the end, is cut off */
    write_file(path_of("cut.tif"), buf, 4096);
    CHECK(stderr_bytes_during(read_rgb, path_of("cut.tif"), &rc) == 0 && rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is not a readable TIFF: ") && !strchr(last_err, '\n'));
    CHECK(stderr_bytes_during(read_u16, path_of("cut.tif"), &rc) == 0 && rc == IMAGE_EFORMAT);
    /* a header claiming 20000x20000: the size refused before any pixel */
    uint16_t tiny[4] = {1, 2, 3, 4};
    write_tiff(path_of("huge.tif"), 2, 2, 1, 16, COMPRESSION_NONE, 0, tiny);
    f = fopen(path_of("huge.tif"), "rb");
    n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    int patched = 0;
    /* little-endian IFD entries: tag 256/257 (width/length), type SHORT or LONG, count 1 */
    for (size_t k = 8; k + 12 <= n; k += 2)
        if ((buf[k] == 0 || buf[k] == 1) && buf[k + 1] == 1 && buf[k + 4] == 1 && !buf[k + 5] &&
            (buf[k + 2] == 3 || buf[k + 2] == 4) && !buf[k + 3]) {
            buf[k + 8] = 0x20, buf[k + 9] = 0x4e, buf[k + 10] = 0, buf[k + 11] = 0; /* 20000 */
            patched++;
            k += 10;
        }
    CHECK(patched == 2);
    write_file(path_of("huge.tif"), buf, n);
    CHECK(stderr_bytes_during(read_rgb, path_of("huge.tif"), &rc) == 0 && rc == IMAGE_EFORMAT);
    CHECK(strstr(last_err, "is 20000x20000 pixels: over the limit"));
    CHECK(read_u16(path_of("huge.tif")) == IMAGE_EFORMAT && strstr(last_err, "over the limit"));
}

int main(void)
{
    if (!mkdtemp(dir))
        return 1;
    RUN(test_budget_is_one_frame);
    RUN(test_png_conversions);
    RUN(test_png_bad_files);
    RUN(test_opencv_fallback);
    RUN(test_opencv_budget);
    RUN(test_opencv_formats_only);
    RUN(test_exr_window_checked);
    RUN(test_exr_error_one_line);
    RUN(test_depth_round_trip_every_offset);
    RUN(test_camera_json);
    RUN(test_jpeg_pixels_right);
    RUN(test_jpeg_grey);
    RUN(test_jpeg_corrupt_refused_silently);
    RUN(test_jpeg_damaged_data);
    RUN(test_jpeg_huge_claim);
    RUN(test_jpeg_mjpeg_without_huffman_tables);
    RUN(test_jpeg_refused_kinds);
    RUN(test_tiff_pixels);
    RUN(test_tiff_bad_files);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        printf("  note: could not remove %s\n", dir);
    CHECK_EXIT();
}
