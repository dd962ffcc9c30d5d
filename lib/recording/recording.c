/* The recording directory: reader and writer (recording.h). */
#include "recording/recording.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <openexr.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "audio/audio_file.h"
#include "frame/frame.h"
#include "util/err.h"

#define LINE_MAX_LEN 4096
/* COLOR/DEPTH payload fields before the pixels: width, height, fx, fy, cx, cy. */
#define IMAGE_FRAME_HEADER 24

int64_t recording_add_sat(int64_t a, int64_t b)
{
    if (b > 0 && a > INT64_MAX - b)
        return INT64_MAX;
    if (b < 0 && a < INT64_MIN - b)
        return INT64_MIN;
    return a + b;
}

int recording_size_fits(int width, int height, int bytes_per_pixel)
{
    if (width <= 0 || height <= 0 || bytes_per_pixel <= 0)
        return 0;
    uint64_t n = (uint64_t)width * (uint64_t)height * (uint64_t)bytes_per_pixel;
    return n + IMAGE_FRAME_HEADER <= FRAME_MAX_PAYLOAD;
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* OpenEXR reports through a handler; keep its text for our one-line message. */
static _Thread_local char exr_msg[256];
static void exr_quiet(exr_const_context_t ctx, exr_result_t code, const char *msg)
{
    (void)ctx;
    snprintf(exr_msg, sizeof exr_msg, "%s (%s)", msg ? msg : "",
             exr_get_error_code_as_string(code));
    err_one_line(exr_msg); /* it may quote the file's bytes (an attribute's type string) */
}

int recording_image_size(const char *path, int *width, int *height, int *format, char *err,
                         size_t errsz)
{
    int fmt_dummy;
    if (!format)
        format = &fmt_dummy;
    unsigned char h[33];
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return err_fail(err, errsz, RECORDING_EIO, "cannot open '%s': %s", path, strerror(errno));
    size_t n = fread(h, 1, sizeof h, fp);
    fclose(fp);
    static const unsigned char png_sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (n >= 24 && !memcmp(h, png_sig, 8)) {
        if (memcmp(h + 12, "IHDR", 4))
            return err_fail(err, errsz, RECORDING_EFORMAT, "'%s': PNG without IHDR header", path);
        uint32_t w = be32(h + 16), ht = be32(h + 20);
        if (!w || !ht || w > INT_MAX || ht > INT_MAX)
            return err_fail(err, errsz, RECORDING_EFORMAT, "'%s': PNG size %ux%u is invalid",
                            path, w, ht);
        *width = (int)w, *height = (int)ht, *format = RECORDING_PNG;
        return RECORDING_OK;
    }
    if (n >= 4 && h[0] == 0x76 && h[1] == 0x2f && h[2] == 0x31 && h[3] == 0x01) {
        exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
        init.error_handler_fn = exr_quiet;
        exr_context_t ctx = NULL;
        exr_msg[0] = 0;
        exr_attr_box2i_t dw;
        exr_result_t rc = exr_start_read(&ctx, path, &init);
        if (!rc)
            rc = exr_get_data_window(ctx, 0, &dw);
        exr_finish(&ctx);
        if (rc)
            return err_fail(err, errsz, RECORDING_EFORMAT, "'%s': bad EXR header: %s", path,
                            exr_msg[0] ? exr_msg : exr_get_default_error_message(rc));
        int64_t w = (int64_t)dw.max.x - dw.min.x + 1, ht = (int64_t)dw.max.y - dw.min.y + 1;
        if (w <= 0 || ht <= 0 || w > INT_MAX || ht > INT_MAX)
            return err_fail(err, errsz, RECORDING_EFORMAT, "'%s': EXR data window is empty or "
                            "invalid", path);
        *width = (int)w, *height = (int)ht, *format = RECORDING_EXR;
        return RECORDING_OK;
    }
    return err_fail(err, errsz, RECORDING_EFORMAT, "'%s' is neither a PNG nor an OpenEXR image",
                    path);
}

int recording_path(const char *dir, const char *rel, char *out, size_t outsz, char *err,
                   size_t errsz)
{
    if (!rel[0] || rel[0] == '/')
        return err_fail(err, errsz, RECORDING_EPATH, "'%s' is not a path relative to the "
                        "recording directory '%s'", rel, dir);
    for (const char *p = rel; *p;) {
        size_t len = strcspn(p, "/");
        if (len == 2 && p[0] == '.' && p[1] == '.')
            return err_fail(err, errsz, RECORDING_EPATH, "'%s' leaves the recording directory "
                            "'%s' (no '..' in a recording)", rel, dir);
        p += len;
        p += *p == '/';
    }
    if ((size_t)snprintf(out, outsz, "%s/%s", dir, rel) >= outsz)
        return err_fail(err, errsz, RECORDING_EPATH, "path '%s/%s' is too long", dir, rel);
    char *real_dir = realpath(dir, NULL), *real = realpath(out, NULL);
    int rc = RECORDING_OK;
    if (!real_dir || !real) {
        rc = err_fail(err, errsz, RECORDING_EIO, "cannot read '%s': %s", out, strerror(errno));
    } else {
        size_t n = strlen(real_dir);
        if (strncmp(real, real_dir, n) || (real[n] != '/' && strcmp(real_dir, "/")))
            rc = err_fail(err, errsz, RECORDING_EPATH, "'%s' is a symlink to '%s', outside the "
                          "recording directory '%s'", out, real, dir);
    }
    free(real_dir), free(real);
    return rc;
}

/* A regular file inside the recording (not a directory, a device or a pipe). */
static int regular_file(const char *path, const char *what, char *err, size_t errsz)
{
    struct stat sb;
    if (stat(path, &sb))
        return err_fail(err, errsz, RECORDING_EIO, "cannot open '%s': %s (%s)", path,
                        strerror(errno), what);
    if (!S_ISREG(sb.st_mode))
        return err_fail(err, errsz, RECORDING_EFORMAT, "'%s' is %s, not a file (%s)", path,
                        S_ISDIR(sb.st_mode) ? "a directory" : "not a regular file", what);
    return RECORDING_OK;
}

typedef struct {
    long index;
    int64_t t_us;
    char color[LINE_MAX_LEN], depth[LINE_MAX_LEN];
} entry_t;

struct recording {
    char dir[PATH_MAX];
    image_intrinsics_t intr;
    FILE *list;
    int line, have_next, have_prev;
    int64_t t_prev;
    entry_t next; /* the entry recording_next_video returns */
    uint8_t *rgb;
    uint16_t *depth;
    /* audio */
    audio_file_t *audio;
    FILE *atxt;
    int aline, a_have_next, a_eof;
    long a_lines;         /* audio.txt data lines read */
    long chunk;
    uint64_t a_pos;       /* samples returned so far */
    int64_t a_t;          /* time of the next sample */
    uint64_t a_chunk_end; /* without audio.txt: unused; with: sample where the chunk ends */
    uint64_t a_next_start;
    int64_t a_next_t;
    float *abuf;          /* one sample read ahead, to know whether audio remains */
    long a_ahead;
};

/* Parse a decimal int64 field; 0 or -1. */
static int parse_i64(const char *s, int64_t *v)
{
    char *end;
    errno = 0;
    long long x = strtoll(s, &end, 10);
    if (errno || end == s || *end)
        return -1;
    *v = x;
    return 0;
}

/* Read the next video.txt entry into r->next (r->have_next). 0 or < 0. */
static int read_entry(recording_t *r, char *err, size_t errsz)
{
    char line[LINE_MAX_LEN + 2];
    r->have_next = 0;
    if (!r->list)
        return 0;
    while (fgets(line, sizeof line, r->list)) {
        r->line++;
        size_t len = strlen(line);
        if (len && line[len - 1] != '\n' && !feof(r->list))
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/video.txt:%d: line longer than "
                            "%d bytes", r->dir, r->line, LINE_MAX_LEN);
        char *f[5] = {0}, *save = NULL;
        int nf = 0;
        for (char *tok = strtok_r(line, " \t\r\n", &save); tok && nf < 5;
             tok = strtok_r(NULL, " \t\r\n", &save))
            f[nf++] = tok;
        if (!nf || f[0][0] == '#')
            continue;
        int64_t idx, t;
        if (nf != 4 || parse_i64(f[0], &idx) || parse_i64(f[1], &t) || idx < 0)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/video.txt:%d: want \"index t_us "
                            "color depth\" (integers, then two paths)", r->dir, r->line);
        if (t < 0)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/video.txt:%d: negative time "
                            "%lld us (times count from the first audio sample)", r->dir, r->line,
                            (long long)t);
        if (r->have_prev && t < r->t_prev)
            return err_fail(err, errsz, RECORDING_EORDER, "%s/video.txt:%d: time %lld us is "
                            "before the previous frame's %lld us (timestamps must not decrease)",
                            r->dir, r->line, (long long)t, (long long)r->t_prev);
        r->have_prev = 1, r->t_prev = t;
        if (!strcmp(f[2], "-") && !strcmp(f[3], "-"))
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/video.txt:%d: names neither a "
                            "colour nor a depth image (one of the two may be '-')", r->dir,
                            r->line);
        r->next.index = (long)idx, r->next.t_us = t;
        snprintf(r->next.color, sizeof r->next.color, "%s", f[2]);
        snprintf(r->next.depth, sizeof r->next.depth, "%s", f[3]);
        r->have_next = 1;
        return 0;
    }
    if (ferror(r->list))
        return err_fail(err, errsz, RECORDING_EIO, "%s/video.txt: read error: %s", r->dir,
                        strerror(errno));
    return 0;
}

