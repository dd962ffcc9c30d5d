/* The text files of a marker session that avdb-build reads beside markers.c3d
 * (schemas/recording.md): the session's marker_map.txt ("LABEL vertex" lines: which face
 * model vertex each C3D marker sits on) and a --sentences file ("start_s end_s name" lines:
 * the named time ranges the database keeps). Both: '#' comment lines and blank lines skipped
 * (leading blanks allowed; a comment is a whole line), lines of any length (a data line over
 * the limit below is refused, never read as two), CRLF line ends.
 *
 * Each reader comes as a path-taking function and as one on an open stream (the fuzz target's
 * way in; a caller with its own open message). lib/ convention: 0 or a negative AVF_E* code
 * (util/err.h) with a one-line message in err naming PATH:LINE and the bad value; nothing is
 * printed. */
#ifndef AVFACE_MOCAP_SESSION_FILES_H
#define AVFACE_MOCAP_SESSION_FILES_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "avdb/avdb.h"
#include "c3d/c3d.h"
#include "util/err.h"

#define MOCAP_MAP_LINE_MAX 510        /* longest marker_map.txt data line, bytes */
#define MOCAP_SENTENCES_LINE_MAX 1022 /* longest --sentences data line, bytes */
#define MOCAP_SENTENCE_NAME_MAX AVDB_NAME_MAX /* a sentence name becomes the database's */

/* Called for each map line whose label is not a point of the C3D file (the line is skipped):
 * path and line number as in the messages, the label as written. */
typedef void (*mocap_map_ignored_fn)(const char *path, long line, const char *label, void *user);

/* Read a marker map for the points of c: lines "LABEL vertex" (exactly two fields; vertex a
 * decimal integer below n_vertices). vertex_of (c->n_points entries) gets each point's vertex,
 * UINT32_MAX for a point the map does not name; *n_mapped the number of points mapped. A label
 * that is not one of c's goes to ignored (may be NULL) and is skipped. Two vertices for one
 * point are refused; one vertex for two points is allowed.
 * Returns 0; AVF_EFORMAT for a bad line ("PATH:LINE: want \"LABEL vertex\" with a vertex below
 * N, got '...'", "PATH:LINE: marker L mapped twice", a line over MOCAP_MAP_LINE_MAX bytes or
 * with a NUL byte); AVF_EIO when the file cannot be opened or read ("cannot open PATH:
 * REASON"). On failure vertex_of is partly written and *n_mapped is 0. */
int mocap_marker_map_load(const char *path, const c3d_t *c, uint32_t n_vertices,
                          uint32_t *vertex_of, uint32_t *n_mapped, mocap_map_ignored_fn ignored,
                          void *user, char *err, size_t errsz);
/* The same from fp (read to its end, not closed); path names it in the messages. */
int mocap_marker_map_load_fp(FILE *fp, const char *path, const c3d_t *c, uint32_t n_vertices,
                             uint32_t *vertex_of, uint32_t *n_mapped,
                             mocap_map_ignored_fn ignored, void *user, char *err, size_t errsz);

/* One --sentences range: [start, end) seconds into the session. */
typedef struct {
    double start, end;
    char name[MOCAP_SENTENCE_NAME_MAX + 1];
} mocap_sentence_t;

/* Read a sentence list: lines "start_s end_s name" (fields after the name are ignored, e.g. a
 * trailing comment), in time order. Every range finite with 0 <= start < end, starting at or
 * after the previous one's end; names 1..MOCAP_SENTENCE_NAME_MAX printable ASCII characters.
 * *out (the caller frees it) gets the *n >= 1 ranges.
 * Returns 0; AVF_EFORMAT for a bad line ("PATH:LINE: want \"start_s end_s name\" with start <
 * end, got '...'", "PATH:LINE: sentence name 'N' is longer than 63 characters", "... is not
 * printable ASCII", "PATH:LINE: sentence 'N' starts at S s, before the previous one ends (E s):
 * sort the lines and remove overlaps", a line over MOCAP_SENTENCES_LINE_MAX bytes or with a NUL
 * byte) or a list of none ("PATH lists no sentences"); AVF_EIO ("cannot open PATH: REASON", a
 * read error); AVF_ENOMEM. On failure *out is NULL and *n 0. */
int mocap_sentences_load(const char *path, mocap_sentence_t **out, size_t *n, char *err,
                         size_t errsz);
/* The same from fp (read to its end, not closed); path names it in the messages. */
int mocap_sentences_load_fp(FILE *fp, const char *path, mocap_sentence_t **out, size_t *n,
                            char *err, size_t errsz);

#endif
