// brace-bench-vision: brace's background models (shading, the default, and the original Gaussian)
// against OpenCV MOG2 and KNN on a scene set (mask F1 against the ground truth, time per frame on one
// core and where it goes, all in one run), components + contours time, the memory bandwidth context,
// and the calibration error of both methods against the scenes' true camera mapping. Prints one
// Markdown table.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/video/background_segm.hpp>
#include <string>
#include <vector>

#include "brace/bg_method.hpp"
#include "brace/calib.hpp"
#include "brace/scene_files.hpp"
#include "brace/vision.hpp"

namespace fs = std::filesystem;
using namespace brace;
using Clock = std::chrono::steady_clock;

namespace {

const char *kHelp = R"(usage: brace-bench-vision [--scenes DIR] [--repeat N]

Benchmarks brace's vision on the scenes in DIR (default data/scenes: background/[0-9]*.png with
background/fov.png for training, s*/ with image.png or image.jpg, fov.png, mask.png and scene.json):
  * mask F1 (inside each scene's field of view; mean and worst) for brace's shading model (the
    default) and its original Gaussian (--method original), each with its boundary refinement (the
    default) and without it (the per-pixel lookup alone), OpenCV MOG2 and KNN, all trained on the same
    background frames, MOG2/KNN then applied with learning rate 0 (shadow pixels, 127, count as
    background);
  * time per frame on one core (cv::setNumThreads(1)) for each, in the same run, and where brace's
    goes: the shading model's light estimate, per-cell tests (with the field of view's row spans) and
    lookup, the original's lookup, each the median of N repeats per scene (default 20); the
    refinement of each mask timed on its own;
  * components + contours + normals per frame (the median of N/4 repeats per scene);
  * bytes touched per frame by brace's lookup (fov and mask everywhere, colour inside each row's
    field-of-view span) / its time, beside a memcpy of the same bytes;
  * calibration: both methods fitted to the 4 sheet corners of each scene, their error against the
    scene's true homography on a grid of table points.
)";

double ms_since(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

template <class T>
T need(Expected<T> e, const std::string &what) {
    if (!e) {
        std::fprintf(stderr, "brace-bench-vision: error: %s (%s)\n", what.c_str(), e.error.c_str());
        std::exit(1);
    }
    return std::move(*e.value);
}

struct Stats {
    std::vector<double> f1, ms;
    double mean_f1() const {
        double s = 0;
        for (double v : f1)
            s += v;
        return f1.empty() ? 0 : s / static_cast<double>(f1.size());
    }
    double worst_f1() const { return f1.empty() ? 0 : *std::min_element(f1.begin(), f1.end()); }
};

struct Scene {
    std::string name;
    cv::Mat image, fov, truth;
    Eigen::Matrix3d table_to_image;
    std::array<calib::PointPair, 4> corners;
};

Scene load_scene(const fs::path &d) {
    Scene s;
    s.name = d.filename().string();
    s.image = need(vision::read_colour_image(scene_image_path(d)), s.name);
    s.fov = need(vision::read_mask((d / "fov.png").string(), s.image.size()), s.name);
    s.truth = need(vision::read_mask((d / "mask.png").string(), s.image.size(), false), s.name);
    std::ifstream in(d / "scene.json");
    const auto j = nlohmann::json::parse(in);
    const auto &cam = j.at("camera");
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
            s.table_to_image(r, c) = cam.at("homography_table_to_image").at(r).at(c).get<double>();
    }
    for (int i = 0; i < 4; ++i) {
        const auto &p = cam.at("correspondences").at(i);
        s.corners[i].image_px = {p.at("image_px").at(0).get<double>(), p.at("image_px").at(1).get<double>()};
        s.corners[i].table_mm = {p.at("table_mm").at(0).get<double>(), p.at("table_mm").at(1).get<double>()};
    }
    return s;
}

cv::Mat fg_of(const cv::Mat &subtractor_out, const cv::Mat &fov) {
    cv::Mat fg = subtractor_out == 255; // 127 = shadow: background
    fg.setTo(0, fov == 0);
    return fg;
}

// One brace method's figures: F1 of the lookup alone and refined, the times of its stages.
struct MethodStats {
    Stats raw, refined;
    std::vector<double> light, tests, lookup, refine; // ms, every repeat
};

