/* Scripted fake devices at the lowest layer (capture_env_fake, capture.h): V4L2 ioctls and
 * mmap'd buffers, an ALSA pcm and libfreenect, on a virtual monotonic clock that advances as a
 * device is waited on (so a minute of capture takes milliseconds and every run is the same).
 * One fake per process (the ops tables carry no handle). */
#include <errno.h>
#include <linux/videodev2.h>
#include <math.h>
#include <poll.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
/* jpeglib.h needs stdio.h (FILE, size_t) first */
#include <jpeglib.h>
#include <sys/mman.h>

#include "capture/capture.h"
#include "capture/freenect_sys.h"
#include "util/err.h"

#ifndef V4L2_PIX_FMT_Z16
#define V4L2_PIX_FMT_Z16 v4l2_fourcc('Z', '1', '6', ' ')
#endif

enum { B_V4L2, B_ALSA, B_KINECT };
enum { F_NONE, F_NOTFOUND, F_PERM, F_BUSY, F_DISCONNECT };
#define MAX_DEV 16
#define FAKE_FD0 1000
#define NBUF 4

typedef struct {
    int backend, fault, is_open, streaming;
    long fault_at, count;
    uint32_t fourcc;
    double ppm;
    int width, height;
    double fps;
    int64_t next_ns, start_ns;
    uint64_t pos; /* ALSA samples delivered */
    uint8_t *buf[NBUF];
    size_t buf_len;
    int n_buf, queued[NBUF];
    uint32_t used[NBUF];
    /* kinect */
    capture_kinect_video_cb vcb;
    capture_kinect_depth_cb dcb;
    void *user;
    uint8_t *krgb;
    uint16_t *kdepth;
} fake_dev_t;

typedef struct {
    fake_dev_t dev[MAX_DEV];
    int n;
    int64_t now_ns;
} fake_t;

static fake_t *g_fake;

static int64_t fk_now(void *u) { (void)u; return g_fake->now_ns; }
static void fk_sleep(void *u, int64_t t)
{
    (void)u;
    if (t > g_fake->now_ns)
        g_fake->now_ns = t;
}
static void advance_to(int64_t t)
{
    if (t > g_fake->now_ns)
        g_fake->now_ns = t;
}

/* The k-th device of a backend. */
static fake_dev_t *nth(int backend, int k)
{
    for (int i = 0; i < g_fake->n; i++)
        if (g_fake->dev[i].backend == backend && k-- == 0)
            return &g_fake->dev[i];
    return NULL;
}

static int faulted_now(const fake_dev_t *d)
{
    return d->fault == F_DISCONNECT && d->count >= d->fault_at;
}

/* ---- V4L2 ---- */

static fake_dev_t *by_fd(int fd)
{
    int k = fd - FAKE_FD0;
    return k >= 0 && k < g_fake->n && g_fake->dev[k].is_open ? &g_fake->dev[k] : NULL;
}

static int fv_open(const char *path, int flags)
{
    (void)flags;
    int k;
    char extra;
    fake_dev_t *d = NULL;
    if (sscanf(path, "/dev/video%d%c", &k, &extra) == 1 && k >= 0)
        d = nth(B_V4L2, k);
    if (!d || d->fault == F_NOTFOUND) {
        errno = ENOENT;
        return -1;
    }
    if (d->fault == F_PERM) {
        errno = EACCES;
        return -1;
    }
    d->is_open = 1;
    return FAKE_FD0 + (int)(d - g_fake->dev);
}

static int fv_close(int fd)
{
    fake_dev_t *d = by_fd(fd);
    if (!d)
        return -1;
    for (int i = 0; i < d->n_buf; i++)
        free(d->buf[i]);
    d->n_buf = 0, d->is_open = 0, d->streaming = 0;
    return 0;
}

