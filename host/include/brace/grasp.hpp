// 3-contact grasps of an assembled pair: two parallel-gripper fingers on object A (contacts 1, 2)
// and the third contact on object B (contact 3, where B is braced by the obstacle), their features,
// and the search for the best grasp ranked by the SVM (exhaustive O(n^3) or pruned).
//
// Features (the original's 9, 1-based, j = i+1 mod 3, i.e. pairs (1,2), (2,3), (3,1), exactly as
// data/README.md and the scene generator define them; c is the centroid of A's contour):
//   f1..f3 = n1.n2, n2.n3, n3.n1
//   f4..f6 = (p_i - p_j).n_i / |p_i - p_j|   for (i,j) = (1,2), (2,3), (3,1)
//   f7..f9 = (c - p_i).n_i / |c - p_i|       for i = 1, 2, 3
// Extended (indices 10..15): with s_i the smoothed normals, f10 = s1.s2, f11 = (p1-p2).s1/|p1-p2|,
// f12 = (p2-p1).s2/|p1-p2|, f13 = max(spread_1, spread_2) (1 - |mean of the unit normals within
// +-finger_width/2 of the contact|, 0 on a flat side), f14 = |p1 - p2| / max_opening, and
// f15 = the force-closure quality of the three contacts as the contour shows them: the Ferrari-Canny
// epsilon in the L1 grasp wrench space (grasp_epsilon) of forces -n1 at p1, -n2 at p2 (fingers pushing
// into A), +n3 at p3 (B pushing along its outward normal), friction mu = kFeatureMu, torque about c
// divided by rho = the largest |p - c| over A's contour (torque_scale). This is the labels' oracle
// (data/README.md) applied to the observed contour instead of the true outline; the 9 cosines cannot
// tell a grasp from its per-contact mirror images, f15 can.
// f1..f14 depend on the fingers only except f2, f3, f5, f6, f9; f15 depends on the third contact too
// (feature_uses_third: the pruned search's per-pair caching relies on it).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "brace/learn.hpp"

namespace brace::grasp {

// A closed contour (table frame, metres) with outward unit normals at every point. `smooth_normals`
// and `spread` are optional (empty: the extended features fall back to `normals` and 0).
struct Contour {
    std::vector<Eigen::Vector2d> points;
    std::vector<Eigen::Vector2d> normals;
    std::vector<Eigen::Vector2d> smooth_normals;
    std::vector<double> spread;
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero(); // area centroid of the polygon
    std::size_t size() const { return points.size(); }
};

// Points every <= `spacing` m along a closed polygon (vertices kept), normals of the edge each point
// lies on (outward for either orientation), area centroid. Smoothed normals and spread are added.
Contour contour_from_polygon(const std::vector<Eigen::Vector2d> &poly, double spacing, double finger_width);
// Every `stride`-th point of c (and its normals).
Contour subsample(const Contour &c, int stride);
// Resampled to exactly n points evenly spaced in arc length (nearest original normal per point).
Contour resample_count(const Contour &c, int n, double finger_width);
// Fills smooth_normals (Gaussian along the contour, sigma = width/2 in arc length) and spread.
void add_smoothed(Contour &c, double finger_width);

enum class FeatureSet { Base, Extended };
inline constexpr int kBaseFeatures = 9;
inline constexpr int kExtendedFeatures = 15;
inline constexpr double kFeatureMu = 0.5; // friction of f15 (the labels' oracle, data/README.md)
int feature_dim(FeatureSet f);
std::optional<FeatureSet> parse_feature_set(const std::string &s); // "base" | "extended"
const char *feature_set_name(FeatureSet f);

// The 9 features of contacts p (3), outward normals n (3) and A's centroid c.
std::array<double, 9> base_features(const std::array<Eigen::Vector2d, 3> &p, const std::array<Eigen::Vector2d, 3> &n,
                                    const Eigen::Vector2d &c);
// True when feature d (0-based) changes with the third contact (else it is a function of the fingers).
bool feature_uses_third(int d);
// The largest distance from c.centroid to a point of c (f15's torque scale rho).
double torque_scale(const Contour &c);
// Ferrari-Canny epsilon in the L1 grasp wrench space: the two friction-cone edges (half-angle
// atan(mu)) of unit forces `force` at `p` give six wrenches (fx, fy, tau / rho), tau about `centre`;
// epsilon is the distance from the origin to the nearest facet of their convex hull when the origin is
// strictly inside it (> 1e-12), else 0 (a flat hull included). rho > 0, in the units of p.
double grasp_epsilon(const std::array<Eigen::Vector2d, 3> &p, const std::array<Eigen::Vector2d, 3> &force, double mu,
                     const Eigen::Vector2d &centre, double rho);
// grasp_epsilon with the first two contacts (the fingers) fixed: their four wrenches and the planes
// through three of them are computed once, for a search that tries many third contacts per finger
// pair. epsilon(p3, force3) is grasp_epsilon of the three (grasp_epsilon is built on it).
class FingerHull {
public:
    FingerHull(const Eigen::Vector2d &p1, const Eigen::Vector2d &p2, const Eigen::Vector2d &force1,
               const Eigen::Vector2d &force2, double mu, const Eigen::Vector2d &centre, double rho);
    double epsilon(const Eigen::Vector2d &p3, const Eigen::Vector2d &force3) const;

