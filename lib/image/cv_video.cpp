// Video frames through OpenCV's VideoCapture, C-callable through video.h. Exceptions never cross
// into C: every entry point catches them.
#include "image/video.h"

#include <cstdio>
#include <cstring>
#include <new>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

extern "C" {
#include "media/media.h"
}

struct image_video {
    cv::VideoCapture cap;
    int width = 0, height = 0;
    cv::Mat bgr, rgb;
};

namespace {

int fail(char *err, size_t errsz, int code, const char *fmt, const char *a)
{
    if (err && errsz)
        std::snprintf(err, errsz, fmt, a);
    return code;
}

// The same with FFmpeg's last error (captured by lib/media, never printed) as the reason.
int fail_av(char *err, size_t errsz, int code, const char *what, const char *path)
{
    const char *why = media_log_last();
    if (err && errsz)
        std::snprintf(err, errsz, "'%s' %s%s%s", path, what, *why ? ": " : "", why);
    return code;
}

} // namespace

extern "C" int image_video_open(const char *path, image_video_t **v, int *width, int *height,
                                double *fps, char *err, size_t errsz)
{
    if (!v || !path)
        return fail(err, errsz, IMAGE_EARG, "%s", "image_video_open: missing argument");
    *v = nullptr;
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    media_log_capture(); // OpenCV's FFmpeg backend logs decoder errors to stderr otherwise
    media_log_clear();
    image_video *h = new (std::nothrow) image_video;
    if (!h)
        return fail(err, errsz, IMAGE_ENOMEM, "%s", "out of memory");
    try {
        // A printf pattern ("dir/%06d.png") is an image sequence for FFmpeg's image2 reader.
        std::FILE *fp = std::strchr(path, '%') ? nullptr : std::fopen(path, "rb");
        if (!fp && !std::strchr(path, '%')) {
            delete h;
            return fail(err, errsz, IMAGE_EIO, "cannot open '%s'", path);
        }
        if (fp)
            std::fclose(fp);
        if (!h->cap.open(path, cv::CAP_FFMPEG) || !h->cap.isOpened()) {
            delete h;
            return fail_av(err, errsz, IMAGE_EIO, "is not a video OpenCV can decode", path);
        }
        h->width = (int)h->cap.get(cv::CAP_PROP_FRAME_WIDTH);
        h->height = (int)h->cap.get(cv::CAP_PROP_FRAME_HEIGHT);
        if (h->width <= 0 || h->height <= 0) {
            delete h;
            return fail(err, errsz, IMAGE_EIO, "'%s': no frame size", path);
        }
        // The caller allocates width*height*3 per frame from these: the budget first.
        if (image_check_size(path, h->width, h->height, err, errsz)) {
            delete h;
            return IMAGE_EFORMAT;
        }
        if (width) *width = h->width;
        if (height) *height = h->height;
        if (fps) *fps = h->cap.get(cv::CAP_PROP_FPS);
    } catch (const std::exception &e) {
        delete h;
        return fail(err, errsz, IMAGE_EIO, "OpenCV: %s", e.what());
    }
    *v = h;
    return IMAGE_OK;
}

extern "C" int image_video_next_rgb(image_video_t *v, uint8_t *rgb, char *err, size_t errsz)
{
    if (!v || !rgb)
        return fail(err, errsz, IMAGE_EARG, "%s", "image_video_next_rgb: missing argument");
    try {
        if (!v->cap.read(v->bgr) || v->bgr.empty())
            return 0;
        if (v->bgr.cols != v->width || v->bgr.rows != v->height || v->bgr.type() != CV_8UC3)
            return fail(err, errsz, IMAGE_EFORMAT, "%s", "video frame size or type changed");
        cv::Mat out(v->height, v->width, CV_8UC3, rgb);
        cv::cvtColor(v->bgr, out, cv::COLOR_BGR2RGB);
    } catch (const std::exception &e) {
        return fail(err, errsz, IMAGE_EFORMAT, "OpenCV: %s", e.what());
    }
    return 1;
}

extern "C" void image_video_close(image_video_t *v)
{
    delete v;
}
