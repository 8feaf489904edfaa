// The default background model: the sheet's expected colour per image cell, and a per-pixel test that
// separates colour from illumination (after Horprasert, Harwood and Davis, "A statistical approach for
// real-time robust background subtraction and shadow detection", 1999).
//
// Light changes the brightness of the sheet (a gradient from a lamp to one side, the lens' vignetting,
// a shadow) far more than its colour, and the original model's one Gaussian over all of the sheet's
// colours stretches along brightness until it holds dark, unsaturated colours: a black pen. Here a
// pixel's colour c is compared with the expected colour E of its cell, both as a brightness
// p = c . E / |E| (c projected on E) and a chromaticity distortion d = |c - (p / |E|) E| (how far c is
// from every scaling of E). The pixel is background when d is within the cone
// d^2 <= floor^2 + (slope p)^2 and its brightness ratio p / |E| lies within [alpha_lo, alpha_hi] of
// the frame's local brightness: a shadow lowers p and keeps d small; black is darker than any shadow,
// grey and white have another chromaticity.
//
// Each frame's light is estimated from the frame itself before the test, from one sample per cell:
// its white balance (per-channel gains, the colour of the light) and a smooth brightness field (a
// quadratic in the image coordinates fitted to log(p / |E|) of the samples that have the sheet's
// chromaticity), so a scene lit from another side or exposed differently from the background frames
// keeps tight bounds. A frame far darker or brighter than the training frames, or whose field of view
// is mostly not the sheet's colour, is reported (warnings, errors), never turned into a silently
// empty or full mask.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "brace/bg_model.hpp"
#include "brace/expected.hpp"

namespace brace::vision {

inline constexpr int kShadingCellPx = 16; // cells are 16 x 16 px: the lookup takes 16 pixels of one cell at a time

// The test's bounds, learned from the training frames (see train_shading_model).
struct ShadingTolerances {
    double alpha_lo = 0.4;      // lowest brightness ratio of background (the deepest shadow)
    double alpha_hi = 1.3;      // highest
    double chroma_floor = 6.0;  // d allowed at any brightness, 8-bit units (sensor noise, JPEG)
    double chroma_slope = 0.05; // d allowed per unit of p (tints of the sheet, colour of the light)
};

struct ShadingModel {
    cv::Size image_size;                 // frames must have this size
    int cell_px = kShadingCellPx;        // a multiple of 16
    int cols = 0, rows = 0;              // cells: ceil(width / cell_px) x ceil(height / cell_px)
    std::vector<Eigen::Vector3f> colour; // expected B, G, R of each cell (row-major), 8-bit units
    ShadingTolerances tol;
    double gain_min = 1, gain_max = 1; // the training frames' overall brightness relative to `colour`
    int frames = 0;
    std::uint64_t pixels = 0; // training pixels counted

    const Eigen::Vector3f &cell(int cx, int cy) const { return colour[static_cast<std::size_t>(cy * cols + cx)]; }
};

// One frame's light relative to the model: white balance, brightness field, how much of the field of
// view looks like the sheet. brightness(x, y) = exp(q . [1, x, y, x^2, x y, y^2]) with x, y the image
// coordinates divided by the image's width and height.
struct FrameLight {
    Eigen::Vector3d white = Eigen::Vector3d::Ones(); // B, G, R gains (mean 1)
    std::array<double, 6> brightness_poly{};         // q: log brightness, quadratic
    double gain = 1;                                 // median brightness ratio of the sheet
    double matching = 1;                             // fraction of samples with the sheet's colour
    int samples = 0;                                 // field-of-view samples looked at
    double brightness_at(double x_px, double y_px, cv::Size size) const;
};

// Estimates a frame's light from one sample per cell inside fov (empty: everywhere). No checks:
// bgr must be CV_8UC3 of the model's size, fov CV_8UC1 of that size or empty.
FrameLight estimate_light(const ShadingModel &m, const cv::Mat &bgr, const cv::Mat &fov);

// A background frame for training: its name (for messages), image and field of view (empty: all).
struct TrainingFrame {
    std::string name;
    cv::Mat bgr, fov;
};

// The model and what the user should know about the frames (a frame lit much darker or brighter than
// the others, or by light of another colour: the model still covers it).
struct TrainedShading {
    ShadingModel model;
    std::vector<std::string> warnings;
};

// Trains from background frames: each cell's expected colour is the per-channel median over the
// frames of the cell's mean colour; the tolerances come from the frames' own statistics. Fails naming
// the frame when frames differ in size, a field of view is empty, or a frame's colours disagree with
// the others' (the camera moved, or something lay on the sheet).
Expected<TrainedShading> train_shading_model(const std::vector<TrainingFrame> &frames);

// A frame segmented by the shading model: the mask, the frame's light, and warnings for the user.
struct ShadingResult {
    cv::Mat mask;
    FrameLight light;
    std::vector<std::string> warnings;
};

// Per image row, [first, last + 1) of its field-of-view pixels ({cols, cols}: none; without a field of
// view {0, cols}): the part of each row the lookup visits, found once per frame.
using ViewSpans = std::vector<std::pair<int, int>>;
ViewSpans view_spans(const cv::Mat &fov, cv::Size size);

// The per-cell bounds of one frame: the test the lookup applies to every pixel of a cell, and a box
// of colours around the cell's expected colour that lies wholly inside it (bytes B, G, R low, then B,
// G, R high; empty when too small): 16 pixels in the box are background without the test.
struct CellTest {
    float u[3];   // unit expected colour (white-balanced), B, G, R
    float lo, hi; // bounds of p
    std::uint8_t box[16];
};

class ShadingSegmenter {
public:
    explicit ShadingSegmenter(ShadingModel model, RefineOptions refine = {});
    // Checks the inputs (8-bit colour of the model's size; fov CV_8UC1 of that size or empty),
    // estimates the light, fails when the frame cannot be segmented (most of the field of view is not
    // the sheet's colour, or the light is far outside the training's), then looks up every pixel
    // inside fov and refines the boundary (when refine.enabled). `what` names the frame in messages.
    Expected<ShadingResult> segment(const cv::Mat &bgr, const cv::Mat &fov, const std::string &what = "image") const;
    // The per-cell tests of a frame's light into `tests` (resized to every cell; its storage is
    // reused), for the cells the spans reach (the lookup never reads the others).
    void cell_tests(const FrameLight &light, const ViewSpans &spans, std::vector<CellTest> &tests) const;
    // The per-pixel lookup alone into a preallocated CV_8UC1 `out` (no checks, no refinement).
    void lookup(const cv::Mat &bgr, const cv::Mat &fov, const ViewSpans &spans, const std::vector<CellTest> &tests,
                cv::Mat &out) const;
    const ShadingModel &model() const { return model_; }
    const RefineOptions &refine() const { return refine_; }

private:
    ShadingModel model_;
    RefineOptions refine_;
};

// The per-pixel decision, the definition the lookup's vector form follows operation for operation:
// 255 (foreground) or 0, for colour b, g, r against a cell's test.
std::uint8_t shading_decision(const CellTest &t, float floor2, float cone, int b, int g, int r);

// model.yml version 2 holds this model and the original one (for --method original); see bg_method.hpp.
std::string shading_model_to_yaml(const ShadingModel &m);
Expected<ShadingModel> shading_model_from_yaml(const std::string &text);

} // namespace brace::vision
