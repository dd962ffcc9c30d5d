/* Frame library: round trips, short reads from pipes, truncation, bad CRC, oversized lengths,
 * unknown types, schema decode checks, EPIPE. */
#include <fcntl.h>
#include <signal.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "util/crc32.h"
#include "frame_schema.h"

/* Write frames with a writer into a pipe-less memory file (a temp fd) and return the fd
 * rewound to the start. */
static int tmpfd(void)
{
    char path[] = "/tmp/avface-test-XXXXXX";
    int fd = mkstemp(path);
    unlink(path);
    return fd;
}

static size_t fd_size(int fd) { return (size_t)lseek(fd, 0, SEEK_END); }

static void test_round_trip_all_types(void)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    char err[256];
    float samples[5] = {0.0f, 0.5f, -0.25f, 1.0f, -1.0f};
    frame_audio_t a = {16000, 5, samples};
    CHECK(frame_audio_write(w, 1234, &a, err, sizeof err) == 0);
    float c[13];
    for (int i = 0; i < 13; i++)
        c[i] = (float)i * 0.5f - 3.0f;
    frame_plp_t p = {1, 13, c};
    CHECK(frame_plp_write(w, -50, &p, err, sizeof err) == 0);
    char name[] = "aa";
    frame_label_t l = {10000, 2, 2, name};
    CHECK(frame_label_write(w, 7, &l, err, sizeof err) == 0);
    frame_face_t f = {{1, 0, 0, 0}, {0.5f, -1.0f, 60.0f}, 0, NULL};
    CHECK(frame_face_write(w, 99, &f, err, sizeof err) == 0);
    frame_end_t e = {4};
    CHECK(frame_end_write(w, 100, &e, err, sizeof err) == 0);
    CHECK(frame_writer_close(w) == 0);

    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "test");
    frame_t fr;
    frame_init(&fr);
    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(fr.type == FRAME_AUDIO && fr.seq == 0 && fr.t_us == 1234);
    frame_audio_t a2;
    CHECK(frame_audio_decode(&fr, &a2, err, sizeof err) == 0);
    CHECK(a2.sample_rate == 16000 && a2.n_samples == 5);
    CHECK(memcmp(a2.samples, samples, sizeof samples) == 0);
    frame_audio_release(&a2);
    CHECK(a2.samples == NULL);

    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(fr.type == FRAME_PLP && fr.seq == 1 && fr.t_us == -50);
    frame_plp_t p2;
    CHECK(frame_plp_decode(&fr, &p2, err, sizeof err) == 0);
    CHECK(p2.normalised == 1 && p2.n_coeffs == 13 && memcmp(p2.coeffs, c, sizeof c) == 0);
    frame_plp_release(&p2);

    CHECK(frame_read(r, &fr) == FRAME_OK);
    frame_label_t l2;
    CHECK(frame_label_decode(&fr, &l2, err, sizeof err) == 0);
    CHECK(l2.duration_us == 10000 && l2.state == 2 && !strcmp(l2.name, "aa"));
    frame_label_release(&l2);

    CHECK(frame_read(r, &fr) == FRAME_OK);
    frame_face_t f2;
    CHECK(frame_face_decode(&fr, &f2, err, sizeof err) == 0);
    CHECK(f2.rotation[0] == 1.0f && f2.translation[2] == 60.0f && f2.n_exp == 0);
    frame_face_release(&f2);

    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(fr.type == FRAME_END && fr.seq == 4);
    CHECK(frame_read(r, &fr) == FRAME_EOF);
    CHECK(frame_reader_count(r) == 5);
    frame_free(&fr);
    frame_reader_close(r);
    close(fd);
}

/* A writer child trickles a stream into a pipe one byte at a time; the reader must still see
 * whole frames. */