static void fill_rgb(uint8_t *rgb, int w, int h, long frame)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint8_t *p = rgb + 3 * ((size_t)y * (size_t)w + (size_t)x);
            p[0] = (uint8_t)(x * 255 / (w > 1 ? w - 1 : 1));
            p[1] = (uint8_t)(y * 255 / (h > 1 ? h - 1 : 1));
            p[2] = (uint8_t)(frame * 8);
        }
}

static void fill_depth(uint16_t *d, int w, int h, long frame)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            d[(size_t)y * (size_t)w + (size_t)x] =
                (uint16_t)((x + y) % 17 == 0 ? 0 : 600 + (x + y + frame) % 400);
}

/* libjpeg's default error_exit prints to stderr and exit()s the process; here a failure
 * (out of memory, a size over libjpeg's 65500) gives an empty frame instead, which the V4L2
 * layer above reports in one line like any bad frame. */
typedef struct {
    struct jpeg_error_mgr mgr;
    jmp_buf jb;
} jpeg_fail_t;

static void jpeg_fail_exit(j_common_ptr c)
{
    longjmp(((jpeg_fail_t *)c->err)->jb, 1);
}

static void jpeg_quiet(j_common_ptr c) { (void)c; }

static uint32_t encode_jpeg(const uint8_t *rgb, int w, int h, uint8_t *out, size_t cap)
{
    struct jpeg_compress_struct c;
    jpeg_fail_t e;
    c.err = jpeg_std_error(&e.mgr);
    e.mgr.error_exit = jpeg_fail_exit;
    e.mgr.output_message = jpeg_quiet;
    /* mem is written through its address by libjpeg's memory destination, so it is in memory
     * (not a register) when a libjpeg call longjmps back here */
    unsigned char *mem = NULL;
    unsigned long len = 0;
    if (setjmp(e.jb)) {
        jpeg_destroy_compress(&c);
        free(mem);
        return 0;
    }
    jpeg_create_compress(&c);
    jpeg_mem_dest(&c, &mem, &len);
    c.image_width = (JDIMENSION)w, c.image_height = (JDIMENSION)h;
    c.input_components = 3, c.in_color_space = JCS_RGB;
    jpeg_set_defaults(&c);
    jpeg_set_quality(&c, 90, TRUE);
    jpeg_start_compress(&c, TRUE);
    while (c.next_scanline < c.image_height) {
        JSAMPROW row = (JSAMPROW)(rgb + (size_t)c.next_scanline * (size_t)w * 3);
        jpeg_write_scanlines(&c, &row, 1);
    }
    jpeg_finish_compress(&c);
    jpeg_destroy_compress(&c);
    uint32_t n = len <= cap ? (uint32_t)len : 0;
    if (n)
        memcpy(out, mem, n);
    free(mem);
    return n;
}

/* The frame a device delivers into buffer i. */
static void render_frame(fake_dev_t *d, int i)
{
    int w = d->width, h = d->height;
    size_t px = (size_t)w * (size_t)h;
    if (d->fourcc == V4L2_PIX_FMT_Z16) {
        fill_depth((uint16_t *)d->buf[i], w, h, d->count);
        d->used[i] = (uint32_t)(px * 2);
        return;
    }
    uint8_t *rgb = malloc(px * 3);
    if (!rgb) {
        d->used[i] = 0;
        return;
    }
    fill_rgb(rgb, w, h, d->count);
    if (d->fourcc == V4L2_PIX_FMT_MJPEG) {
        d->used[i] = encode_jpeg(rgb, w, h, d->buf[i], d->buf_len);
    } else { /* YUYV from the pattern (BT.601 limited range) */
        uint8_t *o = d->buf[i];
        for (size_t k = 0; k + 1 < px; k += 2) {
            const uint8_t *a = rgb + 3 * k, *b = a + 3;
            double ya = 16 + 0.257 * a[0] + 0.504 * a[1] + 0.098 * a[2];
            double yb = 16 + 0.257 * b[0] + 0.504 * b[1] + 0.098 * b[2];
            double u = 128 - 0.148 * a[0] - 0.291 * a[1] + 0.439 * a[2];
            double v = 128 + 0.439 * a[0] - 0.368 * a[1] - 0.071 * a[2];
            o[2 * k] = (uint8_t)lround(ya), o[2 * k + 1] = (uint8_t)lround(u);
            o[2 * k + 2] = (uint8_t)lround(yb), o[2 * k + 3] = (uint8_t)lround(v);
        }
        d->used[i] = (uint32_t)(px * 2);
    }
    free(rgb);
}

