/* libFuzzer target: the byte-at-a-time link receiver (link_rx_feed) over an arbitrary byte stream.
 * Every frame it accepts must obey LINK.md (payload <= 320 bytes, valid flags) and re-encode to a
 * frame that decodes to the same fields; every rejection must be counted exactly once. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "link_frame.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static link_rx rx;

static void check_frame(const link_frame *f) {
    uint8_t wire[LINK_MAX_WIRE];
    uint8_t scratch[LINK_MAX_FRAME];
    link_frame again;
    if (f->payload_len > LINK_MAX_PAYLOAD) {
        abort();
    }
    const size_t n = link_frame_encode(f, wire, sizeof(wire));
    if (n < 2u || n > LINK_MAX_WIRE || wire[n - 1u] != 0u) {
        abort(); /* an accepted frame must be encodable */
    }
    if (link_frame_decode(wire, n - 1u, scratch, sizeof(scratch), &again) != BRACE_OK || again.seq != f->seq ||
        again.ack != f->ack || again.flags != f->flags || again.payload_len != f->payload_len ||
        (f->payload_len > 0u && memcmp(again.payload, f->payload, f->payload_len) != 0)) {
        abort();
    }
}

static uint32_t counted(const link_rx_counters *c) {
    return c->frames + c->size_errors + c->cobs_errors + c->crc_errors + c->flag_errors;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    link_rx_init(&rx);
    uint32_t outcomes = 0;
    for (size_t i = 0; i < size; i++) {
        link_frame f;
        const brace_err err = link_rx_feed(&rx, data[i], &f);
        if (err == BRACE_OK) {
            check_frame(&f);
        }
        if (err != BRACE_ERR_EMPTY) {
            outcomes++;
        }
        if (counted(&rx.counters) != outcomes || rx.len > sizeof(rx.buf)) {
            abort(); /* every outcome counted once, buffer never overrun */
        }
    }
    return 0;
}
