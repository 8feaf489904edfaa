// Vision: background model fit, the foreground table, segmentation quality, files, components,
// contours and normals; on synthetic images and, when present, the bundled scenes.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>

#include "brace/assembly.hpp"
#include "brace/scene_files.hpp"
#include "brace/vision.hpp"

using namespace brace::vision;
namespace fs = std::filesystem;

namespace {

// A noisy green sheet (BGR), as the camera sees the empty table.
cv::Mat green_sheet(int seed, cv::Size size = {320, 200}) {
    cv::Mat img(size, CV_8UC3);
    cv::Mat noise(size, CV_32FC3);
    cv::RNG rng(static_cast<std::uint64_t>(seed));
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar(60, 135, 55), cv::Scalar(3, 4, 3));
    noise.convertTo(img, CV_8UC3);
    return img;
}

// The sheet with coloured rectangles; truth = 255 on them.
cv::Mat scene(int seed, cv::Mat &truth) {
    cv::Mat img = green_sheet(seed);
    truth = cv::Mat::zeros(img.size(), CV_8UC1);
    const std::vector<std::pair<cv::Rect, cv::Scalar>> objs = {
        {{20, 30, 60, 25}, {40, 40, 200}}, {{150, 100, 30, 70}, {200, 80, 40}}, {{230, 20, 50, 50}, {200, 200, 200}}};
    for (const auto &[r, c] : objs) {
        img(r).setTo(c);
        truth(r).setTo(255);
    }
    return img;
}

BgModel trained(int bins = 32, double threshold = 0) {
    BgHistogram h(bins);
    for (int i = 0; i < 4; ++i)
        EXPECT_TRUE(h.add(green_sheet(100 + i), cv::Mat()));
    auto m = fit_bg_model(h, threshold);
    EXPECT_TRUE(m) << m.error;
    return *m;
}

cv::Mat disc_mask(cv::Size size, cv::Point c, int r) {
    cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
    cv::circle(m, c, r, 255, cv::FILLED);
    return m;
}

const fs::path kScenes = fs::path(BRACE_ROOT) / "data" / "scenes";

} // namespace

TEST(BgModel, gaussian_fit_recovers_mean_and_full_covariance_of_sampled_colours) {
    const Eigen::Vector3d mean(70, 140, 60);
    Eigen::Matrix3d l;
    l << 6, 0, 0, 4, 8, 0, -1, 2, 5;
    const Eigen::Matrix3d cov = l * l.transpose();
    std::mt19937 rng(1);
    std::normal_distribution<double> n;
    cv::Mat img(400, 500, CV_8UC3);
    for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) {
            const Eigen::Vector3d v = mean + l * Eigen::Vector3d(n(rng), n(rng), n(rng));
            for (int c = 0; c < 3; ++c)
                img.at<cv::Vec3b>(y, x)[c] = cv::saturate_cast<std::uint8_t>(std::floor(v(c)));
        }
    }
    BgHistogram h(64);
    ASSERT_TRUE(h.add(img, cv::Mat()));
    auto m = fit_bg_model(h, 0.01);
    ASSERT_TRUE(m) << m.error;
    // The model reads an 8-bit value v as the interval [v, v + 1), which undoes the floor().
    EXPECT_LT((m->mean - mean).norm(), 0.3);
    EXPECT_LT((m->cov - cov).cwiseAbs().maxCoeff(), 0.06 * cov.cwiseAbs().maxCoeff()) << m->cov;
    EXPECT_EQ(m->pixels, 200000u);
    double sum = 0;
    for (double c : m->marginals[1])
        sum += c;
    EXPECT_EQ(sum, 200000.0);
}

TEST(BgModel, masked_pixels_are_the_only_ones_counted_and_empty_inputs_fail) {
    BgHistogram h(32);
    cv::Mat img = green_sheet(1);
    cv::Mat mask = cv::Mat::zeros(img.size(), CV_8UC1);
    mask(cv::Rect(0, 0, 10, 10)).setTo(255);
    auto n = h.add(img, mask);
    ASSERT_TRUE(n);
    EXPECT_EQ(*n, 100u);
    EXPECT_FALSE(h.add(img, cv::Mat::zeros(img.size(), CV_8UC1)));     // empty mask
    EXPECT_FALSE(h.add(img, cv::Mat::zeros(cv::Size(5, 5), CV_8UC1))); // wrong size
    cv::Mat grey;
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
    EXPECT_FALSE(h.add(grey, cv::Mat())); // wrong channel count
    auto none = fit_bg_model(BgHistogram(32), 0.1);
    ASSERT_FALSE(none);
    EXPECT_NE(none.error.find("no training pixels"), std::string::npos);
}

