// After planning: the simulation in the plane, the arm motions as joint segments, plan.json.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <nlohmann/json.hpp>

#include "brace/atomic_file.hpp"
#include "brace/planner.hpp"

namespace brace::planner {

using Eigen::Vector2d;

namespace {

// The deepest the held object goes into the obstacle along move m, sampled so that no point of it
// moves more than `step` between samples (a dense check beside the planner's proof).
double move_depth(const Problem &pb, const Move &m, double step) {
    const auto &poly = pb.scene->object(m.object)->polygon;
    const auto &O = pb.scene->object(pb.scene->obstacle)->polygon;
    Leg leg;
    leg.q = m.from.inverse().apply(0.5 * (m.finger1 + m.finger2));
    leg.base = pb.placement.waist_table_m();
    leg.turns = pb.arm->has_roll();
    leg.a = m.from;
    double deepest = assembly::penetration(assembly::transformed(poly, m.from), O);
    for (const auto &end : m.path) {
        leg.b = end;
        const int n = std::max(1, static_cast<int>(std::ceil(leg.speed(poly) / step)));
        for (int k = 1; k <= n; ++k)
            deepest = std::max(
                deepest, assembly::penetration(assembly::transformed(poly, leg.at(static_cast<double>(k) / n)), O));
        leg.a = end;
    }
    return deepest;
}

// How far move m's contacts are from the outlines they touch: the fingers on the held object where
// the move starts, the third contact on the other object (or the obstacle) where it ends.
double contact_error(const Problem &pb, const Move &m, const std::map<int, Pose2> &pose) {
    const auto &held = assembly::transformed(pb.scene->object(m.object)->polygon, m.from);
    double e = std::max(assembly::distance_to_polygon(held, m.finger1), assembly::distance_to_polygon(held, m.finger2));
    if (m.third_object != 0) {
        const auto it = pose.find(m.third_object);
        const Pose2 X = it == pose.end() ? Pose2{} : it->second;
        e = std::max(e, assembly::distance_to_polygon(
                            assembly::transformed(pb.scene->object(m.third_object)->polygon, X), m.third));
    }
    return e;
}

} // namespace

Simulation simulate(const Problem &pb, const Result &r) {
    Simulation sim;
    std::map<int, Pose2> pose;
    for (const auto &o : pb.scene->objects)
        pose[o.id] = Pose2{};
    for (const auto &m : r.moves) {
        sim.obstacle_depth_m = std::max(sim.obstacle_depth_m, move_depth(pb, m, kSimulationStep));
        pose[m.object] = m.to;
        sim.contact_error_m = std::max(sim.contact_error_m, contact_error(pb, m, pose));
        std::vector<std::pair<int, Pose2>> snap(pose.begin(), pose.end());
        sim.after_move.push_back(std::move(snap));
    }
    const auto &spec = pb.scene->spec;
    auto M = assembly::assembly_transform(spec);
    if (!M)
        return sim;
    const Pose2 want = pose[spec.inserted] * *M; // where the receiving object belongs
    const Pose2 &have = pose[spec.receiving];
    sim.final_error_m = (want.t - have.t).norm();
    sim.final_error_rad = std::abs(assembly::angle_diff(want.theta, have.theta));
    for (const auto &pp : spec.pairs) {
        sim.pair_error_m =
            std::max(sim.pair_error_m, (pose[spec.inserted].apply(pp.inserted) - have.apply(pp.receiving)).norm());
    }
    const auto &o = pb.options;
    sim.within_tolerance = r.ok && sim.pair_error_m <= o.final_tol_m + 1e-9 && sim.final_error_rad <= o.final_tol_rad &&
                           sim.obstacle_depth_m <= o.collision_tol + 1e-12 && sim.contact_error_m <= o.final_tol_m;
    return sim;
}

namespace {
// The heights after `from` up to and including `to`, at most `step` apart: the way down or up.
std::vector<double> heights(double from, double to, double step) {
    const int n = std::max(1, static_cast<int>(std::ceil(std::abs(to - from) / step - 1e-9)));
    std::vector<double> z;
    for (int i = 1; i <= n; ++i)
        z.push_back(from + (to - from) * i / n);
    return z;
}
} // namespace

std::vector<Waypoint> move_waypoints(const Problem &pb, const Move &m, double open, double closed) {
    const std::string obj = pb.scene->object(m.object)->name;
    const auto &mp = pb.options.motion;
    // The fingertip centre follows the object along the planner's slides: at most slide_step of
    // travel between waypoints.
    // Flowing, the candidates are denser: arm_plan sends only those the joint-space lines need.
    const double step = mp.flow ? std::min(mp.slide_step, mp.flow_sample_step) : mp.slide_step;
    const std::vector<HandPose> way = hand_poses(pb.placement.waist_table_m(), m, step, pb.arm->has_roll());
    const double d = mp.min_duration;
    // Waypoints on the vertical keep a flowing fingertip on it; stop-and-go goes down in one segment.
    const double vertical_step = mp.flow ? step : mp.approach_height;
    std::vector<Waypoint> out{{"approach " + obj, way.front(), mp.approach_height, open, 1.0, d}};
    for (const double z : heights(mp.approach_height, mp.grasp_height, vertical_step))
        out.push_back({"approach " + obj, way.front(), z, open, 1.0, d, mp.flow});
    out.push_back({"grasp " + obj, way.front(), mp.grasp_height, closed, 1.0, d});
    for (std::size_t k = 1; k < way.size(); ++k)
        out.push_back({"slide " + obj + " (" + m.purpose + ")", way[k], mp.grasp_height, closed, mp.slide_speed_scale,
                       d, mp.flow});
    out.push_back({"release " + obj, way.back(), mp.grasp_height, open, 1.0, d});
    for (const double z : heights(mp.grasp_height, mp.approach_height, vertical_step))
        out.push_back({"retreat", way.back(), z, open, 1.0, d, mp.flow});
    return out;
}

Expected<std::vector<arm::JointVector>> move_joints(const Problem &pb, const std::vector<Waypoint> &way) {
    std::vector<arm::HandTarget> targets;
    for (const auto &w : way) {
        const Vector2d a = pb.placement.table_mm_to_arm_m(w.hand.p * 1000.0);
        targets.push_back({Eigen::Vector3d(a.x(), a.y(), w.z), w.hand.yaw - pb.placement.theta, w.grip});
    }
    auto q = arm::ik_path(*pb.arm, targets);
    if (q)
        return q;
    // "waypoint K of N: ..." -> name the step of waypoint K too.
    std::size_t k = 0;
    if (std::sscanf(q.error.c_str(), "waypoint %zu", &k) == 1 && k >= 1 && k <= way.size())
        return Expected<std::vector<arm::JointVector>>::fail(way[k - 1].step + ": " + q.error);
    return q;
}

Expected<arm::Plan> arm_plan(const Problem &pb, const Result &r, const std::string &name) {
    using E = Expected<arm::Plan>;
    const auto &A = *pb.arm;
    const auto &mp = pb.options.motion;
    arm::Plan plan;
    plan.name = name;
    for (const auto &j : A.joints)
        plan.joint_names.push_back(j.name);
    for (const auto &m : r.moves) {
        const std::string obj = pb.scene->object(m.object)->name;
        auto open = arm::gripper_angle(A, std::min(A.gripper.max_opening, m.width + mp.open_margin));
        auto closed = arm::gripper_angle(A, std::max(0.0, m.width - mp.squeeze));
        if (!open)
            return E::fail("opening the gripper for " + obj + ": " + open.error);
        if (!closed)
            return E::fail("closing the gripper on " + obj + ": " + closed.error);
        const std::vector<Waypoint> way = move_waypoints(pb, m, *open, *closed);
        auto q = move_joints(pb, way);
        if (!q)
            return E::fail(q.error);
        const std::size_t first = plan.segments.size();
        std::vector<Waypoint> sent;
        std::size_t after = 0; // the first waypoint not yet in a segment
        for (const std::size_t k : kept_waypoints(pb, way, *q)) {
            if (sent.empty() || way[k].step != sent.back().step)
                plan.steps.push_back({way[k].step, static_cast<int>(plan.segments.size())});
            arm::add_segment(plan, A, (*q)[k], way[k].speed, way[k].min_duration);
            for (; after <= k; ++after) {
                const Eigen::Vector3d tip(way[after].hand.p.x(), way[after].hand.p.y(), way[after].z);
                if (after < k)
                    plan.segments.back().path.push_back(tip); // left out: the straight joint line follows it
                else
                    plan.segments.back().fingertip = tip;
            }
            sent.push_back(way[k]);
        }
        join_motions(plan, first, sent, mp);
    }
    return E::ok(std::move(plan));
}

namespace {
nlohmann::json pose_json(const Pose2 &p) {
    return {{"x_mm", p.t.x() * 1000}, {"y_mm", p.t.y() * 1000}, {"theta", p.theta}};
}
nlohmann::json mm_json(const Vector2d &p) {
    return {p.x() * 1000, p.y() * 1000};
}

nlohmann::json segments_json(const arm::Plan &ap) {
    nlohmann::json segs = nlohmann::json::array();
    for (std::size_t i = 0; i < ap.segments.size(); ++i) {
        const auto &s = ap.segments[i];
        nlohmann::json j = {{"segment_id", i},
                            {"position", s.position},
                            {"max_velocity", s.max_velocity},
                            {"max_acceleration", s.max_acceleration},
                            {"max_jerk", s.max_jerk},
                            {"min_duration", s.min_duration},
                            {"waypoint", s.waypoint},
                            {"blend_tolerance", s.blend_tolerance},
                            {"fingertip_mm", {s.fingertip.x() * 1000, s.fingertip.y() * 1000, s.fingertip.z() * 1000}}};
        if (!s.start_position.empty())
            j["start_position"] = s.start_position;
        if (!s.path.empty()) {
            nlohmann::json path = nlohmann::json::array();
            for (const auto &p : s.path)
                path.push_back({p.x() * 1000, p.y() * 1000, p.z() * 1000});
            j["path_mm"] = path;
        }
        segs.push_back(std::move(j));
    }
    return segs;
}

nlohmann::json steps_json(const arm::Plan &ap) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto &s : ap.steps)
        steps.push_back({{"name", s.name}, {"first_segment", s.first_segment}});
    return steps;
}

