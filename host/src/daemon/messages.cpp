// LCM messages braced publishes: BRACE_PLAN_STATUS and BRACE_ARM_STATE.
#include "brace/daemon.hpp"

namespace brace::daemon {

brace::plan_status_t make_plan_status(int64_t plan_id, int8_t state, int segments_done, int num_segments,
                                      float progress, const std::string &reason, int64_t utime) {
    brace::plan_status_t s;
    s.utime = utime;
    s.plan_id = plan_id;
    s.state = state;
    s.segments_done = segments_done;
    s.segments_acked = 0;
    s.num_segments = num_segments;
    s.progress = progress;
    s.reason = reason;
    return s;
}

std::vector<std::string> joint_names_for(const std::optional<ArmFile> &arm, int n) {
    std::vector<std::string> names;
    for (int j = 0; j < n; j++) {
        names.push_back(arm && j < static_cast<int>(arm->joints.size()) ? arm->joints[j].name
                                                                        : "j" + std::to_string(j));
    }
    return names;
}

brace::arm_state_t make_arm_state(const brace_controller_status_t *st, const std::vector<std::string> &names,
                                  const std::optional<arm::GripperMapping> &gripper, bool link_up, int64_t utime) {
    brace::arm_state_t a;
    a.utime = utime;
    a.num_joints = static_cast<int32_t>(names.size());
    a.joint_names = names;
    a.position.assign(names.size(), 0.0);
    a.velocity.assign(names.size(), 0.0);
    a.load.assign(names.size(), 0.0);
    a.goal.assign(names.size(), 0.0);
    a.gripper_opening = 0.0;
    a.controller_state = st ? st->state : BRACE_CONTROLLER_STATUS_T_STATE_BOOT;
    a.faults = st ? st->faults : 0;
    a.torque_on = st && st->torque_on ? 1 : 0;
    a.link_up = link_up;
    if (st == nullptr) {
        return a;
    }
    for (size_t j = 0; j < names.size() && j < 8 && static_cast<int>(j) < st->num_joints; j++) {
        a.position[j] = st->position[j];
        a.velocity[j] = st->velocity[j];
        a.load[j] = st->load[j];
        a.goal[j] = st->goal[j];
    }
    if (gripper && gripper->joint >= 0 && gripper->joint < st->num_joints) {
        a.gripper_opening = gripper->opening(st->position[gripper->joint]);
    }
    return a;
}

} // namespace brace::daemon
