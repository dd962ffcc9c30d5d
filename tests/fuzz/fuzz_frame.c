/* libFuzzer target: the frame reader, the schema decoder and the JSON printer on arbitrary
 * bytes. Any input must give frames or an error, never a crash, leak or overread. */
// fuzz-max-len: 16384
/* 16 KiB: frame_read's paths are the 32-byte header checks (magic, version, length limit,
 * CRC, END size) and read_exact's buffered and direct branches; the direct one (a payload of
 * >= READ_BUF = 64 KiB) is taken by a header claiming it and cut short, which a small input
 * reaches. The decoder and printer only loop over arrays sized by the payload's own fields
 * (the same code for 4 elements as for 4 million), so a stream of several frames of every
 * type fits, a 468-point MediaPipe LANDMARKS frame (5644 payload bytes) among them. Above
 * that, inputs only add bytes to checksum and JSON to print (long runs grow inputs to the cap). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "frame_schema.h"

/* Where the JSON printer writes: opened once, not per input. */
static FILE *null;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    null = fopen("/dev/null", "w");
    if (!null)
        abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int pfd[2];
    if (pipe(pfd))
        return 0;
    /* Inputs larger than the pipe buffer would block; the fuzzer's max_len keeps them small. */
    if (size > 60000)
        size = 60000;
    if (write(pfd[1], data, size) != (ssize_t)size) {
        close(pfd[0]);
        close(pfd[1]);
        return 0;
    }
    close(pfd[1]);
    frame_reader_t *r = frame_reader_open(pfd[0], "fuzz");
    frame_t f;
    frame_init(&f);
    char err[256];
    while (frame_read(r, &f) == FRAME_OK) {
        const schema_type_t *s = schema_by_type(f.type);
        if (!s)
            continue;
        _Alignas(16) uint8_t obj[1024];
        if (schema_decode(s, f.payload, f.len, obj, err, sizeof err) == 0) {
            /* Re-encoding a decoded payload must give the same bytes. */
            size_t n = schema_encoded_size(s, obj, err, sizeof err);
            uint8_t *buf = malloc(n ? n : 1);
            if (schema_encode(s, obj, buf, n, err, sizeof err) != n || memcmp(buf, f.payload, n))
                abort();
            free(buf);
            schema_release(s, obj);
        }
        schema_print_json(s, f.payload, f.len, null, err, sizeof err);
    }
    frame_free(&f);
    frame_reader_close(r);
    close(pfd[0]);
    return 0;
}
