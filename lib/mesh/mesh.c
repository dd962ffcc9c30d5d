/* OBJ reader/writer; see mesh.h for the contract. */
#include "mesh.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include "util/err.h"

#define LINE_MAX_BYTES (64 * 1024)

/* Growable arrays of 32-bit elements (floats and indices share the element size). */
typedef struct {
    void *p;
    size_t n, cap; /* in elements of 4 bytes */
} vec4_t;

static int vec_push(vec4_t *a, const void *src, size_t k)
{
    if (a->n + k > a->cap) {
        size_t cap = a->cap ? a->cap : 1024;
        while (cap < a->n + k)
            cap *= 2;
        void *p = realloc(a->p, cap * 4);
        if (!p)
            return -1;
        a->p = p;
        a->cap = cap;
    }
    memcpy((char *)a->p + a->n * 4, src, k * 4);
    a->n += k;
    return 0;
}

static int parse_floats(const char *s, float *out, int want, int *got)
{
    int n = 0;
    for (;;) {
        while (*s == ' ' || *s == '\t')
            s++;
        if (!*s || *s == '\n' || *s == '\r' || *s == '#')
            break;
        char *end;
        errno = 0;
        float f = strtof(s, &end);
        if (end == s || (*end && *end != ' ' && *end != '\t' && *end != '\n' && *end != '\r'))
            return -1;
        if (!isfinite(f))
            return -1;
        if (n < want)
            out[n] = f;
        n++;
        s = end;
    }
    *got = n;
    return 0;
}

/* One face corner "v", "v/vt", "v/vt/vn", "v//vn": resolve to 0-based; unresolved positive
 * indices are checked against the final counts after the whole file is read. */
static int parse_index(const char **ps, long count, long *out)
{
    const char *s = *ps;
    char *end;
    errno = 0;
    long i = strtol(s, &end, 10);
    if (end == s || errno)
        return -1;
    if (i == 0)
        return -1;
    if (i < 0) {
        i = count + i; /* relative to the elements defined so far */
        if (i < 0)
            return -1;
    } else {
        i -= 1;
    }
    *out = i;
    *ps = end;
    return 0;
}

void mesh_free(mesh_t *m)
{
    if (!m)
        return;
    free(m->v);
    free(m->vt);
    free(m->f_start);
    free(m->c_v);
    free(m->c_vt);
    memset(m, 0, sizeof *m);
}

/* The OBJ reader's state: where it is (for messages) and the arrays it grows. */
typedef struct {
    const char *path;
    long lineno;
    vec4_t v, vt, fs, cv, cvt; /* positions, uvs, face starts, corner vertex / uv indices */
} obj_t;

static int obj_oom(const obj_t *o, char *err, size_t errsz)
{
    return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading '%s'", o->path);
}

/* "v x y z [w] [r g b]" (s after the "v "): the position. */
static int obj_vertex(obj_t *o, const char *s, char *err, size_t errsz)
{
    float xyz[3];
    int got;
    if (parse_floats(s, xyz, 3, &got) || got < 3 || got > 7)
        return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: bad vertex, want 'v x y z'", o->path,
                        o->lineno);
    if (o->v.n / 3 >= MESH_MAX_ELEMS)
        return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: more than %u vertices", o->path,
                        o->lineno, MESH_MAX_ELEMS);
    return vec_push(&o->v, xyz, 3) ? obj_oom(o, err, errsz) : AVF_OK;
}

/* "vt u v [w]" (s after the "vt "): the texture coordinate. */
static int obj_texcoord(obj_t *o, const char *s, char *err, size_t errsz)
{
    float uv[3];
    int got;
    if (parse_floats(s, uv, 3, &got) || got < 2 || got > 3)
        return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: bad texture coordinate, want 'vt u v'",
                        o->path, o->lineno);
    if (o->vt.n / 2 >= MESH_MAX_ELEMS)
        return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: more than %u texture coordinates",
                        o->path, o->lineno, MESH_MAX_ELEMS);
    return vec_push(&o->vt, uv, 2) ? obj_oom(o, err, errsz) : AVF_OK;
}

