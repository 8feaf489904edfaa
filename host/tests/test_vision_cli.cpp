// The vision and calibration commands as a user runs them: outputs, bad input (clear error, exit
// code, no output file), and the viewer's clicks arriving on LCM.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "brace/click_t.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kBrace = std::string(BRACE_ROOT) + "/host/build/brace";

struct CmdResult {
    int code;
    std::string out, err;
};

std::string slurp(const fs::path &p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

class Cli : public ::testing::Test {
protected:
    fs::path dir;
    void SetUp() override {
        dir = fs::temp_directory_path() / ("brace_vision_cli_" + std::to_string(::getpid()) + "_" +
                                           ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir);
        fs::create_directories(dir);
    }
    void TearDown() override { fs::remove_all(dir); }
    fs::path at(const std::string &name) const { return dir / name; }

    CmdResult run(const std::string &args) const {
        const std::string cmd = kBrace + " " + args + " >" + at("stdout").string() + " 2>" + at("stderr").string();
        const int st = std::system(cmd.c_str());
        return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(at("stdout")), slurp(at("stderr"))};
    }
    // Background frames, a scene with two objects and its truth, and a fov mask.
    void write_images() const {
        cv::RNG rng(5);
        for (int i = 0; i < 3; ++i) {
            cv::Mat f(120, 160, CV_8UC3);
            rng.fill(f, cv::RNG::NORMAL, cv::Scalar(60, 135, 55), cv::Scalar(3, 3, 3));
            cv::imwrite(at("bg" + std::to_string(i) + ".png").string(), f);
        }
        cv::Mat s(120, 160, CV_8UC3);
        rng.fill(s, cv::RNG::NORMAL, cv::Scalar(60, 135, 55), cv::Scalar(3, 3, 3));
        cv::circle(s, {50, 60}, 20, cv::Scalar(30, 30, 220), cv::FILLED);
        cv::rectangle(s, cv::Rect(100, 20, 30, 60), cv::Scalar(220, 90, 30), cv::FILLED);
        cv::imwrite(at("scene.png").string(), s);
        cv::imwrite(at("fov.png").string(), cv::Mat(120, 160, CV_8UC1, cv::Scalar(255)));
        cv::imwrite(at("empty.png").string(), cv::Mat::zeros(120, 160, CV_8UC1));
        cv::imwrite(at("small.png").string(), cv::Mat(50, 50, CV_8UC1, cv::Scalar(255)));
        cv::Mat grey(120, 160, CV_8UC1, cv::Scalar(100));
        cv::imwrite(at("grey.png").string(), grey);
        std::ofstream(at("junk.png")) << "not a png";
    }
    void expect_clean_failure(const CmdResult &r, int code, const std::string &what, const fs::path &output) const {
        EXPECT_EQ(r.code, code) << r.err;
        EXPECT_EQ(r.err.rfind("brace: error: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(output)) << output;
        for (const auto &e : fs::directory_iterator(dir))
            EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos);
    }
};

const char *kPairs = R"({"version": 1, "pairs": [
  {"image_px": [100, 700], "table_mm": [0, 0]}, {"image_px": [1100, 690], "table_mm": [500, 0]},
  {"image_px": [1110, 60], "table_mm": [500, 320]}, {"image_px": [110, 50], "table_mm": [0, 320]},
  {"image_px": [605, 375], "table_mm": [250, 160]}]})";

} // namespace

