// The recursive assembly planner of the original work, its simulation in the plane, and the arm plan.
//
// plan(): move one object into the final configuration (the inserted one first); the push needs the
// other object braced, i.e. a 3-contact grasp (fingers on the moving object, third contact on the other
// one, in the assembled configuration) whose third contact touches the obstacle. Grasps are ranked by
// the SVM; for each, the slide (to a pre-insertion pose, then along the insertion axis) must stay clear
// of the obstacle and every waypoint must be reachable by the arm. If the other object does not touch
// the obstacle, a recursive call first brings it against the obstacle (the obstacle never moves). If
// the final pose of the moving object hits the obstacle, backtrack and move the other object; if both
// fail, move both away from the obstacle first and try again. Depth-limited and deterministic; a
// failure lists every reason.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "brace/arm.hpp"
#include "brace/assembly.hpp"
#include "brace/grasp.hpp"

namespace brace::planner {

using assembly::Pose2;

struct Options {
    int max_depth = 2;
    double contact_tol = 0.0015;      // m: a contact touches the obstacle within this
    double collision_tol = 0.0005;    // m: deeper overlap with the obstacle is a collision
    double brace_cos = 0.5;           // the braced surface faces the push within acos(0.5)
    double away_distance = 0.03;      // m: how far "move away from the obstacle" goes
    double pre_insert_margin = 0.005; // m: pre-insertion pose is this far before first contact
    double max_travel = 0.45;         // m: longest slide considered
    int placements = 6;               // braced placements of the other object tried
    int path_samples = 12;            // reach checks per slide leg (and the sweep check's first samples)
    // The swept-path check's resolution (m of travel of the fastest point): a leg is refused only when
    // it cannot prove every pose within collision_tol, so final poses may be at most collision_tol -
    // sweep_resolution / 2 deep (then the legs that end there can be proved).
    double sweep_resolution = 0.0001;
    double final_tol_m = 0.0005, final_tol_rad = 0.005;
    // An arm without wrist rotate (arm.gripper.finger_axis): a finger line may be this far (rad) off
    // the hand's closing axis, and a slide's waist turn this far off the object's turn (the fingers'
    // give). An arm with wrist rotate turns its hand to any finger line instead.
    double yaw_tol = 0.035;
    grasp::SearchOptions search;
    grasp::FingerLimits fingers;
    arm::MotionParams motion;
};

// A grasped slide of one object: fingers at contour indices (i, j) of the object's contour at its
// initial pose, moved through `path` (poses of the object relative to its initial contour).
struct Move {
    int object = 0;
    std::string purpose;                             // "insert", "brace", "away"
    Pose2 from, to;                                  // object poses (relative to its initial contour)
    std::vector<Pose2> path;                         // waypoints after `from`, ending at `to`
    Eigen::Vector2d finger1, finger2;                // at `from`, table frame, m
    double width = 0;                                // finger separation, m
    double score = 0;                                // SVM score of the grasp (0 for two-finger moves)
    int third_object = 0;                            // the object of the third contact (0: none)
    Eigen::Vector2d third = Eigen::Vector2d::Zero(); // third contact at the end, table frame
};

struct Stats {
    grasp::SearchStats search; // summed over every grasp search
    int searches = 0;
    std::vector<grasp::Grasp> best_per_search; // the top grasp of every search, in order
    std::vector<double> search_keys;           // a fingerprint of each search's inputs (for comparisons)
    double seconds = 0;
};

struct Result {
    bool ok = false;
    std::vector<Move> moves;
    std::string failure;            // why not, when !ok
    std::vector<std::string> trace; // every decision, in order
    Stats stats;
};

struct Problem {
    const assembly::Scene *scene = nullptr; // objects and spec
    const arm::ArmModel *arm = nullptr;
    arm::ArmPlacement placement;
    grasp::Scorer scorer;
    Options options;
};

Result plan(const Problem &pb);

// The third contacts the planner allows on `b` for a push along unit `dir`: touching the obstacle
// polygon (within contact_tol) with the outward normal facing the push (n . dir >= brace_cos).
std::vector<char> braced_contacts(const grasp::Contour &b, const std::vector<Eigen::Vector2d> &obstacle,
                                  const Eigen::Vector2d &dir, const Options &o);

// A pose of an object braced against the obstacle, and the push that presses it there (unit, table
// frame); `turn` (rad) is how far it turned from where it was.
struct BracedPlacement {
    Pose2 X;
    Eigen::Vector2d dir = Eigen::Vector2d::UnitX();
    double turn = 0;
};

// Where `object` (now at pose X, relative to its initial contour) may be braced before a push along
// unit `dir`: touching the obstacle ahead of it, straight along dir or lined up with points of the
// obstacle's faces that oppose dir; with a hand that `turns`, also turned about its centroid so that
// the push meets each face of the obstacle head-on (a face the random layout did not point it at
// may be the one inside the arm's reach). Ranked by `misses` (what the placement leaves unworkable,
// counted; fewest first), then by the travel of the object's farthest point; at most
// options.placements, 4 mm or 0.01 rad apart.
std::vector<BracedPlacement> braced_placements(const assembly::Object &object, const Pose2 &X,
                                               const assembly::Object &obstacle, const Eigen::Vector2d &dir, bool turns,
                                               const Options &o, const std::function<int(const Pose2 &)> &misses);

// One leg of a slide: the held object's pose at u in [0, 1] (u = 0: a, u = 1: b) with its held point
// q (object frame: the initial contour's) on the straight line between its ends (a hand that `turns`)
// or moving linearly in radius and bearing about the waist axis `base` (one that cannot), the object
// turning linearly by b's turn from a.
struct Leg {
    Pose2 a, b;
    Eigen::Vector2d q = Eigen::Vector2d::Zero(), base = Eigen::Vector2d::Zero();
    bool turns = true;
    Pose2 at(double u) const;
    // An upper bound of how far any point of `poly` (object frame) moves per unit of u.
    double speed(const std::vector<Eigen::Vector2d> &poly) const;
};

// The swept-path check of a leg: whether `poly` (object frame) moved along it stays at most `tol`
// deep in `obstacle` (assembly::penetration) at every pose, not only at samples. From `samples` even
// samples it bisects each interval until the bound (depth <= (d0 + d1 + V du) / 2, d = -signed_gap at
// its ends, V du the fastest point's travel) proves it, or an interval of at most `resolution` travel
// cannot: then the leg is refused with the deepest pose seen. A leg whose true deepest pose is at
// most tol - resolution / 2 is always proved clear.
struct SweepCheck {
    bool clear = true;
    double depth = 0;    // the deepest evaluated pose's depth (m; 0 when none is inside)
    double u = 0;        // where it is
    int evaluations = 0; // signed gaps computed
};
SweepCheck sweep_check(const Leg &leg, const std::vector<Eigen::Vector2d> &poly,
                       const std::vector<Eigen::Vector2d> &obstacle, double tol, double resolution, int samples);

// A held object's poses while the hand, which cannot turn, slides it from pose a to pose b: the
// fingertip centre (object point q, in the object's initial-contour frame) moves linearly in radius and
// bearing about the waist axis `base` (table frame), the object turning by b's turn from a in step. `n`
// poses after a, the last one b. A translation (no turn) is possible only along a radial line; the
// planner checks that the waist's turn matches the object's before it slides.
std::vector<Pose2> waist_slide(const Eigen::Vector2d &base, const Pose2 &a, const Pose2 &b, const Eigen::Vector2d &q,
                               int n);

// A held object's poses while a hand that turns (wrist rotate) slides it from pose a to pose b: the
// fingertip centre (object point q) moves on the straight line, the object turning by b's turn from a
// in step while the roll keeps the fingers on it. `n` poses after a, the last one b.
std::vector<Pose2> pose_slide(const Pose2 &a, const Pose2 &b, const Eigen::Vector2d &q, int n);

// The hand during a move: fingertip centre (table frame, m) and the finger line's yaw (table frame,
// rad), which turns as the held object turns.
struct HandPose {
    Eigen::Vector2d p;
    double yaw = 0;
};

// The hand's poses during a move: from the grasp along its legs (waist slides, or pose slides when the
// hand `turns`) to the release, consecutive points at most about `step` apart.
std::vector<HandPose> hand_poses(const Eigen::Vector2d &base, const Move &m, double step, bool turns);
// The fingertip centres of hand_poses for a hand that cannot turn.
std::vector<Eigen::Vector2d> hand_path(const Eigen::Vector2d &base, const Move &m, double step);

// One arm waypoint of a move: its step ("approach pen", ...), the hand pose and height above the table
// (table frame, m), the gripper angle, the speed scale and minimum duration of its segment.
struct Waypoint {
    std::string step;
    HandPose hand;
    double z = 0, grip = 0, speed = 1, min_duration = 0;
    bool flows = false; // in a waypoint motion: with the neighbours of its step that flow too
};

// A move's waypoints: approach above the grasp, down, close, the slide, open, retreat. `open` and
// `closed` are the gripper angles. With motion.flow the way down and up has a waypoint every
// slide_step, and it and the slide flow (each a waypoint motion).
std::vector<Waypoint> move_waypoints(const Problem &pb, const Move &m, double open, double closed);

// The joint angles of a move's waypoints (IK of each, the roll continuous through the move), or why
// not: the waypoint's step and the joint that cannot follow.
Expected<std::vector<arm::JointVector>> move_joints(const Problem &pb, const std::vector<Waypoint> &way);

// Candidate arm bases for a simulated work cell, best first. The hand cannot turn, so the insertion
// must run along a radial line: the bases lie on the receiving object's axis (through its point
// pairs), where the inserted object's axis crosses it (the inserted object is then grasped across
// its axis, turned about the waist onto the receiving axis and pushed radially) or, when the two are
// lined up, along it. Kept when both objects' point-pair midpoints are inside the annulus the
// top-down hand reaches at grasp height, within the waist's turn, and every outline is at least
// `footprint` (m) from the base; ranked by the smallest such margin, 20 mm apart. An arm with wrist
// rotate needs no radial insertion: its candidates are a 20 mm grid about the point pairs, kept and
// ranked alike, 50 mm apart. theta = 0. A layout helper (--place-arm): the installation fixes the base.
std::vector<arm::ArmPlacement> auto_placements(const assembly::Scene &scene, const arm::ArmModel &arm,
                                               const arm::MotionParams &mp, double footprint = 0.05);

// plan() at each of auto_placements() in turn until one succeeds (at most `tries`); pb.placement is left
// at the base used (the best candidate when none succeeds, whose failure is returned). With no
// candidate at all the failure says why.
Result plan_auto_placed(Problem &pb, int tries = 6);

// The plan played in the plane: poses of every object (relative to its initial contour) after each
// move; the assembled pair's error; the deepest any held object goes into the obstacle along its
// slides (sampled every kSimulationStep of its fastest point's travel); the farthest a grasp contact
// is from its outline. Within tolerance: the pair within final_tol_m and final_tol_rad, no deeper than
// collision_tol in the obstacle, every contact within final_tol_m of its outline.
inline constexpr double kSimulationStep = 0.0001; // m
struct Simulation {
    std::vector<std::vector<std::pair<int, Pose2>>> after_move;
    double final_error_m = 0, final_error_rad = 0; // relative pose error of the assembled pair
    double pair_error_m = 0;                       // largest distance of the spec's point pairs
    double obstacle_depth_m = 0;                   // deepest penetration of the obstacle along the moves
    double contact_error_m = 0;                    // farthest grasp contact from its outline
    bool within_tolerance = false;
};
Simulation simulate(const Problem &pb, const Result &r);

// The indices of a move's waypoints worth sending (q: their joints): along a flowing run, a waypoint
// is left out when the straight joint-space line between its kept neighbours follows the planned
// path within motion.chord_tol (fingertip) and motion.chord_yaw_tol (finger line).
std::vector<std::size_t> kept_waypoints(const Problem &pb, const std::vector<Waypoint> &way,
                                        const std::vector<arm::JointVector> &q);
// Makes a move's flowing waypoints (way[k] is plan.segments[first + k]) waypoint motions: each run of
// one step, split into motions of at most mp.max_waypoints, every segment on its straight joint line.
void join_motions(arm::Plan &plan, std::size_t first, const std::vector<Waypoint> &way, const arm::MotionParams &mp);
// Arm motions of the moves: approach, grasp, slide, release, retreat -> joint segments with limits.
Expected<arm::Plan> arm_plan(const Problem &pb, const Result &r, const std::string &name);

// The plan.json document (version 1; see README "Planning").
std::string plan_json(const Problem &pb, const Result &r, const Simulation &sim, const arm::Plan &ap);

// Pictures: one panel per step (object poses, grasp contacts, obstacle), tiled into one PNG; with the
// scene image (if any) and the final configuration. Writes atomically; throws on failure.
void write_sequence_png(const Problem &pb, const Result &r, const Simulation &sim, const std::string &path);

} // namespace brace::planner
