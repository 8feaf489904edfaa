// The 9 grasp features, the extended ones (f15: the contour's force-closure epsilon), grasp contours,
// finger feasibility and the pruned search agreeing with the exhaustive one.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>

#include "brace/assembly.hpp"
#include "brace/grasp.hpp"

using namespace brace;
using Eigen::Vector2d;

namespace {
const learn::Model &bundled() {
    // BRACE_GRASP_MODEL: another model (e.g. a candidate before it replaces the bundled one).
    static auto m =
        learn::Model::load(std::getenv("BRACE_GRASP_MODEL") ? std::string(std::getenv("BRACE_GRASP_MODEL"))
                                                            : std::string(BRACE_ROOT) + "/data/grasps/bundled.model");
    EXPECT_TRUE(m) << m.error;
    return *m;
}
grasp::FeatureSet bundled_features() {
    return *grasp::parse_feature_set(bundled().feature_set());
}
std::vector<Vector2d> rect(double x0, double y0, double x1, double y1) {
    return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}
} // namespace

// Hand-computed on a square of half-size 1 centred at the origin: fingers on the left and right
// sides, third contact on the top; pairs (1,2), (2,3), (3,1) as data/README.md defines them.
TEST(Grasp, test_base_features_match_the_documented_definition) {
    const auto f = grasp::base_features({Vector2d(-1, 0), Vector2d(1, 0), Vector2d(0, 1)},
                                        {Vector2d(-1, 0), Vector2d(1, 0), Vector2d(0, 1)}, Vector2d(0, 0));
    const double r = std::sqrt(0.5);
    const double want[9] = {-1, 0, 0, 1, r, r, -1, -1, -1};
    for (int i = 0; i < 9; ++i)
        EXPECT_NEAR(f[static_cast<std::size_t>(i)], want[i], 1e-12) << "f" << i + 1;
}

TEST(Grasp, test_contour_normals_point_outward_for_either_orientation) {
    for (bool ccw : {true, false}) {
        auto poly = rect(0, 0, 0.04, 0.01);
        if (!ccw)
            std::reverse(poly.begin(), poly.end());
        const auto c = grasp::contour_from_polygon(poly, 0.001, 0.01);
        EXPECT_NEAR((c.centroid - Vector2d(0.02, 0.005)).norm(), 0, 1e-12);
        ASSERT_GE(c.size(), 100u);
        for (std::size_t i = 0; i < c.size(); ++i) {
            const Vector2d out = c.points[i] + 1e-4 * c.normals[i];
            EXPECT_FALSE(assembly::point_in_polygon(poly, out)) << i;
        }
    }
}

TEST(Grasp, test_pair_feasibility_enforces_opening_separation_and_squeeze) {
    const auto c = grasp::contour_from_polygon(rect(0, 0, 0.06, 0.02), 0.001, 0.01); // 20 mm wide bar
    grasp::SearchProblem pb;
    pb.a = &c;
    pb.limits.max_opening = 0.030;
    auto at = [&](double x, double y) {
        int best = 0;
        for (std::size_t i = 0; i < c.size(); ++i) {
            if ((c.points[i] - Vector2d(x, y)).norm() <
                (c.points[static_cast<std::size_t>(best)] - Vector2d(x, y)).norm())
                best = static_cast<int>(i);
        }
        return best;
    };
    EXPECT_TRUE(grasp::pair_feasible(pb, at(0.03, 0), at(0.03, 0.02)));  // across the 20 mm width
    EXPECT_FALSE(grasp::pair_feasible(pb, at(0, 0.01), at(0.06, 0.01))); // 60 mm: wider than the opening
    EXPECT_FALSE(grasp::pair_feasible(pb, at(0.02, 0), at(0.035, 0)));   // same side: no squeeze
    pb.limits.max_opening = 0.022;                                       // 20 mm + 2 x 2 mm clearance > 22
    EXPECT_FALSE(grasp::pair_feasible(pb, at(0.03, 0), at(0.03, 0.02)));
}

