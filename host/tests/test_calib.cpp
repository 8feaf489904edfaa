// Calibration: bilinear and homography maps, their inverses, degenerate pairs, files.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "brace/calib.hpp"

using namespace brace::calib;
using Eigen::Vector2d;

namespace {

std::array<PointPair, 4> pairs_from(const Quad &img, const Quad &tab) {
    std::array<PointPair, 4> p;
    for (int i = 0; i < 4; ++i)
        p[i] = {img[i], tab[i]};
    return p;
}

Vector2d apply(const Eigen::Matrix3d &h, const Vector2d &p) {
    return (h * p.homogeneous()).hnormalized();
}

// A tilted pinhole camera's table (mm) -> image (px) homography, K [r1 r2 t].
Eigen::Matrix3d camera_h() {
    Eigen::Matrix3d k;
    k << 1300, 0, 639.5, 0, 1300, 399.5, 0, 0, 1;
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(-0.04, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()))
            .toRotationMatrix() *
        Eigen::Vector3d(1, -1, -1).asDiagonal();
    const Eigen::Vector3d t = -r * Eigen::Vector3d(260, 170, 700);
    Eigen::Matrix3d h;
    h << (k * r.col(0)), (k * r.col(1)), (k * t);
    return h / h(2, 2);
}

const Quad kTable{Vector2d(0, 0), Vector2d(520, 0), Vector2d(520, 340), Vector2d(0, 340)};

} // namespace

TEST(Bilinear, inverse_matches_hand_computed_coordinates_in_a_trapezoid) {
    const Quad q{Vector2d(0, 0), Vector2d(4, 0), Vector2d(3, 2), Vector2d(1, 2)};
    // (1-a)(1-b) q0 + a(1-b) q1 + ab q2 + (1-a)b q3 at a = 0.25, b = 0.5 is (1.25, 1.0) by hand.
    auto c = inverse_bilinear(q, Vector2d(1.25, 1.0));
    ASSERT_TRUE(c) << c.error;
    EXPECT_NEAR(c->alpha, 0.25, 1e-12);
    EXPECT_NEAR(c->beta, 0.5, 1e-12);
    EXPECT_TRUE(c->inside);
    EXPECT_FALSE(c->linear);
    c = inverse_bilinear(q, Vector2d(2, 1)); // the centre: (0.5, 0.5)
    ASSERT_TRUE(c);
    EXPECT_NEAR(c->alpha, 0.5, 1e-12);
    EXPECT_NEAR(c->beta, 0.5, 1e-12);
}

TEST(Bilinear, rectangle_takes_the_linear_branch_with_the_exact_answer) {
    const Quad q{Vector2d(0, 0), Vector2d(10, 0), Vector2d(10, 20), Vector2d(0, 20)};
    auto c = inverse_bilinear(q, Vector2d(2.5, 5));
    ASSERT_TRUE(c);
    EXPECT_TRUE(c->linear);
    EXPECT_NEAR(c->alpha, 0.25, 1e-15);
    EXPECT_NEAR(c->beta, 0.25, 1e-15);
}

TEST(Bilinear, inverse_round_trips_random_points_inside_and_outside_a_general_quad) {
    const Quad q{Vector2d(145, 675), Vector2d(1104, 688), Vector2d(1119, 60), Vector2d(151, 42)};
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> in(0, 1), out(-0.3, 1.3);
    for (int i = 0; i < 2000; ++i) {
        const bool inside = i % 2 == 0;
        const double a = inside ? in(rng) : out(rng), b = inside ? in(rng) : out(rng);
        const Vector2d p = bilinear(q, a, b);
        auto c = inverse_bilinear(q, p);
        ASSERT_TRUE(c) << c.error;
        EXPECT_NEAR(c->alpha, a, 1e-9);
        EXPECT_NEAR(c->beta, b, 1e-9);
        EXPECT_EQ(c->inside, a >= 0 && a <= 1 && b >= 0 && b <= 1);
    }
}

TEST(Calibration, bilinear_is_exact_for_a_camera_looking_straight_down) {
    Eigen::Matrix3d affine; // table mm -> px: scale, rotation, offset, no perspective
    affine << 1.8 * std::cos(0.1), -1.8 * std::sin(0.1), 150, -1.8 * std::sin(0.1), -1.8 * std::cos(0.1), 680, 0, 0, 1;
    Quad img;
    for (int i = 0; i < 4; ++i)
        img[i] = apply(affine, kTable[i]);
    auto c = Calibration::fit(pairs_from(img, kTable), Method::Bilinear);
    ASSERT_TRUE(c) << c.error;
    for (const Vector2d t : {Vector2d(10, 20), Vector2d(260, 170), Vector2d(500, 300), Vector2d(-30, 400)}) {
        auto m = c->to_table(apply(affine, t));
        ASSERT_TRUE(m);
        EXPECT_LT((m->point - t).norm(), 1e-9);
        auto back = c->to_image(t);
        ASSERT_TRUE(back);
        EXPECT_LT((back->point - apply(affine, t)).norm(), 1e-9);
    }
}

