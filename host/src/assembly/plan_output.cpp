// After planning: the simulation in the plane, the arm motions as joint segments, plan.json.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "brace/atomic_file.hpp"
#include "brace/planner.hpp"

namespace brace::planner {

using Eigen::Vector2d;

Simulation simulate(const Problem &pb, const Result &r) {
    Simulation sim;
    std::map<int, Pose2> pose;
    for (const auto &o : pb.scene->objects) pose[o.id] = Pose2{};
    for (const auto &m : r.moves) {
        pose[m.object] = m.to;
        std::vector<std::pair<int, Pose2>> snap(pose.begin(), pose.end());
        sim.after_move.push_back(std::move(snap));
    }
    const auto &spec = pb.scene->spec;
    auto M = assembly::assembly_transform(spec);
    if (!M) return sim;
    const Pose2 want = pose[spec.inserted] * *M;   // where the receiving object belongs
    const Pose2 &have = pose[spec.receiving];
    sim.final_error_m = (want.t - have.t).norm();
    sim.final_error_rad = std::abs(assembly::angle_diff(want.theta, have.theta));
    for (const auto &pp : spec.pairs) {
        sim.pair_error_m = std::max(sim.pair_error_m, (pose[spec.inserted].apply(pp.inserted) - have.apply(pp.receiving)).norm());
    }
    sim.within_tolerance = r.ok && sim.pair_error_m <= pb.options.final_tol_m + 1e-9 &&
                           sim.final_error_rad <= pb.options.final_tol_rad;
    return sim;
}

Expected<arm::Plan> arm_plan(const Problem &pb, const Result &r, const std::string &name) {
    using E = Expected<arm::Plan>;
    const auto &A = *pb.arm;
    const auto &mp = pb.options.motion;
    arm::Plan plan;
    plan.name = name;
    for (const auto &j : A.joints) plan.joint_names.push_back(j.name);
    auto ik = [&](const Vector2d &table_m, double z, double grip) -> Expected<arm::JointVector> {
        const Vector2d a = pb.placement.table_mm_to_arm_m(table_m * 1000.0);
        return arm::ik_top_down(A, Eigen::Vector3d(a.x(), a.y(), z), grip);
    };
    auto step = [&](const std::string &s) { plan.steps.push_back({s, static_cast<int>(plan.segments.size())}); };
    for (const auto &m : r.moves) {
        const std::string obj = pb.scene->object(m.object)->name;
        auto open = arm::gripper_angle(A, std::min(A.gripper.max_opening, m.width + mp.open_margin));
        auto closed = arm::gripper_angle(A, std::max(0.0, m.width - mp.squeeze));
        if (!open) return E::fail("opening the gripper for " + obj + ": " + open.error);
        if (!closed) return E::fail("closing the gripper on " + obj + ": " + closed.error);
        const Vector2d mid0 = 0.5 * (m.finger1 + m.finger2);
        // The fingertip centre follows the object: pose P moves it to (P * from^-1)(mid0).
        std::vector<Vector2d> way{mid0};
        Pose2 prev = m.from;
        for (const auto &P : m.path) {
            const Vector2d a = (prev * m.from.inverse()).apply(mid0), b = (P * m.from.inverse()).apply(mid0);
            const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / mp.slide_step)));
            for (int s = 1; s <= n; ++s) {
                const Pose2 Xs = Pose2{prev.t + (P.t - prev.t) * (static_cast<double>(s) / n),
                                       prev.theta + assembly::angle_diff(P.theta, prev.theta) * s / n};
                way.push_back((Xs * m.from.inverse()).apply(mid0));
            }
            prev = P;
        }
        struct W {
            Vector2d p;
            double z, grip, speed, dur;
        };
        std::vector<std::pair<std::string, std::vector<W>>> steps = {
            {"approach " + obj, {{mid0, mp.approach_height, *open, 1.0, mp.min_duration}, {mid0, mp.grasp_height, *open, 1.0, mp.min_duration}}},
            {"grasp " + obj, {{mid0, mp.grasp_height, *closed, 1.0, mp.min_duration}}},
            {"slide " + obj + " (" + m.purpose + ")", {}},
            {"release " + obj, {{way.back(), mp.grasp_height, *open, 1.0, mp.min_duration}}},
            {"retreat", {{way.back(), mp.approach_height, *open, 1.0, mp.min_duration}}}};
        for (std::size_t k = 1; k < way.size(); ++k) steps[2].second.push_back({way[k], mp.grasp_height, *closed, mp.slide_speed_scale, mp.min_duration});
        for (const auto &[sname, ws] : steps) {
            step(sname);
            for (const auto &w : ws) {
                auto q = ik(w.p, w.z, w.grip);
                if (!q) return E::fail(sname + ": " + q.error);
                arm::add_segment(plan, A, *q, w.speed, w.dur);
            }
        }
    }
    return E::ok(std::move(plan));
}

namespace {
nlohmann::json pose_json(const Pose2 &p) { return {{"x_mm", p.t.x() * 1000}, {"y_mm", p.t.y() * 1000}, {"theta", p.theta}}; }
nlohmann::json mm_json(const Vector2d &p) { return {p.x() * 1000, p.y() * 1000}; }
}  // namespace

