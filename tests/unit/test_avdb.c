/* Unit tests for lib/avdb (the Sec. 4.2 database file): write -> load round trip of every
 * value, corrupt / truncated / wrong magic, version, CRC, NaN, sizes -> AVDB_EFORMAT with a
 * message, merging shards (sentence boundaries kept; mismatched dims or names refused), and
 * the KD-tree search against a brute-force reference computed here in double precision; the
 * stored weighted lip-vector index of version 2 files (section 11, issue 9): the same
 * neighbours as a tree built at start-up, corruptions refused, weights that differ built,
 * version 1 files loading as before.
 * `test_avdb --vindex-compare OLD NEW` (two databases with the same v, NEW storing a weighted
 * index): its stored tree against one built over OLD, on 2000 queries; one JSON line.
 * `test_avdb --bench N` instead prints one JSON line (scripts/bench.d/avdb.sh): load / build /
 * query CPU times and recall@20 against the exact scan for N frames of dim_a 120, dim_v 147. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <lz4.h>
#include <zlib.h>

#include "avdb/avdb.h"
#include "avdb/flann_check.h"
#include "check.h"

static char tmpdir[256];

static const char *tpath(const char *name)
{
    static char buf[8][512];
    static int k;
    k = (k + 1) % 8;
    snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
    return buf[k];
}

static int write_bytes(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    size_t w = fwrite(b, 1, n, f);
    fclose(f);
    return w == n ? 0 : -1;
}

/* Layout facts from schemas/avdb.md (written independently of lib/avdb): version 1 has 10
 * sections and its data start at 576, version 2 has 11 and 640. */
enum { HDR = 256, TABLE = 256, ENTRY = 32, DATA_START = 576, DATA_START_2 = 640 };
static uint64_t rd64(const uint8_t *p)
{
    uint64_t v;
    memcpy(&v, p, 8);
    return v;
}
static uint32_t rd32(const uint8_t *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}
static void wr32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static uint64_t sec_off(const uint8_t *b, int id) { return rd64(b + TABLE + (id - 1) * ENTRY + 8); }
static uint64_t sec_size(const uint8_t *b, int id) { return rd64(b + TABLE + (id - 1) * ENTRY + 16); }
static void fix_sec_crc(uint8_t *b, int id)
{
    wr32(b + TABLE + (id - 1) * ENTRY + 24,
         (uint32_t)crc32(0, b + sec_off(b, id), (uInt)sec_size(b, id)));
}
static void fix_hdr_crc(uint8_t *b)
{
    wr32(b + 20, 0);
    wr32(b + 20, (uint32_t)crc32(0, b, rd32(b + 8) == 2 ? DATA_START_2 : DATA_START));
}
/* A section's CRC sits in the table, itself under the header CRC: fix both. */
static void fix_crcs(uint8_t *b, int id)
{
    fix_sec_crc(b, id);
    fix_hdr_crc(b);
}

static const char *const names3[] = {"jawOpen", "mouthClose", "mouthSmile_L"};

static uint32_t rng = 12345;
static float frand(void) /* uniform [0, 1) */
{
    rng = rng * 1664525u + 1013904223u;
    return (float)((rng >> 8) / 16777216.0);
}
static float grand(void)
{
    float u = frand() + 1e-7f, v = frand();
    return sqrtf(-2 * logf(u)) * cosf(6.2831853f * v);
}

/* A database of n frames in sentences of 7 frames: known values from frame index i. */
static float val_a(uint64_t i, uint32_t j) { return (float)i * 0.5f + (float)j * 0.125f; }
static float val_v(uint64_t i, uint32_t j) { return -(float)i + (float)j * 0.25f; }
static float val_w(uint64_t i, uint32_t j) { return (float)((i + j) % 11) / 10.0f; }

static avdb_builder_t *make_builder(uint32_t da, uint32_t dv, uint64_t n, const char *prefix)
{
    char err[256];
    avdb_builder_t *b = avdb_builder_new(da, dv, 3, names3, err, sizeof err);
    if (!b)
        return NULL;
    float a[64], v[64], w[3];
    for (uint64_t i = 0; i < n; i++) {
        if (i % 7 == 0) {
            char nm[64];
            snprintf(nm, sizeof nm, "%s/%03llu", prefix, (unsigned long long)(i / 7));
            if (avdb_builder_sentence(b, nm, err, sizeof err)) {
                avdb_builder_free(b);
                return NULL;
            }
        }
        for (uint32_t j = 0; j < da; j++)
            a[j] = val_a(i, j);
        for (uint32_t j = 0; j < dv; j++)
            v[j] = val_v(i, j);
        for (uint32_t j = 0; j < 3; j++)
            w[j] = val_w(i, j);
        if (avdb_builder_add(b, (int64_t)i * 10000, a, (float)(i % 5) / 4, v, w, err,
                             sizeof err)) {
            avdb_builder_free(b);
            return NULL;
        }
    }
    return b;
}

