/* lib/fit's depth reads, against references written here:
 *  - fit_depth_at is the median of the non-zero readings of the (2 radius + 1)^2 window
 *    (radius capped at 4), the mean of the two middle ones for an even count, 0 outside the
 *    image or with no reading: checked against a full sort on random 40x30 images with holes
 *    (a third of the pixels 0, runs of equal values), at random positions including the edges
 *    and outside, radii 0 to 5;
 *  - the tracker caches the radius-1 medians of a frame's depth (geometry.c ft_depth_at1):
 *    a new frame with other readings in the same buffer must not see the last frame's. A
 *    tracker whose first frame has a depth image with no reading and whose second has a plane
 *    through the face in the same buffer must give the second frame the same pose and
 *    weights as one whose first frame has no depth at all (nothing of a depth without readings
 *    reaches the pose or weights): a stale cache would keep "no reading" where the first
 *    frame looked. The plane's depth does reach the fit (the second frame differs from one
 *    with the plane 0.5 cm farther). Landmarks are the face model's 68 landmark vertices
 *    projected (mean identity, given to the tracker). Needs data/face.model (skips without). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "fit/fit.h"
#include "model/model.h"
#include "util/rng.h"

enum { W = 40, H = 30, NLM = 68 };

static int cmp_u16(const void *a, const void *b)
{
    return (int)*(const uint16_t *)a - (int)*(const uint16_t *)b;
}

/* The reference: the window's readings sorted, the middle one (or two). */
static int ref_median(const uint16_t *mm, int i0, int j0, int r, float *cm)
{
    uint16_t v[81];
    int n = 0;
    if (r > 4)
        r = 4;
    for (int j = j0 - r; j <= j0 + r; j++)
        for (int i = i0 - r; i <= i0 + r; i++)
            if (i >= 0 && j >= 0 && i < W && j < H && mm[j * W + i])
                v[n++] = mm[j * W + i];
    if (!n)
        return 0;
    qsort(v, (size_t)n, sizeof *v, cmp_u16);
    *cm = (n & 1 ? v[n / 2] : 0.5f * ((float)v[n / 2 - 1] + v[n / 2])) / 10.0f;
    return 1;
}

static void test_depth_median_reference(void)
{
    uint16_t mm[W * H];
    fit_camera_t c = {W, H, 50, 50, 20, 15};
    fit_depth_t d = {c, mm};
    rng_t g;
    rng_seed(&g, 7);
    for (int img = 0; img < 50; img++) {
        for (int k = 0; k < W * H; k++) {
            double u = rng_uniform(&g);
            /* holes, a few distinct values (ties), and a spread */
            mm[k] = u < 0.33 ? 0 : u < 0.6 ? (uint16_t)(600 + 5 * (int)(4 * rng_uniform(&g)))
                                           : (uint16_t)(500 + (int)(400 * rng_uniform(&g)));
        }
        for (int q = 0; q < 400; q++) {
            float u = (float)(-3 + (W + 6) * rng_uniform(&g)),
                  v = (float)(-3 + (H + 6) * rng_uniform(&g));
            int r = q % 6;
            float got = -1, want = -1;
            int in = u >= 0 && v >= 0 && u < W && v < H;
            int rw = in && ref_median(mm, (int)u, (int)v, r, &want);
            int rg = fit_depth_at(&d, &c, u, v, r, &got);
            if (rg != rw)
                printf("  image %d (%.2f, %.2f) radius %d: returned %d, want %d\n", img, u, v, r,
                       rg, rw);
            CHECK(rg == rw);
            if (rw)
                CHECK(got == want);
        }
    }
    /* All holes: no reading. */
    memset(mm, 0, sizeof mm);
    float x;
    CHECK(!fit_depth_at(&d, &c, 10, 10, 2, &x));
}

/* Two frames of the model's landmarks 65 cm away, the second with a constant depth at the
 * landmarks' mean distance plus d1 mm (a plane through the face: depth samples and lifted
 * landmarks are correspondences, within reject_cm). first: the first frame's depth, 0 none,
 * 1 an image without readings in the buffer the second frame's plane is then written into.
 * out: rotation, translation and the weights of the second frame. 0, or -1 on failure. */
static int two_frames(const ml_model_t *m, int first, int d1, float *out)
{
    char err[256];
    fit_opts_t o;
    fit_opts_default(&o);
    fit_tracker_t *t = fit_tracker_new(m, &o, err, sizeof err);
    if (!t)
        return -1;
    uint32_t ni = ml_n_id(m), ne = ml_n_exp(m), nl;
    float *w_id = calloc(ni, sizeof *w_id);
    fit_tracker_set_identity(t, w_id);
    fit_camera_t cam = {640, 480, 525, 525, 320, 240};
    const uint32_t *lmv = ml_landmarks(m, &nl);
    float X[3 * NLM], pts[2 * NLM], conf[NLM];
    ml_eval_subset(m, w_id, NULL, lmv, NLM, X);
    double mean_w = 0;
    for (int i = 0; i < NLM; i++) {
        float p[3] = {X[3 * i], X[3 * i + 1] + 2, X[3 * i + 2] - 65};
        fit_project(&cam, p, pts + 2 * i);
        conf[i] = 1;
        mean_w += -p[2] / NLM;
    }
    uint16_t *buf = calloc(640 * 480, sizeof *buf);
    int rc = 0;
    for (int f = 0; f < 2 && !rc; f++) {
        for (int k = 0; f == 1 && k < 640 * 480; k++)
            buf[k] = (uint16_t)(10 * mean_w + d1);
        fit_depth_t dep = {cam, buf};
        fit_landmarks_t lm = {0, 1.0f, NLM, pts, conf};
        fit_result_t res;
        rc = fit_tracker_frame(t, &cam, &lm, f == 0 && !first ? NULL : &dep, &res, err,
                               sizeof err);
        if (!rc && !res.tracked)
            rc = -1;
        memcpy(out, res.rotation, 4 * sizeof *out);
        memcpy(out + 4, res.translation, 3 * sizeof *out);
        memcpy(out + 7, res.w_exp, ne * sizeof *out);
    }
    free(buf), free(w_id);
    fit_tracker_free(t);
    return rc;
}

static void test_depth_cache_new_frame(void)
{
    char path[512];
    ml_model_t *m = NULL;
    char err[256];
    if (ml_load(check_root_path("data/face.model", path, sizeof path), &m, err, sizeof err))
        SKIP("no face model (%s)", err);
    size_t per = 7 + ml_n_exp(m);
    float *cached = malloc(per * sizeof *cached), *fresh = malloc(per * sizeof *fresh),
          *farther = malloc(per * sizeof *farther);
    int ok = two_frames(m, 1, 0, cached) == 0 && two_frames(m, 0, 0, fresh) == 0 &&
             two_frames(m, 0, 5, farther) == 0;
    int equal = ok && !memcmp(cached, fresh, per * sizeof *cached);
    double moved = 0;
    for (size_t k = 0; ok && k < per; k++)
        moved += fabs(fresh[k] - farther[k]);
    free(cached), free(fresh), free(farther);
    ml_free(m);
    CHECK(ok);
    CHECK(equal);
    CHECK(moved > 1e-4);
}

int main(void)
{
    RUN(test_depth_median_reference);
    RUN(test_depth_cache_new_frame);
    CHECK_EXIT();
}
