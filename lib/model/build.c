/* Building the face model from meshes (mlbuild): the ICT FaceKit layout (additive model) and
 * the FaceWarehouse layout (Tucker/HOSVD core of Cao et al. 2014). See model.h for the
 * contracts and schemas/facemodel.md for what ends up in the file. A mesh read error passes up as
 * it is: mesh and model share the codes of util/err.h. */
#include <dirent.h>
#include <errno.h>
#include <lapacke.h>
#include <cblas.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "internal.h"
#include "json.h"
#include "mesh/mesh.h"

/* Expression deltas smaller than this (cm, max over x/y/z) are dropped from the sparse
 * expression basis: 100x below the 1e-3 cm reproduction tolerance, and the ICT shape files
 * repeat the neutral coordinates exactly where an expression does not act. */
#define SPARSE_EPS_CM 1e-5f

/* ICT FaceKit region table (its README), source vertex ranges. Lacrimal fluid, eye blend,
 * eye occlusion and eyelashes are thin helper shells that neither tracking nor our renderer
 * needs: dropped. */
static const ml_region_def_t ict_regions[] = {
    {"face", 0, 9408, 1},
    {"face_narrow", 0, 6705, 1},
    {"head_neck", 9409, 11247, 1},
    {"mouth_socket", 11248, 13293, 1},
    {"eye_socket_L", 13294, 13677, 1},
    {"eye_socket_R", 13678, 14061, 1},
    {"gums_tongue", 14062, 17038, 1},
    {"teeth", 17039, 21450, 1},
    {"eyeball_L", 21451, 23020, 1},
    {"eyeball_R", 23021, 24590, 1},
    {"eye_extras", 24591, 26718, 0},
};
/* ICT's substitute jawline vertices for landmarks 0-7 (right) and 9-16 (left). */
static const uint32_t ict_contour_right[] = {1278, 1272, 12, 1834, 243, 781, 2199, 1447};
static const uint32_t ict_contour_left[] = {3661, 4390, 3022, 2484, 4036, 2253, 3490, 3496};

void ml_build_opts_default(ml_build_opts_t *o)
{
    memset(o, 0, sizeof *o);
    o->id_modes = 50;
    o->scale = 1.0f;
    o->regions = ict_regions;
    o->n_regions = sizeof ict_regions / sizeof ict_regions[0];
    o->contour_right = ict_contour_right;
    o->n_contour_right = 8;
    o->contour_left = ict_contour_left;
    o->n_contour_left = 8;
}

static void progress(const ml_build_opts_t *o, const char *stage, unsigned done, unsigned total)
{
    if (o->progress)
        o->progress(o->progress_ctx, stage, done, total);
}

static char *join(const char *dir, const char *name, const char *ext)
{
    size_t n = strlen(dir) + strlen(name) + strlen(ext) + 2;
    char *p = malloc(n);
    if (p)
        snprintf(p, n, "%s/%s%s", dir, name, ext);
    return p;
}

static int is_file(const char *p)
{
    struct stat st;
    return !stat(p, &st) && S_ISREG(st.st_mode);
}

static int is_dir(const char *p)
{
    struct stat st;
    return !stat(p, &st) && S_ISDIR(st.st_mode);
}

/* dir/stem.obj.gz or dir/stem.obj (malloc'd), or NULL when neither exists. */
static char *find_mesh(const char *dir, const char *stem)
{
    static const char *exts[] = {".obj.gz", ".obj"};
    for (int i = 0; i < 2; i++) {
        char *p = join(dir, stem, exts[i]);
        if (p && is_file(p))
            return p;
        free(p);
    }
    return NULL;
}

static int read_text(const char *path, char **text, size_t *len, char *err, size_t errsz)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s': %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    for (;;) {
        if (!buf) {
            fclose(f);
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory reading '%s'", path);
        }
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap)
            break;
        if (cap >= (64u << 20)) {
            free(buf);
            fclose(f);
            return err_fail(err, errsz, AVF_EFORMAT, "'%s' is larger than 64 MiB", path);
        }
        cap *= 2;
        char *nb = realloc(buf, cap);
        if (!nb)
            free(buf);
        buf = nb;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        free(buf);
        return err_fail(err, errsz, AVF_EIO, "cannot read '%s'", path);
    }
    *text = buf;
    *len = n;
    return AVF_OK;
}

static char *xstrdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *p = malloc(n);
    if (p)
        memcpy(p, s, n);
    return p;
}

/* ---- mouth vertices (Sec. 3) and mouth region (Sec. 5.4) --------------------------------- */

static uint32_t nearest(const float *pos, uint32_t V, const uint8_t *cand, const float *q)
{
    uint32_t best = 0;
    float bd = INFINITY;
    for (uint32_t v = 0; v < V; v++) {
        if (cand && !cand[v])
            continue;
        float dx = pos[3 * v] - q[0], dy = pos[3 * v + 1] - q[1], dz = pos[3 * v + 2] - q[2];
        float d = dx * dx + dy * dy + dz * dz;
        if (d < bd) {
            bd = d;
            best = v;
        }
    }
    return best;
}

static void push_unique(uint32_t *set, uint32_t *n, uint32_t v)
{
    for (uint32_t i = 0; i < *n; i++)
        if (set[i] == v)
            return;
    set[(*n)++] = v;
}

/* The lip performance vertices, chosen on the neutral mesh from the 68 landmarks (iBUG order:
 * 48-59 outer lip loop, 60-67 inner lip loop): the 20 lip landmark vertices; the face vertex
 * nearest the midpoint of each pair of neighbours on both loops (12 + 8); and a ring of 12 face
 * vertices nearest the outer landmarks pushed out 40% from the outer loop's centroid, which
 * samples the skin around the lips (philtrum, lip corners, chin fold). Up to 52 vertices, in
 * that order, duplicates dropped. face marks the candidate vertices (NULL = all). */
