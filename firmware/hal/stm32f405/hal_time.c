/* Time on the STM32F405: SysTick on the processor clock is the only timer (QEMU's TIM2 is not
 * trusted). Microseconds = SysTick counts since boot / (core MHz); counts = the counts of every
 * finished SysTick period (added in the ISR) + (reload - VAL) of the current one.
 * The SysTick period is 1 ms until hal_tick_start; then it is the control period divided into k
 * equal parts of at most 1 ms (200 Hz: 5 x 1 ms, 700 Hz: 2 x 714.3 us), so WFI never sleeps past a
 * deadline by more than one part and the control tick has no jitter.
 *
 * Cycle counts: hal_cycles reads DWT CYCCNT when it counts (real chip); QEMU models no DWT, so
 * there it is the low 32 bits of the SysTick count, which also counts core clocks.
 * Timing a control tick under QEMU: with `-icount shift=0` virtual time advances 1 ns per
 * instruction and SysTick counts at 168 MHz, i.e. 0.168 counts per instruction; instructions per
 * tick = (hal_cycles() delta) / 0.168. Without -icount SysTick follows the host's wall clock. */
#include "hal.h"
#include "hal_stm32_internal.h"
#include "stm32f405/stm32f405_regs.h"

#define TIME_BASE_HZ     1000u /* SysTick rate before hal_tick_start, and the least rate after */
#define TIME_TICK_MAX_HZ 10000u

static volatile uint64_t time_counts_done;    /* counts of all finished SysTick periods */
static volatile uint32_t time_period;         /* counts of the period in progress */
static volatile uint32_t time_next_period;    /* counts of the next one (RVR + 1 as written) */
static volatile uint32_t time_parts_per_tick; /* SysTick periods per control tick, 0 = no tick */
static volatile uint32_t time_part;
static volatile uint32_t time_ticks; /* control ticks since hal_tick_start */
static uint32_t time_ticks_taken;
static uint32_t time_counts_per_us;
static uint64_t time_last_us;
static bool time_dwt;
static bool time_emulated;

void SysTick_Handler(void);
void SysTick_Handler(void) {
    time_counts_done += time_period;
    time_period = time_next_period;
    uint32_t parts = time_parts_per_tick;
    if (parts != 0u) {
        uint32_t part = time_part + 1u;
        if (part >= parts) {
            part = 0u;
            time_ticks++;
        }
        time_part = part;
    }
}

/* Is DWT CYCCNT there and counting? (The ARMv7-M DWT is optional; QEMU reads it as zero.) */
static bool time_detect_dwt(void) {
    CORE_DEMCR |= CORE_DEMCR_TRCENA;
    if ((DWT_CTRL & DWT_CTRL_NOCYCCNT) != 0u) {
        return false;
    }
    DWT_CYCCNT = 0u;
    DWT_CTRL |= DWT_CTRL_CYCCNTENA;
    uint32_t a = DWT_CYCCNT;
    __asm volatile("nop\n nop\n nop\n nop\n nop\n nop\n nop\n nop");
    uint32_t b = DWT_CYCCNT;
    return b != a;
}

void hal_time_init(const board_clock *clock) {
    time_counts_per_us = clock->sysclk_hz / 1000000u;
    uint32_t period = clock->sysclk_hz / TIME_BASE_HZ;
    time_counts_done = 0u;
    time_period = period;
    time_next_period = period;
    time_parts_per_tick = 0u;
    time_ticks = 0u;
    time_ticks_taken = 0u;
    time_last_us = 0u;
    SYST_CSR = 0u;
    SYST_RVR = period - 1u;
    SYST_CVR = 0u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | ((uint32_t)STM32_PRIO(HAL_PRIO_SYSTICK) << 24);
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
    time_dwt = time_detect_dwt();
    time_emulated = clock->source == BOARD_CLOCK_EMULATED;
}

/* SysTick counts since hal_init. Consistent against the ISR: read with interrupts masked, and if
 * the counter wrapped but its ISR has not run yet (PENDSTSET), count that period here. */
