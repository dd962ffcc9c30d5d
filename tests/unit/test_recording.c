/* lib/recording: write a recording and read it back exactly (images, depth, audio chunks and
 * their times from audio.txt), header-only sizes, the path rules, saturating time arithmetic,
 * an EXR whose size disagrees with camera.json, and the writer's refusals. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "recording/recording.h"

static char tmp[256];

static void make_tmp(void)
{
    snprintf(tmp, sizeof tmp, "/tmp/test_recording.XXXXXX");
    if (!mkdtemp(tmp))
        tmp[0] = 0;
}

static void test_roundtrip_exact(void)
{
    char dir[300], err[1024];
    snprintf(dir, sizeof dir, "%s/rt", tmp);
    image_intrinsics_t in = {8, 6, 7.5f, 7.25f, 4.0f, 3.0f};
    recording_writer_t *w = recording_writer_open(dir, &in, RECORDING_AUDIO, err, sizeof err);
    CHECK(w);
    uint8_t rgb[8 * 6 * 3];
    uint16_t mm[8 * 6];
    for (int k = 0; k < 2; k++) {
        for (int i = 0; i < 8 * 6 * 3; i++)
            rgb[i] = (uint8_t)(i * 7 + k);
        for (int i = 0; i < 8 * 6; i++)
            mm[i] = (uint16_t)(i % 5 ? 500 + 13 * i + k : 0);
        CHECK(recording_writer_video(w, 1000 + 33333 * k, rgb, k ? NULL : mm, err, sizeof err) == 0);
    }
    /* audio chunks of 100 and 300 samples at times that are not sample / 16 kHz */
    float a[300];
    for (int i = 0; i < 300; i++)
        a[i] = (float)((i * 37 % 200) - 100) / 32768.0f;
    CHECK(recording_writer_audio(w, 17, a, 100, err, sizeof err) == 0);
    CHECK(recording_writer_audio(w, 6290, a, 300, err, sizeof err) == 0);
    CHECK(recording_writer_audio(w, 6000, a, 10, err, sizeof err) == RECORDING_EORDER);
    CHECK(recording_writer_video(w, 5, rgb, mm, err, sizeof err) == RECORDING_EORDER);
    CHECK(recording_writer_close(w, err, sizeof err) == 0);

    recording_t *r = recording_open(dir, RECORDING_VIDEO | RECORDING_AUDIO, 160, err, sizeof err);
    CHECK(r);
    CHECK(recording_intrinsics(r)->fy == 7.25f);
    recording_video_t v;
    CHECK(recording_next_video(r, &v, err, sizeof err) == 1);
    CHECK(v.t_us == 1000 && v.index == 0 && v.depth_mm);
    for (int i = 0; i < 8 * 6; i++)
        CHECK(v.depth_mm[i] == (uint16_t)(i % 5 ? 500 + 13 * i : 0));
    CHECK(v.rgb[100] == (uint8_t)(100 * 7));
    CHECK(recording_next_video(r, &v, err, sizeof err) == 1);
    CHECK(v.t_us == 34333 && !v.depth_mm && v.rgb[5] == (uint8_t)(5 * 7 + 1));
    CHECK(recording_next_video(r, &v, err, sizeof err) == 0);
    /* chunks as written; a chunk longer than the caller's max is split, its rest timed on */
    float b[300];
    int64_t t;
    CHECK(recording_next_audio(r, b, 300, &t, err, sizeof err) == 100);
    CHECK(t == 17);
    for (int i = 0; i < 100; i++)
        CHECK(b[i] == a[i]);
    CHECK(recording_next_audio(r, b, 200, &t, err, sizeof err) == 200);
    CHECK(t == 6290);
    CHECK(recording_next_audio(r, b, 200, &t, err, sizeof err) == 100);
    CHECK(t == 6290 + 12500);
    CHECK(b[99] == a[299]);
    CHECK(recording_next_audio(r, b, 200, &t, err, sizeof err) == 0);
    recording_close(r);
    /* a chunk whose samples outlast the next chunk's time (a device clock that disagrees
     * with the sample count; fuzz_recording): its split rest is timed no later than the next
     * chunk, so the times never go back */
    char dir2[300];
    snprintf(dir2, sizeof dir2, "%s/rt-overlap", tmp);
    w = recording_writer_open(dir2, &in, RECORDING_AUDIO, err, sizeof err);
    CHECK(w);
    CHECK(recording_writer_audio(w, 5000, a, 300, err, sizeof err) == 0); /* 18.75 ms of sound */
    CHECK(recording_writer_audio(w, 10000, a, 100, err, sizeof err) == 0); /* 5 ms later */
    CHECK(recording_writer_close(w, err, sizeof err) == 0);
    r = recording_open(dir2, RECORDING_AUDIO, 160, err, sizeof err);
    CHECK(r);
    int64_t last = -1;
    long got = 0, nr;
    while ((nr = recording_next_audio(r, b, 120, &t, err, sizeof err)) > 0) {
        CHECK(t >= last);
        last = t;
        got += nr;
    }
    CHECK(nr == 0 && got == 400 && last == 10000);
    recording_close(r);
    /* a second writer into the same directory is refused: nothing is overwritten */
    CHECK(!recording_writer_open(dir, &in, 0, err, sizeof err));
    CHECK(strstr(err, "never overwritten"));
}