static uint32_t choose_mouth(const float *pos, uint32_t V, const uint8_t *face,
                             const uint32_t *lmk, uint32_t *out)
{
    uint32_t n = 0;
    float c[3] = {0, 0, 0};
    for (int i = 48; i < 60; i++)
        for (int k = 0; k < 3; k++)
            c[k] += pos[3 * lmk[i] + k] / 12.0f;
    for (int i = 48; i < 68; i++)
        push_unique(out, &n, lmk[i]);
    for (int loop = 0; loop < 2; loop++) {
        int first = loop ? 60 : 48, count = loop ? 8 : 12;
        for (int i = 0; i < count; i++) {
            const float *a = pos + 3 * lmk[first + i];
            const float *b = pos + 3 * lmk[first + (i + 1) % count];
            float q[3] = {(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2};
            push_unique(out, &n, nearest(pos, V, face, q));
        }
    }
    for (int i = 48; i < 60; i++) {
        const float *a = pos + 3 * lmk[i];
        float q[3];
        for (int k = 0; k < 3; k++)
            q[k] = c[k] + 1.4f * (a[k] - c[k]);
        push_unique(out, &n, nearest(pos, V, face, q));
    }
    return n;
}

/* The mouth region (diagonal matrix M of Sec. 5.4): face vertices inside an ellipse around the
 * lips on the front of the face: centred on the outer lip loop, half-width 0.8 x the mouth
 * width (corner to corner, landmarks 48-54), reaching up 85% of the way to the nose base
 * (landmark 33) and down to the chin (landmark 8), in front of the lip centroid's depth minus
 * 3 cm; plus every vertex of the inner-mouth regions (inner, may be NULL). */
static void mouth_region(const float *pos, uint32_t V, const uint8_t *face, const uint8_t *inner,
                         const uint32_t *lmk, uint8_t *in_mouth)
{
    float c[3] = {0, 0, 0};
    for (int i = 48; i < 60; i++)
        for (int k = 0; k < 3; k++)
            c[k] += pos[3 * lmk[i] + k] / 12.0f;
    float width = fabsf(pos[3 * lmk[54]] - pos[3 * lmk[48]]);
    float ax = 0.8f * width;
    float ay_up = 0.85f * (pos[3 * lmk[33] + 1] - c[1]);
    float ay_down = c[1] - pos[3 * lmk[8] + 1];
    if (ax <= 0 || ay_up <= 0 || ay_down <= 0) { /* degenerate landmarks: nothing geometric */
        for (uint32_t v = 0; v < V; v++)
            in_mouth[v] = inner && inner[v];
        return;
    }
    for (uint32_t v = 0; v < V; v++) {
        float dx = (pos[3 * v] - c[0]) / ax;
        float dyr = pos[3 * v + 1] - c[1];
        float dy = dyr / (dyr > 0 ? ay_up : ay_down);
        int geo = (!face || face[v]) && dx * dx + dy * dy <= 1.0f && pos[3 * v + 2] > c[2] - 3.0f;
        in_mouth[v] = (uint8_t)(geo || (inner && inner[v]));
    }
}

/* ---- shared topology step ---------------------------------------------------------------- */

/* Triangulate mesh, keep triangles whose vertices are all kept (new index remap[v] != -1),
 * keep only the UVs they use; fills spec triangles / tri_uv / uvs. */
static int topology(const mesh_t *mesh, const int32_t *remap, ml_spec_t *s, char *err,
                    size_t errsz)
{
    uint32_t *tv = NULL, *tt = NULL, nt = 0;
    if (mesh_triangulate(mesh, &tv, &tt, &nt, err, errsz))
        return AVF_ENOMEM;
    int32_t *uvmap = NULL;
    if (tt) {
        uvmap = malloc((mesh->n_vt + 1) * sizeof *uvmap);
        if (!uvmap) {
            free(tv);
            free(tt);
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        }
        for (uint32_t i = 0; i < mesh->n_vt; i++)
            uvmap[i] = -1;
    }
    uint32_t kept = 0, nuv = 0;
    for (uint32_t t = 0; t < nt; t++) {
        uint32_t *a = tv + 3 * t;
        if (remap[a[0]] < 0 || remap[a[1]] < 0 || remap[a[2]] < 0)
            continue;
        for (int k = 0; k < 3; k++) {
            tv[3 * kept + k] = (uint32_t)remap[a[k]];
            if (tt) {
                uint32_t u = tt[3 * t + k];
                if (uvmap[u] < 0)
                    uvmap[u] = (int32_t)nuv++;
                tt[3 * kept + k] = (uint32_t)uvmap[u];
            }
        }
        kept++;
    }
    s->n_triangles = kept;
    s->triangles = tv;
    if (tt && kept) {
        s->n_uvs = nuv;
        s->tri_uv = tt;
        s->uvs = malloc((2 * (size_t)nuv + 1) * sizeof *s->uvs);
        if (!s->uvs) {
            free(uvmap);
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        }
        for (uint32_t i = 0; i < mesh->n_vt; i++)
            if (uvmap[i] >= 0) {
                s->uvs[2 * uvmap[i]] = mesh->vt[2 * i];
                s->uvs[2 * uvmap[i] + 1] = mesh->vt[2 * i + 1];
            }
    } else {
        free(tt);
    }
    free(uvmap);
    return AVF_OK;
}

/* Landmark-derived sets: mouth vertices and the mouth region bit (region index r_mouth). */
static int lip_sets(ml_spec_t *s, const float *pos, int r_face, const int *r_inner, int n_inner,
                    uint32_t r_mouth, char *err, size_t errsz)
{
    uint32_t V = s->n_vertices;
    uint8_t *face = malloc(V), *inner = malloc(V), *mouth = malloc(V);
    s->mouth = malloc(64 * sizeof *s->mouth);
    if (!face || !inner || !mouth || !s->mouth) {
        free(face);
        free(inner);
        free(mouth);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    for (uint32_t v = 0; v < V; v++) {
        face[v] = r_face < 0 || ((s->region_mask[v] >> r_face) & 1u);
        inner[v] = 0;
        for (int i = 0; i < n_inner; i++)
            if (r_inner[i] >= 0 && ((s->region_mask[v] >> r_inner[i]) & 1u))
                inner[v] = 1;
    }
    s->n_mouth = choose_mouth(pos, V, face, s->landmarks, s->mouth);
    mouth_region(pos, V, face, inner, s->landmarks, mouth);
    for (uint32_t v = 0; v < V; v++)
        if (mouth[v])
            s->region_mask[v] |= 1u << r_mouth;
    free(face);
    free(inner);
    free(mouth);
    return AVF_OK;
}

/* ---- ICT --------------------------------------------------------------------------------- */

/* What the ICT stages share: vertex_indices.json's lists, the neutral mesh, and which source
 * vertex is kept as which model vertex. */
typedef struct {
    const char *dir;
    const ml_build_opts_t *o;
    char **names;
    size_t n_names;
    int64_t *lmk, *rigid;
    size_t n_lmk, n_rigid;
    mesh_t neutral;
    uint32_t NS, V; /* source and kept vertices */
    int32_t *remap; /* source vertex -> kept index, -1 = dropped */
} ict_t;

static void ict_free(ict_t *c)
{
    mljson_free_strings(c->names, c->n_names);
    free(c->lmk);
    free(c->rigid);
    mesh_free(&c->neutral);
    free(c->remap);
}

/* vertex_indices.json (expression names, 68 landmark and the rigid vertices) and the neutral
 * mesh. */
static int ict_read_inputs(ict_t *c, char *err, size_t errsz)
{
    char *json = NULL, why[512];
    size_t json_len = 0;
    int found, rc;
    char *path = join(c->dir, "vertex_indices", ".json");
    if (!path)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    if ((rc = read_text(path, &json, &json_len, err, errsz)))
        goto done;
    if ((rc = mljson_string_array(json, json_len, "expressions", &found, &c->names, &c->n_names,
                                  why, sizeof why))) {
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s': %s", path, why);
        goto done;
    }
    if (!found || c->n_names == 0) {
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s' has no \"expressions\" list", path);
        goto done;
    }
    rc = mljson_int_array(json, json_len, "idx_to_landmark_verts", &found, &c->lmk, &c->n_lmk,
                          why, sizeof why);
    if (rc || !found) {
        if (!rc)
            snprintf(why, sizeof why, "no \"idx_to_landmark_verts\" list");
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s': %s", path, why);
        goto done;
    }
    if (c->n_lmk != 68) {
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s': %zu landmark vertices, want 68", path,
                      c->n_lmk);
        goto done;
    }
    if ((rc = mljson_int_array(json, json_len, "idx_to_rigid_verts", &found, &c->rigid,
                               &c->n_rigid, why, sizeof why))) {
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s': %s", path, why);
        goto done;
    }
    free(path);
    path = find_mesh(c->dir, "generic_neutral_mesh");
    if (!path) {
        rc = err_fail(err, errsz, AVF_EIO, "no generic_neutral_mesh.obj[.gz] in '%s'", c->dir);
        goto done;
    }
    progress(c->o, "neutral", 0, 1);
    if ((rc = mesh_read_obj(path, 0, &c->neutral, err, errsz)))
        goto done;
    c->NS = c->neutral.n_v;
    /* The region table must cover the whole mesh: another topology has other regions. */
    uint32_t max_last = 0;
    for (unsigned r = 0; r < c->o->n_regions; r++)
        if (c->o->regions[r].last > max_last)
            max_last = c->o->regions[r].last;
    if (c->o->n_regions == 0 || max_last + 1 != c->NS)
        rc = err_fail(err, errsz, AVF_EFORMAT,
                      "'%s' has %u vertices but the region table covers %u: not the ICT FaceKit "
                      "topology", path, c->NS, c->o->n_regions ? max_last + 1 : 0);
done:
    free(json);
    free(path);
    return rc;
}

/* Regions and cropping: a vertex is kept when a kept region holds it; the kept regions and
 * the mouth region (filled by lip_sets) are the model's regions. */
static int ict_crop(ict_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    const ml_build_opts_t *o = c->o;
    const uint32_t NS = c->NS;
    unsigned n_keep_regions = 0;
    for (unsigned r = 0; r < o->n_regions; r++)
        n_keep_regions += o->regions[r].keep != 0;
    if (n_keep_regions + 1 > 32)
        return err_fail(err, errsz, AVF_EARG, "more than 31 kept regions");
    if (!(c->remap = malloc(NS * sizeof *c->remap)))
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    uint32_t V = 0;
    for (uint32_t v = 0; v < NS; v++) {
        int keep = 0;
        for (unsigned r = 0; r < o->n_regions; r++)
            if (o->regions[r].keep && v >= o->regions[r].first && v <= o->regions[r].last)
                keep = 1;
        c->remap[v] = keep ? (int32_t)V++ : -1;
    }
    c->V = V;
    s->kind = ML_KIND_ADDITIVE;
    s->n_vertices = V;
    s->n_source = NS;
    memcpy(s->units, "cm", 3);
    s->n_regions = n_keep_regions + 1;
    s->region_names = calloc(s->n_regions, sizeof *s->region_names);
    s->region_mask = calloc(V + 1, sizeof *s->region_mask);
    s->source_index = malloc((V + 1) * sizeof *s->source_index);
    s->neutral = malloc((3 * (size_t)V + 1) * sizeof *s->neutral);
    if (!s->region_names || !s->region_mask || !s->source_index || !s->neutral)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    unsigned k = 0;
    for (unsigned r = 0; r < o->n_regions; r++) {
        if (!o->regions[r].keep)
            continue;
        if (!(s->region_names[k] = xstrdup(o->regions[r].name)))
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        for (uint32_t v = o->regions[r].first; v <= o->regions[r].last && v < NS; v++)
            if (c->remap[v] >= 0)
                s->region_mask[c->remap[v]] |= 1u << k;
        k++;
    }
    if (!(s->region_names[k] = xstrdup(ML_REGION_MOUTH)))
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    for (uint32_t v = 0; v < NS; v++)
        if (c->remap[v] >= 0) {
            uint32_t nv = (uint32_t)c->remap[v];
            s->source_index[nv] = v;
            for (int d = 0; d < 3; d++)
                s->neutral[3 * nv + d] = o->scale * c->neutral.v[3 * v + d];
        }
    return AVF_OK;
}

/* The mesh at path (the directory's `stem` mesh, NULL when find_mesh found none: `missing`
 * says so) minus the neutral mesh, scaled, for the kept vertices: kept vertex v's delta goes
 * to out[v * vstride + k * kstride] (k = x, y, z). Frees path. */
static int ict_delta(const ict_t *c, char *path, const char *missing, float *out, size_t vstride,
                     size_t kstride, char *err, size_t errsz)
{
    if (!path)
        return err_fail(err, errsz, AVF_EIO, "%s", missing);
    mesh_t shape = {0};
    int rc = mesh_read_obj(path, MESH_POSITIONS_ONLY, &shape, err, errsz);
    if (!rc && shape.n_v != c->NS)
        rc = err_fail(err, errsz, AVF_EFORMAT, "'%s' has %u vertices, the neutral mesh %u", path,
                      shape.n_v, c->NS);
    if (!rc)
        for (uint32_t v = 0; v < c->NS; v++)
            if (c->remap[v] >= 0)
                for (int k = 0; k < 3; k++)
                    out[(size_t)c->remap[v] * vstride + (size_t)k * kstride] =
                        c->o->scale * (shape.v[3 * v + k] - c->neutral.v[3 * v + k]);
    mesh_free(&shape);
    free(path);
    return rc;
}

/* Identity modes: identity000 ... in order; mode i = identity_i - neutral (Sec. 3's identity
 * factor; ICT scaled them so that w_id ~ N(0,1)). */
static int ict_identity(const ict_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    const ml_build_opts_t *o = c->o;
    unsigned avail = 0;
    for (;; avail++) {
        char stem[32];
        snprintf(stem, sizeof stem, "identity%03u", avail);
        char *p = find_mesh(c->dir, stem);
        if (!p)
            break;
        free(p);
    }
    unsigned n_id = o->id_modes ? o->id_modes : avail;
    if (n_id > avail)
        return err_fail(err, errsz, AVF_EARG, "%u identity modes asked for, '%s' has %u", n_id,
                        c->dir, avail);
    if (n_id > 1024)
        return err_fail(err, errsz, AVF_EARG, "%u identity modes, at most 1024", n_id);
    s->n_id = s->core_id = n_id;
    s->id_basis = malloc((3 * (size_t)c->V * n_id + 1) * sizeof *s->id_basis);
    if (!s->id_basis)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for %u identity modes", n_id);
    for (unsigned i = 0; i < n_id; i++) {
        char stem[32], missing[600];
        snprintf(stem, sizeof stem, "identity%03u", i);
        snprintf(missing, sizeof missing, "'%s/%s.obj' vanished", c->dir, stem);
        char *path = find_mesh(c->dir, stem);
        progress(o, "identity", i, n_id);
        int rc = ict_delta(c, path, missing, s->id_basis + i, 3 * (size_t)n_id, n_id, err,
                           errsz);
        if (rc)
            return rc;
    }
    progress(o, "identity", n_id, n_id);
    return AVF_OK;
}

/* dense[j][v][0..3) (E expressions x V vertices) -> the file's sparse rows by vertex: the
 * entries with some coordinate over SPARSE_EPS_CM. */
static int sparse_deltas(const float *dense, uint32_t V, uint32_t E, ml_spec_t *s, char *err,
                         size_t errsz)
{
    size_t nnz = 0;
    for (uint32_t v = 0; v < V; v++)
        for (uint32_t j = 0; j < E; j++) {
            const float *d = dense + 3 * (size_t)j * V + 3 * (size_t)v;
            if (fabsf(d[0]) > SPARSE_EPS_CM || fabsf(d[1]) > SPARSE_EPS_CM ||
                fabsf(d[2]) > SPARSE_EPS_CM)
                nnz++;
        }
    if (nnz > UINT32_MAX - 1)
        return err_fail(err, errsz, AVF_EFORMAT, "too many expression entries");
    s->exp_nnz = (uint32_t)nnz;
    s->exp_rowptr = malloc((V + 1) * sizeof *s->exp_rowptr);
    s->exp_col = malloc((nnz + 1) * sizeof *s->exp_col);
    s->exp_val = malloc((3 * nnz + 1) * sizeof *s->exp_val);
    if (!s->exp_rowptr || !s->exp_col || !s->exp_val)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    size_t p = 0;
    for (uint32_t v = 0; v < V; v++) {
        s->exp_rowptr[v] = (uint32_t)p;
        for (uint32_t j = 0; j < E; j++) {
            const float *d = dense + 3 * (size_t)j * V + 3 * (size_t)v;
            if (fabsf(d[0]) > SPARSE_EPS_CM || fabsf(d[1]) > SPARSE_EPS_CM ||
                fabsf(d[2]) > SPARSE_EPS_CM) {
                s->exp_col[p] = (uint16_t)j;
                memcpy(s->exp_val + 3 * p, d, 3 * sizeof *d);
                p++;
            }
        }
    }
    s->exp_rowptr[V] = (uint32_t)p;
    return AVF_OK;
}

/* Expression deltas (dense while building, sparse by vertex in the file). */
static int ict_expressions(const ict_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    if (c->n_names > 1024)
        return err_fail(err, errsz, AVF_EFORMAT, "%zu expressions, at most 1024", c->n_names);
    const uint32_t E = (uint32_t)c->n_names, V = c->V;
    s->n_exp = E;
    s->exp_names = calloc(E, sizeof *s->exp_names);
    float *dense = malloc((3 * (size_t)V * E + 1) * sizeof *dense);
    if (!s->exp_names || !dense) {
        free(dense);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for %u expressions", E);
    }
    int rc = AVF_OK;
    for (uint32_t j = 0; j < E && !rc; j++) {
        const char *nm = c->names[j];
        if (!nm[0] || strlen(nm) > ML_NAME_MAX || strchr(nm, '/') ||
            strspn(nm, "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.") !=
                strlen(nm)) {
            rc = err_fail(err, errsz, AVF_EFORMAT, "expression name '%.80s' is not usable", nm);
            break;
        }
        char missing[600];
        snprintf(missing, sizeof missing, "no %s.obj[.gz] in '%s' (listed in "
                 "vertex_indices.json)", nm, c->dir);
        s->exp_names[j] = xstrdup(nm);
        char *path = find_mesh(c->dir, nm);
        progress(c->o, "expression", j, E);
        if (!s->exp_names[j]) {
            free(path);
            rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        } else {
            rc = ict_delta(c, path, missing, dense + 3 * (size_t)j * V, 3, 1, err, errsz);
        }
    }
    if (!rc) {
        progress(c->o, "expression", E, E);
        rc = sparse_deltas(dense, V, E, s, err, errsz);
    }
    free(dense);
    return rc;
}

/* Topology and the vertex sets: landmarks, jaw contour, rigid vertices, lips and mouth. */
static int ict_vertex_sets(const ict_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    const ml_build_opts_t *o = c->o;
    const int32_t *remap = c->remap;
    const int64_t *lmk = c->lmk, *rigid = c->rigid, NS = c->NS;
    int rc = topology(&c->neutral, remap, s, err, errsz);
    if (rc)
        return rc;
    s->n_landmarks = 68;
    s->landmarks = malloc(68 * sizeof *s->landmarks);
    s->n_contour_right = o->n_contour_right;
    s->n_contour_left = o->n_contour_left;
    s->contour = malloc((o->n_contour_right + o->n_contour_left + 1) * sizeof *s->contour);
    s->rigid = malloc((c->n_rigid + 1) * sizeof *s->rigid);
    if (!s->landmarks || !s->contour || !s->rigid)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    for (int i = 0; i < 68; i++) {
        if (lmk[i] < 0 || lmk[i] >= NS || remap[lmk[i]] < 0)
            return err_fail(err, errsz, AVF_EFORMAT, "landmark %d is vertex %lld, %s", i,
                            (long long)lmk[i],
                            lmk[i] < 0 || lmk[i] >= NS ? "out of range" : "in a dropped region");
        s->landmarks[i] = (uint32_t)remap[lmk[i]];
    }
    for (unsigned i = 0; i < o->n_contour_right + o->n_contour_left; i++) {
        uint32_t src = i < o->n_contour_right ? o->contour_right[i]
                                              : o->contour_left[i - o->n_contour_right];
        if (src >= NS || remap[src] < 0)
            return err_fail(err, errsz, AVF_EFORMAT, "jaw contour vertex %u is not a kept vertex",
                            src);
        s->contour[i] = (uint32_t)remap[src];
    }
    for (size_t i = 0; i < c->n_rigid; i++) {
        if (rigid[i] < 0 || rigid[i] >= NS)
            return err_fail(err, errsz, AVF_EFORMAT, "rigid vertex %lld out of range",
                            (long long)rigid[i]);
        if (remap[rigid[i]] >= 0)
            s->rigid[s->n_rigid++] = (uint32_t)remap[rigid[i]];
    }
    int inner[3] = {-1, -1, -1}, r_face = -1;
    for (uint32_t r = 0; r + 1 < s->n_regions; r++) {
        const char *nm = s->region_names[r];
        if (!strcmp(nm, "face"))
            r_face = (int)r;
        else if (!strcmp(nm, "mouth_socket"))
            inner[0] = (int)r;
        else if (!strcmp(nm, "gums_tongue"))
            inner[1] = (int)r;
        else if (!strcmp(nm, "teeth"))
            inner[2] = (int)r;
    }
    return lip_sets(s, s->neutral, r_face, inner, 3, s->n_regions - 1, err, errsz);
}

int ml_build_ict(const char *dir, const ml_build_opts_t *o, ml_spec_t *s, char *err,
                 size_t errsz)
{
    memset(s, 0, sizeof *s);
    if (!is_dir(dir))
        return err_fail(err, errsz, AVF_EIO, "'%s' is not a directory", dir);
    ict_t c = {0};
    c.dir = dir;
    c.o = o;
    int rc = ict_read_inputs(&c, err, errsz);
    if (!rc)
        rc = ict_crop(&c, s, err, errsz);
    if (!rc)
        rc = ict_identity(&c, s, err, errsz);
    if (!rc)
        rc = ict_expressions(&c, s, err, errsz);
    if (!rc)
        rc = ict_vertex_sets(&c, s, err, errsz);
    if (rc)
        ml_spec_free(s);
    ict_free(&c);
    return rc;
}

/* ---- FaceWarehouse ----------------------------------------------------------------------- */

/* Natural order: digit runs compare as numbers (Tester_2 < Tester_10). */
static int natcmp(const void *pa, const void *pb)
{
    const char *a = *(char *const *)pa, *b = *(char *const *)pb;
    while (*a && *b) {
        if (*a >= '0' && *a <= '9' && *b >= '0' && *b <= '9') {
            const char *sa = a, *sb = b;
            while (*sa == '0')
                sa++;
            while (*sb == '0')
                sb++;
            const char *ea = sa, *eb = sb;
            while (*ea >= '0' && *ea <= '9')
                ea++;
            while (*eb >= '0' && *eb <= '9')
                eb++;
            if (ea - sa != eb - sb)
                return (ea - sa) < (eb - sb) ? -1 : 1;
            int c = strncmp(sa, sb, (size_t)(ea - sa));
            if (c)
                return c;
            a = ea;
            b = eb;
            continue;
        }
        if (*a != *b)
            return (unsigned char)*a < (unsigned char)*b ? -1 : 1;
        a++;
        b++;
    }
    return *a ? 1 : *b ? -1 : 0;
}

/* Leading eigenvectors of a symmetric PSD Gram matrix G (n x n, row-major, float) via LAPACKE
 * SVD in double (for a symmetric PSD matrix the left singular vectors are its eigenvectors,
 * sorted by decreasing singular value). U gets n x r, row-major. */
static int leading_vectors(const float *G, int n, int r, float *U, char *err, size_t errsz)
{
    double *A = malloc((size_t)n * n * sizeof *A), *S = malloc((size_t)n * sizeof *S);
    double *Ud = malloc((size_t)n * n * sizeof *Ud), *VT = malloc((size_t)n * n * sizeof *VT);
    double *sup = malloc((size_t)n * sizeof *sup);
    int rc = AVF_OK;
    if (!A || !S || !Ud || !VT || !sup) {
        rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        goto out;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) /* ssyrk filled the upper triangle only */
            A[i * n + j] = i <= j ? G[i * n + j] : G[j * n + i];
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'N', n, n, A, n, S, Ud, n, VT, n, sup);
    if (info != 0) {
        rc = err_fail(err, errsz, AVF_EFORMAT, "SVD failed (LAPACKE_dgesvd info %d)", (int)info);
        goto out;
    }
    for (int i = 0; i < n; i++)
        for (int k = 0; k < r; k++)
            U[i * r + k] = (float)Ud[i * n + k];
out:
    free(A);
    free(S);
    free(Ud);
    free(VT);
    free(sup);
    return rc;
}

