/* The arm controller: boot scan and servo configuration, the host link (requests, answers,
 * telemetry), the segment queue, the motion state machine and the control tick. All state lives in
 * one struct (the app owns the only instance); hardware only through hal.h. */
#ifndef CONTROLLER_H
#define CONTROLLER_H
#include <stdbool.h>
#include <stdint.h>
#include "ax12_bus.h"
#include "brace_err.h"
#include "joint_config.h"
#include "link_session.h"
#include "seg_queue.h"
#include "traj.h"

#define BRACE_FW_VERSION       ((0u << 16) | (1u << 8) | 0u) /* 0.1.0 */
#define CONTROLLER_OUTBOX      8u
#define CONTROLLER_RTO_US      20000u
#define CONTROLLER_BUS_RETRIES 1u
/* Fraction of a tick the bus schedule may fill (the rest is for the link and jitter). */
#define CONTROLLER_BUS_BUDGET_PERCENT 70u

typedef enum {
    FEEDBACK_PER_TICK = 0, /* one READ per servo per tick */
    FEEDBACK_FILL = 1      /* keep reading, round-robin, while the tick's bus budget lasts */
} feedback_mode;

typedef struct {
    link_type type;
    link_message msg;
} outbox_item;

typedef struct {
    joint_config cfg;
    ax12_bus bus;
    link_session link;
    seg_queue queue;
    /* state */
    int8_t state;   /* BRACE_CONTROLLER_STATUS_T_STATE_* */
    int32_t faults; /* BRACE_CONTROLLER_STATUS_T_FAULT_* bits */
    int8_t fault_joint;
    uint8_t fault_bits;
    bool torque_on;
    bool session;             /* a host hello arrived since boot */
    int16_t protocol_version; /* what the hello announces (tests may change it) */
    /* motion */
    traj_plan plan;
    bool plan_active;
    bool plan_is_stop;
    int8_t stop_next_state;
    float plan_t;      /* s into the plan */
    bool have_current; /* a segment is running or paused */
    brace_segment_t current;
    traj_limits current_limits;
    float goal[JOINTS_MAX], goal_v[JOINTS_MAX], goal_a[JOINTS_MAX];
    /* feedback */
    float position[JOINTS_MAX], velocity[JOINTS_MAX], load[JOINTS_MAX];
    uint8_t temperature[JOINTS_MAX], voltage[JOINTS_MAX], error_bits[JOINTS_MAX];
    uint8_t servo_ok[JOINTS_MAX], servo_found[JOINTS_MAX];
    uint8_t rr_next;
    uint32_t reads; /* feedback READs started since boot */
    feedback_mode feedback;
    /* this tick's feedback READs (control_tick.c): non-blocking, polled from the main loop */
    uint64_t read_window_end_us; /* hal_micros after which no READ may end: the tick's bus budget */
    uint32_t reads_left;         /* READ slots this tick still has */
    uint8_t reading;             /* joint of the READ in flight (c->bus.pending) */
    bool reading_temperature;    /* that READ includes voltage and temperature */
    /* segment bookkeeping */
    int32_t segments_done, last_done_segment, last_accepted_segment;
    bool any_accepted;
    /* tick */
    uint32_t tick_period_us;
    uint32_t ticks, overruns, tick_cycles_max, tick_cycles_last;
    uint32_t telemetry_every, telemetry_count;
    bool watchdog_tripped;
    uint32_t boot_id;
    /* reliable messages waiting for room in the link window */
    outbox_item outbox[CONTROLLER_OUTBOX];
    uint8_t out_head, out_count;
    uint32_t outbox_overflows;
    link_message scratch;
} controller;

/* Default configuration, bus scan (PING every configured ID), servo configuration, tick start.
 * Call after hal_init. */
void controller_init(controller *c, uint32_t boot_id, feedback_mode feedback);
/* One main-loop iteration: link input, timers, the control tick when due, link output. */
void controller_step(controller *c);

/* Internals shared by controller.c and control_tick.c. */
void controller_tick(controller *c, uint32_t missed);
void controller_raise_fault(controller *c, int32_t fault, int8_t joint, uint8_t bits, int32_t detail);
void controller_start_stop(controller *c, int8_t next_state);
void controller_send_status(controller *c);
/* The feedback READs, non-blocking (control_tick.c): take an answer that has arrived, end a READ
 * whose deadline passed, start the next READ while the tick's bus budget lasts. Never waits; call
 * it from every main-loop iteration (controller_tick calls it too). */
void controller_bus_service(controller *c);
/* How long the main loop may sleep (at most max_us) without missing a READ's deadline, us. */
uint32_t controller_bus_wait_us(const controller *c, uint32_t max_us);
/* How long a servo must stay without a valid answer, over at least SAFETY_MISSING_AFTER_TIMEOUTS
 * missed READs in a row, before it is declared missing: that many full reply deadlines (each with
 * the bus latency allowance), us. A silent servo is reported within this plus two tick periods. */
uint32_t controller_missing_after_us(const controller *c);
void controller_apply_config(controller *c);
/* Start the next segment (or re-plan the paused one) when nothing moves and the state is RUNNING. */
void controller_next_segment(controller *c);

#endif
