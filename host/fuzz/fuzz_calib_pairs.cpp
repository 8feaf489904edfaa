// libFuzzer target: the point-pairs file (pairs.json, brace viewer's clicks paired with table points)
// through parse_pairs_json, as `brace calib fit` reads it. An accepted file holds at least 4 pairs of
// finite numbers.
#include <cmath>

#include "brace/calib.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto pairs = calib::parse_pairs_json(std::string(reinterpret_cast<const char *>(data), size));
    if (!pairs) {
        fuzz::rejected(pairs.error);
        return 0;
    }
    FUZZ_CHECK(pairs->size() >= 4);
    for (const auto &p : *pairs)
        FUZZ_CHECK(p.image_px.allFinite() && p.table_mm.allFinite());
    fuzz::accepted("calib_pairs");
    return 0;
}