static int read_landmarks(const char *path, uint32_t V, uint32_t *out, char *err, size_t errsz)
{
    char *text;
    size_t len;
    int rc = read_text(path, &text, &len, err, errsz);
    if (rc)
        return rc;
    size_t n = 0, i = 0;
    while (i < len) {
        while (i < len && (text[i] == ' ' || text[i] == '\n' || text[i] == '\r' ||
                           text[i] == '\t' || text[i] == ','))
            i++;
        if (i >= len)
            break;
        if (text[i] == '#') {
            while (i < len && text[i] != '\n')
                i++;
            continue;
        }
        unsigned long v = 0;
        size_t st = i;
        while (i < len && text[i] >= '0' && text[i] <= '9' && v < (1ul << 32))
            v = v * 10 + (unsigned long)(text[i++] - '0');
        if (i == st || v >= V || n >= 68) {
            free(text);
            return err_fail(err, errsz, AVF_EFORMAT, "'%s': landmark %zu is not a vertex index "
                            "below %u (want 68 0-based indices)", path, n, V);
        }
        out[n++] = (uint32_t)v;
    }
    free(text);
    if (n != 68)
        return err_fail(err, errsz, AVF_EFORMAT, "'%s': %zu landmark indices, want 68", path, n);
    return AVF_OK;
}

