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

// Raw normals of one component from its own mask `bin` (255 inside, 0 elsewhere, covering `roi`) and
// its outer contour (image pixels).
void trace(const cv::Mat &bin, const cv::Rect &roi, double sigma, Component &comp) {
    cv::Mat smooth;
    bin.convertTo(smooth, CV_32F, 1.0 / 255.0);
    if (sigma > 0)
        cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), sigma, sigma, cv::BORDER_CONSTANT);
    const double orientation = signed_area(comp.contour) >= 0 ? 1.0 : -1.0;
    auto at = [&](int y, int x) {
        return static_cast<double>(
            smooth.at<float>(std::clamp(y, 0, smooth.rows - 1), std::clamp(x, 0, smooth.cols - 1)));
    };
    comp.normals.reserve(comp.contour.size());
    for (std::size_t i = 0; i < comp.contour.size(); ++i) {
        const int x = static_cast<int>(comp.contour[i].x()) - roi.x, y = static_cast<int>(comp.contour[i].y()) - roi.y;
        const Eigen::Vector2d g(0.5 * (at(y, x + 1) - at(y, x - 1)), 0.5 * (at(y + 1, x) - at(y - 1, x)));
        comp.normals.push_back(g.norm() > kFlatGradient ? Eigen::Vector2d(-g.normalized())
                                                        : tangent_normal(comp.contour, i, orientation, comp.centroid));
    }
}

// One 8-connected region of the mask, from the contour tree: its outer border and, inside the padded
// bounding box, its own pixels (the mask inside the border, minus the regions nested in its holes).
struct Region {
    const std::vector<cv::Point> *border = nullptr;
    cv::Rect roi;    // the bounding box grown by the smoothing pad, clipped to the image
    cv::Mat bin;     // roi-sized, 255 on the region's pixels
    cv::Point first; // its first pixel in raster order: components are numbered in that order
};

// Regions of `mask` (8-bit, nonzero = foreground) in raster order of their first pixels: the outer
// borders of findContours' tree are the 8-connected regions, each region's pixels the mask within its
// filled border minus the filled borders of the regions inside its holes. Regions whose bounding box
// holds fewer than min_area pixels cannot be kept and are skipped (noise specks, cheaply).
std::vector<Region> regions_of(const cv::Mat &mask, int pad, double min_area,
                               std::vector<std::vector<cv::Point>> &borders) {
    std::vector<cv::Vec4i> tree; // next, previous, first child, parent
    cv::findContours(mask, borders, tree, cv::RETR_TREE, cv::CHAIN_APPROX_NONE);
    const cv::Rect image(0, 0, mask.cols, mask.rows);
    std::vector<Region> out;
    for (std::size_t i = 0; i < borders.size(); ++i) {
        int depth = 0;
        for (int p = tree[i][3]; p >= 0; p = tree[static_cast<std::size_t>(p)][3])
            ++depth;
        if (depth % 2 != 0)
            continue; // a hole's border
        const cv::Rect box = cv::boundingRect(borders[i]);
        if (box.area() < min_area)
            continue;
        Region r;
        r.border = &borders[i];
        r.roi = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & image;
        r.bin = cv::Mat::zeros(r.roi.size(), CV_8U);
        const cv::Point shift(-r.roi.x, -r.roi.y);
        cv::drawContours(r.bin, borders, static_cast<int>(i), 255, cv::FILLED, cv::LINE_8, cv::noArray(), 0, shift);
        for (int hole = tree[i][2]; hole >= 0; hole = tree[static_cast<std::size_t>(hole)][0]) {
            for (int in = tree[static_cast<std::size_t>(hole)][2]; in >= 0; in = tree[static_cast<std::size_t>(in)][0])
                cv::drawContours(r.bin, borders, in, 0, cv::FILLED, cv::LINE_8, cv::noArray(), 0, shift);
        }
        cv::bitwise_and(r.bin, mask(r.roi), r.bin);
        r.first = *std::min_element(borders[i].begin(), borders[i].end(), [](const cv::Point &a, const cv::Point &b) {
            return a.y != b.y ? a.y < b.y : a.x < b.x;
        });
        out.push_back(std::move(r));
    }
    std::sort(out.begin(), out.end(), [](const Region &a, const Region &b) {
        return a.first.y != b.first.y ? a.first.y < b.first.y : a.first.x < b.first.x;
    });
    return out;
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
    const Eigen::Vector2d q = quantised(p, quantum);
    return nlohmann::json::array({q.x(), q.y()});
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

// Marks the obstacle among the kept components `out` (kept: their regions), by its id or by its
// table position; why it cannot, or "".
std::string mark_obstacle(const ComponentOptions &opt, const std::vector<const Region *> &kept,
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
        const auto it = std::find_if(kept.begin(), kept.end(), [&](const Region *r) {
            return r->roi.contains(p) && r->bin.at<uint8_t>(p.y - r->roi.y, p.x - r->roi.x) != 0;
        });
        if (it == kept.end()) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "no kept component at the obstacle position (%.1f, %.1f) mm = pixel (%d, %d)",
                          opt.obstacle_table_mm->x(), opt.obstacle_table_mm->y(), p.x, p.y);
            return buf;
        }
        out[static_cast<std::size_t>(it - kept.begin())].obstacle = true;
    }
    return "";
}

