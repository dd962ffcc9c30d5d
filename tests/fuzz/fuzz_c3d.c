/* libFuzzer target: the C3D reader on arbitrary bytes; whatever it accepts must be internally
 * consistent and must survive a write/read round trip through the writer. */
// fuzz-link: lib/c3d/c3d.c
// fuzz-max-len: 16384
/* 16 KiB = 32 blocks: the 512-byte header, a parameter section starting at any block up to
 * 32 and up to 31 blocks long (or overstated: the clamp to the file's end), every record kind
 * parse_params knows (groups, types -1/1/2/4, 0..7 dimensions, LABELS continued in LABELS2),
 * and a data section of several frames of points and analog samples in each processor format.
 * Past the header and parameters the reader's work is one loop per frame, the same code for
 * frame 5 as for frame 5000; larger inputs only add frames to convert and write back (the long
 * run at the default 64 KiB fell to 286 exec/s as inputs grew to the cap). Neither cap reaches
 * more than 65535 frames (LONG_FRAMES: >= 128 KiB of data) or a parameter pointer past block
 * 128. The header's counts alone (65535 points, no frames) still drive the writer's
 * oversized-parameter-section refusal. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "c3d/c3d.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[256];
    c3d_t c;
    c3d_init(&c);
    if (c3d_read_mem(data, size, &c, err, sizeof err) != C3D_OK)
        return 0;
    double sum = 0;
    for (uint32_t f = 0; f < c.n_frames; f++)
        for (uint32_t i = 0; i < c.n_points; i++) {
            const float *p = c3d_point(&c, f, i);
            if (!p)
                abort();
            sum += p[0] + p[1] + p[2] + c3d_residual(&c, f, i);
        }
    for (size_t k = 0; k < (size_t)c.n_frames * c.analog_per_frame * c.n_analog; k++)
        sum += c.analog[k];
    for (uint32_t i = 0; i < c.n_points; i++)
        if (strlen(c3d_label(&c, i)) > C3D_LABEL_MAX)
            abort();
    (void)sum;
    uint8_t *buf;
    size_t len;
    if (c3d_write_mem(&c, &buf, &len, err, sizeof err) == C3D_OK) {
        c3d_t r;
        c3d_init(&r);
        if (c3d_read_mem(buf, len, &r, err, sizeof err) != C3D_OK)
            abort(); /* the writer's own output must always read back */
        if (r.n_points != c.n_points || r.n_frames != c.n_frames)
            abort();
        c3d_free(&r);
        free(buf);
    }
    c3d_free(&c);
    return 0;
}
