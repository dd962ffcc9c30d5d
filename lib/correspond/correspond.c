/* MediaPipe-to-model correspondence files (schemas/facemodel-mediapipe.md). */
#include "correspond/correspond.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/crc32.h"
#include "util/quat.h"
#include "util/err.h"

uint32_t corr_topology_crc(const uint32_t *tri, uint32_t n_tri)
{
    /* Bytes in a fixed (little-endian) order so the fingerprint is the same on every host: on
     * a little-endian one the array's own bytes (one CRC call, not a byte loop: the fuzz
     * target checks a 48k-triangle list per input). */
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    return avf_crc32_update(0, tri, 12 * (size_t)n_tri);
#endif
    uint8_t buf[4096];
    size_t fill = 0, n = 3 * (size_t)n_tri;
    uint32_t crc = 0;
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 4; k++)
            buf[fill++] = (uint8_t)(tri[i] >> (8 * k));
        if (fill == sizeof buf || i + 1 == n) {
            crc = avf_crc32_update(crc, buf, fill);
            fill = 0;
        }
    }
    return crc;
}

/* ---- parsing ------------------------------------------------------------------------------ */

typedef struct {
    const char *p, *end;
    int line;
} cursor_t;

/* Next non-comment line into buf (NUL-terminated, newline stripped); 0 at the end of input. */
static int next_line(cursor_t *c, char *buf, size_t bufsz, int *too_long)
{
    *too_long = 0;
    while (c->p < c->end) {
        const char *nl = memchr(c->p, '\n', (size_t)(c->end - c->p));
        if (!nl)
            return -1; /* every line, the last included, ends with a newline */
        size_t n = (size_t)(nl - c->p);
        const char *s = c->p;
        c->p = nl + 1;
        c->line++;
        if (n && s[0] == '#')
            continue;
        if (n >= bufsz) {
            *too_long = 1;
            return 1;
        }
        memcpy(buf, s, n);
        buf[n] = 0;
        return 1;
    }
    return 0;
}

static int parse_u32(const char **s, uint32_t *v)
{
    char *e;
    errno = 0;
    if (**s < '0' || **s > '9')
        return -1;
    unsigned long x = strtoul(*s, &e, 10);
    if (errno || x > 0xffffffffUL || (*e != ' ' && *e != 0))
        return -1;
    *v = (uint32_t)x;
    *s = *e ? e + 1 : e;
    return 0;
}

static int parse_hex32(const char **s, uint32_t *v)
{
    char *e;
    errno = 0;
    unsigned long x = strtoul(*s, &e, 16);
    if (errno || e - *s != 8 || x > 0xffffffffUL || (*e != ' ' && *e != 0))
        return -1;
    *v = (uint32_t)x;
    *s = *e ? e + 1 : e;
    return 0;
}

static int parse_f(const char **s, float *v)
{
    char *e;
    errno = 0;
    double x = strtod(*s, &e);
    if (errno || e == *s || !isfinite(x) || fabs(x) > 1e6 || (*e != ' ' && *e != 0))
        return -1;
    *v = (float)x;
    *s = *e ? e + 1 : e;
    return 0;
}

/* "key value" with a u32 value (or hex when hex is set) and nothing after it. */
static int keyed(const char *line, const char *key, int hex, uint32_t *v)
{
    size_t k = strlen(key);
    if (strncmp(line, key, k) || line[k] != ' ')
        return -1;
    const char *s = line + k + 1;
    if ((hex ? parse_hex32(&s, v) : parse_u32(&s, v)) || *s)
        return -1;
    return 0;
}

