/* Controller: boot, the host's requests and their answers, the motion state machine. The control
 * tick itself (motion evaluation, bus schedule, safety, telemetry) is in control_tick.c. */
#include "controller.h"

#include <math.h>
#include <string.h>

#include "ax12_setup.h"
#include "ax12_table.h"
#include "ax12_units.h"
#include "brace_controller_status_t.h"
#include "hal.h"
#include "safety.h"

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

/* ---- reliable output ------------------------------------------------------------------------ */

static void outbox_put(controller *c, link_type type, const link_message *msg) {
    if (c->out_count >= CONTROLLER_OUTBOX) {
        c->outbox_overflows++;
        return;
    }
    outbox_item *it = &c->outbox[(c->out_head + c->out_count) % CONTROLLER_OUTBOX];
    it->type = type;
    it->msg = *msg;
    c->out_count++;
}

static void outbox_flush(controller *c) {
    while (c->out_count > 0 && link_session_can_send(&c->link, c->outbox[c->out_head].type)) {
        outbox_item *it = &c->outbox[c->out_head];
        if (link_session_send(&c->link, it->type, &it->msg, hal_micros(), NULL) != BRACE_OK) {
            break;
        }
        c->out_head = (uint8_t)((c->out_head + 1u) % CONTROLLER_OUTBOX);
        c->out_count--;
    }
}

static void reply(controller *c, const link_event *ev, int8_t code, int32_t ref, int8_t joint, float value) {
    link_message m;
    memset(&m, 0, sizeof(m));
    m.link_ack.utime = (int64_t)hal_micros();
    m.link_ack.request_seq = (int8_t)ev->seq;
    /* an undecodable message (LINK_EVENT_BAD_MESSAGE) has no type: name what its payload claimed */
    m.link_ack.request_type = ev->type < LINK_TYPE_COUNT ? link_type_fingerprint(ev->type) : ev->fingerprint;
    m.link_ack.ref = ref;
    m.link_ack.code = code;
    m.link_ack.joint = joint;
    m.link_ack.value = value;
    m.link_ack.queue_free = (int16_t)seg_queue_free(&c->queue);
    outbox_put(c, LINK_TYPE_LINK_ACK, &m);
}

/* ---- motion state machine ------------------------------------------------------------------- */

static bool moving(const controller *c) {
    return c->plan_active;
}

static void hold_position(controller *c) {
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        c->goal[i] = c->position[i];
        c->goal_v[i] = 0.0f;
        c->goal_a[i] = 0.0f;
    }
}

static void drop_pending_motion(controller *c) {
    seg_queue_clear(&c->queue);
    c->have_current = false;
    c->any_accepted = false;
}

void controller_start_stop(controller *c, int8_t next_state) {
    if (!moving(c)) {
        c->state = next_state;
        return;
    }
    if (traj_plan_stop(&c->cfg.limits, c->goal, c->goal_v, c->goal_a, &c->plan) != BRACE_OK) {
        /* cannot happen with a valid config; hold where we are rather than keep moving */
        c->plan_active = false;
        hold_position(c);
        c->state = next_state;
        return;
    }
    c->plan_active = true;
    c->plan_is_stop = true;
    c->plan_t = 0.0f;
    c->stop_next_state = next_state;
    c->state = ST_STOPPING;
}

void controller_raise_fault(controller *c, int32_t fault, int8_t joint, uint8_t bits, int32_t detail) {
    if ((c->faults & fault) != 0) {
        return; /* already reported; the status keeps showing it */
    }
    c->faults |= fault;
    if (c->fault_joint < 0) {
        c->fault_joint = joint;
        c->fault_bits = bits;
    }
    link_message m;
    memset(&m, 0, sizeof(m));
    m.fault.utime = (int64_t)hal_micros();
    m.fault.fault = fault;
    m.fault.joint = joint;
    m.fault.servo_id = (joint >= 0 && (uint8_t)joint < c->cfg.n) ? c->cfg.id[joint] : 0;
    m.fault.error_bits = bits;
    m.fault.detail = detail;
    outbox_put(c, LINK_TYPE_FAULT, &m);
    drop_pending_motion(c);
    if (c->state == ST_ESTOP) {
        return;
    }
    if (moving(c) && !(c->plan_is_stop && c->stop_next_state == ST_FAULT)) {
        controller_start_stop(c, ST_FAULT);
    } else if (!moving(c)) {
        c->state = ST_FAULT;
    } else {
        c->stop_next_state = ST_FAULT;
    }
}

