/* STM32F405 start-up: the vector table, the reset handler (FPU access on before any C runs, .data
 * copied from flash, .bss zeroed, .noinit left alone) and the fault handlers. A fault is recorded in
 * the no-init record (board.h) and the chip resets, so the next boot can report it. */
#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include "board.h"
#include "stm32f405/stm32f405_regs.h"

/* Linker script symbols (stm32f405.ld). */
extern uint32_t _estack;
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss;

int main(void);
void Reset_Handler(void);
void startup_c(void);
void Default_Handler(void);
void Fault_Handler(void);
void startup_fault_record(const uint32_t *frame);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void USART1_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void USART2_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

typedef union {
    void (*handler)(void);
    void *stack;
} vector_entry;

#define VD                                                                                                             \
    { .handler = Default_Handler }
#define VD4 VD, VD, VD, VD
#define VD8 VD4, VD4

/* 16 system exceptions, then IRQ 0..81 (RM0090 table 61). */
__attribute__((section(".isr_vector"), used)) const vector_entry startup_vectors[16u + STM32_IRQ_COUNT] = {
    {.stack = &_estack},
    {.handler = Reset_Handler},
    {.handler = NMI_Handler},
    {.handler = Fault_Handler}, /* HardFault */
    {.handler = Fault_Handler}, /* MemManage */
    {.handler = Fault_Handler}, /* BusFault */
    {.handler = Fault_Handler}, /* UsageFault */
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = 0},
    {.handler = SVC_Handler},
    {.handler = DebugMon_Handler},
    {.handler = 0},
    {.handler = PendSV_Handler},
    {.handler = SysTick_Handler},
    /* IRQ 0..31 */
    VD8,
    VD8,
    VD8,
    VD8,
    /* IRQ 32..36 */
    VD4,
    VD,
    {.handler = USART1_IRQHandler}, /* IRQ 37 */
    {.handler = USART2_IRQHandler}, /* IRQ 38 */
    /* IRQ 39..81 (43 entries) */
    VD8,
    VD8,
    VD8,
    VD8,
    VD8,
    VD,
    VD,
    VD,
};

/* The FPU (CP10/CP11) must be enabled before the first floating-point instruction, and the C
 * start-up below is compiled with -mfloat-abi=hard: do it in assembly, then barrier. */
__attribute__((naked, noreturn)) void Reset_Handler(void) {
    __asm volatile("movw r0, #0xED88\n"
                   "movt r0, #0xE000\n"
                   "ldr  r1, [r0]\n"
                   "orr  r1, r1, #0x00F00000\n"
                   "str  r1, [r0]\n"
                   "dsb\n"
                   "isb\n"
                   "b    startup_c\n");
}

__attribute__((noreturn)) void startup_c(void) {
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata; ++dst, ++src) {
        *dst = *src;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss; ++dst) {
        *dst = 0u;
    }
    SCB_VTOR = (uint32_t)(uintptr_t)startup_vectors;
    SCB_CCR |= SCB_CCR_DIV_0_TRP;
    SCB_SHCSR |= SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA;
    __asm volatile("dsb\nisb" ::: "memory");
    (void)main();
    board_reset();
}

/* newlib's allocator asks here for memory: there is none (the firmware never allocates). */
void *_sbrk(ptrdiff_t increment);
void *_sbrk(ptrdiff_t increment) {
    (void)increment;
    errno = ENOMEM;
    return (void *)-1;
}

/* ---- survives resets ------------------------------------------------------------------------ */
__attribute__((section(".noinit"))) static board_persist_record startup_persist;
static int startup_persist_counted;

static int persist_valid(const board_persist_record *r) {
    return r->magic == BOARD_PERSIST_MAGIC && r->check == (~r->magic ^ r->boot_count);
}

board_persist_record *board_persist(void) {
    board_persist_record *r = &startup_persist;
    if (!persist_valid(r)) {
        /* After power-up SRAM holds noise: keep some of it as the starting count (boot ids of
         * successive power-ups then differ too). */
        r->boot_count = r->boot_count ^ r->check ^ r->fault_pc;
        r->magic = BOARD_PERSIST_MAGIC;
        r->fault_count = 0u;
        r->fault_exception = 0u;
        r->fault_pc = 0u;
        r->fault_cfsr = 0u;
    }
    if (!startup_persist_counted) {
        startup_persist_counted = 1;
        r->boot_count++;
    }
    r->check = ~r->magic ^ r->boot_count;
    return r;
}

void board_reset(void) {
    __asm volatile("dsb" ::: "memory");
    SCB_AIRCR = SCB_AIRCR_VECTKEY | SCB_AIRCR_SYSRESETREQ;
    __asm volatile("dsb" ::: "memory");
    for (;;) {
        __asm volatile("nop");
    }
}

/* frame: the exception stack frame (r0-r3, r12, lr, pc, xpsr), or NULL for a non-fault IRQ. */
void startup_fault_record(const uint32_t *frame) {
    uint32_t ipsr;
    __asm volatile("mrs %0, ipsr" : "=r"(ipsr));
    board_persist_record *r = &startup_persist;
    if (persist_valid(r)) {
        r->fault_count++;
        r->fault_exception = ipsr & 0x1FFu;
        r->fault_pc = frame != 0 ? frame[6] : 0u;
        r->fault_cfsr = SCB_CFSR;
    }
    board_reset();
}

/* Picks the stack the faulting code used (EXC_RETURN bit 2) and records the fault. */
__attribute__((naked)) void Fault_Handler(void) {
    __asm volatile("tst   lr, #4\n"
                   "ite   eq\n"
                   "mrseq r0, msp\n"
                   "mrsne r0, psp\n"
                   "b     startup_fault_record\n");
}

/* An interrupt nobody enabled: record it like a fault (no stacked PC) and reset. */
void Default_Handler(void) {
    startup_fault_record(0);
}
