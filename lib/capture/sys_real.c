/* The real system layers behind the capture backends: libc for V4L2, alsa-lib, libfreenect
 * (and libusb for the permission/busy probe). Nothing here is reachable without hardware
 * beyond listing (empty) and opening (not found); the logic above it runs through fake.c. */
#include <alsa/asoundlib.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <libfreenect.h>
#include <libfreenect_registration.h>
#include <libusb.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "capture/capture.h"
#include "capture/freenect_sys.h"

/* ---- V4L2: plain system calls ---- */

static int v_open(const char *path, int flags) { return open(path, flags); }
static int v_close(int fd) { return close(fd); }
static int v_ioctl(int fd, unsigned long req, void *arg) { return ioctl(fd, req, arg); }
static void *v_mmap(void *a, size_t len, int prot, int flags, int fd, long off)
{
    return mmap(a, len, prot, flags, fd, (off_t)off);
}
static int v_munmap(void *a, size_t len) { return munmap(a, len); }
static int v_poll(struct pollfd *fds, unsigned long n, int t) { return poll(fds, (nfds_t)n, t); }

static int cmp_video(const void *a, const void *b)
{
    const char *x = a, *y = b;
    size_t lx = strlen(x), ly = strlen(y);
    return lx != ly ? (lx < ly ? -1 : 1) : strcmp(x, y); /* video2 before video10 */
}

static int v_list(char (*paths)[64], int max)
{
    DIR *d = opendir("/dev");
    if (!d)
        return 0;
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < max)
        if (!strncmp(e->d_name, "video", 5) && e->d_name[5] >= '0' && e->d_name[5] <= '9')
            snprintf(paths[n++], 64, "/dev/%.50s", e->d_name);
    closedir(d);
    qsort(paths, (size_t)n, sizeof *paths, cmp_video);
    return n;
}

static const capture_v4l2_sys_t v4l2_real = {v_open, v_close, v_ioctl, v_mmap, v_munmap, v_poll,
                                             v_list, NULL};

/* ---- ALSA ---- */

/* alsa-lib prints its own errors to stderr by default; ours are one line. */
static void alsa_silent(const char *file, int line, const char *fn, int err, const char *fmt, ...)
{
    (void)file, (void)line, (void)fn, (void)err, (void)fmt;
}

static int a_open(void **pcm, const char *name)
{
    snd_lib_error_set_handler(alsa_silent);
    return snd_pcm_open((snd_pcm_t **)pcm, name, SND_PCM_STREAM_CAPTURE, 0);
}
static int a_set_params(void *pcm, unsigned rate, unsigned ch, unsigned latency_us)
{
    return snd_pcm_set_params(pcm, SND_PCM_FORMAT_S16_LE, SND_PCM_ACCESS_RW_INTERLEAVED, ch,
                              rate, 1, latency_us);
}
static long a_readi(void *pcm, int16_t *buf, unsigned long n) { return snd_pcm_readi(pcm, buf, n); }
static int a_delay(void *pcm, long *frames)
{
    snd_pcm_sframes_t d = 0;
    int rc = snd_pcm_delay(pcm, &d);
    *frames = (long)d;
    return rc;
}
static int a_recover(void *pcm, int err) { return snd_pcm_recover(pcm, err, 1); }
static int a_close(void *pcm) { return snd_pcm_close(pcm); }

static int a_list(char (*ids)[32], char (*names)[96], int max)
{
    snd_lib_error_set_handler(alsa_silent);
    int card = -1, n = 0;
    while (n < max && snd_card_next(&card) == 0 && card >= 0) {
        char hw[32], *name = NULL;
        snprintf(hw, sizeof hw, "hw:%d", card);
        snd_ctl_t *ctl;
        if (snd_ctl_open(&ctl, hw, 0) < 0)
            continue;
        /* a card counts when it has a capture pcm */
        int dev = -1, has_capture = 0;
        while (!has_capture && snd_ctl_pcm_next_device(ctl, &dev) == 0 && dev >= 0) {
            snd_pcm_info_t *info;
            snd_pcm_info_alloca(&info);
            snd_pcm_info_set_device(info, (unsigned)dev);
            snd_pcm_info_set_stream(info, SND_PCM_STREAM_CAPTURE);
            has_capture = snd_ctl_pcm_info(ctl, info) == 0;
        }
        snd_ctl_close(ctl);
        if (!has_capture)
            continue;
        snd_card_get_name(card, &name);
        snprintf(ids[n], 32, "%s", hw);
        snprintf(names[n], 96, "%s", name ? name : "sound card");
        free(name);
        n++;
    }
    return n;
}

static const capture_alsa_sys_t alsa_real = {a_open, a_set_params, a_readi, a_delay, a_recover,
                                             a_close, a_list, NULL};

/* ---- libfreenect ---- */

typedef struct {
    capture_kinect_video_cb vcb;
    capture_kinect_depth_cb dcb;
    void *user;
    uint8_t *rgb;
    uint16_t *depth;
} fn_user_t;

