// The shading background model: black, white and grey objects under a strong lighting gradient and
// vignetting, shadows that stay background, the vector lookup against its per-pixel definition, the
// model file of both versions, and bad input (frames that disagree, other sizes, other light).
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "brace/bg_method.hpp"
#include "brace/vision.hpp"

using namespace brace::vision;

namespace {

const cv::Size kSize{480, 320};
const cv::Vec3f kSheet{65, 135, 55}; // B, G, R

// Lighting of one frame: brightness 1 +- gradient from the left to the right edge (rotated by `dir`),
// times 1 - vignetting at the corners; channel gains `cast`; then exposure `gain`.
struct Light {
    double gradient = 0.3, dir = 0.0, vignetting = 0.35, gain = 1.0;
    cv::Vec3f cast{1, 1, 1};
};

double light_at(const Light &l, int x, int y) {
    const double cx = (kSize.width - 1) / 2.0, cy = (kSize.height - 1) / 2.0;
    const double u = ((x - cx) * std::cos(l.dir) + (y - cy) * std::sin(l.dir)) / cx;
    const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (cx * cx + cy * cy);
    return l.gain * (1 + l.gradient * u) * (1 - l.vignetting * r2);
}

struct Object {
    cv::Rect box;
    cv::Vec3f bgr;
};

// The three hard colours: a black pen, a white part, a grey part.
const std::vector<Object> kObjects = {
    {{40, 60, 120, 24}, {20, 20, 20}}, {{250, 40, 40, 90}, {235, 235, 235}}, {{300, 200, 130, 40}, {128, 128, 128}}};

// A frame: the sheet (with objects, and a shadow beside each one when `shadows`), lit by `l`, blurred
// like optics, with sensor noise. truth = 255 on the objects.
cv::Mat frame(const Light &l, int seed, const std::vector<Object> &objects, bool shadows, cv::Mat *truth = nullptr,
              cv::Mat *shadow_mask = nullptr) {
    cv::Mat f(kSize, CV_32FC3, cv::Scalar(kSheet[0], kSheet[1], kSheet[2]));
    cv::Mat shade(kSize, CV_32FC1, cv::Scalar(1));
    cv::Mat t = cv::Mat::zeros(kSize, CV_8UC1), sh = cv::Mat::zeros(kSize, CV_8UC1);
    for (const auto &o : objects) {
        if (shadows) {
            const cv::Rect s = (o.box + cv::Point(8, 8)) & cv::Rect({}, kSize);
            shade(s).setTo(0.5); // a hard shadow, half the light
            sh(s).setTo(255);
        }
    }
    for (const auto &o : objects) {
        f(o.box).setTo(cv::Scalar(o.bgr[0], o.bgr[1], o.bgr[2]));
        shade(o.box).setTo(1);
        t(o.box).setTo(255);
    }
    for (int y = 0; y < kSize.height; ++y) {
        for (int x = 0; x < kSize.width; ++x) {
            const float k = static_cast<float>(light_at(l, x, y)) * shade.at<float>(y, x);
            f.at<cv::Vec3f>(y, x) = f.at<cv::Vec3f>(y, x).mul(l.cast) * k;
        }
    }
    cv::GaussianBlur(f, f, {0, 0}, 0.7);
    cv::Mat noise(kSize, CV_32FC3);
    cv::RNG rng(static_cast<std::uint64_t>(seed));
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(1.5));
    cv::Mat out;
    cv::Mat(f + noise).convertTo(out, CV_8UC3);
    if (truth != nullptr)
        *truth = t;
    if (shadow_mask != nullptr)
        *shadow_mask = sh & ~t;
    return out;
}

// Four background frames, the light coming from four sides.
std::vector<TrainingFrame> background(double gain = 1.0) {
    std::vector<TrainingFrame> frames;
    for (int i = 0; i < 4; ++i) {
        Light l;
        l.dir = i * M_PI / 2;
        l.gain = gain;
        frames.push_back({"bg" + std::to_string(i) + ".png", frame(l, 10 + i, {}, false), cv::Mat()});
    }
    return frames;
}

ShadingModel trained() {
    auto t = train_shading_model(background());
    EXPECT_TRUE(t) << t.error;
    return t->model;
}

double recall_in(const cv::Mat &mask, const cv::Rect &r) {
    return cv::countNonZero(mask(r)) / static_cast<double>(r.area());
}

} // namespace

