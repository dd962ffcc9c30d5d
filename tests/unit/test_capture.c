/* lib/capture: the merge loop (time order, audio first on ties, errors, per-source order),
 * the capture clock's overflow-safe sleep, the drift fit against a jittered sound card, and the
 * V4L2 and ALSA backends end to end through the fake device layer. */
#include <stdint.h>
#include <string.h>

#include "capture/capture.h"
#include "check.h"

/* A scripted source: items at the given times and kinds, then 0 (or an error code). */
typedef struct {
    const int64_t *t;
    const int *kind;
    int n, i, fail_at, fail_rc;
    int *closed;
} script_t;

static int script_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    script_t *s = self;
    if (s->i == s->fail_at) {
        snprintf(err, errsz, "scripted failure");
        return s->fail_rc;
    }
    if (s->i == s->n)
        return 0;
    memset(it, 0, sizeof *it);
    it->t_us = s->t[s->i], it->kind = (capture_kind_t)s->kind[s->i];
    s->i++;
    return 1;
}

static void script_close(void *self) { (*((script_t *)self)->closed)++; }
static const capture_source_ops_t script_ops = {script_next, script_close, NULL};

static void test_merge_order_and_ties(void)
{
    static const int64_t tv[] = {0, 33333, 33333, 66666}, ta[] = {0, 10000, 33333, 40000};
    static const int kv[] = {CAPTURE_COLOR, CAPTURE_COLOR, CAPTURE_DEPTH, CAPTURE_COLOR};
    static const int ka[] = {CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO};
    int closed = 0;
    script_t v = {tv, kv, 4, 0, -1, 0, &closed}, a = {ta, ka, 4, 0, -1, 0, &closed};
    capture_source_t *src[2] = {capture_source_new(&script_ops, &v, "video"),
                                capture_source_new(&script_ops, &a, "audio")};
    char err[256];
    capture_merge_t *m = capture_merge_new(src, 2, err, sizeof err);
    CHECK(m);
    /* by time; on a tie the audio item first, then the sources' order */
    const int64_t want_t[] = {0, 0, 10000, 33333, 33333, 33333, 40000, 66666};
    const int want_src[] = {1, 0, 1, 1, 0, 0, 1, 0};
    capture_item_t it;
    int which;
    for (int k = 0; k < 8; k++) {
        CHECK(capture_merge_next(m, &it, &which, err, sizeof err) == 1);
        CHECK(it.t_us == want_t[k]);
        CHECK(which == want_src[k]);
    }
    CHECK(capture_merge_next(m, &it, &which, err, sizeof err) == 0);
    capture_merge_close(m);
    CHECK(closed == 2);
}

static void test_merge_error_and_order_check(void)
{
    static const int64_t t[] = {0, 100, 50};
    static const int k[] = {CAPTURE_COLOR, CAPTURE_COLOR, CAPTURE_COLOR};
    int closed = 0;
    char err[256];
    capture_item_t it;
    /* a source going back in time is refused, naming it */
    script_t back = {t, k, 3, 0, -1, 0, &closed};
    capture_source_t *s1 = capture_source_new(&script_ops, &back, "cam");
    CHECK(capture_next(s1, &it, err, sizeof err) == 1);
    CHECK(capture_next(s1, &it, err, sizeof err) == 1);
    CHECK(capture_next(s1, &it, err, sizeof err) == CAPTURE_EORDER);
    CHECK(strstr(err, "cam: time 50 us is before the previous item's 100 us"));
    capture_close(s1);
    /* an error of one source ends the merge with its code and message */
    script_t ok = {t, k, 2, 0, -1, 0, &closed}, bad = {t, k, 2, 0, 1, CAPTURE_EDISCONNECT, &closed};
    capture_source_t *src[2] = {capture_source_new(&script_ops, &ok, "a"),
                                capture_source_new(&script_ops, &bad, "b")};
    capture_merge_t *m = capture_merge_new(src, 2, err, sizeof err);
    int rc, n = 0;
    while ((rc = capture_merge_next(m, &it, NULL, err, sizeof err)) == 1)
        n++;
    CHECK(rc == CAPTURE_EDISCONNECT);
    CHECK(!strcmp(err, "scripted failure"));
    CHECK(n >= 1);
    capture_merge_close(m);
    CHECK(closed == 3);
}

