#include "seg_queue.h"

#include <string.h>

void seg_queue_init(seg_queue *q) {
    memset(q, 0, sizeof(*q));
}

brace_err seg_queue_push(seg_queue *q, const brace_segment_t *s) {
    if (q->count >= SEG_QUEUE_CAPACITY) {
        return BRACE_ERR_FULL;
    }
    q->items[(q->head + q->count) % SEG_QUEUE_CAPACITY] = *s;
    q->count++;
    return BRACE_OK;
}

brace_err seg_queue_pop(seg_queue *q, brace_segment_t *out) {
    if (q->count == 0) {
        return BRACE_ERR_EMPTY;
    }
    *out = q->items[q->head];
    q->head = (uint8_t)((q->head + 1u) % SEG_QUEUE_CAPACITY);
    q->count--;
    return BRACE_OK;
}

const brace_segment_t *seg_queue_peek(const seg_queue *q, uint8_t k) {
    return k < q->count ? &q->items[(q->head + k) % SEG_QUEUE_CAPACITY] : NULL;
}

void seg_queue_drop_newest(seg_queue *q, uint8_t n) {
    q->count = n < q->count ? (uint8_t)(q->count - n) : 0u;
}

uint8_t seg_queue_count(const seg_queue *q) {
    return q->count;
}
uint8_t seg_queue_free(const seg_queue *q) {
    return (uint8_t)(SEG_QUEUE_CAPACITY - q->count);
}
void seg_queue_clear(seg_queue *q) {
    q->head = 0;
    q->count = 0;
}