// A hand that cannot turn closes its fingers across the radial line from the waist: across a bar
// lying along that line the pair is feasible, on the same bar turned 10 degrees it is not (and the
// error is the 10 degrees), within a tolerance of 2 degrees.
TEST(Grasp, test_hand_yaw_allows_only_finger_lines_across_the_radial_direction) {
    grasp::HandYaw yaw;
    yaw.on = true;
    yaw.base = Vector2d(-0.15, 0.01); // on the bar's axis (y = 10 mm), 150 mm behind its left end
    yaw.tol = 2 * M_PI / 180;
    EXPECT_NEAR(grasp::hand_yaw_error(yaw, {0.03, 0}, {0.03, 0.02}), 0, 1e-12);
    const Eigen::Rotation2Dd turn(10 * M_PI / 180);
    const Vector2d m(0.03, 0.01);
    EXPECT_NEAR(grasp::hand_yaw_error(yaw, m + turn * Vector2d(0, -0.01), m + turn * Vector2d(0, 0.01)),
                10 * M_PI / 180, 1e-12);
    EXPECT_NEAR(grasp::hand_yaw_error(yaw, yaw.base - Vector2d(0, 0.01), yaw.base + Vector2d(0, 0.01)), M_PI / 2,
                1e-12);

    const auto straight = grasp::contour_from_polygon(rect(0, 0, 0.06, 0.02), 0.001, 0.01);
    std::vector<Vector2d> turned_poly;
    for (const auto &p : rect(0, 0, 0.06, 0.02))
        turned_poly.push_back(m + turn * (p - m));
    const auto turned = grasp::contour_from_polygon(turned_poly, 0.001, 0.01);
    auto across = [&](const grasp::Contour &c, const Vector2d &side1, const Vector2d &side2, int *i, int *j) {
        *i = *j = 0;
        for (std::size_t k = 0; k < c.size(); ++k) {
            if ((c.points[k] - side1).norm() < (c.points[static_cast<std::size_t>(*i)] - side1).norm())
                *i = static_cast<int>(k);
            if ((c.points[k] - side2).norm() < (c.points[static_cast<std::size_t>(*j)] - side2).norm())
                *j = static_cast<int>(k);
        }
    };
    grasp::SearchProblem pb;
    pb.limits.max_opening = 0.030;
    int i = 0, j = 0;
    pb.a = &straight;
    across(straight, {0.03, 0}, {0.03, 0.02}, &i, &j);
    EXPECT_TRUE(grasp::pair_feasible(pb, i, j));
    pb.yaw = yaw;
    EXPECT_TRUE(grasp::pair_feasible(pb, i, j));
    pb.a = &turned;
    across(turned, m + turn * Vector2d(0, -0.01), m + turn * Vector2d(0, 0.01), &i, &j);
    pb.yaw.on = false;
    EXPECT_TRUE(grasp::pair_feasible(pb, i, j)); // a fine grasp for a hand that turns
    pb.yaw.on = true;
    EXPECT_FALSE(grasp::pair_feasible(pb, i, j));
}

namespace {
// A pen-like bar (fingers) with a cap-like bar against its end (third contacts on its far end).
struct Toy {
    grasp::Contour a, b;
    grasp::SearchProblem pb;
    Toy() {
        a = grasp::contour_from_polygon(rect(0, 0, 0.10, 0.009), 0.001, 0.01);
        b = grasp::contour_from_polygon(rect(0.09, -0.0015, 0.15, 0.0105), 0.001, 0.01);
        pb.a = &a;
        pb.b = &b;
        pb.third_ok.assign(b.size(), 0);
        for (std::size_t k = 0; k < b.size(); ++k)
            pb.third_ok[k] = b.points[k].x() > 0.1495; // the far end
    }
};
} // namespace

TEST(Grasp, test_pruned_search_finds_the_exhaustive_best_with_far_fewer_candidates) {
    Toy t;
    grasp::Scorer sc{&bundled(), bundled_features()};
    grasp::SearchOptions po, eo;
    eo.exhaustive = true;
    grasp::SearchStats ps, es;
    const auto p = grasp::search(t.pb, sc, po, &ps);
    const auto e = grasp::search(t.pb, sc, eo, &es);
    ASSERT_FALSE(p.empty());
    ASSERT_FALSE(e.empty());
    EXPECT_EQ(p[0].i, e[0].i);
    EXPECT_EQ(p[0].j, e[0].j);
    EXPECT_EQ(p[0].k, e[0].k);
    EXPECT_NEAR(p[0].score, e[0].score, 1e-9);
    EXPECT_LT(ps.scored * 5, es.scored);
    // The search's score is the SVM's decision value on the model's features.
    double f[grasp::kExtendedFeatures];
    const int dim = grasp::feature_dim(sc.features);
    grasp::grasp_features(t.a, e[0].i, e[0].j, t.b, e[0].k, sc.features, 0.03, f);
    EXPECT_NEAR(e[0].score, bundled().decision(std::vector<double>(f, f + dim)), 1e-3); // float scorer
    EXPECT_GE(e[0].width, 0.005);
}

