/* C3D reader and writer; layout notes in c3d.h. Offsets below are 0-based bytes; the C3D guide
 * numbers 16-bit words from 1 (word k is at byte 2(k-1)) and 512-byte blocks from 1. */
#include "c3d/c3d.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

#define BLOCK 512
#define KEY_POINTS 0x50          /* second header byte: 3D points + analog */
#define MAX_FILE (1ull << 31)    /* refuse to slurp more than 2 GiB */

void c3d_init(c3d_t *c) { memset(c, 0, sizeof *c); }

void c3d_free(c3d_t *c)
{
    if (!c)
        return;
    free(c->labels);
    free(c->points);
    free(c->residuals);
    free(c->cameras);
    free(c->analog);
    for (int i = 0; i < c->n_params; i++)
        free(c->params[i].data);
    free(c->params);
    memset(c, 0, sizeof *c);
}

int c3d_alloc(c3d_t *c, uint32_t n_points, uint32_t n_frames, uint32_t n_analog,
              uint32_t analog_per_frame)
{
    c3d_free(c);
    if (n_points > 65535 || n_analog > 65535 || analog_per_frame > 65535 ||
        (n_analog > 0 && analog_per_frame == 0))
        return AVF_EARG;
    size_t np = (size_t)n_points * n_frames;
    size_t na = (size_t)n_analog * analog_per_frame * n_frames;
    if (n_frames && (np / n_frames != n_points || np > SIZE_MAX / 16 || na > SIZE_MAX / 8))
        return AVF_ENOMEM;
    c->n_points = n_points;
    c->n_frames = n_frames;
    c->n_analog = n_analog;
    c->analog_per_frame = n_analog ? analog_per_frame : 0;
    c->labels = calloc((size_t)n_points + 1, C3D_LABEL_STRIDE);
    c->points = calloc(np * 3 + 1, sizeof(float));
    c->residuals = calloc(np + 1, sizeof(float));
    c->cameras = calloc(np + 1, 1);
    c->analog = calloc(na + 1, sizeof(float));
    if (!c->labels || !c->points || !c->residuals || !c->cameras || !c->analog) {
        c3d_free(c);
        return AVF_ENOMEM;
    }
    return AVF_OK;
}

/* ---------- byte order ---------- */

typedef struct {
    const uint8_t *b;
    size_t len;
    int proc;
} src_t;

static uint16_t get_u16(const src_t *s, size_t off)
{
    const uint8_t *p = s->b + off;
    return s->proc == C3D_PROC_MIPS ? (uint16_t)(p[0] << 8 | p[1]) : (uint16_t)(p[0] | p[1] << 8);
}

static int16_t get_i16(const src_t *s, size_t off) { return (int16_t)get_u16(s, off); }

static float bits_to_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, 4);
    return f;
}

static float get_f32(const src_t *s, size_t off)
{
    const uint8_t *p = s->b + off;
    switch (s->proc) {
    case C3D_PROC_MIPS:
        return bits_to_float((uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]);
    case C3D_PROC_DEC: {
        /* VAX F: word 0 holds sign, exponent (bias 128) and the top fraction bits, word 1 the
         * rest; reassembled as an IEEE pattern it reads 4x too large. Exponent 0 is zero. */
        uint32_t u = (uint32_t)p[1] << 24 | (uint32_t)p[0] << 16 | (uint32_t)p[3] << 8 | p[2];
        if (((u >> 23) & 0xff) == 0)
            return 0.0f;
        return bits_to_float(u) / 4.0f;
    }
    default:
        return bits_to_float((uint32_t)p[3] << 24 | (uint32_t)p[2] << 16 | (uint32_t)p[1] << 8 | p[0]);
    }
}

/* ---------- reading ---------- */

static int find_param_idx(const c3d_t *c, const char *group, const char *name)
{
    for (int i = 0; i < c->n_params; i++)
        if (!strcmp(c->params[i].group, group) && !strcmp(c->params[i].name, name))
            return i;
    return -1;
}

const c3d_param_t *c3d_find_param(const c3d_t *c, const char *group, const char *name)
{
    int i = find_param_idx(c, group, name);
    return i < 0 ? NULL : &c->params[i];
}

/* Numeric element k of a parameter as double; def when absent or not numeric. */
static double param_num(const c3d_param_t *p, uint32_t k, double def)
{
    if (!p || k >= p->n_elems)
        return def;
    switch (p->type) {
    case 1: return ((const uint8_t *)p->data)[k];
    case 2: return ((const int16_t *)p->data)[k];
    case 4: return ((const float *)p->data)[k];
    default: return def;
    }
}

/* Unsigned reading of a 16-bit count parameter (C3D stores counts up to 65535 in int16). */
static double param_count(const c3d_param_t *p, double def)
{
    if (p && p->type == 2 && p->n_elems >= 1)
        return (uint16_t)((const int16_t *)p->data)[0];
    return param_num(p, 0, def);
}

static void copy_trimmed(char *dst, size_t dstsz, const char *src, size_t n)
{
    size_t k = n < dstsz - 1 ? n : dstsz - 1;
    size_t m = 0;
    while (m < k && src[m])
        m++;
    while (m > 0 && (src[m - 1] == ' ' || src[m - 1] == '\0'))
        m--;
    memcpy(dst, src, m);
    dst[m] = '\0';
}

/* String element k of a char parameter (dims[0] = string length, dims[1] = count; fewer
 * dimensions hold one string); "" when absent. */
