/* The audio-visual database of paper Sec. 4.2: D = {d_i = (a_i, v_i, w_i), i = 1..N} at 100 Hz,
 * with sentence boundaries, the build parameters, and two prebuilt FLANN KD-tree indices
 * (one over the PSPP vectors a_i, one over the lip vectors v_i) used by the lip motion
 * regressor of Sec. 5.3 to pick its 2K candidates; version 2 files also store a KD-tree over
 * the weighted lip vectors (lipregress --v-z-weight, issue 9: avdb_vindex below). File format:
 * schemas/avdb.md.
 *
 * Per frame i:
 *   a_i  PSPP posteriors (dim_a floats, = dnn-pspp's n_classes) and silence_i (the summed
 *        silence posterior, dnn-pspp's `silence` field; c^a = silence <= 0.4 ? 1 : 0)
 *   v_i  the lip performance vector: the model's mouth vertices (ml_mouth_vertices) for w_i on
 *        the neutral identity, cm, dim_v = 3 n_lip floats
 *   w_i  the mouth coefficient vector: expression weights in [0, 1], n_exp floats, named as
 *        the face model's expressions (the names are stored; lipregress checks them)
 * Frames are grouped in sentences (contiguous ranges); a candidate subsequence k-f..k+f never
 * crosses a sentence boundary (the caller clamps with avdb_sentence_of).
 *
 * lib/ convention: functions return AVDB_OK (0) or a negative AVDB_E* code with a one-line
 * message in the caller's err buffer; nothing is printed. A loaded database is immutable
 * and may be read from several threads; the KD-tree search handles are per-thread. */
#ifndef AVFACE_AVDB_H
#define AVFACE_AVDB_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* lib/util/err.h's codes under this module's names */
#define AVDB_OK AVF_OK
#define AVDB_EIO AVF_EIO         /* cannot open / read / write */
#define AVDB_EFORMAT AVF_EFORMAT /* not a database, truncated, CRC mismatch, inconsistent sizes */
#define AVDB_ENOMEM AVF_ENOMEM
#define AVDB_EARG AVF_EARG       /* bad argument (dimension mismatch between shards, index range) */

#define AVDB_MAGIC "AVFAVDB1"
#define AVDB_VERSION 1    /* 10 sections */
#define AVDB_VERSION_VW 2 /* 11: and a stored weighted lip-vector index (index_vw) */
#define AVDB_NAME_MAX 63

typedef struct avdb avdb_t;

/* ---- building (avdb-build) --------------------------------------------------------------- */

/* A database under construction, in memory. dims fixed at creation; exp_names (n_exp names,
 * copied) must match the face model's expression names. NULL on failure with err set. */
typedef struct avdb_builder avdb_builder_t;
avdb_builder_t *avdb_builder_new(uint32_t dim_a, uint32_t dim_v, uint32_t n_exp,
                                 const char *const *exp_names, char *err, size_t errsz);
void avdb_builder_free(avdb_builder_t *b);
/* Start a new sentence (name, e.g. "kal16/arctic_a0001", copied, <= AVDB_NAME_MAX printable
 * ASCII chars, else AVDB_EARG). Frames appended before the first call form an unnamed
 * sentence. A sentence that gets no frames is not stored (a second call renames it). */
int avdb_builder_sentence(avdb_builder_t *b, const char *name, char *err, size_t errsz);
/* Append one frame (a: dim_a, v: dim_v, w: n_exp floats; every value finite, else AVDB_EARG).
 * t_us is the frame's time in its session (kept for inspection). */
int avdb_builder_add(avdb_builder_t *b, int64_t t_us, const float *a, float silence,
                     const float *v, const float *w, char *err, size_t errsz);
/* Append every frame and sentence of a loaded database (the merge step: shards -> one
 * database), names and boundaries kept; frames added after it start an unnamed sentence of
 * their own. Dimensions and expression names must match (AVDB_EARG says which differs; then
 * nothing is appended). */
