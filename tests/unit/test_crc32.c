/* lib/util/crc32 against the definition: the published check value of CRC-32/IEEE
 * ("123456789" -> 0xCBF43926), the empty input, a bit-by-bit reference written from the
 * polynomial (no table), and chaining in pieces of every split. The frame stream uses this
 * CRC itself (test_frame checks a frame's stored CRC against avf_crc32). */
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "util/crc32.h"

/* The reflected CRC-32 one bit at a time: no table, so it cannot share a table's mistake. */
static uint32_t crc_bitwise(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static void known_answers(void)
{
    CHECK(avf_crc32("123456789", 9) == 0xCBF43926u);
    CHECK(avf_crc32(NULL, 0) == 0);
    CHECK(avf_crc32("a", 1) == 0xE8B7BE43u);
    CHECK(avf_crc32_update(0, NULL, 0) == 0);
}

static void matches_definition(void)
{
    uint8_t buf[3000];
    uint32_t x = 12345;
    for (size_t i = 0; i < sizeof buf; i++) {
        x = x * 1103515245u + 12345u;
        buf[i] = (uint8_t)(x >> 16);
    }
    for (size_t n = 0; n <= sizeof buf; n += 97)
        CHECK(avf_crc32(buf, n) == crc_bitwise(buf, n));
    uint32_t whole = avf_crc32(buf, sizeof buf);
    for (size_t cut = 0; cut <= sizeof buf; cut += 211)
        CHECK(avf_crc32_update(avf_crc32(buf, cut), buf + cut, sizeof buf - cut) == whole);
    buf[1500] ^= 1; /* one flipped bit changes it */
    CHECK(avf_crc32(buf, sizeof buf) != whole);
}

int main(void)
{
    RUN(known_answers);
    RUN(matches_definition);
    CHECK_EXIT();
}