static void param_str(const c3d_param_t *p, uint32_t k, char *dst, size_t dstsz)
{
    dst[0] = '\0';
    if (!p || p->type != -1)
        return;
    uint32_t w = p->n_dims >= 1 ? (uint32_t)p->dims[0] : 1;
    uint32_t n = p->n_dims >= 2 ? (w ? p->n_elems / w : 0) : 1;
    if (k >= n || w == 0)
        return;
    copy_trimmed(dst, dstsz, (const char *)p->data + (size_t)k * w, w);
}

static int parse_params(const src_t *s, size_t start, size_t end, c3d_t *c, char *err,
                        size_t errsz)
{
    char groups[128][128];
    int have_group[128] = {0};
    int cap = 0;
    size_t pos = start + 4;
    while (pos + 2 <= end) {
        int nlen = abs((int8_t)s->b[pos]);
        int id = (int8_t)s->b[pos + 1];
        if (nlen == 0 || id == 0)
            break; /* end marker used by some writers */
        if (id == -128)
            return err_fail(err, errsz, AVF_EFORMAT, "group id -128 at byte %zu (want -1..-127)",
                            pos);
        if (nlen > 127) /* the sign is the "locked" flag: -128 is no length */
            return err_fail(err, errsz, AVF_EFORMAT, "name length -128 at byte %zu (want 1..127)",
                            pos);
        size_t name_at = pos + 2, off_at = name_at + (size_t)nlen;
        if (off_at + 2 > end)
            return err_fail(err, errsz, AVF_EFORMAT, "parameter record at byte %zu runs past the "
                            "parameter section", pos);
        int16_t next = get_i16(s, off_at);
        size_t body = off_at + 2;
        size_t next_pos = next == 0 ? end : off_at + (size_t)(int64_t)next;
        if (next != 0 && (next < 0 || next_pos <= pos || next_pos > end))
            return err_fail(err, errsz, AVF_EFORMAT, "parameter record at byte %zu points to byte "
                            "offset %d outside the parameter section", pos, next);
        if (id < 0) {
            memcpy(groups[-id], s->b + name_at, (size_t)nlen);
            groups[-id][nlen] = '\0';
            have_group[-id] = 1;
        } else {
            if (body + 2 > end)
                return err_fail(err, errsz, AVF_EFORMAT, "parameter at byte %zu truncated", pos);
            int type = (int8_t)s->b[body];
            int nd = s->b[body + 1];
            if ((type != -1 && type != 1 && type != 2 && type != 4) || nd > 7)
                return err_fail(err, errsz, AVF_EFORMAT, "parameter at byte %zu has type %d and %d "
                                "dimensions (want -1/1/2/4 and 0..7)", pos, type, nd);
            size_t dat = body + 2 + (size_t)nd;
            if (dat > end)
                return err_fail(err, errsz, AVF_EFORMAT, "parameter at byte %zu truncated", pos);
            uint64_t n = 1;
            c3d_param_t p;
            memset(&p, 0, sizeof p);
            for (int d = 0; d < nd; d++) {
                p.dims[d] = s->b[body + 2 + d];
                n *= (uint64_t)p.dims[d];
            }
            size_t esz = type == -1 ? 1 : (size_t)type;
            if (dat + n * esz > end)
                return err_fail(err, errsz, AVF_EFORMAT, "parameter at byte %zu: %llu values run "
                                "past the parameter section", pos, (unsigned long long)n);
            memcpy(p.name, s->b + name_at, (size_t)nlen);
            p.name[nlen] = '\0';
            p.type = type;
            p.n_dims = nd;
            p.n_elems = (uint32_t)n;
            /* group names are resolved once every group has been seen; keep the id for now */
            p.group[0] = (char)id;
            p.data = malloc(n * esz + 1);
            if (!p.data)
                return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading parameters");
            for (uint64_t k = 0; k < n; k++) {
                size_t at = dat + k * esz;
                if (type == 2)
                    ((int16_t *)p.data)[k] = get_i16(s, at);
                else if (type == 4)
                    ((float *)p.data)[k] = get_f32(s, at);
                else
                    ((uint8_t *)p.data)[k] = s->b[at];
            }
            if (c->n_params == cap) {
                int ncap = cap ? 2 * cap : 32;
                c3d_param_t *np = realloc(c->params, (size_t)ncap * sizeof *np);
                if (!np) {
                    free(p.data);
                    return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading parameters");
                }
                c->params = np;
                cap = ncap;
            }
            c->params[c->n_params++] = p;
        }
        if (next == 0)
            break;
        pos = next_pos;
    }
    for (int i = 0; i < c->n_params; i++) {
        int id = (int8_t)c->params[i].group[0];
        if (id > 0 && have_group[id])
            memcpy(c->params[i].group, groups[id], sizeof groups[id]);
        else
            c->params[i].group[0] = '\0';
    }
    return AVF_OK;
}

/* The data section's layout as the header and parameters give it, checked against the file. */
typedef struct {
    double n_points, n_frames, n_analog, per, scale, rate, analog_rate;
    uint32_t first;
    int is_float;
    size_t per_frame, data_off;
} layout_t;

