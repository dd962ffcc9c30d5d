/* The face model file: serialisation, validation, mapping. Layout in schemas/facemodel.md. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "internal.h"
#include "util/crc32.h"

#define HEADER_BYTES 256
#define ENTRY_BYTES 24
#define ALIGN 64

/* Bounds checked before anything is sized from the header (schemas/facemodel.md). */
#define MAX_VERTICES (1u << 24)
#define MAX_TRIS (1u << 26)
#define MAX_UVS (1u << 26)
#define MAX_ID 1024u
#define MAX_EXP 1024u
#define MAX_REGIONS 32u
#define MAX_SET (1u << 24)
#define MAX_TRAIN 65536u

enum {
    S_EXP_NAMES = 1, S_REGION_NAMES, S_NEUTRAL, S_ID_BASIS, S_EXP_ROWPTR, S_EXP_COL, S_EXP_VAL,
    S_CORE, S_ID_MEAN_SCALE, S_EXP_COORD, S_ID_TRAIN, S_TRIANGLES, S_TRI_UV, S_UVS,
    S_REGION_MASK, S_LANDMARKS, S_CONTOUR, S_MOUTH, S_RIGID, S_SOURCE_INDEX, S_END
};
#define N_SECTIONS (S_END - 1)
enum { E_CHAR = 1, E_U16 = 2, E_U32 = 3, E_F32 = 4 };

static const struct {
    const char *name;
    int elem;
} sec_info[S_END] = {
    [S_EXP_NAMES] = {"exp_names", E_CHAR},     [S_REGION_NAMES] = {"region_names", E_CHAR},
    [S_NEUTRAL] = {"neutral", E_F32},          [S_ID_BASIS] = {"id_basis", E_F32},
    [S_EXP_ROWPTR] = {"exp_rowptr", E_U32},    [S_EXP_COL] = {"exp_col", E_U16},
    [S_EXP_VAL] = {"exp_val", E_F32},          [S_CORE] = {"core", E_F32},
    [S_ID_MEAN_SCALE] = {"id_mean_scale", E_F32}, [S_EXP_COORD] = {"exp_coord", E_F32},
    [S_ID_TRAIN] = {"id_train", E_F32},        [S_TRIANGLES] = {"triangles", E_U32},
    [S_TRI_UV] = {"tri_uv", E_U32},            [S_UVS] = {"uvs", E_F32},
    [S_REGION_MASK] = {"region_mask", E_U32},  [S_LANDMARKS] = {"landmarks", E_U32},
    [S_CONTOUR] = {"contour", E_U32},          [S_MOUTH] = {"mouth", E_U32},
    [S_RIGID] = {"rigid", E_U32},              [S_SOURCE_INDEX] = {"source_index", E_U32},
};

static size_t elem_size(int e) { return e == E_CHAR ? 1 : e == E_U16 ? 2 : 4; }

static uint64_t align_up(uint64_t x) { return (x + ALIGN - 1) / ALIGN * ALIGN; }

/* Little-endian field access on a byte buffer (the host is little-endian: internal.h). */
static uint32_t rd32(const uint8_t *p) { uint32_t v; memcpy(&v, p, 4); return v; }
static uint64_t rd64(const uint8_t *p) { uint64_t v; memcpy(&v, p, 8); return v; }
static void wr32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static void wr64(uint8_t *p, uint64_t v) { memcpy(p, &v, 8); }

/* Header field offsets. */
enum {
    H_MAGIC = 0, H_VERSION = 8, H_KIND = 12, H_HEADER_BYTES = 16, H_NSEC = 20, H_FILE_BYTES = 24,
    H_NV = 32, H_NTRI = 36, H_NUV = 40, H_NID = 44, H_NEXP = 48, H_CORE_ID = 52, H_CORE_EXP = 56,
    H_NNZ = 60, H_NREG = 64, H_NLMK = 68, H_NCR = 72, H_NCL = 76, H_NMOUTH = 80, H_NRIGID = 84,
    H_NTRAIN = 88, H_NSRC = 92, H_UNITS = 96, H_HEADER_CRC = 104, H_DATA_CRC = 108
};

