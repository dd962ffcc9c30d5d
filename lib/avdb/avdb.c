/* The audio-visual database file (paper Sec. 4.2; layout in schemas/avdb.md): an in-memory
 * builder that writes it, a loader that maps it read-only and validates every size, bound,
 * CRC and value before handing out row pointers into the mapping, and the K-nearest-neighbour
 * search of Sec. 5.3 over a_i or v_i (FLANN randomized KD-trees, or an exact linear scan).
 *
 * FLANN stores an index only through a file name (flann_save_index / flann_load_index), so the
 * index bytes go through an anonymous memory file (memfd, opened by FLANN as /proc/self/fd/N).
 * FLANN's loader trusts its input (a corrupt tree can make it read or search out of bounds),
 * so a stored index reaches FLANN only after its section CRC matched and its FLANN header
 * (element type, algorithm, rows, cols) agrees with the database.
 *
 * Version 2 files add section 11, index_vw: a weighted lip-vector index (avdb_vindex, for
 * lipregress --v-z-weight) built when the file was written, so that a colour-only pipeline
 * loads it instead of building it at start-up (issue 9: ~1.3 s of CPU at N = 204 433).
 * Version 1 files (10 sections) load as before; a file gets section 11 only when a weighted
 * index was asked for (avdb_builder_vindex), so shards and other files without it are written
 * exactly as before (version 1). */
#include "avdb/avdb.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <flann/flann.h>

#include "avdb/bytes.h"
#include "avdb/flann_check.h"
#include "util/clock.h"
#include "util/crc32.h"
#include "util/err.h"

/* ---- file layout (schemas/avdb.md) ------------------------------------------------------- */

enum {
    HDR_BYTES = 256,
    N_SECTIONS_V1 = 10, /* version 1: sections 1..10 */
    N_SECTIONS = 11,    /* version 2: and index_vw */
    SEC_ENTRY = 32,
    /* the first 64-byte boundary after the section table: 576 (version 1), 640 (version 2) */
    DATA_START_V1 = (HDR_BYTES + N_SECTIONS_V1 * SEC_ENTRY + 63) / 64 * 64,
    DATA_START_V2 = (HDR_BYTES + N_SECTIONS * SEC_ENTRY + 63) / 64 * 64,
    VW_HDR = 8,                        /* index_vw: u32 dim_v, u32 kept, then the weights */
    SENT_REC = 16 + AVDB_NAME_MAX + 1, /* u64 first, u64 count, char name[64] */
    FLANN_HDR = 80,                    /* FLANN 1.9 IndexHeaderStruct as written on x86-64 */
    KD_TREES = 4,
};

enum {
    SEC_EXP_NAMES = 1,
    SEC_SENTENCES,
    SEC_NOTES,
    SEC_T_US,
    SEC_SILENCE,
    SEC_A,
    SEC_V,
    SEC_W,
    SEC_INDEX_A,
    SEC_INDEX_V,
    SEC_INDEX_VW,
};

/* A file's section count and data start by its version (1 or 2). */
static int n_sections_of(uint32_t version) { return version == 2 ? N_SECTIONS : N_SECTIONS_V1; }
static uint64_t data_start_of(uint32_t version)
{
    return version == 2 ? DATA_START_V2 : DATA_START_V1;
}

#define AVDB_MAX_FRAMES 4000000u
#define AVDB_MAX_DIM 4096u

static const char *const sec_names[N_SECTIONS + 1] = {
    "", "exp_names", "sentences", "notes", "t_us", "silence", "a", "v", "w", "index_a", "index_v",
    "index_vw",
};

static void put_u32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static void put_u64(uint8_t *p, uint64_t v) { memcpy(p, &v, 8); }

/* A file descriptor for scratch bytes that never reach a directory: a memfd, or an unlinked
 * temporary file when memfd_create is unavailable. -1 on failure. */
static int scratch_fd(void)
{
    int fd = memfd_create("avdb-index", MFD_CLOEXEC);
    if (fd >= 0)
        return fd;
    const char *dir = getenv("TMPDIR");
    char path[4096];
    snprintf(path, sizeof path, "%s/avdb-index-XXXXXX", dir && *dir ? dir : "/tmp");
    fd = mkstemp(path);
    if (fd >= 0)
        unlink(path);
    return fd;
}

static int write_all(int fd, const void *p, size_t n)
{
    const uint8_t *b = p;
    while (n) {
        ssize_t w = write(fd, b, n > (1u << 30) ? (1u << 30) : n);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        b += w;
        n -= (size_t)w;
    }
    return 0;
}

/* checks < 0: parameters for building the trees; else for a search with that effort. */
static struct FLANNParameters kd_params(int checks)
{
    struct FLANNParameters p = DEFAULT_FLANN_PARAMETERS;
    p.algorithm = FLANN_INDEX_KDTREE;
    p.trees = KD_TREES;
    p.checks = checks;
    p.cores = 1; /* one query per call; callers parallelise across queries */
    p.sorted = 1;
    p.log_level = FLANN_LOG_NONE;
    /* FLANN's C API reseeds the process's rand() whenever a call's random_seed is > 0: no
     * call gets one, so the caller's rand() sequence is left alone. A seed would not make
     * the trees reproducible anyway: FLANN 1.9.2 shuffles each tree's points with
     * std::random_device. */
    p.random_seed = -1;
    return p;
}

/* The weighted lip-vector index's tree (avdb_vindex, Sec. 5.3's v-tree under lipregress
 * --v-z-weight): one FLANN_INDEX_KDTREE_SINGLE tree. Its build has no random choice (FLANN's
 * middle split: the node's widest dimension, cut at the middle of its box), so a tree built
 * over the same weighted copy with these parameters is the same tree whether it was built when
 * the file was written (section index_vw) or at start-up; eps is a search parameter only. */
static struct FLANNParameters single_params(void)
{
    struct FLANNParameters p = kd_params(-1);
    p.algorithm = FLANN_INDEX_KDTREE_SINGLE;
    p.leaf_max_size = 10;
    p.eps = AVDB_VINDEX_EPS;
    return p;
}

/* The components of a dv-float lip vector kept under weights wt (weight > 0): their indices
 * (comp) and scales sqrt(wt) (scale), either may be NULL. The number kept, or -1 when a weight
 * is not finite or negative (*bad = its component). */
static int vw_components(const float *wt, uint32_t dv, uint32_t *comp, float *scale,
                         uint32_t *bad)
{
    int dk = 0;
    for (uint32_t c = 0; c < dv; c++) {
        if (!isfinite(wt[c]) || wt[c] < 0) {
            *bad = c;
            return -1;
        }
        if (wt[c] > 0) {
            if (comp)
                comp[dk] = c;
            if (scale)
                scale[dk] = sqrtf(wt[c]);
            dk++;
        }
    }
    return dk;
}

/* out (n x dk floats) = v's rows' kept components, each times its scale: the weighted copy
 * both the stored and the start-up tree are built over (the same code: the same floats).
 * Returns the first row with a product that overflowed (a huge weight times a large but
 * finite v: the KD-tree must not see an infinity), or n when every value is finite. */
static uint64_t vw_copy(const float *v, uint64_t n, uint32_t dv, const uint32_t *comp,
                        const float *scale, uint32_t dk, float *out)
{
    for (uint64_t i = 0; i < n; i++) {
        const float *r = v + i * dv;
        float *o = out + i * dk, z = 0;
        for (uint32_t j = 0; j < dk; j++) {
            o[j] = scale[j] * r[comp[j]];
            z += o[j] - o[j]; /* 0, or NaN once a product is infinite */
        }
        if (z != 0)
            return i;
    }
    return n;
}

/* ---- builder ----------------------------------------------------------------------------- */

typedef struct {
    uint64_t first, count;
    char name[AVDB_NAME_MAX + 1];
} sentence_t;

struct avdb_builder {
    uint32_t dim_a, dim_v, n_exp;
    char **exp_names;
    uint64_t n, cap;
    int64_t *t_us;
    float *silence, *a, *v, *w;
    sentence_t *sent;
    uint32_t n_sent, sent_cap;
    int sent_open; /* the last sentence takes further frames */
    char *notes;
    size_t notes_len;
    float *vw; /* avdb_builder_vindex's weights (dim_v floats), or NULL: no index_vw */
};