static void test_round_trip(void)
{
    char err[256];
    avdb_builder_t *b = make_builder(5, 6, 30, "s1");
    CHECK(b);
    CHECK(avdb_builder_frames(b) == 30);
    CHECK(avdb_builder_note(b, "face_model data/face.model\n", err, sizeof err) == 0);
    CHECK(avdb_builder_note(b, "session s1\n", err, sizeof err) == 0);
    int rc = avdb_builder_write(b, tpath("rt.avdb"), 1, err, sizeof err);
    avdb_builder_free(b);
    CHECK(rc == 0);
    avdb_t *db;
    rc = avdb_load(tpath("rt.avdb"), &db, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    CHECK(avdb_n_frames(db) == 30 && avdb_dim_a(db) == 5 && avdb_dim_v(db) == 6 &&
          avdb_n_exp(db) == 3);
    CHECK(!strcmp(avdb_exp_name(db, 2), "mouthSmile_L"));
    CHECK(!strcmp(avdb_notes(db), "face_model data/face.model\nsession s1\n"));
    CHECK(avdb_has_index(db));
    CHECK(avdb_n_sentences(db) == 5); /* 7+7+7+7+2 */
    uint64_t first, count, end;
    avdb_sentence(db, 4, &first, &count);
    CHECK(first == 28 && count == 2);
    CHECK(!strcmp(avdb_sentence_name(db, 1), "s1/001"));
    CHECK(avdb_sentence_of(db, 13, &first, &end) == 1 && first == 7 && end == 14);
    CHECK(avdb_sentence_of(db, 14, &first, &end) == 2 && first == 14 && end == 21);
    CHECK(avdb_sentence_of(db, 29, &first, &end) == 4 && first == 28 && end == 30);
    CHECK(avdb_sentence_of(db, 0, &first, &end) == 0 && first == 0 && end == 7);
    for (uint64_t i = 0; i < 30; i++) {
        CHECK(avdb_t_us(db, i) == (int64_t)i * 10000);
        CHECK(avdb_silence(db, i) == (float)(i % 5) / 4);
        for (uint32_t j = 0; j < 5; j++)
            CHECK(avdb_a(db, i)[j] == val_a(i, j));
        for (uint32_t j = 0; j < 6; j++)
            CHECK(avdb_v(db, i)[j] == val_v(i, j));
        for (uint32_t j = 0; j < 3; j++)
            CHECK(avdb_w(db, i)[j] == val_w(i, j));
    }
    CHECK(avdb_a(db, 0) + 7 * 5 == avdb_a(db, 7)); /* rows contiguous */
    avdb_free(db);
    /* without index */
    b = make_builder(5, 6, 3, "x");
    CHECK(b && avdb_builder_write(b, tpath("noidx.avdb"), 0, err, sizeof err) == 0);
    avdb_builder_free(b);
    CHECK(avdb_load(tpath("noidx.avdb"), &db, err, sizeof err) == 0);
    CHECK(!avdb_has_index(db));
    uint64_t idx[5];
    float d2[5];
    float q[6] = {0};
    CHECK(avdb_knn(db, AVDB_KEY_A, q, 2, 32, idx, d2, err, sizeof err) == AVDB_EARG);
    CHECK(avdb_knn(db, AVDB_KEY_A, q, 2, 0, idx, d2, err, sizeof err) == 2);
    CHECK(idx[0] == 0 && idx[1] == 1);
    CHECK(avdb_build_index(db, err, sizeof err) == 0 && avdb_has_index(db));
    CHECK(avdb_knn(db, AVDB_KEY_V, q, 5, 32, idx, d2, err, sizeof err) == 3); /* k > N */
    avdb_free(db);
    CHECK(access(tpath("noidx.avdb.tmp"), F_OK) != 0);
}

/* The same inputs give the same file, whatever the heap held before: a database without
 * indices (FLANN's trees are randomised) built twice, after the heap was dirtied with two
 * different byte patterns, is byte-identical (the sentence names' padding used to carry
 * whatever the heap held). */
static void dirty_heap(int byte)
{
    void *p[16];
    for (int i = 0; i < 16; i++) {
        p[i] = malloc((size_t)1024 << (i % 8));
        if (p[i])
            memset(p[i], byte, (size_t)1024 << (i % 8));
    }
    for (int i = 15; i >= 0; i--)
        free(p[i]);
}

static void test_reproducible(void)
{
    char err[256];
    const char *out[2] = {tpath("rep0.avdb"), tpath("rep1.avdb")};
    char path[2][512];
    for (int k = 0; k < 2; k++) {
        snprintf(path[k], sizeof path[k], "%s", out[k]);
        dirty_heap(k ? 0x55 : 0xaa);
        avdb_builder_t *b = make_builder(5, 6, 40, "reproducible");
        CHECK(b && avdb_builder_write(b, path[k], 0, err, sizeof err) == 0);
        avdb_builder_free(b);
    }
    FILE *f0 = fopen(path[0], "rb"), *f1 = fopen(path[1], "rb");
    CHECK(f0 && f1);
    long n = 0, differ = 0;
    int c0, c1;
    if (f0 && f1) {
        do {
            c0 = fgetc(f0), c1 = fgetc(f1);
            differ += c0 != c1;
            n++;
        } while (c0 != EOF && c1 != EOF);
    }
    if (differ)
        printf("  %ld of %ld bytes differ\n", differ, n);
    CHECK(n > 1000 && differ == 0);
    if (f0)
        fclose(f0);
    if (f1)
        fclose(f1);
}

static void test_builder_rejects(void)
{
    char err[256] = "";
    CHECK(!avdb_builder_new(0, 3, 3, names3, err, sizeof err) && err[0]);
    CHECK(!avdb_builder_new(5000, 3, 3, names3, err, sizeof err));
    const char *dup[] = {"a", "b", "a"};
    CHECK(!avdb_builder_new(2, 3, 3, dup, err, sizeof err) && strstr(err, "twice"));
    avdb_builder_t *b = avdb_builder_new(2, 2, 3, names3, err, sizeof err);
    CHECK(b);
    float a[2] = {1, NAN}, v[2] = {0, 0}, w[3] = {0, 0, 0};
    CHECK(avdb_builder_add(b, 0, a, 0, v, w, err, sizeof err) == AVDB_EARG);
    a[1] = 0;
    CHECK(avdb_builder_add(b, 0, a, INFINITY, v, w, err, sizeof err) == AVDB_EARG);
    CHECK(avdb_builder_frames(b) == 0);
    char longname[80];
    memset(longname, 'x', 70);
    longname[70] = 0;
    CHECK(avdb_builder_sentence(b, longname, err, sizeof err) == AVDB_EARG);
    CHECK(avdb_builder_write(b, "/nonexistent-dir/x.avdb", 1, err, sizeof err) == AVDB_EIO);
    CHECK(strstr(err, "/nonexistent-dir/x.avdb"));
    avdb_builder_free(b);
}

/* Load the mutated bytes; expect AVDB_EFORMAT and a message containing want. */
static int load_fails(const uint8_t *b, size_t n, const char *want)
{
    char err[256] = "";
    if (write_bytes(tpath("bad.avdb"), b, n))
        return 0;
    avdb_t *db = (avdb_t *)1;
    int rc = avdb_load(tpath("bad.avdb"), &db, err, sizeof err);
    if (rc != AVDB_EFORMAT || db != NULL || !strstr(err, want)) {
        printf("  rc %d, err '%s', want '%s'\n", rc, err, want);
        if (rc == 0)
            avdb_free(db);
        return 0;
    }
    return 1;
}

static void test_corrupt(void)
{
    char err[256];
    avdb_builder_t *b = make_builder(4, 3, 20, "c");
    CHECK(b && avdb_builder_write(b, tpath("good.avdb"), 1, err, sizeof err) == 0);
    avdb_builder_free(b);
    uint8_t *g, *m;
    size_t n;
    CHECK(check_read_file(tpath("good.avdb"), &g, &n) == 0);
    m = malloc(n + 64);
    CHECK(m);
#define RESET() memcpy(m, g, n)
    RESET();
    memcpy(m, "AVFMODEL", 8);
    CHECK(load_fails(m, n, "magic"));
    RESET();
    wr32(m + 8, 2);
    CHECK(load_fails(m, n, "version 2"));
    CHECK(load_fails(g, n - 1, "truncated"));
    CHECK(load_fails(g, 100, "too short"));
    CHECK(load_fails(g, 0, "too short"));
    RESET();
    m[DATA_START - 1] ^= 1; /* inside the header area, covered by the header CRC */
    CHECK(load_fails(m, n, "header CRC"));
    /* a value of section a flipped */
    RESET();
    m[sec_off(m, 6) + 5] ^= 0x10;
    CHECK(load_fails(m, n, "section a CRC"));
    /* a NaN with the CRC fixed: caught by the finiteness check */
    RESET();
    float nan = NAN;
    memcpy(m + sec_off(m, 7) + 4 * 7, &nan, 4);
    fix_crcs(m, 7);
    CHECK(load_fails(m, n, "v of frame 2 has a NaN"));
    /* sizes inconsistent with the header (CRC fixed so the size check is what fires) */
    RESET();
    uint64_t big = 5000000;
    memcpy(m + 32, &big, 8);
    fix_hdr_crc(m);
    CHECK(load_fails(m, n, "out of range"));
    RESET();
    uint64_t n19 = 19;
    memcpy(m + 32, &n19, 8);
    fix_hdr_crc(m);
    CHECK(load_fails(m, n, "bytes, the header sizes need"));
    RESET();
    wr32(m + 44, 4096 * 2);
    fix_hdr_crc(m);
    CHECK(load_fails(m, n, "out of range"));
    /* a section pointing outside the file */
    RESET();
    uint64_t off = n + 64 * 100;
    memcpy(m + TABLE + 5 * ENTRY + 8, &off, 8);
    fix_hdr_crc(m);
    CHECK(load_fails(m, n, "outside"));
    /* sentence records that do not tile the frames */
    RESET();
    uint64_t cnt = 8;
    memcpy(m + sec_off(m, 2) + 8, &cnt, 8);
    fix_crcs(m, 2);
    CHECK(load_fails(m, n, "sentence 1"));
    /* the index blob: flipped byte -> CRC; a wrong row count with the CRC fixed -> refused
     * before FLANN sees it */
    RESET();
    CHECK(sec_size(m, 9) > 80);
    m[sec_off(m, 9) + sec_size(m, 9) / 2] ^= 0xff;
    CHECK(load_fails(m, n, "index_a CRC"));
    RESET();
    m[sec_off(m, 10) + 48] = 21;
    fix_crcs(m, 10);
    CHECK(load_fails(m, n, "the v index covers 21 x 3"));
    RESET();
    memset(m + sec_off(m, 9), 'x', 16);
    fix_crcs(m, 9);
    CHECK(load_fails(m, n, "not a FLANN"));
    /* notes not NUL-terminated */
    RESET();
    m[sec_off(m, 3) + sec_size(m, 3) - 1] = 'x';
    fix_crcs(m, 3);
    CHECK(load_fails(m, n, "notes"));
    /* every truncation length fails cleanly */
    for (size_t k = 0; k < n; k += n / 37 + 1)
        CHECK(load_fails(g, k, k < DATA_START ? "too short" : "truncated"));
    /* single-byte flips anywhere (CRC-protected everywhere) */
    for (size_t k = 0; k < n; k += n / 53 + 1) {
        RESET();
        m[k] ^= 0x5a;
        char e2[256];
        avdb_t *db;
        CHECK(write_bytes(tpath("bad.avdb"), m, n) == 0);
        int rc = avdb_load(tpath("bad.avdb"), &db, e2, sizeof e2);
        if (rc == 0) { /* only padding between sections is not covered */
            avdb_free(db);
            continue;
        }
        CHECK(rc == AVDB_EFORMAT && e2[0]);
    }
    char e3[256];
    avdb_t *db;
    CHECK(avdb_load(tpath("missing.avdb"), &db, e3, sizeof e3) == AVDB_EIO && strstr(e3, "missing"));
    free(g);
    free(m);
}

static void test_merge(void)
{
    char err[256];
    avdb_builder_t *b1 = make_builder(4, 3, 10, "A"), *b2 = make_builder(4, 3, 9, "B");
    CHECK(b1 && b2);
    CHECK(avdb_builder_note(b1, "session A\n", err, sizeof err) == 0);
    CHECK(avdb_builder_write(b1, tpath("A.avdb"), 0, err, sizeof err) == 0);
    CHECK(avdb_builder_write(b2, tpath("B.avdb"), 0, err, sizeof err) == 0);
    avdb_builder_free(b1);
    avdb_builder_free(b2);
    avdb_t *da, *db;
    CHECK(avdb_load(tpath("A.avdb"), &da, err, sizeof err) == 0);
    CHECK(avdb_load(tpath("B.avdb"), &db, err, sizeof err) == 0);
    avdb_builder_t *m = avdb_builder_new(4, 3, 3, names3, err, sizeof err);
    CHECK(m);
    CHECK(avdb_builder_add_db(m, da, err, sizeof err) == 0);
    CHECK(avdb_builder_add_db(m, db, err, sizeof err) == 0);
    CHECK(avdb_builder_frames(m) == 19);
    /* a frame added after a merged shard starts a sentence of its own; an empty sentence is
     * renamed by the next call, not stored */
    float a4[4] = {9, 9, 9, 9}, v3[3] = {1, 2, 3}, w3[3] = {0, 0, 1};
    CHECK(avdb_builder_add(m, 5, a4, 0.5f, v3, w3, err, sizeof err) == 0);
    CHECK(avdb_builder_sentence(m, "empty", err, sizeof err) == 0);
    CHECK(avdb_builder_sentence(m, "tail", err, sizeof err) == 0);
    CHECK(avdb_builder_add(m, 6, a4, 0.5f, v3, w3, err, sizeof err) == 0);
    CHECK(avdb_builder_write(m, tpath("AB.avdb"), 1, err, sizeof err) == 0);
    avdb_builder_free(m);
    avdb_t *ab;
    uint64_t f, c;
    CHECK(avdb_load(tpath("AB.avdb"), &ab, err, sizeof err) == 0);
    /* A: 7 + 3, B: 7 + 2; a boundary between the shards even though A's last was short; then
     * the unnamed one-frame sentence and "tail" */
    CHECK(avdb_n_sentences(ab) == 6);
    avdb_sentence(ab, 4, &f, &c);
    CHECK(f == 19 && c == 1 && !strcmp(avdb_sentence_name(ab, 4), ""));
    avdb_sentence(ab, 5, &f, &c);
    CHECK(f == 20 && c == 1 && !strcmp(avdb_sentence_name(ab, 5), "tail"));
    CHECK(avdb_a(ab, 20)[3] == 9);
    avdb_sentence(ab, 1, &f, &c);
    CHECK(f == 7 && c == 3 && !strcmp(avdb_sentence_name(ab, 1), "A/001"));
    avdb_sentence(ab, 2, &f, &c);
    CHECK(f == 10 && c == 7 && !strcmp(avdb_sentence_name(ab, 2), "B/000"));
    CHECK(avdb_a(ab, 10)[1] == val_a(0, 1) && avdb_w(ab, 18)[2] == val_w(8, 2));
    CHECK(avdb_t_us(ab, 11) == 10000);
    CHECK(avdb_has_index(ab));
    avdb_free(ab);
    /* mismatched dims / names */
    avdb_builder_t *x = avdb_builder_new(5, 3, 3, names3, err, sizeof err);
    CHECK(x && avdb_builder_add_db(x, da, err, sizeof err) == AVDB_EARG && strstr(err, "dim_a"));
    avdb_builder_free(x);
    const char *other[] = {"jawOpen", "mouthClose", "mouthSmile_R"};
    x = avdb_builder_new(4, 3, 3, other, err, sizeof err);
    CHECK(x && avdb_builder_add_db(x, da, err, sizeof err) == AVDB_EARG &&
          strstr(err, "mouthSmile_R"));
    CHECK(avdb_builder_frames(x) == 0);
    avdb_builder_free(x);
    avdb_free(da);
    avdb_free(db);
}

/* brute-force k nearest in double precision */
static void ref_knn(const float *x, uint64_t n, uint32_t dim, const float *q, int k, uint64_t *out)
{
    double *best = malloc((size_t)k * sizeof *best);
    for (int j = 0; j < k; j++)
        best[j] = INFINITY;
    for (uint64_t i = 0; i < n; i++) {
        double s = 0;
        for (uint32_t c = 0; c < dim; c++)
            s += ((double)x[i * dim + c] - q[c]) * ((double)x[i * dim + c] - q[c]);
        int j = k - 1;
        if (s >= best[j])
            continue;
        while (j > 0 && best[j - 1] > s) {
            best[j] = best[j - 1];
            out[j] = out[j - 1];
            j--;
        }
        best[j] = s;
        out[j] = i;
    }
    free(best);
}

static void test_knn(void)
{
    char err[256];
    enum { N = 3000, DA = 16, DV = 12, K = 20, Q = 40 };
    const char *nm[] = {"e0", "e1"};
    avdb_builder_t *b = avdb_builder_new(DA, DV, 2, nm, err, sizeof err);
    CHECK(b);
    /* clustered, as speech frames are (runs of one phone state): 100 centres, small spread */
    float a[DA], v[DV], w[2] = {0.5f, 0.25f}, ca[DA], cv[DV];
    for (int i = 0; i < N; i++) {
        if (i % 30 == 0) {
            for (int j = 0; j < DA; j++)
                ca[j] = 4 * grand();
            for (int j = 0; j < DV; j++)
                cv[j] = 4 * grand();
        }
        for (int j = 0; j < DA; j++)
            a[j] = ca[j] + grand();
        for (int j = 0; j < DV; j++)
            v[j] = cv[j] + grand() * (1 + j % 3);
        CHECK(avdb_builder_add(b, i * 10000, a, 0, v, w, err, sizeof err) == 0);
    }
    CHECK(avdb_builder_write(b, tpath("knn.avdb"), 1, err, sizeof err) == 0);
    avdb_builder_free(b);
    avdb_t *db;
    CHECK(avdb_load(tpath("knn.avdb"), &db, err, sizeof err) == 0);
    uint64_t idx[K], ref[K];
    float d2[K];
    int hits = 0, total = 0;
    for (int key = 0; key < 2; key++) {
        uint32_t dim = key ? DV : DA;
        for (int t = 0; t < Q; t++) {
            float q[DA];
            const float *near = key ? avdb_v(db, (uint64_t)t * 71) : avdb_a(db, (uint64_t)t * 71);
            for (uint32_t j = 0; j < dim; j++)
                q[j] = near[j] + grand();
            ref_knn(key ? avdb_v(db, 0) : avdb_a(db, 0), N, dim, q, K, ref);
            /* exact scan: the same set in the same order, distances right */
            CHECK(avdb_knn(db, key, q, K, 0, idx, d2, err, sizeof err) == K);
            for (int j = 0; j < K; j++) {
                CHECK(idx[j] == ref[j]);
                const float *x = key ? avdb_v(db, idx[j]) : avdb_a(db, idx[j]);
                double s = 0;
                for (uint32_t c = 0; c < dim; c++)
                    s += ((double)x[c] - q[c]) * ((double)x[c] - q[c]);
                CHECK_NEAR(d2[j], s, 1e-4 * s + 1e-6);
                if (j)
                    CHECK(d2[j] >= d2[j - 1]);
            }
            /* KD-tree */
            int got = avdb_knn(db, key, q, K, 256, idx, d2, err, sizeof err);
            CHECK(got == K);
            for (int j = 0; j < K; j++)
                for (int r = 0; r < K; r++)
                    if (idx[j] == ref[r]) {
                        hits++;
                        break;
                    }
            total += K;
        }
    }
    double recall = (double)hits / total;
    printf("  recall@20 at checks 256: %.3f\n", recall);
    CHECK(recall >= 0.9);
    CHECK(avdb_knn(db, 7, avdb_a(db, 0), K, 0, idx, d2, err, sizeof err) == AVDB_EARG);
    /* a search or a build leaves the process's rand() alone (FLANN reseeds it when asked to) */
    srand(42);
    int r1 = rand();
    srand(42);
    CHECK(avdb_knn(db, AVDB_KEY_A, avdb_a(db, 7), K, 64, idx, d2, err, sizeof err) == K);
    CHECK(rand() == r1);
    /* a database point is its own nearest neighbour */
    CHECK(avdb_knn(db, AVDB_KEY_V, avdb_v(db, 1234), 1, 64, idx, d2, err, sizeof err) == 1);
    CHECK(idx[0] == 1234 && d2[0] == 0);
    avdb_free(db);
}

/* ---- the stored weighted lip-vector index (version 2, section 11 index_vw; issue 9) ---- */

enum { VW_N = 4000, VW_DA = 4, VW_DV = 12, VW_K = 40 };
/* lipregress --v-z-weight W's weights: x, y of each lip vertex 1, z W */
static void vw_weights(float *wt, float z)
{
    for (int c = 0; c < VW_DV; c++)
        wt[c] = c % 3 == 2 ? z : 1.0f;
}

/* A database shaped like lip motion: 4 vertices on a few smooth coefficients, runs of similar
 * frames, some exact duplicates (ties), in sentences of 50. wt: a weighted index to store,
 * or NULL. */
static int write_lips(const char *path, const float *wt, char *err, size_t errsz)
{
    const char *nm[] = {"jawOpen"};
    avdb_builder_t *b = avdb_builder_new(VW_DA, VW_DV, 1, nm, err, errsz);
    if (!b)
        return -1;
    rng = 4242;
    float basis[VW_DV][3], coef[3] = {0}, a[VW_DA] = {0}, v[VW_DV], w[1] = {0};
    for (int j = 0; j < VW_DV; j++)
        for (int c = 0; c < 3; c++)
            basis[j][c] = grand();
    int rc = 0;
    for (int i = 0; i < VW_N && !rc; i++) {
        if (i % 50 == 0) {
            char s[32];
            snprintf(s, sizeof s, "lips/%03d", i / 50);
            rc = avdb_builder_sentence(b, s, err, errsz);
        }
        for (int c = 0; c < 3; c++)
            coef[c] = 0.95f * coef[c] + 0.3f * grand();
        if (i % 97 != 5) /* else a duplicate of the previous frame */
            for (int j = 0; j < VW_DV; j++)
                v[j] = basis[j][0] * coef[0] + basis[j][1] * coef[1] + basis[j][2] * coef[2] +
                       0.05f * grand() + (j % 3 == 2 ? 2 * grand() : 0); /* z: noisy */
        a[i % VW_DA] = 1;
        if (!rc)
            rc = avdb_builder_add(b, (int64_t)i * 10000, a, 0, v, w, err, errsz);
        a[i % VW_DA] = 0;
    }
    if (!rc && wt)
        rc = avdb_builder_vindex(b, wt, err, errsz);
    if (!rc)
        rc = avdb_builder_write(b, path, 1, err, errsz);
    avdb_builder_free(b);
    return rc;
}

/* The k nearest of nq queries by x and by y: the same rows in the same order at the same
 * distances (bit for bit); the number of queries that differ. */
static int vw_differ(avdb_vindex_t *x, avdb_vindex_t *y, const avdb_t *db, int nq)
{
    char err[256];
    uint64_t ix[VW_K], iy[VW_K];
    float dx[VW_K], dy[VW_K], q[VW_DV];
    int differ = 0;
    rng = 99;
    for (int t = 0; t < nq; t++) {
        /* near a database frame, on it exactly (every 10th), or far from everything */
        const float *r = avdb_v(db, (uint64_t)(frand() * VW_N) % VW_N);
        for (int j = 0; j < VW_DV; j++)
            q[j] = t % 10 == 0 ? r[j] : t % 10 == 1 ? 30 * grand() : r[j] + 0.3f * grand();
        int nx = avdb_vindex_knn(x, q, VW_K, 0, ix, dx, err, sizeof err);
        int ny = avdb_vindex_knn(y, q, VW_K, 0, iy, dy, err, sizeof err);
        int same = nx == VW_K && nx == ny;
        for (int j = 0; same && j < nx; j++)
            same = ix[j] == iy[j] && memcmp(&dx[j], &dy[j], sizeof dx[j]) == 0;
        differ += !same;
    }
    return differ;
}

static void test_vindex_stored(void)
{
    char err[256];
    float wt0[VW_DV], wt_half[VW_DV];
    vw_weights(wt0, 0);
    vw_weights(wt_half, 0.5f);
    CHECK(write_lips(tpath("vw.avdb"), wt0, err, sizeof err) == 0);
    CHECK(write_lips(tpath("vw-none.avdb"), NULL, err, sizeof err) == 0);
    /* the layout: version 2 with 11 sections; without a weighted index version 1, 10 */
    uint8_t *f;
    size_t n;
    CHECK(check_read_file(tpath("vw.avdb"), &f, &n) == 0);
    int v2 = rd32(f + 8) == 2 && rd32(f + 16) == 11 && sec_off(f, 11) >= DATA_START_2 &&
             sec_off(f, 1) == DATA_START_2 && sec_size(f, 11) > 8 + 4 * VW_DV + 80 &&
             rd32(f + sec_off(f, 11)) == VW_DV && rd32(f + sec_off(f, 11) + 4) == 8 &&
             !memcmp(f + sec_off(f, 11) + 8, wt0, sizeof wt0) &&
             sec_off(f, 11) + sec_size(f, 11) == n;
    free(f);
    CHECK(v2);
    CHECK(check_read_file(tpath("vw-none.avdb"), &f, &n) == 0);
    int v1 = rd32(f + 8) == 1 && rd32(f + 16) == 10 && sec_off(f, 1) == DATA_START;
    free(f);
    CHECK(v1);
    avdb_t *db, *dbn;
    CHECK(avdb_load(tpath("vw.avdb"), &db, err, sizeof err) == 0);
    CHECK(avdb_load(tpath("vw-none.avdb"), &dbn, err, sizeof err) == 0);
    CHECK(avdb_has_index(db) && avdb_has_index(dbn));
    CHECK(avdb_vindex_weights(db) && !memcmp(avdb_vindex_weights(db), wt0, sizeof wt0));
    CHECK(!avdb_vindex_weights(dbn));
    CHECK(!memcmp(avdb_v(db, 0), avdb_v(dbn, 0), sizeof(float) * VW_N * VW_DV));
    /* the same weights: the stored tree; the other file: one built here; the same answers */
    avdb_vindex_t *xs = avdb_vindex_new(db, wt0, 1, err, sizeof err);
    avdb_vindex_t *xb = avdb_vindex_new(dbn, wt0, 1, err, sizeof err);
    CHECK(xs && xb);
    CHECK(avdb_vindex_stored(xs) && avdb_vindex_has_tree(xs));
    CHECK(!avdb_vindex_stored(xb) && avdb_vindex_has_tree(xb));
    CHECK(avdb_vindex_setup_s(xs) >= 0 && avdb_vindex_setup_s(xb) > 0);
    int differ = vw_differ(xs, xb, db, 1000);
    if (differ)
        printf("  %d of 1000 queries differ between the stored and the built tree\n", differ);
    CHECK(differ == 0);
    /* and the tree is a real one: most of the exact 40 nearest */
    uint64_t ie[VW_K], it[VW_K];
    float de[VW_K], dt[VW_K];
    int hits = 0;
    for (int t = 0; t < 50; t++) {
        const float *q = avdb_v(db, (uint64_t)t * 77);
        CHECK(avdb_vindex_knn(xs, q, VW_K, 1, ie, de, err, sizeof err) == VW_K);
        CHECK(avdb_vindex_knn(xs, q, VW_K, 0, it, dt, err, sizeof err) == VW_K);
        CHECK(dt[0] == 0); /* the query frame itself */
        for (int j = 0; j < VW_K; j++)
            for (int r = 0; r < VW_K; r++)
                hits += it[j] == ie[r];
    }
    printf("  stored tree's recall of the exact 40 nearest: %.3f\n", hits / (50.0 * VW_K));
    CHECK(hits >= 0.5 * 50 * VW_K); /* eps 16: approximate by design (0.72 here) */
    avdb_vindex_free(xb);
    /* other weights: built at start-up, and the same as built over the other file */
    avdb_vindex_t *xh = avdb_vindex_new(db, wt_half, 1, err, sizeof err);
    avdb_vindex_t *xhn = avdb_vindex_new(dbn, wt_half, 1, err, sizeof err);
    CHECK(xh && xhn && !avdb_vindex_stored(xh) && avdb_vindex_has_tree(xh));
    CHECK(vw_differ(xh, xhn, db, 200) == 0);
    avdb_vindex_free(xh);
    avdb_vindex_free(xhn);
    /* weights equal only nearly (one x at 1 + 2^-23, or z a tiny 1e-30 > 0): built */
    float wt_near[VW_DV];
    vw_weights(wt_near, 0);
    wt_near[3] = nextafterf(1.0f, 2.0f);
    avdb_vindex_t *xn = avdb_vindex_new(db, wt_near, 1, err, sizeof err);
    CHECK(xn && !avdb_vindex_stored(xn) && avdb_vindex_has_tree(xn));
    avdb_vindex_free(xn);
    vw_weights(wt_near, 1e-30f);
    xn = avdb_vindex_new(db, wt_near, 1, err, sizeof err);
    CHECK(xn && !avdb_vindex_stored(xn));
    avdb_vindex_free(xn);
    /* -0 weighs as 0 (left out either way): the stored tree */
    vw_weights(wt_near, -0.0f);
    xn = avdb_vindex_new(db, wt_near, 1, err, sizeof err);
    CHECK(xn && avdb_vindex_stored(xn));
    CHECK(vw_differ(xn, xs, db, 100) == 0);
    avdb_vindex_free(xn);
    /* no tree asked for: none loaded, the exact scan */
    xn = avdb_vindex_new(db, wt0, 0, err, sizeof err);
    CHECK(xn && !avdb_vindex_stored(xn) && !avdb_vindex_has_tree(xn));
    avdb_vindex_free(xn);
    avdb_vindex_free(xs);
    avdb_free(db);
    avdb_free(dbn);
}

static void test_vindex_builder(void)
{
    char err[256];
    avdb_builder_t *b = make_builder(4, 6, 20, "b");
    CHECK(b);
    float wt[6] = {1, 1, 0, 1, 1, 0};
    wt[4] = NAN;
    CHECK(avdb_builder_vindex(b, wt, err, sizeof err) == AVDB_EARG && strstr(err, "weight 4"));
    wt[4] = -1;
    CHECK(avdb_builder_vindex(b, wt, err, sizeof err) == AVDB_EARG && strstr(err, "weight 4"));
    float zero[6] = {0};
    CHECK(avdb_builder_vindex(b, zero, err, sizeof err) == AVDB_EARG && strstr(err, "every"));
    wt[4] = 1;
    CHECK(avdb_builder_vindex(b, wt, err, sizeof err) == 0);
    /* a shard (no indices) stays version 1 without the section */
    CHECK(avdb_builder_write(b, tpath("vw-shard.avdb"), 0, err, sizeof err) == 0);
    uint8_t *f;
    size_t n;
    CHECK(check_read_file(tpath("vw-shard.avdb"), &f, &n) == 0);
    int v1 = rd32(f + 8) == 1 && rd32(f + 16) == 10;
    free(f);
    CHECK(v1);
    /* NULL takes it back */
    CHECK(avdb_builder_vindex(b, NULL, err, sizeof err) == 0);
    CHECK(avdb_builder_write(b, tpath("vw-off.avdb"), 1, err, sizeof err) == 0);
    avdb_t *db;
    CHECK(avdb_load(tpath("vw-off.avdb"), &db, err, sizeof err) == 0);
    CHECK(avdb_has_index(db) && !avdb_vindex_weights(db));
    avdb_free(db);
    /* weights whose products with a large (finite) v overflow float: refused, not indexed */
    avdb_builder_t *h = avdb_builder_new(2, 3, 3, names3, err, sizeof err);
    CHECK(h);
    float ha[2] = {0, 1}, hv[3] = {1, 2e30f, 3}, hw[3] = {0, 0, 0}, hwt[3] = {1, 1e20f, 0};
    CHECK(avdb_builder_add(h, 0, ha, 0, hv, hw, err, sizeof err) == 0);
    hv[1] = 1;
    CHECK(avdb_builder_add(h, 1, ha, 0, hv, hw, err, sizeof err) == 0);
    CHECK(avdb_builder_write(h, tpath("vw-off.avdb"), 1, err, sizeof err) == 0);
    CHECK(avdb_builder_vindex(h, hwt, err, sizeof err) == 0);
    CHECK(avdb_builder_write(h, tpath("vw-on.avdb"), 1, err, sizeof err) == AVDB_EARG &&
          strstr(err, "overflow frame 0"));
    avdb_builder_free(h);
    CHECK(avdb_load(tpath("vw-off.avdb"), &db, err, sizeof err) == 0);
    CHECK(!avdb_vindex_new(db, hwt, 1, err, sizeof err) && strstr(err, "overflow frame 0"));
    hwt[1] = 1;
    avdb_vindex_t *hx = avdb_vindex_new(db, hwt, 1, err, sizeof err);
    CHECK(hx);
    avdb_vindex_free(hx);
    avdb_free(db);
    /* a weighted index over a dim_v that is no multiple of 3 */
    CHECK(avdb_builder_vindex(b, wt, err, sizeof err) == 0);
    CHECK(avdb_builder_write(b, tpath("vw-on.avdb"), 1, err, sizeof err) == 0);
    avdb_builder_free(b);
    CHECK(avdb_load(tpath("vw-on.avdb"), &db, err, sizeof err) == 0);
    CHECK(avdb_vindex_weights(db) && avdb_vindex_weights(db)[2] == 0);
    avdb_vindex_t *x = avdb_vindex_new(db, wt, 1, err, sizeof err);
    CHECK(x && avdb_vindex_stored(x));
    uint64_t idx[3];
    float d2[3];
    CHECK(avdb_vindex_knn(x, avdb_v(db, 13), 3, 0, idx, d2, err, sizeof err) == 3);
    CHECK(idx[0] == 13 && d2[0] == 0);
    avdb_vindex_free(x);
    avdb_free(db);
}

/* avdb_write_vindex: a version 1 file (its randomized trees and all) rewritten as version 2
 * with section 11 added: sections 1-10 byte for byte (but the notes, extended), so the same
 * approximate a- and v-tree answers; the stored tree the same as one built; onto itself too. */
static void test_vindex_add(void)
{
    char err[256];
    float wt0[VW_DV];
    vw_weights(wt0, 0);
    CHECK(write_lips(tpath("vw-none.avdb"), NULL, err, sizeof err) == 0);
    avdb_t *o, *w;
    CHECK(avdb_load(tpath("vw-none.avdb"), &o, err, sizeof err) == 0);
    CHECK(avdb_write_vindex(o, wt0, "index_vw added\n", tpath("vw-add.avdb"), err, sizeof err) ==
          0);
    CHECK(avdb_load(tpath("vw-add.avdb"), &w, err, sizeof err) == 0);
    uint8_t *fo, *fw;
    size_t no, nw;
    CHECK(check_read_file(tpath("vw-none.avdb"), &fo, &no) == 0);
    CHECK(check_read_file(tpath("vw-add.avdb"), &fw, &nw) == 0);
    int same = rd32(fw + 8) == 2 && rd32(fw + 16) == 11;
    for (int s = 1; s <= 10 && same; s++)
        if (s != 3)
            same = sec_size(fo, s) == sec_size(fw, s) &&
                   !memcmp(fo + sec_off(fo, s), fw + sec_off(fw, s), sec_size(fo, s));
    free(fo);
    free(fw);
    CHECK(same);
    size_t nl = strlen(avdb_notes(o));
    CHECK(!strncmp(avdb_notes(w), avdb_notes(o), nl) &&
          !strcmp(avdb_notes(w) + nl, "index_vw added\n"));
    CHECK(avdb_vindex_weights(w) && !memcmp(avdb_vindex_weights(w), wt0, sizeof wt0));
    /* the randomized trees came along: the same approximate answers */
    uint64_t io[8], iw[8];
    float d_o[8], d_w[8];
    int differ = 0;
    for (int t = 0; t < 100; t++) {
        const float *q = avdb_a(o, (uint64_t)t * 37);
        int a = avdb_knn(o, AVDB_KEY_A, q, 8, 4, io, d_o, err, sizeof err);
        int b = avdb_knn(w, AVDB_KEY_A, q, 8, 4, iw, d_w, err, sizeof err);
        differ += a != b || memcmp(io, iw, sizeof(uint64_t) * (size_t)(a > 0 ? a : 0));
        q = avdb_v(o, (uint64_t)t * 37);
        a = avdb_knn(o, AVDB_KEY_V, q, 8, 4, io, d_o, err, sizeof err);
        b = avdb_knn(w, AVDB_KEY_V, q, 8, 4, iw, d_w, err, sizeof err);
        differ += a != b || memcmp(io, iw, sizeof(uint64_t) * (size_t)(a > 0 ? a : 0));
    }
    CHECK(differ == 0);
    avdb_vindex_t *xs = avdb_vindex_new(w, wt0, 1, err, sizeof err);
    avdb_vindex_t *xb = avdb_vindex_new(o, wt0, 1, err, sizeof err);
    CHECK(xs && xb && avdb_vindex_stored(xs) && !avdb_vindex_stored(xb));
    CHECK(vw_differ(xs, xb, w, 300) == 0);
    avdb_vindex_free(xs);
    avdb_vindex_free(xb);
    /* other weights replace it, written over the file it was loaded from */
    float wt1[VW_DV];
    vw_weights(wt1, 0.25f);
    CHECK(avdb_write_vindex(w, wt1, NULL, tpath("vw-add.avdb"), err, sizeof err) == 0);
    avdb_free(w);
    CHECK(avdb_load(tpath("vw-add.avdb"), &w, err, sizeof err) == 0);
    CHECK(avdb_vindex_weights(w) && avdb_vindex_weights(w)[2] == 0.25f);
    CHECK(!strncmp(avdb_notes(w), avdb_notes(o), nl));
    avdb_free(w);
    float zero[VW_DV] = {0};
    CHECK(avdb_write_vindex(o, zero, NULL, tpath("x.avdb"), err, sizeof err) == AVDB_EARG);
    CHECK(avdb_write_vindex(o, NULL, NULL, tpath("x.avdb"), err, sizeof err) == AVDB_EARG);
    CHECK(access(tpath("x.avdb"), F_OK) != 0);
    avdb_free(o);
}

/* A corrupt or inconsistent section 11: refused by avdb_load with one line naming it. */
static int load_fails_1(const uint8_t *b, size_t n, const char *want)
{
    char err[256] = "";
    if (write_bytes(tpath("bad.avdb"), b, n))
        return 0;
    avdb_t *db = NULL;
    int rc = avdb_load(tpath("bad.avdb"), &db, err, sizeof err);
    if (rc != AVDB_EFORMAT || db || !strstr(err, want) || strchr(err, '\n')) {
        printf("  rc %d, err '%s', want '%s' on one line\n", rc, err, want);
        avdb_free(db);
        return 0;
    }
    return 1;
}

static void test_vindex_corrupt(void)
{
    char err[256];
    float wt0[VW_DV];
    vw_weights(wt0, 0);
    CHECK(write_lips(tpath("vw.avdb"), wt0, err, sizeof err) == 0);
    uint8_t *g, *m;
    size_t n;
    CHECK(check_read_file(tpath("vw.avdb"), &g, &n) == 0);
    m = malloc(n);
    CHECK(m);
    uint64_t o = sec_off(g, 11), sz = sec_size(g, 11), blob = o + 8 + 4 * VW_DV;
    CHECK(sz > 8 + 4 * VW_DV + 80);
    float nan = NAN, neg = -1;
    uint64_t rows = VW_N - 1;
#define RESET1() memcpy(m, g, n)
    /* a byte of the tree, of the weights: the CRC */
    RESET1();
    m[o + sz / 2] ^= 0x20;
    CHECK(load_fails_1(m, n, "section index_vw CRC mismatch"));
    RESET1();
    m[o + 8 + 4 * 2 + 3] ^= 0x01;
    CHECK(load_fails_1(m, n, "section index_vw CRC"));
    /* with the CRC fixed, each check behind it */
    RESET1();
    memcpy(m + o + 8 + 4 * 2, &nan, 4);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "weight 2 is nan"));
    RESET1();
    memcpy(m + o + 8, &neg, 4);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "weight 0 is -1"));
    RESET1();
    wr32(m + o + 4, 7);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "keeps 7 components, its weights 8"));
    RESET1();
    memset(m + o + 8, 0, 4 * VW_DV);
    wr32(m + o + 4, 0);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "keeps 0 components"));
    RESET1();
    wr32(m + o, VW_DV + 3);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "not for 12 lip vector components"));
    RESET1();
    memcpy(m + blob + 48, &rows, 8);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "covers 3999 x 8 values"));
    RESET1();
    wr32(m + blob + 56, 12); /* z kept in the tree but not in the weights */
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "covers 4000 x 12 values, the database and its weights need "
                             "4000 x 8"));
    RESET1();
    wr32(m + blob + 44, 1); /* FLANN_INDEX_KDTREE: the randomized trees */
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "not a FLANN float KD-tree-single"));
    RESET1();
    memset(m + blob, 'x', 16);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "not a FLANN"));
    RESET1();
    uint64_t small = 8 + 4 * VW_DV + 10;
    memcpy(m + TABLE + 10 * ENTRY + 16, &small, 8);
    fix_crcs(m, 11);
    CHECK(load_fails_1(m, n, "too short"));
    /* the header's version and section count agree */
    RESET1();
    wr32(m + 16, 10);
    fix_hdr_crc(m);
    CHECK(load_fails_1(m, n, "sections"));
    RESET1();
    wr32(m + 8, 1); /* a version 1 header over an 11-entry table */
    fix_hdr_crc(m);
    CHECK(load_fails_1(m, n, "sections"));
    RESET1();
    wr32(m + 8, 3);
    CHECK(load_fails_1(m, n, "version 3"));
    RESET1();
    m[DATA_START_2 - 1] ^= 1; /* the 11th table entry's last byte: under the header CRC */
    CHECK(load_fails_1(m, n, "header CRC"));
    /* an empty section 11 in a version 2 file: no stored index, the rest as usual */
    RESET1();
    uint64_t zero = 0;
    memcpy(m + TABLE + 10 * ENTRY + 16, &zero, 8);
    fix_crcs(m, 11);
    avdb_t *db;
    CHECK(write_bytes(tpath("bad.avdb"), m, n) == 0);
    CHECK(avdb_load(tpath("bad.avdb"), &db, err, sizeof err) == 0);
    CHECK(!avdb_vindex_weights(db) && avdb_has_index(db));
    avdb_vindex_t *x = avdb_vindex_new(db, wt0, 1, err, sizeof err);
    CHECK(x && !avdb_vindex_stored(x) && avdb_vindex_has_tree(x));
    avdb_vindex_free(x);
    avdb_free(db);
    /* truncations and single-byte flips anywhere in a version 2 file */
    for (size_t k = 0; k < n; k += n / 41 + 1)
        CHECK(load_fails_1(g, k, k < DATA_START ? "too short" : k < DATA_START_2 ? "too short"
                                                                                : "truncated"));
    for (size_t k = 0; k < n; k += n / 59 + 1) {
        RESET1();
        m[k] ^= 0x5a;
        char e2[256] = "";
        CHECK(write_bytes(tpath("bad.avdb"), m, n) == 0);
        int rc = avdb_load(tpath("bad.avdb"), &db, e2, sizeof e2);
        if (rc == 0) { /* only padding between sections is not covered */
            avdb_free(db);
            continue;
        }
        CHECK(rc == AVDB_EFORMAT && e2[0] && !strchr(e2, '\n'));
    }
    free(g);
    free(m);
}

