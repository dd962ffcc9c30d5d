/* lib/capture: the read-ahead wrapper (same items, data copied and stable until the next call,
 * errors and end passed on, the inner source closed once) and the merge's pacing by delivery
 * time (a sound chunk leaves once its last sample is captured). */
#include <stdint.h>
#include <string.h>

#include "capture/capture.h"
#include "check.h"

/* A source of n items: COLOR 4x2 frames whose pixels are all (i & 0xff), and AUDIO chunks of
 * 160 samples of value i / 1000, alternately; then 0 or fail_rc. One buffer reused for every
 * item, as real sources do. */
typedef struct {
    int n, i, fail_rc;
    uint8_t rgb[4 * 2 * 3];
    float samples[160];
    int *closed;
} gen_t;

static int gen_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    gen_t *g = self;
    if (g->i == g->n) {
        if (g->fail_rc)
            snprintf(err, errsz, "device gone after %d items", g->n);
        return g->fail_rc;
    }
    memset(it, 0, sizeof *it);
    it->t_us = 10000LL * g->i;
    if (g->i % 2 == 0) {
        memset(g->rgb, g->i & 0xff, sizeof g->rgb);
        it->kind = CAPTURE_COLOR, it->width = 4, it->height = 2, it->rgb = g->rgb;
        it->fx = 500.0f + (float)g->i;
    } else {
        for (int k = 0; k < 160; k++)
            g->samples[k] = (float)g->i / 1000.0f;
        it->kind = CAPTURE_AUDIO, it->samples = g->samples, it->n_samples = 160;
    }
    g->i++;
    return 1;
}

static void gen_close(void *self) { (*((gen_t *)self)->closed)++; }
static const capture_source_ops_t gen_ops = {gen_next, gen_close, NULL};

static int item_is(const capture_item_t *it, int i)
{
    if (it->t_us != 10000LL * i)
        return 0;
    if (i % 2 == 0) {
        if (it->kind != CAPTURE_COLOR || it->width != 4 || it->height != 2 ||
            it->fx != 500.0f + (float)i)
            return 0;
        for (int k = 0; k < 24; k++)
            if (it->rgb[k] != (i & 0xff))
                return 0;
        return 1;
    }
    if (it->kind != CAPTURE_AUDIO || it->n_samples != 160)
        return 0;
    for (int k = 0; k < 160; k++)
        if (it->samples[k] != (float)i / 1000.0f)
            return 0;
    return 1;
}

static void test_prefetch_same_items_then_end(void)
{
    int closed = 0;
    gen_t g = {300, 0, 0, {0}, {0}, &closed};
    char err[256];
    capture_source_t *s = capture_prefetch_new(capture_source_new(&gen_ops, &g, "gen"), 3, err,
                                               sizeof err);
    CHECK(s);
    CHECK(!strcmp(capture_source_name(s), "gen"));
    capture_item_t it;
    int ok = 1;
    for (int i = 0; i < 300; i++) {
        CHECK(capture_next(s, &it, err, sizeof err) == 1);
        ok &= item_is(&it, i);
        /* the item's data stays as it was while the reader fills the other slots */
        if (i % 50 == 0) {
            usleep(2000);
            ok &= item_is(&it, i);
        }
    }
    CHECK(ok);
    CHECK(capture_next(s, &it, err, sizeof err) == 0);
    CHECK(capture_next(s, &it, err, sizeof err) == 0);
    CHECK(closed == 0);
    capture_close(s);
    CHECK(closed == 1);
}

static void test_prefetch_error_after_items(void)
{
    int closed = 0;
    gen_t g = {5, 0, CAPTURE_EDISCONNECT, {0}, {0}, &closed};
    char err[256] = "";
    capture_source_t *s = capture_prefetch_new(capture_source_new(&gen_ops, &g, "gen"), 8, err,
                                               sizeof err);
    CHECK(s);
    capture_item_t it;
    /* every item read before the fault is delivered first, then the fault with its message */
    for (int i = 0; i < 5; i++) {
        CHECK(capture_next(s, &it, err, sizeof err) == 1);
        CHECK(item_is(&it, i));
    }
    CHECK(capture_next(s, &it, err, sizeof err) == CAPTURE_EDISCONNECT);
    CHECK(strstr(err, "device gone after 5 items") != NULL);
    capture_close(s);
    CHECK(closed == 1);
}

