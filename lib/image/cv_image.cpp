// PNG reading and writing through OpenCV: the one C++ file of lib/image, C-callable through
// image.h. Exceptions never cross into C: every entry point catches them and reports IMAGE_E*.
#include "image/image.h"
#include "image/internal.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

// One line: OpenCV's exception texts and captured messages end in (or contain) newlines.
std::string one_line(std::string s)
{
    for (char &c : s)
        if (c == '\n' || c == '\r' || c == '\t')
            c = ' ';
    while (!s.empty() && s.back() == ' ')
        s.pop_back();
    return s;
}

int fail(char *err, size_t errsz, int code, const char *fmt, const char *a, const char *b = "")
{
    if (err && errsz)
        std::snprintf(err, errsz, fmt, a, one_line(b).c_str());
    return code;
}

// imread reports a header or data it cannot decode on std::cerr ("imread_('x'): can't read
// header: ...") instead of to its caller; while one is in scope, std::cerr goes to a string,
// which becomes the reason in our one-line message.
struct cerr_capture {
    std::ostringstream text;
    std::streambuf *saved;
    cerr_capture() : saved(std::cerr.rdbuf(text.rdbuf())) {}
    ~cerr_capture() { std::cerr.rdbuf(saved); }
    std::string reason() const
    {
        std::string s = one_line(text.str());
        return s.empty() ? s : ": " + s;
    }
};

// OpenCV logs warnings to stderr by default; lib/ must stay silent. Its decoders check an
// image's header against OPENCV_IO_MAX_IMAGE_PIXELS (read once, at the first decode) before
// allocating: give them our budget unless the user set one.
void quiet()
{
    static bool done = false;
    if (!done) {
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        char limit[32];
        std::snprintf(limit, sizeof limit, "%u", (unsigned)IMAGE_MAX_PIXELS);
        setenv("OPENCV_IO_MAX_IMAGE_PIXELS", limit, 0);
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

/* cv::imread(path, flags) into m: IMAGE_OK, or the one message of a file that cannot be
 * opened (IMAGE_EIO) or that OpenCV cannot read (IMAGE_EFORMAT, with what it said). */
int read_mat(const char *path, int flags, cv::Mat &m, char *err, size_t errsz)
{
    if (!readable(path, err, errsz))
        return IMAGE_EIO;
    cerr_capture said;
    m = cv::imread(path, flags);
    if (m.empty())
        return fail(err, errsz, IMAGE_EFORMAT, "'%s' is not an image OpenCV can read%s", path,
                    said.reason().c_str());
    return IMAGE_OK;
}

/* m's pixels (px_bytes each) row by row into a new malloc'd *out, its size in *width,
 * *height: IMAGE_OK or IMAGE_ENOMEM. */
int copy_pixels(const cv::Mat &m, size_t px_bytes, void **out, int *width, int *height,
                const char *path, char *err, size_t errsz)
{
    size_t row = (size_t)m.cols * px_bytes;
    uint8_t *buf = static_cast<uint8_t *>(std::malloc(row * (size_t)m.rows));
    if (!buf)
        return fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'%s", path, "");
    for (int y = 0; y < m.rows; y++)
        std::memcpy(buf + (size_t)y * row, m.ptr(y), row);
    *out = buf;
    *width = m.cols;
    *height = m.rows;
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

extern "C" int image_cv_read_rgb(const char *path, int *width, int *height, uint8_t **rgb,
                                  char *err, size_t errsz)
{
    quiet();
    *rgb = nullptr;
    try {
        cv::Mat m;
        int rc = read_mat(path, cv::IMREAD_COLOR, m, err, errsz);
        if (rc)
            return rc;
        if (image_check_size(path, m.cols, m.rows, err, errsz))
            return IMAGE_EFORMAT;
        cv::Mat out;
        cv::cvtColor(m, out, cv::COLOR_BGR2RGB);
        void *buf;
        rc = copy_pixels(out, 3, &buf, width, height, path, err, errsz);
        if (rc == IMAGE_OK)
            *rgb = static_cast<uint8_t *>(buf);
        return rc;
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

extern "C" int image_cv_read_u16(const char *path, int *width, int *height, uint16_t **v,
                                  char *err, size_t errsz)
{
    quiet();
    *v = nullptr;
    try {
        cv::Mat m;
        int rc = read_mat(path, cv::IMREAD_UNCHANGED, m, err, errsz);
        if (rc)
            return rc;
        if (m.type() != CV_16UC1)
            return fail(err, errsz, IMAGE_EFORMAT, "'%s' is not a 16-bit single-channel "
                        "image%s", path, "");
        void *buf;
        rc = copy_pixels(m, 2, &buf, width, height, path, err, errsz);
        if (rc == IMAGE_OK)
            *v = static_cast<uint16_t *>(buf);
        return rc;
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EFORMAT, "cannot read '%s': %s", path, e.what());
    }
}
