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
    for (const Vector2d &t : {Vector2d(10, 20), Vector2d(260, 170), Vector2d(500, 300), Vector2d(-30, 400)}) {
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

namespace {
// Marks scattered over the table (mm), not in any order, and their pixels through the camera.
std::vector<PointPair> camera_marks(const std::vector<Vector2d> &table, double noise_px, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, noise_px);
    std::vector<PointPair> marks;
    for (const auto &t : table)
        marks.push_back({apply(camera_h(), t) + Vector2d(n(rng), n(rng)) * (noise_px > 0 ? 1.0 : 0.0), t});
    return marks;
}
const std::vector<Vector2d> kMarks{Vector2d(200, 60),  Vector2d(330, 90),  Vector2d(250, 200),
                                   Vector2d(150, 160), Vector2d(380, 230), Vector2d(290, 130)};
} // namespace

TEST(CalibrationMarks, exact_marks_give_the_camera_and_a_zero_leave_one_out_error) {
    const auto fit = fit_marks(camera_marks(kMarks, 0, 1));
    ASSERT_TRUE(fit) << fit.error;
    EXPECT_EQ(fit->held_out.count, 6);
    EXPECT_LT(fit->held_out.max_mm, 1e-6);
    EXPECT_LT(fit->held_out.max_px, 1e-6);
    for (const Vector2d &t : {Vector2d(10, 10), Vector2d(500, 320), Vector2d(260, 170)}) { // beyond the marks too
        const auto m = fit->cal.to_table(apply(camera_h(), t));
        ASSERT_TRUE(m) << m.error;
        EXPECT_LT((m->point - t).norm(), 1e-6);
    }
    // the file keeps a 4-corner calibration: it reads back as the same map
    const auto back = calibration_from_yaml(calibration_to_yaml(fit->cal, fit->held_out, camera_marks(kMarks, 0, 1)));
    ASSERT_TRUE(back) << back.error;
    EXPECT_LT((back->to_table(Vector2d(640, 400))->point - fit->cal.to_table(Vector2d(640, 400))->point).norm(), 1e-9);
}

TEST(CalibrationMarks, noisy_clicks_show_in_the_held_out_error_and_four_marks_measure_none) {
    const auto noisy = fit_marks(camera_marks(kMarks, 1.0, 7));
    ASSERT_TRUE(noisy) << noisy.error;
    EXPECT_GT(noisy->held_out.rms_px, 0.2);
    EXPECT_LT(noisy->held_out.rms_px, 6.0);
    EXPECT_GT(noisy->held_out.rms_mm, 0.1);
    const auto four = fit_marks(camera_marks({kMarks.begin(), kMarks.begin() + 4}, 0, 1));
    ASSERT_TRUE(four) << four.error;
    EXPECT_EQ(four->held_out.count, 0);
}

TEST(CalibrationMarks, too_few_repeated_and_collinear_marks_are_refused_naming_the_fix) {
    const auto three = fit_marks(camera_marks({kMarks.begin(), kMarks.begin() + 3}, 0, 1));
    ASSERT_FALSE(three);
    EXPECT_EQ(three.error, "3 marks (a calibration needs at least 4); touch and click more marks");
    auto twice = camera_marks(kMarks, 0, 1);
    twice[4] = twice[1];
    twice[4].table_mm += Vector2d(2, 0);
    EXPECT_NE(fit_marks(twice).error.find("marks 2 and 5 are 2.0 mm apart"), std::string::npos);
    std::vector<Vector2d> line;
    for (int i = 0; i < 5; ++i)
        line.push_back(Vector2d(100 + 60 * i, 80 + 30 * i + (i % 2) * 3.0)); // 3 mm off a line at most
    const auto inline_fit = fit_marks(camera_marks(line, 0, 1));
    ASSERT_FALSE(inline_fit);
    EXPECT_NE(inline_fit.error.find("the marks lie in a line on the table"), std::string::npos) << inline_fit.error;
}