static int check_name(const char *s, size_t max, int allow_empty)
{
    size_t n = strlen(s);
    if (n > max || (!allow_empty && n == 0))
        return -1;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)s[i] < 0x20 || (unsigned char)s[i] > 0x7e)
            return -1;
    return 0;
}

avdb_builder_t *avdb_builder_new(uint32_t dim_a, uint32_t dim_v, uint32_t n_exp,
                                 const char *const *exp_names, char *err, size_t errsz)
{
    if (!dim_a || !dim_v || !n_exp || dim_a > AVDB_MAX_DIM || dim_v > AVDB_MAX_DIM ||
        n_exp > AVDB_MAX_DIM) {
        err_set(err, errsz, "database dimensions dim_a %u, dim_v %u, n_exp %u out of range "
                "1..%u", dim_a, dim_v, n_exp, AVDB_MAX_DIM);
        return NULL;
    }
    if (!exp_names) {
        err_set(err, errsz, "no expression names given");
        return NULL;
    }
    for (uint32_t j = 0; j < n_exp; j++) {
        if (!exp_names[j] || check_name(exp_names[j], AVDB_NAME_MAX, 0)) {
            err_set(err, errsz, "expression name %u is empty, too long (> %d) or not printable "
                    "ASCII", j, AVDB_NAME_MAX);
            return NULL;
        }
        for (uint32_t k = 0; k < j; k++)
            if (!strcmp(exp_names[j], exp_names[k])) {
                err_set(err, errsz, "expression name '%s' given twice", exp_names[j]);
                return NULL;
            }
    }
    avdb_builder_t *b = calloc(1, sizeof *b);
    if (!b || !(b->exp_names = calloc(n_exp, sizeof *b->exp_names)) ||
        !(b->notes = calloc(1, 1))) {
        avdb_builder_free(b);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    b->dim_a = dim_a;
    b->dim_v = dim_v;
    b->n_exp = n_exp;
    for (uint32_t j = 0; j < n_exp; j++)
        if (!(b->exp_names[j] = strdup(exp_names[j]))) {
            avdb_builder_free(b);
            err_set(err, errsz, "out of memory");
            return NULL;
        }
    return b;
}

void avdb_builder_free(avdb_builder_t *b)
{
    if (!b)
        return;
    if (b->exp_names)
        for (uint32_t j = 0; j < b->n_exp; j++)
            free(b->exp_names[j]);
    free(b->exp_names);
    free(b->t_us);
    free(b->silence);
    free(b->a);
    free(b->v);
    free(b->w);
    free(b->sent);
    free(b->notes);
    free(b->vw);
    free(b);
}

static int push_sentence(avdb_builder_t *b, const char *name, char *err, size_t errsz)
{
    if (b->n_sent && b->sent[b->n_sent - 1].count == 0) {
        /* an empty sentence is renamed, not kept (the whole field written: the file's bytes
         * after the name's NUL are zeros, so the same inputs give the same file) */
        memset(b->sent[b->n_sent - 1].name, 0, sizeof b->sent[0].name);
        snprintf(b->sent[b->n_sent - 1].name, sizeof b->sent[0].name, "%s", name);
        b->sent_open = 1;
        return AVDB_OK;
    }
    if (b->n_sent == AVDB_MAX_FRAMES)
        return err_fail(err, errsz, AVDB_EARG, "more than %u sentences", AVDB_MAX_FRAMES);
    if (b->n_sent == b->sent_cap) {
        uint32_t cap = b->sent_cap ? 2 * b->sent_cap : 64;
        sentence_t *s = realloc(b->sent, (size_t)cap * sizeof *s);
        if (!s)
            return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (%u sentences)", cap);
        b->sent = s;
        b->sent_cap = cap;
    }
    sentence_t *s = &b->sent[b->n_sent++];
    s->first = b->n;
    s->count = 0;
    memset(s->name, 0, sizeof s->name);
    snprintf(s->name, sizeof s->name, "%s", name);
    b->sent_open = 1;
    return AVDB_OK;
}

int avdb_builder_sentence(avdb_builder_t *b, const char *name, char *err, size_t errsz)
{
    if (!name)
        name = "";
    if (check_name(name, AVDB_NAME_MAX, 1))
        return err_fail(err, errsz, AVDB_EARG,
                        "sentence name '%.80s' is longer than %d characters or not printable "
                        "ASCII", name, AVDB_NAME_MAX);
    return push_sentence(b, name, err, errsz);
}

static int reserve(avdb_builder_t *b, uint64_t need, char *err, size_t errsz)
{
    if (need > AVDB_MAX_FRAMES)
        return err_fail(err, errsz, AVDB_EARG, "more than %u frames in one database",
                        AVDB_MAX_FRAMES);
    if (need <= b->cap)
        return AVDB_OK;
    uint64_t cap = b->cap ? b->cap : 1024;
    while (cap < need)
        cap *= 2;
    if (cap > AVDB_MAX_FRAMES)
        cap = AVDB_MAX_FRAMES;
    int64_t *t = realloc(b->t_us, cap * sizeof *t);
    if (t)
        b->t_us = t;
    float *s = t ? realloc(b->silence, cap * sizeof *s) : NULL;
    if (s)
        b->silence = s;
    float *a = s ? realloc(b->a, cap * b->dim_a * sizeof *a) : NULL;
    if (a)
        b->a = a;
    float *v = a ? realloc(b->v, cap * b->dim_v * sizeof *v) : NULL;
    if (v)
        b->v = v;
    float *w = v ? realloc(b->w, cap * b->n_exp * sizeof *w) : NULL;
    if (!w)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (%llu frames)",
                        (unsigned long long)cap);
    b->w = w;
    b->cap = cap;
    return AVDB_OK;
}

static int all_finite(const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return 0;
    return 1;
}

int avdb_builder_add(avdb_builder_t *b, int64_t t_us, const float *a, float silence,
                     const float *v, const float *w, char *err, size_t errsz)
{
    if (!a || !v || !w)
        return err_fail(err, errsz, AVDB_EARG, "frame without a, v or w");
    if (!isfinite(silence) || !all_finite(a, b->dim_a) || !all_finite(v, b->dim_v) ||
        !all_finite(w, b->n_exp))
        return err_fail(err, errsz, AVDB_EARG, "frame at t = %lld us has a NaN or infinite "
                        "value", (long long)t_us);
    int rc = reserve(b, b->n + 1, err, errsz);
    if (rc)
        return rc;
    if (!b->sent_open && (rc = push_sentence(b, "", err, errsz)))
        return rc;
    uint64_t i = b->n++;
    b->t_us[i] = t_us;
    b->silence[i] = silence;
    memcpy(b->a + i * b->dim_a, a, b->dim_a * sizeof *a);
    memcpy(b->v + i * b->dim_v, v, b->dim_v * sizeof *v);
    memcpy(b->w + i * b->n_exp, w, b->n_exp * sizeof *w);
    b->sent[b->n_sent - 1].count++;
    return AVDB_OK;
}