static void test_short_reads_from_pipe(void)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    uint8_t payload[300];
    for (int i = 0; i < 300; i++)
        payload[i] = (uint8_t)(i * 7);
    for (int k = 0; k < 3; k++)
        CHECK(frame_write(w, 999, k, payload, (uint32_t)(100 * k)) == 0);
    CHECK(frame_write(w, FRAME_TYPE_END, 3, payload, FRAME_END_PAYLOAD) == 0);
    CHECK(frame_writer_close(w) == 0);
    size_t n = fd_size(fd);
    uint8_t *bytes = malloc(n);
    CHECK(pread(fd, bytes, n, 0) == (ssize_t)n);
    close(fd);

    int pfd[2];
    CHECK(pipe(pfd) == 0);
    pid_t pid = fork();
    if (pid == 0) {
        close(pfd[0]);
        for (size_t i = 0; i < n; i++) {
            if (write(pfd[1], bytes + i, 1) != 1)
                _exit(1);
            if (i % 37 == 0)
                usleep(100);
        }
        _exit(0);
    }
    close(pfd[1]);
    frame_reader_t *r = frame_reader_open(pfd[0], "pipe");
    frame_t fr;
    frame_init(&fr);
    for (int k = 0; k < 3; k++) {
        CHECK(frame_read(r, &fr) == FRAME_OK);
        CHECK(fr.type == 999 && fr.len == (uint32_t)(100 * k) && fr.t_us == k);
        CHECK(fr.len == 0 || memcmp(fr.payload, payload, fr.len) == 0);
    }
    CHECK(frame_read(r, &fr) == FRAME_OK && fr.type == FRAME_TYPE_END);
    CHECK(frame_read(r, &fr) == FRAME_EOF);
    int status;
    waitpid(pid, &status, 0);
    frame_free(&fr);
    frame_reader_close(r);
    close(pfd[0]);
    free(bytes);
}

/* Build one valid 10-byte-payload frame in memory. */
static size_t one_frame(uint8_t *buf)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    frame_write(w, 3, 42, "0123456789", 10);
    frame_writer_close(w);
    size_t n = fd_size(fd);
    if (pread(fd, buf, n, 0) != (ssize_t)n)
        n = 0;
    close(fd);
    return n;
}

/* Feed bytes through a reader and return its first result (message in msg). */
static int read_bytes(const uint8_t *b, size_t n, char *msg, size_t msgsz)
{
    int fd = tmpfd();
    if (write(fd, b, n) != (ssize_t)n)
        return -100;
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "bytes");
    frame_t fr;
    frame_init(&fr);
    int rc = frame_read(r, &fr);
    snprintf(msg, msgsz, "%s", frame_reader_error(r));
    frame_free(&fr);
    frame_reader_close(r);
    close(fd);
    return rc;
}

static void test_truncation_reports_offset(void)
{
    uint8_t b[128];
    size_t n = one_frame(b);
    CHECK(n == FRAME_HEADER_SIZE + 10);
    char msg[256];
    /* two frames, the second cut inside its payload: offset of the second frame is n */
    uint8_t two[256];
    memcpy(two, b, n);
    memcpy(two + n, b, n);
    int fd = tmpfd();
    CHECK(write(fd, two, 2 * n - 3) == (ssize_t)(2 * n - 3));
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "cut");
    frame_t fr;
    frame_init(&fr);
    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(frame_read(r, &fr) == FRAME_ETRUNC);
    snprintf(msg, sizeof msg, "%s", frame_reader_error(r));
    CHECK(strstr(msg, "byte 42:") != NULL); /* 32-byte header + 10 */
    CHECK(strstr(msg, "truncated") != NULL);
    frame_free(&fr);
    frame_reader_close(r);
    close(fd);
    /* cut inside the header */
    CHECK(read_bytes(b, 20, msg, sizeof msg) == FRAME_ETRUNC);
    CHECK(strstr(msg, "header") != NULL);
    /* every prefix is either EOF (empty) or an error, never a frame */
    for (size_t k = 1; k < n; k++)
        CHECK(read_bytes(b, k, msg, sizeof msg) == FRAME_ETRUNC);
}

