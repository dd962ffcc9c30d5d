/* C3D reader/writer: round trips through the writer, files assembled byte by byte from the
 * C3D guide's layout (independent of the writer) in all three byte orders, and damaged files. */
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "c3d/c3d.h"
#include "check.h"

static char err[512];

/* ---- a tiny hand assembler for C3D bytes, written from the format description ---- */
typedef struct {
    uint8_t b[4096];
    int proc; /* 84 Intel, 85 DEC, 86 MIPS */
} hand_t;

static void h16(hand_t *h, size_t at, int v)
{
    uint16_t u = (uint16_t)v;
    if (h->proc == 86) {
        h->b[at] = (uint8_t)(u >> 8);
        h->b[at + 1] = (uint8_t)u;
    } else {
        h->b[at] = (uint8_t)u;
        h->b[at + 1] = (uint8_t)(u >> 8);
    }
}

static void hf(hand_t *h, size_t at, float f)
{
    uint32_t u;
    if (h->proc == 85) {
        /* VAX F-float: the IEEE pattern of 4f with its two 16-bit halves swapped */
        float g = f * 4.0f;
        memcpy(&u, &g, 4);
        if (f == 0.0f)
            u = 0;
        uint16_t hi = (uint16_t)(u >> 16), lo = (uint16_t)u;
        h->b[at] = (uint8_t)hi;
        h->b[at + 1] = (uint8_t)(hi >> 8);
        h->b[at + 2] = (uint8_t)lo;
        h->b[at + 3] = (uint8_t)(lo >> 8);
        return;
    }
    memcpy(&u, &f, 4);
    for (int i = 0; i < 4; i++)
        h->b[at + (size_t)i] = (uint8_t)(h->proc == 86 ? u >> (24 - 8 * i) : u >> (8 * i));
}

static void enc16(int proc, int v, uint8_t *out)
{
    hand_t t;
    t.proc = proc;
    h16(&t, 0, v);
    memcpy(out, t.b, 2);
}

static void encf(int proc, float f, uint8_t *out)
{
    hand_t t;
    t.proc = proc;
    hf(&t, 0, f);
    memcpy(out, t.b, 4);
}

/* Record: name length, id, name, next offset (from the offset word), rest. Returns the end. */
static size_t hrec(hand_t *h, size_t at, const char *name, int id, const uint8_t *rest,
                   size_t restlen, int last)
{
    size_t n = strlen(name);
    h->b[at] = (uint8_t)n;
    h->b[at + 1] = (uint8_t)(int8_t)id;
    memcpy(h->b + at + 2, name, n);
    size_t off = at + 2 + n;
    memcpy(h->b + off + 2, rest, restlen);
    h16(h, off, last ? 0 : (int)(2 + restlen));
    return off + 2 + restlen;
}

/* A 2-point, 2-frame file, POINT group id 3 (deliberately not 1), a parameter placed before
 * its group, labels 4 wide, units "mm", rate 60 Hz. Integer storage at scale 0.5 (is_float 0)
 * or float storage at scale -0.5. Data block 3. Returns the file length. */
