/* The motion state machine: the segment queue and what it accepts, the plan being executed and the
 * goals it commands, the transitions the host asks for (start, pause, resume, stop) and the faults
 * that stop the arm and hold it until cleared. Pure state: no I/O, no clock; the caller passes the
 * joint configuration and the measured positions (rad) where a transition needs them. */
#ifndef MOTION_H
#define MOTION_H
#include <stdbool.h>
#include <stdint.h>
#include "brace_segment_t.h"
#include "joint_config.h"
#include "seg_queue.h"
#include "traj.h"

typedef struct {
    int8_t state;       /* BRACE_CONTROLLER_STATUS_T_STATE_* */
    int32_t faults;     /* BRACE_CONTROLLER_STATUS_T_FAULT_* bits */
    int8_t fault_joint; /* joint of the first fault, -1 if none */
    uint8_t fault_bits; /* that servo's AX-12 error bits */
    seg_queue queue;    /* accepted segments waiting to run */
    int32_t last_accepted_segment;
    bool any_accepted; /* last_accepted_segment is meaningful (ids must follow it) */
    traj_plan plan;    /* the segment or stop being executed */
    bool plan_active;  /* something moves */
    bool plan_is_stop; /* the plan is a stop, to stop_next_state */
    int8_t stop_next_state;
    float plan_t;      /* s into the plan */
    bool have_current; /* a segment is running or paused */
    brace_segment_t current;
    traj_limits current_limits;
    float goal[JOINTS_MAX], goal_v[JOINTS_MAX], goal_a[JOINTS_MAX]; /* commanded this tick */
    int32_t segments_done, last_done_segment;
    /* Waypoint motions: the segment passed last still finishing its move under the current one (the
     * two add up within the limits: see flow_due in motion.c), and the motion being queued. */
    traj_plan tail;
    bool tail_active;
    float tail_t;               /* s into the tail */
    float tail_end[JOINTS_MAX]; /* where the tail ends: the waypoint passed */
    float next_duration;        /* s the next segment will take when it flows on; < 0: not known */
    traj_limits next_limits;    /* ... and the limits it will run at */
    uint8_t open_count;         /* queued segments of a motion whose last waypoint is still to come */
    int32_t open_first_id;      /* that motion's waypoint 0 */
    float open_tolerance;       /* the blend tolerance of its last queued waypoint */
} motion;

/* BOOT, no fault, nothing queued. */
void motion_init(motion *m);
bool motion_moving(const motion *m);
/* Goals = the measured positions, at rest (n joints). */
void motion_hold(motion *m, const float *position, uint8_t n);
/* Forget the queue and the paused segment: nothing resumes blindly. */
void motion_drop_pending(motion *m);
/* A jerk-limited stop from the goals, then next_state (at once when nothing moves). */
void motion_start_stop(motion *m, const joint_config *cfg, const float *position, int8_t next_state);

/* Checks a segment and queues it: a BRACE_LINK_ACK_T_* code, with the joint (-1 if none) and the
 * offending value a refusal concerns. */
int8_t motion_accept_segment(motion *m, const joint_config *cfg, const brace_segment_t *s, int8_t *joint, float *value);
/* One tick of dt s: evaluate the plan into the goals, end it, start the next segment when RUNNING.
 * BRACE_ERR_LIMIT when that segment cannot be planned (*bad_joint: the joint, -1 if none): the caller
 * raises BRACE_CONTROLLER_STATUS_T_FAULT_LIMIT for m->current. */
brace_err motion_advance(motion *m, const joint_config *cfg, float dt, int8_t *bad_joint);

/* A segment's waypoint fields (motion_waypoint.c): BRACE_LINK_ACK_T_OK, or the refusal with the
 * joint (-1 if none) and offending or expected value. Targets and limits are checked before. */
int8_t motion_check_waypoint(const motion *m, const brace_segment_t *s, int8_t *joint, float *value);
/* Accepted s: it opens, continues or closes a motion. */
void motion_note_waypoint(motion *m, const brace_segment_t *s);
/* A segment of an open motion was refused: drop what is queued of that motion, so none of it runs,
 * and expect its waypoint 0 (with the same segment_id) next. */
void motion_drop_open(motion *m);

/* The host's transitions: a BRACE_LINK_ACK_T_* code (BAD_STATE / FAULTED when not allowed now). */
int8_t motion_start(motion *m, bool torque_on);
int8_t motion_resume(motion *m);
int8_t motion_pause(motion *m, const joint_config *cfg, const float *position);
/* STOP: drop what is queued, come to rest, IDLE (a fault or estop stays). */
void motion_stop(motion *m, const joint_config *cfg, const float *position);
/* Torque may go off only when no segment moves (a stop may): then nothing moves any more. */
int8_t motion_torque_off(motion *m);
/* FLUSH_QUEUE: forget the queued segments (the next may have any id). */
void motion_flush_queue(motion *m);
/* A new joint configuration is taken only at rest, outside a run. */
bool motion_can_reconfigure(const motion *m);
/* A new host session: drop the old one's motion, stop, never resume. */
void motion_new_session(motion *m, const joint_config *cfg, const float *position);

/* Record a fault (BRACE_CONTROLLER_STATUS_T_FAULT_* bit) and stop into FAULT. False when that fault
 * is already raised (nothing changes; it is reported once). */
bool motion_fault(motion *m, const joint_config *cfg, const float *position, int32_t fault, int8_t joint, uint8_t bits);
/* Emergency stop: nothing queued, nothing moves (the caller holds or drops the torque), ESTOP. */
void motion_estop(motion *m);
/* Faults cleared: hold the measured positions, IDLE. */
void motion_clear_faults(motion *m, const float *position, uint8_t n);

#endif
