/* AX-12 bus on USART2 (APB1), 1,000,000 baud 8N1.
 * Default wiring: single-wire half-duplex (CR3.HDSEL), PA2 = the data line, alternate function
 * open drain with pull-up (RM0090 30.3.10: TX must be released, open drain or floating, when not
 * sending). With BRACE_BUS_DIR_PIN=1: a tristate buffer (74LVC2G241) with PA2 = TX, PA3 = RX and a
 * direction pin (PA1 by default) high while transmitting.
 *
 * hal_bus_write: discards bytes still unread (the exchange they belonged to is over), sends by
 * polling TXE, waits for TC (the last stop bit is on the wire) and only then turns the line around.
 * The echo: a real HDSEL USART receives its own bytes; QEMU does not model HDSEL and a simulator may
 * or may not echo. So after TC the received bytes are compared with what was sent and dropped only
 * when all len of them came back identical, within a window: short (2 byte times) while echoes are
 * known to be absent, long (1 ms on the chip, 20 ms under emulation) while unknown or present.
 * A byte that differs ends the wait at once and nothing is dropped. Every wait has a hal_micros
 * deadline. Receive is interrupt-driven into a ring. */
#include "hal.h"
#include "hal_stm32_internal.h"
#include "stm32_ring.h"
#include "stm32f405/stm32f405_regs.h"

#define BUS_BAUD             1000000u
#define BUS_BYTE_US          ((10u * 1000000u + BUS_BAUD - 1u) / BUS_BAUD)
#define BUS_RX_SIZE          512u /* the longest AX-12 packet is 259 bytes: echo + reply fit */
#define BUS_MAX_PACKET       259u /* FF FF ID LEN + LEN (at most 255) bytes */
#define BUS_TX_SLACK_US      100u /* ISR latency on top of the wire time */
#define BUS_ECHO_SHORT_US    (2u * BUS_BYTE_US + 20u)
#define BUS_ECHO_LONG_US     1000u
#define BUS_ECHO_LONG_EMU_US 20000u
/* Under QEMU the bus peer is a simulator process behind a socket, scheduled by the host OS; on a
 * shared virtual machine a process can be descheduled for 100-250 ms (measured: docs/benchmarks.md,
 * "Timing on the build machine"), so a reply may be that late and still count. */
#define BUS_EMU_LATENCY_US    150000u
#define BOARD_WATCHDOG_MS     200u
#define BUS_EMU_WATCHDOG_MS   1000u /* for the same reason: see hal_watchdog_default_ms in hal.h */
#define BUS_ECHO_ABSENT_AFTER 2u    /* writes without echo before we stop waiting long for it */

static uint8_t bus_rx_buf[BUS_RX_SIZE];
static stm32_ring bus_rx = {bus_rx_buf, BUS_RX_SIZE - 1u, 0u, 0u};
static hal_bus_echo_state bus_echo;
static uint32_t bus_echo_absent_runs;
static uint32_t bus_echo_long_us;
static uint32_t bus_latency_us;
static uint16_t watchdog_default_ms = BOARD_WATCHDOG_MS;

void USART2_IRQHandler(void);
void USART2_IRQHandler(void) {
    uint32_t sr = USART_SR(USART2_BASE);
    if ((sr & (USART_SR_RXNE | USART_SR_ORE | USART_SR_FE | USART_SR_NF | USART_SR_PE)) != 0u) {
        uint8_t b = (uint8_t)USART_DR(USART2_BASE);
        if ((sr & (USART_SR_ORE | USART_SR_FE | USART_SR_NF | USART_SR_PE)) != 0u) {
            hal_stm32_counters.bus_rx_errors++;
        }
        if ((sr & USART_SR_RXNE) != 0u && !stm32_ring_put(&bus_rx, b)) {
            hal_stm32_counters.bus_rx_dropped++;
        }
    }
}

static void bus_direction(bool transmit) {
#if BRACE_BUS_DIR_PIN
    hal_gpio_write(BRACE_BUS_DIR_PORT, BRACE_BUS_DIR_PIN_NUMBER, transmit);
#else
    (void)transmit;
#endif
}