static size_t build_hand(hand_t *h, int proc, int is_float)
{
    memset(h, 0, sizeof *h);
    h->proc = proc;
    float scale = is_float ? -0.5f : 0.5f;
    /* header block */
    h->b[0] = 2;
    h->b[1] = 0x50;
    h16(h, 2, 2);     /* points */
    h16(h, 4, 0);     /* analog per frame total */
    h16(h, 6, 1);     /* first frame */
    h16(h, 8, 2);     /* last frame */
    h16(h, 10, 0);
    hf(h, 12, scale);
    h16(h, 16, 3);    /* data start block */
    h16(h, 18, 0);
    hf(h, 20, 60.0f);
    /* parameter section, block 2 */
    size_t p = 512;
    h->b[p] = 1;
    h->b[p + 1] = 0x50;
    h->b[p + 2] = 1;
    h->b[p + 3] = (uint8_t)proc;
    size_t at = p + 4;
    uint8_t r[64];
    /* POINT:USED before the POINT group: int16 scalar 2, empty description */
    r[0] = 2; r[1] = 0; enc16(proc, 2, r + 2); r[4] = 0;
    at = hrec(h, at, "USED", 3, r, 5, 0);
    /* the POINT group, id -3, with a description */
    r[0] = 5; memcpy(r + 1, "marks", 5);
    at = hrec(h, at, "POINT", -3, r, 6, 0);
    r[0] = 4; r[1] = 0; encf(proc, scale, r + 2); r[6] = 0;
    at = hrec(h, at, "SCALE", 3, r, 7, 0);
    r[0] = 4; r[1] = 0; encf(proc, 60.0f, r + 2); r[6] = 0;
    at = hrec(h, at, "RATE", 3, r, 7, 0);
    r[0] = 2; r[1] = 0; enc16(proc, 3, r + 2); r[4] = 0;
    at = hrec(h, at, "DATA_START", 3, r, 5, 0);
    r[0] = 2; r[1] = 0; enc16(proc, 2, r + 2); r[4] = 0;
    at = hrec(h, at, "FRAMES", 3, r, 5, 0);
    /* LABELS: char, 2 dims [4, 2], "LIPU" "LL  " */
    r[0] = 0xff; r[1] = 2; r[2] = 4; r[3] = 2;
    memcpy(r + 4, "LIPULL  ", 8);
    r[12] = 0;
    at = hrec(h, at, "LABELS", 3, r, 13, 0);
    /* a group the reader does not care about, with a parameter */
    r[0] = 0;
    at = hrec(h, at, "ANALOG", -7, r, 1, 0);
    r[0] = 2; r[1] = 0; enc16(proc, 0, r + 2); r[4] = 0;
    at = hrec(h, at, "USED", 7, r, 5, 0);
    /* UNITS: char, 1 dim [2], "mm" — last record */
    r[0] = 0xff; r[1] = 1; r[2] = 2; memcpy(r + 3, "mm", 2); r[5] = 0;
    at = hrec(h, at, "UNITS", 3, r, 6, 1);
    /* data, block 3: frame 1: P1 (1, -2, 3) residual 2 counts cams 0x05, P2 invalid;
     * frame 2: P1 (10, 20.5, -30) residual 0, P2 (0.5, 0, 100) residual 255 counts cams 0x7f */
    size_t d = 1024;
    float pts[2][2][4] = {{{1, -2, 3, 0x0502}, {0, 0, 0, -1}},
                          {{10, 20.5f, -30, 0}, {0.5f, 0, 100, 0x7fff}}};
    for (int f = 0; f < 2; f++)
        for (int i = 0; i < 2; i++)
            for (int k = 0; k < 4; k++) {
                float v = pts[f][i][k];
                if (is_float) {
                    hf(h, d, v);
                    d += 4;
                } else {
                    h16(h, d, k < 3 ? (int)(v / 0.5f) : (int)v);
                    d += 2;
                }
            }
    return d;
}

static void check_hand(int proc, int is_float)
{
    hand_t h;
    size_t len = build_hand(&h, proc, is_float);
    c3d_t c;
    c3d_init(&c);
    int rc = c3d_read_mem(h.b, len, &c, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == C3D_OK);
    CHECK(c.processor == proc);
    CHECK(c.n_points == 2 && c.n_frames == 2);
    CHECK_NEAR(c.rate, 60.0, 0);
    CHECK_NEAR(c.scale, is_float ? -0.5 : 0.5, 0);
    CHECK(!strcmp(c.units, "mm"));
    CHECK(!strcmp(c3d_label(&c, 0), "LIPU"));
    CHECK(!strcmp(c3d_label(&c, 1), "LL"));
    CHECK(c3d_find_label(&c, "LL") == 1);
    const float *p = c3d_point(&c, 0, 0);
    CHECK(p && p[0] == 1.0f && p[1] == -2.0f && p[2] == 3.0f);
    CHECK_NEAR(c3d_residual(&c, 0, 0), 1.0, 0); /* 2 counts x 0.5 */
    CHECK(c.cameras[0] == 0x05);
    CHECK(c3d_residual(&c, 0, 1) < 0);
    p = c3d_point(&c, 1, 0);
    CHECK(p[0] == 10.0f && p[1] == 20.5f && p[2] == -30.0f);
    CHECK(c3d_residual(&c, 1, 0) == 0.0f);
    p = c3d_point(&c, 1, 1);
    CHECK(p[0] == 0.5f && p[1] == 0.0f && p[2] == 100.0f);
    CHECK_NEAR(c3d_residual(&c, 1, 1), 127.5, 0);
    CHECK(c.cameras[3] == 0x7f);
    CHECK(c3d_point(&c, 2, 0) == NULL);
    const c3d_param_t *used = c3d_find_param(&c, "ANALOG", "USED");
    CHECK(used && used->type == 2 && ((int16_t *)used->data)[0] == 0);
    CHECK(c.n_analog == 0);
    CHECK_NEAR(c3d_units_to_cm(&c), 0.1, 0);
    c3d_free(&c);
}

