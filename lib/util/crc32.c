#include "util/crc32.h"

#include <zlib.h>

/* zlib's table CRC, any length (zlib takes uInt lengths). */
static uint32_t crc32_table(uint32_t crc, const uint8_t *p, size_t len)
{
    uLong c = crc;
    while (len > 0) {
        uInt n = len > (1u << 30) ? (1u << 30) : (uInt)len;
        c = crc32(c, p, n);
        p += n;
        len -= n;
    }
    return (uint32_t)c;
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define AVF_CRC32_FOLD 1

/* Folding with carry-less multiplication (PCLMULQDQ), as in Gopal et al., "Fast CRC
 * Computation for Generic Polynomials Using PCLMULQDQ Instruction" (Intel, 2009), written for
 * the frame stream: a 1.5 MB RGB-D frame is checksummed by every stage that reads it, and
 * zlib's table CRC was 11 % of mlfit's run time (0.39 ms a frame here).
 *
 * Reflected CRC-32: the register R(c, M) after message M from register c is the residue of
 * M(x) x^32 + c(x) x^(8|M|) modulo P, and XORing c into M's first four bytes gives the same
 * residue from c = 0. A 128-bit block X followed by D bits is congruent to X x^D folded onto the
 * block D bits later: its low quadword (the higher-degree half in reflected order) times
 * x^(D+64-32) mod P and its high quadword times x^(D-32) mod P, XORed there (the -32 and the
 * constants' << 1 come from the reflected product's one-bit offset). The message is folded
 * four blocks at a time (D = 512), then one (D = 128), into one 16-byte block B with
 * R(0, B) = R(c, M); the table CRC finishes B and the tail. No Barrett reduction is needed.
 * The constants are (x^n mod P) bit-reflected and shifted left once; test_crc32 checks
 * the folded path against the bitwise definition at every length around the block sizes (a
 * wrong constant fails it). */
#define K_544 0x154442bd4ull /* x^(512+32): fold by 4 blocks, low quadword */
#define K_480 0x1c6e41596ull /* x^(512-32): fold by 4 blocks, high quadword */
#define K_160 0x1751997d0ull /* x^(128+32): fold by 1 block, low quadword */
#define K_96 0x0ccaa009eull  /* x^(128-32): fold by 1 block, high quadword */

__attribute__((target("pclmul,sse2"))) static inline __m128i fold(__m128i x, __m128i k,
                                                                  __m128i next)
{
    __m128i lo = _mm_clmulepi64_si128(x, k, 0x00);
    __m128i hi = _mm_clmulepi64_si128(x, k, 0x11);
    return _mm_xor_si128(_mm_xor_si128(lo, hi), next);
}

/* The CRC (zlib's convention) of p[0..len), len >= 64. */
__attribute__((target("pclmul,sse2"))) static uint32_t crc32_fold(uint32_t crc, const uint8_t *p,
                                                                  size_t len)
{
    const __m128i k4 = _mm_set_epi64x((long long)K_480, (long long)K_544);
    const __m128i k1 = _mm_set_epi64x((long long)K_96, (long long)K_160);
    __m128i x0 = _mm_loadu_si128((const __m128i *)p);
    __m128i x1 = _mm_loadu_si128((const __m128i *)(p + 16));
    __m128i x2 = _mm_loadu_si128((const __m128i *)(p + 32));
    __m128i x3 = _mm_loadu_si128((const __m128i *)(p + 48));
    x0 = _mm_xor_si128(x0, _mm_cvtsi32_si128((int)~crc)); /* the register into the first bytes */
    p += 64;
    len -= 64;
    while (len >= 64) {
        x0 = fold(x0, k4, _mm_loadu_si128((const __m128i *)p));
        x1 = fold(x1, k4, _mm_loadu_si128((const __m128i *)(p + 16)));
        x2 = fold(x2, k4, _mm_loadu_si128((const __m128i *)(p + 32)));
        x3 = fold(x3, k4, _mm_loadu_si128((const __m128i *)(p + 48)));
        p += 64;
        len -= 64;
    }
    x0 = fold(x0, k1, x1);
    x0 = fold(x0, k1, x2);
    x0 = fold(x0, k1, x3);
    while (len >= 16) {
        x0 = fold(x0, k1, _mm_loadu_si128((const __m128i *)p));
        p += 16;
        len -= 16;
    }
    uint8_t b[16];
    _mm_storeu_si128((__m128i *)b, x0);
    /* R(0, B): zlib starts from register ~crc, so crc = ~0 starts it from 0 */
    uint32_t c = crc32_table(0xFFFFFFFFu, b, sizeof b);
    return crc32_table(c, p, len);
}
#endif

/* Below this the table is as fast and the set-up is not worth it. */
#define FOLD_MIN 256

uint32_t avf_crc32_update(uint32_t crc, const void *data, size_t len)
{
#ifdef AVF_CRC32_FOLD
    if (len >= FOLD_MIN && __builtin_cpu_supports("pclmul"))
        return crc32_fold(crc, data, len);
#endif
    return crc32_table(crc, data, len);
}

uint32_t avf_crc32(const void *data, size_t len) { return avf_crc32_update(0, data, len); }
