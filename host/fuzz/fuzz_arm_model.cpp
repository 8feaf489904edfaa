// libFuzzer target: the arm model (data/arm/*.yaml) through brace::arm::load_arm_model, as the
// planner (`brace plan`, `brace run`) reads it. An accepted model has positive finite link lengths,
// every joint with finite min < max, positive finite vmax/amax/jmax and direction +-1, a usable
// gripper and the five named joints.
#include <cmath>

#include "brace/arm.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto m = arm::load_arm_model(fuzz::write_temp("arm.yaml", data, size));
    if (!m) {
        fuzz::rejected(m.error);
        return 0;
    }
    auto positive = [](double v) { return v > 0 && std::isfinite(v); };
    FUZZ_CHECK(m->base_height >= 0 && std::isfinite(m->base_height));
    FUZZ_CHECK(positive(m->upper_arm) && positive(m->forearm) && positive(m->hand));
    for (const auto &j : m->joints) {
        FUZZ_CHECK(j.min < j.max && std::isfinite(j.min) && std::isfinite(j.max));
        FUZZ_CHECK(positive(j.vmax) && positive(j.amax) && positive(j.jmax));
        FUZZ_CHECK(j.direction == 1 || j.direction == -1);
    }
    FUZZ_CHECK(positive(m->gripper.opening_per_rad) && positive(m->gripper.max_opening) &&
               positive(m->gripper.finger_width));
    const int n = static_cast<int>(m->joints.size());
    for (int i : {m->waist, m->shoulder, m->elbow, m->wrist, m->grip})
        FUZZ_CHECK(i >= 0 && i < n);
    fuzz::accepted("arm_model");
    return 0;
}
