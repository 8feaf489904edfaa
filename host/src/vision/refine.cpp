// Boundary refinement of a thresholded mask by each edge pixel's object fraction (see brace/bg_model.hpp).
#include <algorithm>
#include <array>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "brace/bg_model.hpp"

namespace brace::vision {
namespace {

cv::Mat square(int radius) { return cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1)); }

// Pixel classes of the reference map.
constexpr std::uint8_t kNone = 0, kObject = 1, kBackground = 2;

}  // namespace

int refine_mask(const cv::Mat &bgr, const cv::Mat &fov, cv::Mat &mask, const RefineOptions &opt) {
    if (!opt.enabled || bgr.empty() || bgr.type() != CV_8UC3 || mask.type() != CV_8UC1 || mask.size() != bgr.size()) {
        return 0;
    }
    if (!fov.empty() && (fov.type() != CV_8UC1 || fov.size() != bgr.size())) return 0;
    const int band = std::max(1, opt.band_px), sure = std::max(1, opt.sure_px), win = std::max(sure, opt.window_px);
    // Work inside the mask's bounding box grown by everything the decisions look at.
    const cv::Rect all(0, 0, bgr.cols, bgr.rows);
    const cv::Rect box = cv::boundingRect(mask);
    if (box.area() == 0) return 0;
    const int pad = std::max(band, sure) + win + 1;
    const cv::Rect roi = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & all;
    const cv::Mat raw = mask(roi).clone(), img = bgr(roi);
    const cv::Mat in_fov = fov.empty() ? cv::Mat(roi.size(), CV_8UC1, cv::Scalar(255)) : fov(roi);
    // Band: within `band` of the boundary on either side. References: object pixels `sure` deep inside
    // the mask, background pixels `sure` outside it and inside the field of view.
    cv::Mat grown, shrunk, deep, near;
    cv::dilate(raw, grown, square(band));
    cv::erode(raw, shrunk, square(band));
    if (sure == band) {  // the defaults: the reference regions are the band's own edges
        deep = shrunk;
        near = grown;
    } else {
        cv::erode(raw, deep, square(sure));
        cv::dilate(raw, near, square(sure));
    }
    cv::Mat cls(roi.size(), CV_8UC1, cv::Scalar(kNone));
    cls.setTo(kObject, deep);
    cv::Mat far_bg = (near == 0) & (in_fov != 0);
    cls.setTo(kBackground, far_bg);

    const double min_contrast2 = opt.min_contrast * opt.min_contrast;
    const int rows = roi.height, cols = roi.width;
    // Per run of band pixels in a row: the window's column sums per class ({count, B, G, R}), their
    // prefix sums along the row, and each pixel's window sum as a difference of two prefixes.
    using Acc = std::array<std::int32_t, 4>;
    std::vector<std::array<Acc, 3>> prefix(static_cast<std::size_t>(cols) + 1);
    int changed = 0;
    for (int y = 0; y < rows; ++y) {
        const std::uint8_t *g = grown.ptr<std::uint8_t>(y), *s = shrunk.ptr<std::uint8_t>(y);
        const std::uint8_t *f = in_fov.ptr<std::uint8_t>(y);
        const std::uint8_t *c = img.ptr<std::uint8_t>(y);
        std::uint8_t *out = mask.ptr<std::uint8_t>(roi.y + y) + roi.x;
        const int y0 = std::max(0, y - win), y1 = std::min(rows - 1, y + win);
        const auto in_band = [&](int x) { return g[x] != 0 && s[x] == 0 && f[x] != 0; };
        for (int x = 0; x < cols; ++x) {
            if (!in_band(x)) continue;
            int end = x;
            while (end + 1 < cols && in_band(end + 1)) ++end;
            const int u0 = std::max(0, x - win), u1 = std::min(cols - 1, end + win);
            prefix[0] = {};
            for (int u = u0; u <= u1; ++u) {
                std::array<Acc, 3> col = prefix[static_cast<std::size_t>(u - u0)];
                for (int v = y0; v <= y1; ++v) {
                    const std::uint8_t *p = img.ptr<std::uint8_t>(v) + 3 * u;
                    Acc &a = col[cls.ptr<std::uint8_t>(v)[u]];
                    a[0] += 1;
                    a[1] += p[0];
                    a[2] += p[1];
                    a[3] += p[2];
                }
                prefix[static_cast<std::size_t>(u - u0 + 1)] = col;
            }
            for (int px = x; px <= end; ++px) {
                const auto &hi = prefix[static_cast<std::size_t>(std::min(cols - 1, px + win) - u0 + 1)];
                const auto &lo = prefix[static_cast<std::size_t>(std::max(0, px - win) - u0)];
                const int no = hi[kObject][0] - lo[kObject][0], nb = hi[kBackground][0] - lo[kBackground][0];
                if (no == 0 || nb == 0) continue;
                double dd = 0, de = 0;
                for (int ch = 0; ch < 3; ++ch) {
                    const double bm = static_cast<double>(hi[kBackground][ch + 1] - lo[kBackground][ch + 1]) / nb;
                    const double d = static_cast<double>(hi[kObject][ch + 1] - lo[kObject][ch + 1]) / no - bm;  // O - B
                    dd += d * d;
                    de += d * (c[3 * px + ch] - bm);  // (c - B).(O - B)
                }
                if (dd < min_contrast2) continue;
                const std::uint8_t v = de >= opt.fraction * dd ? 255 : 0;
                if (v != out[px]) {
                    out[px] = v;
                    ++changed;
                }
            }
            x = end;
        }
    }
    return changed;
}

}  // namespace brace::vision