TEST(Segmenter, table_lookup_equals_the_gaussian_value_test_for_every_colour_and_bin_count) {
    RefineOptions lookup_only;
    lookup_only.enabled = false;
    for (int bins : {32, 20, 7}) {
        const BgModel m = trained(bins, 0.02);
        const Segmenter s(m, m.threshold, lookup_only);
        cv::Mat img(64, 1024, CV_8UC3);
        cv::randu(img, 0, 256);
        auto out = s.segment(img, cv::Mat());
        ASSERT_TRUE(out);
        for (int y = 0; y < img.rows; ++y) {
            for (int x = 0; x < img.cols; ++x) {
                const auto p = img.at<cv::Vec3b>(y, x);
                const bool fg = m.value(m.bin_of(p[0]), m.bin_of(p[1]), m.bin_of(p[2])) < 0.02;
                ASSERT_EQ(out->at<std::uint8_t>(y, x), fg ? 255 : 0) << bins << " bins at " << x << "," << y;
            }
        }
    }
}

// The lookup skips each row outside its first and last field-of-view pixel: with fields of view of
// every shape (empty rows, full rows, holes and gaps inside a row, a single pixel, spans shorter than the
// 16-pixel vector step, a view into a larger image) the result is still, pixel for pixel, the table
// decision inside the field of view and 0 outside.
TEST(Segmenter, lookup_inside_any_field_of_view_shape_equals_the_per_pixel_definition) {
    RefineOptions lookup_only;
    lookup_only.enabled = false;
    for (int bins : {32, 20}) {
        const BgModel m = trained(bins, 0.02);
        const Segmenter s(m, m.threshold, lookup_only);
        cv::Mat big(90, 1100, CV_8UC3), big_fov(90, 1100, CV_8UC1, cv::Scalar(0));
        cv::randu(big, 0, 256);
        cv::RNG rng(bins);
        for (int y = 0; y < big.rows; ++y) {
            const int kind = y % 6;
            std::uint8_t *f = big_fov.ptr<std::uint8_t>(y);
            if (kind == 1)
                std::fill(f, f + big.cols, 255); // full row
            if (kind == 2)
                f[rng.uniform(0, big.cols)] = 255; // one pixel
            if (kind == 3) {                       // a span shorter than 16
                const int a = rng.uniform(0, big.cols - 12);
                std::fill(f + a, f + a + rng.uniform(1, 12), 255);
            }
            if (kind >= 4) { // spans with gaps
                for (int x = rng.uniform(0, 40); x < big.cols; x += rng.uniform(1, 90))
                    f[x] = static_cast<std::uint8_t>(rng.uniform(1, 256));
            }
        }
        for (const cv::Rect r : {cv::Rect(0, 0, 1100, 90), cv::Rect(37, 5, 1001, 80)}) { // whole, and a view
            const cv::Mat img = big(r), fov = big_fov(r);
            auto out = s.segment(img, fov);
            ASSERT_TRUE(out);
            for (int y = 0; y < img.rows; ++y) {
                for (int x = 0; x < img.cols; ++x) {
                    const auto p = img.at<cv::Vec3b>(y, x);
                    const bool fg = fov.at<std::uint8_t>(y, x) != 0 &&
                                    m.value(m.bin_of(p[0]), m.bin_of(p[1]), m.bin_of(p[2])) < 0.02;
                    ASSERT_EQ(out->at<std::uint8_t>(y, x), fg ? 255 : 0)
                        << bins << " bins at " << x << "," << y << " of " << r;
                }
            }
        }
    }
}

TEST(Segmenter, finds_coloured_objects_on_a_noisy_sheet_with_f1_above_0_99) {
    const BgModel m = trained();
    EXPECT_TRUE(m.threshold_auto);
    cv::Mat truth;
    const cv::Mat img = scene(7, truth);
    auto mask = Segmenter(m).segment(img, cv::Mat());
    ASSERT_TRUE(mask);
    const MaskScore s = score_mask(*mask, truth, cv::Mat());
    EXPECT_GT(s.f1(), 0.99) << "precision " << s.precision() << " recall " << s.recall();
    // The background frames themselves are (almost) all background.
    auto bg = Segmenter(m).segment(green_sheet(55), cv::Mat());
    EXPECT_LT(cv::countNonZero(*bg), 10);
}

TEST(Segmenter, outside_the_field_of_view_is_background_and_bad_fov_fails) {
    const BgModel m = trained();
    cv::Mat truth;
    const cv::Mat img = scene(8, truth);
    cv::Mat fov = cv::Mat::zeros(img.size(), CV_8UC1);
    fov(cv::Rect(0, 0, 100, 200)).setTo(255); // only the first rectangle is inside
    auto mask = Segmenter(m).segment(img, fov);
    ASSERT_TRUE(mask);
    EXPECT_EQ(cv::countNonZero((*mask)(cv::Rect(100, 0, 220, 200))), 0);
    EXPECT_GT(cv::countNonZero((*mask)(cv::Rect(20, 30, 60, 25))), 1400);
    EXPECT_FALSE(Segmenter(m).segment(img, cv::Mat::zeros(10, 10, CV_8UC1)));
    EXPECT_FALSE(Segmenter(m).segment(img, cv::Mat::zeros(img.size(), CV_8UC3)));
    cv::Mat bgra;
    cv::cvtColor(img, bgra, cv::COLOR_BGR2BGRA);
    EXPECT_FALSE(Segmenter(m).segment(bgra, cv::Mat()));
}

