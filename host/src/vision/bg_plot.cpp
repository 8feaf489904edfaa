// The picture `brace bg show` writes (see plot_bg_model in brace/bg_model.hpp).
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "brace/bg_model.hpp"

namespace brace::vision {

namespace {

constexpr int kPanelW = 600, kPanelH = 220, kMargin = 40, kTextH = 120;

void draw_panel(cv::Mat &img, int top, int channel, const BgModel &m, double radius) {
    static const cv::Scalar colours[3] = {{200, 60, 30}, {40, 160, 40}, {40, 40, 200}};
    static const char *names[3] = {"blue", "green", "red"};
    const cv::Rect area(kMargin, top, kPanelW, kPanelH);
    cv::rectangle(img, area, {120, 120, 120}, 1);
    const auto &hist = m.marginals[channel];
    const int n = m.bins;
    const double w = 256.0 / n, sd = std::sqrt(m.cov(channel, channel)), mu = m.mean(channel);
    const double total = static_cast<double>(m.pixels);
    // Gaussian marginal as expected counts per bin.
    auto gauss = [&](double x) {
        return total * w / (sd * std::sqrt(2 * M_PI)) * std::exp(-0.5 * std::pow((x - mu) / sd, 2));
    };
    double peak = gauss(mu);
    for (double c : hist)
        peak = std::max(peak, c);
    auto px = [&](double x) { return area.x + static_cast<int>(std::lround(x / 256.0 * kPanelW)); };
    auto py = [&](double c) { return area.y + kPanelH - static_cast<int>(std::lround(c / peak * (kPanelH - 10))); };
    for (int i = 0; i < n; ++i) {
        cv::rectangle(img, cv::Point(px(i * w), py(hist[i])), cv::Point(px((i + 1) * w) - 1, area.y + kPanelH),
                      colours[channel] * 0.5 + cv::Scalar(127, 127, 127), cv::FILLED);
    }
    std::vector<cv::Point> curve;
    for (int x = 0; x <= 256; ++x)
        curve.emplace_back(px(x), py(gauss(x)));
    cv::polylines(img, curve, false, colours[channel], 2, cv::LINE_AA);
    for (double s : {-1.0, 1.0}) {
        const double x = std::clamp(mu + s * radius * sd, 0.0, 256.0);
        cv::line(img, {px(x), area.y}, {px(x), area.y + kPanelH}, {0, 0, 0}, 1, cv::LINE_AA);
    }
    char label[128];
    std::snprintf(label, sizeof label, "%s: mean %.1f, sd %.2f", names[channel], mu, sd);
    cv::putText(img, label, {area.x + 5, area.y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    for (int v : {0, 64, 128, 192, 255}) {
        cv::putText(img, std::to_string(v), {px(v) - 8, area.y + kPanelH + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    {60, 60, 60}, 1, cv::LINE_AA);
    }
}

} // namespace

cv::Mat plot_bg_model(const BgModel &m) {
    const int h = kTextH + 3 * (kPanelH + kMargin);
    cv::Mat img(h, kPanelW + 2 * kMargin, CV_8UC3, cv::Scalar(255, 255, 255));
    const double radius = BgModel::distance_of(m.threshold);
    char line[256];
    std::snprintf(line, sizeof line, "brace background model: %d bins/channel, %llu pixels", m.bins,
                  static_cast<unsigned long long>(m.pixels));
    cv::putText(img, line, {kMargin, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
    std::snprintf(line, sizeof line, "threshold %.3g (%s): foreground beyond Mahalanobis distance %.2f", m.threshold,
                  m.threshold_auto ? "auto" : "user", radius);
    cv::putText(img, line, {kMargin, 58}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    std::snprintf(line, sizeof line, "bars: histogram marginal; curve: Gaussian marginal; lines: mean +- %.2f sd",
                  radius);
    cv::putText(img, line, {kMargin, 84}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    for (int c = 0; c < 3; ++c)
        draw_panel(img, kTextH + c * (kPanelH + kMargin), c, m, radius);
    return img;
}

} // namespace brace::vision
