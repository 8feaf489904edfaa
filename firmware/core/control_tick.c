/* The control tick: advance the motion, one SYNC_WRITE of goal position and moving speed for all
 * joints, round-robin READs of present position/speed/load (temperature and voltage every
 * TEMP_EVERY-th round), safety checks, telemetry. A tick that starts late is counted as an overrun.
 *
 * The feedback READs never block: the tick starts the first one and returns; the main loop
 * (controller_bus_service) takes each answer as it arrives and starts the next READ while one still
 * fits in the tick's bus budget (CONTROLLER_BUS_BUDGET_PERCENT of the period). A READ whose answer
 * has not come when the next tick needs the bus is given up and counted as a missed reply (a
 * timeout), so a slow reply costs that servo one feedback sample, never tick time. A servo is
 * declared missing only after SAFETY_MISSING_AFTER_TIMEOUTS misses in a row spanning
 * controller_missing_after_us (the reply deadlines the bus latency allowance permits). */
#include <math.h>
#include <string.h>

#include "ax12_table.h"
#include "ax12_units.h"
#include "brace_controller_status_t.h"
#include "controller.h"
#include "hal.h"
#include "safety.h"

#define TEMP_EVERY 20u /* temperature/voltage in one of this many READ rounds */
/* Moving speed = planned speed x 1.25 + 0.5 rad/s: fast enough that the servo's own speed ramp
 * never lags the plan, slow enough that a goal step is not taken at full speed. */
#define SPEED_GAIN  1.25f
#define SPEED_FLOOR 0.5f

static void advance_motion(controller *c) {
    if (c->plan_active) {
        c->plan_t += (float)c->tick_period_us * 1e-6f;
        traj_eval(&c->plan, c->plan_t, c->goal, c->goal_v, c->goal_a);
        if (c->plan_t >= c->plan.duration) {
            traj_eval(&c->plan, c->plan.duration, c->goal, NULL, NULL);
            for (uint8_t i = 0; i < c->cfg.n; i++) {
                c->goal_v[i] = 0.0f;
                c->goal_a[i] = 0.0f;
            }
            c->plan_active = false;
            if (c->plan_is_stop) {
                c->state = c->stop_next_state;
                if (c->faults != 0 && c->state != BRACE_CONTROLLER_STATUS_T_STATE_ESTOP) {
                    c->state = BRACE_CONTROLLER_STATUS_T_STATE_FAULT;
                }
            } else {
                c->segments_done++;
                c->last_done_segment = c->current.segment_id;
                c->have_current = false;
            }
        }
    }
    if (!c->plan_active && c->state == BRACE_CONTROLLER_STATUS_T_STATE_RUNNING) {
        controller_next_segment(c);
    }
}

/* The SYNC_WRITE payload for this tick's goals: ids and [position, speed] per servo. */
typedef struct {
    uint8_t n;
    uint8_t ids[JOINTS_MAX];
    uint8_t data[JOINTS_MAX * 4u];
} goal_packet;

static void build_goals(const controller *c, goal_packet *g) {
    g->n = 0;
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        if (!c->servo_ok[i]) {
            continue;
        }
        uint16_t pos = ax12_position_from_rad(c->goal[i], c->cfg.center[i], c->cfg.direction[i]);
        uint16_t spd = ax12_speed_from_rad_s(fabsf(c->goal_v[i]) * SPEED_GAIN + SPEED_FLOOR);
        uint8_t *d = &g->data[4u * g->n];
        g->ids[g->n] = c->cfg.id[i];
        d[0] = (uint8_t)(pos & 0xFFu);
        d[1] = (uint8_t)(pos >> 8);
        d[2] = (uint8_t)(spd & 0xFFu);
        d[3] = (uint8_t)(spd >> 8);
        g->n++;
    }
}

#define FEEDBACK_REPLY_LEN (AX12_STATUS_OVERHEAD + 8u) /* the longest feedback READ's status */
#define FEEDBACK_READ_LEN  AX12_READ_PACKET_LEN

uint32_t controller_missing_after_us(const controller *c) {
    return SAFETY_MISSING_AFTER_TIMEOUTS * ax12_bus_reply_timeout_us(&c->bus, FEEDBACK_REPLY_LEN);
}

/* The READ of joint i ended without a valid answer: declare the servo missing (silent) or its bus
 * broken (answers only garbage) once the run of failures is long enough. Silence must also have
 * lasted controller_missing_after_us, so a servo is never declared missing faster than the blocking
 * schedule's full deadlines allowed it to answer, although each READ is given up when the tick needs
 * the bus (emulated bus latency allowance: tens of ms; a real bus: well under a tick). */
