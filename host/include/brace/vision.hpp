// brace vision: image files in and out, and mask quality. The background model is in bg_model.hpp,
// components and contours in components.hpp; this header includes both.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "brace/bg_model.hpp"
#include "brace/components.hpp"
#include "brace/expected.hpp"

namespace brace::vision {

// An 8-bit, 3-channel colour image (BGR). Fails, naming the file, when it is missing, not an image,
// not 8-bit, or has another channel count (grey, or with alpha); or, with a non-empty `size`, another size.
Expected<cv::Mat> read_colour_image(const std::string &path, cv::Size size = {});
// An 8-bit one-channel mask (0 = out). Fails as above; `require_nonzero` refuses an all-zero mask.
Expected<cv::Mat> read_mask(const std::string &path, cv::Size size = {}, bool require_nonzero = true);
// PNG bytes of img; throws std::runtime_error when OpenCV cannot encode it.
std::string encode_png(const cv::Mat &img);
// PNG-encodes img and writes it atomically; throws std::runtime_error on failure.
void write_png_atomic(const std::string &path, const cv::Mat &img);
// Files matching a shell glob, sorted; fails when none match.
Expected<std::vector<std::string>> expand_glob(const std::string &pattern);

// True when a window can be shown (DISPLAY or WAYLAND_DISPLAY is set).
bool display_available();

// Foreground F1 of `mask` against `truth` (both != 0 = foreground), counted where `region` != 0
// (empty region: everywhere). Two empty masks score 1.
struct MaskScore {
    std::uint64_t tp = 0, fp = 0, fn = 0;
    double precision() const;
    double recall() const;
    double f1() const;
};
MaskScore score_mask(const cv::Mat &mask, const cv::Mat &truth, const cv::Mat &region);

// The overlay picture of `brace segment`: the image dimmed where background, foreground tinted, each
// component's contour, a few normals (every `normal_step` points) and its id; the obstacle in red.
cv::Mat draw_overlay(const cv::Mat &bgr, const cv::Mat &mask, const std::vector<Component> &comps,
                     int normal_step = 12);

} // namespace brace::vision