int avdb_builder_add_db(avdb_builder_t *b, const avdb_t *db, char *err, size_t errsz)
{
    if (avdb_dim_a(db) != b->dim_a || avdb_dim_v(db) != b->dim_v || avdb_n_exp(db) != b->n_exp)
        return err_fail(err, errsz, AVDB_EARG,
                        "dimensions differ: dim_a %u, dim_v %u, n_exp %u here, %u, %u, %u in "
                        "the database added", b->dim_a, b->dim_v, b->n_exp, avdb_dim_a(db),
                        avdb_dim_v(db), avdb_n_exp(db));
    for (uint32_t j = 0; j < b->n_exp; j++)
        if (strcmp(b->exp_names[j], avdb_exp_name(db, j)))
            return err_fail(err, errsz, AVDB_EARG,
                            "expression %u is '%s' here but '%s' in the database added", j,
                            b->exp_names[j], avdb_exp_name(db, j));
    uint64_t n = avdb_n_frames(db);
    int rc = reserve(b, b->n + n, err, errsz);
    if (rc)
        return rc;
    for (uint32_t s = 0; s < avdb_n_sentences(db); s++) {
        uint64_t first, count;
        avdb_sentence(db, s, &first, &count);
        if ((rc = push_sentence(b, avdb_sentence_name(db, s), err, errsz)))
            return rc;
        uint64_t o = b->n;
        for (uint64_t i = 0; i < count; i++)
            b->t_us[o + i] = avdb_t_us(db, first + i);
        for (uint64_t i = 0; i < count; i++)
            b->silence[o + i] = avdb_silence(db, first + i);
        memcpy(b->a + o * b->dim_a, avdb_a(db, first), count * b->dim_a * sizeof(float));
        memcpy(b->v + o * b->dim_v, avdb_v(db, first), count * b->dim_v * sizeof(float));
        memcpy(b->w + o * b->n_exp, avdb_w(db, first), count * b->n_exp * sizeof(float));
        b->n += count;
        b->sent[b->n_sent - 1].count = count;
    }
    b->sent_open = 0; /* frames added next start a sentence of their own */
    return AVDB_OK;
}

int avdb_builder_note(avdb_builder_t *b, const char *text, char *err, size_t errsz)
{
    if (!text)
        return AVDB_OK;
    size_t n = strlen(text);
    if (b->notes_len + n > (16u << 20))
        return err_fail(err, errsz, AVDB_EARG, "notes longer than 16 MiB");
    char *p = realloc(b->notes, b->notes_len + n + 1);
    if (!p)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (notes)");
    memcpy(p + b->notes_len, text, n + 1);
    b->notes = p;
    b->notes_len += n;
    return AVDB_OK;
}

uint64_t avdb_builder_frames(const avdb_builder_t *b) { return b->n; }

int avdb_builder_vindex(avdb_builder_t *b, const float *wt, char *err, size_t errsz)
{
    if (!wt) {
        free(b->vw);
        b->vw = NULL;
        return AVDB_OK;
    }
    uint32_t bad = 0;
    int dk = vw_components(wt, b->dim_v, NULL, NULL, &bad);
    if (dk < 0)
        return err_fail(err, errsz, AVDB_EARG, "lip vector weight %u = %g: weights must be "
                        "finite and >= 0", bad, (double)wt[bad]);
    if (dk == 0)
        return err_fail(err, errsz, AVDB_EARG, "every lip vector weight is 0: nothing to "
                        "index");
    if (!b->vw && !(b->vw = malloc(sizeof(float) * b->dim_v)))
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    memcpy(b->vw, wt, sizeof(float) * b->dim_v);
    return AVDB_OK;
}

/* Build a FLANN index (parameters p) over rows x n x dim and return FLANN's serialised bytes
 * (malloc'd) after prefix bytes left for the caller (*len counts both). */
static int index_blob(const float *x, uint64_t n, uint32_t dim, struct FLANNParameters p,
                      size_t prefix, uint8_t **out, size_t *len, char *err, size_t errsz)
{
    *out = NULL;
    *len = 0;
    float speedup;
    flann_log_verbosity(FLANN_LOG_NONE);
    flann_index_t idx = flann_build_index((float *)x, (int)n, (int)dim, &speedup, &p);
    if (!idx)
        return err_fail(err, errsz, AVDB_ENOMEM, "FLANN could not build a KD-tree index over "
                        "%llu x %u values", (unsigned long long)n, dim);
    int fd = scratch_fd();
    if (fd < 0) {
        flann_free_index(idx, &p);
        return err_fail(err, errsz, AVDB_EIO, "cannot create a scratch file for the index: %s",
                        strerror(errno));
    }
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    int rc = flann_save_index(idx, path);
    flann_free_index(idx, &p);
    struct stat st;
    if (rc != 0 || fstat(fd, &st) || st.st_size < FLANN_HDR) {
        close(fd);
        return err_fail(err, errsz, AVDB_EIO, "FLANN could not save the KD-tree index");
    }
    uint8_t *buf = malloc(prefix + (size_t)st.st_size);
    if (!buf) {
        close(fd);
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (index of %lld bytes)",
                        (long long)st.st_size);
    }
    size_t got = 0;
    while (got < (size_t)st.st_size) {
        ssize_t r = pread(fd, buf + prefix + got, (size_t)st.st_size - got, (off_t)got);
        if (r <= 0) {
            if (r < 0 && errno == EINTR)
                continue;
            free(buf);
            close(fd);
            return err_fail(err, errsz, AVDB_EIO, "cannot read back the KD-tree index");
        }
        got += (size_t)r;
    }
    close(fd);
    *out = buf;
    *len = prefix + got;
    return AVDB_OK;
}

/* Section index_vw (schemas/avdb.md) for weights wt: u32 dim_v, u32 kept, dim_v f32 weights,
 * then FLANN's saved KD-tree-single index over the weighted copy of v (malloc'd). */
static int vw_section(const float *v, uint64_t n, uint32_t dv, const float *wt, uint8_t **out,
                      size_t *len, char *err, size_t errsz)
{
    uint32_t *comp = malloc(sizeof(uint32_t) * dv), bad = 0;
    float *scale = malloc(sizeof(float) * dv);
    if (!comp || !scale) {
        free(comp), free(scale);
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    }
    uint32_t dk = (uint32_t)vw_components(wt, dv, comp, scale, &bad); /* checked when set */
    float *x = n <= SIZE_MAX / sizeof(float) / dk ? malloc(sizeof(float) * dk * n) : NULL;
    if (!x) {
        free(comp), free(scale);
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (weighted lip vectors: %llu x "
                        "%u floats)", (unsigned long long)n, dk);
    }
    uint64_t bad_row = vw_copy(v, n, dv, comp, scale, dk, x);
    free(comp), free(scale);
    if (bad_row < n) {
        free(x);
        return err_fail(err, errsz, AVDB_EARG, "lip vector weights overflow frame %llu's "
                        "weighted lip vector", (unsigned long long)bad_row);
    }
    size_t prefix = VW_HDR + sizeof(float) * dv;
    int rc = index_blob(x, n, dk, single_params(), prefix, out, len, err, errsz);
    free(x);
    if (rc)
        return rc;
    put_u32(*out, dv);
    put_u32(*out + 4, dk);
    memcpy(*out + VW_HDR, wt, sizeof(float) * dv);
    return AVDB_OK;
}

/* The file: hdr's data_start bytes, then sections 1..n_sec at their offsets (zero padding
 * between), written to a temporary file beside path and renamed into place once complete. */
static int write_file(const char *path, const uint8_t *hdr, uint64_t data_start, int n_sec,
                      const uint64_t *offset, const uint64_t *size, const void *const *data,
                      char *err, size_t errsz)
{
    size_t pl = strlen(path);
    char *tmp = malloc(pl + 16);
    if (!tmp)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    snprintf(tmp, pl + 16, "%s.tmp.XXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        int rc = err_fail(err, errsz, AVDB_EIO, "cannot create %s: %s", tmp, strerror(errno));
        free(tmp);
        return rc;
    }
    static const uint8_t zeros[64];
    int bad = write_all(fd, hdr, data_start), rc = AVDB_OK;
    uint64_t pos = data_start;
    for (int s = 1; s <= n_sec && !bad; s++) {
        bad = write_all(fd, zeros, offset[s] - pos) || (size[s] && write_all(fd, data[s], size[s]));
        pos = offset[s] + size[s];
    }
    if (!bad)
        bad = fchmod(fd, 0644);
    if (close(fd))
        bad = 1;
    if (bad || rename(tmp, path)) {
        rc = err_fail(err, errsz, AVDB_EIO, "cannot write %s: %s", path, strerror(errno));
        unlink(tmp);
    }
    free(tmp);
    return rc;
}

typedef struct {
    uint64_t n;
    uint32_t dim_a, dim_v, n_exp, n_sent;
} dims_t;

/* A database file of the given version: the header and section table for sections 1..n
 * (data[s], size[s] bytes each; 64-byte aligned, zero padding between), then write_file. */
