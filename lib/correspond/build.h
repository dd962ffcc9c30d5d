/* Building the MediaPipe-to-model map from renders (bin/mlcorrespond; schemas/facemodel-mediapipe.md):
 * the geometry that turns detections in rendered views into one surface point per MediaPipe
 * point, and the iBUG-68 assignment. bin/mlcorrespond does the rendering and detecting and calls
 * these; they are here so that the choice of the stored point can be tested on its own.
 *
 * The steps, per MediaPipe point k:
 *   1. corr_lift: in every view where the detector found the face, lift the detection through
 *      the rendered depth onto the posed mesh's face region and carry it to the mean neutral mesh
 *      through the triangle it landed on (or say why not: background, depth edge, grazing, far);
 *   2. corr_choose_point: among the lifts, and the robust median of the lifts near their medoid,
 *      keep the one that reprojects best onto the detections;
 *   3. corr_assign_ibug (once all points are chosen): give each iBUG landmark its own point.
 *
 * lib/ convention: nothing is printed; allocation failures are returned as CORR_ENOMEM. */
#ifndef AVFACE_CORRESPOND_BUILD_H
#define AVFACE_CORRESPOND_BUILD_H

#include <stddef.h>
#include <stdint.h>

#include "correspond/correspond.h"

/* Pinhole intrinsics in lib/render's convention (see corr_project). */
typedef struct {
    float fx, fy, cx, cy;
} corr_camera_t;

/* One rendered view: the pose the mesh was rendered with (p_cam = R p + t). */
typedef struct {
    int identity, expression, found;
    float yaw, pitch;
    float q[4], t[3];
} corr_view_t;

/* One lift of a point in one view: the surface point (model triangle, barycentrics) and its
 * position on the mean neutral mesh. */
typedef struct {
    int view;
    uint32_t tri;
    float bary[3];
    float pos[3];
} corr_lift_t;

/* The face region's triangles with a bounding sphere each, for nearest-surface queries. */
typedef struct {
    uint32_t n, *tri; /* indices into the model's triangle list */
    float *sphere;    /* centre x, y, z and radius per triangle, on the current mesh */
} corr_face_tris_t;

/* The triangles of tri (n_tri) whose three corners are all in_face; spheres are set by
 * corr_face_tris_update. CORR_OK or CORR_ENOMEM. */
int corr_face_tris_init(corr_face_tris_t *ft, const uint32_t *tri, uint32_t n_tri,
                        const uint8_t *in_face);
void corr_face_tris_free(corr_face_tris_t *ft);
/* Recompute the bounding spheres on mesh v (3 floats per vertex). */
void corr_face_tris_update(corr_face_tris_t *ft, const uint32_t *tri, const float *v);
/* Nearest point on the face triangles (mesh v, spheres up to date) to p: model triangle index
 * and barycentrics; returns the distance (cm). */
float corr_face_nearest(const corr_face_tris_t *ft, const uint32_t *tri, const float *v,
                        const float p[3], uint32_t *tri_out, float bary[3]);

/* Why a detection was not lifted (corr_lift's return value; 0 = lifted). */
enum {
    CORR_LIFTED = 0,
    CORR_SKIP_OUTSIDE = 1, /* within 2 px of the image border */
    CORR_SKIP_BACKGROUND,  /* no face depth under it */
    CORR_SKIP_EDGE,        /* a depth edge or background within 2 px: either side may own it */
    CORR_SKIP_FAR,         /* lands more than 1 cm from the face region */
    CORR_SKIP_GRAZING,     /* surface seen at a grazing angle (cos < 0.3): the detector slides
                              such points along the silhouette, so the lift is not the point */
    CORR_SKIP_KINDS
};

/* Lift detection xy of view vw through depth (cm along the optical axis, 0 = background;
 * width x height) onto the posed mesh verts (face spheres up to date on it); depths beyond
 * max_depth_cm are background. On CORR_LIFTED *out gets the triangle, barycentrics and the
 * point on canon (the mean neutral mesh); out->view is left to the caller. */
int corr_lift(const float xy[2], const float *depth, int width, int height, float max_depth_cm,
              const corr_camera_t *cam, const corr_view_t *vw, const corr_face_tris_t *ft,
              const uint32_t *tri, const float *verts, const float *canon, corr_lift_t *out);

/* Pixel distance between surface point s, posed as in view vw on its mesh vv, and the
 * detection xy; *w (if not NULL) gets the point's distance along the optical axis. */
float corr_reproj_error(const corr_lift_t *s, const corr_view_t *vw, const float *vv,
                        const uint32_t *tri, const corr_camera_t *cam, const float xy[2],
                        float *w);

/* The q-quantile of n values (sorts x in place); NAN when n is 0. */
float corr_quantile(float *x, size_t n, double q);

/* Step 2 for one point: lifts s[0..n-1] (n >= 1). Candidates are every lift and the
 * component-wise median of the lifts near their medoid (the lift nearest all others, which sits
 * in the largest cluster when views disagree; "near" = 3 x the median distance to it, at least
 * 0.3 cm) snapped to the face (ft's spheres up to date on canon). The winner reprojects best onto
 * the detections of the views that lifted the point: the sum of squared errors, each view's
 * capped at 4 px. view_verts holds each view's posed mesh (n_vertices x 3 floats per view),
 * det_xy each view's detection of this point (2 floats per view, indexed by view). *best gets
 * the winner (view = -1 for the median). CORR_OK, CORR_EARG (n < 1) or CORR_ENOMEM. */
int corr_choose_point(const corr_lift_t *s, int n, const corr_view_t *views,
                      const float *view_verts, uint32_t n_vertices, const uint32_t *tri,
                      const corr_camera_t *cam, const float *det_xy, size_t det_stride,
                      const corr_face_tris_t *ft, const float *canon, corr_lift_t *best);

/* The stored entry for a chosen lift best among the point's lifts s[0..n-1]: triangle and
 * barycentrics, the face vertex (in_face, n_vertices) nearest the surface point on canon, the
 * spread (median distance of the lifts from it) and the number of views. err_px is left to the
 * caller (it needs the renders). */
void corr_point_fill(corr_point_t *cp, const corr_lift_t *best, const corr_lift_t *s, int n,
                     const float *canon, const uint8_t *in_face, uint32_t n_vertices,
                     const uint32_t *tri);

/* Step 3: for each of the CORR_N_IBUG landmark vertices lm, its own MediaPipe point, nearest
 * first (greedy over all pairs). The distance of a pair is summed over two meshes — mapped[] /
 * lm on neutral (the mapped points and the mesh) and mapped_open[] / lm on open (the same with
 * the jaw open) — which tells the upper inner lip from the lower one (they touch when the mouth
 * is closed). Fills map->ibug and map->ibug_dist_cm (on neutral). CORR_OK, CORR_ENOMEM, or
 * CORR_EARG when the distances are not finite (NaN in a mesh). */
int corr_assign_ibug(corr_map_t *map, const uint32_t *lm, const float *mapped,
                     const float *neutral, const float *mapped_open, const float *open);

#endif