static void feedback_failed(controller *c, uint8_t i) {
    ax12_servo_stats *st = ax12_bus_servo(&c->bus, c->cfg.id[i]);
    if (st == NULL || st->consecutive_failures < SAFETY_MISSING_AFTER_TIMEOUTS) {
        return;
    }
    bool long_enough = hal_micros() - st->failing_since_us >= controller_missing_after_us(c);
    /* Rejected answers in this run of failures. A servo that sent anything, even garbage, is on
     * the bus: not missing. (Its corrupted answers that come after their READ was given up count
     * as timeouts, so a run of garbage also collects timeouts; seen under QEMU.) */
    uint32_t garbage = st->consecutive_failures - st->consecutive_timeouts;
    if (garbage == 0u && st->consecutive_timeouts >= SAFETY_MISSING_AFTER_TIMEOUTS && long_enough) {
        c->servo_ok[i] = 0;
        controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING, (int8_t)i, 0,
                               (int32_t)st->consecutive_timeouts);
    } else if (garbage > 0u && (st->consecutive_timeouts == 0u || long_enough)) {
        /* it answers, but never with a valid status (corrupted checksums): its feedback is
         * frozen, so stop as for a missing servo (found by tests/test_reliability_bus.py) */
        c->servo_ok[i] = 0;
        controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_BUS_TIMEOUT, (int8_t)i, 0,
                               (int32_t)st->consecutive_failures);
    }
}

/* The valid answer to the READ of joint i. */
static void feedback_store(controller *c, uint8_t i, const uint8_t *d, uint8_t err, bool with_temperature) {
    int8_t dir = c->cfg.direction[i];
    c->position[i] = ax12_position_to_rad((uint16_t)(d[0] | (d[1] << 8)), c->cfg.center[i], dir);
    c->velocity[i] = ax12_speed_to_rad_s((uint16_t)(d[2] | (d[3] << 8)), dir);
    c->load[i] = ax12_load_to_fraction((uint16_t)(d[4] | (d[5] << 8)), dir);
    if (with_temperature) {
        c->voltage[i] = d[6];
        c->temperature[i] = d[7];
    }
    c->error_bits[i] = err;
    int32_t fault = safety_fault_from_servo_error(err);
    if (fault != 0) {
        controller_raise_fault(c, fault, (int8_t)i, err, 0);
    }
}

/* The READ in flight: BRACE_ERR_EMPTY while it waits, else it is over (stored or failed). */
static brace_err feedback_poll(controller *c) {
    uint8_t d[8];
    uint8_t err = 0;
    brace_err r = ax12_bus_read_poll(&c->bus, d, &err);
    if (r == BRACE_OK) {
        feedback_store(c, c->reading, d, err, c->reading_temperature);
    } else if (r != BRACE_ERR_EMPTY) {
        feedback_failed(c, c->reading);
    }
    return r;
}

/* Start the next READ of the round-robin if this tick has a slot and the budget fits it. */
static bool feedback_start_next(controller *c) {
    uint32_t read_us = ax12_bus_transaction_us(&c->bus, FEEDBACK_READ_LEN, FEEDBACK_REPLY_LEN);
    uint8_t n = c->cfg.n;
    while (c->reads_left > 0u && n > 0u) {
        if (hal_micros() + read_us > c->read_window_end_us) {
            c->reads_left = 0; /* never run into the next tick */
            return false;
        }
        c->reads_left--;
        uint8_t i = c->rr_next;
        c->rr_next = (uint8_t)((c->rr_next + 1u) % n);
        if (!c->servo_ok[i]) {
            continue;
        }
        bool with_temperature = (c->reads / n) % TEMP_EVERY == 0u;
        c->reads++;
        brace_err e =
            ax12_bus_read_start(&c->bus, c->cfg.id[i], AX12_ADDR_PRESENT_POSITION, with_temperature ? 8u : 6u);
        if (e != BRACE_OK) {
            c->reads_left = 0; /* level 0 or a HAL error: no feedback this tick */
            return false;
        }
        c->reading = i;
        c->reading_temperature = with_temperature;
        return true;
    }
    return false;
}

void controller_bus_service(controller *c) {
    /* bounded: each pass ends a READ or returns; a tick has at most 8 x JOINTS_MAX slots */
    for (uint32_t k = 0; k <= 8u * JOINTS_MAX; k++) {
        if (ax12_bus_read_pending(&c->bus) && feedback_poll(c) == BRACE_ERR_EMPTY) {
            return; /* its answer is not here yet: come back on the next main-loop iteration */
        }
        if (!feedback_start_next(c)) {
            ax12_bus_idle(&c->bus); /* late answers to given-up READs still prove a servo alive */
            return;
        }
    }
}

uint32_t controller_bus_wait_us(const controller *c, uint32_t max_us) {
    if (!ax12_bus_read_pending(&c->bus)) {
        return max_us;
    }
    uint64_t now = hal_micros();
    uint64_t deadline = c->bus.pending.deadline_us;
    if (deadline <= now) {
        return 0;
    }
    return deadline - now < max_us ? (uint32_t)(deadline - now) : max_us;
}

/* A new tick needs the bus: an answer that came after the last tick's budget is still taken (carried
 * over), a READ still waiting is given up (a missed reply, counted as a timeout). */
static void feedback_end_round(controller *c) {
    if (!ax12_bus_read_pending(&c->bus)) {
        return;
    }
    if (feedback_poll(c) != BRACE_ERR_EMPTY) {
        return;
    }
    (void)ax12_bus_read_abandon(&c->bus);
    feedback_failed(c, c->reading);
}

