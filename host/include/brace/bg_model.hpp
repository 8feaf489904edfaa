// The background colour model of the original work, and the per-pixel segmentation it drives.
//
// Training: a 3D colour histogram (bins per channel, default 32) of the background pixels inside the
// field-of-view masks; a Gaussian (mean and full 3x3 covariance, in 8-bit BGR units) fitted to the
// histogram, weighted by the counts; every bin's value replaced by the Gaussian's value at the bin
// centre, relative to the Gaussian's peak (so a value is exp(-d^2/2) for Mahalanobis distance d, in
// (0, 1]). A pixel is foreground when its bin's value is below the threshold. The model never adapts:
// it stays fixed until retrained.
//
// Segmentation precomputes a bins^3 byte table (255 fg / 0 bg at the threshold), so each pixel costs
// three small table reads and one byte read from a 32 KB table: the frame loop is memory-bound.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "brace/expected.hpp"

namespace brace::vision {

inline constexpr int kBgModelVersion = 1;
// The `kind:` line of every background model file, whichever its method.
inline constexpr const char *kBgModelKind = "brace-background-model";
inline constexpr int kDefaultBins = 32;
// Automatic threshold: the Mahalanobis radius d_q that holds all but this fraction of the training
// pixels ...
inline constexpr double kAutoThresholdQuantile = 1e-4;
// ... times this factor (a scene's background is never quite the training background: shadows,
// another sheet tint); the threshold is exp(-(factor d_q)^2 / 2). Chosen on a generated tuning set
// that is not the bundled one (brace-scenes generate --seed 77 --count 16 --backgrounds 8), with the
// boundary refinement on: mean mask F1 1.5: 0.9885, 1.75: 0.9925, 2: 0.9930, 2.25: 0.9928,
// 2.5: 0.9911, 3: 0.931 (dark objects under vignetting fall inside the Gaussian beyond ~2.5).
inline constexpr double kAutoDistanceFactor = 2.0;

struct BgModel {
    int bins = kDefaultBins;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();    // B, G, R in 0..255
    Eigen::Matrix3d cov = Eigen::Matrix3d::Identity(); // full covariance (incl. bin-width correction)
    std::uint64_t pixels = 0;                          // training pixels counted
    std::array<std::vector<double>, 3> marginals;      // histogram counts per channel (B, G, R), bins each
    double threshold = 0;                              // foreground when value < threshold, in (0, 1)
    bool threshold_auto = true;                        // chosen by the automatic rule, not by the user

