/* Single-producer single-consumer byte ring shared between one ISR and the main loop. The producer
 * only writes head, the consumer only writes tail; both are free-running 16-bit counters, so the
 * fill level is (uint16_t)(head - tail). Capacity is a power of two up to 32768. Cortex-M4 is
 * single-core and does not reorder these accesses as seen by its own ISRs, so volatile plus a
 * compiler barrier is enough. */
#ifndef STM32_RING_H
#define STM32_RING_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    uint8_t *buf;
    uint16_t mask;          /* capacity - 1 */
    volatile uint16_t head; /* next write position (producer) */
    volatile uint16_t tail; /* next read position (consumer) */
} stm32_ring;

#define STM32_RING_BARRIER() __asm volatile("" ::: "memory")

static inline uint16_t stm32_ring_count(const stm32_ring *r) {
    return (uint16_t)(r->head - r->tail);
}

static inline uint16_t stm32_ring_free(const stm32_ring *r) {
    return (uint16_t)(r->mask + 1u - stm32_ring_count(r));
}

/* Producer: false (byte dropped) when full. */
static inline bool stm32_ring_put(stm32_ring *r, uint8_t b) {
    uint16_t h = r->head;
    if ((uint16_t)(h - r->tail) > r->mask) {
        return false;
    }
    r->buf[h & r->mask] = b;
    STM32_RING_BARRIER();
    r->head = (uint16_t)(h + 1u);
    return true;
}

/* Consumer: false when empty. */
static inline bool stm32_ring_get(stm32_ring *r, uint8_t *b) {
    uint16_t t = r->tail;
    if (t == r->head) {
        return false;
    }
    *b = r->buf[t & r->mask];
    STM32_RING_BARRIER();
    r->tail = (uint16_t)(t + 1u);
    return true;
}

/* Consumer: the byte offset bytes after tail (offset < count). */
static inline uint8_t stm32_ring_peek(const stm32_ring *r, uint16_t offset) {
    return r->buf[(uint16_t)(r->tail + offset) & r->mask];
}

/* Consumer: drops n bytes (n <= count). */
static inline void stm32_ring_drop(stm32_ring *r, uint16_t n) {
    STM32_RING_BARRIER();
    r->tail = (uint16_t)(r->tail + n);
}

/* Consumer: up to max bytes into out; returns how many. */
static inline size_t stm32_ring_read(stm32_ring *r, uint8_t *out, size_t max) {
    size_t n = 0;
    while (n < max && stm32_ring_get(r, &out[n])) {
        ++n;
    }
    return n;
}

#endif
