/* Wavefront OBJ meshes: a reader for .obj and .obj.gz alike (zlib's gzopen reads both) and a
 * writer. Only what the face model needs: `v` positions, `vt` texture coordinates and `f`
 * polygons with `v`, `v/vt`, `v/vt/vn` or `v//vn` corners (1-based or negative relative
 * indices); other statements (vn, g, o, s, usemtl, mtllib, l, p, comments) are skipped.
 *
 * lib/ convention: functions return MESH_OK (0) or a negative MESH_E* code and write a one-line
 * message naming the file and line into the caller's err buffer; nothing is printed. */
#ifndef AVFACE_MESH_H
#define AVFACE_MESH_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define MESH_OK AVF_OK
#define MESH_EIO AVF_EIO         /* cannot open / read / write the file */
#define MESH_EFORMAT AVF_EFORMAT /* malformed statement or an index out of range */
#define MESH_ENOMEM AVF_ENOMEM

#define MESH_NO_UV UINT32_MAX /* corner without a texture coordinate */
#define MESH_MAX_ELEMS (1u << 26) /* cap on v / vt / corners: bounds memory on garbage input */

/* A polygon mesh as read. Polygon p has corners f_start[p] .. f_start[p+1]-1; corner c uses
 * vertex c_v[c] and texture coordinate c_vt[c] (MESH_NO_UV when absent), 0-based, validated. */
typedef struct {
    uint32_t n_v;
    float *v; /* 3 per vertex */
    uint32_t n_vt;
    float *vt; /* 2 per texture coordinate */
    uint32_t n_f;
    uint32_t *f_start; /* n_f + 1 entries */
    uint32_t n_corners;
    uint32_t *c_v;
    uint32_t *c_vt;
} mesh_t;

/* Reader flags. */
enum { MESH_POSITIONS_ONLY = 1 }; /* keep `v` only (shape files of a shared topology): faster */

/* Read path (.obj or gzip-compressed .obj.gz, detected by content) into *out, which the caller
 * releases with mesh_free. Every face index is checked against the final v / vt counts; faces
 * with fewer than 3 corners, non-numeric or non-finite coordinates, and lines over 64 KiB are
 * errors. On failure *out is empty (nothing to free) and err says file:line: what. */
int mesh_read_obj(const char *path, unsigned flags, mesh_t *out, char *err, size_t errsz);

/* Release what mesh_read_obj allocated; *m is zeroed. Safe on a zeroed mesh. */
void mesh_free(mesh_t *m);

/* Fan-triangulate every polygon (quad 0 1 2 3 -> 0 1 2, 0 2 3). Allocates *tri_v and, when
 * every corner has a UV, *tri_vt (else *tri_vt = NULL), 3 entries per triangle, owned by the
 * caller (free()). Returns MESH_OK or MESH_ENOMEM / MESH_EFORMAT (too many triangles). */
int mesh_triangulate(const mesh_t *m, uint32_t **tri_v, uint32_t **tri_vt, uint32_t *n_tri,
                     char *err, size_t errsz);

/* Write a triangle mesh as OBJ to path (gzip-compressed when path ends in ".gz"; "-" is
 * stdout). vt / tri_vt may be NULL (then faces are `f a b c`). comment, if not NULL, is written
 * as leading '#' lines. Indices are 0-based in the arrays, 1-based in the file. */
int mesh_write_obj(const char *path, const float *v, uint32_t n_v, const float *vt,
                   uint32_t n_vt, const uint32_t *tri_v, const uint32_t *tri_vt, uint32_t n_tri,
                   const char *comment, char *err, size_t errsz);

#endif
