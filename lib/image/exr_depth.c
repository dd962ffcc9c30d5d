/* Depth EXR files through OpenEXR's C API (layout in image.h). */
#include "image/image.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <openexr.h>

#include "util/err.h"

/* OpenEXR's default error handler prints to stderr; this one keeps the last message instead. */
static _Thread_local char exr_msg[256];

static void keep_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    snprintf(exr_msg, sizeof exr_msg, "%s (%s)", msg ? msg : "", exr_get_error_code_as_string(code));
    err_one_line(exr_msg); /* it may quote the file's bytes (an attribute's type string) */
}

static const char *why(exr_result_t rc)
{
    return exr_msg[0] ? exr_msg : exr_get_default_error_message(rc);
}

/* OpenEXR 3.1's ZIP encoder (Debian's 3.1.5) keeps zlib's output when it is exactly as long as
 * the raw chunk, while every reader takes a chunk whose stored size equals its raw size as
 * uncompressed, so such a chunk reads back as garbage (upstream issue 2306, fixed in 3.4).
 * This compressor runs the library's and, in that case, stores the raw bytes as the file
 * format says. The library's routine is passed through the pipeline's user-data pointer. */
typedef struct {
    exr_result_t (*compress)(exr_encode_pipeline_t *);
} zip_guard_t;

static exr_result_t zip_guarded(exr_encode_pipeline_t *enc)
{
    const zip_guard_t *g = enc->encoding_user_data;
    exr_result_t rc = g->compress(enc);
    if (rc == EXR_ERR_SUCCESS && enc->compressed_bytes == enc->packed_bytes &&
        enc->compressed_buffer != enc->packed_buffer)
        memcpy(enc->compressed_buffer, enc->packed_buffer, enc->packed_bytes);
    return rc;
}

int image_exr_write_depth(const char *path, int width, int height, const float *depth_m,
                          const image_intrinsics_t *intr, char *err, size_t errsz)
{
    if (width < 1 || height < 1 || !depth_m)
        return err_fail(err, errsz, IMAGE_EARG, "bad depth image size %dx%d for '%s'", width,
                        height, path);
    exr_msg[0] = '\0';
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = keep_error;
    exr_context_t ctx = NULL;
    exr_result_t rc = exr_start_write(&ctx, path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rc != EXR_ERR_SUCCESS)
        return err_fail(err, errsz, IMAGE_EIO, "cannot create '%s': %s", path, why(rc));
    int part = 0;
    rc = exr_add_part(ctx, "depth", EXR_STORAGE_SCANLINE, &part);
    if (!rc)
        rc = exr_initialize_required_attr_simple(ctx, part, width, height, EXR_COMPRESSION_ZIP);
    if (!rc)
        rc = exr_add_channel(ctx, part, "Z", EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LINEAR, 1, 1);
    if (!rc && intr) {
        rc = exr_attr_set_float(ctx, part, "fx", intr->fx);
        if (!rc) rc = exr_attr_set_float(ctx, part, "fy", intr->fy);
        if (!rc) rc = exr_attr_set_float(ctx, part, "cx", intr->cx);
        if (!rc) rc = exr_attr_set_float(ctx, part, "cy", intr->cy);
    }
    if (!rc)
        rc = exr_write_header(ctx);
    int32_t lines = 1;
    if (!rc)
        rc = exr_get_scanlines_per_chunk(ctx, part, &lines);
    exr_encode_pipeline_t enc;
    memset(&enc, 0, sizeof enc);
    int have_enc = 0;
    zip_guard_t guard = {NULL};
    for (int y = 0; !rc && y < height; y += lines) {
        exr_chunk_info_t ci;
        rc = exr_write_scanline_chunk_info(ctx, part, y, &ci);
        if (rc)
            break;
        rc = have_enc ? exr_encoding_update(ctx, part, &ci, &enc)
                      : exr_encoding_initialize(ctx, part, &ci, &enc);
        if (rc)
            break;
        enc.channels[0].encode_from_ptr = (const uint8_t *)(depth_m + (size_t)y * width);
        enc.channels[0].user_pixel_stride = 4;
        enc.channels[0].user_line_stride = 4 * width;
        enc.channels[0].user_data_type = EXR_PIXEL_FLOAT;
        enc.channels[0].user_bytes_per_element = 4;
        if (!have_enc) {
            have_enc = 1;
            rc = exr_encoding_choose_default_routines(ctx, part, &enc);
            if (rc)
                break;
        }
        if (enc.compress_fn && enc.compress_fn != zip_guarded) {
            guard.compress = enc.compress_fn;
            enc.compress_fn = zip_guarded;
            enc.encoding_user_data = &guard;
        }
        rc = exr_encoding_run(ctx, part, &enc);
    }
    if (have_enc)
        exr_encoding_destroy(ctx, &enc);
    exr_result_t frc = exr_finish(&ctx);
    if (!rc)
        rc = frc;
    if (rc)
        return err_fail(err, errsz, IMAGE_EIO, "cannot write depth EXR '%s': %s", path, why(rc));
    return IMAGE_OK;
}