/* One corner "v", "v/vt", "v//vn" or "v/vt/vn" at *p (advanced past it): its vertex and uv
 * (MESH_NO_UV) indices; 1 when malformed or out of range. */
static int obj_corner(const obj_t *o, const char **p, uint32_t *a, uint32_t *b)
{
    long iv, ivt = -1, ivn;
    if (parse_index(p, (long)(o->v.n / 3), &iv))
        return 1;
    if (**p == '/') {
        ++*p;
        if (**p != '/' && parse_index(p, (long)(o->vt.n / 2), &ivt))
            return 1;
        if (**p == '/') {
            ++*p;
            if (parse_index(p, 1L << 30, &ivn)) /* normals are not kept */
                return 1;
        }
    }
    if (**p && **p != ' ' && **p != '\t' && **p != '\n' && **p != '\r')
        return 1;
    if (iv >= (long)MESH_MAX_ELEMS || ivt >= (long)MESH_MAX_ELEMS)
        return 1;
    *a = (uint32_t)iv, *b = ivt < 0 ? MESH_NO_UV : (uint32_t)ivt;
    return 0;
}

/* "f c1 c2 c3 ..." (s after the "f "): the polygon's corners. */
static int obj_face(obj_t *o, const char *s, char *err, size_t errsz)
{
    const char *p = s;
    uint32_t corners = 0;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        if (!*p || *p == '\n' || *p == '\r' || *p == '#')
            break;
        uint32_t a, b;
        if (obj_corner(o, &p, &a, &b))
            return err_fail(err, errsz, AVF_EFORMAT,
                            "%s:%ld: bad face corner, want 'f v/vt ...' with indices in range",
                            o->path, o->lineno);
        if (o->cv.n >= MESH_MAX_ELEMS)
            return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: more than %u face corners",
                            o->path, o->lineno, MESH_MAX_ELEMS);
        if (vec_push(&o->cv, &a, 1) || vec_push(&o->cvt, &b, 1))
            return obj_oom(o, err, errsz);
        corners++;
    }
    if (corners < 3)
        return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: face with %u corners, want >= 3",
                        o->path, o->lineno, corners);
    uint32_t end = (uint32_t)o->cv.n;
    return vec_push(&o->fs, &end, 1) ? obj_oom(o, err, errsz) : AVF_OK;
}

/* Every corner's indices against the final counts (a face may come before its vertices). */
static int obj_check_indices(const obj_t *o, char *err, size_t errsz)
{
    uint32_t nv = (uint32_t)(o->v.n / 3), nvt = (uint32_t)(o->vt.n / 2);
    const uint32_t *a = o->cv.p, *b = o->cvt.p;
    for (size_t c = 0; c < o->cv.n; c++) {
        if (a[c] >= nv || (b[c] != MESH_NO_UV && b[c] >= nvt)) {
            const uint32_t *st = o->fs.p;
            size_t face = 0;
            while (face + 1 < o->fs.n && st[face + 1] <= c)
                face++;
            return err_fail(err, errsz, AVF_EFORMAT, "%s: face %zu uses %s %u of %u", o->path,
                            face + 1, a[c] >= nv ? "vertex" : "texture coordinate",
                            (a[c] >= nv ? a[c] : b[c]) + 1, a[c] >= nv ? nv : nvt);
        }
    }
    return AVF_OK;
}

