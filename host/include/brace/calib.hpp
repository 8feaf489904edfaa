// Camera <-> table calibration from 4 image <-> table point pairs (image in pixels, table in mm).
//
// Two models:
//  - bilinear (the original work's): a point's (alpha, beta) in the image quad, found by solving the
//    quadratic of the inverse bilinear map, gives the table point with the same (alpha, beta) in the
//    table quad, and the other way round. Exact only when the camera looks straight down.
//  - homography: the projective map through the 4 pairs, exact for a pinhole camera over a plane.
// The 4 pairs go around the quad in order (either direction). Points outside the quad are extrapolated
// and flagged, not refused.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "brace/expected.hpp"

namespace brace::calib {

struct PointPair {
    Eigen::Vector2d image_px;
    Eigen::Vector2d table_mm;
};

enum class Method { Bilinear, Homography };
Expected<Method> parse_method(const std::string &name); // "bilinear" | "homography"
const char *method_name(Method m);

using Quad = std::array<Eigen::Vector2d, 4>;

// Why 4 points in this order cannot serve as a calibration quad (repeated points, 3 collinear points,
// a self-intersecting or non-convex quad), or "" if they can. `what` names them in the message.
std::string quad_problem(const Quad &q, const std::string &what, bool need_convex);

// p = (1-a)(1-b) q0 + a(1-b) q1 + a b q2 + (1-a) b q3.
Eigen::Vector2d bilinear(const Quad &q, double alpha, double beta);

struct QuadCoords {
    double alpha = 0, beta = 0;
    bool inside = false; // alpha and beta in [0, 1] (to 1e-9)
    bool linear = false; // the quadratic term vanished (parallelogram-like quad): solved linearly
};
// Inverse of bilinear(): solves the quadratic in beta (linear when its leading term vanishes), then
// alpha. Of two real roots it takes the one inside [0,1]^2, or nearest to it. Fails when no real
// root exists (a point far outside a strongly non-parallel quad).
Expected<QuadCoords> inverse_bilinear(const Quad &q, const Eigen::Vector2d &p);

// The point H p (p in homogeneous coordinates, divided back).
Eigen::Vector2d apply_homography(const Eigen::Matrix3d &h, const Eigen::Vector2d &p);

// Homography H with dst ~ H src (H(2,2) = 1), from >= 4 pairs (normalised DLT).
Expected<Eigen::Matrix3d> fit_homography(const std::vector<Eigen::Vector2d> &src,
                                         const std::vector<Eigen::Vector2d> &dst);

struct Mapped {
    Eigen::Vector2d point;
    bool inside = true; // inside the calibration quad
};

class Calibration {
public:
    // From exactly the 4 quad pairs; fails with a clear reason when they are degenerate.
    static Expected<Calibration> fit(const std::array<PointPair, 4> &corners, Method method);

    Method method() const { return method_; }
    const std::array<PointPair, 4> &corners() const { return corners_; }
    const Eigen::Matrix3d &image_to_table() const { return h_image_to_table_; } // of the homography fit

    Expected<Mapped> to_table(const Eigen::Vector2d &image_px) const;
    Expected<Mapped> to_image(const Eigen::Vector2d &table_mm) const;
    // mm^2 of table per pixel around image_px (|det| of the Jacobian, by central differences).
    Expected<double> mm2_per_px(const Eigen::Vector2d &image_px) const;

private:
    Method method_ = Method::Homography;
    std::array<PointPair, 4> corners_{};
    Quad image_quad_{}, table_quad_{};
    Eigen::Matrix3d h_image_to_table_ = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d h_table_to_image_ = Eigen::Matrix3d::Identity();
};

struct Reprojection {
    int count = 0;                 // held-out pairs
    double rms_mm = 0, max_mm = 0; // |to_table(image) - table|
    double rms_px = 0, max_px = 0; // |to_image(table) - image|
};
Expected<Reprojection> reprojection(const Calibration &c, const std::vector<PointPair> &held_out);

// A calibration from marks: image <-> table pairs measured anywhere on the table (brace calib capture),
// not a quad in order. The homography is the least-squares fit through every mark; it is held as the 4
// image marks around the largest quad with their table points through that fit, so the file and its
// readers stay those of a 4-corner calibration. Leave-one-out: each mark predicted by the fit of the
// others (needs >= 5 marks; with 4 the error is not measured, count 0).
struct MarksFit {
    Calibration cal;
    Reprojection held_out;
};
inline constexpr int kMinMarks = 4;
inline constexpr double kMarkLineMm = 10.0; // marks spread less than this across their line: in a line
inline constexpr double kSameMarkMm = 5.0;  // two marks closer than this are one mark
// Why these marks cannot calibrate (fewer than 4, two the same, in a line on the table or in the
// image), or "" when they can. Marks are numbered from 1 in the message.
std::string marks_problem(const std::vector<PointPair> &marks);
Expected<MarksFit> fit_marks(const std::vector<PointPair> &marks);

// pairs.json: {"version": 1, "pairs": [{"image_px": [u, v], "table_mm": [x, y]}, ...]}: at least 4;
// the first 4 are the quad, the rest held out.
Expected<std::vector<PointPair>> parse_pairs_json(const std::string &text);

// calib.yml (version 1, checksummed); `held_out` and the measured `marks` (brace calib capture's)
// are recorded for information.
std::string calibration_to_yaml(const Calibration &c, const Reprojection &held_out,
                                const std::vector<PointPair> &marks = {});
Expected<Calibration> calibration_from_yaml(const std::string &text);
Expected<Calibration> load_calibration(const std::string &path);
void save_calibration(const std::string &path, const Calibration &c, const Reprojection &held_out,
                      const std::vector<PointPair> &marks = {}); // throws on I/O

inline constexpr int kCalibVersion = 1;

} // namespace brace::calib