int avdb_builder_add_db(avdb_builder_t *b, const avdb_t *db, char *err, size_t errsz);
/* Free-form build parameters ("key value" lines: DNN model, face model, f, sessions...),
 * stored in the file verbatim; appended to what is there. */
int avdb_builder_note(avdb_builder_t *b, const char *text, char *err, size_t errsz);
uint64_t avdb_builder_frames(const avdb_builder_t *b);
/* Also store a weighted lip-vector index (avdb_vindex below) for weights wt (dim_v floats,
 * copied; each finite and >= 0, not all 0, else AVDB_EARG) when avdb_builder_write writes the
 * indices: avdb_vindex_new(db, wt) with these weights then loads it instead of building it
 * (issue 9: lipregress --tuned --no-depth's start-up). NULL = none (the default). */
int avdb_builder_vindex(avdb_builder_t *b, const float *wt, char *err, size_t errsz);
/* Write the database to path (atomically: a temporary file renamed into place). When
 * with_index is set, the two FLANN KD-tree indices are built and stored (a shard written
 * only to be merged can skip them), and the weighted lip-vector index if one was asked for
 * (the file is then version 2, section 11; else version 1, as before). 0 or AVDB_EIO /
 * AVDB_ENOMEM. */
int avdb_builder_write(const avdb_builder_t *b, const char *path, int with_index, char *err,
                       size_t errsz);

/* ---- reading (lipregress, avdb-build --merge, tests) -------------------------------------- */

/* Map path read-only, validate header, sizes (before anything is allocated), section CRCs and
 * finiteness; load the stored KD-tree indices when present. A stored weighted lip-vector index
 * (version 2) is validated here (weights, FLANN header) and handed to FLANN by avdb_vindex_new.
 * 0 or AVDB_E*; *out NULL on failure. */
int avdb_load(const char *path, avdb_t **out, char *err, size_t errsz);
void avdb_free(avdb_t *db);

uint64_t avdb_n_frames(const avdb_t *db);
uint32_t avdb_dim_a(const avdb_t *db);
uint32_t avdb_dim_v(const avdb_t *db);
uint32_t avdb_n_exp(const avdb_t *db);
const char *avdb_exp_name(const avdb_t *db, uint32_t j);
uint32_t avdb_n_sentences(const avdb_t *db);
/* Sentence s: its first frame and frame count; its name ("" if none). */
void avdb_sentence(const avdb_t *db, uint32_t s, uint64_t *first, uint64_t *count);
const char *avdb_sentence_name(const avdb_t *db, uint32_t s);
/* The sentence holding frame i (binary search), and its [first, end) range. */
uint32_t avdb_sentence_of(const avdb_t *db, uint64_t i, uint64_t *first, uint64_t *end);
const char *avdb_notes(const avdb_t *db);
int avdb_has_index(const avdb_t *db);
/* The weights (dim_v floats) the file's stored weighted lip-vector index was built for, or
 * NULL when it stores none. */
const float *avdb_vindex_weights(const avdb_t *db);
/* Build both KD-tree indices in memory when the file stored none (the same parameters as
 * avdb_builder_write: 4 randomized trees; FLANN draws from the process's rand() while
 * building, as avdb_builder_write with_index does). Call it before db is shared between threads.
 * 0 (also when an index is already there or N = 0) or AVDB_ENOMEM. */
int avdb_build_index(avdb_t *db, char *err, size_t errsz);

/* Row pointers into the mapped file (valid as long as db): frame i's a (dim_a floats),
 * v (dim_v), w (n_exp), silence, time. Rows are contiguous: avdb_a(db, 0) + i * dim_a. */
const float *avdb_a(const avdb_t *db, uint64_t i);
const float *avdb_v(const avdb_t *db, uint64_t i);
const float *avdb_w(const avdb_t *db, uint64_t i);
float avdb_silence(const avdb_t *db, uint64_t i);
int64_t avdb_t_us(const avdb_t *db, uint64_t i);