/* Read every line of gz into o; AVF_OK at the end of the file. */
static int obj_read_lines(obj_t *o, gzFile gz, unsigned flags, char *line, char *err,
                          size_t errsz)
{
    int rc = AVF_OK;
    while (!rc && gzgets(gz, line, LINE_MAX_BYTES)) {
        o->lineno++;
        size_t len = strlen(line);
        if (len == LINE_MAX_BYTES - 1 && line[len - 1] != '\n' && !gzeof(gz))
            return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: line longer than %d bytes",
                            o->path, o->lineno, LINE_MAX_BYTES - 2);
        const char *s = line;
        while (*s == ' ' || *s == '\t')
            s++;
        if (s[0] == 'v' && (s[1] == ' ' || s[1] == '\t'))
            rc = obj_vertex(o, s + 2, err, errsz);
        else if (flags & MESH_POSITIONS_ONLY)
            continue;
        else if (s[0] == 'v' && s[1] == 't' && (s[2] == ' ' || s[2] == '\t'))
            rc = obj_texcoord(o, s + 3, err, errsz);
        else if (s[0] == 'f' && (s[1] == ' ' || s[1] == '\t'))
            rc = obj_face(o, s + 2, err, errsz);
    }
    if (!rc && !gzeof(gz)) {
        int zerr;
        const char *msg = gzerror(gz, &zerr);
        rc = err_fail(err, errsz, AVF_EIO, "cannot read '%s' after line %ld: %s", o->path,
                      o->lineno, zerr == Z_ERRNO ? strerror(errno) : msg);
    }
    return rc;
}

/* zlib's buffer for reading path: 256 KiB (the meshes are megabytes), but no larger than a
 * small file needs (zlib's 8 KiB at least), so that reading many small files (tests, the fuzz
 * target) does not allocate and free the 768 KiB of buffers each time. */
static unsigned read_buffer_bytes(const char *path)
{
    struct stat st;
    const off_t big = 256 * 1024, least = 8 * 1024;
    if (stat(path, &st) || !S_ISREG(st.st_mode) || st.st_size >= big)
        return (unsigned)big;
    return (unsigned)(st.st_size < least ? least : st.st_size + 1);
}

int mesh_read_obj(const char *path, unsigned flags, mesh_t *out, char *err, size_t errsz)
{
    memset(out, 0, sizeof *out);
    gzFile gz = gzopen(path, "rb");
    if (!gz)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s': %s", path,
                        errno ? strerror(errno) : "out of memory");
    gzbuffer(gz, read_buffer_bytes(path));
    obj_t o = {0};
    o.path = path;
    char *line = malloc(LINE_MAX_BYTES);
    uint32_t zero = 0;
    int rc = !line || vec_push(&o.fs, &zero, 1) ? obj_oom(&o, err, errsz) : AVF_OK;
    if (!rc)
        rc = obj_read_lines(&o, gz, flags, line, err, errsz);
    if (!rc)
        rc = obj_check_indices(&o, err, errsz);
    if (!rc) {
        out->n_v = (uint32_t)(o.v.n / 3);
        out->v = o.v.p;
        out->n_vt = (uint32_t)(o.vt.n / 2);
        out->vt = o.vt.p;
        out->n_f = (uint32_t)(o.fs.n - 1);
        out->f_start = o.fs.p;
        out->n_corners = (uint32_t)o.cv.n;
        out->c_v = o.cv.p;
        out->c_vt = o.cvt.p;
        o.v.p = o.vt.p = o.fs.p = o.cv.p = o.cvt.p = NULL;
    }
    free(o.v.p);
    free(o.vt.p);
    free(o.fs.p);
    free(o.cv.p);
    free(o.cvt.p);
    free(line);
    gzclose(gz);
    return rc;
}

