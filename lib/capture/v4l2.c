/* V4L2 cameras: webcams (YUYV or MJPEG, converted to RGB) and depth cameras exposing a Z16 node
 * (16-bit depth in mm), through memory-mapped streaming I/O. Every system call goes through
 * env->v4l2 (capture_v4l2_sys_t), so the fake backend exercises this whole file. */
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "capture/capture.h"
#include "image/image.h"
#include "util/err.h"

#define N_BUFFERS 4
#define FRAME_TIMEOUT_MS 2000

#ifndef V4L2_PIX_FMT_Z16
#define V4L2_PIX_FMT_Z16 v4l2_fourcc('Z', '1', '6', ' ')
#endif

typedef struct {
    const capture_v4l2_sys_t *sys;
    const capture_clock_t *clock;
    int fd, streaming;
    char path[64];
    uint32_t fourcc;
    int width, height;
    float fx, fy, cx, cy;
    void *map[N_BUFFERS];
    size_t map_len[N_BUFFERS];
    int n_map, queued_index;
    uint8_t *rgb;
    uint16_t *depth;
    int late_rc; /* an error after the last frame was taken, reported on the next call */
    char late_err[512];
} v4l2_src_t;

static int xioctl(const capture_v4l2_sys_t *sys, int fd, unsigned long req, void *arg)
{
    int rc;
    do
        rc = sys->ioctl(fd, req, arg);
    while (rc < 0 && errno == EINTR);
    return rc;
}

static const char udev_video[] =
    "add yourself to group video (sudo usermod -aG video $USER, then log in again) or add the "
    "udev rule SUBSYSTEM==\"video4linux\", MODE=\"0666\" to /etc/udev/rules.d/70-avface.rules";

/* An errno from open/ioctl as our code and message. */
static int device_error(int e, const char *path, const char *what, char *err, size_t errsz)
{
    switch (e) {
    case ENOENT:
    case ENXIO:
        return err_fail(err, errsz, CAPTURE_ENOTFOUND, "no camera at %s (plugged in? `v4l2-ctl "
                        "--list-devices` or kinect-grab --list shows the nodes there are)", path);
    case EACCES:
    case EPERM:
        return err_fail(err, errsz, CAPTURE_EPERM, "no permission to open %s: %s", path,
                        udev_video);
    case EBUSY:
        return err_fail(err, errsz, CAPTURE_EBUSY, "%s is busy: another program is using the "
                        "camera (close it; `fuser %s` names it)", path, path);
    case ENODEV:
        return err_fail(err, errsz, CAPTURE_EDISCONNECT, "%s was disconnected (%s)", path, what);
    default:
        return err_fail(err, errsz, CAPTURE_EIO, "%s: %s failed: %s", path, what, strerror(e));
    }
}

static void stop(v4l2_src_t *s)
{
    if (s->fd < 0)
        return;
    if (s->streaming) {
        enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        xioctl(s->sys, s->fd, VIDIOC_STREAMOFF, &type);
        s->streaming = 0;
    }
    for (int i = 0; i < s->n_map; i++)
        if (s->map[i])
            s->sys->munmap(s->map[i], s->map_len[i]);
    s->n_map = 0;
    s->sys->close(s->fd);
    s->fd = -1;
}

/* ---- pixel conversion ---- */

static uint8_t clamp8(int v) { return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v); }

/* YUYV 4:2:2 (BT.601, limited range) to RGB. */
static void yuyv_to_rgb(const uint8_t *p, int w, int h, size_t stride, uint8_t *rgb)
{
    for (int y = 0; y < h; y++) {
        const uint8_t *row = p + (size_t)y * stride;
        uint8_t *o = rgb + (size_t)y * (size_t)w * 3;
        for (int x = 0; x + 1 < w; x += 2) {
            int y0 = row[2 * x] - 16, u = row[2 * x + 1] - 128, y1 = row[2 * x + 2] - 16,
                v = row[2 * x + 3] - 128;
            for (int k = 0; k < 2; k++) {
                int c = 298 * (k ? y1 : y0);
                o[3 * (x + k) + 0] = clamp8((c + 409 * v + 128) >> 8);
                o[3 * (x + k) + 1] = clamp8((c - 100 * u - 208 * v + 128) >> 8);
                o[3 * (x + k) + 2] = clamp8((c + 516 * u + 128) >> 8);
            }
        }
    }
}