static void test_prefetch_close_early_and_bad_size(void)
{
    int closed = 0;
    gen_t g = {1000000, 0, 0, {0}, {0}, &closed};
    char err[256];
    capture_source_t *s = capture_prefetch_new(capture_source_new(&gen_ops, &g, "gen"), 2, err,
                                               sizeof err);
    CHECK(s);
    capture_item_t it;
    CHECK(capture_next(s, &it, err, sizeof err) == 1);
    capture_close(s); /* the reader is stopped while it still has items to read */
    CHECK(closed == 1);
    CHECK(g.i <= 4); /* it read at most its slots ahead: one held, two ahead, one in progress */
    gen_t g2 = {1, 0, 0, {0}, {0}, &closed};
    CHECK(capture_prefetch_new(capture_source_new(&gen_ops, &g2, "gen2"), 0, err,
                               sizeof err) == NULL);
    CHECK(strstr(err, "1 to 1024") != NULL);
    CHECK(closed == 2); /* the inner source is closed on failure */
}

/* A virtual clock: sleeping moves it to the target at once. */
static int64_t virt_ns;
static int64_t virt_now(void *u) { (void)u; return virt_ns; }
static void virt_sleep(void *u, int64_t t) { (void)u; if (t > virt_ns) virt_ns = t; }

/* Fixed items: times, kinds and sample counts. */
typedef struct {
    const int64_t *t;
    const int *kind;
    int n, i;
} fixed_t;

static int fixed_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    (void)err, (void)errsz;
    fixed_t *f = self;
    if (f->i == f->n)
        return 0;
    memset(it, 0, sizeof *it);
    it->t_us = f->t[f->i], it->kind = (capture_kind_t)f->kind[f->i];
    it->n_samples = it->kind == CAPTURE_AUDIO ? 160 : 0;
    f->i++;
    return 1;
}
static void fixed_close(void *self) { (void)self; }
static const capture_source_ops_t fixed_ops = {fixed_next, fixed_close, NULL};

static void test_pace_sound_at_its_last_sample(void)
{
    /* 10 ms chunks from 0, 10, 20, 30 ms; video at 0 and 33.333 ms. Paced, a chunk leaves
     * when its last sample is captured (10, 20, 30, 40 ms), the video at its exposure time;
     * the video frame at 0 leaves before the chunk starting at 0 (due at 10 ms), and the
     * frame at 33.333 ms between the chunks due at 30 and 40 ms. */
    static const int64_t tv[] = {0, 33333}, ta[] = {0, 10000, 20000, 30000};
    static const int kv[] = {CAPTURE_COLOR, CAPTURE_COLOR};
    static const int ka[] = {CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO, CAPTURE_AUDIO};
    fixed_t v = {tv, kv, 2, 0}, a = {ta, ka, 4, 0};
    capture_source_t *src[2] = {capture_source_new(&fixed_ops, &v, "video"),
                                capture_source_new(&fixed_ops, &a, "audio")};
    char err[256];
    capture_merge_t *m = capture_merge_new(src, 2, err, sizeof err);
    CHECK(m);
    virt_ns = 5000000000LL;
    capture_clock_t c = {virt_now, virt_sleep, NULL, virt_ns};
    capture_merge_set_pace(m, &c);
    const int64_t want_t[] = {0, 0, 10000, 20000, 33333, 30000};
    const int64_t want_now[] = {0, 10000, 20000, 30000, 33333, 40000};
    capture_item_t it;
    for (int k = 0; k < 6; k++) {
        CHECK(capture_merge_next(m, &it, NULL, err, sizeof err) == 1);
        CHECK(it.t_us == want_t[k]);
        CHECK(capture_clock_now_us(&c) == want_now[k]);
    }
    CHECK(capture_merge_next(m, &it, NULL, err, sizeof err) == 0);
    capture_merge_close(m);

    /* Unpaced, the same items come in timestamp order (audio first on the tie at 0). */
    fixed_t v2 = {tv, kv, 2, 0}, a2 = {ta, ka, 4, 0};
    capture_source_t *src2[2] = {capture_source_new(&fixed_ops, &v2, "video"),
                                 capture_source_new(&fixed_ops, &a2, "audio")};
    m = capture_merge_new(src2, 2, err, sizeof err);
    CHECK(m);
    const int64_t want2[] = {0, 0, 10000, 20000, 30000, 33333};
    const int kind2[] = {CAPTURE_AUDIO, CAPTURE_COLOR, CAPTURE_AUDIO, CAPTURE_AUDIO,
                         CAPTURE_AUDIO, CAPTURE_COLOR};
    for (int k = 0; k < 6; k++) {
        CHECK(capture_merge_next(m, &it, NULL, err, sizeof err) == 1);
        CHECK(it.t_us == want2[k] && (int)it.kind == kind2[k]);
    }
    capture_merge_close(m);
}

int main(void)
{
    RUN(test_prefetch_same_items_then_end);
    RUN(test_prefetch_error_after_items);
    RUN(test_prefetch_close_early_and_bad_size);
    RUN(test_pace_sound_at_its_last_sample);
    CHECK_EXIT();
}
