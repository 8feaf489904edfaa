// Image files, globs, mask scores and the segmentation overlay (see brace/vision.hpp).
#include <glob.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "brace/atomic_file.hpp"
#include "brace/vision.hpp"

namespace brace::vision {

namespace {

std::string size_text(cv::Size s) {
    return std::to_string(s.width) + "x" + std::to_string(s.height);
}

Expected<cv::Mat> read_any(const std::string &path) {
    std::ifstream probe(path, std::ios::binary);
    if (!probe)
        return Expected<cv::Mat>::fail("cannot read " + path + " (missing or unreadable)");
    cv::Mat img;
    try {
        img = cv::imread(path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception &) {
        img.release();
    }
    if (img.empty())
        return Expected<cv::Mat>::fail("cannot decode " + path + " (not an image OpenCV reads, or truncated)");
    if (img.depth() != CV_8U)
        return Expected<cv::Mat>::fail(path + " is not an 8-bit image");
    return Expected<cv::Mat>::ok(img);
}

} // namespace

Expected<cv::Mat> read_colour_image(const std::string &path, cv::Size size) {
    auto img = read_any(path);
    if (!img)
        return img;
    if (img->channels() != 3) {
        return Expected<cv::Mat>::fail(path + " has " + std::to_string(img->channels()) +
                                       " channels (a colour image has 3: no grey, no alpha)");
    }
    if (size.area() > 0 && img->size() != size) {
        return Expected<cv::Mat>::fail(path + " is " + size_text(img->size()) + ", expected " + size_text(size));
    }
    return img;
}

Expected<cv::Mat> read_mask(const std::string &path, cv::Size size, bool require_nonzero) {
    auto img = read_any(path);
    if (!img)
        return img;
    if (img->channels() != 1) {
        return Expected<cv::Mat>::fail(path + " has " + std::to_string(img->channels()) +
                                       " channels (a mask is a one-channel image)");
    }
    if (size.area() > 0 && img->size() != size) {
        return Expected<cv::Mat>::fail("mask " + path + " is " + size_text(img->size()) + ", its image is " +
                                       size_text(size));
    }
    if (require_nonzero && cv::countNonZero(*img) == 0) {
        return Expected<cv::Mat>::fail("mask " + path + " is empty (all 0: it selects no pixels)");
    }
    return img;
}

std::string encode_png(const cv::Mat &img) {
    std::vector<std::uint8_t> buf;
    if (!cv::imencode(".png", img, buf))
        throw std::runtime_error("cannot encode an image as PNG");
    return std::string(buf.begin(), buf.end());
}

void write_png_atomic(const std::string &path, const cv::Mat &img) {
    calib::write_file_atomic(path, encode_png(img));
}

Expected<std::vector<std::string>> expand_glob(const std::string &pattern) {
    glob_t g{};
    const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
    std::vector<std::string> out;
    if (rc == 0) {
        for (std::size_t i = 0; i < g.gl_pathc; ++i)
            out.emplace_back(g.gl_pathv[i]);
    }
    ::globfree(&g);
    if (out.empty())
        return Expected<std::vector<std::string>>::fail("no files match '" + pattern + "'");
    std::sort(out.begin(), out.end());
    return Expected<std::vector<std::string>>::ok(out);
}

bool display_available() {
    const char *d = std::getenv("DISPLAY");
    const char *w = std::getenv("WAYLAND_DISPLAY");
    return (d != nullptr && *d != '\0') || (w != nullptr && *w != '\0');
}

double MaskScore::precision() const {
    return tp + fp == 0 ? 1.0 : static_cast<double>(tp) / static_cast<double>(tp + fp);
}
double MaskScore::recall() const {
    return tp + fn == 0 ? 1.0 : static_cast<double>(tp) / static_cast<double>(tp + fn);
}
double MaskScore::f1() const {
    const auto d = 2 * tp + fp + fn;
    return d == 0 ? 1.0 : 2.0 * static_cast<double>(tp) / static_cast<double>(d);
}

MaskScore score_mask(const cv::Mat &mask, const cv::Mat &truth, const cv::Mat &region) {
    CV_Assert(mask.type() == CV_8UC1 && truth.type() == CV_8UC1 && mask.size() == truth.size());
    CV_Assert(region.empty() || (region.type() == CV_8UC1 && region.size() == mask.size()));
    MaskScore s;
    for (int y = 0; y < mask.rows; ++y) {
        const std::uint8_t *m = mask.ptr<std::uint8_t>(y), *t = truth.ptr<std::uint8_t>(y);
        const std::uint8_t *r = region.empty() ? nullptr : region.ptr<std::uint8_t>(y);
        for (int x = 0; x < mask.cols; ++x) {
            if (r != nullptr && r[x] == 0)
                continue;
            const bool a = m[x] != 0, b = t[x] != 0;
            s.tp += a && b;
            s.fp += a && !b;
            s.fn += !a && b;
        }
    }
    return s;
}

cv::Mat draw_overlay(const cv::Mat &bgr, const cv::Mat &mask, const std::vector<Component> &comps, int normal_step) {
    cv::Mat out;
    bgr.convertTo(out, -1, 0.5, 0);
    cv::Mat tint(bgr.size(), CV_8UC3, cv::Scalar(255, 0, 255));
    cv::Mat fg;
    cv::addWeighted(bgr, 0.6, tint, 0.4, 0, fg);
    fg.copyTo(out, mask);
    for (const auto &c : comps) {
        const cv::Scalar colour = c.obstacle ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 255);
        std::vector<cv::Point> poly;
        for (const auto &p : c.contour)
            poly.emplace_back(static_cast<int>(p.x()), static_cast<int>(p.y()));
        cv::polylines(out, poly, true, colour, 1, cv::LINE_AA);
        for (std::size_t i = 0; i < c.contour.size(); i += static_cast<std::size_t>(std::max(1, normal_step))) {
            const Eigen::Vector2d a = c.contour[i], b = a + 10.0 * c.smoothed_normals[i];
            cv::line(out, {static_cast<int>(a.x()), static_cast<int>(a.y())},
                     {static_cast<int>(b.x()), static_cast<int>(b.y())}, {255, 255, 0}, 1, cv::LINE_AA);
        }
        cv::putText(out, std::to_string(c.id), {static_cast<int>(c.centroid.x()), static_cast<int>(c.centroid.y())},
                    cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2, cv::LINE_AA);
    }
    return out;
}

} // namespace brace::vision