namespace {

// A tilted rectangle (convex: four half-planes n.p <= d) on a green sheet with a lighting gradient,
// drawn with its exact area coverage (16 x 16 samples per pixel), a soft shadow on the sheet beside
// its lower edge, then blurred (sigma 1.1 px, the renderer's optics + ISP), noise, 8 bits.
struct EdgeScene {
    cv::Mat image;                         // BGR
    std::array<Eigen::Vector3d, 4> planes; // (nx, ny, d): inside when nx u + ny v <= d
    std::array<Eigen::Vector2d, 4> corners;
    // Signed distance of a pixel centre from the outline: > 0 inside (exact for a convex polygon);
    // outside, a lower bound of the distance (the largest violated plane).
    double signed_distance(double u, double v) const {
        double inside = 1e9, outside = -1e9;
        for (const auto &p : planes) {
            const double m = p[2] - (p[0] * u + p[1] * v);
            inside = std::min(inside, m);
            outside = std::max(outside, -m);
        }
        return inside >= 0 ? inside : -outside;
    }
};

cv::Vec3d sheet_colour(double u, double brightness) {
    return cv::Vec3d(60, 135, 55) * brightness * (0.9 + 0.2 * u / 200.0);
}

EdgeScene edge_scene(std::uint64_t seed) {
    EdgeScene s;
    const double a = 0.3, cu = 100.3, cv_ = 80.6, hw = 45.0, hh = 22.0;
    const Eigen::Vector2d ax(std::cos(a), std::sin(a)), ay(-std::sin(a), std::cos(a)), c(cu, cv_);
    s.planes = {Eigen::Vector3d(ax.x(), ax.y(), ax.dot(c) + hw), Eigen::Vector3d(-ax.x(), -ax.y(), -ax.dot(c) + hw),
                Eigen::Vector3d(ay.x(), ay.y(), ay.dot(c) + hh), Eigen::Vector3d(-ay.x(), -ay.y(), -ay.dot(c) + hh)};
    s.corners = {c + hw * ax + hh * ay, c + hw * ax - hh * ay, c - hw * ax + hh * ay, c - hw * ax - hh * ay};
    const cv::Vec3d object(40, 40, 200);
    cv::Mat f(160, 200, CV_64FC3);
    const int n = 16;
    for (int v = 0; v < f.rows; ++v) {
        for (int u = 0; u < f.cols; ++u) {
            int in = 0;
            for (int j = 0; j < n; ++j) {
                for (int i = 0; i < n; ++i) {
                    in += s.signed_distance(u - 0.5 + (i + 0.5) / n, v - 0.5 + (j + 0.5) / n) > 0 ? 1 : 0;
                }
            }
            const double alpha = static_cast<double>(in) / (n * n);
            // the shadow: the sheet 35 % darker 1..6 px beyond the lower edge (ay side), soft
            const double below = (ay.dot(Eigen::Vector2d(u, v) - c) - hh);
            const double along = std::abs(ax.dot(Eigen::Vector2d(u, v) - c));
            const double shadow =
                below > 0 && along < hw ? 0.35 * std::exp(-0.5 * std::pow((below - 3.0) / 2.0, 2)) : 0.0;
            f.at<cv::Vec3d>(v, u) = alpha * object + (1 - alpha) * sheet_colour(u, 1.0 - shadow);
        }
    }
    cv::GaussianBlur(f, f, cv::Size(0, 0), 1.1);
    cv::Mat noise(f.size(), CV_64FC3);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(1.0));
    cv::Mat(f + noise).convertTo(s.image, CV_8UC3);
    return s;
}

// A model trained on the empty sheet under lighting from 60 % to 110 % (as the bundled background
// frames vary), so a 35 % shadow is still background to the per-pixel test.
BgModel sheet_model() {
    BgHistogram h;
    cv::RNG rng(3);
    for (double b = 0.6; b <= 1.1001; b += 0.1) {
        cv::Mat f(160, 200, CV_8UC3);
        for (int v = 0; v < f.rows; ++v) {
            for (int u = 0; u < f.cols; ++u) {
                const cv::Vec3d c = sheet_colour(u, b);
                f.at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<std::uint8_t>(c[0] + rng.gaussian(1.0)),
                                                  cv::saturate_cast<std::uint8_t>(c[1] + rng.gaussian(1.0)),
                                                  cv::saturate_cast<std::uint8_t>(c[2] + rng.gaussian(1.0)));
            }
        }
        EXPECT_TRUE(h.add(f, cv::Mat()));
    }
    return *fit_bg_model(h, 0);
}