static int check_values(const corr_map_t *m, char *err, size_t errsz)
{
    if (m->model_vertices == 0 || m->model_triangles == 0)
        return err_fail(err, errsz, AVF_EFORMAT, "model counts are zero");
    for (int i = 0; i < CORR_N_POINTS; i++) {
        const corr_point_t *p = &m->point[i];
        if (p->triangle >= m->model_triangles)
            return err_fail(err, errsz, AVF_EFORMAT,
                            "point %d: triangle %u out of range (model has "
                            "%u)",
                            i, p->triangle, m->model_triangles);
        if (p->vertex >= m->model_vertices)
            return err_fail(err, errsz, AVF_EFORMAT, "point %d: vertex %u out of range (model has "
                            "%u)", i, p->vertex, m->model_vertices);
        float s = p->bary[0] + p->bary[1] + p->bary[2];
        for (int k = 0; k < 3; k++)
            if (!(p->bary[k] >= -1e-4f && p->bary[k] <= 1 + 1e-4f))
                return err_fail(err, errsz, AVF_EFORMAT, "point %d: barycentric %g outside [0,1]",
                                i, (double)p->bary[k]);
        if (fabsf(s - 1) > 1e-3f)
            return err_fail(err, errsz, AVF_EFORMAT, "point %d: barycentrics sum to %g, not 1", i,
                            (double)s);
        if (!(p->spread_cm >= 0 && p->spread_cm < 100))
            return err_fail(err, errsz, AVF_EFORMAT, "point %d: spread %g cm", i,
                            (double)p->spread_cm);
        if (!(p->err_px >= 0 && p->err_px < 1e5))
            return err_fail(err, errsz, AVF_EFORMAT, "point %d: error %g px", i,
                            (double)p->err_px);
    }
    for (int i = 0; i < CORR_N_IBUG; i++) {
        if (m->ibug[i] >= CORR_N_POINTS)
            return err_fail(err, errsz, AVF_EFORMAT, "landmark %d: point %u out of range", i,
                            m->ibug[i]);
        if (!(m->ibug_dist_cm[i] >= 0 && m->ibug_dist_cm[i] < 100))
            return err_fail(err, errsz, AVF_EFORMAT, "landmark %d: distance %g cm", i,
                            (double)m->ibug_dist_cm[i]);
    }
    return AVF_OK;
}

