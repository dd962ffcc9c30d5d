/* The one CRC-32 of the project: IEEE 802.3, reflected, polynomial 0xEDB88320, initial and
 * final value ~0 -- the checksum of the frame stream's header, of the model, map, acoustic
 * model and database files (schemas/), and of zlib and PNG. The table is zlib's, a static
 * const array (zlib 1.2.12+ built without DYNAMIC_CRC_TABLE, as Debian's is), so the
 * functions are thread-safe, need no set-up call, and take any length (zlib's 32-bit length
 * limit is handled here). */
#ifndef AVFACE_CRC32_H
#define AVFACE_CRC32_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The CRC of data[0..len) continued from crc, the CRC of what came before (0 for nothing):
 * avf_crc32_update(avf_crc32_update(0, a, n), b, m) is the CRC of a then b. data may be NULL
 * when len is 0. */
uint32_t avf_crc32_update(uint32_t crc, const void *data, size_t len);

/* The CRC of data[0..len): avf_crc32_update(0, data, len). "123456789" gives 0xCBF43926. */
uint32_t avf_crc32(const void *data, size_t len);

#ifdef __cplusplus
}
#endif

#endif
