#include "audio_file.h"

#include <fcntl.h>
#include <math.h>
#include <sndfile.h>
#include <soxr.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "util/err.h"

#define SRC_BLOCK 4096 /* source frames per libsndfile read */

struct audio_file {
    SNDFILE *sf;
    SF_INFO info;
    int channel;
    soxr_t soxr;               /* NULL when the source is already 16 kHz */
    float *interleaved;        /* SRC_BLOCK * channels */
    float *mono;               /* SRC_BLOCK mono source samples */
    size_t mono_len, mono_pos; /* unconsumed mono samples */
    uint64_t src_index;        /* source frames read so far (for messages) */
    int src_done, drained;
    /* in-memory files */
    const unsigned char *mem;
    sf_count_t mem_len, mem_pos;
};

/* libsndfile decodes MPEG audio through libmpg123, which prints its own notes and errors
 * ("Illegal Audio-MPEG-Header ...", "Trying to resync...") straight to stderr, hundreds of lines
 * on a damaged or non-audio file, with no hook in libsndfile to route them; our programs'
 * stderr is one line per error (issue 12). So fd 2 points at /dev/null while libsndfile probes
 * a file (sf_open tries MPEG last, on what no other format claims) and, for MPEG files only,
 * while it decodes. A WAV or FLAC file is read with stderr untouched. The window is process-
 * wide: opening happens before a program starts its threads (lib/capture, lib/recording). */
static int stderr_mute(void)
{
    fflush(stderr);
    int saved = dup(STDERR_FILENO);
    int nul = open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved < 0 || nul < 0 || dup2(nul, STDERR_FILENO) < 0) {
        if (saved >= 0)
            close(saved);
        if (nul >= 0)
            close(nul);
        return -1; /* cannot mute: the library's lines get through, nothing else changes */
    }
    close(nul);
    return saved;
}

static void stderr_unmute(int saved)
{
    if (saved < 0)
        return;
    dup2(saved, STDERR_FILENO);
    close(saved);
}

