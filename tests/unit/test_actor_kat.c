/* Known answer for the synthetic actor's jaw inertia (lib/actor/actor.c: "the jaw follows its
 * target through a critically damped spring (~7 Hz)"): x'' = wn^2 (target - x) - 2 wn x',
 * wn = 2 pi 7, the target the coarticulated viseme's jawOpen, held over each 10 ms step and
 * sampled at its end, the state starting at rest on the first target. The reference
 * integrates that ODE exactly (per step with a constant target T, e = x - T:
 * e(h) = (e0 + (v0 + wn e0) h) exp(-wn h), v(h) = (v0 - wn (v0 + wn e0) h) exp(-wn h)) and
 * is compared with the actor's jawOpen over a silence -> "aa" -> silence timeline. The
 * actor's speaker-style gain ("articulation", private) scales the whole linear response;
 * it is read off the settled value in the middle of the vowel. */
#include <math.h>

#include "actor/actor.h"
#include "actor/viseme.h"
#include "check.h"
#include "phone/phone.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void test_jaw_spring(void)
{
    const char *names[] = {"jawOpen"};
    actor_opts_t o;
    actor_default_opts(&o);
    o.seed = 7;
    o.silent_motion = 0;
    actor_t *a = actor_new(names, 1, &o);
    CHECK(a);
    int aa = phoneset_id("aa");
    CHECK(aa > 0);
    tts_phone_t ph[3] = {{PHONE_SIL, 0, 1.0}, {aa, 1.0, 2.0}, {PHONE_SIL, 2.0, 3.5}};
    enum { N = 350 };
    static double got[N], ref[N];
    float rot[4], tr[3], w[1], vis[VIS_CHANNELS];
    double wn = 2 * M_PI * 7, x = 0, v = 0, h = 0.01;
    for (int k = 0; k < N; k++) {
        double t = 0.01 * k;
        actor_step(a, ph, 3, t, rot, tr, w);
        got[k] = w[0];
        viseme_blend(ph, 3, t, 1.0, vis); /* the target at unit articulation */
        double T = vis[VIS_JAW_OPEN];
        if (k == 0) {
            x = T, v = 0;
        } else {
            double e0 = x - T, b = v + wn * e0, ex = exp(-wn * h);
            x = T + (e0 + b * h) * ex;
            v = (v - wn * b * h) * ex;
        }
        ref[k] = x;
    }
    double gain = got[180] / ref[180]; /* t = 1.8 s: 0.8 s into the vowel, settled */
    CHECK(gain > 0.8 && gain < 1.2);
    double worst = 0, peak_v = 0;
    int worst_k = 0;
    for (int k = 0; k < N; k++) {
        double d = fabs(got[k] - gain * ref[k]);
        if (d > worst)
            worst = d, worst_k = k;
        peak_v = fmax(peak_v, got[k]);
    }
    printf("  jaw: gain %.4f, settled %.4f, worst |actor - exact spring| %.4f at t = %.2f s\n",
           gain, got[180], worst, 0.01 * worst_k);
    CHECK(peak_v > 0.4); /* the vowel opens the jaw */
    CHECK(worst < 0.01);
    actor_free(a);
}

int main(void)
{
    RUN(test_jaw_spring);
    CHECK_EXIT();
}