// Pixels (away from the corners and the image border) that lie more than 0.5 px on the wrong side of
// the true edge: foreground centres outside, background centres inside.
int pixels_beyond_half_a_pixel(const EdgeScene &s, const cv::Mat &mask) {
    int bad = 0;
    for (int v = 3; v < mask.rows - 3; ++v) {
        for (int u = 3; u < mask.cols - 3; ++u) {
            bool near_corner = false;
            for (const auto &c : s.corners)
                near_corner = near_corner || (c - Eigen::Vector2d(u, v)).norm() < 4.0;
            if (near_corner)
                continue;
            const double d = s.signed_distance(u, v);
            const bool fg = mask.at<std::uint8_t>(v, u) != 0;
            if ((d > 0.5 && !fg) || (d < -0.5 && fg))
                ++bad;
        }
    }
    return bad;
}

} // namespace

TEST(Refine, refined_edge_of_a_blurred_object_lies_within_half_a_pixel_of_the_true_edge) {
    const BgModel m = sheet_model();
    RefineOptions off;
    off.enabled = false;
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const EdgeScene s = edge_scene(seed);
        const cv::Mat raw = *Segmenter(m, m.threshold, off).segment(s.image, cv::Mat());
        const cv::Mat refined = *Segmenter(m).segment(s.image, cv::Mat());
        // The per-pixel test alone flags the partly covered pixels outside the edge ...
        EXPECT_GT(pixels_beyond_half_a_pixel(s, raw), 40) << seed;
        // ... the refinement puts the edge where the object covers half of a pixel, and the shadow
        // beside the lower edge stays background.
        EXPECT_EQ(pixels_beyond_half_a_pixel(s, refined), 0) << seed;
    }
}

TEST(Refine, keeps_the_raw_decision_without_references_and_never_leaves_the_field_of_view) {
    const BgModel m = sheet_model();
    const EdgeScene s = edge_scene(4);
    RefineOptions off;
    off.enabled = false;
    const cv::Mat raw = *Segmenter(m, m.threshold, off).segment(s.image, cv::Mat());
    // An object filling the window: no background reference anywhere, nothing changes.
    cv::Mat full = cv::Mat(s.image.size(), CV_8UC1, cv::Scalar(255));
    EXPECT_EQ(refine_mask(s.image, cv::Mat(), full), 0);
    EXPECT_EQ(cv::countNonZero(full), full.rows * full.cols);
    // A field of view that cuts the object: outside it everything stays 0.
    cv::Mat fov = cv::Mat::zeros(s.image.size(), CV_8UC1);
    fov(cv::Rect(0, 0, 100, 160)).setTo(255);
    const cv::Mat refined = *Segmenter(m).segment(s.image, fov);
    EXPECT_EQ(cv::countNonZero(refined(cv::Rect(100, 0, 100, 160))), 0);
    EXPECT_GT(cv::countNonZero(refined(cv::Rect(0, 0, 100, 160))), 1000);
    // Disabled options change nothing.
    cv::Mat same = raw.clone();
    EXPECT_EQ(refine_mask(s.image, cv::Mat(), same, off), 0);
    EXPECT_EQ(cv::countNonZero(same != raw), 0);
}

namespace {

// Two flat objects far apart on a flat sheet, one touching the image's right border, each with one
// side of edge pixels that are exact mixes c = B + alpha (O - B) (alpha 0.3 on one side, 0.7 on the
// other), flagged foreground by the raw mask like every pixel of the objects. With pure references
// the model's fraction of an edge pixel is its alpha, so refinement clears exactly the 0.3 pixels.
struct MixScene {
    cv::Mat image, raw, expected; // expected: raw without the alpha 0.3 pixels
    int cleared = 0;
};

MixScene mix_scene() {
    const cv::Vec3b bg(40, 60, 80), obj(200, 180, 160);
    const auto mix = [&](double a) { // O - B = (160, 120, 80): the mixes are whole numbers
        cv::Vec3b c;
        for (int ch = 0; ch < 3; ++ch)
            c[ch] = static_cast<std::uint8_t>(bg[ch] + std::lround(a * (obj[ch] - bg[ch])));
        return c;
    };
    MixScene s;
    s.image = cv::Mat(120, 200, CV_8UC3, cv::Scalar(bg[0], bg[1], bg[2]));
    s.raw = cv::Mat::zeros(s.image.size(), CV_8UC1);
    const auto object = [&](cv::Rect r) {
        s.image(r).setTo(cv::Scalar(obj[0], obj[1], obj[2]));
        s.raw(r).setTo(255);
    };
    const auto edge = [&](cv::Rect r, double a) {
        s.image(r).setTo(cv::Scalar(mix(a)[0], mix(a)[1], mix(a)[2]));
        s.raw(r).setTo(255);
    };
    object({20, 30, 30, 40});    // x 20..49, y 30..69
    edge({19, 30, 1, 40}, 0.3);  // its left side
    edge({50, 30, 1, 40}, 0.7);  // its right side
    object({170, 10, 30, 30});   // x 170..199 (the image's border), y 10..39
    edge({170, 9, 30, 1}, 0.3);  // its top side
    edge({169, 10, 1, 30}, 0.7); // its left side
    s.expected = s.raw.clone();
    s.expected(cv::Rect(19, 30, 1, 40)).setTo(0);
    s.expected(cv::Rect(170, 9, 30, 1)).setTo(0);
    s.cleared = 40 + 30;
    return s;
}

} // namespace

