/* Internal to lib/avdb: the database file's and FLANN's stored integers, read from bytes that
 * may be unaligned (a memory-mapped file, a blob inside it). Host order: both are written on
 * x86-64 in its own order, little-endian as schemas/avdb.md states. */
#ifndef AVF_AVDB_BYTES_H
#define AVF_AVDB_BYTES_H

#include <stdint.h>
#include <string.h>

static inline uint32_t le32(const uint8_t *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

static inline uint64_t le64(const uint8_t *p)
{
    uint64_t v;
    memcpy(&v, p, 8);
    return v;
}

#endif
