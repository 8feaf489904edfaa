/* AX-12 bus transactions over the half-duplex HAL (see ax12_bus.h). */
#include "ax12_bus.h"

#include <string.h>

#include "hal.h"

#define BITS_PER_BYTE 10u /* start + 8 data + stop */
#define US_PER_S      1000000u
#define RX_CHUNK      32u

typedef struct {
    const uint8_t *tx;
    size_t tx_len;
    uint8_t id;
    uint8_t expect_params;
    ax12_wait mode;
} transaction;

void ax12_bus_init(ax12_bus *bus, uint32_t baud, uint32_t return_delay_us, uint8_t max_retries, const uint8_t *ids,
                   uint8_t n_ids) {
    memset(bus, 0, sizeof *bus);
    bus->baud = baud != 0u ? baud : hal_bus_baud();
    bus->return_delay_us = return_delay_us;
    bus->margin_us = AX12_BUS_DEFAULT_MARGIN_US;
    bus->max_retries = max_retries;
    bus->status_return_level = AX12_SRL_ALL;
    uint8_t n = n_ids < AX12_BUS_MAX_SERVOS ? n_ids : (uint8_t)AX12_BUS_MAX_SERVOS;
    for (uint8_t i = 0; ids != NULL && i < n; i++) {
        bus->servo[i].id = ids[i];
    }
    bus->n_servos = ids != NULL ? n : 0u;
    ax12_parser_reset(&bus->parser);
}

static uint32_t wire_us(const ax12_bus *bus, size_t n_bytes) {
    uint32_t baud = bus->baud != 0u ? bus->baud : hal_bus_baud();
    if (baud == 0u) {
        baud = 1u;
    }
    uint64_t bits_us = (uint64_t)n_bytes * BITS_PER_BYTE * US_PER_S;
    uint64_t us = (bits_us + baud - 1u) / baud;
    return us > UINT32_MAX ? UINT32_MAX : (uint32_t)us;
}

uint32_t ax12_bus_reply_timeout_us(const ax12_bus *bus, size_t reply_len) {
    return wire_us(bus, reply_len) + bus->return_delay_us + bus->margin_us;
}

uint32_t ax12_bus_transaction_us(const ax12_bus *bus, size_t tx_len, size_t rx_len) {
    uint32_t us = wire_us(bus, tx_len);
    if (rx_len > 0) {
        us += bus->return_delay_us + wire_us(bus, rx_len);
    }
    return us;
}

ax12_servo_stats *ax12_bus_servo(ax12_bus *bus, uint8_t id) {
    for (uint8_t i = 0; i < bus->n_servos && i < AX12_BUS_MAX_SERVOS; i++) {
        if (bus->servo[i].id == id) {
            return &bus->servo[i];
        }
    }
    return NULL;
}

/* A status packet that is byte for byte our own instruction: the single-wire echo. */
static bool is_echo(const ax12_status *st, const transaction *t) {
    return t->tx_len == (size_t)st->n_params + 6u && st->id == t->tx[2] && st->error == t->tx[4] &&
           memcmp(st->params, t->tx + 5, st->n_params) == 0;
}

static void count_rejected(ax12_bus *bus, ax12_servo_stats *servo, brace_err why) {
    if (why == BRACE_ERR_CHECKSUM) {
        bus->counters.checksum_errors++;
        if (servo != NULL) {
            servo->checksum_errors++;
        }
    } else {
        bus->counters.bad_packets++;
    }
}

/* Where a wait for one status stands. */
typedef struct {
    bool first_packet;
    bool echo_seen;
    brace_err failure; /* last rejected packet, BRACE_ERR_TIMEOUT while none */
} wait_state;

static void wait_begin(wait_state *w) {
    w->first_packet = true;
    w->echo_seen = false;
    w->failure = BRACE_ERR_TIMEOUT;
}

static void record_status(ax12_bus *bus, ax12_servo_stats *servo, const ax12_status *st);

/* A valid status from a servo we are not waiting for: the answer to its given-up READ, if it came
 * within that READ's deadline (then the servo is alive), else stale. */