TEST(Refine, clears_exactly_the_edge_pixels_below_half_on_separate_objects_and_at_the_border) {
    const MixScene s = mix_scene();
    RefineOptions wide; // band and reference distance differ, a wider window
    wide.band_px = 1;
    wide.sure_px = 3;
    wide.window_px = 5;
    RefineOptions narrow; // the smallest window that still reaches both references
    narrow.band_px = 3;
    narrow.sure_px = 1;
    narrow.window_px = 3;
    for (const RefineOptions &o : {RefineOptions{}, wide, narrow}) {
        cv::Mat mask = s.raw.clone();
        EXPECT_EQ(refine_mask(s.image, cv::Mat(), mask, o), s.cleared)
            << o.band_px << " " << o.sure_px << " " << o.window_px;
        EXPECT_EQ(cv::countNonZero(mask != s.expected), 0) << o.band_px << " " << o.sure_px << " " << o.window_px;
    }
    // A field of view without the bordering object: that object's pixels are not re-decided.
    cv::Mat fov = cv::Mat::zeros(s.image.size(), CV_8UC1);
    fov(cv::Rect(0, 0, 150, 120)).setTo(255);
    cv::Mat mask = s.raw.clone();
    EXPECT_EQ(refine_mask(s.image, fov, mask), 40);
    EXPECT_EQ(cv::countNonZero(mask(cv::Rect(150, 0, 50, 120)) != s.raw(cv::Rect(150, 0, 50, 120))), 0);
    EXPECT_EQ(cv::countNonZero(mask(cv::Rect(0, 0, 150, 120)) != s.expected(cv::Rect(0, 0, 150, 120))), 0);
}

TEST(BgModelFile, round_trips_exactly_and_refuses_corrupt_truncated_and_wrong_version_files) {
    const BgModel m = trained();
    const std::string text = bg_model_to_yaml(m);
    auto back = bg_model_from_yaml(text);
    ASSERT_TRUE(back) << back.error;
    EXPECT_EQ(back->mean, m.mean);
    EXPECT_EQ(back->cov, m.cov);
    EXPECT_EQ(back->threshold, m.threshold);
    EXPECT_EQ(Segmenter(*back).table(), Segmenter(m).table());

    std::string corrupt = text;
    const auto at = corrupt.find("mean: [") + 8;
    corrupt[at] = corrupt[at] == '1' ? '2' : '1';
    auto e = bg_model_from_yaml(corrupt);
    ASSERT_FALSE(e);
    EXPECT_NE(e.error.find("checksum"), std::string::npos) << e.error;
    for (std::size_t cut : {text.size() / 3, text.size() - 40}) {
        EXPECT_FALSE(bg_model_from_yaml(text.substr(0, cut))) << cut;
    }
    std::string v9 = text;
    v9.replace(v9.find("version: 1"), 10, "version: 9");
    e = bg_model_from_yaml(v9);
    ASSERT_FALSE(e);
    EXPECT_NE(e.error.find("version 9"), std::string::npos);
    EXPECT_FALSE(bg_model_from_yaml("kind: something-else\nversion: 1\n"));
    EXPECT_FALSE(bg_model_from_yaml("\x01\x02 not yaml: [\n"));
}

TEST(BgModelPlot, draws_a_picture_of_the_three_channels) {
    const cv::Mat pic = plot_bg_model(trained());
    ASSERT_EQ(pic.type(), CV_8UC3);
    EXPECT_GT(pic.rows, 600);
    cv::Mat grey;
    cv::cvtColor(pic, grey, cv::COLOR_BGR2GRAY);
    EXPECT_GT(cv::countNonZero(grey < 250), 2000); // bars, curves and text were drawn
}

