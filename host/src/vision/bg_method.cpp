// model.yml of either version, the method a frame is segmented with, and segmenting with it (see
// brace/bg_method.hpp).
#include "brace/bg_method.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <optional>
#include <sstream>

#include "brace/atomic_file.hpp"
#include "shading_model_yaml.hpp"

namespace brace::vision {
namespace {

const std::string kRetrain = "retrain it with brace bg train --images 'FRAMES' -o MODEL.yml";

std::string indented(const std::string &text) {
    std::string out = "  ";
    for (std::size_t i = 0; i < text.size(); ++i) {
        out += text[i];
        if (text[i] == '\n' && i + 1 < text.size())
            out += "  ";
    }
    return out;
}

// The shading part's colours block (50 KB of numbers for 1280 x 800) cut out of a version-2 file's
// text as bg_model_file_to_yaml lays it out: a literal block of lines indented by 4 spaces after
// "  colours: |". yaml-cpp scanned it in milliseconds; strtof reads it in a fraction of that. Returns
// {the text with an empty block, the block's value as YAML reads it}, or nullopt when the text is laid
// out otherwise (then YAML reads all of it). The checksum covers the block, so a wrong cut is refused.
std::optional<std::pair<std::string, std::string>> cut_colours(const std::string &text) {
    const std::string key = "\n  colours: |\n";
    const std::size_t at = text.find(key), shading = text.find("\nshading:\n"), original = text.find("\noriginal:");
    if (at == std::string::npos || shading == std::string::npos || at < shading || at > original)
        return std::nullopt;
    std::string block;
    std::size_t line = at + key.size();
    while (line < text.size() && text.compare(line, 4, "    ") == 0) {
        const std::size_t end = text.find('\n', line);
        if (end == std::string::npos || end == line + 4)
            return std::nullopt; // a last line without a newline, a line of spaces: left to YAML's rules
        block.append(text, line + 4, end - line - 4).push_back('\n');
        line = end + 1;
    }
    if (block.empty() || line >= text.size() || text[line] == '\n')
        return std::nullopt;
    return std::pair{text.substr(0, at) + "\n  colours: \"\"\n" + text.substr(line), std::move(block)};
}

Expected<BgModelFile> from_version2(const YAML::Node &doc, const std::string *colours) {
    using R = Expected<BgModelFile>;
    if (!doc["shading"] || !doc["original"])
        return R::fail("background model version 2 lacks its shading or original part (truncated?); " + kRetrain);
    auto s = shading_model_from_node(doc["shading"], colours);
    if (!s)
        return R::fail(s.error + "; " + kRetrain);
    auto o = bg_model_from_yaml(doc["original"].as<std::string>());
    if (!o)
        return R::fail(o.error);
    return R::ok(BgModelFile{std::move(*s.value), std::move(*o.value)});
}

} // namespace

std::optional<BgMethod> parse_bg_method(const std::string &name) {
    if (name == "shading")
        return BgMethod::Shading;
    if (name == "original")
        return BgMethod::Original;
    return std::nullopt;
}

const char *bg_method_name(BgMethod m) {
    return m == BgMethod::Shading ? "shading" : "original";
}

std::string bg_model_file_to_yaml(const BgModelFile &f) {
    if (!f.shading)
        return bg_model_to_yaml(f.original);
    return "# brace background model (brace bg train): the shading model (default) and the original colour\n"
           "# Gaussian (--method original), trained from the same frames; colours are 8-bit B, G, R\n"
           "# (shading.colours: B, G, R of each cell of cell_px x cell_px pixels, row by row)\n"
           "version: " +
           std::to_string(kBgModelFileVersion) + "\nkind: " + kBgModelKind +
           "\nmethods: [shading, original]\nshading:\n" + indented(shading_model_to_yaml(*f.shading)) +
           "original: |\n" + indented(bg_model_to_yaml(f.original));
}

Expected<BgModelFile> bg_model_file_from_yaml(const std::string &text) {
    using R = Expected<BgModelFile>;
    try {
        const auto cut = cut_colours(text);
        const YAML::Node doc = YAML::Load(cut ? cut->first : text);
        if (!doc.IsMap() || !doc["kind"] || doc["kind"].as<std::string>() != kBgModelKind || !doc["version"])
            return R::fail(std::string("not a brace background model (no version/kind: ") + kBgModelKind + ")");
        const int version = doc["version"].as<int>();
        if (version == kBgModelVersion) {
            auto o = bg_model_from_yaml(text);
            return o ? R::ok(BgModelFile{std::nullopt, std::move(*o.value)}) : R::fail(o.error);
        }
        if (version == kBgModelFileVersion)
            return from_version2(doc, cut ? &cut->second : nullptr);
        return R::fail("background model version " + std::to_string(version) + " (this brace reads versions " +
                       std::to_string(kBgModelVersion) + " and " + std::to_string(kBgModelFileVersion) + "); " +
                       kRetrain);
    } catch (const YAML::Exception &e) {
        return R::fail(std::string("background model is not YAML (") + e.what() + "); " + kRetrain);
    }
}

Expected<BgModelFile> load_bg_model_file(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        return Expected<BgModelFile>::fail("cannot read background model " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << in.rdbuf();
    auto f = bg_model_file_from_yaml(ss.str());
    if (!f)
        return Expected<BgModelFile>::fail(path + ": " + f.error);
    return f;
}

void save_bg_model_file(const std::string &path, const BgModelFile &f) {
    calib::write_file_atomic(path, bg_model_file_to_yaml(f));
}

Expected<BgMethod> choose_bg_method(const BgModelFile &f, std::optional<BgMethod> requested, const std::string &path,
                                    std::string *note) {
    if (f.shading)
        return Expected<BgMethod>::ok(requested.value_or(BgMethod::Shading));
    if (requested == BgMethod::Shading) {
        return Expected<BgMethod>::fail(path +
                                        " holds only the original background model (a version-1 file, from an older "
                                        "brace or brace bg train --method original); retrain it with brace bg train "
                                        "--images 'FRAMES' -o " +
                                        path + " for the shading method, or pass --method original");
    }
    if (!requested && note != nullptr) {
        *note = path + " is a version-1 background model: segmenting with the original method; retrain it with "
                       "brace bg train for the default shading method";
    }
    return Expected<BgMethod>::ok(BgMethod::Original);
}

Expected<BgSegmentation> segment_frame(const BgModelFile &f, BgMethod method, const cv::Mat &bgr, const cv::Mat &fov,
                                       const RefineOptions &refine, std::optional<double> threshold,
                                       const std::string &what) {
    using R = Expected<BgSegmentation>;
    if (method == BgMethod::Original) {
        auto m = Segmenter(f.original, threshold.value_or(f.original.threshold), refine).segment(bgr, fov);
        return m ? R::ok(BgSegmentation{std::move(*m.value), {}}) : R::fail(m.error);
    }
    if (!f.shading)
        return R::fail("the background model holds no shading model; " + kRetrain);
    auto s = ShadingSegmenter(*f.shading, refine).segment(bgr, fov, what);
    if (!s)
        return R::fail(s.error);
    return R::ok(BgSegmentation{std::move(s.value->mask), std::move(s.value->warnings)});
}

} // namespace brace::vision
