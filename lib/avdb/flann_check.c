/* The stored FLANN index check (flann_check.h, issue 12), written from FLANN 1.9.2's headers:
 * util/serialization.h (LoadArchive: an 80-byte header, a first LZ4 block of first_block_size
 * bytes, then (size_t size, size bytes) blocks until a size_t 0, decoded with
 * LZ4_decompress_safe_continue into a two-block ring of BLOCK_BYTES each, the first block
 * after the header copied to the ring's start; a value that does not fit in the rest of the
 * current block is read from the start of the next), algorithms/nn_index.h, kdtree_index.h and
 * kdtree_single_index.h (the serialize() fields). This reader decodes the same blocks into the
 * same ring layout (so LZ4's dictionary is the same), reads the same values in the same order,
 * and refuses what FLANN's writer never produces (a value split over two blocks, a short
 * block, a stored dataset, removed points, trees that do not cover the data exactly once).
 * x86-64 layout: size_t 8 bytes, int 4, bool 1, float 4. */
#include "avdb/flann_check.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <flann/defines.h>
#include <lz4.h>

#include "avdb/bytes.h"

_Static_assert(sizeof(size_t) == 8, "FLANN's size_t fields are read as 8 bytes");

enum {
    BLOCK = 1024 * 64, /* serialization.h BLOCK_BYTES */
    HEAD = 80,         /* sizeof(IndexHeaderStruct) */
    MAX_TREES = 64,    /* avdb writes 4 */
};

typedef struct {
    const uint8_t *blob;
    uint64_t len, pos; /* the compressed stream and the next byte FLANN would read */
    uint8_t *ring;     /* 2 x BLOCK, as LoadArchive's buffer_blocks_ */
    size_t half;       /* the current block's half: 0 or BLOCK */
    size_t ptr, end;   /* the next value and the current block's end, offsets in ring */
    LZ4_streamDecode_t sd;
    char *msg;
    size_t msgsz;
    int failed;
} rd_t;

static int fail(rd_t *r, const char *fmt, ...)
{
    if (!r->failed) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(r->msg, r->msgsz, fmt, ap);
        va_end(ap);
        r->failed = 1;
    }
    return -1;
}

/* loadBlock: sz compressed bytes at pos, decoded to ring + off (at most cap bytes used). */
static int load_block(rd_t *r, size_t off, uint64_t sz, int cap)
{
    if (sz == 0 || sz >= (uint64_t)LZ4_COMPRESSBOUND(BLOCK))
        return fail(r, "has a block of %llu compressed bytes (FLANN takes 1 to %d)",
                    (unsigned long long)sz, LZ4_COMPRESSBOUND(BLOCK) - 1);
    if (sz > r->len - r->pos)
        return fail(r, "is truncated: a block of %llu bytes with %llu left",
                    (unsigned long long)sz, (unsigned long long)(r->len - r->pos));
    int got = LZ4_decompress_safe_continue(&r->sd, (const char *)r->blob + r->pos,
                                           (char *)r->ring + off, (int)sz, BLOCK);
    if (got <= 0 || got > cap)
        return fail(r, "has a block that does not decompress (LZ4) into at most %d bytes", cap);
    r->pos += sz;
    r->ptr = off;
    r->end = off + (size_t)got;
    return 0;
}

/* preparePtr + load: the next size (<= BLOCK) bytes of the stream, NULL on failure. */
static const uint8_t *get(rd_t *r, size_t size)
{
    if (r->failed)
        return NULL;
    if (r->ptr + size > r->end) {
        if (r->ptr != r->end) {
            fail(r, "has a value split across two blocks");
            return NULL;
        }
        r->half = r->half ? 0 : BLOCK;
        if (r->len - r->pos < 8) {
            fail(r, "is truncated: it ends inside a value");
            return NULL;
        }
        uint64_t sz = le64(r->blob + r->pos);
        if (sz == 0) {
            fail(r, "ends (a zero block size) before its last value");
            return NULL;
        }
        r->pos += 8;
        if (load_block(r, r->half, sz, BLOCK))
            return NULL;
        if (size > r->end - r->ptr) {
            fail(r, "has a block shorter than the value it holds");
            return NULL;
        }
    }
    const uint8_t *p = r->ring + r->ptr;
    r->ptr += size;
    return p;
}

static uint64_t get_u64(rd_t *r)
{
    const uint8_t *p = get(r, 8);
    return p ? le64(p) : 0;
}

static int32_t get_i32(rd_t *r)
{
    const uint8_t *p = get(r, 4);
    return p ? (int32_t)le32(p) : 0;
}