TEST(Components, disc_contour_normals_point_outward) {
    const cv::Point c(120, 90);
    const cv::Mat mask = disc_mask({260, 200}, c, 50);
    auto comps = find_components(mask, ComponentOptions{});
    ASSERT_TRUE(comps) << comps.error;
    ASSERT_EQ(comps->size(), 1u);
    const Component &d = comps->front();
    EXPECT_NEAR(d.area_px, M_PI * 50 * 50, 0.02 * M_PI * 50 * 50);
    EXPECT_NEAR(d.centroid.x(), 120, 0.05);
    EXPECT_NEAR(d.centroid.y(), 90, 0.05);
    EXPECT_EQ(d.bbox, cv::Rect(70, 40, 101, 101));
    ASSERT_GT(d.contour.size(), 250u);
    ASSERT_EQ(d.normals.size(), d.contour.size());
    ASSERT_EQ(d.smoothed_normals.size(), d.contour.size());
    for (std::size_t i = 0; i < d.contour.size(); ++i) {
        const Eigen::Vector2d radial = (d.contour[i] - Eigen::Vector2d(c.x, c.y)).normalized();
        EXPECT_NEAR(d.normals[i].norm(), 1.0, 1e-9);
        EXPECT_GT(d.normals[i].dot(radial), 0.9) << i;
        EXPECT_GT(d.smoothed_normals[i].dot(radial), 0.99) << i; // smoothing removes the pixel staircase
    }
}

TEST(Components, square_smoothed_normals_match_the_edge_normals_away_from_corners) {
    cv::Mat mask = cv::Mat::zeros(200, 200, CV_8UC1);
    mask(cv::Rect(50, 60, 100, 80)).setTo(255);
    ComponentOptions o;
    o.smoothing_scale_px = 4;
    auto comps = find_components(mask, o);
    ASSERT_TRUE(comps);
    const Component &s = comps->front();
    int checked = 0;
    for (std::size_t i = 0; i < s.contour.size(); ++i) {
        const Eigen::Vector2d p = s.contour[i];
        Eigen::Vector2d want = Eigen::Vector2d::Zero();
        if (p.y() == 60 && p.x() > 70 && p.x() < 130)
            want = {0, -1};
        if (p.y() == 139 && p.x() > 70 && p.x() < 130)
            want = {0, 1};
        if (p.x() == 50 && p.y() > 80 && p.y() < 120)
            want = {-1, 0};
        if (p.x() == 149 && p.y() > 80 && p.y() < 120)
            want = {1, 0};
        if (want.isZero())
            continue;
        EXPECT_GT(s.smoothed_normals[i].dot(want), 0.9999);
        EXPECT_GT(s.normals[i].dot(want), 0.9999);
        ++checked;
    }
    EXPECT_GT(checked, 150);
}

TEST(Components, one_pixel_wide_lines_still_get_unit_outward_normals) {
    cv::Mat mask = cv::Mat::zeros(100, 100, CV_8UC1);
    mask(cv::Rect(10, 50, 80, 1)).setTo(255);
    auto comps = find_components(mask, ComponentOptions{});
    ASSERT_TRUE(comps);
    ASSERT_EQ(comps->size(), 1u);
    for (std::size_t i = 0; i < comps->front().contour.size(); ++i) {
        const auto &n = comps->front().normals[i];
        EXPECT_NEAR(n.norm(), 1.0, 1e-9);
        const auto &p = comps->front().contour[i];
        if (p.x() > 18 && p.x() < 82) {
            EXPECT_GT(std::abs(n.y()), 0.99); // across the line (3 sigma from its ends)
        }
    }
}

TEST(Components, area_filters_ids_and_the_obstacle_by_id_or_table_position) {
    cv::Mat mask = cv::Mat::zeros(200, 300, CV_8UC1);
    cv::circle(mask, {50, 50}, 20, 255, cv::FILLED);  // ~1257 px
    cv::circle(mask, {200, 60}, 35, 255, cv::FILLED); // ~3848 px
    mask(cv::Rect(100, 150, 4, 4)).setTo(255);        // 16 px speck
    ComponentOptions o;
    auto all = find_components(mask, o);
    ASSERT_TRUE(all);
    ASSERT_EQ(all->size(), 2u); // the speck is below the default 50 px
    EXPECT_EQ((*all)[0].id, 1);
    EXPECT_GT((*all)[0].centroid.x(),
              100); // raster order of first pixels: the big disc starts at row 25, the small at 30
    o.max_area_px = 2000;
    auto small = find_components(mask, o);
    ASSERT_EQ(small->size(), 1u);
    EXPECT_NEAR(small->front().centroid.x(), 50, 0.1);

    // A calibration of 0.5 mm per pixel (table = image / 2): areas scale by 0.25.
    std::array<brace::calib::PointPair, 4> corners{
        {{{0, 0}, {0, 0}}, {{300, 0}, {150, 0}}, {{300, 200}, {150, 100}}, {{0, 200}, {0, 100}}}};
    auto cal = brace::calib::Calibration::fit(corners, brace::calib::Method::Homography);
    ASSERT_TRUE(cal);
    ComponentOptions mm;
    mm.calibration = &*cal;
    mm.min_area_mm2 = 500;                           // keeps only the big disc (~962 mm^2), not the small (~314 mm^2)
    mm.obstacle_table_mm = Eigen::Vector2d(100, 30); // pixel (200, 60): the big disc
    auto k = find_components(mask, mm);
    ASSERT_TRUE(k) << k.error;
    ASSERT_EQ(k->size(), 1u);
    EXPECT_NEAR(*k->front().area_mm2, 0.25 * k->front().area_px, 1e-6);
    EXPECT_TRUE(k->front().obstacle);
    EXPECT_NEAR(k->front().centroid_table_mm->x(), 100, 0.1);
    EXPECT_EQ(k->front().contour_table_mm.size(), k->front().contour.size());

    ComponentOptions byid;
    byid.obstacle_id = 2;
    auto b = find_components(mask, byid);
    ASSERT_TRUE(b);
    EXPECT_FALSE((*b)[0].obstacle);
    EXPECT_TRUE((*b)[1].obstacle);
    byid.obstacle_id = 3;
    EXPECT_FALSE(find_components(mask, byid));
    mm.obstacle_table_mm = Eigen::Vector2d(10, 90); // empty table there
    EXPECT_FALSE(find_components(mask, mm));
    ComponentOptions nocal;
    nocal.min_area_mm2 = 5;
    EXPECT_FALSE(find_components(mask, nocal)); // mm^2 without a calibration
}

