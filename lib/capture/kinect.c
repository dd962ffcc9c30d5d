/* Kinect for Xbox 360 (models 1414 and 1473) through libfreenect: 640x480 RGB and depth
 * registered to it (FREENECT_DEPTH_REGISTERED, mm), the focal length from the device's own
 * registration data; tilt and LED are left alone. Every libfreenect call goes through
 * env->freenect (freenect_sys.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "capture/freenect_sys.h"
#include "util/err.h"

#define KW 640
#define KH 480
#define FRAME_TIMEOUT_US 2000000

typedef struct {
    const capture_freenect_sys_t *sys;
    const capture_clock_t *clock;
    void *ctx, *dev;
    int index, started;
    float f;
    uint8_t *rgb_in, *rgb;    /* the callback's latest / the one handed out */
    uint16_t *depth_in, *depth;
    int have_video, have_depth, depth_pending;
    int64_t t_video, t_out;
} kinect_src_t;

static const char udev_kinect[] =
    "add /etc/udev/rules.d/51-kinect.rules with SUBSYSTEM==\"usb\", ATTR{idVendor}==\"045e\", "
    "ATTR{idProduct}==\"02ae\", MODE=\"0666\" (and 02b0, 02ad for the motor and audio), then "
    "unplug the Kinect once";

static void on_video(void *user, const uint8_t *rgb)
{
    kinect_src_t *s = user;
    memcpy(s->rgb_in, rgb, (size_t)KW * KH * 3);
    s->have_video = 1;
    s->t_video = capture_clock_now_us(s->clock);
}

static void on_depth(void *user, const uint16_t *mm)
{
    kinect_src_t *s = user;
    memcpy(s->depth_in, mm, (size_t)KW * KH * 2);
    s->have_depth = 1;
}

static int kinect_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    kinect_src_t *s = self;
    memset(it, 0, sizeof *it);
    it->width = KW, it->height = KH, it->fx = it->fy = s->f, it->cx = KW / 2.0f, it->cy = KH / 2.0f;
    if (s->depth_pending) {
        /* the depth of the pair shares the colour frame's time (one video.txt line) */
        s->depth_pending = 0;
        it->kind = CAPTURE_DEPTH, it->t_us = s->t_out, it->depth_mm = s->depth;
        return 1;
    }
    int64_t start = capture_clock_now_us(s->clock);
    while (!(s->have_video && s->have_depth)) {
        int rc = s->sys->process_events(s->ctx, 100);
        if (rc < 0)
            return err_fail(err, errsz, CAPTURE_EDISCONNECT, "Kinect #%d was disconnected "
                            "(USB error %d); frames up to here were kept", s->index, rc);
        if (capture_clock_now_us(s->clock) - start > FRAME_TIMEOUT_US)
            return err_fail(err, errsz, CAPTURE_EDISCONNECT, "Kinect #%d sent no frame pair "
                            "for 2 s (disconnected, or its mains adapter unplugged?)", s->index);
    }
    s->have_video = s->have_depth = 0;
    memcpy(s->rgb, s->rgb_in, (size_t)KW * KH * 3);
    memcpy(s->depth, s->depth_in, (size_t)KW * KH * 2);
    s->t_out = s->t_video;
    s->depth_pending = 1;
    it->kind = CAPTURE_COLOR, it->t_us = s->t_out, it->rgb = s->rgb;
    return 1;
}

static void kinect_close(void *self)
{
    kinect_src_t *s = self;
    if (s->started)
        s->sys->stop(s->dev);
    if (s->dev)
        s->sys->close(s->dev);
    if (s->ctx)
        s->sys->shutdown(s->ctx);
    free(s->rgb_in), free(s->rgb), free(s->depth_in), free(s->depth);
    free(s);
}

static const capture_source_ops_t kinect_ops = {kinect_next, kinect_close, NULL};

