// A move's waypoints as the controller's waypoint motions: which waypoints to send, joint limits that
// keep each segment on a straight joint-space line, and the motions' blend tolerances.
#include <algorithm>
#include <cmath>

#include "brace/planner.hpp"

namespace brace::planner {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr int kChordSamples = 16;    // points checked on each joint-space line between sent waypoints
constexpr double kLimitFloor = 0.02; // of the largest move: the least a joint's limits are scaled to

Vector3d planned_tip(const Waypoint &w) {
    return {w.hand.p.x(), w.hand.p.y(), w.z};
}

// The distance of p to the planned path through way[a..b], and the planned finger yaw nearest p.
std::pair<double, double> path_distance(const std::vector<Waypoint> &way, std::size_t a, std::size_t b,
                                        const Vector3d &p) {
    double best = 1e18, yaw = way[a].hand.yaw;
    for (std::size_t k = a; k < b; ++k) {
        const Vector3d p0 = planned_tip(way[k]), d = planned_tip(way[k + 1]) - p0;
        const double L = d.squaredNorm();
        const double u = L > 0 ? std::clamp((p - p0).dot(d) / L, 0.0, 1.0) : 0.0;
        const double e = (p - (p0 + u * d)).norm();
        if (e < best) {
            best = e;
            yaw = way[k].hand.yaw + u * (way[k + 1].hand.yaw - way[k].hand.yaw);
        }
    }
    return {best, yaw};
}

// Whether the joint-space line from q[a] to q[b] keeps the fingertip within mp.chord_tol of the
// planned path through way[a..b] and the finger line within mp.chord_yaw_tol of its planned turn.
bool line_follows_path(const Problem &pb, const std::vector<Waypoint> &way, const std::vector<arm::JointVector> &q,
                       std::size_t a, std::size_t b) {
    const auto &mp = pb.options.motion;
    arm::JointVector qu(q[a].size());
    for (int i = 1; i < kChordSamples; ++i) {
        const double u = static_cast<double>(i) / kChordSamples;
        for (std::size_t j = 0; j < qu.size(); ++j)
            qu[j] = q[a][j] + u * (q[b][j] - q[a][j]);
        const Vector3d p = arm::fk(*pb.arm, qu);
        const Vector2d t = pb.placement.arm_m_to_table_mm(p.head<2>()) / 1000.0;
        const auto [e, yaw] = path_distance(way, a, b, Vector3d(t.x(), t.y(), p.z()));
        const double turn = arm::finger_yaw(*pb.arm, qu) + pb.placement.theta - yaw;
        if (e > mp.chord_tol || std::abs(std::remainder(turn, M_PI)) > mp.chord_yaw_tol)
            return false;
    }
    return true;
}

// The largest joint displacement from a to b, rad.
double move_length(const arm::JointVector &a, const arm::JointVector &b) {
    double d = 0;
    for (std::size_t j = 0; j < a.size(); ++j)
        d = std::max(d, std::abs(b[j] - a[j]));
    return d;
}

// Limits in proportion to each joint's move, so that every joint follows one profile shape and the
// segment runs on the straight joint-space line from `from` (the controller time-synchronises the
// joints, but a joint with spare limits would otherwise take another shape and leave the line). A
// joint moving less than kLimitFloor of the largest is scaled as if it moved that much.
void straighten(arm::Segment &s, const arm::JointVector &from) {
    const double longest = move_length(from, s.position);
    if (longest <= 0)
        return;
    std::vector<double> c(from.size());
    for (std::size_t j = 0; j < c.size(); ++j)
        c[j] = std::max(std::abs(s.position[j] - from[j]), kLimitFloor * longest);
    for (auto *lim : {&s.max_velocity, &s.max_acceleration, &s.max_jerk}) {
        double per_rad = 1e18;
        for (std::size_t j = 0; j < c.size(); ++j)
            per_rad = std::min(per_rad, (*lim)[j] / c[j]);
        for (std::size_t j = 0; j < c.size(); ++j)
            (*lim)[j] = per_rad * c[j];
    }
}

// Segments [first, last] as one waypoint motion from segment first-1's target. Its tolerance is a
// fraction of its shortest move (the controller takes at most half); a motion too short to blend
// stays lone segments.
void make_motion(arm::Plan &plan, std::size_t first, std::size_t last, double fraction) {
    double shortest = 1e18;
    for (std::size_t k = first; k <= last; ++k)
        shortest = std::min(shortest, move_length(plan.segments[k - 1].position, plan.segments[k].position));
    const double tol = fraction * shortest;
    if (last == first || tol < 2e-4)
        return;
    for (std::size_t k = first; k <= last; ++k) {
        auto &s = plan.segments[k];
        s.waypoint = static_cast<int>(k - first);
        s.blend_tolerance = k < last ? tol : 0.0;
        s.min_duration = 0; // the limits alone time a motion, as brace-traj runs it
    }
    plan.segments[first].start_position = plan.segments[first - 1].position;
}

} // namespace

std::vector<std::size_t> kept_waypoints(const Problem &pb, const std::vector<Waypoint> &way,
                                        const std::vector<arm::JointVector> &q) {
    std::vector<std::size_t> keep;
    std::size_t k = 0;
    while (k < way.size()) {
        keep.push_back(k);
        std::size_t next = k + 1;
        // From here along a flowing run of one step, the farthest waypoint the straight joint line
        // reaches while it follows the path.
        for (std::size_t b = k + 2; b < way.size() && way[b].flows && way[b].step == way[k + 1].step; ++b) {
            if (!way[k + 1].flows || !line_follows_path(pb, way, q, k, b))
                break;
            next = b;
        }
        k = next;
    }
    return keep;
}

void join_motions(arm::Plan &plan, std::size_t first, const std::vector<Waypoint> &way, const arm::MotionParams &mp) {
    if (!mp.flow)
        return;
    std::size_t k = 1;
    while (k < way.size()) {
        std::size_t e = k;
        while (way[k].flows && e + 1 < way.size() && way[e + 1].flows && way[e + 1].step == way[k].step)
            ++e;
        if (way[k].flows) {
            for (std::size_t i = k; i <= e; ++i)
                straighten(plan.segments[first + i], plan.segments[first + i - 1].position);
            // A run longer than the controller's queue: equal motions, each ending at rest.
            const std::size_t n = e - k + 1, max = static_cast<std::size_t>(std::max(1, mp.max_waypoints));
            const std::size_t parts = (n + max - 1) / max;
            for (std::size_t i = 0; i < parts; ++i)
                make_motion(plan, first + k + i * n / parts, first + k + (i + 1) * n / parts - 1, mp.blend_fraction);
        }
        k = e + 1;
    }
}

} // namespace brace::planner
