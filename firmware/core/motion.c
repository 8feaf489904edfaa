/* The motion state machine (see motion.h): states in reading order are the queue (what a segment
 * must satisfy), the tick (plan evaluation, the next segment), the host's transitions, faults. */
#include "motion.h"

#include <math.h>
#include <string.h>

#include "brace_controller_status_t.h"
#include "brace_link_ack_t.h"
#include "safety.h"

/* The longest move a segment may ask for (min_duration) or need, s. */
#define MAX_MIN_DURATION_S 600.0f

enum {
    ST_BOOT = BRACE_CONTROLLER_STATUS_T_STATE_BOOT,
    ST_IDLE = BRACE_CONTROLLER_STATUS_T_STATE_IDLE,
    ST_RUNNING = BRACE_CONTROLLER_STATUS_T_STATE_RUNNING,
    ST_PAUSED = BRACE_CONTROLLER_STATUS_T_STATE_PAUSED,
    ST_STOPPING = BRACE_CONTROLLER_STATUS_T_STATE_STOPPING,
    ST_FAULT = BRACE_CONTROLLER_STATUS_T_STATE_FAULT,
    ST_ESTOP = BRACE_CONTROLLER_STATUS_T_STATE_ESTOP
};

void motion_init(motion *m) {
    memset(m, 0, sizeof *m);
    m->state = ST_BOOT;
    m->fault_joint = -1;
    m->last_done_segment = -1;
    m->next_duration = -1.0f;
    seg_queue_init(&m->queue);
}

bool motion_moving(const motion *m) {
    return m->plan_active;
}

void motion_hold(motion *m, const float *position, uint8_t n) {
    for (uint8_t i = 0; i < n; i++) {
        m->goal[i] = position[i];
        m->goal_v[i] = 0.0f;
        m->goal_a[i] = 0.0f;
    }
}

void motion_drop_pending(motion *m) {
    seg_queue_clear(&m->queue);
    m->have_current = false;
    m->any_accepted = false;
    m->open_count = 0;
}

void motion_start_stop(motion *m, const joint_config *cfg, const float *position, int8_t next_state) {
    if (!motion_moving(m)) {
        m->state = next_state;
        return;
    }
    if (traj_plan_stop(&cfg->limits, m->goal, m->goal_v, m->goal_a, &m->plan) != BRACE_OK) {
        /* cannot happen with a valid config; hold where we are rather than keep moving */
        m->plan_active = false;
        m->tail_active = false;
        motion_hold(m, position, cfg->n);
        m->state = next_state;
        return;
    }
    m->plan_active = true;
    m->plan_is_stop = true;
    m->plan_t = 0.0f;
    m->tail_active = false; /* the stop starts from the goals, which include the tail */
    m->stop_next_state = next_state;
    m->state = ST_STOPPING;
}

/* ---- the queue ------------------------------------------------------------------------------ */

/* Segment ids follow each other (wrapping int32): a repeat is a duplicate, a gap a lost segment. */
static int8_t check_sequence(const motion *m, int32_t id, float *value) {
    if (!m->any_accepted) {
        return BRACE_LINK_ACK_T_OK;
    }
    int32_t delta = (int32_t)((uint32_t)id - (uint32_t)m->last_accepted_segment);
    if (delta <= 0) {
        return BRACE_LINK_ACK_T_DUPLICATE;
    }
    if (delta != 1) {
        *value = (float)delta;
        return BRACE_LINK_ACK_T_BAD_MESSAGE;
    }
    return BRACE_LINK_ACK_T_OK;
}

/* The segment's motion limits and duration. Requested limits may be tiny (a denormal acceleration
 * passes the range checks): a segment that could not cross its joint's whole range within
 * MAX_MIN_DURATION_S is refused, so every plan it gets is short and finite. */
static int8_t check_limits(const joint_config *cfg, const brace_segment_t *s, int8_t *joint, float *value) {
    traj_limits lim;
    if (safety_segment_limits(cfg, s, &lim, joint) != BRACE_OK || !isfinite(s->min_duration) ||
        s->min_duration < 0.0f || s->min_duration > MAX_MIN_DURATION_S) {
        *value = s->min_duration;
        return BRACE_LINK_ACK_T_BAD_LIMITS;
    }
    for (uint8_t i = 0; i < cfg->n; i++) {
        float t = traj_min_time_1d(cfg->max_position[i] - cfg->min_position[i], lim.vmax[i], lim.amax[i], lim.jmax[i]);
        if (!isfinite(t) || t > MAX_MIN_DURATION_S) {
            *joint = (int8_t)i;
            *value = t;
            return BRACE_LINK_ACK_T_BAD_LIMITS;
        }
    }
    return BRACE_LINK_ACK_T_OK;
}

