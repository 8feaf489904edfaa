/* COBS (Cheshire & Baker 1999). The encoder never emits a trailing empty block after a final
 * 254-byte run (the Wikipedia form); the decoder accepts both forms. */
#include "cobs.h"

size_t cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t out_size) {
    if (out_size == 0u) {
        return 0;
    }
    size_t code_at = 0; /* where the current block's code byte goes (always < out_size) */
    size_t o = 1;       /* next output index */
    uint8_t code = 1;   /* 1 + data bytes in the current block */
    for (size_t i = 0; i < len; i++) {
        if (in[i] != 0u) {
            if (o >= out_size) {
                return 0;
            }
            out[o++] = in[i];
            code++;
        }
        if (in[i] == 0u || (code == 0xFFu && i + 1u < len)) {
            out[code_at] = code;
            if (o >= out_size) {
                return 0;
            }
            code_at = o++;
            code = 1;
        }
    }
    out[code_at] = code;
    return o;
}

/* First pass: structure only. Returns BRACE_OK and the decoded length, or BRACE_ERR_COBS. */
static brace_err cobs_measure(const uint8_t *in, size_t len, size_t *decoded) {
    size_t n = 0;
    size_t i = 0;
    while (i < len) {
        const uint8_t code = in[i];
        if (code == 0u || i + code > len) {
            return BRACE_ERR_COBS;
        }
        for (size_t j = 1; j < code; j++) {
            if (in[i + j] == 0u) {
                return BRACE_ERR_COBS;
            }
        }
        n += code - 1u;
        i += code;
        if (code != 0xFFu && i < len) {
            n++; /* the block ended at a zero */
        }
    }
    *decoded = n;
    return BRACE_OK;
}

brace_err cobs_decode(const uint8_t *in, size_t len, uint8_t *out, size_t out_size, size_t *out_len) {
    size_t n = 0;
    const brace_err err = cobs_measure(in, len, &n);
    if (err != BRACE_OK) {
        return err;
    }
    if (n > out_size) {
        return BRACE_ERR_SIZE;
    }
    size_t o = 0;
    size_t i = 0;
    while (i < len) {
        const uint8_t code = in[i];
        for (size_t j = 1; j < code; j++) {
            out[o++] = in[i + j];
        }
        i += code;
        if (code != 0xFFu && i < len) {
            out[o++] = 0u;
        }
    }
    *out_len = o;
    return BRACE_OK;
}