nlohmann::json moves_json(const assembly::Scene &sc, const Result &r) {
    nlohmann::json moves = nlohmann::json::array();
    for (const auto &m : r.moves) {
        nlohmann::json mj = {{"object", m.object},         {"name", sc.object(m.object)->name},
                             {"purpose", m.purpose},       {"from", pose_json(m.from)},
                             {"to", pose_json(m.to)},      {"fingers_mm", {mm_json(m.finger1), mm_json(m.finger2)}},
                             {"width_mm", m.width * 1000}, {"score", m.score}};
        if (m.third_object) {
            mj["third_object"] = m.third_object;
            mj["third_mm"] = mm_json(m.third);
        }
        moves.push_back(mj);
    }
    return moves;
}

nlohmann::json simulation_json(const Simulation &sim) {
    nlohmann::json after = nlohmann::json::array();
    for (const auto &snap : sim.after_move) {
        nlohmann::json s = nlohmann::json::object();
        for (const auto &[id, p] : snap)
            s[std::to_string(id)] = pose_json(p);
        after.push_back(s);
    }
    return {{"poses_after_move", after},
            {"pose", "of each object relative to its initial outline (table mm, rad)"},
            {"final_error_mm", sim.final_error_m * 1000},
            {"final_error_rad", sim.final_error_rad},
            {"pair_error_mm", sim.pair_error_m * 1000},
            {"obstacle_depth_mm", sim.obstacle_depth_m * 1000},
            {"contact_error_mm", sim.contact_error_m * 1000},
            {"within_tolerance", sim.within_tolerance}};
}
} // namespace