static void hand_intel_int(void) { check_hand(84, 0); }
static void hand_intel_float(void) { check_hand(84, 1); }
static void hand_mips_int(void) { check_hand(86, 0); }
static void hand_mips_float(void) { check_hand(86, 1); }
static void hand_dec_int(void) { check_hand(85, 0); }
static void hand_dec_float(void) { check_hand(85, 1); }

/* ---- round trips through the writer ---- */

static void fill(c3d_t *c, int with_analog)
{
    for (uint32_t i = 0; i < c->n_points; i++)
        snprintf(c->labels + (size_t)i * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "MK_%u", i);
    for (uint32_t f = 0; f < c->n_frames; f++)
        for (uint32_t i = 0; i < c->n_points; i++) {
            size_t k = (size_t)f * c->n_points + i;
            c->points[3 * k] = (float)(f * 1.25 + i * 0.5);
            c->points[3 * k + 1] = (float)(-100.0 + f * 0.75);
            c->points[3 * k + 2] = (float)(500.0 - i * 2.5);
            c->residuals[k] = (k % 7 == 3) ? -1.0f : (float)((k % 5) * 0.25);
            c->cameras[k] = c->residuals[k] < 0 ? 0 : (uint8_t)(k % 128);
        }
    if (with_analog)
        for (size_t k = 0; k < (size_t)c->n_frames * c->analog_per_frame * c->n_analog; k++)
            c->analog[k] = (float)((int)(k % 11) - 5) * 0.5f;
}

static void roundtrip(float scale, uint32_t n_points, int with_analog)
{
    c3d_t c, r;
    c3d_init(&c);
    c3d_init(&r);
    CHECK(c3d_alloc(&c, n_points, 17, with_analog ? 3 : 0, with_analog ? 4 : 0) == C3D_OK);
    c.rate = 100.0f;
    c.scale = scale;
    snprintf(c.units, sizeof c.units, "mm");
    fill(&c, with_analog);
    char path[] = "/tmp/test_c3d_XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    close(fd);
    int rc = c3d_write(path, &c, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == C3D_OK);
    rc = c3d_read(path, &r, err, sizeof err);
    unlink(path);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == C3D_OK);
    CHECK(r.processor == C3D_PROC_INTEL);
    CHECK(r.n_points == c.n_points && r.n_frames == c.n_frames);
    CHECK(r.rate == c.rate && r.scale == c.scale);
    CHECK(!strcmp(r.units, "mm"));
    double tol = scale > 0 ? scale / 2 : 0;
    for (uint32_t i = 0; i < c.n_points; i++)
        CHECK(!strcmp(c3d_label(&r, i), c3d_label(&c, i)));
    for (size_t k = 0; k < (size_t)c.n_frames * c.n_points; k++) {
        CHECK(r.residuals[k] == c.residuals[k]); /* residuals are multiples of 0.25 = |scale| */
        if (c.residuals[k] < 0)
            continue;
        CHECK(r.cameras[k] == c.cameras[k]);
        for (int d = 0; d < 3; d++)
            CHECK_NEAR(r.points[3 * k + d], c.points[3 * k + d], tol);
    }
    CHECK(r.n_analog == c.n_analog && r.analog_per_frame == c.analog_per_frame);
    for (size_t k = 0; k < (size_t)c.n_frames * c.analog_per_frame * c.n_analog; k++)
        CHECK_NEAR(r.analog[k], c.analog[k], scale > 0 ? 2.5 / 32000 : 0);
    c3d_free(&c);
    c3d_free(&r);
}