/* The path of one image of the current entry, safe and with a header of the right size. */
static int check_image(recording_t *r, const char *rel, char *path, size_t pathsz, int bpp,
                       char *err, size_t errsz)
{
    char e[1024];
    int rc = recording_path(r->dir, rel, path, pathsz, e, sizeof e);
    if (rc == RECORDING_EIO)
        return err_fail(err, errsz, rc, "%s/video.txt:%d: %s (recording incomplete? was it "
                        "rendered with avsynth --render?)", r->dir, r->line, e);
    if (rc)
        return err_fail(err, errsz, rc, "%s/video.txt:%d: %s", r->dir, r->line, e);
    if ((rc = regular_file(path, "an image of video.txt", e, sizeof e)))
        return err_fail(err, errsz, rc, "%s/video.txt:%d: %s", r->dir, r->line, e);
    int w, h, fmt;
    if ((rc = recording_image_size(path, &w, &h, &fmt, err, errsz)))
        return rc;
    int want = bpp == 3 ? RECORDING_PNG : RECORDING_EXR;
    if (fmt != want)
        return err_fail(err, errsz, RECORDING_EFORMAT, "'%s' is %s; video.txt's %s column "
                        "takes %s images", path, fmt == RECORDING_PNG ? "a PNG" : "an EXR",
                        bpp == 3 ? "colour" : "depth", bpp == 3 ? "PNG" : "EXR depth");
    if (!recording_size_fits(w, h, bpp))
        return err_fail(err, errsz, RECORDING_ETOOBIG, "'%s' is %dx%d, over the %u MiB frame "
                        "limit", path, w, h, FRAME_MAX_PAYLOAD >> 20);
    if (w != r->intr.width || h != r->intr.height)
        return err_fail(err, errsz, RECORDING_EFORMAT, "%s is %dx%d but camera.json says %dx%d",
                        path, w, h, r->intr.width, r->intr.height);
    return RECORDING_OK;
}

