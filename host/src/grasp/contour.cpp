// Contours for grasping: densified polygons with outward normals, subsampling, smoothed normals.
#include <cmath>

#include "brace/grasp.hpp"

namespace brace::grasp {

namespace {

double signed_area(const std::vector<Eigen::Vector2d> &p, Eigen::Vector2d *centroid) {
    double a = 0, cx = 0, cy = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const auto &u = p[i];
        const auto &v = p[(i + 1) % p.size()];
        const double cr = u.x() * v.y() - v.x() * u.y();
        a += cr;
        cx += (u.x() + v.x()) * cr;
        cy += (u.y() + v.y()) * cr;
    }
    a *= 0.5;
    if (centroid)
        *centroid = std::abs(a) > 1e-18 ? Eigen::Vector2d(cx / (6 * a), cy / (6 * a)) : p.front();
    return a;
}

double mean_spacing(const Contour &c) {
    double len = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        len += (c.points[(i + 1) % c.size()] - c.points[i]).norm();
    return c.size() ? len / static_cast<double>(c.size()) : 0.0;
}

} // namespace

void add_smoothed(Contour &c, double finger_width) {
    const std::size_t n = c.size();
    c.smooth_normals.assign(n, Eigen::Vector2d::Zero());
    c.spread.assign(n, 0.0);
    if (n == 0)
        return;
    const double ds = std::max(mean_spacing(c), 1e-9);
    const double sigma = std::max(finger_width / 2 / ds, 0.5); // in points
    const int half = std::min(static_cast<int>(n / 2), static_cast<int>(std::ceil(3 * sigma)));
    const int pad = std::min(static_cast<int>(n / 2), std::max(0, static_cast<int>(std::round(finger_width / 2 / ds))));
    std::vector<double> w(static_cast<std::size_t>(half) + 1);
    for (int d = 0; d <= half; ++d)
        w[static_cast<std::size_t>(d)] = std::exp(-0.5 * d * d / (sigma * sigma));
    const long ln = static_cast<long>(n);
    for (long i = 0; i < ln; ++i) {
        Eigen::Vector2d s = Eigen::Vector2d::Zero(), m = Eigen::Vector2d::Zero();
        for (long d = -half; d <= half; ++d) {
            const auto &nv = c.normals[static_cast<std::size_t>(((i + d) % ln + ln) % ln)];
            s += w[static_cast<std::size_t>(std::labs(d))] * nv;
            if (std::labs(d) <= pad)
                m += nv;
        }
        const double sn = s.norm();
        c.smooth_normals[static_cast<std::size_t>(i)] =
            sn > 1e-12 ? Eigen::Vector2d(s / sn) : c.normals[static_cast<std::size_t>(i)];
        c.spread[static_cast<std::size_t>(i)] = 1.0 - m.norm() / static_cast<double>(2 * pad + 1);
    }
}

Contour contour_from_polygon(const std::vector<Eigen::Vector2d> &poly, double spacing, double finger_width) {
    Contour c;
    if (poly.size() < 3)
        return c;
    const double area = signed_area(poly, &c.centroid);
    const double sign = area >= 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < poly.size(); ++i) {
        const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
        const Eigen::Vector2d d = b - a;
        const double len = d.norm();
        if (len < 1e-12)
            continue;
        const Eigen::Vector2d nrm = sign * Eigen::Vector2d(d.y(), -d.x()) / len;
        const int pieces = std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9)));
        for (int k = 0; k < pieces; ++k) {
            c.points.push_back(a + d * (static_cast<double>(k) / pieces));
            c.normals.push_back(nrm);
        }
    }
    add_smoothed(c, finger_width);
    return c;
}

Contour subsample(const Contour &c, int stride) {
    Contour s;
    s.centroid = c.centroid;
    for (std::size_t i = 0; i < c.size(); i += static_cast<std::size_t>(std::max(1, stride))) {
        s.points.push_back(c.points[i]);
        s.normals.push_back(c.normals[i]);
        if (!c.smooth_normals.empty())
            s.smooth_normals.push_back(c.smooth_normals[i]);
        if (!c.spread.empty())
            s.spread.push_back(c.spread[i]);
    }
    return s;
}

Contour resample_count(const Contour &c, int n, double finger_width) {
    Contour r;
    r.centroid = c.centroid;
    const std::size_t m = c.size();
    if (m < 2 || n < 3)
        return r;
    std::vector<double> cum(m + 1, 0.0);
    for (std::size_t i = 0; i < m; ++i)
        cum[i + 1] = cum[i] + (c.points[(i + 1) % m] - c.points[i]).norm();
    const double total = cum[m];
    std::size_t seg = 0;
    for (int k = 0; k < n; ++k) {
        const double s = total * k / n;
        while (seg + 1 < m && cum[seg + 1] <= s)
            ++seg;
        const double len = cum[seg + 1] - cum[seg];
        const double t = len > 0 ? (s - cum[seg]) / len : 0.0;
        r.points.push_back(c.points[seg] + t * (c.points[(seg + 1) % m] - c.points[seg]));
        r.normals.push_back(c.normals[t < 0.5 ? seg : (seg + 1) % m]);
    }
    add_smoothed(r, finger_width);
    return r;
}

} // namespace brace::grasp