int image_exr_read_depth(const char *path, int *width, int *height, float **depth_m,
                         image_intrinsics_t *intr, char *err, size_t errsz)
{
    *depth_m = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return err_fail(err, errsz, IMAGE_EIO, "cannot open '%s': %s", path, strerror(errno));
    fclose(fp);
    exr_msg[0] = '\0';
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = keep_error;
    exr_context_t ctx = NULL;
    exr_result_t rc = exr_start_read(&ctx, path, &init);
    if (rc != EXR_ERR_SUCCESS) {
        exr_finish(&ctx);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a readable EXR: %s", path, why(rc));
    }
    int code = IMAGE_OK;
    exr_storage_t st;
    exr_attr_box2i_t dw;
    const exr_attr_chlist_t *chl = NULL;
    int32_t lines = 1;
    if (exr_get_storage(ctx, 0, &st) || st != EXR_STORAGE_SCANLINE) {
        exr_finish(&ctx);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a scanline EXR (tiled or deep)",
                        path);
    }
    if (exr_get_data_window(ctx, 0, &dw) || exr_get_channels(ctx, 0, &chl) ||
        exr_get_scanlines_per_chunk(ctx, 0, &lines) || !chl) {
        exr_finish(&ctx);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s': bad EXR header: %s", path, why(rc));
    }
    int64_t w = (int64_t)dw.max.x - dw.min.x + 1, h = (int64_t)dw.max.y - dw.min.y + 1;
    /* The data window is the header's claim: checked before any pixel is allocated. */
    if (image_check_size(path, w, h, err, errsz)) {
        exr_finish(&ctx);
        return IMAGE_EFORMAT;
    }
    const char *want = NULL;
    static const char *const names[] = {"Z", "Y", "R"};
    for (int k = 0; k < 3 && !want; k++)
        for (int c = 0; c < chl->num_channels; c++)
            if (!strcmp(chl->entries[c].name.str, names[k]) && chl->entries[c].x_sampling == 1 &&
                chl->entries[c].y_sampling == 1)
                want = names[k];
    if (!want) {
        exr_finish(&ctx);
        return err_fail(err, errsz, IMAGE_EFORMAT, "'%s' has no full-resolution Z channel", path);
    }
    float *buf = calloc((size_t)(w * h), sizeof(float));
    if (!buf) {
        exr_finish(&ctx);
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory for a %lldx%lld depth image",
                        (long long)w, (long long)h);
    }
    exr_decode_pipeline_t dec;
    memset(&dec, 0, sizeof dec);
    int have_dec = 0;
    for (int64_t y = dw.min.y; !rc && y <= dw.max.y; y += lines) {
        exr_chunk_info_t ci;
        rc = exr_read_scanline_chunk_info(ctx, 0, (int)y, &ci);
        if (rc)
            break;
        rc = have_dec ? exr_decoding_update(ctx, 0, &ci, &dec)
                      : exr_decoding_initialize(ctx, 0, &ci, &dec);
        if (rc)
            break;
        for (int c = 0; c < dec.channel_count; c++) {
            exr_coding_channel_info_t *ch = &dec.channels[c];
            if (strcmp(ch->channel_name, want)) {
                ch->decode_to_ptr = NULL;
                continue;
            }
            int64_t row = ci.start_y - dw.min.y;
            if (row < 0 || row + ci.height > h) {
                rc = EXR_ERR_CORRUPT_CHUNK;
                break;
            }
            ch->decode_to_ptr = (uint8_t *)(buf + row * w);
            ch->user_pixel_stride = 4;
            ch->user_line_stride = (int32_t)(4 * w);
            ch->user_data_type = EXR_PIXEL_FLOAT;
            ch->user_bytes_per_element = 4;
        }
        if (rc)
            break;
        if (!have_dec) {
            have_dec = 1;
            rc = exr_decoding_choose_default_routines(ctx, 0, &dec);
            if (rc)
                break;
        }
        rc = exr_decoding_run(ctx, 0, &dec);
    }
    if (have_dec)
        exr_decoding_destroy(ctx, &dec);
    if (rc) {
        code =
            err_fail(err, errsz, IMAGE_EFORMAT, "cannot decode depth EXR '%s': %s", path, why(rc));
        free(buf);
        buf = NULL;
    } else if (intr) {
        memset(intr, 0, sizeof *intr);
        intr->width = (int)w;
        intr->height = (int)h;
        /* A non-finite attribute is as good as none: 0, unknown (never NaN on a pipe). */
        float v;
        if (!exr_attr_get_float(ctx, 0, "fx", &v) && isfinite(v)) intr->fx = v;
        if (!exr_attr_get_float(ctx, 0, "fy", &v) && isfinite(v)) intr->fy = v;
        if (!exr_attr_get_float(ctx, 0, "cx", &v) && isfinite(v)) intr->cx = v;
        if (!exr_attr_get_float(ctx, 0, "cy", &v) && isfinite(v)) intr->cy = v;
    }
    exr_finish(&ctx);
    if (buf) {
        *depth_m = buf;
        *width = (int)w;
        *height = (int)h;
    }
    return code;
}

