// A calibration from marks measured anywhere on the table (see brace/calib.hpp, MarksFit).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "brace/calib.hpp"
#include "brace/vec2.hpp"

namespace brace::calib {

namespace {

std::string num(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", v);
    return b;
}

// How far the points spread across their best-fitting line (the smaller principal deviation).
double spread_across_line(const std::vector<Eigen::Vector2d> &pts) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto &p : pts)
        mean += p;
    mean /= static_cast<double>(pts.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const auto &p : pts)
        cov += (p - mean) * (p - mean).transpose();
    cov /= static_cast<double>(pts.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    return std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
}

// Indices of the convex hull of pts, counter-clockwise (monotone chain).
std::vector<std::size_t> hull(const std::vector<Eigen::Vector2d> &pts) {
    std::vector<std::size_t> idx(pts.size()), h;
    for (std::size_t i = 0; i < idx.size(); ++i)
        idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
        return pts[a].x() < pts[b].x() || (pts[a].x() == pts[b].x() && pts[a].y() < pts[b].y());
    });
    for (int pass = 0; pass < 2; ++pass) {
        const std::size_t start = h.size();
        for (std::size_t i : idx) {
            while (h.size() >= start + 2 &&
                   cross(pts[h[h.size() - 1]] - pts[h[h.size() - 2]], pts[i] - pts[h[h.size() - 2]]) <= 0)
                h.pop_back();
            h.push_back(i);
        }
        h.pop_back();
        std::reverse(idx.begin(), idx.end());
    }
    return h;
}

double area(const Quad &q) {
    double a = 0;
    for (int i = 0; i < 4; ++i)
        a += cross(q[i], q[(i + 1) % 4]);
    return std::abs(a) / 2;
}

// The image quad the calibration is held by: the 4 hull marks enclosing the largest area, in hull
// order; when the hull is a triangle, the marks' bounding box.
Quad corner_quad(const std::vector<Eigen::Vector2d> &img) {
    const std::vector<std::size_t> h = hull(img);
    Quad best{};
    double best_area = -1;
    const std::size_t n = h.size();
    for (std::size_t a = 0; n >= 4 && a < n; ++a)
        for (std::size_t b = a + 1; b < n; ++b)
            for (std::size_t c = b + 1; c < n; ++c)
                for (std::size_t d = c + 1; d < n; ++d) {
                    const Quad q{img[h[a]], img[h[b]], img[h[c]], img[h[d]]};
                    if (area(q) > best_area)
                        best_area = area(q), best = q;
                }
    if (n >= 4)
        return best;
    Eigen::Vector2d lo = img.front(), hi = img.front();
    for (const auto &p : img)
        lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    return {lo, Eigen::Vector2d(hi.x(), lo.y()), hi, Eigen::Vector2d(lo.x(), hi.y())};
}

// Each mark predicted by the homography of the others, both ways.
Expected<Reprojection> leave_one_out(const std::vector<PointPair> &marks) {
    Reprojection r;
    if (marks.size() <= static_cast<std::size_t>(kMinMarks))
        return Expected<Reprojection>::ok(r);
    double s_mm = 0, s_px = 0;
    for (std::size_t i = 0; i < marks.size(); ++i) {
        std::vector<Eigen::Vector2d> img, tab;
        for (std::size_t k = 0; k < marks.size(); ++k) {
            if (k != i)
                img.push_back(marks[k].image_px), tab.push_back(marks[k].table_mm);
        }
        auto h = fit_homography(img, tab);
        if (!h)
            return Expected<Reprojection>::fail("without mark " + std::to_string(i + 1) + ", " + h.error);
        const double emm = (apply_homography(*h, marks[i].image_px) - marks[i].table_mm).norm();
        const double epx = (apply_homography(h->inverse(), marks[i].table_mm) - marks[i].image_px).norm();
        s_mm += emm * emm, s_px += epx * epx;
        r.max_mm = std::max(r.max_mm, emm), r.max_px = std::max(r.max_px, epx);
        ++r.count;
    }
    r.rms_mm = std::sqrt(s_mm / r.count), r.rms_px = std::sqrt(s_px / r.count);
    return Expected<Reprojection>::ok(r);
}

} // namespace

std::string marks_problem(const std::vector<PointPair> &marks) {
    if (marks.size() < static_cast<std::size_t>(kMinMarks)) {
        return std::to_string(marks.size()) + " marks (a calibration needs at least " + std::to_string(kMinMarks) +
               "); touch and click more marks";
    }
    for (std::size_t i = 0; i < marks.size(); ++i)
        for (std::size_t k = i + 1; k < marks.size(); ++k) {
            const double d = (marks[i].table_mm - marks[k].table_mm).norm();
            if (d < kSameMarkMm)
                return "marks " + std::to_string(i + 1) + " and " + std::to_string(k + 1) + " are " + num(d) +
                       " mm apart on the table (one mark twice); undo one and touch another mark";
        }
    std::vector<Eigen::Vector2d> tab, img;
    for (const auto &m : marks)
        tab.push_back(m.table_mm), img.push_back(m.image_px);
    if (const double s = spread_across_line(tab); s < kMarkLineMm)
        return "the marks lie in a line on the table (they spread " + num(s) +
               " mm across it); add marks off that line, spread over the table";
    if (const double s = spread_across_line(img); s < 2.0)
        return "the marks lie in a line in the image (they spread " + num(s) +
               " px across it); check that the clicks are on the marks";
    return "";
}

Expected<MarksFit> fit_marks(const std::vector<PointPair> &marks) {
    using R = Expected<MarksFit>;
    if (const std::string why = marks_problem(marks); !why.empty())
        return R::fail(why);
    std::vector<Eigen::Vector2d> img, tab;
    for (const auto &m : marks)
        img.push_back(m.image_px), tab.push_back(m.table_mm);
    auto h = fit_homography(img, tab);
    if (!h)
        return R::fail(h.error);
    const Quad q = corner_quad(img);
    std::array<PointPair, 4> corners;
    for (int i = 0; i < 4; ++i)
        corners[i] = PointPair{q[i], apply_homography(*h, q[i])};
    auto cal = Calibration::fit(corners, Method::Homography);
    if (!cal)
        return R::fail(cal.error + "; the marks do not look like one camera's view of the table");
    auto held = leave_one_out(marks);
    if (!held)
        return R::fail(held.error);
    return R::ok(MarksFit{*cal, *held});
}

} // namespace brace::calib
