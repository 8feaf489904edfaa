// The original's 9 grasp features and the optional extended ones (see brace/grasp.hpp), and the
// contour's force-closure quality (f15; the same computation as the labels' oracle,
// tools/brace_tools/scenes/oracle.py, which uses qhull where this enumerates the hull's facets).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "brace/grasp.hpp"

namespace brace::grasp {

int feature_dim(FeatureSet f) {
    return f == FeatureSet::Base ? kBaseFeatures : kExtendedFeatures;
}

std::optional<FeatureSet> parse_feature_set(const std::string &s) {
    if (s == "base")
        return FeatureSet::Base;
    if (s == "extended")
        return FeatureSet::Extended;
    return std::nullopt;
}

const char *feature_set_name(FeatureSet f) {
    return f == FeatureSet::Base ? "base" : "extended";
}

namespace {
double unit_dot(const Eigen::Vector2d &d, const Eigen::Vector2d &n) {
    return d.dot(n) / std::max(d.norm(), 1e-12);
}
} // namespace

std::array<double, 9> base_features(const std::array<Eigen::Vector2d, 3> &p, const std::array<Eigen::Vector2d, 3> &n,
                                    const Eigen::Vector2d &c) {
    std::array<double, 9> f{};
    for (int i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3;
        f[static_cast<std::size_t>(i)] = n[static_cast<std::size_t>(i)].dot(n[static_cast<std::size_t>(j)]);
        f[static_cast<std::size_t>(3 + i)] =
            unit_dot(p[static_cast<std::size_t>(i)] - p[static_cast<std::size_t>(j)], n[static_cast<std::size_t>(i)]);
        f[static_cast<std::size_t>(6 + i)] =
            unit_dot(c - p[static_cast<std::size_t>(i)], n[static_cast<std::size_t>(i)]);
    }
    return f;
}

bool feature_uses_third(int d) {
    return d == 1 || d == 2 || d == 4 || d == 5 || d == 8 || d >= 14;
}

double torque_scale(const Contour &c) {
    double r = 0;
    for (const auto &p : c.points)
        r = std::max(r, (p - c.centroid).norm());
    return r;
}

namespace {

using Wrench = FingerHull::Wrench;

// The two friction-cone edges (half-angle atan(mu)) of the unit force along `force` at p as wrenches
// (fx, fy, tau / rho), tau about centre: *plus turned +atan(mu), *minus turned -atan(mu).
void cone_wrenches(const Eigen::Vector2d &p, const Eigen::Vector2d &force, double mu, const Eigen::Vector2d &centre,
                   double rho, Wrench *plus, Wrench *minus) {
    const Eigen::Vector2d f = force.normalized();
    const Eigen::Vector2d t(-f.y(), f.x());
    const Eigen::Vector2d r = p - centre;
    for (Wrench *w : {plus, minus}) {
        const Eigen::Vector2d g = (f + (w == plus ? mu : -mu) * t).normalized();
        *w = {g.x(), g.y(), (r.x() * g.y() - r.y() * g.x()) / rho};
    }
}

constexpr double kTol = 1e-12;

// The 20 planes through three of the six wrenches (contact c's cone edges at slots c and c + 3, the
// fingers 0, 1, 3, 4, the third contact 2, 5) and the three slots off each plane; the four through
// finger slots alone first.
struct Triple {
    std::uint8_t a, b, c, o[3];
};
constexpr std::array<Triple, 20> kTriples{{
    {0, 1, 3, {2, 4, 5}}, {0, 1, 4, {2, 3, 5}}, {0, 3, 4, {1, 2, 5}}, {1, 3, 4, {0, 2, 5}}, {0, 1, 2, {3, 4, 5}},
    {0, 1, 5, {2, 3, 4}}, {0, 2, 3, {1, 4, 5}}, {0, 2, 4, {1, 3, 5}}, {0, 2, 5, {1, 3, 4}}, {0, 3, 5, {1, 2, 4}},
    {0, 4, 5, {1, 2, 3}}, {1, 2, 3, {0, 4, 5}}, {1, 2, 4, {0, 3, 5}}, {1, 2, 5, {0, 3, 4}}, {1, 3, 5, {0, 2, 4}},
    {1, 4, 5, {0, 2, 3}}, {2, 3, 4, {0, 1, 5}}, {2, 3, 5, {0, 1, 4}}, {2, 4, 5, {0, 1, 3}}, {3, 4, 5, {0, 1, 2}},
}};

// The plane through wrenches a, b, c: normal (b - a) x (c - a), its squared length, offset n.a.
FingerHull::Plane plane_through(const Wrench &a, const Wrench &b, const Wrench &c) {
    const double u0 = b[0] - a[0], u1 = b[1] - a[1], u2 = b[2] - a[2];
    const double v0 = c[0] - a[0], v1 = c[1] - a[1], v2 = c[2] - a[2];
    FingerHull::Plane pl;
    pl.n = {u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0};
    pl.len2 = pl.n[0] * pl.n[0] + pl.n[1] * pl.n[1] + pl.n[2] * pl.n[2];
    pl.off = pl.n[0] * a[0] + pl.n[1] * a[1] + pl.n[2] * a[2];
    return pl;
}

// Whether any of the n wrenches `o` lies beyond the plane on the side of its normal (*above) or the
// other side (*below), beyond the tolerance kTol |n|: the extreme signed distances, compared
// squared (no root).
void sides_of(const FingerHull::Plane &pl, const Wrench *const *o, int n, bool *above, bool *below) {
    double hi = -std::numeric_limits<double>::infinity(), lo = -hi;
    for (int q = 0; q < n; ++q) {
        const Wrench &w = *o[q];
        const double sd = pl.n[0] * w[0] + pl.n[1] * w[1] + pl.n[2] * w[2] - pl.off;
        hi = std::max(hi, sd);
        lo = std::min(lo, sd);
    }
    const double t2 = kTol * kTol * pl.len2;
    *above = *above || (hi > 0 && hi * hi > t2);
    *below = *below || (lo < 0 && lo * lo > t2);
}

} // namespace

FingerHull::FingerHull(const Eigen::Vector2d &p1, const Eigen::Vector2d &p2, const Eigen::Vector2d &f1,
                       const Eigen::Vector2d &f2, double mu, const Eigen::Vector2d &centre, double rho)
    : mu_(mu), rho_(rho), centre_(centre) {
    cone_wrenches(p1, f1, mu, centre, rho, &w_[0], &w_[3]);
    cone_wrenches(p2, f2, mu, centre, rho, &w_[1], &w_[4]);
    for (std::size_t q = 0; q < planes_.size(); ++q) {
        const Triple &t = kTriples[q];
        planes_[q] = plane_through(w_[t.a], w_[t.b], w_[t.c]);
        // The other finger wrench; the third contact's two come with each call.
        const Wrench *other = &w_[t.o[0] != 2 && t.o[0] != 5 ? t.o[0] : t.o[1] != 2 && t.o[1] != 5 ? t.o[1] : t.o[2]];
        sides_of(planes_[q], &other, 1, &planes_[q].above, &planes_[q].below);
    }
}

double FingerHull::epsilon(const Eigen::Vector2d &p3, const Eigen::Vector2d &f3) const {
    std::array<Wrench, 6> w = w_;
    cone_wrenches(p3, f3, mu_, centre_, rho_, &w[2], &w[5]);
    // Facets of the hull of six points: every plane through three of them with the other three on
    // one side. The origin is inside when it is on the inner side of all of them; epsilon is the
    // smallest distance. No facet with a point off its plane: the hull is flat, epsilon 0. The side
    // tests use the unnormalised normal (tolerance scaled by its length); a facet with the origin on
    // or beyond it ends the search (epsilon 0).
    double eps = std::numeric_limits<double>::infinity();
    bool solid = false;
    const Wrench *thirds[2] = {&w[2], &w[5]};
    for (std::size_t q = 0; q < kTriples.size(); ++q) {
        const Triple &t = kTriples[q];
        Plane pl;
        if (q < planes_.size()) {
            pl = planes_[q];
            sides_of(pl, thirds, 2, &pl.above, &pl.below);
        } else {
            pl = plane_through(w[t.a], w[t.b], w[t.c]);
            const Wrench *others[3] = {&w[t.o[0]], &w[t.o[1]], &w[t.o[2]]};
            sides_of(pl, others, 3, &pl.above, &pl.below);
        }
        if (pl.len2 < kTol * kTol || pl.above == pl.below)
            continue; // three points on a line, not a supporting plane, or every point on it
        solid = true;
        const double dist = (pl.above ? -pl.off : pl.off) / std::sqrt(pl.len2); // the hull on the inner side
        if (dist <= kTol)
            return 0.0;
        eps = std::min(eps, dist);
    }
    return solid && eps > kTol ? eps : 0.0;
}

double grasp_epsilon(const std::array<Eigen::Vector2d, 3> &p, const std::array<Eigen::Vector2d, 3> &force, double mu,
                     const Eigen::Vector2d &centre, double rho) {
    return FingerHull(p[0], p[1], force[0], force[1], mu, centre, rho).epsilon(p[2], force[2]);
}

void finger_features(const Contour &a, int i, int j, FeatureSet fs, double max_opening, double *out) {
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
    const Eigen::Vector2d &p1 = a.points[ui], &p2 = a.points[uj], &n1 = a.normals[ui], &n2 = a.normals[uj];
    out[0] = n1.dot(n2);
    out[3] = unit_dot(p1 - p2, n1);
    out[6] = unit_dot(a.centroid - p1, n1);
    out[7] = unit_dot(a.centroid - p2, n2);
    if (fs == FeatureSet::Base)
        return;
    const bool sm = !a.smooth_normals.empty();
    const Eigen::Vector2d s1 = sm ? a.smooth_normals[ui] : n1;
    const Eigen::Vector2d s2 = sm ? a.smooth_normals[uj] : n2;
    const Eigen::Vector2d d = p1 - p2;
    out[9] = s1.dot(s2);
    out[10] = unit_dot(d, s1);
    out[11] = unit_dot(-d, s2);
    out[12] = a.spread.empty() ? 0.0 : std::max(a.spread[ui], a.spread[uj]);
    out[13] = d.norm() / max_opening;
}

void third_features(const Contour &a, int i, int j, const Contour &b, int k, FeatureSet fs, double *out, double rho,
                    const FingerHull *hull) {
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j), uk = static_cast<std::size_t>(k);
    const Eigen::Vector2d &p1 = a.points[ui], &p2 = a.points[uj], &p3 = b.points[uk];
    const Eigen::Vector2d &n1 = a.normals[ui], &n2 = a.normals[uj], &n3 = b.normals[uk];
    out[1] = n2.dot(n3);
    out[2] = n3.dot(n1);
    out[4] = unit_dot(p2 - p3, n2);
    out[5] = unit_dot(p3 - p1, n3);
    out[8] = unit_dot(a.centroid - p3, n3);
    if (fs == FeatureSet::Base)
        return;
    if (hull) {
        out[14] = hull->epsilon(p3, n3);
        return;
    }
    const double r = rho > 0 ? rho : torque_scale(a);
    out[14] = r > 0 ? grasp_epsilon({p1, p2, p3}, {-n1, -n2, n3}, kFeatureMu, a.centroid, r) : 0.0;
}

void grasp_features(const Contour &a, int i, int j, const Contour &b, int k, FeatureSet fs, double max_opening,
                    double *out, double rho) {
    finger_features(a, i, j, fs, max_opening, out);
    third_features(a, i, j, b, k, fs, out, rho);
}

} // namespace brace::grasp
