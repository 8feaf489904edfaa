// The RBF SVM: training and prediction through libsvm, saving/loading with the scaling beside it,
// and the dense decision function the grasp search evaluates.
#include <libsvm/svm.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>
#include <unistd.h>

#include "brace/atomic_file.hpp"
#include "brace/learn.hpp"

namespace brace::learn {

namespace {

void quiet(const char *) {}

std::string read_text(const std::string &path, bool *ok) {
    std::ifstream f(path);
    *ok = static_cast<bool>(f);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

// Sparse libsvm nodes of a scaled dense row (zeros left out, -1 terminator).
void append_nodes(const std::vector<double> &row, std::vector<svm_node> &out) {
    for (std::size_t i = 0; i < row.size(); ++i) {
        if (row[i] != 0.0)
            out.push_back(svm_node{static_cast<int>(i + 1), row[i]});
    }
    out.push_back(svm_node{-1, 0.0});
}

constexpr long kMaxSupportVectors = 10000000;
constexpr long kMaxFeatureIndex = 100000; // as parse_libsvm and parse_range accept

bool whole_double(const std::string &tok, double *v) {
    char *end = nullptr;
    errno = 0;
    *v = std::strtod(tok.c_str(), &end);
    return !tok.empty() && *end == '\0' && errno == 0 && std::isfinite(*v);
}

bool whole_long(const std::string &tok, long lo, long hi, long *v) {
    char *end = nullptr;
    errno = 0;
    *v = std::strtol(tok.c_str(), &end, 10);
    return !tok.empty() && *end == '\0' && errno == 0 && *v >= lo && *v <= hi;
}

// What the header lines of a model text have said so far.
struct ModelHeader {
    std::set<std::string> seen;
    long total_sv = -1, nr_class = 0, nr_sv_sum = -1;
};

// Why a per-class header line (rho, label, nr_sv, probA, probB) is not what Model::save writes, or "".
std::string per_class_problem(const std::string &key, const std::vector<std::string> &vals, ModelHeader &h) {
    if (h.nr_class != 2)
        return key + " before nr_class 2";
    const bool counts = key == "label" || key == "nr_sv";
    const std::size_t want = counts ? 2 : 1;
    if (vals.size() != want)
        return key + " does not hold " + std::to_string(want) + " value(s)";
    long sum = 0;
    for (const auto &v : vals) {
        double d;
        long n;
        if (counts) {
            if (!whole_long(v, key == "nr_sv" ? 0 : -1000000, key == "nr_sv" ? kMaxSupportVectors : 1000000, &n))
                return key + " holds '" + v + "', not an integer in range";
            sum += n;
        } else if (!whole_double(v, &d)) {
            return key + " is not a finite number";
        }
    }
    if (key == "nr_sv")
        h.nr_sv_sum = sum;
    return "";
}

// Why one header line (its key and values) is not what Model::save writes, or "".
std::string header_line_problem(const std::string &line, const std::string &key, const std::vector<std::string> &vals,
                                ModelHeader &h) {
    if (!h.seen.insert(key).second)
        return "header key '" + key + "' appears twice";
    double d;
    if (key == "svm_type" || key == "kernel_type") {
        const char *want = key == "svm_type" ? "c_svc" : "rbf";
        if (vals.size() != 1 || vals[0] != want)
            return key + " is not " + want;
    } else if (key == "gamma" || key == "coef0" || key == "degree") {
        if (vals.size() != 1 || !whole_double(vals[0], &d))
            return key + " is not one finite number";
    } else if (key == "nr_class") {
        if (vals.size() != 1 || !whole_long(vals[0], 2, 2, &h.nr_class))
            return "nr_class is not 2";
    } else if (key == "total_sv") {
        if (vals.size() != 1 || !whole_long(vals[0], 1, kMaxSupportVectors, &h.total_sv))
            return "total_sv is not a count of 1.." + std::to_string(kMaxSupportVectors);
    } else if (key == "rho" || key == "label" || key == "nr_sv" || key == "probA" || key == "probB") {
        return per_class_problem(key, vals, h);
    } else {
        return "unknown header line '" + line.substr(0, 40) + "'";
    }
    return "";
}

// Reads the header up to its "SV" line; why it is not what Model::save writes, or "".
std::string header_problem(std::istream &in, ModelHeader &h) {
    std::string line;
    bool sv = false;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string key, tok;
        std::vector<std::string> vals;
        ls >> key;
        while (ls >> tok)
            vals.push_back(tok);
        if (key == "SV" && vals.empty()) {
            sv = true;
            break;
        }
        if (const std::string why = header_line_problem(line, key, vals, h); !why.empty())
            return why;
    }
    if (!sv)
        return "no 'SV' line (truncated?)";
    for (const char *k : {"svm_type", "kernel_type", "gamma", "nr_class", "total_sv", "rho", "label", "nr_sv"}) {
        if (!h.seen.count(k))
            return std::string("no ") + k + " line";
    }
    if (h.nr_sv_sum != h.total_sv)
        return "nr_sv does not add up to total_sv";
    return "";
}

// Why support vector line `at` (its tokens after the coefficient in ls) is not one coefficient and
// index:value pairs with increasing indices, or "".
std::string sv_line_problem(const std::string &coef, std::istringstream &ls, const std::string &at) {
    double d;
    if (!whole_double(coef, &d))
        return at + ": coefficient '" + coef.substr(0, 40) + "' is not a finite number";
    long last = 0;
    std::string tok;
    while (ls >> tok) {
        const auto colon = tok.find(':');
        long idx;
        if (colon == std::string::npos || !whole_long(tok.substr(0, colon), last + 1, kMaxFeatureIndex, &idx) ||
            !whole_double(tok.substr(colon + 1), &d)) {
            return at + ": '" + tok.substr(0, 40) + "' is not index:value with increasing indices";
        }
        last = idx;
    }
    return "";
}

// Reads the support vector lines after "SV"; why they are not total_sv well-formed ones, or "".
std::string support_vectors_problem(std::istream &in, long total_sv) {
    std::string line;
    long rows = 0;
    while (std::getline(in, line)) {
        std::istringstream ls(line);
        std::string coef;
        if (!(ls >> coef))
            continue; // blank
        const std::string at = "support vector " + std::to_string(rows + 1);
        if (++rows > total_sv)
            return "more support vectors than total_sv";
        if (const std::string why = sv_line_problem(coef, ls, at); !why.empty())
            return why;
    }
    if (rows != total_sv)
        return "fewer support vectors than total_sv (truncated?)";
    return "";
}

// Why libsvm's reader must not be given this model text, or "". svm_load_model (libsvm 3.24) trusts
// its input: a repeated `nr_class` after `label` sizes arrays for one class count and reads another
// (a NULL dereference in strtod), a repeated `label` or `rho` leaks the first array, and fewer SV
// lines than total_sv read past the end. So the text must be exactly what Model::save writes for a
// two-class RBF C-SVC: each header key once, nr_class (2) before the per-class keys, total_sv = the
// sum of nr_sv, then "SV" and total_sv lines of one coefficient and index:value pairs with
// increasing indices.
std::string model_text_problem(const std::string &text) {
    std::istringstream in(text);
    ModelHeader h;
    if (const std::string why = header_problem(in, h); !why.empty())
        return why;
    return support_vectors_problem(in, h.total_sv);
}

// The model's feature count from MODEL.json "dim": an integer 1..kMaxFeatureIndex, else nullopt.
std::optional<int> meta_dim(const nlohmann::json &v) {
    if (!v.is_number_integer())
        return std::nullopt;
    const auto n = v.get<long long>();
    if (n < 1 || n > kMaxFeatureIndex)
        return std::nullopt;
    return static_cast<int>(n);
}

} // namespace

// Training keeps the problem's nodes alive: a trained libsvm model points into them.
struct Model::Owned {
    std::vector<svm_node> nodes;
    std::vector<svm_node *> rows;
    std::vector<double> labels;
    svm_problem prob{};
};

Model::Model() = default;
Model::~Model() {
    if (model_)
        svm_free_and_destroy_model(&model_);
}
Model::Model(Model &&o) noexcept {
    *this = std::move(o);
}
Model &Model::operator=(Model &&o) noexcept {
    if (this != &o) {
        if (model_)
            svm_free_and_destroy_model(&model_);
        owned_ = std::move(o.owned_);
        model_ = o.model_;
        o.model_ = nullptr;
        scaling_ = std::move(o.scaling_);
        params_ = o.params_;
        rbf_ = std::move(o.rbf_);
        feature_set_ = std::move(o.feature_set_);
    }
    return *this;
}

double RbfDecision::operator()(const double *x) const {
    double f = -rho;
    const std::size_t d = static_cast<std::size_t>(dim);
    for (std::size_t s = 0; s < sv.size(); ++s) {
        const double *v = sv[s].data();
        double q = 0;
        for (std::size_t i = 0; i < d; ++i) {
            const double e = x[i] - v[i];
            q += e * e;
        }
        f += coef[s] * std::exp(-gamma * q);
    }
    return f;
}

void Model::build_rbf() {
    rbf_ = RbfDecision{};
    rbf_.gamma = model_->param.gamma;
    rbf_.dim = dim();
    const double sign = (model_->nr_class >= 1 && model_->label[0] == 1) ? 1.0 : -1.0;
    rbf_.rho = sign * model_->rho[0];
    for (int s = 0; s < model_->l; ++s) {
        std::vector<double> v(static_cast<std::size_t>(rbf_.dim), 0.0);
        for (const svm_node *n = model_->SV[s]; n->index != -1; ++n) {
            if (n->index >= 1 && n->index <= rbf_.dim)
                v[static_cast<std::size_t>(n->index - 1)] = n->value;
        }
        rbf_.sv.push_back(std::move(v));
        rbf_.coef.push_back(sign * model_->sv_coef[0][s]);
    }
}

Model Model::train(const Dataset &train, const SvmParams &p, const Scaling *scaling) {
    svm_set_print_string_function(&quiet);
    Model m;
    m.params_ = p;
    m.scaling_ = scaling ? *scaling : Scaling::fit(train);
    m.owned_ = std::make_unique<Owned>();
    auto &o = *m.owned_;
    std::vector<std::size_t> starts;
    for (const auto &r : train.x) {
        starts.push_back(o.nodes.size());
        append_nodes(m.scaling_.apply(r), o.nodes);
    }
    for (std::size_t s : starts)
        o.rows.push_back(&o.nodes[s]);
    for (int lab : train.y)
        o.labels.push_back(lab);
    o.prob.l = static_cast<int>(train.size());
    o.prob.y = o.labels.data();
    o.prob.x = o.rows.data();
    svm_parameter param{};
    param.svm_type = C_SVC;
    param.kernel_type = RBF;
    param.gamma = p.gamma;
    param.C = p.C;
    param.cache_size = 40;
    param.eps = 1e-3;
    param.shrinking = 1;
    param.probability = 0;
    if (const char *err = svm_check_parameter(&o.prob, &param)) {
        throw std::runtime_error(std::string("libsvm refused the parameters (") + err + ")");
    }
    m.model_ = svm_train(&o.prob, &param);
    m.build_rbf();
    return m;
}

double Model::decision(const std::vector<double> &raw) const {
    const auto x = scaling_.apply(raw);
    return rbf_(x.data());
}

int Model::predict(const std::vector<double> &raw) const {
    std::vector<svm_node> nodes;
    append_nodes(scaling_.apply(raw), nodes);
    return svm_predict(model_, nodes.data()) > 0 ? 1 : -1;
}

void Model::save(const std::string &path, const std::string &meta_json_extra) const {
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    if (svm_save_model(tmp.c_str(), model_) != 0) {
        std::remove(tmp.c_str());
        throw std::runtime_error("cannot write model " + path + " (libsvm could not save it)");
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw std::runtime_error("cannot write model " + path + " (rename failed)");
    }
    calib::write_file_atomic(path + ".range", scaling_.to_range_text());
    nlohmann::json meta = nlohmann::json::parse(meta_json_extra);
    meta["version"] = kModelMetaVersion;
    meta["features"] = feature_set_;
    meta["dim"] = dim();
    meta["C"] = params_.C;
    meta["gamma"] = params_.gamma;
    meta["model"] = "libsvm C-SVC, RBF kernel; features scaled by the .range file (svm-scale -r)";
    calib::write_file_atomic(path + ".json", meta.dump(2) + "\n");
}

Expected<Model> Model::load(const std::string &path) {
    bool ok = false;
    const std::string range = read_text(path + ".range", &ok);
    if (!ok)
        return Expected<Model>::fail("cannot read " + path + ".range (the scaling saved with the model is missing)");
    auto sc = Scaling::parse_range(range, path + ".range");
    if (!sc)
        return Expected<Model>::fail(sc.error);
    const std::string text = read_text(path, &ok);
    if (!ok)
        return Expected<Model>::fail("cannot read model " + path + " (missing or unreadable)");
    if (const std::string why = model_text_problem(text); !why.empty()) {
        return Expected<Model>::fail("model " + path + " is not a two-class RBF C-SVC saved by brace (" + why + ")");
    }
    Model m;
    m.model_ = svm_load_model(path.c_str());
    if (!m.model_)
        return Expected<Model>::fail("cannot read model " + path + " (missing or not a libsvm model)");
    if (svm_get_svm_type(m.model_) != C_SVC || m.model_->param.kernel_type != RBF || m.model_->nr_class != 2) {
        return Expected<Model>::fail("model " + path + " is not a two-class RBF C-SVC");
    }
    m.scaling_ = std::move(*sc);
    m.params_.C = m.model_->param.C;
    m.params_.gamma = m.model_->param.gamma;
    const std::string meta_text = read_text(path + ".json", &ok);
    if (ok) {
        try {
            const auto meta = nlohmann::json::parse(meta_text);
            if (!meta.is_object() || !meta.contains("version") || meta["version"] != kModelMetaVersion) {
                return Expected<Model>::fail(path + ".json: unknown version (this reader knows 1)");
            }
            m.feature_set_ = meta.value("features", std::string("base"));
            int dim = m.dim();
            if (meta.contains("dim")) {
                const auto d = meta_dim(meta["dim"]);
                if (!d) {
                    return Expected<Model>::fail(path + ".json: dim is not a feature count 1.." +
                                                 std::to_string(kMaxFeatureIndex));
                }
                dim = *d;
            }
            m.scaling_.min.resize(static_cast<std::size_t>(dim), 0.0);
            m.scaling_.max.resize(static_cast<std::size_t>(dim), 0.0);
            m.params_.C = meta.value("C", m.params_.C);
        } catch (const nlohmann::json::exception &e) {
            return Expected<Model>::fail(path + ".json: not JSON (" + std::string(e.what()) + ")");
        }
    }
    m.build_rbf();
    return Expected<Model>::ok(std::move(m));
}

} // namespace brace::learn
