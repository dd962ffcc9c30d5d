/* FlexBuffers reader (flexbuf.h). */
#include "cnn/flexbuf.h"

#include <math.h>
#include <string.h>

static int width_ok(int w) { return w == 1 || w == 2 || w == 4 || w == 8; }

/* The unsigned little-endian value of w bytes at pos. */
static int rd_uint(const uint8_t *b, size_t len, size_t pos, int w, uint64_t *v)
{
    if (!width_ok(w) || pos > len || (size_t)w > len - pos)
        return -1;
    uint64_t x = 0;
    for (int k = w - 1; k >= 0; k--)
        x = x << 8 | b[pos + (size_t)k];
    *v = x;
    return 0;
}

static int rd_int(const uint8_t *b, size_t len, size_t pos, int w, int64_t *v)
{
    uint64_t u;
    if (rd_uint(b, len, pos, w, &u))
        return -1;
    if (w < 8 && (u >> (8 * w - 1)) & 1) /* sign-extend */
        u |= ~(uint64_t)0 << (8 * w);
    memcpy(v, &u, sizeof *v);
    return 0;
}

static int rd_float(const uint8_t *b, size_t len, size_t pos, int w, double *v)
{
    uint64_t u;
    if ((w != 4 && w != 8) || rd_uint(b, len, pos, w, &u))
        return -1;
    if (w == 4) {
        uint32_t u32 = (uint32_t)u;
        float f;
        memcpy(&f, &u32, sizeof f);
        *v = f;
    } else {
        memcpy(v, &u, sizeof *v);
    }
    return 0;
}

/* Where an offset-typed value points: the offset stored at pos (parent_width bytes) back from
 * pos; a zero offset (the value itself) is refused. */
static int target(const fxb_ref_t *r, size_t *t)
{
    uint64_t off;
    if (rd_uint(r->b, r->len, r->pos, r->parent_width, &off) || off == 0 || off > r->pos)
        return -1;
    *t = r->pos - (size_t)off;
    return 0;
}

int fxb_root(const uint8_t *b, size_t len, fxb_ref_t *out)
{
    if (!b || len < 3)
        return -1;
    int rw = b[len - 1], packed = b[len - 2];
    if (!width_ok(rw) || (size_t)rw > len - 2)
        return -1;
    out->b = b;
    out->len = len;
    out->pos = len - 2 - (size_t)rw;
    out->parent_width = rw;
    out->width = 1 << (packed & 3);
    out->type = packed >> 2;
    return 0;
}

static int is_typed(int t) { return (t >= FXB_VECTOR_INT && t <= FXB_VECTOR_KEY + 1) || t == 36; }
static int is_fixed(int t) { return t >= FXB_VECTOR_INT2 && t <= FXB_VECTOR_INT4 + 2; }

int64_t fxb_size(const fxb_ref_t *r)
{
    size_t t;
    int w = r->width;
    if (!(r->type == FXB_MAP || r->type == FXB_VECTOR || is_typed(r->type) || is_fixed(r->type)) ||
        target(r, &t))
        return -1;
    uint64_t n;
    if (is_fixed(r->type))
        n = (uint64_t)((r->type - FXB_VECTOR_INT2) / 3 + 2);
    else if (t < (size_t)w || rd_uint(r->b, r->len, t - (size_t)w, w, &n))
        return -1;
    /* the elements (and an untyped vector's type bytes) inside the buffer */
    uint64_t per = (uint64_t)w + (r->type == FXB_MAP || r->type == FXB_VECTOR);
    if (n > (r->len - t) / per)
        return -1;
    return (int64_t)n;
}