/* A version 1 file written before section 11 existed (the fuzz corpus's, committed in
 * c96adf4) loads as it did: its indices, no stored weighted index, a weighted one built. */
static void test_vindex_old_file(void)
{
    char path[4096], err[256];
    check_root_path("tests/fuzz/corpus/avdb/tiny-index.avdb", path, sizeof path);
    if (access(path, R_OK))
        SKIP("no %s", path);
    uint8_t *f;
    size_t n;
    CHECK(check_read_file(path, &f, &n) == 0);
    int v1 = rd32(f + 8) == 1 && rd32(f + 16) == 10;
    free(f);
    CHECK(v1);
    avdb_t *db;
    int rc = avdb_load(path, &db, err, sizeof err);
    if (rc)
        printf("  %s\n", err);
    CHECK(rc == 0);
    CHECK(avdb_n_frames(db) == 12 && avdb_has_index(db) && !avdb_vindex_weights(db));
    float wt[4] = {1, 1, 0, 1};
    CHECK(avdb_dim_v(db) == 4);
    avdb_vindex_t *x = avdb_vindex_new(db, wt, 1, err, sizeof err);
    CHECK(x && !avdb_vindex_stored(x) && avdb_vindex_has_tree(x));
    uint64_t idx[2];
    float d2[2];
    CHECK(avdb_vindex_knn(x, avdb_v(db, 7), 2, 0, idx, d2, err, sizeof err) == 2 && d2[0] == 0);
    avdb_vindex_free(x);
    avdb_free(db);
}

