#include "util/crc32.h"

#include <zlib.h>

uint32_t avf_crc32_update(uint32_t crc, const void *data, size_t len)
{
    uLong c = crc;
    const Bytef *p = data;
    while (len > 0) { /* zlib takes uInt lengths */
        uInt n = len > (1u << 30) ? (1u << 30) : (uInt)len;
        c = crc32(c, p, n);
        p += n;
        len -= n;
    }
    return (uint32_t)c;
}

uint32_t avf_crc32(const void *data, size_t len) { return avf_crc32_update(0, data, len); }