/* Every check but the queue's room, in the order the host learns about them. */
static int8_t check_segment(const motion *m, const joint_config *cfg, const brace_segment_t *s, int8_t *joint,
                            float *value) {
    if (m->faults != 0 || m->state == ST_ESTOP) {
        *joint = m->fault_joint;
        return BRACE_LINK_ACK_T_FAULTED;
    }
    if (s->num_joints != (int8_t)cfg->n) {
        *value = (float)s->num_joints;
        return BRACE_LINK_ACK_T_BAD_MESSAGE;
    }
    int8_t code = check_sequence(m, s->segment_id, value);
    if (code != BRACE_LINK_ACK_T_OK) {
        return code;
    }
    *joint = safety_check_targets(cfg, s->position, cfg->n, value);
    if (*joint >= 0) {
        return BRACE_LINK_ACK_T_JOINT_LIMIT;
    }
    code = check_limits(cfg, s, joint, value);
    return code != BRACE_LINK_ACK_T_OK ? code : motion_check_waypoint(m, s, joint, value);
}

int8_t motion_accept_segment(motion *m, const joint_config *cfg, const brace_segment_t *s, int8_t *joint,
                             float *value) {
    *joint = -1;
    *value = 0.0f;
    int8_t code = check_segment(m, cfg, s, joint, value);
    if (code == BRACE_LINK_ACK_T_DUPLICATE) {
        return code;
    }
    if (code != BRACE_LINK_ACK_T_OK) {
        motion_drop_open(m); /* nothing of a refused motion runs */
        return code;
    }
    if (seg_queue_push(&m->queue, s) != BRACE_OK) {
        *joint = -1;
        *value = 0.0f;
        return BRACE_LINK_ACK_T_QUEUE_FULL;
    }
    m->any_accepted = true;
    m->last_accepted_segment = s->segment_id;
    motion_note_waypoint(m, s);
    return BRACE_LINK_ACK_T_OK;
}

/* ---- the tick ------------------------------------------------------------------------------- */

/* The plan ran out: at rest on its end; a stop reaches its state, a segment is done. */
static void end_plan(motion *m, uint8_t n) {
    traj_eval(&m->plan, m->plan.duration, m->goal, NULL, NULL);
    for (uint8_t i = 0; i < n; i++) {
        m->goal_v[i] = 0.0f;
        m->goal_a[i] = 0.0f;
    }
    m->plan_active = false;
    if (m->plan_is_stop) {
        m->state = m->stop_next_state;
        if (m->faults != 0 && m->state != ST_ESTOP) {
            m->state = ST_FAULT;
        }
    } else {
        m->segments_done++;
        m->last_done_segment = m->current.segment_id;
        m->have_current = false;
    }
}

/* The limits segment s runs at: its own, with half the jerk when it may overlap a neighbour (a waypoint
 * motion's segment that flows on or out of the one before): in the overlap both may jerk at once. */
static brace_err segment_limits(const joint_config *cfg, const brace_segment_t *s, bool overlaps, traj_limits *lim,
                                int8_t *bad_joint) {
    if (safety_segment_limits(cfg, s, lim, bad_joint) != BRACE_OK) {
        return BRACE_ERR_LIMIT;
    }
    if (overlaps || s->blend_tolerance > 0.0f) {
        for (uint8_t i = 0; i < lim->n; i++) {
            lim->jmax[i] *= 0.5f;
        }
    }
    return BRACE_OK;
}

/* Plan m->current from `from` (the goals; a paused segment resumed is re-planned from where it
 * stopped; a segment flowing out of the one before starts at that one's waypoint). */
static brace_err begin_segment(motion *m, const joint_config *cfg, const float *from, bool overlaps,
                               int8_t *bad_joint) {
    brace_segment_t *s = &m->current;
    if (segment_limits(cfg, s, overlaps, &m->current_limits, bad_joint) != BRACE_OK ||
        traj_plan_rest_to_rest(&m->current_limits, from, s->position, s->min_duration, &m->plan) != BRACE_OK) {
        return BRACE_ERR_LIMIT;
    }
    m->plan_active = true;
    m->plan_is_stop = false;
    m->plan_t = 0.0f;
    m->next_duration = -1.0f;
    return BRACE_OK;
}

/* Segments of a motion still being queued wait for the rest of it. */
static bool runnable(const motion *m) {
    return seg_queue_count(&m->queue) > m->open_count;
}

