/* Table-driven payload codec (contract in schema.h). Payloads are packed little-endian; the
 * in-memory structs are native, so every element goes through get_/put_ helpers. */
#include "schema.h"

#include "frame.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

size_t schema_kind_size(schema_kind_t k)
{
    switch (k) {
    case SK_U8: case SK_CHAR: return 1;
    case SK_U16: case SK_I16: return 2;
    case SK_U32: case SK_I32: case SK_F32: return 4;
    case SK_U64: case SK_I64: case SK_F64: return 8;
    }
    return 0;
}

/* The payload is little-endian; on a little-endian host an array's bytes are its native
 * layout and decode/encode are plain copies. */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define HOST_LITTLE_ENDIAN 1
#else
#define HOST_LITTLE_ENDIAN 0
#endif

static uint64_t load_le(const uint8_t *p, size_t n)
{
    uint64_t v = 0;
    for (size_t i = 0; i < n; i++)
        v |= (uint64_t)p[i] << (8 * i);
    return v;
}

static void store_le(uint8_t *p, uint64_t v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

/* Convert between packed little-endian bytes and a native element. */
static void unpack_elem(schema_kind_t k, const uint8_t *src, void *dst)
{
    uint64_t v = load_le(src, schema_kind_size(k));
    switch (k) {
    case SK_U8: case SK_CHAR: *(uint8_t *)dst = (uint8_t)v; break;
    case SK_U16: *(uint16_t *)dst = (uint16_t)v; break;
    case SK_I16: *(int16_t *)dst = (int16_t)(uint16_t)v; break;
    case SK_U32: *(uint32_t *)dst = (uint32_t)v; break;
    case SK_I32: *(int32_t *)dst = (int32_t)(uint32_t)v; break;
    case SK_U64: *(uint64_t *)dst = v; break;
    case SK_I64: *(int64_t *)dst = (int64_t)v; break;
    case SK_F32: { uint32_t u = (uint32_t)v; memcpy(dst, &u, 4); break; }
    case SK_F64: memcpy(dst, &v, 8); break;
    }
}

static void pack_elem(schema_kind_t k, const void *src, uint8_t *dst)
{
    uint64_t v = 0;
    switch (k) {
    case SK_U8: case SK_CHAR: v = *(const uint8_t *)src; break;
    case SK_U16: v = *(const uint16_t *)src; break;
    case SK_I16: v = (uint16_t) * (const int16_t *)src; break;
    case SK_U32: v = *(const uint32_t *)src; break;
    case SK_I32: v = (uint32_t) * (const int32_t *)src; break;
    case SK_U64: v = *(const uint64_t *)src; break;
    case SK_I64: v = (uint64_t) * (const int64_t *)src; break;
    case SK_F32: { uint32_t u; memcpy(&u, src, 4); v = u; break; }
    case SK_F64: memcpy(&v, src, 8); break;
    }
    store_le(dst, v, schema_kind_size(k));
}

static uint64_t native_uint(schema_kind_t k, const void *p)
{
    switch (k) {
    case SK_U8: case SK_CHAR: return *(const uint8_t *)p;
    case SK_U16: return *(const uint16_t *)p;
    case SK_U32: return *(const uint32_t *)p;
    case SK_U64: return *(const uint64_t *)p;
    default: return 0;
    }
}

/* Element count of field i given the already-known integer field values vals[].
 * Returns 0 and sets *overflow when the product does not fit comfortably. */
static uint64_t field_count(const schema_field_t *f, const uint64_t *vals, int *overflow)
{
    if (f->shape == 0)
        return 1;
    if (f->shape == 1)
        return f->fixed_count;
    uint64_t n = f->const_factor;
    for (int j = 0; j < f->n_factor_fields; j++) {
        uint64_t v = vals[f->factor_fields[j]];
        if (v != 0 && n > (uint64_t)FRAME_MAX_PAYLOAD / v) {
            *overflow = 1;
            return 0;
        }
        n *= v;
    }
    if (n > FRAME_MAX_PAYLOAD)
        *overflow = 1;
    return n;
}

#define MAX_FIELDS 32

/* Where field f's elements are in the struct at base: in place, or (shape 2, a variable-length
 * array) behind the pointer stored there. */
static const uint8_t *field_elems(const schema_field_t *f, const uint8_t *base)
{
    const uint8_t *p = base + f->offset;
    if (f->shape == 2)
        memcpy(&p, base + f->offset, sizeof p);
    return p;
}

/* The finiteness rule (issue 12), applied to n packed-or-native elements at p of float field f:
 * 0 when every element is finite or the schema marks the field `nonfinite`, else FRAME_ESCHEMA
 * with "TYPE field NAME[i] is NaN/infinite" in err. The elements are native floats in memory on
 * both paths (decode checks after unpacking, encode before packing). */
static int check_finite(const schema_type_t *s, const schema_field_t *f, const uint8_t *p,
                        uint64_t n, const char *what, char *err, size_t errsz)
{
    if (f->nonfinite || (f->kind != SK_F32 && f->kind != SK_F64))
        return 0;
    for (uint64_t e = 0; e < n; e++) {
        double v;
        if (f->kind == SK_F32) {
            float x;
            memcpy(&x, p + 4 * e, 4);
            v = x;
        } else {
            memcpy(&v, p + 8 * e, 8);
        }
        if (isfinite(v))
            continue;
        const char *val = isnan(v) ? "NaN" : v > 0 ? "+Inf" : "-Inf";
        if (f->shape == 0)
            return err_fail(err, errsz, FRAME_ESCHEMA, "%s field %s is %s (%s)", s->name,
                            f->name, val, what);
        return err_fail(err, errsz, FRAME_ESCHEMA, "%s field %s[%llu] is %s (%s)", s->name,
                        f->name, (unsigned long long)e, val, what);
    }
    return 0;
}

#define DECODE_WHAT "numbers on a pipe must be finite; the producer upstream is at fault"
#define ENCODE_WHAT "refusing to write it; a bad input or a numeric bug produced it"

int schema_decode(const schema_type_t *s, const uint8_t *payload, size_t len, void *out,
                  char *err, size_t errsz)
{
    uint64_t vals[MAX_FIELDS] = {0};
    uint8_t *base = out;
    memset(out, 0, s->struct_size);
    size_t pos = 0;
    for (int i = 0; i < s->n_fields && i < MAX_FIELDS; i++) {
        const schema_field_t *f = &s->fields[i];
        size_t es = schema_kind_size(f->kind);
        int overflow = 0;
        uint64_t n = field_count(f, vals, &overflow);
        if (overflow || n * es > len - pos) {
            schema_release(s, out);
            return err_fail(err, errsz, FRAME_ESCHEMA,
                            "%s payload too short for field %s (%llu elements at byte %zu of %zu)",
                            s->name, f->name, (unsigned long long)n, pos, len);
        }
        if (f->shape == 0) {
            unpack_elem(f->kind, payload + pos, base + f->offset);
            vals[i] = native_uint(f->kind, base + f->offset);
        } else {
            uint8_t *dst = base + f->offset;
            if (f->shape == 2) {
                /* +1 keeps char arrays NUL-terminated and avoids malloc(0). */
                uint8_t *arr = calloc((size_t)n + 1, es);
                if (!arr) {
                    schema_release(s, out);
                    return FRAME_ENOMEM;
                }
                memcpy(dst, &arr, sizeof arr);
                dst = arr;
            }
            if (HOST_LITTLE_ENDIAN)
                memcpy(dst, payload + pos, (size_t)(n * es)); /* images: one copy, not per pixel */
            else
                for (uint64_t e = 0; e < n; e++)
                    unpack_elem(f->kind, payload + pos + e * es, dst + e * es);
        }
        if (check_finite(s, f, field_elems(f, base), n, DECODE_WHAT, err, errsz)) {
            schema_release(s, out);
            return FRAME_ESCHEMA;
        }
        pos += (size_t)(n * es);
    }
    if (pos != len) {
        schema_release(s, out);
        return err_fail(err, errsz, FRAME_ESCHEMA, "%s payload has %zu bytes, its fields take %zu",
                        s->name, len, pos);
    }
    return 0;
}

void schema_release(const schema_type_t *s, void *obj)
{
    uint8_t *base = obj;
    for (int i = 0; i < s->n_fields; i++) {
        if (s->fields[i].shape != 2)
            continue;
        void *p;
        memcpy(&p, base + s->fields[i].offset, sizeof p);
        free(p);
        p = NULL;
        memcpy(base + s->fields[i].offset, &p, sizeof p);
    }
}

size_t schema_encoded_size(const schema_type_t *s, const void *obj, char *err, size_t errsz)
{
    uint64_t vals[MAX_FIELDS] = {0};
    const uint8_t *base = obj;
    uint64_t total = 0;
    for (int i = 0; i < s->n_fields && i < MAX_FIELDS; i++) {
        const schema_field_t *f = &s->fields[i];
        int overflow = 0;
        uint64_t n = field_count(f, vals, &overflow);
        if (f->shape == 0)
            vals[i] = native_uint(f->kind, base + f->offset);
        const uint8_t *p = field_elems(f, base);
        if (f->shape == 2 && n > 0 && !p) {
            err_fail(err, errsz, FRAME_ESCHEMA, "%s field %s: %llu elements but no array",
                     s->name, f->name, (unsigned long long)n);
            return 0;
        }
        total += n * schema_kind_size(f->kind);
        if (overflow || total > FRAME_MAX_PAYLOAD) {
            err_fail(err, errsz, FRAME_ESCHEMA, "%s payload over %u bytes at field %s", s->name,
                     FRAME_MAX_PAYLOAD, f->name);
            return 0;
        }
        /* Checked here, before any byte is placed in a writer's buffer: schema_encode and
         * schema_write both size the payload first. */
        if (check_finite(s, f, p, n, ENCODE_WHAT, err, errsz))
            return 0;
    }
    return (size_t)total;
}

size_t schema_encode(const schema_type_t *s, const void *obj, uint8_t *buf, size_t cap,
                     char *err, size_t errsz)
{
    size_t need = schema_encoded_size(s, obj, err, errsz);
    if (need == 0 && s->n_fields > 0) {
        /* A type whose fields are all empty arrays has size 0 legitimately only if it has no
         * scalars; every schema has at least one scalar, so 0 means an error. */
        return 0;
    }
    if (need > cap) {
        err_fail(err, errsz, FRAME_ESCHEMA, "%s payload needs %zu bytes, buffer has %zu", s->name,
                 need, cap);
        return 0;
    }
    uint64_t vals[MAX_FIELDS] = {0};
    const uint8_t *base = obj;
    size_t pos = 0;
    for (int i = 0; i < s->n_fields && i < MAX_FIELDS; i++) {
        const schema_field_t *f = &s->fields[i];
        size_t es = schema_kind_size(f->kind);
        int overflow = 0;
        uint64_t n = field_count(f, vals, &overflow);
        const uint8_t *src = field_elems(f, base);
        if (f->shape == 0)
            vals[i] = native_uint(f->kind, src);
        if (HOST_LITTLE_ENDIAN && n > 0)
            memcpy(buf + pos, src, (size_t)(n * es));
        else
            for (uint64_t e = 0; e < n; e++)
                pack_elem(f->kind, src + e * es, buf + pos + e * es);
        pos += (size_t)(n * es);
    }
    return pos;
}

/* ---- JSON ---- */

static double elem_as_double(schema_kind_t k, const uint8_t *p)
{
    union { uint8_t u8; uint16_t u16; int16_t i16; uint32_t u32; int32_t i32; uint64_t u64;
            int64_t i64; float f32; double f64; } v;
    unpack_elem(k, p, &v);
    switch (k) {
    case SK_U8: case SK_CHAR: return v.u8;
    case SK_U16: return v.u16;
    case SK_I16: return v.i16;
    case SK_U32: return v.u32;
    case SK_I32: return v.i32;
    case SK_U64: return (double)v.u64;
    case SK_I64: return (double)v.i64;
    case SK_F32: return v.f32;
    case SK_F64: return v.f64;
    }
    return 0;
}

static void print_elem(FILE *out, schema_kind_t k, const uint8_t *p)
{
    union { uint8_t u8; uint16_t u16; int16_t i16; uint32_t u32; int32_t i32; uint64_t u64;
            int64_t i64; float f32; double f64; } v;
    unpack_elem(k, p, &v);
    switch (k) {
    case SK_U8: case SK_CHAR: fprintf(out, "%u", v.u8); break;
    case SK_U16: fprintf(out, "%u", v.u16); break;
    case SK_I16: fprintf(out, "%d", v.i16); break;
    case SK_U32: fprintf(out, "%u", v.u32); break;
    case SK_I32: fprintf(out, "%d", v.i32); break;
    case SK_U64: fprintf(out, "%llu", (unsigned long long)v.u64); break;
    case SK_I64: fprintf(out, "%lld", (long long)v.i64); break;
    case SK_F32:
        /* JSON has no NaN/Inf: print null so the line stays parseable. %.9g round-trips. */
        if (isfinite(v.f32)) fprintf(out, "%.9g", (double)v.f32); else fputs("null", out);
        break;
    case SK_F64:
        if (isfinite(v.f64)) fprintf(out, "%.17g", v.f64); else fputs("null", out);
        break;
    }
}

static void print_json_string(FILE *out, const uint8_t *p, uint64_t n)
{
    fputc('"', out);
    for (uint64_t i = 0; i < n; i++) {
        unsigned c = p[i];
        if (c == '"' || c == '\\')
            fprintf(out, "\\%c", c);
        else if (c < 0x20 || c == 0x7f)
            fprintf(out, "\\u%04x", c);
        else
            fputc((int)c, out);
    }
    fputc('"', out);
}

int schema_print_json(const schema_type_t *s, const uint8_t *payload, size_t len, FILE *out,
                      char *err, size_t errsz)
{
    uint64_t vals[MAX_FIELDS] = {0};
    size_t pos = 0;
    /* Validate the whole layout first so that nothing is printed for a bad payload. */
    for (int pass = 0; pass < 2; pass++) {
        pos = 0;
        for (int i = 0; i < s->n_fields && i < MAX_FIELDS; i++) {
            const schema_field_t *f = &s->fields[i];
            size_t es = schema_kind_size(f->kind);
            int overflow = 0;
            uint64_t n = field_count(f, vals, &overflow);
            if (overflow || n * es > len - pos)
                return err_fail(err, errsz, FRAME_ESCHEMA, "%s payload too short for field %s",
                                s->name, f->name);
            const uint8_t *p = payload + pos;
            if (f->shape == 0) {
                uint64_t v = load_le(p, es);
                vals[i] = (f->kind == SK_U8 || f->kind == SK_U16 || f->kind == SK_U32 ||
                           f->kind == SK_U64) ? v : 0;
            }
            if (pass == 1) {
                fprintf(out, "%s\"%s\":", i ? "," : "", f->name);
                if (f->shape == 0) {
                    print_elem(out, f->kind, p);
                } else if (f->kind == SK_CHAR) {
                    print_json_string(out, p, n);
                } else if (f->summary) {
                    double mn = 0, mx = 0, sum = 0;
                    for (uint64_t e = 0; e < n; e++) {
                        double v = elem_as_double(f->kind, p + e * es);
                        if (e == 0 || v < mn) mn = v;
                        if (e == 0 || v > mx) mx = v;
                        sum += v;
                    }
                    fprintf(out, "{\"n\":%llu,\"min\":%.9g,\"max\":%.9g,\"mean\":%.9g}",
                            (unsigned long long)n, mn, mx, n ? sum / (double)n : 0.0);
                } else {
                    fputc('[', out);
                    for (uint64_t e = 0; e < n; e++) {
                        if (e)
                            fputc(',', out);
                        print_elem(out, f->kind, p + e * es);
                    }
                    fputc(']', out);
                }
            }
            pos += (size_t)(n * es);
        }
        if (pos != len)
            return err_fail(err, errsz, FRAME_ESCHEMA,
                            "%s payload has %zu bytes, its fields take %zu", s->name, len, pos);
    }
    return 0;
}

int schema_write(frame_writer_t *w, const schema_type_t *s, int64_t t_us, const void *obj,
                 char *err, size_t errsz)
{
    char why[256] = "";
    size_t len = schema_encoded_size(s, obj, why, sizeof why);
    if (len == 0) {
        /* Programs report frame_writer_error(w) (cli_check_write): give it the reason too, so
         * the message is never "cannot write X frame: " with nothing after it. */
        frame_writer_set_error(w, "%s", why);
        err_set(err, errsz, "%s", why);
        return FRAME_ESCHEMA;
    }
    uint8_t *dst = frame_write_begin(w, (uint32_t)len);
    if (!dst) {
        err_fail(err, errsz, FRAME_ESCHEMA, "%s", frame_writer_error(w));
        int rc = frame_writer_flush(w);
        return rc ? rc : FRAME_ENOMEM;
    }
    schema_encode(s, obj, dst, len, err, errsz);
    return frame_write_commit(w, s->type, t_us, (uint32_t)len);
}
