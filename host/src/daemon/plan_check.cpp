// Plan checks: the raw LCM bytes before decoding (junk, absurd counts), then the decoded content.
#include <cmath>
#include <cstring>

#include "brace/daemon.hpp"

namespace brace::daemon {
namespace {

// segment_t inside a plan (no fingerprint): fixed size, from its definition.
const size_t kSegmentBytes = static_cast<size_t>(brace::segment_t()._getEncodedSizeNoHash());

class Reader {
public:
    Reader(const uint8_t *data, size_t size) : p_(data), left_(size) {}
    bool skip(size_t n) {
        if (n > left_) {
            return false;
        }
        p_ += n;
        left_ -= n;
        return true;
    }
    bool i32(int32_t *v) {
        if (left_ < 4) {
            return false;
        }
        *v = static_cast<int32_t>((uint32_t(p_[0]) << 24) | (uint32_t(p_[1]) << 16) | (uint32_t(p_[2]) << 8) | p_[3]);
        return skip(4);
    }
    bool i64(int64_t *v) {
        int32_t hi = 0, lo = 0;
        if (!i32(&hi) || !i32(&lo)) {
            return false;
        }
        *v = static_cast<int64_t>((uint64_t(uint32_t(hi)) << 32) | uint32_t(lo));
        return true;
    }
    bool string() {
        int32_t len = 0; // LCM: length including the terminating NUL
        return i32(&len) && len >= 1 && skip(static_cast<size_t>(len));
    }
    size_t left() const { return left_; }

private:
    const uint8_t *p_;
    size_t left_;
};

std::string count_error(const char *what, int32_t n) {
    return std::string("absurd ") + what + " " + std::to_string(n) + " for the message size";
}

} // namespace

std::optional<std::string> precheck_plan_bytes(const uint8_t *data, size_t size) {
    if (size > kMaxPlanBytes) {
        return "message of " + std::to_string(size) + " bytes exceeds the " + std::to_string(kMaxPlanBytes) +
               "-byte limit";
    }
    Reader r(data, size);
    int64_t hash = 0, skip64 = 0;
    if (!r.i64(&hash) || hash != brace::plan_t::getHash()) {
        return std::string("not a brace.plan_t (fingerprint mismatch)");
    }
    if (!r.i64(&skip64) || !r.i64(&skip64) || !r.string()) {
        return std::string("truncated plan_t header");
    }
    int32_t joints = 0;
    if (!r.i32(&joints) || joints < 0 || joints > BRACE_JOINT_CONFIG_T_MAX_JOINTS) {
        return count_error("num_joints", joints);
    }
    for (int32_t i = 0; i < joints; i++) {
        if (!r.string()) {
            return std::string("truncated joint_names");
        }
    }
    int32_t segments = 0;
    if (!r.i32(&segments) || segments < 0 || segments > kMaxPlanSegments ||
        static_cast<size_t>(segments) * kSegmentBytes > r.left()) {
        return count_error("num_segments", segments);
    }
    r.skip(static_cast<size_t>(segments) * kSegmentBytes);
    int32_t steps = 0;
    // each step: a name (at least 5 bytes) and a first segment (4 bytes)
    if (!r.i32(&steps) || steps < 0 || static_cast<size_t>(steps) * 9u > r.left()) {
        return count_error("num_steps", steps);
    }
    // The step names too: the generated decoder computes len - 1 in signed arithmetic, so a negative
    // length (INT_MIN) would overflow and copy ~2 GB past the message.
    for (int32_t i = 0; i < steps; i++) {
        if (!r.string()) {
            return "step_names[" + std::to_string(i) + "] has a bad length (below 1 or past the end)";
        }
    }
    if (!r.skip(static_cast<size_t>(steps) * 4u)) {
        return std::string("truncated step_first_segment");
    }
    return std::nullopt;
}

std::optional<std::string> validate_plan(const brace::plan_t &plan, const PlanLimits &limits) {
    const int n = plan.num_joints;
    if (n != limits.num_joints) {
        return "plan has " + std::to_string(n) + " joints, the arm has " + std::to_string(limits.num_joints);
    }
    if (!limits.joint_names.empty() && !plan.joint_names.empty()) {
        for (int j = 0; j < n; j++) {
            if (!plan.joint_names[j].empty() && plan.joint_names[j] != limits.joint_names[j]) {
                return "joint " + std::to_string(j) + " is '" + plan.joint_names[j] + "' in the plan, '" +
                       limits.joint_names[j] + "' on the arm";
            }
        }
    }
    if (plan.num_segments < 1 || plan.num_segments > kMaxPlanSegments) {
        return "plan has " + std::to_string(plan.num_segments) + " segments (1.." + std::to_string(kMaxPlanSegments) +
               " accepted)";
    }
    for (int i = 0; i < plan.num_segments; i++) {
        const brace::segment_t &s = plan.segments[i];
        const std::string at = "segment " + std::to_string(i);
        if (s.num_joints != n) {
            return at + " has " + std::to_string(s.num_joints) + " joints, the plan " + std::to_string(n);
        }
        for (int j = 0; j < n; j++) {
            const float lims[3] = {s.max_velocity[j], s.max_acceleration[j], s.max_jerk[j]};
            if (!std::isfinite(s.position[j])) {
                return at + " joint " + std::to_string(j) + ": position is not finite";
            }
            for (float v : lims) {
                if (!std::isfinite(v) || v < 0.0f) {
                    return at + " joint " + std::to_string(j) + ": limits must be finite and >= 0 (0 = the arm's)";
                }
            }
            if (!limits.min_position.empty() &&
                (s.position[j] < limits.min_position[j] || s.position[j] > limits.max_position[j])) {
                return at + " joint " + std::to_string(j) + ": target " + std::to_string(s.position[j]) +
                       " rad outside the joint's limits [" + std::to_string(limits.min_position[j]) + ", " +
                       std::to_string(limits.max_position[j]) + "]";
            }
        }
        if (!std::isfinite(s.min_duration) || s.min_duration < 0.0f || s.min_duration > kMaxMinDuration) {
            return at + ": min_duration must be within 0.." + std::to_string(static_cast<int>(kMaxMinDuration)) + " s";
        }
    }
    if (plan.num_steps < 0 || plan.num_steps != static_cast<int32_t>(plan.step_names.size())) {
        return std::string("num_steps does not match step_names");
    }
    return std::nullopt;
}

} // namespace brace::daemon