/* --vindex-compare OLD NEW: NEW's stored weighted tree against one built over OLD's v (the
 * same rows: checked), nq queries near NEW's frames; one JSON line; 0 when they agree. */
static int vindex_compare(const char *old_path, const char *new_path)
{
    char err[512];
    avdb_t *o, *w;
    if (avdb_load(old_path, &o, err, sizeof err) || avdb_load(new_path, &w, err, sizeof err))
        return fprintf(stderr, "test_avdb: %s\n", err), 1;
    const float *wt = avdb_vindex_weights(w);
    uint64_t n = avdb_n_frames(w);
    uint32_t dv = avdb_dim_v(w);
    if (!wt || avdb_n_frames(o) != n || avdb_dim_v(o) != dv ||
        memcmp(avdb_v(o, 0), avdb_v(w, 0), sizeof(float) * n * dv) ||
        memcmp(avdb_a(o, 0), avdb_a(w, 0), sizeof(float) * n * avdb_dim_a(w)))
        return fprintf(stderr, "test_avdb: %s stores no weighted index or its a, v differ from "
                       "%s's\n", new_path, old_path), 1;
    avdb_vindex_t *xb = avdb_vindex_new(o, wt, 1, err, sizeof err);
    avdb_vindex_t *xs = xb ? avdb_vindex_new(w, wt, 1, err, sizeof err) : NULL;
    if (!xs || !avdb_vindex_stored(xs) || avdb_vindex_stored(xb))
        return fprintf(stderr, "test_avdb: %s\n", xs ? "the stored tree was not used" : err), 1;
    enum { NQ = 2000, K = 40 };
    uint64_t ib[K], is[K];
    float db2[K], ds2[K];
    static float q[4096];
    int differ = 0;
    rng = 2015;
    for (int t = 0; t < NQ; t++) {
        const float *r = avdb_v(w, (uint64_t)(frand() * (double)n) % n);
        for (uint32_t j = 0; j < dv; j++)
            q[j] = r[j] + (t % 4 ? 0.05f * grand() : 0);
        int nb = avdb_vindex_knn(xb, q, K, 0, ib, db2, err, sizeof err);
        int ns = avdb_vindex_knn(xs, q, K, 0, is, ds2, err, sizeof err);
        int same = nb == ns && nb > 0;
        for (int j = 0; same && j < nb; j++)
            same = ib[j] == is[j] && memcmp(&db2[j], &ds2[j], sizeof db2[j]) == 0;
        differ += !same;
    }
    printf("{\"name\":\"avdb-vindex-compare\",\"n\":%llu,\"dim_v\":%u,\"queries\":%d,\"k\":%d,"
           "\"differ\":%d,\"built_cpu_s\":%.3f,\"stored_cpu_s\":%.3f}\n", (unsigned long long)n,
           dv, NQ, K, differ, avdb_vindex_setup_s(xb), avdb_vindex_setup_s(xs));
    avdb_vindex_free(xb);
    avdb_vindex_free(xs);
    avdb_free(o);
    avdb_free(w);
    return differ != 0;
}