static void test_bad_crc_magic_version_length(void)
{
    uint8_t b[128];
    size_t n = one_frame(b);
    char msg[256];
    uint8_t c[128];
    memcpy(c, b, n);
    c[FRAME_HEADER_SIZE + 4] ^= 1; /* flip a payload bit */
    CHECK(read_bytes(c, n, msg, sizeof msg) == FRAME_ECRC);
    CHECK(strstr(msg, "CRC") != NULL && strstr(msg, "truncated") == NULL);
    memcpy(c, b, n);
    c[0] = 'X';
    CHECK(read_bytes(c, n, msg, sizeof msg) == FRAME_EMAGIC);
    /* ETRUNC, EMAGIC, ECRC and ESCHEMA are all AVF_EFORMAT now: the message tells them apart */
    CHECK(strstr(msg, "not an avface frame") != NULL && strstr(msg, "CRC") == NULL);
    memcpy(c, b, n);
    c[4] = 9; /* version */
    CHECK(read_bytes(c, n, msg, sizeof msg) == FRAME_EMAGIC);
    CHECK(strstr(msg, "version 9") != NULL);
    memcpy(c, b, n);
    c[8] = 0xff, c[9] = 0xff, c[10] = 0xff, c[11] = 0x7f; /* 2 GiB payload */
    CHECK(read_bytes(c, n, msg, sizeof msg) == FRAME_ETOOBIG);
    CHECK(strstr(msg, "2147483647") != NULL);
}

/* The payload limit pinned at its boundary, by its documented value (64 MiB = 67108864 bytes,
 * not the macro): a header announcing exactly 64 MiB is accepted (then truncated: the bytes
 * are not there), one byte more is refused as too big. */
static void test_payload_limit_boundary(void)
{
    uint8_t b[128];
    size_t n = one_frame(b);
    char msg[256];
    uint32_t at = 67108864u, over = 67108865u;
    b[8] = (uint8_t)at, b[9] = (uint8_t)(at >> 8), b[10] = (uint8_t)(at >> 16), b[11] = (uint8_t)(at >> 24);
    CHECK(read_bytes(b, n, msg, sizeof msg) == FRAME_ETRUNC);
    CHECK(strstr(msg, "payload has 10 of 67108864 bytes") != NULL);
    b[8] = (uint8_t)over, b[9] = (uint8_t)(over >> 8), b[10] = (uint8_t)(over >> 16), b[11] = (uint8_t)(over >> 24);
    CHECK(read_bytes(b, n, msg, sizeof msg) == FRAME_ETOOBIG);
    CHECK(strstr(msg, "byte 0: payload length 67108865 over the 67108864-byte limit") != NULL);
}

/* Payloads larger than the reader's buffer are read straight into the frame (the direct
 * path): the stream offset still advances by every byte, so the next frame's error names its
 * true byte offset and frame_reader_offset is exact. Two frames of 200000 and 300001 bytes,
 * then garbage. */
static void test_offset_after_large_payloads(void)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    static uint8_t big[300001];
    for (size_t i = 0; i < sizeof big; i++)
        big[i] = (uint8_t)(i * 7 + 3);
    CHECK(frame_write(w, 4, 1, big, 200000) == 0);
    CHECK(frame_write(w, 4, 2, big, 300001) == 0);
    CHECK(frame_writer_close(w) == 0);
    CHECK(write(fd, "garbage-not-a-frame-header-at-all", 33) == 33);
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "big");
    frame_t fr;
    frame_init(&fr);
    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(fr.len == 200000 && !memcmp(fr.payload, big, 200000));
    CHECK(frame_reader_offset(r) == 200032);
    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(fr.len == 300001 && !memcmp(fr.payload, big, 300001) && fr.t_us == 2);
    CHECK(frame_reader_offset(r) == 200032 + 300033);
    CHECK(frame_read(r, &fr) == FRAME_EMAGIC);
    CHECK(strstr(frame_reader_error(r), "big: byte 500065: not an avface frame") != NULL);
    frame_free(&fr);
    frame_reader_close(r);
    close(fd);
}

