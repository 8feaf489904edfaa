// libsvm datasets, svm-scale scaling (checked against the Debian svm-scale and svm-predict tools),
// the model files, folds and cross-validation.
#include <map>
#include <set>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "brace/learn.hpp"

using namespace brace::learn;

namespace {

std::string tmp(const std::string &name) {
    return "/tmp/brace_test_learn_" + std::to_string(::getpid()) + "_" + name;
}

void write(const std::string &path, const std::string &text) {
    std::ofstream(path) << text;
}

std::string slurp(const std::string &path) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

bool have(const char *tool) {
    return std::system((std::string("command -v ") + tool + " >/dev/null 2>&1").c_str()) == 0;
}

// Two noisy Gaussian blobs in 3-D: +1 around (1, 1, 0), -1 around (-1, -1, 0), third feature constant.
Dataset blobs(int n, unsigned seed, double spread) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0, spread);
    Dataset d;
    for (int i = 0; i < n; ++i) {
        const int y = i % 2 ? 1 : -1;
        d.add(y, {y + g(rng), y + g(rng), 5.0});
    }
    return d;
}

} // namespace

TEST(Learn, test_libsvm_parse_reads_sparse_rows_densely) {
    auto d = parse_libsvm("+1 1:0.5 3:2\n-1 2:-1\n\n", "t");
    ASSERT_TRUE(d) << d.error;
    ASSERT_EQ(d->size(), 2u);
    EXPECT_EQ(d->dim(), 3);
    EXPECT_EQ(d->x[0], (std::vector<double>{0.5, 0, 2}));
    EXPECT_EQ(d->x[1], (std::vector<double>{0, -1, 0}));
    EXPECT_EQ(d->y, (std::vector<int>{1, -1}));
}

TEST(Learn, test_libsvm_parse_refuses_bad_labels_and_unordered_indices) {
    auto a = parse_libsvm("2 1:0\n", "t");
    ASSERT_FALSE(a);
    EXPECT_NE(a.error.find("t:1"), std::string::npos);
    EXPECT_FALSE(parse_libsvm("+1 2:0 1:1\n", "t"));
    EXPECT_FALSE(parse_libsvm("+1 1-0\n", "t"));
}

// A range file cut inside a line (a truncated MODEL.range) is refused: read as the features before the
// cut, the rest of a model's features would go unscaled (brace plan planned with it, exit 0).
TEST(Learn, test_range_file_cut_inside_a_line_is_refused) {
    const std::string whole = "x\n-1 1\n1 -1 1\n2 0.25 0.75\n";
    auto ok = Scaling::parse_range(whole, "m.range");
    ASSERT_TRUE(ok) << ok.error;
    EXPECT_EQ(ok->min, (std::vector<double>{-1, 0.25}));
    EXPECT_TRUE(Scaling::parse_range(whole + "\n", "m.range")); // a trailing blank line is fine
    for (const std::string cut : {"x\n-1 1\n1 -1 1\n2 0.25", "x\n-1 1\n1 -1 1\n2", "x\n-1 1\n1 -1 1 7\n"}) {
        auto bad = Scaling::parse_range(cut, "m.range");
        ASSERT_FALSE(bad) << cut;
        EXPECT_EQ(bad.error.rfind("m.range: bad '<index> <min> <max>' line", 0), 0u) << bad.error;
    }
}

// svm-scale's rule: min -> lower, max -> upper, linear between; a constant feature is dropped (0).
TEST(Learn, test_scaling_follows_svm_scale_semantics) {
    Dataset d;
    d.add(1, {0, 7});
    d.add(-1, {5, 7});
    d.add(1, {10, 7});
    const auto s = Scaling::fit(d);
    EXPECT_EQ(s.apply(d.x[0]), (std::vector<double>{-1, 0}));
    EXPECT_EQ(s.apply(d.x[1]), (std::vector<double>{0, 0}));
    EXPECT_EQ(s.apply(d.x[2]), (std::vector<double>{1, 0}));
    EXPECT_DOUBLE_EQ(s.apply(0, 15.0), 2.0); // extrapolates, as svm-scale does
    EXPECT_EQ(s.to_range_text(), "x\n-1 1\n1 0 10\n");
}

TEST(Learn, test_range_file_matches_the_one_svm_scale_writes) {
    if (!have("svm-scale"))
        GTEST_SKIP() << "svm-scale not installed";
    const auto d = blobs(40, 3, 0.7);
    const std::string data = tmp("blobs.svm"), range = tmp("blobs.range"), scaled = tmp("scaled.svm");
    write(data, format_libsvm(d));
    ASSERT_EQ(std::system(("svm-scale -s " + range + " " + data + " > " + scaled).c_str()), 0);
    auto theirs = Scaling::parse_range(slurp(range), range);
    ASSERT_TRUE(theirs) << theirs.error;
    const auto ours = Scaling::fit(*parse_libsvm(format_libsvm(d), "d"));
    ASSERT_GE(theirs->min.size(), 2u);
    for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(theirs->min[static_cast<std::size_t>(i)], ours.min[static_cast<std::size_t>(i)], 1e-12);
        EXPECT_NEAR(theirs->max[static_cast<std::size_t>(i)], ours.max[static_cast<std::size_t>(i)], 1e-12);
    }
    // svm-scale -r with OUR range file scales the data as we do.
    write(range, ours.to_range_text());
    ASSERT_EQ(std::system(("svm-scale -r " + range + " " + data + " > " + scaled).c_str()), 0);
    auto s = parse_libsvm(slurp(scaled), scaled);
    ASSERT_TRUE(s) << s.error;
    const auto mine = ours.apply(*parse_libsvm(format_libsvm(d), "d"));
    for (std::size_t k = 0; k < d.size(); ++k) {
        for (int i = 0; i < 2; ++i)
            EXPECT_NEAR(s->x[k][static_cast<std::size_t>(i)], mine.x[k][static_cast<std::size_t>(i)], 1e-5);
    }
    std::remove(data.c_str());
    std::remove(range.c_str());
    std::remove(scaled.c_str());
}