static brace_err next_segment(motion *m, const joint_config *cfg, int8_t *bad_joint) {
    if (m->have_current) {
        return begin_segment(m, cfg, m->goal, false, bad_joint);
    }
    if (runnable(m) && seg_queue_pop(&m->queue, &m->current) == BRACE_OK) {
        m->have_current = true;
        return begin_segment(m, cfg, m->goal, false, bad_joint);
    }
    return BRACE_OK;
}

/* The tail's part of this tick's goals: what is left of its move, added to the current segment's. */
static void add_tail(motion *m, uint8_t n, float dt) {
    float q[TRAJ_MAX_JOINTS], v[TRAJ_MAX_JOINTS], a[TRAJ_MAX_JOINTS];
    m->tail_t += dt;
    traj_eval(&m->tail, m->tail_t, q, v, a);
    for (uint8_t i = 0; i < n; i++) {
        m->goal[i] += q[i] - m->tail_end[i];
        m->goal_v[i] += v[i];
        m->goal_a[i] += a[i];
    }
    if (m->tail_t >= m->tail.duration) {
        m->tail_active = false;
    }
}

/* The sum of the tail (the current segment's last tau s, its second half: speed falling) and the
 * next segment's first tau s (its first half, from rest: |v| <= min(A tau, J tau^2 / 2), |a| <= min(A,
 * J tau)) within joint i's limits: a joint moving on the same way adds speeds (its accelerations
 * oppose), one turning back adds accelerations (its speeds oppose). */
static bool overlap_within_limits(const motion *m, const brace_segment_t *next, uint8_t i, float tau) {
    const traj_limits *lk = &m->current_limits, *ln = &m->next_limits;
    const float dk = m->current.position[i] - m->plan.joint[i].p0, dn = next->position[i] - m->current.position[i];
    if (dk == 0.0f || dn == 0.0f) {
        return true; /* one of the two holds this joint */
    }
    if ((dk > 0.0f) == (dn > 0.0f)) {
        const float v_next = fminf(ln->amax[i] * tau, 0.5f * ln->jmax[i] * tau * tau);
        return fabsf(m->goal_v[i]) + v_next <= fminf(lk->vmax[i], ln->vmax[i]);
    }
    const float a_next = fminf(ln->amax[i], ln->jmax[i] * tau);
    return traj_profile_max_abs_a(&m->plan.joint[i], m->plan_t) + a_next <= fminf(lk->amax[i], ln->amax[i]);
}

/* The current segment flows into the next when every joint is within its tolerance of the waypoint,
 * nothing else overlaps, the next is queued (a motion runs whole), the overlap is at most the second
 * half of this segment and the first half of the next, and the two add up within the limits. */
static bool flow_due(motion *m, const joint_config *cfg) {
    const brace_segment_t *s = &m->current, *next = seg_queue_peek(&m->queue, 0);
    if (m->state != ST_RUNNING || m->plan_is_stop || m->tail_active || !(s->blend_tolerance > 0.0f) || !runnable(m) ||
        next->waypoint != s->waypoint + 1) {
        return false;
    }
    for (uint8_t i = 0; i < cfg->n; i++) {
        if (fabsf(s->position[i] - m->goal[i]) > s->blend_tolerance) {
            return false;
        }
    }
    if (m->next_duration < 0.0f) {
        int8_t bad = -1;
        if (segment_limits(cfg, next, true, &m->next_limits, &bad) != BRACE_OK) {
            return false; /* it will fault when it starts */
        }
        m->next_duration = traj_sync_duration(&m->next_limits, s->position, next->position, next->min_duration);
    }
    const float tau = m->plan.duration - m->plan_t;
    if (!(tau <= 0.5f * m->next_duration && tau <= 0.5f * m->plan.duration)) {
        return false;
    }
    for (uint8_t i = 0; i < cfg->n; i++) {
        if (!overlap_within_limits(m, next, i, tau)) {
            return false;
        }
    }
    return true;
}

/* The current segment has passed its waypoint: it is done, its rest becomes the tail. */
static brace_err flow_on(motion *m, const joint_config *cfg, int8_t *bad_joint) {
    m->tail = m->plan;
    m->tail_t = m->plan_t;
    m->tail_active = true;
    for (uint8_t i = 0; i < cfg->n; i++) {
        m->tail_end[i] = m->current.position[i];
    }
    m->segments_done++;
    m->last_done_segment = m->current.segment_id;
    (void)seg_queue_pop(&m->queue, &m->current);
    return begin_segment(m, cfg, m->tail_end, true, bad_joint);
}

