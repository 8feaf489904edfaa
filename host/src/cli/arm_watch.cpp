// The fingertip from BRACE_ARM_STATE (see arm_watch.hpp).
#include "arm_watch.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "brace/command_t.hpp"

namespace brace::cli {

namespace {
constexpr double kHistoryS = 3.0;

std::string rad_s(const std::string &joint, double v) {
    char b[96];
    std::snprintf(b, sizeof b, "%s moving at %.2f rad/s", joint.c_str(), std::abs(v));
    return b;
}
} // namespace

ArmWatch::ArmWatch(const std::string &url, const arm::ArmModel &model, const arm::ArmPlacement &base)
    : lc_(url), model_(model), base_(base) {
    if (!lc_.good()) {
        throw std::runtime_error("cannot open LCM (" + (url.empty() ? std::string("default URL") : url) +
                                 "); check --lcm-url and the multicast route (brace-lcm-env)");
    }
    lc_.subscribe("BRACE_ARM_STATE", &ArmWatch::on_state, this);
}

double ArmWatch::now() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

void ArmWatch::poll(int timeout_ms) {
    if (lc_.handleTimeout(timeout_ms) <= 0)
        return;
    while (lc_.handleTimeout(0) > 0) {
    }
}

void ArmWatch::on_state(const lcm::ReceiveBuffer *, const std::string &, const brace::arm_state_t *m) {
    Sample s;
    s.t = now();
    s.link_up = m->link_up;
    s.torque_on = m->torque_on;
    for (const auto &j : model_.joints) {
        std::size_t k = 0;
        while (k < m->joint_names.size() && m->joint_names[k] != j.name)
            ++k;
        if (k == m->joint_names.size()) {
            s.mismatch = "braced reports no joint '" + j.name + "' of the arm file (" + model_.name +
                         "); start braced with --arm the same arm file";
            break;
        }
        s.q.push_back(m->position[k]);
        s.v.push_back(m->velocity[k]);
    }
    history_.push_back(std::move(s));
    while (history_.size() > 2 && history_.front().t < history_.back().t - kHistoryS)
        history_.pop_front();
}

std::string ArmWatch::moving_text() const {
    if (!heard() || !history_.back().mismatch.empty())
        return "";
    const Sample &s = history_.back();
    for (int j : {model_.waist, model_.shoulder, model_.elbow, model_.wrist}) {
        const auto k = static_cast<std::size_t>(j);
        if (std::abs(s.v[k]) > kStillRadS)
            return rad_s(model_.joints[k].name, s.v[k]);
    }
    return "";
}

bool ArmWatch::still_for(double seconds) const {
    if (!heard() || !history_.back().mismatch.empty() || !moving_text().empty())
        return false;
    const Sample &last = history_.back();
    if (history_.front().t > last.t - seconds)
        return false; // not watched that long yet
    for (auto it = history_.rbegin(); it != history_.rend() && it->t >= last.t - seconds; ++it) {
        if (!it->mismatch.empty() || !it->link_up)
            return false;
        for (int j : {model_.waist, model_.shoulder, model_.elbow, model_.wrist}) {
            const auto k = static_cast<std::size_t>(j);
            if (std::abs(it->q[k] - last.q[k]) > kStillRad || std::abs(it->v[k]) > kStillRadS)
                return false;
        }
    }
    return true;
}

Expected<Fingertip> ArmWatch::reading() const {
    using R = Expected<Fingertip>;
    if (!heard())
        return R::fail("no BRACE_ARM_STATE from braced yet; start braced with the arm connected (check --lcm-url)");
    const Sample &s = history_.back();
    if (now() - s.t > 1.0)
        return R::fail("braced has sent no BRACE_ARM_STATE for over a second; is it still running?");
    if (!s.mismatch.empty())
        return R::fail(s.mismatch);
    if (!s.link_up)
        return R::fail("braced reports the controller's link down; check the controller and its cable");
    if (s.torque_on) {
        return R::fail("the arm's torque is on (the servos hold it, a hand cannot place the fingertip); send "
                       "BRACE_COMMAND TORQUE_OFF (--torque-off does) while holding the arm");
    }
    if (const std::string m = moving_text(); !m.empty() || !still_for(kStillWindowS))
        return R::fail("the arm is moving (" + (m.empty() ? std::string("drifting") : m) +
                       "); hold the fingertip still on the mark");
    const Eigen::Vector3d p = arm::fk(model_, s.q);
    return R::ok(Fingertip{base_.arm_m_to_table_mm(p.head<2>()), p.z() * 1000.0});
}

std::string ArmWatch::command(int8_t op) {
    brace::command_t c{};
    c.utime = static_cast<int64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
            .count());
    c.op = op;
    c.arg = 0;
    return lc_.publish("BRACE_COMMAND", &c) == 0 ? "" : "cannot publish BRACE_COMMAND on LCM";
}

} // namespace brace::cli