int fxb_elem(const fxb_ref_t *r, int64_t i, fxb_ref_t *out)
{
    int64_t n = fxb_size(r);
    size_t t;
    if (n < 0 || i < 0 || i >= n || target(r, &t))
        return -1;
    int w = r->width;
    *out = *r;
    out->pos = t + (size_t)i * (size_t)w;
    out->parent_width = w;
    if (r->type == FXB_MAP || r->type == FXB_VECTOR) {
        int packed = r->b[t + (size_t)n * (size_t)w + (size_t)i];
        out->type = packed >> 2;
        out->width = 1 << (packed & 3);
    } else if (is_fixed(r->type)) {
        out->type = (r->type - FXB_VECTOR_INT2) % 3 + FXB_INT;
        out->width = w;
    } else {
        out->type = r->type == 36 ? FXB_BOOL : r->type - FXB_VECTOR_INT + FXB_INT;
        out->width = w;
    }
    return 0;
}

int fxb_key(const fxb_ref_t *r, int64_t i, const char **key)
{
    int64_t n = fxb_size(r);
    size_t t;
    int w = r->width;
    if (r->type != FXB_MAP || n < 0 || i < 0 || i >= n || target(r, &t) || t < 3 * (size_t)w)
        return -1;
    uint64_t kbw, kn;
    fxb_ref_t keys = {r->b, r->len, t - 3 * (size_t)w, w, 0, FXB_VECTOR_KEY};
    if (rd_uint(r->b, r->len, t - 2 * (size_t)w, w, &kbw) || kbw > 8 || !width_ok((int)kbw))
        return -1;
    keys.width = (int)kbw;
    size_t kt;
    if (target(&keys, &kt) || kt < kbw || rd_uint(r->b, r->len, kt - kbw, (int)kbw, &kn) ||
        kn != (uint64_t)n || (uint64_t)n > (r->len - kt) / kbw)
        return -1;
    fxb_ref_t k = {r->b, r->len, kt + (size_t)i * kbw, (int)kbw, 1, FXB_KEY};
    size_t s;
    if (target(&k, &s))
        return -1;
    const uint8_t *nul = memchr(r->b + s, 0, r->len - s);
    if (!nul)
        return -1;
    /* A key is a name the messages quote ("unknown custom option '...'"): a control byte (a
     * newline, an escape) would break that one-line error, and no real model has one. */
    for (const uint8_t *q = r->b + s; q < nul; q++)
        if (*q < 0x20 || *q == 0x7f)
            return -1;
    *key = (const char *)(r->b + s);
    return 0;
}

/* The position and width a scalar's bytes are read from (inline or indirect). */
static int scalar_at(const fxb_ref_t *r, int indirect, size_t *pos, int *w)
{
    if (!indirect) {
        *pos = r->pos;
        *w = r->parent_width;
        return 0;
    }
    *w = r->width;
    return target(r, pos);
}

int fxb_int(const fxb_ref_t *r, int64_t *v)
{
    size_t pos;
    int w;
    switch (r->type) {
    case FXB_INT:
    case FXB_INDIRECT_INT:
        return scalar_at(r, r->type == FXB_INDIRECT_INT, &pos, &w) ? -1
                                                                   : rd_int(r->b, r->len, pos, w, v);
    case FXB_UINT:
    case FXB_INDIRECT_UINT:
    case FXB_BOOL: {
        uint64_t u;
        if (scalar_at(r, r->type == FXB_INDIRECT_UINT, &pos, &w) ||
            rd_uint(r->b, r->len, pos, w, &u) || u > (uint64_t)INT64_MAX)
            return -1;
        *v = (int64_t)u;
        return 0;
    }
    case FXB_FLOAT:
    case FXB_INDIRECT_FLOAT: {
        double d;
        if (fxb_float(r, &d) || !(d >= -9.2e18 && d <= 9.2e18) || d != floor(d))
            return -1;
        *v = (int64_t)d;
        return 0;
    }
    }
    return -1;
}

int fxb_float(const fxb_ref_t *r, double *v)
{
    size_t pos;
    int w;
    if (r->type == FXB_FLOAT || r->type == FXB_INDIRECT_FLOAT)
        return scalar_at(r, r->type == FXB_INDIRECT_FLOAT, &pos, &w)
                   ? -1
                   : rd_float(r->b, r->len, pos, w, v);
    int64_t i;
    if (r->type == FXB_FLOAT || fxb_int(r, &i))
        return -1;
    *v = (double)i;
    return 0;
}