static int write_db(const char *path, uint32_t version, const dims_t *d,
                    const void *const *data, const uint64_t *size, char *err, size_t errsz)
{
    int n_sec = n_sections_of(version);
    uint64_t data_start = data_start_of(version);
    uint8_t hdr[DATA_START_V2];
    memset(hdr, 0, sizeof hdr);
    uint64_t off = data_start;
    uint64_t offset[N_SECTIONS + 1];
    for (int s = 1; s <= n_sec; s++) {
        offset[s] = off;
        uint8_t *e = hdr + HDR_BYTES + (s - 1) * SEC_ENTRY;
        put_u32(e, (uint32_t)s);
        put_u64(e + 8, off);
        put_u64(e + 16, size[s]);
        put_u32(e + 24, data[s] ? avf_crc32_update(0, data[s], size[s]) : avf_crc32(NULL, 0));
        off = (off + size[s] + 63) / 64 * 64;
    }
    uint64_t file_bytes = offset[n_sec] + size[n_sec];
    memcpy(hdr, AVDB_MAGIC, 8);
    put_u32(hdr + 8, version);
    put_u32(hdr + 12, HDR_BYTES);
    put_u32(hdr + 16, (uint32_t)n_sec);
    put_u64(hdr + 24, file_bytes);
    put_u64(hdr + 32, d->n);
    put_u32(hdr + 40, d->dim_a);
    put_u32(hdr + 44, d->dim_v);
    put_u32(hdr + 48, d->n_exp);
    put_u32(hdr + 52, d->n_sent);
    put_u32(hdr + 20, avf_crc32_update(0, hdr, data_start));
    return write_file(path, hdr, data_start, n_sec, offset, size, data, err, errsz);
}

int avdb_builder_write(const avdb_builder_t *b, const char *path, int with_index, char *err,
                       size_t errsz)
{
    /* Sentences actually holding frames (a trailing empty one is dropped). */
    uint32_t n_sent = b->n_sent;
    while (n_sent && b->sent[n_sent - 1].count == 0)
        n_sent--;

    size_t names_len = 0;
    for (uint32_t j = 0; j < b->n_exp; j++)
        names_len += strlen(b->exp_names[j]) + 1;
    uint8_t *names = malloc(names_len), *sents = calloc(n_sent ? n_sent : 1, SENT_REC);
    uint8_t *blob[3] = {NULL, NULL, NULL};
    size_t blob_len[3] = {0, 0, 0};
    int rc = AVDB_OK;
    /* version 2 (11 sections) only for a file with a weighted index: others as before */
    uint32_t version = with_index && b->n && b->vw ? 2 : 1;
    if (!names || !sents) {
        rc = err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
        goto out;
    }
    for (size_t j = 0, o = 0; j < b->n_exp; j++) {
        size_t l = strlen(b->exp_names[j]) + 1;
        memcpy(names + o, b->exp_names[j], l);
        o += l;
    }
    for (uint32_t s = 0; s < n_sent; s++) {
        put_u64(sents + (size_t)s * SENT_REC, b->sent[s].first);
        put_u64(sents + (size_t)s * SENT_REC + 8, b->sent[s].count);
        memcpy(sents + (size_t)s * SENT_REC + 16, b->sent[s].name, AVDB_NAME_MAX + 1);
    }
    if (with_index && b->n) {
        if ((rc = index_blob(b->a, b->n, b->dim_a, kd_params(-1), 0, &blob[0], &blob_len[0],
                             err, errsz)) ||
            (rc = index_blob(b->v, b->n, b->dim_v, kd_params(-1), 0, &blob[1], &blob_len[1],
                             err, errsz)))
            goto out;
        if (b->vw && (rc = vw_section(b->v, b->n, b->dim_v, b->vw, &blob[2], &blob_len[2], err,
                                      errsz)))
            goto out;
    }

    const void *data[N_SECTIONS + 1] = {
        NULL,   names,  sents,   b->notes, b->t_us, b->silence,
        b->a,   b->v,   b->w,    blob[0],  blob[1], blob[2],
    };
    uint64_t size[N_SECTIONS + 1] = {
        0,
        names_len,
        (uint64_t)n_sent * SENT_REC,
        b->notes_len + 1,
        b->n * 8,
        b->n * 4,
        b->n * b->dim_a * 4,
        b->n * b->dim_v * 4,
        b->n * b->n_exp * 4,
        blob_len[0],
        blob_len[1],
        blob_len[2],
    };
    const dims_t d = {b->n, b->dim_a, b->dim_v, b->n_exp, n_sent};
    rc = write_db(path, version, &d, data, size, err, errsz);
out:
    free(names);
    free(sents);
    free(blob[0]);
    free(blob[1]);
    free(blob[2]);
    return rc;
}

/* ---- loading ----------------------------------------------------------------------------- */

struct avdb {
    const uint8_t *map;
    size_t map_len;
    uint64_t n;
    uint32_t dim_a, dim_v, n_exp, n_sent;
    const char **exp_names;
    const uint8_t *sent; /* n_sent records of SENT_REC bytes */
    uint64_t *sent_first;
    const char *notes;
    const int64_t *t_us;
    const float *silence, *a, *v, *w;
    flann_index_t index[2];
    uint32_t version, n_sec; /* 1 and 10, or 2 and 11 */
    /* section index_vw, validated but not handed to FLANN: avdb_vindex_new loads its tree
     * over the weighted copy it makes (FLANN needs the data set beside the tree) */
    const float *vw_wt;      /* its weights (dim_v floats, in the mapping), or NULL */
    uint32_t vw_dk;          /* components kept (weight > 0) */
    const uint8_t *vw_blob;  /* FLANN's saved index */
    uint64_t vw_len;
};

void avdb_free(avdb_t *db)
{
    if (!db)
        return;
    struct FLANNParameters p = kd_params(32);
    for (int k = 0; k < 2; k++)
        if (db->index[k])
            flann_free_index(db->index[k], &p);
    free(db->exp_names);
    free(db->sent_first);
    if (db->map)
        munmap((void *)db->map, db->map_len);
    free(db);
}

/* Hand FLANN a stored index blob (CRC and header already checked) over data x (n x dim)
 * through a memfd: *out, or NULL when FLANN refused it. 0 or AVDB_EIO (what: the index's
 * name for the message). */
static int flann_from_blob(const uint8_t *blob, uint64_t len, const float *x, uint64_t n,
                           uint32_t dim, flann_index_t *out, const char *what, char *err,
                           size_t errsz)
{
    *out = NULL;
    int fd = scratch_fd();
    if (fd < 0)
        return err_fail(err, errsz, AVDB_EIO, "cannot create a scratch file for the index: %s",
                        strerror(errno));
    if (write_all(fd, blob, len)) {
        close(fd);
        return err_fail(err, errsz, AVDB_EIO, "cannot copy the %s index: %s", what,
                        strerror(errno));
    }
    char fdpath[64];
    snprintf(fdpath, sizeof fdpath, "/proc/self/fd/%d", fd);
    flann_log_verbosity(FLANN_LOG_NONE);
    *out = flann_load_index(fdpath, (float *)x, (int)n, (int)dim);
    close(fd);
    return AVDB_OK;
}

/* Hand FLANN a stored index (already CRC-checked) through a memfd; check its header first. */
static int load_index(avdb_t *db, int k, const uint8_t *blob, uint64_t len, const char *path,
                      char *err, size_t errsz)
{
    const float *x = k ? db->v : db->a;
    uint32_t dim = k ? db->dim_v : db->dim_a;
    const char *what = k ? "v" : "a";
    /* issue 12: the whole blob as FLANN's loader reads it (header, blocks, fields, trees) */
    char why[200];
    if (avdb_flann_check(blob, len, FLANN_INDEX_KDTREE, db->n, dim, NULL, NULL, why, sizeof why))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the %s index %s", path, what, why);
    int rc = flann_from_blob(blob, len, x, db->n, dim, &db->index[k], what, err, errsz);
    if (rc)
        return rc;
    if (!db->index[k])
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: FLANN rejected the stored %s index",
                        path, what);
    return AVDB_OK;
}