/* Names section size for a NULL-terminated-strings list. */
static uint64_t names_bytes(char *const *names, uint32_t n)
{
    uint64_t b = 0;
    for (uint32_t i = 0; i < n; i++)
        b += strlen(names[i]) + 1;
    return b;
}

/* The element count each section must have, from the header dimensions (u64: no overflow for
 * bounded dimensions). Names sections are checked by parsing instead. */
static uint64_t expected_count(const ml_spec_t *s, int id)
{
    uint64_t V = s->n_vertices;
    int add = s->kind == ML_KIND_ADDITIVE, tuck = s->kind == ML_KIND_TUCKER;
    switch (id) {
    case S_NEUTRAL: return add ? 3 * V : 0;
    case S_ID_BASIS: return add ? 3 * V * s->n_id : 0;
    case S_EXP_ROWPTR: return add ? V + 1 : 0;
    case S_EXP_COL: return add ? s->exp_nnz : 0;
    case S_EXP_VAL: return add ? 3ull * s->exp_nnz : 0;
    case S_CORE: return tuck ? 3 * V * s->core_id * s->core_exp : 0;
    case S_ID_MEAN_SCALE: return tuck ? 2ull * s->core_id : 0;
    case S_EXP_COORD: return tuck ? (s->n_exp + 1ull) * s->core_exp : 0;
    case S_ID_TRAIN: return (uint64_t)s->n_train_id * s->n_id;
    case S_TRIANGLES: return 3ull * s->n_triangles;
    case S_TRI_UV: return s->n_uvs ? 3ull * s->n_triangles : 0;
    case S_UVS: return 2ull * s->n_uvs;
    case S_REGION_MASK: return V;
    case S_LANDMARKS: return s->n_landmarks;
    case S_CONTOUR: return (uint64_t)s->n_contour_right + s->n_contour_left;
    case S_MOUTH: return s->n_mouth;
    case S_RIGID: return s->n_rigid;
    case S_SOURCE_INDEX: return V;
    default: return 0;
    }
}

static void **sec_ptr(ml_spec_t *s, int id)
{
    switch (id) {
    case S_NEUTRAL: return (void **)&s->neutral;
    case S_ID_BASIS: return (void **)&s->id_basis;
    case S_EXP_ROWPTR: return (void **)&s->exp_rowptr;
    case S_EXP_COL: return (void **)&s->exp_col;
    case S_EXP_VAL: return (void **)&s->exp_val;
    case S_CORE: return (void **)&s->core;
    case S_ID_MEAN_SCALE: return (void **)&s->id_mean_scale;
    case S_EXP_COORD: return (void **)&s->exp_coord;
    case S_ID_TRAIN: return (void **)&s->id_train;
    case S_TRIANGLES: return (void **)&s->triangles;
    case S_TRI_UV: return (void **)&s->tri_uv;
    case S_UVS: return (void **)&s->uvs;
    case S_REGION_MASK: return (void **)&s->region_mask;
    case S_LANDMARKS: return (void **)&s->landmarks;
    case S_CONTOUR: return (void **)&s->contour;
    case S_MOUTH: return (void **)&s->mouth;
    case S_RIGID: return (void **)&s->rigid;
    case S_SOURCE_INDEX: return (void **)&s->source_index;
    default: return NULL;
    }
}