static int open_audio(recording_t *r, char *err, size_t errsz)
{
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/audio.wav", r->dir);
    int rc = regular_file(path, "the recording's sound; --no-audio replays without it", err, errsz);
    if (rc)
        return rc;
    audio_file_opts_t ao = {-1};
    r->audio = audio_file_open(path, &ao, err, errsz);
    if (!r->audio)
        return RECORDING_EIO;
    r->abuf = malloc(sizeof(float) * (size_t)r->chunk);
    if (!r->abuf)
        return err_fail(err, errsz, RECORDING_ENOMEM, "out of memory");
    snprintf(path, sizeof path, "%s/audio.txt", r->dir);
    struct stat sb;
    if (!lstat(path, &sb)) {
        if ((rc = regular_file(path, "the audio chunk times", err, errsz)))
            return rc;
        r->atxt = fopen(path, "r");
        if (!r->atxt)
            return err_fail(err, errsz, RECORDING_EIO, "cannot open '%s': %s", path,
                            strerror(errno));
    }
    return RECORDING_OK;
}

/* audio.txt: the next "first_sample t_us" line into a_next_*; a_have_next. */
static int read_audio_line(recording_t *r, char *err, size_t errsz)
{
    char line[256];
    r->a_have_next = 0;
    while (fgets(line, sizeof line, r->atxt)) {
        r->aline++;
        if (line[0] == '#' || line[0] == '\n')
            continue;
        long long s, t;
        char extra;
        if (sscanf(line, "%lld %lld %c", &s, &t, &extra) != 2 || s < 0 || t < 0)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/audio.txt:%d: want \"first_sample "
                            "t_us\" (non-negative integers)", r->dir, r->aline);
        /* chunks start at sample 0 and each starts after the previous one, never earlier */
        if (!r->a_lines && s != 0)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s/audio.txt:%d: the first chunk "
                            "starts at sample %lld, not 0", r->dir, r->aline, s);
        if (r->a_lines && ((uint64_t)s <= r->a_next_start || t < r->a_next_t))
            return err_fail(err, errsz, RECORDING_EORDER, "%s/audio.txt:%d: sample %lld at %lld "
                            "us goes back in samples or time", r->dir, r->aline, s, t);
        r->a_lines++;
        r->a_next_start = (uint64_t)s, r->a_next_t = t;
        r->a_have_next = 1;
        return 0;
    }
    return 0;
}

