/* Avatar names, map files and the VMC pose convention (avatar.h has the contracts). */
#include "avatar/avatar.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

static const char *const arkit52[52] = {
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft",
    "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft",
    "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut",
};

/* ARKit targets that are one symmetric shape where the ICT model has two halves. */
static const char *const arkit_merged[] = {"browInnerUp", "cheekPuff"};

const char *const *avatar_arkit_names(uint32_t *n)
{
    if (n)
        *n = 52;
    return arkit52;
}

int avatar_arkit_name(const char *name, char *out, size_t outsz)
{
    size_t len = name ? strlen(name) : 0;
    if (!len || !outsz)
        return AVATAR_EARG;
    const char *side = NULL;
    if (len > 2 && name[len - 2] == '_' && (name[len - 1] == 'L' || name[len - 1] == 'R'))
        side = name[len - 1] == 'L' ? "Left" : "Right";
    int w = side ? snprintf(out, outsz, "%.*s%s", (int)(len - 2), name, side)
                 : snprintf(out, outsz, "%s", name);
    if (w < 0 || (size_t)w >= outsz)
        return AVATAR_EARG;
    if (side) { /* browInnerUp_L -> browInnerUp: ARKit has one shape for both halves */
        for (size_t k = 0; k < sizeof arkit_merged / sizeof *arkit_merged; k++)
            if (strlen(arkit_merged[k]) == len - 2 && !strncmp(name, arkit_merged[k], len - 2))
                snprintf(out, outsz, "%s", arkit_merged[k]);
    }
    return AVATAR_OK;
}

struct avatar_map {
    uint32_t n_src, n_tgt;
    char (*src)[AVATAR_NAME_MAX + 1];
    char (*want)[AVATAR_NAME_MAX + 1]; /* each source's target name, "" = left out */
    char (*tgt)[AVATAR_NAME_MAX + 1];  /* distinct targets in order of first source */
    int *tgt_of;                       /* per source: target index or -1 */
    uint32_t *count;                   /* per target: number of sources */
};

/* Number the distinct non-empty names of want[] in order of first appearance. */
static void renumber(avatar_map_t *m)
{
    m->n_tgt = 0;
    for (uint32_t i = 0; i < m->n_src; i++) {
        m->tgt_of[i] = -1;
        if (!m->want[i][0])
            continue;
        uint32_t k = 0;
        while (k < m->n_tgt && strcmp(m->tgt[k], m->want[i]))
            k++;
        if (k == m->n_tgt) {
            memcpy(m->tgt[k], m->want[i], sizeof m->tgt[k]);
            m->count[k] = 0;
            m->n_tgt++;
        }
        m->tgt_of[i] = (int)k;
        m->count[k]++;
    }
}

avatar_map_t *avatar_map_new(const char *const *src_names, uint32_t n_src, int arkit, char *err,
                             size_t errsz)
{
    avatar_map_t *m = calloc(1, sizeof *m);
    size_t n = n_src ? n_src : 1;
    if (m) {
        m->src = calloc(n, sizeof *m->src);
        m->want = calloc(n, sizeof *m->want);
        m->tgt = calloc(n, sizeof *m->tgt);
        m->tgt_of = calloc(n, sizeof *m->tgt_of);
        m->count = calloc(n, sizeof *m->count);
    }
    if (!m || !m->src || !m->want || !m->tgt || !m->tgt_of || !m->count) {
        avatar_map_free(m);
        err_set(err, errsz, "out of memory for a map of %u names", n_src);
        return NULL;
    }
    m->n_src = n_src;
    for (uint32_t i = 0; i < n_src; i++) {
        const char *s = src_names[i];
        if (!s || !*s || strlen(s) > AVATAR_NAME_MAX) {
            err_set(err, errsz, "expression %u: name '%s' is empty or longer than %d bytes", i,
                    s ? s : "", AVATAR_NAME_MAX);
            avatar_map_free(m);
            return NULL;
        }
        memcpy(m->src[i], s, strlen(s) + 1);
        if (arkit)
            avatar_arkit_name(s, m->want[i], sizeof m->want[i]);
        else
            memcpy(m->want[i], s, strlen(s) + 1);
    }
    renumber(m);
    return m;
}

void avatar_map_free(avatar_map_t *m)
{
    if (!m)
        return;
    free(m->src);
    free(m->want);
    free(m->tgt);
    free(m->tgt_of);
    free(m->count);
    free(m);
}

uint32_t avatar_map_n_targets(const avatar_map_t *m) { return m->n_tgt; }

const char *avatar_map_target(const avatar_map_t *m, uint32_t i)
{
    return i < m->n_tgt ? m->tgt[i] : NULL;
}

int avatar_map_target_of(const avatar_map_t *m, uint32_t i)
{
    return i < m->n_src ? m->tgt_of[i] : -1;
}

void avatar_map_apply(const avatar_map_t *m, const float *w, float *out)
{
    for (uint32_t k = 0; k < m->n_tgt; k++)
        out[k] = 0;
    for (uint32_t i = 0; i < m->n_src; i++)
        if (m->tgt_of[i] >= 0)
            out[m->tgt_of[i]] += w[i];
    for (uint32_t k = 0; k < m->n_tgt; k++)
        if (m->count[k] > 1)
            out[k] /= (float)m->count[k];
}

/* Split line into whitespace-separated fields (in place); returns how many (up to max+1, so
 * the caller can tell "too many"). */
static int split_fields(char *line, char **f, int max)
{
    int n = 0;
    char *p = line;
    while (*p) {
        while (*p && isspace((unsigned char)*p))
            p++;
        if (!*p)
            break;
        if (n > max)
            return n;
        f[n++] = p;
        while (*p && !isspace((unsigned char)*p))
            p++;
        if (*p)
            *p++ = 0;
    }
    return n;
}

