/* STM32F405 bring-up (hal_init), pins, the LED and the boot id. */
#include "hal.h"
#include "hal_stm32_internal.h"
#include "stm32f405/stm32f405_regs.h"

hal_stm32_stats hal_stm32_counters;
static board_clock init_clock;
static uint32_t init_boot_id;

void hal_gpio_mode(uint32_t port, uint32_t pin, uint32_t mode, uint32_t pull, bool open_drain) {
    uint32_t shift2 = pin * 2u;
    GPIO_OSPEEDR(port) = (GPIO_OSPEEDR(port) & ~(3u << shift2)) | (GPIO_SPEED_HIGH << shift2);
    GPIO_OTYPER(port) = (GPIO_OTYPER(port) & ~(1u << pin)) | ((open_drain ? 1u : 0u) << pin);
    GPIO_PUPDR(port) = (GPIO_PUPDR(port) & ~(3u << shift2)) | (pull << shift2);
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << shift2)) | (mode << shift2);
}

void hal_gpio_af(uint32_t port, uint32_t pin, uint32_t af) {
    uint32_t shift4 = (pin % 8u) * 4u;
    GPIO_AFR(port, pin / 8u) = (GPIO_AFR(port, pin / 8u) & ~(0xFu << shift4)) | (af << shift4);
}

void hal_gpio_write(uint32_t port, uint32_t pin, bool high) {
    GPIO_BSRR(port) = high ? (1u << pin) : (1u << (pin + 16u));
}

void hal_nvic_enable(uint32_t irq, uint32_t priority) {
    NVIC_IPR_BYTE(irq) = STM32_PRIO(priority);
    NVIC_ISER(irq / 32u) = 1u << (irq % 32u);
}

uint32_t hal_usart_brr(uint32_t pclk_hz, uint32_t baud) {
    return (pclk_hz + baud / 2u) / baud;
}

/* A 32-bit mix with full avalanche (xor-shift / multiply rounds). */
static uint32_t init_mix(uint32_t h, uint32_t v) {
    h ^= v;
    h ^= h >> 16;
    h *= 0x7FEB352Du;
    h ^= h >> 15;
    h *= 0x846CA68Bu;
    h ^= h >> 16;
    return h;
}

/* Different on every boot: the boot counter in no-init RAM (a fresh record after power-up), mixed
 * with the 96-bit unique ID (so two boards differ) and the spin count of the clock polls (which
 * varies with the host's speed under emulation). The unique ID is not mapped in QEMU: skipped. */
static uint32_t init_make_boot_id(const board_clock *clock, const board_persist_record *persist) {
    uint32_t h = 0x62726163u; /* "brac" */
    if (clock->source != BOARD_CLOCK_EMULATED) {
        for (uint32_t i = 0; i < 3u; ++i) {
            h = init_mix(h, STM32_REG(STM32_UID_BASE + 4u * i));
        }
    }
    h = init_mix(h, persist->boot_count);
    h = init_mix(h, clock->poll_spins);
    h = init_mix(h, clock->reset_flags);
    return h != 0u ? h : 1u;
}

brace_err hal_init(int argc, char **argv) {
    (void)argc;
    (void)argv;
    board_clock_init(&init_clock);
    const board_persist_record *persist = board_persist();

    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN;
    (void)RCC_AHB1ENR;
    hal_led(false);
    hal_gpio_mode(BRACE_LED_PORT, BRACE_LED_PIN, GPIO_MODE_OUTPUT, GPIO_PULL_NONE, false);

    hal_time_init(&init_clock);
    hal_link_init(&init_clock);
    hal_bus_init(&init_clock);
    init_boot_id = init_make_boot_id(&init_clock, persist);
    __asm volatile("cpsie i" ::: "memory");
    return BRACE_OK;
}

void hal_led(bool on) {
    hal_gpio_write(BRACE_LED_PORT, BRACE_LED_PIN, BRACE_LED_ACTIVE_HIGH ? on : !on);
}

uint32_t hal_boot_id(void) {
    return init_boot_id;
}

bool hal_should_exit(void) {
    return false;
}

const hal_stm32_stats *hal_stm32_stats_get(void) {
    return &hal_stm32_counters;
}

const board_clock *hal_stm32_clock(void) {
    return &init_clock;
}