recording_t *recording_open(const char *dir, unsigned flags, long audio_chunk, char *err,
                            size_t errsz)
{
    recording_t *r = calloc(1, sizeof *r);
    if (!r) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    r->chunk = audio_chunk > 0 ? audio_chunk : 160;
    snprintf(r->dir, sizeof r->dir, "%s", dir);
    char path[PATH_MAX + 32], e[1024];
    struct stat sb;
    if (stat(dir, &sb) || !S_ISDIR(sb.st_mode)) {
        err_set(err, errsz, "cannot open '%s': %s (is '%s' a recording directory?)", dir,
                stat(dir, &sb) ? strerror(errno) : "not a directory", dir);
        goto fail;
    }
    if (flags & RECORDING_VIDEO) {
        snprintf(path, sizeof path, "%s/camera.json", dir);
        if (image_intrinsics_read(path, &r->intr, e, sizeof e)) {
            err_set(err, errsz, "%s (is '%s' a recording directory?)", e, dir);
            goto fail;
        }
        if (!recording_size_fits(r->intr.width, r->intr.height, 3)) {
            err_set(err, errsz, "%s: %dx%d is over the %u MiB frame limit", path, r->intr.width,
                    r->intr.height, FRAME_MAX_PAYLOAD >> 20);
            goto fail;
        }
        snprintf(path, sizeof path, "%s/video.txt", dir);
        if (regular_file(path, "the list of video frames", err, errsz))
            goto fail;
        if (!(r->list = fopen(path, "r"))) {
            err_set(err, errsz, "cannot open '%s': %s (is '%s' a recording directory?)", path,
                    strerror(errno), dir);
            goto fail;
        }
        /* The whole list is checked now (syntax, order, paths, every image header), so that a
         * bad recording fails before any output; then it is read again from the top. */
        do {
            if (read_entry(r, err, errsz))
                goto fail;
            if (r->have_next &&
                ((strcmp(r->next.color, "-") &&
                  check_image(r, r->next.color, path, sizeof path, 3, err, errsz)) ||
                 (strcmp(r->next.depth, "-") &&
                  check_image(r, r->next.depth, path, sizeof path, 2, err, errsz))))
                goto fail;
        } while (r->have_next);
        rewind(r->list);
        r->line = 0, r->have_prev = 0;
        if (read_entry(r, err, errsz))
            goto fail;
    }
    if (flags & RECORDING_AUDIO) {
        if (open_audio(r, err, errsz))
            goto fail;
        if (r->atxt) {
            /* all of audio.txt is checked now, as video.txt is, then read from the top */
            do
                if (read_audio_line(r, err, errsz))
                    goto fail;
            while (r->a_have_next);
            rewind(r->atxt);
            r->aline = 0, r->a_lines = 0, r->a_next_start = 0, r->a_next_t = 0;
            if (read_audio_line(r, err, errsz))
                goto fail;
            r->a_t = r->a_next_t;
        }
        long n = audio_file_read(r->audio, r->abuf, 1, e, sizeof e);
        if (n < 0) {
            err_set(err, errsz, "%s/audio.wav: %s", dir, e);
            goto fail;
        }
        r->a_ahead = n;
        r->a_eof = n == 0;
    }
    return r;
fail:
    recording_close(r);
    return NULL;
}

void recording_close(recording_t *r)
{
    if (!r)
        return;
    if (r->list)
        fclose(r->list);
    if (r->atxt)
        fclose(r->atxt);
    audio_file_close(r->audio);
    free(r->abuf), free(r->rgb), free(r->depth);
    free(r);
}

