// libFuzzer target: the arm model (data/arm/*.yaml) through brace::arm::load_arm_model, as the
// planner (`brace plan`, `brace run`) reads it. An accepted model has positive link lengths, every
// joint with min < max, positive vmax/amax/jmax and direction +-1, and the five named joints.
#include "brace/arm.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto m = arm::load_arm_model(fuzz::write_temp("arm.yaml", data, size));
    if (!m) {
        fuzz::rejected(m.error);
        return 0;
    }
    FUZZ_CHECK(m->base_height >= 0 && m->upper_arm > 0 && m->forearm > 0 && m->hand > 0);
    for (const auto &j : m->joints) {
        FUZZ_CHECK(j.min < j.max);
        FUZZ_CHECK(j.vmax > 0 && j.amax > 0 && j.jmax > 0);
        FUZZ_CHECK(j.direction == 1 || j.direction == -1);
    }
    FUZZ_CHECK(m->gripper.opening_per_rad > 0 && m->gripper.max_opening > 0 && m->gripper.finger_width > 0);
    const int n = static_cast<int>(m->joints.size());
    for (int i : {m->waist, m->shoulder, m->elbow, m->wrist, m->grip}) FUZZ_CHECK(i >= 0 && i < n);
    fuzz::accepted("arm_model");
    return 0;
}
