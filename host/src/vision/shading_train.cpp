// Training the shading model from background frames, and checking that the frames agree with each
// other (see brace/shading_model.hpp).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "brace/shading_model.hpp"
#include "message_text.hpp"

namespace brace::vision {
namespace {

// Tolerances from the training frames' own spread. The chromaticity floor is kChromaFactor times the
// distortion that all but kChromaQuantile of a frame's pixels stay within (the median over the
// frames); the slope is fixed (tints and the light's colour grow with brightness). The brightness
// bounds are the training's extreme ratios (all but kAlphaQuantile at each end) times kShadowDepth
// below (no shadow in the frames: a shadow may darken the sheet to this fraction) and kHighlight
// above. Chosen on a generated tuning set (seed 1401, --preset hard, 16 scenes), not on the scenes
// the benchmark reports.
constexpr double kChromaQuantile = 1e-3, kChromaFactor = 3.0, kChromaSlope = 0.06;
constexpr double kAlphaQuantile = 1e-4, kShadowDepth = 0.42, kHighlight = 1.2;
// A frame with more than this fraction of its field of view outside the chromaticity cone disagrees
// with the others (a moved camera shows table where the others show sheet).
constexpr double kDisagreeFraction = 0.005;
// A frame this much brighter or darker than the median frame, or with a channel gain this far from
// the median frame's, was taken under other light: a warning.
constexpr double kBrightnessWarn = 1.5, kWhiteWarn = 0.25;
constexpr int kSampleStep = 2; // every 2nd pixel of every 2nd row for the statistics

std::string frames_problem(const std::vector<TrainingFrame> &frames) {
    if (frames.empty())
        return "no background frames to train on";
    const cv::Size size = frames.front().bgr.size();
    for (const auto &f : frames) {
        if (f.bgr.empty() || f.bgr.type() != CV_8UC3)
            return f.name + " is not 8-bit colour with 3 channels (it has " + std::to_string(f.bgr.channels()) + ")";
        if (f.bgr.size() != size) {
            return f.name + " is " + size_text(f.bgr.size()) + " but " + frames.front().name + " is " +
                   size_text(size) + " (background frames must come from one camera at one resolution)";
        }
        if (!f.fov.empty() && (f.fov.type() != CV_8UC1 || f.fov.size() != size))
            return f.name + ": its field-of-view mask is not a one-channel 8-bit image of size " + size_text(size);
        if (!f.fov.empty() && cv::countNonZero(f.fov) == 0)
            return f.name + ": its field-of-view mask is all 0 (no pixel to learn from)";
    }
    return "";
}

// Mean colour of each cell's field-of-view pixels in one frame; count 0 where there are none.
struct CellMeans {
    std::vector<Eigen::Vector3d> mean;
    std::vector<int> count;
};

CellMeans cell_means(const ShadingModel &m, const TrainingFrame &f) {
    CellMeans cm{std::vector<Eigen::Vector3d>(m.colour.size(), Eigen::Vector3d::Zero()),
                 std::vector<int>(m.colour.size(), 0)};
    for (int y = 0; y < f.bgr.rows; ++y) {
        const std::uint8_t *p = f.bgr.ptr<std::uint8_t>(y);
        const std::uint8_t *v = f.fov.empty() ? nullptr : f.fov.ptr<std::uint8_t>(y);
        const std::size_t row = static_cast<std::size_t>(y / m.cell_px) * m.cols;
        for (int x = 0; x < f.bgr.cols; ++x, p += 3) {
            if (v != nullptr && v[x] == 0)
                continue;
            const std::size_t c = row + static_cast<std::size_t>(x / m.cell_px);
            cm.mean[c] += Eigen::Vector3d(p[0], p[1], p[2]);
            ++cm.count[c];
        }
    }
    for (std::size_t c = 0; c < cm.mean.size(); ++c) {
        if (cm.count[c] > 0)
            cm.mean[c] /= cm.count[c];
    }
    return cm;
}

double median_in_place(std::vector<double> &v) {
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
}

// Each cell's colour: the per-channel median over the frames that saw a quarter of it. Returns which
// cells were seen.
std::vector<bool> median_colours(ShadingModel &m, const std::vector<CellMeans> &per_frame) {
    const int min_count = m.cell_px * m.cell_px / 4;
    std::vector<bool> seen(m.colour.size(), false);
    std::vector<double> ch[3];
    for (std::size_t c = 0; c < m.colour.size(); ++c) {
        for (auto &v : ch)
            v.clear();
        for (const auto &f : per_frame) {
            if (f.count[c] < min_count)
                continue;
            for (int k = 0; k < 3; ++k)
                ch[k].push_back(f.mean[c](k));
        }
        if (ch[0].empty())
            continue;
        for (int k = 0; k < 3; ++k)
            m.colour[c](k) = static_cast<float>(median_in_place(ch[k]));
        seen[c] = true;
    }
    return seen;
}

// Cells no frame saw (outside the field of view) take the mean of their seen neighbours, ring by
// ring, so that a field of view given at segmentation time that reaches a little further still has
// a colour to compare with.
void fill_unseen(ShadingModel &m, std::vector<bool> seen) {
    for (int pass = 0; pass < m.cols + m.rows; ++pass) {
        std::vector<bool> next = seen;
        bool changed = false;
        for (int cy = 0; cy < m.rows; ++cy) {
            for (int cx = 0; cx < m.cols; ++cx) {
                const std::size_t c = static_cast<std::size_t>(cy * m.cols + cx);
                if (seen[c])
                    continue;
                Eigen::Vector3f sum = Eigen::Vector3f::Zero();
                int n = 0;
                const int nx[4] = {cx - 1, cx + 1, cx, cx}, ny[4] = {cy, cy, cy - 1, cy + 1};
                for (int k = 0; k < 4; ++k) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= m.cols || ny[k] >= m.rows)
                        continue;
                    const std::size_t o = static_cast<std::size_t>(ny[k] * m.cols + nx[k]);
                    if (seen[o]) {
                        sum += m.colour[o];
                        ++n;
                    }
                }
                if (n > 0) {
                    m.colour[c] = sum / static_cast<float>(n);
                    next[c] = changed = true;
                }
            }
        }
        seen.swap(next);
        if (!changed)
            break;
    }
}

