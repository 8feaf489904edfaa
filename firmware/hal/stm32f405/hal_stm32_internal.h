/* Shared between the files of hal/stm32f405 only. */
#ifndef HAL_STM32_INTERNAL_H
#define HAL_STM32_INTERNAL_H

#include <stdbool.h>
#include <stdint.h>
#include "hal_stm32.h"

/* NVIC priorities (0 highest): UART receive beats SysTick so no byte is lost at 1 Mbit/s. */
#define HAL_PRIO_UART    1u
#define HAL_PRIO_SYSTICK 2u

extern hal_stm32_stats hal_stm32_counters;

/* Bring-up, in this order, from hal_init. */
void hal_time_init(const board_clock *clock);
void hal_link_init(const board_clock *clock);
void hal_bus_init(const board_clock *clock);

/* Waiting for a byte under QEMU: sleep until the next interrupt (a spinning guest starves QEMU's
 * I/O thread); returns at once on the chip. */
void hal_time_idle(void);

/* Main loop: true when a control tick is due (not yet taken). */
bool hal_time_tick_due(void);
bool hal_link_rx_ready(void);
/* Moves queued link bytes into USART1 while it can take them (see hal_link.c). */
void hal_link_pump(void);
bool hal_bus_rx_ready(void);

/* Pin helpers (port 0 = A ...). */
void hal_gpio_mode(uint32_t port, uint32_t pin, uint32_t mode, uint32_t pull, bool open_drain);
void hal_gpio_af(uint32_t port, uint32_t pin, uint32_t af);
void hal_gpio_write(uint32_t port, uint32_t pin, bool high);

void hal_nvic_enable(uint32_t irq, uint32_t priority);

/* USART BRR for a bit rate at 16x oversampling: the clock divided by the rate, rounded. */
uint32_t hal_usart_brr(uint32_t pclk_hz, uint32_t baud);

static inline uint32_t hal_irq_save(void) {
    uint32_t primask;
    __asm volatile("mrs %0, primask\n cpsid i" : "=r"(primask)::"memory");
    return primask;
}

static inline void hal_irq_restore(uint32_t primask) {
    __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
}

#endif