int mesh_triangulate(const mesh_t *m, uint32_t **tri_v, uint32_t **tri_vt, uint32_t *n_tri,
                     char *err, size_t errsz)
{
    *tri_v = *tri_vt = NULL;
    *n_tri = 0;
    uint64_t nt = 0;
    int all_uv = m->n_corners > 0;
    for (uint32_t f = 0; f < m->n_f; f++)
        nt += m->f_start[f + 1] - m->f_start[f] - 2;
    for (uint32_t c = 0; c < m->n_corners; c++)
        if (m->c_vt[c] == MESH_NO_UV)
            all_uv = 0;
    if (nt > MESH_MAX_ELEMS)
        return err_fail(err, errsz, AVF_EFORMAT, "%llu triangles, more than %u",
                        (unsigned long long)nt, MESH_MAX_ELEMS);
    uint32_t *tv = malloc(3 * nt * sizeof *tv + 4);
    uint32_t *tt = all_uv ? malloc(3 * nt * sizeof *tt + 4) : NULL;
    if (!tv || (all_uv && !tt)) {
        free(tv);
        free(tt);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory triangulating %llu triangles",
                        (unsigned long long)nt);
    }
    size_t k = 0;
    for (uint32_t f = 0; f < m->n_f; f++) {
        uint32_t s = m->f_start[f], e = m->f_start[f + 1];
        for (uint32_t c = s + 1; c + 1 < e; c++) {
            tv[k] = m->c_v[s];
            tv[k + 1] = m->c_v[c];
            tv[k + 2] = m->c_v[c + 1];
            if (tt) {
                tt[k] = m->c_vt[s];
                tt[k + 1] = m->c_vt[c];
                tt[k + 2] = m->c_vt[c + 1];
            }
            k += 3;
        }
    }
    *tri_v = tv;
    *tri_vt = tt;
    *n_tri = (uint32_t)nt;
    return AVF_OK;
}

int mesh_write_obj(const char *path, const float *v, uint32_t n_v, const float *vt,
                   uint32_t n_vt, const uint32_t *tri_v, const uint32_t *tri_vt, uint32_t n_tri,
                   const char *comment, char *err, size_t errsz)
{
    size_t pl = strlen(path);
    int compress = pl > 3 && !strcmp(path + pl - 3, ".gz");
    const char *mode = compress ? "wb6" : "wbT";
    gzFile gz;
    if (!strcmp(path, "-")) {
        int fd = dup(1);
        gz = fd < 0 ? NULL : gzdopen(fd, mode);
        if (!gz && fd >= 0)
            close(fd);
    } else {
        gz = gzopen(path, mode);
    }
    if (!gz)
        return err_fail(err, errsz, AVF_EIO, "cannot create '%s': %s", path,
                        errno ? strerror(errno) : "out of memory");
    gzbuffer(gz, 256 * 1024);
    int ok = 1;
    if (comment) {
        const char *c = comment;
        while (*c && ok) {
            const char *nl = strchr(c, '\n');
            int n = nl ? (int)(nl - c) : (int)strlen(c);
            ok = gzprintf(gz, "# %.*s\n", n, c) > 0;
            c += n + (nl ? 1 : 0);
        }
    }
    for (uint32_t i = 0; i < n_v && ok; i++)
        ok = gzprintf(gz, "v %.6f %.6f %.6f\n", v[3 * i], v[3 * i + 1], v[3 * i + 2]) > 0;
    if (vt && tri_vt)
        for (uint32_t i = 0; i < n_vt && ok; i++)
            ok = gzprintf(gz, "vt %.6f %.6f\n", vt[2 * i], vt[2 * i + 1]) > 0;
    for (uint32_t t = 0; t < n_tri && ok; t++) {
        const uint32_t *a = tri_v + 3 * t;
        if (vt && tri_vt) {
            const uint32_t *b = tri_vt + 3 * t;
            ok = gzprintf(gz, "f %u/%u %u/%u %u/%u\n", a[0] + 1, b[0] + 1, a[1] + 1, b[1] + 1,
                          a[2] + 1, b[2] + 1) > 0;
        } else {
            ok = gzprintf(gz, "f %u %u %u\n", a[0] + 1, a[1] + 1, a[2] + 1) > 0;
        }
    }
    int zerr = 0;
    const char *msg = ok ? NULL : gzerror(gz, &zerr);
    char why[160] = "";
    if (!ok)
        snprintf(why, sizeof why, "%s", zerr == Z_ERRNO ? strerror(errno) : msg);
    int crc = gzclose(gz);
    if (!ok || crc != Z_OK)
        return err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", path,
                        ok ? strerror(errno) : why);
    return AVF_OK;
}
