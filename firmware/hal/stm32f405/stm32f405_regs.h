/* The few STM32F405 and Cortex-M4 registers the brace HAL and board code touch, written from
 * RM0090 (STM32F405/415 reference manual, rev. 19) and the ARMv7-M Architecture Reference Manual.
 * Addresses and bit positions only: no vendor header, no CMSIS. Every access is volatile 32-bit. */
#ifndef STM32F405_REGS_H
#define STM32F405_REGS_H

#include <stdint.h>

#define STM32_REG(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* ---- Cortex-M4 system control space (ARMv7-M ARM, B3) ------------------------------------ */
#define SYST_CSR           STM32_REG(0xE000E010u) /* SysTick control and status */
#define SYST_RVR           STM32_REG(0xE000E014u) /* reload value (24 bits) */
#define SYST_CVR           STM32_REG(0xE000E018u) /* current value (24 bits, counts down) */
#define SYST_CSR_ENABLE    (1u << 0)
#define SYST_CSR_TICKINT   (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2) /* 1 = processor clock (HCLK), 0 = HCLK/8 */
#define SYST_CSR_COUNTFLAG (1u << 16)
#define SYST_MAX_RELOAD    0x00FFFFFFu

#define NVIC_ISER(n)       STM32_REG(0xE000E100u + 4u * (n)) /* set-enable, 32 IRQs per word */
#define NVIC_IPR_BYTE(irq) (*(volatile uint8_t *)(uintptr_t)(0xE000E400u + (irq)))

#define SCB_ICSR                 STM32_REG(0xE000ED04u)
#define SCB_ICSR_PENDSTSET       (1u << 26) /* SysTick exception pending */
#define SCB_VTOR                 STM32_REG(0xE000ED08u)
#define SCB_AIRCR                STM32_REG(0xE000ED0Cu)
#define SCB_AIRCR_VECTKEY        (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ    (1u << 2)
#define SCB_SCR                  STM32_REG(0xE000ED10u)
#define SCB_CCR                  STM32_REG(0xE000ED14u)
#define SCB_CCR_DIV_0_TRP        (1u << 4)
#define SCB_SHPR3                STM32_REG(0xE000ED20u) /* bits 31:24 SysTick priority, 23:16 PendSV */
#define SCB_SHCSR                STM32_REG(0xE000ED24u)
#define SCB_SHCSR_MEMFAULTENA    (1u << 16)
#define SCB_SHCSR_BUSFAULTENA    (1u << 17)
#define SCB_SHCSR_USGFAULTENA    (1u << 18)
#define SCB_CFSR                 STM32_REG(0xE000ED28u)
#define SCB_HFSR                 STM32_REG(0xE000ED2Cu)
#define SCB_CPACR                STM32_REG(0xE000ED88u)
#define SCB_CPACR_CP10_CP11_FULL (0xFu << 20)
#define CORE_DEMCR               STM32_REG(0xE000EDFCu)
#define CORE_DEMCR_TRCENA        (1u << 24)

#define DWT_CTRL           STM32_REG(0xE0001000u)
#define DWT_CYCCNT         STM32_REG(0xE0001004u)
#define DWT_CTRL_CYCCNTENA (1u << 0)
#define DWT_CTRL_NOCYCCNT  (1u << 25)

/* Priority bits implemented by the STM32F4 NVIC: the upper 4 of each 8-bit field. */
#define STM32_PRIO(p) ((uint8_t)((p) << 4))

/* ---- RCC (RM0090 7.3) -------------------------------------------------------------------- */
#define RCC_BASE    0x40023800u
#define RCC_CR      STM32_REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR STM32_REG(RCC_BASE + 0x04u)
#define RCC_CFGR    STM32_REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR STM32_REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR STM32_REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR STM32_REG(RCC_BASE + 0x44u)
#define RCC_CSR     STM32_REG(RCC_BASE + 0x74u)

#define RCC_CR_HSION  (1u << 0)
#define RCC_CR_HSIRDY (1u << 1)
#define RCC_CR_HSEON  (1u << 16)
#define RCC_CR_HSERDY (1u << 17)
#define RCC_CR_HSEBYP (1u << 18)
#define RCC_CR_PLLON  (1u << 24)
#define RCC_CR_PLLRDY (1u << 25)

#define RCC_PLLCFGR_M(m)    ((uint32_t)(m) << 0)                /* 2..63, VCO input = source / M (1-2 MHz) */
#define RCC_PLLCFGR_N(n)    ((uint32_t)(n) << 6)                /* 50..432, VCO = input * N (100-432 MHz) */
#define RCC_PLLCFGR_P(p)    ((uint32_t)(((p) / 2u) - 1u) << 16) /* P = 2,4,6,8 -> 0..3 */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q)    ((uint32_t)(q) << 24) /* 2..15, USB clock = VCO / Q (48 MHz) */

