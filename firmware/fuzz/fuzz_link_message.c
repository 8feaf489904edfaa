/* libFuzzer target: link_message_decode for every link type. The first input byte picks a link type
 * whose fingerprint is put before the rest (so every type's LCM decoder sees arbitrary bodies), or,
 * for values >= LINK_TYPE_COUNT, the input is decoded as it is (unknown fingerprints, short
 * payloads). A message that decodes must re-encode to exactly the bytes it came from. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "link_frame.h"
#include "link_types.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static link_message msg;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    uint8_t payload[LINK_MAX_PAYLOAD + 64u];
    uint8_t again[LINK_MAX_PAYLOAD];
    size_t len = 0;
    if (size == 0u) {
        return 0;
    }
    const uint8_t pick = data[0];
    const uint8_t *rest = data + 1;
    size_t rest_len = size - 1u;
    if (rest_len > LINK_MAX_PAYLOAD + 32u) {
        rest_len = LINK_MAX_PAYLOAD + 32u;
    }
    if (pick < (uint8_t)LINK_TYPE_COUNT) {
        const uint64_t fp = (uint64_t)link_type_fingerprint((link_type)pick);
        for (size_t i = 0; i < LINK_FINGERPRINT_SIZE; i++) {
            payload[i] = (uint8_t)(fp >> (56u - 8u * i));
        }
        len = LINK_FINGERPRINT_SIZE;
    }
    memcpy(payload + len, rest, rest_len);
    len += rest_len;
    /* exact-size copy: ASan reports any read past the payload */
    uint8_t *exact = malloc(len > 0u ? len : 1u);
    if (exact == NULL) {
        return 0;
    }
    memcpy(exact, payload, len);
    link_type type = LINK_TYPE_COUNT;
    const brace_err err = link_message_decode(exact, len, &type, &msg);
    if (err == BRACE_OK) {
        if (type >= LINK_TYPE_COUNT || len > LINK_MAX_PAYLOAD) {
            abort();
        }
        const size_t n = link_message_encode(type, &msg, again, sizeof(again));
        if (n != len || memcmp(again, exact, len) != 0) {
            abort(); /* LCM is canonical for the fixed-size link types: decode . encode = id */
        }
    } else if (err != BRACE_ERR_SIZE && err != BRACE_ERR_UNKNOWN_TYPE && err != BRACE_ERR_DECODE) {
        abort();
    }
    free(exact);
    return 0;
}