void hal_bus_init(const board_clock *clock) {
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    RCC_APB1ENR |= RCC_APB1ENR_USART2EN;
    (void)RCC_APB1ENR;
    USART_CR1(USART2_BASE) = 0u; /* HDSEL may only change while UE = 0 */
    USART_CR2(USART2_BASE) = 0u;
#if BRACE_BUS_DIR_PIN
    hal_gpio_write(BRACE_BUS_DIR_PORT, BRACE_BUS_DIR_PIN_NUMBER, false);
    hal_gpio_mode(BRACE_BUS_DIR_PORT, BRACE_BUS_DIR_PIN_NUMBER, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, false);
    hal_gpio_af(GPIO_PORT_A, 2u, GPIO_AF_USART12);
    hal_gpio_af(GPIO_PORT_A, 3u, GPIO_AF_USART12);
    hal_gpio_mode(GPIO_PORT_A, 2u, GPIO_MODE_AF, GPIO_PULL_NONE, false);
    hal_gpio_mode(GPIO_PORT_A, 3u, GPIO_MODE_AF, GPIO_PULL_UP, false);
    USART_CR3(USART2_BASE) = 0u;
    bus_echo = HAL_BUS_ECHO_ABSENT; /* the buffer never lets our bytes back in */
#else
    hal_gpio_af(GPIO_PORT_A, 2u, GPIO_AF_USART12);
    hal_gpio_mode(GPIO_PORT_A, 2u, GPIO_MODE_AF, GPIO_PULL_UP, BRACE_BUS_PUSH_PULL ? false : true);
    USART_CR3(USART2_BASE) = USART_CR3_HDSEL;
    bus_echo = HAL_BUS_ECHO_UNKNOWN;
#endif
    bus_echo_absent_runs = 0u;
    const bool emulated = clock->source == BOARD_CLOCK_EMULATED;
    bus_echo_long_us = emulated ? BUS_ECHO_LONG_EMU_US : BUS_ECHO_LONG_US;
    bus_latency_us = emulated ? BUS_EMU_LATENCY_US : 0u;
    watchdog_default_ms = emulated ? BUS_EMU_WATCHDOG_MS : BOARD_WATCHDOG_MS;
    USART_BRR(USART2_BASE) = hal_usart_brr(clock->pclk1_hz, BUS_BAUD);
    USART_CR1(USART2_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    hal_nvic_enable(IRQ_USART2, HAL_PRIO_UART);
}

/* Polls until (SR & flag) or the deadline. */
static bool bus_wait_flag(uint32_t flag, uint64_t deadline) {
    while ((USART_SR(USART2_BASE) & flag) == 0u) {
        if (hal_micros() >= deadline) {
            return (USART_SR(USART2_BASE) & flag) != 0u;
        }
    }
    return true;
}

typedef enum { ECHO_FOUND, ECHO_NONE, ECHO_MISMATCH, ECHO_PARTIAL } bus_echo_result;

/* Looks for the len bytes just sent at the front of the RX ring, until window_us after now. */
static bus_echo_result bus_find_echo(const uint8_t *sent, uint16_t len, uint32_t window_us) {
    uint64_t deadline = hal_micros() + window_us;
    uint16_t checked = 0u;
    for (;;) {
        uint16_t have = stm32_ring_count(&bus_rx);
        while (checked < have && checked < len) {
            if (stm32_ring_peek(&bus_rx, checked) != sent[checked]) {
                return ECHO_MISMATCH;
            }
            ++checked;
        }
        if (checked == len) {
            stm32_ring_drop(&bus_rx, len);
            return ECHO_FOUND;
        }
        if (hal_micros() >= deadline) {
            return checked == 0u ? ECHO_NONE : ECHO_PARTIAL;
        }
        if (window_us > BUS_ECHO_SHORT_US) {
            hal_time_idle(); /* QEMU: let its I/O thread deliver the echo (no-op on the chip) */
        }
    }
}

static void bus_learn_echo(bus_echo_result r) {
    if (r == ECHO_FOUND) {
        hal_stm32_counters.bus_echo_packets++;
        bus_echo = HAL_BUS_ECHO_PRESENT;
        bus_echo_absent_runs = 0u;
        return;
    }
    if (bus_echo == HAL_BUS_ECHO_ABSENT) {
        return; /* what came back is the reply, as expected */
    }
    if (r == ECHO_PARTIAL) {
        hal_stm32_counters.bus_echo_missing++; /* the echo broke off: keep the current belief */
        return;
    }
    if (bus_echo == HAL_BUS_ECHO_PRESENT) {
        if (r == ECHO_MISMATCH) {
            hal_stm32_counters.bus_echo_mismatch++;
        } else {
            hal_stm32_counters.bus_echo_missing++;
        }
    }
    bus_echo = (++bus_echo_absent_runs >= BUS_ECHO_ABSENT_AFTER) ? HAL_BUS_ECHO_ABSENT : HAL_BUS_ECHO_UNKNOWN;
}

brace_err hal_bus_write(const uint8_t *buf, size_t len) {
    if (buf == NULL || len == 0u || len > BUS_MAX_PACKET) {
        return BRACE_ERR_BAD_ARG;
    }
    uint16_t stale = stm32_ring_count(&bus_rx);
    if (stale != 0u) {
        hal_stm32_counters.bus_rx_stale += stale;
        stm32_ring_drop(&bus_rx, stale);
    }

    bus_direction(true);
    USART_SR(USART2_BASE) = ~USART_SR_TC; /* rc_w0: writing 0 clears TC, 1s leave the rest */
    uint64_t deadline = hal_micros() + (uint64_t)(len + 2u) * BUS_BYTE_US + BUS_TX_SLACK_US;
    bool ok = true;
    for (size_t i = 0; i < len && ok; ++i) {
        ok = bus_wait_flag(USART_SR_TXE, deadline);
        if (ok) {
            USART_DR(USART2_BASE) = buf[i];
        }
    }
    ok = ok && bus_wait_flag(USART_SR_TC, deadline);
    bus_direction(false);
    if (!ok) {
        hal_stm32_counters.bus_tx_timeouts++;
        return BRACE_ERR_TIMEOUT;
    }

    uint32_t window = (bus_echo == HAL_BUS_ECHO_ABSENT) ? BUS_ECHO_SHORT_US : bus_echo_long_us;
    bus_learn_echo(bus_find_echo(buf, (uint16_t)len, window));
    return BRACE_OK;
}

size_t hal_bus_read(uint8_t *buf, size_t max) {
    if (buf == NULL) {
        return 0u;
    }
    return stm32_ring_read(&bus_rx, buf, max);
}

void hal_bus_flush(void) {
    stm32_ring_drop(&bus_rx, stm32_ring_count(&bus_rx));
}

uint32_t hal_bus_baud(void) {
    return BUS_BAUD;
}

uint32_t hal_bus_latency_us(void) {
    return bus_latency_us;
}

uint16_t hal_watchdog_default_ms(void) {
    return watchdog_default_ms;
}

bool hal_bus_rx_ready(void) {
    return stm32_ring_count(&bus_rx) != 0u;
}

hal_bus_echo_state hal_stm32_bus_echo(void) {
    return bus_echo;
}
