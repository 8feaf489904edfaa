// Grasp learning: libsvm text datasets, svm-scale compatible feature scaling, an RBF SVM (libsvm)
// with its scaling saved beside it, stratified k-fold cross-validation and a C/gamma grid search.
//
// Files of a model MODEL (all written atomically):
//   MODEL        the libsvm model (svm-predict reads it, on data scaled by MODEL.range)
//   MODEL.range  the scaling in svm-scale's format (`svm-scale -r MODEL.range DATA` applies it)
//   MODEL.json   {version, features ("base" | "extended"), dim, C, gamma, cv: {...}}
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "brace/expected.hpp"

struct svm_model;

namespace brace::learn {

inline constexpr int kModelMetaVersion = 1;

// Dense labelled samples; x[k][i] is libsvm feature index i+1 (absent features are 0).
struct Dataset {
    std::vector<int> y; // +1 good, -1 bad
    std::vector<std::vector<double>> x;
    int dim() const; // the largest row width
    std::size_t size() const { return y.size(); }
    void add(int label, std::vector<double> features);
};

// Parses libsvm text (`<label> <index>:<value> ...`, indices increasing from 1). Labels must be +1/-1.
Expected<Dataset> parse_libsvm(const std::string &text, const std::string &what);
Expected<Dataset> read_libsvm(const std::string &path);
// One line per sample, values with %.6f (as the scene generator writes them); zeros are kept.
std::string format_libsvm(const Dataset &d);

// svm-scale's linear feature scaling to [lower, upper]: v == min -> lower, v == max -> upper, else
// lower + (upper - lower)(v - min)/(max - min); a feature with min == max is dropped (scaled to 0,
// which libsvm's sparse format reads as absent). Values outside [min, max] extrapolate.
struct Scaling {
    double lower = -1, upper = 1;
    std::vector<double> min, max; // per feature index 1..dim

    static Scaling fit(const Dataset &d, double lower = -1, double upper = 1);
    std::vector<double> apply(const std::vector<double> &x) const;
    double apply(int index0, double v) const;
    Dataset apply(const Dataset &d) const;
    // svm-scale -s format: "x\n<lower> <upper>\n<index> <min> <max>\n..." (constant features left out).
    std::string to_range_text() const;
    static Expected<Scaling> parse_range(const std::string &text, const std::string &what);
};

struct SvmParams {
    double C = 1.0;
    double gamma = 0.1;
};

// A dense RBF decision function f(x) = sum_i coef_i exp(-gamma |x - sv_i|^2) - rho on scaled
// features, oriented so f > 0 means label +1. The grasp search scores with its support vectors.
struct RbfDecision {
    double gamma = 0, rho = 0;
    std::vector<std::vector<double>> sv; // scaled support vectors, dense, `dim` wide
    std::vector<double> coef;            // signed so that f > 0 <=> +1
    int dim = 0;
    double operator()(const double *scaled_x) const;
};

class Model {
public:
    Model();
    ~Model();
    Model(Model &&) noexcept;
    Model &operator=(Model &&) noexcept;
    Model(const Model &) = delete;
    Model &operator=(const Model &) = delete;

    // Fits the scaling on `train` (unless `scaling` is given) and an RBF C-SVC with libsvm.
    static Model train(const Dataset &train, const SvmParams &p, const Scaling *scaling = nullptr);
    // Reads MODEL, MODEL.range and (optionally) MODEL.json.
    static Expected<Model> load(const std::string &path);
    // Writes MODEL, MODEL.range, MODEL.json atomically; throws std::runtime_error on failure.
    void save(const std::string &path, const std::string &meta_json_extra = "{}") const;

    int predict(const std::vector<double> &raw) const;     // +1 / -1
    double decision(const std::vector<double> &raw) const; // > 0 means +1 (libsvm's value, oriented)
    const Scaling &scaling() const { return scaling_; }
    const RbfDecision &rbf() const { return rbf_; }
    const SvmParams &params() const { return params_; }
    const std::string &feature_set() const { return feature_set_; }
    void set_feature_set(std::string s) { feature_set_ = std::move(s); }
    int dim() const { return static_cast<int>(scaling_.min.size()); }

private:
    void build_rbf();
    struct Owned;
    std::unique_ptr<Owned> owned_;
    svm_model *model_ = nullptr;
    Scaling scaling_;
    SvmParams params_;
    RbfDecision rbf_;
    std::string feature_set_ = "base";
};

// Binary classification counts with +1 as the positive class.
struct Confusion {
    int tp = 0, fp = 0, tn = 0, fn = 0;
    double accuracy() const;
    double precision() const; // tp / (tp + fp); 0 when nothing was predicted positive
    double recall() const;    // tp / (tp + fn)
};

struct MeanStd {
    double mean = 0, std = 0; // std: sample standard deviation over folds (n - 1)
};
MeanStd mean_std(const std::vector<double> &v);

struct CvResult {
    std::vector<Confusion> folds;
    MeanStd accuracy, precision, recall;
};

// Stratified k-fold split (each class shuffled by mt19937_64(seed), dealt round-robin to folds):
// fold index per sample. Deterministic for a given seed.
std::vector<int> stratified_folds(const std::vector<int> &y, int k, std::uint64_t seed);

// Folds by group (e.g. the scene a grasp comes from): the distinct groups are shuffled by
// mt19937_64(seed) and dealt round-robin to k folds, so no group is in two folds. Deterministic.
std::vector<int> grouped_folds(const std::vector<std::string> &groups, int k, std::uint64_t seed);

// k-fold cross-validation: per fold the scaling is fitted on the training part only.
CvResult cross_validate(const Dataset &d, const SvmParams &p, int folds, std::uint64_t seed = 1);
// The same over a given fold index per sample (0..folds-1), e.g. grouped_folds.
CvResult cross_validate(const Dataset &d, const SvmParams &p, const std::vector<int> &fold, int folds);

struct GridPoint {
    double log2c = 0, log2g = 0;
    CvResult cv;
};
struct GridResult {
    std::vector<GridPoint> points;
    GridPoint best; // highest mean accuracy; ties: first in grid order (smaller C, then smaller gamma)
};
struct GridSpec {
    double c_begin = -5, c_end = 15, c_step = 2; // grid.py's defaults (log2)
    double g_begin = -15, g_end = 3, g_step = 2;
};
// progress(done, total, best_so_far) is called after every grid point (for a progress bar).
GridResult grid_search(const Dataset &d, const GridSpec &g, int folds, std::uint64_t seed,
                       const std::function<void(int, int, const GridPoint &)> &progress = {});
// The same over a given fold index per sample.
GridResult grid_search(const Dataset &d, const GridSpec &g, const std::vector<int> &fold, int folds,
                       const std::function<void(int, int, const GridPoint &)> &progress = {});

} // namespace brace::learn