static int check_floats(const float *x, uint64_t n, const char *path, const char *what,
                        uint32_t dim, char *err, size_t errsz)
{
    for (uint64_t i = 0; i < n; i++)
        if (!isfinite(x[i]))
            return err_fail(err, errsz, AVDB_EFORMAT,
                            "%s: %s of frame %llu has a NaN or infinite value", path, what,
                            (unsigned long long)(i / dim));
    return AVDB_OK;
}

static int mul_ok(uint64_t a, uint64_t b, uint64_t *out)
{
    if (a && b > UINT64_MAX / a)
        return 0;
    *out = a * b;
    return 1;
}

/* The fixed header: magic, version, sizes, file length, header CRC, dimensions in range,
 * reserved bytes zero. Fills db->n, dim_a, dim_v, n_exp, n_sent. */
static int validate_header(avdb_t *db, const char *path, char *err, size_t errsz)
{
    const uint8_t *m = db->map;
    size_t len = db->map_len;
    if (len < DATA_START_V1 || memcmp(m, AVDB_MAGIC, 8))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: not an AV database (no %s magic)", path,
                        AVDB_MAGIC);
    uint32_t version = le32(m + 8);
    if (version != AVDB_VERSION && version != AVDB_VERSION_VW)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: database version %u, this program reads "
                        "versions %d and %d (rebuild it with avdb-build)", path, version,
                        AVDB_VERSION, AVDB_VERSION_VW);
    int n_sec = n_sections_of(version);
    if (le32(m + 12) != HDR_BYTES || le32(m + 16) != (uint32_t)n_sec)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: header size %u / %u sections, want %d / %d "
                        "(version %u)", path, le32(m + 12), le32(m + 16), HDR_BYTES,
                        n_sec, version);
    uint64_t file_bytes = le64(m + 24);
    if (file_bytes != len)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: truncated or padded: the header says %llu "
                        "bytes, the file has %zu", path, (unsigned long long)file_bytes, len);
    uint64_t data_start = data_start_of(version);
    if (len < data_start)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: %zu bytes is too short for a version %u "
                        "AV database (truncated?)", path, len, version);
    uint8_t hdr[DATA_START_V2];
    memcpy(hdr, m, data_start);
    put_u32(hdr + 20, 0);
    if (avf_crc32_update(0, hdr, data_start) != le32(m + 20))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: header CRC mismatch (corrupt file)", path);
    db->version = version;
    db->n_sec = (uint32_t)n_sec;
    db->n = le64(m + 32);
    db->dim_a = le32(m + 40);
    db->dim_v = le32(m + 44);
    db->n_exp = le32(m + 48);
    db->n_sent = le32(m + 52);
    if (db->n > AVDB_MAX_FRAMES || !db->dim_a || db->dim_a > AVDB_MAX_DIM || !db->dim_v ||
        db->dim_v > AVDB_MAX_DIM || !db->n_exp || db->n_exp > AVDB_MAX_DIM ||
        db->n_sent > db->n)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: sizes out of range: N %llu (<= %u), "
                        "dim_a %u, dim_v %u, n_exp %u (1..%u), %u sentences (<= N)", path,
                        (unsigned long long)db->n, AVDB_MAX_FRAMES, db->dim_a, db->dim_v,
                        db->n_exp, AVDB_MAX_DIM, db->n_sent);
    for (size_t i = 56; i < HDR_BYTES; i++)
        if (m[i])
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: reserved header byte %zu is not zero",
                            path, i);
    return AVDB_OK;
}

/* The section table: each section in order, 64-aligned, inside the file, of the size the
 * header implies where it is fixed, its CRC right. sec[s] and size[s] for s = 1..n_sec (the
 * caller zeroes those of sections a version 1 file does not have). */
static int validate_sections(avdb_t *db, const char *path, const uint8_t **sec, uint64_t *size,
                             char *err, size_t errsz)
{
    const uint8_t *m = db->map;
    size_t len = db->map_len;
    uint64_t want[N_SECTIONS + 1] = {0};
    want[SEC_SENTENCES] = (uint64_t)db->n_sent * SENT_REC;
    want[SEC_T_US] = db->n * 8;
    want[SEC_SILENCE] = db->n * 4;
    if (!mul_ok(db->n * 4, db->dim_a, &want[SEC_A]) || !mul_ok(db->n * 4, db->dim_v, &want[SEC_V]) ||
        !mul_ok(db->n * 4, db->n_exp, &want[SEC_W]))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: sizes overflow", path);
    uint64_t prev_end = data_start_of(db->version);
    for (int s = 1; s <= (int)db->n_sec; s++) {
        const uint8_t *e = m + HDR_BYTES + (s - 1) * SEC_ENTRY;
        uint64_t off = le64(e + 8), sz = le64(e + 16);
        if (le32(e) != (uint32_t)s || le32(e + 4) || le32(e + 28))
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: section table entry %d is not "
                            "section %d", path, s, s);
        if (off % 64 || off < prev_end || off > len || sz > len - off)
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: section %s (offset %llu, %llu bytes) "
                            "is misaligned, overlaps another or lies outside the %zu-byte file",
                            path, sec_names[s], (unsigned long long)off, (unsigned long long)sz,
                            len);
        int exact = s >= SEC_SENTENCES && s <= SEC_W && s != SEC_NOTES;
        if (exact && sz != want[s])
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: section %s has %llu bytes, the header "
                            "sizes need %llu", path, sec_names[s], (unsigned long long)sz,
                            (unsigned long long)want[s]);
        sec[s] = m + off;
        size[s] = sz;
        prev_end = off + sz;
        if (avf_crc32_update(0, sec[s], sz) != le32(e + 24))
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: section %s CRC mismatch (corrupt file)",
                            path, sec_names[s]);
    }
    return AVDB_OK;
}

/* Expression names: n_exp NUL-terminated printable names, unique, filling the section. */
static int validate_exp_names(avdb_t *db, const char *path, const uint8_t *sec, uint64_t size,
                              char *err, size_t errsz)
{
    db->exp_names = calloc(db->n_exp, sizeof *db->exp_names);
    if (!db->exp_names)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    uint64_t o = 0;
    for (uint32_t j = 0; j < db->n_exp; j++) {
        const char *nm = (const char *)sec + o;
        const void *nul = o < size
                              ? memchr(nm, 0, size - o)
                              : NULL;
        if (!nul || check_name(nm, AVDB_NAME_MAX, 0))
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: expression name %u is missing, empty, "
                            "too long or not printable", path, j);
        for (uint32_t k = 0; k < j; k++)
            if (!strcmp(nm, db->exp_names[k]))
                return err_fail(err, errsz, AVDB_EFORMAT, "%s: expression name '%s' twice", path,
                                nm);
        db->exp_names[j] = nm;
        o += strlen(nm) + 1;
    }
    if (o != size)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: %llu stray bytes after the expression "
                        "names", path, (unsigned long long)(size - o));
    return AVDB_OK;
}

/* Sentences: contiguous, non-empty, covering 0..N, printable names. Fills db->sent_first. */
static int validate_sentences(avdb_t *db, const char *path, const uint8_t *sec, char *err,
                              size_t errsz)
{
    db->sent = sec;
    db->sent_first = malloc(((size_t)db->n_sent + 1) * sizeof *db->sent_first);
    if (!db->sent_first)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    uint64_t next = 0;
    for (uint32_t s = 0; s < db->n_sent; s++) {
        const uint8_t *r = db->sent + (size_t)s * SENT_REC;
        uint64_t first = le64(r), count = le64(r + 8);
        const char *nm = (const char *)r + 16;
        if (first != next || count == 0 || count > db->n - first)
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: sentence %u (frames %llu + %llu) does "
                            "not follow the previous one or leaves the database", path, s,
                            (unsigned long long)first, (unsigned long long)count);
        if (!memchr(nm, 0, AVDB_NAME_MAX + 1) || check_name(nm, AVDB_NAME_MAX, 1))
            return err_fail(err, errsz, AVDB_EFORMAT, "%s: sentence %u's name is not a printable "
                            "NUL-terminated string", path, s);
        db->sent_first[s] = first;
        next = first + count;
    }
    db->sent_first[db->n_sent] = next;
    if (next != db->n)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the sentences cover %llu of %llu frames",
                        path, (unsigned long long)next, (unsigned long long)db->n);
    return AVDB_OK;
}