/* What the FaceWarehouse stages share: the identity directories, the first mesh (topology),
 * the data tensor T[identity][expression][3V] and its HOSVD factors. */
typedef struct {
    const ml_build_opts_t *o;
    char **shape_dirs; /* n_dirs allocated slots, the first NI used */
    size_t n_dirs;
    mesh_t first;
    uint32_t V;
    int NI, NE, RI, RE;
    size_t rowlen; /* 3V: one mesh */
    float *T, *Uid, *Uexp, *Z;
} fw_t;

static void fw_free(fw_t *c)
{
    if (c->shape_dirs)
        for (size_t i = 0; i < c->n_dirs; i++)
            free(c->shape_dirs[i]);
    free(c->shape_dirs);
    mesh_free(&c->first);
    free(c->T);
    free(c->Uid);
    free(c->Uexp);
    free(c->Z);
}

/* The subdirectories of dir in natural order (Tester_2 < Tester_10). */
static int fw_subdirs(const char *dir, char ***subs, size_t *n_sub, char *err, size_t errsz)
{
    size_t cap = 0;
    DIR *d = opendir(dir);
    if (!d)
        return err_fail(err, errsz, AVF_EIO, "cannot open directory '%s': %s", dir,
                        strerror(errno));
    struct dirent *de;
    while ((de = readdir(d))) {
        if (de->d_name[0] == '.')
            continue;
        char *p = join(dir, de->d_name, "");
        if (!p || !is_dir(p)) {
            free(p);
            continue;
        }
        free(p);
        if (*n_sub == cap) {
            cap = cap ? 2 * cap : 64;
            char **ns = realloc(*subs, cap * sizeof *ns);
            if (!ns) {
                closedir(d);
                return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
            }
            *subs = ns;
        }
        if (!((*subs)[*n_sub] = xstrdup(de->d_name))) {
            closedir(d);
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        }
        ++*n_sub;
    }
    closedir(d);
    qsort(*subs, *n_sub, sizeof **subs, natcmp);
    return AVF_OK;
}

