/* Internal to lib/avdb: a complete check of a stored FLANN 1.9 index blob before FLANN's
 * loader sees it (issue 12). FLANN's LoadArchive throws C++ exceptions on bad data and throws
 * again from its destructor, so any blob it does not consume exactly aborts the process; this
 * check reads the blob the same way (header, LZ4 block framing, the serialize() fields of the
 * index type) and accepts only what FLANN 1.9.2 writes for an index over the given data. */
#ifndef AVF_AVDB_FLANN_CHECK_H
#define AVF_AVDB_FLANN_CHECK_H

#include <stddef.h>
#include <stdint.h>

/* Deepest tree accepted (root = depth 0): the default database (N = 204 433) has randomized
 * a-trees 128-129 deep, v-trees 23, the weighted v tree 29; FLANN loads and searches a tree
 * recursively, so a crafted chain of N levels would overflow the stack. */
#define AVDB_FLANN_MAX_DEPTH 1000

/* Check blob (len bytes) as a FLANN float32 index of type algo (FLANN_INDEX_KDTREE or
 * FLANN_INDEX_KDTREE_SINGLE) over n rows of dim columns. x: NULL, or the n x dim data the
 * index will search (then a KD-tree-single index's reordered copy must equal it bit for bit).
 * 0, or -1 with msg = what is wrong, worded to follow "the stored v index ...". *depth (may be
 * NULL): the deepest tree's depth on success. */
int avdb_flann_check(const uint8_t *blob, uint64_t len, int algo, uint64_t n, uint32_t dim,
                     const float *x, int *depth, char *msg, size_t msgsz);

#endif
