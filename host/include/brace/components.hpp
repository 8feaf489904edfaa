// Connected components of a foreground mask, their outer contours and outward normals.
//
// Components are 8-connected regions of mask != 0, kept when their area is within the configured
// range (pixels, or table mm^2 through a calibration). Each kept component gets its outer contour
// (boundary pixel centres, in order) with, at every point, the outward unit normal from the gradient
// of the component's mask smoothed by a Gaussian (normal = -grad / |grad|, as in the original work),
// and the same normals smoothed along the contour by a Gaussian of chosen arc-length scale.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "brace/calib.hpp"
#include "brace/expected.hpp"

namespace brace::vision {

inline constexpr int kComponentsVersion = 1;
// The components JSON writes its coordinates (pixels, table mm) as multiples of this.
inline constexpr double kComponentsQuantum = 1e-4;

// p rounded to multiples of quantum, as the components JSON writes it.
inline Eigen::Vector2d quantised(const Eigen::Vector2d &p, double quantum) {
    return {std::round(p.x() / quantum) * quantum, std::round(p.y() / quantum) * quantum};
}

struct ComponentOptions {
    double min_area_px = 50;
    double max_area_px = std::numeric_limits<double>::infinity();
    std::optional<double> min_area_mm2, max_area_mm2; // need `calibration`; apply in addition to px
    const calib::Calibration *calibration = nullptr;  // not owned; maps centroids/contours to mm
    double gradient_sigma_px = 2.0;                   // smoothing of the mask before its gradient
    double smoothing_scale_px = 8.0;                  // arc-length sigma of the smoothed normals
    std::optional<int> obstacle_id;                   // the support obstacle by component id, or ...
    std::optional<Eigen::Vector2d> obstacle_table_mm; // ... by its table position (needs calibration)
};

struct Component {
    int id = 0;                     // 1..n in raster order of the components' first pixels
    double area_px = 0;             // pixel count
    std::optional<double> area_mm2; // with a calibration: area_px x mm^2 per px at the centroid
    cv::Rect bbox;                  // pixels, inclusive-exclusive
    Eigen::Vector2d centroid;       // pixel (column, row)
    std::optional<Eigen::Vector2d> centroid_table_mm;
    bool obstacle = false;
    std::vector<Eigen::Vector2d> contour;          // outer boundary pixel centres, closed (last -> first)
    std::vector<Eigen::Vector2d> normals;          // outward unit normals, one per contour point
    std::vector<Eigen::Vector2d> smoothed_normals; // the same smoothed at smoothing_scale_px
    std::vector<Eigen::Vector2d> contour_table_mm; // with a calibration
};

// Fails on a mask that is not CV_8UC1, bad options (negative scales, mm^2 limits without a
// calibration), or an obstacle that is configured but not found among the kept components.
Expected<std::vector<Component>> find_components(const cv::Mat &mask, const ComponentOptions &opt);

// The --components JSON document (version kComponentsVersion).
std::string components_to_json(const std::vector<Component> &comps, const ComponentOptions &opt,
                               const std::string &image_path, cv::Size image_size);

// Gaussian-weighted average of unit vectors along a closed contour (sigma in contour points), renormalised.
std::vector<Eigen::Vector2d> smooth_along_contour(const std::vector<Eigen::Vector2d> &normals, double sigma);

} // namespace brace::vision
