/* Shared by the fuzz targets of file readers: the input written to a temporary or an in-memory
 * file, an input
 * cut into several files' parts, and, for
 * targets that link lib/image's C readers alone, a stub for the OpenCV fallback for files that
 * are not PNG (cv_image.cpp, C++), which refuses them (unless FUZZ_REAL_CV_IMAGE). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "image/image.h"
#include "image/internal.h"

/* Write data to a new file named from tmpl (a mkstemp template, changed in place): 0, or -1 when
 * no file could be made (the input is then skipped). The caller unlinks it. */
static inline int fuzz_temp_file(char *tmpl, const uint8_t *data, size_t size)
{
    int fd = mkstemp(tmpl);
    if (fd < 0)
        return -1;
    if (size && write(fd, data, size) != (ssize_t)size)
        abort();
    close(fd);
    return 0;
}

/* The input as a file in memory (a memfd: no disk, nothing to unlink) for a reader that takes
 * a path: path (pathsz bytes) gets "/proc/self/fd/N", which opens that file afresh at offset
 * 0. Its fd, to be closed once read, or -1 when none could be made (the input is then
 * skipped). */
static inline int fuzz_memfd(const uint8_t *data, size_t size, char *path, size_t pathsz)
{
    int fd = memfd_create("fuzz-input", MFD_CLOEXEC);
    if (fd < 0)
        return -1;
    if (size && write(fd, data, size) != (ssize_t)size)
        abort();
    snprintf(path, pathsz, "/proc/self/fd/%d", fd);
    return fd;
}

/* A refusal's message: not empty, one line of printable ASCII (abort otherwise). */
static inline void fuzz_check_one_line(const char *err)
{
    if (!err[0])
        abort();
    for (const char *p = err; *p; p++)
        if ((unsigned char)*p < 0x20 || (unsigned char)*p > 0x7e)
            abort();
}

/* Inputs that stand for several files (a recording directory, a checkpoint's three files) are
 * cut at each FUZZ_PART_SEP. The next part from *at (NULL once the input is used up, and then
 * every further part is absent): 1 with its bytes in *part, *n, and *at moved past it; 0 when
 * absent. */
#define FUZZ_PART_SEP "\n|~|\n"
static inline int fuzz_next_part(const uint8_t **at, const uint8_t *end, const uint8_t **part,
                                 size_t *n)
{
    if (!*at)
        return 0;
    const size_t k = sizeof FUZZ_PART_SEP - 1;
    const uint8_t *p = *at, *s = NULL;
    for (const uint8_t *q = p; q + k <= end && !s; q++)
        if (!memcmp(q, FUZZ_PART_SEP, k))
            s = q;
    *part = p;
    *n = (size_t)((s ? s : end) - p);
    *at = s ? s + k : NULL;
    return 1;
}

/* The readers of image files that are neither PNG nor JPEG (TIFF: tiff_read.c, the rest:
 * cv_image.cpp) refuse everything in the other targets; the target that links the real ones
 * (fuzz_cv_image: both in its fuzz-link line) defines FUZZ_REAL_CV_IMAGE before including this
 * file. */
#ifndef FUZZ_REAL_CV_IMAGE
int image_cv_read_rgb(const char *path, int *width, int *height, uint8_t **rgb, char *err,
                      size_t errsz)
{
    (void)path, (void)width, (void)height, (void)err, (void)errsz;
    *rgb = NULL;
    return IMAGE_EFORMAT;
}

int image_cv_read_u16(const char *path, int *width, int *height, uint16_t **v, char *err,
                      size_t errsz)
{
    (void)path, (void)width, (void)height, (void)err, (void)errsz;
    *v = NULL;
    return IMAGE_EFORMAT;
}

int image_tiff_read(const char *path, int want16, int *width, int *height, void **out,
                    char *err, size_t errsz)
{
    (void)path, (void)want16, (void)width, (void)height, (void)err, (void)errsz;
    *out = NULL;
    return IMAGE_EFORMAT;
}
#endif
