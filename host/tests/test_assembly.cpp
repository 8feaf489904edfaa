// Poses and the rigid fit, intersection tests, scene input, suggestion, and the recursive planner on
// the bundled scenes (pruned search = exhaustive search; the demo assembles within tolerance).
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "brace/pairing.hpp"
#include "brace/planner.hpp"

using namespace brace;
using assembly::Pose2;
using Eigen::Vector2d;

namespace {
std::string root() {
    return BRACE_ROOT;
}
const learn::Model &model() {
    // BRACE_GRASP_MODEL: another model (e.g. a candidate before it replaces the bundled one).
    static auto m =
        learn::Model::load(std::getenv("BRACE_GRASP_MODEL") ? std::string(std::getenv("BRACE_GRASP_MODEL"))
                                                            : std::string(BRACE_ROOT) + "/data/grasps/bundled.model");
    EXPECT_TRUE(m) << m.error;
    return *m;
}
const arm::ArmModel &pincher() {
    static auto m = arm::load_arm_model(root() + "/data/arm/pincher.yaml");
    return *m;
}
const assembly::Scene &demo_scene() {
    static auto s = assembly::load_scene_folder(root() + "/data/scenes/demo", 0.001, 0.01);
    EXPECT_TRUE(s) << s.error;
    return *s;
}
planner::Problem problem(const assembly::Scene &s, bool exhaustive) {
    planner::Problem pb;
    pb.scene = &s;
    pb.arm = &pincher();
    pb.scorer = {&model(), *grasp::parse_feature_set(model().feature_set())};
    pb.options.search.exhaustive = exhaustive;
    const auto bases = planner::auto_placements(s, pincher(), pb.options.motion);
    if (!bases.empty())
        pb.placement = bases.front();
    return pb;
}
} // namespace

TEST(Assembly, test_rigid_fit_recovers_a_known_transform_from_two_pairs) {
    Pose2 T;
    T.theta = M_PI / 6;
    T.t = {0.1, -0.2};
    const std::vector<Vector2d> src{{0, 0}, {0.05, 0.01}};
    const std::vector<Vector2d> dst{T.apply(src[0]), T.apply(src[1])};
    auto R = assembly::rigid_from_pairs(src, dst);
    ASSERT_TRUE(R);
    EXPECT_NEAR(R->theta, M_PI / 6, 1e-12);
    EXPECT_NEAR((R->t - T.t).norm(), 0, 1e-12);
}

