/* The controller (see controller.h): the answers it sends, the host's requests (hello, joint
 * configuration, segments, commands: one handler per command_t op), boot, and the main loop. The
 * tick is control_tick.c's; what a request may change in the motion is motion.c's. */
#include "controller.h"

#include <string.h>

#include "ax12_setup.h"
#include "ax12_table.h"
#include "ax12_units.h"
#include "brace_controller_status_t.h"
#include "control_tick.h"
#include "faults.h"
#include "hal.h"

/* ---- answers -------------------------------------------------------------------------------- */

/* The answer to a request; waypoint: a refused segment's index in its motion, -1 otherwise. */
static void reply_waypoint(controller *c, const link_event *ev, int8_t code, int32_t ref, int8_t joint, float value,
                           int16_t waypoint) {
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
    m.link_ack.queue_free = (int16_t)seg_queue_free(&c->motion.queue);
    m.link_ack.waypoint = waypoint;
    outbox_put(&c->host.outbox, LINK_TYPE_LINK_ACK, &m);
}

static void reply(controller *c, const link_event *ev, int8_t code, int32_t ref, int8_t joint, float value) {
    reply_waypoint(c, ev, code, ref, joint, value, -1);
}

static void set_torque(controller *c, bool on) {
    if (on) {
        motion_hold(&c->motion, c->feedback.position, c->cfg.n); /* the servos must not jump to a stale goal */
    }
    for (uint8_t k = 0; k < c->cfg.n_servos; k++) {
        const bool released = k != c->cfg.joint[k] && c->pair_release[c->cfg.joint[k]] != PAIR_HELD;
        if (c->feedback.servo_ok[k] && !(on && released)) {
            uint8_t err = 0;
            (void)ax12_bus_write_u8(&c->bus, c->cfg.id[k], AX12_ADDR_TORQUE_ENABLE, on ? 1u : 0u, &err);
        }
    }
    c->torque_on = on;
}

/* ---- requests ------------------------------------------------------------------------------- */

static void send_hello(controller *c) {
    link_message m;
    memset(&m, 0, sizeof(m));
    brace_hello_t *r = &m.hello;
    r->utime = (int64_t)hal_micros();
    r->role = BRACE_HELLO_T_ROLE_CONTROLLER;
    r->protocol_version = c->host.protocol_version;
    r->firmware_version = (int32_t)BRACE_FW_VERSION;
    r->boot_id = (int32_t)c->host.boot_id;
    link_types_fill_fingerprints(r);
    r->num_joints = (int8_t)c->cfg.n;
    r->num_servos = (int8_t)c->cfg.n_servos;
    for (uint8_t k = 0; k < c->cfg.n_servos; k++) {
        r->servo_id[k] = c->cfg.id[k];
        r->servo_joint[k] = (int8_t)c->cfg.joint[k];
        r->servo_found[k] = c->feedback.servo_found[k];
    }
    r->control_hz = (int16_t)c->cfg.control_hz;
    r->queue_capacity = (int16_t)SEG_QUEUE_CAPACITY;
    (void)link_session_send_hello(&c->host.link, r, hal_micros());
}

static void handle_hello(controller *c) {
    /* A new host session: whatever the old one queued is void and nothing resumes blindly. */
    motion_new_session(&c->motion, &c->cfg, c->feedback.position);
    outbox_clear(&c->host.outbox);
    c->host.session = true;
    c->host.watchdog_tripped = false;
    send_hello(c);
}

static void apply_config(controller *c);
static void raise_missing(controller *c);
static void drain_tx(controller *c);

