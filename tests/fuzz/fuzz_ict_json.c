/* libFuzzer target: lib/model's JSON reader (ICT FaceKit's vertex_indices.json and friends) on
 * arbitrary text: integer and string arrays under the keys mlbuild asks for and under a key
 * taken from the input itself. It must never read past len (the text is not NUL-terminated
 * here: ASan sees an overrun). */
// fuzz-link: lib/model/json.c
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "model/json.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size); /* exactly size bytes reachable: no terminator */
    char own[16] = "";
    /* a key from the input's first bytes, so mutations can hit keys that are present */
    size_t k = 0;
    while (k < size && k < sizeof own - 1 && data[k] >= 'a' && data[k] <= 'z')
        own[k] = (char)data[k], k++;
    const char *keys[] = {"Face", "landmarks", "mouth", own};
    char err[256];
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        int found = 0;
        int64_t *v = NULL;
        size_t n = 0;
        if (!mljson_int_array(text, size, keys[i], &found, &v, &n, err, sizeof err) && found) {
            int64_t s = 0;
            for (size_t j = 0; j < n; j++)
                s += v[j];
            (void)s;
        }
        free(v);
        char **str = NULL;
        n = 0;
        if (!mljson_string_array(text, size, keys[i], &found, &str, &n, err, sizeof err) &&
            found) {
            for (size_t j = 0; j < n; j++)
                if (strlen(str[j]) > size)
                    abort();
            mljson_free_strings(str, n);
        }
    }
    free(text);
    return 0;
}
