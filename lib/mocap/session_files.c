/* A marker session's marker_map.txt and a --sentences file (session_files.h); moved here from
 * avdb-build so that they can be fuzzed and tested (issue 12), messages unchanged. */
#include "mocap/session_files.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/textline.h"

/* A line of the file as the messages quote it: at most 60 bytes, control bytes (a stray '\r'
 * or escape in the middle of a line) as '?' so that the message stays one line. */
static const char *quoted(const char *p, char *q, size_t qsz)
{
    size_t k = 0;
    for (; p[k] && k < 60 && k + 1 < qsz; k++)
        q[k] = (unsigned char)p[k] < 0x20 && p[k] != '\t' ? '?' : p[k] == 0x7f ? '?' : p[k];
    q[k] = 0;
    return q;
}

/* The next line of fp that is neither blank nor a '#' comment, its leading blanks skipped and
 * a trailing '\r' dropped; *ln counts every line read (for the messages). NULL at the end of
 * the file with *rc 0, or with *rc set and err written: a data line over size - 2 bytes or
 * with a NUL byte (AVF_EFORMAT), a read error (AVF_EIO). Comments may be of any length. */
static char *next_content_line(FILE *fp, const char *path, char *line, size_t size, long *ln,
                               int *rc, char *err, size_t errsz)
{
    *rc = AVF_OK;
    long len;
    while ((len = text_line_read(fp, line, size)) >= 0) {
        ++*ln;
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '#')
            continue;
        if ((size_t)len > size - 2) {
            *rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: longer than %zu bytes", path, *ln,
                           size - 2);
            return NULL;
        }
        if (strlen(line) != (size_t)len) {
            *rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: a NUL byte (not a text file?)",
                           path, *ln);
            return NULL;
        }
        if (len && line[len - 1] == '\r')
            line[len - 1] = 0;
        p += strspn(p, " \t\r");
        if (*p)
            return line + strspn(line, " \t");
    }
    if (ferror(fp))
        *rc = err_fail(err, errsz, AVF_EIO, "cannot read %s: %s", path, strerror(errno));
    return NULL;
}

/* The whitespace-separated fields of p, in place: up to max + 1 of them (so that the caller
 * can tell "too many"); how many. */
static int split_fields(char *p, char **f, int max)
{
    int n = 0;
    for (;;) {
        p += strspn(p, " \t\r\v\f");
        if (!*p || n > max)
            return n;
        f[n++] = p;
        p += strcspn(p, " \t\r\v\f");
        if (*p)
            *p++ = 0;
    }
}

int mocap_marker_map_load_fp(FILE *fp, const char *path, const c3d_t *c, uint32_t n_vertices,
                             uint32_t *vertex_of, uint32_t *n_mapped,
                             mocap_map_ignored_fn ignored, void *user, char *err, size_t errsz)
{
    *n_mapped = 0;
    for (uint32_t i = 0; i < c->n_points; i++)
        vertex_of[i] = UINT32_MAX;
    char line[MOCAP_MAP_LINE_MAX + 2], q[64];
    long ln = 0;
    uint32_t mapped = 0;
    int rc;
    for (char *p; (p = next_content_line(fp, path, line, sizeof line, &ln, &rc, err, errsz));) {
        char whole[MOCAP_MAP_LINE_MAX + 2], *f[3], *end = NULL;
        snprintf(whole, sizeof whole, "%s", p);
        int nf = split_fields(p, f, 2);
        errno = 0;
        long long v = nf == 2 ? strtoll(f[1], &end, 10) : -1;
        if (nf != 2 || errno || *end || v < 0 || v >= (long long)n_vertices)
            return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: want \"LABEL vertex\" with a "
                            "vertex below %u, got '%s'", path, ln, n_vertices,
                            quoted(whole, q, sizeof q));
        int i = c3d_find_label(c, f[0]);
        if (i < 0) {
            if (ignored)
                ignored(path, ln, f[0], user);
            continue;
        }
        if (vertex_of[i] != UINT32_MAX)
            return err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: marker %s mapped twice", path, ln,
                            f[0]);
        vertex_of[i] = (uint32_t)v;
        mapped++;
    }
    if (rc)
        return rc;
    *n_mapped = mapped;
    return AVF_OK;
}

