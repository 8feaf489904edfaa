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
}

void motion_start_stop(motion *m, const joint_config *cfg, const float *position, int8_t next_state) {
    if (!motion_moving(m)) {
        m->state = next_state;
        return;
    }
    if (traj_plan_stop(&cfg->limits, m->goal, m->goal_v, m->goal_a, &m->plan) != BRACE_OK) {
        /* cannot happen with a valid config; hold where we are rather than keep moving */
        m->plan_active = false;
        motion_hold(m, position, cfg->n);
        m->state = next_state;
        return;
    }
    m->plan_active = true;
    m->plan_is_stop = true;
    m->plan_t = 0.0f;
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
    return check_limits(cfg, s, joint, value);
}

int8_t motion_accept_segment(motion *m, const joint_config *cfg, const brace_segment_t *s, int8_t *joint,
                             float *value) {
    *joint = -1;
    *value = 0.0f;
    int8_t code = check_segment(m, cfg, s, joint, value);
    if (code != BRACE_LINK_ACK_T_OK) {
        return code;
    }
    if (seg_queue_push(&m->queue, s) != BRACE_OK) {
        *joint = -1;
        *value = 0.0f;
        return BRACE_LINK_ACK_T_QUEUE_FULL;
    }
    m->any_accepted = true;
    m->last_accepted_segment = s->segment_id;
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

/* Plan m->current from the goals (also a paused segment resumed: re-planned from where it stopped). */
static brace_err begin_segment(motion *m, const joint_config *cfg, int8_t *bad_joint) {
    brace_segment_t *s = &m->current;
    if (safety_segment_limits(cfg, s, &m->current_limits, bad_joint) != BRACE_OK ||
        traj_plan_rest_to_rest(&m->current_limits, m->goal, s->position, s->min_duration, &m->plan) != BRACE_OK) {
        return BRACE_ERR_LIMIT;
    }
    m->plan_active = true;
    m->plan_is_stop = false;
    m->plan_t = 0.0f;
    return BRACE_OK;
}

static brace_err next_segment(motion *m, const joint_config *cfg, int8_t *bad_joint) {
    if (m->have_current) {
        return begin_segment(m, cfg, bad_joint);
    }
    if (seg_queue_pop(&m->queue, &m->current) == BRACE_OK) {
        m->have_current = true;
        return begin_segment(m, cfg, bad_joint);
    }
    return BRACE_OK;
}

brace_err motion_advance(motion *m, const joint_config *cfg, float dt, int8_t *bad_joint) {
    *bad_joint = -1;
    if (m->plan_active) {
        m->plan_t += dt;
        traj_eval(&m->plan, m->plan_t, m->goal, m->goal_v, m->goal_a);
        if (m->plan_t >= m->plan.duration) {
            end_plan(m, cfg->n);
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
    if (m->state == ST_RUNNING || m->state == ST_PAUSED || m->state == ST_STOPPING) {
        m->state = m->faults ? ST_FAULT : ST_IDLE;
    }
    return BRACE_LINK_ACK_T_OK;
}

void motion_flush_queue(motion *m) {
    seg_queue_clear(&m->queue);
    m->any_accepted = false;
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
    m->state = ST_ESTOP;
}

void motion_clear_faults(motion *m, const float *position, uint8_t n) {
    m->faults = 0;
    m->fault_joint = -1;
    m->fault_bits = 0;
    motion_hold(m, position, n);
    m->state = ST_IDLE;
}