static float get_f32(rd_t *r)
{
    const uint8_t *p = get(r, 4);
    float v = 0;
    if (p)
        memcpy(&v, p, 4);
    return v;
}

/* A C++ bool: one byte, 0 or 1 (any other byte is undefined behaviour in FLANN). -1 on
 * failure. */
static int get_bool(rd_t *r, const char *what)
{
    const uint8_t *p = get(r, 1);
    if (!p)
        return -1;
    if (*p > 1)
        return fail(r, "has %s = byte %u (a bool is 0 or 1)", what, *p);
    return *p;
}

/* The 80-byte IndexHeaderStruct, as FLANN 1.9.2 writes it. */
static int check_header(rd_t *r, const uint8_t *h, int algo, uint64_t n, uint32_t dim)
{
    static const char sig[24] = "FLANN_INDEX_v1.1";
    if (memcmp(h, sig, sizeof sig))
        return fail(r, "is not a FLANN_INDEX_v1.1 index");
    if (le32(h + 40) != FLANN_FLOAT32 || (int)le32(h + 44) != algo)
        return fail(r, "is not a FLANN float32 %s index",
                    algo == FLANN_INDEX_KDTREE ? "KD-tree" : "KD-tree-single");
    if (le64(h + 48) != n || le64(h + 56) != dim)
        return fail(r, "covers %llu x %llu values, the database needs %llu x %u",
                    (unsigned long long)le64(h + 48), (unsigned long long)le64(h + 56),
                    (unsigned long long)n, dim);
    if (le64(h + 64) != 1)
        return fail(r, "has compression %llu (FLANN writes 1: LZ4)",
                    (unsigned long long)le64(h + 64));
    return 0;
}

/* NNIndex::serialize: the header again, sizes, no dataset, no removed points. */
static int check_nnindex(rd_t *r, int algo, uint64_t n, uint32_t dim)
{
    const uint8_t *h = get(r, HEAD);
    if (!h || check_header(r, h, algo, n, dim))
        return -1;
    uint64_t size = get_u64(r), veclen = get_u64(r), at_build = get_u64(r);
    if (r->failed)
        return -1;
    if (size != n || veclen != dim || at_build != n)
        return fail(r, "holds %llu x %llu values (built over %llu), the database needs %llu x %u",
                    (unsigned long long)size, (unsigned long long)veclen,
                    (unsigned long long)at_build, (unsigned long long)n, dim);
    int saved = get_bool(r, "save_dataset");
    if (saved < 0)
        return -1;
    if (saved)
        return fail(r, "stores its own dataset (avdb never writes one)");
    uint64_t last_id = get_u64(r), ids = get_u64(r);
    if (r->failed)
        return -1;
    /* ids_ and last_id_ are filled only by removePoint / addPoints, which avdb never calls */
    if (last_id != 0 || ids != 0)
        return fail(r, "has point ids (last id %llu, %llu ids; avdb writes none)",
                    (unsigned long long)last_id, (unsigned long long)ids);
    int removed = get_bool(r, "removed");
    if (removed < 0)
        return -1;
    if (removed)
        return fail(r, "has removed points (avdb writes none)");
    uint64_t removed_count = get_u64(r);
    if (r->failed)
        return -1;
    if (removed_count)
        return fail(r, "counts %llu removed points (avdb writes none)",
                    (unsigned long long)removed_count);
    return 0;
}

typedef struct {
    uint64_t n;
    uint32_t dim;
    uint8_t *seen; /* n bits: points already in a leaf of this tree */
    uint64_t leaves;
    int depth;      /* deepest node so far */
    int leaf_max;   /* KD-tree-single: leaf_max_size_ */
    uint64_t next;  /* KD-tree-single: the next leaf's left end */
} tree_t;

/* KDTreeIndex::Node::serialize: int divfeat, float divval, bool leaf, then the children.
 * A leaf's divfeat is its point (each point in exactly one leaf of each tree). */
static int kd_node(rd_t *r, tree_t *t, int depth)
{
    if (depth > AVDB_FLANN_MAX_DEPTH)
        return fail(r, "has a tree deeper than %d levels", AVDB_FLANN_MAX_DEPTH);
    if (depth > t->depth)
        t->depth = depth;
    int32_t divfeat = get_i32(r);
    float divval = get_f32(r);
    int leaf = get_bool(r, "a node's leaf flag");
    if (leaf < 0)
        return -1;
    if (leaf) {
        if (divfeat < 0 || (uint64_t)divfeat >= t->n)
            return fail(r, "has a leaf for point %d of %llu", divfeat,
                        (unsigned long long)t->n);
        if (t->seen[divfeat >> 3] & (1u << (divfeat & 7)))
            return fail(r, "has point %d in two leaves of one tree", divfeat);
        t->seen[divfeat >> 3] |= (uint8_t)(1u << (divfeat & 7));
        t->leaves++;
        return 0;
    }
    if (divfeat < 0 || (uint32_t)divfeat >= t->dim)
        return fail(r, "splits on component %d of %u", divfeat, t->dim);
    if (!isfinite(divval))
        return fail(r, "has a split value that is not finite");
    return kd_node(r, t, depth + 1) || kd_node(r, t, depth + 1) ? -1 : 0;
}