/* Section index_vw (version 2; empty = none): u32 dim_v (= the header's), u32 kept, dim_v
 * f32 weights (finite, >= 0, exactly kept of them > 0, kept >= 1), then a FLANN float
 * KD-tree-single index of N rows and kept columns. Its tree reaches FLANN only in
 * avdb_vindex_new, over the weighted copy it makes from v with these weights. */
static int validate_vw(avdb_t *db, const uint8_t *sec, uint64_t size, const char *path,
                       char *err, size_t errsz)
{
    if (!size)
        return AVDB_OK;
    uint64_t head = VW_HDR + 4 * (uint64_t)db->dim_v;
    if (db->n == 0 || size < head + FLANN_HDR || le32(sec) != db->dim_v)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the weighted lip vector index (section "
                        "index_vw, %llu bytes) is too short, over no frames or not for %u lip "
                        "vector components", path, (unsigned long long)size, db->dim_v);
    const float *wt = (const float *)(sec + VW_HDR); /* 4-byte aligned: sections are 64 */
    uint32_t bad = 0;
    int dk = vw_components(wt, db->dim_v, NULL, NULL, &bad);
    if (dk < 0)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the weighted lip vector index's weight %u "
                        "is %g (weights must be finite and >= 0)", path, bad, (double)wt[bad]);
    if (dk == 0 || (uint32_t)dk != le32(sec + 4))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the weighted lip vector index keeps %u "
                        "components, its weights %d (none = nothing indexed)", path,
                        le32(sec + 4), dk);
    /* the FLANN header here; the whole blob (issue 12) in avdb_vindex_new, the only place it
     * reaches FLANN, against the weighted copy its reordered data must equal */
    const uint8_t *blob = sec + head;
    if (memcmp(blob, "FLANN_INDEX_v1.1", 17) || le32(blob + 40) != FLANN_FLOAT32 ||
        le32(blob + 44) != FLANN_INDEX_KDTREE_SINGLE)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the weighted lip vector index is not a "
                        "FLANN float KD-tree-single index (FLANN_INDEX_v1.1)", path);
    if (le64(blob + 48) != db->n || le64(blob + 56) != (uint64_t)dk)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the weighted lip vector index covers "
                        "%llu x %llu values, the database and its weights need %llu x %d", path,
                        (unsigned long long)le64(blob + 48),
                        (unsigned long long)le64(blob + 56), (unsigned long long)db->n, dk);
    db->vw_wt = wt;
    db->vw_dk = (uint32_t)dk;
    db->vw_blob = blob;
    db->vw_len = size - head;
    return AVDB_OK;
}

static int validate(avdb_t *db, const char *path, char *err, size_t errsz)
{
    const uint8_t *sec[N_SECTIONS + 1] = {NULL};
    uint64_t size[N_SECTIONS + 1] = {0};
    int rc;
    if ((rc = validate_header(db, path, err, errsz)) ||
        (rc = validate_sections(db, path, sec, size, err, errsz)) ||
        (rc = validate_exp_names(db, path, sec[SEC_EXP_NAMES], size[SEC_EXP_NAMES], err,
                                 errsz)) ||
        (rc = validate_sentences(db, path, sec[SEC_SENTENCES], err, errsz)))
        return rc;
    /* notes: one NUL-terminated text */
    const char *notes = (const char *)sec[SEC_NOTES];
    if (!size[SEC_NOTES] || memchr(notes, 0, size[SEC_NOTES]) != notes + size[SEC_NOTES] - 1)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the notes are not one NUL-terminated text",
                        path);
    db->notes = notes;
    db->t_us = (const int64_t *)sec[SEC_T_US];
    db->silence = (const float *)sec[SEC_SILENCE];
    db->a = (const float *)sec[SEC_A];
    db->v = (const float *)sec[SEC_V];
    db->w = (const float *)sec[SEC_W];
    if ((rc = check_floats(db->silence, db->n, path, "silence", 1, err, errsz)) ||
        (rc = check_floats(db->a, db->n * db->dim_a, path, "a", db->dim_a, err, errsz)) ||
        (rc = check_floats(db->v, db->n * db->dim_v, path, "v", db->dim_v, err, errsz)) ||
        (rc = check_floats(db->w, db->n * db->n_exp, path, "w", db->n_exp, err, errsz)))
        return rc;
    /* indices: both or neither, and only over a non-empty database */
    if ((size[SEC_INDEX_A] == 0) != (size[SEC_INDEX_V] == 0) ||
        (db->n == 0 && size[SEC_INDEX_A]))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: one KD-tree index without the other, or "
                        "an index over no frames", path);
    if (size[SEC_INDEX_A] &&
        ((rc = load_index(db, 0, sec[SEC_INDEX_A], size[SEC_INDEX_A], path, err, errsz)) ||
         (rc = load_index(db, 1, sec[SEC_INDEX_V], size[SEC_INDEX_V], path, err, errsz))))
        return rc;
    return validate_vw(db, sec[SEC_INDEX_VW], size[SEC_INDEX_VW], path, err, errsz);
}

int avdb_load(const char *path, avdb_t **out, char *err, size_t errsz)
{
    *out = NULL;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return err_fail(err, errsz, AVDB_EIO, "cannot open %s: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) || !S_ISREG(st.st_mode)) {
        close(fd);
        return err_fail(err, errsz, AVDB_EIO, "%s is not a regular file", path);
    }
    if ((uint64_t)st.st_size < DATA_START_V1) {
        close(fd);
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: %lld bytes is too short for an AV "
                        "database (truncated?)", path, (long long)st.st_size);
    }
    void *map = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
    close(fd);
    if (map == MAP_FAILED)
        return err_fail(err, errsz, AVDB_EIO, "cannot map %s: %s", path, strerror(errno));
    avdb_t *db = calloc(1, sizeof *db);
    if (!db) {
        munmap(map, (size_t)st.st_size);
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    }
    db->map = map;
    db->map_len = (size_t)st.st_size;
    int rc = validate(db, path, err, errsz);
    if (rc) {
        avdb_free(db);
        return rc;
    }
    *out = db;
    return AVDB_OK;
}

/* ---- accessors --------------------------------------------------------------------------- */

uint64_t avdb_n_frames(const avdb_t *db) { return db->n; }
uint32_t avdb_dim_a(const avdb_t *db) { return db->dim_a; }
uint32_t avdb_dim_v(const avdb_t *db) { return db->dim_v; }
uint32_t avdb_n_exp(const avdb_t *db) { return db->n_exp; }
const char *avdb_exp_name(const avdb_t *db, uint32_t j)
{
    return j < db->n_exp ? db->exp_names[j] : "";
}
uint32_t avdb_n_sentences(const avdb_t *db) { return db->n_sent; }

void avdb_sentence(const avdb_t *db, uint32_t s, uint64_t *first, uint64_t *count)
{
    if (s >= db->n_sent) {
        *first = db->n;
        *count = 0;
        return;
    }
    *first = db->sent_first[s];
    *count = db->sent_first[s + 1] - db->sent_first[s];
}

const char *avdb_sentence_name(const avdb_t *db, uint32_t s)
{
    return s < db->n_sent ? (const char *)db->sent + (size_t)s * SENT_REC + 16 : "";
}

uint32_t avdb_sentence_of(const avdb_t *db, uint64_t i, uint64_t *first, uint64_t *end)
{
    if (!db->n_sent) {
        if (first)
            *first = 0;
        if (end)
            *end = 0;
        return 0;
    }
    if (i >= db->n)
        i = db->n - 1;
    uint32_t lo = 0, hi = db->n_sent - 1; /* largest s with sent_first[s] <= i */
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo + 1) / 2;
        if (db->sent_first[mid] <= i)
            lo = mid;
        else
            hi = mid - 1;
    }
    if (first)
        *first = db->sent_first[lo];
    if (end)
        *end = db->sent_first[lo + 1];
    return lo;
}