/* Header dimensions: bounds and kind consistency (before any size is derived from them). */
static int check_dims(const ml_spec_t *s, char *err, size_t errsz)
{
#define BOUND(field, max)                                                                    \
    if (s->field > (max))                                                                    \
        return err_fail(err, errsz, AVF_EFORMAT, "model header: " #field " %u over the limit %u", \
                        s->field, (unsigned)(max));
    if (s->kind != ML_KIND_ADDITIVE && s->kind != ML_KIND_TUCKER)
        return err_fail(err, errsz, AVF_EFORMAT, "model header: unknown kind %u", s->kind);
    if (s->n_vertices == 0)
        return err_fail(err, errsz, AVF_EFORMAT, "model header: no vertices");
    BOUND(n_vertices, MAX_VERTICES);
    BOUND(n_triangles, MAX_TRIS);
    BOUND(n_uvs, MAX_UVS);
    BOUND(n_id, MAX_ID);
    BOUND(n_exp, MAX_EXP);
    BOUND(core_id, MAX_ID);
    BOUND(core_exp, MAX_EXP);
    BOUND(n_regions, MAX_REGIONS);
    BOUND(n_landmarks, MAX_SET);
    BOUND(n_contour_right, MAX_SET);
    BOUND(n_contour_left, MAX_SET);
    BOUND(n_mouth, MAX_SET);
    BOUND(n_rigid, MAX_SET);
    BOUND(n_train_id, MAX_TRAIN);
    BOUND(n_source, 1u << 30);
#undef BOUND
    if (s->n_source < s->n_vertices)
        return err_fail(err, errsz, AVF_EFORMAT, "model header: %u source vertices < %u vertices",
                        s->n_source, s->n_vertices);
    if ((uint64_t)s->exp_nnz > (uint64_t)s->n_vertices * s->n_exp)
        return err_fail(err, errsz, AVF_EFORMAT, "model header: exp_nnz %u over vertices x exp",
                        s->exp_nnz);
    if (s->kind == ML_KIND_ADDITIVE && (s->core_id != s->n_id || s->core_exp != 0))
        return err_fail(err, errsz, AVF_EFORMAT,
                        "model header: additive model with core %u x %u, want %u x 0", s->core_id,
                        s->core_exp, s->n_id);
    if (s->kind == ML_KIND_TUCKER &&
        (s->core_id != s->n_id || s->core_exp == 0 || s->exp_nnz != 0))
        return err_fail(err, errsz, AVF_EFORMAT, "model header: inconsistent Tucker ranks");
    if (memchr(s->units, 0, sizeof s->units) == NULL || strcmp(s->units, "cm"))
        return err_fail(err, errsz, AVF_EFORMAT, "model header: units must be \"cm\"");
    return AVF_OK;
}

static int valid_name(const char *p, size_t n)
{
    if (n == 0 || n > ML_NAME_MAX)
        return 0;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)p[i] <= 0x20 || (unsigned char)p[i] >= 0x7f)
            return 0;
    return 1;
}

/* Parse count NUL-terminated names filling exactly bytes[0..len); names[] gets pointers. */
static int parse_names(const char *what, const char *bytes, uint64_t len, uint32_t count,
                       char **names, char *err, size_t errsz)
{
    uint64_t pos = 0;
    for (uint32_t i = 0; i < count; i++) {
        const char *p = bytes + pos;
        const char *z = pos < len ? memchr(p, 0, len - pos) : NULL;
        if (!z || !valid_name(p, (size_t)(z - p)))
            return err_fail(err, errsz, AVF_EFORMAT, "model %s: name %u missing or invalid", what,
                            i);
        for (uint32_t j = 0; j < i; j++)
            if (!strcmp(names[j], p))
                return err_fail(err, errsz, AVF_EFORMAT, "model %s: name '%s' repeated", what, p);
        names[i] = (char *)p;
        pos += (uint64_t)(z - p) + 1;
    }
    if (pos != len)
        return err_fail(err, errsz, AVF_EFORMAT, "model %s: %llu stray bytes after the names",
                        what, (unsigned long long)(len - pos));
    return AVF_OK;
}

static int check_indices(const char *what, const uint32_t *a, uint64_t n, uint32_t limit,
                         char *err, size_t errsz)
{
    for (uint64_t i = 0; i < n; i++)
        if (a[i] >= limit)
            return err_fail(err, errsz, AVF_EFORMAT, "model %s[%llu] = %u, out of range (< %u)",
                            what, (unsigned long long)i, a[i], limit);
    return AVF_OK;
}

static int check_finite(const char *what, const float *a, uint64_t n, char *err, size_t errsz)
{
    for (uint64_t i = 0; i < n; i++)
        if (!isfinite(a[i]))
            return err_fail(err, errsz, AVF_EFORMAT, "model %s[%llu] is not finite", what,
                            (unsigned long long)i);
    return AVF_OK;
}