static void note_late(ax12_bus *bus, const ax12_status *st) {
    ax12_servo_stats *servo = ax12_bus_servo(bus, st->id);
    if (servo == NULL || servo->late_until_us == 0u || servo->late_len != st->n_params) {
        return;
    }
    if (hal_micros() <= servo->late_until_us) {
        servo->late_answers++;
        bus->counters.late_answers++;
        record_status(bus, servo, st);
    }
    servo->late_until_us = 0;
}

/* Feed the bytes that have arrived (never waits). BRACE_OK with *st filled when the status of t->id
 * is complete, BRACE_ERR_EMPTY when it is not (yet). Rejected packets are counted and remembered
 * in w->failure; other IDs, noise and the echo are skipped. */
static brace_err take_arrived(ax12_bus *bus, const transaction *t, ax12_servo_stats *servo, ax12_status *st,
                              wait_state *w) {
    /* bounded: the longest packet plus echo and noise fits in a few chunks; more waits for the next call */
    for (uint32_t chunk = 0; chunk < 2u * AX12_MAX_PACKET / RX_CHUNK + 2u; chunk++) {
        uint8_t buf[RX_CHUNK];
        size_t n = hal_bus_read(buf, sizeof buf);
        if (n == 0) {
            return BRACE_ERR_EMPTY;
        }
        for (size_t i = 0; i < n; i++) {
            brace_err r = ax12_parser_feed(&bus->parser, buf[i], st);
            if (r == BRACE_ERR_EMPTY) {
                continue;
            }
            bool was_first = w->first_packet;
            w->first_packet = false;
            if (r != BRACE_OK) {
                count_rejected(bus, servo, r);
                w->failure = r;
                continue;
            }
            if (was_first && is_echo(st, t)) {
                w->echo_seen = true; /* skipped: the HAL should have discarded it */
                continue;
            }
            if (st->id != t->id) {
                note_late(bus, st); /* someone else's (late) status: not ours */
                continue;
            }
            if (st->n_params != t->expect_params) {
                if (servo != NULL && servo->late_until_us != 0u && servo->late_len == st->n_params) {
                    note_late(bus, st); /* its answer to the READ we gave up, not to this one */
                    continue;
                }
                count_rejected(bus, servo, BRACE_ERR_BAD_PACKET);
                w->failure = BRACE_ERR_BAD_PACKET;
                continue;
            }
            return BRACE_OK;
        }
    }
    return BRACE_ERR_EMPTY;
}

/* The deadline passed without our status: the failure to report. */
static brace_err wait_end(const transaction *t, const wait_state *w, ax12_status *st) {
    if (w->echo_seen && w->failure == BRACE_ERR_TIMEOUT && t->tx[4] == AX12_INST_PING) {
        /* Nothing followed the copy. A HAL that keeps its promise never leaves an echo, so the copy
         * was the servo's answer: PING answered with only the input-voltage bit (FF FF id 02 01 ..)
         * is byte for byte the PING itself. */
        st->id = t->id;
        st->error = AX12_ERR_INPUT_VOLTAGE; /* == AX12_INST_PING */
        st->n_params = 0;
        return BRACE_OK;
    }
    return w->failure;
}

/* Wait until the deadline for the status of t->id. Returns BRACE_OK with *st filled, or the last
 * failure seen (BRACE_ERR_TIMEOUT when nothing usable came). */
static brace_err wait_status(ax12_bus *bus, const transaction *t, ax12_servo_stats *servo, ax12_status *st) {
    uint64_t deadline = hal_micros() + ax12_bus_reply_timeout_us(bus, (size_t)t->expect_params + AX12_STATUS_OVERHEAD);
    wait_state w;
    wait_begin(&w);
    for (;;) {
        if (take_arrived(bus, t, servo, st, &w) == BRACE_OK) {
            return BRACE_OK;
        }
        uint64_t now = hal_micros();
        if (now >= deadline) {
            break;
        }
        uint64_t left = deadline - now;
        hal_wait(left > UINT32_MAX ? UINT32_MAX : (uint32_t)left);
    }
    return wait_end(t, &w, st);
}

