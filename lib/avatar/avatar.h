/* Avatar output (issue 11 item 3): the face model's expression weights under the names an
 * avatar rig expects (Apple ARKit blendshape names by default, or a --map file for other
 * rigs), the head pose in the VMC protocol's Unity convention, and a VMC (OSC over UDP)
 * sender built on liblo.
 *
 * Names. The ICT face model's 53 expressions are ARKit's names with sides as `_L`/`_R`
 * suffixes; ARKit writes the side as a `Left`/`Right` suffix (eyeBlink_L -> eyeBlinkLeft,
 * mouthSmile_R -> mouthSmileRight). Against ARKit's 52 blendshapes: 49 of the model's shapes
 * map one to one; ARKit's browInnerUp and cheekPuff are single (symmetric) shapes where the
 * model has two halves (browInnerUp_L/_R, cheekPuff_L/_R), so each of those targets gets the
 * mean of its two halves (the least-squares single weight when the halves are mirror images
 * covering disjoint vertices); ARKit's tongueOut has no counterpart in the model and is never
 * produced. So the default map has 51 targets for the model's 53 shapes. A map file changes
 * the target of listed shapes or drops them; several shapes mapped to one target always give
 * their mean.
 *
 * lib/ convention: functions return 0 or a negative AVF_E* code (util/err.h; the AVATAR_E*
 * names below) with a message in err; nothing is printed. */
#ifndef AVFACE_AVATAR_H
#define AVFACE_AVATAR_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "util/err.h"

/* The module's names for the lib/ error set (util/err.h). */
#define AVATAR_OK AVF_OK
#define AVATAR_EIO AVF_EIO           /* cannot open / read a file, or a send failed */
#define AVATAR_EFORMAT AVF_EFORMAT   /* a bad map file line */
#define AVATAR_ENOMEM AVF_ENOMEM
#define AVATAR_EARG AVF_EARG         /* bad argument (host, port, name) */
#define AVATAR_ERESOLVE AVF_ENOTFOUND /* host name does not resolve */

#define AVATAR_NAME_MAX 63 /* longest target name */
#define AVATAR_VMC_DEFAULT_PORT 39539

/* The ARKit name of a model expression name: a trailing "_L" / "_R" becomes "Left" /
 * "Right", anything else is kept. Writes a NUL-terminated string to out; AVATAR_EARG when it does
 * not fit in outsz bytes or name is empty. */
int avatar_arkit_name(const char *name, char *out, size_t outsz);

/* Apple ARKit's 52 blendshape location names (ARFaceAnchor.BlendShapeLocation), in ARKit's
 * documentation order; avatar_arkit_names returns the table and sets *n = 52. */
const char *const *avatar_arkit_names(uint32_t *n);

typedef struct avatar_map avatar_map_t;

/* A map from n_src source (model) expression names to targets. arkit != 0: each name's
 * avatar_arkit_name; arkit == 0: the names as they are. Targets are in order of their first
 * source. Returns NULL (err set) on allocation failure or a name that does not fit. The
 * names are copied; the caller frees the map with avatar_map_free. */
avatar_map_t *avatar_map_new(const char *const *src_names, uint32_t n_src, int arkit, char *err,
                             size_t errsz);
void avatar_map_free(avatar_map_t *m);

/* Read a map file and apply it to m: one `source_name target_name` or `source_name -` (leave
 * the shape out) per line, blank lines and `#` comments ignored, each source at most once.
 * Listed sources take the new target (sources not listed keep theirs); targets are then
 * renumbered in order of their first source. On failure m is unchanged and err says
 * "PATH:LINE: what" (unknown source name, missing or extra field, duplicate source, name too
 * long) or why the file cannot be read: AVATAR_EFORMAT / AVATAR_EIO / AVATAR_ENOMEM. */
int avatar_map_load(avatar_map_t *m, const char *path, char *err, size_t errsz);
/* The same from fp (read to its end, not closed; the fuzz target's way in); path names it in
 * the messages. */
int avatar_map_load_fp(avatar_map_t *m, FILE *fp, const char *path, char *err, size_t errsz);

uint32_t avatar_map_n_targets(const avatar_map_t *m);
/* Name of target i (NULL when out of range); lives as long as m (until avatar_map_load). */
const char *avatar_map_target(const avatar_map_t *m, uint32_t i);
/* Target index of source i, or -1 when the source is left out (or i out of range). */
int avatar_map_target_of(const avatar_map_t *m, uint32_t i);

/* out[0..n_targets) = for each target the mean of w over its sources (w has n_src floats). */
void avatar_map_apply(const avatar_map_t *m, const float *w, float *out);

/* The head pose for VMC's /VMC/Ext/Bone/Pos "Head": from ours (schemas/README.md: rotation
 * (w, x, y, z) model -> camera, right-handed, +x right in the image, +y up, +z towards the
 * viewer, translation cm) to Unity's (left-handed, +x right, +y up, +z forward, metres; VMC
 * sends position then quaternion x, y, z, w). pos gets 3 floats, quat_xyzw 4. The
 * conversion is in avatar.c. */
void avatar_pose_to_vmc(const float rotation_wxyz[4], const float translation_cm[3], float pos[3],
                        float quat_xyzw[4]);

/* ---- VMC over OSC/UDP ------------------------------------------------------------------ */

typedef struct avatar_vmc avatar_vmc_t;

/* A VMC sender to host:port over UDP. host is resolved once here (a numeric IPv4 address or
 * a name with one; liblo as built here sends over IPv4 only): AVATAR_EARG for an empty host,
 * one with characters no host name has, an IPv6 address, or a port outside 1..65535;
 * AVATAR_ERESOLVE when the name does not resolve. bundle != 0 sends each frame as one OSC
 * bundle (one datagram); 0 sends each message as its own datagram. On success *out is the
 * sender (free with avatar_vmc_free). UDP needs no receiver: sending to a port nobody listens
 * on is not an error here. */
int avatar_vmc_open(const char *host, int port, int bundle, avatar_vmc_t **out, char *err,
                    size_t errsz);
void avatar_vmc_free(avatar_vmc_t *v);
/* The numeric address the host resolved to ("127.0.0.1"). */
const char *avatar_vmc_address(const avatar_vmc_t *v);

/* Send one face: /VMC/Ext/Blend/Val (name, value) for each of the n names, then
 * /VMC/Ext/Blend/Apply, then /VMC/Ext/Bone/Pos "Head" pos[3] quat_xyzw[4]. pos may be NULL
 * (no Bone/Pos message). Returns 0, AVATAR_ENOMEM, or AVATAR_EIO when the datagram could
 * not be sent (err has the system's reason; the sender stays usable). */
int avatar_vmc_send(avatar_vmc_t *v, const char *const *names, const float *values, uint32_t n,
                    const float pos[3], const float quat_xyzw[4], char *err, size_t errsz);

#endif
