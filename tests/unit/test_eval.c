/* lib/eval: Pearson edge cases, yaw of known rotations, recording.txt occlusion parsing,
 * accumulated Avd/Cor on hand-made trajectories, and the plot's pixels. */
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "eval/eval.h"

static void test_pearson(void)
{
    /* y = 2x + 1 over x = 0..4: r = 1; y = -x: r = -1 */
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, sy2 = 0, syy2 = 0, sxy2 = 0;
    for (int i = 0; i < 5; i++) {
        double x = i, y = 2 * i + 1, y2 = -i;
        sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
        sy2 += y2, syy2 += y2 * y2, sxy2 += x * y2;
    }
    CHECK_NEAR(eval_pearson(5, sx, sy, sxx, syy, sxy, 1e-3), 1, 1e-12);
    CHECK_NEAR(eval_pearson(5, sx, sy2, sxx, syy2, sxy2, 1e-3), -1, 1e-12);
    /* constant estimate: 0; constant truth: undefined */
    CHECK(eval_pearson(5, 5 * 3.0, sy, 5 * 9.0, syy, 3.0 * sy, 1e-3) == 0);
    CHECK(isnan(eval_pearson(5, sx, 5 * 2.0, sxx, 5 * 4.0, 2.0 * sx, 1e-3)));
    CHECK(isnan(eval_pearson(1, 1, 1, 1, 1, 1, 1e-3)));
}

static void test_yaw(void)
{
    float id[4] = {1, 0, 0, 0};
    CHECK_NEAR(eval_yaw_deg(id), 0, 1e-9);
    /* 30 degrees about +y: q = (cos 15, 0, sin 15, 0); the face's +z turns towards +x */
    float q[4] = {(float)cos(M_PI / 12), 0, (float)sin(M_PI / 12), 0};
    CHECK_NEAR(eval_yaw_deg(q), 30, 1e-4);
    /* a pure pitch (about +x) has no yaw */
    float p[4] = {(float)cos(0.3), (float)sin(0.3), 0, 0};
    CHECK_NEAR(eval_yaw_deg(p), 0, 1e-6);
}

static void test_occlusions(void)
{
    char path[] = "/tmp/avface-eval-XXXXXX";
    int fd = mkstemp(path);
    CHECK(fd >= 0);
    const char *txt = "# avsynth\nseed 4\nocclude 1.000 2.000 hand\nocclusion_note x\n"
                      "occlude 3.5 3.75 box\n";
    CHECK(write(fd, txt, strlen(txt)) == (ssize_t)strlen(txt));
    close(fd);
    int64_t *t0, *t1;
    size_t n;
    char err[256];
    CHECK(eval_read_occlusions(path, &t0, &t1, &n, err, sizeof err) == EVAL_OK);
    CHECK(n == 2 && t0[0] == 1000000 && t1[0] == 2000000 && t0[1] == 3500000 && t1[1] == 3750000);
    free(t0), free(t1);
    FILE *fp = fopen(path, "w");
    fputs("occlude 2 1\n", fp);
    fclose(fp);
    CHECK(eval_read_occlusions(path, &t0, &t1, &n, err, sizeof err) == EVAL_EFORMAT);
    CHECK(strstr(err, "line 1") && n == 0 && !t0);
    unlink(path);
    CHECK(eval_read_occlusions(path, &t0, &t1, &n, err, sizeof err) == EVAL_EIO);
}

/* recording.txt lines longer than the reader's buffer (a long prompts path) are one line each:
 * the tail of one is never read as an occlude line; an occlude line that long, or with a NUL
 * byte, is malformed (a one-line message). From a stream (eval_read_occlusions_fp). */