static int fv_ioctl(int fd, unsigned long req, void *arg)
{
    fake_dev_t *d = by_fd(fd);
    if (!d) {
        errno = EBADF;
        return -1;
    }
    if (faulted_now(d) && req != VIDIOC_STREAMOFF) {
        errno = ENODEV;
        return -1;
    }
    switch (req) {
    case VIDIOC_QUERYCAP: {
        struct v4l2_capability *c = arg;
        memset(c, 0, sizeof *c);
        snprintf((char *)c->driver, sizeof c->driver, "fake");
        snprintf((char *)c->card, sizeof c->card, "Fake %s camera",
                 d->fourcc == V4L2_PIX_FMT_Z16 ? "depth" : "colour");
        c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
    }
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *f = arg;
        if (f->index != 0) {
            errno = EINVAL;
            return -1;
        }
        f->pixelformat = d->fourcc;
        return 0;
    }
    case VIDIOC_S_FMT: {
        struct v4l2_format *f = arg;
        if (d->fault == F_BUSY) {
            errno = EBUSY;
            return -1;
        }
        int w = (int)f->fmt.pix.width, h = (int)f->fmt.pix.height;
        w = w < 16 ? 16 : w > 1920 ? 1920 : w & ~1;
        h = h < 16 ? 16 : h > 1080 ? 1080 : h;
        d->width = w, d->height = h;
        f->fmt.pix.width = (uint32_t)w, f->fmt.pix.height = (uint32_t)h;
        f->fmt.pix.pixelformat = d->fourcc;
        f->fmt.pix.bytesperline = (uint32_t)w * 2;
        f->fmt.pix.sizeimage = (uint32_t)(w * h * 3);
        return 0;
    }
    case VIDIOC_S_PARM: {
        struct v4l2_streamparm *p = arg;
        if (p->parm.capture.timeperframe.denominator && p->parm.capture.timeperframe.numerator)
            d->fps = (double)p->parm.capture.timeperframe.denominator /
                     p->parm.capture.timeperframe.numerator;
        return 0;
    }
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *r = arg;
        r->count = r->count > NBUF ? NBUF : r->count;
        d->buf_len = (size_t)d->width * (size_t)d->height * 3 + 4096;
        for (unsigned i = 0; i < r->count; i++)
            if (!(d->buf[i] = calloc(1, d->buf_len))) {
                errno = ENOMEM;
                return -1;
            }
        d->n_buf = (int)r->count;
        return 0;
    }
    case VIDIOC_QUERYBUF: {
        struct v4l2_buffer *b = arg;
        if (b->index >= (unsigned)d->n_buf) {
            errno = EINVAL;
            return -1;
        }
        b->length = (uint32_t)d->buf_len;
        b->m.offset = b->index * 4096u * 1024u;
        return 0;
    }
    case VIDIOC_QBUF: {
        struct v4l2_buffer *b = arg;
        if (b->index >= (unsigned)d->n_buf) {
            errno = EINVAL;
            return -1;
        }
        d->queued[b->index] = 1;
        return 0;
    }
    case VIDIOC_STREAMON:
        d->streaming = 1;
        d->next_ns = g_fake->now_ns + (int64_t)(1e9 / d->fps);
        return 0;
    case VIDIOC_STREAMOFF:
        d->streaming = 0;
        return 0;
    case VIDIOC_DQBUF: {
        struct v4l2_buffer *b = arg;
        int i = 0;
        while (i < d->n_buf && !d->queued[i])
            i++;
        if (!d->streaming || i == d->n_buf || g_fake->now_ns < d->next_ns) {
            errno = EAGAIN;
            return -1;
        }
        d->queued[i] = 0;
        render_frame(d, i);
        memset(b, 0, sizeof *b);
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b->memory = V4L2_MEMORY_MMAP;
        b->index = (uint32_t)i, b->bytesused = d->used[i], b->sequence = (uint32_t)d->count;
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
        b->timestamp.tv_sec = d->next_ns / 1000000000LL;
        b->timestamp.tv_usec = (d->next_ns % 1000000000LL) / 1000;
        d->next_ns += (int64_t)(1e9 / d->fps);
        d->count++;
        return 0;
    }
    default:
        errno = ENOTTY;
        return -1;
    }
}

