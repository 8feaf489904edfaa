// Assembly geometry and specification: rigid 2D poses, the least-squares transform from point pairs,
// intersection tests on transformed contours, the assembly spec file and the automatic suggestion.
//
// Units: metres and radians (table frame of the scene, converted from its mm on input).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "brace/expected.hpp"
#include "brace/grasp.hpp"

namespace brace::assembly {

inline constexpr int kSpecVersion = 1;

// p' = R(theta) p + t.
struct Pose2 {
    Eigen::Vector2d t = Eigen::Vector2d::Zero();
    double theta = 0;
    Eigen::Vector2d apply(const Eigen::Vector2d &p) const;
    Eigen::Vector2d rotate(const Eigen::Vector2d &v) const;
    Pose2 inverse() const;
    Pose2 operator*(const Pose2 &o) const; // (this * o)(p) = this(o(p))
    static Pose2 translation(const Eigen::Vector2d &t);
};
// Shortest angle difference a - b in (-pi, pi].
double angle_diff(double a, double b);

// Least-squares rigid transform with dst_k ~ T(src_k) (>= 2 pairs, not all src coincident).
Expected<Pose2> rigid_from_pairs(const std::vector<Eigen::Vector2d> &src, const std::vector<Eigen::Vector2d> &dst);

// The contour moved by T (points and all normals rotated; centroid moved).
grasp::Contour transformed(const grasp::Contour &c, const Pose2 &T);
// The points moved by T (T.apply's arithmetic with the cosine and sine taken once).
std::vector<Eigen::Vector2d> transformed(const std::vector<Eigen::Vector2d> &poly, const Pose2 &T);

bool point_in_polygon(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &p);
double distance_to_polygon(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &p);
// How deep two closed contours overlap: the largest distance of a point of one inside the other to
// the other's boundary (0 when they are disjoint or only touch).
double penetration(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b);
// Whether the segment from a to b meets the closed polygon (crosses an edge or lies inside it).
bool segment_crosses(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &a, const Eigen::Vector2d &b);
// penetration() as a signed gap: the boundaries' distance when the contours are apart (> 0), 0 when
// they touch or their edges cross, minus penetration() when a point of one is inside the other. Moving
// one contour by at most d changes it by at most d (what a swept-path check relies on).
double signed_gap(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b);
// Distance s >= 0 that `a` can translate along unit `d` before touching `b`; nullopt if never.
std::optional<double> sweep_contact(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b,
                                    const Eigen::Vector2d &d);

struct Object {
    int id = 0;
    std::string name;
    grasp::Contour contour;               // at its current pose, table frame, m (grasp candidates)
    std::vector<Eigen::Vector2d> polygon; // the outline for intersection tests (same frame; may be sparser)
};

// A point of the inserted object and a point of the receiving object that coincide when assembled.
struct PointPair {
    Eigen::Vector2d inserted, receiving; // table frame, m, current poses
};

struct Spec {
    int inserted = 0, receiving = 0, obstacle = 0; // object ids
    std::vector<PointPair> pairs;
};

// Everything the planner plans on: the objects (obstacle included) and the spec.
struct Scene {
    std::string id;
    std::vector<Object> objects;
    int obstacle = 0;
    Spec spec;
    std::string image;                                // image.png or image.jpg of the scene folder, if any
    std::optional<Eigen::Matrix3d> table_mm_to_image; // the camera homography, if known
    const Object *object(int id) const;
};

// A scene folder's scene.json (version 1): true outlines (outline_mm) as contours at `spacing` m,
// the obstacle, and assembly `index` of its assemblies as the spec (if it has one).
Expected<Scene> load_scene_folder(const std::string &folder, double spacing, double finger_width, int index = 0);
// A vision components JSON (`brace segment --components`): contour points (table mm) with normals.
Expected<std::vector<Object>> load_components(const std::string &path, double spacing, double finger_width);
// One component as the planner takes it: its id, whether it is the obstacle, its outline (table mm).
struct ComponentOutline {
    int id = 0;
    bool obstacle = false;
    std::vector<Eigen::Vector2d> table_mm;
};
// The planner's objects of components already in memory (brace run: no file round trip), as
// load_components makes them; `what` names them in errors.
Expected<std::vector<Object>> objects_from_components(const std::vector<ComponentOutline> &comps,
                                                      const std::string &what, double spacing, double finger_width);
// The same from the document's text (`what` names it in errors).
Expected<std::vector<Object>> components_from_json(const std::string &text, const std::string &what, double spacing,
                                                   double finger_width);

// The spec file (JSON or YAML, version 1):
//   version: 1
//   scene: data/scenes/s000          # objects from scene.json (or components: comps.json)
//   inserted: 2                      # object ids
//   receiving: 3
//   obstacle: 1                      # optional with a scene (its obstacle)
//   point_pairs:                     # optional with a scene assembly; table mm, current poses
//     - {inserted: [x, y], receiving: [x, y]}
//     - {inserted: [x, y], receiving: [x, y]}
//   arm_base: {x: 260, y: -60, theta: 0}   # optional: the arm's base on the table (mm, rad)
// Relative paths are relative to the spec file's folder.
struct SpecFile {
    std::string scene, components;
    std::optional<int> inserted, receiving, obstacle;
    std::vector<PointPair> pairs;            // m
    std::optional<Eigen::Vector3d> arm_base; // x mm, y mm, theta rad
    int assembly_index = 0;
};
Expected<SpecFile> load_spec_file(const std::string &path);

// The transform that moves the receiving object into its assembled pose with the inserted one fixed.
Expected<Pose2> assembly_transform(const Spec &s);

// Automatic suggestion: candidate (inserted, receiving) pairings and their two point pairs, ranked
// by boundary fit (best first). For every ordered pair of non-obstacle objects and every end of each
// along its principal axis, the inserted end (its last 0.4 x the receiving length) is aligned into the
// receiving end; fit = inserted end width / receiving end width (it must be narrower: a snug fit is
// near 1) x min(1, inserted length / receiving length) (a cap or sleeve is shorter than what goes in). The point pairs are the inserted end's two sides at that depth and the receiving rim.
struct Suggestion {
    Spec spec;
    double fit = 0; // higher is better, in [0, 1]
    std::string why;
};
std::vector<Suggestion> suggest(const std::vector<Object> &objects, int obstacle);

} // namespace brace::assembly
