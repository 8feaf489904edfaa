// Stratified k-fold cross-validation and the C/gamma grid search over it.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "brace/learn.hpp"

namespace brace::learn {

double Confusion::accuracy() const {
    const int n = tp + fp + tn + fn;
    return n ? static_cast<double>(tp + tn) / n : 0.0;
}
double Confusion::precision() const {
    return tp + fp ? static_cast<double>(tp) / (tp + fp) : 0.0;
}
double Confusion::recall() const {
    return tp + fn ? static_cast<double>(tp) / (tp + fn) : 0.0;
}

MeanStd mean_std(const std::vector<double> &v) {
    MeanStd r;
    if (v.empty())
        return r;
    r.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    if (v.size() > 1) {
        double s = 0;
        for (double x : v)
            s += (x - r.mean) * (x - r.mean);
        r.std = std::sqrt(s / static_cast<double>(v.size() - 1));
    }
    return r;
}

std::vector<int> stratified_folds(const std::vector<int> &y, int k, std::uint64_t seed) {
    std::vector<int> fold(y.size(), 0);
    std::mt19937_64 rng(seed);
    int next = 0;
    for (int cls : {1, -1}) {
        std::vector<std::size_t> idx;
        for (std::size_t i = 0; i < y.size(); ++i) {
            if (y[i] == cls)
                idx.push_back(i);
        }
        for (std::size_t i = idx.size(); i > 1; --i) { // Fisher-Yates with mt19937_64 (portable)
            const std::size_t j = static_cast<std::size_t>(rng() % i);
            std::swap(idx[i - 1], idx[j]);
        }
        for (std::size_t i : idx) {
            fold[i] = next;
            next = (next + 1) % k;
        }
    }
    return fold;
}

std::vector<int> grouped_folds(const std::vector<std::string> &groups, int k, std::uint64_t seed) {
    std::vector<std::string> names;
    for (const auto &g : groups) {
        if (std::find(names.begin(), names.end(), g) == names.end())
            names.push_back(g);
    }
    std::mt19937_64 rng(seed);
    for (std::size_t i = names.size(); i > 1; --i) { // Fisher-Yates, as stratified_folds
        const std::size_t j = static_cast<std::size_t>(rng() % i);
        std::swap(names[i - 1], names[j]);
    }
    std::map<std::string, int> fold_of;
    for (std::size_t i = 0; i < names.size(); ++i)
        fold_of[names[i]] = static_cast<int>(i % static_cast<std::size_t>(k));
    std::vector<int> fold;
    fold.reserve(groups.size());
    for (const auto &g : groups)
        fold.push_back(fold_of[g]);
    return fold;
}

CvResult cross_validate(const Dataset &d, const SvmParams &p, int folds, std::uint64_t seed) {
    return cross_validate(d, p, stratified_folds(d.y, folds, seed), folds);
}

CvResult cross_validate(const Dataset &d, const SvmParams &p, const std::vector<int> &fold, int folds) {
    CvResult r;
    std::vector<double> acc, prec, rec;
    for (int f = 0; f < folds; ++f) {
        Dataset train, test;
        for (std::size_t i = 0; i < d.size(); ++i)
            (fold[i] == f ? test : train).add(d.y[i], d.x[i]);
        Confusion c;
        if (!test.size() || !train.size())
            continue;
        const Model m = Model::train(train, p);
        for (std::size_t i = 0; i < test.size(); ++i) {
            const int pred = m.predict(test.x[i]);
            if (test.y[i] > 0)
                (pred > 0 ? c.tp : c.fn)++;
            else
                (pred > 0 ? c.fp : c.tn)++;
        }
        r.folds.push_back(c);
        acc.push_back(c.accuracy());
        prec.push_back(c.precision());
        rec.push_back(c.recall());
    }
    r.accuracy = mean_std(acc);
    r.precision = mean_std(prec);
    r.recall = mean_std(rec);
    return r;
}

GridResult grid_search(const Dataset &d, const GridSpec &g, int folds, std::uint64_t seed,
                       const std::function<void(int, int, const GridPoint &)> &progress) {
    return grid_search(d, g, stratified_folds(d.y, folds, seed), folds, progress);
}

GridResult grid_search(const Dataset &d, const GridSpec &g, const std::vector<int> &fold, int folds,
                       const std::function<void(int, int, const GridPoint &)> &progress) {
    GridResult r;
    std::vector<std::pair<double, double>> grid;
    for (double c = g.c_begin; c <= g.c_end + 1e-9; c += g.c_step) {
        for (double gm = g.g_begin; gm <= g.g_end + 1e-9; gm += g.g_step)
            grid.emplace_back(c, gm);
    }
    bool have = false;
    for (std::size_t i = 0; i < grid.size(); ++i) {
        GridPoint pt;
        pt.log2c = grid[i].first;
        pt.log2g = grid[i].second;
        pt.cv = cross_validate(d, SvmParams{std::exp2(pt.log2c), std::exp2(pt.log2g)}, fold, folds);
        if (!have || pt.cv.accuracy.mean > r.best.cv.accuracy.mean + 1e-12) {
            r.best = pt;
            have = true;
        }
        r.points.push_back(pt);
        if (progress)
            progress(static_cast<int>(i + 1), static_cast<int>(grid.size()), r.best);
    }
    return r;
}

} // namespace brace::learn