/* CPU time of this process: the machine is shared, so wall-clock figures would mostly
 * measure the neighbours. */
static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

/* Timing of the stored vs rebuilt index for n frames of dim_a 120, dim_v 147, data shaped like
 * the real thing: a = phone-state posteriors (segments of 5-15 frames dominated by one of the
 * 120 classes, the rest of the mass on two others, drifting within the segment); v = lip
 * vertices on a low-dimensional manifold (8 smooth random-walk coefficients through a fixed
 * random basis) plus 0.01 cm noise. Queries: database frames plus a little noise. */
static int bench(uint64_t n)
{
    char err[256];
    enum { DA = 120, DV = 147, K = 20, Q = 200, NB = 8 };
    const char *nm[] = {"jawOpen"};
    avdb_builder_t *b = avdb_builder_new(DA, DV, 1, nm, err, sizeof err);
    static float basis[DV][NB];
    for (int j = 0; j < DV; j++)
        for (int c = 0; c < NB; c++)
            basis[j][c] = grand();
    float a[DA], v[DV], w[1] = {0}, coef[NB] = {0};
    int seg_left = 0, c0 = 0, c1 = 1, c2 = 2, seg_len = 1;
    for (uint64_t i = 0; i < n; i++) {
        if (seg_left == 0) {
            seg_len = seg_left = 5 + (int)(frand() * 11);
            c0 = (int)(frand() * DA);
            c1 = (int)(frand() * DA);
            c2 = (int)(frand() * DA);
        }
        float u = (float)(seg_len - seg_left) / (float)seg_len; /* 0..1 across the segment */
        seg_left--;
        memset(a, 0, sizeof a);
        float e = 0.05f + 0.3f * frand();
        a[c0] += 1 - e;
        a[c1] += e * (1 - u);
        a[c2] += e * u;
        for (int c = 0; c < NB; c++) {
            coef[c] = 0.98f * coef[c] + 0.2f * grand();
        }
        for (int j = 0; j < DV; j++) {
            float s = 0;
            for (int c = 0; c < NB; c++)
                s += basis[j][c] * coef[c];
            v[j] = 0.1f * s + 0.01f * grand();
        }
        if (avdb_builder_add(b, (int64_t)i * 10000, a, 0, v, w, err, sizeof err)) {
            fprintf(stderr, "%s\n", err);
            return 1;
        }
    }
    double t0 = now_s();
    if (avdb_builder_write(b, tpath("bench.avdb"), 1, err, sizeof err) ||
        avdb_builder_write(b, tpath("bench-noidx.avdb"), 0, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    double t1 = now_s();
    avdb_builder_free(b);
    struct stat st1, st2;
    stat(tpath("bench.avdb"), &st1);
    stat(tpath("bench-noidx.avdb"), &st2);
    avdb_t *db, *db2;
    double t2 = now_s();
    if (avdb_load(tpath("bench.avdb"), &db, err, sizeof err))
        return fprintf(stderr, "%s\n", err), 1;
    double t3 = now_s();
    if (avdb_load(tpath("bench-noidx.avdb"), &db2, err, sizeof err))
        return fprintf(stderr, "%s\n", err), 1;
    double t4 = now_s();
    avdb_build_index(db2, err, sizeof err);
    double t5 = now_s();
    /* Q noisy queries near database frames per key, and their exact answers (computed once) */
    static float qs[2][Q][DV];
    static uint64_t ex[2][Q][K];
    uint64_t idx[K];
    float d2[K];
    rng = 777;
    double te = now_s();
    for (int key = 0; key < 2; key++)
        for (int t = 0; t < Q; t++) {
            uint64_t i = (uint64_t)(frand() * n);
            const float *src = key ? avdb_v(db, i) : avdb_a(db, i);
            for (int j = 0; j < (key ? DV : DA); j++)
                qs[key][t][j] = src[j] + (key ? 0.01f : 0.005f) * grand();
            avdb_knn(db, key, qs[key][t], K, 0, ex[key][t], d2, err, sizeof err);
        }
    double exact_ms = (now_s() - te) / (2 * Q) * 1e3;
    printf("{\"name\":\"avdb-knn\",\"cpu_seconds\":true,\"n\":%llu,\"dim_a\":%d,\"dim_v\":%d,"
           "\"trees\":4,\"k\":%d,\"queries_per_key\":%d,\"file_mb\":%.1f,\"file_mb_no_index\":%.1f,"
           "\"write_both_s\":%.2f,\"load_stored_index_s\":%.2f,\"load_no_index_s\":%.2f,"
           "\"build_trees_at_load_s\":%.2f,\"exact_ms\":%.2f",
           (unsigned long long)n, DA, DV, K, Q, st1.st_size / 1e6, st2.st_size / 1e6, t1 - t0,
           t3 - t2, t4 - t3, t5 - t4, exact_ms);
    int checks_list[] = {32, 64, 128, 256, 512, 1024};
    for (int c = 0; c < 6; c++)
        for (int which = 0; which < 2; which++) {
            avdb_t *d = which ? db2 : db;
            int hits[2] = {0, 0};
            double tsum = 0;
            for (int key = 0; key < 2; key++)
                for (int t = 0; t < Q; t++) {
                    double t6 = now_s();
                    int got = avdb_knn(d, key, qs[key][t], K, checks_list[c], idx, d2, err,
                                       sizeof err);
                    tsum += now_s() - t6;
                    for (int j = 0; j < got; j++)
                        for (int r = 0; r < K; r++)
                            if (idx[j] == ex[key][t][r]) {
                                hits[key]++;
                                break;
                            }
                }
            printf(",\"%s_checks%d\":{\"ms\":%.3f,\"recall_a\":%.3f,\"recall_v\":%.3f}",
                   which ? "rebuilt" : "stored", checks_list[c], tsum / (2 * Q) * 1e3,
                   (double)hits[0] / (Q * K), (double)hits[1] / (Q * K));
        }
    printf("}\n");
    avdb_free(db);
    avdb_free(db2);
    return 0;
}

/* ---- issue 12: every FLANN index blob checked whole before FLANN's loader --------------- */

/* A mini FLANN SaveArchive (util/serialization.h's block rule, written here from its
 * behaviour): values into 64 KiB blocks, a block flushed when the next value does not fit, the
 * first block holding the 80-byte header (written raw, first_block_size set); each block
 * LZ4-compressed on its own (a stream decoder reads such blocks as FLANN's do). */
enum { FL_BLOCK = 65536, FL_HEAD = 80 };
typedef struct {
    uint8_t blk[FL_BLOCK];
    size_t off;
    int first;
    uint8_t *out;
    size_t n, cap;
} flw_t;

static void flw_raw(flw_t *w, const void *p, size_t size)
{
    if (w->n + size > w->cap) {
        w->cap = (w->n + size) * 2 + 4096;
        w->out = realloc(w->out, w->cap);
    }
    memcpy(w->out + w->n, p, size);
    w->n += size;
}

static void flw_flush(flw_t *w)
{
    static char comp[LZ4_COMPRESSBOUND(FL_BLOCK)];
    size_t skip = w->first ? FL_HEAD : 0;
    uint64_t cs = (uint64_t)LZ4_compress_default((const char *)w->blk + skip, comp,
                                                 (int)(w->off - skip), (int)sizeof comp);
    if (w->first) {
        uint64_t one = 1;
        memcpy(w->blk + 64, &one, 8);
        memcpy(w->blk + 72, &cs, 8);
        flw_raw(w, w->blk, FL_HEAD);
        w->first = 0;
    } else
        flw_raw(w, &cs, 8);
    flw_raw(w, comp, cs);
    w->off = 0;
}

static void flw_put(flw_t *w, const void *p, size_t size)
{
    if (w->off + size > FL_BLOCK)
        flw_flush(w);
    memcpy(w->blk + w->off, p, size);
    w->off += size;
}
static void flw_u64(flw_t *w, uint64_t v) { flw_put(w, &v, 8); }
static void flw_i32(flw_t *w, int32_t v) { flw_put(w, &v, 4); }
static void flw_f32(flw_t *w, float v) { flw_put(w, &v, 4); }
static void flw_bool(flw_t *w, int v)
{
    uint8_t b = (uint8_t)v;
    flw_put(w, &b, 1);
}

enum { SYN_OK, SYN_DEEP, SYN_OUT_OF_RANGE, SYN_DIVFEAT, SYN_EXTRA_BLOCK, SYN_NO_ZERO,
       SYN_TRUNCATED, SYN_TRAILING, SYN_SHORT, SYN_V10 };

static void syn_kd(flw_t *w, uint64_t lo, uint64_t hi, uint64_t n, int bad)
{
    if (hi - lo == 1) {
        flw_i32(w, (int32_t)(bad == SYN_OUT_OF_RANGE && lo == n - 1 ? n : lo));
        flw_f32(w, 0);
        flw_bool(w, 1);
        return;
    }
    uint64_t mid = bad == SYN_DEEP ? lo + 1 : (lo + hi) / 2; /* deep: a chain of n levels */
    flw_i32(w, bad == SYN_DIVFEAT ? 1 << 20 : 0);
    flw_f32(w, 0.5f);
    flw_bool(w, 0);
    syn_kd(w, lo, mid, n, bad);
    syn_kd(w, mid, hi, n, bad);
}

static void syn_single(flw_t *w, int32_t lo, int32_t hi, int bad)
{
    int leaf = hi - lo <= 10;
    flw_i32(w, leaf ? lo : 0);
    flw_i32(w, leaf ? hi : 0);
    flw_i32(w, leaf ? 0 : bad == SYN_DIVFEAT ? 1 << 20 : 0);
    flw_f32(w, 0);
    flw_f32(w, 0);
    flw_bool(w, leaf);
    if (!leaf) {
        int32_t mid = bad == SYN_DEEP ? lo + 1 : lo + (hi - lo) / 2;
        syn_single(w, lo, mid, bad);
        syn_single(w, mid, hi, bad);
    }
}

/* A FLANN 1.9.2 index blob of type algo over n x dim values, built here field by field as the
 * serialize() methods write them (a valid but arbitrary tree: balanced, split on component 0),
 * with defect bad. *len bytes, malloc'd. */
static uint8_t *syn_blob(int algo, uint64_t n, uint32_t dim, int bad, size_t *len)
{
    static flw_t w;
    memset(&w, 0, sizeof w);
    w.first = 1;
    uint8_t h[FL_HEAD] = {0};
    memcpy(h, bad == SYN_V10 ? "FLANN_INDEX_v1.0" : "FLANN_INDEX_v1.1", 16);
    memcpy(h + 24, "1.9.2", 5);
    wr32(h + 40, 8 /* FLANN_FLOAT32 */);
    wr32(h + 44, (uint32_t)algo);
    memcpy(h + 48, &n, 8);
    uint64_t d = dim;
    memcpy(h + 56, &d, 8);
    flw_put(&w, h, FL_HEAD); /* NNIndex::serialize's header, the block's first 80 bytes */
    flw_u64(&w, n);
    flw_u64(&w, dim);
    flw_u64(&w, n);
    flw_bool(&w, 0); /* save_dataset */
    flw_u64(&w, 0);  /* last_id_ */
    flw_u64(&w, 0);  /* ids_ */
    flw_bool(&w, 0); /* removed_ */
    flw_u64(&w, 0);  /* removed_count_ */
    if (algo == 1 /* FLANN_INDEX_KDTREE */) {
        flw_i32(&w, 2);
        for (int t = 0; t < 2; t++)
            syn_kd(&w, 0, n, n, bad);
    } else {
        flw_bool(&w, 0); /* reorder_ */
        flw_i32(&w, 10); /* leaf_max_size_ */
        flw_u64(&w, dim);
        for (uint32_t j = 0; j < dim; j++) {
            flw_f32(&w, -100);
            flw_f32(&w, 100);
        }
        flw_u64(&w, n);
        for (uint64_t i = 0; i < n; i++)
            flw_i32(&w, (int32_t)(bad == SYN_OUT_OF_RANGE && i == n - 1 ? n : i));
        syn_single(&w, 0, (int32_t)n, bad);
    }
    if (bad == SYN_TRAILING)
        flw_u64(&w, 0);
    flw_flush(&w);
    if (bad == SYN_EXTRA_BLOCK) {
        w.off = 8;
        memset(w.blk, 0, 8);
        flw_flush(&w);
    }
    if (bad == SYN_TRUNCATED)
        w.n -= 5; /* the last block's last bytes, and no zero after it */
    else if (bad == SYN_SHORT) {
        uint8_t pad[7] = {0};
        flw_raw(&w, pad, sizeof pad); /* 7 of the zero size's 8 bytes */
    } else if (bad != SYN_NO_ZERO) {
        uint64_t zero = 0;
        flw_raw(&w, &zero, 8);
    }
    *len = w.n;
    return w.out;
}

static int check_refuses(const uint8_t *b, size_t len, int algo, uint64_t n, uint32_t dim,
                         const char *want)
{
    char msg[256];
    int rc = avdb_flann_check(b, len, algo, n, dim, NULL, NULL, msg, sizeof msg);
    if (rc != -1 || !strstr(msg, want)) {
        printf("  rc %d, msg '%s', want '%s'\n", rc, msg, want);
        return 0;
    }
    return 1;
}

static const struct {
    int bad;
    const char *want;
} syn_cases[] = {
    {SYN_DEEP, "deeper than 1000 levels"},
    {SYN_OUT_OF_RANGE, " of 4000"},
    {SYN_DIVFEAT, "splits on component 1048576"},
    {SYN_EXTRA_BLOCK, "has a block after its last value"},
    {SYN_NO_ZERO, "lacks the zero block size"},
    {SYN_TRUNCATED, "is truncated"},
    {SYN_TRAILING, "has 8 bytes after its last value"},
    {SYN_SHORT, "lacks the zero block size"},
    {SYN_V10, "is not a FLANN_INDEX_v1.1 index"},
};

/* The checker alone on synthetic blobs of both index types: the valid one passes, each defect
 * is refused with its message. */
static void test_flann_check_synthetic(void)
{
    for (int algo = 1; algo <= 4; algo += 3) {
        size_t len;
        uint8_t *b = syn_blob(algo, VW_N, 8, SYN_OK, &len);
        char msg[256];
        int depth = -1;
        int rc = avdb_flann_check(b, len, algo, VW_N, 8, NULL, &depth, msg, sizeof msg);
        if (rc)
            printf("  algo %d: %s\n", algo, msg);
        CHECK(rc == 0);
        CHECK(depth > 0 && depth < 20);
        CHECK(check_refuses(b, len, algo, VW_N + 1, 8, "covers 4000 x 8 values"));
        CHECK(check_refuses(b, len, algo, VW_N, 9, "covers 4000 x 8 values"));
        CHECK(check_refuses(b, len, algo == 1 ? 4 : 1, VW_N, 8, "is not a FLANN float32"));
        CHECK(check_refuses(b, len - 1, algo, VW_N, 8, "lacks the zero block size"));
        CHECK(check_refuses(b, 79, algo, VW_N, 8, "shorter than FLANN's header"));
        free(b);
        for (size_t k = 0; k < sizeof syn_cases / sizeof *syn_cases; k++) {
            b = syn_blob(algo, VW_N, 8, syn_cases[k].bad, &len);
            if (!check_refuses(b, len, algo, VW_N, 8, syn_cases[k].want)) {
                printf("  algo %d, case %d\n", algo, syn_cases[k].bad);
                CHECK(0);
            }
            free(b);
        }
    }
}

/* A copy of version-2 file g (n bytes) with section 11's FLANN blob replaced by blob; CRCs
 * and sizes fixed (section 11 is the file's last). */
static uint8_t *with_vw_blob(const uint8_t *g, size_t n, const uint8_t *blob, size_t blen,
                             size_t *out_n)
{
    uint64_t o = sec_off(g, 11), head = 8 + 4 * VW_DV;
    size_t m = (size_t)(o + head) + blen;
    uint8_t *b = o + sec_size(g, 11) == n ? malloc(m) : NULL;
    *out_n = 0;
    if (!b)
        return NULL;
    memcpy(b, g, (size_t)(o + head));
    memcpy(b + o + head, blob, blen);
    uint64_t sz = head + blen, fb = m;
    memcpy(b + TABLE + 10 * ENTRY + 16, &sz, 8);
    memcpy(b + 24, &fb, 8);
    fix_crcs(b, 11);
    *out_n = m;
    return b;
}

/* The stored weighted index (section 11, the file's last) replaced by synthetic blobs with the
 * CRCs fixed: the valid one loads through FLANN itself (the checker's reading is FLANN's) and
 * searches; each defect is refused by avdb_vindex_new before FLANN, the process alive. Then
 * the a index's own bytes corrupted in place (CRC fixed): refused by avdb_load. And the fuzz
 * run's crash input (issue 12). */
static void test_flann_check_files(void)
{
    char err[256];
    float wt0[VW_DV];
    vw_weights(wt0, 0);
    CHECK(write_lips(tpath("vw.avdb"), wt0, err, sizeof err) == 0);
    uint8_t *g;
    size_t n;
    CHECK(check_read_file(tpath("vw.avdb"), &g, &n) == 0);
    for (int k = -1; k < (int)(sizeof syn_cases / sizeof *syn_cases); k++) {
        size_t blen, m;
        uint8_t *blob = syn_blob(4, VW_N, 8, k < 0 ? SYN_OK : syn_cases[k].bad, &blen);
        uint8_t *b = with_vw_blob(g, n, blob, blen, &m);
        free(blob);
        CHECK(b && write_bytes(tpath("bad.avdb"), b, m) == 0);
        free(b);
        avdb_t *db = NULL;
        int rc = avdb_load(tpath("bad.avdb"), &db, err, sizeof err);
        if (k >= 0 && syn_cases[k].bad == SYN_V10) {
            CHECK(rc == AVDB_EFORMAT && strstr(err, "not a FLANN float KD-tree-single"));
            continue;
        }
        CHECK(rc == 0);
        if (rc)
            continue;
        avdb_vindex_t *x = avdb_vindex_new(db, avdb_vindex_weights(db), 1, err, sizeof err);
        if (k < 0) {
            CHECK(x && avdb_vindex_stored(x));
            uint64_t idx[4];
            float d2[4];
            CHECK(x && avdb_vindex_knn(x, avdb_v(db, 7), 4, 0, idx, d2, err, sizeof err) >= 1);
            CHECK(x && idx[0] < VW_N);
        } else {
            CHECK(!x && strstr(err, "stored weighted lip vector index") &&
                  strstr(err, syn_cases[k].want) && !strchr(err, '\n'));
            if (x || !strstr(err, syn_cases[k].want))
                printf("  case %d: '%s'\n", syn_cases[k].bad, x ? "(loaded)" : err);
        }
        avdb_vindex_free(x);
        avdb_free(db);
    }
    /* the a index in place: its zero end made a block size, a block made longer than the
     * blob, the first block a byte shorter */
    uint64_t o = sec_off(g, 9), sz = sec_size(g, 9);
    uint8_t *m = malloc(n);
    uint64_t last = o + 80 + rd64(g + o + 72), p = last; /* the last block's size field */
    CHECK(p <= o + sz - 8);
    if (rd64(g + p) != 0)
        for (uint64_t s; (s = rd64(g + p)) != 0; p += 8 + s)
            last = p;
    CHECK(p == o + sz - 8); /* the zero ends the blob */
    memcpy(m, g, n);
    m[p] = 1;
    fix_crcs(m, 9);
    CHECK(load_fails_1(m, n, "the a index has a block after its last value"));
    if (last != p && last > o + 80) {
        memcpy(m, g, n);
        uint64_t s = rd64(m + last) + 9;
        memcpy(m + last, &s, 8);
        fix_crcs(m, 9);
        CHECK(load_fails_1(m, n, "the a index is truncated"));
    }
    memcpy(m, g, n);
    uint64_t f = rd64(m + o + 72) - 1;
    memcpy(m + o + 72, &f, 8);
    fix_crcs(m, 9);
    CHECK(load_fails_1(m, n, "the a index"));
    /* the real blobs pass, the a trees shallower than the bound */
    char msg[256];
    int depth = -1;
    CHECK(avdb_flann_check(g + o, sz, 1, VW_N, VW_DA, NULL, &depth, msg, sizeof msg) == 0);
    CHECK(depth > 0 && depth < AVDB_FLANN_MAX_DEPTH);
    free(m);
    free(g);
    /* the fuzz run's crash input: refused or searched, never an abort */
    char cp[4096];
    check_root_path("tests/fuzz/corpus/avdb/crash-vindex-flann-abort.avdb", cp, sizeof cp);
    avdb_t *db = NULL;
    if (avdb_load(cp, &db, err, sizeof err) == 0) {
        avdb_vindex_t *x = avdb_vindex_new(db, avdb_vindex_weights(db), 1, err, sizeof err);
        CHECK(!x && strstr(err, "stored weighted lip vector index"));
        avdb_vindex_free(x);
        avdb_free(db);
    } else
        CHECK(strstr(err, "index") != NULL);
}

int main(int argc, char **argv)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/test_avdb.XXXXXX");
    if (!mkdtemp(tmpdir))
        return 1;
    if (argc == 4 && !strcmp(argv[1], "--vindex-compare")) {
        rmdir(tmpdir);
        return vindex_compare(argv[2], argv[3]);
    }
    if (argc == 3 && !strcmp(argv[1], "--bench")) {
        int rc = bench((uint64_t)atoll(argv[2]));
        unlink(tpath("bench.avdb"));
        unlink(tpath("bench-noidx.avdb"));
        rmdir(tmpdir);
        return rc;
    }
    RUN(test_round_trip);
    RUN(test_reproducible);
    RUN(test_builder_rejects);
    RUN(test_corrupt);
    RUN(test_merge);
    RUN(test_knn);
    RUN(test_vindex_stored);
    RUN(test_vindex_builder);
    RUN(test_vindex_add);
    RUN(test_vindex_corrupt);
    RUN(test_vindex_old_file);
    RUN(test_flann_check_synthetic);
    RUN(test_flann_check_files);
    const char *files[] = {"rt.avdb",      "noidx.avdb",    "good.avdb",    "bad.avdb",
                           "A.avdb",       "B.avdb",        "AB.avdb",      "knn.avdb",
                           "vw.avdb",      "vw-none.avdb",  "vw-shard.avdb", "vw-off.avdb",
                           "vw-on.avdb",   "rep0.avdb",     "rep1.avdb",     "vw-add.avdb"};
    for (size_t i = 0; i < sizeof files / sizeof *files; i++)
        unlink(tpath(files[i]));
    rmdir(tmpdir);
    CHECK_EXIT();
}
