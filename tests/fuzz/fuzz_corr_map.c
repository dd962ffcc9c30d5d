/* libFuzzer target: the MediaPipe correspondence map parser (schemas/facemodel-mediapipe.md) on
 * arbitrary bytes. The final crc32 line is fixed up first so that mutated inputs reach the
 * line and value checks behind it. Whatever the parser accepts must evaluate safely on a mesh
 * of the size its header names. */
// fuzz-link: lib/correspond/*.c lib/util/quat.c lib/util/crc32.c
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "correspond/correspond.h"

/* Rewrite the hex digits of the last "crc32 XXXXXXXX\n" line to the CRC of what precedes it. */
static void fix_crc(char *b, size_t len)
{
    const size_t line = 15; /* "crc32 " + 8 hex + "\n" */
    if (len < line || memcmp(b + len - line, "crc32 ", 6) || b[len - 1] != '\n')
        return;
    uint32_t c = (uint32_t)crc32(0, (const Bytef *)b, (uInt)(len - line));
    char hex[9];
    snprintf(hex, sizeof hex, "%08x", c);
    memcpy(b + len - line + 6, hex, 8);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *b = malloc(size + 1);
    if (!b)
        return 0;
    memcpy(b, data, size);
    fix_crc(b, size);
    static corr_map_t map;
    char err[256];
    if (corr_parse(b, size, &map, err, sizeof err) == CORR_OK && map.model_vertices <= 100000 &&
        map.model_triangles <= 200000) {
        float *v = calloc(3 * (size_t)map.model_vertices, sizeof(float));
        uint32_t *tri = calloc(3 * (size_t)map.model_triangles, sizeof(uint32_t));
        float out[3 * CORR_N_POINTS];
        if (v && tri && corr_check_model(&map, map.model_vertices, tri, map.model_triangles, err,
                                         sizeof err) != CORR_EARG)
            corr_eval(&map, v, tri, out);
        free(v), free(tri);
    }
    free(b);
    return 0;
}