static void *fv_mmap(void *a, size_t len, int prot, int flags, int fd, long off)
{
    (void)a, (void)prot, (void)flags;
    fake_dev_t *d = by_fd(fd);
    long i = off / (4096L * 1024L);
    if (!d || i < 0 || i >= d->n_buf || len > d->buf_len) {
        errno = EINVAL;
        return MAP_FAILED;
    }
    return d->buf[i];
}

static int fv_munmap(void *a, size_t len) { (void)a, (void)len; return 0; }

static int fv_poll(struct pollfd *fds, unsigned long n, int timeout)
{
    (void)timeout;
    for (unsigned long k = 0; k < n; k++) {
        fake_dev_t *d = by_fd(fds[k].fd);
        fds[k].revents = 0;
        if (!d || !d->streaming)
            continue;
        if (faulted_now(d)) {
            fds[k].revents = POLLERR;
            return 1;
        }
        advance_to(d->next_ns); /* wait for the next frame */
        fds[k].revents = POLLIN;
        return 1;
    }
    return 0;
}

static int fv_list(char (*paths)[64], int max)
{
    int n = 0;
    for (int k = 0; nth(B_V4L2, k) && n < max; k++)
        if (nth(B_V4L2, k)->fault != F_NOTFOUND)
            snprintf(paths[n++], 64, "/dev/video%d", k);
    return n;
}

static const capture_v4l2_sys_t v4l2_fake = {fv_open, fv_close, fv_ioctl, fv_mmap, fv_munmap,
                                             fv_poll, fv_list, NULL};

/* ---- ALSA ---- */

static int fa_open(void **pcm, const char *name)
{
    int k = -1;
    char extra;
    if (!strcmp(name, "default"))
        k = 0;
    else if (sscanf(name, "plughw:%d%c", &k, &extra) != 1 &&
             sscanf(name, "hw:%d%c", &k, &extra) != 1)
        k = -1;
    fake_dev_t *d = k >= 0 ? nth(B_ALSA, k) : NULL;
    if (!d || d->fault == F_NOTFOUND)
        return -ENOENT;
    if (d->fault == F_PERM)
        return -EACCES;
    if (d->fault == F_BUSY)
        return -EBUSY;
    d->is_open = 1, d->pos = 0, d->count = 0;
    d->start_ns = g_fake->now_ns;
    *pcm = d;
    return 0;
}

static int fa_set_params(void *pcm, unsigned rate, unsigned ch, unsigned lat)
{
    (void)lat;
    fake_dev_t *d = pcm;
    d->fps = rate; /* nominal rate; the card runs at rate * (1 + ppm) */
    return ch == 1 ? 0 : -EINVAL;
}

static double card_rate(const fake_dev_t *d) { return d->fps * (1.0 + d->ppm * 1e-6); }