TEST(Shading, finds_black_white_and_grey_objects_under_a_strong_gradient_and_keeps_shadows_background) {
    const ShadingModel m = trained();
    Light l;
    l.dir = 0.4; // lit from another side than any background frame
    cv::Mat truth, shadow;
    const cv::Mat img = frame(l, 3, kObjects, true, &truth, &shadow);
    auto r = ShadingSegmenter(m).segment(img, cv::Mat());
    ASSERT_TRUE(r) << r.error;
    EXPECT_TRUE(r->warnings.empty());
    const MaskScore s = score_mask(r->mask, truth, cv::Mat());
    EXPECT_GT(s.f1(), 0.98) << "precision " << s.precision() << " recall " << s.recall();
    for (const auto &o : kObjects) // black, white, grey: each one found, inside its outline
        EXPECT_GT(recall_in(r->mask, o.box), 0.97) << o.bgr;
    EXPECT_LT(cv::countNonZero(r->mask & shadow), cv::countNonZero(shadow) / 200) << "shadow pixels taken as objects";
}

TEST(Shading, the_original_method_misses_the_black_object_the_shading_model_finds) {
    BgHistogram h;
    for (const auto &f : background())
        ASSERT_TRUE(h.add(f.bgr, cv::Mat()));
    const auto original = fit_bg_model(h, 0);
    ASSERT_TRUE(original);
    cv::Mat truth;
    const cv::Mat img = frame(Light{}, 4, {kObjects[0]}, false, &truth);
    auto o = Segmenter(*original).segment(img, cv::Mat());
    auto s = ShadingSegmenter(trained()).segment(img, cv::Mat());
    ASSERT_TRUE(o && s);
    EXPECT_LT(recall_in(*o, kObjects[0].box), 0.5); // the failure of issue 14
    EXPECT_GT(recall_in(s->mask, kObjects[0].box), 0.97);
}

TEST(Shading, follows_a_colour_cast_and_an_exposure_change_of_the_scene) {
    const ShadingModel m = trained();
    Light l;
    l.cast = {1.1f, 1.0f, 0.9f};
    l.gain = 0.8;
    cv::Mat truth;
    const cv::Mat img = frame(l, 5, kObjects, false, &truth);
    auto r = ShadingSegmenter(m).segment(img, cv::Mat());
    ASSERT_TRUE(r) << r.error;
    EXPECT_NEAR(r->light.white(0) / r->light.white(2), 1.1 / 0.9, 0.03);
    EXPECT_GT(score_mask(r->mask, truth, cv::Mat()).f1(), 0.98);
}

TEST(Shading, vector_lookup_equals_the_per_pixel_definition_for_any_field_of_view) {
    const ShadingModel m = trained();
    const ShadingSegmenter seg(m, RefineOptions{false});
    std::mt19937 gen(7);
    cv::Mat img(kSize, CV_8UC3);
    cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
    const cv::Rect top(0, 0, kSize.width, kSize.height / 2); // a real frame above, random colours below
    frame(Light{}, 6, kObjects, true)(top).copyTo(img(top));
    FrameLight light;
    light.white = {1.05, 0.97, 0.98};
    light.brightness_poly = {0.1, -0.2, 0.05, 0.1, 0, -0.05};
    std::vector<CellTest> tests;
    seg.cell_tests(light, view_spans(cv::Mat(), kSize), tests);
    const float floor2 = static_cast<float>(m.tol.chroma_floor * m.tol.chroma_floor);
    const float cone = static_cast<float>(1 + m.tol.chroma_slope * m.tol.chroma_slope);
    for (int shape = 0; shape < 4; ++shape) {
        cv::Mat fov;
        if (shape > 0) {
            fov = cv::Mat::zeros(kSize, CV_8UC1);
            const int x0 = static_cast<int>(gen() % 40), x1 = kSize.width - static_cast<int>(gen() % 40);
            cv::fillConvexPoly(fov, std::vector<cv::Point>{{x0, 3}, {x1, 11}, {x1 - 17, 300}, {x0 + 5, 310}}, 255);
            if (shape == 3)
                fov(cv::Rect(100, 100, 33, 7)).setTo(0); // a hole
        }
        cv::Mat out(kSize, CV_8UC1, cv::Scalar(77));
        seg.lookup(img, fov, view_spans(fov, kSize), tests, out);
        int wrong = 0;
        for (int y = 0; y < kSize.height; ++y) {
            for (int x = 0; x < kSize.width; ++x) {
                const auto &c = img.at<cv::Vec3b>(y, x);
                const CellTest &t = tests[static_cast<std::size_t>((y / m.cell_px) * m.cols + x / m.cell_px)];
                const bool in = fov.empty() || fov.at<std::uint8_t>(y, x) != 0;
                wrong += out.at<std::uint8_t>(y, x) != (in ? shading_decision(t, floor2, cone, c[0], c[1], c[2]) : 0);
            }
        }
        EXPECT_EQ(wrong, 0) << "fov shape " << shape;
    }
}

