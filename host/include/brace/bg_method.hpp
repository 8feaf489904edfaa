// The two background methods behind one model file, and segmenting a frame with either.
//
// `shading` (the default, brace/shading_model.hpp) separates colour from illumination; `original` is
// the original work's global colour Gaussian (brace/bg_model.hpp). model.yml version 2 holds both,
// trained from the same frames, so either can be chosen when segmenting; version 1 (written by older
// brace, or by brace bg train --method original) holds the original alone and loads as it.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "brace/bg_model.hpp"
#include "brace/expected.hpp"
#include "brace/shading_model.hpp"

namespace brace::vision {

inline constexpr int kBgModelFileVersion = 2;

enum class BgMethod { Shading, Original };

// "shading" / "original" <-> BgMethod; nothing for another name.
std::optional<BgMethod> parse_bg_method(const std::string &name);
const char *bg_method_name(BgMethod m);

struct BgModelFile {
    std::optional<ShadingModel> shading; // absent in a version-1 file
    BgModel original;
    int version() const { return shading ? kBgModelFileVersion : kBgModelVersion; }
};

// Version 2 (with the shading model) or version 1 (the original alone), as the content asks.
std::string bg_model_file_to_yaml(const BgModelFile &f);
// Reads version 1 or 2; other versions, truncated or corrupt files are refused, saying how to retrain.
Expected<BgModelFile> bg_model_file_from_yaml(const std::string &text);
Expected<BgModelFile> load_bg_model_file(const std::string &path);
void save_bg_model_file(const std::string &path, const BgModelFile &f); // atomic; throws on I/O errors

// The method to segment with: `requested`, or the best the file holds (shading when present). Fails
// when the file lacks the requested method, saying how to retrain; `note` is set when a version-1 file
// falls back to the original method without being asked to.
Expected<BgMethod> choose_bg_method(const BgModelFile &f, std::optional<BgMethod> requested, const std::string &path,
                                    std::string *note);

struct BgSegmentation {
    cv::Mat mask;
    std::vector<std::string> warnings;
};

// The foreground mask of a frame with `method` (refinement per `refine`); `threshold` overrides the
// original method's threshold (ignored by shading). `what` names the frame in messages.
Expected<BgSegmentation> segment_frame(const BgModelFile &f, BgMethod method, const cv::Mat &bgr, const cv::Mat &fov,
                                       const RefineOptions &refine, std::optional<double> threshold,
                                       const std::string &what);

} // namespace brace::vision