// Times f() `n` times into `into` (and returns nothing: f keeps its own result).
template <class F>
void timed(int n, std::vector<double> &into, F &&f) {
    for (int r = 0; r < n; ++r) {
        const auto t0 = Clock::now();
        f();
        into.push_back(ms_since(t0));
    }
}

// The refinement of `raw` timed, its F1 and the refined mask.
cv::Mat refine_timed(const Scene &s, const cv::Mat &raw, const vision::RefineOptions &opt, int n, MethodStats &m) {
    cv::Mat refined;
    for (int r = 0; r < std::max(1, n / 4); ++r) {
        refined = raw.clone();
        const auto t0 = Clock::now();
        vision::refine_mask(s.image, s.fov, refined, opt);
        m.refine.push_back(ms_since(t0));
    }
    m.refined.f1.push_back(vision::score_mask(refined, s.truth, s.fov).f1());
    return refined;
}

void bench_original(const vision::Segmenter &seg, const Scene &s, int n, MethodStats &m) {
    cv::Mat out(s.image.size(), CV_8UC1);
    timed(n, m.lookup, [&] { seg.segment_into(s.image, s.fov, out); });
    m.raw.f1.push_back(vision::score_mask(out, s.truth, s.fov).f1());
    refine_timed(s, out, seg.refine(), n, m);
}

// The shading model's stages as ShadingSegmenter::segment runs them; returns the refined mask.
cv::Mat bench_shading(const vision::ShadingSegmenter &seg, const Scene &s, int n, MethodStats &m) {
    vision::FrameLight light;
    std::vector<vision::CellTest> tests;
    vision::ViewSpans spans;
    cv::Mat out(s.image.size(), CV_8UC1);
    timed(n, m.light, [&] { light = vision::estimate_light(seg.model(), s.image, s.fov); });
    timed(n, m.tests, [&] {
        spans = vision::view_spans(s.fov, s.image.size());
        seg.cell_tests(light, spans, tests);
    });
    timed(n, m.lookup, [&] { seg.lookup(s.image, s.fov, spans, tests, out); });
    m.raw.f1.push_back(vision::score_mask(out, s.truth, s.fov).f1());
    return refine_timed(s, out, seg.refine(), n, m);
}

struct Peers {
    Stats mog2, knn;
};

void bench_peers(cv::BackgroundSubtractor &mog2, cv::BackgroundSubtractor &knn, const Scene &s, Peers &p) {
    cv::Mat m;
    auto t0 = Clock::now();
    mog2.apply(s.image, m, 0);
    p.mog2.ms.push_back(ms_since(t0));
    p.mog2.f1.push_back(vision::score_mask(fg_of(m, s.fov), s.truth, s.fov).f1());
    t0 = Clock::now();
    knn.apply(s.image, m, 0);
    p.knn.ms.push_back(ms_since(t0));
    p.knn.f1.push_back(vision::score_mask(fg_of(m, s.fov), s.truth, s.fov).f1());
}

std::vector<Scene> load_scenes(const fs::path &root) {
    std::vector<fs::path> dirs;
    for (const auto &e : fs::directory_iterator(root)) {
        if (e.is_directory() && e.path().filename().string().rfind("s", 0) == 0 && fs::exists(e.path() / "mask.png")) {
            dirs.push_back(e.path());
        }
    }
    std::sort(dirs.begin(), dirs.end());
    if (dirs.empty()) {
        std::fprintf(stderr, "brace-bench-vision: error: no scenes in %s; run the scene generator\n", root.c_str());
        std::exit(1);
    }
    std::vector<Scene> scenes;
    for (const auto &d : dirs)
        scenes.push_back(load_scene(d));
    return scenes;
}

// Memory bandwidth context: brace reads 1 B of fov and writes 1 B per pixel, and reads 3 B of colour
// per pixel between each row's first and last field-of-view pixel (the mean over the scenes); a
// memcpy of as many bytes (read + write) for comparison. Returns {bytes, memcpy ms}.
std::pair<double, double> bandwidth(const std::vector<Scene> &scenes) {
    const cv::Size sz = scenes.front().image.size();
    double span_px = 0;
    for (const auto &s : scenes) {
        for (int y = 0; y < s.fov.rows; ++y) {
            const auto [a, b] = vision::nonzero_span(s.fov.ptr<std::uint8_t>(y), s.fov.cols);
            span_px += b - a;
        }
    }
    span_px /= static_cast<double>(scenes.size());
    const double bytes = 2.0 * static_cast<double>(sz.area()) + 3.0 * span_px;
    std::vector<char> big_src(static_cast<std::size_t>(bytes)), big_dst(static_cast<std::size_t>(bytes));
    std::memset(big_src.data(), 1, big_src.size());
    std::vector<double> copy_ms;
    timed(50, copy_ms, [&] { std::memcpy(big_dst.data(), big_src.data(), big_src.size() / 2); });
    return {bytes, median(copy_ms)};
}

