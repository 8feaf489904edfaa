// Inverse and forward kinematics of the 4-DOF arm for a top-down hand, joint limits, the gripper.
#include <cmath>
#include <cstdio>

#include "brace/arm.hpp"

namespace brace::arm {

namespace {
std::string fmt(const char *f, double a, double b = 0, double c = 0) {
    char buf[160];
    std::snprintf(buf, sizeof buf, f, a, b, c);
    return buf;
}
} // namespace

std::string limit_violation(const ArmModel &m, const JointVector &q) {
    for (std::size_t i = 0; i < q.size() && i < m.joints.size(); ++i) {
        const auto &j = m.joints[i];
        if (q[i] > j.max + 1e-9)
            return j.name + fmt(" %.3f rad is %.3f rad beyond its max %.2f", q[i], q[i] - j.max, j.max);
        if (q[i] < j.min - 1e-9)
            return j.name + fmt(" %.3f rad is %.3f rad beyond its min %.2f", q[i], j.min - q[i], j.min);
    }
    return "";
}

Expected<JointVector> ik_top_down(const ArmModel &m, const Eigen::Vector3d &p, double grip) {
    using E = Expected<JointVector>;
    const double r = std::hypot(p.x(), p.y());
    const double waist = std::atan2(-p.x(), p.y());
    const double dx = r, dz = p.z() + m.hand - m.base_height; // wrist relative to the shoulder axis
    const double d = std::hypot(dx, dz);
    const double l1 = m.upper_arm, l2 = m.forearm;
    if (d > l1 + l2 || d < std::abs(l1 - l2) || d < 1e-9) {
        return E::fail(fmt("target (%.3f, %.3f, %.3f) m out of reach", p.x(), p.y(), p.z()) +
                       fmt(" (wrist %.3f m from the shoulder, reach %.3f..%.3f m)", d, std::abs(l1 - l2), l1 + l2));
    }
    const double ce = (d * d - l1 * l1 - l2 * l2) / (2 * l1 * l2);
    const double elbow = std::acos(std::clamp(ce, -1.0, 1.0));
    const double beta = std::acos(std::clamp((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0));
    const double gamma = std::atan2(dx, dz);
    const double shoulder = gamma - beta;
    const double wrist = M_PI - shoulder - elbow;
    JointVector q(m.joints.size(), 0.0);
    q[static_cast<std::size_t>(m.waist)] = waist;
    q[static_cast<std::size_t>(m.shoulder)] = shoulder;
    q[static_cast<std::size_t>(m.elbow)] = elbow;
    q[static_cast<std::size_t>(m.wrist)] = wrist;
    q[static_cast<std::size_t>(m.grip)] = grip;
    const std::string v = limit_violation(m, q);
    if (!v.empty())
        return E::fail(fmt("target (%.3f, %.3f, %.3f) m refused", p.x(), p.y(), p.z()) + " (" + v + ")");
    return E::ok(std::move(q));
}

Eigen::Vector3d fk(const ArmModel &m, const JointVector &q, double *pitch) {
    const double w = q[static_cast<std::size_t>(m.waist)], s = q[static_cast<std::size_t>(m.shoulder)];
    const double e = q[static_cast<std::size_t>(m.elbow)], h = q[static_cast<std::size_t>(m.wrist)];
    const double a1 = s, a2 = s + e, a3 = s + e + h; // link angles from vertical-up, forward positive
    const double r = m.upper_arm * std::sin(a1) + m.forearm * std::sin(a2) + m.hand * std::sin(a3);
    const double z = m.base_height + m.upper_arm * std::cos(a1) + m.forearm * std::cos(a2) + m.hand * std::cos(a3);
    if (pitch)
        *pitch = a3;
    return {-r * std::sin(w), r * std::cos(w), z};
}

Expected<double> gripper_angle(const ArmModel &m, double separation) {
    if (separation > m.gripper.max_opening + 1e-12) {
        return Expected<double>::fail(fmt("finger separation %.4f m exceeds the gripper's max opening %.4f m by %.4f m",
                                          separation, m.gripper.max_opening, separation - m.gripper.max_opening));
    }
    const double q = m.gripper.closed_at + separation / m.gripper.opening_per_rad;
    JointVector v(m.joints.size(), 0.0);
    const auto &j = m.joint(m.grip);
    if (q > j.max || q < j.min) {
        return Expected<double>::fail(
            j.name + fmt(" %.3f rad for separation %.4f m is beyond its limits [%.2f, ", q, separation, j.min) +
            fmt("%.2f]", j.max));
    }
    return Expected<double>::ok(q);
}

Eigen::Vector2d ArmPlacement::table_mm_to_arm_m(const Eigen::Vector2d &t) const {
    const Eigen::Vector2d d = (t - Eigen::Vector2d(x_mm, y_mm)) / 1000.0;
    const double c = std::cos(theta), s = std::sin(theta);
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}

Eigen::Vector2d ArmPlacement::arm_m_to_table_mm(const Eigen::Vector2d &a) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return Eigen::Vector2d(c * a.x() - s * a.y(), s * a.x() + c * a.y()) * 1000.0 + Eigen::Vector2d(x_mm, y_mm);
}

void add_segment(Plan &plan, const ArmModel &m, const JointVector &q, double speed_scale, double min_duration) {
    Segment s;
    s.position = q;
    for (const auto &j : m.joints) {
        s.max_velocity.push_back(j.vmax * speed_scale);
        s.max_acceleration.push_back(j.amax);
        s.max_jerk.push_back(j.jmax);
    }
    s.min_duration = min_duration;
    plan.segments.push_back(std::move(s));
}

} // namespace brace::arm