const char *avdb_notes(const avdb_t *db) { return db->notes; }
int avdb_has_index(const avdb_t *db) { return db->index[0] != NULL && db->index[1] != NULL; }
const float *avdb_vindex_weights(const avdb_t *db) { return db->vw_wt; }

int avdb_build_index(avdb_t *db, char *err, size_t errsz)
{
    if (avdb_has_index(db) || db->n == 0)
        return AVDB_OK;
    struct FLANNParameters p = kd_params(-1);
    float speedup;
    flann_log_verbosity(FLANN_LOG_NONE);
    for (int k = 0; k < 2; k++) {
        if (db->index[k])
            continue;
        db->index[k] = flann_build_index((float *)(k ? db->v : db->a), (int)db->n,
                                         (int)(k ? db->dim_v : db->dim_a), &speedup, &p);
        if (!db->index[k])
            return err_fail(err, errsz, AVDB_ENOMEM, "FLANN could not build the %s index",
                            k ? "v" : "a");
    }
    return AVDB_OK;
}

const float *avdb_a(const avdb_t *db, uint64_t i) { return db->a + i * db->dim_a; }
const float *avdb_v(const avdb_t *db, uint64_t i) { return db->v + i * db->dim_v; }
const float *avdb_w(const avdb_t *db, uint64_t i) { return db->w + i * db->n_exp; }
float avdb_silence(const avdb_t *db, uint64_t i) { return db->silence[i]; }
int64_t avdb_t_us(const avdb_t *db, uint64_t i)
{
    int64_t t;
    memcpy(&t, db->t_us + i, sizeof t);
    return t;
}

/* ---- nearest neighbours ------------------------------------------------------------------ */

static float dist2_of(const float *x, const float *q, uint32_t dim)
{
    float s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    uint32_t j = 0;
    for (; j + 4 <= dim; j += 4) {
        float d0 = x[j] - q[j], d1 = x[j + 1] - q[j + 1], d2 = x[j + 2] - q[j + 2],
              d3 = x[j + 3] - q[j + 3];
        s0 += d0 * d0;
        s1 += d1 * d1;
        s2 += d2 * d2;
        s3 += d3 * d3;
    }
    for (; j < dim; j++) {
        float d = x[j] - q[j];
        s0 += d * d;
    }
    return (s0 + s1) + (s2 + s3);
}

/* max-heap on (dist, idx) held in idx[]/d[] */
static int worse(float da, uint64_t ia, float db, uint64_t ib)
{
    return da > db || (da == db && ia > ib);
}

/* Exchange heap entries a and b. */
static void swap_entries(uint64_t *idx, float *d, int a, int b)
{
    float td = d[a];
    d[a] = d[b];
    d[b] = td;
    uint64_t ti = idx[a];
    idx[a] = idx[b];
    idx[b] = ti;
}

static void sift_down(uint64_t *idx, float *d, int n, int i)
{
    for (;;) {
        int l = 2 * i + 1, r = l + 1, m = i;
        if (l < n && worse(d[l], idx[l], d[m], idx[m]))
            m = l;
        if (r < n && worse(d[r], idx[r], d[m], idx[m]))
            m = r;
        if (m == i)
            return;
        swap_entries(idx, d, i, m);
        i = m;
    }
}

static int knn_exact(const float *x, uint64_t n, uint32_t dim, const float *q, int k,
                     uint64_t *idx, float *d)
{
    int h = 0;
    for (uint64_t i = 0; i < n; i++) {
        float di = dist2_of(x + i * dim, q, dim);
        if (h < k) {
            /* sift up */
            int c = h++;
            idx[c] = i;
            d[c] = di;
            while (c > 0) {
                int p = (c - 1) / 2;
                if (!worse(d[c], idx[c], d[p], idx[p]))
                    break;
                swap_entries(idx, d, c, p);
                c = p;
            }
        } else if (worse(d[0], idx[0], di, i)) {
            d[0] = di;
            idx[0] = i;
            sift_down(idx, d, h, 0);
        }
    }
    /* heap sort: the worst goes to the end */
    for (int e = h - 1; e > 0; e--) {
        float td = d[0];
        d[0] = d[e];
        d[e] = td;
        uint64_t ti = idx[0];
        idx[0] = idx[e];
        idx[e] = ti;
        sift_down(idx, d, e, 0);
    }
    return h;
}

/* The k (1..n) nearest of q in a FLANN index over n rows: their row numbers and squared
 * distances, nearest first, FLANN's empty slots (-1, or a row out of range) dropped; the number
 * found, or a negative AVDB_E* with "FLANN search failed<what>" in err. */
static int flann_knn(flann_index_t index, struct FLANNParameters *p, const float *q, int k,
                     uint64_t n, uint64_t *idx, float *dist2, const char *what, char *err,
                     size_t errsz)
{
    int stack_idx[256];
    int *ii = k <= 256 ? stack_idx : malloc((size_t)k * sizeof *ii);
    if (!ii)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (k = %d)", k);
    for (int j = 0; j < k; j++)
        ii[j] = -1;
    int rc = flann_find_nearest_neighbors_index(index, (float *)q, 1, ii, dist2, k, p);
    int found = 0;
    if (rc == 0)
        for (int j = 0; j < k; j++)
            if (ii[j] >= 0 && (uint64_t)ii[j] < n) {
                idx[found] = (uint64_t)ii[j];
                dist2[found] = dist2[j];
                found++;
            }
    if (ii != stack_idx)
        free(ii);
    if (rc != 0)
        return err_fail(err, errsz, AVDB_EARG, "FLANN search failed%s", what);
    return found;
}

int avdb_knn(const avdb_t *db, int key, const float *q, int k, int checks, uint64_t *idx,
             float *dist2, char *err, size_t errsz)
{
    if (key != AVDB_KEY_A && key != AVDB_KEY_V)
        return err_fail(err, errsz, AVDB_EARG, "unknown key %d (AVDB_KEY_A or AVDB_KEY_V)", key);
    if (k < 0 || !q || (k && (!idx || !dist2)))
        return err_fail(err, errsz, AVDB_EARG, "bad k-NN arguments (k = %d)", k);
    if ((uint64_t)k > db->n)
        k = (int)db->n;
    if (k == 0)
        return 0;
    const float *x = key == AVDB_KEY_A ? db->a : db->v;
    uint32_t dim = key == AVDB_KEY_A ? db->dim_a : db->dim_v;
    if (checks <= 0)
        return knn_exact(x, db->n, dim, q, k, idx, dist2);
    flann_index_t index = db->index[key];
    if (!index)
        return err_fail(err, errsz, AVDB_EARG, "the database has no KD-tree index (rebuild it "
                        "with avdb-build --merge, or search with checks <= 0)");
    struct FLANNParameters p = kd_params(checks);
    return flann_knn(index, &p, q, k, db->n, idx, dist2, "", err, errsz);
}

/* ---- the weighted lip-vector index --------------------------------------------------------- */

struct avdb_vindex {
    const avdb_t *db;
    uint32_t dk;       /* components kept (weight > 0) */
    uint32_t *comp;    /* their indices in v */
    float *scale;      /* sqrt of their weights */
    float *x;          /* N x dk: the weighted copy */
    float *q;          /* the query, weighted (dk floats) */
    flann_index_t tree;
    int stored;        /* the tree came from the database's section index_vw */
    double setup_s;    /* CPU seconds avdb_vindex_new took */
};

void avdb_vindex_free(avdb_vindex_t *x)
{
    if (!x)
        return;
    if (x->tree) {
        struct FLANNParameters p = single_params();
        flann_free_index(x->tree, &p);
    }
    free(x->comp), free(x->scale), free(x->x), free(x->q);
    free(x);
}

/* A buffer of n bytes (free() frees it) in transparent huge pages where the kernel offers them
 * (THP "madvise" mode): the weighted copy is 80 MB at N = 204 433, and touching it 4 KiB page by
 * page cost more than the copy itself (~20 000 page faults, 0.2 s of CPU on this VM). */