std::string plan_json(const Problem &pb, const Result &r, const Simulation &sim, const arm::Plan &ap) {
    nlohmann::json d;
    d["version"] = arm::kPlanVersion;
    d["name"] = ap.name;
    d["plan_id"] = static_cast<std::int64_t>(
        std::stoull(calib::fnv1a64_hex(ap.name + std::to_string(ap.segments.size())).substr(0, 15), nullptr, 16));
    d["ok"] = r.ok;
    d["num_joints"] = ap.joint_names.size();
    d["joint_names"] = ap.joint_names;
    d["units"] = {{"position", "rad"},
                  {"max_velocity", "rad/s"},
                  {"max_acceleration", "rad/s^2"},
                  {"max_jerk", "rad/s^3"},
                  {"min_duration", "s"},
                  {"table", "mm (scene table frame)"},
                  {"blend_tolerance", "rad"},
                  {"fingertip_mm", "mm (table frame, z above the table)"}};
    d["num_segments"] = ap.segments.size();
    d["segments"] = segments_json(ap);
    d["num_steps"] = ap.steps.size();
    d["steps"] = steps_json(ap);
    d["arm"] = {{"model", pb.arm->name},
                {"base", {{"x_mm", pb.placement.x_mm}, {"y_mm", pb.placement.y_mm}, {"theta", pb.placement.theta}}}};
    const auto &sc = *pb.scene;
    d["scene"] = sc.id;
    d["spec"] = {{"inserted", sc.spec.inserted}, {"receiving", sc.spec.receiving}, {"obstacle", sc.obstacle}};
    d["moves"] = moves_json(sc, r);
    d["simulation"] = simulation_json(sim);
    d["failure"] = r.failure;
    d["trace"] = r.trace;
    d["stats"] = {{"seconds", r.stats.seconds},
                  {"searches", r.stats.searches},
                  {"candidates_scored", r.stats.search.scored},
                  {"bounds", r.stats.search.bounds},
                  {"enumerated", r.stats.search.enumerated}};
    return d.dump(1) + "\n";
}

} // namespace brace::planner

