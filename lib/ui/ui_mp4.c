/* The MP4 writer of lib/ui (ui.h): pictures streamed to an ffmpeg process (H.264 into a
 * temporary Matroska file, which can be written as it grows), sound to a raw float file, and
 * both muxed into the MP4 at the end. Running the ffmpeg program keeps this file free of the
 * libav* encoder API and its version differences; Debian's ffmpeg is a dependency already. */
#include "ui.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "util/err.h"

#define UI_MP4_RATE 16000

struct ui_mp4 {
    char path[PATH_MAX], video[PATH_MAX + 16], audio[PATH_MAX + 16], log[PATH_MAX + 16];
    int width, height;
    pid_t pid;
    int pipe_fd;
    FILE *audio_fp;
    int64_t audio_at; /* samples written to the sound file so far */
};

/* The ffmpeg log's first line (its error) into err, after prefix. */
static int fail_log(const ui_mp4_t *m, char *err, size_t errsz, const char *prefix)
{
    char line[400] = "";
    FILE *fp = fopen(m->log, "r");
    if (fp) {
        if (!fgets(line, sizeof line, fp))
            line[0] = 0;
        fclose(fp);
    }
    line[strcspn(line, "\r\n")] = 0;
    return err_fail(err, errsz, AVF_EIO, "%s%s%s", prefix, line[0] ? ": " : "", line);
}

/* Run ffmpeg with argv, stdin from in_fd (-1: /dev/null), stderr to m->log; returns the
 * child's pid or -1. */
static pid_t spawn(ui_mp4_t *m, char *const argv[], int in_fd, int close_fd)
{
    int logfd = open(m->log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (logfd < 0)
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        if (close_fd >= 0)
            close(close_fd);
        int nul = open("/dev/null", O_RDWR);
        dup2(in_fd >= 0 ? in_fd : nul, 0);
        dup2(nul, 1);
        dup2(logfd, 2);
        signal(SIGPIPE, SIG_DFL);
        execvp(argv[0], argv);
        _exit(127);
    }
    close(logfd);
    return pid;
}

static int wait_ok(pid_t pid)
{
    int st;
    while (waitpid(pid, &st, 0) < 0)
        if (errno != EINTR)
            return 0;
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}

int ui_mp4_check(const char *path, char *err, size_t errsz)
{
    char dir[PATH_MAX];
    if (!*path || strlen(path) >= sizeof dir)
        return err_fail(err, errsz, AVF_EARG, "not a usable file name");
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == dir)
        dir[1] = 0;
    else
        *slash = 0;
    if (access(dir, W_OK) != 0)
        return err_fail(err, errsz, AVF_EIO, "cannot write in '%s': %s", dir, strerror(errno));
    ui_mp4_t probe = {0};
    snprintf(probe.log, sizeof probe.log, "%s.ffmpeg.log", path);
    char *argv[] = {"ffmpeg", "-hide_banner", "-loglevel", "error", "-version", NULL};
    pid_t pid = spawn(&probe, argv, -1, -1);
    int ok = pid > 0 && wait_ok(pid);
    unlink(probe.log);
    if (!ok)
        return err_fail(err, errsz, AVF_EIO, "the ffmpeg program does not run (apt-get install "
                        "ffmpeg)");
    return 0;
}

ui_mp4_t *ui_mp4_open(const char *path, int width, int height, double fps, char *err,
                      size_t errsz)
{
    if (width <= 0 || height <= 0 || width % 2 || height % 2 || !(fps > 0 && fps <= 1000)) {
        err_set(err, errsz, "an MP4 wants an even positive size and a frame rate, got %dx%d at "
                "%g/s", width, height, fps);
        return NULL;
    }
    ui_mp4_t *m = calloc(1, sizeof *m);
    if (!m) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    if (strlen(path) >= sizeof m->path) {
        err_set(err, errsz, "output path too long");
        free(m);
        return NULL;
    }
    snprintf(m->path, sizeof m->path, "%s", path);
    snprintf(m->video, sizeof m->video, "%s.video.mkv", path);
    snprintf(m->audio, sizeof m->audio, "%s.sound.f32", path);
    snprintf(m->log, sizeof m->log, "%s.ffmpeg.log", path);
    m->width = width;
    m->height = height;
    m->pid = -1;
    m->pipe_fd = -1;
    m->audio_fp = fopen(m->audio, "wb");
    if (!m->audio_fp) {
        err_set(err, errsz, "cannot write beside '%s': %s", path, strerror(errno));
        free(m);
        return NULL;
    }
    int p[2];
    if (pipe2(p, O_CLOEXEC) < 0) {
        err_set(err, errsz, "cannot start ffmpeg: %s", strerror(errno));
        ui_mp4_abort(m);
        return NULL;
    }
    char size[32], rate[32];
    snprintf(size, sizeof size, "%dx%d", width, height);
    snprintf(rate, sizeof rate, "%.6g", fps);
    char *argv[] = {"ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-f",
                    "rawvideo", "-pix_fmt", "rgb24", "-s", size, "-r", rate, "-i", "pipe:0",
                    "-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt",
                    "yuv420p", "-f", "matroska", m->video, NULL};
    m->pid = spawn(m, argv, p[0], p[1]);
    close(p[0]);
    m->pipe_fd = p[1];
    if (m->pid < 0) {
        err_set(err, errsz, "cannot start ffmpeg: %s", strerror(errno));
        ui_mp4_abort(m);
        return NULL;
    }
    return m;
}