/* ---- nearest neighbours (Sec. 5.3: two KD-trees, K nearest for a_t and for v_t) --------- */

enum { AVDB_KEY_A = 0, AVDB_KEY_V = 1 };

/* K nearest database frames of query q (dim_a floats for AVDB_KEY_A, dim_v for AVDB_KEY_V)
 * by squared Euclidean distance: idx[0..k) and dist2[0..k) nearest first. checks is FLANN's
 * search effort (leaves visited; <= 0 = exact linear scan over all N, the --full-search
 * reference). Returns the number found (<= k) or a negative AVDB_E* (no index stored and
 * checks > 0 gives AVDB_EARG). Thread-safe for concurrent calls on one db. */
int avdb_knn(const avdb_t *db, int key, const float *q, int k, int checks, uint64_t *idx,
             float *dist2, char *err, size_t errsz);

/* ---- a weighted lip-vector index (lipregress --v-z-weight, issue 9 session 11) ---------- */

/* A nearest-neighbour index over the database's lip vectors under a per-component weighted
 * squared distance sum_c wt[c] (v_c - q_c)^2 (wt: dim_v floats, each finite and >= 0, not all
 * 0; components of weight 0 are left out of the copy): for a colour-only fit, whose lips' depth
 * the camera did not see. Built at start-up over a weighted copy of v (N x the kept components
 * floats) as one FLANN KD-tree (FLANN_INDEX_KDTREE_SINGLE: deterministic, unlike the stored
 * randomized trees; about 1.5 s and 80 MB at N = 204 433 with z left out), searched with
 * eps = AVDB_VINDEX_EPS (results within (1 + eps) of the true k-th distance; measured recall
 * of the exact 40 nearest 0.99, 0.15-0.25 ms a query there). with_tree = 0 builds no tree:
 * every search is the exact scan. When the file stores a weighted index for exactly these
 * weights (avdb_vindex_weights(db)[c] == wt[c] for every c) its tree is loaded over the
 * weighted copy instead of built: the same tree (the build is deterministic), in a fraction of
 * the time (issue 9). NULL with err set on failure. Borrows db. */
#define AVDB_VINDEX_EPS 16.0f
typedef struct avdb_vindex avdb_vindex_t;
avdb_vindex_t *avdb_vindex_new(const avdb_t *db, const float *wt, int with_tree, char *err,
                               size_t errsz);
void avdb_vindex_free(avdb_vindex_t *x);
/* Whether x's tree was loaded from the database (1) or built here (0; also 0 without a tree),
 * whether it has a tree at all, and the CPU seconds avdb_vindex_new took (copy + tree). */
int avdb_vindex_stored(const avdb_vindex_t *x);
int avdb_vindex_has_tree(const avdb_vindex_t *x);
double avdb_vindex_setup_s(const avdb_vindex_t *x);
/* Write db to path (atomically) as a version 2 file storing the weighted lip-vector index for
 * wt (section 11; one the file had is replaced): every other section byte for byte as db's
 * file has it — so its randomized KD-trees, and the searches over them, stay as they were —
 * but the notes, with note (NULL: nothing) appended. For a database merged before section 11
 * existed (avdb-build --add-vindex). path may be db's own file (db stays valid). 0 or
 * AVDB_EARG / AVDB_EIO / AVDB_ENOMEM. */
int avdb_write_vindex(const avdb_t *db, const float *wt, const char *note, const char *path,
                      char *err, size_t errsz);
/* The k nearest frames of q (dim_v floats, unweighted: the index weighs it) under the weighted
 * distance, nearest first, dist2 the weighted squared distances; exact = 1 (or no tree) scans
 * all N exactly. Returns the number found (<= k) or a negative AVDB_E*. Not thread-safe for
 * one x (a per-call scratch query). */
int avdb_vindex_knn(avdb_vindex_t *x, const float *q, int k, int exact, uint64_t *idx,
                    float *dist2, char *err, size_t errsz);

#endif
