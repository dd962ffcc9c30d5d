/* Deterministic software rasteriser: a pinhole RGB-D camera looking at triangle meshes.
 *
 * Conventions (schemas/README.md): camera coordinates in cm, +x right, +y up, +z towards the
 * viewer, the camera looking down -z; image pixels with the origin at the top-left corner of the
 * top-left pixel, +y down. A camera point (x, y, z) with distance w = -z projects to
 *     u = cx + fx x / w,    v = cy - fy y / w,
 * and pixel (i, j) is sampled at its centre (i + 0.5, j + 0.5). Coverage uses 8-bit sub-pixel
 * fixed point with the top-left fill rule, so triangles sharing an edge cover every pixel
 * exactly once and the result is bit-exact from run to run (one thread, no fast-math).
 * Depth w is interpolated as 1/w (exact for planes) and normals and vertex colours
 * perspective-correctly; shading is Lambert + ambient under one directional light, per pixel
 * (optionally with a Blinn-Phong highlight, render_set_specular),
 * in linear light, written as 8-bit sRGB. Depth images are Kinect-like: distance along the
 * optical axis in mm, rounded, 0 = no reading.
 *
 * Triangles are counter-clockwise seen from their front (OBJ convention); back faces are culled
 * unless the mesh is two-sided. Geometry nearer than camera.near_cm is clipped. Triangles with
 * a vertex projecting more than 2^20 px from the image are dropped (guard band).
 *
 * lib/ convention: nothing is printed; failures return a negative RENDER_E* code with a
 * message in the caller's buffer where one is taken. */
#ifndef AVFACE_RENDER_H
#define AVFACE_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

#define RENDER_OK AVF_OK
#define RENDER_EARG AVF_EARG
#define RENDER_ENOMEM AVF_ENOMEM

/* Material ids: a triangle's id picks its albedo (render_set_material overrides one). */
enum {
    RENDER_MAT_SKIN = 0,
    RENDER_MAT_LIPS,
    RENDER_MAT_TEETH,
    RENDER_MAT_TONGUE,     /* tongue and gums */
    RENDER_MAT_EYE_WHITE,
    RENDER_MAT_IRIS,       /* iris and pupil */
    RENDER_MAT_BROW,       /* brows and hair */
    RENDER_MAT_MOUTH,      /* mouth interior: dark */
    RENDER_MAT_HAND,       /* occluders: a hand */
    RENDER_MAT_OBJECT,     /* occluders: a held object (box) */
    RENDER_MAT_WALL,
    RENDER_N_MATERIALS
};

typedef struct {
    int width, height;        /* pixels, 1..16384 */
    float fx, fy, cx, cy;     /* pinhole intrinsics, pixels */
    float near_cm;            /* clip distance; <= 0 means 1 cm */
    uint16_t depth_min_mm;    /* depth readings below this become 0 (0: no limit) */
    uint16_t depth_max_mm;    /* and above this (0: no limit) */
} render_camera_t;

/* A Kinect v1 like camera at width x height: fx = fy = 525 * width / 640, principal point at the
 * image centre, near 1 cm, depth readings 400..8000 mm. */
render_camera_t render_camera_kinect(int width, int height);

typedef struct {
    float direction[3]; /* towards the light, camera coordinates (normalised internally) */
    float ambient;      /* ambient factor, e.g. 0.35 */
    float diffuse;      /* Lambert factor, e.g. 0.7 */
    float color[3];     /* light colour multiplier (1, 1, 1 = white) */
} render_light_t;

/* The default light: from upper front-right, (0.3, 0.4, 1), ambient 0.35, diffuse 0.7, white. */
render_light_t render_light_default(void);

typedef struct {
    float wall_depth_cm;  /* > 0: a wall facing the camera at this distance, with depth
                           * readings; <= 0: a plain colour and no depth */
    float color[3];       /* wall or background colour, sRGB 0..1 */
    float texture;        /* amplitude 0..1 of a smooth value-noise pattern on the wall (0 off) */
    float texture_cell_cm;/* noise feature size on the wall; <= 0 means 6 cm */
    uint32_t seed;        /* pattern seed */
} render_background_t;

