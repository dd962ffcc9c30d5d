#include "util/textline.h"

long text_line_read(FILE *fp, char *buf, size_t size)
{
    long n = 0;
    int ch;
    while ((ch = getc(fp)) != EOF && ch != '\n') {
        if ((size_t)n < size - 1)
            buf[n] = (char)ch;
        n++;
    }
    buf[(size_t)n < size - 1 ? (size_t)n : size - 1] = 0;
    return ch == EOF && n == 0 ? -1 : n;
}