static void test_image_size_from_headers(void)
{
    char path[300], err[512];
    int w, h, f;
    uint8_t rgb[5 * 3 * 3] = {0};
    uint16_t mm[4 * 9] = {0};
    snprintf(path, sizeof path, "%s/a.png", tmp);
    CHECK(image_png_write_rgb(path, 5, 3, rgb, err, sizeof err) == 0);
    CHECK(recording_image_size(path, &w, &h, &f, err, sizeof err) == 0);
    CHECK(w == 5 && h == 3 && f == RECORDING_PNG);
    snprintf(path, sizeof path, "%s/a.exr", tmp);
    CHECK(image_exr_write_depth_mm(path, 4, 9, mm, NULL, err, sizeof err) == 0);
    CHECK(recording_image_size(path, &w, &h, &f, err, sizeof err) == 0);
    CHECK(w == 4 && h == 9 && f == RECORDING_EXR);
    snprintf(path, sizeof path, "%s/a.txt", tmp);
    FILE *fp = fopen(path, "w");
    CHECK(fp);
    fputs("hello", fp);
    fclose(fp);
    CHECK(recording_image_size(path, &w, &h, NULL, err, sizeof err) == RECORDING_EFORMAT);
    CHECK(recording_size_fits(4729, 4729, 3));
    CHECK(!recording_size_fits(4730, 4730, 3));
    CHECK(!recording_size_fits(0, 10, 3));
    CHECK(recording_add_sat(INT64_MAX, 1) == INT64_MAX);
    CHECK(recording_add_sat(INT64_MIN, -1) == INT64_MIN);
    CHECK(recording_add_sat(5, -7) == -2);
}

static void test_paths_stay_inside(void)
{
    char dir[300], out[600], err[600], path[600];
    snprintf(dir, sizeof dir, "%s/p", tmp);
    mkdir(dir, 0777);
    snprintf(path, sizeof path, "%s/in.png", dir);
    FILE *fp = fopen(path, "w");
    CHECK(fp);
    fclose(fp);
    snprintf(path, sizeof path, "%s/out.png", tmp);
    fp = fopen(path, "w");
    CHECK(fp);
    fclose(fp);
    CHECK(recording_path(dir, "in.png", out, sizeof out, err, sizeof err) == 0);
    CHECK(recording_path(dir, "./in.png", out, sizeof out, err, sizeof err) == 0);
    CHECK(recording_path(dir, "../out.png", out, sizeof out, err, sizeof err) == RECORDING_EPATH);
    CHECK(recording_path(dir, "a/../../out.png", out, sizeof out, err, sizeof err) == RECORDING_EPATH);
    CHECK(recording_path(dir, path, out, sizeof out, err, sizeof err) == RECORDING_EPATH);
    char link[600];
    snprintf(link, sizeof link, "%s/l.png", dir);
    CHECK(symlink(path, link) == 0);
    CHECK(recording_path(dir, "l.png", out, sizeof out, err, sizeof err) == RECORDING_EPATH);
    CHECK(strstr(err, "outside the recording directory"));
    snprintf(link, sizeof link, "%s/m.png", dir);
    CHECK(symlink("in.png", link) == 0);
    CHECK(recording_path(dir, "m.png", out, sizeof out, err, sizeof err) == 0);
    CHECK(recording_path(dir, "missing.png", out, sizeof out, err, sizeof err) == RECORDING_EIO);
}

static void test_exr_size_against_camera(void)
{
    char dir[300], path[600], err[1024];
    snprintf(dir, sizeof dir, "%s/e", tmp);
    image_intrinsics_t in = {4, 4, 1, 1, 2, 2};
    recording_writer_t *w = recording_writer_open(dir, &in, 0, err, sizeof err);
    CHECK(w);
    uint8_t rgb[4 * 4 * 3] = {0};
    uint16_t mm[8 * 4] = {0};
    CHECK(recording_writer_video(w, 0, rgb, mm, err, sizeof err) == 0);
    CHECK(recording_writer_close(w, err, sizeof err) == 0);
    /* the depth replaced by an 8x4 EXR: refused by its header, before decoding */
    snprintf(path, sizeof path, "%s/depth/000000.exr", dir);
    unlink(path);
    CHECK(image_exr_write_depth_mm(path, 8, 4, mm, NULL, err, sizeof err) == 0);
    CHECK(!recording_open(dir, RECORDING_VIDEO, 160, err, sizeof err));
    CHECK(strstr(err, "is 8x4 but camera.json says 4x4"));
}

static void test_replace_never_writes_through_symlinks(void)
{
    char dir[300], path[600], target[600], err[1024];
    snprintf(dir, sizeof dir, "%s/s", tmp);
    mkdir(dir, 0777);
    snprintf(target, sizeof target, "%s/precious.txt", tmp);
    FILE *fp = fopen(target, "w");
    CHECK(fp);
    fputs("keep", fp);
    fclose(fp);
    snprintf(path, sizeof path, "%s/video.txt", dir);
    CHECK(symlink(target, path) == 0);
    /* without REPLACE the planted link is refused; with it the link goes, the target stays */
    image_intrinsics_t in = {2, 2, 1, 1, 1, 1};
    CHECK(!recording_writer_open(dir, &in, 0, err, sizeof err));
    recording_writer_t *w = recording_writer_open(dir, &in, RECORDING_REPLACE, err, sizeof err);
    CHECK(w);
    CHECK(recording_writer_close(w, err, sizeof err) == 0);
    char buf[16] = {0};
    fp = fopen(target, "r");
    CHECK(fp);
    CHECK(fgets(buf, sizeof buf, fp));
    fclose(fp);
    CHECK(!strcmp(buf, "keep"));
    struct stat sb;
    CHECK(lstat(path, &sb) == 0 && S_ISREG(sb.st_mode));
}

int main(void)
{
    make_tmp();
    RUN(test_roundtrip_exact);
    RUN(test_image_size_from_headers);
    RUN(test_paths_stay_inside);
    RUN(test_exr_size_against_camera);
    RUN(test_replace_never_writes_through_symlinks);
    if (tmp[0]) {
        char cmd[300];
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp);
        if (system(cmd)) {
        }
    }
    CHECK_EXIT();
}
