/* A scriptable HAL for unit tests: a settable clock, link byte pipes, and an AX-12 bus whose replies
 * come from a test-provided responder (so bus tests see exactly the bytes a servo would send). */
#ifndef FAKE_HAL_H
#define FAKE_HAL_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "hal.h"

#define FAKE_BUF 4096u

/* Called for every packet the firmware writes to the bus; may queue reply bytes with
 * fake_hal_bus_reply(). ctx is what fake_hal_set_responder was given. */
typedef void (*fake_bus_responder)(void *ctx, const uint8_t *tx, size_t len);

void fake_hal_reset(void);
void fake_hal_set_time_us(uint64_t t);
void fake_hal_advance_us(uint64_t dt);
/* Time advances by this much on every hal_micros() call (so timeouts expire in loops). Default 1. */
void fake_hal_set_auto_advance_us(uint32_t dt);

void fake_hal_set_responder(fake_bus_responder fn, void *ctx);
void fake_hal_bus_reply(const uint8_t *bytes, size_t len);
/* Reply bytes that arrive delay_us from now: hal_bus_read returns them only from then on, and
 * hal_bus_flush cannot discard them before (they are still on their way). */
void fake_hal_bus_reply_after(const uint8_t *bytes, size_t len, uint32_t delay_us);
/* What hal_bus_latency_us() reports (the emulated bus's reply latency allowance). Reset: 0. */
void fake_hal_set_bus_latency_us(uint32_t us);
/* Everything written to the bus since the last reset/clear. */
const uint8_t *fake_hal_bus_written(size_t *len);
void fake_hal_bus_clear_written(void);

/* Link: bytes the firmware will read, and bytes it wrote. */
void fake_hal_link_inject(const uint8_t *bytes, size_t len);
const uint8_t *fake_hal_link_written(size_t *len);
void fake_hal_link_clear_written(void);

/* Control tick: make hal_tick_take return true n times. */
void fake_hal_tick_fire(uint32_t n);
/* Clock mode (off after reset): ticks come from the fake clock at the rate hal_tick_start was given,
 * like a real timer; a tick taken more than a period late counts the periods missed, and hal_wait
 * sleeps until the next tick or the next bus byte's arrival at the latest. */
void fake_hal_set_tick_clock(bool on);

#endif
