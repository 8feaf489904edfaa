// The arm: its model from data/arm/*.yaml (the one source of truth: links, joints with AX-12 id,
// centre, direction, limits, vmax/amax/jmax, gripper), inverse kinematics for top-down finger
// positions on the table plane, joint limits, and the joint-space plan the planner's motions become.
//
// Kinematic convention (all joints 0 rad = arm straight up, the Pincher's servo centres):
//   waist   rotates about z; 0 points the arm along the arm frame's +y, positive is counter-clockwise
//           seen from above (towards -x).
//   shoulder, elbow, wrist pitch forward (away from the waist axis) for positive angles; the hand points
//           straight down when shoulder + elbow + wrist = pi. IK uses the elbow-up solution.
//   wrist_rotate (optional: the Reactor has it, the Pincher not) turns the hand about its own axis:
//           pointing down, the finger line's yaw is the waist's plus finger_axis plus the roll, positive
//           counter-clockwise seen from above.
//   gripper joint: finger separation = (q - closed_at) * opening_per_rad.
// Arm frame (metres): origin on the table under the waist axis, z up. The table frame of a scene
// (mm) maps to it through the arm's base pose on the table (ArmPlacement).
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "brace/expected.hpp"

namespace brace::arm {

inline constexpr int kArmModelVersion = 1;
inline constexpr int kPlanVersion = 1;

// A second servo on the same joint, mounted mirrored (the PhantomX Reactor's shoulder and elbow): its
// own ID, raw position at 0 rad and direction (typically the opposite of the first's).
struct PairedServo {
    int id = 0;
    int center = 512;
    int direction = -1;
};

struct Joint {
    std::string name;
    int id = 0;
    int center = 512;
    int direction = 1;
    double min = 0, max = 0; // rad
    double vmax = 0, amax = 0, jmax = 0;
    std::optional<PairedServo> pair;
};

struct Gripper {
    std::string joint = "gripper";
    double closed_at = 0;          // rad
    double opening_per_rad = 0.03; // m/rad
    double max_opening = 0.03;     // m
    double finger_width = 0.01;    // m
    // Pointing down at roll 0 (or on an arm without wrist rotate), the fingers close along the radial
    // direction from the waist axis turned by this (rad; across the arm, pi/2). Without a roll joint
    // a held object turns with the waist.
    double finger_axis = 1.5707963267948966;
};

// The gripper's joint and how its angle maps to finger separation (the part braced needs).
struct GripperMapping {
    int joint = -1;             // index into the file's joints
    double closed_at = 0;       // rad: fingers touching
    double opening_per_rad = 0; // m/rad
    double opening(double q) const { return (q - closed_at) * opening_per_rad; }
};

// The controller's side of the file (`control:` section), with its defaults.
struct ControlConfig {
    int control_hz = 200, telemetry_hz = 100, watchdog_ms = 200;
    bool estop_torque_off = false; // estop: hold (false) | torque_off
    int return_delay = 0;          // AX-12 Return Delay Time register
    int status_return_level = 1;
    // rad: the most the two servos of a paired joint may disagree before the controller faults (two
    // servos of one joint fighting each other overheat)
    double pair_tolerance = 0.10;
};

// What every reader of data/arm/*.yaml shares: the joints (1..8, distinct names and ids, paired servos'
// included, every field checked and named in errors), the gripper mapping and the control section.
// braced uploads it; the planner's ArmModel adds the links and the 4-DOF structure on top (one parser for the one file).
struct ArmFile {
    std::string name;
    std::vector<Joint> joints;
    std::optional<GripperMapping> gripper;
    ControlConfig control;
};

// Errors name the field: "joints[2].vmax is missing or not a number" (prefixed by `what: `).
Expected<ArmFile> parse_arm_file(const std::string &yaml_text, const std::string &what);
Expected<ArmFile> load_arm_file(const std::string &path);

struct ArmModel {
    std::string name;
    double base_height = 0, upper_arm = 0, forearm = 0, hand = 0; // m
    std::vector<Joint> joints; // waist, shoulder, elbow, wrist, gripper (in file order)
    Gripper gripper;
    int waist = 0, shoulder = 1, elbow = 2, wrist = 3, grip = 4; // indices into joints
    int roll = -1; // the joint named wrist_rotate, -1 when the hand cannot turn
    bool has_roll() const { return roll >= 0; }
    const Joint &joint(int i) const { return joints[static_cast<std::size_t>(i)]; }
};

// Reads and validates the YAML through parse_arm_file, then the planner's part: version 1, the five
// joints by name (and wrist_rotate when the arm has one), positive link lengths, the gripper's
// max_opening and finger_width.
Expected<ArmModel> load_arm_model(const std::string &path);
Expected<ArmModel> parse_arm_model(const std::string &yaml_text, const std::string &what);

// Joint angles (rad) in the order of model.joints.
using JointVector = std::vector<double>;

// Refusal message of the first joint outside its limits ("<joint> <q> rad is <amount> rad beyond its
// max <max>"), or "" when every joint is within its limits.
std::string limit_violation(const ArmModel &m, const JointVector &q);

// Fingertip centre (arm frame, m) for the hand pointing down at height z above the table: the four arm
// joints (gripper left at `grip`). Fails when out of reach (naming the distance and the reach) or when
// a joint would leave its limits (naming the joint and the amount).
Expected<JointVector> ik_top_down(const ArmModel &m, const Eigen::Vector3d &p, double grip);
// Forward kinematics of the fingertip centre, and the hand's pitch from vertical-up (pi = down).
Eigen::Vector3d fk(const ArmModel &m, const JointVector &q, double *pitch = nullptr);

// The finger line's yaw of the hand pointing down (arm frame, rad from +x, counter-clockwise): the
// radial direction (waist + pi/2) turned by finger_axis and the roll. A line: yaw and yaw + pi agree.
double finger_yaw(const ArmModel &m, const JointVector &q);

// As ik_top_down, with the finger line at `yaw` (arm frame): the roll takes the branch (the line
// repeats every pi) nearest `roll_near` within its limits. Fails naming the roll's limits when no
// branch fits; an arm without wrist rotate ignores yaw (its finger line follows the waist).
Expected<JointVector> ik_top_down(const ArmModel &m, const Eigen::Vector3d &p, double yaw, double grip,
                                  double roll_near);

// A hand pose pointing down: fingertip centre (arm frame, m), finger line yaw (arm frame, rad),
// gripper joint angle (rad).
struct HandTarget {
    Eigen::Vector3d p;
    double yaw = 0, grip = 0;
};

// IK of a path the hand holds on to: the roll continuous from waypoint to waypoint (never jumping by
// pi, which would twist what the fingers hold), its first branch the one that keeps the whole path
// within the roll's limits. Fails naming the waypoint and the joint that cannot follow.
Expected<std::vector<JointVector>> ik_path(const ArmModel &m, const std::vector<HandTarget> &path);
// Gripper joint angle for a finger separation (m); fails beyond max_opening or the joint limits.
Expected<double> gripper_angle(const ArmModel &m, double separation);

// Where the arm stands on the scene's table: its base (the waist axis) at (x, y) mm of the table
// frame, its +y axis at `theta` rad from the table's +y... i.e. table = R(theta) arm * 1000 + (x, y).
struct ArmPlacement {
    double x_mm = 0, y_mm = 0, theta = 0;
    Eigen::Vector2d table_mm_to_arm_m(const Eigen::Vector2d &t) const;
    Eigen::Vector2d arm_m_to_table_mm(const Eigen::Vector2d &a) const;
    // The waist axis on the table, table frame in metres (the planner's unit).
    Eigen::Vector2d waist_table_m() const { return Eigen::Vector2d(x_mm, y_mm) / 1000.0; }
};

// The work cell (data/calib/cell.yaml, version 1): the installation's layout in the scene table frame.
// The arm is bolted to the table, so its base is the cell's, never chosen per scene.
struct Cell {
    std::string name;
    double width_mm = 520, height_mm = 340; // the sheet
    ArmPlacement base;                      // arm_base: {x_mm, y_mm, theta}
};

// Errors name the field ("cell.yaml: arm_base.x_mm is missing or not a number").
Expected<Cell> parse_cell(const std::string &yaml_text, const std::string &what);
Expected<Cell> load_cell(const std::string &path);

// The parameters of the motions a grasp becomes.
struct MotionParams {
    double grasp_height = 0.008;    // m, fingertip centre above the table while holding and sliding
    double approach_height = 0.060; // m, above the table for approach and retreat
    double open_margin = 0.004;     // m, opened wider than the object by this (total)
    double squeeze = 0.002;         // m, closed tighter than the object by this (grip force)
    double slide_step = 0.010;      // m, at most this between slide waypoints
    double slide_speed_scale = 0.5; // fraction of each joint's vmax while sliding
    double min_duration = 0.2;      // s, the shortest lone segment
    // Approach, slide and retreat as waypoint motions that flow through their waypoints; false: every
    // waypoint a rest-to-rest segment (stop-and-go).
    bool flow = true;
    // A motion's blend tolerance as a fraction of its shortest move (largest joint displacement); the
    // firmware allows at most 0.5.
    double blend_fraction = 0.45;
    // A flowing run's waypoints are thinned while the joint-space line between the ones sent keeps
    // the fingertip within chord_tol of the planned path and the finger line within chord_yaw_tol.
    double chord_tol = 0.0003;        // m
    double flow_sample_step = 0.0025; // m, between the candidates a flowing run is thinned from
    double chord_yaw_tol = 0.005;     // rad
    int max_waypoints = 16;           // per motion: the controller's segment queue (hello_t.queue_capacity)
};

// One joint-space waypoint, as brace::segment_t carries it.
struct Segment {
    JointVector position;
    JointVector max_velocity, max_acceleration, max_jerk;
    double min_duration = 0;
    int waypoint = 0;                   // index in its waypoint motion (0 for a lone segment)
    double blend_tolerance = 0;         // rad; > 0: flows on into the next segment without stopping
    JointVector start_position;         // waypoint 0 of a motion that flows: where it starts
    Eigen::Vector3d fingertip{0, 0, 0}; // the planned fingertip centre at the target (table frame, m)
    std::vector<Eigen::Vector3d> path;  // the planned path's points before it (waypoints not sent)
};

struct Step {
    std::string name; // "approach", "grasp", "slide", "release", "retreat"
    int first_segment = 0;
};

struct Plan {
    std::string name;
    std::vector<std::string> joint_names;
    std::vector<Segment> segments;
    std::vector<Step> steps;
};

// Appends a segment to `plan` at joint target q with the model's limits (velocity scaled by
// `speed_scale`) and the given minimum duration.
void add_segment(Plan &plan, const ArmModel &m, const JointVector &q, double speed_scale, double min_duration);

} // namespace brace::arm