/* The identity directories (DIR/NAME or DIR/NAME/Blendshape holding shape_0) and the number
 * of expression shapes (shape_0 ... of the first one). */
static int fw_find_identities(fw_t *c, const char *dir, char *err, size_t errsz)
{
    char **subs = NULL;
    size_t n_sub = 0;
    int rc = fw_subdirs(dir, &subs, &n_sub, err, errsz);
    if (!rc && !(c->shape_dirs = calloc(n_sub + 1, sizeof *c->shape_dirs)))
        rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    c->n_dirs = n_sub;
    size_t n_ids = 0;
    for (size_t i = 0; i < n_sub && !rc; i++) {
        char *base = join(dir, subs[i], "");
        char *bs = base ? join(base, "Blendshape", "") : NULL;
        if (!base || !bs) {
            free(base);
            free(bs);
            rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
            break;
        }
        char *sd = is_dir(bs) ? bs : base;
        char *p0 = find_mesh(sd, "shape_0");
        if (p0) {
            c->shape_dirs[n_ids++] = sd;
            free(sd == bs ? base : bs);
        } else {
            free(base);
            free(bs);
        }
        free(p0);
    }
    if (subs)
        for (size_t i = 0; i < n_sub; i++)
            free(subs[i]);
    free(subs);
    if (rc)
        return rc;
    if (n_ids == 0)
        return err_fail(err, errsz, AVF_EIO, "no identity directories with shape_0.obj in '%s' "
                        "(want DIR/NAME/shape_K.obj or DIR/NAME/Blendshape/shape_K.obj)", dir);
    unsigned n_shapes = 0;
    for (;; n_shapes++) {
        char stem[32];
        snprintf(stem, sizeof stem, "shape_%u", n_shapes);
        char *p = find_mesh(c->shape_dirs[0], stem);
        if (!p)
            break;
        free(p);
    }
    if (n_shapes < 2 || n_shapes > 1025)
        return err_fail(err, errsz, AVF_EFORMAT, "'%s' has %u expression shapes, want 2 to 1025",
                        c->shape_dirs[0], n_shapes);
    if (n_ids > 1024)
        return err_fail(err, errsz, AVF_EFORMAT, "%zu identities, at most 1024", n_ids);
    c->NI = (int)n_ids, c->NE = (int)n_shapes;
    return AVF_OK;
}

