/* Fixed-capacity FIFO of trajectory segments waiting to run (no allocation). */
#ifndef SEG_QUEUE_H
#define SEG_QUEUE_H
#include <stdbool.h>
#include <stdint.h>
#include "brace_err.h"
#include "brace_segment_t.h"

#define SEG_QUEUE_CAPACITY 16u

typedef struct {
    brace_segment_t items[SEG_QUEUE_CAPACITY];
    uint8_t head;
    uint8_t count;
} seg_queue;

void seg_queue_init(seg_queue *q);
/* BRACE_ERR_FULL when there is no room (the segment is not queued). */
brace_err seg_queue_push(seg_queue *q, const brace_segment_t *s);
/* BRACE_ERR_EMPTY when there is nothing to take. */
brace_err seg_queue_pop(seg_queue *q, brace_segment_t *out);
/* The k-th segment from the head (0: the next to run), NULL when there are not that many. */
const brace_segment_t *seg_queue_peek(const seg_queue *q, uint8_t k);
/* Forget the n most recently pushed segments (all of them when there are fewer). */
void seg_queue_drop_newest(seg_queue *q, uint8_t n);
uint8_t seg_queue_count(const seg_queue *q);
uint8_t seg_queue_free(const seg_queue *q);
void seg_queue_clear(seg_queue *q);

#endif
