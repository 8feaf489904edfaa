// Rigid 2D poses, the least-squares fit from point pairs, and intersection tests on contours.
#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "brace/assembly.hpp"
#include "brace/vec2.hpp"

namespace brace::assembly {

Eigen::Vector2d Pose2::rotate(const Eigen::Vector2d &v) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}
Eigen::Vector2d Pose2::apply(const Eigen::Vector2d &p) const {
    return rotate(p) + t;
}
Pose2 Pose2::inverse() const {
    Pose2 r;
    r.theta = -theta;
    r.t = -r.rotate(t);
    return r;
}
Pose2 Pose2::operator*(const Pose2 &o) const {
    Pose2 r;
    r.theta = std::remainder(theta + o.theta, 2 * M_PI);
    r.t = apply(o.t);
    return r;
}
Pose2 Pose2::translation(const Eigen::Vector2d &t) {
    Pose2 r;
    r.t = t;
    return r;
}
double angle_diff(double a, double b) {
    return std::remainder(a - b, 2 * M_PI);
}

Expected<Pose2> rigid_from_pairs(const std::vector<Eigen::Vector2d> &src, const std::vector<Eigen::Vector2d> &dst) {
    if (src.size() != dst.size() || src.size() < 2) {
        return Expected<Pose2>::fail("a rigid transform needs at least two point pairs");
    }
    Eigen::Vector2d cs = Eigen::Vector2d::Zero(), cd = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < src.size(); ++i) {
        cs += src[i];
        cd += dst[i];
    }
    cs /= static_cast<double>(src.size());
    cd /= static_cast<double>(src.size());
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero(); // cross-covariance, Kabsch in 2D
    double spread = 0;
    for (std::size_t i = 0; i < src.size(); ++i) {
        h += (src[i] - cs) * (dst[i] - cd).transpose();
        spread += (src[i] - cs).squaredNorm();
    }
    if (spread < 1e-18)
        return Expected<Pose2>::fail("the point pairs' source points coincide (rotation undefined)");
    Pose2 T;
    T.theta = std::atan2(h(0, 1) - h(1, 0), h(0, 0) + h(1, 1));
    T.t = cd - T.rotate(cs);
    return Expected<Pose2>::ok(T);
}

std::vector<Eigen::Vector2d> transformed(const std::vector<Eigen::Vector2d> &poly, const Pose2 &T) {
    // T.apply's arithmetic with its cosine and sine taken once, not per point.
    const double c = std::cos(T.theta), s = std::sin(T.theta);
    std::vector<Eigen::Vector2d> out;
    out.reserve(poly.size());
    for (const auto &p : poly)
        out.emplace_back(c * p.x() - s * p.y() + T.t.x(), s * p.x() + c * p.y() + T.t.y());
    return out;
}

grasp::Contour transformed(const grasp::Contour &c, const Pose2 &T) {
    // T.rotate's arithmetic with its cosine and sine taken once, not per point.
    const double cs = std::cos(T.theta), sn = std::sin(T.theta);
    auto rot = [cs, sn](const Eigen::Vector2d &v) {
        return Eigen::Vector2d(cs * v.x() - sn * v.y(), sn * v.x() + cs * v.y());
    };
    grasp::Contour r;
    r.points.reserve(c.size());
    for (const auto &p : c.points)
        r.points.push_back(rot(p) + T.t);
    for (const auto &n : c.normals)
        r.normals.push_back(rot(n));
    for (const auto &n : c.smooth_normals)
        r.smooth_normals.push_back(rot(n));
    r.spread = c.spread;
    r.centroid = T.apply(c.centroid);
    return r;
}

bool point_in_polygon(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &p) {
    bool in = false;
    for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
        const auto &a = poly[i], &b = poly[j];
        if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
            in = !in;
        }
    }
    return in;
}

double distance_to_polygon(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &p) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < poly.size(); ++i) {
        const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
        const Eigen::Vector2d d = b - a;
        const double l2 = d.squaredNorm();
        const double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
        best = std::min(best, (a + t * d - p).squaredNorm());
    }
    return std::sqrt(best);
}

