// The original's 9 grasp features and the optional extended ones (see brace/grasp.hpp), and the
// contour's force-closure quality (f15; the same computation as the labels' oracle,
// tools/brace_tools/scenes/oracle.py, which uses qhull where this enumerates the hull's facets).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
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

double grasp_epsilon(const std::array<Eigen::Vector2d, 3> &p, const std::array<Eigen::Vector2d, 3> &force, double mu,
                     const Eigen::Vector2d &centre, double rho) {
    // The six primitive wrenches: cone edges f +- mu t (t = f turned +90 deg), normalised.
    std::array<Eigen::Vector3d, 6> w;
    for (std::size_t c = 0; c < 3; ++c) {
        const Eigen::Vector2d f = force[c].normalized();
        const Eigen::Vector2d t(-f.y(), f.x());
        const Eigen::Vector2d r = p[c] - centre;
        for (std::size_t e = 0; e < 2; ++e) {
            const Eigen::Vector2d g = (f + (e == 0 ? mu : -mu) * t).normalized();
            w[c + 3 * e] = Eigen::Vector3d(g.x(), g.y(), (r.x() * g.y() - r.y() * g.x()) / rho);
        }
    }
    // Facets of the hull of six points: every plane through three of them with the other points on
    // one side. The origin is inside when it is on the inner side of all of them; epsilon is the
    // smallest distance. No facet with a point off its plane: the hull is flat, epsilon 0. The side
    // tests use the unnormalised normal (tolerance scaled by its length); a facet with the origin on
    // or beyond it ends the search (epsilon 0).
    constexpr double kTol = 1e-12;
    double eps = std::numeric_limits<double>::infinity();
    bool solid = false;
    for (std::size_t a = 0; a < 6; ++a) {
        for (std::size_t b = a + 1; b < 6; ++b) {
            const Eigen::Vector3d ab = w[b] - w[a];
            for (std::size_t c = b + 1; c < 6; ++c) {
                const Eigen::Vector3d n = ab.cross(w[c] - w[a]);
                const double len2 = n.squaredNorm();
                if (len2 < kTol * kTol)
                    continue;
                const double len = std::sqrt(len2), tol = kTol * len;
                const double off = n.dot(w[a]);
                bool above = false, below = false;
                for (const auto &q : w) {
                    const double sd = n.dot(q) - off;
                    above = above || sd > tol;
                    below = below || sd < -tol;
                }
                if (above == below)
                    continue; // not a supporting plane, or every point on it
                solid = true;
                const double dist = (above ? -off : off) / len; // the hull on the plane's inner side
                if (dist <= kTol)
                    return 0.0;
                eps = std::min(eps, dist);
            }
        }
    }
    return solid && eps > kTol ? eps : 0.0;
}

void grasp_features(const Contour &a, int i, int j, const Contour &b, int k, FeatureSet fs, double max_opening,
                    double *out, double rho) {
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j), uk = static_cast<std::size_t>(k);
    const auto f = base_features({a.points[ui], a.points[uj], b.points[uk]},
                                 {a.normals[ui], a.normals[uj], b.normals[uk]}, a.centroid);
    for (int d = 0; d < 9; ++d)
        out[d] = f[static_cast<std::size_t>(d)];
    if (fs == FeatureSet::Base)
        return;
    const bool sm = !a.smooth_normals.empty();
    const Eigen::Vector2d s1 = sm ? a.smooth_normals[ui] : a.normals[ui];
    const Eigen::Vector2d s2 = sm ? a.smooth_normals[uj] : a.normals[uj];
    const Eigen::Vector2d d = a.points[ui] - a.points[uj];
    out[9] = s1.dot(s2);
    out[10] = unit_dot(d, s1);
    out[11] = unit_dot(-d, s2);
    out[12] = a.spread.empty() ? 0.0 : std::max(a.spread[ui], a.spread[uj]);
    out[13] = d.norm() / max_opening;
    const double r = rho > 0 ? rho : torque_scale(a);
    out[14] = r > 0 ? grasp_epsilon({a.points[ui], a.points[uj], b.points[uk]},
                                    {-a.normals[ui], -a.normals[uj], b.normals[uk]}, kFeatureMu, a.centroid, r)
                    : 0.0;
}

} // namespace brace::grasp