static void set_torque(controller *c, bool on) {
    if (on) {
        hold_position(c); /* the servos must not jump to a stale goal */
    }
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        if (c->servo_ok[i]) {
            uint8_t err = 0;
            (void)ax12_bus_write_u8(&c->bus, c->cfg.id[i], AX12_ADDR_TORQUE_ENABLE, on ? 1u : 0u, &err);
        }
    }
    c->torque_on = on;
}

/* ---- requests ------------------------------------------------------------------------------- */

static void handle_hello(controller *c, const brace_hello_t *h) {
    (void)h;
    /* A new host session: whatever the old one queued is void and nothing resumes blindly. */
    drop_pending_motion(c);
    c->out_count = 0;
    if (moving(c) && !c->plan_is_stop) {
        controller_start_stop(c, c->faults ? ST_FAULT : ST_IDLE);
    } else if (c->state == ST_RUNNING || c->state == ST_PAUSED) {
        c->state = ST_IDLE;
    }
    c->session = true;
    c->watchdog_tripped = false;
    link_message m;
    memset(&m, 0, sizeof(m));
    brace_hello_t *r = &m.hello;
    r->utime = (int64_t)hal_micros();
    r->role = BRACE_HELLO_T_ROLE_CONTROLLER;
    r->protocol_version = c->protocol_version;
    r->firmware_version = (int32_t)BRACE_FW_VERSION;
    r->boot_id = (int32_t)c->boot_id;
    link_types_fill_fingerprints(r);
    r->num_joints = (int8_t)c->cfg.n;
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        r->servo_id[i] = c->cfg.id[i];
        r->servo_found[i] = c->servo_found[i];
    }
    r->control_hz = (int16_t)c->cfg.control_hz;
    r->queue_capacity = (int16_t)SEG_QUEUE_CAPACITY;
    (void)link_session_send_hello(&c->link, r, hal_micros());
}

static void handle_config(controller *c, const link_event *ev, const brace_joint_config_t *m) {
    if (moving(c) || c->state == ST_RUNNING || c->state == ST_PAUSED) {
        reply(c, ev, BRACE_LINK_ACK_T_BAD_STATE, 0, -1, 0.0f);
        return;
    }
    int8_t bad = -1;
    joint_config next = c->cfg;
    if (joint_config_from_msg(&next, m, &bad) != BRACE_OK) {
        reply(c, ev, BRACE_LINK_ACK_T_BAD_LIMITS, 0, bad, 0.0f);
        return;
    }
    c->cfg = next;
    drop_pending_motion(c);
    controller_apply_config(c);
    reply(c, ev, BRACE_LINK_ACK_T_OK, 0, -1, 0.0f);
}

