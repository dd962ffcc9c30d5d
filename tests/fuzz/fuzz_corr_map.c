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

/* A zero mesh of the largest size evaluated, allocated once (not 0.9 MB calloc'd and freed per
 * input for the real map's 24 591 vertices and 49 k triangles). */
enum { MAX_V = 100000, MAX_T = 200000 };
static float *mesh_v;
static uint32_t *mesh_t;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    mesh_v = calloc(3 * (size_t)MAX_V, sizeof *mesh_v);
    mesh_t = calloc(3 * (size_t)MAX_T, sizeof *mesh_t);
    if (!mesh_v || !mesh_t)
        abort();
    return 0;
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
    if (corr_parse(b, size, &map, err, sizeof err) == CORR_OK && map.model_vertices <= MAX_V &&
        map.model_triangles <= MAX_T) {
        /* the mesh the header names: the last model_vertices / model_triangles entries of the
         * zeroed arrays, so that a read past its end is past theirs (ASan's redzone) */
        const float *v = mesh_v + 3 * (size_t)(MAX_V - map.model_vertices);
        const uint32_t *tri = mesh_t + 3 * (size_t)(MAX_T - map.model_triangles);
        float out[3 * CORR_N_POINTS];
        if (corr_check_model(&map, map.model_vertices, tri, map.model_triangles, err,
                             sizeof err) != CORR_EARG)
            corr_eval(&map, v, tri, out);
    }
    free(b);
    return 0;
}