static int read_layout(const src_t *s, const c3d_t *c, size_t pstart, size_t pblock, layout_t *L,
                       char *err, size_t errsz)
{
    const size_t len = s->len;
    const c3d_param_t *p;
    L->n_points = param_count(c3d_find_param(c, "POINT", "USED"), get_u16(s, 2));
    float hscale = get_f32(s, 12);
    L->scale = param_num(c3d_find_param(c, "POINT", "SCALE"), 0, hscale);
    L->rate = param_num(c3d_find_param(c, "POINT", "RATE"), 0, get_f32(s, 20));
    double data_start = param_count(c3d_find_param(c, "POINT", "DATA_START"), get_u16(s, 16));
    uint32_t first = L->first = get_u16(s, 6), last = get_u16(s, 8);
    double hframes = last >= first ? (double)last - first + 1 : 0;
    L->n_frames = param_count(c3d_find_param(c, "POINT", "FRAMES"), hframes);
    p = c3d_find_param(c, "POINT", "LONG_FRAMES");
    if (p && param_num(p, 0, 0) > L->n_frames)
        L->n_frames = param_num(p, 0, 0);
    if (!isfinite(L->scale) || !isfinite(L->rate) || L->scale == 0) {
        /* a zero or broken parameter scale: the header copy is the only other witness */
        L->scale = hscale;
        if (!isfinite(L->scale) || L->scale == 0)
            return err_fail(err, errsz, AVF_EFORMAT, "POINT:SCALE is %g (must be finite, "
                            "non-zero)", L->scale);
    }
    if (!isfinite(L->n_frames) || L->n_frames < 0 || L->n_frames > 4294967295.0)
        return err_fail(err, errsz, AVF_EFORMAT, "frame count %g out of range", L->n_frames);
    L->n_analog = param_count(c3d_find_param(c, "ANALOG", "USED"), 0);
    /* Counts from float parameters may hold anything: bound them before any integer use. */
    if (!(L->n_points >= 0 && L->n_points <= 65535) ||
        !(L->n_analog >= 0 && L->n_analog <= 65535) ||
        L->n_points != floor(L->n_points) || L->n_analog != floor(L->n_analog))
        return err_fail(err, errsz, AVF_EFORMAT, "point count %g or analog channel count %g is "
                        "not a whole number in 0..65535", L->n_points, L->n_analog);
    L->analog_rate = param_num(c3d_find_param(c, "ANALOG", "RATE"), 0, 0);
    uint32_t hper = get_u16(s, 18), htotal = get_u16(s, 4);
    L->per = 0;
    if (L->n_analog > 0) {
        if (hper > 0 && (double)hper * L->n_analog == htotal)
            L->per = hper;
        else if (L->rate > 0 && L->analog_rate > 0 && isfinite(L->analog_rate))
            L->per = floor(L->analog_rate / L->rate + 0.5);
        else if (htotal % (uint32_t)L->n_analog == 0)
            L->per = htotal / (uint32_t)L->n_analog;
        if (L->per < 1 || L->per > 65535)
            return err_fail(err, errsz, AVF_EFORMAT, "cannot tell analog samples per frame for "
                            "%g channels (header says %u of %u)", L->n_analog, hper, htotal);
    }
    L->is_float = L->scale < 0;
    size_t wsz = L->is_float ? 4 : 2;
    L->per_frame = ((size_t)L->n_points * 4 + (size_t)L->n_analog * (size_t)L->per) * wsz;
    /* data_start is a file value (a float parameter may hold anything): bound it by the file
     * before converting, so a huge one is a format error, not an out-of-range conversion. */
    int start_ok = data_start >= 2 && data_start <= (double)(len / BLOCK) + 1;
    L->data_off = start_ok ? ((size_t)data_start - 1) * BLOCK : 0;
    if (!start_ok && data_start >= 2 && isfinite(data_start))
        return err_fail(err, errsz, AVF_EFORMAT, "data section at block %g is past the end of "
                        "the %zu-byte file", data_start, len);
    if (!start_ok || L->data_off < pstart + 4)
        return err_fail(err, errsz, AVF_EFORMAT, "data section at block %g overlaps the header "
                        "or parameters (starting at block %zu)", data_start, pblock);
    if (L->data_off > len ||
        (L->per_frame && (double)L->n_frames > (double)((len - L->data_off) / L->per_frame)))
        return err_fail(err, errsz, AVF_EFORMAT, "file of %zu bytes is truncated: %g frames of "
                        "%zu bytes from byte %zu need more", len, L->n_frames, L->per_frame,
                        L->data_off);
    if (L->per_frame == 0)
        L->n_frames = 0; /* nothing stored per frame: a count alone allocates nothing */
    return AVF_OK;
}

/* Labels continue in LABELS2, LABELS3 ... when there are more than 255 points. */
static void read_labels(c3d_t *c)
{
    uint32_t li = 0;
    for (int k = 1; li < c->n_points && k < 100; k++) {
        char pname[24]; /* "LABELS" + any int: no truncation */
        if (k == 1)
            snprintf(pname, sizeof pname, "LABELS");
        else
            snprintf(pname, sizeof pname, "LABELS%d", k);
        const c3d_param_t *p = c3d_find_param(c, "POINT", pname);
        if (!p)
            break;
        uint32_t w = p->n_dims >= 1 ? (uint32_t)p->dims[0] : 1;
        uint32_t cnt = p->n_dims >= 2 ? p->n_elems / (w ? w : 1) : 1;
        for (uint32_t j = 0; j < cnt && li < c->n_points; j++, li++)
            param_str(p, j, c->labels + (size_t)li * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE);
    }
}