static void *big_alloc(size_t n)
{
    enum { HUGE = 2u << 20 };
    if (n < 4 * (size_t)HUGE)
        return malloc(n);
    void *p = NULL;
    size_t len = (n + HUGE - 1) / HUGE * HUGE;
    if (posix_memalign(&p, HUGE, len))
        return NULL;
    madvise(p, len, MADV_HUGEPAGE); /* a hint: without THP, plain pages */
    return p;
}

static float max_weight(const float *wt, uint32_t dv)
{
    float m = 0;
    for (uint32_t c = 0; c < dv; c++)
        m = fmaxf(m, wt[c]);
    return m;
}

/* CPU time of the calling thread (FLANN builds and loads on it). */
/* The database's stored weighted index (section index_vw) serves weights wt when they are the
 * ones it was built for, float for float (== also takes -0 for 0: both leave the component
 * out, as the build did). Any other weights get a tree built here. */
static int vw_matches(const avdb_t *db, const float *wt)
{
    if (!db->vw_wt)
        return 0;
    for (uint32_t c = 0; c < db->dim_v; c++)
        if (db->vw_wt[c] != wt[c])
            return 0;
    return 1;
}

avdb_vindex_t *avdb_vindex_new(const avdb_t *db, const float *wt, int with_tree, char *err,
                               size_t errsz)
{
    double t0 = avf_thread_cpu_s();
    if (!db || !wt) {
        err_set(err, errsz, "avdb_vindex_new: NULL database or weights");
        return NULL;
    }
    uint32_t dv = db->dim_v, bad = 0;
    int kept = vw_components(wt, dv, NULL, NULL, &bad);
    if (kept < 0) {
        err_set(err, errsz, "lip vector weight %u = %g: weights must be finite and >= 0", bad,
                (double)wt[bad]);
        return NULL;
    }
    uint32_t dk = (uint32_t)kept;
    if (dk == 0 || db->n == 0) {
        err_set(err, errsz, dk ? "the database has no frames"
                               : "every lip vector weight is 0: nothing to search by");
        return NULL;
    }
    avdb_vindex_t *x = calloc(1, sizeof *x);
    if (!x) {
        err_set(err, errsz, "out of memory (lip vector index)");
        return NULL;
    }
    x->db = db, x->dk = dk;
    x->comp = malloc(sizeof(uint32_t) * dk);
    x->scale = malloc(sizeof(float) * dk);
    x->q = malloc(sizeof(float) * dk);
    x->x = db->n <= SIZE_MAX / sizeof(float) / dk ? big_alloc(sizeof(float) * dk * db->n) : NULL;
    if (!x->comp || !x->scale || !x->q || !x->x) {
        avdb_vindex_free(x);
        err_set(err, errsz, "out of memory (lip vector index: %llu x %u floats)",
                (unsigned long long)db->n, dk);
        return NULL;
    }
    vw_components(wt, dv, x->comp, x->scale, &bad);
    /* the weighted copy exists either way: FLANN's tree indexes it, the exact scan reads it */
    uint64_t bad_row = vw_copy(db->v, db->n, dv, x->comp, x->scale, dk, x->x);
    if (bad_row < db->n) {
        avdb_vindex_free(x);
        err_set(err, errsz, "lip vector weights overflow frame %llu's weighted lip vector (a "
                "weight up to %g)", (unsigned long long)bad_row, (double)max_weight(wt, dv));
        return NULL;
    }
    if (with_tree && vw_matches(db, wt)) {
        /* issue 9: the tree the file was written with (the same deterministic build over the
         * same copy, section index_vw) loads in a fraction of the build's time; validated in
         * avdb_load: CRC, weights, FLANN header rows N and cols dk; here the whole blob as
         * FLANN's loader reads it (issue 12), its reordered data = this copy bit for bit */
        char why[200];
        if (avdb_flann_check(db->vw_blob, db->vw_len, FLANN_INDEX_KDTREE_SINGLE, db->n, dk, x->x,
                             NULL, why, sizeof why)) {
            avdb_vindex_free(x);
            err_set(err, errsz, "the database's stored weighted lip vector index %s (section "
                    "index_vw; rebuild the database with avdb-build --merge)", why);
            return NULL;
        }
        if (flann_from_blob(db->vw_blob, db->vw_len, x->x, db->n, dk, &x->tree,
                            "weighted lip vector", err, errsz)) {
            avdb_vindex_free(x);
            return NULL;
        }
        if (!x->tree) {
            avdb_vindex_free(x);
            err_set(err, errsz, "FLANN rejected the database's stored weighted lip vector index "
                    "(section index_vw; rebuild the database with avdb-build --merge)");
            return NULL;
        }
        x->stored = 1;
    } else if (with_tree) {
        struct FLANNParameters p = single_params();
        float speedup;
        flann_log_verbosity(FLANN_LOG_NONE);
        x->tree = flann_build_index(x->x, (int)db->n, (int)dk, &speedup, &p);
        if (!x->tree) {
            avdb_vindex_free(x);
            err_set(err, errsz, "FLANN could not build the weighted lip vector index");
            return NULL;
        }
    }
    x->setup_s = avf_thread_cpu_s() - t0;
    return x;
}

int avdb_vindex_stored(const avdb_vindex_t *x) { return x && x->stored; }
int avdb_vindex_has_tree(const avdb_vindex_t *x) { return x && x->tree; }
double avdb_vindex_setup_s(const avdb_vindex_t *x) { return x ? x->setup_s : 0; }

int avdb_write_vindex(const avdb_t *db, const float *wt, const char *note, const char *path,
                      char *err, size_t errsz)
{
    uint32_t bad = 0;
    int dk = wt ? vw_components(wt, db->dim_v, NULL, NULL, &bad) : -1;
    if (dk <= 0 || db->n == 0)
        return err_fail(err, errsz, AVDB_EARG, !wt ? "no weights given"
                        : dk < 0 ? "a lip vector weight is not finite or is negative"
                        : dk == 0 ? "every lip vector weight is 0: nothing to index"
                                  : "the database has no frames");
    /* sections 1..10 as the file has them (validated at load), the notes extended */
    const void *data[N_SECTIONS + 1] = {NULL};
    uint64_t size[N_SECTIONS + 1] = {0};
    for (int s = 1; s <= N_SECTIONS_V1; s++) {
        const uint8_t *e = db->map + HDR_BYTES + (s - 1) * SEC_ENTRY;
        data[s] = db->map + le64(e + 8);
        size[s] = le64(e + 16);
    }
    size_t nl = strlen(db->notes), al = note ? strlen(note) : 0;
    char *notes = malloc(nl + al + 1);
    uint8_t *vw = NULL;
    size_t vw_len = 0;
    if (!notes)
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
    memcpy(notes, db->notes, nl);
    memcpy(notes + nl, note ? note : "", al + 1);
    data[SEC_NOTES] = notes;
    size[SEC_NOTES] = nl + al + 1;
    int rc = vw_section(db->v, db->n, db->dim_v, wt, &vw, &vw_len, err, errsz);
    if (!rc) {
        data[SEC_INDEX_VW] = vw;
        size[SEC_INDEX_VW] = vw_len;
        const dims_t d = {db->n, db->dim_a, db->dim_v, db->n_exp, db->n_sent};
        rc = write_db(path, AVDB_VERSION_VW, &d, data, size, err, errsz);
    }
    free(notes);
    free(vw);
    return rc;
}

int avdb_vindex_knn(avdb_vindex_t *x, const float *q, int k, int exact, uint64_t *idx,
                    float *dist2, char *err, size_t errsz)
{
    if (!x || k < 0 || !q || (k && (!idx || !dist2)))
        return err_fail(err, errsz, AVDB_EARG, "bad k-NN arguments (k = %d)", k);
    if ((uint64_t)k > x->db->n)
        k = (int)x->db->n;
    if (k == 0)
        return 0;
    for (uint32_t j = 0; j < x->dk; j++)
        x->q[j] = x->scale[j] * q[x->comp[j]];
    if (exact || !x->tree)
        return knn_exact(x->x, x->db->n, x->dk, x->q, k, idx, dist2);
    struct FLANNParameters p = single_params();
    return flann_knn(x->tree, &p, x->q, k, x->db->n, idx, dist2, " (weighted lip vectors)", err,
                     errsz);
}