namespace brace::planner {

namespace {

// The line an object's insertion runs along: through the midpoint of its point pairs, pointing from
// its centroid to them (the inserted object's tip, the receiving object's opening).
struct Axis {
    Vector2d at, dir;
};
std::optional<Axis> pair_axis(const assembly::Scene &scene, int id, bool inserted) {
    const auto *o = scene.object(id);
    if (!o || scene.spec.pairs.empty())
        return std::nullopt;
    Vector2d mid = Vector2d::Zero();
    for (const auto &pp : scene.spec.pairs)
        mid += inserted ? pp.inserted : pp.receiving;
    mid /= static_cast<double>(scene.spec.pairs.size());
    const Vector2d d = mid - o->contour.centroid;
    if (d.norm() < 1e-6)
        return std::nullopt;
    return Axis{mid, d.normalized()};
}

// Where the bases may be. A hand that cannot turn: the crossing of the two axes, or (lined up) along
// the receiving one. With wrist rotate any base in reach will do: a 20 mm grid about the point pairs.
std::vector<Vector2d> candidate_bases(const Axis &ins, const Axis &rec, bool turns, double r_max) {
    std::vector<Vector2d> bases;
    if (turns) {
        const Vector2d c = 0.5 * (ins.at + rec.at);
        for (double x = -r_max; x <= r_max; x += 0.02) {
            for (double y = -r_max; y <= r_max; y += 0.02)
                bases.push_back(c + Vector2d(x, y));
        }
        return bases;
    }
    const double cross = ins.dir.x() * rec.dir.y() - ins.dir.y() * rec.dir.x();
    const Vector2d w = rec.at - ins.at;
    if (std::abs(cross) > 0.05) {
        const double s = (w.x() * rec.dir.y() - w.y() * rec.dir.x()) / cross;
        bases.push_back(ins.at + s * ins.dir);
    }
    const double off_line = std::abs(w.x() * rec.dir.y() - w.y() * rec.dir.x());
    if (std::abs(cross) <= 0.05 && off_line < 0.002) { // parallel and not lined up: no base
        for (double s = -0.4; s <= 0.4; s += 0.005)
            bases.push_back(rec.at + s * rec.dir);
    }
    return bases;
}

} // namespace

std::vector<arm::ArmPlacement> auto_placements(const assembly::Scene &scene, const arm::ArmModel &arm,
                                               const arm::MotionParams &mp, double footprint) {
    const double dz = mp.grasp_height + arm.hand - arm.base_height;
    const double l = arm.upper_arm + arm.forearm;
    const double r_max = std::sqrt(std::max(0.0, l * l - dz * dz)) - 0.005; // m, 5 mm kept in reserve
    const double r_min = 0.090;                                             // m: the elbow limit and the base
    const arm::Joint &waist = arm.joint(arm.waist);
    const auto ins = pair_axis(scene, scene.spec.inserted, true), rec = pair_axis(scene, scene.spec.receiving, false);
    if (!ins || !rec)
        return {};
    const std::vector<Vector2d> bases = candidate_bases(*ins, *rec, arm.has_roll(), r_max);
    // Where the hand works: the point pairs (the inserted tip is grasped near them, the receiving
    // object braced near its opening). Long objects need not fit the reach whole.
    const std::vector<Vector2d> keys{ins->at, rec->at};
    std::vector<std::pair<double, Vector2d>> ranked;
    for (const Vector2d &b : bases) {
        double m = 1e18;
        for (const auto &k : keys) {
            const Vector2d d = k - b;
            const double r = d.norm();
            // The waist must turn to the point: its bearing (0 along +y, the IK's atan2(-x, y)) inside
            // the waist's limits; the margin is the arc to the nearer limit at that radius.
            const double bearing = std::atan2(-d.x(), d.y());
            m = std::min({m, r_max - r, r - r_min, std::min(waist.max - bearing, bearing - waist.min) * r});
        }
        for (const auto &o : scene.objects) {
            for (const auto &p : o.polygon)
                m = std::min(m, (p - b).norm() - footprint);
        }
        if (m > 0)
            ranked.push_back({m, b});
    }
    std::stable_sort(ranked.begin(), ranked.end(), [](const auto &x, const auto &y) { return x.first > y.first; });
    std::vector<arm::ArmPlacement> out;
    std::vector<Vector2d> kept;
    for (const auto &[m, b] : ranked) {
        bool near = false;
        for (const auto &k : kept)
            near = near || (k - b).norm() < (arm.has_roll() ? 0.05 : 0.02); // distinct by 50 (grid) or 20 mm
        if (near)
            continue;
        kept.push_back(b);
        out.push_back({b.x() * 1000, b.y() * 1000, 0.0});
    }
    return out;
}

Result plan_auto_placed(Problem &pb, int tries) {
    const auto bases = auto_placements(*pb.scene, *pb.arm, pb.options.motion);
    if (bases.empty()) {
        Result r;
        r.failure = pb.arm->has_roll() ? "no arm base with both point pairs in reach; give the installed base "
                                         "(the cell file or --arm-base)"
                                       : "no arm base in reach of the assembly with the insertion along a line "
                                         "through the waist (the hand cannot turn); give the installed base (the "
                                         "cell file or --arm-base)";
        return r;
    }
    Result first;
    for (int i = 0; i < std::min<int>(tries, static_cast<int>(bases.size())); ++i) {
        pb.placement = bases[static_cast<std::size_t>(i)];
        Result r = plan(pb);
        if (r.ok)
            return r;
        if (i == 0)
            first = std::move(r);
    }
    pb.placement = bases.front();
    return first;
}

} // namespace brace::planner
