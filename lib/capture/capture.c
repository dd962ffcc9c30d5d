/* Capture sources: the source wrapper, the merge loop, the capture clock, the drift estimator
 * and the device-spec dispatch (capture.h). */
#include "capture/capture.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "util/clock.h"
#include "util/err.h"

struct capture_source {
    const capture_source_ops_t *ops;
    void *self;
    char name[160];
    int have_prev;
    int64_t t_prev;
};

capture_source_t *capture_source_new(const capture_source_ops_t *ops, void *self,
                                     const char *name)
{
    capture_source_t *s = calloc(1, sizeof *s);
    if (!s) {
        ops->close(self);
        return NULL;
    }
    s->ops = ops, s->self = self;
    snprintf(s->name, sizeof s->name, "%s", name);
    return s;
}

int capture_next(capture_source_t *s, capture_item_t *item, char *err, size_t errsz)
{
    int rc = s->ops->next(s->self, item, err, errsz);
    if (rc <= 0)
        return rc;
    if (s->have_prev && item->t_us < s->t_prev)
        return err_fail(err, errsz, CAPTURE_EORDER, "%s: time %lld us is before the previous "
                        "item's %lld us (timestamps must not decrease)", s->name,
                        (long long)item->t_us, (long long)s->t_prev);
    s->have_prev = 1, s->t_prev = item->t_us;
    return 1;
}

const char *capture_source_name(const capture_source_t *s) { return s->name; }
const capture_source_ops_t *capture_source_ops(const capture_source_t *s) { return s->ops; }
void *capture_source_self(const capture_source_t *s) { return s->self; }

void capture_close(capture_source_t *s)
{
    if (!s)
        return;
    s->ops->close(s->self);
    free(s);
}

/* ---- merge ---- */

typedef struct {
    capture_source_t *src;
    capture_item_t item;
    int state; /* 0 = needs reading, 1 = item pending, 2 = ended */
} lane_t;

struct capture_merge {
    int n;
    int last; /* the lane whose item was returned last: read again first */
    const capture_clock_t *pace; /* NULL: no pacing */
    lane_t *lane;
};

