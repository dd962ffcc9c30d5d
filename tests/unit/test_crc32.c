/* lib/util/crc32 against the definition: the published check value of CRC-32/IEEE
 * ("123456789" -> 0xCBF43926), the empty input, a bit-by-bit reference written from the
 * polynomial (no table), and chaining in pieces of every split. Inputs of 256 bytes and more
 * take the carry-less-multiply folding path on x86-64 CPUs with PCLMULQDQ (lib/util/crc32.c):
 * it is checked against the same bitwise reference at every length around its block sizes,
 * unaligned, continued from arbitrary registers, and on a 1.5 MB image-sized payload. The frame
 * stream uses this CRC itself (test_frame checks a frame's stored CRC against avf_crc32). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "util/crc32.h"

/* The reflected CRC-32 one bit at a time: no table, so it cannot share a table's mistake. */
static uint32_t crc_bitwise_from(uint32_t crc, const uint8_t *p, size_t n)
{
    uint32_t c = ~crc;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static uint32_t crc_bitwise(const uint8_t *p, size_t n) { return crc_bitwise_from(0, p, n); }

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

static void fill(uint8_t *buf, size_t n, uint32_t x)
{
    for (size_t i = 0; i < n; i++) {
        x = x * 1103515245u + 12345u;
        buf[i] = (uint8_t)(x >> 16);
    }
}

/* The folding path: every length from 200 to 700 bytes (the 256-byte switch-over, the 64-byte
 * main loop's remainders, the 16-byte loop's and the table's tail), each at four alignments
 * and from a register that is not 0. */
static void folded_lengths(void)
{
    static uint8_t buf[720];
    fill(buf, sizeof buf, 777);
    int bad = 0;
    for (size_t n = 200; n <= 700; n++)
        for (size_t off = 0; off < 4; off++) {
            uint32_t from = 0x9E3779B9u * (uint32_t)(n + off);
            bad += avf_crc32_update(from, buf + off * 5, n) != crc_bitwise_from(from, buf + off * 5, n);
        }
    CHECK(bad == 0);
}

/* An RGB-D frame's payload size, its CRC whole and continued across a split; and one flipped
 * bit deep inside changes it (a fold that dropped a block would not see it). */
static void folded_image_payload(void)
{
    size_t n = 640 * 480 * 5 + 17;
    uint8_t *buf = malloc(n);
    CHECK(buf != NULL);
    if (!buf)
        return;
    fill(buf, n, 4242);
    uint32_t whole = avf_crc32(buf, n);
    CHECK(whole == crc_bitwise(buf, n));
    CHECK(avf_crc32_update(avf_crc32(buf, 1000003), buf + 1000003, n - 1000003) == whole);
    buf[n / 2 + 3] ^= 0x10;
    CHECK(avf_crc32(buf, n) != whole);
    CHECK(avf_crc32(buf, n) == crc_bitwise(buf, n));
    free(buf);
}

int main(void)
{
    RUN(known_answers);
    RUN(matches_definition);
    RUN(folded_lengths);
    RUN(folded_image_payload);
    CHECK_EXIT();
}