static long fa_readi(void *pcm, int16_t *buf, unsigned long n)
{
    fake_dev_t *d = pcm;
    if (faulted_now(d))
        return -ENODEV;
    /* wait until the card has captured the n samples */
    advance_to(d->start_ns + (int64_t)ceil((double)(d->pos + n) * 1e9 / card_rate(d)));
    for (unsigned long i = 0; i < n; i++) {
        double t = (double)(d->pos + i) / d->fps;
        buf[i] = (int16_t)lround(8192.0 * sin(2 * M_PI * 440.0 * t));
    }
    d->pos += n;
    d->count++;
    return (long)n;
}

static int fa_delay(void *pcm, long *frames)
{
    fake_dev_t *d = pcm;
    double avail = floor((double)(g_fake->now_ns - d->start_ns) * 1e-9 * card_rate(d));
    *frames = avail > (double)d->pos ? (long)(avail - (double)d->pos) : 0;
    return 0;
}

static int fa_recover(void *pcm, int e) { (void)pcm; return e == -EPIPE ? 0 : e; }
static int fa_close(void *pcm) { ((fake_dev_t *)pcm)->is_open = 0; return 0; }

static int fa_list(char (*ids)[32], char (*names)[96], int max)
{
    int n = 0;
    for (int k = 0; nth(B_ALSA, k) && n < max; k++) {
        if (nth(B_ALSA, k)->fault == F_NOTFOUND)
            continue;
        snprintf(ids[n], 32, "hw:%d", k);
        snprintf(names[n], 96, "Fake microphone %d", k);
        n++;
    }
    return n;
}

static const capture_alsa_sys_t alsa_fake = {fa_open, fa_set_params, fa_readi, fa_delay,
                                             fa_recover, fa_close, fa_list, NULL};

/* ---- libfreenect ---- */

static int fk_init(void **ctx) { *ctx = g_fake; return 0; }
static void fk_shutdown(void *ctx) { (void)ctx; }
static int fk_num(void *ctx)
{
    (void)ctx;
    int n = 0;
    for (int k = 0; nth(B_KINECT, k); k++)
        n += nth(B_KINECT, k)->fault != F_NOTFOUND;
    return n;
}
static void fk_serial(void *ctx, int i, char *buf, size_t n)
{
    (void)ctx;
    snprintf(buf, n, "FAKE%04d", i);
}
static int fk_usb(int i)
{
    fake_dev_t *d = nth(B_KINECT, i);
    return !d ? -ENOENT : d->fault == F_PERM ? -EACCES : d->fault == F_BUSY ? -EBUSY : 0;
}
static int fk_open(void *ctx, void **dev, int i)
{
    (void)ctx;
    fake_dev_t *d = nth(B_KINECT, i);
    if (!d)
        return -1;
    d->krgb = malloc(640 * 480 * 3), d->kdepth = malloc(640 * 480 * 2);
    if (!d->krgb || !d->kdepth)
        return -1;
    d->is_open = 1, d->count = 0;
    *dev = d;
    return 0;
}
static void fk_close(void *dev)
{
    fake_dev_t *d = dev;
    free(d->krgb), free(d->kdepth);
    d->krgb = NULL, d->kdepth = NULL, d->is_open = 0;
}
static int fk_start(void *dev, capture_kinect_video_cb v, capture_kinect_depth_cb dc, void *u)
{
    fake_dev_t *d = dev;
    d->vcb = v, d->dcb = dc, d->user = u, d->streaming = 1;
    d->next_ns = g_fake->now_ns + 33333333;
    return 0;
}
static void fk_stop(void *dev) { ((fake_dev_t *)dev)->streaming = 0; }
static int fk_process(void *ctx, int timeout_ms)
{
    (void)ctx, (void)timeout_ms;
    for (int k = 0; nth(B_KINECT, k); k++) {
        fake_dev_t *d = nth(B_KINECT, k);
        if (!d->streaming)
            continue;
        if (faulted_now(d))
            return -1;
        advance_to(d->next_ns);
        fill_rgb(d->krgb, 640, 480, d->count);
        fill_depth(d->kdepth, 640, 480, d->count);
        d->vcb(d->user, d->krgb);
        d->dcb(d->user, d->kdepth);
        d->next_ns += 33333333;
        d->count++;
    }
    return 0;
}
static int fk_focal(void *dev, float *f)
{
    (void)dev;
    *f = 120.0f / (2.0f * 0.1042f); /* a 1414's zero plane: 120 mm, 0.1042 mm */
    return 0;
}