/* KDTreeIndex::serialize after the NNIndex part: int trees_, then each tree. */
static int check_kdtree(rd_t *r, tree_t *t)
{
    int32_t trees = get_i32(r);
    if (r->failed)
        return -1;
    if (trees < 1 || trees > MAX_TREES)
        return fail(r, "has %d trees (1 to %d)", trees, MAX_TREES);
    for (int32_t k = 0; k < trees; k++) {
        memset(t->seen, 0, (size_t)((t->n + 7) / 8));
        t->leaves = 0;
        if (kd_node(r, t, 0))
            return -1;
        if (t->leaves != t->n)
            return fail(r, "has a tree over %llu of its %llu points",
                        (unsigned long long)t->leaves, (unsigned long long)t->n);
    }
    return 0;
}

/* KDTreeSingleIndex::Node::serialize: int left, right, divfeat, float divlow, divhigh, bool
 * leaf, then the children. Leaves hold vind_[left, right), in order, covering [0, n). */
static int single_node(rd_t *r, tree_t *t, int depth)
{
    if (depth > AVDB_FLANN_MAX_DEPTH)
        return fail(r, "has a tree deeper than %d levels", AVDB_FLANN_MAX_DEPTH);
    if (depth > t->depth)
        t->depth = depth;
    int32_t left = get_i32(r), right = get_i32(r), divfeat = get_i32(r);
    float lo = get_f32(r), hi = get_f32(r);
    int leaf = get_bool(r, "a node's leaf flag");
    if (leaf < 0)
        return -1;
    if (leaf) {
        if (left < 0 || (uint64_t)left != t->next || right <= left ||
            (uint64_t)right > t->n || right - left > t->leaf_max)
            return fail(r, "has a leaf over points [%d, %d) (the next leaf starts at %llu, "
                        "holds 1 to %d of %llu)", left, right, (unsigned long long)t->next,
                        t->leaf_max, (unsigned long long)t->n);
        t->next = (uint64_t)right;
        return 0;
    }
    if (divfeat < 0 || (uint32_t)divfeat >= t->dim)
        return fail(r, "splits on component %d of %u", divfeat, t->dim);
    if (!isfinite(lo) || !isfinite(hi))
        return fail(r, "has a split value that is not finite");
    return single_node(r, t, depth + 1) || single_node(r, t, depth + 1) ? -1 : 0;
}

/* KDTreeSingleIndex::serialize after the NNIndex part: bool reorder_, int leaf_max_size_,
 * vector<Interval> root_bbox_, vector<int> vind_, Matrix data_ when reordered, the root. */
