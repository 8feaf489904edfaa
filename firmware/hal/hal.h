/* The firmware's only view of hardware. core/ never includes anything else platform-specific.
 * Implementations: hal/stm32f405/ (register level) and hal/posix/ (ptys, serial devices, unix sockets).
 * All functions are called from the main loop only; ISRs live inside the HAL and only move bytes
 * and set flags (no floating point in ISRs). */
#ifndef BRACE_HAL_H
#define BRACE_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "brace_err.h"

/* Platform bring-up: clocks, pins, UARTs, timers. Returns BRACE_OK or BRACE_ERR_IO (posix: a
 * path could not be opened). On the STM32 a clock that never becomes ready is timed out and the
 * reset clock is kept (QEMU does not model the RCC). */
brace_err hal_init(int argc, char **argv);

/* Monotonic time since hal_init, microseconds. Wraps after ~584000 years. */
uint64_t hal_micros(void);

/* Free-running CPU cycle counter (DWT CYCCNT on the STM32, scaled monotonic clock on posix) and
 * its rate, for measuring the cost of a control tick. */
uint32_t hal_cycles(void);
uint32_t hal_cycles_per_us(void);

/* Host link UART. Both calls never block: read returns the bytes already received (0..max),
 * write queues up to len bytes and returns how many it took (the rest must be offered again). */
size_t hal_link_read(uint8_t *buf, size_t max);
size_t hal_link_write(const uint8_t *buf, size_t len);

/* AX-12 half-duplex bus. hal_bus_write transmits len bytes and returns only after the last stop bit
 * has left the wire (transmit complete, TC), with the line turned around to receive and any echo
 * of our own bytes discarded. hal_bus_read never blocks: it returns the bytes received so far.
 * hal_bus_flush discards anything received. */
brace_err hal_bus_write(const uint8_t *buf, size_t len);
size_t hal_bus_read(uint8_t *buf, size_t max);
void hal_bus_flush(void);
/* Bus bit rate, bits per second (the byte time for timeouts is 10 bits / rate). */
uint32_t hal_bus_baud(void);
/* Reply latency the bus adds beyond the wire and the servo's return delay, us: 0 on the STM32's
 * own UART; a few ms where the "bus" is a pty to a simulator process that the OS schedules. */
uint32_t hal_bus_latency_us(void);
/* The watchdog the controller boots with, until a host's joint configuration sets its own, ms:
 * 200 on the board; 1000 when emulated (a native process, or the ELF under QEMU), where the host
 * OS can deschedule a process for a few hundred ms (docs/emulation.md, "Timing in emulation"). */
uint16_t hal_watchdog_default_ms(void);

/* Control tick: a timer at hz that sets a flag. hal_tick_take returns true once per elapsed tick
 * (and counts ticks missed since the last call in *missed, for overrun accounting). */
brace_err hal_tick_start(uint32_t hz);
bool hal_tick_take(uint32_t *missed);

/* Sleep until something may have happened (byte received, tick due) or at most max_us. */
void hal_wait(uint32_t max_us);

/* Status LED. */
void hal_led(bool on);

/* A value that differs from boot to boot (boot_id in the hello). */
uint32_t hal_boot_id(void);

/* posix only returns: true once a shutdown was requested (signal). Always false on the STM32. */
bool hal_should_exit(void);

#endif