TEST(Learn, test_saved_model_predicts_like_svm_predict) {
    if (!have("svm-predict") || !have("svm-scale"))
        GTEST_SKIP() << "libsvm tools not installed";
    const auto train = blobs(80, 5, 1.2), test = blobs(60, 9, 1.2);
    Model m = Model::train(train, {4.0, 0.5});
    const std::string model = tmp("m.model"), data = tmp("test.svm"), scaled = tmp("test.scaled"),
                      out = tmp("pred.txt");
    m.save(model);
    write(data, format_libsvm(test));
    ASSERT_EQ(std::system(("svm-scale -r " + model + ".range " + data + " > " + scaled).c_str()), 0);
    ASSERT_EQ(std::system(("svm-predict " + scaled + " " + model + " " + out + " > /dev/null").c_str()), 0);
    std::istringstream preds(slurp(out));
    auto loaded = Model::load(model);
    ASSERT_TRUE(loaded) << loaded.error;
    for (std::size_t k = 0; k < test.size(); ++k) {
        int p = 0;
        preds >> p;
        EXPECT_EQ(m.predict(test.x[k]), p) << k;
        EXPECT_EQ(loaded->predict(test.x[k]), p) << k;
        EXPECT_EQ(loaded->decision(test.x[k]) > 0 ? 1 : -1, p) << k; // the dense decision agrees in sign
    }
    for (const auto &f : {model, model + ".range", model + ".json", data, scaled, out})
        std::remove(f.c_str());
}

TEST(Learn, test_stratified_folds_balance_classes_and_are_deterministic) {
    std::vector<int> y;
    for (int i = 0; i < 103; ++i)
        y.push_back(i % 3 ? 1 : -1);
    const auto f = stratified_folds(y, 10, 7);
    EXPECT_EQ(f, stratified_folds(y, 10, 7));
    for (int cls : {1, -1}) {
        std::vector<int> count(10, 0);
        for (std::size_t i = 0; i < y.size(); ++i) {
            if (y[i] == cls)
                ++count[static_cast<std::size_t>(f[i])];
        }
        EXPECT_LE(*std::max_element(count.begin(), count.end()) - *std::min_element(count.begin(), count.end()), 1);
    }
}

TEST(Learn, test_grouped_folds_keep_every_scene_in_one_fold_and_spread_scenes_evenly) {
    std::vector<std::string> g;
    for (int s = 0; s < 37; ++s) {
        for (int i = 0; i < 20 + s % 3; ++i)
            g.push_back("s" + std::to_string(s));
    }
    const auto f = grouped_folds(g, 10, 3);
    EXPECT_EQ(f, grouped_folds(g, 10, 3));
    std::map<std::string, std::set<int>> folds_of;
    for (std::size_t i = 0; i < g.size(); ++i)
        folds_of[g[i]].insert(f[i]);
    std::vector<int> scenes_per_fold(10, 0);
    for (const auto &[name, fs] : folds_of) {
        EXPECT_EQ(fs.size(), 1u) << name;
        ++scenes_per_fold[static_cast<std::size_t>(*fs.begin())];
    }
    EXPECT_EQ(*std::min_element(scenes_per_fold.begin(), scenes_per_fold.end()), 3);
    EXPECT_EQ(*std::max_element(scenes_per_fold.begin(), scenes_per_fold.end()), 4);
}

TEST(Learn, test_mean_std_is_the_sample_standard_deviation) {
    const auto r = mean_std({1, 2, 3, 4});
    EXPECT_DOUBLE_EQ(r.mean, 2.5);
    EXPECT_NEAR(r.std, std::sqrt(5.0 / 3.0), 1e-12);
}

TEST(Learn, test_cross_validation_separates_well_separated_blobs) {
    const auto cv = cross_validate(blobs(100, 11, 0.3), {1.0, 0.5}, 5, 1);
    EXPECT_EQ(cv.folds.size(), 5u);
    EXPECT_DOUBLE_EQ(cv.accuracy.mean, 1.0);
    EXPECT_DOUBLE_EQ(cv.precision.mean, 1.0);
    EXPECT_DOUBLE_EQ(cv.recall.mean, 1.0);
}

TEST(Learn, test_grid_search_reports_progress_and_picks_the_best_point) {
    int calls = 0;
    GridSpec g{-1, 1, 2, -3, -1, 2}; // 2 x 2 points
    const auto r = grid_search(blobs(60, 2, 1.0), g, 3, 1, [&](int done, int total, const GridPoint &) {
        ++calls;
        EXPECT_EQ(total, 4);
        EXPECT_EQ(done, calls);
    });
    EXPECT_EQ(calls, 4);
    ASSERT_EQ(r.points.size(), 4u);
    for (const auto &p : r.points)
        EXPECT_LE(p.cv.accuracy.mean, r.best.cv.accuracy.mean);
}

TEST(Learn, test_bundled_model_loads_with_its_scaling) {
    auto m = Model::load(std::string(BRACE_ROOT) + "/data/grasps/bundled.model");
    ASSERT_TRUE(m) << m.error;
    // The bundled model is trained on the extended features (data/grasps/bundled_extended.svm).
    EXPECT_EQ(m->dim(), 15);
    EXPECT_EQ(m->feature_set(), "extended");
}
