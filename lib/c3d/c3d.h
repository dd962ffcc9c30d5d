/* C3D motion-capture files (c3d.org user guide): a 512-byte header block, a parameter section
 * of groups and parameters, and a data section of frames of 3D points (x, y, z + a residual /
 * camera-mask word) with interleaved analog samples.
 *
 * Reading accepts the three processor (byte-order) formats: Intel (84, little-endian IEEE),
 * DEC (85, little-endian 16-bit words with VAX F floats) and MIPS/SGI (86, big-endian IEEE),
 * integer (POINT:SCALE > 0) and float (POINT:SCALE < 0) storage. Writing always produces Intel.
 * Every count read from a file is checked against the file's length before anything is
 * allocated, so a corrupt or hostile file costs at most a few times its own size in memory.
 *
 * Units: coordinates and residuals are returned in the file's POINT:UNITS (usually "mm");
 * c3d_units_to_cm() gives the factor to centimetres, the unit of avface's MARKERS frames.
 *
 * lib/ convention: functions return C3D_OK (0) or a negative C3D_E* code and write a one-line
 * reason into the caller's err buffer (errsz bytes, may be NULL/0); nothing is printed. */
#ifndef AVFACE_C3D_H
#define AVFACE_C3D_H

#include <stddef.h>
#include <stdint.h>

#include "util/err.h"

/* The codes of util/err.h under this module's names (one type: they compare freely). */
#define C3D_OK AVF_OK
#define C3D_EIO AVF_EIO          /* open/read/write failed (errno text in the message) */
#define C3D_EFORMAT AVF_EFORMAT  /* not C3D, truncated, or inconsistent sizes */
#define C3D_ENOMEM AVF_ENOMEM
#define C3D_EARG AVF_EARG        /* caller's c3d_t is unusable for writing (counts, scale, NULL arrays) */

#define C3D_LABEL_MAX 32                 /* label characters kept (longer ones are cut) */
#define C3D_LABEL_STRIDE (C3D_LABEL_MAX + 1) /* bytes per label slot, NUL included */
#define C3D_PROC_INTEL 84
#define C3D_PROC_DEC 85
#define C3D_PROC_MIPS 86

/* One parameter as read from a file, values converted to host byte order. */
typedef struct {
    char group[128];   /* group name, "" if the file names no such group */
    char name[128];
    int type;          /* -1 char, 1 byte, 2 int16, 4 float */
    int n_dims;        /* 0..7; 0 = scalar */
    int dims[7];       /* FORTRAN order: dims[0] varies fastest */
    uint32_t n_elems;  /* product of dims (1 for a scalar) */
    void *data;        /* n_elems elements: char, uint8_t, int16_t or float */
} c3d_param_t;

/* A whole C3D file in memory. Arrays are row-major [frame][point]... and owned by the c3d_t:
 * c3d_alloc() makes them, c3d_free() releases them. */
typedef struct {
    uint32_t n_points;   /* POINT:USED */
    uint32_t n_frames;   /* 3D frames in the data section */
    uint32_t first_frame; /* header word 4 (1-based raw frame number); 0 on write means 1 */
    float rate;          /* POINT:RATE, frames per second */
    float scale;         /* POINT:SCALE: < 0 float storage, > 0 int16 storage (units per count);
                          * |scale| is also the residual resolution. 0 on write: float storage
                          * with scale -(max |coordinate|)/32000 as the guide recommends. */
    char units[C3D_LABEL_STRIDE]; /* POINT:UNITS ("mm"); "" on write means "mm" */
    char *labels;        /* n_points slots of C3D_LABEL_STRIDE bytes, NUL-terminated, trailing
                          * blanks removed; NULL on write means M001, M002, ... */
    float *points;       /* [n_frames][n_points][3] in units; invalid points keep the stored
                          * coordinates (usually 0) */
    float *residuals;    /* [n_frames][n_points] in units: < 0 invalid (not seen), 0 measured
                          * but interpolated/filtered, > 0 measured with that residual.
                          * Stored as a byte count of |scale|: writing rounds to that grid,
                          * clamps to 255 counts, and keeps any r > 0 at least one count. */
    uint8_t *cameras;    /* [n_frames][n_points] camera contribution mask (bits 0..6) */
    uint32_t n_analog;   /* ANALOG:USED channels */
    uint32_t analog_per_frame; /* samples of each channel per 3D frame (0 when n_analog = 0) */
    float analog_rate;   /* ANALOG:RATE (rate * analog_per_frame) */
    float *analog;       /* [n_frames][analog_per_frame][n_analog], scaled to real values:
                          * (raw - ANALOG:OFFSET) * ANALOG:SCALE * ANALOG:GEN_SCALE */
    int processor;       /* C3D_PROC_* of the file read; ignored on write (always Intel) */
    int n_params;        /* every parameter of the file read; ignored on write */
    c3d_param_t *params;
} c3d_t;