int corr_parse(const void *buf, size_t len, corr_map_t *out, char *err, size_t errsz)
{
    if (!buf || !out)
        return err_fail(err, errsz, AVF_EARG, "NULL argument");
    if (len > CORR_MAX_FILE)
        return err_fail(err, errsz, AVF_EFORMAT, "%zu bytes: too large for a map (at most %u)",
                        len, CORR_MAX_FILE);
    cursor_t c = {buf, (const char *)buf + len, 0};
    char line[256];
    int too_long, r;
    corr_map_t *m = calloc(1, sizeof *m);
    if (!m)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    int rc = AVF_EFORMAT;
#define NEXT(what)                                                                           \
    do {                                                                                     \
        r = next_line(&c, line, sizeof line, &too_long);                                     \
        if (r <= 0) {                                                                        \
            err_fail(err, errsz, AVF_EFORMAT, "truncated: ends before %s (line %d)", what,      \
                     c.line + 1);                                                                \
            goto done;                                                                       \
        }                                                                                    \
        if (too_long) {                                                                      \
            err_fail(err, errsz, AVF_EFORMAT, "line %d: too long", c.line);                    \
            goto done;                                                                       \
        }                                                                                    \
    } while (0)
#define BAD(...)                                                                             \
    do {                                                                                     \
        err_fail(err, errsz, AVF_EFORMAT, __VA_ARGS__);                                         \
        goto done;                                                                           \
    } while (0)

    if (len < 8 || memcmp(buf, CORR_MAGIC, 8))
        BAD("not a MediaPipe correspondence map (no %s magic)", CORR_MAGIC);
    NEXT("the magic line");
    uint32_t v, n;
    if (keyed(line, CORR_MAGIC, 0, &v))
        BAD("line %d: bad magic line '%.60s'", c.line, line);
    if (v != CORR_VERSION)
        BAD("version %u, this reader knows %d", v, CORR_VERSION);
    NEXT("model_vertices");
    if (keyed(line, "model_vertices", 0, &m->model_vertices))
        BAD("line %d: want 'model_vertices N', got '%.60s'", c.line, line);
    NEXT("model_triangles");
    if (keyed(line, "model_triangles", 0, &m->model_triangles))
        BAD("line %d: want 'model_triangles N', got '%.60s'", c.line, line);
    NEXT("topology_crc");
    if (keyed(line, "topology_crc", 1, &m->topology_crc))
        BAD("line %d: want 'topology_crc XXXXXXXX', got '%.60s'", c.line, line);
    NEXT("points");
    if (keyed(line, "points", 0, &n) || n != CORR_N_POINTS)
        BAD("line %d: want 'points %d', got '%.60s'", c.line, CORR_N_POINTS, line);
    for (uint32_t i = 0; i < CORR_N_POINTS; i++) {
        NEXT("all points");
        corr_point_t *p = &m->point[i];
        const char *s = line + 2;
        uint32_t idx;
        if (strncmp(line, "p ", 2) || parse_u32(&s, &idx) || idx != i ||
            parse_u32(&s, &p->triangle) || parse_f(&s, &p->bary[0]) ||
            parse_f(&s, &p->bary[1]) || parse_f(&s, &p->bary[2]) || parse_u32(&s, &p->vertex) ||
            parse_f(&s, &p->spread_cm) || parse_f(&s, &p->err_px) ||
            parse_u32(&s, &p->views) || *s)
            BAD("line %d: want 'p %u TRIANGLE B0 B1 B2 VERTEX SPREAD ERR VIEWS', got '%.60s'",
                c.line, i, line);
    }
    NEXT("ibug");
    if (keyed(line, "ibug", 0, &n) || n != CORR_N_IBUG)
        BAD("line %d: want 'ibug %d', got '%.60s'", c.line, CORR_N_IBUG, line);
    for (uint32_t i = 0; i < CORR_N_IBUG; i++) {
        NEXT("all iBUG landmarks");
        const char *s = line + 2;
        uint32_t idx;
        if (strncmp(line, "l ", 2) || parse_u32(&s, &idx) || idx != i ||
            parse_u32(&s, &m->ibug[i]) || parse_f(&s, &m->ibug_dist_cm[i]) || *s)
            BAD("line %d: want 'l %u POINT DIST', got '%.60s'", c.line, i, line);
    }
    const char *crc_start = c.p;
    NEXT("the crc32 line");
    uint32_t want;
    if (keyed(line, "crc32", 1, &want))
        BAD("line %d: want 'crc32 XXXXXXXX', got '%.60s'", c.line, line);
    if (c.p != c.end)
        BAD("line %d: data after the crc32 line", c.line + 1);
    uint32_t got = avf_crc32(buf, (size_t)(crc_start - (const char *)buf));
    if (got != want)
        BAD("CRC mismatch (file says %08x, contents give %08x): corrupt", want, got);
    if ((rc = check_values(m, err, errsz)) == AVF_OK)
        *out = *m;
done:
#undef NEXT
#undef BAD
    free(m);
    return rc;
}

int corr_load(const char *path, corr_map_t *out, char *err, size_t errsz)
{
    if (!path || !out)
        return err_fail(err, errsz, AVF_EARG, "NULL argument");
    FILE *f = fopen(path, "rb");
    if (!f)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s': %s", path, strerror(errno));
    char *buf = malloc(CORR_MAX_FILE + 1);
    if (!buf) {
        fclose(f);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading '%s'", path);
    }
    size_t n = fread(buf, 1, CORR_MAX_FILE + 1, f);
    int rerr = ferror(f);
    fclose(f);
    int rc;
    if (rerr)
        rc = err_fail(err, errsz, AVF_EIO, "cannot read '%s'", path);
    else if (n > CORR_MAX_FILE)
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s': larger than %u bytes, not a map", path,
                      CORR_MAX_FILE);
    else {
        char msg[256];
        rc = corr_parse(buf, n, out, msg, sizeof msg);
        if (rc)
            err_fail(err, errsz, rc, "'%s': %s", path, msg);
    }
    free(buf);
    return rc;
}

