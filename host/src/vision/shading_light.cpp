// A frame's light relative to the shading model: white balance and a smooth brightness field, from
// one sample per cell (see brace/shading_model.hpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "brace/shading_model.hpp"

namespace brace::vision {
namespace {

// Samples far from the sheet's colour are objects (or the sheet under light of another colour) and
// must not steer the estimate: colour within kWhiteGateDeg of the expected colour to take part in the
// white balance, and within the loose cone below (after it) to take part in the brightness fit. Both
// are wider than any light this model is meant for and narrower than the hard colours' 18 degrees.
constexpr double kWhiteGateDeg = 12.0;
constexpr double kLooseFloor = 6.0, kLooseSlope = 0.12;
// Log-brightness residuals beyond these are shadows or objects of the sheet's colour: the fit is
// repeated without them, first loosely (the fit over every sample is pulled toward the shadows).
constexpr std::array<double, 2> kTrims = {0.25, 0.12};
constexpr int kMinFitSamples = 12;
// One sample (the mean of 3 x 3 pixels) at the centre of every 3rd cell of every 3rd row: about 270
// on the sheet of a 1280 x 800 frame, enough for six coefficients and three medians (one per cell
// was no better on the tuning set, and 9x slower).
constexpr int kSampleStride = 3;

struct Sample {
    double x, y;       // image coordinates / image size
    Eigen::Vector3d c; // mean colour around the cell centre
    Eigen::Vector3d e; // the cell's expected colour
};

std::vector<Sample> cell_samples(const ShadingModel &m, const cv::Mat &bgr, const cv::Mat &fov) {
    std::vector<Sample> out;
    out.reserve(static_cast<std::size_t>(m.cols * m.rows / (kSampleStride * kSampleStride) + m.cols + m.rows));
    for (int cy = kSampleStride / 2; cy < m.rows; cy += kSampleStride) {
        const int y = std::clamp(cy * m.cell_px + m.cell_px / 2, 1, bgr.rows - 2);
        for (int cx = kSampleStride / 2; cx < m.cols; cx += kSampleStride) {
            const int x = std::clamp(cx * m.cell_px + m.cell_px / 2, 1, bgr.cols - 2);
            if (!fov.empty() && fov.at<std::uint8_t>(y, x) == 0)
                continue;
            Eigen::Vector3d c = Eigen::Vector3d::Zero();
            for (int dy = -1; dy <= 1; ++dy) {
                const auto *p = bgr.ptr<std::uint8_t>(y + dy) + 3 * (x - 1);
                for (int k = 0; k < 9; ++k)
                    c(k % 3) += p[k];
            }
            out.push_back({x / static_cast<double>(bgr.cols), y / static_cast<double>(bgr.rows), c / 9.0,
                           m.cell(cx, cy).cast<double>()});
        }
    }
    return out;
}

double median_of(std::vector<double> v) {
    if (v.empty())
        return 1.0;
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// Per-channel gains of the light relative to the training's, normalised to mean 1: the median over
// the samples near the sheet's colour of their colour / expected colour, each sample's ratios
// normalised to mean 1 (so that brightness drops out).
Eigen::Vector3d white_balance(const std::vector<Sample> &s) {
    const double cos_gate = std::cos(kWhiteGateDeg * M_PI / 180.0);
    std::array<std::vector<double>, 3> ratios;
    for (const auto &p : s) {
        if (p.c.dot(p.e) < cos_gate * p.c.norm() * p.e.norm() || p.c.minCoeff() < 1.0)
            continue;
        const Eigen::Vector3d r = p.c.cwiseQuotient(p.e);
        for (int k = 0; k < 3; ++k)
            ratios[k].push_back(r(k) / r.mean());
    }
    if (ratios[0].empty())
        return Eigen::Vector3d::Ones();
    Eigen::Vector3d w(median_of(ratios[0]), median_of(ratios[1]), median_of(ratios[2]));
    return w / w.mean();
}

std::array<double, 6> terms(double x, double y) {
    return {1.0, x, y, x * x, x * y, y * y};
}

// Least squares of log brightness on the quadratic terms, over the samples whose residual under
// `prev` is within `trim` (all, when prev is null). False when too few samples are left.
bool fit_quadratic(const std::vector<std::pair<Sample, double>> &pts, const std::array<double, 6> *prev, double trim,
                   std::array<double, 6> &q) {
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    int n = 0;
    for (const auto &[s, lg] : pts) {
        const auto t = terms(s.x, s.y);
        const Eigen::Map<const Eigen::Matrix<double, 6, 1>> v(t.data());
        if (prev != nullptr && std::abs(lg - v.dot(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(prev->data()))) > trim)
            continue;
        a += v * v.transpose();
        b += lg * v;
        ++n;
    }
    if (n < kMinFitSamples)
        return false;
    const Eigen::Matrix<double, 6, 1> sol = (a + 1e-9 * Eigen::Matrix<double, 6, 6>::Identity()).ldlt().solve(b);
    std::copy(sol.data(), sol.data() + 6, q.begin());
    return true;
}

} // namespace

double FrameLight::brightness_at(double x_px, double y_px, cv::Size size) const {
    const auto t = terms(x_px / size.width, y_px / size.height);
    double s = 0;
    for (int k = 0; k < 6; ++k)
        s += brightness_poly[static_cast<std::size_t>(k)] * t[static_cast<std::size_t>(k)];
    return std::exp(s);
}

FrameLight estimate_light(const ShadingModel &m, const cv::Mat &bgr, const cv::Mat &fov) {
    FrameLight l;
    const auto samples = cell_samples(m, bgr, fov);
    l.samples = static_cast<int>(samples.size());
    l.white = white_balance(samples);
    std::vector<std::pair<Sample, double>> sheet; // samples of the sheet's colour, log brightness ratio
    std::vector<double> ratios;
    for (const auto &s : samples) {
        const Eigen::Vector3d e = s.e.cwiseProduct(l.white);
        const double alpha = s.c.dot(e) / e.squaredNorm();
        const double d = (s.c - alpha * e).norm();
        if (alpha <= 0.02 || d > std::max(kLooseFloor, kLooseSlope * alpha * e.norm()))
            continue;
        sheet.emplace_back(s, std::log(alpha));
        ratios.push_back(alpha);
    }
    l.matching = samples.empty() ? 0.0 : static_cast<double>(sheet.size()) / static_cast<double>(samples.size());
    l.gain = median_of(ratios);
    l.brightness_poly = {std::log(l.gain), 0, 0, 0, 0, 0};
    std::array<double, 6> q{};
    if (fit_quadratic(sheet, nullptr, 0, q)) {
        for (double trim : kTrims) {
            std::array<double, 6> next{};
            if (!fit_quadratic(sheet, &q, trim, next))
                break;
            q = next;
        }
        l.brightness_poly = q;
    }
    return l;
}

} // namespace brace::vision
