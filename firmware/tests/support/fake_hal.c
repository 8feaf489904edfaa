#include "fake_hal.h"

#include <string.h>

static uint64_t now_us;
static uint32_t auto_advance_us = 1;
static fake_bus_responder responder;
static void *responder_ctx;
static uint8_t bus_rx[FAKE_BUF];
static uint64_t bus_rx_at[FAKE_BUF]; /* when each byte arrives */
static size_t bus_rx_len, bus_rx_pos;
static uint32_t bus_latency_us;
static uint8_t bus_tx[FAKE_BUF];
static size_t bus_tx_len;
static uint8_t link_rx[FAKE_BUF];
static size_t link_rx_len, link_rx_pos;
static uint8_t link_tx[FAKE_BUF];
static size_t link_tx_len;
static uint32_t ticks_pending;
static bool tick_clock;
static uint64_t tick_period_us, next_tick_us;

/* Append up to len bytes to a FAKE_BUF-sized buffer; returns how many fitted. */
static size_t append(uint8_t *buf, size_t *used, const uint8_t *bytes, size_t len) {
    size_t room = FAKE_BUF - *used;
    size_t n = len < room ? len : room;
    memcpy(buf + *used, bytes, n);
    *used += n;
    return n;
}

/* Queue bytes for a reader that consumes from *pos; a fully read buffer starts over. */
static void queue_rx(uint8_t *buf, size_t *pos, size_t *used, const uint8_t *bytes, size_t len) {
    if (*pos == *used) {
        *pos = *used = 0;
    }
    (void)append(buf, used, bytes, len);
}

/* Take up to max queued bytes. */
static size_t take(const uint8_t *buf, size_t *pos, size_t used, uint8_t *out, size_t max) {
    size_t n = used - *pos;
    if (n > max) {
        n = max;
    }
    memcpy(out, buf + *pos, n);
    *pos += n;
    return n;
}

void fake_hal_reset(void) {
    now_us = 0;
    auto_advance_us = 1;
    responder = NULL;
    responder_ctx = NULL;
    bus_rx_len = bus_rx_pos = bus_tx_len = 0;
    link_rx_len = link_rx_pos = link_tx_len = 0;
    ticks_pending = 0;
    bus_latency_us = 0;
    tick_clock = false;
    tick_period_us = next_tick_us = 0;
}

void fake_hal_set_time_us(uint64_t t) {
    now_us = t;
}
void fake_hal_advance_us(uint64_t dt) {
    now_us += dt;
}
void fake_hal_set_auto_advance_us(uint32_t dt) {
    auto_advance_us = dt;
}

void fake_hal_set_responder(fake_bus_responder fn, void *ctx) {
    responder = fn;
    responder_ctx = ctx;
}

void fake_hal_bus_reply_after(const uint8_t *bytes, size_t len, uint32_t delay_us) {
    if (bus_rx_pos == bus_rx_len) {
        bus_rx_pos = bus_rx_len = 0;
    }
    size_t room = FAKE_BUF - bus_rx_len;
    size_t n = len < room ? len : room;
    uint64_t at = now_us + delay_us;
    /* one wire: bytes arrive in time order, so these go before any that arrive later */
    size_t k = bus_rx_pos;
    while (k < bus_rx_len && bus_rx_at[k] <= at) {
        k++;
    }
    memmove(bus_rx + k + n, bus_rx + k, bus_rx_len - k);
    memmove(bus_rx_at + k + n, bus_rx_at + k, (bus_rx_len - k) * sizeof bus_rx_at[0]);
    memcpy(bus_rx + k, bytes, n);
    for (size_t i = k; i < k + n; i++) {
        bus_rx_at[i] = at;
    }
    bus_rx_len += n;
}
void fake_hal_bus_reply(const uint8_t *bytes, size_t len) {
    fake_hal_bus_reply_after(bytes, len, 0u);
}
void fake_hal_set_bus_latency_us(uint32_t us) {
    bus_latency_us = us;
}

