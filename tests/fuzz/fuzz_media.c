/* libFuzzer target: video and audio through lib/media (FFmpeg demux + decode, the frame-size
 * budget, timestamp repair, resampling) on arbitrary file bytes. Bounded work per input: a few
 * frames and a second of audio. Frames it returns must fit the image budget and their times
 * must increase; nothing FFmpeg says may reach stderr (its log is captured). */
// fuzz-link: lib/media/media.c lib/image/png_read.c lib/image/jpeg_read.c -lpng -ljpeg -lavformat -lavcodec -lswscale -lswresample -lavutil
// fuzz-max-len: 262144
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fuzz_support.h"
#include "media/media.h"

#define FUZZ_MAX_PIXELS (1920u * 1080u)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[64];
    int fd = fuzz_memfd(data, size, path, sizeof path); /* no disk file per input */
    if (fd < 0)
        return 0;
    char err[256];
    int which = size ? data[size - 1] % 3 : 0; /* video, audio or both */
    /* A full-HD picture budget (the largest a camera gives us) instead of a whole COLOR frame:
     * the same code, but a damaged header claiming 4000x4000 is refused before FFmpeg's 16-22
     * MB buffers exist (0.4 s an input otherwise, a long run's slowest; issue 12, session
     * 18). Larger pictures: lib/media's budget tests (test_media). */
    media_opts_t o = {which != 1, which != 0, FUZZ_MAX_PIXELS};
    media_t *m = media_open(path, &o, err, sizeof err);
    if (m) {
        media_video_t v;
        int64_t last = INT64_MIN;
        for (int k = 0; o.want_video && k < 8 && media_video_next(m, &v, err, sizeof err) == 1; k++) {
            if ((long long)v.width * v.height > FUZZ_MAX_PIXELS || v.t_us <= last)
                abort();
            last = v.t_us;
            unsigned s = 0;
            for (size_t i = 0; i < (size_t)v.width * v.height * 3; i += 97)
                s += v.rgb[i];
            (void)s;
        }
        float buf[4000];
        int64_t t;
        long n, total = 0;
        while (o.want_audio && total < 16000 &&
               (n = media_audio_next(m, buf, 4000, &t, err, sizeof err)) > 0) {
            for (long i = 0; i < n; i++)
                if (!isfinite(buf[i]))
                    abort();
            total += n;
        }
        media_close(m);
    }
    close(fd);
    return 0;
}