/* Large payloads skip the writer's buffer (writev straight from the caller's memory): between
 * buffered small frames they must still come out in order, with consecutive sequence numbers,
 * the right CRC (frame_write computes it, frame_write_frame reuses the one frame_read checked
 * or computes it for a built frame) and their bytes. */
static void test_large_frames_between_small_ones(void)
{
    static uint8_t big[70001];
    for (size_t i = 0; i < sizeof big; i++)
        big[i] = (uint8_t)(i * 13 + 5);
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    frame_t built;
    frame_init(&built);
    CHECK(frame_reserve(&built, sizeof big) == FRAME_OK);
    memcpy(built.payload, big, sizeof big);
    built.payload[0] ^= 0xFF;
    built.type = 6;
    built.len = sizeof big;
    built.t_us = 40;
    CHECK(frame_write(w, 5, 10, "small-1", 7) == 0);
    CHECK(frame_write(w, 6, 20, big, sizeof big) == 0);
    CHECK(frame_write(w, 5, 30, "small-2", 7) == 0);
    CHECK(frame_write_frame(w, &built) == 0);
    CHECK(frame_write(w, 6, 50, big, 65536) == 0);
    CHECK(frame_write(w, FRAME_TYPE_END, 60, "\0\0\0\0\0\0\0\0", FRAME_END_PAYLOAD) == 0);
    CHECK(frame_writer_count(w) == 6);
    CHECK(frame_writer_close(w) == 0);
    CHECK(fd_size(fd) == 6 * 32 + 7 + sizeof big + 7 + sizeof big + 65536 + FRAME_END_PAYLOAD);
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "mixed");
    frame_t fr, again;
    frame_init(&fr);
    frame_init(&again);
    static const int64_t t[] = {10, 20, 30, 40, 50, 60};
    static const uint32_t len[] = {7, sizeof big, 7, sizeof big, 65536, FRAME_END_PAYLOAD};
    int fd2 = tmpfd();
    frame_writer_t *w2 = frame_writer_open(fd2);
    for (int k = 0; k < 6; k++) {
        CHECK(frame_read(r, &fr) == FRAME_OK);
        CHECK(fr.seq == (uint64_t)k && fr.t_us == t[k] && fr.len == len[k]);
        CHECK(fr.crc == avf_crc32(fr.payload, fr.len));
        CHECK(frame_write_frame(w2, &fr) == 0); /* pass on: the verified CRC reused */
    }
    CHECK(frame_read(r, &fr) == FRAME_EOF);
    CHECK(frame_writer_close(w2) == 0);
    lseek(fd2, 0, SEEK_SET);
    frame_reader_t *r2 = frame_reader_open(fd2, "passed");
    for (int k = 0; k < 6; k++) {
        CHECK(frame_read(r2, &again) == FRAME_OK && again.len == len[k] && again.t_us == t[k]);
        if (k == 1 || k == 4)
            CHECK(!memcmp(again.payload, big, again.len));
        if (k == 3) {
            uint8_t first = big[0];
            first ^= 0xFF;
            CHECK(again.payload[0] == first && !memcmp(again.payload + 1, big + 1, sizeof big - 1));
        }
    }
    frame_reader_close(r2);
    frame_reader_close(r);
    frame_free(&fr);
    frame_free(&again);
    frame_free(&built);
    close(fd);
    close(fd2);
}

/* A large frame into a closed pipe: EPIPE, sticky, no crash (SIGPIPE ignored). */
static void test_large_frame_epipe(void)
{
    static uint8_t big[100000];
    int pfd[2];
    CHECK(pipe(pfd) == 0);
    close(pfd[0]);
    frame_writer_t *w = frame_writer_open(pfd[1]);
    CHECK(frame_write(w, 6, 0, big, sizeof big) == FRAME_EPIPE);
    CHECK(strstr(frame_writer_error(w), "pipe closed") != NULL);
    CHECK(frame_write(w, 1, 0, "abc", 3) == FRAME_EPIPE);
    CHECK(frame_writer_count(w) == 0);
    frame_writer_close(w);
    close(pfd[1]);
}

