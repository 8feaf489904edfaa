/* Clock tree bring-up for the STM32F405 (RM0090 section 7): HSE crystal -> PLL -> 168 MHz.
 * Every ready-flag poll has a deadline timed by SysTick counting the reset clock (HSI, 16 MHz), so a
 * missing crystal, or an emulator without an RCC (QEMU netduinoplus2), leaves the chip running on
 * the reset clock instead of hanging. */
#include "board.h"
#include "stm32f405/stm32f405_regs.h"

#define HSI_HZ        16000000u
#define SYSCLK_PLL_HZ 168000000u
/* VCO input 2 MHz (RM0090 recommends it to limit jitter), or 1 MHz for an odd-MHz crystal
 * (25 MHz on a Netduino Plus 2); VCO 336 MHz either way. */
#if (BRACE_HSE_HZ % 2000000u) == 0
#define PLL_INPUT_HZ 2000000u
#define PLL_N        168u
#else
#define PLL_INPUT_HZ 1000000u
#define PLL_N        336u
#endif
#define PLL_P             2u /* SYSCLK 168 MHz */
#define PLL_Q             7u /* USB/SDIO 48 MHz */
#define FLASH_WAIT_STATES 5u /* 168 MHz at 2.7-3.6 V (RM0090 3.5.1) */

/* Deadlines in counts of the 16 MHz reset clock (microseconds * 16). */
#define TIMEOUT_HSE_COUNTS    (100000u * 16u) /* crystal start-up: 100 ms */
#define TIMEOUT_PLL_COUNTS    (2000u * 16u)   /* PLL lock: typ. 100 us */
#define TIMEOUT_SWITCH_COUNTS (1000u * 16u)

#if (BRACE_HSE_HZ % PLL_INPUT_HZ) != 0 || BRACE_HSE_HZ < 4000000u || BRACE_HSE_HZ > 26000000u
#error "BRACE_HSE_HZ must be a whole number of MHz between 4 and 26"
#endif

/* SysTick as a free-running 24-bit down counter on the processor clock, no interrupt. */
static void clock_counter_start(void) {
    SYST_CSR = 0u;
    SYST_RVR = SYST_MAX_RELOAD;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_CLKSOURCE;
}

/* Polls until (*reg & mask) == want or timeout_counts of SysTick have elapsed. Counts its spins. */
static int clock_wait(volatile uint32_t *reg, uint32_t mask, uint32_t want, uint32_t timeout_counts, uint32_t *spins) {
    uint32_t last = SYST_CVR;
    uint32_t elapsed = 0u;
    while ((*reg & mask) != want) {
        uint32_t now = SYST_CVR;
        elapsed += (last - now) & SYST_MAX_RELOAD;
        last = now;
        ++*spins;
        if (elapsed >= timeout_counts) {
            return 0;
        }
    }
    return 1;
}

/* Back to the state after reset: HSI as system clock, PLL and HSE off, buses /1. */
static void clock_fall_back(void) {
    RCC_CFGR = (RCC_CFGR & ~(RCC_CFGR_SW_MASK | RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK)) |
               RCC_CFGR_SW_HSI;
    RCC_CR &= ~(RCC_CR_PLLON | RCC_CR_HSEON | RCC_CR_HSEBYP);
}

static board_clock_step clock_start_pll(uint32_t *spins) {
    RCC_APB1ENR |= RCC_APB1ENR_PWREN;
    PWR_CR |= PWR_CR_VOS;

    RCC_CR |= RCC_CR_HSEON | (BRACE_HSE_BYPASS ? RCC_CR_HSEBYP : 0u);
    if (!clock_wait(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY, TIMEOUT_HSE_COUNTS, spins)) {
        return BOARD_CLOCK_STEP_HSE;
    }
    RCC_PLLCFGR = RCC_PLLCFGR_M(BRACE_HSE_HZ / PLL_INPUT_HZ) | RCC_PLLCFGR_N(PLL_N) | RCC_PLLCFGR_P(PLL_P) |
                  RCC_PLLCFGR_SRC_HSE | RCC_PLLCFGR_Q(PLL_Q);
    RCC_CR |= RCC_CR_PLLON;
    if (!clock_wait(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, TIMEOUT_PLL_COUNTS, spins)) {
        return BOARD_CLOCK_STEP_PLL;
    }
    /* More wait states first (RM0090 3.5.1: check that the new latency reads back). */
    FLASH_ACR = FLASH_ACR_ICEN | FLASH_ACR_DCEN | FLASH_ACR_PRFTEN | FLASH_WAIT_STATES;
    if (!clock_wait(&FLASH_ACR, FLASH_ACR_LATENCY_MASK, FLASH_WAIT_STATES, TIMEOUT_SWITCH_COUNTS, spins)) {
        return BOARD_CLOCK_STEP_FLASH;
    }
    RCC_CFGR = (RCC_CFGR & ~(RCC_CFGR_HPRE_MASK | RCC_CFGR_PPRE1_MASK | RCC_CFGR_PPRE2_MASK)) | RCC_CFGR_PPRE1_DIV4 |
               RCC_CFGR_PPRE2_DIV2;
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
    if (!clock_wait(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, TIMEOUT_SWITCH_COUNTS, spins)) {
        return BOARD_CLOCK_STEP_SWITCH;
    }
    return BOARD_CLOCK_STEP_NONE;
}

void board_clock_init(board_clock *out) {
    /* HSIRDY is set from reset on the real chip (the core runs on the HSI). An RCC that reads
     * HSIRDY = 0 is not there: QEMU maps it as an unimplemented device reading all zeros. */
    const int rcc_present = (RCC_CR & RCC_CR_HSIRDY) != 0u;
    uint32_t spins = 0u;

    out->reset_flags = RCC_CSR & RCC_CSR_FLAGS_MASK;
    RCC_CSR |= RCC_CSR_RMVF;

    clock_counter_start();
    out->failed_step = clock_start_pll(&spins);
    SYST_CSR = 0u;
    out->poll_spins = spins;

    if (out->failed_step == BOARD_CLOCK_STEP_NONE) {
        out->source = BOARD_CLOCK_PLL_HSE;
        out->sysclk_hz = SYSCLK_PLL_HZ;
        out->pclk1_hz = SYSCLK_PLL_HZ / 4u;
        out->pclk2_hz = SYSCLK_PLL_HZ / 2u;
        return;
    }
    clock_fall_back();
    if (rcc_present) {
        out->source = BOARD_CLOCK_HSI;
        out->sysclk_hz = HSI_HZ;
        out->pclk1_hz = HSI_HZ;
        out->pclk2_hz = HSI_HZ;
    } else {
        /* QEMU clocks the CPU and SysTick at a fixed 168 MHz whatever the RCC is told; the USART
         * model ignores the baud rate, so the bus clocks only matter for the BRR value written. */
        out->source = BOARD_CLOCK_EMULATED;
        out->sysclk_hz = SYSCLK_PLL_HZ;
        out->pclk1_hz = HSI_HZ;
        out->pclk2_hz = HSI_HZ;
    }
}

const char *board_clock_source_name(board_clock_source source) {
    switch (source) {
        case BOARD_CLOCK_PLL_HSE:
            return "pll-hse";
        case BOARD_CLOCK_HSI:
            return "hsi";
        case BOARD_CLOCK_EMULATED:
            return "emulated";
    }
    return "unknown";
}