/* The frames: points (with residual and camera mask) and analog samples, scaled. */
static void read_samples(const src_t *s, const layout_t *L, c3d_t *c)
{
    /* Analog scaling, per channel (missing entries: scale 1, offset 0). */
    const c3d_param_t *ascale = c3d_find_param(c, "ANALOG", "SCALE");
    const c3d_param_t *aoff = c3d_find_param(c, "ANALOG", "OFFSET");
    double gen = param_num(c3d_find_param(c, "ANALOG", "GEN_SCALE"), 0, 1);
    char fmt[16];
    param_str(c3d_find_param(c, "ANALOG", "FORMAT"), 0, fmt, sizeof fmt);
    int unsigned_analog = !strcmp(fmt, "UNSIGNED");
    const int is_float = L->is_float;
    const double scale = L->scale, ascl = fabs(scale);
    size_t at = L->data_off;
    for (uint32_t f = 0; f < c->n_frames; f++) {
        for (uint32_t i = 0; i < c->n_points; i++) {
            size_t k = (size_t)f * c->n_points + i;
            float *xyz = c->points + 3 * k;
            int word; /* the residual/camera word as a 16-bit signed integer */
            if (is_float) {
                for (int d = 0; d < 3; d++)
                    xyz[d] = get_f32(s, at + 4 * (size_t)d);
                float w = get_f32(s, at + 12);
                word = !(w >= 0) ? -1 : w >= 32768.0f ? 32767 : (int)w;
                at += 16;
            } else {
                for (int d = 0; d < 3; d++)
                    xyz[d] = (float)(get_i16(s, at + 2 * (size_t)d) * scale);
                word = get_i16(s, at + 6);
                at += 8;
            }
            if (word < 0) {
                c->residuals[k] = -1.0f;
                c->cameras[k] = 0;
            } else {
                c->residuals[k] = (float)((word & 0xff) * ascl);
                c->cameras[k] = (uint8_t)((word >> 8) & 0x7f);
            }
        }
        float *a = c->analog + (size_t)f * c->analog_per_frame * c->n_analog;
        for (uint32_t j = 0; j < c->analog_per_frame; j++)
            for (uint32_t ch = 0; ch < c->n_analog; ch++) {
                double raw;
                if (is_float) {
                    raw = get_f32(s, at);
                    at += 4;
                } else {
                    raw = unsigned_analog ? (double)get_u16(s, at) : (double)get_i16(s, at);
                    at += 2;
                }
                double off = param_num(aoff, ch, 0);
                if (unsigned_analog && aoff && aoff->type == 2)
                    off = (uint16_t)((const int16_t *)aoff->data)[ch];
                a[(size_t)j * c->n_analog + ch] =
                    (float)((raw - off) * param_num(ascale, ch, 1) * gen);
            }
    }
}

int c3d_read_mem(const void *buf, size_t len, c3d_t *out, char *err, size_t errsz)
{
    c3d_free(out);
    const uint8_t *b = buf;
    if (len < BLOCK)
        return err_fail(err, errsz, AVF_EFORMAT, "file of %zu bytes is shorter than the 512-byte "
                        "C3D header", len);
    if (b[1] != KEY_POINTS)
        return err_fail(err, errsz, AVF_EFORMAT, "header byte 2 is 0x%02x, not 0x50: not a C3D "
                        "file", b[1]);
    size_t pblock = b[0];
    if (pblock < 2)
        return err_fail(err, errsz, AVF_EFORMAT, "parameter section pointer %zu (want >= 2)",
                        pblock);
    size_t pstart = (pblock - 1) * BLOCK;
    if (pstart + 4 > len)
        return err_fail(err, errsz, AVF_EFORMAT, "parameter section at block %zu is past the end "
                        "of the file (truncated?)", pblock);
    src_t s = {b, len, b[pstart + 3]};
    if (s.proc != C3D_PROC_INTEL && s.proc != C3D_PROC_DEC && s.proc != C3D_PROC_MIPS)
        return err_fail(err, errsz, AVF_EFORMAT, "processor type %d in the parameter header "
                        "(want 84 Intel, 85 DEC or 86 MIPS)", s.proc);
    size_t nblocks = b[pstart + 2];
    size_t pend = pstart + (nblocks ? nblocks : 1) * BLOCK;
    if (pend > len)
        pend = len; /* some writers overstate the count on the last block; bounds still hold */

    c3d_t c;
    c3d_init(&c);
    layout_t L = {0};
    int rc = parse_params(&s, pstart, pend, &c, err, errsz);
    if (!rc)
        rc = read_layout(&s, &c, pstart, pblock, &L, err, errsz);
    if (rc) {
        c3d_free(&c);
        return rc;
    }
    /* Move the parsed parameters aside while c3d_alloc resets the struct. */
    int np_ = c.n_params;
    c3d_param_t *params = c.params;
    c.n_params = 0;
    c.params = NULL;
    rc = c3d_alloc(&c, (uint32_t)L.n_points, (uint32_t)L.n_frames, (uint32_t)L.n_analog,
                   (uint32_t)L.per);
    c.n_params = np_;
    c.params = params;
    if (rc) {
        c3d_free(&c);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for %g frames of %g points",
                        L.n_frames, L.n_points);
    }
    c.processor = s.proc;
    c.scale = (float)L.scale;
    c.rate = (float)L.rate;
    c.first_frame = L.first;
    c.analog_rate = (float)L.analog_rate;
    param_str(c3d_find_param(&c, "POINT", "UNITS"), 0, c.units, sizeof c.units);
    read_labels(&c);
    read_samples(&s, &L, &c);
    *out = c;
    return AVF_OK;
}

