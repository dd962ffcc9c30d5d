/* lib/eval's figures (paper Sec. 6.1) on hand-worked values that are not at the clamps: a
 * Pearson r of 0.6 (test_eval's cases are r = +-1, where a wrong formula is clamped to the
 * right answer), Cor as the mean of such r over the moving coordinates, Avd as the mean
 * Euclidean distance of vertices at different distances. */
#include <math.h>

#include "check.h"
#include "eval/eval.h"

static void test_pearson_not_at_the_clamp(void)
{
    /* x = 0 1 2 3, y = 1 0 3 2: means 1.5; cov = (0 + 0 + 6 + 6) / 4 - 2.25 = 0.75;
     * var x = var y = 14 / 4 - 2.25 = 1.25; r = 0.75 / 1.25 = 0.6 */
    const double x[4] = {0, 1, 2, 3}, y[4] = {1, 0, 3, 2};
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (int i = 0; i < 4; i++)
        sx += x[i], sy += y[i], sxx += x[i] * x[i], syy += y[i] * y[i], sxy += x[i] * y[i];
    CHECK_NEAR(eval_pearson(4, sx, sy, sxx, syy, sxy, 1e-3), 0.6, 1e-12);
    /* y shifted by 10 and scaled by 3: r unchanged */
    double sy3 = 0, syy3 = 0, sxy3 = 0;
    for (int i = 0; i < 4; i++) {
        double v = 3 * y[i] + 10;
        sy3 += v, syy3 += v * v, sxy3 += x[i] * v;
    }
    CHECK_NEAR(eval_pearson(4, sx, sy3, sxx, syy3, sxy3, 1e-3), 0.6, 1e-9);
}

static void test_accumulated_avd_and_cor(void)
{
    /* Two vertices over 4 frames. Vertex 0's x follows y = 1 0 3 2 (truth) against x = 0 1 2 3
     * (estimate): r = 0.6; vertex 1's z: truth 0 1 2 3, estimate 0 2 4 6: r = 1; the other
     * four coordinates stand still (skipped). Cor = (0.6 + 1) / 2 = 0.8.
     * Distances per frame: vertex 0 |x_est - x_true| = 1 1 1 1; vertex 1 |z_est - z_true|
     * = 0 1 2 3 -> per-frame means 0.5 1 1.5 2 -> Avd = 1.25 cm. */
    const float tx[4] = {1, 0, 3, 2}, ex[4] = {0, 1, 2, 3};
    eval_acc_t *a = eval_acc_new(2);
    CHECK(a);
    for (int f = 0; f < 4; f++) {
        float tr[6] = {tx[f], 5, 5, 1, 1, (float)f};
        float es[6] = {ex[f], 5, 5, 1, 1, 2.0f * f};
        eval_acc_add(a, es, tr, 0, 0);
    }
    eval_result_t r;
    eval_acc_result(a, &r);
    CHECK(r.frames == 4);
    CHECK(r.cor_used == 2 && r.cor_skipped == 4);
    CHECK_NEAR(r.cor, 0.8, 1e-6);
    CHECK_NEAR(r.avd_cm, 1.25, 1e-6);
    eval_acc_free(a);
    /* a 3-4-5 offset: distance 5 whatever the split over the axes */
    const float p[3] = {1, 2, 3}, q[3] = {4, 6, 3};
    CHECK_NEAR(eval_mean_distance(p, q, 1), 5, 1e-6);
}

int main(void)
{
    RUN(test_pearson_not_at_the_clamp);
    RUN(test_accumulated_avd_and_cor);
    CHECK_EXIT();
}