int capture_open_kinect(const capture_env_t *env, int index, const capture_opts_t *o,
                        capture_source_t **out, char *err, size_t errsz)
{
    (void)o;
    const capture_freenect_sys_t *sys = env->freenect;
    kinect_src_t *s = calloc(1, sizeof *s);
    if (!s)
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    s->sys = sys, s->clock = &env->clock, s->index = index;
    int rc;
    size_t px = (size_t)KW * KH;
    s->rgb_in = malloc(px * 3), s->rgb = malloc(px * 3);
    s->depth_in = malloc(px * 2), s->depth = malloc(px * 2);
    if (!s->rgb_in || !s->rgb || !s->depth_in || !s->depth) {
        rc = err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
        goto fail;
    }
    if (sys->init(&s->ctx) < 0) {
        s->ctx = NULL;
        rc = err_fail(err, errsz, CAPTURE_EIO, "cannot initialise libfreenect (libusb); use "
                      "--replay DIR");
        goto fail;
    }
    int n = sys->num_devices(s->ctx);
    if (n <= index) {
        rc = n <= 0 ? err_fail(err, errsz, CAPTURE_ENOTFOUND, "no Kinect found (plugged in, "
                               "with its mains adapter? `lsusb | grep 045e:02ae`); --list shows "
                               "other devices, --replay DIR replays a recording")
                    : err_fail(err, errsz, CAPTURE_ENOTFOUND, "no Kinect #%d: %d found "
                               "(kinect:0 to kinect:%d)", index, n, n - 1);
        goto fail;
    }
    int acc = sys->usb_access(index);
    if (acc == -EACCES || acc == -EPERM) {
        rc = err_fail(err, errsz, CAPTURE_EPERM, "no permission to open Kinect #%d: %s", index,
                      udev_kinect);
        goto fail;
    }
    if (acc == -EBUSY) {
        rc = err_fail(err, errsz, CAPTURE_EBUSY, "Kinect #%d is busy: another program or the "
                      "gspca_kinect driver holds it (close it, or sudo modprobe -r gspca_kinect)",
                      index);
        goto fail;
    }
    if (sys->open(s->ctx, &s->dev, index) < 0) {
        s->dev = NULL;
        rc = err_fail(err, errsz, CAPTURE_EBUSY, "cannot open Kinect #%d (in use by another "
                      "program? if not, %s)", index, udev_kinect);
        goto fail;
    }
    if (sys->focal_px(s->dev, &s->f) < 0 || !(s->f > 100 && s->f < 2000))
        s->f = 0; /* unknown: downstream falls back on its default camera */
    if (sys->start(s->dev, on_video, on_depth, s) < 0) {
        rc = err_fail(err, errsz, CAPTURE_EIO, "Kinect #%d would not start its colour and "
                      "depth streams (USB 2 port? unplug and replug it)", index);
        goto fail;
    }
    s->started = 1;
    char name[64];
    snprintf(name, sizeof name, "Kinect #%d", index);
    if (!(*out = capture_source_new(&kinect_ops, s, name)))
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    return CAPTURE_OK;
fail:
    kinect_close(s);
    return rc;
}

int capture_list_kinect(const capture_env_t *env, char *buf, size_t bufsz, size_t *used)
{
    const capture_freenect_sys_t *sys = env->freenect;
    void *ctx;
    if (sys->init(&ctx) < 0)
        return 0;
    int n = sys->num_devices(ctx);
    for (int i = 0; i < n; i++) {
        char serial[64] = "";
        sys->serial(ctx, i, serial, sizeof serial);
        int acc = sys->usb_access(i);
        const char *note = acc == -EACCES ? " (no permission: --device kinect names the udev rule)"
                           : acc == -EBUSY  ? " (busy)"
                                            : "";
        capture_list_append(buf, bufsz, used, "kinect:%d  Kinect for Xbox 360%s%s%s\n", i,
                            serial[0] ? ", serial " : "", serial, note);
    }
    sys->shutdown(ctx);
    return n > 0 ? n : 0;
}
