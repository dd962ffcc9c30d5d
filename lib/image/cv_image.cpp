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

// The image budget while OpenCV decodes. cv::imread reads a file's header, then allocates the
// image at the header's size, then decodes into it, and no public call of OpenCV 4.6 gives the
// size without decoding. Its own check, OPENCV_IO_MAX_IMAGE_PIXELS, is read once, when
// libopencv_imgcodecs is loaded (a static initialiser), before any code of ours runs, and its
// default is 2^30 pixels: a 118-byte BMP claiming 30000x30000 had OpenCV allocate 2.7 GB
// (fuzz_cv_image). So every Mat OpenCV allocates in this thread while one of our reads runs
// goes through budget_allocator, which refuses one over IMAGE_MAX_PIXELS pixels or
// MAT_MAX_BYTES bytes before a byte of it is allocated: the image itself is refused from the
// header's size, before decoding. Other threads and other Mats are not affected (the allocator
// hands every other request to OpenCV's own).
constexpr size_t MAT_MAX_BYTES = (size_t)IMAGE_MAX_PIXELS * 12; // 3 floats a pixel (Radiance HDR)

struct refusal {
    bool any = false;
    long long cols = 0, rows = 0;
};
thread_local bool budget_on = false;
thread_local refusal refused;

struct over_budget {}; // thrown out of Mat::create through OpenCV, caught in read_mat

class budget_allocator : public cv::MatAllocator {
    cv::MatAllocator *std_;

public:
    explicit budget_allocator(cv::MatAllocator *std) : std_(std) {}
    cv::UMatData *allocate(int dims, const int *sizes, int type, void *data, size_t *step,
                           cv::AccessFlag flags, cv::UMatUsageFlags usage) const override
    {
        if (budget_on && !data && dims >= 1) {
            // a 1-d Mat is one row; the last size is the columns, the others multiply rows
            unsigned long long rows = 1, cols = (unsigned long long)sizes[dims - 1];
            bool over = false;
            for (int k = 0; k < dims - 1; k++) {
                rows *= (unsigned long long)sizes[k];
                over = over || rows > IMAGE_MAX_PIXELS;
            }
            over = over || cols > IMAGE_MAX_PIXELS || rows * cols > IMAGE_MAX_PIXELS ||
                   rows * cols * CV_ELEM_SIZE(type) > MAT_MAX_BYTES;
            if (over) {
                refused.any = true;
                refused.cols = (long long)cols;
                refused.rows = (long long)rows;
                throw over_budget();
            }
        }
        return std_->allocate(dims, sizes, type, data, step, flags, usage);
    }
    bool allocate(cv::UMatData *u, cv::AccessFlag flags, cv::UMatUsageFlags usage) const override
    {
        return std_->allocate(u, flags, usage);
    }
    void deallocate(cv::UMatData *u) const override { std_->deallocate(u); }
};

// The budget on for one imread in this thread.
struct budget_scope {
    budget_scope()
    {
        budget_on = true;
        refused = refusal();
    }
    ~budget_scope() { budget_on = false; }
};

// OpenCV logs warnings to stderr by default; lib/ must stay silent. And the budget allocator,
// installed once (a function-local static: thread-safe).
void quiet()
{
    static const bool done = [] {
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        static budget_allocator budget(cv::Mat::getStdAllocator());
        cv::Mat::setDefaultAllocator(&budget);
        return true;
    }();
    (void)done;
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
    {
        budget_scope budget;
        try {
            m = cv::imread(path, flags);
        } catch (const over_budget &) {
            m.release();
        }
    }
    // refused by the budget (also when a decoder caught the refusal and gave up)
    if (refused.any) {
        m.release();
        image_check_size(path, refused.cols, refused.rows, err, errsz);
        if (refused.cols * refused.rows <= (long long)IMAGE_MAX_PIXELS)
            fail(err, errsz, IMAGE_EFORMAT, "'%s' needs a buffer of more than 12 bytes a pixel "
                 "to decode%s", path, "");
        return IMAGE_EFORMAT;
    }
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
        // the sides too (the budget allocator bounds the pixels alone)
        if (image_check_size(path, m.cols, m.rows, err, errsz) != IMAGE_OK)
            return IMAGE_EFORMAT;
        void *buf;
        rc = copy_pixels(m, 2, &buf, width, height, path, err, errsz);
        if (rc == IMAGE_OK)
            *v = static_cast<uint16_t *>(buf);
        return rc;
    } catch (const cv::Exception &e) {
        return fail(err, errsz, IMAGE_EFORMAT, "cannot read '%s': %s", path, e.what());
    } catch (const std::bad_alloc &) {
        return fail(err, errsz, IMAGE_ENOMEM, "out of memory reading '%s'%s", path, "");
    }
}