/* Content checks shared by the loader and the writer. */
static int check_contents(const ml_spec_t *s, char *err, size_t errsz)
{
    int rc;
    uint32_t V = s->n_vertices;
    static const int fsec[] = {S_NEUTRAL, S_ID_BASIS, S_EXP_VAL, S_CORE, S_ID_MEAN_SCALE,
                               S_EXP_COORD, S_ID_TRAIN, S_UVS};
    for (size_t k = 0; k < sizeof fsec / sizeof fsec[0]; k++) {
        ml_spec_t *ms = (ml_spec_t *)s;
        const float *a = *(float **)sec_ptr(ms, fsec[k]);
        uint64_t n = expected_count(s, fsec[k]);
        if (n && (rc = check_finite(sec_info[fsec[k]].name, a, n, err, errsz)))
            return rc;
    }
    if ((rc = check_indices("triangles", s->triangles, 3ull * s->n_triangles, V, err, errsz)))
        return rc;
    if (s->n_uvs &&
        (rc = check_indices("tri_uv", s->tri_uv, 3ull * s->n_triangles, s->n_uvs, err, errsz)))
        return rc;
    if ((rc = check_indices("landmarks", s->landmarks, s->n_landmarks, V, err, errsz)) ||
        (rc = check_indices("contour", s->contour,
                            (uint64_t)s->n_contour_right + s->n_contour_left, V, err, errsz)) ||
        (rc = check_indices("mouth", s->mouth, s->n_mouth, V, err, errsz)) ||
        (rc = check_indices("rigid", s->rigid, s->n_rigid, V, err, errsz)) ||
        (rc = check_indices("source_index", s->source_index, V, s->n_source, err, errsz)))
        return rc;
    for (uint32_t v = 1; v < V; v++)
        if (s->source_index[v] <= s->source_index[v - 1])
            return err_fail(err, errsz, AVF_EFORMAT, "model source_index not increasing at %u", v);
    if (s->n_regions < 32)
        for (uint32_t v = 0; v < V; v++)
            if (s->region_mask[v] >> s->n_regions)
                return err_fail(err, errsz, AVF_EFORMAT,
                                "model region_mask[%u] = 0x%x names regions beyond %u", v,
                                s->region_mask[v], s->n_regions);
    if (s->kind == ML_KIND_ADDITIVE) {
        const uint32_t *rp = s->exp_rowptr;
        if (rp[0] != 0 || rp[V] != s->exp_nnz)
            return err_fail(err, errsz, AVF_EFORMAT, "model exp_rowptr does not span exp_nnz");
        for (uint32_t v = 0; v < V; v++) {
            if (rp[v + 1] < rp[v] || rp[v + 1] - rp[v] > s->n_exp)
                return err_fail(err, errsz, AVF_EFORMAT, "model exp_rowptr bad at vertex %u", v);
            for (uint32_t p = rp[v]; p < rp[v + 1]; p++)
                if (s->exp_col[p] >= s->n_exp || (p > rp[v] && s->exp_col[p] <= s->exp_col[p - 1]))
                    return err_fail(err, errsz, AVF_EFORMAT,
                                    "model exp_col bad at vertex %u (entry %u)", v, p);
        }
    }
    return AVF_OK;
}

/* Read the header into s (no arrays). */
static void read_header(const uint8_t *h, ml_spec_t *s)
{
    memset(s, 0, sizeof *s);
    s->kind = rd32(h + H_KIND);
    s->n_vertices = rd32(h + H_NV);
    s->n_triangles = rd32(h + H_NTRI);
    s->n_uvs = rd32(h + H_NUV);
    s->n_id = rd32(h + H_NID);
    s->n_exp = rd32(h + H_NEXP);
    s->core_id = rd32(h + H_CORE_ID);
    s->core_exp = rd32(h + H_CORE_EXP);
    s->exp_nnz = rd32(h + H_NNZ);
    s->n_regions = rd32(h + H_NREG);
    s->n_landmarks = rd32(h + H_NLMK);
    s->n_contour_right = rd32(h + H_NCR);
    s->n_contour_left = rd32(h + H_NCL);
    s->n_mouth = rd32(h + H_NMOUTH);
    s->n_rigid = rd32(h + H_NRIGID);
    s->n_train_id = rd32(h + H_NTRAIN);
    s->n_source = rd32(h + H_NSRC);
    memcpy(s->units, h + H_UNITS, 8);
}