TEST(Calibration, homography_is_exact_for_a_tilted_pinhole_and_bilinear_is_not) {
    const Eigen::Matrix3d h = camera_h();
    Quad img;
    for (int i = 0; i < 4; ++i)
        img[i] = apply(h, kTable[i]);
    auto hom = Calibration::fit(pairs_from(img, kTable), Method::Homography);
    auto bil = Calibration::fit(pairs_from(img, kTable), Method::Bilinear);
    ASSERT_TRUE(hom) << hom.error;
    ASSERT_TRUE(bil) << bil.error;
    std::vector<PointPair> held;
    for (double x = 20; x < 520; x += 50) {
        for (double y = 20; y < 340; y += 40)
            held.push_back({apply(h, Vector2d(x, y)), Vector2d(x, y)});
    }
    auto eh = reprojection(*hom, held);
    auto eb = reprojection(*bil, held);
    ASSERT_TRUE(eh && eb);
    EXPECT_EQ(eh->count, static_cast<int>(held.size()));
    EXPECT_LT(eh->max_mm, 1e-7);
    EXPECT_LT(eh->max_px, 1e-7);
    EXPECT_GT(eb->max_mm, 0.05); // the perspective of a 0.05 rad tilt is visible ...
    EXPECT_LT(eb->max_mm, 20.0); // ... but bilinear is still a fair approximation
    // Corners map exactly for both.
    for (int i = 0; i < 4; ++i)
        EXPECT_LT((bil->to_table(img[i])->point - kTable[i]).norm(), 1e-9);
}

TEST(Calibration, refuses_repeated_collinear_and_out_of_order_points) {
    const Quad good{Vector2d(0, 0), Vector2d(100, 0), Vector2d(100, 50), Vector2d(0, 50)};
    for (Method m : {Method::Bilinear, Method::Homography}) {
        Quad rep = good;
        rep[2] = rep[1];
        auto c = Calibration::fit(pairs_from(rep, kTable), m);
        EXPECT_FALSE(c);
        EXPECT_NE(c.error.find("same point"), std::string::npos) << c.error;
        Quad col = good;
        col[2] = Vector2d(200, 0); // 0, 1, 2 on the x axis
        c = Calibration::fit(pairs_from(col, kTable), m);
        EXPECT_FALSE(c);
        EXPECT_NE(c.error.find("collinear"), std::string::npos) << c.error;
        Quad bow{good[0], good[2], good[1], good[3]}; // a bow tie
        c = Calibration::fit(pairs_from(bow, kTable), m);
        EXPECT_FALSE(c) << method_name(m);
        EXPECT_NE(c.error.find("degenerate"), std::string::npos) << c.error;
    }
}

TEST(CalibrationFile, pairs_json_is_validated) {
    EXPECT_FALSE(parse_pairs_json("{"));
    EXPECT_FALSE(parse_pairs_json(R"({"pairs": []})"));
    EXPECT_FALSE(parse_pairs_json(R"({"version": 2, "pairs": []})"));
    const std::string three = R"({"version": 1, "pairs": [
      {"image_px": [0, 0], "table_mm": [0, 0]}, {"image_px": [1, 0], "table_mm": [1, 0]},
      {"image_px": [1, 1], "table_mm": [1, 1]}]})";
    auto p = parse_pairs_json(three);
    ASSERT_FALSE(p);
    EXPECT_NE(p.error.find("needs 4"), std::string::npos);
    EXPECT_FALSE(parse_pairs_json(R"({"version": 1, "pairs": [{"image_px": [0], "table_mm": [0, 0]}]})"));
    auto ok = parse_pairs_json(R"({"version": 1, "pairs": [
      {"image_px": [0, 0], "table_mm": [0, 0]}, {"image_px": [1, 0], "table_mm": [1, 0]},
      {"image_px": [1, 1], "table_mm": [1, 1]}, {"image_px": [0, 1], "table_mm": [0, 1]},
      {"image_px": [0.5, 0.5], "table_mm": [0.5, 0.5]}]})");
    ASSERT_TRUE(ok) << ok.error;
    EXPECT_EQ(ok->size(), 5u);
    EXPECT_EQ((*ok)[4].image_px, Vector2d(0.5, 0.5));
}

TEST(CalibrationFile, round_trips_and_refuses_corrupt_truncated_and_wrong_version_files) {
    const Eigen::Matrix3d h = camera_h();
    Quad img;
    for (int i = 0; i < 4; ++i)
        img[i] = apply(h, kTable[i]);
    for (Method m : {Method::Bilinear, Method::Homography}) {
        auto c = Calibration::fit(pairs_from(img, kTable), m);
        ASSERT_TRUE(c);
        const std::string text = calibration_to_yaml(*c, Reprojection{});
        auto back = calibration_from_yaml(text);
        ASSERT_TRUE(back) << back.error;
        EXPECT_EQ(back->method(), m);
        const Vector2d p(640, 400);
        EXPECT_EQ(back->to_table(p)->point, c->to_table(p)->point); // bit-exact numbers in the file

        std::string corrupt = text;
        corrupt[corrupt.find("image_px: [") + 12] ^= 1; // flip a digit of a corner
        auto e = calibration_from_yaml(corrupt);
        EXPECT_FALSE(e);
        EXPECT_NE(e.error.find("checksum"), std::string::npos) << e.error;
        EXPECT_FALSE(calibration_from_yaml(text.substr(0, text.size() / 2)));
        std::string v2 = text;
        v2.replace(v2.find("version: 1"), 10, "version: 2");
        e = calibration_from_yaml(v2);
        EXPECT_FALSE(e);
        EXPECT_NE(e.error.find("version 2"), std::string::npos) << e.error;
    }
}