capture_merge_t *capture_merge_new(capture_source_t **src, int n, char *err, size_t errsz)
{
    capture_merge_t *m = calloc(1, sizeof *m);
    lane_t *l = calloc(n > 0 ? (size_t)n : 1, sizeof *l);
    if (!m || !l) {
        free(m), free(l);
        for (int i = 0; i < n; i++)
            capture_close(src[i]);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    m->n = n, m->lane = l, m->last = -1;
    for (int i = 0; i < n; i++)
        l[i].src = src[i];
    return m;
}

void capture_merge_set_pace(capture_merge_t *m, const capture_clock_t *c)
{
    m->pace = c;
}

/* When a device delivers an item: a sound chunk once its last sample is captured. */
static int64_t item_due_us(const capture_item_t *it)
{
    if (it->kind != CAPTURE_AUDIO)
        return it->t_us;
    int64_t d = ((int64_t)it->n_samples * 1000000 + CAPTURE_AUDIO_RATE / 2) / CAPTURE_AUDIO_RATE;
    return it->t_us > INT64_MAX - d ? INT64_MAX : it->t_us + d;
}

int capture_merge_next(capture_merge_t *m, capture_item_t *item, int *which, char *err,
                       size_t errsz)
{
    /* Only the lane just returned is read: the others' pending items keep their buffers. */
    for (int i = 0; i < m->n; i++) {
        lane_t *l = &m->lane[i];
        if (l->state != 0)
            continue;
        int rc = capture_next(l->src, &l->item, err, errsz);
        if (rc < 0)
            return rc;
        l->state = rc ? 1 : 2;
    }
    int best = -1;
    int64_t best_due = 0;
    for (int i = 0; i < m->n; i++) {
        const lane_t *l = &m->lane[i];
        if (l->state != 1)
            continue;
        int64_t due = m->pace ? item_due_us(&l->item) : l->item.t_us;
        if (best < 0 || due < best_due ||
            (due == best_due && l->item.kind == CAPTURE_AUDIO &&
             m->lane[best].item.kind != CAPTURE_AUDIO))
            best = i, best_due = due;
    }
    if (best < 0)
        return 0;
    if (m->pace)
        capture_clock_sleep_until(m->pace, best_due);
    *item = m->lane[best].item;
    m->lane[best].state = 0;
    m->last = best;
    if (which)
        *which = best;
    return 1;
}

int capture_merge_warning(const capture_merge_t *m, char *buf, size_t bufsz)
{
    for (int i = 0; i < m->n; i++) {
        const capture_source_t *s = m->lane[i].src;
        if (s->ops->warning && s->ops->warning(s->self, buf, bufsz))
            return 1;
    }
    return 0;
}

void capture_merge_close(capture_merge_t *m)
{
    if (!m)
        return;
    for (int i = 0; i < m->n; i++)
        capture_close(m->lane[i].src);
    free(m->lane);
    free(m);
}

/* ---- clock ---- */

static int64_t mono_now_ns(void *user)
{
    (void)user;
    return avf_wall_ns();
}

static void mono_sleep_until(void *user, int64_t t_ns)
{
    (void)user;
    struct timespec ts = {(time_t)(t_ns / 1000000000LL), (long)(t_ns % 1000000000LL)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
        ;
}

capture_clock_t capture_clock_real(void)
{
    capture_clock_t c = {mono_now_ns, mono_sleep_until, NULL, 0};
    c.origin_ns = mono_now_ns(NULL);
    return c;
}

int64_t capture_clock_now_us(const capture_clock_t *c)
{
    return (c->now_ns(c->user) - c->origin_ns) / 1000;
}

int64_t capture_clock_from_ns(const capture_clock_t *c, int64_t mono_ns)
{
    return (mono_ns - c->origin_ns) / 1000;
}

void capture_clock_sleep_until(const capture_clock_t *c, int64_t t_us)
{
    if (t_us <= 0)
        return;
    /* t_us * 1000 + origin would overflow past ~292 years: such a time is never reached. */
    const int64_t max_us = (INT64_MAX - c->origin_ns) / 1000;
    int64_t target = t_us >= max_us ? INT64_MAX : c->origin_ns + t_us * 1000;
    if (target <= c->now_ns(c->user))
        return;
    c->sleep_until_ns(c->user, target);
}

/* ---- drift ---- */

void capture_drift_init(capture_drift_t *d, double nominal_rate)
{
    memset(d, 0, sizeof *d);
    d->nominal_rate = nominal_rate;
}

/* Fitted seconds per sample, the nominal period until two seconds of samples span the fit. */
static double drift_slope(const capture_drift_t *d)
{
    double nom = 1.0 / d->nominal_rate;
    if (d->n < 3)
        return nom;
    double mx = d->sx / d->n, vx = d->sxx / d->n - mx * mx;
    if (vx <= 0 || vx < (2.0 * d->nominal_rate) * (2.0 * d->nominal_rate) / 12.0)
        return nom;
    double b = (d->sxy / d->n - mx * d->sy / d->n) / vx;
    /* A card more than 1 % off is a broken observation, not a clock: keep the nominal rate. */
    if (!(b > 0.99 * nom && b < 1.01 * nom))
        return nom;
    return b;
}

int64_t capture_drift_stamp(capture_drift_t *d, uint64_t first, uint32_t n, int64_t end_us)
{
    double x = (double)(first + n), y = (double)end_us * 1e-6;
    if (d->n == 0)
        d->x0 = x, d->y0 = y;
    x -= d->x0, y -= d->y0;
    d->n += 1, d->sx += x, d->sy += y, d->sxx += x * x, d->sxy += x * y;
    double b = drift_slope(d);
    double a = d->sy / d->n - b * d->sx / d->n; /* the line through the centroid */
    double xf = (double)first - d->x0;
    int64_t t = (int64_t)((d->y0 + a + b * xf) * 1e6 + (d->y0 + a + b * xf >= 0 ? 0.5 : -0.5));
    if (d->have_last && t <= d->last_t_us)
        t = d->last_t_us + 1;
    d->have_last = 1, d->last_t_us = t;
    return t;
}

double capture_drift_ppm(const capture_drift_t *d)
{
    double b = drift_slope(d);
    /* b = seconds of capture clock per sample: a fast card has a shorter period. */
    return (1.0 / (b * d->nominal_rate) - 1.0) * 1e6;
}

/* ---- dispatch ---- */

int capture_open_device(const capture_env_t *env, const char *spec, const capture_opts_t *opts,
                        capture_source_t **out, char *err, size_t errsz)
{
    capture_opts_t o = opts ? *opts : (capture_opts_t){0};
    if (!o.width || !o.height)
        o.width = 640, o.height = 480;
    if (o.fps <= 0)
        o.fps = 30;
    if (o.audio_chunk <= 0)
        o.audio_chunk = 160;
    if (!strcmp(spec, "kinect") || !strncmp(spec, "kinect:", 7)) {
        char *end;
        long idx = spec[6] ? strtol(spec + 7, &end, 10) : 0;
        if (spec[6] && (end == spec + 7 || *end || idx < 0 || idx > 63))
            return err_fail(err, errsz, CAPTURE_EARG, "bad Kinect spec '%s' (want kinect or "
                            "kinect:N, N from --list)", spec);
        return capture_open_kinect(env, (int)idx, &o, out, err, errsz);
    }
    if (!strncmp(spec, "v4l2:", 5))
        return capture_open_v4l2(env, spec + 5, &o, out, err, errsz);
    if (!strncmp(spec, "/dev/video", 10))
        return capture_open_v4l2(env, spec, &o, out, err, errsz);
    if (!strncmp(spec, "alsa:", 5) && spec[5])
        return capture_open_alsa(env, spec + 5, &o, out, err, errsz);
    return err_fail(err, errsz, CAPTURE_EARG, "unknown device '%s' (want kinect[:N], "
                    "v4l2:/dev/videoN or alsa:NAME; --list shows what is attached)", spec);
}

void capture_list_append(char *buf, size_t bufsz, size_t *used, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(buf + *used, bufsz > *used ? bufsz - *used : 0, fmt, ap);
    va_end(ap);
    if (k > 0 && *used + (size_t)k < bufsz)
        *used += (size_t)k;
    else if (*used < bufsz)
        buf[*used] = 0;
}

static const char how_to[] =
    "no capture devices found. To get one working:\n"
    "  Kinect for Xbox 360 (1414/1473): plug in its USB and its mains adapter (the USB port\n"
    "    alone cannot power it); `lsusb | grep 045e:02ae` shows the camera; as a user, add\n"
    "    /etc/udev/rules.d/51-kinect.rules with SUBSYSTEM==\"usb\", ATTR{idVendor}==\"045e\",\n"
    "    ATTR{idProduct}==\"02ae\", MODE=\"0666\" and unplug it once; unload gspca_kinect\n"
    "    (sudo modprobe -r gspca_kinect) if it holds the camera\n"
    "  a webcam or depth camera: it appears as /dev/videoN (`v4l2-ctl --list-devices`); as a\n"
    "    user, join group video (sudo usermod -aG video $USER, log in again)\n"
    "  a microphone: `arecord -l` lists ALSA capture cards; join group audio\n";

int capture_list_devices(const capture_env_t *env, char *buf, size_t bufsz)
{
    size_t used = 0;
    if (bufsz)
        buf[0] = 0;
    int n = capture_list_kinect(env, buf, bufsz, &used);
    n += capture_list_v4l2(env, buf, bufsz, &used);
    n += capture_list_alsa(env, buf, bufsz, &used);
    if (!n)
        snprintf(buf, bufsz, "%s", how_to);
    return n;
}

int capture_default_devices(const capture_env_t *env, char (*specs)[128], int max)
{
    char buf[8192];
    size_t used = 0;
    int n = 0;
    if (max <= 0)
        return 0;
    if (capture_list_kinect(env, buf, sizeof buf, &used) > 0) {
        snprintf(specs[n++], 128, "kinect:0");
    } else {
        used = 0;
        if (capture_list_v4l2(env, buf, sizeof buf, &used) > 0) {
            /* the first line is "v4l2:/dev/videoN  ..." */
            size_t k = strcspn(buf, " \n");
            snprintf(specs[n++], 128, "%.*s", (int)(k < 127 ? k : 127), buf);
        }
    }
    /* The microphone: the Kinect's own array when its card is there (the paper's set-up),
     * else ALSA's default device (which a sound server may share), when any card exists. */
    used = 0;
    if (n && n < max && capture_list_alsa(env, buf, sizeof buf, &used) > 0) {
        snprintf(specs[n], 128, "alsa:default");
        for (const char *line = buf; *line;) {
            size_t len = strcspn(line, "\n"), k = strcspn(line, " \n");
            if (memmem(line, len, "Kinect", 6)) {
                snprintf(specs[n], 128, "%.*s", (int)(k < 127 ? k : 127), line);
                break;
            }
            line += len + (line[len] == '\n');
        }
        n++;
    }
    return n;
}