TEST_F(Cli, bg_train_segment_and_components_produce_the_documented_files) {
    write_images();
    CmdResult r = run("bg train --images '" + at("bg*.png").string() + "' --masks " + at("fov.png").string() + " -o " +
                      at("model.yml").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(slurp(at("model.yml")).find("version: 2"), std::string::npos);
    EXPECT_NE(slurp(at("model.yml")).find("methods: [shading, original]"), std::string::npos);
    r = run("bg show " + at("model.yml").string() + " -o " + at("model.png").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_FALSE(cv::imread(at("model.png").string()).empty());
    r = run("segment --model " + at("model.yml").string() + " " + at("scene.png").string() + " --fov " +
            at("fov.png").string() + " -o " + at("mask.png").string() + " --components " + at("c.json").string() +
            " --overlay " + at("ov.png").string());
    ASSERT_EQ(r.code, 0) << r.err;
    const cv::Mat mask = cv::imread(at("mask.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(mask.type(), CV_8UC1);
    EXPECT_EQ(mask.at<std::uint8_t>(60, 50), 255);
    EXPECT_EQ(mask.at<std::uint8_t>(100, 10), 0);
    const std::string json = slurp(at("c.json"));
    EXPECT_NE(json.find("\"version\":1"), std::string::npos);
    EXPECT_NE(json.find("\"id\":2"), std::string::npos);
    EXPECT_EQ(json.find("\"id\":3"), std::string::npos);
    EXPECT_TRUE(fs::exists(at("ov.png")));
}

TEST_F(Cli, segment_refines_blurred_edges_by_default_and_no_refine_gives_the_per_pixel_test) {
    write_images();
    ASSERT_EQ(run("bg train --images '" + at("bg*.png").string() + "' -o " + at("model.yml").string()).code, 0);
    cv::Mat soft = cv::imread(at("scene.png").string());
    cv::GaussianBlur(soft, soft, cv::Size(0, 0), 1.2);
    cv::imwrite(at("soft.png").string(), soft);
    const std::string base = "segment --model " + at("model.yml").string() + " " + at("soft.png").string() + " -o ";
    ASSERT_EQ(run(base + at("refined.png").string()).code, 0);
    ASSERT_EQ(run(base + at("raw.png").string() + " --no-refine").code, 0);
    const cv::Mat refined = cv::imread(at("refined.png").string(), cv::IMREAD_UNCHANGED);
    const cv::Mat raw = cv::imread(at("raw.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(refined.size(), raw.size());
    // The disc (r 20) and the 30 x 60 rectangle cover 1257 + 1800 px; the per-pixel test takes in the
    // blurred rim, the refinement keeps the pixels at least half covered.
    const double truth = 3.14159265 * 20 * 20 + 30 * 60;
    EXPECT_GT(cv::countNonZero(raw), truth + 150);
    EXPECT_NEAR(cv::countNonZero(refined), truth, 60);
    EXPECT_NE(run("segment --help").out.find("--no-refine"), std::string::npos);
}

TEST_F(Cli, bad_images_masks_and_models_fail_clearly_without_output) {
    write_images();
    const std::string out = at("model.yml").string();
    auto train = [&](const std::string &images, const std::string &extra) {
        return run("bg train --images '" + at(images).string() + "' -o " + out + " " + extra);
    };
    expect_clean_failure(train("nothing*.png", ""), 1, "no files match", out);
    expect_clean_failure(train("junk.png", ""), 1, "cannot decode", out);
    expect_clean_failure(train("grey.png", ""), 1, "channels", out);
    expect_clean_failure(train("bg*.png", "--masks " + at("empty.png").string()), 1, "empty", out);
    expect_clean_failure(train("bg*.png", "--masks " + at("small.png").string()), 1, "50x50", out);
    expect_clean_failure(train("bg*.png", "--bins 0"), 2, "bins", out);
    expect_clean_failure(train("bg*.png", "--threshold 1.5"), 2, "threshold", out);

    ASSERT_EQ(train("bg*.png", "").code, 0);
    const std::string model = slurp(out);
    const std::string mask = at("mask.png").string();
    auto segment = [&](const std::string &model_path, const std::string &image, const std::string &extra) {
        return run("segment --model " + model_path + " " + at(image).string() + " -o " + mask + " " + extra);
    };
    expect_clean_failure(segment(out, "grey.png", ""), 1, "channels", mask);
    expect_clean_failure(segment(out, "missing.png", ""), 1, "cannot read", mask);
    expect_clean_failure(segment(out, "scene.png", "--fov " + at("small.png").string()), 1, "50x50", mask);
    expect_clean_failure(segment(out, "scene.png", "--fov " + at("empty.png").string()), 1, "empty", mask);
    std::ofstream(at("trunc.yml")) << model.substr(0, model.size() / 2);
    expect_clean_failure(segment(at("trunc.yml").string(), "scene.png", ""), 1, "trunc.yml", mask);
    std::string v9 = model;
    v9.replace(v9.find("version: 2"), 10, "version: 9");
    std::ofstream(at("v9.yml")) << v9;
    expect_clean_failure(segment(at("v9.yml").string(), "scene.png", ""), 1, "version 9", mask);
    std::string corrupt = model;
    const auto px = corrupt.find("pixels: ") + 8;
    corrupt[px] = corrupt[px] == '1' ? '2' : '1';
    std::ofstream(at("corrupt.yml")) << corrupt;
    expect_clean_failure(segment(at("corrupt.yml").string(), "scene.png", ""), 1, "checksum", mask);
    expect_clean_failure(segment(out, "scene.png", "--min-area-mm2 10"), 2, "--calib", mask);
    expect_clean_failure(run("segment --model " + out + " -o " + mask), 2, "IMAGE", mask);
}

TEST_F(Cli, calib_fit_and_map_round_trip_and_report_held_out_error) {
    std::ofstream(at("pairs.json")) << kPairs;
    for (const std::string method : {"bilinear", "homography"}) {
        const std::string cal = at(method + ".yml").string();
        CmdResult r = run("calib fit --pairs " + at("pairs.json").string() + " --method " + method + " -o " + cal);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("held-out 1 pairs"), std::string::npos) << r.out;
        r = run("calib map " + cal + " 100 700");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_EQ(r.out, "0.0000 0.0000\n");
        r = run("calib map " + cal + " --inverse 500 320");
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_EQ(r.out, "1110.0000 60.0000\n");
        r = run("calib map " + cal + " -50 900");
        EXPECT_EQ(r.code, 0);
        EXPECT_NE(r.err.find("outside the calibration quad"), std::string::npos);
    }
}

TEST_F(Cli, degenerate_or_malformed_calibration_pairs_fail_without_output) {
    const std::string cal = at("c.yml").string();
    auto fit = [&](const std::string &json, const std::string &method = "homography") {
        std::ofstream(at("p.json")) << json;
        return run("calib fit --pairs " + at("p.json").string() + " --method " + method + " -o " + cal);
    };
    const std::string repeated = R"({"version": 1, "pairs": [
      {"image_px": [0, 0], "table_mm": [0, 0]}, {"image_px": [0, 0], "table_mm": [1, 0]},
      {"image_px": [1, 1], "table_mm": [1, 1]}, {"image_px": [0, 1], "table_mm": [0, 1]}]})";
    const std::string collinear = R"({"version": 1, "pairs": [
      {"image_px": [0, 0], "table_mm": [0, 0]}, {"image_px": [1, 0], "table_mm": [1, 0]},
      {"image_px": [2, 0], "table_mm": [1, 1]}, {"image_px": [0, 1], "table_mm": [0, 1]}]})";
    for (const std::string m : {"bilinear", "homography"}) {
        expect_clean_failure(fit(repeated, m), 1, "same point", cal);
        expect_clean_failure(fit(collinear, m), 1, "collinear", cal);
    }
    expect_clean_failure(fit("{\"version\": 1, \"pairs\": ["), 1, "not JSON", cal);
    expect_clean_failure(fit(R"({"version": 1, "pairs": []})"), 1, "needs 4", cal);
    expect_clean_failure(fit(kPairs, "affine"), 2, "unknown calibration method", cal);
    expect_clean_failure(run("calib map " + at("none.yml").string() + " 1 2"), 1, "cannot read", at("none.yml"));
}