int recording_has_audio(const char *dir)
{
    char path[PATH_MAX + 32];
    struct stat sb;
    snprintf(path, sizeof path, "%s/audio.wav", dir);
    return lstat(path, &sb) == 0 || errno != ENOENT;
}

const image_intrinsics_t *recording_intrinsics(const recording_t *r) { return &r->intr; }

int recording_peek_video(const recording_t *r, int64_t *t_us)
{
    if (!r->have_next)
        return 0;
    *t_us = r->next.t_us;
    return 1;
}

int recording_next_video(recording_t *r, recording_video_t *v, char *err, size_t errsz)
{
    if (!r->have_next)
        return 0;
    char path[PATH_MAX + 32], e[1024];
    int w, h, rc;
    int with_color = strcmp(r->next.color, "-") != 0;
    free(r->rgb), r->rgb = NULL;
    if (with_color) {
        if ((rc = check_image(r, r->next.color, path, sizeof path, 3, err, errsz)))
            return rc;
        if (image_png_read_rgb(path, &w, &h, &r->rgb, e, sizeof e))
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s", e);
        if (w != r->intr.width || h != r->intr.height)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s decodes to %dx%d but camera.json "
                            "says %dx%d", path, w, h, r->intr.width, r->intr.height);
    }
    free(r->depth), r->depth = NULL;
    memset(&v->depth_intr, 0, sizeof v->depth_intr);
    if (strcmp(r->next.depth, "-")) {
        if ((rc = check_image(r, r->next.depth, path, sizeof path, 2, err, errsz)))
            return rc;
        /* a depth-only entry (a depth camera's own frame) keeps that camera's intrinsics in
         * its EXR */
        if (image_exr_read_depth_mm(path, &w, &h, &r->depth, with_color ? NULL : &v->depth_intr,
                                    e, sizeof e))
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s", e);
        if (w != r->intr.width || h != r->intr.height)
            return err_fail(err, errsz, RECORDING_EFORMAT, "%s decodes to %dx%d but camera.json "
                            "says %dx%d", path, w, h, r->intr.width, r->intr.height);
    }
    v->index = r->next.index, v->t_us = r->next.t_us;
    v->width = r->intr.width, v->height = r->intr.height;
    v->rgb = r->rgb, v->depth_mm = r->depth;
    if ((rc = read_entry(r, err, errsz)))
        return rc;
    return 1;
}

long recording_next_audio(recording_t *r, float *out, size_t max, int64_t *t_us, char *err,
                          size_t errsz)
{
    if (!r->audio || r->a_eof || !max)
        return 0;
    /* How many samples this chunk has: up to the next audio.txt line, or the fixed chunk. */
    size_t want = (size_t)r->chunk < max ? (size_t)r->chunk : max;
    if (r->atxt) {
        if (r->a_pos == r->a_next_start) { /* a chunk starts here */
            r->a_t = r->a_next_t;
            int rc = read_audio_line(r, err, errsz);
            if (rc)
                return rc;
            if (!r->a_have_next)
                r->a_next_start = UINT64_MAX;
        }
        uint64_t left = r->a_next_start - r->a_pos;
        want = left < max ? (size_t)left : max;
    }
    char e[1024];
    out[0] = r->abuf[0];
    long n = 1;
    if (want > 1) {
        long m = audio_file_read(r->audio, out + 1, want - 1, e, sizeof e);
        if (m < 0)
            return err_fail(err, errsz, RECORDING_EIO, "%s/audio.wav: %s", r->dir, e);
        n += m;
    }
    long ahead = audio_file_read(r->audio, r->abuf, 1, e, sizeof e);
    if (ahead < 0)
        return err_fail(err, errsz, RECORDING_EIO, "%s/audio.wav: %s", r->dir, e);
    r->a_eof = ahead == 0;
    *t_us = r->a_t;
    r->a_pos += (uint64_t)n;
    if (r->atxt && r->a_pos != r->a_next_start) { /* a chunk split by max: its rest follows */
        r->a_t = recording_add_sat(r->a_t, (int64_t)n * 1000000 / AUDIO_PIPE_RATE);
        /* timed on from the chunk's start, but never past the next chunk's stated time:
         * audio.txt's times (the device's clock) need not agree with its sample counts, and
         * the times returned never go back */
        if (r->a_next_start != UINT64_MAX && r->a_t > r->a_next_t)
            r->a_t = r->a_next_t;
    } else if (!r->atxt)
        r->a_t = (int64_t)(r->a_pos * 125 / 2);
    return n;
}

