// The shading model's part of model.yml version 2: every field as exact text and an FNV-1a checksum
// over them (see brace/shading_model.hpp and brace/bg_method.hpp).
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <cstdlib>

#include "brace/atomic_file.hpp"
#include "brace/shading_model.hpp"
#include "shading_model_yaml.hpp"

namespace brace::vision {
namespace {

using calib::exact_number;

// A float as the shortest text that reads back as exactly it (9 significant digits suffice).
std::string float_text(float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
    return buf;
}

std::vector<std::string> tolerance_texts(const ShadingModel &m) {
    return {exact_number(m.tol.alpha_lo), exact_number(m.tol.alpha_hi), exact_number(m.tol.chroma_floor),
            exact_number(m.tol.chroma_slope)};
}

constexpr const char *kTolNames[4] = {"alpha_lo", "alpha_hi", "chroma_floor", "chroma_slope"};

// Every stored number in a fixed order, the colours as their stored text: what the checksum covers.
std::string canonical(const ShadingModel &m, const std::string &colours) {
    std::string s = "shading/" + std::to_string(m.image_size.width) + "x" + std::to_string(m.image_size.height) + "/" +
                    std::to_string(m.cell_px) + "/" + std::to_string(m.cols) + "x" + std::to_string(m.rows) + "/" +
                    std::to_string(m.frames) + "/" + std::to_string(m.pixels) + "/" + exact_number(m.gain_min) + "/" +
                    exact_number(m.gain_max);
    for (const auto &t : tolerance_texts(m))
        s += "/" + t;
    return s + "/" + colours;
}

std::pair<int, int> int_pair(const YAML::Node &n, const std::string &what) {
    if (!n || !n.IsSequence() || n.size() != 2)
        throw std::runtime_error(what + " is not two integers");
    return {n[0].as<int>(), n[1].as<int>()};
}

// The geometry fields, checked against each other; "" when they fit.
std::string geometry_problem(const ShadingModel &m) {
    if (m.image_size.width < 1 || m.image_size.height < 1 || m.cell_px < 16 || m.cell_px % 16 != 0)
        return "background model image size or cell size is invalid";
    if (m.cols != (m.image_size.width + m.cell_px - 1) / m.cell_px ||
        m.rows != (m.image_size.height + m.cell_px - 1) / m.cell_px)
        return "background model grid does not fit its image size";
    return "";
}

// The cells' colours as text: B G R of each cell, one line per row of cells (a YAML sequence of
// 12,000 numbers took yaml-cpp 200 ms to read; this block is parsed with strtof).
std::string colours_text(const ShadingModel &m) {
    std::string out;
    for (std::size_t i = 0; i < m.colour.size(); ++i) {
        for (int k = 0; k < 3; ++k)
            out += float_text(m.colour[i](k)) + (k < 2 || (i + 1) % static_cast<std::size_t>(m.cols) != 0 ? " " : "\n");
    }
    return out;
}

// Reads colours_text back into m.colour (m.cols x m.rows cells); false unless it holds exactly that.
bool parse_colours(const std::string &text, ShadingModel &m) {
    m.colour.assign(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows), Eigen::Vector3f::Zero());
    const char *p = text.c_str();
    for (auto &c : m.colour) {
        for (int k = 0; k < 3; ++k) {
            char *end = nullptr;
            c(k) = std::strtof(p, &end);
            if (end == p)
                return false;
            p = end;
        }
    }
    while (*p == ' ' || *p == '\n')
        ++p;
    return *p == '\0';
}

} // namespace

std::string shading_model_to_yaml(const ShadingModel &m) {
    YAML::Emitter out;
    out << YAML::BeginMap;
    out << YAML::Key << "image_size" << YAML::Value << YAML::Flow << YAML::BeginSeq << m.image_size.width
        << m.image_size.height << YAML::EndSeq;
    out << YAML::Key << "cell_px" << YAML::Value << m.cell_px;
    out << YAML::Key << "grid" << YAML::Value << YAML::Flow << YAML::BeginSeq << m.cols << m.rows << YAML::EndSeq;
    out << YAML::Key << "frames" << YAML::Value << m.frames;
    out << YAML::Key << "pixels" << YAML::Value << m.pixels;
    out << YAML::Key << "training_gain" << YAML::Value << YAML::Flow << YAML::BeginSeq << exact_number(m.gain_min)
        << exact_number(m.gain_max) << YAML::EndSeq;
    out << YAML::Key << "tolerances" << YAML::Value << YAML::BeginMap;
    const auto tol = tolerance_texts(m);
    for (int i = 0; i < 4; ++i)
        out << YAML::Key << kTolNames[i] << YAML::Value << tol[static_cast<std::size_t>(i)];
    out << YAML::EndMap;
    const std::string colours = colours_text(m);
    out << YAML::Key << "colours" << YAML::Value << YAML::Literal << colours;
    out << YAML::Key << "checksum" << YAML::Value << "fnv1a64:" + calib::fnv1a64_hex(canonical(m, colours));
    out << YAML::EndMap;
    return std::string(out.c_str()) + "\n";
}

Expected<ShadingModel> shading_model_from_yaml(const std::string &text) {
    try {
        return shading_model_from_node(YAML::Load(text));
    } catch (const std::exception &e) {
        return Expected<ShadingModel>::fail(std::string("background model is not YAML (") + e.what() + ")");
    }
}

Expected<ShadingModel> shading_model_from_node(const YAML::Node &doc, const std::string *colours_cut) {
    using R = Expected<ShadingModel>;
    try {
        ShadingModel m;
        const auto [w, h] = int_pair(doc["image_size"], "image_size");
        m.image_size = {w, h};
        m.cell_px = doc["cell_px"].as<int>();
        std::tie(m.cols, m.rows) = int_pair(doc["grid"], "grid");
        if (const auto why = geometry_problem(m); !why.empty())
            return R::fail(why);
        m.frames = doc["frames"].as<int>();
        m.pixels = doc["pixels"].as<std::uint64_t>();
        std::tie(m.gain_min, m.gain_max) =
            std::pair(doc["training_gain"][0].as<double>(), doc["training_gain"][1].as<double>());
        const YAML::Node tol = doc["tolerances"];
        m.tol = {tol[kTolNames[0]].as<double>(), tol[kTolNames[1]].as<double>(), tol[kTolNames[2]].as<double>(),
                 tol[kTolNames[3]].as<double>()};
        const std::string colours = colours_cut != nullptr ? *colours_cut
                                    : doc["colours"]       ? doc["colours"].as<std::string>()
                                                           : "";
        if (!parse_colours(colours, m)) {
            return R::fail("background model colours do not hold 3 x " + std::to_string(m.cols * m.rows) +
                           " numbers (truncated?)");
        }
        if (!doc["checksum"] ||
            doc["checksum"].as<std::string>() != "fnv1a64:" + calib::fnv1a64_hex(canonical(m, colours)))
            return R::fail("background model checksum does not match its contents (corrupt or edited)");
        if (!(m.tol.alpha_lo > 0 && m.tol.alpha_lo < m.tol.alpha_hi && m.tol.chroma_floor >= 0))
            return R::fail("background model tolerances are not ordered 0 < alpha_lo < alpha_hi");
        return R::ok(std::move(m));
    } catch (const std::exception &e) {
        return R::fail(std::string("background model has a missing or malformed field (") + e.what() + ")");
    }
}

} // namespace brace::vision
