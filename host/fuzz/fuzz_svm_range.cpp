// libFuzzer target: the svm-scale range file (MODEL.range) through Scaling::parse_range, as
// Model::load reads it. An accepted scaling has lower < upper and one min and max per feature, scales
// a row of its width, and writes back (to_range_text) to the same non-constant features.
#include "brace/learn.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const std::string text(reinterpret_cast<const char *>(data), size);
    const auto s = learn::Scaling::parse_range(text, "model.range");
    if (!s) {
        fuzz::rejected(s.error);
        return 0;
    }
    FUZZ_CHECK(s->lower < s->upper);
    FUZZ_CHECK(s->min.size() == s->max.size());
    FUZZ_CHECK(s->apply(std::vector<double>(s->min.size(), 0.5)).size() == s->min.size());
    const auto again = learn::Scaling::parse_range(s->to_range_text(), "again");
    FUZZ_CHECK(again);
    FUZZ_CHECK(again->lower == s->lower && again->upper == s->upper && again->min.size() <= s->min.size());
    for (size_t i = 0; i < s->min.size(); ++i) {
        if (s->min[i] == s->max[i])
            continue;
        FUZZ_CHECK(i < again->min.size() && again->min[i] == s->min[i] && again->max[i] == s->max[i]);
    }
    fuzz::accepted("svm_range");
    return 0;
}