TEST(ShadingFile, round_trips_exactly_and_holds_the_original_model_beside_it) {
    BgHistogram h;
    for (const auto &f : background())
        ASSERT_TRUE(h.add(f.bgr, cv::Mat()));
    const BgModelFile file{trained(), *fit_bg_model(h, 0)};
    const std::string text = bg_model_file_to_yaml(file);
    auto back = bg_model_file_from_yaml(text);
    ASSERT_TRUE(back) << back.error;
    ASSERT_TRUE(back->shading);
    EXPECT_EQ(back->version(), 2);
    EXPECT_EQ(back->shading->colour, file.shading->colour);
    EXPECT_EQ(back->shading->tol.chroma_floor, file.shading->tol.chroma_floor);
    EXPECT_EQ(back->shading->gain_max, file.shading->gain_max);
    EXPECT_EQ(back->original.cov, file.original.cov);
    EXPECT_EQ(bg_model_file_to_yaml(*back), text);
    // The colours block is read without YAML when laid out as written; an explicit indentation
    // indicator (the same YAML value) takes the full parse: both give the same model.
    std::string relaid = text;
    relaid.replace(relaid.find("colours: |"), 10, "colours: |2");
    auto full = bg_model_file_from_yaml(relaid);
    ASSERT_TRUE(full) << full.error;
    EXPECT_EQ(full->shading->colour, back->shading->colour);
    EXPECT_EQ(bg_model_file_to_yaml(*full), text);

    std::string corrupt = text;
    const auto at = corrupt.find_first_of("123456789", corrupt.find("colours: |"));
    corrupt[at] = corrupt[at] == '1' ? '2' : '1';
    auto e = bg_model_file_from_yaml(corrupt);
    ASSERT_FALSE(e);
    EXPECT_NE(e.error.find("checksum"), std::string::npos) << e.error;
    EXPECT_FALSE(bg_model_file_from_yaml(text.substr(0, text.size() / 2)));
    std::string v3 = text;
    v3.replace(v3.find("version: 2"), 10, "version: 3");
    e = bg_model_file_from_yaml(v3);
    ASSERT_FALSE(e);
    EXPECT_NE(e.error.find("version 3"), std::string::npos) << e.error;
    EXPECT_NE(e.error.find("retrain it with brace bg train"), std::string::npos) << e.error;
}

TEST(ShadingFile, a_version_1_file_loads_as_the_original_method_and_refuses_shading_saying_how_to_retrain) {
    BgHistogram h;
    for (const auto &f : background())
        ASSERT_TRUE(h.add(f.bgr, cv::Mat()));
    auto v1 = bg_model_file_from_yaml(bg_model_to_yaml(*fit_bg_model(h, 0)));
    ASSERT_TRUE(v1) << v1.error;
    EXPECT_FALSE(v1->shading);
    std::string note;
    auto method = choose_bg_method(*v1, std::nullopt, "old.yml", &note);
    ASSERT_TRUE(method);
    EXPECT_EQ(*method, BgMethod::Original);
    EXPECT_NE(note.find("version-1"), std::string::npos) << note;
    auto refused = choose_bg_method(*v1, BgMethod::Shading, "old.yml", nullptr);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.error.find("retrain it with brace bg train"), std::string::npos) << refused.error;
    EXPECT_NE(refused.error.find("--method original"), std::string::npos) << refused.error;
}