static void handle_config(controller *c, const link_event *ev, const brace_joint_config_t *m) {
    if (!motion_can_reconfigure(&c->motion)) {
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
    motion_drop_pending(&c->motion);
    /* Setting up the servos blocks the link (about 1 s of bus waits under emulation, several
     * seconds of wall time under QEMU -icount): acknowledge the frames first, so the host has
     * nothing outstanding to declare the link down over, and do not count the deaf time as a
     * silent host. */
    link_session_ack_now(&c->host.link);
    drain_tx(c);
    apply_config(c);
    c->host.link.last_rx_us = hal_micros();
    reply(c, ev, BRACE_LINK_ACK_T_OK, 0, -1, 0.0f);
    /* The new configuration's scan decides which servo is missing: a SERVO_MISSING standing alone
     * from the old one names a joint of that configuration (the boot default's), not of this one. */
    if (c->motion.faults == BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING) {
        motion_clear_faults(&c->motion, c->feedback.position, c->cfg.n);
    }
    raise_missing(c); /* a servo the new configuration names (a pair's second one) may be absent */
}

static void handle_segment(controller *c, const link_event *ev, const brace_segment_t *s) {
    int8_t joint = -1;
    float value = 0.0f;
    /* Timed like the tick: a waypoint motion's checks run here, in the link handler. */
    const uint32_t cyc0 = hal_cycles();
    int8_t code = motion_accept_segment(&c->motion, &c->cfg, s, &joint, &value);
    const uint32_t cycles = hal_cycles() - cyc0;
    if (cycles > c->tick.accept_cycles_max) {
        c->tick.accept_cycles_max = cycles;
    }
    reply_waypoint(c, ev, code, s->segment_id, joint, value, code == BRACE_LINK_ACK_T_OK ? -1 : s->waypoint);
}

/* ---- commands: one handler per command_t op, answered with its link_ack_t code --------------- */

/* LINK.md v2: the telemetry datagram, and the same status reliably (fragmented DATA, ahead of this
 * command's link_ack_t) so that a host can read the counters over a bad line. */
static int8_t command_status(controller *c) {
    control_tick_send_status(c);
    outbox_put(&c->host.outbox, LINK_TYPE_STATUS, &c->host.scratch);
    return BRACE_LINK_ACK_T_OK;
}

static int8_t command_keepalive(controller *c) {
    (void)c;
    return BRACE_LINK_ACK_T_OK;
}

static int8_t command_torque_on(controller *c) {
    if (c->motion.state == BRACE_CONTROLLER_STATUS_T_STATE_ESTOP) {
        return BRACE_LINK_ACK_T_FAULTED;
    }
    set_torque(c, true);
    return BRACE_LINK_ACK_T_OK;
}

static int8_t command_torque_off(controller *c) {
    int8_t code = motion_torque_off(&c->motion);
    if (code == BRACE_LINK_ACK_T_OK) {
        set_torque(c, false);
    }
    return code;
}

static int8_t command_start(controller *c) {
    return motion_start(&c->motion, c->torque_on);
}

static int8_t command_resume(controller *c) {
    return motion_resume(&c->motion);
}

static int8_t command_pause(controller *c) {
    return motion_pause(&c->motion, &c->cfg, c->feedback.position);
}

static int8_t command_stop(controller *c) {
    motion_stop(&c->motion, &c->cfg, c->feedback.position);
    return BRACE_LINK_ACK_T_OK;
}

static int8_t command_estop(controller *c) {
    motion_estop(&c->motion);
    if (c->cfg.estop_mode == BRACE_JOINT_CONFIG_T_ESTOP_TORQUE_OFF) {
        set_torque(c, false);
    } else {
        motion_hold(&c->motion, c->feedback.position, c->cfg.n);
    }
    faults_raise(c, BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP, -1, 0, 0);
    return BRACE_LINK_ACK_T_OK;
}

/* Servo i is given another chance: its failure runs forgotten, PINGed if it was lost. */
static void revive_servo(controller *c, uint8_t i) {
    ax12_servo_stats *st = ax12_bus_servo(&c->bus, c->cfg.id[i]);
    if (st != NULL) {
        st->consecutive_timeouts = 0;
        st->consecutive_failures = 0;
    }
    uint8_t err = 0;
    if (!c->feedback.servo_ok[i] && ax12_bus_ping(&c->bus, c->cfg.id[i], &err) == BRACE_OK) {
        c->feedback.servo_ok[i] = 1;
    }
    /* Alarm Shutdown dropped the torque limit to 0: only this command restores it. */
    if (c->feedback.servo_ok[i]) {
        (void)ax12_bus_write_u16(&c->bus, c->cfg.id[i], AX12_ADDR_TORQUE_LIMIT, AX12_POSITION_MAX, &err);
    }
    c->feedback.error_bits[i] = 0;
    c->feedback.read_us[i] = 0; /* a pair is compared again only once both have answered anew */
    const uint8_t j = c->cfg.joint[i];
    if (i != j && c->pair_release[j] != PAIR_HELD) {
        c->pair_release[j] = PAIR_HELD; /* a second servo that was let go takes its joint's goals again */
        if (c->torque_on && c->feedback.servo_ok[i]) {
            (void)ax12_bus_write_u8(&c->bus, c->cfg.id[i], AX12_ADDR_TORQUE_ENABLE, 1u, &err);
        }
    }
}

static int8_t command_clear_faults(controller *c) {
    if (motion_moving(&c->motion)) {
        return BRACE_LINK_ACK_T_BAD_STATE; /* let the stop finish first */
    }
    for (uint8_t k = 0; k < c->cfg.n_servos; k++) {
        revive_servo(c, k);
    }
    c->host.watchdog_tripped = false;
    motion_clear_faults(&c->motion, c->feedback.position, c->cfg.n);
    return BRACE_LINK_ACK_T_OK;
}

static int8_t command_flush_queue(controller *c) {
    motion_flush_queue(&c->motion);
    return BRACE_LINK_ACK_T_OK;
}

static int8_t (*const command_handlers[])(controller *c) = {
    [BRACE_COMMAND_T_STATUS] = command_status,
    [BRACE_COMMAND_T_TORQUE_ON] = command_torque_on,
    [BRACE_COMMAND_T_TORQUE_OFF] = command_torque_off,
    [BRACE_COMMAND_T_START] = command_start,
    [BRACE_COMMAND_T_PAUSE] = command_pause,
    [BRACE_COMMAND_T_RESUME] = command_resume,
    [BRACE_COMMAND_T_STOP] = command_stop,
    [BRACE_COMMAND_T_ESTOP] = command_estop,
    [BRACE_COMMAND_T_CLEAR_FAULTS] = command_clear_faults,
    [BRACE_COMMAND_T_FLUSH_QUEUE] = command_flush_queue,
    [BRACE_COMMAND_T_KEEPALIVE] = command_keepalive,
};
#define COMMAND_COUNT (sizeof command_handlers / sizeof command_handlers[0])

static void handle_command(controller *c, const link_event *ev, const brace_command_t *cmd) {
    int8_t code = BRACE_LINK_ACK_T_BAD_MESSAGE; /* an op this firmware does not know */
    if (cmd->op >= 0 && (size_t)cmd->op < COMMAND_COUNT && command_handlers[cmd->op] != NULL) {
        code = command_handlers[cmd->op](c);
    }
    reply(c, ev, code, cmd->op, -1, 0.0f);
}

/* LINK.md: an in-order DATA frame whose payload does not decode was consumed by the transport and
 * is answered UNKNOWN_TYPE or BAD_MESSAGE, so the host need not time out. Datagrams get no answer. */
static void handle_bad_message(controller *c, const link_event *ev) {
    if ((ev->flags & LINK_FLAG_DATA) != 0u) {
        const int8_t code =
            ev->error == BRACE_ERR_UNKNOWN_TYPE ? BRACE_LINK_ACK_T_UNKNOWN_TYPE : BRACE_LINK_ACK_T_BAD_MESSAGE;
        reply(c, ev, code, 0, -1, 0.0f);
    }
}

static void on_link_event(void *ctx, const link_event *ev) {
    controller *c = (controller *)ctx;
    if (ev->kind == LINK_EVENT_BAD_MESSAGE) {
        handle_bad_message(c, ev);
        return;
    }
    if (ev->kind != LINK_EVENT_MESSAGE) {
        return; /* LINK_DOWN: the watchdog takes care of motion */
    }
    switch (ev->type) {
        case LINK_TYPE_HELLO:
            if (ev->msg->hello.role == BRACE_HELLO_T_ROLE_HOST) {
                handle_hello(c);
            }
            break;
        case LINK_TYPE_JOINT_CONFIG:
            handle_config(c, ev, &ev->msg->joint_config);
            break;
        case LINK_TYPE_SEGMENT:
            handle_segment(c, ev, &ev->msg->segment);
            break;
        case LINK_TYPE_COMMAND:
            handle_command(c, ev, &ev->msg->command);
            break;
        default:
            reply(c, ev, BRACE_LINK_ACK_T_UNKNOWN_TYPE, 0, -1, 0.0f);
            break;
    }
}

/* ---- boot and main loop --------------------------------------------------------------------- */

/* PING every configured servo (both of a pair); set up the EEPROM of those that answer where it
 * differs, angle limits from their joint's. A servo that does not answer may be set up already with
 * a short return delay and status level 0..1. */
static void scan_and_set_up(controller *c) {
    const joint_config *cfg = &c->cfg;
    for (uint8_t i = 0; i < cfg->n_servos; i++) {
        uint8_t err = 0;
        c->feedback.servo_found[i] = ax12_bus_ping(&c->bus, cfg->id[i], &err) == BRACE_OK ? 1u : 0u;
        if (!c->feedback.servo_found[i]) {
            continue;
        }
        const uint8_t j = cfg->joint[i];
        uint16_t a = ax12_position_from_rad(cfg->min_position[j], cfg->center[i], cfg->direction[i]);
        uint16_t b = ax12_position_from_rad(cfg->max_position[j], cfg->center[i], cfg->direction[i]);
        uint16_t cw = a < b ? a : b, ccw = a < b ? b : a;
        if (!ax12_setup_matches(&c->bus, cfg->id[i], cfg->return_delay, cfg->status_return_level, cw, ccw)) {
            (void)ax12_setup_servo(&c->bus, cfg->id[i], cfg->return_delay, cfg->status_return_level, cw, ccw);
        }
    }
}

/* The joint configuration in force: bus, servos, positions, tick rate. */
static void apply_config(controller *c) {
    joint_config *cfg = &c->cfg;
    ax12_bus_init(&c->bus, hal_bus_baud(), AX12_BUS_MAX_RETURN_DELAY_US, CONTROLLER_BUS_RETRIES, cfg->id,
                  cfg->n_servos);
    memset(c->pair_release, PAIR_HELD, sizeof c->pair_release);
    c->bus.margin_us += hal_bus_latency_us();
    scan_and_set_up(c);
    c->bus.return_delay_us = (uint32_t)cfg->return_delay * AX12_RETURN_DELAY_US_PER_UNIT;
    c->bus.status_return_level = cfg->status_return_level;
    feedback_read_positions(&c->feedback, &c->bus, cfg);
    motion_hold(&c->motion, c->feedback.position, cfg->n);
    c->tick.period_us = 1000000u / cfg->control_hz;
    c->tick.telemetry_every = cfg->control_hz / (cfg->telemetry_hz ? cfg->telemetry_hz : 1u);
    if (c->tick.telemetry_every == 0) {
        c->tick.telemetry_every = 1;
    }
    (void)hal_tick_start(cfg->control_hz);
}

/* The first configured servo the scan did not find is reported missing (the hello lists them all). */
static void raise_missing(controller *c) {
    for (uint8_t k = 0; k < c->cfg.n_servos; k++) {
        if (!c->feedback.servo_found[k]) {
            faults_raise_servo(c, BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING, k, 0, 0);
            return;
        }
    }
}

void controller_init(controller *c, uint32_t boot_id, feedback_mode mode) {
    memset(c, 0, sizeof(*c));
    c->host.boot_id = boot_id;
    c->host.protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
    c->feedback.mode = mode;
    motion_init(&c->motion);
    joint_config_default(&c->cfg);
    link_session_init(&c->host.link, false, CONTROLLER_RTO_US);
    apply_config(c);
    c->motion.state = BRACE_CONTROLLER_STATUS_T_STATE_IDLE; /* booted */
    raise_missing(c);
}

static void drain_tx(controller *c) {
    for (int i = 0; i < 4; i++) {
        const uint8_t *p = NULL;
        size_t len = link_session_tx_peek(&c->host.link, &p);
        if (len == 0) {
            return;
        }
        size_t w = hal_link_write(p, len);
        link_session_tx_consume(&c->host.link, w);
        if (w < len) {
            return;
        }
    }
}

void controller_step(controller *c) {
    link_session *link = &c->host.link;
    uint8_t buf[256];
    for (int i = 0; i < 8; i++) {
        size_t n = hal_link_read(buf, sizeof(buf));
        if (n == 0) {
            break;
        }
        link_session_receive(link, buf, n, hal_micros(), on_link_event, c);
    }
    link_session_poll(link, hal_micros(), on_link_event, c);
    control_tick_service_bus(c); /* feedback READs in flight: never waits */
    uint32_t missed = 0;
    if (hal_tick_take(&missed)) {
        control_tick_run(c, missed);
    }
    outbox_flush(&c->host.outbox, link);
    drain_tx(c);
    const uint8_t *p = NULL;
    bool busy = link_session_tx_peek(link, &p) > 0 || c->host.outbox.count > 0;
    hal_wait(feedback_wait_us(&c->bus, busy ? 100u : 1000u));
}
