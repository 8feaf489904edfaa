// libFuzzer target: the arm file (data/arm/*.yaml) through brace::daemon::load_arm_file, as braced
// reads it, then to_joint_config (the joint_config_t braced sends the controller). An accepted file
// has 1..MAX_JOINTS joints with distinct ids 0..253, centre 0..1023, direction +-1, min < max and
// positive finite limits, and a gripper joint index inside the list.
#include <cmath>

#include "brace/daemon.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    std::string error;
    const auto arm = daemon::load_arm_file(fuzz::write_temp("arm.yaml", data, size), &error);
    if (!arm) {
        fuzz::rejected(error);
        return 0;
    }
    FUZZ_CHECK(!arm->joints.empty() && arm->joints.size() <= BRACE_JOINT_CONFIG_T_MAX_JOINTS);
    for (const auto &j : arm->joints) {
        FUZZ_CHECK(j.id >= 0 && j.id <= 253 && j.center >= 0 && j.center <= 1023);
        FUZZ_CHECK(j.direction == 1 || j.direction == -1);
        FUZZ_CHECK(j.min_position < j.max_position);
        FUZZ_CHECK(std::isfinite(j.max_velocity) && j.max_velocity > 0);
        FUZZ_CHECK(std::isfinite(j.max_acceleration) && j.max_acceleration > 0);
        FUZZ_CHECK(std::isfinite(j.max_jerk) && j.max_jerk > 0);
    }
    if (arm->gripper) FUZZ_CHECK(arm->gripper->joint >= 0 && arm->gripper->joint < static_cast<int>(arm->joints.size()));
    const brace_joint_config_t c = daemon::to_joint_config(*arm);
    FUZZ_CHECK(c.num_joints == static_cast<int>(arm->joints.size()));
    fuzz::accepted("arm_file");
    return 0;
}