TEST(ShadingBadInput, a_background_frame_from_a_moved_camera_is_refused_by_name) {
    auto frames = background();
    // the camera moved: the table (another colour) now shows along the left of the view
    frames[2].bgr(cv::Rect(0, 0, 40, kSize.height)).setTo(cv::Scalar(150, 168, 178));
    auto t = train_shading_model(frames);
    ASSERT_FALSE(t);
    EXPECT_NE(t.error.find("bg2.png disagrees with the others"), std::string::npos) << t.error;
    EXPECT_NE(t.error.find("the camera moved"), std::string::npos) << t.error;
}

TEST(ShadingBadInput, a_background_frame_under_other_light_is_a_warning_naming_it) {
    auto frames = background();
    Light bright;
    bright.gain = 2.0;
    frames[1].bgr = frame(bright, 20, {}, false);
    auto t = train_shading_model(frames);
    ASSERT_TRUE(t) << t.error;
    ASSERT_EQ(t->warnings.size(), 1u);
    EXPECT_NE(t->warnings[0].find("bg1.png is 1.9"), std::string::npos) << t->warnings[0]; // about 2x
    EXPECT_NE(t->warnings[0].find("x brighter than the median frame"), std::string::npos) << t->warnings[0];
}

TEST(ShadingBadInput, frames_of_another_size_are_refused_naming_the_frame_and_both_sizes) {
    auto frames = background();
    cv::resize(frames[3].bgr, frames[3].bgr, {320, 200});
    auto t = train_shading_model(frames);
    ASSERT_FALSE(t);
    EXPECT_NE(t.error.find("bg3.png is 320x200 but bg0.png is 480x320"), std::string::npos) << t.error;

    cv::Mat small;
    cv::resize(frame(Light{}, 1, kObjects, false), small, {320, 200});
    auto s = ShadingSegmenter(trained()).segment(small, cv::Mat(), "scene.png");
    ASSERT_FALSE(s);
    EXPECT_NE(s.error.find("scene.png is 320x200 (the background model was trained on 480x320 frames)"),
              std::string::npos)
        << s.error;
}

TEST(ShadingBadInput, a_scene_darker_than_any_background_frame_warns_and_far_darker_is_refused) {
    const ShadingModel m = trained();
    Light dim;
    dim.gain = 0.6;
    cv::Mat truth;
    auto r = ShadingSegmenter(m).segment(frame(dim, 8, kObjects, false, &truth), cv::Mat(), "dim.png");
    ASSERT_TRUE(r) << r.error;
    ASSERT_EQ(r->warnings.size(), 1u);
    EXPECT_NE(r->warnings[0].find("dim.png is 1."), std::string::npos) << r->warnings[0];
    EXPECT_NE(r->warnings[0].find("darker than the darkest background frame"), std::string::npos);
    EXPECT_GT(score_mask(r->mask, truth, cv::Mat()).f1(), 0.97); // still the right mask, not an empty one

    Light dark;
    dark.gain = 0.3;
    auto e = ShadingSegmenter(m).segment(frame(dark, 9, kObjects, false), cv::Mat(), "dark.png");
    ASSERT_FALSE(e);
    EXPECT_NE(e.error.find("dark.png is lit 0.2"), std::string::npos) << e.error; // about 0.3 x 0.9
    EXPECT_NE(e.error.find("x the background model's sheet"), std::string::npos) << e.error;
    EXPECT_NE(e.error.find("retrain"), std::string::npos) << e.error;

    Light bright;
    bright.gain = 1.3;
    auto b = ShadingSegmenter(m).segment(frame(bright, 9, kObjects, false), cv::Mat(), "bright.png");
    ASSERT_TRUE(b) << b.error;
    ASSERT_EQ(b->warnings.size(), 1u);
    EXPECT_NE(b->warnings[0].find("brighter than the brightest background frame"), std::string::npos);
}

TEST(ShadingBadInput, a_scene_that_is_not_the_trained_sheet_is_refused_instead_of_a_full_mask) {
    cv::Mat blue_sheet = frame(Light{}, 11, {}, false);
    blue_sheet.forEach<cv::Vec3b>([](cv::Vec3b &p, const int *) { std::swap(p[0], p[1]); }); // a blue sheet
    auto r = ShadingSegmenter(trained()).segment(blue_sheet, cv::Mat(), "blue.png");
    ASSERT_FALSE(r);
    EXPECT_NE(r.error.find("blue.png does not look like the trained background"), std::string::npos) << r.error;
}
