// libFuzzer target: a libsvm dataset (data/grasps/*.svm) through brace::learn::read_libsvm, as
// `brace grasp train/cv` reads it. An accepted dataset is non-empty, labels +1/-1, rows of one width.
#include "brace/learn.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const auto d = learn::read_libsvm(fuzz::write_temp("data.svm", data, size));
    if (!d) {
        fuzz::rejected(d.error);
        return 0;
    }
    FUZZ_CHECK(d->size() > 0 && d->x.size() == d->y.size());
    for (size_t i = 0; i < d->size(); ++i) {
        FUZZ_CHECK(d->y[i] == 1 || d->y[i] == -1);
        FUZZ_CHECK(static_cast<int>(d->x[i].size()) == d->dim());
    }
    fuzz::accepted("libsvm_dataset");
    return 0;
}
