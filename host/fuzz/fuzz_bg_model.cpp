// libFuzzer target: the background model file (model.yml) through load_bg_model, as `brace segment`
// and `brace bg` read it. An accepted model must meet what the loader promises (bins 1..256, a
// marginal of `bins` counts per channel, threshold in (0, 1), pixels > 0), must write back to the
// same numbers (exact text).
#include <cmath>

#include "brace/bg_model.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto m = vision::load_bg_model(fuzz::write_temp("model.yml", data, size));
    if (!m) {
        fuzz::rejected(m.error);
        return 0;
    }
    FUZZ_CHECK(m->bins >= 1 && m->bins <= 256);
    FUZZ_CHECK(m->threshold > 0 && m->threshold < 1);
    FUZZ_CHECK(m->pixels > 0);
    for (const auto &mg : m->marginals)
        FUZZ_CHECK(mg.size() == static_cast<size_t>(m->bins));
    const auto again = vision::bg_model_from_yaml(vision::bg_model_to_yaml(*m));
    FUZZ_CHECK(again);
    FUZZ_CHECK(again->bins == m->bins && again->pixels == m->pixels && again->threshold == m->threshold);
    FUZZ_CHECK(again->marginals == m->marginals);
    fuzz::accepted("bg_model");
    return 0;
}
