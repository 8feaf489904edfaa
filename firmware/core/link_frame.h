/* Link frames (protocol/LINK.md): seq, ack, flags, payload, CRC-16, COBS-stuffed, 0x00-delimited.
 * Pure encode/decode plus a byte-at-a-time receiver; no state about sequence numbers (link_session). */
#ifndef LINK_FRAME_H
#define LINK_FRAME_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "brace_err.h"

#define LINK_MAX_PAYLOAD      320u
#define LINK_HEADER_SIZE      3u
#define LINK_CRC_SIZE         2u
#define LINK_MIN_FRAME        (LINK_HEADER_SIZE + LINK_CRC_SIZE)
#define LINK_MAX_FRAME        (LINK_HEADER_SIZE + LINK_MAX_PAYLOAD + LINK_CRC_SIZE) /* 325, unstuffed */
#define LINK_MAX_STUFFED      (LINK_MAX_FRAME + 2u)                                 /* 327 */
#define LINK_MAX_WIRE         (LINK_MAX_STUFFED + 1u)                               /* 328, with delimiter */
#define LINK_FINGERPRINT_SIZE 8u

#define LINK_FLAG_DATA      0x01u
#define LINK_FLAG_NAK       0x02u
#define LINK_FLAG_RESET     0x04u
#define LINK_FLAG_DATAGRAM  0x08u
#define LINK_FLAG_MORE      0x10u /* v2: the DATA message continues in the next seq (a fragment) */
#define LINK_FLAGS_RESERVED 0xE0u

typedef struct {
    uint8_t seq;
    uint8_t ack;
    uint8_t flags;
    const uint8_t *payload; /* points into the caller's or the receiver's buffer */
    size_t payload_len;
} link_frame;

/* Rejections counted by the receiver, one counter per reason of LINK.md. */
typedef struct {
    uint32_t frames; /* valid frames */
    uint32_t size_errors;
    uint32_t cobs_errors;
    uint32_t crc_errors;
    uint32_t flag_errors;
} link_rx_counters;

/* Encode f into out (needs LINK_MAX_WIRE bytes): stuffed frame plus the 0x00 delimiter.
 * Returns the bytes written, or 0 if the payload is too long or the flags are invalid. */
size_t link_frame_encode(const link_frame *f, uint8_t *out, size_t out_size);

/* Decode one stuffed frame (without its delimiter) into f; the payload points into scratch
 * (needs LINK_MAX_FRAME bytes). Returns BRACE_OK, BRACE_ERR_SIZE, BRACE_ERR_COBS, BRACE_ERR_CRC
 * or BRACE_ERR_BAD_ARG (flags invalid for the payload). */
brace_err link_frame_decode(const uint8_t *stuffed, size_t len, uint8_t *scratch, size_t scratch_size, link_frame *f);

/* Byte-at-a-time receiver. Frames it returns point into rx->frame and stay valid until the next feed. */
typedef struct {
    uint8_t buf[LINK_MAX_STUFFED];
    size_t len;
    bool overflow; /* skipping to the next delimiter */
    uint8_t frame[LINK_MAX_FRAME];
    link_rx_counters counters;
} link_rx;

void link_rx_init(link_rx *rx);
/* Feed one received byte. BRACE_OK: *f holds a valid frame. BRACE_ERR_EMPTY: nothing complete yet
 * (or an empty frame). Any other code: a frame was rejected (and counted). */
brace_err link_rx_feed(link_rx *rx, uint8_t byte, link_frame *f);

#endif