static void handle_segment(controller *c, const link_event *ev, const brace_segment_t *s) {
    int32_t id = s->segment_id;
    if (c->faults != 0 || c->state == ST_ESTOP) {
        reply(c, ev, BRACE_LINK_ACK_T_FAULTED, id, c->fault_joint, 0.0f);
        return;
    }
    if (s->num_joints != (int8_t)c->cfg.n) {
        reply(c, ev, BRACE_LINK_ACK_T_BAD_MESSAGE, id, -1, (float)s->num_joints);
        return;
    }
    if (c->any_accepted) {
        int32_t delta = (int32_t)((uint32_t)id - (uint32_t)c->last_accepted_segment);
        if (delta <= 0) {
            reply(c, ev, BRACE_LINK_ACK_T_DUPLICATE, id, -1, 0.0f);
            return;
        }
        if (delta != 1) {
            reply(c, ev, BRACE_LINK_ACK_T_BAD_MESSAGE, id, -1, (float)delta);
            return;
        }
    }
    float bad_value = 0.0f;
    int8_t bad = safety_check_targets(&c->cfg, s->position, c->cfg.n, &bad_value);
    if (bad >= 0) {
        reply(c, ev, BRACE_LINK_ACK_T_JOINT_LIMIT, id, bad, bad_value);
        return;
    }
    traj_limits lim;
    if (safety_segment_limits(&c->cfg, s, &lim, &bad) != BRACE_OK || !isfinite(s->min_duration) ||
        s->min_duration < 0.0f || s->min_duration > MAX_MIN_DURATION_S) {
        reply(c, ev, BRACE_LINK_ACK_T_BAD_LIMITS, id, bad, s->min_duration);
        return;
    }
    /* Requested limits may be tiny (a denormal acceleration passes the checks above): refuse a
     * segment that could not cross its joint's whole range within MAX_MIN_DURATION_S, so every plan
     * it gets is short and finite (found by fuzz/fuzz_controller.c). */
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        float t =
            traj_min_time_1d(c->cfg.max_position[i] - c->cfg.min_position[i], lim.vmax[i], lim.amax[i], lim.jmax[i]);
        if (!isfinite(t) || t > MAX_MIN_DURATION_S) {
            reply(c, ev, BRACE_LINK_ACK_T_BAD_LIMITS, id, (int8_t)i, t);
            return;
        }
    }
    if (seg_queue_push(&c->queue, s) != BRACE_OK) {
        reply(c, ev, BRACE_LINK_ACK_T_QUEUE_FULL, id, -1, 0.0f);
        return;
    }
    c->any_accepted = true;
    c->last_accepted_segment = id;
    reply(c, ev, BRACE_LINK_ACK_T_OK, id, -1, 0.0f);
}

static void begin_segment(controller *c) {
    brace_segment_t *s = &c->current;
    int8_t bad = -1;
    if (safety_segment_limits(&c->cfg, s, &c->current_limits, &bad) != BRACE_OK ||
        traj_plan_rest_to_rest(&c->current_limits, c->goal, s->position, s->min_duration, &c->plan) != BRACE_OK) {
        controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_LIMIT, bad, 0, s->segment_id);
        return;
    }
    c->plan_active = true;
    c->plan_is_stop = false;
    c->plan_t = 0.0f;
}

void controller_next_segment(controller *c) {
    if (c->have_current) {
        begin_segment(c); /* resumed after a pause: re-plan from where we stopped */
        return;
    }
    if (seg_queue_pop(&c->queue, &c->current) == BRACE_OK) {
        c->have_current = true;
        begin_segment(c);
    }
}