static void record_status(ax12_bus *bus, ax12_servo_stats *servo, const ax12_status *st) {
    if (st->error != 0u) {
        bus->counters.servo_errors++;
    }
    if (servo != NULL) {
        servo->last_error = st->error;
        servo->consecutive_timeouts = 0;
        servo->consecutive_failures = 0;
    }
}

/* One attempt sent at sent_us ended without a valid status (why: TIMEOUT or the rejection). */
static void record_failure(ax12_bus *bus, ax12_servo_stats *servo, brace_err why, uint64_t sent_us) {
    if (why == BRACE_ERR_TIMEOUT) {
        bus->counters.timeouts++;
    }
    if (servo == NULL) {
        return;
    }
    if (why == BRACE_ERR_TIMEOUT) {
        servo->timeouts++;
        servo->consecutive_timeouts++;
    }
    if (servo->consecutive_failures == 0u) {
        servo->failing_since_us = sent_us;
    }
    servo->consecutive_failures++;
}

/* Parse what has arrived while nobody waits: late answers count, the rest is dropped. */
static void take_late(ax12_bus *bus) {
    for (uint32_t chunk = 0; chunk < 2u * AX12_MAX_PACKET / RX_CHUNK + 2u; chunk++) {
        uint8_t buf[RX_CHUNK];
        size_t n = hal_bus_read(buf, sizeof buf);
        if (n == 0) {
            return;
        }
        for (size_t i = 0; i < n; i++) {
            ax12_status st;
            if (ax12_parser_feed(&bus->parser, buf[i], &st) == BRACE_OK) {
                note_late(bus, &st);
            }
        }
    }
    hal_bus_flush(); /* more than any late answer: noise */
}

void ax12_bus_idle(ax12_bus *bus) {
    if (!bus->pending.active) {
        take_late(bus);
    }
}

/* The bus leaves the stale bytes behind (late answers noted) and starts a new exchange. */
static void begin_exchange(ax12_bus *bus) {
    (void)ax12_bus_read_abandon(bus);
    take_late(bus);
    hal_bus_flush();
    ax12_parser_reset(&bus->parser);
}

static brace_err transact(ax12_bus *bus, const transaction *t, ax12_status *st) {
    ax12_servo_stats *servo = ax12_bus_servo(bus, t->id);
    brace_err last = BRACE_ERR_TIMEOUT;
    for (uint32_t attempt = 0; attempt <= bus->max_retries; attempt++) {
        if (attempt > 0) {
            bus->counters.retries++;
        }
        begin_exchange(bus);
        if (hal_bus_write(t->tx, t->tx_len) != BRACE_OK) {
            return BRACE_ERR_IO;
        }
        uint64_t sent_us = hal_micros();
        bus->counters.packets++;
        if (t->mode == AX12_WAIT_NONE) {
            return BRACE_OK;
        }
        last = wait_status(bus, t, servo, st);
        if (last == BRACE_OK) {
            record_status(bus, servo, st);
            return BRACE_OK;
        }
        if (last == BRACE_ERR_TIMEOUT && t->mode == AX12_WAIT_DRAIN) {
            return BRACE_OK; /* no answer was allowed too */
        }
        record_failure(bus, servo, last, sent_us);
    }
    return last;
}

/* Run t; on success report the servo's error byte (0 when no status came). */
static brace_err run(ax12_bus *bus, const transaction *t, ax12_status *st, uint8_t *error_out) {
    st->error = 0;
    st->n_params = 0;
    brace_err r = transact(bus, t, st);
    if (r == BRACE_OK && error_out != NULL) {
        *error_out = st->error;
    }
    return r;
}

static ax12_wait write_wait_mode(const ax12_bus *bus, uint8_t id) {
    return (id != AX12_BROADCAST_ID && bus->status_return_level >= AX12_SRL_ALL) ? AX12_WAIT_REPLY : AX12_WAIT_NONE;
}