/* ---- the source ---- */

static int v4l2_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    v4l2_src_t *s = self;
    if (s->late_rc)
        return err_fail(err, errsz, s->late_rc, "%s", s->late_err);
    if (s->fd < 0)
        return 0;
    struct pollfd pfd = {s->fd, POLLIN, 0};
    int pr;
    do
        pr = s->sys->poll(&pfd, 1, FRAME_TIMEOUT_MS);
    while (pr < 0 && errno == EINTR);
    if (pr == 0)
        return err_fail(err, errsz, CAPTURE_EDISCONNECT, "%s sent no frame for %d s "
                        "(disconnected or stalled)", s->path, FRAME_TIMEOUT_MS / 1000);
    if (pr < 0 || (pfd.revents & (POLLERR | POLLHUP)))
        return device_error(pr < 0 ? errno : ENODEV, s->path, "waiting for a frame", err, errsz);
    struct v4l2_buffer b;
    memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(s->sys, s->fd, VIDIOC_DQBUF, &b) < 0)
        return device_error(errno, s->path, "VIDIOC_DQBUF", err, errsz);
    if (b.index >= (unsigned)s->n_map || b.bytesused > s->map_len[b.index])
        return err_fail(err, errsz, CAPTURE_EIO, "%s returned buffer %u of %d (%u bytes)",
                        s->path, b.index, s->n_map, b.bytesused);
    /* Exposure time: the driver's CLOCK_MONOTONIC stamp when it says so, else now. */
    int64_t t = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
                    ? capture_clock_from_ns(s->clock, (int64_t)b.timestamp.tv_sec * 1000000000LL +
                                                          (int64_t)b.timestamp.tv_usec * 1000)
                    : capture_clock_now_us(s->clock);
    const uint8_t *p = s->map[b.index];
    size_t w = (size_t)s->width, h = (size_t)s->height;
    int rc = 0;
    memset(it, 0, sizeof *it);
    it->t_us = t, it->width = s->width, it->height = s->height;
    it->fx = s->fx, it->fy = s->fy, it->cx = s->cx, it->cy = s->cy;
    if (b.flags & V4L2_BUF_FLAG_ERROR) {
        rc = err_fail(err, errsz, CAPTURE_EIO, "%s flagged frame %u as damaged", s->path,
                      b.sequence);
    } else if (s->fourcc == V4L2_PIX_FMT_YUYV) {
        if (b.bytesused < w * h * 2)
            rc = err_fail(err, errsz, CAPTURE_EFORMAT, "%s: short YUYV frame (%u bytes)",
                          s->path, b.bytesused);
        else
            yuyv_to_rgb(p, s->width, s->height, w * 2, s->rgb);
        it->kind = CAPTURE_COLOR, it->rgb = s->rgb;
    } else if (s->fourcc == V4L2_PIX_FMT_MJPEG) {
        /* lib/image's one JPEG decoder: a frame of the negotiated size or refused; one with
         * corrupt data decodes (its warnings ignored: the next frame is whole again). */
        char what[96];
        snprintf(what, sizeof what, "%.64s's MJPEG frame %u", s->path, b.sequence);
        rc = image_jpeg_decode_frame(p, b.bytesused, what, s->width, s->height, s->rgb, NULL,
                                     err, errsz);
        it->kind = CAPTURE_COLOR, it->rgb = s->rgb;
    } else {
        if (b.bytesused < w * h * 2)
            rc = err_fail(err, errsz, CAPTURE_EFORMAT, "%s: short Z16 frame (%u bytes)",
                          s->path, b.bytesused);
        else
            memcpy(s->depth, p, w * h * 2);
        it->kind = CAPTURE_DEPTH, it->depth_mm = s->depth;
    }
    /* A buffer that cannot go back (unplugged just now) still holds a good frame: hand it
     * out, the error comes with the next call. */
    if (xioctl(s->sys, s->fd, VIDIOC_QBUF, &b) < 0 && !rc) {
        s->late_rc = device_error(errno, s->path, "VIDIOC_QBUF", s->late_err, sizeof s->late_err);
    }
    return rc ? rc : 1;
}

