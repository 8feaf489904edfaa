// The arm as braced reports it (BRACE_ARM_STATE on LCM): its joint angles through forward kinematics
// and the cell's base pose give the fingertip on the table; a reading is taken only while the link is
// up, the torque is off (the arm is moved by hand) and the arm holds still.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <deque>
#include <lcm/lcm-cpp.hpp>
#include <string>

#include "brace/arm.hpp"
#include "brace/arm_state_t.hpp"
#include "brace/expected.hpp"

namespace brace::cli {

inline constexpr double kStillRadS = 0.05;   // a joint turning faster than this is moving
inline constexpr double kStillRad = 0.01;    // ... or drifting by more than this over the still window
inline constexpr double kStillWindowS = 0.3; // how long the arm must have held still for a reading

struct Fingertip {
    Eigen::Vector2d table_mm; // the fingertip centre on the table frame (through the cell's base)
    double z_mm = 0;          // above the table
};

class ArmWatch {
public:
    // Throws when LCM cannot start on `url` ("" = LCM's default).
    ArmWatch(const std::string &url, const arm::ArmModel &model, const arm::ArmPlacement &base);
    void poll(int timeout_ms); // handles what arrived, waiting up to timeout_ms for it
    bool heard() const { return !history_.empty(); }
    // The fingertip now, or why no reading can be taken now (no state, link down, other joints,
    // torque on, moving); the reason ends with what to do.
    Expected<Fingertip> reading() const;
    // Held still (below kStillRadS and within kStillRad) for the last `seconds`.
    bool still_for(double seconds) const;
    bool torque_on() const { return heard() && history_.back().torque_on; }
    // "elbow moving at 0.42 rad/s", or "" when every joint is below kStillRadS.
    std::string moving_text() const;
    // A BRACE_COMMAND (brace::command_t op) for braced; "" on success, else the reason.
    std::string command(int8_t op);

private:
    struct Sample {
        double t = 0;          // s, steady clock
        arm::JointVector q, v; // the model's joints
        bool link_up = false, torque_on = false;
        std::string mismatch; // why the state's joints are not the model's, "" when they are
    };
    void on_state(const lcm::ReceiveBuffer *, const std::string &, const brace::arm_state_t *m);
    double now() const;

    lcm::LCM lc_;
    const arm::ArmModel &model_;
    arm::ArmPlacement base_;
    std::deque<Sample> history_; // the last few seconds
    std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

} // namespace brace::cli