std::string plan_json(const Problem &pb, const Result &r, const Simulation &sim, const arm::Plan &ap) {
    nlohmann::json d;
    d["version"] = arm::kPlanVersion;
    d["name"] = ap.name;
    d["plan_id"] = static_cast<std::int64_t>(std::stoull(calib::fnv1a64_hex(ap.name + std::to_string(ap.segments.size())).substr(0, 15), nullptr, 16));
    d["ok"] = r.ok;
    d["num_joints"] = ap.joint_names.size();
    d["joint_names"] = ap.joint_names;
    d["units"] = {{"position", "rad"}, {"max_velocity", "rad/s"}, {"max_acceleration", "rad/s^2"}, {"max_jerk", "rad/s^3"},
                  {"min_duration", "s"}, {"table", "mm (scene table frame)"}};
    nlohmann::json segs = nlohmann::json::array();
    for (std::size_t i = 0; i < ap.segments.size(); ++i) {
        const auto &s = ap.segments[i];
        segs.push_back({{"segment_id", i}, {"position", s.position}, {"max_velocity", s.max_velocity},
                        {"max_acceleration", s.max_acceleration}, {"max_jerk", s.max_jerk}, {"min_duration", s.min_duration}});
    }
    d["num_segments"] = ap.segments.size();
    d["segments"] = segs;
    nlohmann::json steps = nlohmann::json::array();
    for (const auto &s : ap.steps) steps.push_back({{"name", s.name}, {"first_segment", s.first_segment}});
    d["num_steps"] = ap.steps.size();
    d["steps"] = steps;
    d["arm"] = {{"model", pb.arm->name}, {"base", {{"x_mm", pb.placement.x_mm}, {"y_mm", pb.placement.y_mm}, {"theta", pb.placement.theta}}}};
    const auto &sc = *pb.scene;
    d["scene"] = sc.id;
    d["spec"] = {{"inserted", sc.spec.inserted}, {"receiving", sc.spec.receiving}, {"obstacle", sc.obstacle}};
    nlohmann::json moves = nlohmann::json::array();
    for (const auto &m : r.moves) {
        nlohmann::json mj = {{"object", m.object}, {"name", sc.object(m.object)->name}, {"purpose", m.purpose},
                             {"from", pose_json(m.from)}, {"to", pose_json(m.to)},
                             {"fingers_mm", {mm_json(m.finger1), mm_json(m.finger2)}}, {"width_mm", m.width * 1000},
                             {"score", m.score}};
        if (m.third_object) {
            mj["third_object"] = m.third_object;
            mj["third_mm"] = mm_json(m.third);
        }
        moves.push_back(mj);
    }
    d["moves"] = moves;
    nlohmann::json after = nlohmann::json::array();
    for (const auto &snap : sim.after_move) {
        nlohmann::json s = nlohmann::json::object();
        for (const auto &[id, p] : snap) s[std::to_string(id)] = pose_json(p);
        after.push_back(s);
    }
    d["simulation"] = {{"poses_after_move", after}, {"pose", "of each object relative to its initial outline (table mm, rad)"},
                       {"final_error_mm", sim.final_error_m * 1000}, {"final_error_rad", sim.final_error_rad},
                       {"pair_error_mm", sim.pair_error_m * 1000}, {"within_tolerance", sim.within_tolerance}};
    d["failure"] = r.failure;
    d["trace"] = r.trace;
    d["stats"] = {{"seconds", r.stats.seconds}, {"searches", r.stats.searches}, {"candidates_scored", r.stats.search.scored},
                  {"bounds", r.stats.search.bounds}, {"enumerated", r.stats.search.enumerated}};
    return d.dump(1) + "\n";
}

}  // namespace brace::planner

namespace brace::planner {

arm::ArmPlacement auto_placement(const assembly::Scene &scene, const arm::ArmModel &arm, const arm::MotionParams &mp) {
    const double dz = mp.grasp_height + arm.hand - arm.base_height;
    const double l = arm.upper_arm + arm.forearm;
    const double r_max = std::sqrt(std::max(0.0, l * l - dz * dz)) * 1000 - 5;  // mm, 5 mm kept in reserve
    const double r_min = 90;                                                   // mm: the elbow limit and the base
    const arm::Joint &waist = arm.joint(arm.waist);
    std::vector<Vector2d> keys;
    Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (int id : {scene.spec.inserted, scene.spec.receiving}) {
        const auto *o = scene.object(id);
        if (!o) continue;
        for (std::size_t i = 0; i < o->contour.size(); i += 8) keys.push_back(o->contour.points[i] * 1000);
    }
    if (const auto *obs = scene.object(scene.obstacle)) {
        for (int id : {scene.spec.inserted, scene.spec.receiving}) {
            const auto *o = scene.object(id);
            if (!o) continue;
            Vector2d best = obs->contour.points.front();
            for (const auto &q : obs->contour.points) {
                if ((q - o->contour.centroid).norm() < (best - o->contour.centroid).norm()) best = q;
            }
            keys.push_back(best * 1000);
        }
    }
    for (const auto &k : keys) {
        lo = lo.cwiseMin(k);
        hi = hi.cwiseMax(k);
    }
    arm::ArmPlacement bestp;
    double best_margin = -1e18;
    for (double x = lo.x() - 250; x <= hi.x() + 250; x += 10) {
        for (double y = lo.y() - 250; y <= hi.y() + 250; y += 10) {
            double m = 1e18;
            for (const auto &k : keys) {
                const Vector2d d = k - Vector2d(x, y);
                const double r = d.norm();
                // The waist must turn to the point: its bearing (0 along +y, the IK's atan2(-x, y)) inside
                // the waist's limits; the margin is the arc (mm) to the nearer limit at that radius.
                const double bearing = std::atan2(-d.x(), d.y());
                const double turn = std::min(waist.max - bearing, bearing - waist.min) * r;
                m = std::min({m, r_max - r, r - r_min, turn});
            }
            if (m > best_margin) {
                best_margin = m;
                bestp = {x, y, 0.0};
            }
        }
    }
    return bestp;
}

}  // namespace brace::planner