static void roundtrip_float(void) { roundtrip(-0.25f, 5, 0); }
static void roundtrip_int(void) { roundtrip(0.25f, 5, 0); }
static void roundtrip_float_analog(void) { roundtrip(-0.25f, 4, 1); }
static void roundtrip_int_analog(void) { roundtrip(0.25f, 4, 1); }
/* over 255 points: labels continue in LABELS2 */
static void roundtrip_many_labels(void) { roundtrip(-0.25f, 300, 0); }

static void write_rejects_bad_input(void)
{
    c3d_t c;
    c3d_init(&c);
    CHECK(c3d_alloc(&c, 2, 2, 0, 0) == C3D_OK);
    c.rate = 100;
    c.scale = 0.01f; /* int16 at 0.01: 1000 does not fit */
    c.points[0] = 1000.0f;
    uint8_t *buf;
    size_t len;
    CHECK(c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_EARG);
    CHECK(strstr(err, "int16"));
    c.scale = -1;
    c.points[0] = NAN;
    CHECK(c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_EARG);
    c.points[0] = 0;
    c.rate = 0;
    CHECK(c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_EARG);
    CHECK(c3d_alloc(&c, 70000, 1, 0, 0) == C3D_EARG);
    c3d_free(&c);
}

/* The parameter section holds at most 255 blocks; the point labels and descriptions (32 bytes
 * each) fill it near 2000 points. Every count up to the limit writes and reads back; past it
 * the writer refuses, and a count whose labels alone overflow it (65535: 4 MiB) is refused
 * before the section is built. */
static void write_parameter_section_limit(void)
{
    c3d_t c, r;
    c3d_init(&c);
    c3d_init(&r);
    uint8_t *buf;
    size_t len;
    uint32_t fits = 0;
    for (uint32_t n = 1990; n <= 2041; n++) {
        CHECK(c3d_alloc(&c, n, 0, 0, 0) == C3D_OK);
        c.rate = 100;
        c.scale = -1;
        int rc = c3d_write_mem(&c, &buf, &len, err, sizeof err);
        if (rc == C3D_OK) {
            CHECK(n == fits + 1 || fits == 0); /* the counts that fit are one run from 1990 */
            fits = n;
            CHECK(c3d_read_mem(buf, len, &r, err, sizeof err) == C3D_OK && r.n_points == n);
            free(buf);
        } else {
            CHECK(rc == C3D_EARG && strstr(err, "(max 255)") && !strchr(err, '\n'));
        }
    }
    CHECK(fits >= 1990 && fits < 2041); /* both sides of the limit were seen */
    CHECK(c3d_alloc(&c, 65535, 0, 0, 0) == C3D_OK);
    c.rate = 100;
    c.scale = -1;
    CHECK(c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_EARG);
    CHECK(strstr(err, "parameter section needs at least 8192 blocks (max 255)"));
    c3d_free(&c);
    c3d_free(&r);
}

/* scale 0: float storage with the guide's max/32000 scale; default labels and units */
static void write_defaults(void)
{
    c3d_t c, r;
    c3d_init(&c);
    c3d_init(&r);
    CHECK(c3d_alloc(&c, 3, 2, 0, 0) == C3D_OK);
    c.rate = 30;
    c.points[4] = 320.0f;
    memset(c.labels, 0, 3 * C3D_LABEL_STRIDE);
    uint8_t *buf;
    size_t len;
    CHECK(c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_OK);
    CHECK(len % 512 == 0);
    CHECK(c3d_read_mem(buf, len, &r, err, sizeof err) == C3D_OK);
    free(buf);
    CHECK_NEAR(r.scale, -0.01, 1e-9);
    CHECK(!strcmp(r.units, "mm"));
    CHECK(!strcmp(c3d_label(&r, 2), "M003"));
    CHECK(c3d_point(&r, 0, 1)[1] == 320.0f);
    c3d_free(&c);
    c3d_free(&r);
}

