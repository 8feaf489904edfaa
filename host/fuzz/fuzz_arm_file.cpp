// libFuzzer target: the arm file (data/arm/*.yaml) through brace::arm::load_arm_file, as braced
// reads it, then to_joint_config (the joint_config_t braced sends the controller). An accepted file
// has 1..MAX_JOINTS joints with distinct ids 0..253, centre 0..1023, direction +-1, min < max and
// positive finite limits (min/max within one turn, rates up to 1e6: they fit joint_config_t's floats),
// and a gripper joint index inside the list.
#include <cmath>

#include "brace/daemon.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto arm = arm::load_arm_file(fuzz::write_temp("arm.yaml", data, size));
    if (!arm) {
        fuzz::rejected(arm.error);
        return 0;
    }
    FUZZ_CHECK(!arm->joints.empty() && arm->joints.size() <= BRACE_JOINT_CONFIG_T_MAX_JOINTS);
    for (const auto &j : arm->joints) {
        FUZZ_CHECK(j.id >= 0 && j.id <= 253 && j.center >= 0 && j.center <= 1023);
        FUZZ_CHECK(j.direction == 1 || j.direction == -1);
        FUZZ_CHECK(j.min < j.max && j.min >= -6.2832 && j.max <= 6.2832);
        FUZZ_CHECK(j.vmax > 0 && j.vmax <= 1e6 && j.amax > 0 && j.amax <= 1e6 && j.jmax > 0 && j.jmax <= 1e6);
    }
    if (arm->gripper)
        FUZZ_CHECK(arm->gripper->joint >= 0 && arm->gripper->joint < static_cast<int>(arm->joints.size()));
    const brace_joint_config_t c = daemon::to_joint_config(*arm);
    FUZZ_CHECK(c.num_joints == static_cast<int>(arm->joints.size()));
    for (int i = 0; i < c.num_joints; ++i) {
        FUZZ_CHECK(std::isfinite(c.min_position[i]) && std::isfinite(c.max_position[i]) &&
                   std::isfinite(c.max_velocity[i]) && std::isfinite(c.max_acceleration[i]) &&
                   std::isfinite(c.max_jerk[i]));
    }
    fuzz::accepted("arm_file");
    return 0;
}
