/* The control tick (see control_tick.h), in the order a tick runs: motion, goals, bus, watchdog,
 * telemetry. The feedback READs themselves are feedback.c's; this file raises what they find. */
#include "control_tick.h"

#include <math.h>
#include <string.h>

#include "ax12_table.h"
#include "ax12_units.h"
#include "brace_controller_status_t.h"
#include "faults.h"
#include "hal.h"
#include "safety.h"

/* Moving speed = planned speed x 1.25 + 0.5 rad/s: fast enough that the servo's own speed ramp
 * never lags the plan, slow enough that a goal step is not taken at full speed. */
#define SPEED_GAIN  1.25f
#define SPEED_FLOOR 0.5f

static void advance_motion(controller *c) {
    int8_t bad = -1;
    if (motion_advance(&c->motion, &c->cfg, (float)c->tick.period_us * 1e-6f, &bad) != BRACE_OK) {
        faults_raise(c, BRACE_CONTROLLER_STATUS_T_FAULT_LIMIT, bad, 0, c->motion.current.segment_id);
    }
}

/* The SYNC_WRITE payload for this tick's goals: ids and [position, speed] per servo. */
typedef struct {
    uint8_t n;
    uint8_t ids[SERVOS_MAX];
    uint8_t data[SERVOS_MAX * 4u];
} goal_packet;

/* Every answering servo gets its joint's goal in its own frame; a pair's second servo that was let go
 * gets none. */
static void build_goals(const controller *c, goal_packet *g) {
    const motion *m = &c->motion;
    const joint_config *cfg = &c->cfg;
    g->n = 0;
    for (uint8_t k = 0; k < cfg->n_servos; k++) {
        const uint8_t j = cfg->joint[k];
        if (!c->feedback.servo_ok[k] || (k != j && c->pair_release[j] != PAIR_HELD)) {
            continue;
        }
        uint16_t pos = ax12_position_from_rad(m->goal[j], cfg->center[k], cfg->direction[k]);
        uint16_t spd = ax12_speed_from_rad_s(fabsf(m->goal_v[j]) * SPEED_GAIN + SPEED_FLOOR);
        uint8_t *d = &g->data[4u * g->n];
        g->ids[g->n] = cfg->id[k];
        d[0] = (uint8_t)(pos & 0xFFu);
        d[1] = (uint8_t)(pos >> 8);
        d[2] = (uint8_t)(spd & 0xFFu);
        d[3] = (uint8_t)(spd >> 8);
        g->n++;
    }
}

static void raise_finding(controller *c, const feedback_finding *f) {
    if (f->fault != 0) {
        faults_raise_servo(c, f->fault, f->servo, f->error_bits, f->detail);
    }
}

void control_tick_service_bus(controller *c) {
    /* bounded: each pass ends a READ or returns; a tick has at most 8 x SERVOS_MAX slots */
    for (uint32_t k = 0; k <= 8u * SERVOS_MAX; k++) {
        if (ax12_bus_read_pending(&c->bus)) {
            feedback_finding found;
            brace_err r = feedback_poll(&c->feedback, &c->bus, &c->cfg, &found);
            raise_finding(c, &found);
            if (r == BRACE_ERR_EMPTY) {
                return; /* its answer is not here yet: come back on the next main-loop iteration */
            }
        }
        if (!feedback_start_next(&c->feedback, &c->bus, &c->cfg)) {
            ax12_bus_idle(&c->bus); /* late answers to given-up READs still prove a servo alive */
            return;
        }
    }
}

/* Torque off for the second servos of the pairs that disagreed since the last tick. */
static void release_pairs(controller *c) {
    for (uint8_t j = 0; j < c->cfg.n; j++) {
        if (c->pair_release[j] == PAIR_RELEASE_PENDING) {
            uint8_t err = 0;
            (void)ax12_bus_write_u8(&c->bus, c->cfg.id[c->cfg.pair[j]], AX12_ADDR_TORQUE_ENABLE, 0u, &err);
            c->pair_release[j] = PAIR_RELEASED;
        }
    }
}

/* The bus is the tick's: end the last round, write the goals, start this round's READs. */
static void run_bus(controller *c, const goal_packet *g, uint64_t start_us) {
    feedback_finding found;
    feedback_end_round(&c->feedback, &c->bus, &c->cfg, &found);
    raise_finding(c, &found);
    release_pairs(c);
    if (c->torque_on && g->n > 0) {
        (void)ax12_bus_sync_write(&c->bus, AX12_ADDR_GOAL_POSITION, 4, g->ids, g->data, g->n);
    }
    feedback_begin_round(&c->feedback, &c->cfg, start_us, c->tick.period_us);
    control_tick_service_bus(c);
}

static void check_watchdog(controller *c) {
    controller_host *h = &c->host;
    if (h->session && !h->watchdog_tripped &&
        safety_watchdog_expired(hal_micros(), h->link.last_rx_us, c->cfg.watchdog_ms)) {
        h->watchdog_tripped = true;
        faults_raise(c, BRACE_CONTROLLER_STATUS_T_FAULT_WATCHDOG, -1, 0, (int32_t)c->cfg.watchdog_ms);
    }
}