// Least squares: with the second destination point off by +d and -d across two symmetric pairs,
// the rotation is unchanged and the translation is the mean offset.
TEST(Assembly, test_rigid_fit_is_least_squares_over_pairs) {
    const std::vector<Vector2d> src{{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
    const std::vector<Vector2d> dst{{-1 + 0.1, 0}, {1 + 0.1, 0}, {0 + 0.1, -1}, {0 + 0.1, 1}};
    auto R = assembly::rigid_from_pairs(src, dst);
    ASSERT_TRUE(R);
    EXPECT_NEAR(R->theta, 0, 1e-12);
    EXPECT_NEAR((R->t - Vector2d(0.1, 0)).norm(), 0, 1e-12);
    EXPECT_FALSE(assembly::rigid_from_pairs({{1, 1}, {1, 1}}, {{0, 0}, {1, 0}}));
}

TEST(Assembly, test_pose_composition_and_inverse) {
    Pose2 a{{1, 2}, 0.5}, b{{-0.3, 0.7}, -1.1};
    const Vector2d p(0.4, -0.9);
    EXPECT_NEAR(((a * b).apply(p) - a.apply(b.apply(p))).norm(), 0, 1e-12);
    EXPECT_NEAR(((a * a.inverse()).apply(p) - p).norm(), 0, 1e-12);
}

TEST(Assembly, test_penetration_depth_and_touching_is_not_a_collision) {
    const std::vector<Vector2d> A{{0, 0}, {2, 0}, {2, 2}, {0, 2}};
    const std::vector<Vector2d> B{{1.5, 0.5}, {3.5, 0.5}, {3.5, 1.5}, {1.5, 1.5}};
    EXPECT_NEAR(assembly::penetration(A, B), 0.5, 1e-12); // B's corner (1.5, 0.5) is 0.5 inside A
    const std::vector<Vector2d> C{{3, 0}, {4, 0}, {4, 1}, {3, 1}};
    EXPECT_EQ(assembly::penetration(A, C), 0.0);
}

TEST(Assembly, test_sweep_contact_distance_along_a_direction) {
    const std::vector<Vector2d> A{{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const std::vector<Vector2d> B{{3, 0.5}, {4, 0.5}, {4, 2}, {3, 2}};
    auto s = assembly::sweep_contact(A, B, {1, 0});
    ASSERT_TRUE(s);
    EXPECT_NEAR(*s, 2.0, 1e-12);
    EXPECT_FALSE(assembly::sweep_contact(A, B, {-1, 0}));
}

// The scene generator's relative_pose (pose of the receiving object in the inserted one's frame) and
// the objects' poses in scene.json must agree with our fit of the table-frame point pairs.
TEST(Assembly, test_assembly_transform_agrees_with_the_scene_generator) {
    auto s = assembly::load_scene_folder(root() + "/data/scenes/demo", 0.001, 0.01);
    ASSERT_TRUE(s) << s.error;
    EXPECT_EQ(s->obstacle, 1);
    EXPECT_EQ(s->spec.inserted, 2);
    EXPECT_EQ(s->spec.receiving, 3);
    auto M = assembly::assembly_transform(s->spec);
    ASSERT_TRUE(M);
    std::ifstream f(root() + "/data/scenes/demo/scene.json");
    const auto d = nlohmann::json::parse(f);
    auto pose = [&](int id) {
        for (const auto &o : d["objects"]) {
            if (o["id"] == id) {
                return Pose2{Vector2d(o["pose"]["x"].get<double>(), o["pose"]["y"].get<double>()) / 1000.0,
                             o["pose"]["theta"].get<double>()};
            }
        }
        return Pose2{};
    };
    const auto &rp = d["assemblies"][0]["relative_pose"];
    const Pose2 rel{Vector2d(rp["x"].get<double>(), rp["y"].get<double>()) / 1000.0, rp["theta"].get<double>()};
    const Pose2 want = pose(2) * rel; // where the cap belongs with the pen where it is
    const Pose2 got = *M * pose(3);
    EXPECT_NEAR((want.t - got.t).norm(), 0, 2e-6);
    EXPECT_NEAR(assembly::angle_diff(want.theta, got.theta), 0, 1e-5);
}

TEST(Assembly, test_spec_file_yaml_with_scene_and_point_pairs) {
    const std::string path = "/tmp/brace_test_spec_" + std::to_string(::getpid()) + ".yaml";
    std::ofstream(path)
        << "version: 1\nscene: " << root() << "/data/scenes/demo\ninserted: 2\nreceiving: 3\n"
        << "point_pairs:\n  - {inserted: [1, 2], receiving: [3, 4]}\n  - {inserted: [5, 6], receiving: [7, 8]}\n"
        << "arm_base: {x: 260, y: -40}\n";
    auto s = assembly::load_spec_file(path);
    ASSERT_TRUE(s) << s.error;
    EXPECT_EQ(*s->inserted, 2);
    ASSERT_EQ(s->pairs.size(), 2u);
    EXPECT_NEAR((s->pairs[1].receiving - Vector2d(0.007, 0.008)).norm(), 0, 1e-15);
    EXPECT_NEAR((*s->arm_base)[1], -40, 1e-12);
    std::ofstream(path) << "version: 3\nscene: x\n";
    EXPECT_FALSE(assembly::load_spec_file(path));
    std::remove(path.c_str());
}

TEST(Assembly, test_suggestion_ranks_the_pen_into_its_cap_on_the_demo) {
    auto s = assembly::load_scene_folder(root() + "/data/scenes/demo", 0.001, 0.01);
    ASSERT_TRUE(s);
    const auto sug = assembly::suggest(s->objects, s->obstacle);
    ASSERT_FALSE(sug.empty());
    bool pen_cap_ranked = false;
    for (std::size_t i = 0; i < sug.size() && i < 3; ++i)
        pen_cap_ranked |= sug[i].spec.inserted == 2 && sug[i].spec.receiving == 3;
    EXPECT_TRUE(pen_cap_ranked);
    for (std::size_t i = 1; i < sug.size(); ++i)
        EXPECT_GE(sug[i - 1].fit, sug[i].fit);
}

TEST(Assembly, test_demo_plan_assembles_within_tolerance_with_a_braced_third_contact) {
    const auto *s = &demo_scene();
    auto pb = problem(*s, false);
    const auto r = planner::plan_auto_placed(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    const auto sim = planner::simulate(pb, r);
    EXPECT_TRUE(sim.within_tolerance);
    EXPECT_LT(sim.pair_error_m, 1e-6);
    const auto &ins = r.moves.back();
    EXPECT_EQ(ins.purpose, "insert");
    ASSERT_NE(ins.third_object, 0);
    const auto *obstacle = s->object(s->obstacle);
    EXPECT_LE(assembly::distance_to_polygon(obstacle->polygon, ins.third), pb.options.contact_tol + 1e-9);
    EXPECT_LE(ins.width + 2 * pb.options.fingers.clearance, pincher().gripper.max_opening);
    // Deterministic: the same plan twice.
    const auto r2 = planner::plan(pb);
    ASSERT_EQ(r2.moves.size(), r.moves.size());
    EXPECT_EQ(r2.trace, r.trace);
    // Joint segments within the arm's limits, gripper opened wider than the object.
    auto ap = planner::arm_plan(pb, r, "demo");
    ASSERT_TRUE(ap) << ap.error;
    for (const auto &seg : ap->segments)
        EXPECT_EQ(arm::limit_violation(pincher(), seg.position), "");
    EXPECT_EQ(ap->steps.front().name.rfind("approach", 0), 0u);
}

// The hand cannot turn: along a waist slide the fingertip centre's bearing about the base turns exactly
// as the object does, its radius changes linearly, and a slide without a turn stays on its radial line.
TEST(Assembly, test_waist_slide_turns_the_object_with_the_bearing) {
    const Vector2d base(0.2, -0.1), q(0.01, 0.002);
    const Pose2 a{{0.05, 0.08}, 0.3};
    const Vector2d ma = a.apply(q);
    const double pa = std::atan2((ma - base).y(), (ma - base).x());
    // b: the object turned 0.5 rad about the base and pushed 20 mm outward.
    const Eigen::Rotation2Dd R(0.5);
    const Vector2d mb = base + R * (ma - base) * (1 + 0.02 / (ma - base).norm());
    Pose2 b;
    b.theta = a.theta + 0.5;
    b.t = mb - Eigen::Rotation2Dd(b.theta) * q;
    const auto poses = planner::waist_slide(base, a, b, q, 10);
    ASSERT_EQ(poses.size(), 10u);
    for (std::size_t s = 0; s < poses.size(); ++s) {
        const double u = static_cast<double>(s + 1) / 10;
        const Vector2d m = poses[s].apply(q) - base;
        EXPECT_NEAR(assembly::angle_diff(std::atan2(m.y(), m.x()) - pa, poses[s].theta - a.theta), 0, 1e-9) << s;
        EXPECT_NEAR(m.norm(), (ma - base).norm() + 0.02 * u, 1e-9) << s;
    }
    EXPECT_NEAR((poses.back().t - b.t).norm(), 0, 1e-12);
    // A push along the radial line: every pose on it, no turn.
    const Pose2 c = Pose2::translation(-0.03 * (ma - base).normalized()) * a;
    for (const auto &X : planner::waist_slide(base, a, c, q, 5)) {
        const Vector2d m = X.apply(q) - base;
        EXPECT_NEAR(assembly::angle_diff(std::atan2(m.y(), m.x()), pa), 0, 1e-9);
        EXPECT_NEAR(X.theta, a.theta, 1e-12);
    }
}

// On the demo the arm's base is found where the pen's and the cap's axes cross; every grasp has its
// finger line across the radial direction, and during each slide the waist turns by exactly the held
// object's turn (the joint plan, not the planner's own poses, is checked). With the base moved off the
// cap's axis the plan is refused, naming the hand that cannot turn.
TEST(Assembly, test_demo_plan_turns_held_objects_only_with_the_waist) {
    const auto *s = &demo_scene();
    auto pb = problem(*s, false);
    const auto r = planner::plan_auto_placed(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_NEAR(pb.placement.x_mm, 260.0, 1.0); // tools/brace_tools/scenes/generate.py DEMO_ARM_BASE_MM
    EXPECT_NEAR(pb.placement.y_mm, -40.0, 1.0);
    grasp::HandYaw yaw;
    yaw.base = pb.placement.waist_table_m();
    auto ap = planner::arm_plan(pb, r, "demo");
    ASSERT_TRUE(ap) << ap.error;
    const int waist = pincher().waist;
    bool turned = false;
    for (std::size_t k = 0; k < r.moves.size(); ++k) {
        const auto &m = r.moves[k];
        EXPECT_LE(grasp::hand_yaw_error(yaw, m.finger1, m.finger2), pb.options.yaw_tol) << m.purpose;
        // steps per move: approach, grasp, slide, release, retreat; the grasp and release segments.
        const auto &grasp_step = ap->steps[5 * k + 1], &release_step = ap->steps[5 * k + 3];
        ASSERT_EQ(grasp_step.name.rfind("grasp", 0), 0u);
        ASSERT_EQ(release_step.name.rfind("release", 0), 0u);
        const double w0 =
            ap->segments[static_cast<std::size_t>(grasp_step.first_segment)].position[static_cast<std::size_t>(waist)];
        const double w1 = ap->segments[static_cast<std::size_t>(release_step.first_segment)]
                              .position[static_cast<std::size_t>(waist)];
        const double turn = m.to.theta - m.from.theta;
        EXPECT_NEAR(assembly::angle_diff(w1 - w0, turn), 0, pb.options.yaw_tol) << m.purpose;
        turned |= std::abs(turn) > 0.5;
    }
    EXPECT_TRUE(turned); // the pen is turned onto the cap's line (55 degrees)
    planner::Problem off = problem(*s, false);
    off.placement = pb.placement;
    off.placement.x_mm += 40;
    const auto refused = planner::plan(off);
    ASSERT_FALSE(refused.ok);
    EXPECT_NE(refused.failure.find("cannot turn"), std::string::npos) << refused.failure;
}

// The demo's pen turned parallel to the cap's axis, beside it: no line through a waist can carry both
// the push and the pen's grasp, so there is no base and the failure says so; lined up with the cap
// (on its axis) every candidate lies on that axis.
TEST(Assembly, test_auto_placement_needs_the_axes_to_cross_or_line_up) {
    assembly::Scene s = demo_scene();
    auto move_pen = [&](const Pose2 &T) {
        for (auto &o : s.objects) {
            if (o.id != s.spec.inserted)
                continue;
            o.contour = assembly::transformed(o.contour, T);
            for (auto &p : o.polygon)
                p = T.apply(p);
        }
        for (auto &pp : s.spec.pairs)
            pp.inserted = T.apply(pp.inserted);
    };
    const auto *pen = s.object(s.spec.inserted), *cap = s.object(s.spec.receiving);
    const Vector2d pen_axis = (s.spec.pairs[0].inserted + s.spec.pairs[1].inserted) / 2 - pen->contour.centroid;
    const Vector2d cap_axis = cap->contour.centroid - (s.spec.pairs[0].receiving + s.spec.pairs[1].receiving) / 2;
    Pose2 turn; // about the pen's centroid, onto the cap's direction (tip towards the opening)
    turn.theta = std::atan2(cap_axis.y(), cap_axis.x()) - std::atan2(pen_axis.y(), pen_axis.x());
    turn.t = pen->contour.centroid - Eigen::Rotation2Dd(turn.theta) * pen->contour.centroid;
    move_pen(turn);
    EXPECT_TRUE(planner::auto_placements(s, pincher(), arm::MotionParams{}).empty());
    auto pb = problem(s, false);
    const auto r = planner::plan_auto_placed(pb);
    ASSERT_FALSE(r.ok);
    EXPECT_NE(r.failure.find("no arm base"), std::string::npos) << r.failure;
    // Slide it sideways onto the cap's axis: now the bases lie along that axis.
    const Vector2d rim = (s.spec.pairs[0].receiving + s.spec.pairs[1].receiving) / 2;
    const Vector2d tip = (s.spec.pairs[0].inserted + s.spec.pairs[1].inserted) / 2, u = cap_axis.normalized();
    const Vector2d off = (rim - tip) - (rim - tip).dot(u) * u;
    move_pen(Pose2::translation(off));
    const auto bases = planner::auto_placements(s, pincher(), arm::MotionParams{});
    ASSERT_FALSE(bases.empty());
    for (const auto &b : bases) {
        const Vector2d d = Vector2d(b.x_mm, b.y_mm) / 1000 - rim;
        EXPECT_NEAR(d.x() * u.y() - d.y() * u.x(), 0, 1e-6);
    }
}

TEST(Assembly, test_planner_explains_a_failure) {
    auto s = assembly::load_scene_folder(root() + "/data/scenes/s001", 0.001, 0.01);
    ASSERT_TRUE(s);
    auto pb = problem(*s, false);
    pb.options.max_depth = 0;
    const auto r = planner::plan(pb);
    ASSERT_FALSE(r.ok);
    EXPECT_NE(r.failure.find("no plan within depth 0"), std::string::npos);
    EXPECT_NE(r.failure.find("obstacle"), std::string::npos) << r.failure;
}

TEST(Assembly, test_obstacle_is_never_penetrated_by_a_planned_final_pose) {
    const auto *s = &demo_scene();
    auto pb = problem(*s, false);
    const auto r = planner::plan_auto_placed(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    for (const auto &m : r.moves) {
        std::vector<Vector2d> P;
        for (const auto &p : s->object(m.object)->polygon)
            P.push_back(m.to.apply(p));
        EXPECT_LE(assembly::penetration(P, s->object(s->obstacle)->polygon), pb.options.collision_tol);
    }
}

// On every bundled scene the pruned search returns the same best grasp as the exhaustive one, in every
// grasp search the planner makes (2 mm contour spacing keeps the exhaustive runs short).
TEST(Assembly, test_pruned_search_matches_exhaustive_on_the_bundled_scenes) {
    int searches = 0;
    for (const auto &e : std::filesystem::directory_iterator(root() + "/data/scenes")) {
        if (!std::filesystem::exists(e.path() / "scene.json"))
            continue;
        auto s = assembly::load_scene_folder(e.path().string(), 0.002, 0.01);
        ASSERT_TRUE(s) << s.error;
        auto pp = problem(*s, false), pe = problem(*s, true);
        pp.options.max_depth = pe.options.max_depth = 1;
        const auto rp = planner::plan(pp), re = planner::plan(pe);
        // Compare while both planners solve the same search problems (they part ways when a grasp
        // beyond the best is taken, e.g. after the best is unreachable, and the ranked tails differ).
        for (std::size_t k = 0; k < std::min(rp.stats.best_per_search.size(), re.stats.best_per_search.size()); ++k) {
            if (std::abs(rp.stats.search_keys[k] - re.stats.search_keys[k]) > 1e-9)
                break;
            const auto &a = rp.stats.best_per_search[k], &b = re.stats.best_per_search[k];
            EXPECT_TRUE(a.i == b.i && a.j == b.j && a.k == b.k)
                << e.path() << " search " << k << ": pruned (" << a.i << "," << a.j << "," << a.k << ") " << a.score
                << " exhaustive (" << b.i << "," << b.j << "," << b.k << ") " << b.score;
            ++searches;
        }
    }
    EXPECT_GT(searches, 10);
}

// ---- pairing by clicks ------------------------------------------------------------------------

namespace {
// A w x h m rectangle object with its lower left corner at (x, y).
brace::assembly::Object box_object(int id, double x, double y, double w, double h) {
    brace::assembly::Object o;
    o.id = id;
    o.polygon = {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
    return o;
}
// A pen at y 0.10 (ids 1), a cap at y 0.20 (2), the obstacle block (3).
std::vector<brace::assembly::Object> pairing_objects() {
    return {box_object(1, 0.10, 0.10, 0.12, 0.01), box_object(2, 0.10, 0.20, 0.05, 0.012),
            box_object(3, 0.30, 0.20, 0.06, 0.04)};
}
} // namespace

TEST(Pairing, clicks_in_order_give_the_spec_with_both_correspondences) {
    brace::assembly::PairingSession p(pairing_objects(), 3);
    EXPECT_NE(p.prompt().find("inserted object"), std::string::npos);
    for (const Eigen::Vector2d &c :
         {Eigen::Vector2d(0.15, 0.105), Eigen::Vector2d(0.12, 0.205), Eigen::Vector2d(0.20, 0.105),
          Eigen::Vector2d(0.11, 0.206), Eigen::Vector2d(0.19, 0.105), Eigen::Vector2d(0.12, 0.206)}) {
        ASSERT_FALSE(p.done());
        EXPECT_EQ(p.click(c), "") << p.prompt();
    }
    ASSERT_TRUE(p.done());
    EXPECT_EQ(p.spec().inserted, 1);
    EXPECT_EQ(p.spec().receiving, 2);
    EXPECT_EQ(p.spec().obstacle, 3);
    ASSERT_EQ(p.spec().pairs.size(), 2u);
    EXPECT_TRUE(p.spec().pairs[1].receiving.isApprox(Eigen::Vector2d(0.12, 0.206)));
    EXPECT_NE(p.click({0.15, 0.105}).find("complete"), std::string::npos);
}

// A refused click changes nothing and says why and what to click instead.
TEST(Pairing, bad_clicks_are_refused_with_the_reason) {
    brace::assembly::PairingSession p(pairing_objects(), 3);
    EXPECT_NE(p.click({0.5, 0.5}).find("is on no object; click inside the inserted object"), std::string::npos);
    EXPECT_NE(p.click({0.32, 0.22}).find("object 3 is already chosen (obstacle)"), std::string::npos);
    ASSERT_EQ(p.click({0.15, 0.105}), "");
    EXPECT_NE(p.click({0.16, 0.105}).find("object 1 is already chosen (inserted)"), std::string::npos);
    ASSERT_EQ(p.click({0.12, 0.205}), "");
    EXPECT_NE(p.click({0.12, 0.205}).find("not on the inserted object (object 1)"), std::string::npos);
    ASSERT_EQ(p.click({0.20, 0.105}), "");
    ASSERT_EQ(p.click({0.11, 0.206}), "");
    ASSERT_EQ(p.click({0.19, 0.105}), "");
    // 10 mm apart on the pen, 30 mm on the cap: no rigid motion does that
    EXPECT_NE(p.click({0.14, 0.206}).find("no rigid motion matches these points"), std::string::npos);
    EXPECT_FALSE(p.done());
    EXPECT_NE(p.click({0.111, 0.206}).find("at least 5 mm apart"), std::string::npos);
    EXPECT_EQ(p.click({0.12, 0.2062}), "");
    EXPECT_TRUE(p.done());
}

TEST(Pairing, an_unknown_obstacle_is_the_last_click_and_undo_takes_clicks_back) {
    brace::assembly::PairingSession p(pairing_objects(), 0);
    for (const Eigen::Vector2d &c :
         {Eigen::Vector2d(0.15, 0.105), Eigen::Vector2d(0.12, 0.205), Eigen::Vector2d(0.20, 0.105),
          Eigen::Vector2d(0.11, 0.206), Eigen::Vector2d(0.19, 0.105), Eigen::Vector2d(0.12, 0.206)})
        ASSERT_EQ(p.click(c), "");
    EXPECT_FALSE(p.done());
    EXPECT_NE(p.prompt().find("obstacle"), std::string::npos);
    EXPECT_NE(p.click({0.15, 0.105}).find("already chosen (inserted)"), std::string::npos);
    ASSERT_EQ(p.click({0.33, 0.22}), "");
    EXPECT_TRUE(p.done());
    EXPECT_EQ(p.spec().obstacle, 3);
    ASSERT_TRUE(p.undo());
    EXPECT_FALSE(p.done());
    EXPECT_EQ(p.spec().obstacle, 0);
    EXPECT_EQ(p.points().size(), 6u);
    for (int k = 0; k < 6; ++k)
        ASSERT_TRUE(p.undo());
    EXPECT_FALSE(p.undo());
    EXPECT_EQ(p.spec().inserted, 0);
}

TEST(Pairing, the_suggestion_is_accepted_whole_or_refused_when_there_is_none) {
    brace::assembly::PairingSession p(pairing_objects(), 3);
    EXPECT_NE(p.accept(brace::assembly::Spec{}).find("no suggestion"), std::string::npos);
    brace::assembly::Spec s;
    s.inserted = 1;
    s.receiving = 2;
    s.obstacle = 3;
    s.pairs = {{{0.2, 0.105}, {0.11, 0.206}}, {{0.19, 0.105}, {0.12, 0.206}}};
    EXPECT_EQ(p.accept(s), "");
    EXPECT_TRUE(p.done());
    EXPECT_EQ(p.spec().pairs.size(), 2u);
    EXPECT_TRUE(p.undo());
    EXPECT_EQ(p.spec().inserted, 0);
}

namespace {
const arm::ArmModel &reactor() {
    static auto m = arm::load_arm_model(root() + "/data/arm/reactor.yaml");
    EXPECT_TRUE(m) << m.error;
    return *m;
}
planner::Problem reactor_problem(const assembly::Scene &s) {
    planner::Problem pb;
    pb.scene = &s;
    pb.arm = &reactor();
    pb.scorer = {&model(), *grasp::parse_feature_set(model().feature_set())};
    const auto cell = arm::load_cell(root() + "/data/calib/cell.yaml");
    EXPECT_TRUE(cell) << cell.error;
    pb.placement = cell->base;
    return pb;
}
// The angle between two lines (mod pi), in [0, pi/2].
double line_diff(double a, double b) {
    return std::abs(std::remainder(a - b, M_PI));
}
} // namespace

// With wrist rotate a slide is the object's pose path: the held point on a straight line, the object
// turning linearly, the last pose the target.
TEST(Assembly, test_pose_slide_moves_the_held_point_straight_while_the_object_turns) {
    const Vector2d q(0.01, 0.002);
    const Pose2 a{{0.05, 0.08}, 0.3}, b{{0.12, 0.02}, 1.1};
    const auto poses = planner::pose_slide(a, b, q, 8);
    ASSERT_EQ(poses.size(), 8u);
    const Vector2d pa = a.apply(q), pb = b.apply(q);
    for (std::size_t s = 0; s < poses.size(); ++s) {
        const double u = static_cast<double>(s + 1) / 8;
        EXPECT_NEAR((poses[s].apply(q) - (pa + u * (pb - pa))).norm(), 0, 1e-12) << s;
        EXPECT_NEAR(poses[s].theta, 0.3 + u * 0.8, 1e-12) << s;
    }
    EXPECT_NEAR((poses.back().t - b.t).norm(), 0, 1e-15);
}

// The Reactor at the cell's fixed base plans the demo: within tolerance, and the joint plan (FK of its
// segments, not the planner's poses) keeps each grasp: through every slide the fingertip centre stays
// on the object's held point and the finger line turns exactly as the object, with the roll doing it.
TEST(Assembly, test_reactor_demo_plan_at_the_cell_base_keeps_the_grasp_with_the_roll) {
    const auto *s = &demo_scene();
    auto pb = reactor_problem(*s);
    const auto r = planner::plan(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    const auto sim = planner::simulate(pb, r);
    EXPECT_TRUE(sim.within_tolerance) << sim.pair_error_m;
    auto ap = planner::arm_plan(pb, r, "demo");
    ASSERT_TRUE(ap) << ap.error;
    const auto &A = reactor();
    double roll_span = 0;
    std::size_t seg = 0;
    for (const auto &m : r.moves) {
        const auto way = planner::move_waypoints(pb, m, 0, 0);
        const Vector2d mid0 = 0.5 * (m.finger1 + m.finger2), q = m.from.inverse().apply(mid0);
        const double yaw0 = std::atan2((m.finger2 - m.finger1).y(), (m.finger2 - m.finger1).x());
        for (std::size_t k = 0; k < way.size(); ++k) {
            // A flowing run is thinned: the plan sends the waypoints whose planned fingertip it holds.
            const Eigen::Vector3d tip(way[k].hand.p.x(), way[k].hand.p.y(), way[k].z);
            if (seg >= ap->segments.size() || (ap->segments[seg].fingertip - tip).norm() > 1e-12)
                continue;
            const auto &joints = ap->segments[seg++].position;
            EXPECT_EQ(arm::limit_violation(A, joints), "");
            const Eigen::Vector3d p = arm::fk(A, joints);
            const Vector2d t = pb.placement.arm_m_to_table_mm(p.head<2>()) / 1000.0;
            EXPECT_NEAR((t - way[k].hand.p).norm(), 0, 1e-9) << way[k].step;
            EXPECT_LT(line_diff(arm::finger_yaw(A, joints) + pb.placement.theta, way[k].hand.yaw), 1e-9);
            roll_span = std::max(roll_span, std::abs(joints[static_cast<std::size_t>(A.roll)]));
        }
        // At the release the held point is where the object's final pose puts it, the line turned with it.
        EXPECT_NEAR((way.back().hand.p - m.to.apply(q)).norm(), 0, 1e-9) << m.purpose;
        EXPECT_NEAR(way.back().hand.yaw - yaw0, m.to.theta - m.from.theta, 1e-9) << m.purpose;
    }
    EXPECT_EQ(seg, ap->segments.size());
    EXPECT_GT(roll_span, 0.05); // the roll, not the waist, turns the fingers onto the grasps
}

// Approaches, slides and retreats go as waypoint motions the controller accepts (consecutive
// waypoints, a tolerance at most half of each move, waypoint 0 starting where the arm is), each
// segment with limits in proportion to its joints' moves (one profile shape: a straight joint line)
// and within the arm's; stop-and-go sends every waypoint alone, as many as move_waypoints gives.
TEST(Assembly, test_reactor_demo_plan_flows_through_waypoint_motions_on_straight_joint_lines) {
    auto pb = reactor_problem(demo_scene());
    const auto r = planner::plan(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    auto ap = planner::arm_plan(pb, r, "demo");
    ASSERT_TRUE(ap) << ap.error;
    const auto &A = reactor();
    int motions = 0;
    for (std::size_t k = 1; k < ap->segments.size(); ++k) {
        const auto &s = ap->segments[k], &before = ap->segments[k - 1];
        double longest = 0, per_rad = -1;
        for (std::size_t j = 0; j < s.position.size(); ++j)
            longest = std::max(longest, std::abs(s.position[j] - before.position[j]));
        if (s.waypoint == 0 && s.blend_tolerance > 0) {
            ++motions;
            EXPECT_EQ(s.start_position, before.position);
        }
        if (s.waypoint > 0)
            EXPECT_EQ(s.waypoint, before.waypoint + 1);
        EXPECT_LE(s.blend_tolerance, 0.5 * longest);
        EXPECT_LE(before.blend_tolerance, 0.5 * longest);
        for (std::size_t j = 0; j < s.position.size(); ++j) {
            EXPECT_LE(s.max_velocity[j], A.joints[j].vmax * (1 + 1e-12));
            EXPECT_LE(s.max_jerk[j], A.joints[j].jmax * (1 + 1e-12));
            const double d = std::abs(s.position[j] - before.position[j]);
            if (s.waypoint == 0 && s.blend_tolerance == 0 && before.blend_tolerance == 0)
                continue; // a lone segment keeps the arm's limits
            if (d >= 0.02 * longest && per_rad < 0)
                per_rad = s.max_velocity[j] / d;
            else if (d >= 0.02 * longest)
                EXPECT_NEAR(s.max_velocity[j] / d, per_rad, 1e-9 * per_rad) << k << " joint " << j;
        }
    }
    // the way down and up of every move, and at least one slide (the brace's short push may be one
    // segment: its straight joint line needs no waypoint between)
    EXPECT_GE(motions, 2 * static_cast<int>(r.moves.size()) + 1);
    pb.options.motion.flow = false;
    auto stop = planner::arm_plan(pb, r, "demo");
    ASSERT_TRUE(stop) << stop.error;
    std::size_t n = 0;
    for (const auto &m : r.moves)
        n += planner::move_waypoints(pb, m, 0, 0).size();
    EXPECT_EQ(stop->segments.size(), n);
    for (const auto &s : stop->segments)
        EXPECT_EQ(s.blend_tolerance, 0.0);
}

// A held object turned by more than the roll spans (three quarter-and-more turns about the held point)
// is refused naming the step, the waypoint and the roll's limit.
TEST(Assembly, test_a_turn_beyond_the_roll_range_names_the_wrist_rotate) {
    const auto *s = &demo_scene();
    auto pb = reactor_problem(*s);
    const auto *pen = s->object(s->spec.inserted);
    planner::Move m;
    m.object = pen->id;
    m.purpose = "insert";
    m.finger1 = pen->contour.centroid + Vector2d(0, 0.005);
    m.finger2 = pen->contour.centroid - Vector2d(0, 0.005);
    Pose2 about; // turns of 2 rad about the held point (the centroid)
    for (int i = 1; i <= 3; ++i) {
        about.theta = 2.0 * i;
        about.t = pen->contour.centroid - Eigen::Rotation2Dd(about.theta) * pen->contour.centroid;
        m.path.push_back(about);
    }
    m.to = m.path.back();
    auto q = planner::move_joints(pb, planner::move_waypoints(pb, m, 0.2, 0.1));
    ASSERT_FALSE(q);
    EXPECT_EQ(q.error.rfind("slide pen (insert): waypoint ", 0), 0u) << q.error;
    EXPECT_NE(q.error.find("wrist_rotate"), std::string::npos) << q.error;
    m.path.resize(1); // 2 rad: within the roll's 5.2 rad
    m.to = m.path.back();
    auto ok = planner::move_joints(pb, planner::move_waypoints(pb, m, 0.2, 0.1));
    EXPECT_TRUE(ok) << ok.error;
}

// A turning hand detours where the straight slide would cross the obstacle or leave the reach: on the
// bundled scenes at the cell's base some slides go through a pose beside the pre-insertion pose. For
// each, the straight start leg would have penetrated the obstacle or taken the held point out of
// reach, and the detoured path, sampled every 0.2 mm here, is nowhere deeper in the obstacle than
// the tolerance (the planner's swept check proves it between its samples).
TEST(Assembly, test_reactor_detours_when_the_straight_slide_is_blocked) {
    int detours = 0;
    for (const auto &e : std::filesystem::directory_iterator(root() + "/data/scenes")) {
        if (!std::filesystem::exists(e.path() / "scene.json") || e.path().filename() == "demo")
            continue;
        for (int k = 0; k < 2; ++k) {
            auto s = assembly::load_scene_folder(e.path().string(), 0.001, 0.01, k);
            if (!s || s->spec.pairs.size() < 2)
                continue;
            auto pb = reactor_problem(*s);
            const auto r = planner::plan(pb);
            if (!r.ok)
                continue;
            const auto &O = s->object(s->obstacle)->polygon;
            auto pen = [&](const planner::Move &m, const Pose2 &X) {
                std::vector<Vector2d> P;
                for (const auto &p : s->object(m.object)->polygon)
                    P.push_back(X.apply(p));
                return assembly::penetration(P, O);
            };
            for (const auto &m : r.moves) {
                if (m.path.size() != 3)
                    continue;
                ++detours;
                const Vector2d q = m.from.inverse().apply(0.5 * (m.finger1 + m.finger2));
                double straight = 0, detoured = 0;
                bool out_of_reach = false;
                for (const auto &X : planner::pose_slide(m.from, m.path[1], q, 400)) {
                    straight = std::max(straight, pen(m, X));
                    const Vector2d a = pb.placement.table_mm_to_arm_m(X.apply(q) * 1000.0);
                    const Eigen::Vector3d p(a.x(), a.y(), pb.options.motion.grasp_height);
                    out_of_reach |= !arm::ik_top_down(reactor(), p, 0.0);
                }
                Pose2 a = m.from;
                for (const auto &end : m.path) {
                    const double len = (end.t - a.t).norm();
                    for (const auto &X : planner::pose_slide(a, end, q, std::max(2, int(len / 0.0002))))
                        detoured = std::max(detoured, pen(m, X));
                    a = end;
                }
                EXPECT_TRUE(straight > pb.options.collision_tol || out_of_reach) << s->id << " " << m.purpose;
                EXPECT_LE(detoured, pb.options.collision_tol) << s->id << " " << m.purpose;
            }
        }
    }
    EXPECT_GE(detours, 1);
}

// The layout helper for an arm with wrist rotate: where the Pincher finds no base (s007's axes do
// not cross within its reach), the Reactor's grid of candidates does, each 50 mm from the others with
// both point pairs in reach, and the first that plans assembles the scene within tolerance.
TEST(Assembly, test_layout_helper_places_a_wrist_rotate_arm_where_the_pincher_has_no_base) {
    auto s = assembly::load_scene_folder(root() + "/data/scenes/s007", 0.001, 0.01);
    ASSERT_TRUE(s) << s.error;
    EXPECT_TRUE(planner::auto_placements(*s, pincher(), arm::MotionParams{}).empty());
    const auto bases = planner::auto_placements(*s, reactor(), arm::MotionParams{});
    ASSERT_GE(bases.size(), 2u);
    for (std::size_t i = 1; i < bases.size(); ++i)
        EXPECT_GE(std::hypot(bases[i].x_mm - bases[0].x_mm, bases[i].y_mm - bases[0].y_mm), 50.0 - 1e-9);
    auto pb = reactor_problem(*s);
    const auto r = planner::plan_auto_placed(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_TRUE(planner::simulate(pb, r).within_tolerance);
    EXPECT_TRUE(planner::arm_plan(pb, r, "s007"));
}

// At the fixed base a wrist-rotate hand turns the receiving object onto an obstacle face that keeps
// the assembly in reach: in s002 the marker cap's closed end points at no face it could be slid
// against within reach, so it is turned (by about 1 rad) as it is braced, then the marker goes in.
TEST(Assembly, test_reactor_turns_the_braced_object_onto_an_obstacle_face_in_reach) {
    auto s = assembly::load_scene_folder(root() + "/data/scenes/s002", 0.001, 0.01);
    ASSERT_TRUE(s) << s.error;
    auto pb = reactor_problem(*s);
    const auto r = planner::plan(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    ASSERT_EQ(r.moves.size(), 2u);
    const auto &brace = r.moves.front();
    EXPECT_EQ(brace.purpose, "brace");
    EXPECT_EQ(brace.object, s->spec.receiving);
    EXPECT_GT(std::abs(assembly::angle_diff(brace.to.theta, brace.from.theta)), 0.5);
    // Braced: against the obstacle, not into it.
    const auto *cap = s->object(brace.object);
    std::vector<Vector2d> placed;
    for (const auto &p : cap->polygon)
        placed.push_back(brace.to.apply(p));
    const double gap = assembly::signed_gap(placed, s->object(s->obstacle)->polygon);
    EXPECT_LE(gap, pb.options.contact_tol);
    EXPECT_GE(gap, -pb.options.collision_tol);
    EXPECT_EQ(r.moves.back().purpose, "insert");
    EXPECT_TRUE(planner::simulate(pb, r).within_tolerance);
    EXPECT_TRUE(planner::arm_plan(pb, r, "s002"));
}

// ---- swept paths, camera-like outlines, short outlines ----------------------------------------

namespace {
std::vector<Vector2d> rect(double x0, double y0, double x1, double y1) {
    return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}
// The deepest of n even samples of the leg (penetration of poly moved along it into O).
double sampled_depth(const planner::Leg &leg, const std::vector<Vector2d> &poly, const std::vector<Vector2d> &O,
                     int n) {
    double d = 0;
    for (int s = 0; s <= n; ++s) {
        std::vector<Vector2d> P;
        const Pose2 X = leg.at(static_cast<double>(s) / n);
        for (const auto &p : poly)
            P.push_back(X.apply(p));
        d = std::max(d, assembly::penetration(P, O));
    }
    return d;
}
} // namespace

// A 5 mm block crossed between two of the 12 samples of a 240 mm leg: every sample is clear, the leg
// is not. The swept check finds it; raised 0.2 mm clear of the block, or grazing it 0.3 mm deep, the
// same leg is proved clear.
TEST(Assembly, test_sweep_check_finds_an_obstacle_between_samples) {
    const auto O = rect(0.0, 0.0, 0.005, 0.02);
    const auto P = rect(-0.0025, -0.0025, 0.0025, 0.0025); // object frame, centred on the held point
    auto leg_at = [&](double y) {
        planner::Leg leg;
        leg.a = Pose2::translation({-0.1075, y});
        leg.b = Pose2::translation({0.1325, y}); // samples every 20 mm: at x = -7.5 and 12.5 mm
        return leg;
    };
    const double tol = 0.0005, res = 0.0001;
    const auto hit = planner::sweep_check(leg_at(0.0195), P, O, tol, res, 12); // 3 mm deep at the top
    EXPECT_FALSE(hit.clear);
    EXPECT_GT(hit.depth, tol);
    for (int s = 0; s <= 12; ++s) {
        std::vector<Vector2d> Q;
        for (const auto &p : P)
            Q.push_back(leg_at(0.0195).at(s / 12.0).apply(p));
        EXPECT_EQ(assembly::penetration(Q, O), 0.0) << s; // the 12 poses the planner used to check
    }
    EXPECT_TRUE(planner::sweep_check(leg_at(0.0227), P, O, tol, res, 12).clear);
    const auto graze = planner::sweep_check(leg_at(0.0222), P, O, tol, res, 12);
    EXPECT_TRUE(graze.clear);
    EXPECT_LE(graze.depth, 0.0003 + 1e-9);
}

// Over random turning legs (straight and about a waist) past a block, a proved leg is never deeper
// than the tolerance at 20,000 samples, and a refused one is deeper than tolerance - resolution / 2.
TEST(Assembly, test_sweep_check_bounds_the_depth_of_every_pose) {
    const auto O = rect(0.1, 0.1, 0.13, 0.16);
    const std::vector<Vector2d> P{{0, -0.004}, {0.06, -0.004}, {0.07, 0}, {0.06, 0.004}, {0, 0.004}};
    const double tol = 0.0005, res = 0.0001;
    std::srand(7);
    auto uni = [](double lo, double hi) { return lo + (hi - lo) * std::rand() / double(RAND_MAX); };
    int clear = 0, refused = 0;
    for (int t = 0; t < 300; ++t) {
        planner::Leg leg;
        leg.a = Pose2{{uni(0.0, 0.1), uni(0.05, 0.2)}, uni(-1, 1)};
        leg.b = Pose2{{uni(0.12, 0.25), uni(0.05, 0.2)}, uni(-1, 1)};
        leg.q = {0.02, 0};
        leg.turns = t % 2 == 0;
        leg.base = {0.1, -0.1};
        const auto sw = planner::sweep_check(leg, P, O, tol, res, 12);
        const int n = 20000;
        const double dense = sampled_depth(leg, P, O, n);
        if (sw.clear) {
            ++clear;
            EXPECT_LE(dense, tol + 1e-12) << t;
        } else {
            ++refused;
            EXPECT_GT(dense, tol - res / 2 - leg.speed(P) / n) << t;
        }
    }
    EXPECT_GT(clear, 20);
    EXPECT_GT(refused, 20);
}

namespace {
// A camera-like outline: points every `step` m of arc along the closed polygon from arc length
// `start` on, the polygon's own vertices not kept (as vision's boundary pixels fall).
std::vector<Vector2d> camera_like(const std::vector<Vector2d> &poly, double start, double step) {
    std::vector<double> cum{0};
    for (std::size_t i = 0; i < poly.size(); ++i)
        cum.push_back(cum.back() + (poly[(i + 1) % poly.size()] - poly[i]).norm());
    std::vector<Vector2d> out;
    std::size_t e = 0;
    for (double s = start; s < start + cum.back() - 1e-9; s += step) {
        const double w = std::fmod(s, cum.back());
        e = w < cum[e] ? 0 : e;
        while (cum[e + 1] <= w)
            ++e;
        const double t = (w - cum[e]) / (cum[e + 1] - cum[e]);
        out.push_back(poly[e] + t * (poly[(e + 1) % poly.size()] - poly[e]));
    }
    return out;
}
// A components JSON (brace segment --components) of a scene's objects: each outline camera-like from
// `start`, the obstacle as `obstacle` points (its polygon's corners when empty).
std::string components_of(const assembly::Scene &s, double start, const std::vector<Vector2d> &obstacle = {}) {
    nlohmann::json comps = nlohmann::json::array();
    for (const auto &o : s.objects) {
        const bool obst = o.id == s.obstacle;
        const auto pts = obst ? (obstacle.empty() ? o.polygon : obstacle) : camera_like(o.polygon, start, 0.001);
        nlohmann::json c = {{"id", o.id}, {"obstacle", obst}, {"contour_table_mm", nlohmann::json::array()}};
        for (const auto &p : pts)
            c["contour_table_mm"].push_back({p.x() * 1000, p.y() * 1000});
        comps.push_back(c);
    }
    return nlohmann::json{{"version", 1}, {"components", comps}}.dump();
}
assembly::Scene with_objects(const assembly::Scene &s, std::vector<assembly::Object> objects) {
    assembly::Scene r = s;
    r.objects = std::move(objects);
    return r;
}
} // namespace

// An obstacle given by its 4 corners is densified along its edges with the edges' own normals, and the
// scene plans from it; an outline of 2 points, or 3 on a line, is refused naming the component.
TEST(Assembly, test_a_short_component_outline_is_densified_or_refused_by_name) {
    const auto &demo = demo_scene();
    auto objs = assembly::components_from_json(components_of(demo, 0.0), "comps.json", 0.001, 0.01);
    ASSERT_TRUE(objs) << objs.error;
    ASSERT_EQ(objs->size(), demo.objects.size());
    const auto sc = with_objects(demo, *objs);
    const auto &block = *sc.object(sc.obstacle);
    ASSERT_EQ(block.polygon.size(), 4u);
    EXPECT_GT(block.contour.size(), 100u); // a point every 1 mm of its perimeter
    for (std::size_t i = 0; i < block.contour.size(); ++i) {
        EXPECT_LT(assembly::distance_to_polygon(block.polygon, block.contour.points[i]), 1e-9);
        const Vector2d out = block.contour.points[i] + 1e-4 * block.contour.normals[i];
        EXPECT_FALSE(assembly::point_in_polygon(block.polygon, out)) << i; // outward
    }
    auto pb = reactor_problem(sc);
    const auto r = planner::plan(pb);
    EXPECT_TRUE(r.ok) << r.failure;
    for (const auto &bad : {std::vector<Vector2d>{{0.1, 0.1}, {0.12, 0.1}},
                            std::vector<Vector2d>{{0.1, 0.1}, {0.11, 0.1}, {0.12, 0.1}}}) {
        auto e = assembly::components_from_json(components_of(demo, 0.0, bad), "comps.json", 0.001, 0.01);
        ASSERT_FALSE(e);
        EXPECT_NE(e.error.find("component 1 contour_table_mm has " + std::to_string(bad.size()) + " points"),
                  std::string::npos)
            << e.error;
    }
}

// The Pincher (no wrist rotate) plans the demo from camera-like outlines wherever their 1 mm samples
// start: its fingers touch where the closing line crosses the outline, not at the samples.
TEST(Assembly, test_a_plan_does_not_depend_on_where_contour_sampling_starts) {
    const auto &demo = demo_scene();
    int planned = 0;
    for (int k = 0; k < 10; ++k) {
        auto objs = assembly::components_from_json(components_of(demo, 0.0001 * k + 0.00003), "c.json", 0.001, 0.01);
        ASSERT_TRUE(objs) << objs.error;
        const auto sc = with_objects(demo, *objs);
        auto pb = problem(sc, false);
        const auto r = planner::plan_auto_placed(pb);
        EXPECT_TRUE(r.ok) << "start " << k * 0.1 << " mm: " << r.failure;
        if (!r.ok)
            continue;
        ++planned;
        EXPECT_TRUE(planner::simulate(pb, r).within_tolerance) << k;
        for (const auto &m : r.moves) {
            grasp::HandYaw y;
            y.on = true;
            y.base = pb.placement.waist_table_m();
            y.axis_from_radial = pincher().gripper.finger_axis;
            EXPECT_LE(grasp::hand_yaw_error(y, m.finger1, m.finger2), pb.options.yaw_tol) << k << " " << m.purpose;
            std::vector<Vector2d> poly;
            for (const auto &p : sc.object(m.object)->polygon)
                poly.push_back(m.from.apply(p));
            // On the observed outline: within its chords' distance from the true one at corners.
            EXPECT_LT(assembly::distance_to_polygon(poly, m.finger1), 0.0005);
            EXPECT_LT(assembly::distance_to_polygon(poly, m.finger2), 0.0005);
        }
    }
    EXPECT_EQ(planned, 10);
}

// The plan simulation checks what the planner promises: the demo's plan is nowhere deeper than the
// tolerance in the obstacle and holds every contact on its outline; a move detoured through the
// obstacle, or a finger 2 mm off the outline, fails it.
TEST(Assembly, test_simulation_fails_a_plan_through_the_obstacle_or_off_the_outline) {
    const auto &s = demo_scene();
    auto pb = reactor_problem(s);
    const auto r = planner::plan(pb);
    ASSERT_TRUE(r.ok) << r.failure;
    const auto sim = planner::simulate(pb, r);
    EXPECT_TRUE(sim.within_tolerance);
    EXPECT_LE(sim.obstacle_depth_m, pb.options.collision_tol);
    EXPECT_LT(sim.contact_error_m, 1e-9);
    auto through = r;
    auto &m = through.moves.front();
    const Vector2d held = s.object(m.object)->contour.centroid;
    const Vector2d into = s.object(s.obstacle)->contour.centroid - m.from.apply(held);
    m.path.insert(m.path.begin(), Pose2::translation(into) * m.from);
    const auto crossed = planner::simulate(pb, through);
    EXPECT_GT(crossed.obstacle_depth_m, 0.003);
    EXPECT_FALSE(crossed.within_tolerance);
    auto off = r;
    off.moves.back().finger1 += Vector2d(0.002, 0.0);
    const auto slipped = planner::simulate(pb, off);
    EXPECT_GT(slipped.contact_error_m, 0.0005);
    EXPECT_FALSE(slipped.within_tolerance);
}