static void v4l2_close(void *self)
{
    v4l2_src_t *s = self;
    stop(s);
    free(s->rgb), free(s->depth);
    free(s);
}

static const capture_source_ops_t v4l2_ops = {v4l2_next, v4l2_close, NULL};

/* Which of the node's formats to use: Z16 (a depth node), else YUYV at the wanted size, else
 * MJPEG. 0 when it offers none of them. */
static uint32_t pick_format(const capture_v4l2_sys_t *sys, int fd)
{
    int has_yuyv = 0, has_mjpeg = 0;
    for (unsigned i = 0; i < 64; i++) {
        struct v4l2_fmtdesc fd_ = {.index = i, .type = V4L2_BUF_TYPE_VIDEO_CAPTURE};
        if (xioctl(sys, fd, VIDIOC_ENUM_FMT, &fd_) < 0)
            break;
        if (fd_.pixelformat == V4L2_PIX_FMT_Z16)
            return V4L2_PIX_FMT_Z16;
        has_yuyv |= fd_.pixelformat == V4L2_PIX_FMT_YUYV;
        has_mjpeg |= fd_.pixelformat == V4L2_PIX_FMT_MJPEG;
    }
    return has_yuyv ? V4L2_PIX_FMT_YUYV : has_mjpeg ? V4L2_PIX_FMT_MJPEG : 0;
}

int capture_open_v4l2(const capture_env_t *env, const char *path, const capture_opts_t *o,
                      capture_source_t **out, char *err, size_t errsz)
{
    const capture_v4l2_sys_t *sys = env->v4l2;
    v4l2_src_t *s = calloc(1, sizeof *s);
    if (!s)
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    s->sys = sys, s->clock = &env->clock;
    snprintf(s->path, sizeof s->path, "%s", path);
    s->fd = sys->open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    int rc;
    if (s->fd < 0) {
        rc = device_error(errno, path, "open", err, errsz);
        free(s);
        return rc;
    }
    struct v4l2_capability cap;
    memset(&cap, 0, sizeof cap);
    if (xioctl(sys, s->fd, VIDIOC_QUERYCAP, &cap) < 0) {
        rc = errno == ENOTTY ? err_fail(err, errsz, CAPTURE_ENOTFOUND, "%s is not a V4L2 "
                                        "device", path)
                             : device_error(errno, path, "VIDIOC_QUERYCAP", err, errsz);
        goto fail;
    }
    uint32_t caps = cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
        rc = err_fail(err, errsz, CAPTURE_ENOTFOUND, "%s (%.32s) is not a streaming capture "
                      "node (a camera often has a second, metadata node: try the next "
                      "/dev/videoN)", path, (const char *)cap.card);
        goto fail;
    }
    if (!(s->fourcc = pick_format(sys, s->fd))) {
        rc = err_fail(err, errsz, CAPTURE_EFORMAT, "%s (%.32s) offers neither YUYV, MJPEG nor "
                      "Z16", path, (const char *)cap.card);
        goto fail;
    }
    struct v4l2_format f;
    memset(&f, 0, sizeof f);
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = (uint32_t)o->width, f.fmt.pix.height = (uint32_t)o->height;
    f.fmt.pix.pixelformat = s->fourcc, f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(sys, s->fd, VIDIOC_S_FMT, &f) < 0) {
        rc = device_error(errno, path, "VIDIOC_S_FMT", err, errsz);
        goto fail;
    }
    s->width = (int)f.fmt.pix.width, s->height = (int)f.fmt.pix.height;
    if (f.fmt.pix.pixelformat != s->fourcc || s->width <= 0 || s->height <= 0 ||
        s->width > 8192 || s->height > 8192 || s->width % 2) {
        rc = err_fail(err, errsz, CAPTURE_EFORMAT, "%s chose format %.4s %dx%d, which is not "
                      "usable", path, (const char *)&f.fmt.pix.pixelformat, s->width, s->height);
        goto fail;
    }
    struct v4l2_streamparm parm;
    memset(&parm, 0, sizeof parm);
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = (uint32_t)lround(o->fps * 1000);
    xioctl(sys, s->fd, VIDIOC_S_PARM, &parm); /* a camera with one rate refuses: fine */
    if (o->fov_deg > 0) {
        s->fx = s->fy = (float)(0.5 * s->width / tan(o->fov_deg * M_PI / 360.0));
        s->cx = 0.5f * (float)s->width, s->cy = 0.5f * (float)s->height;
    }
    size_t n_px = (size_t)s->width * (size_t)s->height;
    s->rgb = malloc(n_px * 3);
    s->depth = malloc(n_px * 2);
    if (!s->rgb || !s->depth) {
        rc = err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
        goto fail;
    }
    struct v4l2_requestbuffers req;
    memset(&req, 0, sizeof req);
    req.count = N_BUFFERS, req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, req.memory = V4L2_MEMORY_MMAP;
    if (xioctl(sys, s->fd, VIDIOC_REQBUFS, &req) < 0 || req.count < 2) {
        rc = req.count < 2 && errno != EBUSY
                 ? err_fail(err, errsz, CAPTURE_EIO, "%s gave %u buffers", path, req.count)
                 : device_error(errno, path, "VIDIOC_REQBUFS", err, errsz);
        goto fail;
    }
    for (unsigned i = 0; i < req.count && i < N_BUFFERS; i++) {
        struct v4l2_buffer b;
        memset(&b, 0, sizeof b);
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE, b.memory = V4L2_MEMORY_MMAP, b.index = i;
        if (xioctl(sys, s->fd, VIDIOC_QUERYBUF, &b) < 0) {
            rc = device_error(errno, path, "VIDIOC_QUERYBUF", err, errsz);
            goto fail;
        }
        void *m = sys->mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, s->fd,
                            (long)b.m.offset);
        if (m == MAP_FAILED) {
            rc = device_error(errno, path, "mmap", err, errsz);
            goto fail;
        }
        s->map[i] = m, s->map_len[i] = b.length, s->n_map = (int)i + 1;
        if (xioctl(sys, s->fd, VIDIOC_QBUF, &b) < 0) {
            rc = device_error(errno, path, "VIDIOC_QBUF", err, errsz);
            goto fail;
        }
    }
    enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(sys, s->fd, VIDIOC_STREAMON, &type) < 0) {
        rc = device_error(errno, path, "VIDIOC_STREAMON", err, errsz);
        goto fail;
    }
    s->streaming = 1;
    char name[160];
    snprintf(name, sizeof name, "%s (%.32s)", path, (const char *)cap.card);
    if (!(*out = capture_source_new(&v4l2_ops, s, name)))
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    return CAPTURE_OK;
fail:
    v4l2_close(s);
    return rc;
}

