// brace grasp train|cv|features: the grasp SVM. `train DATA -o MODEL` grid-searches C and gamma by
// cross-validation and saves the model with its scaling; `cv DATA --folds K` reports accuracy,
// precision and recall as mean +- std over the folds (at given or grid-searched C, gamma);
// `features CONTOURS.json` prints the host's features of given contacts (the dataset generator's
// test compares them with its own).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "brace/grasp.hpp"
#include "brace/learn.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

const char *kHelp =
    "usage: brace grasp train DATA -o MODEL [--folds K] [--seed N] [--features base|extended]\n"
    "       brace grasp cv DATA [--folds K] [--seed N] [-c C -g GAMMA] [--features base|extended]\n"
    "       brace grasp features CONTOURS.json\n"
    "       both take [--groups RECORDS.json]: folds by scene (records[].scene of the dataset's companion\n"
    "       JSON, one record per DATA line), so no scene's grasps are in train and test at once\n\n"
    "DATA is a libsvm text file (+1/-1 labels, the 9 grasp features, or 15 with --features extended).\n"
    "train: grid search over log2 C in -5..15 and log2 gamma in -15..3 (step 2, as libsvm's grid.py) by\n"
    "       stratified K-fold cross-validation (default 10), then trains on all of DATA and writes MODEL\n"
    "       (libsvm), MODEL.range (svm-scale -r format) and MODEL.json (version, features, C, gamma, cv).\n"
    "cv:    K-fold cross-validation; prints accuracy, precision, recall as mean +- std over folds.\n"
    "       Without -c/-g the best C, gamma of the grid search are used (and printed).\n"
    "A progress bar of the grid search goes to stderr.\n"
    "features: CONTOURS.json is {a: {points_mm, normals, centroid_mm}, b: {...}, triples: [[i, j, k], ...],\n"
    "       finger_width_mm, max_opening_mm}: fingers at a's points i, j, the third contact at b's point k\n"
    "       (0-based); smoothed normals and spread are computed here. Prints {features: \"extended\",\n"
    "       rows: [[f1..f15], ...]} on stdout.\n";

struct Args {
    std::string sub, data, out;
    int folds = 10;
    std::uint64_t seed = 1;
    std::optional<double> c, g;
    std::string features = "base";
    std::string groups;
};

// The scene of every sample, from the companion JSON's records (one per DATA line).
std::vector<std::string> read_groups(const std::string &path, std::size_t n) {
    std::ifstream f(path);
    if (!f)
        throw std::runtime_error("cannot read " + path + " (--groups); pass the dataset's companion .json");
    nlohmann::json d;
    try {
        d = nlohmann::json::parse(f);
    } catch (const std::exception &e) {
        throw std::runtime_error(path + " is not JSON (" + std::string(e.what()) +
                                 "); pass the dataset's companion .json");
    }
    std::vector<std::string> g;
    for (const auto &r : d.value("records", nlohmann::json::array()))
        g.push_back(r.value("scene", ""));
    if (g.size() != n) {
        throw std::runtime_error(path + " has " + std::to_string(g.size()) + " records for " + std::to_string(n) +
                                 " samples; pass the companion .json of this dataset");
    }
    return g;
}

