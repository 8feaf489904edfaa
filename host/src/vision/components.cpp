// Components, contours and normals (see brace/components.hpp).
#include "brace/components.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

namespace brace::vision {

namespace {

// Outward normal from the contour's tangent, for points where the smoothed mask is flat (a one-pixel
// wide part, whose two sides cancel): the tangent turned to the outside of the contour's orientation.
Eigen::Vector2d tangent_normal(const std::vector<Eigen::Vector2d> &c, std::size_t i, double orientation,
                               const Eigen::Vector2d &centroid) {
    const std::size_t n = c.size();
    const Eigen::Vector2d t = c[(i + 1) % n] - c[(i + n - 1) % n];
    Eigen::Vector2d nrm = orientation * Eigen::Vector2d(t.y(), -t.x());
    if (nrm.norm() < 1e-9)
        nrm = c[i] - centroid;
    if (nrm.norm() < 1e-9)
        nrm = Eigen::Vector2d(1, 0);
    return nrm.normalized();
}

// A gradient below this is the float noise of a mask flat by symmetry (a straight edge's gradient is
// about 1 / (sqrt(2 pi) sigma), 0.2 at sigma 2).
constexpr double kFlatGradient = 1e-3;

double signed_area(const std::vector<Eigen::Vector2d> &c) {
    double a = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        const auto &p = c[i], &q = c[(i + 1) % c.size()];
        a += p.x() * q.y() - q.x() * p.y();
    }
    return 0.5 * a;
}

// Contour and raw normals of one component (label `label` of `labels`) inside `roi`.
void trace(const cv::Mat &labels, int label, const cv::Rect &roi, double sigma, Component &comp) {
    cv::Mat bin = (labels(roi) == label); // 255 inside
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(bin, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    if (contours.empty())
        return;
    const auto &best = *std::max_element(contours.begin(), contours.end(),
                                         [](const auto &a, const auto &b) { return a.size() < b.size(); });
    cv::Mat smooth;
    bin.convertTo(smooth, CV_32F, 1.0 / 255.0);
    if (sigma > 0)
        cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
    for (const auto &p : best)
        comp.contour.emplace_back(p.x + roi.x, p.y + roi.y);
    const double orientation = signed_area(comp.contour) >= 0 ? 1.0 : -1.0;
    auto at = [&](int y, int x) {
        return static_cast<double>(
            smooth.at<float>(std::clamp(y, 0, smooth.rows - 1), std::clamp(x, 0, smooth.cols - 1)));
    };
    comp.normals.reserve(best.size());
    for (std::size_t i = 0; i < best.size(); ++i) {
        const int x = best[i].x, y = best[i].y;
        const Eigen::Vector2d g(0.5 * (at(y, x + 1) - at(y, x - 1)), 0.5 * (at(y + 1, x) - at(y - 1, x)));
        comp.normals.push_back(g.norm() > kFlatGradient ? Eigen::Vector2d(-g.normalized())
                                                        : tangent_normal(comp.contour, i, orientation, comp.centroid));
    }
}

std::string options_problem(const ComponentOptions &o) {
    if (!(o.min_area_px >= 0) || !(o.max_area_px >= o.min_area_px))
        return "area limits need 0 <= min <= max";
    if ((o.min_area_mm2 || o.max_area_mm2 || o.obstacle_table_mm) && o.calibration == nullptr) {
        return "mm^2 area limits and an obstacle table position need a calibration";
    }
    if (!(o.gradient_sigma_px >= 0) || !(o.smoothing_scale_px >= 0))
        return "smoothing scales must be >= 0";
    return "";
}

nlohmann::json xy(const Eigen::Vector2d &p, double quantum) {
    return nlohmann::json::array({std::round(p.x() / quantum) * quantum, std::round(p.y() / quantum) * quantum});
}

nlohmann::json xy_list(const std::vector<Eigen::Vector2d> &v, double quantum) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto &p : v)
        a.push_back(xy(p, quantum));
    return a;
}

