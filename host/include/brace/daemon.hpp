// braced, the host daemon: bridges LCM (BRACE_PLAN, BRACE_COMMAND in; BRACE_ARM_STATE,
// BRACE_PLAN_STATUS, BRACE_FAULT, BRACE_LINK_STATS out) and the controller link. The pieces here
// are pure (arm file, plan checks, plan id ledger, one plan's execution, fault texts) so they are
// testable without processes; Bridge wires them to LCM and a ControllerClient.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

extern "C" {
#include "link_types.h"
}

#include "brace/arm.hpp"
#include "brace/arm_state_t.hpp"
#include "brace/plan_status_t.hpp"
#include "brace/plan_t.hpp"

namespace brace::daemon {

// ---- the arm file (data/arm/*.yaml, parsed by brace::arm): the controller's joint configuration

using arm::ArmFile;
brace_joint_config_t to_joint_config(const ArmFile &arm);

// ---- plan checks ------------------------------------------------------------------------------

constexpr int kMaxPlanSegments = 4096;
constexpr size_t kMaxPlanBytes = 1u << 20;
constexpr double kMaxMinDuration = 600.0; // s, as the controller accepts

// What a plan must fit: the joints of the configured arm.
struct PlanLimits {
    int num_joints = 0;
    std::vector<std::string> joint_names; // empty: names are not checked
    std::vector<double> min_position;     // empty: positions are left to the controller
    std::vector<double> max_position;
};

// Walks the LCM encoding of a plan_t without decoding it, so that absurd counts never drive an
// allocation: size bounds, fingerprint, and every count against the bytes that remain.
std::optional<std::string> precheck_plan_bytes(const uint8_t *data, size_t size);
// Content check of a decoded plan: nullopt when it can be executed, else the reason.
std::optional<std::string> validate_plan(const brace::plan_t &plan, const PlanLimits &limits);

// ---- plan ids: each is executed at most once --------------------------------------------------

// In memory, or kept in a file (one decimal id per line after a header line) so that a restarted
// daemon still refuses an id it accepted before: an id is appended and fsync'd before its plan is
// accepted. The file is rewritten atomically (the newest `capacity` ids) when it grows past twice
// that. A torn last line (power lost mid-append) is ignored; any other bad line refuses the file.
class PlanLedger {
public:
    explicit PlanLedger(size_t capacity = 65536) : capacity_(capacity) {}
    // Load (or create) the ledger file at path; false with *error naming the problem and the fix.
    bool open(const std::string &path, std::string *error);
    bool seen(int64_t plan_id) const { return ids_.count(plan_id) != 0; }
    // Remember an accepted plan id (the oldest is forgotten beyond capacity). With a file: false
    // (and *error) when the id could not be made durable; the plan must then not be accepted.
    bool record(int64_t plan_id, std::string *error = nullptr);
    size_t size() const { return ids_.size(); }
    const std::string &path() const { return path_; }

private:
    void remember(int64_t plan_id);
    bool rewrite(std::string *error);

    size_t capacity_;
    std::unordered_set<int64_t> ids_;
    std::deque<int64_t> order_;
    std::string path_; // empty: in memory only
    size_t lines_ = 0; // id lines in the file
};

// ---- one plan on the controller ---------------------------------------------------------------

// Two AX-12 position units (300 deg / 1024 each): where a finished move may settle.
constexpr double kGoalToleranceRad = 2.0 * 300.0 / 1024.0 * 3.14159265358979323846 / 180.0;
constexpr uint64_t kSettleTimeoutUs = 2000000;

class PlanRun {
public:
    enum class Phase { queueing, done, failed };

    // Segments get consecutive controller segment ids from first_segment_id; queue_free is the
    // controller's free slots as last seen (the hello's queue_capacity at first).
    PlanRun(const brace::plan_t &plan, int32_t first_segment_id, int queue_free, int32_t segments_done_before);

    int64_t plan_id() const { return plan_id_; }
    int num_segments() const { return static_cast<int>(segs_.size()); }
    int32_t first_segment_id() const { return first_id_; }
    int32_t last_segment_id() const { return first_id_ + num_segments() - 1; }
    Phase phase() const { return phase_; }
    const std::string &reason() const { return reason_; }

    // Flow control: segments that may be sent now (never more in flight than the last queue_free).
    int credit() const { return last_free_ - sent_since_; }
    // The next segment to send, if any is unsent and credit allows; it counts as in flight.
    std::optional<brace_segment_t> next_segment();
    // If no segment can be sent because it was refused for lack of room, false until credit returns.
    bool all_accepted() const { return accepted_ == num_segments(); }

    // The link_ack_t of one of our segments (ref = segment_id).
    void on_segment_ack(const brace_link_ack_t &ack);
    // The controller answered the frame that carried segment_id with BAD_MESSAGE without naming the
    // segment: the message arrived damaged (its CRC-32 failed, LINK.md), nothing was queued. It is sent
    // again, in order (at most kDamagedResends times; then the plan fails naming the segment).
    void on_segment_damaged(int32_t segment_id, const brace_link_ack_t &ack);
    static constexpr int kDamagedResends = 2;
    // Any other link_ack_t (keepalives, commands): a fresh queue_free.
    void on_other_ack(const brace_link_ack_t &ack);
    // Telemetry: queue room, progress, faults, arrival.
    void on_status(const brace_controller_status_t &st, uint64_t now_us);