/* The data tensor: every identity's every shape, scaled. */
static int fw_read_tensor(fw_t *c, char *err, size_t errsz)
{
    const ml_build_opts_t *o = c->o;
    char *path = find_mesh(c->shape_dirs[0], "shape_0");
    int rc = mesh_read_obj(path, 0, &c->first, err, errsz);
    free(path);
    if (rc)
        return rc;
    const int NI = c->NI, NE = c->NE;
    c->V = c->first.n_v;
    c->RI = o->id_rank ? (int)o->id_rank : NI, c->RE = o->exp_rank ? (int)o->exp_rank : NE;
    if (c->RI > NI || c->RE > NE)
        return err_fail(err, errsz, AVF_EARG, "ranks %d x %d asked for, the data has %d "
                        "identities x %d expressions", c->RI, c->RE, NI, NE);
    const size_t rowlen = c->rowlen = 3 * (size_t)c->V;
    double bytes = 4.0 * rowlen * NI * NE;
    if (!(c->T = malloc((size_t)(bytes + 4))))
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for the %.0f MB data tensor",
                        bytes / 1e6);
    for (int i = 0; i < NI; i++) {
        progress(o, "identity", (unsigned)i, (unsigned)NI);
        for (int e = 0; e < NE; e++) {
            char stem[32];
            snprintf(stem, sizeof stem, "shape_%d", e);
            if (!(path = find_mesh(c->shape_dirs[i], stem)))
                return err_fail(err, errsz, AVF_EIO, "no %s.obj in '%s'", stem, c->shape_dirs[i]);
            mesh_t shape = {0};
            rc = mesh_read_obj(path, MESH_POSITIONS_ONLY, &shape, err, errsz);
            if (!rc && shape.n_v != c->V)
                rc = err_fail(err, errsz, AVF_EFORMAT, "'%s' has %u vertices, want %u", path,
                              shape.n_v, c->V);
            if (!rc) {
                float *dst = c->T + ((size_t)i * NE + e) * rowlen;
                for (size_t k = 0; k < rowlen; k++)
                    dst[k] = o->scale * shape.v[k];
            }
            mesh_free(&shape);
            free(path);
            if (rc)
                return rc;
        }
    }
    progress(o, "identity", (unsigned)NI, (unsigned)NI);
    return AVF_OK;
}