static int check_single(rd_t *r, tree_t *t, const float *x)
{
    int reorder = get_bool(r, "reorder");
    int32_t leaf_max = get_i32(r);
    uint64_t nbox = get_u64(r);
    if (r->failed)
        return -1;
    if (leaf_max < 1)
        return fail(r, "has leaf_max_size %d", leaf_max);
    t->leaf_max = leaf_max;
    if (nbox != t->dim)
        return fail(r, "has a bounding box of %llu components, not %u",
                    (unsigned long long)nbox, t->dim);
    for (uint64_t i = 0; i < nbox; i++) {
        float lo = get_f32(r), hi = get_f32(r);
        if (r->failed)
            return -1;
        if (!isfinite(lo) || !isfinite(hi) || lo > hi)
            return fail(r, "has a bounding box [%g, %g] in component %llu", (double)lo,
                        (double)hi, (unsigned long long)i);
    }
    uint64_t nind = get_u64(r);
    if (r->failed)
        return -1;
    if (nind != t->n)
        return fail(r, "lists %llu points, not %llu", (unsigned long long)nind,
                    (unsigned long long)t->n);
    int32_t *vind = x && reorder ? malloc(sizeof(int32_t) * (size_t)t->n) : NULL;
    if (x && reorder && !vind)
        return fail(r, "cannot be checked: out of memory (%llu points)",
                    (unsigned long long)t->n);
    int rc = 0;
    for (uint64_t i = 0; i < nind && !rc; i++) {
        int32_t v = get_i32(r);
        if (r->failed)
            rc = -1;
        else if (v < 0 || (uint64_t)v >= t->n)
            rc = fail(r, "lists point %d of %llu", v, (unsigned long long)t->n);
        else if (t->seen[v >> 3] & (1u << (v & 7)))
            rc = fail(r, "lists point %d twice", v);
        else {
            t->seen[v >> 3] |= (uint8_t)(1u << (v & 7));
            if (vind)
                vind[i] = v;
        }
    }
    if (!rc && reorder) {
        /* Matrix_::serialize: size_t rows, cols, stride, int type, rows x stride bytes */
        uint64_t rows = get_u64(r), cols = get_u64(r), stride = get_u64(r);
        int32_t type = get_i32(r);
        if (r->failed)
            rc = -1;
        else if (rows != t->n || cols != t->dim || stride != 4 * (uint64_t)t->dim ||
                 type != FLANN_FLOAT32)
            rc = fail(r, "stores a %llu x %llu data copy (stride %llu, type %d), not %llu x %u "
                      "floats", (unsigned long long)rows, (unsigned long long)cols,
                      (unsigned long long)stride, type, (unsigned long long)t->n, t->dim);
        /* load_binary: whole blocks while more than a block is left, then the rest */
        uint64_t left = rows * stride, k = 0;
        while (!rc && left) {
            size_t take = left > BLOCK ? BLOCK : (size_t)left;
            const uint8_t *p = get(r, take);
            if (!p) {
                rc = -1;
                break;
            }
            for (size_t b = 0; b < take; b += 4, k++) {
                float v;
                memcpy(&v, p + b, 4);
                if (!isfinite(v)) {
                    rc = fail(r, "stores a data value that is not finite");
                    break;
                }
                if (vind && memcmp(p + b, x + (uint64_t)vind[k / t->dim] * t->dim +
                                   k % t->dim, 4)) {
                    rc = fail(r, "stores a data copy that differs from the database's");
                    break;
                }
            }
            left -= take;
        }
    }
    free(vind);
    if (rc)
        return -1;
    t->next = 0;
    if (single_node(r, t, 0))
        return -1;
    if (t->next != t->n)
        return fail(r, "has leaves over %llu of its %llu points", (unsigned long long)t->next,
                    (unsigned long long)t->n);
    return 0;
}

int avdb_flann_check(const uint8_t *blob, uint64_t len, int algo, uint64_t n, uint32_t dim,
                     const float *x, int *depth, char *msg, size_t msgsz)
{
    rd_t r = {.blob = blob, .len = len, .msg = msg, .msgsz = msgsz};
    if (msgsz)
        msg[0] = 0;
    if (len < HEAD)
        return fail(&r, "is %llu bytes, shorter than FLANN's header", (unsigned long long)len);
    if (check_header(&r, blob, algo, n, dim))
        return -1;
    if (n == 0 || n > INT32_MAX || dim == 0 || dim > INT32_MAX)
        return fail(&r, "covers %llu x %u values (FLANN's int indices need 1 to %d)",
                    (unsigned long long)n, dim, INT32_MAX);
    tree_t t = {.n = n, .dim = dim};
    r.ring = malloc(2 * (size_t)BLOCK);
    t.seen = calloc(1, (size_t)((n + 7) / 8));
    if (!r.ring || !t.seen) {
        free(r.ring);
        free(t.seen);
        return fail(&r, "cannot be checked: out of memory");
    }
    /* initBlock: the header at the ring's start, the first block decoded after it */
    LZ4_setStreamDecode(&r.sd, NULL, 0);
    memcpy(r.ring, blob, HEAD);
    r.pos = HEAD;
    int rc = load_block(&r, HEAD, le64(blob + 72), BLOCK - HEAD);
    r.ptr = 0;
    if (!rc)
        rc = check_nnindex(&r, algo, n, dim) ||
                     (algo == FLANN_INDEX_KDTREE ? check_kdtree(&r, &t) : check_single(&r, &t, x))
                 ? -1 : 0;
    /* endBlock: nothing left in the last block, a size_t 0, nothing after it */
    if (!rc && r.ptr != r.end)
        rc = fail(&r, "has %zu bytes after its last value", r.end - r.ptr);
    if (!rc && r.len - r.pos < 8)
        rc = fail(&r, "lacks the zero block size that ends it");
    if (!rc && le64(blob + r.pos) != 0)
        rc = fail(&r, "has a block after its last value");
    if (!rc && r.len - r.pos != 8)
        rc = fail(&r, "has %llu bytes after its end", (unsigned long long)(r.len - r.pos - 8));
    free(r.ring);
    free(t.seen);
    if (!rc && depth)
        *depth = t.depth;
    return rc;
}
