/* Shared by the fuzz targets of file readers: the input written to a temporary file, and, for
 * targets that link lib/image's C readers alone, a stub for the OpenCV fallback for files that
 * are not PNG (cv_image.cpp, C++), which refuses them. */
#include <stdint.h>
#include <stdlib.h>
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