brace_err ax12_bus_ping(ax12_bus *bus, uint8_t id, uint8_t *error_out) {
    uint8_t tx[AX12_MAX_PACKET];
    size_t n = ax12_build_ping(id, tx, sizeof tx);
    if (n == 0) {
        return BRACE_ERR_BAD_ARG;
    }
    transaction t = {tx, n, id, 0, id == AX12_BROADCAST_ID ? AX12_WAIT_NONE : AX12_WAIT_REPLY};
    ax12_status st;
    return run(bus, &t, &st, error_out);
}

brace_err ax12_bus_read_any_level(ax12_bus *bus, uint8_t id, uint8_t addr, uint8_t len, uint8_t *data,
                                  uint8_t *error_out) {
    if (id > AX12_MAX_ID || data == NULL) {
        return BRACE_ERR_BAD_ARG;
    }
    uint8_t tx[AX12_MAX_PACKET];
    size_t n = ax12_build_read(id, addr, len, tx, sizeof tx);
    if (n == 0) {
        return BRACE_ERR_BAD_ARG;
    }
    transaction t = {tx, n, id, len, AX12_WAIT_REPLY};
    ax12_status st;
    brace_err r = run(bus, &t, &st, error_out);
    if (r == BRACE_OK) {
        memcpy(data, st.params, len);
    }
    return r;
}

brace_err ax12_bus_read(ax12_bus *bus, uint8_t id, uint8_t addr, uint8_t len, uint8_t *data, uint8_t *error_out) {
    if (bus->status_return_level < AX12_SRL_READ) {
        return BRACE_ERR_STATE;
    }
    return ax12_bus_read_any_level(bus, id, addr, len, data, error_out);
}

static brace_err write_inst(ax12_bus *bus, uint8_t inst, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n,
                            ax12_wait mode, uint8_t *error_out) {
    uint8_t tx[AX12_MAX_PACKET];
    size_t len = inst == AX12_INST_REG_WRITE ? ax12_build_reg_write(id, addr, data, n, tx, sizeof tx)
                                             : ax12_build_write(id, addr, data, n, tx, sizeof tx);
    if (len == 0) {
        return BRACE_ERR_BAD_ARG;
    }
    transaction t = {tx, len, id, 0, id == AX12_BROADCAST_ID ? AX12_WAIT_NONE : mode};
    ax12_status st;
    if (error_out != NULL) {
        *error_out = 0;
    }
    return run(bus, &t, &st, error_out);
}

brace_err ax12_bus_write(ax12_bus *bus, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n, uint8_t *error_out) {
    return write_inst(bus, AX12_INST_WRITE, id, addr, data, n, write_wait_mode(bus, id), error_out);
}

brace_err ax12_bus_write_wait(ax12_bus *bus, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n, ax12_wait wait,
                              uint8_t *error_out) {
    return write_inst(bus, AX12_INST_WRITE, id, addr, data, n, wait, error_out);
}

brace_err ax12_bus_write_u8(ax12_bus *bus, uint8_t id, uint8_t addr, uint8_t value, uint8_t *error_out) {
    return ax12_bus_write(bus, id, addr, &value, 1, error_out);
}

brace_err ax12_bus_write_u16(ax12_bus *bus, uint8_t id, uint8_t addr, uint16_t value, uint8_t *error_out) {
    const uint8_t le[2] = {(uint8_t)(value & 0xFFu), (uint8_t)(value >> 8)};
    return ax12_bus_write(bus, id, addr, le, 2, error_out);
}

brace_err ax12_bus_reg_write(ax12_bus *bus, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n,
                             uint8_t *error_out) {
    return write_inst(bus, AX12_INST_REG_WRITE, id, addr, data, n, write_wait_mode(bus, id), error_out);
}

brace_err ax12_bus_action(ax12_bus *bus) {
    uint8_t tx[AX12_MAX_PACKET];
    size_t n = ax12_build_action(AX12_BROADCAST_ID, tx, sizeof tx);
    transaction t = {tx, n, AX12_BROADCAST_ID, 0, AX12_WAIT_NONE};
    ax12_status st;
    return run(bus, &t, &st, NULL);
}