/* ---- writer ---- */

struct recording_writer {
    char dir[PATH_MAX];
    image_intrinsics_t intr;
    int video, made_color, made_depth, replace, with_audio;
    FILE *list, *atxt;
    SNDFILE *wav;
    long next_index;
    int have_prev, a_have_prev;
    int64_t t_prev, a_t_prev;
    uint64_t a_pos;
    short *abuf;
    size_t abuf_cap;
};

static int make_dir(const char *path, char *err, size_t errsz)
{
    struct stat sb;
    if (!lstat(path, &sb)) {
        if (S_ISLNK(sb.st_mode) || !S_ISDIR(sb.st_mode))
            return err_fail(err, errsz, RECORDING_EPATH, "'%s' exists and is not a directory "
                            "(a symlink is not followed); choose another --record directory",
                            path);
        return RECORDING_OK;
    }
    if (mkdir(path, 0777))
        return err_fail(err, errsz, RECORDING_EIO, "cannot create directory '%s': %s", path,
                        strerror(errno));
    return RECORDING_OK;
}

/* Create dir/name for writing, never through a symlink and never over an existing file. */
static FILE *create_new(const char *dir, const char *name, const char *mode, char *err,
                        size_t errsz)
{
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd < 0) {
        err_set(err, errsz, "cannot create '%s': %s%s", path, strerror(errno),
                errno == EEXIST ? " (a recording is never overwritten: record into a new "
                                  "directory)" : "");
        return NULL;
    }
    FILE *fp = fdopen(fd, mode);
    if (!fp) {
        close(fd);
        err_set(err, errsz, "out of memory");
    }
    return fp;
}

int recording_writer_camera(recording_writer_t *w, const image_intrinsics_t *intr, char *err,
                            size_t errsz)
{
    if (w->video)
        return err_fail(err, errsz, RECORDING_EARG, "the recording's camera is already set");
    const char *dir = w->dir;
    char path[PATH_MAX + 32];
    if (!recording_size_fits(intr->width, intr->height, 3))
        return err_fail(err, errsz, RECORDING_ETOOBIG, "camera size %dx%d is over the %u MiB "
                        "frame limit", intr->width, intr->height, FRAME_MAX_PAYLOAD >> 20);
    w->intr = *intr, w->video = 1;
    if (!(w->list = create_new(dir, "video.txt", "w", err, errsz)))
        return RECORDING_EIO;
    fprintf(w->list, "# index t_us color depth (exposure times on the audio's clock)\n");
    fflush(w->list);
    snprintf(path, sizeof path, "%s/camera.json", dir);
    struct stat sb;
    if (!lstat(path, &sb) && S_ISLNK(sb.st_mode)) {
        return err_fail(err, errsz, RECORDING_EPATH, "'%s' is a symlink; record into a new "
                        "directory", path);
    }
    if (image_intrinsics_write(path, intr, err, errsz))
        return RECORDING_EIO;
    return RECORDING_OK;
}

recording_writer_t *recording_writer_open(const char *dir, const image_intrinsics_t *intr,
                                          unsigned flags, char *err, size_t errsz)
{
    int with_audio = (flags & RECORDING_AUDIO) != 0;
    recording_writer_t *w = calloc(1, sizeof *w);
    if (!w) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    snprintf(w->dir, sizeof w->dir, "%s", dir);
    char path[PATH_MAX + 32];
    if (make_dir(dir, err, errsz))
        goto fail;
    w->replace = (flags & RECORDING_REPLACE) != 0;
    if (w->replace) {
        /* unlink removes a symlink itself, never its target */
        static const char *const ours[] = {"video.txt", "camera.json", "audio.txt"};
        for (size_t i = 0; i < sizeof ours / sizeof *ours; i++) {
            snprintf(path, sizeof path, "%s/%s", dir, ours[i]);
            unlink(path);
        }
        if (with_audio) {
            snprintf(path, sizeof path, "%s/audio.wav", dir);
            unlink(path);
        }
    }
    if (!w->replace) {
        /* refused now, not at the first frame of a stream that is already being written */
        static const char *const ours[] = {"video.txt", "camera.json", "audio.txt", "audio.wav"};
        for (size_t i = 0; i < sizeof ours / sizeof *ours; i++) {
            struct stat sb;
            snprintf(path, sizeof path, "%s/%s", dir, ours[i]);
            if (!lstat(path, &sb)) {
                err_set(err, errsz, "'%s' exists (a recording is never overwritten: record "
                        "into a new directory)", path);
                goto fail;
            }
        }
    }
    w->with_audio = with_audio;
    if (intr && recording_writer_camera(w, intr, err, errsz))
        goto fail;
    return w;
fail:
    recording_writer_close(w, NULL, 0);
    return NULL;
}