static uint32_t header_crc(const uint8_t *buf, uint32_t nsec)
{
    uint8_t h[HEADER_BYTES];
    memcpy(h, buf, HEADER_BYTES);
    wr32(h + H_HEADER_CRC, 0);
    wr32(h + H_DATA_CRC, 0);
    uint32_t c = avf_crc32(h, HEADER_BYTES);
    /* The section table and the padding up to the first section. */
    return avf_crc32_update(c, buf + HEADER_BYTES,
                            (size_t)(align_up(HEADER_BYTES + nsec * ENTRY_BYTES) - HEADER_BYTES));
}

static uint32_t data_crc(const uint8_t *buf, uint64_t start, uint64_t end)
{
    return avf_crc32(buf + start, (size_t)(end - start));
}

/* Validate buf[0..len) as a model and point s's arrays into it. names[] for expression and
 * region names are malloc'd into s (freed by the caller on failure via free_names). */
static int parse_buffer(const uint8_t *buf, uint64_t len, ml_spec_t *s, char *err, size_t errsz)
{
    if (len < HEADER_BYTES || memcmp(buf, ML_MAGIC, 8))
        return err_fail(err, errsz, AVF_EFORMAT, "not an avface face model (bad magic%s)",
                        len < HEADER_BYTES ? ", file shorter than the header" : "");
    if (rd32(buf + H_VERSION) != ML_VERSION)
        return err_fail(err, errsz, AVF_EFORMAT, "model version %u, this program reads %u",
                        rd32(buf + H_VERSION), ML_VERSION);
    if (rd32(buf + H_HEADER_BYTES) != HEADER_BYTES || rd32(buf + H_NSEC) != N_SECTIONS)
        return err_fail(err, errsz, AVF_EFORMAT, "model header: header size %u / %u sections, "
                        "want %u / %u", rd32(buf + H_HEADER_BYTES), rd32(buf + H_NSEC),
                        HEADER_BYTES, N_SECTIONS);
    uint64_t fb = rd64(buf + H_FILE_BYTES);
    if (fb != len)
        return err_fail(err, errsz, AVF_EFORMAT,
                        "model is %llu bytes, header says %llu (truncated?)",
                        (unsigned long long)len, (unsigned long long)fb);
    uint64_t data_start = align_up(HEADER_BYTES + (uint64_t)N_SECTIONS * ENTRY_BYTES);
    if (len < data_start)
        return err_fail(err, errsz, AVF_EFORMAT, "model shorter than its section table");
    if (header_crc(buf, N_SECTIONS) != rd32(buf + H_HEADER_CRC))
        return err_fail(err, errsz, AVF_EFORMAT, "model header CRC mismatch (corrupt file)");
    read_header(buf, s);
    int rc = check_dims(s, err, errsz);
    if (rc)
        return rc;
    int seen[S_END] = {0};
    uint64_t sec_off[S_END] = {0}, sec_cnt[S_END] = {0};
    for (uint32_t i = 0; i < N_SECTIONS; i++) {
        const uint8_t *e = buf + HEADER_BYTES + i * ENTRY_BYTES;
        uint32_t id = rd32(e), elem = rd32(e + 4);
        uint64_t off = rd64(e + 8), cnt = rd64(e + 16);
        if (id < 1 || id >= S_END || seen[id])
            return err_fail(err, errsz, AVF_EFORMAT, "model section table: entry %u has %s id %u",
                            i, id >= 1 && id < S_END ? "repeated" : "unknown", id);
        seen[id] = 1;
        if ((int)elem != sec_info[id].elem)
            return err_fail(err, errsz, AVF_EFORMAT, "model section %s: element type %u, want %d",
                            sec_info[id].name, elem, sec_info[id].elem);
        if (off % ALIGN || off < data_start || off > len)
            return err_fail(err, errsz, AVF_EFORMAT, "model section %s: bad offset %llu",
                            sec_info[id].name, (unsigned long long)off);
        if (cnt > (len - off) / elem_size(elem))
            return err_fail(err, errsz, AVF_EFORMAT, "model section %s: %llu elements run past the "
                            "end of the file", sec_info[id].name, (unsigned long long)cnt);
        if (id != S_EXP_NAMES && id != S_REGION_NAMES && cnt != expected_count(s, id))
            return err_fail(err, errsz, AVF_EFORMAT,
                            "model section %s: %llu elements, the header implies %llu",
                            sec_info[id].name, (unsigned long long)cnt,
                            (unsigned long long)expected_count(s, id));
        sec_off[id] = off;
        sec_cnt[id] = cnt;
    }
    /* Sections must not overlap: sort-free check, each against every other (20 x 20). */
    for (int a = 1; a < S_END; a++)
        for (int b = a + 1; b < S_END; b++) {
            uint64_t ea = sec_off[a] + sec_cnt[a] * elem_size(sec_info[a].elem);
            uint64_t eb = sec_off[b] + sec_cnt[b] * elem_size(sec_info[b].elem);
            if (sec_cnt[a] && sec_cnt[b] && sec_off[a] < eb && sec_off[b] < ea)
                return err_fail(err, errsz, AVF_EFORMAT, "model sections %s and %s overlap",
                                sec_info[a].name, sec_info[b].name);
        }
    if (data_crc(buf, data_start, len) != rd32(buf + H_DATA_CRC))
        return err_fail(err, errsz, AVF_EFORMAT, "model data CRC mismatch (corrupt file)");
    for (int id = 1; id < S_END; id++) {
        void **p = sec_ptr(s, id);
        if (p)
            *p = sec_cnt[id] ? (void *)(buf + sec_off[id]) : NULL;
    }
    s->exp_names = calloc(s->n_exp + 1, sizeof *s->exp_names);
    s->region_names = calloc(s->n_regions + 1, sizeof *s->region_names);
    if (!s->exp_names || !s->region_names)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory loading the model");
    if ((rc = parse_names("expression names", (const char *)buf + sec_off[S_EXP_NAMES],
                          sec_cnt[S_EXP_NAMES], s->n_exp, s->exp_names, err, errsz)) ||
        (rc = parse_names("region names", (const char *)buf + sec_off[S_REGION_NAMES],
                          sec_cnt[S_REGION_NAMES], s->n_regions, s->region_names, err, errsz)))
        return rc;
    return check_contents(s, err, errsz);
}