    // Gaussian value of bin (ib, ig, ir) relative to its peak, exp(-d^2/2).
    double value(int ib, int ig, int ir) const;
    // The bin of an 8-bit channel value.
    int bin_of(int channel_value) const { return channel_value * bins / 256; }
    // Mahalanobis distance whose value is `t`: sqrt(-2 ln t).
    static double distance_of(double t);
};

// The 3D histogram of training pixels, before the Gaussian fit.
class BgHistogram {
public:
    explicit BgHistogram(int bins = kDefaultBins);
    int bins() const { return bins_; }
    // Adds the pixels of an 8-bit BGR image where mask != 0 (an empty mask: every pixel).
    // Fails on a wrong type (not CV_8UC3), a mask of another size or type (CV_8UC1), or an empty mask.
    Expected<std::uint64_t> add(const cv::Mat &bgr, const cv::Mat &mask);
    std::uint64_t total() const { return total_; }
    const std::vector<std::uint64_t> &counts() const { return counts_; }

private:
    int bins_;
    std::vector<std::uint64_t> counts_; // bins^3, index (ib * bins + ig) * bins + ir
    std::uint64_t total_ = 0;
};

// Fits the Gaussian to the histogram. threshold: a user value in (0, 1), or <= 0 for the automatic
// rule (kAutoThresholdQuantile, kAutoDistanceFactor). Fails when the histogram is empty.
Expected<BgModel> fit_bg_model(const BgHistogram &hist, double threshold);

// Validates bins (1..256) and a user threshold (0 < t < 1) for a CLI: "" when fine, else the reason.
std::string bg_params_problem(int bins, std::optional<double> threshold);

// Boundary refinement of a thresholded mask. The per-pixel test flags a pixel as soon as its colour
// leaves the background's Gaussian, so a pixel that is only partly object (blurred by the optics and
// the ISP) is foreground: the raw mask is about 0.4 px too wide all round. Refinement re-decides the
// pixels within `band_px` of the mask's boundary by their object fraction: with O the mean colour of
// the mask pixels at least `sure_px` inside the boundary and B the mean of the background pixels at
// least `sure_px` outside it (inside the field of view), both within `window_px` of the pixel (all
// distances Chebyshev, in pixels of the raw mask), the
// pixel's colour c is taken as a mix of the two and its fraction is the projection of c - B on the
// line from B to O: alpha = (c - B).(O - B) / |O - B|^2; foreground iff alpha >= `fraction`. Local
// references follow the lighting gradient, vignetting and colour cast, which move the sheet's colour
// by more than the edge's contrast across the image; a shadow darkens the sheet along the sheet's
// own colour, and the shadowed sheet a few pixels out is part of B. Where a window has no object or
// no background reference, or |O - B| < min_contrast (8-bit units), the raw decision stays.
// sure_px and window_px were chosen on the tuning set named at kAutoDistanceFactor (sure 3: mean F1
// 0.9896, 2: 0.9911; window 3: 0.9898, 4 and 5: 0.9911, 7: 0.9907, at factor 2.5); the fraction is
// 1/2 by the ground truth's definition, not tuned.
struct RefineOptions {
    bool enabled = true;
    int band_px = 2;
    int sure_px = 2;
    int window_px = 4;
    double min_contrast = 10.0;
    double fraction = 0.5;
};

// Refines `mask` (CV_8UC1, 255/0, the image's size) in place; fov as for Segmenter::segment (empty:
// everywhere); pixels outside the fov stay 0. Returns the number of pixels changed. Keeps its scratch
// buffers per thread between calls (they grow to the largest area refined).
int refine_mask(const cv::Mat &bgr, const cv::Mat &fov, cv::Mat &mask, const RefineOptions &opt = {});

// [first, last + 1) of a row's nonzero bytes ({cols, cols} when there are none): the part of a
// field-of-view row the lookup visits.
std::pair<int, int> nonzero_span(const std::uint8_t *row, int cols);

// The model's foreground table at a threshold, the per-pixel lookup and the boundary refinement.
class Segmenter {
public:
    Segmenter(const BgModel &model, double threshold, RefineOptions refine = {});
    explicit Segmenter(const BgModel &model) : Segmenter(model, model.threshold) {}
    // out = 255 where the pixel is foreground and inside fov (fov empty: the whole image), else 0:
    // the per-pixel lookup, then refine_mask when refine.enabled (the default).
    // Fails on a non-CV_8UC3 image or a fov of another size or type than CV_8UC1.
    Expected<cv::Mat> segment(const cv::Mat &bgr, const cv::Mat &fov) const;
    // The per-pixel lookup alone into a preallocated CV_8UC1 `out` of the image's size (no checks,
    // no refinement: the benchmark loop).
    void segment_into(const cv::Mat &bgr, const cv::Mat &fov, cv::Mat &out) const;
    const std::vector<std::uint8_t> &table() const { return table_; }
    const RefineOptions &refine() const { return refine_; }

private:
    RefineOptions refine_;
    int bins_;
    int shift_ = -1; // >= 0 when bins is a power of two: bin = value >> shift
    std::array<std::uint32_t, 256> lut_b_{}, lut_g_{}, lut_r_{};
    std::vector<std::uint8_t> table_; // bins^3: 255 foreground, 0 background
};

// model.yml: YAML with version, kind, bins, mean, covariance, marginals, threshold, pixel count and an
// FNV-1a checksum over all of them. Loading refuses other versions, truncated or corrupt files.
std::string bg_model_to_yaml(const BgModel &m);
Expected<BgModel> bg_model_from_yaml(const std::string &text);
Expected<BgModel> load_bg_model(const std::string &path);
void save_bg_model(const std::string &path, const BgModel &m); // atomic; throws std::runtime_error on I/O

// A picture of the model: per channel the histogram marginal, the Gaussian's marginal and the
// threshold's Mahalanobis radius around the mean; and the threshold and the Gaussian's numbers.
cv::Mat plot_bg_model(const BgModel &m);

} // namespace brace::vision