int c3d_read(const char *path, c3d_t *out, char *err, size_t errsz)
{
    c3d_free(out);
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s': %s", path, strerror(errno));
    uint8_t *buf = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (len == cap) {
            if (cap >= MAX_FILE) {
                free(buf);
                fclose(fp);
                return err_fail(err, errsz, AVF_EFORMAT, "'%s' is over 2 GiB: not a C3D file",
                                path);
            }
            size_t ncap = cap ? 2 * cap : 1 << 16;
            uint8_t *nb = realloc(buf, ncap);
            if (!nb) {
                free(buf);
                fclose(fp);
                return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading '%s'", path);
            }
            buf = nb;
            cap = ncap;
        }
        size_t n = fread(buf + len, 1, cap - len, fp);
        len += n;
        if (n == 0)
            break;
    }
    int bad = ferror(fp);
    fclose(fp);
    if (bad) {
        free(buf);
        return err_fail(err, errsz, AVF_EIO, "read error on '%s'", path);
    }
    char msg[256];
    int rc = c3d_read_mem(buf, len, out, msg, sizeof msg);
    free(buf);
    if (rc)
        return err_fail(err, errsz, rc, "%s: %s", path, msg);
    return AVF_OK;
}

/* ---------- accessors ---------- */

const char *c3d_label(const c3d_t *c, uint32_t i)
{
    if (!c->labels || i >= c->n_points)
        return "";
    return c->labels + (size_t)i * C3D_LABEL_STRIDE;
}

int c3d_find_label(const c3d_t *c, const char *name)
{
    for (uint32_t i = 0; i < c->n_points; i++)
        if (!strcmp(c3d_label(c, i), name))
            return (int)i;
    return -1;
}

const float *c3d_point(const c3d_t *c, uint32_t f, uint32_t i)
{
    if (!c->points || f >= c->n_frames || i >= c->n_points)
        return NULL;
    return c->points + 3 * ((size_t)f * c->n_points + i);
}

float c3d_residual(const c3d_t *c, uint32_t f, uint32_t i)
{
    if (!c->residuals || f >= c->n_frames || i >= c->n_points)
        return -1.0f;
    return c->residuals[(size_t)f * c->n_points + i];
}