static void test_unknown_type_passes_through(void)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    CHECK(frame_write(w, 4242, 5, "xyz", 3) == 0);
    frame_writer_close(w);
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "t");
    frame_t fr;
    frame_init(&fr);
    CHECK(frame_read(r, &fr) == FRAME_OK);
    CHECK(schema_by_type(fr.type) == NULL);
    /* re-emit: same type, time and payload; new sequence number */
    int fd2 = tmpfd();
    frame_writer_t *w2 = frame_writer_open(fd2);
    frame_write(w2, 1, 0, "", 0);
    CHECK(frame_write_frame(w2, &fr) == 0);
    frame_writer_close(w2);
    lseek(fd2, 0, SEEK_SET);
    frame_reader_t *r2 = frame_reader_open(fd2, "t2");
    frame_t g;
    frame_init(&g);
    CHECK(frame_read(r2, &g) == FRAME_OK);
    CHECK(frame_read(r2, &g) == FRAME_OK);
    CHECK(g.type == 4242 && g.seq == 1 && g.t_us == 5 && g.len == 3 && !memcmp(g.payload, "xyz", 3));
    frame_free(&fr);
    frame_free(&g);
    frame_reader_close(r);
    frame_reader_close(r2);
    close(fd);
    close(fd2);
}

/* A frame built by hand (not read) and passed on gets a fresh, correct CRC. */
static void test_pass_through_of_built_frame(void)
{
    uint8_t payload[5] = {1, 2, 3, 4, 5};
    frame_t f;
    frame_init(&f);
    CHECK(frame_reserve(&f, 5) == 0);
    memcpy(f.payload, payload, 5);
    f.type = 900, f.len = 5, f.t_us = 3;
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    CHECK(frame_write_frame(w, &f) == 0);
    frame_writer_close(w);
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "t");
    frame_t g;
    frame_init(&g);
    CHECK(frame_read(r, &g) == FRAME_OK); /* CRC checked on the way in */
    CHECK(g.crc_valid && g.crc == avf_crc32(payload, 5));
    frame_free(&f);
    frame_free(&g);
    frame_reader_close(r);
    close(fd);
}

static void test_schema_rejects_bad_lengths(void)
{
    char err[256];
    /* AUDIO claiming 1000 samples with 8 bytes of samples */
    uint8_t p[16] = {0x80, 0x3e, 0, 0, 0xe8, 0x03, 0, 0};
    frame_t f = {.type = FRAME_AUDIO, .len = 16, .payload = p, .cap = 16};
    frame_audio_t a;
    CHECK(frame_audio_decode(&f, &a, err, sizeof err) == FRAME_ESCHEMA);
    CHECK(strstr(err, "samples") != NULL);
    CHECK(a.samples == NULL);
    /* exact size but trailing bytes */
    p[4] = 1, p[5] = 0; /* 1 sample = 4 bytes; payload 16 = 8 + 4 + 4 extra */
    CHECK(frame_audio_decode(&f, &a, err, sizeof err) == FRAME_ESCHEMA);
    CHECK(strstr(err, "16 bytes") != NULL);
    /* huge count products do not overflow into a small allocation */
    uint8_t q[8 * 4 + 8] = {0};
    memset(q, 0xff, 8); /* width = height = 0xffffffff */
    frame_t g = {.type = FRAME_COLOR, .len = sizeof q, .payload = q, .cap = sizeof q};
    frame_color_t c;
    CHECK(frame_color_decode(&g, &c, err, sizeof err) == FRAME_ESCHEMA);
    /* JSON printing refuses the same payloads and prints nothing */
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    CHECK(schema_print_json(&schema_audio, p, 16, m, err, sizeof err) == FRAME_ESCHEMA);
    fclose(m);
    CHECK(len == 0);
    free(buf);
}