int avatar_map_load_fp(avatar_map_t *m, FILE *fp, const char *path, char *err, size_t errsz)
{
    char (*want)[AVATAR_NAME_MAX + 1] = malloc(m->n_src * sizeof *want + 1);
    long *seen = calloc(m->n_src + 1, sizeof *seen);
    if (!want || !seen) {
        free(want);
        free(seen);
        err_set(err, errsz, "out of memory reading '%s'", path);
        return AVATAR_ENOMEM;
    }
    memcpy(want, m->want, m->n_src * sizeof *want);
    char line[1024];
    int rc = AVATAR_OK;
    long lineno = 0;
    while (fgets(line, sizeof line, fp)) {
        lineno++;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n' && !feof(fp)) {
            err_set(err, errsz, "%s:%ld: line longer than %zu bytes", path, lineno,
                    sizeof line - 2);
            rc = AVATAR_EFORMAT;
            break;
        }
        char *hash = strchr(line, '#');
        if (hash)
            *hash = 0;
        char *f[3];
        int nf = split_fields(line, f, 2);
        if (nf == 0)
            continue;
        if (nf == 1) {
            err_set(err, errsz, "%s:%ld: '%s' has no target (write 'NAME TARGET', or 'NAME -' "
                    "to leave it out)", path, lineno, f[0]);
            rc = AVATAR_EFORMAT;
            break;
        }
        if (nf > 2) {
            err_set(err, errsz, "%s:%ld: more than two fields (write 'NAME TARGET', or "
                    "'NAME -')", path, lineno);
            rc = AVATAR_EFORMAT;
            break;
        }
        uint32_t i = 0;
        while (i < m->n_src && strcmp(m->src[i], f[0]))
            i++;
        if (i == m->n_src) {
            err_set(err, errsz, "%s:%ld: '%s' is not one of the model's %u expression names "
                    "(e.g. '%s')", path, lineno, f[0], m->n_src, m->n_src ? m->src[0] : "");
            rc = AVATAR_EFORMAT;
            break;
        }
        if (seen[i]) {
            err_set(err, errsz, "%s:%ld: '%s' is mapped twice (line %ld too)", path, lineno,
                    f[0], seen[i]);
            rc = AVATAR_EFORMAT;
            break;
        }
        seen[i] = lineno;
        if (strlen(f[1]) > AVATAR_NAME_MAX) {
            err_set(err, errsz, "%s:%ld: target name longer than %d bytes", path, lineno,
                    AVATAR_NAME_MAX);
            rc = AVATAR_EFORMAT;
            break;
        }
        if (!strcmp(f[1], "-"))
            want[i][0] = 0;
        else
            memcpy(want[i], f[1], strlen(f[1]) + 1);
    }
    if (rc == AVATAR_OK && ferror(fp)) {
        err_set(err, errsz, "cannot read map file '%s': %s", path, strerror(errno));
        rc = AVATAR_EIO;
    }
    if (rc == AVATAR_OK) {
        memcpy(m->want, want, m->n_src * sizeof *want);
        renumber(m);
    }
    free(want);
    free(seen);
    return rc;
}

int avatar_map_load(avatar_map_t *m, const char *path, char *err, size_t errsz)
{
    FILE *fp = fopen(path, "r");
    if (!fp) {
        err_set(err, errsz, "cannot open map file '%s': %s", path, strerror(errno));
        return AVATAR_EIO;
    }
    int rc = avatar_map_load_fp(m, fp, path, err, errsz);
    fclose(fp);
    return rc;
}

/* Our head pose to VMC's (Unity's) convention.
 *
 * Ours: camera coordinates, right-handed, +x right in the image, +y up, +z towards the
 * viewer, cm; the model's face looks along its +z (at the camera when the rotation is the
 * identity), so the performer's left is the camera's +x. Unity: left-handed, +x right, +y
 * up, +z forward, metres; a humanoid (VRM) avatar at rest faces +z and its left is -x. VMC's
 * Bone/Pos is a bone's local pose in that convention, so the head pose is written in the
 * avatar's own frame, anatomically (performer turns to their left -> the avatar turns to its
 * left; the receiver mirrors the view if it wants a mirror): the change of basis is the
 * reflection M = diag(-1, 1, 1) (our +x = performer's left = avatar's -x; up and forward
 * kept). Positions: p' = M p / 100. Rotations: R' = M R M. Conjugating by a reflection keeps
 * the rotation angle's magnitude but reverses its sense and reflects the axis: R(a, th) ->
 * R(M a, -th), so the quaternion (w, x, y, z) becomes (w, -(M (x, y, z))) = (w, x, -y, -z),
 * which Unity reads with the same quaternion-to-matrix formula. E.g. a turn to the
 * performer's left, +th about our +y (taking our +z towards +x), gives (cos, 0, -sin, 0):
 * -th about Unity's +y, which in Unity's left-handed sense takes +z towards -x, the
 * avatar's left. VMC's order is p.x p.y p.z q.x q.y q.z q.w. */
void avatar_pose_to_vmc(const float rotation_wxyz[4], const float translation_cm[3], float pos[3],
                        float quat_xyzw[4])
{
    pos[0] = -translation_cm[0] / 100.0f;
    pos[1] = translation_cm[1] / 100.0f;
    pos[2] = translation_cm[2] / 100.0f;
    quat_xyzw[0] = rotation_wxyz[1];
    quat_xyzw[1] = -rotation_wxyz[2];
    quat_xyzw[2] = -rotation_wxyz[3];
    quat_xyzw[3] = rotation_wxyz[0];
}