double c3d_units_to_cm(const c3d_t *c)
{
    char u[C3D_LABEL_STRIDE];
    size_t n = 0;
    for (const char *p = c->units; *p && n + 1 < sizeof u; p++)
        u[n++] = (char)(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
    u[n] = '\0';
    if (!n || !strcmp(u, "mm"))
        return 0.1;
    if (!strcmp(u, "cm"))
        return 1.0;
    if (!strcmp(u, "m"))
        return 100.0;
    if (!strcmp(u, "in") || !strcmp(u, "inch") || !strcmp(u, "inches"))
        return 2.54;
    return 0.0;
}

/* ---------- writing ---------- */

typedef struct {
    uint8_t *b;
    size_t len, cap;
    int oom;
} sink_t;

static void put(sink_t *o, const void *p, size_t n)
{
    if (o->oom)
        return;
    if (o->len + n > o->cap) {
        size_t ncap = o->cap ? o->cap : 4096;
        while (ncap < o->len + n)
            ncap *= 2;
        uint8_t *nb = realloc(o->b, ncap);
        if (!nb) {
            o->oom = 1;
            return;
        }
        o->b = nb;
        o->cap = ncap;
    }
    memcpy(o->b + o->len, p, n);
    o->len += n;
}

static void put_u8(sink_t *o, int v)
{
    uint8_t b = (uint8_t)v;
    put(o, &b, 1);
}

static void put_i16(sink_t *o, int v)
{
    uint8_t b[2] = {(uint8_t)(v & 0xff), (uint8_t)((v >> 8) & 0xff)};
    put(o, b, 2);
}

static void put_f32(sink_t *o, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    uint8_t b[4] = {(uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16), (uint8_t)(u >> 24)};
    put(o, b, 4);
}

static void pad_to_block(sink_t *o)
{
    static const uint8_t zeros[BLOCK];
    if (o->len % BLOCK)
        put(o, zeros, BLOCK - o->len % BLOCK);
}

static void set_i16(sink_t *o, size_t at, int v)
{
    if (o->oom)
        return;
    o->b[at] = (uint8_t)(v & 0xff);
    o->b[at + 1] = (uint8_t)((v >> 8) & 0xff);
}

/* Parameter records are emitted through begin/end so the "next record" offset is patched in
 * once the record's length is known; the last record's offset is set to 0 afterwards. */
typedef struct {
    sink_t *o;
    size_t last_off_at;
} params_t;

static size_t rec_begin(params_t *ps, const char *name, int id)
{
    size_t n = strlen(name);
    put_u8(ps->o, (int)n);
    put_u8(ps->o, id);
    put(ps->o, name, n);
    size_t off_at = ps->o->len;
    put_i16(ps->o, 0);
    ps->last_off_at = off_at;
    return off_at;
}

static void rec_end(params_t *ps, size_t off_at, const char *desc)
{
    size_t n = strlen(desc);
    put_u8(ps->o, (int)n);
    put(ps->o, desc, n);
    set_i16(ps->o, off_at, (int)(ps->o->len - off_at));
}

static void put_group(params_t *ps, const char *name, int id, const char *desc)
{
    size_t at = rec_begin(ps, name, -id);
    rec_end(ps, at, desc);
}

/* type: -1/1/2/4; dims as given; data in host order. Returns the byte position of the data so
 * that a value known only later (DATA_START) can be patched. */
static size_t put_param(params_t *ps, int gid, const char *name, int type, int nd,
                        const int *dims, const void *data, const char *desc)
{
    size_t at = rec_begin(ps, name, gid);
    put_u8(ps->o, type);
    put_u8(ps->o, nd);
    size_t n = 1;
    for (int d = 0; d < nd; d++) {
        put_u8(ps->o, dims[d]);
        n *= (size_t)dims[d];
    }
    size_t data_at = ps->o->len;
    if (type == 2)
        for (size_t k = 0; k < n; k++)
            put_i16(ps->o, ((const int16_t *)data)[k]);
    else if (type == 4)
        for (size_t k = 0; k < n; k++)
            put_f32(ps->o, ((const float *)data)[k]);
    else if (n)
        put(ps->o, data, n); /* bytes (strings, label arrays): one copy, not n calls */
    rec_end(ps, at, desc);
    return data_at;
}

static size_t put_scalar_i16(params_t *ps, int gid, const char *name, int v, const char *desc)
{
    int16_t x = (int16_t)(uint16_t)v;
    return put_param(ps, gid, name, 2, 0, NULL, &x, desc);
}

static void put_scalar_f32(params_t *ps, int gid, const char *name, float v, const char *desc)
{
    put_param(ps, gid, name, 4, 0, NULL, &v, desc);
}

static void put_string(params_t *ps, int gid, const char *name, const char *s, const char *desc)
{
    int dims[1] = {(int)strlen(s)};
    put_param(ps, gid, name, -1, 1, dims, s, desc);
}

/* A char array of count strings, each padded with blanks to width (≤ 255 strings). */
static int put_strings(params_t *ps, int gid, const char *name, int width, int count,
                       const char *(*get)(const void *, int), const void *ctx, const char *desc)
{
    char *buf = malloc((size_t)width * (size_t)(count ? count : 1));
    if (!buf)
        return AVF_ENOMEM;
    memset(buf, ' ', (size_t)width * (size_t)(count ? count : 1));
    for (int i = 0; i < count; i++) {
        const char *s = get(ctx, i);
        size_t n = strlen(s);
        memcpy(buf + (size_t)i * width, s, n < (size_t)width ? n : (size_t)width);
    }
    int dims[2] = {width, count};
    put_param(ps, gid, name, -1, 2, dims, buf, desc);
    free(buf);
    return AVF_OK;
}

typedef struct {
    const c3d_t *c;
    uint32_t base;
    char tmp[C3D_LABEL_STRIDE];
} label_ctx_t;

static const char *get_point_label(const void *ctx_, int i)
{
    label_ctx_t *ctx = (label_ctx_t *)ctx_;
    uint32_t k = ctx->base + (uint32_t)i;
    if (ctx->c->labels && ctx->c->labels[(size_t)k * C3D_LABEL_STRIDE])
        return ctx->c->labels + (size_t)k * C3D_LABEL_STRIDE;
    snprintf(ctx->tmp, sizeof ctx->tmp, "M%03u", k + 1);
    return ctx->tmp;
}

static const char *get_blank(const void *ctx, int i)
{
    (void)ctx;
    (void)i;
    return "";
}

static const char *get_analog_label(const void *ctx_, int i)
{
    label_ctx_t *ctx = (label_ctx_t *)ctx_;
    snprintf(ctx->tmp, sizeof ctx->tmp, "A%03d", i + 1);
    return ctx->tmp;
}

static const char *get_analog_unit(const void *ctx, int i)
{
    (void)ctx;
    (void)i;
    return "V";
}

/* c3d_write_mem's argument checks: counts in range, arrays present, finite values; *maxc the
 * largest |coordinate| of a sample that is not marked invalid (it picks a zero scale). */
static int check_writable(const c3d_t *c, double *maxc, char *err, size_t errsz)
{
    if (c->n_points > 65535 || c->n_analog > 65535 || c->analog_per_frame > 65535 ||
        (c->n_analog && !c->analog_per_frame))
        return err_fail(err, errsz, AVF_EARG, "counts out of C3D range (%u points, %u analog "
                        "channels x %u samples; at most 65535 each)", c->n_points, c->n_analog,
                        c->analog_per_frame);
    if ((uint64_t)c->n_analog * c->analog_per_frame > 65535)
        return err_fail(err, errsz, AVF_EARG, "%u analog channels x %u samples per frame exceeds "
                        "the header's 65535", c->n_analog, c->analog_per_frame);
    size_t np = (size_t)c->n_frames * c->n_points;
    size_t na = (size_t)c->n_frames * c->n_analog * c->analog_per_frame;
    if ((np && !c->points) || (na && !c->analog))
        return err_fail(err, errsz, AVF_EARG, "points or analog array is NULL");
    if (!(isfinite(c->rate) && c->rate > 0))
        return err_fail(err, errsz, AVF_EARG, "rate %g must be positive", c->rate);
    if (!isfinite(c->scale))
        return err_fail(err, errsz, AVF_EARG, "scale %g is not finite", c->scale);
    *maxc = 0;
    for (size_t k = 0; k < np * 3; k++) {
        if (!isfinite(c->points[k]))
            return err_fail(err, errsz, AVF_EARG, "point value %zu of frame %zu is not finite",
                            (k / 3) % (c->n_points ? c->n_points : 1),
                            k / 3 / (c->n_points ? c->n_points : 1));
        if (c->residuals && c->residuals[k / 3] < 0)
            continue;
        double a = fabs(c->points[k]);
        if (a > *maxc)
            *maxc = a;
    }
    for (size_t k = 0; k < na; k++)
        if (!isfinite(c->analog[k]))
            return err_fail(err, errsz, AVF_EARG, "analog value %zu is not finite", k);
    return AVF_OK;
}

/* The header block (the data start patched later). */
static void put_header(sink_t *o, const c3d_t *c, float scale)
{
    uint32_t first = c->first_frame ? c->first_frame : 1;
    uint32_t last = first + (c->n_frames ? c->n_frames - 1 : 0);
    put_u8(o, 2);
    put_u8(o, KEY_POINTS);
    put_i16(o, (int)c->n_points);
    put_i16(o, (int)(c->n_analog * c->analog_per_frame));
    put_i16(o, first > 65535 ? 65535 : (int)first);
    put_i16(o, last > 65535 ? 65535 : (int)last);
    put_i16(o, 10); /* max interpolation gap: informational */
    put_f32(o, scale);
    put_i16(o, 0); /* data start, patched */
    put_i16(o, (int)c->analog_per_frame);
    put_f32(o, c->rate);
    pad_to_block(o);
}

/* The ANALOG group's per-channel parameters: scale, offset, labels, units. */
static int put_analog_params(params_t *ps, const c3d_t *c, const float *achscale)
{
    float gen = 1.0f;
    put_scalar_f32(ps, 2, "GEN_SCALE", gen, "general analog scale");
    int d1[1] = {(int)c->n_analog};
    put_param(ps, 2, "SCALE", 4, 1, d1, achscale, "per-channel scale");
    int16_t *zeros = calloc(c->n_analog, sizeof(int16_t));
    if (!zeros)
        return AVF_ENOMEM;
    put_param(ps, 2, "OFFSET", 2, 1, d1, zeros, "per-channel offset");
    free(zeros);
    label_ctx_t lc = {c, 0, {0}};
    int rc = AVF_OK;
    for (uint32_t base = 0, k = 1; rc == AVF_OK && base < c->n_analog; k++) {
        uint32_t cnt = c->n_analog - base > 255 ? 255 : c->n_analog - base;
        char name[16], uname[16];
        snprintf(name, sizeof name, k == 1 ? "LABELS" : "LABELS%u", k);
        snprintf(uname, sizeof uname, k == 1 ? "UNITS" : "UNITS%u", k);
        lc.base = base;
        rc = put_strings(ps, 2, name, 4 + (base + cnt > 999 ? 2 : 0), (int)cnt, get_analog_label,
                         &lc, "analog labels");
        if (rc == AVF_OK)
            rc = put_strings(ps, 2, uname, 4, (int)cnt, get_analog_unit, NULL, "units");
        base += cnt;
    }
    return rc;
}

/* The parameter section from block 2: the POINT and ANALOG groups. *ds_at: where DATA_START's
 * value goes (patched later). */
static int put_parameters(sink_t *o, const c3d_t *c, float scale, const float *achscale,
                          size_t *ds_at)
{
    put_u8(o, 1);
    put_u8(o, KEY_POINTS);
    put_u8(o, 0); /* block count, patched */
    put_u8(o, C3D_PROC_INTEL);
    params_t ps = {o, 0};
    put_group(&ps, "POINT", 1, "3-D point parameters");
    put_scalar_i16(&ps, 1, "USED", (int)c->n_points, "number of 3-D points per frame");
    put_scalar_f32(&ps, 1, "SCALE", scale, "3-D scale factor (negative: float storage)");
    put_scalar_f32(&ps, 1, "RATE", c->rate, "3-D frame rate in Hz");
    *ds_at = put_scalar_i16(&ps, 1, "DATA_START", 0, "first block of the data section");
    put_scalar_i16(&ps, 1, "FRAMES", c->n_frames > 65535 ? 65535 : (int)c->n_frames,
                   "number of 3-D frames");
    if (c->n_frames > 65535)
        put_scalar_f32(&ps, 1, "LONG_FRAMES", (float)c->n_frames, "number of 3-D frames");
    label_ctx_t lc = {c, 0, {0}};
    int rc = AVF_OK;
    for (uint32_t base = 0, k = 1; rc == AVF_OK && (base < c->n_points || k == 1); k++) {
        uint32_t cnt = c->n_points - base > 255 ? 255 : c->n_points - base;
        char name[16], dname[20];
        snprintf(name, sizeof name, k == 1 ? "LABELS" : "LABELS%u", k);
        snprintf(dname, sizeof dname, k == 1 ? "DESCRIPTIONS" : "DESCRIPTIONS%u", k);
        lc.base = base;
        rc = put_strings(&ps, 1, name, C3D_LABEL_MAX, (int)cnt, get_point_label, &lc,
                         "point labels");
        if (rc == AVF_OK)
            rc = put_strings(&ps, 1, dname, C3D_LABEL_MAX, (int)cnt, get_blank, NULL,
                             "point descriptions");
        base += cnt;
    }
    put_string(&ps, 1, "UNITS", c->units[0] ? c->units : "mm", "3-D point units");
    put_group(&ps, "ANALOG", 2, "analog parameters");
    put_scalar_i16(&ps, 2, "USED", (int)c->n_analog, "number of analog channels");
    put_scalar_f32(&ps, 2, "RATE", c->n_analog ? c->rate * (float)c->analog_per_frame : c->rate,
                   "analog sample rate in Hz");
    if (c->n_analog && rc == AVF_OK)
        rc = put_analog_params(&ps, c, achscale);
    set_i16(o, ps.last_off_at, 0);
    pad_to_block(o);
    return rc;
}

/* The data section: per frame the points (int16 at scale, or float; invalid ones zero with
 * residual word -1) and the analog samples. */
static void put_frames(sink_t *o, const c3d_t *c, float scale, const float *achscale)
{
    const int is_float = scale < 0;
    const double ascl = fabs(scale);
    for (uint32_t f = 0; f < c->n_frames; f++) {
        for (uint32_t i = 0; i < c->n_points; i++) {
            size_t k = (size_t)f * c->n_points + i;
            const float *xyz = c->points + 3 * k;
            float r = c->residuals ? c->residuals[k] : 0.0f;
            int word;
            if (!(r >= 0)) {
                word = -1;
            } else {
                double q = floor(r / ascl + 0.5);
                if (q > 255)
                    q = 255;
                if (q < 1 && r > 0)
                    q = 1;
                int cam = c->cameras ? (c->cameras[k] & 0x7f) : 0;
                word = cam << 8 | (int)q;
            }
            if (is_float) {
                for (int d = 0; d < 3; d++)
                    put_f32(o, word < 0 ? 0.0f : xyz[d]);
                put_f32(o, (float)word);
            } else {
                for (int d = 0; d < 3; d++)
                    put_i16(o, word < 0 ? 0 : (int)lrint(xyz[d] / scale));
                put_i16(o, word);
            }
        }
        const float *a =
            c->analog ? c->analog + (size_t)f * c->analog_per_frame * c->n_analog : NULL;
        for (uint32_t j = 0; j < c->analog_per_frame; j++)
            for (uint32_t ch = 0; ch < c->n_analog; ch++) {
                float v = a[(size_t)j * c->n_analog + ch];
                if (is_float)
                    put_f32(o, v);
                else
                    put_i16(o, (int)lrint(v / achscale[ch]));
            }
    }
    pad_to_block(o);
}

int c3d_write_mem(const c3d_t *c, uint8_t **bufp, size_t *lenp, char *err, size_t errsz)
{
    *bufp = NULL;
    *lenp = 0;
    double maxc = 0;
    int rc = check_writable(c, &maxc, err, errsz);
    if (rc)
        return rc;
    float scale = c->scale;
    if (scale == 0)
        scale = maxc > 0 ? (float)-(maxc / 32000.0) : -1.0f;
    int is_float = scale < 0;
    if (!is_float && maxc / scale > 32767.0)
        return err_fail(err, errsz, AVF_EARG, "a coordinate of %g does not fit int16 storage at "
                        "scale %g (use a negative scale for float storage)", maxc, scale);

    /* The point labels and descriptions alone (C3D_LABEL_MAX bytes each) need this many
     * bytes of the at most 255-block parameter section: a count past it is refused before the
     * section is built (65535 points would build 4 MiB of it only to refuse it). */
    uint64_t label_bytes = (uint64_t)c->n_points * 2 * C3D_LABEL_MAX;
    if (label_bytes > 255 * BLOCK)
        return err_fail(err, errsz, AVF_EARG, "parameter section needs at least %llu blocks (max "
                        "255): %u points' labels and descriptions take %llu bytes",
                        (unsigned long long)((label_bytes + BLOCK - 1) / BLOCK), c->n_points,
                        (unsigned long long)label_bytes);

    /* Analog storage: floats as given in float files; int16 with a per-channel scale chosen
     * from the channel's range in integer files. */
    size_t na = (size_t)c->n_frames * c->n_analog * c->analog_per_frame;
    float *achscale = calloc(c->n_analog + 1, sizeof(float));
    if (!achscale)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    for (uint32_t ch = 0; ch < c->n_analog; ch++) {
        double m = 0;
        for (size_t k = ch; k < na; k += c->n_analog)
            if (fabs(c->analog[k]) > m)
                m = fabs(c->analog[k]);
        achscale[ch] = is_float || m == 0 ? 1.0f : (float)(m / 32000.0);
    }

    sink_t o = {0};
    put_header(&o, c, scale);
    size_t pstart = o.len, ds_at = 0;
    rc = put_parameters(&o, c, scale, achscale, &ds_at);
    size_t pblocks = (o.len - pstart) / BLOCK;
    if (rc == AVF_OK && pblocks > 255)
        rc =
            err_fail(err, errsz, AVF_EARG, "parameter section needs %zu blocks (max 255)", pblocks);
    else if (rc == AVF_ENOMEM)
        err_fail(err, errsz, rc, "out of memory");
    if (rc) {
        free(o.b);
        free(achscale);
        return rc;
    }
    size_t data_block = o.len / BLOCK + 1;
    if (data_block > 65535) {
        free(o.b);
        free(achscale);
        return err_fail(err, errsz, AVF_EARG, "data start block %zu out of range", data_block);
    }
    if (!o.oom) {
        o.b[pstart + 2] = (uint8_t)pblocks;
        set_i16(&o, 16, (int)data_block);
        set_i16(&o, ds_at, (int)data_block);
    }
    put_frames(&o, c, scale, achscale);
    free(achscale);
    if (o.oom) {
        free(o.b);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory building the C3D file");
    }
    *bufp = o.b;
    *lenp = o.len;
    return AVF_OK;
}

int c3d_write(const char *path, const c3d_t *c, char *err, size_t errsz)
{
    uint8_t *buf;
    size_t len;
    int rc = c3d_write_mem(c, &buf, &len, err, errsz);
    if (rc)
        return rc;
    FILE *fp = fopen(path, "wb");
    if (!fp) {
        free(buf);
        return err_fail(err, errsz, AVF_EIO, "cannot create '%s': %s", path, strerror(errno));
    }
    size_t n = fwrite(buf, 1, len, fp);
    free(buf);
    int bad = n != len;
    if (fclose(fp) != 0)
        bad = 1;
    if (bad)
        return err_fail(err, errsz, AVF_EIO, "write error on '%s': %s", path, strerror(errno));
    return AVF_OK;
}