TEST(Components, json_carries_version_and_every_field) {
    auto comps = find_components(disc_mask({100, 100}, {50, 50}, 20), ComponentOptions{});
    ASSERT_TRUE(comps);
    const std::string j = components_to_json(*comps, ComponentOptions{}, "x.png", {100, 100});
    for (const char *key : {"\"version\":1", "\"id\":1", "\"area_px\"", "\"bbox\"", "\"centroid\"", "\"contour\"",
                            "\"normals\"", "\"smoothed_normals\"", "\"obstacle_id\":null"}) {
        EXPECT_NE(j.find(key), std::string::npos) << key;
    }
}

// brace run hands the planner the components' outlines rounded as components.json writes them: the
// objects equal those brace plan --components reads back from that file, bit for bit.
TEST(Components, planner_objects_in_memory_equal_those_read_back_from_the_components_json) {
    cv::Mat mask = cv::Mat::zeros(200, 300, CV_8UC1);
    cv::ellipse(mask, {90, 100}, {60, 14}, 30, 0, 360, 255, cv::FILLED);
    cv::rectangle(mask, {180, 40}, {260, 160}, 255, cv::FILLED);
    std::array<brace::calib::PointPair, 4> corners{
        {{{0, 0}, {0, 0}}, {{300, 0}, {157, 3}}, {{300, 200}, {151, 104}}, {{0, 200}, {-2, 99}}}};
    auto cal = brace::calib::Calibration::fit(corners, brace::calib::Method::Homography);
    ASSERT_TRUE(cal);
    ComponentOptions o;
    o.calibration = &*cal;
    o.obstacle_id = 2;
    auto comps = find_components(mask, o);
    ASSERT_TRUE(comps) << comps.error;
    ASSERT_EQ(comps->size(), 2u);
    auto read = brace::assembly::components_from_json(components_to_json(*comps, o, "x.png", mask.size()), "c.json",
                                                      0.001, 0.01);
    std::vector<brace::assembly::ComponentOutline> outlines;
    for (const auto &c : *comps) {
        outlines.push_back({c.id, c.obstacle, {}});
        for (const auto &p : c.contour_table_mm)
            outlines.back().table_mm.push_back(quantised(p, kComponentsQuantum));
    }
    auto direct = brace::assembly::objects_from_components(outlines, "c.json", 0.001, 0.01);
    ASSERT_TRUE(read) << read.error;
    ASSERT_TRUE(direct) << direct.error;
    ASSERT_EQ(read->size(), direct->size());
    for (std::size_t i = 0; i < read->size(); ++i) {
        const auto &a = (*read)[i], &b = (*direct)[i];
        EXPECT_EQ(a.id, b.id);
        EXPECT_EQ(a.name, b.name);
        EXPECT_EQ(a.polygon, b.polygon) << i;
        EXPECT_EQ(a.contour.points, b.contour.points) << i;
        EXPECT_EQ(a.contour.normals, b.contour.normals) << i;
    }
    EXPECT_EQ((*direct)[1].name, "obstacle");
}