/* A clock whose sleep records its target. */
static int64_t fake_ns = 5000000000LL, slept_to;
static int64_t rec_now(void *u) { (void)u; return fake_ns; }
static void rec_sleep(void *u, int64_t t) { (void)u; slept_to = t; }

static void test_clock_sleep_overflow_safe(void)
{
    capture_clock_t c = {rec_now, rec_sleep, NULL, 4000000000LL};
    CHECK(capture_clock_now_us(&c) == 1000000);
    slept_to = 0;
    capture_clock_sleep_until(&c, 500000); /* already passed: no sleep */
    CHECK(slept_to == 0);
    capture_clock_sleep_until(&c, 2000000);
    CHECK(slept_to == 6000000000LL);
    capture_clock_sleep_until(&c, INT64_MAX); /* never wraps into the past */
    CHECK(slept_to == INT64_MAX);
    capture_clock_sleep_until(&c, INT64_MAX / 1000 + 1);
    CHECK(slept_to == INT64_MAX);
    CHECK(capture_clock_from_ns(&c, 4000033000LL) == 33);
}

/* A virtual clock: sleeping moves it to the target at once. */
static int64_t virt_ns;
static int64_t virt_now(void *u) { (void)u; return virt_ns; }
static void virt_sleep(void *u, int64_t t) { (void)u; if (t > virt_ns) virt_ns = t; }

static void test_merge_paces_each_item_at_its_time(void)
{
    /* Video at 30 fps, audio chunks every 10 ms: paced by the merge, every item leaves when the
     * clock reaches its own time -- the audio at 10, 20 and 30 ms is not held back until the
     * next video frame (33.3 ms) is due, as pacing inside each source's next() did. */
    static const int64_t tv[] = {0, 33333, 66666}, ta[] = {0, 10000, 20000, 30000, 40000, 50000};
    static const int kv[] = {CAPTURE_COLOR, CAPTURE_COLOR, CAPTURE_COLOR};
    static const int ka[] = {CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO,
                             CAPTURE_AUDIO, CAPTURE_AUDIO};
    int closed = 0;
    script_t v = {tv, kv, 3, 0, -1, 0, &closed}, a = {ta, ka, 6, 0, -1, 0, &closed};
    capture_source_t *src[2] = {capture_source_new(&script_ops, &v, "video"),
                                capture_source_new(&script_ops, &a, "audio")};
    char err[256];
    capture_merge_t *m = capture_merge_new(src, 2, err, sizeof err);
    CHECK(m);
    virt_ns = 1000000000LL;
    capture_clock_t c = {virt_now, virt_sleep, NULL, virt_ns};
    capture_merge_set_pace(m, &c);
    const int64_t want[] = {0, 0, 10000, 20000, 30000, 33333, 40000, 50000, 66666};
    capture_item_t it;
    for (int k = 0; k < 9; k++) {
        CHECK(capture_merge_next(m, &it, NULL, err, sizeof err) == 1);
        CHECK(it.t_us == want[k]);
        CHECK(capture_clock_now_us(&c) == want[k]);
    }
    CHECK(capture_merge_next(m, &it, NULL, err, sizeof err) == 0);
    capture_merge_close(m);
}

/* Deterministic jitter in [0, 3) ms: reads happen late by a scheduling delay. */
static double jitter(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return 3000.0 * (*s >> 8) / 16777216.0;
}