int recording_writer_list(recording_writer_t *w, long index, int64_t t_us, int with_depth,
                          char *err, size_t errsz)
{
    if (!w->list)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no video");
    if (t_us < 0 || (w->have_prev && t_us < w->t_prev))
        return err_fail(err, errsz, RECORDING_EORDER, "video frame %ld at %lld us is before the "
                        "previous one (%lld us) or negative", index, (long long)t_us,
                        (long long)w->t_prev);
    w->have_prev = 1, w->t_prev = t_us;
    char color[32] = "-", depth[32] = "-";
    if (with_depth)
        snprintf(depth, sizeof depth, "depth/%06ld.exr", index);
    if (with_depth != RECORDING_DEPTH_ONLY)
        snprintf(color, sizeof color, "color/%06ld.png", index);
    fprintf(w->list, "%ld %lld %s %s\n", index, (long long)t_us, color, depth);
    if (fflush(w->list) || ferror(w->list))
        return err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/video.txt': %s", w->dir,
                        strerror(errno));
    return RECORDING_OK;
}

/* Frame index's depth EXR, keeping intr's focal length and centre. */
static int write_depth_image(recording_writer_t *w, long index, const uint16_t *depth_mm,
                             const image_intrinsics_t *intr, char *err, size_t errsz)
{
    char path[PATH_MAX + 32];
    if (!w->made_depth) {
        snprintf(path, sizeof path, "%s/depth", w->dir);
        if (make_dir(path, err, errsz))
            return RECORDING_EIO;
        w->made_depth = 1;
    }
    snprintf(path, sizeof path, "%s/depth/%06ld.exr", w->dir, index);
    unlink(path);
    if (image_exr_write_depth_mm(path, w->intr.width, w->intr.height, depth_mm, intr, err,
                                 errsz))
        return RECORDING_EIO;
    return RECORDING_OK;
}

int recording_writer_images(recording_writer_t *w, long index, const uint8_t *rgb,
                            const uint16_t *depth_mm, char *err, size_t errsz)
{
    char path[PATH_MAX + 32];
    if (!w->made_color) {
        snprintf(path, sizeof path, "%s/color", w->dir);
        if (make_dir(path, err, errsz))
            return RECORDING_EIO;
        w->made_color = 1;
    }
    snprintf(path, sizeof path, "%s/color/%06ld.png", w->dir, index);
    unlink(path); /* a planted symlink is replaced, never written through */
    if (image_png_write_rgb(path, w->intr.width, w->intr.height, rgb, err, errsz))
        return RECORDING_EIO;
    if (!depth_mm)
        return RECORDING_OK;
    return write_depth_image(w, index, depth_mm, &w->intr, err, errsz);
}

int recording_writer_depth(recording_writer_t *w, int64_t t_us, const uint16_t *depth_mm,
                           const image_intrinsics_t *intr, char *err, size_t errsz)
{
    if (!w->list)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no video");
    if (intr && (intr->width != w->intr.width || intr->height != w->intr.height))
        return err_fail(err, errsz, RECORDING_EFORMAT, "a %dx%d depth frame in a %dx%d "
                        "recording (camera.json): a recording holds one size; record the "
                        "depth camera alone or set both to one size (--size)", intr->width,
                        intr->height, w->intr.width, w->intr.height);
    if (w->have_prev && t_us < w->t_prev)
        return err_fail(err, errsz, RECORDING_EORDER, "depth frame at %lld us is before the "
                        "previous frame (%lld us)", (long long)t_us, (long long)w->t_prev);
    int rc = write_depth_image(w, w->next_index, depth_mm, intr ? intr : &w->intr, err, errsz);
    if (!rc)
        rc = recording_writer_list(w, w->next_index, t_us, RECORDING_DEPTH_ONLY, err, errsz);
    if (!rc)
        w->next_index++;
    return rc;
}

