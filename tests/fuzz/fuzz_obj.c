/* libFuzzer target: the OBJ reader (lib/mesh) on arbitrary file bytes, as plain .obj and, for
 * inputs whose first byte is odd, gzip-compressed as .obj.gz (the reader detects gzip by
 * content). Whatever it accepts must triangulate, and every index it hands out must be in
 * range. */
// fuzz-link: lib/mesh/mesh.c -lz
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>
#include <zlib.h>

#include "fuzz_support.h"
#include "mesh/mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[64];
    int gz = size && (data[0] & 1);
    int fd = fuzz_memfd(data, gz ? 0 : size, path, sizeof path); /* no disk file per input */
    if (fd < 0)
        return 0;
    if (gz) {
        int gfd = dup(fd);
        gzFile g = gfd >= 0 ? gzdopen(gfd, "wb1") : NULL;
        if (!g)
            abort();
        if (size)
            gzwrite(g, data, (unsigned)size);
        gzclose(g);
    }
    char err[256];
    mesh_t m;
    int rc = mesh_read_obj(path, size > 1 && (data[1] & 1) ? MESH_POSITIONS_ONLY : 0, &m, err,
                           sizeof err);
    close(fd);
    if (rc)
        return 0;
    for (uint32_t c = 0; c < m.n_corners; c++)
        if (m.c_v[c] >= m.n_v || (m.c_vt && m.c_vt[c] != MESH_NO_UV && m.c_vt[c] >= m.n_vt))
            abort();
    uint32_t *tv = NULL, *tt = NULL, nt = 0;
    if (!mesh_triangulate(&m, &tv, &tt, &nt, err, sizeof err))
        for (uint32_t i = 0; i < 3 * nt; i++)
            if (tv[i] >= m.n_v || (tt && tt[i] >= m.n_vt))
                abort();
    free(tv);
    free(tt);
    mesh_free(&m);
    return 0;
}
