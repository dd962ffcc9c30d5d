// PNG reading and writing through OpenCV: the one C++ file of lib/image, C-callable through
// image.h. Exceptions never cross into C: every entry point catches them and reports IMAGE_E*.
#include "image/image.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

int fail(char *err, size_t errsz, int code, const char *fmt, const char *a, const char *b = "")
{
    if (err && errsz)
        std::snprintf(err, errsz, fmt, a, b);
    return code;
}

// OpenCV logs warnings to stderr by default; lib/ must stay silent.
void quiet()
{
    static bool done = false;
    if (!done) {
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        done = true;
    }
}

bool readable(const char *path, char *err, size_t errsz)
{
    FILE *fp = std::fopen(path, "rb");
    if (!fp) {
        fail(err, errsz, IMAGE_EIO, "cannot open '%s': %s", path, std::strerror(errno));
        return false;
    }
    std::fclose(fp);
    return true;
}

int write_mat(const char *path, const cv::Mat &m, char *err, size_t errsz)
{
    try {
        // Level 1: about as small as 3 on rendered frames and much faster to write.
        std::vector<int> params = {cv::IMWRITE_PNG_COMPRESSION, 1};
        if (!cv::imwrite(path, m, params))
            return fail(err, errsz, IMAGE_EIO, "cannot write PNG '%s'%s", path, "");
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EIO, "cannot write PNG '%s': %s", path, e.what());
    }
    return IMAGE_OK;
}

} // namespace

extern "C" int image_png_write_rgb(const char *path, int width, int height, const uint8_t *rgb,
                                   char *err, size_t errsz)
{
    quiet();
    if (width < 1 || height < 1 || !rgb)
        return fail(err, errsz, IMAGE_EARG, "bad image size for '%s'%s", path, "");
    try {
        cv::Mat src(height, width, CV_8UC3, const_cast<uint8_t *>(rgb));
        cv::Mat bgr;
        cv::cvtColor(src, bgr, cv::COLOR_RGB2BGR);
        return write_mat(path, bgr, err, errsz);
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EIO, "cannot write PNG '%s': %s", path, e.what());
    } catch (const std::bad_alloc &) {
        return fail(err, errsz, IMAGE_ENOMEM, "out of memory writing '%s'%s", path, "");
    }
}

extern "C" int image_png_read_rgb(const char *path, int *width, int *height, uint8_t **rgb,
                                  char *err, size_t errsz)
{
    quiet();
    *rgb = nullptr;
    if (!readable(path, err, errsz))
        return IMAGE_EIO;
    try {
        cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
        if (m.empty())
            return fail(err, errsz, IMAGE_EFORMAT, "'%s' is not an image OpenCV can read%s",
                        path, "");
        cv::Mat out;
        cv::cvtColor(m, out, cv::COLOR_BGR2RGB);
        size_t n = (size_t)out.rows * out.cols * 3;
        uint8_t *buf = static_cast<uint8_t *>(std::malloc(n));
        if (!buf)
            return fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'%s", path, "");
        for (int y = 0; y < out.rows; y++)
            std::memcpy(buf + (size_t)y * out.cols * 3, out.ptr(y), (size_t)out.cols * 3);
        *width = out.cols;
        *height = out.rows;
        *rgb = buf;
        return IMAGE_OK;
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EFORMAT, "cannot read '%s': %s", path, e.what());
    } catch (const std::bad_alloc &) {
        return fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'%s", path, "");
    }
}

extern "C" int image_png_write_u16(const char *path, int width, int height, const uint16_t *v,
                                   char *err, size_t errsz)
{
    quiet();
    if (width < 1 || height < 1 || !v)
        return fail(err, errsz, IMAGE_EARG, "bad image size for '%s'%s", path, "");
    try {
        cv::Mat src(height, width, CV_16UC1, const_cast<uint16_t *>(v));
        return write_mat(path, src, err, errsz);
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EIO, "cannot write PNG '%s': %s", path, e.what());
    }
}

extern "C" int image_png_read_u16(const char *path, int *width, int *height, uint16_t **v,
                                  char *err, size_t errsz)
{
    quiet();
    *v = nullptr;
    if (!readable(path, err, errsz))
        return IMAGE_EIO;
    try {
        cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
        if (m.empty())
            return fail(err, errsz, IMAGE_EFORMAT, "'%s' is not an image OpenCV can read%s",
                        path, "");
        if (m.type() != CV_16UC1)
            return fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a 16-bit single-channel "
                        "image%s", path, "");
        size_t n = (size_t)m.rows * m.cols;
        uint16_t *buf = static_cast<uint16_t *>(std::malloc(n * 2));
        if (!buf)
            return fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'%s", path, "");
        for (int y = 0; y < m.rows; y++)
            std::memcpy(buf + (size_t)y * m.cols, m.ptr(y), (size_t)m.cols * 2);
        *width = m.cols;
        *height = m.rows;
        *v = buf;
        return IMAGE_OK;
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EFORMAT, "cannot read '%s': %s", path, e.what());
    }
}