static int8_t handle_command_op(controller *c, int8_t op) {
    switch (op) {
        case BRACE_COMMAND_T_STATUS:
            /* LINK.md v2: the telemetry datagram, and the same status reliably (fragmented DATA, ahead
         * of this command's link_ack_t) so that a host can read the counters over a bad line. */
            controller_send_status(c);
            outbox_put(c, LINK_TYPE_STATUS, &c->scratch);
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_KEEPALIVE:
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_TORQUE_ON:
            if (c->state == ST_ESTOP) {
                return BRACE_LINK_ACK_T_FAULTED;
            }
            set_torque(c, true);
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_TORQUE_OFF:
            if (moving(c) && !c->plan_is_stop) {
                return BRACE_LINK_ACK_T_BAD_STATE;
            }
            set_torque(c, false);
            c->plan_active = false;
            if (c->state == ST_RUNNING || c->state == ST_PAUSED || c->state == ST_STOPPING) {
                c->state = c->faults ? ST_FAULT : ST_IDLE;
            }
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_START:
            if (c->faults != 0 || c->state == ST_ESTOP) {
                return BRACE_LINK_ACK_T_FAULTED;
            }
            if (!c->torque_on || c->state == ST_STOPPING) {
                return BRACE_LINK_ACK_T_BAD_STATE;
            }
            c->state = ST_RUNNING; /* from IDLE, or PAUSED (same as RESUME) */
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_RESUME:
            if (c->state != ST_PAUSED) {
                return BRACE_LINK_ACK_T_BAD_STATE;
            }
            c->state = ST_RUNNING;
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_PAUSE:
            if (c->state != ST_RUNNING) {
                return BRACE_LINK_ACK_T_BAD_STATE;
            }
            controller_start_stop(c, ST_PAUSED);
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_STOP:
            drop_pending_motion(c);
            if (c->state == ST_FAULT || c->state == ST_ESTOP) {
                return BRACE_LINK_ACK_T_OK;
            }
            if (moving(c) && !c->plan_is_stop) {
                controller_start_stop(c, ST_IDLE);
            } else if (moving(c)) {
                c->stop_next_state = c->faults ? ST_FAULT : ST_IDLE;
            } else {
                c->state = ST_IDLE;
            }
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_ESTOP:
            drop_pending_motion(c);
            c->plan_active = false;
            if (c->cfg.estop_mode == BRACE_JOINT_CONFIG_T_ESTOP_TORQUE_OFF) {
                set_torque(c, false);
            } else {
                hold_position(c);
            }
            controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP, -1, 0, 0);
            c->state = ST_ESTOP;
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_CLEAR_FAULTS:
            if (moving(c)) {
                return BRACE_LINK_ACK_T_BAD_STATE; /* let the stop finish first */
            }
            for (uint8_t i = 0; i < c->cfg.n; i++) {
                ax12_servo_stats *st = ax12_bus_servo(&c->bus, c->cfg.id[i]);
                if (st != NULL) {
                    st->consecutive_timeouts = 0;
                    st->consecutive_failures = 0;
                }
                uint8_t err = 0;
                if (!c->servo_ok[i] && ax12_bus_ping(&c->bus, c->cfg.id[i], &err) == BRACE_OK) {
                    c->servo_ok[i] = 1;
                }
                /* Alarm Shutdown dropped the torque limit to 0: only this command restores it. */
                if (c->servo_ok[i]) {
                    (void)ax12_bus_write_u16(&c->bus, c->cfg.id[i], AX12_ADDR_TORQUE_LIMIT, AX12_POSITION_MAX, &err);
                }
                c->error_bits[i] = 0;
            }
            c->faults = 0;
            c->fault_joint = -1;
            c->fault_bits = 0;
            c->watchdog_tripped = false;
            hold_position(c);
            c->state = ST_IDLE;
            return BRACE_LINK_ACK_T_OK;
        case BRACE_COMMAND_T_FLUSH_QUEUE:
            seg_queue_clear(&c->queue);
            c->any_accepted = false;
            return BRACE_LINK_ACK_T_OK;
        default:
            return BRACE_LINK_ACK_T_BAD_MESSAGE;
    }
}

static void on_link_event(void *ctx, const link_event *ev) {
    controller *c = (controller *)ctx;
    if (ev->kind == LINK_EVENT_BAD_MESSAGE) {
        /* LINK.md: an in-order DATA frame whose payload does not decode was consumed by the transport
         * and is answered UNKNOWN_TYPE or BAD_MESSAGE (it was silently dropped before, leaving the
         * host to time out; found by tests/test_reliability_bad_input.py). Datagrams get no answer. */
        if ((ev->flags & LINK_FLAG_DATA) != 0u) {
            const int8_t code =
                ev->error == BRACE_ERR_UNKNOWN_TYPE ? BRACE_LINK_ACK_T_UNKNOWN_TYPE : BRACE_LINK_ACK_T_BAD_MESSAGE;
            reply(c, ev, code, 0, -1, 0.0f);
        }
        return;
    }
    if (ev->kind != LINK_EVENT_MESSAGE) {
        return; /* LINK_DOWN: the watchdog takes care of motion */
    }
    switch (ev->type) {
        case LINK_TYPE_HELLO:
            if (ev->msg->hello.role == BRACE_HELLO_T_ROLE_HOST) {
                handle_hello(c, &ev->msg->hello);
            }
            break;
        case LINK_TYPE_JOINT_CONFIG:
            handle_config(c, ev, &ev->msg->joint_config);
            break;
        case LINK_TYPE_SEGMENT:
            handle_segment(c, ev, &ev->msg->segment);
            break;
        case LINK_TYPE_COMMAND: {
            int8_t code = handle_command_op(c, ev->msg->command.op);
            reply(c, ev, code, ev->msg->command.op, -1, 0.0f);
            break;
        }
        default:
            reply(c, ev, BRACE_LINK_ACK_T_UNKNOWN_TYPE, 0, -1, 0.0f);
            break;
    }
}

/* ---- boot and main loop --------------------------------------------------------------------- */