static void test_drift_fit_against_jitter(void)
{
    /* A card 250 ppm slow, read in 10 ms chunks 5 minutes long with up to 3 ms of delay. */
    const double rate = 16000.0 * (1 - 250e-6);
    capture_drift_t d;
    capture_drift_init(&d, 16000);
    uint32_t seed = 7;
    double worst = 0, worst_late = 0;
    int64_t prev = -1;
    for (uint64_t first = 0; first < 16000ull * 300; first += 160) {
        double end_true = (double)(first + 160) / rate * 1e6;
        int64_t t = capture_drift_stamp(&d, first, 160, (int64_t)(end_true + jitter(&seed)));
        CHECK(t > prev);
        prev = t;
        double e = (double)t - (double)first / rate * 1e6;
        if (e < 0)
            e = -e;
        worst = e > worst ? e : worst;
        if (first > 16000ull * 10)
            worst_late = e > worst_late ? e : worst_late;
    }
    /* the fit's offset carries the mean delay (1.5 ms); its rate error does not accumulate
     * (nominal-rate stamps would be 75 ms off by the end) */
    CHECK(worst_late < 2500);
    CHECK(worst < 4000);
    CHECK_NEAR(capture_drift_ppm(&d), -250, 5);
}

static void test_fake_v4l2_yuyv_and_errors(void)
{
    capture_env_t env;
    char err[512];
    CHECK(capture_env_fake("v4l2,v4l2!busy", &env, err, sizeof err) == 0);
    capture_opts_t o = {32, 16, 30, 90, 160};
    capture_source_t *s;
    CHECK(capture_open_device(&env, "/dev/video0", &o, &s, err, sizeof err) == 0);
    capture_item_t it;
    CHECK(capture_next(s, &it, err, sizeof err) == 1);
    CHECK(it.kind == CAPTURE_COLOR && it.width == 32 && it.height == 16);
    CHECK_NEAR(it.fx, 16, 1e-4);
    /* the fake's pattern R = x*255/31, G = y*255/15, B = 0, through YUYV 4:2:2 */
    CHECK(abs((int)it.rgb[3 * (5 * 32 + 10)] - 10 * 255 / 31) <= 6);
    CHECK(abs((int)it.rgb[3 * (5 * 32 + 10) + 1] - 5 * 255 / 15) <= 6);
    int64_t t0 = it.t_us;
    CHECK(capture_next(s, &it, err, sizeof err) == 1);
    CHECK(it.t_us - t0 == 33333); /* the driver's timestamps, 30 fps */
    capture_close(s);
    CHECK(capture_open_device(&env, "v4l2:/dev/video1", &o, &s, err, sizeof err) == CAPTURE_EBUSY);
    CHECK(strstr(err, "/dev/video1 is busy"));
    CHECK(capture_open_device(&env, "/dev/video7", &o, &s, err, sizeof err) == CAPTURE_ENOTFOUND);
    CHECK(capture_open_device(&env, "usb:1", &o, &s, err, sizeof err) == CAPTURE_EARG);
    capture_env_free(&env);
}

static void test_fake_alsa_samples_and_default(void)
{
    capture_env_t env;
    char err[512], specs[4][128];
    CHECK(capture_env_fake("v4l2:mjpeg,alsa", &env, err, sizeof err) == 0);
    CHECK(capture_default_devices(&env, specs, 4) == 2);
    CHECK(!strcmp(specs[0], "v4l2:/dev/video0"));
    CHECK(!strcmp(specs[1], "alsa:default"));
    capture_opts_t o = {0, 0, 0, 0, 160};
    capture_source_t *s;
    CHECK(capture_open_device(&env, specs[1], &o, &s, err, sizeof err) == 0);
    capture_item_t it;
    CHECK(capture_next(s, &it, err, sizeof err) == 1);
    CHECK(it.kind == CAPTURE_AUDIO && it.n_samples == 160);
    /* the fake's 440 Hz tone at 8192/32768 */
    CHECK_NEAR(it.samples[9], 0.25 * sin(2 * M_PI * 440 * 9 / 16000.0), 1.0 / 32768);
    CHECK(it.t_us >= 0 && it.t_us < 100);
    capture_close(s);
    capture_env_free(&env);
}

int main(void)
{
    RUN(test_merge_order_and_ties);
    RUN(test_merge_error_and_order_check);
    RUN(test_merge_paces_each_item_at_its_time);
    RUN(test_clock_sleep_overflow_safe);
    RUN(test_drift_fit_against_jitter);
    RUN(test_fake_v4l2_yuyv_and_errors);
    RUN(test_fake_alsa_samples_and_default);
    CHECK_EXIT();
}
