/* The audio-visual database file (paper Sec. 4.2; layout in schemas/avdb.md): an in-memory
 * builder that writes it, a loader that maps it read-only and validates every size, bound,
 * CRC and value before handing out row pointers into the mapping, and the K-nearest-neighbour
 * search of Sec. 5.3 over a_i or v_i (FLANN randomized KD-trees, or an exact linear scan).
 *
 * FLANN stores an index only through a file name (flann_save_index / flann_load_index), so the
 * index bytes go through an anonymous memory file (memfd, opened by FLANN as /proc/self/fd/N).
 * FLANN's loader trusts its input (a corrupt tree can make it read or search out of bounds),
 * so a stored index reaches FLANN only after its section CRC matched and its FLANN header
 * (element type, algorithm, rows, cols) agrees with the database. */
#include "avdb/avdb.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <flann/flann.h>

#include "util/crc32.h"
#include "util/err.h"

/* ---- file layout (schemas/avdb.md) ------------------------------------------------------- */

enum {
    HDR_BYTES = 256,
    N_SECTIONS = 10,
    SEC_ENTRY = 32,
    TABLE_END = HDR_BYTES + N_SECTIONS * SEC_ENTRY,
    DATA_START = (TABLE_END + 63) / 64 * 64,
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
};

#define AVDB_MAX_FRAMES 4000000u
#define AVDB_MAX_DIM 4096u

static const char *const sec_names[N_SECTIONS + 1] = {
    "", "exp_names", "sentences", "notes", "t_us", "silence", "a", "v", "w", "index_a", "index_v",
};

static void put_u32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static void put_u64(uint8_t *p, uint64_t v) { memcpy(p, &v, 8); }
static uint32_t get_u32(const uint8_t *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}
static uint64_t get_u64(const uint8_t *p)
{
    uint64_t v;
    memcpy(&v, p, 8);
    return v;
}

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

