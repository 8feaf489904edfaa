// The window of brace calib capture: the camera image, the marks taken so far, the fingertip live.
#include <cstdio>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "calib_capture.hpp"

namespace brace::cli {
namespace {

using calib::PointPair;

const char *kName = "brace calib capture";
const char *kPrompt = "move the fingertip onto a mark (torque off), hold it, click the mark; Enter: done";

struct Window {
    ArmWatch *watch = nullptr;
    std::vector<PointPair> marks;
    std::string message = kPrompt;
};

void say(Window &w, const std::string &text, bool refused) {
    w.message = text;
    std::fprintf(refused ? stderr : stdout, "%s%s\n", refused ? "brace: refused: " : "", text.c_str());
}

void on_mouse(int event, int x, int y, int, void *user) {
    auto *w = static_cast<Window *>(user);
    if (event != cv::EVENT_LBUTTONDOWN)
        return;
    if (const std::string why = take_mark(w->marks, Eigen::Vector2d(x, y), *w->watch); !why.empty()) {
        say(*w, "mark not taken: " + why, true);
        return;
    }
    const PointPair &m = w->marks.back();

    char b[160];
    std::snprintf(b, sizeof b, "mark %zu: pixel (%d, %d) = table (%.1f, %.1f) mm; next mark, or Enter", w->marks.size(),
                  x, y, m.table_mm.x(), m.table_mm.y());
    say(*w, b, false);
}

// The fingertip as braced reports it now, for the second line of the bar.
std::string live_text(const ArmWatch &watch) {
    const auto r = watch.reading();
    if (!r)
        return "fingertip: " + r.error;
    char b[128];
    std::snprintf(b, sizeof b, "fingertip at table (%.1f, %.1f) mm, %.0f mm above it; torque off, still",
                  r->table_mm.x(), r->table_mm.y(), r->z_mm);
    return b;
}

cv::Mat draw(const cv::Mat &image, const Window &w) {
    cv::Mat pic = image.clone();
    for (std::size_t i = 0; i < w.marks.size(); ++i) {
        const cv::Point p(static_cast<int>(w.marks[i].image_px.x()), static_cast<int>(w.marks[i].image_px.y()));
        cv::circle(pic, p, 9, cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
        cv::drawMarker(pic, p, cv::Scalar(255, 0, 255), cv::MARKER_CROSS, 12, 1);
        cv::putText(pic, std::to_string(i + 1), p + cv::Point(10, -10), cv::FONT_HERSHEY_SIMPLEX, 0.6,
                    cv::Scalar(255, 0, 255), 2);
    }
    cv::rectangle(pic, cv::Rect(0, 0, pic.cols, 52), cv::Scalar(0, 0, 0), cv::FILLED);
    cv::putText(pic, w.message, cv::Point(10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1);
    cv::putText(pic, live_text(*w.watch), cv::Point(10, 44), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(180, 220, 255),
                1);
    return pic;
}

} // namespace

std::vector<PointPair> capture_window(const cv::Mat &image, ArmWatch &watch) {
    Window w{&watch, {}, kPrompt};
    cv::namedWindow(kName, cv::WINDOW_AUTOSIZE);
    cv::setMouseCallback(kName, on_mouse, &w);
    std::printf("%s\n", kPrompt);
    std::fflush(stdout);
    for (;;) {
        watch.poll(0);
        cv::imshow(kName, draw(image, w));
        const int key = cv::waitKey(30);
        if (key == 'q' || key == 27) {
            cv::destroyWindow(kName);
            throw std::runtime_error("calibration capture cancelled; nothing written");
        }
        if (key == 'u') {
            if (!w.marks.empty())
                w.marks.pop_back();
            say(w, std::to_string(w.marks.size()) + " marks; " + kPrompt, false);
        }
        if (key == 13 || key == 10) {
            const std::string why = calib::marks_problem(w.marks);
            if (why.empty())
                break;
            say(w, "not written: " + why, true);
        }
        std::fflush(stdout);
    }
    cv::destroyWindow(kName);
    return w.marks;
}

} // namespace brace::cli
