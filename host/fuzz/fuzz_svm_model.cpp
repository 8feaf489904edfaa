// libFuzzer target: a saved grasp model through brace::learn::Model::load, as `brace grasp` and
// `brace plan --model` read it: MODEL (libsvm text), MODEL.range and MODEL.json. The input is the
// three files separated by NUL bytes (model NUL range NUL json; a missing json part leaves the file
// out, as the loader allows). An accepted model answers predict() and decision() on a row of its width.
#include <cstring>

#include "brace/learn.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const char *p = reinterpret_cast<const char *>(data);
    const char *end = p + size;
    std::string parts[3];
    int n = 0;
    for (; n < 3; ++n) {
        const char *nul =
            n < 2 ? static_cast<const char *>(std::memchr(p, '\0', static_cast<size_t>(end - p))) : nullptr;
        parts[n].assign(p, nul ? nul : end);
        if (!nul) {
            ++n;
            break;
        }
        p = nul + 1;
    }
    const std::string path = fuzz::write_temp("grasp.model", parts[0]);
    fuzz::write_temp("grasp.model.range", parts[1]);
    if (n == 3) {
        fuzz::write_temp("grasp.model.json", parts[2]);
    } else {
        fuzz::remove_temp("grasp.model.json");
    }
    const auto m = learn::Model::load(path);
    if (!m) {
        fuzz::rejected(m.error);
        return 0;
    }
    FUZZ_CHECK(m->dim() >= 0);
    const std::vector<double> row(static_cast<size_t>(m->dim()), 0.25);
    const int label = m->predict(row);
    FUZZ_CHECK(label == 1 || label == -1);
    (void)m->decision(row);
    fuzz::accepted("svm_model");
    return 0;
}