/* Build a KD-tree index over rows x n x dim and return FLANN's serialised bytes (malloc'd). */
static int index_blob(const float *x, uint64_t n, uint32_t dim, uint8_t **out, size_t *len,
                      char *err, size_t errsz)
{
    *out = NULL;
    *len = 0;
    struct FLANNParameters p = kd_params(-1);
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
    uint8_t *buf = malloc((size_t)st.st_size);
    if (!buf) {
        close(fd);
        return err_fail(err, errsz, AVDB_ENOMEM, "out of memory (index of %lld bytes)",
                        (long long)st.st_size);
    }
    size_t got = 0;
    while (got < (size_t)st.st_size) {
        ssize_t r = pread(fd, buf + got, (size_t)st.st_size - got, (off_t)got);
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
    *len = got;
    return AVDB_OK;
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
    uint8_t *blob[2] = {NULL, NULL};
    size_t blob_len[2] = {0, 0};
    int rc = AVDB_OK;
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
        if ((rc = index_blob(b->a, b->n, b->dim_a, &blob[0], &blob_len[0], err, errsz)) ||
            (rc = index_blob(b->v, b->n, b->dim_v, &blob[1], &blob_len[1], err, errsz)))
            goto out;
    }

    const void *data[N_SECTIONS + 1] = {
        NULL, names, sents, b->notes, b->t_us, b->silence, b->a, b->v, b->w, blob[0], blob[1],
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
    };
    uint8_t hdr[DATA_START];
    memset(hdr, 0, sizeof hdr);
    uint64_t off = DATA_START;
    uint64_t offset[N_SECTIONS + 1];
    for (int s = 1; s <= N_SECTIONS; s++) {
        offset[s] = off;
        uint8_t *e = hdr + HDR_BYTES + (s - 1) * SEC_ENTRY;
        put_u32(e, (uint32_t)s);
        put_u64(e + 8, off);
        put_u64(e + 16, size[s]);
        put_u32(e + 24, data[s] ? avf_crc32_update(0, data[s], size[s]) : avf_crc32(NULL, 0));
        off = (off + size[s] + 63) / 64 * 64;
    }
    uint64_t file_bytes = offset[N_SECTIONS] + size[N_SECTIONS];
    memcpy(hdr, AVDB_MAGIC, 8);
    put_u32(hdr + 8, AVDB_VERSION);
    put_u32(hdr + 12, HDR_BYTES);
    put_u32(hdr + 16, N_SECTIONS);
    put_u64(hdr + 24, file_bytes);
    put_u64(hdr + 32, b->n);
    put_u32(hdr + 40, b->dim_a);
    put_u32(hdr + 44, b->dim_v);
    put_u32(hdr + 48, b->n_exp);
    put_u32(hdr + 52, n_sent);
    put_u32(hdr + 20, avf_crc32_update(0, hdr, DATA_START));

    /* A temporary file beside the target, renamed into place once complete. */
    size_t pl = strlen(path);
    char *tmp = malloc(pl + 16);
    if (!tmp) {
        rc = err_fail(err, errsz, AVDB_ENOMEM, "out of memory");
        goto out;
    }
    snprintf(tmp, pl + 16, "%s.tmp.XXXXXX", path);
    int fd = mkstemp(tmp);
    if (fd < 0) {
        rc = err_fail(err, errsz, AVDB_EIO, "cannot create %s: %s", tmp, strerror(errno));
        free(tmp);
        goto out;
    }
    static const uint8_t zeros[64];
    int bad = write_all(fd, hdr, sizeof hdr);
    uint64_t pos = DATA_START;
    for (int s = 1; s <= N_SECTIONS && !bad; s++) {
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
out:
    free(names);
    free(sents);
    free(blob[0]);
    free(blob[1]);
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

/* Hand FLANN a stored index (already CRC-checked) through a memfd; check its header first. */
static int load_index(avdb_t *db, int k, const uint8_t *blob, uint64_t len, const char *path,
                      char *err, size_t errsz)
{
    const float *x = k ? db->v : db->a;
    uint32_t dim = k ? db->dim_v : db->dim_a;
    const char *what = k ? "v" : "a";
    if (len < FLANN_HDR || memcmp(blob, "FLANN_INDEX_v1.", 15) ||
        get_u32(blob + 40) != FLANN_FLOAT32 || get_u32(blob + 44) != FLANN_INDEX_KDTREE)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the %s index is not a FLANN float "
                        "KD-tree index", path, what);
    if (get_u64(blob + 48) != db->n || get_u64(blob + 56) != dim)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: the %s index covers %llu x %llu values, "
                        "the database has %llu x %u", path, what,
                        (unsigned long long)get_u64(blob + 48),
                        (unsigned long long)get_u64(blob + 56), (unsigned long long)db->n, dim);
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
    db->index[k] = flann_load_index(fdpath, (float *)x, (int)db->n, (int)dim);
    close(fd);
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
    if (len < DATA_START || memcmp(m, AVDB_MAGIC, 8))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: not an AV database (no %s magic)", path,
                        AVDB_MAGIC);
    uint32_t version = get_u32(m + 8);
    if (version != AVDB_VERSION)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: database version %u, this program reads "
                        "version %d (rebuild it with avdb-build)", path, version, AVDB_VERSION);
    if (get_u32(m + 12) != HDR_BYTES || get_u32(m + 16) != N_SECTIONS)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: header size %u / %u sections, want %d / %d",
                        path, get_u32(m + 12), get_u32(m + 16), HDR_BYTES, N_SECTIONS);
    uint64_t file_bytes = get_u64(m + 24);
    if (file_bytes != len)
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: truncated or padded: the header says %llu "
                        "bytes, the file has %zu", path, (unsigned long long)file_bytes, len);
    uint8_t hdr[DATA_START];
    memcpy(hdr, m, DATA_START);
    put_u32(hdr + 20, 0);
    if (avf_crc32_update(0, hdr, DATA_START) != get_u32(m + 20))
        return err_fail(err, errsz, AVDB_EFORMAT, "%s: header CRC mismatch (corrupt file)", path);
    db->n = get_u64(m + 32);
    db->dim_a = get_u32(m + 40);
    db->dim_v = get_u32(m + 44);
    db->n_exp = get_u32(m + 48);
    db->n_sent = get_u32(m + 52);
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
 * header implies where it is fixed, its CRC right. sec[s] and size[s] for s = 1..N_SECTIONS. */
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
    uint64_t prev_end = DATA_START;
    for (int s = 1; s <= N_SECTIONS; s++) {
        const uint8_t *e = m + HDR_BYTES + (s - 1) * SEC_ENTRY;
        uint64_t off = get_u64(e + 8), sz = get_u64(e + 16);
        if (get_u32(e) != (uint32_t)s || get_u32(e + 4) || get_u32(e + 28))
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
        if (avf_crc32_update(0, sec[s], sz) != get_u32(e + 24))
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
        uint64_t first = get_u64(r), count = get_u64(r + 8);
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

static int validate(avdb_t *db, const char *path, char *err, size_t errsz)
{
    const uint8_t *sec[N_SECTIONS + 1];
    uint64_t size[N_SECTIONS + 1];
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
    return AVDB_OK;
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
    if ((uint64_t)st.st_size < DATA_START) {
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
};

static struct FLANNParameters single_params(void)
{
    struct FLANNParameters p = kd_params(-1);
    p.algorithm = FLANN_INDEX_KDTREE_SINGLE;
    p.leaf_max_size = 10;
    p.eps = AVDB_VINDEX_EPS;
    return p;
}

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

avdb_vindex_t *avdb_vindex_new(const avdb_t *db, const float *wt, int with_tree, char *err,
                               size_t errsz)
{
    if (!db || !wt) {
        err_set(err, errsz, "avdb_vindex_new: NULL database or weights");
        return NULL;
    }
    uint32_t dv = db->dim_v, dk = 0;
    for (uint32_t c = 0; c < dv; c++) {
        if (!isfinite(wt[c]) || wt[c] < 0) {
            err_set(err, errsz, "lip vector weight %u = %g: weights must be finite and >= 0", c,
                    (double)wt[c]);
            return NULL;
        }
        dk += wt[c] > 0;
    }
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
    x->x = db->n <= SIZE_MAX / sizeof(float) / dk ? malloc(sizeof(float) * dk * db->n) : NULL;
    if (!x->comp || !x->scale || !x->q || !x->x) {
        avdb_vindex_free(x);
        err_set(err, errsz, "out of memory (lip vector index: %llu x %u floats)",
                (unsigned long long)db->n, dk);
        return NULL;
    }
    for (uint32_t c = 0, j = 0; c < dv; c++)
        if (wt[c] > 0)
            x->comp[j] = c, x->scale[j] = sqrtf(wt[c]), j++;
    for (uint64_t i = 0; i < db->n; i++) {
        const float *v = db->v + i * dv;
        float *o = x->x + i * dk;
        for (uint32_t j = 0; j < dk; j++)
            o[j] = x->scale[j] * v[x->comp[j]];
    }
    if (with_tree) {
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
    return x;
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