TEST_F(Cli, viewer_publishes_given_clicks_to_brace_clicks_on_lcm) {
    write_images();
    const std::string url = "udpm://239.255.76.67:7693?ttl=0";
    lcm::LCM lc(url);
    ASSERT_TRUE(lc.good());
    std::vector<brace::click_t> got;
    struct Handler {
        std::vector<brace::click_t> *got;
        void on(const lcm::ReceiveBuffer *, const std::string &, const brace::click_t *m) { got->push_back(*m); }
    } h{&got};
    lc.subscribe("BRACE_CLICKS", &Handler::on, &h);
    CmdResult r = run("viewer --images '" + at("bg*.png").string() +
                      "' --click 12.5,40 --click 3,4 --key g --lcm-url '" + url + "'");
    ASSERT_EQ(r.code, 0) << r.err;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (got.size() < 6 && std::chrono::steady_clock::now() < until)
        lc.handleTimeout(100);
    ASSERT_EQ(got.size(), 6u); // 3 images x 2 clicks
    EXPECT_EQ(got[0].u, 12.5);
    EXPECT_EQ(got[0].v, 40);
    EXPECT_EQ(got[0].image_width, 160);
    EXPECT_EQ(got[0].image_height, 120);
    EXPECT_EQ(got[0].button, 1);
    EXPECT_EQ(got[0].key, "g");
    EXPECT_EQ(got[0].source, at("bg0.png").string());
    EXPECT_EQ(got[5].source, at("bg2.png").string());
    EXPECT_GT(got[0].utime, 1600000000000000LL);

    r = run("viewer --images '" + at("bg*.png").string() + "' --click 500,4 --lcm-url '" + url + "'");
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find("outside"), std::string::npos) << r.err;
    r = run("viewer --click 1,1");
    EXPECT_EQ(r.code, 2);
}

