// brace-bench-vision: brace's background model against OpenCV MOG2 and KNN on the bundled scenes
// (mask F1 against the ground truth, time per frame on one core, all in one run), components +
// contours time, the memory bandwidth context, and the calibration error of both methods against
// the scenes' true camera mapping. Prints one Markdown table.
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
  * mask F1 (inside each scene's field of view; mean and worst) for brace (with its boundary
    refinement, the default, and without it: the per-pixel lookup alone), OpenCV MOG2 and KNN, all
    trained on the same background frames, MOG2/KNN then applied with learning rate 0
    (shadow pixels, 127, count as background);
  * time per frame on one core (cv::setNumThreads(1)) for each, in the same run; brace's lookup is
    the median of N repeats per scene (default 20), its refinement is timed on its own;
  * components + contours + normals per frame;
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
    std::vector<cv::Mat> bg;
    for (const auto &f : frames)
        bg.push_back(need(vision::read_colour_image(f, bg_fov.size()), f));
    std::vector<fs::path> dirs;
    for (const auto &e : fs::directory_iterator(root)) {
        if (e.is_directory() && e.path().filename().string().rfind("s", 0) == 0 && fs::exists(e.path() / "mask.png")) {
            dirs.push_back(e.path());
        }
    }
    std::sort(dirs.begin(), dirs.end());
    if (dirs.empty()) {
        std::fprintf(stderr, "brace-bench-vision: error: no scenes in %s; run the scene generator\n", root.c_str());
        return 1;
    }
    std::vector<Scene> scenes;
    for (const auto &d : dirs)
        scenes.push_back(load_scene(d));

    // Training, the same frames for all three.
    auto t0 = Clock::now();
    vision::BgHistogram hist;
    for (const auto &f : bg)
        need(hist.add(f, bg_fov), "training");
    const vision::BgModel model = need(vision::fit_bg_model(hist, 0), "training");
    const double brace_train_ms = ms_since(t0);
    const vision::Segmenter seg(model);
    auto mog2 = cv::createBackgroundSubtractorMOG2(static_cast<int>(bg.size()), 16, true);
    auto knn = cv::createBackgroundSubtractorKNN(static_cast<int>(bg.size()), 400, true);
    cv::Mat scratch;
    for (const auto &f : bg) {
        mog2->apply(f, scratch, -1);
        knn->apply(f, scratch, -1);
    }

    Stats sb, sr, sm, sk;
    std::vector<double> comp_ms, brace_all, refine_all;
    std::size_t comps_total = 0;
    for (const auto &s : scenes) {
        cv::Mat out(s.image.size(), CV_8UC1);
        std::vector<double> times;
        for (int r = 0; r < repeat; ++r) {
            t0 = Clock::now();
            seg.segment_into(s.image, s.fov, out);
            times.push_back(ms_since(t0));
        }
        sb.ms.push_back(median(times));
        brace_all.insert(brace_all.end(), times.begin(), times.end());
        sb.f1.push_back(vision::score_mask(out, s.truth, s.fov).f1());
        cv::Mat refined;
        times.clear();
        for (int r = 0; r < std::max(1, repeat / 4); ++r) {
            refined = out.clone();
            t0 = Clock::now();
            vision::refine_mask(s.image, s.fov, refined, seg.refine());
            times.push_back(ms_since(t0));
        }
        sr.ms.push_back(median(times));
        refine_all.insert(refine_all.end(), times.begin(), times.end());
        sr.f1.push_back(vision::score_mask(refined, s.truth, s.fov).f1());
        t0 = Clock::now();
        auto comps = vision::find_components(refined, vision::ComponentOptions{});
        comp_ms.push_back(ms_since(t0));
        comps_total += comps ? comps->size() : 0;

        cv::Mat m;
        t0 = Clock::now();
        mog2->apply(s.image, m, 0);
        sm.ms.push_back(ms_since(t0));
        sm.f1.push_back(vision::score_mask(fg_of(m, s.fov), s.truth, s.fov).f1());
        t0 = Clock::now();
        knn->apply(s.image, m, 0);
        sk.ms.push_back(ms_since(t0));
        sk.f1.push_back(vision::score_mask(fg_of(m, s.fov), s.truth, s.fov).f1());
    }

    // Memory bandwidth context: brace reads 1 B of fov and writes 1 B per pixel, and reads 3 B of colour
    // per pixel between each row's first and last field-of-view pixel (the mean over the scenes).
    const cv::Size sz = scenes.front().image.size();
    const double px = static_cast<double>(sz.area());
    double span_px = 0;
    for (const auto &s : scenes) {
        for (int y = 0; y < s.fov.rows; ++y) {
            const auto [a, b] = vision::nonzero_span(s.fov.ptr<std::uint8_t>(y), s.fov.cols);
            span_px += b - a;
        }
    }
    span_px /= static_cast<double>(scenes.size());
    const double bytes = 2.0 * px + 3.0 * span_px;
    std::vector<char> big_src(static_cast<std::size_t>(bytes)), big_dst(static_cast<std::size_t>(bytes));
    std::memset(big_src.data(), 1, big_src.size());
    std::vector<double> copy_ms;
    for (int r = 0; r < 50; ++r) {
        t0 = Clock::now();
        std::memcpy(big_dst.data(), big_src.data(), big_src.size() / 2); // read + write = bytes touched
        copy_ms.push_back(ms_since(t0));
    }
    const double brace_ms = median(brace_all);
    const double copy = median(copy_ms);

    // Calibration against each scene's true mapping, on a grid over the sheet.
    struct CalErr {
        double rms = 0, max = 0;
        int n = 0;
    };
    CalErr ce[2];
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

    const double mog2_ms = median(sm.ms), knn_ms = median(sk.ms);
    std::printf(
        "vision benchmark: %zu scenes (%dx%d), %zu background frames, one core; brace %d bins, auto threshold %.3g "
        "(Mahalanobis %.2f), trained in %.0f ms\n\n",
        scenes.size(), sz.width, sz.height, bg.size(), model.bins, model.threshold,
        vision::BgModel::distance_of(model.threshold), brace_train_ms);
    std::printf("| metric | brace | MOG2 | KNN | target |\n|---|---|---|---|---|\n");
    std::printf("| mask F1, mean | %.4f (lookup alone, --no-refine: %.4f) | %.4f | %.4f | brace >= 0.99 |\n",
                sr.mean_f1(), sb.mean_f1(), sm.mean_f1(), sk.mean_f1());
    std::printf("| mask F1, worst scene | %.4f (lookup alone: %.4f) | %.4f | %.4f | |\n", sr.worst_f1(), sb.worst_f1(),
                sm.worst_f1(), sk.worst_f1());
    const double brace_total = brace_ms + median(refine_all);
    std::printf("| time per frame (median), ms | lookup %.3f + refinement %.2f = %.2f (sum of the medians) | %.2f | "
                "%.2f | brace <= 1 ms |\n",
                brace_ms, median(refine_all), brace_total, mog2_ms, knn_ms);
    std::printf(
        "| speed-up of brace (lookup; lookup + refinement) | 1 | %.0fx; %.0fx | %.0fx; %.0fx | >= 10x vs MOG2 |\n",
        mog2_ms / brace_ms, mog2_ms / brace_total, knn_ms / brace_ms, knn_ms / brace_total);
    std::printf("| components + contours + normals per frame (median), ms | %.2f (%.1f components/scene) | | | |\n",
                median(comp_ms), static_cast<double>(comps_total) / static_cast<double>(scenes.size()));
    std::printf("| bytes touched per frame / time | %.2f MB / %.3f ms = %.1f GB/s | | | memcpy of the same bytes: %.3f "
                "ms = %.1f GB/s |\n",
                bytes / 1e6, brace_ms, bytes / (brace_ms * 1e6), copy, bytes / (copy * 1e6));
    std::printf("| calibration error vs true mapping, bilinear | rms %.3f mm, max %.3f mm | | | |\n", ce[0].rms,
                ce[0].max);
    std::printf("| calibration error vs true mapping, homography | rms %.2g mm, max %.2g mm | | | |\n", ce[1].rms,
                ce[1].max);
    return 0;
}