Args parse(const std::vector<std::string> &a) {
    const Options o(std::vector<std::string>(a.begin() + 1, a.end()),
                    {"--output", "--folds", "--seed", "-c", "-g", "--features", "--groups"}, {}, {{"-o", "--output"}});
    Args r;
    r.out = o.get("--output").value_or("");
    const long folds = o.integer("--folds").value_or(10);
    if (folds < 2)
        throw UsageError("--folds must be at least 2");
    if (folds > 1000000)
        throw UsageError("--folds must be at most 1000000 (and the number of samples)");
    r.folds = static_cast<int>(folds);
    const long seed = o.integer("--seed").value_or(1);
    if (seed < 0)
        throw UsageError("--seed must be a non-negative integer");
    r.seed = static_cast<std::uint64_t>(seed);
    r.c = o.number("-c");
    r.g = o.number("-g");
    r.features = o.get("--features").value_or("base");
    r.groups = o.get("--groups").value_or("");
    const std::vector<std::string> &pos = o.positional();
    if (pos.empty())
        throw UsageError("missing subcommand (train, cv or features)");
    r.sub = pos[0];
    if (r.sub != "train" && r.sub != "cv" && r.sub != "features") {
        throw UsageError("unknown subcommand '" + r.sub + "' (train, cv or features)");
    }
    if (pos.size() != 2)
        throw UsageError(r.sub == "features" ? "expected one CONTOURS.json file" : "expected one DATA file");
    r.data = pos[1];
    if (r.sub == "train" && r.out.empty())
        throw UsageError("train needs -o MODEL");
    if (r.c.has_value() != r.g.has_value())
        throw UsageError("give both -c and -g, or neither");
    if (!grasp::parse_feature_set(r.features))
        throw UsageError("--features is base or extended");
    return r;
}

// A contour of CONTOURS.json (table mm -> m), with the host's smoothed normals and spread.
grasp::Contour contour_of(const nlohmann::json &j, double finger_width) {
    grasp::Contour c;
    for (const auto &p : j.at("points_mm"))
        c.points.emplace_back(p.at(0).get<double>() / 1000, p.at(1).get<double>() / 1000);
    for (const auto &n : j.at("normals"))
        c.normals.emplace_back(n.at(0).get<double>(), n.at(1).get<double>());
    const auto &m = j.at("centroid_mm");
    c.centroid = {m.at(0).get<double>() / 1000, m.at(1).get<double>() / 1000};
    if (c.points.size() < 3 || c.points.size() != c.normals.size()) {
        throw std::runtime_error("a contour needs >= 3 points and one normal per point");
    }
    grasp::add_smoothed(c, finger_width);
    return c;
}

int print_features(const std::string &path) {
    std::ifstream f(path);
    if (!f)
        throw std::runtime_error("cannot read " + path + "; check the path");
    nlohmann::json in, rows = nlohmann::json::array();
    try {
        in = nlohmann::json::parse(f);
        const double fw = in.at("finger_width_mm").get<double>() / 1000,
                     mo = in.at("max_opening_mm").get<double>() / 1000;
        const grasp::Contour a = contour_of(in.at("a"), fw), b = contour_of(in.at("b"), fw);
        const double rho = grasp::torque_scale(a);
        for (const auto &t : in.at("triples")) {
            const int i = t.at(0).get<int>(), j = t.at(1).get<int>(), k = t.at(2).get<int>();
            const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
            if (i < 0 || j < 0 || k < 0 || i >= na || j >= na || k >= nb)
                throw std::runtime_error("a triple's index is out of range");
            std::vector<double> row(static_cast<std::size_t>(grasp::kExtendedFeatures));
            grasp::grasp_features(a, i, j, b, k, grasp::FeatureSet::Extended, mo, row.data(), rho);
            rows.push_back(row);
        }
    } catch (const nlohmann::json::exception &e) {
        throw std::runtime_error(path + " is not a CONTOURS.json (" + std::string(e.what()) +
                                 "); see brace grasp --help");
    }
    std::printf("%s\n", nlohmann::json({{"features", "extended"}, {"rows", rows}}).dump().c_str());
    return 0;
}

void progress_bar(int done, int total, const learn::GridPoint &best) {
    const int width = 30, fill = total ? done * width / total : width;
    std::fprintf(stderr, "\rgrid search [%s%s] %3d/%d  best %.2f%% (log2 C %g, log2 gamma %g)",
                 std::string(static_cast<std::size_t>(fill), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - fill), ' ').c_str(), done, total,
                 100 * best.cv.accuracy.mean, best.log2c, best.log2g);
    if (done == total)
        std::fprintf(stderr, "\n");
    std::fflush(stderr);
}