// The component's area in mm^2 and centroid on the table (opt.calibration set); why not, or "".
std::string place_on_table(const ComponentOptions &opt, Component &c) {
    auto scale = opt.calibration->mm2_per_px(c.centroid);
    auto ct = opt.calibration->to_table(c.centroid);
    if (!scale || !ct)
        return "cannot map component at pixel centroid to the table (" + (scale ? ct.error : scale.error) + ")";
    c.area_mm2 = c.area_px * *scale;
    c.centroid_table_mm = ct->point;
    return "";
}

// Whether the component's area in mm^2 (place_on_table) is within the options' limits.
bool area_mm2_kept(const ComponentOptions &opt, const Component &c) {
    return !((opt.min_area_mm2 && *c.area_mm2 < *opt.min_area_mm2) ||
             (opt.max_area_mm2 && *c.area_mm2 > *opt.max_area_mm2));
}

// The component's contour on the table (opt.calibration set); why not, or "".
std::string contour_on_table(const ComponentOptions &opt, Component &c) {
    for (const auto &p : c.contour) {
        auto t = opt.calibration->to_table(p);
        if (!t)
            return "cannot map a contour point to the table (" + t.error + ")";
        c.contour_table_mm.push_back(t->point);
    }
    return "";
}

// Marks the obstacle among the kept components `out` (label_of: the label of each in `labels`), by
// its id or by its table position; why it cannot, or "".
std::string mark_obstacle(const ComponentOptions &opt, const cv::Mat &labels, const std::vector<int> &label_of,
                          std::vector<Component> &out) {
    if (opt.obstacle_id) {
        if (*opt.obstacle_id < 1 || *opt.obstacle_id > static_cast<int>(out.size())) {
            return "obstacle component " + std::to_string(*opt.obstacle_id) + " does not exist (" +
                   std::to_string(out.size()) + " components kept)";
        }
        out[*opt.obstacle_id - 1].obstacle = true;
    } else if (opt.obstacle_table_mm) {
        auto px = opt.calibration->to_image(*opt.obstacle_table_mm);
        if (!px)
            return "cannot map the obstacle position to the image (" + px.error + ")";
        const cv::Point p(static_cast<int>(std::lround(px->point.x())), static_cast<int>(std::lround(px->point.y())));
        const int l = cv::Rect(0, 0, labels.cols, labels.rows).contains(p) ? labels.at<int>(p) : 0;
        const auto it = std::find(label_of.begin(), label_of.end(), l);
        if (l == 0 || it == label_of.end()) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "no kept component at the obstacle position (%.1f, %.1f) mm = pixel (%d, %d)",
                          opt.obstacle_table_mm->x(), opt.obstacle_table_mm->y(), p.x, p.y);
            return buf;
        }
        out[static_cast<std::size_t>(it - label_of.begin())].obstacle = true;
    }
    return "";
}

} // namespace

std::vector<Eigen::Vector2d> smooth_along_contour(const std::vector<Eigen::Vector2d> &normals, double sigma) {
    const int n = static_cast<int>(normals.size());
    if (n == 0 || sigma <= 0)
        return normals;
    const int half = std::min(static_cast<int>(std::ceil(3 * sigma)), (n - 1) / 2);
    std::vector<double> w(static_cast<std::size_t>(half) + 1);
    for (int k = 0; k <= half; ++k)
        w[k] = std::exp(-0.5 * k * k / (sigma * sigma));
    std::vector<Eigen::Vector2d> out(normals.size());
    for (int i = 0; i < n; ++i) {
        Eigen::Vector2d s = w[0] * normals[i];
        for (int k = 1; k <= half; ++k)
            s += w[k] * (normals[(i + k) % n] + normals[(i - k + n) % n]);
        out[i] = s.norm() > 1e-12 ? Eigen::Vector2d(s.normalized()) : normals[i];
    }
    return out;
}

