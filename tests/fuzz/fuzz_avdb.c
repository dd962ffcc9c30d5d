/* libFuzzer target: the AV database loader (lib/avdb, schemas/avdb.md) on arbitrary bytes,
 * handed over as a file (memfd) since avdb_load maps a path. For half the inputs the header
 * CRC and the CRCs of sections 1-8 are fixed up first so that mutated inputs reach the
 * structural and finiteness checks behind them. The CRCs of the FLANN index sections (9, 10)
 * are never fixed: FLANN's own loader does not validate a tree, and the CRC is the documented
 * guard in front of it (schemas/avdb.md), so a blob reaches FLANN only byte-exact as written.
 * Whatever the loader accepts must be safe to read and search. */
// fuzz-link: lib/avdb/avdb.c -lflann
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>
#include <zlib.h>

#include "avdb/avdb.h"

enum { TABLE = 256, ENTRY = 32, DATA_START = 576 };

static void fix_crcs(uint8_t *b, size_t len)
{
    if (len < DATA_START)
        return;
    for (int s = 1; s <= 8; s++) {
        uint8_t *e = b + TABLE + (s - 1) * ENTRY;
        uint64_t off, sz;
        memcpy(&off, e + 8, 8);
        memcpy(&sz, e + 16, 8);
        if (off > len || sz > len - off)
            continue;
        uint32_t c = (uint32_t)crc32(0, b + off, (uInt)sz);
        memcpy(e + 24, &c, 4);
    }
    memset(b + 20, 0, 4);
    uint32_t h = (uint32_t)crc32(0, b, DATA_START);
    memcpy(b + 20, &h, 4);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *b = malloc(size + 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    if (size && (data[size - 1] & 1))
        fix_crcs(b, size);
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
    }
    avdb_free(db);
    return 0;
}