    // START is due once segments are queued (all, or as many as fit).
    bool wants_start() const;
    void mark_started() {
        started_ = true;
        changed_ = true;
    }
    bool started() const { return started_; }

    void fail(const std::string &reason);

    int segments_done() const { return done_; }
    // Segments the controller has queued (acknowledged OK or DUPLICATE).
    int segments_acked() const { return accepted_; }
    float progress() const { return progress_; }
    // True once per change of what a plan_status_t would report; now_us dates the change.
    bool take_changed(uint64_t now_us);
    // No change for kPlanStallUs while not paused: the plan is stuck whatever the link says (a pause
    // restarts the count, since a paused plan changes nothing by design).
    bool stalled(uint64_t now_us, bool paused);
    static constexpr uint64_t kPlanStallUs = 10000000;

private:
    int index_of(int32_t segment_id) const;
    int expected_in_flight() const;

    int64_t plan_id_;
    int32_t first_id_;
    std::vector<brace_segment_t> segs_;
    std::deque<int> unacked_;        // indices sent, oldest first
    int next_ = 0;                   // next index to send
    int accepted_ = 0;               // indices [0, accepted_) are queued on the controller
    std::optional<int> rewind_from_; // QUEUE_FULL at this index: later ones are resent
    std::vector<int> damaged_;       // per segment: how often it arrived damaged
    int take_answered(int32_t segment_id);
    void resend_from(int k);
    int last_free_;
    int sent_since_ = 0;
    int32_t done_before_;
    bool started_ = false;
    Phase phase_ = Phase::queueing;
    std::string reason_;
    int done_ = 0;
    float progress_ = 0.0f;
    uint64_t last_done_at_us_ = 0;
    bool changed_ = true;
    uint64_t last_change_us_ = 0;
};

// ---- texts --------------------------------------------------------------------------------------

// The names of constants, from their definitions; a value a definition does not have prints its
// number. "QUEUE_FULL" for a link_ack_t code ("code 42" if unknown).
std::string ack_code_name(int code);
// "CLEAR_FAULTS" for a command_t op ("op 42").
std::string command_op_name(int op);
// "idle" for a controller_status_t state ("state 42").
std::string controller_state_name(int state);
// "overheating,overload" for AX-12 error bits, lowest first ("none" when 0, "bit 7" for bit 7).
std::string servo_error_names(int bits);
// The operator's one line for a controller fault: what, which servo (and its partner on a paired
// joint: pair_servo_id, -1 if none), and the fix.
std::string describe_fault(int32_t fault, int joint, int servo_id, int error_bits, int32_t detail,
                           const std::vector<std::string> &joint_names, int pair_servo_id = -1);
// Why a plan stopped when the telemetry shows fault bits (the first fault's joint and servo).
std::string describe_status_faults(const brace_controller_status_t &st, const std::vector<std::string> &joint_names,
                                   const std::vector<int> &servo_ids);
// A refused segment: "controller refused segment 3 of 7: JOINT_LIMIT (joint 'elbow', value 3)".
std::string describe_refusal(const brace_link_ack_t &ack, int index, int count,
                             const std::vector<std::string> &joint_names);

// ---- messages -----------------------------------------------------------------------------------

brace::plan_status_t make_plan_status(int64_t plan_id, int8_t state, int segments_done, int num_segments,
                                      float progress, const std::string &reason, int64_t utime);
// Arm state from the last telemetry (nullptr: nothing known yet); joint names from the arm file or j0...
brace::arm_state_t make_arm_state(const brace_controller_status_t *st, const std::vector<std::string> &names,
                                  const std::optional<arm::GripperMapping> &gripper, bool link_up, int64_t utime);
// Names for n joints: the arm file's, else j0, j1, ...
std::vector<std::string> joint_names_for(const std::optional<ArmFile> &arm, int n);

// ---- the daemon ----------------------------------------------------------------------------------

struct Options {
    std::string port;
    std::string lcm_url; // empty: LCM's default (LCM_DEFAULT_URL)
    std::optional<ArmFile> arm;
    std::string arm_path;
    double state_hz = 100.0;
    double connect_timeout_s = 5.0; // first connection only
    std::string ledger_path;        // accepted plan ids kept across restarts; empty: in memory only
    size_t link_fragment = 0;       // payload bytes per link frame braced sends; 0: LINK_FRAGMENT_HOST
};

// Runs until stop_flag becomes nonzero (SIGINT/SIGTERM). Returns the exit code; on a fatal error
// (first connection failed, firmware mismatch) writes "brace: error: ..." to stderr and returns 1.
int run_daemon(const Options &opt, volatile const int *stop_flag);

} // namespace brace::daemon