static void feedback_begin_round(controller *c, uint64_t tick_start_us) {
    c->read_window_end_us = tick_start_us + (uint64_t)c->tick_period_us * CONTROLLER_BUS_BUDGET_PERCENT / 100u;
    c->reads_left = c->feedback == FEEDBACK_FILL ? 8u * c->cfg.n : c->cfg.n;
    controller_bus_service(c);
}

void controller_send_status(controller *c) {
    link_message *m = &c->scratch;
    memset(m, 0, sizeof(*m));
    brace_controller_status_t *s = &m->status;
    s->utime = (int64_t)hal_micros();
    s->state = c->state;
    s->faults = c->faults;
    s->fault_joint = c->fault_joint;
    s->fault_error_bits = c->fault_bits;
    s->torque_on = c->torque_on ? 1u : 0u;
    s->num_joints = (int8_t)c->cfg.n;
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        s->position[i] = c->position[i];
        s->velocity[i] = c->velocity[i];
        s->load[i] = c->load[i];
        s->goal[i] = c->goal[i];
        s->temperature[i] = c->temperature[i];
        s->voltage[i] = c->voltage[i];
        s->error_bits[i] = c->error_bits[i];
        s->servo_ok[i] = c->servo_ok[i];
        ax12_servo_stats *st = ax12_bus_servo(&c->bus, c->cfg.id[i]);
        s->servo_timeouts[i] = st ? (int16_t)(st->timeouts > 32767u ? 32767u : st->timeouts) : 0;
    }
    s->queue_depth = (int16_t)seg_queue_count(&c->queue);
    s->queue_capacity = (int16_t)SEG_QUEUE_CAPACITY;
    s->active_segment = c->have_current ? c->current.segment_id : -1;
    s->segment_progress =
        (c->plan_active && !c->plan_is_stop && c->plan.duration > 0.0f) ? c->plan_t / c->plan.duration : 0.0f;
    s->segments_done = c->segments_done;
    s->last_done_segment = c->last_done_segment;
    const link_rx_counters *rx = &c->link.rx.counters;
    const link_counters *lc = &c->link.counters;
    s->rx_frames = (int32_t)lc->rx_frames;
    s->tx_frames = (int32_t)lc->tx_frames;
    s->rx_crc_errors = (int32_t)rx->crc_errors;
    s->rx_cobs_errors = (int32_t)rx->cobs_errors;
    s->rx_size_errors = (int32_t)(rx->size_errors + rx->flag_errors + lc->rx_decode_errors);
    s->rx_duplicates = (int32_t)lc->rx_duplicates;
    s->rx_out_of_order = (int32_t)lc->rx_out_of_order;
    s->rx_unknown_type = (int32_t)lc->rx_unknown_type;
    s->retransmits = (int32_t)lc->retransmits;
    s->bus_packets = (int32_t)c->bus.counters.packets;
    s->bus_timeouts = (int32_t)c->bus.counters.timeouts;
    s->bus_checksum_errors = (int32_t)c->bus.counters.checksum_errors;
    s->bus_retries = (int32_t)c->bus.counters.retries;
    s->ticks = (int32_t)c->ticks;
    s->tick_overruns = (int32_t)c->overruns;
    s->tick_cycles_max = (int32_t)c->tick_cycles_max;
    s->tick_cycles_last = (int32_t)c->tick_cycles_last;
    s->control_hz = (int16_t)c->cfg.control_hz;
    (void)link_session_send_datagram(&c->link, LINK_TYPE_STATUS, m);
}

void controller_tick(controller *c, uint32_t missed) {
    uint64_t start_us = hal_micros();
    c->ticks++;
    c->overruns += missed;
    /* The tick's compute cost in CPU cycles: motion, goal packet, safety; bus waits and telemetry
     * encoding are I/O and excluded (they are bounded by the bus budget and the link instead). */
    uint32_t cyc0 = hal_cycles();
    advance_motion(c);
    goal_packet g;
    build_goals(c, &g);
    uint32_t cyc1 = hal_cycles();
    feedback_end_round(c);
    if (c->torque_on && g.n > 0) {
        (void)ax12_bus_sync_write(&c->bus, AX12_ADDR_GOAL_POSITION, 4, g.ids, g.data, g.n);
    }
    feedback_begin_round(c, start_us);
    uint32_t cyc2 = hal_cycles();
    if (c->session && !c->watchdog_tripped &&
        safety_watchdog_expired(hal_micros(), c->link.last_rx_us, c->cfg.watchdog_ms)) {
        c->watchdog_tripped = true;
        controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_WATCHDOG, -1, 0, (int32_t)c->cfg.watchdog_ms);
    }
    uint32_t cyc3 = hal_cycles();
    c->tick_cycles_last = (cyc1 - cyc0) + (cyc3 - cyc2);
    if (c->tick_cycles_last > c->tick_cycles_max) {
        c->tick_cycles_max = c->tick_cycles_last;
    }
    if (++c->telemetry_count >= c->telemetry_every) {
        c->telemetry_count = 0;
        if (c->session) {
            controller_send_status(c);
        }
    }
}