/* Zero *c (no arrays). */
void c3d_init(c3d_t *c);
/* Release every array of *c and zero it. Safe on an initialised or zeroed c3d_t. */
void c3d_free(c3d_t *c);
/* Set the counts of *c (freeing what it held) and allocate zeroed labels, points, residuals,
 * cameras and analog arrays for them; rate/scale/units are left for the caller. Returns C3D_OK,
 * C3D_EARG when a count exceeds what C3D can store (n_points, n_analog, analog_per_frame
 * ≤ 65535), or C3D_ENOMEM. */
int c3d_alloc(c3d_t *c, uint32_t n_points, uint32_t n_frames, uint32_t n_analog,
              uint32_t analog_per_frame);

/* Read the C3D file at path into *out (which must be initialised or zeroed; previous contents
 * are freed). Returns C3D_OK, C3D_EIO, C3D_EFORMAT or C3D_ENOMEM with the reason in err; on
 * failure *out holds nothing. */
int c3d_read(const char *path, c3d_t *out, char *err, size_t errsz);
/* The same from a memory buffer of len bytes (not kept). */
int c3d_read_mem(const void *buf, size_t len, c3d_t *out, char *err, size_t errsz);

/* Write *c as an Intel-format C3D file at path (created or truncated). Groups POINT (USED,
 * SCALE, RATE, DATA_START, FRAMES, LABELS[, LABELS2 ...], DESCRIPTIONS, UNITS) and ANALOG (USED,
 * RATE, and when channels exist SCALE, OFFSET, GEN_SCALE, LABELS, UNITS). Frames beyond 65535
 * are also counted in POINT:LONG_FRAMES (float). Returns C3D_OK, C3D_EARG (counts, a non-finite
 * value, an int16 coordinate out of range for a positive scale, NULL points), C3D_EIO or
 * C3D_ENOMEM, with the reason in err. */
int c3d_write(const char *path, const c3d_t *c, char *err, size_t errsz);
/* The same into a malloc'd buffer: *buf (caller frees) of *len bytes. */
int c3d_write_mem(const c3d_t *c, uint8_t **buf, size_t *len, char *err, size_t errsz);

/* Label of point i (never NULL; "" when i is out of range or c has no labels). */
const char *c3d_label(const c3d_t *c, uint32_t i);
/* Index of the point labelled name (exact match), or -1. */
int c3d_find_label(const c3d_t *c, const char *name);
/* Pointer to x, y, z of point i in frame f, or NULL when out of range. */
const float *c3d_point(const c3d_t *c, uint32_t f, uint32_t i);
/* Residual of point i in frame f (see c3d_t.residuals); -1 when out of range. */
float c3d_residual(const c3d_t *c, uint32_t f, uint32_t i);
/* Parameter GROUP:NAME (case-sensitive, as stored) of a file read, or NULL. */
const c3d_param_t *c3d_find_param(const c3d_t *c, const char *group, const char *name);
/* Factor that turns c's units into centimetres (mm 0.1, cm 1, m 100, in 2.54); 0 when the
 * units are unknown. An empty units string counts as mm, the format's usual unit. */
double c3d_units_to_cm(const c3d_t *c);

#endif
