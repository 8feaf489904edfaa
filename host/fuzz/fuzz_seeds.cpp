// brace-fuzz-seeds OUT: writes the seed corpora of the host fuzz targets to OUT/<target>/<name>.
// Seeds are what the loaders really read: copies of data/ files (the arm model, a scene and its spec,
// the bundled model's range file, the first lines of the bundled datasets) and files made by the
// writers brace itself uses (background models, two calibrations, a
// small grasp model trained on bundled data, plan_t messages as brace-send-plan encodes them).
// Generated at build time, never committed.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "brace/bg_model.hpp"
#include "brace/calib.hpp"
#include "brace/daemon.hpp"
#include "brace/learn.hpp"

namespace fs = std::filesystem;
using namespace brace;

namespace {

fs::path g_out;

void put(const std::string &target, const std::string &name, const std::string &bytes) {
    const fs::path dir = g_out / target;
    fs::create_directories(dir);
    std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
    f << bytes;
    if (!f)
        throw std::runtime_error("cannot write " + (dir / name).string());
}

std::string slurp(const fs::path &p) {
    std::ifstream f(p, std::ios::binary);
    if (!f)
        throw std::runtime_error("cannot read " + p.string());
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

std::string first_lines(const std::string &text, int n) {
    size_t at = 0;
    for (int i = 0; i < n && at != std::string::npos; ++i)
        at = text.find('\n', at + 1);
    return at == std::string::npos ? text : text.substr(0, at + 1);
}

void bg_models() {
    // A model as brace bg train writes it: a Gaussian with a full covariance and per-channel marginals
    // (a bell of counts around the mean), written by the real writer so the checksum is right.
    for (int bins : {8, 32}) {
        vision::BgModel m;
        m.bins = bins;
        m.mean << 96.5, 131.25, 118.0;
        m.cov << 40.0, 12.5, 8.0, 12.5, 52.0, 10.0, 8.0, 10.0, 47.5;
        m.pixels = 576;
        m.threshold = bins == 8 ? 0.01 : 3.5e-4;
        m.threshold_auto = bins != 8;
        for (int c = 0; c < 3; ++c) {
            for (int b = 0; b < bins; ++b) {
                const double centre = (b + 0.5) * 256.0 / bins, z = (centre - m.mean(c)) / 7.0;
                m.marginals[c].push_back(std::floor(576.0 * std::exp(-0.5 * z * z) * 256.0 / bins / 17.5));
            }
        }
        put("bg_model", "model_bins" + std::to_string(bins) + ".yml", vision::bg_model_to_yaml(m));
    }
}

void calibrations() {
    std::array<calib::PointPair, 4> corners;
    const double img[4][2] = {{145.2, 674.7}, {1112.9, 690.3}, {1098.4, 108.6}, {160.1, 95.2}};
    const double tab[4][2] = {{0, 0}, {520, 0}, {520, 310}, {0, 310}};
    for (int i = 0; i < 4; ++i)
        corners[i] = {{img[i][0], img[i][1]}, {tab[i][0], tab[i][1]}};
    std::string pairs = R"({"version": 1, "pairs": [)";
    for (int i = 0; i < 5; ++i) {
        const int k = i % 4; // the quad, then one held-out pair inside it
        const double u = i < 4 ? img[k][0] : 620.5, v = i < 4 ? img[k][1] : 390.25;
        const double x = i < 4 ? tab[k][0] : 260.0, y = i < 4 ? tab[k][1] : 155.0;
        pairs += std::string(i ? ", " : "") + R"({"image_px": [)" + std::to_string(u) + ", " + std::to_string(v) +
                 R"(], "table_mm": [)" + std::to_string(x) + ", " + std::to_string(y) + "]}";
    }
    put("calib_pairs", "five_pairs.json", pairs + "]}\n");
    for (auto method : {calib::Method::Homography, calib::Method::Bilinear}) {
        auto c = calib::Calibration::fit(corners, method);
        if (!c)
            throw std::runtime_error("calibration fit: " + c.error);
        put("calib", std::string(calib::method_name(method)) + ".yml",
            calib::calibration_to_yaml(*c, calib::Reprojection{2, 0.4, 0.6, 0.8, 1.1}));
    }
}

void grasp_models(const fs::path &root) {
    const std::string svm = slurp(root / "data/grasps/bundled.svm");
    const std::string ext = slurp(root / "data/grasps/bundled_extended.svm");
    put("libsvm_dataset", "bundled_head.svm", first_lines(svm, 40));
    put("libsvm_dataset", "bundled_extended_head.svm", first_lines(ext, 20));
    const std::string range = slurp(root / "data/grasps/bundled.model.range");
    put("svm_range", "bundled.model.range", range);
    auto d = learn::parse_libsvm(first_lines(svm, 60), "bundled.svm");
    if (!d)
        throw std::runtime_error(d.error);
    const learn::Model m = learn::Model::train(*d, learn::SvmParams{8.0, 0.125});
    const fs::path tmp = g_out / "tmp-model";
    fs::create_directories(tmp);
    m.save((tmp / "m").string(), R"({"samples": 60})");
    const std::string model = slurp(tmp / "m"), mrange = slurp(tmp / "m.range"), meta = slurp(tmp / "m.json");
    fs::remove_all(tmp);
    put("svm_model", "small_with_meta", model + '\0' + mrange + '\0' + meta);
    put("svm_model", "small_no_meta", model + '\0' + mrange);
    put("svm_range", "small.range", mrange);
}

std::string encoded(const brace::plan_t &p) {
    std::string buf(static_cast<size_t>(p.getEncodedSize()), '\0');
    if (p.encode(buf.data(), 0, static_cast<int>(buf.size())) < 0)
        throw std::runtime_error("plan_t encode");
    return buf;
}

void plans(const fs::path &root) {
    const auto arm = arm::load_arm_file((root / "data/arm/pincher.yaml").string());
    if (!arm)
        throw std::runtime_error(arm.error);
    brace::plan_t p{};
    p.utime = 1700000000000000;
    p.plan_id = 17;
    p.name = "pen into cap";
    p.num_joints = static_cast<int32_t>(arm->joints.size());
    for (const auto &j : arm->joints)
        p.joint_names.push_back(j.name);
    const char *steps[] = {"approach", "grasp", "slide"};
    for (int i = 0; i < 3; ++i) {
        brace::segment_t s{};
        s.utime = p.utime;
        s.segment_id = i;
        s.plan_id = 17;
        s.num_joints = static_cast<int8_t>(p.num_joints);
        for (int j = 0; j < p.num_joints; ++j) {
            s.position[j] = 0.1f * static_cast<float>(i + j) - 0.2f;
            s.max_velocity[j] = i == 1 ? 0.0f : 1.5f; // 0 = the arm's limit
            s.max_acceleration[j] = 5.0f;
            s.max_jerk[j] = i == 2 ? 0.0f : 50.0f;
        }
        s.min_duration = 0.5f * static_cast<float>(i);
        p.segments.push_back(s);
        p.step_names.push_back(steps[i]);
        p.step_first_segment.push_back(i);
    }
    p.num_segments = 3;
    p.num_steps = 3;
    put("plan", "three_segments", encoded(p));
    p.segments.resize(1);
    p.num_segments = 1;
    p.step_names.clear();
    p.step_first_segment.clear();
    p.num_steps = 0;
    p.joint_names.assign(static_cast<size_t>(p.num_joints), ""); // unnamed joints are not checked
    put("plan", "one_segment_unnamed", encoded(p));
}

void copies(const fs::path &root) {
    const std::string arm = slurp(root / "data/arm/pincher.yaml");
    put("arm_model", "pincher.yaml", arm);
    put("arm_file", "pincher.yaml", arm);
    put("spec", "demo_spec.json", slurp(root / "data/scenes/demo/spec.json"));
    put("spec", "scene_spec.yaml",
        "version: 1\nscene: ../scenes/s011\ninserted: 2\nreceiving: 3\nobstacle: 1\nassembly: 0\n"
        "point_pairs:\n  - {inserted: [281.6, 151.7], receiving: [351.3, 169.5]}\n"
        "  - {inserted: [283.8, 143.0], receiving: [353.6, 160.8]}\narm_base: {x: 260, y: -60, theta: 0.1}\n");
    put("spec", "components_spec.json",
        R"({"version": 1, "components": "components.json", "inserted": 1, "receiving": 2})");
    put("scene", "s011_scene.json", slurp(root / "data/scenes/s011/scene.json"));
    // brace segment's components.json: a square of 12 samples (kept) and a 5-sample one (too few: dropped)
    std::string comps = R"({"version": 1, "components": [{"id": 1, "obstacle": false, "contour_table_mm": [)";
    const double sq[12][2] = {{0, 0},   {10, 0},  {20, 0},  {30, 0}, {30, 10}, {30, 20},
                              {30, 30}, {20, 30}, {10, 30}, {0, 30}, {0, 20},  {0, 10}};
    for (int i = 0; i < 12; ++i)
        comps += (i ? ", [" : "[") + std::to_string(sq[i][0] + 100) + ", " + std::to_string(sq[i][1] + 50) + "]";
    comps += R"(]}, {"id": 2, "obstacle": true, "contour_table_mm": [[0, 0], [5, 0], [5, 5], [0, 5], [0, 2]]}]})";
    put("components", "two_components.json", comps);
}

} // namespace

int main(int argc, char **argv) {
    if (argc != 2 || std::string(argv[1]) == "--help") {
        std::cerr << "usage: brace-fuzz-seeds OUT_DIR (writes OUT_DIR/<target>/<seed>)\n";
        return argc == 2 ? 0 : 2;
    }
    g_out = argv[1];
    try {
        const fs::path root = BRACE_ROOT;
        bg_models();
        calibrations();
        grasp_models(root);
        plans(root);
        copies(root);
    } catch (const std::exception &e) {
        std::cerr << "brace: error: cannot write the fuzz seeds (" << e.what() << "); run from a full checkout\n";
        return 1;
    }
    return 0;
}