/* Bytes that have arrived by now (a byte arrives no earlier than the ones before it). */
static size_t bus_arrived(void) {
    size_t end = bus_rx_pos;
    while (end < bus_rx_len && bus_rx_at[end] <= now_us) {
        end++;
    }
    return end;
}

const uint8_t *fake_hal_bus_written(size_t *len) {
    *len = bus_tx_len;
    return bus_tx;
}
void fake_hal_bus_clear_written(void) {
    bus_tx_len = 0;
}

void fake_hal_link_inject(const uint8_t *bytes, size_t len) {
    queue_rx(link_rx, &link_rx_pos, &link_rx_len, bytes, len);
}
const uint8_t *fake_hal_link_written(size_t *len) {
    *len = link_tx_len;
    return link_tx;
}
void fake_hal_link_clear_written(void) {
    link_tx_len = 0;
}
void fake_hal_tick_fire(uint32_t n) {
    ticks_pending += n;
}
void fake_hal_set_tick_clock(bool on) {
    tick_clock = on;
    next_tick_us = now_us + tick_period_us;
}

/* ---- hal.h ---- */
brace_err hal_init(int argc, char **argv) {
    (void)argc;
    (void)argv;
    return BRACE_OK;
}
uint64_t hal_micros(void) {
    now_us += auto_advance_us;
    return now_us;
}
uint32_t hal_cycles(void) {
    return (uint32_t)(now_us * 168u);
}
uint32_t hal_cycles_per_us(void) {
    return 168u;
}

size_t hal_link_read(uint8_t *buf, size_t max) {
    return take(link_rx, &link_rx_pos, link_rx_len, buf, max);
}
size_t hal_link_write(const uint8_t *buf, size_t len) {
    return append(link_tx, &link_tx_len, buf, len);
}

brace_err hal_bus_write(const uint8_t *buf, size_t len) {
    (void)append(bus_tx, &bus_tx_len, buf, len);
    if (responder != NULL) {
        responder(responder_ctx, buf, len);
    }
    return BRACE_OK;
}
size_t hal_bus_read(uint8_t *buf, size_t max) {
    return take(bus_rx, &bus_rx_pos, bus_arrived(), buf, max);
}
void hal_bus_flush(void) {
    bus_rx_pos = bus_arrived();
    if (bus_rx_pos == bus_rx_len) {
        bus_rx_pos = bus_rx_len = 0;
    }
}
uint32_t hal_bus_baud(void) {
    return 1000000u;
}
uint32_t hal_bus_latency_us(void) {
    return bus_latency_us;
}

uint16_t hal_watchdog_default_ms(void) {
    return 200u;
}

brace_err hal_tick_start(uint32_t hz) {
    if (hz == 0u) {
        return BRACE_ERR_RANGE;
    }
    tick_period_us = 1000000u / hz;
    next_tick_us = now_us + tick_period_us;
    return BRACE_OK;
}
bool hal_tick_take(uint32_t *missed) {
    if (missed != NULL) {
        *missed = 0;
    }
    if (tick_clock) {
        if (tick_period_us == 0u || now_us < next_tick_us) {
            return false;
        }
        uint64_t late = (now_us - next_tick_us) / tick_period_us;
        if (missed != NULL) {
            *missed = (uint32_t)late;
        }
        next_tick_us += tick_period_us * (late + 1u);
        return true;
    }
    if (ticks_pending == 0) {
        return false;
    }
    ticks_pending--;
    return true;
}
void hal_wait(uint32_t max_us) {
    uint64_t until = now_us + max_us;
    if (tick_clock && next_tick_us < until) {
        until = next_tick_us > now_us ? next_tick_us : now_us; /* a tick due: no sleep */
    }
    size_t next = bus_arrived();
    if (next < bus_rx_len && bus_rx_at[next] < until) {
        until = bus_rx_at[next]; /* a byte arriving wakes the sleeper */
    }
    now_us = until;
}
void hal_led(bool on) {
    (void)on;
}
uint32_t hal_boot_id(void) {
    return 0x12345678u;
}
bool hal_should_exit(void) {
    return false;
}