static void test_json_output(void)
{
    char err[256];
    uint8_t buf[256];
    float s[2] = {0.25f, 0.5f};
    frame_audio_t a = {16000, 2, s};
    size_t n = schema_encode(&schema_audio, &a, buf, sizeof buf, err, sizeof err);
    CHECK(n == 16);
    /* The encoder refuses NaN (test_finite_rule); a hand-made payload still prints as null. */
    float nan = NAN;
    memcpy(buf + 12, &nan, 4);
    char *out = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&out, &len);
    CHECK(schema_print_json(&schema_audio, buf, n, m, err, sizeof err) == 0);
    fclose(m);
    CHECK(!strcmp(out, "\"sample_rate\":16000,\"n_samples\":2,\"samples\":[0.25,null]"));
    free(out);
    /* images are summarised */
    uint8_t rgb[2 * 1 * 3] = {0, 10, 20, 30, 40, 50};
    frame_color_t c = {2, 1, 525, 525, 1, 0.5f, rgb};
    n = schema_encode(&schema_color, &c, buf, sizeof buf, err, sizeof err);
    out = NULL;
    m = open_memstream(&out, &len);
    CHECK(schema_print_json(&schema_color, buf, n, m, err, sizeof err) == 0);
    fclose(m);
    CHECK(strstr(out, "\"rgb\":{\"n\":6,\"min\":0,\"max\":50,\"mean\":25}") != NULL);
    free(out);
}

static void test_epipe_is_reported_not_fatal(void)
{
    int pfd[2];
    CHECK(pipe(pfd) == 0);
    close(pfd[0]);
    frame_writer_t *w = frame_writer_open(pfd[1]);
    CHECK(frame_write(w, 1, 0, "abc", 3) == 0);
    CHECK(frame_writer_flush(w) == FRAME_EPIPE); /* SIGPIPE ignored: we are still alive */
    CHECK(frame_write(w, 1, 0, "abc", 3) == FRAME_EPIPE);
    frame_writer_close(w);
    close(pfd[1]);
}

/* The finiteness rule (schemas/README.md): every float field not marked `nonfinite` must be
 * finite, on the way in (decode, with frame, field and index in the message) and out (the
 * encoder and schema_write refuse; the writer's own message says why). */