int recording_writer_video(recording_writer_t *w, int64_t t_us, const uint8_t *rgb,
                           const uint16_t *depth_mm, char *err, size_t errsz)
{
    if (!w->list)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no video");
    if (w->have_prev && t_us < w->t_prev)
        return err_fail(err, errsz, RECORDING_EORDER, "video frame at %lld us is before the "
                        "previous one (%lld us)", (long long)t_us, (long long)w->t_prev);
    int rc = recording_writer_images(w, w->next_index, rgb, depth_mm, err, errsz);
    if (!rc)
        rc = recording_writer_list(w, w->next_index, t_us, depth_mm != NULL, err, errsz);
    if (!rc)
        w->next_index++;
    return rc;
}

/* audio.wav and audio.txt, created at the first chunk (a session without sound has none). */
static int start_audio(recording_writer_t *w, char *err, size_t errsz)
{
    const char *dir = w->dir;
    char path[PATH_MAX + 32];
    if (!(w->atxt = create_new(dir, "audio.txt", "w", err, errsz)))
        return RECORDING_EIO;
    fprintf(w->atxt, "# first_sample t_us (each AUDIO chunk as captured)\n");
    fflush(w->atxt);
    snprintf(path, sizeof path, "%s/audio.wav", dir);
    int fd = open(path, O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd < 0)
        return err_fail(err, errsz, RECORDING_EIO, "cannot create '%s': %s", path,
                        strerror(errno));
    SF_INFO info = {0};
    info.samplerate = AUDIO_PIPE_RATE, info.channels = 1;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    w->wav = sf_open_fd(fd, SFM_WRITE, &info, SF_TRUE);
    if (!w->wav) {
        close(fd);
        return err_fail(err, errsz, RECORDING_EIO, "cannot write '%s': %s", path,
                        sf_strerror(NULL));
    }
    sf_command(w->wav, SFC_SET_UPDATE_HEADER_AUTO, NULL, SF_TRUE);
    return RECORDING_OK;
}

int recording_writer_audio(recording_writer_t *w, int64_t t_us, const float *x, size_t n,
                           char *err, size_t errsz)
{
    if (!w->with_audio)
        return err_fail(err, errsz, RECORDING_EARG, "the recording has no audio");
    if (!n)
        return RECORDING_OK;
    if (!w->wav) {
        int rc = start_audio(w, err, errsz);
        if (rc)
            return rc;
    }
    if (t_us < 0 || (w->a_have_prev && t_us < w->a_t_prev))
        return err_fail(err, errsz, RECORDING_EORDER, "audio chunk at %lld us is before the "
                        "previous one (%lld us) or negative", (long long)t_us,
                        (long long)w->a_t_prev);
    if (n > w->abuf_cap) {
        short *b = realloc(w->abuf, n * sizeof *b);
        if (!b)
            return err_fail(err, errsz, RECORDING_ENOMEM, "out of memory");
        w->abuf = b, w->abuf_cap = n;
    }
    /* s / 32768 back to s exactly: what libsndfile's reader divides by. */
    for (size_t i = 0; i < n; i++) {
        float v = isfinite(x[i]) ? x[i] * 32768.0f : 0.0f;
        w->abuf[i] = (short)(v >= 32767.0f ? 32767 : v <= -32768.0f ? -32768 : lrintf(v));
    }
    if (sf_write_short(w->wav, w->abuf, (sf_count_t)n) != (sf_count_t)n)
        return err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/audio.wav': %s", w->dir,
                        sf_strerror(w->wav));
    fprintf(w->atxt, "%llu %lld\n", (unsigned long long)w->a_pos, (long long)t_us);
    if (fflush(w->atxt) || ferror(w->atxt))
        return err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/audio.txt': %s", w->dir,
                        strerror(errno));
    w->a_pos += n;
    w->a_have_prev = 1, w->a_t_prev = t_us;
    return RECORDING_OK;
}

int recording_writer_close(recording_writer_t *w, char *err, size_t errsz)
{
    if (!w)
        return RECORDING_OK;
    int rc = RECORDING_OK;
    if (w->list && fclose(w->list) && !rc)
        rc = err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/video.txt': %s", w->dir,
                      strerror(errno));
    if (w->atxt && fclose(w->atxt) && !rc)
        rc = err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/audio.txt': %s", w->dir,
                      strerror(errno));
    if (w->wav && sf_close(w->wav) && !rc)
        rc = err_fail(err, errsz, RECORDING_EIO, "cannot write '%s/audio.wav'", w->dir);
    free(w->abuf);
    free(w);
    return rc;
}
