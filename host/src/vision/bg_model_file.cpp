// model.yml: the background model's versioned, checksummed file (see brace/bg_model.hpp).
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <sstream>

#include "brace/atomic_file.hpp"
#include "brace/bg_model.hpp"

namespace brace::vision {

namespace {

using calib::exact_number;

constexpr const char *kChannels[3] = {"b", "g", "r"};

// Every stored number as exact text, in a fixed order: what the checksum covers.
std::string canonical(const BgModel &m) {
    std::string s = std::string(kBgModelKind) + "/" + std::to_string(kBgModelVersion) + "/" + std::to_string(m.bins) +
                    "/" + std::to_string(m.pixels) + "/" + exact_number(m.threshold) + "/" +
                    (m.threshold_auto ? "auto" : "user");
    for (int i = 0; i < 3; ++i)
        s += "/" + exact_number(m.mean(i));
    for (int i = 0; i < 9; ++i)
        s += "/" + exact_number(m.cov(i / 3, i % 3));
    for (const auto &mg : m.marginals) {
        for (double c : mg)
            s += "/" + exact_number(c);
    }
    return s;
}

std::vector<double> read_list(const YAML::Node &n, std::size_t want, const std::string &what) {
    if (!n || !n.IsSequence() || n.size() != want) {
        throw std::runtime_error(what + " does not hold " + std::to_string(want) + " numbers (truncated?)");
    }
    std::vector<double> v;
    for (const auto &x : n)
        v.push_back(x.as<double>());
    return v;
}

} // namespace

std::string bg_model_to_yaml(const BgModel &m) {
    YAML::Emitter out;
    out << YAML::Comment("brace background colour model (brace bg train); colours are 8-bit B, G, R");
    out << YAML::BeginMap;
    out << YAML::Key << "version" << YAML::Value << kBgModelVersion;
    out << YAML::Key << "kind" << YAML::Value << kBgModelKind;
    out << YAML::Key << "bins" << YAML::Value << m.bins;
    out << YAML::Key << "pixels" << YAML::Value << m.pixels;
    out << YAML::Key << "threshold" << YAML::Value << exact_number(m.threshold);
    out << YAML::Key << "threshold_source" << YAML::Value << (m.threshold_auto ? "auto" : "user");
    out << YAML::Key << "mean" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 3; ++i)
        out << exact_number(m.mean(i));
    out << YAML::EndSeq;
    out << YAML::Key << "covariance" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 9; ++i)
        out << exact_number(m.cov(i / 3, i % 3));
    out << YAML::EndSeq;
    out << YAML::Key << "marginals" << YAML::Value << YAML::BeginMap;
    for (int c = 0; c < 3; ++c) {
        out << YAML::Key << kChannels[c] << YAML::Value << YAML::Flow << YAML::BeginSeq;
        for (double v : m.marginals[c])
            out << exact_number(v);
        out << YAML::EndSeq;
    }
    out << YAML::EndMap;
    out << YAML::Key << "checksum" << YAML::Value << "fnv1a64:" + calib::fnv1a64_hex(canonical(m));
    out << YAML::EndMap;
    return std::string(out.c_str()) + "\n";
}

Expected<BgModel> bg_model_from_yaml(const std::string &text) {
    using R = Expected<BgModel>;
    YAML::Node doc;
    try {
        doc = YAML::Load(text);
    } catch (const YAML::Exception &e) {
        return R::fail(std::string("background model is not YAML (") + e.what() + ")");
    }
    try {
        if (!doc.IsMap() || !doc["kind"] || doc["kind"].as<std::string>() != kBgModelKind || !doc["version"]) {
            return R::fail(std::string("not a brace background model (no version/kind: ") + kBgModelKind + ")");
        }
        const int version = doc["version"].as<int>();
        if (version != kBgModelVersion) {
            return R::fail("background model version " + std::to_string(version) + " (this brace reads version " +
                           std::to_string(kBgModelVersion) + "); retrain it with brace bg train");
        }
        BgModel m;
        m.bins = doc["bins"].as<int>();
        if (m.bins < 1 || m.bins > 256)
            return R::fail("background model bins " + std::to_string(m.bins) + " not in 1..256");
        m.pixels = doc["pixels"].as<std::uint64_t>();
        m.threshold = doc["threshold"].as<double>();
        m.threshold_auto = doc["threshold_source"].as<std::string>() == "auto";
        const auto mean = read_list(doc["mean"], 3, "mean");
        const auto cov = read_list(doc["covariance"], 9, "covariance");
        for (int i = 0; i < 3; ++i)
            m.mean(i) = mean[i];
        for (int i = 0; i < 9; ++i)
            m.cov(i / 3, i % 3) = cov[i];
        for (int c = 0; c < 3; ++c) {
            const auto v = read_list(doc["marginals"][kChannels[c]], static_cast<std::size_t>(m.bins),
                                     std::string("marginal ") + kChannels[c]);
            m.marginals[c] = v;
        }
        if (!doc["checksum"])
            return R::fail("background model has no checksum (truncated?)");
        if (doc["checksum"].as<std::string>() != "fnv1a64:" + calib::fnv1a64_hex(canonical(m))) {
            return R::fail("background model checksum does not match its contents (corrupt or edited)");
        }
        if (m.pixels == 0)
            return R::fail("background model was trained on no pixels");
        if (!(m.threshold > 0 && m.threshold < 1))
            return R::fail("background model threshold is not in (0, 1)");
        Eigen::LLT<Eigen::Matrix3d> llt(m.cov);
        if (llt.info() != Eigen::Success)
            return R::fail("background model covariance is not positive definite");
        return R::ok(m);
    } catch (const std::exception &e) {
        return R::fail(std::string("background model has a missing or malformed field (") + e.what() + ")");
    }
}

Expected<BgModel> load_bg_model(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        return Expected<BgModel>::fail("cannot read background model " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << in.rdbuf();
    auto m = bg_model_from_yaml(ss.str());
    if (!m)
        return Expected<BgModel>::fail(path + ": " + m.error);
    return m;
}

void save_bg_model(const std::string &path, const BgModel &m) {
    calib::write_file_atomic(path, bg_model_to_yaml(m));
}

} // namespace brace::vision