// The component of one region, or nullopt when its area is outside the limits; fails when the
// calibration cannot map it.
Expected<std::optional<Component>> component_of(const Region &r, const ComponentOptions &opt) {
    using R = Expected<std::optional<Component>>;
    Component c;
    const cv::Moments m = cv::moments(r.bin, true);
    c.area_px = m.m00;
    if (c.area_px < opt.min_area_px || c.area_px > opt.max_area_px)
        return R::ok(std::nullopt);
    c.centroid = {r.roi.x + m.m10 / m.m00, r.roi.y + m.m01 / m.m00};
    if (opt.calibration != nullptr) {
        if (const auto why = place_on_table(opt, c); !why.empty())
            return R::fail(why);
        if (!area_mm2_kept(opt, c))
            return R::ok(std::nullopt);
    }
    c.bbox = cv::boundingRect(*r.border);
    for (const auto &p : *r.border)
        c.contour.emplace_back(p.x, p.y);
    trace(r.bin, r.roi, opt.gradient_sigma_px, c);
    c.smoothed_normals = smooth_along_contour(c.normals, opt.smoothing_scale_px);
    if (opt.calibration != nullptr) {
        if (const auto why = contour_on_table(opt, c); !why.empty())
            return R::fail(why);
    }
    return R::ok(std::move(c));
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
    // the closed contour unrolled by `half` points at each end, so the window needs no modulo
    std::vector<Eigen::Vector2d> ring(static_cast<std::size_t>(n + 2 * half));
    for (int i = 0; i < n + 2 * half; ++i)
        ring[static_cast<std::size_t>(i)] = normals[static_cast<std::size_t>((i - half + n) % n)];
    std::vector<Eigen::Vector2d> out(normals.size());
    for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d *at = &ring[static_cast<std::size_t>(i + half)];
        Eigen::Vector2d s = w[0] * at[0];
        for (int k = 1; k <= half; ++k)
            s += w[k] * (at[k] + at[-k]);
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
    const int pad = static_cast<int>(std::ceil(3 * opt.gradient_sigma_px)) + 2;
    std::vector<std::vector<cv::Point>> borders;
    const std::vector<Region> regions = regions_of(mask, pad, opt.min_area_px, borders);
    std::vector<Component> out;
    std::vector<const Region *> kept;
    for (const Region &r : regions) {
        auto c = component_of(r, opt);
        if (!c)
            return R::fail(c.error);
        if (!*c)
            continue;
        (*c)->id = static_cast<int>(out.size()) + 1;
        out.push_back(std::move(**c));
        kept.push_back(&r);
    }
    if (const auto why = mark_obstacle(opt, kept, out); !why.empty())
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
        j["centroid"] = xy(c.centroid, kComponentsQuantum);
        if (c.centroid_table_mm)
            j["centroid_table_mm"] = xy(*c.centroid_table_mm, kComponentsQuantum);
        j["obstacle"] = c.obstacle;
        if (c.obstacle)
            doc["obstacle_id"] = c.id;
        j["contour"] = xy_list(c.contour, kComponentsQuantum);
        j["normals"] = xy_list(c.normals, 1e-6);
        j["smoothed_normals"] = xy_list(c.smoothed_normals, 1e-6);
        if (!c.contour_table_mm.empty())
            j["contour_table_mm"] = xy_list(c.contour_table_mm, kComponentsQuantum);
        list.push_back(std::move(j));
    }
    doc["components"] = std::move(list);
    return doc.dump() + "\n";
}

} // namespace brace::vision
