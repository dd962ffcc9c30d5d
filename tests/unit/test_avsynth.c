/* avsynth end to end on a short take: determinism for a seed, markers on the rendered surface,
 * the ground truth's shape (FACE at 100 Hz, LABEL phones, END), and that kinect-grab replays
 * the recording. Runs bin/avsynth (BIN in the environment; tests/run sets it). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "c3d/c3d.h"
#include "check.h"
#include "frame_schema.h"
#include "image/image.h"

static char dir_a[64], dir_b[64], dir_c[64];
static const char *bin;

static int run(const char *dir, const char *extra)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd,
             "%s/avsynth -q --out %s --count 1 --render --size 320x240 --depth-noise 0 "
             "--depth-holes 0 --marker-noise 0 %s",
             bin, dir, extra);
    return system(cmd);
}

static int same_file(const char *a, const char *b)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "cmp -s %s %s", a, b);
    return system(cmd) == 0;
}

static void test_deterministic_for_a_seed(void)
{
    CHECK(run(dir_a, "--seed 7") == 0);
    CHECK(run(dir_b, "--seed 7") == 0);
    CHECK(run(dir_c, "--seed 8") == 0);
    const char *files[] = {"truth.frames", "markers.c3d", "audio.wav", "neutral.obj",
                           "color/000010.png", "depth/000010.exr"};
    char pa[256], pb[256], pc[256];
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        snprintf(pa, sizeof pa, "%s/%s", dir_a, files[i]);
        snprintf(pb, sizeof pb, "%s/%s", dir_b, files[i]);
        CHECK(same_file(pa, pb));
    }
    snprintf(pa, sizeof pa, "%s/truth.frames", dir_a);
    snprintf(pc, sizeof pc, "%s/truth.frames", dir_c);
    CHECK(!same_file(pa, pc)); /* another seed, another performance */
}

static void test_truth_stream(void)
{
    char path[256], err[256];
    snprintf(path, sizeof path, "%s/truth.frames", dir_a);
    FILE *f = fopen(path, "r");
    CHECK(f);
    frame_reader_t *r = frame_reader_open(fileno(f), path);
    frame_t fr;
    frame_init(&fr);
    long faces = 0, labels = 0, ends = 0;
    int64_t last_face = -10000;
    double max_jaw = 0;
    while (frame_read(r, &fr) == FRAME_OK) {
        if (fr.type == FRAME_FACE) {
            frame_face_t fc;
            CHECK(frame_face_decode(&fr, &fc, err, sizeof err) == 0);
            CHECK(fr.t_us == last_face + 10000); /* 100 Hz, no gaps */
            last_face = fr.t_us;
            float qn = 0;
            for (int i = 0; i < 4; i++)
                qn += fc.rotation[i] * fc.rotation[i];
            CHECK_NEAR(qn, 1.0, 1e-4);
            CHECK(fc.translation[2] < -50 && fc.translation[2] > -90); /* ~70 cm in front */
            CHECK(fc.n_exp == 53);
            for (uint32_t i = 0; i < fc.n_exp; i++)
                CHECK(fc.w_exp[i] >= 0 && fc.w_exp[i] <= 1);
            if (fc.w_exp[0] > max_jaw)
                max_jaw = fc.w_exp[0];
            frame_face_release(&fc);
            faces++;
        } else if (fr.type == FRAME_LABEL) {
            labels++;
        } else if (fr.type == FRAME_END) {
            ends++;
        }
    }
    CHECK(faces > 200 && labels > 10 && ends == 1);
    frame_free(&fr);
    frame_reader_close(r);
    fclose(f);
}


static void test_markers_on_rendered_surface(void)
{
    char path[256], err[256];
    c3d_t c;
    c3d_init(&c);
    snprintf(path, sizeof path, "%s/markers.c3d", dir_a);
    CHECK(c3d_read(path, &c, err, sizeof err) == 0);
    CHECK(c.n_points >= 95 && c.n_points <= 110 && fabsf(c.rate - 100) < 1e-3f);
    image_intrinsics_t in;
    snprintf(path, sizeof path, "%s/camera.json", dir_a);
    CHECK(image_intrinsics_read(path, &in, err, sizeof err) == 0);
    /* Video frame 3k is at 100 ms * k, exactly marker frame 10k. */
    long near = 0, total = 0;
    for (int k = 0; k < 8; k++) {
        int vf = 3 * k, mf = 10 * k;
        int w, h;
        uint16_t *mm;
        snprintf(path, sizeof path, "%s/depth/%06d.exr", dir_a, vf);
        CHECK(image_exr_read_depth_mm(path, &w, &h, &mm, NULL, err, sizeof err) == 0);
        for (uint32_t i = 0; i < c.n_points; i++) {
            const float *p = c3d_point(&c, (uint32_t)mf, i); /* mm, camera coordinates */
            double z = -p[2];
            int u = (int)floor(in.cx + in.fx * p[0] / z), v = (int)floor(in.cy - in.fy * p[1] / z);
            if (u < 0 || v < 0 || u >= w || v >= h)
                continue;
            total++;
            /* Visible markers read the depth of their own surface; a few on the far cheek may
             * be hidden by the face itself. */
            /* A pixel here is ~2.3 mm wide: allow the 3x3 neighbourhood. */
            double best = 1e9;
            for (int dv = -1; dv <= 1; dv++)
                for (int du = -1; du <= 1; du++) {
                    int uu = u + du, vv = v + dv;
                    if (uu >= 0 && vv >= 0 && uu < w && vv < h && mm[vv * w + uu] &&
                        fabs(mm[vv * w + uu] - z) < fabs(best - z))
                        best = mm[vv * w + uu];
                }
            if (fabs(best - z) < 4.0)
                near++;
            else if (getenv("AVSYNTH_TEST_VERBOSE"))
                printf("  marker %u frame %d: nearest depth %.0f mm, marker %.1f mm\n", i, mf, best, z);
        }
        free(mm);
    }
    CHECK(total > 600);
    printf("  %ld of %ld markers within 4 mm of the rendered depth\n", near, total);
    CHECK(near > 0.9 * total);
    c3d_free(&c);
}

static void test_replay(void)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s/kinect-grab --replay %s | %s/framecat --count > %s/count", bin,
             dir_a, bin, dir_a);
    CHECK(system(cmd) == 0);
    snprintf(cmd, sizeof cmd, "grep -q '^COLOR [0-9]' %s/count && grep -q '^DEPTH [0-9]' %s/count && grep -q '^AUDIO [0-9]' %s/count", dir_a, dir_a, dir_a);
    CHECK(system(cmd) == 0);
}

int main(void)
{
    bin = getenv("BIN");
    if (!bin)
        bin = "bin";
    char tmpl[] = "/tmp/avsynth-test-XXXXXX";
    char *base = mkdtemp(tmpl);
    if (!base)
        return 1;
    snprintf(dir_a, sizeof dir_a, "%s/a", base);
    snprintf(dir_b, sizeof dir_b, "%s/b", base);
    snprintf(dir_c, sizeof dir_c, "%s/c", base);
    RUN(test_deterministic_for_a_seed);
    RUN(test_truth_stream);
    RUN(test_markers_on_rendered_surface);
    RUN(test_replay);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", base);
    if (system(cmd))
        return 1;
    CHECK_EXIT();
}