/* ---- damaged files ---- */

static void truncated_rejected(void)
{
    hand_t h;
    size_t len = build_hand(&h, 84, 1);
    c3d_t c;
    c3d_init(&c);
    for (size_t cut = 0; cut < len; cut += (cut < 600 ? 1 : 7)) {
        int rc = c3d_read_mem(h.b, cut, &c, err, sizeof err);
        if (rc == C3D_OK)
            printf("  cut at %zu of %zu accepted\n", cut, len);
        CHECK(rc == C3D_EFORMAT);
    }
    CHECK(c3d_read_mem(h.b, len - 1, &c, err, sizeof err) == C3D_EFORMAT);
    CHECK(strstr(err, "truncated"));
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_OK);
    c3d_free(&c);
}

static void corrupt_rejected(void)
{
    hand_t h;
    c3d_t c;
    c3d_init(&c);
    size_t len = build_hand(&h, 84, 0);
    h.b[1] = 0x51;
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    CHECK(strstr(err, "not a C3D"));
    len = build_hand(&h, 84, 0);
    h.b[512 + 3] = 99; /* processor type */
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    CHECK(strstr(err, "processor"));
    len = build_hand(&h, 84, 0);
    h16(&h, 512 + 4 + 2 + 4, -40); /* first record's next offset points backwards */
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    len = build_hand(&h, 84, 0);
    /* POINT:USED = 30000: the data section would be far larger than the file */
    h16(&h, 512 + 4 + 2 + 4 + 2 + 2, 30000);
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    CHECK(strstr(err, "truncated"));
    len = build_hand(&h, 84, 0);
    h.b[0] = 40; /* parameter block beyond the end */
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    len = build_hand(&h, 84, 0);
    h.b[0] = 1; /* parameters inside the header */
    CHECK(c3d_read_mem(h.b, len, &c, err, sizeof err) == C3D_EFORMAT);
    CHECK(c3d_read("/nonexistent/x.c3d", &c, err, sizeof err) == C3D_EIO);
    CHECK(strstr(err, "/nonexistent/x.c3d"));
    /* every single-byte corruption of the parameter section: accepted or rejected, never a
     * crash (ASan runs catch overreads) */
    for (size_t at = 512; at < 700; at++)
        for (int v = 0; v < 256; v += 51) {
            len = build_hand(&h, 84, at & 1);
            h.b[at] = (uint8_t)v;
            int rc = c3d_read_mem(h.b, len, &c, err, sizeof err);
            CHECK(rc == C3D_OK || rc == C3D_EFORMAT);
            c3d_free(&c);
        }
}

static void units(void)
{
    c3d_t c;
    c3d_init(&c);
    CHECK_NEAR(c3d_units_to_cm(&c), 0.1, 0);
    snprintf(c.units, sizeof c.units, "M");
    CHECK_NEAR(c3d_units_to_cm(&c), 100, 0);
    snprintf(c.units, sizeof c.units, "cm");
    CHECK_NEAR(c3d_units_to_cm(&c), 1, 0);
    snprintf(c.units, sizeof c.units, "furlong");
    CHECK(c3d_units_to_cm(&c) == 0);
}

int main(void)
{
    RUN(hand_intel_int);
    RUN(hand_intel_float);
    RUN(hand_mips_int);
    RUN(hand_mips_float);
    RUN(hand_dec_int);
    RUN(hand_dec_float);
    RUN(roundtrip_float);
    RUN(roundtrip_int);
    RUN(roundtrip_float_analog);
    RUN(roundtrip_int_analog);
    RUN(roundtrip_many_labels);
    RUN(write_rejects_bad_input);
    RUN(write_parameter_section_limit);
    RUN(write_defaults);
    RUN(truncated_rejected);
    RUN(corrupt_rejected);
    RUN(units);
    CHECK_EXIT();
}
