/* Host link on USART1 (APB2), PA9 = TX, PA10 = RX, 1,000,000 baud 8N1. Receive: RXNE interrupt ->
 * ring. Transmit: ring -> TXE interrupt, enabled while the ring holds bytes. The ISR only moves
 * bytes and counts errors. The main loop also primes the transmitter (hal_link_pump: bytes into DR
 * while TXE is set): on the chip that is the first byte of a burst, and on QEMU 7.2, whose USART
 * model raises no TXE interrupt and sends synchronously, it is the whole transmit path. */
#include "hal.h"
#include "hal_stm32_internal.h"
#include "stm32_ring.h"
#include "stm32f405/stm32f405_regs.h"

#define LINK_BAUD    1000000u
#define LINK_RX_SIZE 1024u /* three largest stuffed frames (328 bytes each) */
#define LINK_TX_SIZE 1024u

static uint8_t link_rx_buf[LINK_RX_SIZE];
static uint8_t link_tx_buf[LINK_TX_SIZE];
static stm32_ring link_rx = {link_rx_buf, LINK_RX_SIZE - 1u, 0u, 0u};
static stm32_ring link_tx = {link_tx_buf, LINK_TX_SIZE - 1u, 0u, 0u};

void USART1_IRQHandler(void);
void USART1_IRQHandler(void) {
    uint32_t sr = USART_SR(USART1_BASE);
    if ((sr & (USART_SR_RXNE | USART_SR_ORE | USART_SR_FE | USART_SR_NF | USART_SR_PE)) != 0u) {
        uint8_t b = (uint8_t)USART_DR(USART1_BASE); /* SR then DR read clears the error flags */
        if ((sr & (USART_SR_ORE | USART_SR_FE | USART_SR_NF | USART_SR_PE)) != 0u) {
            hal_stm32_counters.link_rx_errors++;
        }
        if ((sr & USART_SR_RXNE) != 0u && !stm32_ring_put(&link_rx, b)) {
            hal_stm32_counters.link_rx_dropped++;
        }
    }
    if ((sr & USART_SR_TXE) != 0u && (USART_CR1(USART1_BASE) & USART_CR1_TXEIE) != 0u) {
        uint8_t b;
        if (stm32_ring_get(&link_tx, &b)) {
            USART_DR(USART1_BASE) = b;
        } else {
            USART_CR1(USART1_BASE) &= ~USART_CR1_TXEIE;
        }
    }
}

void hal_link_init(const board_clock *clock) {
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    RCC_APB2ENR |= RCC_APB2ENR_USART1EN;
    (void)RCC_APB2ENR; /* errata ES0182: wait after a clock enable; a read-back does */
    hal_gpio_af(GPIO_PORT_A, 9u, GPIO_AF_USART12);
    hal_gpio_af(GPIO_PORT_A, 10u, GPIO_AF_USART12);
    hal_gpio_mode(GPIO_PORT_A, 9u, GPIO_MODE_AF, GPIO_PULL_NONE, false);
    hal_gpio_mode(GPIO_PORT_A, 10u, GPIO_MODE_AF, GPIO_PULL_UP, false);

    USART_CR1(USART1_BASE) = 0u;
    USART_CR2(USART1_BASE) = 0u;
    USART_CR3(USART1_BASE) = 0u;
    USART_BRR(USART1_BASE) = hal_usart_brr(clock->pclk2_hz, LINK_BAUD);
    USART_CR1(USART1_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    hal_nvic_enable(IRQ_USART1, HAL_PRIO_UART);
}

size_t hal_link_read(uint8_t *buf, size_t max) {
    hal_link_pump();
    if (buf == NULL) {
        return 0u;
    }
    return stm32_ring_read(&link_rx, buf, max);
}

void hal_link_pump(void) {
    uint32_t primask = hal_irq_save();
    uint8_t b;
    uint16_t budget = stm32_ring_count(&link_tx);
    while (budget-- > 0u && (USART_SR(USART1_BASE) & USART_SR_TXE) != 0u && stm32_ring_get(&link_tx, &b)) {
        USART_DR(USART1_BASE) = b;
    }
    if (stm32_ring_count(&link_tx) != 0u) {
        USART_CR1(USART1_BASE) |= USART_CR1_TXEIE;
    }
    hal_irq_restore(primask);
}

size_t hal_link_write(const uint8_t *buf, size_t len) {
    if (buf == NULL) {
        return 0u;
    }
    size_t n = 0;
    while (n < len && stm32_ring_put(&link_tx, buf[n])) {
        ++n;
    }
    hal_link_pump();
    return n;
}

bool hal_link_rx_ready(void) {
    return stm32_ring_count(&link_rx) != 0u;
}
