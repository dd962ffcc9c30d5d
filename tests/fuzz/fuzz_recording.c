/* libFuzzer target: the recording directory as a whole through lib/recording (issue 12):
 * camera.json, video.txt, audio.txt and the images and sound they name, as kinect-grab
 * --replay reads them. The input is cut at each "\n|~|\n" into the files of a directory, in
 * this order: camera.json, video.txt, color/000000.png, depth/000000.exr, audio.wav,
 * audio.txt, color/000001.png (a file whose part is missing is absent). Beside them, always:
 * color/out.png, a symlink to a PNG outside the directory, and color/dir.png, a directory.
 * Whatever is accepted must keep its promises: video entries in non-decreasing time, the
 * camera.json size within the frame limit, readable pixels; audio finite, chunk times
 * non-decreasing; every refusal one line. Bounded work: 8 video entries, 1 s of audio. */
// fuzz-link: lib/recording/recording.c lib/image/intrinsics.c lib/image/png_read.c lib/image/jpeg_read.c lib/image/exr_depth.c lib/audio/audio_file.c -lpng -ljpeg -lOpenEXRCore-3_1 -lImath-3_1 -lsndfile -lsoxr
// fuzz-max-len: 65536
/* 64 KiB (was 128 KiB, with no reason given): the harness's audio bound, 1 s at 16 kHz, is
 * 32 044 bytes of 16-bit mono WAV (and several of the audio reader's 4096-frame blocks); the
 * rest, camera.json, a video.txt of more than the 8 entries read, two PNGs and an EXR of a
 * few pixels each, takes a few KiB. What lib/recording adds to the image and sound parsers
 * (which have targets of their own) is the text files and the checks between the parts;
 * bigger inputs only add pixels and samples to decode. */
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fuzz_support.h"
#include "recording/recording.h"

/* The writer's PNG encoder lives in lib/image's OpenCV half (C++); the reader never calls it. */
int image_png_write_rgb(const char *path, int width, int height, const uint8_t *rgb, char *err,
                        size_t errsz)
{
    (void)path, (void)width, (void)height, (void)rgb, (void)err, (void)errsz;
    abort();
}

static const char *const parts[] = {"camera.json", "video.txt",         "color/000000.png",
                                    "depth/000000.exr", "audio.wav",    "audio.txt",
                                    "color/000001.png"};
enum { N_PARTS = sizeof parts / sizeof *parts };
static char dir[PATH_MAX];

/* One directory for the whole run (on /dev/shm when there is one): the files are rewritten
 * for every input. */
static void setup(void)
{
    char base[] = "/dev/shm/fuzz-rec-XXXXXX", base2[] = "/tmp/fuzz-rec-XXXXXX";
    char *b = mkdtemp(base);
    if (!b)
        b = mkdtemp(base2);
    if (!b)
        abort();
    char p[PATH_MAX + 64];
    snprintf(dir, sizeof dir, "%s/rec", b);
    snprintf(p, sizeof p, "%s/outside.png", b);
    FILE *f = fopen(p, "wb");
    if (!f)
        abort();
    fclose(f);
    if (mkdir(dir, 0700))
        abort();
    snprintf(p, sizeof p, "%s/color", dir);
    if (mkdir(p, 0700))
        abort();
    snprintf(p, sizeof p, "%s/depth", dir);
    if (mkdir(p, 0700))
        abort();
    snprintf(p, sizeof p, "%s/color/dir.png", dir);
    if (mkdir(p, 0700))
        abort();
    snprintf(p, sizeof p, "%s/color/out.png", dir);
    if (symlink("../../outside.png", p))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!dir[0])
        setup();
    char p[PATH_MAX + 64];
    const uint8_t *at = data, *part;
    size_t len;
    for (int k = 0; k < N_PARTS; k++) {
        snprintf(p, sizeof p, "%s/%s", dir, parts[k]);
        unlink(p);
        if (!fuzz_next_part(&at, data + size, &part, &len))
            continue;
        FILE *f = fopen(p, "wb");
        if (!f || (len && fwrite(part, 1, len, f) != len))
            abort();
        fclose(f);
    }

    char err[2048];
    err[0] = 0;
    recording_t *r = recording_open(dir, RECORDING_VIDEO | RECORDING_AUDIO, 160, err, sizeof err);
    if (!r) {
        if (!err[0] || strchr(err, '\n'))
            abort(); /* a refusal says why, in one line */
        return 0;
    }
    const image_intrinsics_t *in = recording_intrinsics(r);
    if (!recording_size_fits(in->width, in->height, 3) || !isfinite(in->fx) ||
        !isfinite(in->fy) || !isfinite(in->cx) || !isfinite(in->cy))
        abort();
    recording_video_t v;
    int64_t last = INT64_MIN, peek;
    int rc = 0;
    for (int k = 0; k < 8; k++) {
        int has = recording_peek_video(r, &peek);
        if ((rc = recording_next_video(r, &v, err, sizeof err)) != 1)
            break;
        if (!has || peek != v.t_us || v.t_us < last || v.t_us < 0 || v.width != in->width ||
            v.height != in->height || !v.rgb)
            abort();
        last = v.t_us;
        unsigned sum = 0;
        for (size_t i = 0; i < (size_t)v.width * v.height * 3; i += 61)
            sum += v.rgb[i];
        for (size_t i = 0; v.depth_mm && i < (size_t)v.width * v.height; i += 61)
            sum += v.depth_mm[i];
        (void)sum;
    }
    if (rc < 0 && (!err[0] || strchr(err, '\n')))
        abort();
    float buf[400];
    long n, total = 0;
    int64_t t, t_last = INT64_MIN;
    while (total < 16000 && (n = recording_next_audio(r, buf, 400, &t, err, sizeof err)) > 0) {
        if (t < t_last)
            abort();
        t_last = t;
        for (long i = 0; i < n; i++)
            if (!isfinite(buf[i]))
                abort();
        total += n;
    }
    recording_close(r);
    return 0;
}
