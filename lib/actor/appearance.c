#include "appearance.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "render/render.h"
#include "util/geom.h"



int actor_vertex_materials(const ml_model_t *m, const float *nv, uint8_t *out)
{
    uint32_t nv_count = ml_n_vertices(m), nl;
    const uint32_t *lm = ml_landmarks(m, &nl);
    if (!lm || nl < 68)
        return -1;
    const uint32_t *masks = ml_region_masks(m);
    uint32_t nr = ml_n_regions(m);
    /* Region bit -> material by name, so the table follows the model file's names. */
    int region_mat[32];
    int eyeball_bits = 0, face_bits = 0;
    for (uint32_t r = 0; r < nr && r < 32; r++) {
        const char *n = ml_region_name(m, r);
        region_mat[r] = -1;
        if (strstr(n, "teeth"))
            region_mat[r] = RENDER_MAT_TEETH;
        else if (strstr(n, "gum") || strstr(n, "tongue"))
            region_mat[r] = RENDER_MAT_TONGUE;
        else if (strstr(n, "eyeball"))
            region_mat[r] = RENDER_MAT_EYE_WHITE, eyeball_bits |= 1 << r;
        else if (strstr(n, "mouth_socket") || strstr(n, "mouth socket") || strstr(n, "eye_socket") ||
                 strstr(n, "eye socket"))
            region_mat[r] = RENDER_MAT_MOUTH;
        else if (!strcmp(n, "face") || strstr(n, "face"))
            face_bits |= 1 << r;
    }
    /* Outer lip contour (landmarks 48–59) and brow polylines (17–21, 22–26) on the neutral. */
    float lip[24];
    float lip_z = 0;
    for (int i = 0; i < 12; i++) {
        lip[2 * i] = nv[3 * lm[48 + i]];
        lip[2 * i + 1] = nv[3 * lm[48 + i] + 1];
        lip_z += nv[3 * lm[48 + i] + 2] / 12;
    }
    float brow_top = -1e9f, brow_z = 0;
    for (int i = 17; i <= 26; i++) {
        if (nv[3 * lm[i] + 1] > brow_top)
            brow_top = nv[3 * lm[i] + 1];
        brow_z += nv[3 * lm[i] + 2] / 10;
    }
    /* Eye centres: mean of each eye's 6 landmarks; iris = eyeball vertices in front of the
     * eyeball's centre within a cone. */
    float eye_c[2][3] = {{0}};
    for (int e = 0; e < 2; e++)
        for (int i = 0; i < 6; i++)
            for (int k = 0; k < 3; k++)
                eye_c[e][k] += nv[3 * lm[36 + 6 * e + i] + k] / 6;
    for (uint32_t v = 0; v < nv_count; v++) {
        const float *p = nv + 3 * v;
        uint32_t bits = masks ? masks[v] : 0;
        int mat = RENDER_MAT_SKIN;
        for (uint32_t r = 0; r < nr && r < 32; r++)
            if ((bits >> r & 1) && region_mat[r] >= 0)
                mat = region_mat[r];
        if (bits & (uint32_t)eyeball_bits) {
            int e = fabsf(p[0] - eye_c[0][0]) < fabsf(p[0] - eye_c[1][0]) ? 0 : 1;
            float dx = p[0] - eye_c[e][0], dy = p[1] - eye_c[e][1];
            if (dx * dx + dy * dy < 0.55f * 0.55f && p[2] > eye_c[e][2] - 0.3f)
                mat = RENDER_MAT_IRIS;
        } else if (mat == RENDER_MAT_SKIN && (bits & (uint32_t)face_bits)) {
            if (geom_inside_polygon(lip, 12, p[0], p[1]) && p[2] > lip_z - 1.5f)
                mat = RENDER_MAT_LIPS;
            for (int i = 17; i < 26; i++) {
                if (i == 21)
                    continue; /* the two brows are separate polylines */
                const float *a = nv + 3 * lm[i], *b = nv + 3 * lm[i + 1];
                if (geom_segment_distance(p[0], p[1], a[0], a[1], b[0], b[1]) < 0.45f &&
                    p[1] > 0.5f * (a[1] + b[1]) - 0.5f && fabsf(p[2] - brow_z) < 2.5f)
                    mat = RENDER_MAT_BROW;
            }
        } else if (mat == RENDER_MAT_SKIN && p[1] > brow_top + 4.0f) {
            mat = RENDER_MAT_BROW; /* scalp: hair */
        }
        out[v] = (uint8_t)mat;
    }
    return 0;
}