/* ---- telemetry ------------------------------------------------------------------------------ */

static int16_t servo_timeouts(controller *c, uint8_t k) {
    const ax12_servo_stats *st = ax12_bus_servo(&c->bus, c->cfg.id[k]);
    return st ? (int16_t)(st->timeouts > 32767u ? 32767u : st->timeouts) : 0;
}

/* Per joint: its own servo's feedback; a pair's second servo adds its error bits, timeouts, the
 * hotter temperature, and is ok only if both are. */
static void status_joints(controller *c, brace_controller_status_t *s) {
    const feedback *fb = &c->feedback;
    s->num_joints = (int8_t)c->cfg.n;
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        s->position[i] = fb->position[i];
        s->velocity[i] = fb->velocity[i];
        s->load[i] = fb->load[i];
        s->goal[i] = c->motion.goal[i];
        s->temperature[i] = fb->temperature[i];
        s->voltage[i] = fb->voltage[i];
        s->error_bits[i] = fb->error_bits[i];
        s->servo_ok[i] = fb->servo_ok[i];
        s->servo_timeouts[i] = servo_timeouts(c, i);
    }
    for (uint8_t k = c->cfg.n; k < c->cfg.n_servos; k++) {
        const uint8_t i = c->cfg.joint[k];
        s->error_bits[i] |= fb->error_bits[k];
        s->servo_ok[i] = (uint8_t)(s->servo_ok[i] && fb->servo_ok[k]);
        s->temperature[i] = fb->temperature[k] > s->temperature[i] ? fb->temperature[k] : s->temperature[i];
        const int32_t timeouts = (int32_t)s->servo_timeouts[i] + servo_timeouts(c, k);
        s->servo_timeouts[i] = (int16_t)(timeouts > 32767 ? 32767 : timeouts);
    }
}

static void status_motion(const motion *m, brace_controller_status_t *s) {
    s->state = m->state;
    s->faults = m->faults;
    s->fault_joint = m->fault_joint;
    s->fault_error_bits = m->fault_bits;
    s->queue_depth = (int16_t)seg_queue_count(&m->queue);
    s->queue_capacity = (int16_t)SEG_QUEUE_CAPACITY;
    s->active_segment = m->have_current ? m->current.segment_id : -1;
    s->segment_progress =
        (m->plan_active && !m->plan_is_stop && m->plan.duration > 0.0f) ? m->plan_t / m->plan.duration : 0.0f;
    s->segments_done = m->segments_done;
    s->last_done_segment = m->last_done_segment;
}

static void status_counters(const controller *c, brace_controller_status_t *s) {
    const link_rx_counters *rx = &c->host.link.rx.counters;
    const link_counters *lc = &c->host.link.counters;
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
    s->ticks = (int32_t)c->tick.count;
    s->tick_overruns = (int32_t)c->tick.overruns;
    s->tick_cycles_max = (int32_t)c->tick.cycles_max;
    s->tick_cycles_last = (int32_t)c->tick.cycles_last;
    s->accept_cycles_max = (int32_t)c->tick.accept_cycles_max;
}

void control_tick_send_status(controller *c) {
    link_message *m = &c->host.scratch;
    memset(m, 0, sizeof(*m));
    brace_controller_status_t *s = &m->status;
    s->utime = (int64_t)hal_micros();
    s->torque_on = c->torque_on ? 1u : 0u;
    s->control_hz = (int16_t)c->cfg.control_hz;
    status_motion(&c->motion, s);
    status_joints(c, s);
    status_counters(c, s);
    (void)link_session_send_datagram(&c->host.link, LINK_TYPE_STATUS, m);
}

/* ---- the tick ------------------------------------------------------------------------------- */

void control_tick_run(controller *c, uint32_t missed) {
    controller_ticks *t = &c->tick;
    uint64_t start_us = hal_micros();
    t->count++;
    t->overruns += missed;
    /* The tick's compute cost in CPU cycles: motion, goal packet, safety; bus waits and telemetry
     * encoding are I/O and excluded (they are bounded by the bus budget and the link instead). */
    uint32_t cyc0 = hal_cycles();
    advance_motion(c);
    goal_packet g;
    build_goals(c, &g);
    uint32_t cyc1 = hal_cycles();
    run_bus(c, &g, start_us);
    uint32_t cyc2 = hal_cycles();
    check_watchdog(c);
    uint32_t cyc3 = hal_cycles();
    t->cycles_last = (cyc1 - cyc0) + (cyc3 - cyc2);
    if (t->cycles_last > t->cycles_max) {
        t->cycles_max = t->cycles_last;
    }
    if (++t->telemetry_count >= t->telemetry_every) {
        t->telemetry_count = 0;
        if (c->host.session) {
            control_tick_send_status(c);
        }
    }
}