static uint64_t time_counts(void) {
    uint32_t primask = hal_irq_save();
    uint64_t done = time_counts_done;
    uint32_t period = time_period;
    uint32_t val = SYST_CVR;
    if ((SCB_ICSR & SCB_ICSR_PENDSTSET) != 0u) {
        done += period;
        period = time_next_period;
        val = SYST_CVR; /* certainly after the reload now */
    }
    hal_irq_restore(primask);
    uint32_t elapsed = (val < period) ? (period - 1u - val) : 0u;
    return done + elapsed;
}

uint64_t hal_micros(void) {
    uint64_t us = time_counts() / time_counts_per_us;
    if (us < time_last_us) {
        us = time_last_us; /* never backwards, whatever an emulator's SysTick does */
    }
    time_last_us = us;
    return us;
}

uint32_t hal_cycles(void) {
    return time_dwt ? DWT_CYCCNT : (uint32_t)time_counts();
}

uint32_t hal_cycles_per_us(void) {
    return time_counts_per_us;
}

bool hal_stm32_has_dwt(void) {
    return time_dwt;
}
uint32_t hal_stm32_systick_period(void) {
    return time_next_period;
}
uint32_t hal_stm32_systick_per_tick(void) {
    return time_parts_per_tick;
}

brace_err hal_tick_start(uint32_t hz) {
    if (hz == 0u) {
        return BRACE_ERR_BAD_ARG;
    }
    if (hz > TIME_TICK_MAX_HZ) {
        return BRACE_ERR_RANGE;
    }
    uint32_t parts = (hz >= TIME_BASE_HZ) ? 1u : (TIME_BASE_HZ + hz - 1u) / hz;
    uint32_t period = time_counts_per_us * 1000000u / (hz * parts);
    if (period - 1u > SYST_MAX_RELOAD) {
        return BRACE_ERR_RANGE;
    }
    uint32_t primask = hal_irq_save();
    SYST_RVR = period - 1u; /* takes effect at the next reload */
    time_next_period = period;
    time_parts_per_tick = parts;
    time_part = 0u;
    time_ticks_taken = time_ticks;
    hal_irq_restore(primask);
    return BRACE_OK;
}

bool hal_tick_take(uint32_t *missed) {
    uint32_t now = time_ticks;
    if (now == time_ticks_taken) {
        if (missed != NULL) {
            *missed = 0u;
        }
        return false;
    }
    if (missed != NULL) {
        *missed = now - time_ticks_taken - 1u;
    }
    time_ticks_taken = now;
    return true;
}

bool hal_time_tick_due(void) {
    return time_ticks != time_ticks_taken;
}

static bool time_event_pending(void) {
    return hal_time_tick_due() || hal_link_rx_ready() || hal_bus_rx_ready();
}

void hal_wait(uint32_t max_us) {
    uint64_t deadline = hal_micros() + max_us;
    for (;;) {
        hal_link_pump();
        if (time_event_pending()) {
            return;
        }
        uint64_t now = hal_micros();
        if (now >= deadline) {
            return;
        }
        /* Sleep only when the next SysTick interrupt comes before the deadline; otherwise spin.
         * Under QEMU always sleep: a spinning guest polls MMIO, which takes QEMU's global lock and
         * can starve the thread that delivers socket bytes to the UARTs (overshoot <= 1 SysTick).
         * Interrupts are masked across check + WFI so a wake-up cannot slip in between (WFI still
         * wakes on a pending interrupt with PRIMASK set; the handler runs on restore). */
        uint32_t primask = hal_irq_save();
        uint32_t us_to_systick = SYST_CVR / time_counts_per_us;
        if (!time_event_pending() && (time_emulated || (uint64_t)us_to_systick <= deadline - now)) {
            __asm volatile("dsb\n wfi" ::: "memory");
        }
        hal_irq_restore(primask);
    }
}

void hal_time_idle(void) {
    if (time_emulated) {
        uint32_t primask = hal_irq_save();
        __asm volatile("dsb\n wfi" ::: "memory");
        hal_irq_restore(primask);
    }
}
