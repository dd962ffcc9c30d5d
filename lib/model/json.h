/* A small JSON reader for the few things mlbuild needs from ICT's vertex_indices.json: arrays
 * of integers and of strings under top-level keys. Internal to lib/model (prefix mljson_).
 * It validates the whole value it is asked for (and the syntax of everything it skips on the
 * way) and never reads past len. Returns 0, or -1 with a message in err. */
#ifndef AVFACE_MODEL_JSON_H
#define AVFACE_MODEL_JSON_H

#include <stddef.h>
#include <stdint.h>

/* Find top-level key of the object in text[0..len); *found = 0 when absent (returns 0). */
int mljson_int_array(const char *text, size_t len, const char *key, int *found, int64_t **vals,
                     size_t *n, char *err, size_t errsz);
/* Strings (no escapes beyond \" \\ \/ are needed for names; others are rejected): each a
 * malloc'd NUL-terminated copy; *strs itself malloc'd. Free with mljson_free_strings. */
int mljson_string_array(const char *text, size_t len, const char *key, int *found, char ***strs,
                        size_t *n, char *err, size_t errsz);
void mljson_free_strings(char **strs, size_t n);

#endif