TEST(Grasp, test_search_returns_nothing_without_a_viable_third_contact) {
    Toy t;
    t.pb.third_ok.assign(t.b.size(), 0);
    grasp::Scorer sc{&bundled(), bundled_features()};
    EXPECT_TRUE(grasp::search(t.pb, sc, {}).empty());
}

TEST(Grasp, test_extended_features_add_smoothed_normals_spread_and_width) {
    Toy t;
    double f[grasp::kExtendedFeatures];
    int i = 0, j = 0;
    for (std::size_t q = 0; q < t.a.size(); ++q) {
        if ((t.a.points[q] - Vector2d(0.05, 0)).norm() < 1e-9)
            i = static_cast<int>(q);
        if ((t.a.points[q] - Vector2d(0.05, 0.009)).norm() < 1e-9)
            j = static_cast<int>(q);
    }
    grasp::grasp_features(t.a, i, j, t.b, 0, grasp::FeatureSet::Extended, 0.03, f);
    EXPECT_NEAR(f[9], -1, 1e-9); // smoothed normals of the flat sides are anti-parallel
    EXPECT_NEAR(f[12], 0, 1e-9); // no spread on a flat side
    EXPECT_NEAR(f[13], 0.009 / 0.03, 1e-9);
}

namespace {
// min over unit directions u of max over the wrenches of u.w: for a hull containing the origin, the
// distance to its nearest facet (the support function's minimum), estimated on a dense sphere grid
// (an upper bound that converges from above), computed here independently of the facet enumeration.
double support_min(const std::array<Vector2d, 3> &p, const std::array<Vector2d, 3> &f, double mu, const Vector2d &c,
                   double rho) {
    std::vector<Eigen::Vector3d> w;
    for (int q = 0; q < 3; ++q) {
        const Vector2d fn = f[static_cast<std::size_t>(q)].normalized(), t(-fn.y(), fn.x());
        for (double s : {mu, -mu}) {
            const Vector2d g = (fn + s * t).normalized();
            const Vector2d r = p[static_cast<std::size_t>(q)] - c;
            w.emplace_back(g.x(), g.y(), (r.x() * g.y() - r.y() * g.x()) / rho);
        }
    }
    auto h = [&](double th, double ph) {
        const Eigen::Vector3d u(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        double m = -1e9;
        for (const auto &x : w)
            m = std::max(m, u.dot(x));
        return m;
    };
    const int n = 200;
    double best = 1e9, bt = 0, bp = 0;
    for (int a = 0; a <= n; ++a) {
        for (int b = 0; b < 2 * n; ++b) {
            const double th = M_PI * a / n, ph = M_PI * b / n, v = h(th, ph);
            if (v < best)
                best = v, bt = th, bp = ph;
        }
    }
    // Pattern search around the best grid direction, the step halved when no neighbour is lower.
    for (double step = M_PI / n; step > 1e-10;) {
        bool moved = false;
        for (const auto &[dt, dp] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1},
                                     std::pair{1, 1}, std::pair{1, -1}, std::pair{-1, 1}, std::pair{-1, -1}}) {
            const double v = h(bt + dt * step, bp + dp * step);
            if (v < best)
                best = v, bt += dt * step, bp += dp * step, moved = true;
        }
        if (!moved)
            step /= 2;
    }
    return best;
}
} // namespace

// Two antipodal fingers on a unit square's sides and a third contact pushing on its top: force closure
// with friction; the epsilon is the support function's minimum over directions.
TEST(Grasp, test_grasp_epsilon_equals_the_support_function_minimum_of_a_force_closure_grasp) {
    const std::array<Vector2d, 3> p{Vector2d(-1, 0.3), Vector2d(1, -0.2), Vector2d(0.4, 1)};
    const std::array<Vector2d, 3> f{Vector2d(1, 0), Vector2d(-1, 0), Vector2d(0, -1)};
    const double eps = grasp::grasp_epsilon(p, f, 0.5, Vector2d(0, 0), std::sqrt(2.0));
    const double est = support_min(p, f, 0.5, Vector2d(0, 0), std::sqrt(2.0));
    ASSERT_GT(est, 0.05);
    EXPECT_LE(eps, est + 1e-12);
    EXPECT_NEAR(eps, est, 1e-6);
}