/* HOSVD (Cao et al. 2014, FaceWarehouse): factor matrices from the mode-2 (identity) and
 * mode-3 (expression) unfoldings, via their Gram matrices; core C_r = T x2 U_id^T x3 U_exp^T,
 * truncated to the kept ranks (Z[r][k][3V]). Frees T. */
static int fw_hosvd(fw_t *c, char *err, size_t errsz)
{
    const int NI = c->NI, NE = c->NE, RI = c->RI, RE = c->RE;
    const size_t rowlen = c->rowlen;
    progress(c->o, "hosvd", 0, 3);
    int GN = NI > NE ? NI : NE, rc;
    float *G = calloc((size_t)GN * GN, sizeof *G), *Y = NULL;
    c->Uid = malloc((size_t)NI * RI * sizeof *c->Uid);
    c->Uexp = malloc((size_t)NE * RE * sizeof *c->Uexp);
    if (!G || !c->Uid || !c->Uexp) {
        rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory");
        goto done;
    }
    cblas_ssyrk(CblasRowMajor, CblasUpper, CblasNoTrans, NI, (int)(NE * rowlen), 1.0f, c->T,
                (int)(NE * rowlen), 0.0f, G, NI);
    if ((rc = leading_vectors(G, NI, RI, c->Uid, err, errsz)))
        goto done;
    memset(G, 0, (size_t)GN * GN * sizeof *G);
    for (int i = 0; i < NI; i++)
        cblas_ssyrk(CblasRowMajor, CblasUpper, CblasNoTrans, NE, (int)rowlen, 1.0f,
                    c->T + (size_t)i * NE * rowlen, (int)rowlen, 1.0f, G, NE);
    if ((rc = leading_vectors(G, NE, RE, c->Uexp, err, errsz)))
        goto done;
    progress(c->o, "hosvd", 1, 3);
    Y = malloc((size_t)RE * rowlen * sizeof *Y);
    c->Z = calloc((size_t)RI * RE * rowlen, sizeof *c->Z);
    if (!Y || !c->Z) {
        rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory for the %.0f MB core",
                      4.0 * RI * RE * rowlen / 1e6);
        goto done;
    }
    for (int i = 0; i < NI; i++) {
        /* Y = U_exp^T X_i (RE x 3V); Z[r] += U_id[i][r] Y. */
        cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, RE, (int)rowlen, NE, 1.0f, c->Uexp,
                    RE, c->T + (size_t)i * NE * rowlen, (int)rowlen, 0.0f, Y, (int)rowlen);
        cblas_sger(CblasRowMajor, RI, (int)(RE * rowlen), 1.0f, c->Uid + (size_t)i * RI, 1, Y, 1,
                   c->Z, (int)(RE * rowlen));
    }
    progress(c->o, "hosvd", 2, 3);
    free(c->T);
    c->T = NULL;
