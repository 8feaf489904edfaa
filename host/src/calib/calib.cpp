// Bilinear and homography camera <-> table maps (see brace/calib.hpp).
#include "brace/calib.hpp"
#include "brace/vec2.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace brace::calib {

namespace {

constexpr double kInsideTol = 1e-9;
// Relative tolerances: a point pair closer than this fraction of the quad size is "repeated"; three
// points whose triangle has less than this fraction of the size^2 are "collinear".
constexpr double kRepeatRel = 1e-9;
constexpr double kCollinearRel = 1e-6;

double quad_size(const Quad &q) {
    double s = 0;
    for (int i = 0; i < 4; ++i) {
        for (int j = i + 1; j < 4; ++j)
            s = std::max(s, (q[i] - q[j]).norm());
    }
    return s;
}

std::string point_text(const Eigen::Vector2d &p) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "(%g, %g)", p.x(), p.y());
    return buf;
}

double outside_distance(double a, double b) {
    auto d = [](double t) { return t < 0 ? -t : (t > 1 ? t - 1 : 0.0); };
    return d(a) + d(b);
}

// Similarity that moves the points' centroid to 0 and their mean distance to sqrt(2) (Hartley).
Eigen::Matrix3d normaliser(const std::vector<Eigen::Vector2d> &pts) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto &p : pts)
        c += p;
    c /= static_cast<double>(pts.size());
    double d = 0;
    for (const auto &p : pts)
        d += (p - c).norm();
    d /= static_cast<double>(pts.size());
    const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
    Eigen::Matrix3d t;
    t << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
    return t;
}

} // namespace

Expected<Method> parse_method(const std::string &name) {
    if (name == "bilinear")
        return Expected<Method>::ok(Method::Bilinear);
    if (name == "homography")
        return Expected<Method>::ok(Method::Homography);
    return Expected<Method>::fail("unknown calibration method '" + name + "' (expected bilinear or homography)");
}

const char *method_name(Method m) {
    return m == Method::Bilinear ? "bilinear" : "homography";
}

std::string quad_problem(const Quad &q, const std::string &what, bool need_convex) {
    for (const auto &p : q) {
        if (!p.allFinite())
            return what + " points are not finite numbers";
    }
    const double size = quad_size(q);
    for (int i = 0; i < 4; ++i) {
        for (int j = i + 1; j < 4; ++j) {
            if ((q[i] - q[j]).norm() <= kRepeatRel * std::max(size, 1e-300)) {
                return what + " points " + std::to_string(i + 1) + " and " + std::to_string(j + 1) +
                       " are the same point " + point_text(q[i]);
            }
        }
    }
    for (int i = 0; i < 4; ++i) {
        const auto &a = q[i], &b = q[(i + 1) % 4], &c = q[(i + 2) % 4];
        if (std::abs(cross(b - a, c - a)) <= kCollinearRel * size * size) {
            return what + " points " + std::to_string(i + 1) + ", " + std::to_string((i + 1) % 4 + 1) + " and " +
                   std::to_string((i + 2) % 4 + 1) + " are collinear";
        }
    }
    if (need_convex) {
        int pos = 0, neg = 0;
        for (int i = 0; i < 4; ++i) {
            const double t = cross(q[(i + 1) % 4] - q[i], q[(i + 2) % 4] - q[(i + 1) % 4]);
            (t > 0 ? pos : neg)++;
        }
        if (pos != 4 && neg != 4) {
            return what + " quad is not convex or its points are not in order around it";
        }
    }
    return "";
}

Eigen::Vector2d bilinear(const Quad &q, double a, double b) {
    return (1 - a) * (1 - b) * q[0] + a * (1 - b) * q[1] + a * b * q[2] + (1 - a) * b * q[3];
}

