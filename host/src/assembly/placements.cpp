// Where the other object is braced before a push: its poses against the obstacle (see
// brace/planner.hpp, braced_placements).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "brace/planner.hpp"

namespace brace::planner {

using Eigen::Vector2d;

namespace {

// The shifts that bring outline P (table frame) into contact with the obstacle moving along unit d:
// straight, and lined up with points of the obstacle's faces that oppose d (started 50 mm short).
std::vector<Vector2d> contact_shifts(const std::vector<Vector2d> &P, const assembly::Object &obstacle,
                                     const Vector2d &d, const Options &o) {
    const auto &O = obstacle.polygon;
    std::vector<Vector2d> shifts;
    if (auto s = assembly::sweep_contact(P, O, d); s && *s <= o.max_travel)
        shifts.push_back(*s * d);
    const Vector2d side(-d.y(), d.x());
    // The leading point: the one furthest along d.
    Vector2d lead = P.front();
    for (const auto &p : P) {
        if (p.dot(d) > lead.dot(d))
            lead = p;
    }
    const auto &oc = obstacle.contour;
    const int step = std::max(1, static_cast<int>(oc.size() / 40));
    for (std::size_t q = 0; q < oc.size(); q += static_cast<std::size_t>(step)) {
        if (oc.normals[q].dot(d) > -o.brace_cos)
            continue;
        const Vector2d lateral = ((oc.points[q] - lead).dot(side)) * side;
        const Vector2d start = lateral + ((oc.points[q] - lead).dot(d) - 0.05) * d;
        std::vector<Vector2d> Ps;
        for (const auto &p : P)
            Ps.push_back(p + start);
        if (assembly::penetration(Ps, O) > 0)
            continue;
        if (auto s = assembly::sweep_contact(Ps, O, d))
            shifts.push_back(start + *s * d);
    }
    return shifts;
}

// The outward normals of the obstacle's faces: runs of its polygon's edges turning by under 10 deg
// in all, at least 10 mm long.
std::vector<Vector2d> face_normals(const std::vector<Vector2d> &O) {
    std::vector<Vector2d> faces;
    if (O.size() < 3)
        return faces;
    double area2 = 0; // twice the signed area: its sign says which side is outward
    for (std::size_t i = 0; i < O.size(); ++i) {
        const Vector2d &a = O[i], &b = O[(i + 1) % O.size()];
        area2 += a.x() * b.y() - a.y() * b.x();
    }
    Vector2d run = Vector2d::Zero(), first = Vector2d::Zero();
    auto close_run = [&] {
        if (run.norm() >= 0.01)
            faces.push_back(area2 > 0 ? Vector2d(run.y(), -run.x()).normalized()
                                      : Vector2d(-run.y(), run.x()).normalized());
        run.setZero();
    };
    for (std::size_t i = 0; i < O.size(); ++i) {
        const Vector2d e = O[(i + 1) % O.size()] - O[i];
        if (e.norm() < 1e-9)
            continue;
        if (run.norm() > 0 && std::abs(assembly::angle_diff(std::atan2(e.y(), e.x()),
                                                            std::atan2(first.y(), first.x()))) > 10 * M_PI / 180)
            close_run();
        if (run.norm() == 0)
            first = e;
        run += e;
    }
    close_run();
    return faces;
}

} // namespace

std::vector<BracedPlacement> braced_placements(const assembly::Object &object, const Pose2 &X,
                                               const assembly::Object &obstacle, const Vector2d &dir, bool turns,
                                               const Options &o, const std::function<int(const Pose2 &)> &misses) {
    std::vector<double> turn_by{0.0};
    if (turns) {
        for (const Vector2d &n : face_normals(obstacle.polygon)) {
            const double t = assembly::angle_diff(std::atan2(-n.y(), -n.x()), std::atan2(dir.y(), dir.x()));
            const bool known = std::any_of(turn_by.begin(), turn_by.end(), [&](double u) {
                return std::abs(assembly::angle_diff(u, t)) < 2 * M_PI / 180;
            });
            if (!known)
                turn_by.push_back(t);
        }
    }
    // Each turn about the object's centroid where it is; its farthest point's arc counts as travel.
    const Vector2d c = X.apply(object.contour.centroid);
    double radius = 0;
    for (const auto &p : object.polygon)
        radius = std::max(radius, (X.apply(p) - c).norm());
    struct Cand {
        BracedPlacement p;
        double cost;
        int miss;
    };
    std::vector<Cand> cands;
    for (double turn : turn_by) {
        const Pose2 Xt = Pose2{c, turn} * Pose2::translation(-c) * X;
        const Vector2d d = Eigen::Rotation2Dd(turn) * dir;
        for (const Vector2d &s : contact_shifts(assembly::transformed(object.polygon, Xt), obstacle, d, o)) {
            if (s.norm() > o.max_travel)
                continue;
            const BracedPlacement bp{Pose2::translation(s) * Xt, d, turn};
            cands.push_back({bp, s.norm() + std::abs(turn) * radius, misses ? misses(bp.X) : 0});
        }
    }
    // The fewest misses first, then the shortest motion.
    std::stable_sort(cands.begin(), cands.end(),
                     [](const Cand &a, const Cand &b) { return a.miss != b.miss ? a.miss < b.miss : a.cost < b.cost; });
    std::vector<BracedPlacement> out;
    for (const auto &cd : cands) {
        const bool dup = std::any_of(out.begin(), out.end(), [&](const BracedPlacement &k) {
            return (k.X.t - cd.p.X.t).norm() < 0.004 && std::abs(assembly::angle_diff(k.X.theta, cd.p.X.theta)) < 0.01;
        });
        if (dup)
            continue;
        out.push_back(cd.p);
        if (static_cast<int>(out.size()) >= o.placements)
            break;
    }
    return out;
}

} // namespace brace::planner