Expected<std::vector<Component>> find_components(const cv::Mat &mask, const ComponentOptions &opt) {
    using R = Expected<std::vector<Component>>;
    if (mask.empty() || mask.type() != CV_8UC1)
        return R::fail("mask is not a one-channel 8-bit image");
    if (const auto why = options_problem(opt); !why.empty())
        return R::fail("bad component options (" + why + ")");
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask != 0, labels, stats, centroids, 8, CV_32S);
    std::vector<Component> out;
    const int pad = static_cast<int>(std::ceil(3 * opt.gradient_sigma_px)) + 2;
    const cv::Rect image(0, 0, mask.cols, mask.rows);
    std::vector<int> label_of;
    for (int l = 1; l < n; ++l) {
        Component c;
        c.area_px = stats.at<int>(l, cv::CC_STAT_AREA);
        if (c.area_px < opt.min_area_px || c.area_px > opt.max_area_px)
            continue;
        c.centroid = {centroids.at<double>(l, 0), centroids.at<double>(l, 1)};
        if (opt.calibration != nullptr) {
            if (const auto why = place_on_table(opt, c); !why.empty())
                return R::fail(why);
            if (!area_mm2_kept(opt, c))
                continue;
        }
        c.bbox = cv::Rect(stats.at<int>(l, cv::CC_STAT_LEFT), stats.at<int>(l, cv::CC_STAT_TOP),
                          stats.at<int>(l, cv::CC_STAT_WIDTH), stats.at<int>(l, cv::CC_STAT_HEIGHT));
        const cv::Rect roi =
            cv::Rect(c.bbox.x - pad, c.bbox.y - pad, c.bbox.width + 2 * pad, c.bbox.height + 2 * pad) & image;
        trace(labels, l, roi, opt.gradient_sigma_px, c);
        c.smoothed_normals = smooth_along_contour(c.normals, opt.smoothing_scale_px);
        if (opt.calibration != nullptr) {
            if (const auto why = contour_on_table(opt, c); !why.empty())
                return R::fail(why);
        }
        c.id = static_cast<int>(out.size()) + 1;
        out.push_back(std::move(c));
        label_of.push_back(l);
    }
    if (const auto why = mark_obstacle(opt, labels, label_of, out); !why.empty())
        return R::fail(why);
    return R::ok(std::move(out));
}

std::string components_to_json(const std::vector<Component> &comps, const ComponentOptions &opt,
                               const std::string &image_path, cv::Size size) {
    nlohmann::json doc;
    doc["version"] = kComponentsVersion;
    doc["image"] = image_path;
    doc["image_size"] = {size.width, size.height};
    doc["units"] = {{"image", "px (column, row), pixel centres at integers"}, {"table", "mm"}};
    doc["options"] = {
        {"min_area_px", opt.min_area_px},
        {"max_area_px", std::isfinite(opt.max_area_px) ? nlohmann::json(opt.max_area_px) : nlohmann::json()},
        {"gradient_sigma_px", opt.gradient_sigma_px},
        {"smoothing_scale_px", opt.smoothing_scale_px}};
    if (opt.min_area_mm2)
        doc["options"]["min_area_mm2"] = *opt.min_area_mm2;
    if (opt.max_area_mm2)
        doc["options"]["max_area_mm2"] = *opt.max_area_mm2;
    doc["obstacle_id"] = nullptr;
    nlohmann::json list = nlohmann::json::array();
    for (const auto &c : comps) {
        nlohmann::json j;
        j["id"] = c.id;
        j["area_px"] = c.area_px;
        if (c.area_mm2)
            j["area_mm2"] = std::round(*c.area_mm2 * 1000) / 1000;
        j["bbox"] = {c.bbox.x, c.bbox.y, c.bbox.width, c.bbox.height};
        j["centroid"] = xy(c.centroid, 1e-4);
        if (c.centroid_table_mm)
            j["centroid_table_mm"] = xy(*c.centroid_table_mm, 1e-4);
        j["obstacle"] = c.obstacle;
        if (c.obstacle)
            doc["obstacle_id"] = c.id;
        j["contour"] = xy_list(c.contour, 1e-4);
        j["normals"] = xy_list(c.normals, 1e-6);
        j["smoothed_normals"] = xy_list(c.smoothed_normals, 1e-6);
        if (!c.contour_table_mm.empty())
            j["contour_table_mm"] = xy_list(c.contour_table_mm, 1e-4);
        list.push_back(std::move(j));
    }
    doc["components"] = std::move(list);
    return doc.dump() + "\n";
}

} // namespace brace::vision
