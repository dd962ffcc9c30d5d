/* One line of a text file, for the line-based readers of lib/ (marker maps, sentence lists,
 * recording.txt, the fit's model files): a line longer than the reader's buffer stays one line
 * (fgets would hand its rest over as the next one, and a long comment's tail would be read as
 * data), and a NUL byte in it can be told apart from the line's end. */
#ifndef AVF_UTIL_TEXTLINE_H
#define AVF_UTIL_TEXTLINE_H

#include <stddef.h>
#include <stdio.h>

/* Read the next line of fp into buf (size >= 2 bytes): its bytes up to the '\n' (not kept) or
 * the end of the file, NUL-terminated. Returns the line's length in bytes; when that is over
 * size - 1, buf holds the first size - 1 and the rest of the line has been read and dropped.
 * -1 at the end of the file with nothing read, or on a read error (ferror(fp) tells which).
 * A NUL byte of the line is kept in buf: strlen(buf) shorter than the length returned (a line
 * that fits) means the line has one. */
long text_line_read(FILE *fp, char *buf, size_t size);

#endif
