/* Camera intrinsics files: one JSON object (image.h). */
#include "image/image.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

int image_intrinsics_write(const char *path, const image_intrinsics_t *in, char *err,
                           size_t errsz)
{
    FILE *fp = fopen(path, "w");
    if (!fp)
        return err_fail(err, errsz, IMAGE_EIO, "cannot create '%s': %s", path, strerror(errno));
    /* %.9g keeps every float exactly */
    fprintf(fp, "{\"width\":%d,\"height\":%d,\"fx\":%.9g,\"fy\":%.9g,\"cx\":%.9g,\"cy\":%.9g}\n",
            in->width, in->height, in->fx, in->fy, in->cx, in->cy);
    if (fclose(fp) != 0)
        return err_fail(err, errsz, IMAGE_EIO, "write error on '%s': %s", path, strerror(errno));
    return IMAGE_OK;
}

/* The number after "key": in text, or NAN. */
static double json_number(const char *text, const char *key)
{
    char pat[32];
    snprintf(pat, sizeof pat, "\"%s\"", key);
    const char *p = strstr(text, pat);
    if (!p)
        return NAN;
    p += strlen(pat);
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')
        p++;
    if (*p++ != ':')
        return NAN;
    char *end;
    double v = strtod(p, &end);
    return end == p ? NAN : v;
}

int image_intrinsics_read(const char *path, image_intrinsics_t *out, char *err, size_t errsz)
{
    FILE *fp = fopen(path, "r");
    if (!fp)
        return err_fail(err, errsz, IMAGE_EIO, "cannot open '%s': %s", path, strerror(errno));
    char text[4096];
    size_t n = fread(text, 1, sizeof text - 1, fp);
    fclose(fp);
    text[n] = '\0';
    static const char *const keys[6] = {"width", "height", "fx", "fy", "cx", "cy"};
    double v[6];
    for (int k = 0; k < 6; k++) {
        v[k] = json_number(text, keys[k]);
        /* |v| < 1e9: finite as a double is not enough, the fields are floats (1e39 would
         * become Inf) and no camera has a focal length or centre beyond that in pixels. */
        int ok = isfinite(v[k]) && fabs(v[k]) < 1e9;
        if (k < 2)
            ok = ok && v[k] >= 1 && v[k] <= 65535 && v[k] == floor(v[k]);
        else if (k < 4)
            ok = ok && v[k] > 0;
        if (!ok)
            return err_fail(err, errsz, IMAGE_EFORMAT, "'%s': missing or bad \"%s\" (want a JSON "
                            "object with width, height, fx, fy, cx, cy)", path, keys[k]);
    }
    /* The size every image of the recording will be checked against: the budget first. */
    if (image_check_size(path, (long long)v[0], (long long)v[1], err, errsz))
        return IMAGE_EFORMAT;
    out->width = (int)v[0];
    out->height = (int)v[1];
    out->fx = (float)v[2];
    out->fy = (float)v[3];
    out->cx = (float)v[4];
    out->cy = (float)v[5];
    return IMAGE_OK;
}
