// libFuzzer target: the calibration file (calib.yml) through load_calibration, as `brace segment`
// and `brace calib check` read it. An accepted file must write back to the same corners (exact text)
// and its map must answer (a value or a reason) for every corner.
#include "brace/calib.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto c = calib::load_calibration(fuzz::write_temp("calib.yml", data, size));
    if (!c) {
        fuzz::rejected(c.error);
        return 0;
    }
    const auto again = calib::calibration_from_yaml(calib::calibration_to_yaml(*c, calib::Reprojection{}));
    FUZZ_CHECK(again);
    FUZZ_CHECK(again->method() == c->method());
    for (size_t i = 0; i < 4; ++i) {
        FUZZ_CHECK(again->corners()[i].image_px == c->corners()[i].image_px);
        FUZZ_CHECK(again->corners()[i].table_mm == c->corners()[i].table_mm);
        const auto t = c->to_table(c->corners()[i].image_px);
        FUZZ_CHECK(t || !t.error.empty());
        const auto im = c->to_image(c->corners()[i].table_mm);
        FUZZ_CHECK(im || !im.error.empty());
    }
    fuzz::accepted("calib");
    return 0;
}