TEST(Grasp, test_grasp_epsilon_is_zero_without_force_closure) {
    const std::array<Vector2d, 3> p{Vector2d(-1, 0), Vector2d(1, 0), Vector2d(0, 1)};
    // Frictionless: three wrenches span at most a plane, no force closure.
    EXPECT_EQ(grasp::grasp_epsilon(p, {Vector2d(1, 0), Vector2d(-1, 0), Vector2d(0, -1)}, 0.0, Vector2d(0, 0), 1.0),
              0.0);
    // Every contact pushing the same way (fingers on one side): the body is pushed, not held.
    EXPECT_EQ(grasp::grasp_epsilon(p, {Vector2d(0, -1), Vector2d(0, -1), Vector2d(0, -1)}, 0.5, Vector2d(0, 0), 1.0),
              0.0);
}

// Moving the whole grasp rigidly, or reflecting it, does not change its quality.
TEST(Grasp, test_grasp_epsilon_is_invariant_to_rigid_motion_and_reflection) {
    const std::array<Vector2d, 3> p{Vector2d(-1, 0.3), Vector2d(1, -0.2), Vector2d(0.4, 1)};
    const std::array<Vector2d, 3> f{Vector2d(1, 0.1), Vector2d(-1, 0.2), Vector2d(0.1, -1)};
    const double e0 = grasp::grasp_epsilon(p, f, 0.5, Vector2d(0.1, 0), 1.5);
    ASSERT_GT(e0, 0);
    const Eigen::Rotation2Dd R(0.7);
    const Vector2d t(3, -2);
    std::array<Vector2d, 3> pr, fr, pm, fm;
    for (std::size_t q = 0; q < 3; ++q) {
        pr[q] = R * p[q] + t;
        fr[q] = R * f[q];
        pm[q] = Vector2d(-p[q].x(), p[q].y());
        fm[q] = Vector2d(-f[q].x(), f[q].y());
    }
    EXPECT_NEAR(grasp::grasp_epsilon(pr, fr, 0.5, R * Vector2d(0.1, 0) + t, 1.5), e0, 1e-12);
    EXPECT_NEAR(grasp::grasp_epsilon(pm, fm, 0.5, Vector2d(-0.1, 0), 1.5), e0, 1e-12);
}

// f15 is grasp_epsilon of the contour's contacts: fingers across the bar's middle with the cap pushing
// on its end hold it; fingers both on the bar's bottom side do not.
TEST(Grasp, test_extended_f15_is_the_contact_epsilon_and_only_it_depends_on_the_third_contact_beyond_the_base) {
    Toy t;
    auto at = [](const grasp::Contour &c, double x, double y) {
        int best = 0;
        for (std::size_t q = 0; q < c.size(); ++q) {
            if ((c.points[q] - Vector2d(x, y)).norm() <
                (c.points[static_cast<std::size_t>(best)] - Vector2d(x, y)).norm())
                best = static_cast<int>(q);
        }
        return best;
    };
    const int i = at(t.a, 0.05, 0), j = at(t.a, 0.05, 0.009), k = at(t.b, 0.09, 0.004), same = at(t.a, 0.06, 0);
    double f[grasp::kExtendedFeatures], g[grasp::kExtendedFeatures];
    grasp::grasp_features(t.a, i, j, t.b, k, grasp::FeatureSet::Extended, 0.03, f);
    const double want =
        grasp::grasp_epsilon({t.a.points[static_cast<std::size_t>(i)], t.a.points[static_cast<std::size_t>(j)],
                              t.b.points[static_cast<std::size_t>(k)]},
                             {-t.a.normals[static_cast<std::size_t>(i)], -t.a.normals[static_cast<std::size_t>(j)],
                              t.b.normals[static_cast<std::size_t>(k)]},
                             grasp::kFeatureMu, t.a.centroid, grasp::torque_scale(t.a));
    EXPECT_GT(f[14], 0.05);
    EXPECT_DOUBLE_EQ(f[14], want);
    grasp::grasp_features(t.a, i, same, t.b, k, grasp::FeatureSet::Extended, 0.03, g);
    EXPECT_EQ(g[14], 0.0);
    // The pruned search caches the fingers-only features per pair: every feature the third contact
    // changes must be declared so.
    grasp::grasp_features(t.a, i, j, t.b, at(t.b, 0.12, 0.0105), grasp::FeatureSet::Extended, 0.03, g);
    for (int d = 0; d < grasp::kExtendedFeatures; ++d) {
        if (!grasp::feature_uses_third(d)) {
            EXPECT_EQ(f[d], g[d]) << "f" << d + 1;
        }
    }
    EXPECT_TRUE(grasp::feature_uses_third(14));
    EXPECT_NE(f[14], g[14]);
}