uint64_t ml_file_size(const ml_spec_t *s)
{
    uint64_t pos = align_up(HEADER_BYTES + (uint64_t)N_SECTIONS * ENTRY_BYTES);
    for (int id = 1; id < S_END; id++) {
        uint64_t cnt = id == S_EXP_NAMES      ? names_bytes(s->exp_names, s->n_exp)
                       : id == S_REGION_NAMES ? names_bytes(s->region_names, s->n_regions)
                                              : expected_count(s, id);
        pos = align_up(pos + cnt * elem_size(sec_info[id].elem));
    }
    return pos;
}

/* Serialise spec into a new buffer of ml_file_size bytes. */
static int serialise(const ml_spec_t *s, uint8_t **out, uint64_t *out_len, char *err,
                     size_t errsz)
{
    int rc = check_dims(s, err, errsz);
    if (rc)
        return rc;
    for (uint32_t i = 0; i < s->n_exp; i++)
        if (!s->exp_names || !s->exp_names[i] || !valid_name(s->exp_names[i], strlen(s->exp_names[i])))
            return err_fail(err, errsz, AVF_EFORMAT, "expression name %u missing or invalid", i);
    for (uint32_t i = 0; i < s->n_regions; i++)
        if (!s->region_names || !s->region_names[i] ||
            !valid_name(s->region_names[i], strlen(s->region_names[i])))
            return err_fail(err, errsz, AVF_EFORMAT, "region name %u missing or invalid", i);
    uint64_t len = ml_file_size(s);
    if (len > SIZE_MAX / 2)
        return err_fail(err, errsz, AVF_ENOMEM, "model of %llu bytes is too large",
                        (unsigned long long)len);
    uint8_t *buf = calloc(1, (size_t)len);
    if (!buf)
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for a %llu-byte model",
                        (unsigned long long)len);
    memcpy(buf + H_MAGIC, ML_MAGIC, 8);
    wr32(buf + H_VERSION, ML_VERSION);
    wr32(buf + H_KIND, s->kind);
    wr32(buf + H_HEADER_BYTES, HEADER_BYTES);
    wr32(buf + H_NSEC, N_SECTIONS);
    wr64(buf + H_FILE_BYTES, len);
    wr32(buf + H_NV, s->n_vertices);
    wr32(buf + H_NTRI, s->n_triangles);
    wr32(buf + H_NUV, s->n_uvs);
    wr32(buf + H_NID, s->n_id);
    wr32(buf + H_NEXP, s->n_exp);
    wr32(buf + H_CORE_ID, s->core_id);
    wr32(buf + H_CORE_EXP, s->core_exp);
    wr32(buf + H_NNZ, s->exp_nnz);
    wr32(buf + H_NREG, s->n_regions);
    wr32(buf + H_NLMK, s->n_landmarks);
    wr32(buf + H_NCR, s->n_contour_right);
    wr32(buf + H_NCL, s->n_contour_left);
    wr32(buf + H_NMOUTH, s->n_mouth);
    wr32(buf + H_NRIGID, s->n_rigid);
    wr32(buf + H_NTRAIN, s->n_train_id);
    wr32(buf + H_NSRC, s->n_source);
    memcpy(buf + H_UNITS, s->units, 8);
    uint64_t data_start = align_up(HEADER_BYTES + (uint64_t)N_SECTIONS * ENTRY_BYTES);
    uint64_t pos = data_start;
    ml_spec_t *ms = (ml_spec_t *)s;
    for (int id = 1; id < S_END; id++) {
        uint8_t *e = buf + HEADER_BYTES + (id - 1) * ENTRY_BYTES;
        uint64_t cnt;
        if (id == S_EXP_NAMES || id == S_REGION_NAMES) {
            char **names = id == S_EXP_NAMES ? s->exp_names : s->region_names;
            uint32_t n = id == S_EXP_NAMES ? s->n_exp : s->n_regions;
            cnt = names_bytes(names, n);
            uint64_t q = pos;
            for (uint32_t i = 0; i < n; i++) {
                size_t l = strlen(names[i]) + 1;
                memcpy(buf + q, names[i], l);
                q += l;
            }
        } else {
            cnt = expected_count(s, id);
            const void *src = *sec_ptr(ms, id);
            if (cnt && !src) {
                free(buf);
                return err_fail(err, errsz, AVF_EFORMAT, "model section %s missing (%llu elements)",
                                sec_info[id].name, (unsigned long long)cnt);
            }
            if (cnt)
                memcpy(buf + pos, src, cnt * elem_size(sec_info[id].elem));
        }
        wr32(e, (uint32_t)id);
        wr32(e + 4, (uint32_t)sec_info[id].elem);
        wr64(e + 8, pos);
        wr64(e + 16, cnt);
        pos = align_up(pos + cnt * elem_size(sec_info[id].elem));
    }
    wr32(buf + H_DATA_CRC, data_crc(buf, data_start, len));
    wr32(buf + H_HEADER_CRC, header_crc(buf, N_SECTIONS));
    *out = buf;
    *out_len = len;
    return AVF_OK;
}