static int is_mpeg(const audio_file_t *a)
{
    return (a->info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_MPEG;
}

static sf_count_t vio_len(void *u) { return ((audio_file_t *)u)->mem_len; }
static sf_count_t vio_seek(sf_count_t off, int whence, void *u)
{
    audio_file_t *a = u;
    sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? a->mem_pos : a->mem_len;
    sf_count_t p = base + off;
    if (p < 0 || p > a->mem_len)
        return -1;
    return a->mem_pos = p;
}
static sf_count_t vio_read(void *ptr, sf_count_t n, void *u)
{
    audio_file_t *a = u;
    if (n > a->mem_len - a->mem_pos)
        n = a->mem_len - a->mem_pos;
    if (n > 0)
        memcpy(ptr, a->mem + a->mem_pos, (size_t)n);
    a->mem_pos += n;
    return n;
}
static sf_count_t vio_write(const void *p, sf_count_t n, void *u) { (void)p; (void)n; (void)u; return 0; }
static sf_count_t vio_tell(void *u) { return ((audio_file_t *)u)->mem_pos; }

static audio_file_t *finish_open(audio_file_t *a, const char *name, const audio_file_opts_t *o,
                                 char *err, size_t errsz)
{
    if (!a->sf) {
        /* libsndfile's last probe (MPEG) leaves "File does not exist or is not a regular file"
         * for any bytes no format claims, even a regular file: say what it means there */
        struct stat st;
        const char *why = sf_strerror(NULL);
        if (strstr(why, "does not exist") && (a->mem || (strcmp(name, "stdin") &&
                                                         !stat(name, &st) && S_ISREG(st.st_mode))))
            why = "not in any audio format libsndfile knows";
        err_set(err, errsz, "cannot read '%s': %s (want a WAV, FLAC or other libsndfile format)",
                name, why);
        free(a);
        return NULL;
    }
    int ch = a->info.channels;
    if (ch < 1 || ch > 256 || a->info.samplerate < 1000 || a->info.samplerate > 768000) {
        err_set(err, errsz, "'%s' has %d channels at %d Hz; want 1-256 channels, 1-768 kHz", name,
                ch, a->info.samplerate);
        goto fail;
    }
    /* A header with no samples, or promising more than the file holds (a cut download or
     * recording: libsndfile then reads what is there and notes "should be" in its log), is
     * bad data, not a short success. */
    if (a->info.frames == 0) {
        err_set(err, errsz, "'%s' has no audio samples (only a header?)", name);
        goto fail;
    }
    char log[2048] = "";
    sf_command(a->sf, SFC_GET_LOG_INFO, log, sizeof log);
    for (const char *cut = strstr(log, "should be"); cut; cut = strstr(cut + 1, "should be")) {
        const char *line = cut;
        while (line > log && line[-1] != '\n')
            line--;
        /* "data : 16000 (should be 2956)": the RIFF size line alone is often wrong harmlessly,
         * and a streamed WAV (sox ... -t wav -) says 0 or 0xffffffff: not a promise */
        if (!strncmp(line, "data : ", 7) && strncmp(line + 7, "0 ", 2) &&
            strncmp(line + 7, "0xffffffff", 10) &&
            (a->info.format & SF_FORMAT_TYPEMASK) == SF_FORMAT_WAV) {
            err_set(err, errsz, "'%s' is truncated: its header promises more audio than the file "
                    "holds (a cut copy or recording?)", name);
            goto fail;
        }
    }
    a->channel = o ? o->channel : -1;
    if (a->channel >= ch) {
        err_set(err, errsz, "--channel %d but '%s' has %d channel%s (0-based)", a->channel, name,
                ch, ch == 1 ? "" : "s");
        goto fail;
    }
    a->interleaved = malloc(sizeof(float) * SRC_BLOCK * (size_t)ch);
    a->mono = malloc(sizeof(float) * SRC_BLOCK);
    if (!a->interleaved || !a->mono) {
        err_set(err, errsz, "out of memory");
        goto fail;
    }
    if (a->info.samplerate != AUDIO_PIPE_RATE) {
        soxr_error_t e;
        soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
        soxr_quality_spec_t q = soxr_quality_spec(SOXR_HQ, 0);
        a->soxr = soxr_create(a->info.samplerate, AUDIO_PIPE_RATE, 1, &e, &io, &q, NULL);
        if (!a->soxr) {
            err_set(err, errsz, "cannot resample %d Hz to 16 kHz: %s", a->info.samplerate, e);
            goto fail;
        }
    }
    return a;
fail:
    audio_file_close(a);
    return NULL;
}

audio_file_t *audio_file_open(const char *path, const audio_file_opts_t *o, char *err, size_t errsz)
{
    audio_file_t *a = calloc(1, sizeof *a);
    if (!a) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    int muted = stderr_mute();
    if (!strcmp(path, "-"))
        a->sf = sf_open_fd(STDIN_FILENO, SFM_READ, &a->info, 0);
    else
        a->sf = sf_open(path, SFM_READ, &a->info);
    stderr_unmute(muted);
    return finish_open(a, strcmp(path, "-") ? path : "stdin", o, err, errsz);
}

audio_file_t *audio_file_open_memory(const void *data, size_t len, const audio_file_opts_t *o,
                                     char *err, size_t errsz)
{
    audio_file_t *a = calloc(1, sizeof *a);
    if (!a) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    static SF_VIRTUAL_IO vio = {vio_len, vio_seek, vio_read, vio_write, vio_tell};
    a->mem = data;
    a->mem_len = (sf_count_t)len;
    int muted = stderr_mute();
    a->sf = sf_open_virtual(&vio, SFM_READ, &a->info, a);
    stderr_unmute(muted);
    return finish_open(a, "memory", o, err, errsz);
}

void audio_file_close(audio_file_t *a)
{
    if (!a)
        return;
    if (a->sf)
        sf_close(a->sf);
    if (a->soxr)
        soxr_delete(a->soxr);
    free(a->interleaved);
    free(a->mono);
    free(a);
}

/* Refill a->mono from the file. Returns frames read (0 at end) or -1. */
static long refill(audio_file_t *a, char *err, size_t errsz)
{
    int ch = a->info.channels;
    int muted = is_mpeg(a) ? stderr_mute() : -1;
    sf_count_t n = sf_readf_float(a->sf, a->interleaved, SRC_BLOCK);
    stderr_unmute(muted);
    if (n < 0 || (n == 0 && sf_error(a->sf) != SF_ERR_NO_ERROR)) {
        err_set(err, errsz, "read error at sample %llu: %s", (unsigned long long)a->src_index,
                sf_strerror(a->sf));
        return -1;
    }
    for (sf_count_t i = 0; i < n; i++) {
        const float *fr = a->interleaved + (size_t)i * (size_t)ch;
        float v;
        if (a->channel >= 0) {
            v = fr[a->channel];
        } else {
            double s = 0;
            for (int c = 0; c < ch; c++)
                s += fr[c];
            v = (float)(s / ch);
        }
        /* Float files can legitimately exceed full scale a little; a thousand times over is
         * a corrupt file, and would overflow the resampler into infinities. */
        if (!isfinite(v) || fabsf(v) > AUDIO_MAX_ABS_SAMPLE) {
            err_set(err, errsz, "sample %llu is %s; the file is corrupt",
                    (unsigned long long)(a->src_index + (uint64_t)i),
                    isfinite(v) ? "over 1000x full scale" : "NaN or infinite");
            return -1;
        }
        a->mono[i] = v;
    }
    a->src_index += (uint64_t)n;
    a->mono_len = (size_t)n;
    a->mono_pos = 0;
    return (long)n;
}

long audio_file_read(audio_file_t *a, float *out, size_t max, char *err, size_t errsz)
{
    size_t got = 0;
    while (got < max) {
        if (a->mono_pos == a->mono_len && !a->src_done) {
            long n = refill(a, err, errsz);
            if (n < 0)
                return -1;
            if (n == 0)
                a->src_done = 1;
        }
        size_t avail = a->mono_len - a->mono_pos;
        if (!a->soxr) {
            if (avail == 0)
                break; /* source done */
            size_t take = avail < max - got ? avail : max - got;
            memcpy(out + got, a->mono + a->mono_pos, take * sizeof(float));
            a->mono_pos += take;
            got += take;
            continue;
        }
        if (a->drained)
            break;
        size_t idone = 0, odone = 0;
        /* A NULL input tells soxr the source has ended: it then flushes its tail. */
        soxr_error_t e = soxr_process(a->soxr, avail || !a->src_done ? a->mono + a->mono_pos : NULL,
                                      avail, &idone, out + got, max - got, &odone);
        if (e) {
            err_set(err, errsz, "resampler failed: %s", e);
            return -1;
        }
        for (size_t i = 0; i < odone; i++)
            if (!isfinite(out[got + i])) {
                err_set(err, errsz,
                        "resampler produced a non-finite sample near source sample %llu",
                        (unsigned long long)a->src_index);
                return -1;
            }
        a->mono_pos += idone;
        got += odone;
        if (a->src_done && avail == 0 && odone == 0)
            a->drained = 1;
    }
    return (long)got;
}
