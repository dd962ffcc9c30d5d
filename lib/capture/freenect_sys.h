/* The libfreenect calls of the Kinect backend, as an ops table (capture.h: the real one in
 * sys_real.c, a fake in fake.c). Handles are opaque; each op is one or a few libfreenect
 * (or, for usb_access, libusb) calls. Negative returns are errors; usb_access returns 0 or a
 * negative errno (EACCES: no permission, EBUSY: a driver or program holds it, ENOENT). */
#ifndef AVFACE_CAPTURE_FREENECT_SYS_H
#define AVFACE_CAPTURE_FREENECT_SYS_H

#include <stddef.h>
#include <stdint.h>

typedef void (*capture_kinect_video_cb)(void *user, const uint8_t *rgb);
typedef void (*capture_kinect_depth_cb)(void *user, const uint16_t *mm);

struct capture_freenect_sys {
    int (*init)(void **ctx);
    void (*shutdown)(void *ctx);
    int (*num_devices)(void *ctx);
    /* the camera serial of device index into buf (empty when unknown) */
    void (*serial)(void *ctx, int index, char *buf, size_t bufsz);
    int (*usb_access)(int index);
    int (*open)(void *ctx, void **dev, int index);
    void (*close)(void *dev);
    /* 640x480 RGB and depth registered to it in mm, both streams started, callbacks set */
    int (*start)(void *dev, capture_kinect_video_cb vcb, capture_kinect_depth_cb dcb, void *user);
    void (*stop)(void *dev);
    int (*process_events)(void *ctx, int timeout_ms);
    /* focal length in 640x480 pixels from the device's registration (zero plane) data */
    int (*focal_px)(void *dev, float *f);
    void *user;
};

#endif