struct CalErr {
    double rms = 0, max = 0;
    int n = 0;
};

// Calibration against each scene's true mapping, on a grid over the sheet: bilinear, homography.
std::array<CalErr, 2> calibration_errors(const std::vector<Scene> &scenes) {
    std::array<CalErr, 2> ce;
    for (const auto &s : scenes) {
        for (int k = 0; k < 2; ++k) {
            const auto method = k == 0 ? calib::Method::Bilinear : calib::Method::Homography;
            const calib::Calibration c = need(calib::Calibration::fit(s.corners, method), s.name);
            for (double x = 0; x <= 520; x += 20) {
                for (double y = 0; y <= 340; y += 20) {
                    const Eigen::Vector2d img = (s.table_to_image * Eigen::Vector3d(x, y, 1)).hnormalized();
                    const auto t = need(c.to_table(img), s.name);
                    const double e = (t.point - Eigen::Vector2d(x, y)).norm();
                    ce[k].rms += e * e;
                    ce[k].max = std::max(ce[k].max, e);
                    ++ce[k].n;
                }
            }
        }
    }
    for (auto &c : ce)
        c.rms = std::sqrt(c.rms / c.n);
    return ce;
}

struct Results {
    MethodStats shading, original;
    Peers peers;
    std::vector<double> comp_ms;
    std::size_t comps_total = 0;
};

void print_table(const std::vector<Scene> &scenes, std::size_t frames, const vision::BgModel &orig,
                 const vision::ShadingModel &shading, double train_ms, const Results &r) {
    const cv::Size sz = scenes.front().image.size();
    const MethodStats &sh = r.shading, &og = r.original;
    std::printf("vision benchmark: %zu scenes (%dx%d), %zu background frames, one core; brace trained in %.0f ms: "
                "shading %dx%d cells (floor %.1f, brightness %.2f..%.2f), original %d bins, auto threshold %.3g "
                "(Mahalanobis %.2f)\n\n",
                scenes.size(), sz.width, sz.height, frames, train_ms, shading.cols, shading.rows,
                shading.tol.chroma_floor, shading.tol.alpha_lo, shading.tol.alpha_hi, orig.bins, orig.threshold,
                vision::BgModel::distance_of(orig.threshold));
    std::printf("| metric | brace shading (default) | brace original (--method original) | MOG2 | KNN | target |\n"
                "|---|---|---|---|---|---|\n");
    std::printf("| mask F1, mean | %.4f (lookup alone: %.4f) | %.4f (lookup alone: %.4f) | %.4f | %.4f | >= 0.99 |\n",
                sh.refined.mean_f1(), sh.raw.mean_f1(), og.refined.mean_f1(), og.raw.mean_f1(), r.peers.mog2.mean_f1(),
                r.peers.knn.mean_f1());
    std::printf(
        "| mask F1, worst scene | %.4f (lookup alone: %.4f) | %.4f (lookup alone: %.4f) | %.4f | %.4f | >= 0.97 "
        "|\n",
        sh.refined.worst_f1(), sh.raw.worst_f1(), og.refined.worst_f1(), og.raw.worst_f1(), r.peers.mog2.worst_f1(),
        r.peers.knn.worst_f1());
    const double sh_total = median(sh.light) + median(sh.tests) + median(sh.lookup) + median(sh.refine);
    const double og_total = median(og.lookup) + median(og.refine);
    const double mog2_ms = median(r.peers.mog2.ms), knn_ms = median(r.peers.knn.ms);
    std::printf("| segmentation per frame incl. refinement (sum of the medians), ms | %.2f = light %.3f + cell tests "
                "%.3f + lookup %.3f + refinement %.3f | %.2f = lookup %.3f + refinement %.3f | %.2f | %.2f | <= 0.6 "
                "|\n",
                sh_total, median(sh.light), median(sh.tests), median(sh.lookup), median(sh.refine), og_total,
                median(og.lookup), median(og.refine), mog2_ms, knn_ms);
    std::printf("| speed-up of brace incl. refinement vs MOG2 | %.0fx | %.0fx | 1 | | >= 10x |\n", mog2_ms / sh_total,
                mog2_ms / og_total);
    std::printf("| components + contours + normals per frame (median), ms | %.2f (%.1f components/scene, shading "
                "masks) | | | | |\n",
                median(r.comp_ms), static_cast<double>(r.comps_total) / static_cast<double>(scenes.size()));
    const auto [bytes, copy] = bandwidth(scenes);
    std::printf("| bytes touched per frame by the lookup / time | %.2f MB / %.3f ms = %.1f GB/s | %.2f MB / %.3f ms = "
                "%.1f GB/s | | | memcpy of the same bytes: %.3f ms = %.1f GB/s |\n",
                bytes / 1e6, median(sh.lookup), bytes / (median(sh.lookup) * 1e6), bytes / 1e6, median(og.lookup),
                bytes / (median(og.lookup) * 1e6), copy, bytes / (copy * 1e6));
    const auto ce = calibration_errors(scenes);
    std::printf("| calibration error vs true mapping, bilinear | rms %.3f mm, max %.3f mm | | | | |\n", ce[0].rms,
                ce[0].max);
    std::printf("| calibration error vs true mapping, homography | rms %.2g mm, max %.2g mm | | | | |\n", ce[1].rms,
                ce[1].max);
}

} // namespace