done:
    free(G);
    free(Y);
    return rc;
}

/* The Tucker model's arrays from the factors: core, identity coordinates (u = mean + s .* w_id,
 * so the training subjects have w_id of zero mean and unit variance per mode), expression
 * coordinates and names, the one "face" region and the mouth region. */
static int fw_fill_spec(const fw_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    const int NI = c->NI, NE = c->NE, RI = c->RI, RE = c->RE;
    const uint32_t V = c->V;
    const size_t rowlen = c->rowlen;
    s->kind = ML_KIND_TUCKER;
    s->n_vertices = V;
    s->n_source = V;
    memcpy(s->units, "cm", 3);
    s->n_id = s->core_id = (uint32_t)RI;
    s->core_exp = (uint32_t)RE;
    s->n_exp = (uint32_t)(NE - 1);
    s->core = malloc((size_t)RI * RE * rowlen * sizeof *s->core);
    s->id_mean_scale = malloc(2 * (size_t)RI * sizeof *s->id_mean_scale);
    s->exp_coord = malloc((size_t)NE * RE * sizeof *s->exp_coord);
    s->n_train_id = (uint32_t)NI;
    s->id_train = malloc((size_t)NI * RI * sizeof *s->id_train);
    s->exp_names = calloc((size_t)NE, sizeof *s->exp_names);
    s->source_index = malloc((V + 1) * sizeof *s->source_index);
    s->region_mask = calloc(V + 1, sizeof *s->region_mask);
    s->region_names = calloc(2, sizeof *s->region_names);
    if (!s->core || !s->id_mean_scale || !s->exp_coord || !s->id_train || !s->exp_names ||
        !s->source_index || !s->region_mask || !s->region_names)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    for (size_t k3 = 0; k3 < rowlen; k3++)
        for (int r = 0; r < RI; r++)
            for (int k = 0; k < RE; k++)
                s->core[(k3 * RI + r) * RE + k] = c->Z[((size_t)r * RE + k) * rowlen + k3];
    const float *Uid = c->Uid;
    for (int r = 0; r < RI; r++) {
        double mean = 0, var = 0;
        for (int i = 0; i < NI; i++)
            mean += Uid[i * RI + r];
        mean /= NI;
        for (int i = 0; i < NI; i++)
            var += (Uid[i * RI + r] - mean) * (Uid[i * RI + r] - mean);
        double sd = sqrt(var / NI);
        if (!(sd > 1e-12))
            sd = 1.0;
        s->id_mean_scale[r] = (float)mean;
        s->id_mean_scale[RI + r] = (float)sd;
        for (int i = 0; i < NI; i++)
            s->id_train[i * RI + r] = (float)((Uid[i * RI + r] - mean) / sd);
    }
    memcpy(s->exp_coord, c->Uexp, (size_t)NE * RE * sizeof *c->Uexp);
    for (int e = 1; e < NE; e++) {
        char nm[32];
        snprintf(nm, sizeof nm, "shape_%d", e);
        if (!(s->exp_names[e - 1] = xstrdup(nm)))
            return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    for (uint32_t v = 0; v < V; v++) {
        s->source_index[v] = v;
        s->region_mask[v] = 1u; /* "face": the whole FaceWarehouse mesh */
    }
    s->n_regions = 2;
    s->region_names[0] = xstrdup("face");
    s->region_names[1] = xstrdup(ML_REGION_MOUTH);
    if (!s->region_names[0] || !s->region_names[1])
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    return AVF_OK;
}

/* Topology from the first mesh; with --landmarks, the 68 landmarks and the lip sets (placed
 * on the mean-identity neutral mesh). */
static int fw_vertex_sets(const fw_t *c, ml_spec_t *s, char *err, size_t errsz)
{
    const uint32_t V = c->V;
    int32_t *remap = malloc((V + 1) * sizeof *remap);
    if (!remap)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    for (uint32_t v = 0; v < V; v++)
        remap[v] = (int32_t)v;
    int rc = topology(&c->first, remap, s, err, errsz);
    free(remap);
    if (rc || !c->o->landmarks_path)
        return rc;
    if (!(s->landmarks = malloc(68 * sizeof *s->landmarks)))
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    if ((rc = read_landmarks(c->o->landmarks_path, V, s->landmarks, err, errsz)))
        return rc;
    s->n_landmarks = 68;
    float *neu = malloc(c->rowlen * sizeof *neu);
    ml_model_t tmp = {.s = *s};
    if (!neu)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    ml_eval(&tmp, NULL, NULL, neu);
    rc = lip_sets(s, neu, 0, NULL, 0, 1, err, errsz);
    free(neu);
    return rc;
}

int ml_build_facewarehouse(const char *dir, const ml_build_opts_t *o, ml_spec_t *s, char *err,
                           size_t errsz)
{
    memset(s, 0, sizeof *s);
    fw_t c = {0};
    c.o = o;
    int rc = fw_find_identities(&c, dir, err, errsz);
    if (!rc)
        rc = fw_read_tensor(&c, err, errsz);
    if (!rc)
        rc = fw_hosvd(&c, err, errsz);
    if (!rc)
        rc = fw_fill_spec(&c, s, err, errsz);
    if (!rc)
        rc = fw_vertex_sets(&c, s, err, errsz);
    if (!rc)
        progress(o, "hosvd", 3, 3);
    if (rc)
        ml_spec_free(s);
    fw_free(&c);
    return rc;
}
