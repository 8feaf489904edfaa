/* libFuzzer target: link_frame_decode on one stuffed frame. A decoded frame re-encodes to the
 * canonical COBS form, which decodes to the same fields; rejections return only the documented
 * codes. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "link_frame.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    uint8_t scratch2[LINK_MAX_FRAME];
    uint8_t wire[LINK_MAX_WIRE];
    link_frame f, g;
    /* a small scratch must be refused, never overrun: the first byte picks its size */
    const size_t cap = size > 0u && (data[0] & 0x80u) != 0u ? (size_t)(data[0] & 0x7Fu) * 3u : LINK_MAX_FRAME;
    const size_t len = size > 0u ? size - 1u : 0u;
    const uint8_t *stuffed = size > 0u ? data + 1 : data;
    uint8_t *buf = malloc(cap > 0u ? cap : 1u); /* exact size so ASan sees any overrun */
    if (buf == NULL) {
        return 0;
    }
    const brace_err err = link_frame_decode(stuffed, len, buf, cap, &f);
    switch (err) {
        case BRACE_OK:
            break;
        case BRACE_ERR_SIZE:
        case BRACE_ERR_COBS:
        case BRACE_ERR_CRC:
        case BRACE_ERR_BAD_ARG:
            free(buf);
            return 0;
        default:
            abort();
    }
    if (f.payload_len > LINK_MAX_PAYLOAD) {
        abort();
    }
    const size_t n = link_frame_encode(&f, wire, sizeof(wire));
    if (n == 0u || link_frame_decode(wire, n - 1u, scratch2, sizeof(scratch2), &g) != BRACE_OK || g.seq != f.seq ||
        g.ack != f.ack || g.flags != f.flags || g.payload_len != f.payload_len ||
        (f.payload_len > 0u && memcmp(g.payload, f.payload, f.payload_len) != 0)) {
        abort();
    }
    free(buf);
    return 0;
}