static void test_finite_rule(void)
{
    char err[256];
    uint8_t buf[256];
    float w[3] = {0.1f, 0.2f, 0.3f};
    frame_face_t face = {{1, 0, 0, 0}, {0, 0, 50}, 3, w};
    size_t n = schema_encode(&schema_face, &face, buf, sizeof buf, err, sizeof err);
    CHECK(n == 16 + 12 + 4 + 12);
    frame_t f = {.type = FRAME_FACE, .len = (uint32_t)n, .payload = buf, .cap = sizeof buf};
    frame_face_t d;
    CHECK(frame_face_decode(&f, &d, err, sizeof err) == 0);
    frame_face_release(&d);
    /* each kind of non-finite value in a variable array, a fixed array and position matters */
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    const char *want[3] = {"FACE field w_exp[2] is NaN", "FACE field w_exp[2] is +Inf",
                           "FACE field w_exp[2] is -Inf"};
    for (int k = 0; k < 3; k++) {
        uint8_t p[64];
        memcpy(p, buf, n);
        memcpy(p + n - 4, &bad[k], 4);
        frame_t g = {.type = FRAME_FACE, .len = (uint32_t)n, .payload = p, .cap = sizeof p};
        err[0] = 0;
        CHECK(frame_face_decode(&g, &d, err, sizeof err) == FRAME_ESCHEMA);
        CHECK(strstr(err, want[k]) != NULL);
        CHECK(d.w_exp == NULL); /* nothing left allocated */
    }
    uint8_t p[64];
    memcpy(p, buf, n);
    float inf = INFINITY;
    memcpy(p + 4, &inf, 4); /* rotation[1] */
    frame_t g = {.type = FRAME_FACE, .len = (uint32_t)n, .payload = p, .cap = sizeof p};
    CHECK(frame_face_decode(&g, &d, err, sizeof err) == FRAME_ESCHEMA);
    CHECK(strstr(err, "FACE field rotation[1] is +Inf") != NULL);
    /* huge but finite values are numbers, not errors */
    float big = 3e38f;
    memcpy(p + 4, &big, 4);
    CHECK(frame_face_decode(&g, &d, err, sizeof err) == 0);
    frame_face_release(&d);

    /* encoder: refused before a byte is buffered; the writer's message names the field */
    w[1] = NAN;
    CHECK(schema_encode(&schema_face, &face, buf, sizeof buf, err, sizeof err) == 0);
    CHECK(strstr(err, "FACE field w_exp[1] is NaN") != NULL);
    int fd = tmpfd();
    frame_writer_t *wr = frame_writer_open(fd);
    CHECK(frame_face_write(wr, 0, &face, err, sizeof err) == FRAME_ESCHEMA);
    CHECK(strstr(frame_writer_error(wr), "FACE field w_exp[1] is NaN") != NULL);
    CHECK(frame_writer_count(wr) == 0);
    w[1] = 0.2f;
    face.translation[2] = -INFINITY;
    CHECK(frame_face_write(wr, 0, &face, NULL, 0) == FRAME_ESCHEMA); /* no err buffer: still */
    CHECK(strstr(frame_writer_error(wr), "translation[2] is -Inf") != NULL);
    face.translation[2] = 50;
    CHECK(frame_face_write(wr, 0, &face, err, sizeof err) == FRAME_OK);
    CHECK(frame_writer_close(wr) == FRAME_OK);
    CHECK(fd_size(fd) == FRAME_HEADER_SIZE + n);
    close(fd);

    /* `nonfinite` fields (MARKERS positions) carry NaN both ways; their neighbours do not */
    float pos[3] = {NAN, INFINITY, 0}, res[1] = {-1};
    frame_markers_t mk = {1, pos, res};
    n = schema_encode(&schema_markers, &mk, buf, sizeof buf, err, sizeof err);
    CHECK(n == 4 + 12 + 4);
    frame_t h = {.type = FRAME_MARKERS, .len = (uint32_t)n, .payload = buf, .cap = sizeof buf};
    frame_markers_t md;
    CHECK(frame_markers_decode(&h, &md, err, sizeof err) == 0);
    CHECK(isnan(md.positions[0]) && isinf(md.positions[1]));
    frame_markers_release(&md);
    res[0] = NAN;
    CHECK(schema_encode(&schema_markers, &mk, buf, sizeof buf, err, sizeof err) == 0);
    CHECK(strstr(err, "MARKERS field residual[0] is NaN") != NULL);
    int only_markers = 0;
    for (int i = 0; schema_all[i]; i++)
        for (int j = 0; j < schema_all[i]->n_fields; j++)
            if (schema_all[i]->fields[j].nonfinite)
                only_markers += schema_all[i]->type == FRAME_MARKERS ? 1 : 100;
    CHECK(only_markers == 1); /* one field of one schema allows NaN today */
}

/* Write frames (type, len pairs; END gets its 8-byte payload) into a temp fd, rewound. */
static int stream_of(const uint16_t *types, int n)
{
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    uint8_t zero[8] = {0};
    for (int i = 0; i < n; i++)
        frame_write(w, types[i], i, zero, types[i] == FRAME_TYPE_END ? 8 : 3);
    frame_writer_close(w);
    lseek(fd, 0, SEEK_SET);
    return fd;
}

/* How a stream ends: END last = clean EOF (several ENDs fine); anything else, or nothing,
 * FRAME_ENOEND once with the documented message, then EOF; allow_no_end turns it into EOF. */