int capture_list_v4l2(const capture_env_t *env, char *buf, size_t bufsz, size_t *used)
{
    const capture_v4l2_sys_t *sys = env->v4l2;
    char paths[64][64];
    int n = sys->list(paths, 64), found = 0;
    for (int i = 0; i < n; i++) {
        int fd = sys->open(paths[i], O_RDWR | O_NONBLOCK | O_CLOEXEC);
        char desc[200];
        if (fd < 0) {
            int e = errno;
            snprintf(desc, sizeof desc, "(cannot open: %s%s)", strerror(e),
                     e == EACCES ? "; join group video" : "");
        } else {
            struct v4l2_capability cap;
            memset(&cap, 0, sizeof cap);
            int ok = xioctl(sys, fd, VIDIOC_QUERYCAP, &cap) == 0;
            uint32_t caps = cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps
                                                                     : cap.capabilities;
            uint32_t fmt = ok && (caps & V4L2_CAP_VIDEO_CAPTURE) ? pick_format(sys, fd) : 0;
            sys->close(fd);
            if (!fmt)
                continue; /* metadata and output nodes are not cameras */
            const char *kind = fmt == V4L2_PIX_FMT_Z16    ? "Z16 depth"
                               : fmt == V4L2_PIX_FMT_YUYV ? "YUYV colour"
                                                          : "MJPEG colour";
            snprintf(desc, sizeof desc, "%.32s, %s", (const char *)cap.card, kind);
        }
        capture_list_append(buf, bufsz, used, "v4l2:%s  %s\n", paths[i], desc);
        found++;
    }
    return found;
}