TEST_F(Cli, method_original_writes_a_version_1_file_that_segments_as_before_and_refuses_shading) {
    write_images();
    const std::string v1 = at("v1.yml").string(), v2 = at("v2.yml").string(), mask = at("mask.png").string();
    ASSERT_EQ(run("bg train --method original --images '" + at("bg*.png").string() + "' -o " + v1).code, 0);
    ASSERT_EQ(run("bg train --images '" + at("bg*.png").string() + "' -o " + v2).code, 0);
    EXPECT_NE(slurp(v1).find("version: 1"), std::string::npos);
    const std::string scene = " " + at("scene.png").string() + " -o ";
    // a version-1 file segments with the original method, saying so
    CmdResult r = run("segment --model " + v1 + scene + mask);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("brace: note: " + v1 + " is a version-1 background model"), std::string::npos) << r.err;
    const cv::Mat from_v1 = cv::imread(mask, cv::IMREAD_UNCHANGED);
    // ... and the same original model in a version-2 file gives the same mask
    ASSERT_EQ(run("segment --method original --model " + v2 + scene + at("m2.png").string()).code, 0);
    EXPECT_EQ(cv::countNonZero(from_v1 != cv::imread(at("m2.png").string(), cv::IMREAD_UNCHANGED)), 0);
    fs::remove(mask);
    expect_clean_failure(run("segment --method shading --model " + v1 + scene + mask), 1,
                         "retrain it with brace bg train", mask);
    expect_clean_failure(run("segment --model " + v2 + scene + mask + " --threshold 0.5"), 2, "--method original",
                         mask);
    expect_clean_failure(run("segment --method gaussian --model " + v2 + scene + mask), 2, "shading or original", mask);
    EXPECT_NE(run("bg train --help").out.find("--method M"), std::string::npos);
}

TEST_F(Cli, bad_background_frames_and_scenes_are_named_with_what_differs) {
    write_images();
    const std::string out = at("model.yml").string(), mask = at("mask.png").string();
    // the camera moved before one frame: the table shows along its left edge
    cv::Mat moved = cv::imread(at("bg1.png").string());
    moved(cv::Rect(0, 0, 30, moved.rows)).setTo(cv::Scalar(150, 168, 178));
    cv::imwrite(at("bg1.png").string(), moved);
    expect_clean_failure(run("bg train --images '" + at("bg*.png").string() + "' -o " + out), 1,
                         "bg1.png disagrees with the others", out);
    cv::imwrite(at("bg1.png").string(), cv::imread(at("bg0.png").string()));
    cv::Mat big;
    cv::resize(cv::imread(at("bg2.png").string()), big, {320, 240});
    cv::imwrite(at("bg2.png").string(), big);
    expect_clean_failure(run("bg train --images '" + at("bg*.png").string() + "' -o " + out), 1,
                         "bg2.png is 320x240 but", out);
    cv::imwrite(at("bg2.png").string(), cv::imread(at("bg0.png").string()));
    ASSERT_EQ(run("bg train --images '" + at("bg*.png").string() + "' -o " + out).code, 0);

    cv::imwrite(at("big.png").string(), big);
    expect_clean_failure(run("segment --model " + out + " " + at("big.png").string() + " -o " + mask), 1,
                         "big.png is 320x240 (the background model was trained on 160x120 frames)", mask);
    cv::Mat dim = cv::imread(at("scene.png").string());
    dim.convertTo(dim, CV_8UC3, 0.7);
    cv::imwrite(at("dim.png").string(), dim);
    CmdResult r = run("segment --model " + out + " " + at("dim.png").string() + " -o " + mask);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("brace: warning: " + at("dim.png").string() + " is 1."), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("darker than the darkest background frame"), std::string::npos) << r.err;
    EXPECT_EQ(cv::imread(mask, cv::IMREAD_UNCHANGED).at<std::uint8_t>(60, 50), 255); // still found
}