TEST(MaskScore, counts_known_overlaps) {
    cv::Mat a = cv::Mat::zeros(10, 10, CV_8UC1), b = cv::Mat::zeros(10, 10, CV_8UC1);
    a(cv::Rect(0, 0, 4, 5)).setTo(255); // 20 px
    b(cv::Rect(2, 0, 4, 5)).setTo(255); // 20 px, 10 shared
    const MaskScore s = score_mask(a, b, cv::Mat());
    EXPECT_EQ(s.tp, 10u);
    EXPECT_EQ(s.fp, 10u);
    EXPECT_EQ(s.fn, 10u);
    EXPECT_DOUBLE_EQ(s.f1(), 0.5);
}

TEST(Scenes, background_model_segments_the_bundled_scenes) {
    if (!fs::exists(kScenes / "background" / "fov.png"))
        GTEST_SKIP() << "no data/scenes yet";
    auto frames = expand_glob((kScenes / "background" / "[0-9]*.png").string());
    ASSERT_TRUE(frames);
    const cv::Mat fov = *read_mask((kScenes / "background" / "fov.png").string());
    BgHistogram h;
    for (const auto &f : *frames)
        ASSERT_TRUE(h.add(*read_colour_image(f), fov));
    const BgModel m = *fit_bg_model(h, 0);
    const Segmenter seg(m);
    double sum = 0, worst = 1;
    int n = 0;
    for (const auto &dir : fs::directory_iterator(kScenes)) {
        const fs::path d = dir.path();
        if (d.filename().string().rfind("s", 0) != 0 || !fs::exists(d / "mask.png"))
            continue;
        const cv::Mat img = *read_colour_image(brace::scene_image_path(d));
        const cv::Mat sfov = *read_mask((d / "fov.png").string(), img.size());
        const cv::Mat truth = *read_mask((d / "mask.png").string(), img.size());
        const double f1 = score_mask(*seg.segment(img, sfov), truth, sfov).f1();
        sum += f1;
        worst = std::min(worst, f1);
        ++n;
    }
    ASSERT_GT(n, 0);
    // The target for the bundled scenes: mean F1 >= 0.99 (with the boundary refinement, the
    // default). The worst scene is a regression floor (measured 0.980 when the refinement came in).
    EXPECT_GT(sum / n, 0.99);
    EXPECT_GT(worst, 0.97);
}

// The components come from the contour tree, not a labelling: on random masks with specks, holes,
// rings and objects inside the holes of others, they must be exactly OpenCV's 8-connected components
// (every one at min_area 0: pixel count, bounding box, centroid), numbered in raster order of their
// first pixels.
TEST(Components, are_exactly_the_8_connected_regions_in_raster_order) {
    std::mt19937 rng(11);
    for (int trial = 0; trial < 20; ++trial) {
        cv::Mat mask = cv::Mat::zeros(180, 240, CV_8U);
        for (int k = 0; k < 60; ++k) {
            const cv::Point p(static_cast<int>(rng() % 240), static_cast<int>(rng() % 180));
            const int r = static_cast<int>(rng() % 12), t = (rng() % 3 == 0) ? 2 : cv::FILLED;
            cv::circle(mask, p, r, (rng() % 4 == 0) ? 0 : 255, t, cv::LINE_8);
        }
        mask.at<uint8_t>(0, 0) = 255; // a single pixel on the image border
        cv::Mat labels, stats, centroids;
        const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
        std::vector<std::array<double, 7>> want; // first pixel y, x, area, bbox x, y, w, h
        for (int l = 1; l < n; ++l) {
            cv::Point first(-1, -1);
            for (int y = 0; y < labels.rows && first.x < 0; ++y)
                for (int x = 0; x < labels.cols && first.x < 0; ++x)
                    if (labels.at<int>(y, x) == l)
                        first = {x, y};
            want.push_back({double(first.y), double(first.x), double(stats.at<int>(l, cv::CC_STAT_AREA)),
                            double(stats.at<int>(l, cv::CC_STAT_LEFT)), double(stats.at<int>(l, cv::CC_STAT_TOP)),
                            double(stats.at<int>(l, cv::CC_STAT_WIDTH)), double(stats.at<int>(l, cv::CC_STAT_HEIGHT))});
        }
        std::sort(want.begin(), want.end());
        ComponentOptions o;
        o.min_area_px = 0;
        const auto comps = find_components(mask, o);
        ASSERT_TRUE(comps) << comps.error;
        ASSERT_EQ(comps->size(), want.size()) << "trial " << trial;
        for (std::size_t i = 0; i < want.size(); ++i) {
            const Component &c = (*comps)[i];
            EXPECT_EQ(c.id, static_cast<int>(i) + 1);
            EXPECT_EQ(c.area_px, want[i][2]) << "trial " << trial << " component " << i + 1;
            EXPECT_EQ(c.bbox, cv::Rect(int(want[i][3]), int(want[i][4]), int(want[i][5]), int(want[i][6])));
            EXPECT_EQ(c.contour.front().y(), want[i][0]); // the border starts at the first pixel
            EXPECT_EQ(c.contour.size(), c.normals.size());
        }
    }
}
