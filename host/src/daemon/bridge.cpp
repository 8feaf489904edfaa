// The bridge: LCM in (BRACE_PLAN, BRACE_COMMAND), LCM out (BRACE_ARM_STATE, BRACE_PLAN_STATUS,
// BRACE_FAULT, BRACE_LINK_STATS), one plan at a time on the controller. Single-threaded: one
// poll() over the LCM and serial descriptors drives everything.
#include <poll.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <map>

#include "brace/command_t.hpp"
#include "brace/daemon.hpp"
#include "brace/fault_t.hpp"
#include "brace/link_stats_t.hpp"
#include "connection.hpp"

namespace brace::daemon {
namespace {

using brace::plan_status_t;

int64_t wall_us() {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

// What a request we sent was for, to route its link_ack_t.
enum class Purpose { segment, plan_torque, plan_start, operator_command, stop_after_plan };

class Bridge {
public:
    Bridge(const Options &opt, lcm::LCM &lcm)
        : opt_(opt), lcm_(lcm),
          conn_(opt.port, opt.arm ? std::optional<brace_joint_config_t>(to_joint_config(*opt.arm)) : std::nullopt,
                opt.arm_path, opt.link_fragment) {
        lcm_.subscribe("BRACE_PLAN", &Bridge::on_plan, this);
        lcm_.subscribe("BRACE_COMMAND", &Bridge::on_command, this);
    }

    // The ledger of accepted plan ids (a file when opt.ledger_path is set): false with *error.
    bool open_ledger(std::string *error) {
        if (opt_.ledger_path.empty()) {
            std::fprintf(stderr, "braced: plan ids are remembered in memory only (give --ledger FILE to keep them "
                                 "across restarts)\n");
            return true;
        }
        if (!ledger_.open(opt_.ledger_path, error))
            return false;
        std::fprintf(stderr, "braced: plan ledger %s (%zu plan ids)\n", opt_.ledger_path.c_str(), ledger_.size());
        return true;
    }

    // The first connection: true when ready, else *error says why.
    bool connect_first(double timeout_s, volatile const int *stop, std::string *error) {
        const uint64_t end = link::monotonic_us() + static_cast<uint64_t>(timeout_s * 1e6);
        while (!conn_.ready()) {
            if (*stop) {
                *error = "interrupted while connecting";
                return false;
            }
            Connection::Update up = conn_.step(5);
            if (up.fatal) {
                *error = *up.fatal;
                return false;
            }
            if (up.became_ready) {
                on_ready();
                break;
            }
            if (link::monotonic_us() > end) {
                char secs[32];
                std::snprintf(secs, sizeof(secs), "%g", timeout_s);
                *error = conn_.heard_anything()
                             ? "the controller on " + opt_.port + " did not complete the handshake within " + secs +
                                   " s (" + conn_.not_ready_report() +
                                   "); check the serial cable, its connectors and the baud rate"
                             : "no controller on " + opt_.port + " within " + secs + " s (" + conn_.not_ready_report() +
                                   "); check --port (brace-emu prints LINK=<path>)";
                return false;
            }
            publish_timers();
            if (conn_.state() == Connection::State::down) {
                poll_lcm(20);
            }
        }
        return true;
    }

    // Runs until *stop; returns the exit code.
    int run(volatile const int *stop) {
        while (!*stop) {
            const int lcm_fd = lcm_.getFileno();
            pollfd fds[2] = {{lcm_fd, POLLIN, 0}, {conn_.fd(), POLLIN, 0}};
            const nfds_t n = conn_.fd() >= 0 ? 2 : 1;
            ::poll(fds, n, conn_.fd() >= 0 ? 5 : 20);
            if (fds[0].revents & POLLIN) {
                while (lcm_.handleTimeout(0) > 0) {
                }
            }
            if (!step_link()) {
                return 1;
            }
            drive_plan();
            publish_timers();
        }
        shutdown();
        report_totals();
        return 0;
    }

private:
    // ---- the link -------------------------------------------------------------------------------
    bool step_link() {
        Connection::Update up = conn_.step(0);
        for (const std::string &n : up.notices) {
            publish_fault("link", 0, -1, 0, 0, n);
        }
        if (up.lost) {
            std::fprintf(stderr, "braced: link lost: %s; reconnecting\n", up.lost->c_str());
            publish_fault("link", 0, -1, 0, 0, "link to the controller lost: " + *up.lost + "; reconnecting");
            pending_.clear();
            if (run_) {
                finish_failed("interrupted: " + *up.lost +
                                  "; the plan is not resumed, publish it again under a new plan_id",
                              false);
            }
        }
        if (up.fatal) {
            std::fprintf(stderr, "brace: error: %s\n", up.fatal->c_str());
            publish_fault("link", 0, -1, 0, 0, *up.fatal);
            return false;
        }
        if (up.became_ready) {
            on_ready();
        }
        for (const link::Event &ev : up.events) {
            on_link_event(ev);
        }
        return true;
    }

    void on_ready() {
        const brace_controller_status_t &st = *conn_.status();
        names_ =
            joint_names_for(opt_.arm, opt_.arm ? static_cast<int>(opt_.arm->joints.size()) : conn_.hello().num_joints);
        servo_ids_.clear();
        for (int j = 0; j < conn_.hello().num_joints && j < 8; j++) {
            servo_ids_.push_back(conn_.hello().servo_id[j]);
        }
        if (opt_.arm) {
            servo_ids_.clear();
            for (const arm::Joint &j : opt_.arm->joints) {
                servo_ids_.push_back(j.id);
            }
        }
        next_segment_id_ = std::max({st.last_done_segment, st.active_segment, next_segment_id_ - 1, 0}) + 1;
        std::fprintf(stderr, "braced: controller ready on %s (firmware %s, link protocol %d, %d joints)\n",
                     opt_.port.c_str(), link::firmware_version_text(conn_.hello().firmware_version).c_str(),
                     conn_.hello().protocol_version, static_cast<int>(names_.size()));
        if (st.state == BRACE_CONTROLLER_STATUS_T_STATE_RUNNING ||
            st.state == BRACE_CONTROLLER_STATUS_T_STATE_STOPPING ||
            st.state == BRACE_CONTROLLER_STATUS_T_STATE_PAUSED || st.active_segment >= 0) {
            publish_fault("daemon", 0, -1, 0, 0,
                          "the controller was executing motion from a previous host session; it was stopped at the "
                          "handshake and is not resumed");
        }
        if (st.faults != 0) {
            publish_fault("controller", st.faults, st.fault_joint, 0, st.fault_error_bits,
                          "controller is faulted from before this session: " +
                              describe_status_faults(st, names_, servo_ids_));
        }
    }

    void on_link_event(const link::Event &ev) {
        if (ev.kind != LINK_EVENT_MESSAGE) {
            return;
        }
        switch (ev.type) {
            case LINK_TYPE_LINK_ACK:
                on_ack(ev.msg.link_ack);
                break;
            case LINK_TYPE_STATUS:
                on_status(ev.msg.status);
                break;
            case LINK_TYPE_FAULT: {
                const brace_controller_fault_t &f = ev.msg.fault;
                publish_fault(
                    "controller", f.fault, f.joint, f.servo_id, f.error_bits,
                    describe_fault(f.fault, f.joint, f.servo_id, f.error_bits, f.detail, names_, f.pair_servo_id));
                break;
            }
            default:
                break;
        }
    }

    void on_ack(const brace_link_ack_t &a) {
        const auto seq = static_cast<uint8_t>(a.request_seq);
        auto it = pending_.find(seq);
        if (it == pending_.end()) {
            if (run_) {
                run_->on_other_ack(a); // a keepalive's answer: fresh queue_free
            }
            return;
        }
        const Purpose purpose = it->second.first;
        const int op = it->second.second;
        pending_.erase(it);
        switch (purpose) {
            case Purpose::segment:
                if (run_ && a.code == BRACE_LINK_ACK_T_BAD_MESSAGE && a.ref != op) {
                    run_->on_segment_damaged(op, a); // the answer does not name it: it arrived damaged
                } else if (run_) {
                    run_->on_segment_ack(a);
                }
                break;
            case Purpose::plan_torque:
                if (run_) {
                    run_->on_other_ack(a);
                    if (a.code == BRACE_LINK_ACK_T_OK) {
                        torque_ready_ = true;
                    } else {
                        run_->fail("controller refused TORQUE_ON: " + ack_code_name(a.code));
                    }
                }
                break;
            case Purpose::plan_start:
                if (run_) {
                    run_->on_other_ack(a);
                    if (a.code != BRACE_LINK_ACK_T_OK) {
                        run_->fail("controller refused START: " + ack_code_name(a.code));
                    }
                }
                break;
            case Purpose::operator_command:
                if (run_) {
                    run_->on_other_ack(a);
                }
                if (a.code != BRACE_LINK_ACK_T_OK) {
                    publish_fault("daemon", 0, -1, 0, 0,
                                  std::string("controller refused BRACE_COMMAND ") + command_op_name(op) + ": " +
                                      ack_code_name(a.code) + " in its current state");
                }
                break;
            case Purpose::stop_after_plan:
                break;
        }
    }

    void on_status(const brace_controller_status_t &st) {
        if (!run_) {
            return;
        }
        if (st.faults != 0) {
            finish_failed(describe_status_faults(st, names_, servo_ids_), true);
            return;
        }
        run_->on_status(st, link::monotonic_us());
    }

    std::optional<uint8_t> request(link_type type, const link_message &m, Purpose purpose, int op = 0) {
        if (!conn_.ready()) {
            return std::nullopt;
        }
        auto seq = conn_.client()->send(type, m);
        if (seq) {
            pending_[*seq] = {purpose, op};
        }
        return seq;
    }

    bool send_command(int op, Purpose purpose) {
        link_message m;
        std::memset(&m, 0, sizeof(m));
        m.command.utime = wall_us();
        m.command.op = static_cast<int8_t>(op);
        return request(LINK_TYPE_COMMAND, m, purpose, op).has_value();
    }

    // ---- the plan -------------------------------------------------------------------------------
    // A STOP that ends a plan is sent when a request may go (at most kMaxAwaiting wait for answers),
    // and always before any segment of the next plan.
    bool send_due_stop() {
        if (stop_due_ && conn_.ready() && conn_.client()->can_request(LINK_TYPE_COMMAND) &&
            send_command(BRACE_COMMAND_T_STOP, Purpose::stop_after_plan)) {
            stop_due_ = false;
        }
        return !stop_due_;
    }

    void drive_plan() {
        if (!send_due_stop() || !run_ || !conn_.ready()) {
            return;
        }
        if (run_->phase() == PlanRun::Phase::queueing) {
            if (!torque_ready_) {
                if (!torque_requested_ && conn_.status() && conn_.status()->torque_on) {
                    torque_ready_ = true;
                } else if (!torque_requested_) {
                    torque_requested_ = send_command(BRACE_COMMAND_T_TORQUE_ON, Purpose::plan_torque);
                }
            }
            while (torque_ready_ && conn_.client()->can_request(LINK_TYPE_SEGMENT)) {
                auto seg = run_->next_segment();
                if (!seg) {
                    break;
                }
                link_message m;
                std::memset(&m, 0, sizeof(m));
                m.segment = *seg;
                if (!request(LINK_TYPE_SEGMENT, m, Purpose::segment, seg->segment_id)) {
                    run_->fail("cannot send segment to the controller");
                    break;
                }
            }
            if (run_->wants_start() && conn_.client()->can_request(LINK_TYPE_COMMAND) &&
                send_command(BRACE_COMMAND_T_START, Purpose::plan_start)) {
                run_->mark_started();
            }
        }
        if (run_->phase() == PlanRun::Phase::done) {
            publish_status(plan_status_t::DONE, "");
            next_segment_id_ = run_->last_segment_id() + 1;
            stop_due_ = true; // back to IDLE, before anything of the next plan
            run_.reset();
            return;
        }
        if (run_->phase() == PlanRun::Phase::failed) {
            finish_failed(run_->reason(), true);
            return;
        }
        watch_progress();
    }

    // A plan reports every change from acceptance on (segments acknowledged, started, done); one that
    // changes nothing for kPlanStallUs fails naming the line's state, and the arm is stopped.
    void watch_progress() {
        const uint64_t now = link::monotonic_us();
        if (run_->take_changed(now)) {
            publish_status(run_->started() ? plan_status_t::EXECUTING : plan_status_t::ACCEPTED, "");
            return;
        }
        const bool paused = conn_.status() && conn_.status()->state == BRACE_CONTROLLER_STATUS_T_STATE_PAUSED;
        if (!run_->stalled(now, paused)) {
            return;
        }
        finish_failed("no progress for " + std::to_string(PlanRun::kPlanStallUs / 1000000) + " s (" +
                          std::to_string(run_->segments_acked()) + " of " + std::to_string(run_->num_segments()) +
                          " segments acknowledged, " + std::to_string(run_->segments_done()) + " done; " +
                          conn_.line_report() + "); the arm was stopped, publish the plan again under a new plan_id",
                      true);
    }

    // Report the running plan FAILED; halt the arm when the link is there and halt is true.
    void finish_failed(const std::string &reason, bool halt) {
        if (!run_) {
            return;
        }
        run_->fail(reason);
        publish_status(plan_status_t::FAILED, reason);
        std::fprintf(stderr, "braced: plan %lld failed: %s\n", static_cast<long long>(run_->plan_id()), reason.c_str());
        next_segment_id_ = run_->last_segment_id() + 1;
        run_.reset();
        if (halt && conn_.ready()) {
            stop_due_ = true;
            send_due_stop();
        }
    }

    void publish_status(int8_t state, const std::string &reason) {
        plan_status_t s = make_plan_status(run_->plan_id(), state, run_->segments_done(), run_->num_segments(),
                                           run_->progress(), reason, wall_us());
        s.segments_acked = run_->segments_acked();
        lcm_.publish("BRACE_PLAN_STATUS", &s);
    }

    void answer_plan(const brace::plan_t &p, int8_t state, const std::string &reason) {
        const plan_status_t s = make_plan_status(p.plan_id, state, 0, p.num_segments, 0.0f, reason, wall_us());
        lcm_.publish("BRACE_PLAN_STATUS", &s);
    }

    void reject_junk(const std::string &why, const std::string &channel, size_t size) {
        rejected_++;
        std::fprintf(stderr, "braced: rejected a message of %zu bytes on %s: %s\n", size, channel.c_str(), why.c_str());
    }

    PlanLimits limits() const {
        PlanLimits l;
        l.num_joints = static_cast<int>(names_.size());
        if (opt_.arm) {
            l.joint_names = names_;
            for (const arm::Joint &j : opt_.arm->joints) {
                l.min_position.push_back(j.min);
                l.max_position.push_back(j.max);
            }
        }
        return l;
    }

    // Why the controller cannot take a plan now, if it cannot.
    std::optional<std::string> controller_busy() const {
        if (!conn_.ready() || !conn_.status()) {
            return std::string("controller not connected (") + conn_.last_error() + "); the plan was not executed";
        }
        const brace_controller_status_t &st = *conn_.status();
        if (st.faults != 0) {
            return describe_status_faults(st, names_, servo_ids_);
        }
        if (st.state != BRACE_CONTROLLER_STATUS_T_STATE_IDLE && st.state != BRACE_CONTROLLER_STATUS_T_STATE_RUNNING) {
            return "controller is " + controller_state_name(st.state) +
                   "; wait for it to be idle (or send BRACE_COMMAND STOP)";
        }
        return std::nullopt;
    }

    void on_plan(const lcm::ReceiveBuffer *rbuf, const std::string &channel) {
        const auto *data = static_cast<const uint8_t *>(rbuf->data);
        if (auto why = precheck_plan_bytes(data, rbuf->data_size)) {
            reject_junk(*why, channel, rbuf->data_size);
            return;
        }
        brace::plan_t p;
        try {
            if (p.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
                reject_junk("does not decode as brace.plan_t", channel, rbuf->data_size);
                return;
            }
        } catch (const std::exception &e) {
            reject_junk(std::string("does not decode as brace.plan_t (") + e.what() + ")", channel, rbuf->data_size);
            return;
        }
        if (ledger_.seen(p.plan_id)) {
            answer_plan(p, plan_status_t::DUPLICATE, "plan id already accepted; it is not executed again");
            return;
        }
        if (run_) {
            answer_plan(p, plan_status_t::REJECTED,
                        "plan " + std::to_string(run_->plan_id()) +
                            " is executing; one plan at a time (wait for it "
                            "or send BRACE_COMMAND STOP)");
            return;
        }
        if (auto why = validate_plan(p, limits())) {
            rejected_++;
            answer_plan(p, plan_status_t::REJECTED, *why);
            return;
        }
        if (auto why = controller_busy()) {
            answer_plan(p, plan_status_t::REJECTED, *why);
            return;
        }
        const brace_controller_status_t &st = *conn_.status();
        std::string ledger_error;
        if (!ledger_.record(p.plan_id, &ledger_error)) {
            answer_plan(p, plan_status_t::REJECTED,
                        ledger_error + "; the plan is not executed (it could not be "
                                       "recorded as run once); check the ledger's disk");
            return;
        }
        run_ = std::make_unique<PlanRun>(p, next_segment_id_, st.queue_capacity - st.queue_depth, st.segments_done);
        (void)run_->take_changed(link::monotonic_us()); // the ACCEPTED below reports it
        torque_ready_ = false;
        torque_requested_ = false;
        answer_plan(p, plan_status_t::ACCEPTED, "");
        std::fprintf(stderr, "braced: plan %lld accepted (%d segments, controller ids %d..%d)\n",
                     static_cast<long long>(p.plan_id), p.num_segments, run_->first_segment_id(),
                     run_->last_segment_id());
    }

    void on_command(const lcm::ReceiveBuffer *rbuf, const std::string &channel) {
        brace::command_t c;
        if (rbuf->data_size > 256 || c.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
            reject_junk("does not decode as brace.command_t", channel, rbuf->data_size);
            return;
        }
        static const int allowed[] = {command_t::PAUSE,       command_t::RESUME,    command_t::STOP,
                                      command_t::ESTOP,       command_t::TORQUE_ON, command_t::TORQUE_OFF,
                                      command_t::CLEAR_FAULTS};
        if (std::find(std::begin(allowed), std::end(allowed), c.op) == std::end(allowed)) {
            reject_junk(std::string("command ") + command_op_name(c.op) +
                            " is not accepted on BRACE_COMMAND (plans start "
                            "themselves)",
                        channel, rbuf->data_size);
            return;
        }
        if ((c.op == command_t::STOP || c.op == command_t::ESTOP) && run_) {
            finish_failed(std::string("stopped by BRACE_COMMAND ") + command_op_name(c.op), false);
        }
        if (!send_command(c.op, Purpose::operator_command)) {
            publish_fault("daemon", 0, -1, 0, 0,
                          std::string("BRACE_COMMAND ") + command_op_name(c.op) +
                              " not sent: the controller is not connected; it is reconnected automatically");
        }
    }

    void publish_fault(const std::string &source, int32_t fault, int joint, int servo_id, int bits,
                       const std::string &message) {
        brace::fault_t f;
        f.utime = wall_us();
        f.source = source;
        f.fault = fault;
        f.joint = static_cast<int8_t>(joint);
        f.servo_id = static_cast<int16_t>(servo_id);
        f.error_bits = static_cast<int16_t>(bits);
        f.message = message;
        lcm_.publish("BRACE_FAULT", &f);
    }

    // ---- periodic output ------------------------------------------------------------------------
    void publish_timers() {
        const uint64_t now = link::monotonic_us();
        const auto state_period = static_cast<uint64_t>(1e6 / opt_.state_hz);
        if (now - last_state_us_ >= state_period) {
            last_state_us_ = now - std::min<uint64_t>(now - last_state_us_ - state_period, state_period);
            const auto &st = conn_.ready() ? conn_.status() : conn_.last_status();
            const auto names = names_.empty() ? joint_names_for(opt_.arm, st ? st->num_joints : 0) : names_;
            const brace::arm_state_t a = make_arm_state(
                st ? &*st : nullptr, names, opt_.arm ? opt_.arm->gripper : std::nullopt, conn_.ready(), wall_us());
            lcm_.publish("BRACE_ARM_STATE", &a);
        }
        if (now - last_stats_us_ >= 1000000) {
            last_stats_us_ = now;
            publish_stats();
        }
    }

    void publish_stats() {
        const LinkTotals t = conn_.totals();
        const link::RttWindow rtt = conn_.client() ? conn_.client()->take_rtt() : link::RttWindow{};
        brace::link_stats_t s;
        s.utime = wall_us();
        s.connected = conn_.ready();
        s.reconnects = conn_.reconnects();
        s.tx_frames = static_cast<int64_t>(t.tx_frames);
        s.rx_frames = static_cast<int64_t>(t.rx_frames);
        s.retransmits = static_cast<int64_t>(t.retransmits);
        s.rx_crc_errors = static_cast<int64_t>(t.rx_crc_errors);
        s.rx_cobs_errors = static_cast<int64_t>(t.rx_cobs_errors);
        s.rx_duplicates = static_cast<int64_t>(t.rx_duplicates);
        s.rx_unknown_type = static_cast<int64_t>(t.rx_unknown_type);
        s.rejected_messages = rejected_;
        s.rtt_ms_mean = rtt.mean_ms();
        s.rtt_ms_max = rtt.max_ms;
        lcm_.publish("BRACE_LINK_STATS", &s);
    }

    // One line at exit: what this daemon put on the line and what it rejected (the link bench reads it).
    void report_totals() const {
        const LinkTotals t = conn_.totals();
        std::fprintf(stderr,
                     "braced: link totals: tx %llu frames, rx %llu frames, retransmits %llu, STATUS requests %llu, "
                     "KEEPALIVE requests %llu, rx crc errors %llu, rx cobs errors %llu, reconnects %d\n",
                     static_cast<unsigned long long>(t.tx_frames), static_cast<unsigned long long>(t.rx_frames),
                     static_cast<unsigned long long>(t.retransmits), static_cast<unsigned long long>(t.status_requests),
                     static_cast<unsigned long long>(t.keepalives), static_cast<unsigned long long>(t.rx_crc_errors),
                     static_cast<unsigned long long>(t.rx_cobs_errors), conn_.reconnects());
    }

    void poll_lcm(int timeout_ms) {
        if (lcm_.handleTimeout(timeout_ms) > 0) {
            while (lcm_.handleTimeout(0) > 0) {
            }
        }
    }

    // Stop the arm before leaving: fail the plan, STOP, wait for its answer (at most 1 s).
    void shutdown() {
        if (run_) {
            finish_failed("braced is shutting down (signal); the arm was stopped", false);
        }
        if (!conn_.ready()) {
            return;
        }
        auto seq = std::optional<uint8_t>{};
        link_message m;
        std::memset(&m, 0, sizeof(m));
        m.command.utime = wall_us();
        m.command.op = BRACE_COMMAND_T_STOP;
        seq = request(LINK_TYPE_COMMAND, m, Purpose::stop_after_plan);
        const uint64_t end = link::monotonic_us() + 1000000;
        while (seq && link::monotonic_us() < end && conn_.ready()) {
            Connection::Update up = conn_.step(10);
            for (const link::Event &ev : up.events) {
                if (ev.kind == LINK_EVENT_MESSAGE && ev.type == LINK_TYPE_LINK_ACK &&
                    static_cast<uint8_t>(ev.msg.link_ack.request_seq) == *seq) {
                    std::fprintf(stderr, "braced: arm stopped; bye\n");
                    return;
                }
            }
        }
        std::fprintf(stderr, "braced: no answer to STOP before exit; the controller's watchdog stops the arm\n");
    }

    const Options &opt_;
    lcm::LCM &lcm_;
    Connection conn_;
    PlanLedger ledger_;
    std::unique_ptr<PlanRun> run_;
    bool torque_ready_ = false, torque_requested_ = false;
    bool stop_due_ = false; // a plan ended: STOP goes before anything else of the next
    std::map<uint8_t, std::pair<Purpose, int>> pending_;
    std::vector<std::string> names_;
    std::vector<int> servo_ids_;
    int32_t next_segment_id_ = 1;
    int64_t rejected_ = 0;
    uint64_t last_state_us_ = 0, last_stats_us_ = 0;
};

} // namespace

int run_daemon(const Options &opt, volatile const int *stop_flag) {
    lcm::LCM lcm(opt.lcm_url);
    if (!lcm.good()) {
        std::fprintf(stderr,
                     "brace: error: cannot open LCM %s (no multicast route or bad URL); run "
                     "`python -m brace_tools.lcm_env` (adds the loopback route) or check --lcm-url\n",
                     opt.lcm_url.empty() ? "(LCM_DEFAULT_URL or the default)" : opt.lcm_url.c_str());
        return 1;
    }
    Bridge bridge(opt, lcm);
    std::string error;
    if (!bridge.open_ledger(&error)) {
        std::fprintf(stderr, "brace: error: %s\n", error.c_str());
        return 1;
    }
    if (!bridge.connect_first(opt.connect_timeout_s, stop_flag, &error)) {
        std::fprintf(stderr, "brace: error: %s\n", error.c_str());
        return *stop_flag ? 0 : 1;
    }
    return bridge.run(stop_flag);
}

} // namespace brace::daemon