static int f_init(void **ctx)
{
    freenect_context *c;
    if (freenect_init(&c, NULL) < 0)
        return -1;
    freenect_set_log_level(c, FREENECT_LOG_FATAL);
    freenect_select_subdevices(c, FREENECT_DEVICE_CAMERA);
    *ctx = c;
    return 0;
}
static void f_shutdown(void *ctx) { freenect_shutdown(ctx); }
static int f_num(void *ctx) { return freenect_num_devices(ctx); }
static void f_serial(void *ctx, int index, char *buf, size_t n)
{
    struct freenect_device_attributes *list, *a;
    buf[0] = 0;
    int k = freenect_list_device_attributes(ctx, &list);
    a = list;
    for (int i = 0; i < k && a; i++, a = a->next)
        if (i == index && a->camera_serial)
            snprintf(buf, n, "%s", a->camera_serial);
    if (k >= 0)
        freenect_free_device_attributes(list);
}

/* Open the index-th Kinect camera (045e:02ae) with libusb and claim its interface, to tell
 * "no permission" from "busy" before libfreenect, which reports both as -1. */
static int f_usb_access(int index)
{
    libusb_context *u;
    if (libusb_init(&u))
        return -EIO;
    libusb_device **list;
    ssize_t n = libusb_get_device_list(u, &list);
    int rc = -ENOENT, k = 0;
    for (ssize_t i = 0; i < n; i++) {
        struct libusb_device_descriptor d;
        if (libusb_get_device_descriptor(list[i], &d) || d.idVendor != 0x045e ||
            (d.idProduct != 0x02ae && d.idProduct != 0x02bf) || k++ != index)
            continue;
        libusb_device_handle *h;
        int e = libusb_open(list[i], &h);
        if (e == LIBUSB_ERROR_ACCESS) {
            rc = -EACCES;
        } else if (e) {
            rc = -EIO;
        } else {
            if (libusb_kernel_driver_active(h, 0) == 1)
                rc = -EBUSY;
            else if ((e = libusb_claim_interface(h, 0)) == LIBUSB_ERROR_BUSY)
                rc = -EBUSY;
            else if (e == LIBUSB_ERROR_ACCESS)
                rc = -EACCES;
            else {
                rc = 0;
                if (!e)
                    libusb_release_interface(h, 0);
            }
            libusb_close(h);
        }
        break;
    }
    if (n >= 0)
        libusb_free_device_list(list, 1);
    libusb_exit(u);
    return rc;
}

static int f_open(void *ctx, void **dev, int index)
{
    return freenect_open_device(ctx, (freenect_device **)dev, index);
}
static void f_close(void *dev)
{
    fn_user_t *u = freenect_get_user(dev);
    freenect_close_device(dev);
    if (u) {
        free(u->rgb), free(u->depth);
        free(u);
    }
}
static void f_video_cb(freenect_device *dev, void *data, uint32_t ts)
{
    (void)ts;
    fn_user_t *u = freenect_get_user(dev);
    u->vcb(u->user, data);
}
static void f_depth_cb(freenect_device *dev, void *data, uint32_t ts)
{
    (void)ts;
    fn_user_t *u = freenect_get_user(dev);
    u->dcb(u->user, data);
}
static int f_start(void *dev, capture_kinect_video_cb vcb, capture_kinect_depth_cb dcb, void *user)
{
    fn_user_t *u = calloc(1, sizeof *u);
    if (!u)
        return -1;
    u->vcb = vcb, u->dcb = dcb, u->user = user;
    u->rgb = malloc(640 * 480 * 3), u->depth = malloc(640 * 480 * 2);
    freenect_set_user(dev, u);
    if (!u->rgb || !u->depth ||
        freenect_set_video_mode(dev, freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM,
                                                              FREENECT_VIDEO_RGB)) < 0 ||
        freenect_set_depth_mode(dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM,
                                                              FREENECT_DEPTH_REGISTERED)) < 0)
        return -1;
    freenect_set_video_buffer(dev, u->rgb);
    freenect_set_depth_buffer(dev, u->depth);
    freenect_set_video_callback(dev, f_video_cb);
    freenect_set_depth_callback(dev, f_depth_cb);
    if (freenect_start_video(dev) < 0 || freenect_start_depth(dev) < 0)
        return -1;
    return 0;
}
static void f_stop(void *dev)
{
    freenect_stop_video(dev);
    freenect_stop_depth(dev);
}
static int f_process(void *ctx, int timeout_ms)
{
    struct timeval tv = {timeout_ms / 1000, (timeout_ms % 1000) * 1000};
    return freenect_process_events_timeout(ctx, &tv);
}
/* libfreenect's registration model: a VGA pixel on the zero plane at reference_distance mm is
 * 2 * reference_pixel_size mm wide (the sensor is SXGA), so f = distance / (2 * size). */
static int f_focal(void *dev, float *f)
{
    freenect_registration r = freenect_copy_registration(dev);
    double d = r.zero_plane_info.reference_distance, px = r.zero_plane_info.reference_pixel_size;
    freenect_destroy_registration(&r);
    if (!(d > 0 && px > 0))
        return -1;
    *f = (float)(d / (2.0 * px));
    return 0;
}

static const capture_freenect_sys_t freenect_real = {
    f_init, f_shutdown, f_num, f_serial, f_usb_access, f_open, f_close, f_start, f_stop,
    f_process, f_focal, NULL};

capture_env_t capture_env_real(void)
{
    capture_env_t e = {&v4l2_real, &alsa_real, &freenect_real, capture_clock_real(), NULL};
    return e;
}