#define RCC_CFGR_SW_MASK    (3u << 0)
#define RCC_CFGR_SW_HSI     (0u << 0)
#define RCC_CFGR_SW_PLL     (2u << 0)
#define RCC_CFGR_SWS_MASK   (3u << 2)
#define RCC_CFGR_SWS_PLL    (2u << 2)
#define RCC_CFGR_HPRE_MASK  (0xFu << 4) /* 0xxx = AHB /1 */
#define RCC_CFGR_PPRE1_MASK (7u << 10)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10)
#define RCC_CFGR_PPRE2_MASK (7u << 13)
#define RCC_CFGR_PPRE2_DIV2 (4u << 13)

#define RCC_AHB1ENR_GPIOAEN  (1u << 0)
#define RCC_AHB1ENR_GPIOBEN  (1u << 1)
#define RCC_AHB1ENR_GPIOCEN  (1u << 2)
#define RCC_APB1ENR_USART2EN (1u << 17)
#define RCC_APB1ENR_PWREN    (1u << 28)
#define RCC_APB2ENR_USART1EN (1u << 4)

/* RCC_CSR reset flags (bits 31..25) and their clear bit. */
#define RCC_CSR_RMVF       (1u << 24)
#define RCC_CSR_FLAGS_MASK 0xFE000000u

/* ---- PWR and FLASH interface (RM0090 5.4, 3.9) --------------------------------------------- */
#define PWR_CR     STM32_REG(0x40007000u)
#define PWR_CR_VOS (1u << 14) /* regulator scale 1: needed for 168 MHz */

#define FLASH_ACR              STM32_REG(0x40023C00u)
#define FLASH_ACR_LATENCY_MASK 7u
#define FLASH_ACR_PRFTEN       (1u << 8)
#define FLASH_ACR_ICEN         (1u << 9)
#define FLASH_ACR_DCEN         (1u << 10)

/* ---- GPIO (RM0090 8.4) ----------------------------------------------------------------------- */
#define GPIO_BASE(port) (0x40020000u + 0x400u * (uint32_t)(port)) /* port 0 = A, 1 = B, ... */
#define GPIO_MODER(p)   STM32_REG(GPIO_BASE(p) + 0x00u)
#define GPIO_OTYPER(p)  STM32_REG(GPIO_BASE(p) + 0x04u)
#define GPIO_OSPEEDR(p) STM32_REG(GPIO_BASE(p) + 0x08u)
#define GPIO_PUPDR(p)   STM32_REG(GPIO_BASE(p) + 0x0Cu)
#define GPIO_IDR(p)     STM32_REG(GPIO_BASE(p) + 0x10u)
#define GPIO_BSRR(p)    STM32_REG(GPIO_BASE(p) + 0x18u)
#define GPIO_AFR(p, n)  STM32_REG(GPIO_BASE(p) + 0x20u + 4u * (n)) /* n 0 = AFRL, 1 = AFRH */

#define GPIO_MODE_INPUT  0u
#define GPIO_MODE_OUTPUT 1u
#define GPIO_MODE_AF     2u
#define GPIO_PULL_NONE   0u
#define GPIO_PULL_UP     1u
#define GPIO_SPEED_HIGH  2u /* "fast": enough edge rate for 1 Mbit/s */
#define GPIO_AF_USART12  7u /* AF7 = USART1..3 */

#define GPIO_PORT_A 0u
#define GPIO_PORT_B 1u
#define GPIO_PORT_C 2u

/* ---- USART (RM0090 30.6) --------------------------------------------------------------------- */
#define USART1_BASE  0x40011000u /* APB2 */
#define USART2_BASE  0x40004400u /* APB1 */
#define USART_SR(b)  STM32_REG((b) + 0x00u)
#define USART_DR(b)  STM32_REG((b) + 0x04u)
#define USART_BRR(b) STM32_REG((b) + 0x08u)
#define USART_CR1(b) STM32_REG((b) + 0x0Cu)
#define USART_CR2(b) STM32_REG((b) + 0x10u)
#define USART_CR3(b) STM32_REG((b) + 0x14u)

#define USART_SR_PE      (1u << 0)
#define USART_SR_FE      (1u << 1)
#define USART_SR_NF      (1u << 2)
#define USART_SR_ORE     (1u << 3)
#define USART_SR_RXNE    (1u << 5)
#define USART_SR_TC      (1u << 6)
#define USART_SR_TXE     (1u << 7)
#define USART_CR1_RE     (1u << 2)
#define USART_CR1_TE     (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TXEIE  (1u << 7)
#define USART_CR1_UE     (1u << 13)
#define USART_CR3_EIE    (1u << 0)
#define USART_CR3_HDSEL  (1u << 3) /* single-wire half-duplex: RX internally tied to TX */

#define IRQ_USART1      37u
#define IRQ_USART2      38u
#define STM32_IRQ_COUNT 82u /* IRQ 0..81 on the STM32F405 (81 = FPU) */

/* ---- Device electronic signature (RM0090 39.1) ---------------------------------------------- */
#define STM32_UID_BASE 0x1FFF7A10u /* 96-bit unique ID, three words */

#endif