int corr_write(const corr_map_t *map, const char *path, char *err, size_t errsz)
{
    if (!map || !path)
        return err_fail(err, errsz, AVF_EARG, "NULL argument");
    int rc = check_values(map, err, errsz);
    if (rc)
        return rc;
    size_t cap = 128 * 1024, len = 0;
    char *buf = malloc(cap);
    if (!buf)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
#define PUT(...)                                                                             \
    do {                                                                                     \
        int k_ = snprintf(buf + len, cap - len, __VA_ARGS__);                                \
        if (k_ < 0 || (size_t)k_ >= cap - len) {                                             \
            free(buf);                                                                       \
            return err_fail(err, errsz, AVF_EIO, "map text too long");                         \
        }                                                                                    \
        len += (size_t)k_;                                                                   \
    } while (0)
    PUT("%s %d\n", CORR_MAGIC, CORR_VERSION);
    PUT("# MediaPipe face mesh (468 points) -> face model surface; schemas/facemodel-mediapipe.md\n");
    PUT("model_vertices %u\nmodel_triangles %u\ntopology_crc %08x\n", map->model_vertices,
        map->model_triangles, map->topology_crc);
    PUT("points %d\n# p POINT TRIANGLE B0 B1 B2 VERTEX SPREAD_CM ERR_PX VIEWS\n", CORR_N_POINTS);
    for (int i = 0; i < CORR_N_POINTS; i++) {
        const corr_point_t *p = &map->point[i];
        PUT("p %d %u %.6f %.6f %.6f %u %.4f %.2f %u\n", i, p->triangle, (double)p->bary[0],
            (double)p->bary[1], (double)p->bary[2], p->vertex, (double)p->spread_cm,
            (double)p->err_px, p->views);
    }
    PUT("ibug %d\n# l LANDMARK POINT DIST_CM\n", CORR_N_IBUG);
    for (int i = 0; i < CORR_N_IBUG; i++)
        PUT("l %d %u %.4f\n", i, map->ibug[i], (double)map->ibug_dist_cm[i]);
    PUT("crc32 %08x\n", avf_crc32(buf, len));
#undef PUT
    /* Round-trip check: what we write must be what the reader accepts (the printed barycentrics
     * are rounded, so their sum is re-checked there). */
    corr_map_t *back = malloc(sizeof *back);
    if (!back) {
        free(buf);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    rc = corr_parse(buf, len, back, err, errsz);
    free(back);
    if (rc) {
        free(buf);
        return rc;
    }
    FILE *f = fopen(path, "wb");
    if (!f) {
        rc = err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", path, strerror(errno));
        free(buf);
        return rc;
    }
    size_t w = fwrite(buf, 1, len, f);
    free(buf);
    if (fclose(f) || w != len)
        return err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", path, strerror(errno));
    return AVF_OK;
}

int corr_check_model(const corr_map_t *map, uint32_t n_vertices, const uint32_t *tri,
                     uint32_t n_tri, char *err, size_t errsz)
{
    if (!map || !tri)
        return err_fail(err, errsz, AVF_EARG, "NULL argument");
    if (map->model_vertices != n_vertices || map->model_triangles != n_tri)
        return err_fail(err, errsz, AVF_EMODEL, "map built for a model of %u vertices and %u "
                        "triangles, this one has %u and %u (rebuild it: make face-mediapipe-map)",
                        map->model_vertices, map->model_triangles, n_vertices, n_tri);
    uint32_t crc = corr_topology_crc(tri, n_tri);
    if (crc != map->topology_crc)
        return err_fail(err, errsz, AVF_EMODEL,
                        "map built for another triangle list (topology CRC "
                        "%08x, this model %08x; rebuild it: make face-mediapipe-map)",
                        map->topology_crc, crc);
    return AVF_OK;
}

void corr_eval(const corr_map_t *map, const float *verts, const uint32_t *tri, float *out)
{
    for (int i = 0; i < CORR_N_POINTS; i++) {
        const corr_point_t *p = &map->point[i];
        const uint32_t *t = tri + 3 * (size_t)p->triangle;
        for (int d = 0; d < 3; d++)
            out[3 * i + d] = p->bary[0] * verts[3 * (size_t)t[0] + d] +
                             p->bary[1] * verts[3 * (size_t)t[1] + d] +
                             p->bary[2] * verts[3 * (size_t)t[2] + d];
    }
}

static float dot3(const float *a, const float *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* Closest point to p on the segment a-b as the parameter t in [0,1]. */
static float segment_t(const float p[3], const float a[3], const float b[3])
{
    float ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    float l2 = dot3(ab, ab);
    if (l2 <= 0)
        return 0;
    float t = dot3(ap, ab) / l2;
    return t < 0 ? 0 : t > 1 ? 1 : t;
}

float corr_closest_on_triangle(const float p[3], const float a[3], const float b[3],
                               const float c[3], float bary[3])
{
    float e0[3], e1[3], d[3];
    for (int k = 0; k < 3; k++) {
        e0[k] = b[k] - a[k];
        e1[k] = c[k] - a[k];
        d[k] = p[k] - a[k];
    }
    /* Solve the 2x2 normal equations for p's projection onto the triangle's plane; inside the
     * triangle that is the answer, otherwise the nearest point lies on one of the edges. */
    float a00 = dot3(e0, e0), a01 = dot3(e0, e1), a11 = dot3(e1, e1);
    float b0 = dot3(d, e0), b1 = dot3(d, e1);
    float det = a00 * a11 - a01 * a01;
    float best[3] = {1, 0, 0};
    float bestd = INFINITY;
    if (det > 1e-12f * (a00 * a11 + 1e-30f)) {
        float s = (a11 * b0 - a01 * b1) / det, t = (a00 * b1 - a01 * b0) / det;
        if (s >= 0 && t >= 0 && s + t <= 1) {
            best[0] = 1 - s - t, best[1] = s, best[2] = t;
            bestd = -1; /* marks "inside": distance computed below */
        }
    }
    if (bestd != -1) {
        const float *v[3] = {a, b, c};
        for (int e = 0; e < 3; e++) {
            const float *u = v[e], *w = v[(e + 1) % 3];
            float t = segment_t(p, u, w), q[3], dd = 0;
            for (int k = 0; k < 3; k++) {
                q[k] = u[k] + t * (w[k] - u[k]) - p[k];
                dd += q[k] * q[k];
            }
            if (dd < bestd) {
                bestd = dd;
                best[0] = best[1] = best[2] = 0;
                best[e] = 1 - t;
                best[(e + 1) % 3] = t;
            }
        }
    }
    float q[3], dd = 0;
    for (int k = 0; k < 3; k++) {
        q[k] = best[0] * a[k] + best[1] * b[k] + best[2] * c[k] - p[k];
        dd += q[k] * q[k];
    }
    memcpy(bary, best, sizeof best);
    return dd;
}

void corr_head_pose(const float pivot[3], float yaw_deg, float pitch_deg, float roll_deg,
                    float distance_cm, float q[4], float t[3])
{
    const float ax_y[3] = {0, 1, 0}, ax_x[3] = {1, 0, 0}, ax_z[3] = {0, 0, 1};
    const float rad = (float)(M_PI / 180.0);
    float qy[4], qx[4], qz[4], qxy[4], rp[3];
    quat_from_axis_angle(ax_y, yaw_deg * rad, qy);
    quat_from_axis_angle(ax_x, pitch_deg * rad, qx);
    quat_from_axis_angle(ax_z, roll_deg * rad, qz);
    quat_mul(qx, qy, qxy);
    quat_mul(qz, qxy, q);
    quat_rotate(q, pivot, rp);
    t[0] = -rp[0];
    t[1] = -rp[1];
    t[2] = -distance_cm - rp[2];
}

float corr_project(const float q[4], const float t[3], float fx, float fy, float cx, float cy,
                   const float p[3], float uv[2])
{
    float c[3];
    quat_rotate(q, p, c);
    for (int k = 0; k < 3; k++)
        c[k] += t[k];
    float w = -c[2];
    float iw = w != 0 ? 1 / w : 0;
    uv[0] = cx + fx * c[0] * iw;
    uv[1] = cy - fy * c[1] * iw;
    return w;
}