Expected<QuadCoords> inverse_bilinear(const Quad &q, const Eigen::Vector2d &p) {
    // p - q0 = a e + b f + a b g. With h = p - q0: h - b f = a (e + b g), so
    // cross(h - b f, e + b g) = 0  <=>  A b^2 + B b + C = 0.
    const Eigen::Vector2d e = q[1] - q[0], f = q[3] - q[0], g = q[0] - q[1] + q[2] - q[3], h = p - q[0];
    const double A = cross(g, f);
    const double B = cross(h, g) + cross(e, f);
    const double C = cross(h, e);
    const double scale = std::abs(cross(e, f)) + 1e-300;
    std::vector<double> betas;
    bool linear = false;
    if (std::abs(A) <= 1e-12 * scale) {
        linear = true;
        if (std::abs(B) <= 1e-15 * scale) {
            return Expected<QuadCoords>::fail("point " + point_text(p) +
                                              " has no bilinear coordinates (degenerate quad)");
        }
        betas.push_back(-C / B);
    } else {
        double disc = B * B - 4 * A * C;
        if (disc < 0) {
            if (disc < -1e-12 * B * B) {
                return Expected<QuadCoords>::fail(
                    "point " + point_text(p) +
                    " is too far outside the calibration quad (no real bilinear coordinates)");
            }
            disc = 0;
        }
        // Numerically stable roots: q/A and C/q.
        const double qq = -0.5 * (B + std::copysign(std::sqrt(disc), B));
        betas.push_back(qq / A);
        if (qq != 0)
            betas.push_back(C / qq);
    }
    QuadCoords best;
    double best_out = INFINITY;
    for (double b : betas) {
        const Eigen::Vector2d d = e + b * g;
        const double n2 = d.squaredNorm();
        if (!(n2 > 0) || !std::isfinite(b))
            continue;
        const double a = (h - b * f).dot(d) / n2;
        const double out = outside_distance(a, b);
        if (out < best_out) {
            best_out = out;
            best.alpha = a;
            best.beta = b;
        }
    }
    if (!std::isfinite(best_out)) {
        return Expected<QuadCoords>::fail("point " + point_text(p) +
                                          " has no bilinear coordinates in the calibration quad");
    }
    best.linear = linear;
    best.inside = best.alpha >= -kInsideTol && best.alpha <= 1 + kInsideTol && best.beta >= -kInsideTol &&
                  best.beta <= 1 + kInsideTol;
    return Expected<QuadCoords>::ok(best);
}

Eigen::Vector2d apply_homography(const Eigen::Matrix3d &h, const Eigen::Vector2d &p) {
    return (h * p.homogeneous()).hnormalized();
}

Expected<Eigen::Matrix3d> fit_homography(const std::vector<Eigen::Vector2d> &src,
                                         const std::vector<Eigen::Vector2d> &dst) {
    if (src.size() < 4 || src.size() != dst.size()) {
        return Expected<Eigen::Matrix3d>::fail("a homography needs at least 4 matching point pairs");
    }
    const Eigen::Matrix3d ts = normaliser(src), td = normaliser(dst);
    const int n = static_cast<int>(src.size());
    Eigen::MatrixXd m(2 * n, 9);
    for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d s = apply_homography(ts, src[i]), d = apply_homography(td, dst[i]);
        const double x = s.x(), y = s.y(), u = d.x(), v = d.y();
        m.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y, -u;
        m.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y, -v;
    }
    // A 9-column null vector: pad to a square system so the SVD returns the full V.
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(std::max(2 * n, 9), 9);
    a.topRows(2 * n) = m;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
    const Eigen::VectorXd hv = svd.matrixV().col(8);
    Eigen::Matrix3d hn;
    hn << hv(0), hv(1), hv(2), hv(3), hv(4), hv(5), hv(6), hv(7), hv(8);
    Eigen::Matrix3d h = td.inverse() * hn * ts;
    if (!h.allFinite() || std::abs(h(2, 2)) < 1e-300 || std::abs(h.determinant()) < 1e-300) {
        return Expected<Eigen::Matrix3d>::fail("the point pairs do not determine a homography (degenerate points)");
    }
    h /= h(2, 2);
    return Expected<Eigen::Matrix3d>::ok(h);
}