    using Wrench = std::array<double, 3>; // (fx, fy, tau / rho)
    struct Plane {
        Wrench n{};                        // normal (unnormalised)
        double len2 = 0, off = 0;          // |n|^2, n . (a point on it)
        bool above = false, below = false; // wrenches seen beyond it on either side
    };

private:
    std::array<Wrench, 6> w_;     // contact c's cone edges at slots c and c + 3 (the third: 2 and 5)
    std::array<Plane, 4> planes_; // through three finger wrenches (the fourth's side known)
    double mu_, rho_;
    Eigen::Vector2d centre_;
};
// Features of fingers at a[i], a[j] and the third contact at b[k]; `out` has feature_dim(f) slots.
// rho: torque_scale(a), computed here when 0 (pass it when calling in a loop).
void grasp_features(const Contour &a, int i, int j, const Contour &b, int k, FeatureSet f, double max_opening,
                    double *out, double rho = 0);
// The two halves of grasp_features, each filling only its own slots of `out`: the features of the
// fingers alone (feature_uses_third false), and those that change with the third contact (f15's
// epsilon among them), so a search that keeps the fingers computes the first once per pair.
void finger_features(const Contour &a, int i, int j, FeatureSet f, double max_opening, double *out);
// third_features takes f15's hull of the fingers when the caller keeps one (FingerHull(a[i], a[j],
// -n_i, -n_j, kFeatureMu, a.centroid, rho)).
void third_features(const Contour &a, int i, int j, const Contour &b, int k, FeatureSet f, double *out, double rho = 0,
                    const FingerHull *hull = nullptr);

struct FingerLimits {
    double max_opening = 0.030;    // m, from the arm model's gripper
    double finger_width = 0.010;   // m
    double clearance = 0.002;      // m each side when opening around the object
    double min_separation = 0.005; // m, the closest two contacts may be (as the labels were drawn)
    double squeeze_cos = 0.2;      // each finger's inward normal within acos(0.2) of the closing axis
};

struct Grasp {
    int i = -1, j = -1, k = -1; // contact indices: fingers on A, third contact on B
    double score = 0;           // SVM decision value (> 0: predicted good)
    double width = 0;           // |p_i - p_j|, m
};

struct SearchStats {
    std::uint64_t enumerated = 0; // triples visited (exhaustive: n_A^2 n_B)
    std::uint64_t scored = 0;     // SVM evaluations of full triples
    std::uint64_t bounds = 0;     // pair score bounds evaluated (0: the coordinate ascent needs none;
                                  // plan.json's stats keep the field)
    double seconds = 0;
};

struct SearchOptions {
    bool exhaustive = false;
    double antipodal_deg = 180;          // pruned: fingers' normals within this of anti-parallel (180: no such
                                         // filter; with f15 the best grasps need not be antipodal, the third
                                         // contact closes them)
    double coarse_spacing = 0.003;       // pruned: coarse pass finger points every this much contour (m)
    double coarse_turn_deg = 15;         // pruned: ... or every this much turn of the normal (tips, corners)
    double coarse_third_spacing = 0.002; // pruned: coarse pass third contacts every this much (m) or turn
    int coarse_keep = 16;                // pruned: best distinct coarse candidates refined at full resolution
    int seed_radius = 1;                 // pruned: their finger pairs differ by more than this many strides
    int joint_radius = 2;                // pruned: joint (i, j, k) moves of up to this many contour points
    int top = 8;                         // distinct grasps returned, best first
    std::uint64_t few_triples = 20000;   // pruned: when the feasible triples are at most this many (a
                                         // hand that cannot turn, reach and pads leave few), score them all
};

// The hand of an arm that cannot turn it (a 4-DOF arm pointing down: the hand's yaw follows the
// waist). At a fingertip centre m the fingers close along the radial direction from the waist axis
// `base` turned by `axis_from_radial`; a finger pair is feasible only when the line through its two
// contacts is within `tol` rad of that axis (as lines). Off unless `on`.
struct HandYaw {
    bool on = false;
    Eigen::Vector2d base = Eigen::Vector2d::Zero(); // the waist axis on the table, same frame as the contour
    double axis_from_radial = 1.5707963267948966;   // rad (the Pincher: across the arm, pi/2)
    double tol = 0.035;                             // rad
};

// Angle (rad, [0, pi/2]) between the line through p1, p2 and the hand's closing axis at their midpoint;
// pi/2 when the midpoint is on the waist axis (no bearing there).
double hand_yaw_error(const HandYaw &yaw, const Eigen::Vector2d &p1, const Eigen::Vector2d &p2);

// The contacts of that hand on the finger pair (i, j) of c: its fingertip centre at their midpoint and
// its fingers closing along the axis there, each touching where that line crosses c's edges next to
// i (next to j). So a pair within a sample of the axis is held wherever the contour's samples fall;
// nullopt when the line misses either neighbourhood.
std::optional<std::array<Eigen::Vector2d, 2>> hand_contacts(const Contour &c, int i, int j, const HandYaw &yaw);

// What is feasible: fingers at a[i], a[j] (per-point mask `finger_ok`, e.g. pads clear of the
// obstacle; the hand's yaw), the third contact at b[k] (`third_ok`: touching the obstacle). Empty mask
// = all allowed.
struct SearchProblem {
    const Contour *a = nullptr;
    const Contour *b = nullptr;
    std::vector<char> finger_ok, third_ok;
    FingerLimits limits;
    HandYaw yaw;
};

// A model and the feature set it was trained on.
struct Scorer {
    const learn::Model *model = nullptr;
    FeatureSet features = FeatureSet::Base;
};

// Hard feasibility of the finger pair (width, separation, squeeze direction, masks, hand yaw: the
// line within yaw.tol of the closing axis, or hand_contacts on the pair).
bool pair_feasible(const SearchProblem &pb, int i, int j);

// The `top` best distinct feasible grasps by score (exhaustive: every feasible triple is scored;
// pruned: all of them when the feasible triples are at most few_triples, else a coarse pass over finger points and third contacts sampled by arc length and normal turn,
// then from each of the best coarse candidates a block coordinate ascent at full resolution: best
// third contact over all allowed k, best finger pair in the +-coarse-stride window, best joint move
// of (i, j, k) within +-joint_radius, until none moves; triples cached). The pruned best is checked
// against the exhaustive one by tests, not guaranteed. Deterministic: ties go to the lower (i, j, k).
std::vector<Grasp> search(const SearchProblem &pb, const Scorer &sc, const SearchOptions &opt,
                          SearchStats *stats = nullptr);

} // namespace brace::grasp