int main(int argc, char **argv) {
    fs::path root = fs::path(BRACE_ROOT) / "data" / "scenes";
    int repeat = 20;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kHelp, stdout);
            return 0;
        } else if (a == "--scenes" && i + 1 < argc) {
            root = argv[++i];
        } else if (a == "--repeat" && i + 1 < argc) {
            repeat = std::max(1, std::atoi(argv[++i]));
        } else {
            std::fprintf(stderr, "brace-bench-vision: error: unknown argument '%s'; see --help\n", a.c_str());
            return 2;
        }
    }
    cv::setNumThreads(1);
    const auto frames = need(vision::expand_glob((root / "background" / "[0-9]*.png").string()), "background frames");
    const cv::Mat bg_fov = need(vision::read_mask((root / "background" / "fov.png").string()), "background fov");
    std::vector<vision::TrainingFrame> bg;
    for (const auto &f : frames)
        bg.push_back({f, need(vision::read_colour_image(f, bg_fov.size()), f), bg_fov});
    const std::vector<Scene> scenes = load_scenes(root);

    // Training, the same frames for every method.
    auto t0 = Clock::now();
    vision::BgHistogram hist;
    for (const auto &f : bg)
        need(hist.add(f.bgr, f.fov), "training");
    const vision::BgModel model = need(vision::fit_bg_model(hist, 0), "training");
    const vision::ShadingSegmenter shading(need(vision::train_shading_model(bg), "training").model);
    const double train_ms = ms_since(t0);
    const vision::Segmenter seg(model);
    auto mog2 = cv::createBackgroundSubtractorMOG2(static_cast<int>(bg.size()), 16, true);
    auto knn = cv::createBackgroundSubtractorKNN(static_cast<int>(bg.size()), 400, true);
    cv::Mat scratch;
    for (const auto &f : bg) {
        mog2->apply(f.bgr, scratch, -1);
        knn->apply(f.bgr, scratch, -1);
    }

    Results r;
    for (const auto &s : scenes) {
        bench_original(seg, s, repeat, r.original);
        const cv::Mat refined = bench_shading(shading, s, repeat, r.shading);
        // timed as often as the refinement: a single sample per scene was at the machine's mercy
        Expected<std::vector<vision::Component>> comps = Expected<std::vector<vision::Component>>::fail("");
        timed(std::max(1, repeat / 4), r.comp_ms,
              [&] { comps = vision::find_components(refined, vision::ComponentOptions{}); });
        r.comps_total += comps ? comps->size() : 0;
        bench_peers(*mog2, *knn, s, r.peers);
    }
    print_table(scenes, bg.size(), model, shading.model(), train_ms, r);
    return 0;
}