static const capture_freenect_sys_t freenect_fake = {
    fk_init, fk_shutdown, fk_num, fk_serial, fk_usb, fk_open, fk_close, fk_start, fk_stop,
    fk_process, fk_focal, NULL};

/* ---- the scenario ---- */

int capture_env_fake(const char *scenario, capture_env_t *env, char *err, size_t errsz)
{
    if (g_fake)
        return err_fail(err, errsz, CAPTURE_EARG, "one fake environment at a time");
    fake_t *f = calloc(1, sizeof *f);
    if (!f)
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    f->now_ns = 1000000000LL;
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", scenario);
    char *save = NULL;
    for (char *item = strtok_r(buf, ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        if (f->n == MAX_DEV) {
            free(f);
            return err_fail(err, errsz, CAPTURE_EARG, "fake scenario: more than %d devices",
                            MAX_DEV);
        }
        fake_dev_t *d = &f->dev[f->n];
        char *fault = strchr(item, '!'), *fmt;
        if (fault)
            *fault++ = 0;
        if ((fmt = strchr(item, ':')))
            *fmt++ = 0;
        d->fps = 30, d->width = 640, d->height = 480, d->fault_at = 10;
        int ok = 1;
        if (!strcmp(item, "v4l2")) {
            d->backend = B_V4L2;
            d->fourcc = !fmt || !strcmp(fmt, "yuyv") ? V4L2_PIX_FMT_YUYV
                        : !strcmp(fmt, "mjpeg")      ? V4L2_PIX_FMT_MJPEG
                        : !strcmp(fmt, "z16")        ? V4L2_PIX_FMT_Z16
                                                     : 0;
            ok = d->fourcc != 0;
        } else if (!strcmp(item, "alsa")) {
            d->backend = B_ALSA;
            char *end;
            d->ppm = fmt ? strtod(fmt, &end) : 0;
            ok = !fmt || (*end == 0 && fabs(d->ppm) < 10000);
        } else if (!strcmp(item, "kinect")) {
            d->backend = B_KINECT;
            ok = !fmt;
        } else {
            ok = 0;
        }
        if (ok && fault) {
            char *at = strchr(fault, '@');
            if (at) {
                *at++ = 0;
                char *end;
                d->fault_at = strtol(at, &end, 10);
                ok = *end == 0 && d->fault_at >= 0;
            }
            d->fault = !strcmp(fault, "notfound")     ? F_NOTFOUND
                       : !strcmp(fault, "perm")       ? F_PERM
                       : !strcmp(fault, "busy")       ? F_BUSY
                       : !strcmp(fault, "disconnect") ? F_DISCONNECT
                                                      : -1;
            ok = ok && d->fault >= 0;
        }
        if (!ok) {
            free(f);
            return err_fail(err, errsz, CAPTURE_EARG, "bad fake device '%s' (want "
                            "v4l2[:yuyv|mjpeg|z16], alsa[:PPM] or kinect, then optionally "
                            "!notfound, !perm, !busy or !disconnect@N)", item);
        }
        f->n++;
    }
    g_fake = f;
    capture_clock_t c = {fk_now, fk_sleep, NULL, f->now_ns};
    *env = (capture_env_t){&v4l2_fake, &alsa_fake, &freenect_fake, c, f};
    return CAPTURE_OK;
}

void capture_env_free(capture_env_t *env)
{
    if (!env || !env->fake)
        return;
    if (env->fake == g_fake)
        g_fake = NULL;
    free(env->fake);
    env->fake = NULL;
}