int image_exr_write_depth_mm(const char *path, int width, int height, const uint16_t *mm,
                             const image_intrinsics_t *intr, char *err, size_t errsz)
{
    if (width < 1 || height < 1 || !mm)
        return err_fail(err, errsz, IMAGE_EARG, "bad depth image size %dx%d for '%s'", width,
                        height, path);
    size_t n = (size_t)width * height;
    float *m = malloc(n * sizeof *m);
    if (!m)
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory");
    for (size_t i = 0; i < n; i++)
        m[i] = (float)mm[i] / 1000.0f;
    int rc = image_exr_write_depth(path, width, height, m, intr, err, errsz);
    free(m);
    return rc;
}

int image_exr_read_depth_mm(const char *path, int *width, int *height, uint16_t **mm,
                            image_intrinsics_t *intr, char *err, size_t errsz)
{
    float *m;
    *mm = NULL;
    int rc = image_exr_read_depth(path, width, height, &m, intr, err, errsz);
    if (rc)
        return rc;
    size_t n = (size_t)*width * *height;
    uint16_t *o = malloc(n * sizeof *o + 1);
    if (!o) {
        free(m);
        return err_fail(err, errsz, IMAGE_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++) {
        float v = m[i] * 1000.0f;
        o[i] = !(v > 0) ? 0 : v >= 65534.5f ? 65535 : (uint16_t)lrintf(v);
    }
    free(m);
    *mm = o;
    return IMAGE_OK;
}
