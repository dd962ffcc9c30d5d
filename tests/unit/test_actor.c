/* The synthetic actor's pieces: quaternions, geometry, RNG, phone set, visemes with
 * coarticulation, and the actor's motion. */
#include <math.h>
#include <string.h>

#include "actor/actor.h"
#include "actor/viseme.h"
#include "check.h"
#include "phone/phone.h"
#include "util/geom.h"
#include "util/quat.h"
#include "util/rng.h"

static void test_quat(void)
{
    const float y[3] = {0, 1, 0}, x[3] = {1, 0, 0};
    float q[4], o[3];
    quat_from_axis_angle(y, (float)M_PI / 2, q);
    quat_rotate(q, x, o); /* +x turns to -z about +y */
    CHECK_NEAR(o[0], 0, 1e-6);
    CHECK_NEAR(o[2], -1, 1e-6);
    float q2[4], qq[4], o2[3], o3[3];
    quat_from_axis_angle(x, 0.3f, q2);
    quat_mul(q, q2, qq); /* (q q2) v = q (q2 v) */
    const float v[3] = {0.2f, -0.7f, 1.5f};
    quat_rotate(qq, v, o2);
    float t[3];
    quat_rotate(q2, v, t);
    quat_rotate(q, t, o3);
    for (int i = 0; i < 3; i++)
        CHECK_NEAR(o2[i], o3[i], 1e-5);
    float n[4], id[4] = {1, 0, 0, 0};
    quat_nlerp(id, q, 0, n);
    CHECK_NEAR(n[0], 1, 1e-6);
    quat_nlerp(id, q, 1, n);
    for (int i = 0; i < 4; i++)
        CHECK_NEAR(n[i], q[i], 1e-6);
    float neg[4] = {-q[0], -q[1], -q[2], -q[3]}; /* same rotation: takes the short arc */
    quat_nlerp(q, neg, 0.5f, n);
    for (int i = 0; i < 4; i++)
        CHECK_NEAR(n[i], q[i], 1e-6);
}

static void test_geom(void)
{
    const float sq[8] = {0, 0, 2, 0, 2, 2, 0, 2};
    CHECK(geom_inside_polygon(sq, 4, 1, 1));
    CHECK(!geom_inside_polygon(sq, 4, 3, 1));
    CHECK(!geom_inside_polygon(sq, 4, -0.1f, 1));
    CHECK_NEAR(geom_segment_distance(1, 1, 0, 0, 2, 0), 1, 1e-6);
    CHECK_NEAR(geom_segment_distance(3, 0, 0, 0, 2, 0), 1, 1e-6);
}

static void test_rng(void)
{
    rng_t a, b;
    rng_seed(&a, 42);
    rng_seed(&b, 42);
    for (int i = 0; i < 100; i++)
        CHECK(rng_u64(&a) == rng_u64(&b));
    double s = 0, s2 = 0, u = 0;
    for (int i = 0; i < 100000; i++) {
        double z = rng_normal(&a);
        s += z, s2 += z * z;
        double r = rng_uniform(&a);
        CHECK(r >= 0 && r < 1);
        u += r;
    }
    CHECK_NEAR(s / 1e5, 0, 0.02);
    CHECK_NEAR(s2 / 1e5, 1, 0.02);
    CHECK_NEAR(u / 1e5, 0.5, 0.01);
}

static void test_phone_set(void)
{
    CHECK(phoneset_id("sil") == PHONE_SIL);
    CHECK(phoneset_from_flite("pau") == PHONE_SIL);
    CHECK(phoneset_from_flite("ax") == phoneset_id("ah"));
    CHECK(phoneset_from_flite("zzz") == -1);
    for (int i = 0; i < PHONE_COUNT; i++)
        CHECK(phoneset_id(phoneset_name(i)) == i);
    CHECK(phoneset_is_vowel(phoneset_id("iy")) && !phoneset_is_vowel(phoneset_id("m")));
}

/* "ma" then a long pause: the lips close for m, the jaw opens for aa, the mouth rests. */
static const tts_phone_t ma[] = {{0, 0, 0.3}, {22, 0.3, 0.42}, {1, 0.42, 0.62}, {0, 0.62, 2.0}};

static void test_visemes_and_coarticulation(void)
{
    CHECK(ma[1].phone == phoneset_id("m") && ma[2].phone == phoneset_id("aa"));
    float v[VIS_CHANNELS];
    viseme_blend(ma, 4, 0.36, 1.0, v); /* middle of m */
    CHECK(v[VIS_PRESS] > 0.3f && v[VIS_JAW_OPEN] < 0.2f);
    viseme_blend(ma, 4, 0.52, 1.0, v); /* middle of aa */
    CHECK(v[VIS_JAW_OPEN] > 0.4f && v[VIS_PRESS] < 0.15f);
    viseme_blend(ma, 4, 1.5, 1.0, v); /* deep in the pause */
    CHECK(v[VIS_JAW_OPEN] < 0.05f);
    /* coarticulation: the jaw starts opening before aa begins (anticipation) */
    float before[VIS_CHANNELS], rest[VIS_CHANNELS];
    viseme_blend(ma, 4, 0.40, 1.0, before);
    viseme_blend(ma, 4, 0.1, 1.0, rest);
    CHECK(before[VIS_JAW_OPEN] > rest[VIS_JAW_OPEN] + 0.02f);
}

static const char *const names[] = {"jawOpen", "mouthPress_L", "mouthPress_R", "eyeBlink_L",
                                    "eyeBlink_R", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L"};

static void test_actor_motion(void)
{
    actor_opts_t o;
    actor_default_opts(&o);
    o.seed = 3;
    actor_t *a = actor_new(names, 8, &o), *b = actor_new(names, 8, &o);
    CHECK(a && b);
    float ra[4], ta[3], wa[8], rb[4], tb[3], wb[8];
    double max_blink = 0, max_jaw = 0, max_yaw = 0;
    for (int k = 0; k < 2000; k++) { /* 20 s, looping the ma timeline's silence after 2 s */
        double t = k / 100.0;
        actor_step(a, ma, 4, t, ra, ta, wa);
        actor_step(b, ma, 4, t, rb, tb, wb);
        CHECK(!memcmp(ra, rb, sizeof ra) && !memcmp(wa, wb, sizeof wa));
        CHECK_NEAR(ra[0] * ra[0] + ra[1] * ra[1] + ra[2] * ra[2] + ra[3] * ra[3], 1, 1e-5);
        for (int i = 0; i < 8; i++)
            CHECK(wa[i] >= 0 && wa[i] <= 1);
        if (wa[3] > max_blink)
            max_blink = wa[3];
        if (t < 2 && wa[0] > max_jaw)
            max_jaw = wa[0];
        double yaw = fabs(2 * asin(ra[2]));
        if (yaw > max_yaw)
            max_yaw = yaw;
        CHECK(ta[2] < -60 && ta[2] > -80);
    }
    CHECK(max_blink > 0.9);                       /* blinks happen */
    CHECK(max_jaw > 0.3);                         /* the jaw opens for aa (through its inertia) */
    CHECK(max_yaw > 0.05 && max_yaw < 16 * M_PI / 180); /* head moves, within its range */
    actor_free(a);
    actor_free(b);
}

int main(void)
{
    RUN(test_quat);
    RUN(test_geom);
    RUN(test_rng);
    RUN(test_phone_set);
    RUN(test_visemes_and_coarticulation);
    RUN(test_actor_motion);
    CHECK_EXIT();
}