void print_cv(const learn::CvResult &cv, int folds) {
    std::printf("%d-fold cross-validation:\n", folds);
    std::printf("  accuracy  %6.2f%% +- %.2f\n", 100 * cv.accuracy.mean, 100 * cv.accuracy.std);
    std::printf("  precision %6.2f%% +- %.2f\n", 100 * cv.precision.mean, 100 * cv.precision.std);
    std::printf("  recall    %6.2f%% +- %.2f\n", 100 * cv.recall.mean, 100 * cv.recall.std);
}

nlohmann::json cv_json(const learn::CvResult &cv, int folds, bool grouped) {
    return {{"folds", folds},
            {"grouped_by", grouped ? "scene" : "none (stratified)"},
            {"accuracy", {cv.accuracy.mean, cv.accuracy.std}},
            {"precision", {cv.precision.mean, cv.precision.std}},
            {"recall", {cv.recall.mean, cv.recall.std}}};
}

int run(const std::vector<std::string> &argv) {
    for (const auto &s : argv) {
        if (s == "--help" || s == "-h") {
            std::printf("%s", kHelp);
            return 0;
        }
    }
    const Args a = parse(argv);
    if (a.sub == "features")
        return print_features(a.data);
    auto data = learn::read_libsvm(a.data);
    if (!data)
        throw std::runtime_error(data.error + "; check the path and the libsvm format");
    const auto fs = *grasp::parse_feature_set(a.features);
    if (data->dim() != grasp::feature_dim(fs)) {
        throw std::runtime_error("dataset " + a.data + " has " + std::to_string(data->dim()) +
                                 " features (--features " + a.features + " expects " +
                                 std::to_string(grasp::feature_dim(fs)) + "); pass the matching --features");
    }
    // More folds than samples only adds empty folds, each still copying the whole set per grid point,
    // so a huge --folds would take hours to get through the grid.
    if (static_cast<std::size_t>(a.folds) > data->size()) {
        throw std::runtime_error("--folds " + std::to_string(a.folds) + " is more than the " +
                                 std::to_string(data->size()) + " samples of " + a.data +
                                 " (every fold needs one); give --folds 2.." + std::to_string(data->size()));
    }
    std::printf("%s: %zu samples, %d features\n", a.data.c_str(), data->size(), data->dim());
    const auto fold = a.groups.empty() ? learn::stratified_folds(data->y, a.folds, a.seed)
                                       : learn::grouped_folds(read_groups(a.groups, data->size()), a.folds, a.seed);
    if (!a.groups.empty())
        std::printf("folds grouped by scene (%s)\n", a.groups.c_str());
    learn::SvmParams p;
    learn::CvResult cv;
    if (a.c) {
        p = {*a.c, *a.g};
        cv = learn::cross_validate(*data, p, fold, a.folds);
    } else {
        const auto grid = learn::grid_search(*data, learn::GridSpec{}, fold, a.folds, progress_bar);
        p = {std::exp2(grid.best.log2c), std::exp2(grid.best.log2g)};
        cv = grid.best.cv;
        std::printf("grid search: best C = 2^%g = %g, gamma = 2^%g = %g\n", grid.best.log2c, p.C, grid.best.log2g,
                    p.gamma);
    }
    print_cv(cv, a.folds);
    if (a.sub == "train") {
        learn::Model m = learn::Model::train(*data, p);
        m.set_feature_set(a.features);
        nlohmann::json extra = {{"cv", cv_json(cv, a.folds, !a.groups.empty())},
                                {"trained_on", a.data},
                                {"samples", data->size()},
                                {"support_vectors", m.rbf().sv.size()}};
        m.save(a.out, extra.dump());
        std::printf("wrote %s (+ .range, .json): %zu support vectors\n", a.out.c_str(), m.rbf().sv.size());
    }
    return 0;
}

} // namespace

BRACE_COMMAND("grasp", "grasp SVM: train (grid search) and cv (k-fold accuracy/precision/recall)", run);

} // namespace brace::cli