namespace {

struct Box {
    Eigen::Vector2d lo, hi;
};
Box box_of(const std::vector<Eigen::Vector2d> &p) {
    Box b{p.front(), p.front()};
    for (const auto &q : p) {
        b.lo = b.lo.cwiseMin(q);
        b.hi = b.hi.cwiseMax(q);
    }
    return b;
}

double depth_inside(const std::vector<Eigen::Vector2d> &pts, const std::vector<Eigen::Vector2d> &poly, const Box &pb) {
    double d = 0;
    for (const auto &p : pts) {
        if ((p.array() < pb.lo.array()).any() || (p.array() > pb.hi.array()).any())
            continue;
        if (point_in_polygon(poly, p))
            d = std::max(d, distance_to_polygon(poly, p));
    }
    return d;
}

// Smallest s >= 0 with p + s d on segment [a, b].
std::optional<double> ray_segment(const Eigen::Vector2d &p, const Eigen::Vector2d &d, const Eigen::Vector2d &a,
                                  const Eigen::Vector2d &b) {
    const Eigen::Vector2d e = b - a;
    const double den = d.x() * (-e.y()) - d.y() * (-e.x());
    if (std::abs(den) < 1e-15)
        return std::nullopt;
    const Eigen::Vector2d r = a - p;
    const double s = (r.x() * (-e.y()) - r.y() * (-e.x())) / den;
    const double u = (d.x() * r.y() - d.y() * r.x()) / den;
    if (s < -1e-12 || u < -1e-12 || u > 1 + 1e-12)
        return std::nullopt;
    return std::max(0.0, s);
}

} // namespace

double penetration(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b) {
    if (a.size() < 3 || b.size() < 3)
        return 0;
    const Box ba = box_of(a), bb = box_of(b);
    if ((ba.hi.array() < bb.lo.array()).any() || (bb.hi.array() < ba.lo.array()).any())
        return 0;
    return std::max(depth_inside(a, b, bb), depth_inside(b, a, ba));
}

namespace {

// Distance between segments [a, b] and [c, d]: 0 when they cross, else the nearest endpoint-segment.
double segment_distance(const Eigen::Vector2d &a, const Eigen::Vector2d &b, const Eigen::Vector2d &c,
                        const Eigen::Vector2d &d) {
    const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a), d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
        return 0;
    auto point_seg = [](const Eigen::Vector2d &p, const Eigen::Vector2d &s0, const Eigen::Vector2d &s1) {
        const Eigen::Vector2d e = s1 - s0;
        const double l2 = e.squaredNorm();
        const double t = l2 > 0 ? std::clamp((p - s0).dot(e) / l2, 0.0, 1.0) : 0.0;
        return (s0 + t * e - p).norm();
    };
    return std::min({point_seg(a, c, d), point_seg(b, c, d), point_seg(c, a, b), point_seg(d, a, b)});
}

} // namespace

double signed_gap(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b) {
    if (a.size() < 3 || b.size() < 3)
        return std::numeric_limits<double>::infinity();
    if (const double p = penetration(a, b); p > 0)
        return -p;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < a.size() && best > 0; ++i) {
        const auto &a0 = a[i], &a1 = a[(i + 1) % a.size()];
        for (std::size_t j = 0; j < b.size() && best > 0; ++j)
            best = std::min(best, segment_distance(a0, a1, b[j], b[(j + 1) % b.size()]));
    }
    return best;
}

bool segment_crosses(const std::vector<Eigen::Vector2d> &poly, const Eigen::Vector2d &a, const Eigen::Vector2d &b) {
    if (poly.size() < 3)
        return false;
    if (point_in_polygon(poly, a))
        return true;
    for (std::size_t i = 0; i < poly.size(); ++i) {
        if (segment_distance(a, b, poly[i], poly[(i + 1) % poly.size()]) == 0)
            return true;
    }
    return false;
}

std::optional<double> sweep_contact(const std::vector<Eigen::Vector2d> &a, const std::vector<Eigen::Vector2d> &b,
                                    const Eigen::Vector2d &d) {
    std::optional<double> best;
    auto consider = [&](const std::vector<Eigen::Vector2d> &pts, const std::vector<Eigen::Vector2d> &poly,
                        const Eigen::Vector2d &dir) {
        for (const auto &p : pts) {
            for (std::size_t i = 0; i < poly.size(); ++i) {
                const auto s = ray_segment(p, dir, poly[i], poly[(i + 1) % poly.size()]);
                if (s && (!best || *s < *best))
                    best = s;
            }
        }
    };
    consider(a, b, d);
    consider(b, a, -d);
    return best;
}

} // namespace brace::assembly