void controller_apply_config(controller *c) {
    joint_config *cfg = &c->cfg;
    ax12_bus_init(&c->bus, hal_bus_baud(), AX12_BUS_MAX_RETURN_DELAY_US, CONTROLLER_BUS_RETRIES, cfg->id, cfg->n);
    c->bus.margin_us += hal_bus_latency_us();
    for (uint8_t i = 0; i < cfg->n; i++) {
        uint8_t err = 0;
        c->servo_found[i] = ax12_bus_ping(&c->bus, cfg->id[i], &err) == BRACE_OK ? 1u : 0u;
        if (!c->servo_found[i]) {
            /* perhaps already configured with a short return delay and status level 0..1 */
            continue;
        }
        uint16_t a = ax12_position_from_rad(cfg->min_position[i], cfg->center[i], cfg->direction[i]);
        uint16_t b = ax12_position_from_rad(cfg->max_position[i], cfg->center[i], cfg->direction[i]);
        uint16_t cw = a < b ? a : b, ccw = a < b ? b : a;
        if (!ax12_setup_matches(&c->bus, cfg->id[i], cfg->return_delay, cfg->status_return_level, cw, ccw)) {
            (void)ax12_setup_servo(&c->bus, cfg->id[i], cfg->return_delay, cfg->status_return_level, cw, ccw);
        }
    }
    c->bus.return_delay_us = (uint32_t)cfg->return_delay * AX12_RETURN_DELAY_US_PER_UNIT;
    c->bus.status_return_level = cfg->status_return_level;
    for (uint8_t i = 0; i < cfg->n; i++) {
        uint8_t d[2], err = 0;
        c->servo_ok[i] = c->servo_found[i];
        if (c->servo_ok[i] && ax12_bus_read(&c->bus, cfg->id[i], AX12_ADDR_PRESENT_POSITION, 2, d, &err) == BRACE_OK) {
            c->position[i] = ax12_position_to_rad((uint16_t)(d[0] | (d[1] << 8)), cfg->center[i], cfg->direction[i]);
        }
    }
    hold_position(c);
    c->tick_period_us = 1000000u / cfg->control_hz;
    c->telemetry_every = cfg->control_hz / (cfg->telemetry_hz ? cfg->telemetry_hz : 1u);
    if (c->telemetry_every == 0) {
        c->telemetry_every = 1;
    }
    (void)hal_tick_start(cfg->control_hz);
}

void controller_init(controller *c, uint32_t boot_id, feedback_mode feedback) {
    memset(c, 0, sizeof(*c));
    c->boot_id = boot_id;
    c->feedback = feedback;
    c->protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
    c->fault_joint = -1;
    c->last_done_segment = -1;
    c->state = ST_BOOT;
    joint_config_default(&c->cfg);
    link_session_init(&c->link, false, CONTROLLER_RTO_US);
    seg_queue_init(&c->queue);
    controller_apply_config(c);
    c->state = ST_IDLE;
    for (uint8_t i = 0; i < c->cfg.n; i++) {
        if (!c->servo_found[i]) {
            controller_raise_fault(c, BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING, (int8_t)i, 0, 0);
            break;
        }
    }
}

static void drain_tx(controller *c) {
    for (int i = 0; i < 4; i++) {
        const uint8_t *p = NULL;
        size_t len = link_session_tx_peek(&c->link, &p);
        if (len == 0) {
            return;
        }
        size_t w = hal_link_write(p, len);
        link_session_tx_consume(&c->link, w);
        if (w < len) {
            return;
        }
    }
}

void controller_step(controller *c) {
    uint8_t buf[256];
    for (int i = 0; i < 8; i++) {
        size_t n = hal_link_read(buf, sizeof(buf));
        if (n == 0) {
            break;
        }
        link_session_receive(&c->link, buf, n, hal_micros(), on_link_event, c);
    }
    link_session_poll(&c->link, hal_micros(), on_link_event, c);
    controller_bus_service(c); /* feedback READs in flight: never waits */
    uint32_t missed = 0;
    if (hal_tick_take(&missed)) {
        controller_tick(c, missed);
    }
    outbox_flush(c);
    drain_tx(c);
    const uint8_t *p = NULL;
    hal_wait(controller_bus_wait_us(c, link_session_tx_peek(&c->link, &p) > 0 || c->out_count > 0 ? 100u : 1000u));
}
