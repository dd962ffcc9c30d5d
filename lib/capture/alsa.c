/* ALSA microphones: 16 kHz mono 16-bit capture (alsa-lib's plug layer converts what the card
 * has: the Kinect's 4-channel array, a USB headset, a laptop's codec), stamped on the capture
 * clock by the drift estimator. Every alsa-lib call goes through env->alsa. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "util/err.h"

#define RATE CAPTURE_AUDIO_RATE

typedef struct {
    const capture_alsa_sys_t *sys;
    const capture_clock_t *clock;
    void *pcm;
    char name[96];
    int16_t *raw;
    float *buf;
    long chunk;
    uint64_t pos; /* samples read so far */
    capture_drift_t drift;
    long overruns;
} alsa_src_t;

static const char udev_audio[] =
    "add yourself to group audio (sudo usermod -aG audio $USER, then log in again) or add the "
    "udev rule SUBSYSTEM==\"sound\", MODE=\"0666\" to /etc/udev/rules.d/70-avface.rules";

static int pcm_error(int e, const char *name, const char *what, char *err, size_t errsz)
{
    if (e < 0)
        e = -e;
    switch (e) {
    case ENOENT:
    case ENXIO:
    case EINVAL:
        return err_fail(err, errsz, CAPTURE_ENOTFOUND, "no ALSA capture device '%s' (`arecord "
                        "-l` lists cards: use alsa:hw:N or alsa:default; kinect-grab --list)",
                        name);
    case EACCES:
    case EPERM:
        return err_fail(err, errsz, CAPTURE_EPERM, "no permission to open microphone '%s': %s",
                        name, udev_audio);
    case EBUSY:
        return err_fail(err, errsz, CAPTURE_EBUSY, "microphone '%s' is busy: another program "
                        "holds it (a sound server? try alsa:default or alsa:pulse)", name);
    case ENODEV:
    case ESTRPIPE:
        return err_fail(err, errsz, CAPTURE_EDISCONNECT, "microphone '%s' was disconnected "
                        "(%s)", name, what);
    default:
        return err_fail(err, errsz, CAPTURE_EIO, "microphone '%s': %s failed: %s", name, what,
                        strerror(e));
    }
}

static int alsa_next(void *self, capture_item_t *it, char *err, size_t errsz)
{
    alsa_src_t *s = self;
    long got = 0;
    while (got < s->chunk) {
        long n = s->sys->readi(s->pcm, s->raw + got, (unsigned long)(s->chunk - got));
        if (n == -EPIPE) { /* overrun: samples were lost; the drift fit re-anchors on them */
            s->overruns++;
            if (s->sys->recover(s->pcm, (int)n) < 0)
                return pcm_error((int)n, s->name, "recovering from an overrun", err, errsz);
            capture_drift_init(&s->drift, RATE);
            continue;
        }
        if (n == -EAGAIN || n == -EINTR)
            continue;
        if (n < 0)
            return pcm_error((int)n, s->name, "reading", err, errsz);
        if (n == 0)
            return err_fail(err, errsz, CAPTURE_EDISCONNECT, "microphone '%s' stopped "
                            "delivering samples", s->name);
        got += n;
    }
    /* The last sample read was captured "delay" samples before now. */
    long delay = 0;
    if (s->sys->delay(s->pcm, &delay) < 0 || delay < 0)
        delay = 0;
    int64_t end = capture_clock_now_us(s->clock) - (int64_t)delay * 1000000 / RATE;
    int64_t t = capture_drift_stamp(&s->drift, s->pos, (uint32_t)got, end);
    for (long i = 0; i < got; i++)
        s->buf[i] = (float)s->raw[i] / 32768.0f;
    s->pos += (uint64_t)got;
    memset(it, 0, sizeof *it);
    it->kind = CAPTURE_AUDIO, it->t_us = t, it->samples = s->buf, it->n_samples = (uint32_t)got;
    return 1;
}

static void alsa_close(void *self)
{
    alsa_src_t *s = self;
    if (s->pcm)
        s->sys->close(s->pcm);
    free(s->raw), free(s->buf);
    free(s);
}

static int alsa_warning(void *self, char *buf, size_t bufsz)
{
    alsa_src_t *s = self;
    if (!s->overruns)
        return 0;
    snprintf(buf, bufsz, "microphone '%s': %ld overrun%s lost samples (the pipe was read too "
             "slowly)", s->name, s->overruns, s->overruns == 1 ? "" : "s");
    return 1;
}

static const capture_source_ops_t alsa_ops = {alsa_next, alsa_close, alsa_warning};

int capture_open_alsa(const capture_env_t *env, const char *name, const capture_opts_t *o,
                      capture_source_t **out, char *err, size_t errsz)
{
    alsa_src_t *s = calloc(1, sizeof *s);
    if (!s)
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    s->sys = env->alsa, s->clock = &env->clock, s->chunk = o->audio_chunk;
    snprintf(s->name, sizeof s->name, "%s", name);
    capture_drift_init(&s->drift, RATE);
    s->raw = malloc(sizeof *s->raw * (size_t)s->chunk);
    s->buf = malloc(sizeof *s->buf * (size_t)s->chunk);
    int rc;
    if (!s->raw || !s->buf) {
        rc = err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
        goto fail;
    }
    /* A bare card number or hw:N goes through the plug layer, which converts rate/channels. */
    char dev[128];
    if (!strncmp(name, "hw:", 3))
        snprintf(dev, sizeof dev, "plug%s", name);
    else
        snprintf(dev, sizeof dev, "%s", name);
    if ((rc = s->sys->open(&s->pcm, dev)) < 0) {
        s->pcm = NULL;
        rc = pcm_error(rc, name, "open", err, errsz);
        goto fail;
    }
    /* alsa-lib's set_params makes the period a quarter of the buffer: a buffer of four chunks
     * lets readi return each chunk as soon as it is complete (a 100 ms buffer delivered the
     * sound in 25 ms bursts), at least 20 ms. A reader that falls behind by more than the
     * buffer loses samples (an overrun, counted): live capture reads the card on a thread of
     * its own (capture_prefetch_new) with a deep queue behind it. */
    long chunk_us = s->chunk * 1000000L / RATE;
    unsigned buffer_us = (unsigned)(4 * chunk_us < 20000 ? 20000 : 4 * chunk_us);
    if ((rc = s->sys->set_params(s->pcm, RATE, 1, buffer_us)) < 0) {
        rc = pcm_error(rc, name, "setting 16 kHz mono S16", err, errsz);
        goto fail;
    }
    char label[160];
    snprintf(label, sizeof label, "microphone %s", name);
    if (!(*out = capture_source_new(&alsa_ops, s, label)))
        return err_fail(err, errsz, CAPTURE_ENOMEM, "out of memory");
    return CAPTURE_OK;
fail:
    alsa_close(s);
    return rc;
}

int capture_list_alsa(const capture_env_t *env, char *buf, size_t bufsz, size_t *used)
{
    char ids[32][32], names[32][96];
    int n = env->alsa->list(ids, names, 32);
    for (int i = 0; i < n; i++) {
        capture_list_append(buf, bufsz, used, "alsa:%s  %s (microphone)\n", ids[i], names[i]);
    }
    return n;
}