// Colours in quarters of a level: far below the sensor's noise, and model.yml writes each in at most
// six characters (its reader, yaml-cpp, takes most of the load time by the character).
void quantise_colours(ShadingModel &m) {
    for (auto &c : m.colour)
        c = (c * 4.0f).array().round().matrix() / 4.0f;
}

// Per sampled field-of-view pixel of a frame, under the frame's own light: its brightness ratio to
// the local sheet, its chromaticity distortion d, and d^2 beyond the slope's share of the cone.
struct PixelStats {
    std::vector<double> alpha, distortion, excess2;
};

void frame_stats(const ShadingSegmenter &unit, const TrainingFrame &f, const FrameLight &light, PixelStats &s) {
    const ShadingModel &m = unit.model();
    std::vector<CellTest> tests; // with alpha_lo = 1: lo is the local sheet brightness
    unit.cell_tests(light, view_spans(f.fov, f.bgr.size()), tests);
    const double slope2 = kChromaSlope * kChromaSlope;
    for (int y = 0; y < f.bgr.rows; y += kSampleStep) {
        const std::uint8_t *p = f.bgr.ptr<std::uint8_t>(y);
        const std::uint8_t *v = f.fov.empty() ? nullptr : f.fov.ptr<std::uint8_t>(y);
        const CellTest *cells = tests.data() + static_cast<std::size_t>(y / m.cell_px) * m.cols;
        for (int x = 0; x < f.bgr.cols; x += kSampleStep) {
            if (v != nullptr && v[x] == 0)
                continue;
            const CellTest &t = cells[x / m.cell_px];
            const double b = p[3 * x], g = p[3 * x + 1], r = p[3 * x + 2];
            const double pr = t.u[0] * b + t.u[1] * g + t.u[2] * r;
            const double d2 = std::max(0.0, b * b + g * g + r * r - pr * pr);
            s.alpha.push_back(pr / t.lo);
            s.distortion.push_back(std::sqrt(d2));
            s.excess2.push_back(d2 - slope2 * pr * pr);
        }
    }
}

double quantile(std::vector<double> v, double q) {
    auto at = v.begin() + static_cast<std::ptrdiff_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), at, v.end());
    return *at;
}

double fraction_outside_cone(const PixelStats &s, double floor) {
    std::size_t n = 0;
    for (double e : s.excess2)
        n += e > floor * floor;
    return s.excess2.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(s.excess2.size());
}

// Warnings for frames lit unlike the others: brighter or darker than the median frame, or by light
// of another colour.
std::vector<std::string> lighting_warnings(const std::vector<TrainingFrame> &frames,
                                           const std::vector<FrameLight> &lights) {
    std::vector<double> gains, white[3];
    for (const auto &l : lights) {
        gains.push_back(l.gain);
        for (int k = 0; k < 3; ++k)
            white[k].push_back(l.white(k));
    }
    const double g_med = median_in_place(gains);
    const Eigen::Vector3d w_med(median_in_place(white[0]), median_in_place(white[1]), median_in_place(white[2]));
    std::vector<std::string> out;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const double ratio = lights[i].gain / g_med;
        if (ratio > kBrightnessWarn || ratio < 1 / kBrightnessWarn) {
            out.push_back("background frame " + frames[i].name + " is " + fixed(ratio > 1 ? ratio : 1 / ratio, 2) +
                          "x " + (ratio > 1 ? "brighter" : "darker") +
                          " than the median frame (the light changed); the model covers both, but check "
                          "that scenes are lit like one of them");
        }
        const Eigen::Vector3d rel = lights[i].white.cwiseQuotient(w_med);
        if ((rel.array() - 1).abs().maxCoeff() > kWhiteWarn) {
            out.push_back("background frame " + frames[i].name + " was taken under light of another colour (B, G, R " +
                          fixed(rel(0), 2) + " " + fixed(rel(1), 2) + " " + fixed(rel(2), 2) +
                          " of the median frame's); the model follows the light's colour, but check the lamps");
        }
    }
    return out;
}

