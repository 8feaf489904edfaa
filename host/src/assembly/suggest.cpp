// Automatic assembly suggestion: rank pairings and their point pairs by how well the end of one
// contour fits into the end of the other (see brace/assembly.hpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "brace/assembly.hpp"

namespace brace::assembly {

namespace {

struct Axis {
    Eigen::Vector2d c, u, v; // centroid, major axis, minor axis
    double lo = 0, hi = 0;   // extent along u
};

Axis principal_axis(const std::vector<Eigen::Vector2d> &pts) {
    Axis a;
    a.c = Eigen::Vector2d::Zero();
    for (const auto &p : pts)
        a.c += p;
    a.c /= static_cast<double>(pts.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto &p : pts)
        cov += (p - a.c) * (p - a.c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    a.u = es.eigenvectors().col(1);
    if (a.u.x() < 0 || (a.u.x() == 0 && a.u.y() < 0))
        a.u = -a.u; // deterministic sign
    a.v = Eigen::Vector2d(-a.u.y(), a.u.x());
    a.lo = 1e9;
    a.hi = -1e9;
    for (const auto &p : pts) {
        a.lo = std::min(a.lo, (p - a.c).dot(a.u));
        a.hi = std::max(a.hi, (p - a.c).dot(a.u));
    }
    return a;
}

// Width across the axis of the points within `band` of the end (sign +1: the hi end, -1: the lo end),
// and the centre line offset there.
std::pair<double, double> end_width(const std::vector<Eigen::Vector2d> &pts, const Axis &a, int sign, double from,
                                    double band) {
    const double end = sign > 0 ? a.hi : a.lo;
    double vlo = 1e9, vhi = -1e9;
    for (const auto &p : pts) {
        const double s = (p - a.c).dot(a.u);
        const double depth = sign > 0 ? end - s : s - end;
        if (depth < from || depth > from + band)
            continue;
        const double v = (p - a.c).dot(a.v);
        vlo = std::min(vlo, v);
        vhi = std::max(vhi, v);
    }
    if (vhi < vlo)
        return {0.0, 0.0};
    return {vhi - vlo, 0.5 * (vhi + vlo)};
}

} // namespace

std::vector<Suggestion> suggest(const std::vector<Object> &objects, int obstacle) {
    std::vector<Suggestion> out;
    for (const auto &A : objects) {
        for (const auto &B : objects) {
            if (A.id == B.id || A.id == obstacle || B.id == obstacle)
                continue;
            const auto &pa = A.contour.points, &pb = B.contour.points;
            if (pa.size() < 8 || pb.size() < 8)
                continue;
            const Axis xa = principal_axis(pa), xb = principal_axis(pb);
            const double length_b = xb.hi - xb.lo;
            const double depth = std::min(0.4 * length_b, 0.5 * (xa.hi - xa.lo)); // how far A goes into B
            for (int ea : {1, -1}) {
                for (int eb : {1, -1}) {
                    const auto [wa, ca] = end_width(pa, xa, ea, 0.0, depth);
                    const auto [wb, cb] = end_width(pb, xb, eb, 0.0, 0.005);
                    if (wa <= 0 || wb <= 0 || wa >= wb)
                        continue;
                    // Snug width, and a receiving part no longer than the inserted one (caps, sleeves).
                    const double fit = wa / wb * std::min(1.0, (xa.hi - xa.lo) / length_b);
                    // A's points at `depth` from its end (its sides) meet B's rim at B's end.
                    const Eigen::Vector2d ua = ea * xa.u, ub = eb * xb.u;
                    const Eigen::Vector2d a_mid = xa.c + (ea > 0 ? xa.hi - depth : xa.lo + depth) * xa.u + ca * xa.v;
                    const Eigen::Vector2d b_mid = xb.c + (eb > 0 ? xb.hi : xb.lo) * xb.u + cb * xb.v;
                    const Eigen::Vector2d na(-ua.y(), ua.x()), nb(ub.y(), -ub.x()); // B's side mirrored: B faces A
                    Suggestion s;
                    s.spec.inserted = A.id;
                    s.spec.receiving = B.id;
                    s.spec.obstacle = obstacle;
                    s.spec.pairs = {{a_mid + 0.5 * wa * na, b_mid + 0.5 * wa * nb},
                                    {a_mid - 0.5 * wa * na, b_mid - 0.5 * wa * nb}};
                    s.fit = fit;
                    char buf[200];
                    std::snprintf(buf, sizeof buf, "%s end %.1f mm wide into %s end %.1f mm wide, %.1f mm deep",
                                  A.name.c_str(), wa * 1000, B.name.c_str(), wb * 1000, depth * 1000);
                    s.why = buf;
                    out.push_back(std::move(s));
                }
            }
        }
    }
    std::stable_sort(out.begin(), out.end(), [](const Suggestion &a, const Suggestion &b) { return a.fit > b.fit; });
    return out;
}

} // namespace brace::assembly
