// One plan on the controller: consecutive segment ids, flow control by queue_free (QUEUE_FULL ->
// resend later), START, progress from segments_done/last_done_segment, DONE within tolerance.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "brace/daemon.hpp"

namespace brace::daemon {

PlanRun::PlanRun(const brace::plan_t &plan, int32_t first_segment_id, int queue_free, int32_t segments_done_before)
    : plan_id_(plan.plan_id), first_id_(first_segment_id), last_free_(queue_free), done_before_(segments_done_before) {
    for (int i = 0; i < plan.num_segments; i++) {
        const brace::segment_t &p = plan.segments[i];
        brace_segment_t s;
        std::memset(&s, 0, sizeof(s));
        s.utime = p.utime;
        s.segment_id = first_segment_id + i;
        s.plan_id = static_cast<int32_t>(plan.plan_id & 0x7FFFFFFF);
        s.num_joints = p.num_joints;
        for (int j = 0; j < 8; j++) {
            s.position[j] = p.position[j];
            s.max_velocity[j] = p.max_velocity[j];
            s.max_acceleration[j] = p.max_acceleration[j];
            s.max_jerk[j] = p.max_jerk[j];
            s.start_position[j] = p.start_position[j];
        }
        s.min_duration = p.min_duration;
        s.waypoint = p.waypoint; // a waypoint motion flows through its waypoints (LINK.md)
        s.blend_tolerance = p.blend_tolerance;
        segs_.push_back(s);
    }
    damaged_.assign(segs_.size(), 0);
}

int PlanRun::index_of(int32_t segment_id) const {
    const int64_t k = static_cast<int64_t>(segment_id) - first_id_;
    return k >= 0 && k < num_segments() ? static_cast<int>(k) : -1;
}

// Segments in flight that the controller will queue (after a QUEUE_FULL, the later ones are refused).
int PlanRun::expected_in_flight() const {
    if (!rewind_from_) {
        return static_cast<int>(unacked_.size());
    }
    return static_cast<int>(std::count_if(unacked_.begin(), unacked_.end(), [&](int i) { return i < *rewind_from_; }));
}

std::optional<brace_segment_t> PlanRun::next_segment() {
    if (phase_ != Phase::queueing || next_ >= num_segments() || credit() <= 0) {
        return std::nullopt;
    }
    // The first segment goes alone: until the controller has queued one, it takes any id as the start
    // of a sequence (after a hello, a configuration, STOP or FLUSH_QUEUE), and the second overtaking a
    // first that arrived damaged would start the sequence there: the first, resent, is a DUPLICATE
    // and never runs.
    if (accepted_ == 0 && !unacked_.empty()) {
        return std::nullopt;
    }
    unacked_.push_back(next_);
    sent_since_++;
    return segs_[static_cast<size_t>(next_++)];
}

// The answer to segment_id arrived: it is no longer in flight. Its index while the plan is still
// queueing, else -1 (not ours, answered twice, or the plan has ended).
int PlanRun::take_answered(int32_t segment_id) {
    const int k = index_of(segment_id);
    auto it = std::find(unacked_.begin(), unacked_.end(), k);
    if (k < 0 || it == unacked_.end()) {
        return -1;
    }
    unacked_.erase(it);
    return phase_ == Phase::queueing ? k : -1;
}

// Segment k was not queued: send again from it; the later ones in flight will be refused out of sequence.
void PlanRun::resend_from(int k) {
    next_ = std::min(next_, k);
    rewind_from_ = rewind_from_ ? std::min(*rewind_from_, k) : k;
}

void PlanRun::on_segment_ack(const brace_link_ack_t &ack) {
    const int k = take_answered(ack.ref);
    if (k < 0) {
        return;
    }
    last_free_ = ack.queue_free;
    const int code = ack.code;
    if (code == BRACE_LINK_ACK_T_OK || code == BRACE_LINK_ACK_T_DUPLICATE) {
        // DUPLICATE: this id is already queued (a resend); it runs once either way
        accepted_ = std::max(accepted_, k + 1);
        if (rewind_from_ && k >= *rewind_from_) {
            rewind_from_.reset();
        }
    } else if (code == BRACE_LINK_ACK_T_QUEUE_FULL) {
        resend_from(k);
        last_free_ = 0; // resend once telemetry or an answer shows room
    } else if (code == BRACE_LINK_ACK_T_BAD_MESSAGE && rewind_from_ && k > *rewind_from_) {
        // out of sequence behind the refused one: resent after it
    } else {
        fail(describe_refusal(ack, k, num_segments(), {}));
        return;
    }
    sent_since_ = expected_in_flight();
    changed_ = true;
}

void PlanRun::on_segment_damaged(int32_t segment_id, const brace_link_ack_t &ack) {
    const int k = take_answered(segment_id);
    if (k < 0) {
        return;
    }
    if (++damaged_[static_cast<size_t>(k)] > kDamagedResends) {
        fail("segment " + std::to_string(k + 1) + " of " + std::to_string(num_segments()) + " arrived damaged " +
             std::to_string(damaged_[static_cast<size_t>(k)]) + " times (BAD_MESSAGE); check the serial line");
        return;
    }
    // like QUEUE_FULL, but the queue has room: the later ones in flight are refused out of sequence
    resend_from(k);
    last_free_ = ack.queue_free;
    sent_since_ = expected_in_flight();
    changed_ = true;
}

void PlanRun::on_other_ack(const brace_link_ack_t &ack) {
    if (rewind_from_ && ack.queue_free > 0 && unacked_.empty()) {
        rewind_from_.reset();
    }
    last_free_ = ack.queue_free;
    sent_since_ = expected_in_flight();
}

void PlanRun::on_status(const brace_controller_status_t &st, uint64_t now_us) {
    if (phase_ != Phase::queueing) {
        return;
    }
    if (unacked_.empty() || !rewind_from_) {
        last_free_ = st.queue_capacity - st.queue_depth;
        sent_since_ = expected_in_flight();
    }
    const int32_t last = st.last_done_segment;
    const int done = last >= first_id_ && last <= last_segment_id() ? last - first_id_ + 1 : 0;
    float active = 0.0f;
    if (index_of(st.active_segment) >= 0 && st.active_segment == first_id_ + done) {
        active = std::clamp(st.segment_progress, 0.0f, 1.0f);
    }
    const float progress = (static_cast<float>(done) + active) / static_cast<float>(num_segments());
    if (done != done_ || std::fabs(progress - progress_) >= 0.01f) {
        changed_ = true;
    }
    done_ = done;
    progress_ = progress;
    if (done > 0 && st.segments_done - done_before_ != done) {
        fail("segment count mismatch: the controller completed " + std::to_string(st.segments_done - done_before_) +
             " segments, the plan's last done is its " + std::to_string(done) + "th");
        return;
    }
    if (done < num_segments()) {
        return;
    }
    if (last_done_at_us_ == 0) {
        last_done_at_us_ = now_us;
    }
    const brace_segment_t &goal = segs_.back();
    double worst = 0.0;
    int worst_joint = 0;
    for (int j = 0; j < goal.num_joints && j < st.num_joints; j++) {
        const double e = std::fabs(static_cast<double>(st.position[j]) - goal.position[j]);
        if (e > worst) {
            worst = e;
            worst_joint = j;
        }
    }
    if (worst <= kGoalToleranceRad) {
        phase_ = Phase::done;
        progress_ = 1.0f;
        changed_ = true;
    } else if (now_us - last_done_at_us_ > kSettleTimeoutUs) {
        fail("joints did not reach the goal: joint " + std::to_string(worst_joint) + " is " + std::to_string(worst) +
             " rad off after the last segment (tolerance " + std::to_string(kGoalToleranceRad) + ")");
    }
}

bool PlanRun::wants_start() const {
    if (phase_ != Phase::queueing || started_ || accepted_ == 0) {
        return false;
    }
    return all_accepted() || (credit() <= 0 && unacked_.empty()) || next_ >= num_segments();
}

void PlanRun::fail(const std::string &reason) {
    if (phase_ == Phase::queueing) {
        phase_ = Phase::failed;
        reason_ = reason;
        changed_ = true;
    }
}

bool PlanRun::take_changed(uint64_t now_us) {
    const bool c = changed_;
    changed_ = false;
    if (c) {
        last_change_us_ = now_us;
    }
    return c;
}

bool PlanRun::stalled(uint64_t now_us, bool paused) {
    if (paused) {
        last_change_us_ = now_us;
    }
    return now_us - last_change_us_ > kPlanStallUs;
}

} // namespace brace::daemon
