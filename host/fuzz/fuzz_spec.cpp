// libFuzzer target: the assembly spec (spec.json / spec.yaml) through load_spec_file, as
// `brace plan SPEC` reads it. An accepted spec names where its objects come from and has no point
// pairs or at least two.
#include "brace/assembly.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto s = assembly::load_spec_file(fuzz::write_temp("spec.yaml", data, size));
    if (!s) {
        fuzz::rejected(s.error);
        return 0;
    }
    FUZZ_CHECK(!s->scene.empty() || !s->components.empty());
    FUZZ_CHECK(s->pairs.empty() || s->pairs.size() >= 2);
    fuzz::accepted("spec");
    return 0;
}