static void test_occlusions_long_lines(void)
{
    static char txt[2048];
    int k = snprintf(txt, sizeof txt, "prompts /");
    while (k < 511) /* where fgets into line[512] cut it */
        txt[k++] = 'p';
    k += snprintf(txt + k, sizeof txt - (size_t)k, "occlude 9 10 hand\nocclude 1 2 box\n");
    int64_t *t0, *t1;
    size_t n;
    char err[1024];
    FILE *fp = fmemopen(txt, (size_t)k, "r");
    CHECK(fp);
    int rc = eval_read_occlusions_fp(fp, "REC", &t0, &t1, &n, err, sizeof err);
    fclose(fp);
    CHECK(rc == EVAL_OK && n == 1 && t0[0] == 1000000 && t1[0] == 2000000);
    free(t0), free(t1);
    k = snprintf(txt, sizeof txt, "occlude 1 2 ");
    while (k < 600)
        txt[k++] = ' ';
    txt[k++] = '\n';
    fp = fmemopen(txt, (size_t)k, "r");
    CHECK(fp);
    rc = eval_read_occlusions_fp(fp, "REC", &t0, &t1, &n, err, sizeof err);
    fclose(fp);
    CHECK(rc == EVAL_EFORMAT && strstr(err, "'REC' line 1") && n == 0 && !t0);
    static const char nul[] = "seed 1\nocclude 1 2\0 x\r\n";
    fp = fmemopen((void *)nul, sizeof nul - 1, "r");
    CHECK(fp);
    rc = eval_read_occlusions_fp(fp, "REC", &t0, &t1, &n, err, sizeof err);
    fclose(fp);
    CHECK(rc == EVAL_EFORMAT && strstr(err, "'REC' line 2") && !strchr(err, '\n'));
}

static void test_accumulate(void)
{
    /* Two vertices; the estimate is the truth shifted by (0.3, 0.4, 0) (distance 0.5); of the 6
     * true trajectories only vertex 0's x and vertex 1's z move, so Cor averages those 2. */
    eval_acc_t *a = eval_acc_new(2);
    CHECK(a);
    for (int i = 0; i < 10; i++) {
        float tr[6] = {0.1f * (float)i, 0, 0, 1, 1, 0.05f * (float)(i % 3)};
        float es[6];
        for (int k = 0; k < 6; k += 3)
            es[k] = tr[k] + 0.3f, es[k + 1] = tr[k + 1] + 0.4f, es[k + 2] = tr[k + 2];
        eval_acc_add(a, es, tr, 1.0 + i, 2.0 * i);
    }
    eval_result_t r;
    eval_acc_result(a, &r);
    CHECK(r.frames == 10);
    CHECK_NEAR(r.avd_cm, 0.5, 1e-6);
    CHECK(r.cor_used == 2 && r.cor_skipped == 4); /* x of vertex 0, z of vertex 1 move */
    CHECK_NEAR(r.cor, 1, 1e-6);
    CHECK_NEAR(r.open_cor, 1, 1e-9);
    CHECK_NEAR(r.open_mae_cm, 3.7, 1e-9); /* mean of |1 + i - 2i| = |1 - i| over i = 0..9 */
    eval_acc_free(a);
}

static void test_plot(void)
{
    enum { W = 50, H = 20 };
    uint8_t rgb[W * H * 3];
    eval_span_t sp = {100, 200, {255, 0, 0}};
    CHECK(eval_plot_frame(rgb, W, H, 0, 490, 1.0, 0, &sp, 1) == EVAL_OK);
    /* x = t / 490 * 49: t 100..200 -> x 10..20 shaded, x 5 white */
    CHECK(rgb[3 * (5 * W + 15)] == 255 && rgb[3 * (5 * W + 15) + 1] == 0);
    CHECK(rgb[3 * (5 * W + 5)] == 255 && rgb[3 * (5 * W + 5) + 1] == 255);
    int64_t t[2] = {0, 490};
    double v[2] = {0.5, 0.5};
    uint8_t blue[3] = {0, 0, 255};
    CHECK(eval_plot_curve(rgb, W, H, 0, 490, 1.0, t, v, 2, blue) == EVAL_OK);
    /* v 0.5 of 1 -> y = 0.5 * 19 = 9.5 -> row 10 (rounded) */
    int y = (int)lround(0.5 * (H - 1));
    CHECK(rgb[3 * (y * W + 30) + 2] == 255 && rgb[3 * (y * W + 30)] == 0);
    CHECK(eval_plot_frame(rgb, W, H, 5, 5, 1.0, 0, NULL, 0) == EVAL_EARG);
}

int main(void)
{
    RUN(test_pearson);
    RUN(test_yaw);
    RUN(test_occlusions);
    RUN(test_occlusions_long_lines);
    RUN(test_accumulate);
    RUN(test_plot);
    CHECK_EXIT();
}