/* Issue 13: the frame errors are err.h's codes; the stream's statuses are none of them. */
static void test_codes_are_the_one_set(void)
{
    CHECK(FRAME_EIO == AVF_EIO && FRAME_ENOMEM == AVF_ENOMEM && FRAME_ETOOBIG == AVF_ETOOBIG);
    CHECK(FRAME_ECRC == AVF_EFORMAT && FRAME_ESCHEMA == AVF_EFORMAT);
    CHECK(!strcmp(avf_strerror(FRAME_EPIPE), "unknown error"));
    CHECK(!strcmp(avf_strerror(FRAME_ENOEND), "unknown error"));
    CHECK(FRAME_EPIPE != FRAME_ENOEND && FRAME_EOF > 0);
}

static void test_end_of_stream(void)
{
    CHECK(FRAME_TYPE_END == FRAME_END); /* frame.h's copy of schemas/end.frame */
    CHECK(schema_end.n_fields == 1 && schema_kind_size(schema_end.fields[0].kind) == FRAME_END_PAYLOAD);
    struct {
        uint16_t types[4];
        int n, frames, want;
    } cases[] = {
        {{1, 2, FRAME_TYPE_END}, 3, 3, FRAME_EOF},
        {{1, FRAME_TYPE_END, 1, FRAME_TYPE_END}, 4, 4, FRAME_EOF},
        {{FRAME_TYPE_END, FRAME_TYPE_END}, 2, 2, FRAME_EOF},
        {{1, 2}, 2, 2, FRAME_ENOEND},
        {{1, FRAME_TYPE_END, 1}, 3, 3, FRAME_ENOEND},
        {{0}, 0, 0, FRAME_ENOEND},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        for (int allow = 0; allow < 2; allow++) {
            int fd = stream_of(cases[c].types, cases[c].n);
            frame_reader_t *r = frame_reader_open(fd, "in");
            if (allow)
                frame_reader_allow_no_end(r);
            frame_t f;
            frame_init(&f);
            int k = 0, rc;
            while ((rc = frame_read(r, &f)) == FRAME_OK)
                k++;
            CHECK(k == cases[c].frames);
            CHECK(rc == (allow ? FRAME_EOF : cases[c].want));
            CHECK(frame_reader_ended_without_end(r) == (cases[c].want == FRAME_ENOEND));
            if (rc == FRAME_ENOEND) {
                CHECK(strstr(frame_reader_error(r), "input ended without END (upstream stopped?)"));
                CHECK(frame_read(r, &f) == FRAME_EOF); /* reported once */
            }
            frame_free(&f);
            frame_reader_close(r);
            close(fd);
        }
    }
    /* an END with the wrong payload size is a schema error at the reader */
    int fd = tmpfd();
    frame_writer_t *w = frame_writer_open(fd);
    frame_write(w, FRAME_TYPE_END, 0, "1234", 4);
    frame_writer_close(w);
    lseek(fd, 0, SEEK_SET);
    frame_reader_t *r = frame_reader_open(fd, "in");
    frame_t f;
    frame_init(&f);
    CHECK(frame_read(r, &f) == FRAME_ESCHEMA);
    CHECK(strstr(frame_reader_error(r), "in: byte 0: END frame with a 4-byte payload, want 8"));
    frame_free(&f);
    frame_reader_close(r);
    close(fd);
}

static void test_crc32_known_value(void)
{
    /* The standard CRC-32 check value. */
    CHECK(avf_crc32("123456789", 9) == 0xCBF43926u);
}

int main(void)
{
    RUN(test_crc32_known_value);
    RUN(test_round_trip_all_types);
    RUN(test_short_reads_from_pipe);
    RUN(test_truncation_reports_offset);
    RUN(test_bad_crc_magic_version_length);
    RUN(test_payload_limit_boundary);
    RUN(test_offset_after_large_payloads);
    RUN(test_large_frames_between_small_ones);
    RUN(test_large_frame_epipe);
    RUN(test_unknown_type_passes_through);
    RUN(test_pass_through_of_built_frame);
    RUN(test_schema_rejects_bad_lengths);
    RUN(test_json_output);
    RUN(test_epipe_is_reported_not_fatal);
    RUN(test_finite_rule);
    RUN(test_end_of_stream);
    RUN(test_codes_are_the_one_set);
    CHECK_EXIT();
}