/* A wall at 150 cm, light warm grey, texture 0.08, seed 1. */
render_background_t render_background_default(void);

/* A triangle mesh borrowed for one draw call (nothing is kept). Vertices are in cm in the
 * mesh's model coordinates; a pose maps them to camera coordinates. */
typedef struct {
    int n_vertices;
    const float *vertices;        /* 3 per vertex */
    int n_triangles;
    const int32_t *triangles;     /* 3 vertex indices per triangle, CCW from the front */
    const float *normals;         /* optional: 3 per vertex (model coordinates); NULL:
                                   * area-weighted averages of the faces around each vertex */
    const uint8_t *tri_material;  /* optional: a material id per triangle */
    const uint8_t *vertex_material; /* optional: per vertex; a triangle takes the id two or
                                   * three of its vertices share, else its first vertex's */
    const float *vertex_rgb;      /* optional: sRGB 0..1 per vertex, replacing the albedo */
    int material;                 /* id when neither material array is given */
    int two_sided;                /* 1: draw back faces too (lit from the visible side) */
} render_mesh_t;

/* Rigid pose: p_cam = R(q) p_model + t, q = (w, x, y, z) unit quaternion (normalised
 * internally), t in cm. */
typedef struct {
    float rotation[4];
    float translation[3];
} render_pose_t;

typedef struct render render_t;

/* A renderer for camera cam (copied). Returns NULL on bad intrinsics or size (message in err)
 * or when out of memory. The image starts cleared to black with no depth. */
render_t *render_create(const render_camera_t *cam, char *err, size_t errsz);
void render_destroy(render_t *r);
const render_camera_t *render_camera(const render_t *r);

/* Replace the light (default render_light_default()). */
void render_set_light(render_t *r, const render_light_t *light);
/* A Blinn-Phong highlight added to every surface drawn after this call: strength (0..1, of the
 * diffuse factor) times (n.h)^shininess, h the half vector of the light and a viewer along +z
 * (the camera's axis; exact enough for a face filling part of the view). strength 0, the
 * default, is Lambert shading exactly as before. RENDER_EARG (nothing changed) outside
 * strength 0..1 or shininess 1..1000. */
int render_set_specular(render_t *r, float strength, float shininess);
/* Override material id's albedo (sRGB 0..1). RENDER_OK or RENDER_EARG for a bad id. */
int render_set_material(render_t *r, int id, const float rgb[3]);
/* Default albedo of a material id as sRGB 0..1 into rgb; RENDER_EARG for a bad id. */
int render_material_default(int id, float rgb[3]);

/* Start a frame: fill colour and depth from bg (NULL: black, no depth). */
void render_clear(render_t *r, const render_background_t *bg);

/* Draw mesh m under pose (NULL: model coordinates are camera coordinates). Returns RENDER_OK,
 * or RENDER_EARG (vertex index out of range, NULL arrays, bad material id) with the reason in
 * err and nothing drawn, or RENDER_ENOMEM. */
int render_draw_mesh(render_t *r, const render_mesh_t *m, const render_pose_t *pose, char *err,
                     size_t errsz);

/* Occluders, in camera coordinates unless a pose is given. A box of half-extents half[3] (cm)
 * centred at the pose's translation, axes rotated by its rotation. */
int render_draw_box(render_t *r, const render_pose_t *pose, const float half[3], int material);
/* A hand-like shape of about adult size times scale (1 = palm 8.5 cm wide, middle finger 8 cm):
 * a rounded palm with four fingers along +y and a thumb towards -x, palm facing +z, in the
 * pose's frame (origin at the palm centre). */
int render_draw_hand(render_t *r, const render_pose_t *pose, float scale, int material);

/* The colour image: width*height RGB triples, rows top to bottom, owned by r (valid until the
 * next draw or clear). */
const uint8_t *render_rgb(const render_t *r);
/* Depth as Kinect-like millimetres into out (width*height, caller-owned): round(10 w), 0 where
 * nothing was drawn or outside the camera's depth limits, 65535 at most. */
void render_depth_mm(const render_t *r, uint16_t *out);
/* Depth in cm (distance along the optical axis) into out (width*height); 0 where empty. */
void render_depth_cm(const render_t *r, float *out);

#endif
