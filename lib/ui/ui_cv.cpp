/* The OpenCV side of lib/ui (ui.h): highgui window and drawing on caller-owned RGB images. */
#include "ui.h"

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <sys/stat.h>

#include "util/err.h"

struct ui_window {
    std::string title;
    int open;
    int width, height; /* the size the window was given */
};

/* A local display ":N[.S]" must have its X socket: Qt aborts the process when it cannot
 * connect, so that case is caught before asking it. Remote displays are left to Qt. */
static int display_reachable(const char *d)
{
    if (d[0] != ':')
        return 1;
    char path[64];
    std::snprintf(path, sizeof path, "/tmp/.X11-unix/X%d", std::atoi(d + 1));
    struct stat st;
    return stat(path, &st) == 0;
}

ui_window_t *ui_window_open(const char *title, char *err, size_t errsz)
{
    const char *d = std::getenv("DISPLAY");
    if (!d || !*d) {
        err_set(err, errsz, "no display (DISPLAY is not set)");
        return nullptr;
    }
    if (!display_reachable(d)) {
        err_set(err, errsz, "no X server on display '%s'", d);
        return nullptr;
    }
    ui_window_t *w = new (std::nothrow) ui_window;
    if (!w) {
        err_set(err, errsz, "out of memory");
        return nullptr;
    }
    try {
        cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
        w->title = title;
        /* Sized by hand (resizeWindow at the first image): Qt's autosize leaves a tiny window
         * where no window manager runs (Xvfb, kiosks). */
        cv::namedWindow(w->title, cv::WINDOW_NORMAL | cv::WINDOW_KEEPRATIO | cv::WINDOW_GUI_NORMAL);
        w->open = 1;
        w->width = w->height = 0;
    } catch (const cv::Exception &e) {
        err_set(err, errsz, "cannot open a window on '%s': %s", d, e.msg.c_str());
        delete w;
        return nullptr;
    }
    return w;
}

int ui_window_pump(ui_window_t *w, int wait_ms)
{
    if (!w || !w->open)
        return 0;
    try {
        int key = cv::waitKey(wait_ms < 1 ? 1 : wait_ms);
        /* A window the person closed has no properties any more (-1); VISIBLE is not used:
         * it reads 0 until the window manager has mapped a new window. */
        if (key == 'q' || key == 27 ||
            cv::getWindowProperty(w->title, cv::WND_PROP_ASPECT_RATIO) < 0) {
            cv::destroyWindow(w->title);
            cv::waitKey(1);
            w->open = 0;
        }
    } catch (const cv::Exception &) {
        w->open = 0;
    }
    return w->open;
}

int ui_window_show(ui_window_t *w, int width, int height, const uint8_t *rgb, int wait_ms)
{
    if (!w || !w->open)
        return 0;
    try {
        cv::Mat src(height, width, CV_8UC3, const_cast<uint8_t *>(rgb)), bgr;
        cv::cvtColor(src, bgr, cv::COLOR_RGB2BGR);
        if (w->width != width || w->height != height) {
            cv::resizeWindow(w->title, width, height);
            w->width = width, w->height = height;
        }
        cv::imshow(w->title, bgr);
    } catch (const cv::Exception &) {
        w->open = 0;
        return 0;
    }
    return ui_window_pump(w, wait_ms);
}

void ui_window_close(ui_window_t *w)
{
    if (!w)
        return;
    if (w->open) {
        try {
            cv::destroyWindow(w->title);
            cv::waitKey(1);
        } catch (const cv::Exception &) {
        }
    }
    delete w;
}

static cv::Scalar colour(const uint8_t c[3]) { return cv::Scalar(c[0], c[1], c[2]); }

void ui_fill_rect(uint8_t *rgb, int width, int height, int x, int y, int w, int h,
                  const uint8_t color[3])
{
    cv::Mat m(height, width, CV_8UC3, rgb);
    cv::Rect r = cv::Rect(x, y, w, h) & cv::Rect(0, 0, width, height);
    if (r.area() > 0)
        m(r).setTo(colour(color));
}

void ui_circle(uint8_t *rgb, int width, int height, float x, float y, int radius,
               const uint8_t color[3])
{
    cv::Mat m(height, width, CV_8UC3, rgb);
    cv::circle(m, cv::Point(cvRound(x * 16), cvRound(y * 16)), radius * 16, colour(color),
               cv::FILLED, cv::LINE_AA, 4);
}

void ui_text(uint8_t *rgb, int width, int height, int x, int y, double scale, const char *text,
             const uint8_t color[3])
{
    cv::Mat m(height, width, CV_8UC3, rgb);
    cv::putText(m, text, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, scale * 0.75, colour(color),
                1, cv::LINE_AA);
}

void ui_blit(uint8_t *dst, int dw, int dh, int dx, int dy, int dw2, int dh2, const uint8_t *src,
             int sw, int sh)
{
    cv::Mat d(dh, dw, CV_8UC3, dst);
    cv::Mat s(sh, sw, CV_8UC3, const_cast<uint8_t *>(src));
    cv::Rect r = cv::Rect(dx, dy, dw2, dh2) & cv::Rect(0, 0, dw, dh);
    if (r.area() <= 0 || r.width != dw2 || r.height != dh2)
        return;
    if (sw == dw2 && sh == dh2)
        s.copyTo(d(r));
    else
        cv::resize(s, d(r), cv::Size(dw2, dh2), 0, 0, cv::INTER_LINEAR);
}
