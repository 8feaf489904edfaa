// libFuzzer target: the components file (brace segment's components.json) through load_components,
// as `brace plan` reads a spec's `components:` (contours resampled at the CLI's default spacing).
#include "brace/assembly.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto objs = assembly::load_components(fuzz::write_temp("components.json", data, size), 0.001, 0.01);
    if (!objs) {
        fuzz::rejected(objs.error);
        return 0;
    }
    for (const auto &o : *objs)
        FUZZ_CHECK(o.contour.points.size() == o.contour.normals.size());
    fuzz::accepted("components");
    return 0;
}
