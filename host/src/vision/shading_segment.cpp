// Segmenting a frame with the shading model: input checks, the frame's light, what to tell the user
// about it, then the lookup and the boundary refinement (see brace/shading_model.hpp).
#include <cmath>

#include "brace/shading_model.hpp"
#include "message_text.hpp"

namespace brace::vision {
namespace {

// Below this fraction of field-of-view samples with the sheet's colour the frame is not the trained
// background (another sheet or light, a moved camera, or objects over most of the sheet): the test
// would mark most of it foreground, so the frame is refused.
constexpr double kMinMatching = 0.5;
// A frame's brightness relative to the training frames' range: beyond kGainWarn a warning (the model
// follows the light, but shadows and dark objects come closer), beyond kGainRefuse refused (noise or
// clipping decide the mask).
constexpr double kGainWarn = 1.15, kGainRefuse = 2.5;

std::string input_problem(const ShadingModel &m, const cv::Mat &bgr, const cv::Mat &fov, const std::string &what) {
    if (bgr.empty() || bgr.type() != CV_8UC3)
        return what + " is not 8-bit colour with 3 channels (it has " + std::to_string(bgr.channels()) + ")";
    if (bgr.size() != m.image_size) {
        return what + " is " + size_text(bgr.size()) + " (the background model was trained on " +
               size_text(m.image_size) + " frames); retrain it with brace bg train on frames of this camera";
    }
    if (!fov.empty() && (fov.type() != CV_8UC1 || fov.size() != bgr.size())) {
        return "field-of-view mask is not a one-channel 8-bit image of the image's size " + size_text(bgr.size()) +
               " (it is " + size_text(fov.size()) + ", " + std::to_string(fov.channels()) + " channels)";
    }
    return "";
}

// "" when the light allows a mask; else why not, as an error line.
std::string light_problem(const ShadingModel &m, const FrameLight &l, const std::string &what) {
    const std::string retrain = "check that camera, sheet and light are those of the background frames, or retrain "
                                "with brace bg train on frames taken as the scene is now";
    if (l.samples == 0)
        return what + ": the field of view selects no pixel (is fov.png all 0?); give the sheet's field of view";
    if (l.matching < kMinMatching) {
        return what + " does not look like the trained background (only " + fixed(100 * l.matching, 0) +
               "% of its field of view has the sheet's colour, at least " + fixed(100 * kMinMatching, 0) + "% must); " +
               retrain;
    }
    if (l.gain < m.gain_min / kGainRefuse || l.gain > m.gain_max * kGainRefuse) {
        return what + " is lit " + fixed(l.gain, 2) +
               "x the background model's sheet (the training frames: " + fixed(m.gain_min, 2) + ".." +
               fixed(m.gain_max, 2) + "x; beyond " + fixed(kGainRefuse, 1) +
               "x from them noise or clipping would decide the mask); " + retrain;
    }
    return "";
}

std::vector<std::string> light_warnings(const ShadingModel &m, const FrameLight &l, const std::string &what) {
    std::vector<std::string> w;
    const double lo = m.gain_min / kGainWarn, hi = m.gain_max * kGainWarn;
    if (l.gain < lo || l.gain > hi) {
        const bool darker = l.gain < lo;
        const double factor = darker ? m.gain_min / l.gain : l.gain / m.gain_max;
        w.push_back(what + " is " + fixed(factor, 2) + "x " + (darker ? "darker" : "brighter") + " than the " +
                    (darker ? "darkest" : "brightest") +
                    " background frame (the light or the exposure changed); the model follows it, "
                    "but retrain with frames under this light if the mask looks wrong");
    }
    return w;
}

} // namespace

ShadingSegmenter::ShadingSegmenter(ShadingModel model, RefineOptions refine)
    : model_(std::move(model)), refine_(refine) {}

Expected<ShadingResult> ShadingSegmenter::segment(const cv::Mat &bgr, const cv::Mat &fov,
                                                  const std::string &what) const {
    using R = Expected<ShadingResult>;
    if (const auto why = input_problem(model_, bgr, fov, what); !why.empty())
        return R::fail(why);
    ShadingResult res;
    res.light = estimate_light(model_, bgr, fov);
    if (const auto why = light_problem(model_, res.light, what); !why.empty())
        return R::fail(why);
    res.warnings = light_warnings(model_, res.light, what);
    res.mask.create(bgr.size(), CV_8UC1);
    thread_local std::vector<CellTest> tests; // 150 KB for 1280 x 800: allocated once per thread
    const ViewSpans spans = view_spans(fov, bgr.size());
    cell_tests(res.light, spans, tests);
    lookup(bgr, fov, spans, tests, res.mask);
    if (refine_.enabled)
        refine_mask(bgr, fov, res.mask, refine_);
    return R::ok(std::move(res));
}

} // namespace brace::vision