static void free_names(ml_spec_t *s)
{
    free(s->exp_names);
    free(s->region_names);
    s->exp_names = s->region_names = NULL;
}

int ml_write(const ml_spec_t *spec, const char *path, char *err, size_t errsz)
{
    uint8_t *buf = NULL;
    uint64_t len = 0;
    int rc = serialise(spec, &buf, &len, err, errsz);
    if (rc)
        return rc;
    /* Re-validate the bytes exactly as ml_load will, so a bad spec never reaches disk. */
    ml_spec_t chk;
    rc = parse_buffer(buf, len, &chk, err, errsz);
    free_names(&chk);
    if (rc) {
        free(buf);
        return rc;
    }
    size_t pl = strlen(path);
    char *tmp = malloc(pl + 16);
    if (!tmp) {
        free(buf);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    snprintf(tmp, pl + 16, "%s.tmp%d", path, (int)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f) {
        rc = err_fail(err, errsz, AVF_EIO, "cannot create '%s': %s", tmp, strerror(errno));
    } else {
        size_t w = fwrite(buf, 1, (size_t)len, f);
        int e1 = ferror(f), e2 = fclose(f);
        if (w != len || e1 || e2) {
            rc = err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", tmp, strerror(errno));
            unlink(tmp);
        } else if (rename(tmp, path)) {
            rc = err_fail(err, errsz, AVF_EIO, "cannot rename '%s' to '%s': %s", tmp, path,
                          strerror(errno));
            unlink(tmp);
        }
    }
    free(tmp);
    free(buf);
    return rc;
}

static int finish_load(ml_model_t *m, ml_model_t **out, char *err, size_t errsz)
{
    int rc = parse_buffer(m->data, m->len, &m->s, err, errsz);
    if (rc) {
        ml_free(m);
        *out = NULL;
        return rc;
    }
    *out = m;
    return AVF_OK;
}

int ml_load(const char *path, ml_model_t **out, char *err, size_t errsz)
{
    *out = NULL;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return err_fail(err, errsz, AVF_EIO, "cannot open '%s': %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) || !S_ISREG(st.st_mode)) {
        close(fd);
        return err_fail(err, errsz, AVF_EIO, "'%s' is not a regular file", path);
    }
    if ((uint64_t)st.st_size < HEADER_BYTES) {
        close(fd);
        return err_fail(err, errsz, AVF_EFORMAT, "'%s': not an avface face model (%lld bytes)",
                        path, (long long)st.st_size);
    }
    void *p = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
    close(fd);
    if (p == MAP_FAILED)
        return err_fail(err, errsz, AVF_EIO, "cannot map '%s': %s", path, strerror(errno));
    ml_model_t *m = calloc(1, sizeof *m);
    if (!m) {
        munmap(p, (size_t)st.st_size);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory");
    }
    m->data = p;
    m->len = (size_t)st.st_size;
    m->mapped = 1;
    char why[256];
    int rc = finish_load(m, out, why, sizeof why);
    if (rc)
        err_fail(err, errsz, rc, "'%s': %s", path, why);
    return rc;
}

int ml_load_buffer(const void *buf, size_t len, ml_model_t **out, char *err, size_t errsz)
{
    *out = NULL;
    ml_model_t *m = calloc(1, sizeof *m);
    size_t cap = (len + ALIGN) / ALIGN * ALIGN;
    uint8_t *d = m ? aligned_alloc(ALIGN, cap) : NULL;
    if (!d) {
        free(m);
        return err_fail(err, errsz, AVF_ENOMEM, "out of memory for a %zu-byte model", len);
    }
    memcpy(d, buf, len);
    m->data = d;
    m->len = len;
    return finish_load(m, out, err, errsz);
}

void ml_free(ml_model_t *m)
{
    if (!m)
        return;
    free_names(&m->s);
    if (m->mapped)
        munmap(m->data, m->len);
    else
        free(m->data);
    free(m);
}


int ml_save(const ml_model_t *m, const char *path, char *err, size_t errsz)
{
    return ml_write(&m->s, path, err, errsz);
}

void ml_spec_free(ml_spec_t *s)
{
    if (!s)
        return;
    if (s->exp_names)
        for (uint32_t i = 0; i < s->n_exp; i++)
            free(s->exp_names[i]);
    if (s->region_names)
        for (uint32_t i = 0; i < s->n_regions; i++)
            free(s->region_names[i]);
    free(s->exp_names);
    free(s->region_names);
    for (int id = 1; id < S_END; id++) {
        void **p = sec_ptr(s, id);
        if (p)
            free(*p);
    }
    memset(s, 0, sizeof *s);
}
