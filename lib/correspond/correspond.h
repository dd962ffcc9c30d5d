/* The correspondence between MediaPipe's 468 face-mesh points (lib/facedet) and the face model's
 * surface (lib/model), computed once by bin/mlcorrespond (render the model, run the detector,
 * lift each point through the rendered depth) and stored next to the model as a small text file,
 * schemas/facemodel-mediapipe.md. Each point maps to a model triangle with barycentric
 * coordinates (the surface point) and to the model vertex nearest that point (for consumers
 * that want vertices only). The file also names, for each of the model's 68 iBUG landmark
 * vertices, the MediaPipe point that best stands in for it, so iBUG-68 can be produced from
 * MediaPipe output.
 *
 * The map depends on the model's topology only (vertex indices, triangles), so the header
 * records the model's vertex and triangle counts and a CRC-32 of its triangle list;
 * corr_check_model refuses a map built for another mesh.
 *
 * lib/ convention: functions return CORR_OK (0) or a negative CORR_E* code with a one-line
 * reason in err (errsz bytes; err may be NULL when errsz is 0); nothing is printed. */
#ifndef AVFACE_CORRESPOND_H
#define AVFACE_CORRESPOND_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define CORR_OK AVF_OK
#define CORR_EIO AVF_EIO         /* cannot open / read / write the file */
#define CORR_EFORMAT AVF_EFORMAT /* not a map file, truncated, CRC mismatch, bad value */
#define CORR_EMODEL AVF_EMODEL   /* the map was built for a model with another topology */
#define CORR_EARG AVF_EARG
#define CORR_ENOMEM AVF_ENOMEM

#define CORR_MAGIC "AVFMPMAP"
#define CORR_VERSION 1
#define CORR_N_POINTS 468 /* MediaPipe face mesh points (FACEDET_N_MESH) */
#define CORR_N_IBUG 68    /* iBUG / Multi-PIE landmarks (ml_landmarks) */
#define CORR_MAX_FILE (1u << 20) /* bytes; a map is ~40 kB */

typedef struct {
    uint32_t triangle; /* model triangle index */
    float bary[3];     /* barycentric coordinates on its corners (sum 1, each >= 0) */
    uint32_t vertex;   /* model vertex nearest the surface point */
    float spread_cm;   /* median distance of the per-view lifts from the stored point,
                          on the mean neutral mesh (how consistently the detector puts it) */
    float err_px;      /* 90th percentile of its reprojection error against the detector over
                          the building renders where it is visible (640x480): large for points
                          the detector slides along the silhouette (the face oval) */
    uint32_t views;    /* renders that contributed */
} corr_point_t;

typedef struct {
    uint32_t model_vertices, model_triangles;
    uint32_t topology_crc;            /* CRC-32 of the triangle list, uint32 little-endian */
    corr_point_t point[CORR_N_POINTS];
    uint32_t ibug[CORR_N_IBUG];       /* MediaPipe point index for iBUG landmark i */
    float ibug_dist_cm[CORR_N_IBUG];  /* its distance from landmark vertex i, mean neutral mesh */
} corr_map_t;

/* CRC-32 (zlib's) of n_tri triangles of 3 vertex indices, each as 4 little-endian bytes: the
 * topology fingerprint stored in the header. */
uint32_t corr_topology_crc(const uint32_t *tri, uint32_t n_tri);

/* Parse a map file held in buf (len bytes, need not be NUL-terminated; the caller keeps it):
 * magic and version, header counts, every line in order, the final CRC line over all bytes
 * before it. Indices are checked against the header's model counts, barycentrics for range,
 * point and landmark counts for exactness. *out (caller-owned) is written only on success.
 * CORR_OK, CORR_EFORMAT, CORR_ENOMEM or CORR_EARG (NULL buf or out). */
int corr_parse(const void *buf, size_t len, corr_map_t *out, char *err, size_t errsz);

/* corr_parse on the file at path (at most CORR_MAX_FILE bytes); err names the file. CORR_OK,
 * CORR_EIO (cannot open or read), CORR_EFORMAT, CORR_ENOMEM or CORR_EARG. */
int corr_load(const char *path, corr_map_t *out, char *err, size_t errsz);

/* Write map to path in the format corr_parse reads (comment lines included), replacing the
 * file. The map's values are checked first, and the text is parsed back before anything is
 * written, so a written map always loads. CORR_OK, CORR_EFORMAT (a value out of range: nothing
 * written), CORR_EIO, CORR_ENOMEM or CORR_EARG. */
int corr_write(const corr_map_t *map, const char *path, char *err, size_t errsz);

/* Check that map was built for a model with this topology (vertex count, triangle count, and
 * the triangle list's CRC). CORR_OK or CORR_EMODEL naming what differs. */
int corr_check_model(const corr_map_t *map, uint32_t n_vertices, const uint32_t *tri,
                     uint32_t n_tri, char *err, size_t errsz);

/* The 468 mapped surface points on a mesh of this topology: out[3 i..3 i+2] = the barycentric
 * combination of point i's triangle corners in verts (3 floats per vertex, e.g. from ml_eval
 * for any identity and expression). tri is the model's triangle list; out is caller-owned,
 * 3 * CORR_N_POINTS floats. The caller has checked the map with corr_check_model (indices are
 * not re-checked here). */
void corr_eval(const corr_map_t *map, const float *verts, const uint32_t *tri, float *out);

/* Closest point to p on triangle (a, b, c): its barycentric coordinates into bary and the
 * squared distance as the return value. Works for degenerate triangles too. */
float corr_closest_on_triangle(const float p[3], const float a[3], const float b[3],
                               const float c[3], float bary[3]);

/* ---- views (bin/mlcorrespond, tests): a head pose about a pivot, and pinhole projection ---- */

/* Rotation q (w, x, y, z) = roll about z after pitch about x after yaw about y (degrees), and
 * translation t so that the model point pivot lands at (0, 0, -distance_cm) in the camera
 * (p_cam = R p + t, the render/FIT convention). */
void corr_head_pose(const float pivot[3], float yaw_deg, float pitch_deg, float roll_deg,
                    float distance_cm, float q[4], float t[3]);

/* Project model point p under pose (q, t) with pinhole intrinsics fx, fy, cx, cy (lib/render's
 * convention: u = cx + fx x / w, v = cy - fy y / w, w = -z). Returns w (cm, > 0 in front of the
 * camera); uv gets the pixel position. */
float corr_project(const float q[4], const float t[3], float fx, float fy, float cx, float cy,
                   const float p[3], float uv[2]);

#endif