int ui_mp4_picture(ui_mp4_t *m, const uint8_t *rgb, char *err, size_t errsz)
{
    size_t n = (size_t)m->width * m->height * 3, done = 0;
    while (done < n) {
        ssize_t k = write(m->pipe_fd, rgb + done, n - done);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return fail_log(m, err, errsz, "ffmpeg stopped taking pictures");
        done += (size_t)k;
    }
    return 0;
}

int ui_mp4_audio(ui_mp4_t *m, int64_t at, const float *samples, size_t n, char *err,
                 size_t errsz)
{
    static const float zeros[1024];
    if (at < m->audio_at) { /* overlap: keep what was written */
        int64_t skip = m->audio_at - at;
        if ((uint64_t)skip >= n)
            return 0;
        samples += skip;
        n -= (size_t)skip;
        at = m->audio_at;
    }
    /* A gap of more than an hour is a broken clock, not silence to write. */
    if (at - m->audio_at > (int64_t)UI_MP4_RATE * 3600)
        return err_fail(err, errsz, AVF_EARG, "sound at %.1f s after a gap of %.1f s",
                        (double)at / UI_MP4_RATE, (double)(at - m->audio_at) / UI_MP4_RATE);
    while (m->audio_at < at) {
        size_t k = (size_t)(at - m->audio_at < 1024 ? at - m->audio_at : 1024);
        if (fwrite(zeros, sizeof *zeros, k, m->audio_fp) != k)
            return err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", m->audio, strerror(errno));
        m->audio_at += (int64_t)k;
    }
    if (n && fwrite(samples, sizeof *samples, n, m->audio_fp) != n)
        return err_fail(err, errsz, AVF_EIO, "cannot write '%s': %s", m->audio, strerror(errno));
    m->audio_at += (int64_t)n;
    return 0;
}

int ui_mp4_close(ui_mp4_t *m, char *err, size_t errsz)
{
    int rc = 0;
    close(m->pipe_fd);
    m->pipe_fd = -1;
    int ok = wait_ok(m->pid);
    m->pid = -1;
    int audio_ok = fclose(m->audio_fp) == 0;
    m->audio_fp = NULL;
    if (!ok)
        rc = fail_log(m, err, errsz, "ffmpeg could not encode the pictures");
    else if (!audio_ok)
        rc = err_fail(err, errsz, AVF_EIO, "cannot write '%s'", m->audio);
    if (rc == 0) {
        char *with_sound[] = {"ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y",
                              "-i", m->video, "-f", "f32le", "-ar", "16000", "-ac", "1", "-i",
                              m->audio, "-map", "0:v", "-map", "1:a", "-c:v", "copy", "-c:a",
                              "aac", "-b:a", "128k", "-movflags", "+faststart", m->path, NULL};
        char *silent[] = {"ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-i",
                          m->video, "-c:v", "copy", "-movflags", "+faststart", m->path, NULL};
        pid_t pid = spawn(m, m->audio_at > 0 ? with_sound : silent, -1, -1);
        if (pid < 0 || !wait_ok(pid)) {
            rc = fail_log(m, err, errsz, "ffmpeg could not write the MP4");
            unlink(m->path);
        }
    }
    unlink(m->video);
    unlink(m->audio);
    unlink(m->log);
    free(m);
    return rc;
}

void ui_mp4_abort(ui_mp4_t *m)
{
    if (!m)
        return;
    if (m->pipe_fd >= 0)
        close(m->pipe_fd);
    if (m->pid > 0) {
        kill(m->pid, SIGTERM);
        wait_ok(m->pid);
    }
    if (m->audio_fp)
        fclose(m->audio_fp);
    unlink(m->video);
    unlink(m->audio);
    unlink(m->log);
    unlink(m->path);
    free(m);
}
