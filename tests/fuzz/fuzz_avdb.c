/* libFuzzer target: the AV database loader (lib/avdb, schemas/avdb.md) on arbitrary bytes,
 * handed over as a file (memfd) since avdb_load maps a path. For half the inputs the header
 * CRC and the CRCs of sections 1-8 are fixed up first so that mutated inputs reach the
 * structural and finiteness checks behind them. The CRCs of the FLANN index sections (9, 10)
 * are never fixed: FLANN's own loader does not validate a tree, and the CRC is the documented
 * guard in front of it (schemas/avdb.md), so a blob reaches FLANN only byte-exact as written.
 * Section 11 (version 2: the weighted lip-vector index's weights and FLANN header, checked by
 * avdb_load; its tree handed to FLANN only by avdb_vindex_new) has its CRC fixed too, so that
 * its checks are fuzzed, but a tree whose CRC had to be fixed is never loaded: then only the
 * weighted copy and its exact scan run (avdb_vindex_new without a tree). Every index blob is
 * checked whole (lib/avdb/flann_check.c, issue 12) before FLANN, whose loader aborts the
 * process on a blob it does not consume exactly: inputs crafted with valid CRCs must not
 * crash either.
 * Whatever the loader accepts must be safe to read and search. */
// fuzz-link: lib/avdb/avdb.c lib/avdb/flann_check.c lib/util/clock.c -lflann -llz4
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>
#include <zlib.h>

#include "avdb/avdb.h"

enum { TABLE = 256, ENTRY = 32, DATA_START = 576, DATA_START_2 = 640 };

/* Fix the CRCs of sections 1-8 (and 11 in a version 2 file) and the header's. 0 when section
 * 11's CRC had to be changed (its tree must not reach FLANN), else 1. */
static int fix_crcs(uint8_t *b, size_t len)
{
    if (len < DATA_START)
        return 1;
    uint32_t version;
    memcpy(&version, b + 8, 4);
    size_t ds = version == 2 ? DATA_START_2 : DATA_START;
    if (len < ds)
        return 1;
    int intact = 1;
    for (int s = 1; s <= (ds == DATA_START_2 ? 11 : 8); s++) {
        if (s == 9 || s == 10)
            continue;
        uint8_t *e = b + TABLE + (s - 1) * ENTRY;
        uint64_t off, sz;
        uint32_t old;
        memcpy(&off, e + 8, 8);
        memcpy(&sz, e + 16, 8);
        memcpy(&old, e + 24, 4);
        if (off > len || sz > len - off)
            continue;
        uint32_t c = (uint32_t)crc32(0, b + off, (uInt)sz);
        if (s == 11 && c != old)
            intact = 0;
        memcpy(e + 24, &c, 4);
    }
    memset(b + 20, 0, 4);
    uint32_t h = (uint32_t)crc32(0, b, (uInt)ds);
    memcpy(b + 20, &h, 4);
    return intact;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *b = malloc(size + 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    int vw_intact = 1; /* section 11 as written: its tree may reach FLANN */
    if (size && (data[size - 1] & 1))
        vw_intact = fix_crcs(b, size);
    int fd = memfd_create("fuzz-avdb", MFD_CLOEXEC);
    if (fd < 0 || (size && write(fd, b, size) != (ssize_t)size)) {
        if (fd >= 0)
            close(fd);
        free(b);
        return 0;
    }
    free(b);
    char path[64], err[256];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    avdb_t *db;
    int rc = avdb_load(path, &db, err, sizeof err);
    close(fd);
    if (rc)
        return 0;
    uint64_t n = avdb_n_frames(db);
    double sum = 0;
    for (uint64_t i = 0; i < n; i++) {
        uint64_t first, end;
        uint32_t s = avdb_sentence_of(db, i, &first, &end);
        if (s >= avdb_n_sentences(db) || first > i || end <= i)
            abort();
        sum += avdb_a(db, i)[avdb_dim_a(db) - 1] + avdb_v(db, i)[avdb_dim_v(db) - 1] +
               avdb_w(db, i)[avdb_n_exp(db) - 1] + avdb_silence(db, i) + (double)avdb_t_us(db, i);
    }
    for (uint32_t s = 0; s < avdb_n_sentences(db); s++) {
        uint64_t first, count;
        avdb_sentence(db, s, &first, &count);
        if (count == 0 || first + count > n || strlen(avdb_sentence_name(db, s)) > AVDB_NAME_MAX)
            abort();
    }
    for (uint32_t j = 0; j < avdb_n_exp(db); j++)
        sum += strlen(avdb_exp_name(db, j));
    sum += strlen(avdb_notes(db));
    (void)sum;
    if (n) {
        uint64_t idx[4];
        float d2[4];
        for (int key = 0; key < 2; key++) {
            const float *q = key ? avdb_v(db, n / 2) : avdb_a(db, n / 2);
            int got = avdb_knn(db, key, q, 4, 0, idx, d2, err, sizeof err);
            if (got < 1 || got > 4 || d2[0] != 0)
                abort(); /* an exact scan finds the query frame itself (or a duplicate) */
            for (int j = 0; j < got; j++)
                if (idx[j] >= n)
                    abort();
            if (avdb_has_index(db)) {
                got = avdb_knn(db, key, q, 4, 16, idx, d2, err, sizeof err);
                for (int j = 0; j < got; j++)
                    if (idx[j] >= n)
                        abort();
            }
        }
        /* the stored weighted lip-vector index: with its tree only when byte-exact */
        const float *wt = avdb_vindex_weights(db);
        if (wt) {
            avdb_vindex_t *x = avdb_vindex_new(db, wt, vw_intact, err, sizeof err);
            if (!x) {
                /* validated weights and header: only a product overflowing float, or a stored
                 * tree refused by the full check before FLANN (issue 12), may stop it */
                if (!strstr(err, "overflow") &&
                    !(vw_intact && strstr(err, "stored weighted lip vector index")))
                    abort();
                avdb_free(db);
                return 0;
            }
            if (avdb_vindex_stored(x) != vw_intact)
                abort(); /* a validated, byte-exact stored tree loads (else: the scan) */
            const float *q = avdb_v(db, n / 2);
            for (int exact = 0; exact < 2; exact++) {
                int got = avdb_vindex_knn(x, q, 4, exact, idx, d2, err, sizeof err);
                if (got < 1 || got > 4 || (exact && d2[0] != 0))
                    abort();
                for (int j = 0; j < got; j++)
                    if (idx[j] >= n)
                        abort();
            }
            avdb_vindex_free(x);
        }
    }
    avdb_free(db);
    return 0;
}