brace_err ax12_bus_sync_write(ax12_bus *bus, uint8_t addr, uint8_t data_len, const uint8_t *ids, const uint8_t *data,
                              uint8_t n) {
    uint8_t tx[AX12_MAX_PACKET];
    size_t len = ax12_build_sync_write(addr, data_len, ids, data, n, tx, sizeof tx);
    if (len == 0) {
        return BRACE_ERR_BAD_ARG;
    }
    transaction t = {tx, len, AX12_BROADCAST_ID, 0, AX12_WAIT_NONE};
    ax12_status st;
    return run(bus, &t, &st, NULL);
}

/* ---- non-blocking READ ------------------------------------------------------------------------ */

bool ax12_bus_read_pending(const ax12_bus *bus) {
    return bus->pending.active;
}

brace_err ax12_bus_read_start(ax12_bus *bus, uint8_t id, uint8_t addr, uint8_t len) {
    if (bus->pending.active || bus->status_return_level < AX12_SRL_READ) {
        return BRACE_ERR_STATE;
    }
    ax12_pending_read *p = &bus->pending;
    if (id > AX12_MAX_ID || len == 0u || len > AX12_READ_PACKET_LEN ||
        ax12_build_read(id, addr, len, p->tx, sizeof p->tx) != AX12_READ_PACKET_LEN) {
        return BRACE_ERR_BAD_ARG;
    }
    begin_exchange(bus);
    if (hal_bus_write(p->tx, AX12_READ_PACKET_LEN) != BRACE_OK) {
        return BRACE_ERR_IO;
    }
    bus->counters.packets++;
    p->id = id;
    p->len = len;
    p->first_packet = true;
    p->failure = BRACE_ERR_TIMEOUT;
    p->sent_us = hal_micros();
    p->deadline_us = p->sent_us + ax12_bus_reply_timeout_us(bus, (size_t)len + AX12_STATUS_OVERHEAD);
    p->active = true;
    return BRACE_OK;
}

brace_err ax12_bus_read_poll(ax12_bus *bus, uint8_t *data, uint8_t *error_out) {
    ax12_pending_read *p = &bus->pending;
    if (!p->active) {
        return BRACE_ERR_EMPTY;
    }
    transaction t = {p->tx, AX12_READ_PACKET_LEN, p->id, p->len, AX12_WAIT_REPLY};
    ax12_servo_stats *servo = ax12_bus_servo(bus, p->id);
    wait_state w = {p->first_packet, false, p->failure};
    ax12_status st;
    brace_err r = take_arrived(bus, &t, servo, &st, &w);
    p->first_packet = w.first_packet;
    p->failure = w.failure;
    if (r == BRACE_OK) {
        p->active = false;
        record_status(bus, servo, &st);
        memcpy(data, st.params, p->len);
        if (error_out != NULL) {
            *error_out = st.error;
        }
        return BRACE_OK;
    }
    if (hal_micros() >= p->deadline_us) {
        /* a rejected packet does not end the wait early: it may be a late answer to an earlier READ */
        p->active = false;
        record_failure(bus, servo, p->failure, p->sent_us);
        return p->failure;
    }
    return BRACE_ERR_EMPTY;
}

uint8_t ax12_bus_read_abandon(ax12_bus *bus) {
    ax12_pending_read *p = &bus->pending;
    if (!p->active) {
        return AX12_BROADCAST_ID;
    }
    p->active = false;
    ax12_servo_stats *servo = ax12_bus_servo(bus, p->id);
    if (p->failure == BRACE_ERR_TIMEOUT) {
        bus->counters.missed++;
        if (servo != NULL) {
            servo->missed++;
        }
    }
    record_failure(bus, servo, p->failure, p->sent_us);
    if (servo != NULL) {
        servo->late_until_us = p->deadline_us;
        servo->late_len = p->len;
    }
    return p->id;
}