int mocap_marker_map_load(const char *path, const c3d_t *c, uint32_t n_vertices,
                          uint32_t *vertex_of, uint32_t *n_mapped, mocap_map_ignored_fn ignored,
                          void *user, char *err, size_t errsz)
{
    *n_mapped = 0;
    FILE *fp = fopen(path, "r");
    if (!fp)
        return err_fail(err, errsz, AVF_EIO, "cannot open %s: %s", path, strerror(errno));
    int rc = mocap_marker_map_load_fp(fp, path, c, n_vertices, vertex_of, n_mapped, ignored,
                                      user, err, errsz);
    fclose(fp);
    return rc;
}

static int printable(const char *s)
{
    for (; *s; s++)
        if ((unsigned char)*s < 0x20 || (unsigned char)*s > 0x7e)
            return 0;
    return 1;
}

int mocap_sentences_load_fp(FILE *fp, const char *path, mocap_sentence_t **out, size_t *n_out,
                            char *err, size_t errsz)
{
    *out = NULL;
    *n_out = 0;
    mocap_sentence_t *r = NULL;
    size_t n = 0, cap = 0;
    char line[MOCAP_SENTENCES_LINE_MAX + 2], q[64];
    long ln = 0;
    int rc = AVF_OK;
    for (char *p; (p = next_content_line(fp, path, line, sizeof line, &ln, &rc, err, errsz));) {
        mocap_sentence_t x;
        char name[256];
        if (sscanf(p, "%lf %lf %255s", &x.start, &x.end, name) != 3 || !isfinite(x.start) ||
            !isfinite(x.end) || x.end <= x.start || x.start < 0) {
            rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: want \"start_s end_s name\" with "
                          "start < end, got '%s'", path, ln, quoted(p, q, sizeof q));
            break;
        }
        if (strlen(name) > MOCAP_SENTENCE_NAME_MAX) {
            rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: sentence name '%s' is longer than "
                          "%d characters", path, ln, name, MOCAP_SENTENCE_NAME_MAX);
            break;
        }
        if (!printable(name)) {
            rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: sentence name '%s' is not printable "
                          "ASCII", path, ln, quoted(name, q, sizeof q));
            break;
        }
        if (n && x.start < r[n - 1].end) {
            rc = err_fail(err, errsz, AVF_EFORMAT, "%s:%ld: sentence '%s' starts at %g s, "
                          "before the previous one ends (%g s): sort the lines and remove "
                          "overlaps", path, ln, name, x.start, r[n - 1].end);
            break;
        }
        memcpy(x.name, name, strlen(name) + 1); /* <= MOCAP_SENTENCE_NAME_MAX, checked above */
        if (n == cap) {
            size_t c2 = cap ? 2 * cap : 16;
            mocap_sentence_t *g = realloc(r, c2 * sizeof *g);
            if (!g) {
                rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory for the sentences of %s",
                              path);
                break;
            }
            r = g, cap = c2;
        }
        r[n++] = x;
    }
    if (!rc && !n)
        rc = err_fail(err, errsz, AVF_EFORMAT, "%s lists no sentences", path);
    if (rc) {
        free(r);
        return rc;
    }
    *out = r;
    *n_out = n;
    return AVF_OK;
}

int mocap_sentences_load(const char *path, mocap_sentence_t **out, size_t *n, char *err,
                         size_t errsz)
{
    *out = NULL;
    *n = 0;
    FILE *fp = fopen(path, "r");
    if (!fp)
        return err_fail(err, errsz, AVF_EIO, "cannot open %s: %s", path, strerror(errno));
    int rc = mocap_sentences_load_fp(fp, path, out, n, err, errsz);
    fclose(fp);
    return rc;
}