Expected<Calibration> Calibration::fit(const std::array<PointPair, 4> &corners, Method method) {
    Calibration c;
    c.method_ = method;
    c.corners_ = corners;
    for (int i = 0; i < 4; ++i) {
        c.image_quad_[i] = corners[i].image_px;
        c.table_quad_[i] = corners[i].table_mm;
    }
    const bool convex = method == Method::Bilinear;
    for (const auto &[quad, what] : {std::pair{&c.image_quad_, "image"}, std::pair{&c.table_quad_, "table"}}) {
        const std::string why = quad_problem(*quad, what, convex);
        if (!why.empty())
            return Expected<Calibration>::fail("degenerate calibration pairs (" + why + ")");
    }
    std::vector<Eigen::Vector2d> img(c.image_quad_.begin(), c.image_quad_.end());
    std::vector<Eigen::Vector2d> tab(c.table_quad_.begin(), c.table_quad_.end());
    auto h = fit_homography(img, tab);
    if (!h)
        return Expected<Calibration>::fail("degenerate calibration pairs (" + h.error + ")");
    // A real camera keeps all 4 points on one side of the horizon: w has one sign.
    int pos = 0;
    for (const auto &p : img)
        pos += (h->row(2).dot(p.homogeneous()) > 0) ? 1 : 0;
    if (method == Method::Homography && pos != 0 && pos != 4) {
        return Expected<Calibration>::fail(
            "degenerate calibration pairs (the image and table points are not in the same order around the quad)");
    }
    c.h_image_to_table_ = *h;
    c.h_table_to_image_ = h->inverse();
    c.h_table_to_image_ /= c.h_table_to_image_(2, 2);
    return Expected<Calibration>::ok(c);
}

namespace {
bool inside_convex(const Quad &q, const Eigen::Vector2d &p) {
    int pos = 0, neg = 0;
    for (int i = 0; i < 4; ++i) {
        const double t = cross(q[(i + 1) % 4] - q[i], p - q[i]);
        if (t > 0)
            ++pos;
        if (t < 0)
            ++neg;
    }
    return pos == 0 || neg == 0;
}
} // namespace

Expected<Mapped> Calibration::to_table(const Eigen::Vector2d &image_px) const {
    if (method_ == Method::Homography) {
        return Expected<Mapped>::ok(
            Mapped{apply_homography(h_image_to_table_, image_px), inside_convex(image_quad_, image_px)});
    }
    auto ab = inverse_bilinear(image_quad_, image_px);
    if (!ab)
        return Expected<Mapped>::fail(ab.error);
    return Expected<Mapped>::ok(Mapped{bilinear(table_quad_, ab->alpha, ab->beta), ab->inside});
}

Expected<Mapped> Calibration::to_image(const Eigen::Vector2d &table_mm) const {
    if (method_ == Method::Homography) {
        return Expected<Mapped>::ok(
            Mapped{apply_homography(h_table_to_image_, table_mm), inside_convex(table_quad_, table_mm)});
    }
    auto ab = inverse_bilinear(table_quad_, table_mm);
    if (!ab)
        return Expected<Mapped>::fail(ab.error);
    return Expected<Mapped>::ok(Mapped{bilinear(image_quad_, ab->alpha, ab->beta), ab->inside});
}

Expected<double> Calibration::mm2_per_px(const Eigen::Vector2d &p) const {
    const double d = 0.5;
    auto xp = to_table(p + Eigen::Vector2d(d, 0)), xm = to_table(p - Eigen::Vector2d(d, 0));
    auto yp = to_table(p + Eigen::Vector2d(0, d)), ym = to_table(p - Eigen::Vector2d(0, d));
    if (!xp || !xm || !yp || !ym)
        return Expected<double>::fail("no table area at pixel " + point_text(p));
    const Eigen::Vector2d ju = (xp->point - xm->point) / (2 * d), jv = (yp->point - ym->point) / (2 * d);
    return Expected<double>::ok(std::abs(cross(ju, jv)));
}

Expected<Reprojection> reprojection(const Calibration &c, const std::vector<PointPair> &held_out) {
    Reprojection r;
    double s_mm = 0, s_px = 0;
    for (const auto &pp : held_out) {
        auto t = c.to_table(pp.image_px);
        auto i = c.to_image(pp.table_mm);
        if (!t)
            return Expected<Reprojection>::fail("held-out pair " + std::to_string(r.count + 5) + ": " + t.error);
        if (!i)
            return Expected<Reprojection>::fail("held-out pair " + std::to_string(r.count + 5) + ": " + i.error);
        const double emm = (t->point - pp.table_mm).norm(), epx = (i->point - pp.image_px).norm();
        s_mm += emm * emm;
        s_px += epx * epx;
        r.max_mm = std::max(r.max_mm, emm);
        r.max_px = std::max(r.max_px, epx);
        ++r.count;
    }
    if (r.count > 0) {
        r.rms_mm = std::sqrt(s_mm / r.count);
        r.rms_px = std::sqrt(s_px / r.count);
    }
    return Expected<Reprojection>::ok(r);
}

} // namespace brace::calib
