/* Board support for the STM32F405 controller: pin choices, the clock tree, and a record that
 * survives resets (boot counter, last fault). Defaults match an Olimex STM32-H405 style board
 * (8 MHz crystal, LED on PC12); override any BRACE_* below with -D at build time. */
#ifndef BOARD_STM32F405_H
#define BOARD_STM32F405_H

#include <stdint.h>

/* External crystal (Hz): a whole number of MHz, 4..26 (RM0090 HSE range). */
#ifndef BRACE_HSE_HZ
#define BRACE_HSE_HZ 8000000u
#endif
/* 1 = an external clock signal on OSC_IN instead of a crystal (HSE bypass). */
#ifndef BRACE_HSE_BYPASS
#define BRACE_HSE_BYPASS 0
#endif

/* Status LED: port (0 = A, 1 = B, 2 = C), pin 0..15, and whether a high level lights it. */
#ifndef BRACE_LED_PORT
#define BRACE_LED_PORT 2u
#endif
#ifndef BRACE_LED_PIN
#define BRACE_LED_PIN 12u
#endif
#ifndef BRACE_LED_ACTIVE_HIGH
#define BRACE_LED_ACTIVE_HIGH 1
#endif

/* AX-12 bus on USART2. Default: single-wire half-duplex (HDSEL) on PA2, open drain with pull-up.
 * BRACE_BUS_DIR_PIN=1 selects a tristate buffer (74LVC2G241 or similar) instead: PA2 = TX and
 * PA3 = RX, push-pull, full-duplex USART, and a direction pin high while transmitting. */
#ifndef BRACE_BUS_DIR_PIN
#define BRACE_BUS_DIR_PIN 0
#endif
#ifndef BRACE_BUS_DIR_PORT
#define BRACE_BUS_DIR_PORT 0u
#endif
#ifndef BRACE_BUS_DIR_PIN_NUMBER
#define BRACE_BUS_DIR_PIN_NUMBER 1u
#endif
/* HDSEL mode only: 1 drives PA2 push-pull instead of open drain (only for a bus with nothing else
 * driving it high; RM0090 asks for open drain or a released line when not transmitting). */
#ifndef BRACE_BUS_PUSH_PULL
#define BRACE_BUS_PUSH_PULL 0
#endif

/* How the core is clocked, as found by board_clock_init. */
typedef enum {
    BOARD_CLOCK_PLL_HSE = 0, /* HSE -> PLL -> 168 MHz, APB1 42 MHz, APB2 84 MHz */
    BOARD_CLOCK_HSI,         /* a ready flag timed out: the 16 MHz reset clock, all buses /1 */
    BOARD_CLOCK_EMULATED     /* the RCC does not answer (QEMU): the machine's fixed 168 MHz */
} board_clock_source;

/* Which step of the clock bring-up failed (BOARD_CLOCK_STEP_NONE when the PLL runs). */
typedef enum {
    BOARD_CLOCK_STEP_NONE = 0,
    BOARD_CLOCK_STEP_HSE,   /* HSERDY never came: no crystal, or it does not oscillate */
    BOARD_CLOCK_STEP_PLL,   /* PLLRDY never came */
    BOARD_CLOCK_STEP_FLASH, /* flash wait states did not read back */
    BOARD_CLOCK_STEP_SWITCH /* SWS never showed the PLL as system clock */
} board_clock_step;

typedef struct {
    board_clock_source source;
    board_clock_step failed_step;
    uint32_t sysclk_hz;   /* core and SysTick (processor clock source) */
    uint32_t pclk1_hz;    /* APB1: USART2 */
    uint32_t pclk2_hz;    /* APB2: USART1 */
    uint32_t poll_spins;  /* iterations of the ready-flag polls (varies from boot to boot) */
    uint32_t reset_flags; /* RCC_CSR bits 31..25 as found at boot (then cleared) */
} board_clock;

/* HSE -> PLL 168 MHz with every ready-flag poll bounded by a SysTick-timed deadline; on a timeout
 * the reset clock is kept and the failing step recorded. Leaves SysTick stopped. Call once, first. */
void board_clock_init(board_clock *out);
const char *board_clock_source_name(board_clock_source source);

/* Survives resets (not zeroed by startup): boot counter and the last fault, if any. */
#define BOARD_PERSIST_MAGIC 0xB7ACE001u
typedef struct {
    uint32_t magic;
    uint32_t check; /* ~magic ^ boot_count: detects a garbage record after power-up */
    uint32_t boot_count;
    uint32_t fault_count;
    uint32_t fault_exception; /* IPSR of the last fault (3 hard, 4 mem, 5 bus, 6 usage), 0 none */
    uint32_t fault_pc;        /* stacked PC of the last fault */
    uint32_t fault_cfsr;      /* SCB CFSR at the last fault */
} board_persist_record;

/* Validates the record (fresh after power-up), counts this boot, returns it. */
board_persist_record *board_persist(void);

/* Software reset through AIRCR.SYSRESETREQ. */
void board_reset(void) __attribute__((noreturn));

#endif