brace_err motion_advance(motion *m, const joint_config *cfg, float dt, int8_t *bad_joint) {
    *bad_joint = -1;
    if (m->plan_active) {
        m->plan_t += dt;
        traj_eval(&m->plan, m->plan_t, m->goal, m->goal_v, m->goal_a);
        if (m->tail_active) {
            add_tail(m, cfg->n, dt);
        }
        if (m->plan_t >= m->plan.duration && !m->tail_active) {
            end_plan(m, cfg->n);
        } else if (flow_due(m, cfg)) {
            return flow_on(m, cfg, bad_joint);
        }
    }
    if (!m->plan_active && m->state == ST_RUNNING) {
        return next_segment(m, cfg, bad_joint);
    }
    return BRACE_OK;
}

/* ---- the host's transitions ----------------------------------------------------------------- */

int8_t motion_start(motion *m, bool torque_on) {
    if (m->faults != 0 || m->state == ST_ESTOP) {
        return BRACE_LINK_ACK_T_FAULTED;
    }
    if (!torque_on || m->state == ST_STOPPING) {
        return BRACE_LINK_ACK_T_BAD_STATE;
    }
    m->state = ST_RUNNING; /* from IDLE, or PAUSED (same as RESUME) */
    return BRACE_LINK_ACK_T_OK;
}

int8_t motion_resume(motion *m) {
    if (m->state != ST_PAUSED) {
        return BRACE_LINK_ACK_T_BAD_STATE;
    }
    m->state = ST_RUNNING;
    return BRACE_LINK_ACK_T_OK;
}

int8_t motion_pause(motion *m, const joint_config *cfg, const float *position) {
    if (m->state != ST_RUNNING) {
        return BRACE_LINK_ACK_T_BAD_STATE;
    }
    motion_start_stop(m, cfg, position, ST_PAUSED);
    return BRACE_LINK_ACK_T_OK;
}

void motion_stop(motion *m, const joint_config *cfg, const float *position) {
    motion_drop_pending(m);
    if (m->state == ST_FAULT || m->state == ST_ESTOP) {
        return;
    }
    if (motion_moving(m) && !m->plan_is_stop) {
        motion_start_stop(m, cfg, position, ST_IDLE);
    } else if (motion_moving(m)) {
        m->stop_next_state = m->faults ? ST_FAULT : ST_IDLE;
    } else {
        m->state = ST_IDLE;
    }
}

int8_t motion_torque_off(motion *m) {
    if (motion_moving(m) && !m->plan_is_stop) {
        return BRACE_LINK_ACK_T_BAD_STATE;
    }
    m->plan_active = false;
    m->tail_active = false;
    if (m->state == ST_RUNNING || m->state == ST_PAUSED || m->state == ST_STOPPING) {
        m->state = m->faults ? ST_FAULT : ST_IDLE;
    }
    return BRACE_LINK_ACK_T_OK;
}

void motion_flush_queue(motion *m) {
    seg_queue_clear(&m->queue);
    m->any_accepted = false;
    m->open_count = 0;
}

bool motion_can_reconfigure(const motion *m) {
    return !motion_moving(m) && m->state != ST_RUNNING && m->state != ST_PAUSED;
}

void motion_new_session(motion *m, const joint_config *cfg, const float *position) {
    motion_drop_pending(m);
    if (motion_moving(m) && !m->plan_is_stop) {
        motion_start_stop(m, cfg, position, m->faults ? ST_FAULT : ST_IDLE);
    } else if (m->state == ST_RUNNING || m->state == ST_PAUSED) {
        m->state = ST_IDLE;
    }
}

/* ---- faults --------------------------------------------------------------------------------- */

bool motion_fault(motion *m, const joint_config *cfg, const float *position, int32_t fault, int8_t joint,
                  uint8_t bits) {
    if ((m->faults & fault) != 0) {
        return false; /* already raised */
    }
    m->faults |= fault;
    if (m->fault_joint < 0) {
        m->fault_joint = joint;
        m->fault_bits = bits;
    }
    motion_drop_pending(m);
    if (m->state == ST_ESTOP) {
        return true;
    }
    if (motion_moving(m) && !(m->plan_is_stop && m->stop_next_state == ST_FAULT)) {
        motion_start_stop(m, cfg, position, ST_FAULT);
    } else if (!motion_moving(m)) {
        m->state = ST_FAULT;
    } else {
        m->stop_next_state = ST_FAULT;
    }
    return true;
}

void motion_estop(motion *m) {
    motion_drop_pending(m);
    m->plan_active = false;
    m->tail_active = false;
    m->state = ST_ESTOP;
}

void motion_clear_faults(motion *m, const float *position, uint8_t n) {
    m->faults = 0;
    m->fault_joint = -1;
    m->fault_bits = 0;
    motion_hold(m, position, n);
    m->state = ST_IDLE;
}