// The chromaticity floor of one frame: kChromaFactor times its distortion quantile.
double frame_floor(const PixelStats &s) {
    return kChromaFactor * quantile(s.distortion, 1 - kChromaQuantile);
}

// "" when every frame agrees with the model, else the error for the frame that disagrees most.
std::string disagreement(const std::vector<TrainingFrame> &frames, const std::vector<PixelStats> &stats,
                         const std::vector<FrameLight> &lights, double floor) {
    std::size_t worst = 0;
    double worst_fraction = -1;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const double f = std::max(fraction_outside_cone(stats[i], floor), 1 - lights[i].matching);
        if (f > worst_fraction) {
            worst_fraction = f;
            worst = i;
        }
    }
    if (worst_fraction <= kDisagreeFraction)
        return "";
    return "background frame " + frames[worst].name + " disagrees with the others (" + fixed(100 * worst_fraction, 1) +
           "% of its field of view has another colour than theirs, at most " + fixed(100 * kDisagreeFraction, 1) +
           "% may: the camera moved, or something lay on the sheet); retake it with the camera as it is for the "
           "scenes, or leave it out";
}

// The tolerances from the frames' statistics under their own light, then the agreement check.
Expected<TrainedShading> fit_tolerances(ShadingModel m, const std::vector<TrainingFrame> &frames) {
    using R = Expected<TrainedShading>;
    ShadingModel unit_model = m;
    unit_model.tol = {1.0, 1.0, 0.0, kChromaSlope};
    const ShadingSegmenter unit(unit_model, RefineOptions{false});
    std::vector<FrameLight> lights;
    std::vector<PixelStats> stats(frames.size());
    PixelStats all;
    std::vector<double> floors, gains;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        lights.push_back(estimate_light(m, frames[i].bgr, frames[i].fov));
        frame_stats(unit, frames[i], lights[i], stats[i]);
        if (stats[i].alpha.empty())
            return R::fail(frames[i].name + ": its field of view holds no sampled pixel (too thin a mask)");
        all.alpha.insert(all.alpha.end(), stats[i].alpha.begin(), stats[i].alpha.end());
        floors.push_back(frame_floor(stats[i]));
        gains.push_back(lights[i].gain);
    }
    m.tol.chroma_slope = kChromaSlope;
    m.tol.chroma_floor = median_in_place(floors); // one disagreeing frame cannot widen it
    m.tol.alpha_lo = kShadowDepth * quantile(all.alpha, kAlphaQuantile);
    m.tol.alpha_hi = kHighlight * quantile(all.alpha, 1 - kAlphaQuantile);
    m.gain_min = *std::min_element(gains.begin(), gains.end());
    m.gain_max = *std::max_element(gains.begin(), gains.end());
    if (const auto why = disagreement(frames, stats, lights, m.tol.chroma_floor); !why.empty())
        return R::fail(why);
    return R::ok(TrainedShading{std::move(m), lighting_warnings(frames, lights)});
}

} // namespace

Expected<TrainedShading> train_shading_model(const std::vector<TrainingFrame> &frames) {
    using R = Expected<TrainedShading>;
    if (const auto why = frames_problem(frames); !why.empty())
        return R::fail(why);
    ShadingModel m;
    m.image_size = frames.front().bgr.size();
    m.cols = (m.image_size.width + m.cell_px - 1) / m.cell_px;
    m.rows = (m.image_size.height + m.cell_px - 1) / m.cell_px;
    m.colour.assign(static_cast<std::size_t>(m.cols * m.rows), Eigen::Vector3f::Zero());
    m.frames = static_cast<int>(frames.size());
    std::vector<CellMeans> per_frame;
    for (const auto &f : frames) {
        per_frame.push_back(cell_means(m, f));
        for (int c : per_frame.back().count)
            m.pixels += static_cast<std::uint64_t>(c);
    }
    const auto seen = median_colours(m, per_frame);
    if (std::none_of(seen.begin(), seen.end(), [](bool s) { return s; }))
        return R::fail("no cell of the field of view has enough training pixels (the masks are nearly empty)");
    fill_unseen(m, seen);
    quantise_colours(m);
    return fit_tolerances(std::move(m), frames);
}

} // namespace brace::vision
