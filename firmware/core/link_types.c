/* The link types (LINK_TYPES in link_types.h, LINK.md order) over the lcm-gen C code: every
 * per-type switch is generated from that list. Every link type has fixed-size arrays only, so the
 * generated decoders never allocate. */
#include "link_types.h"

#include <string.h>

#include "link_frame.h"

static const char *const link_type_names[LINK_TYPE_COUNT] = {
#define LINK_TYPE_NAME_(id, member, type) #type,
    LINK_TYPES(LINK_TYPE_NAME_)
#undef LINK_TYPE_NAME_
};

int64_t link_type_fingerprint(link_type type) {
    switch (type) {
#define LINK_TYPE_HASH_(id, member, type)                                                                              \
    case LINK_TYPE_##id:                                                                                               \
        return __brace_##type##_get_hash();
        LINK_TYPES(LINK_TYPE_HASH_)
#undef LINK_TYPE_HASH_
        case LINK_TYPE_COUNT:
            break;
    }
    return 0;
}

size_t link_type_size(link_type type) {
    static const link_message zero;
    int n = -1;
    switch (type) {
#define LINK_TYPE_SIZE_(id, member, type)                                                                              \
    case LINK_TYPE_##id:                                                                                               \
        n = brace_##type##_encoded_size(&zero.member);                                                                 \
        break;
        LINK_TYPES(LINK_TYPE_SIZE_)
#undef LINK_TYPE_SIZE_
        case LINK_TYPE_COUNT:
            break;
    }
    return n > 0 ? (size_t)n : 0u;
}

const char *link_type_name(link_type type) {
    return (unsigned)type < (unsigned)LINK_TYPE_COUNT ? link_type_names[type] : "unknown";
}

size_t link_message_encode(link_type type, const link_message *msg, uint8_t *out, size_t out_size) {
    if (msg == NULL || out == NULL) {
        return 0;
    }
    const int max = out_size > (size_t)LINK_MAX_PAYLOAD ? (int)LINK_MAX_PAYLOAD : (int)out_size;
    int n = -1;
    switch (type) {
#define LINK_TYPE_ENCODE_(id, member, type)                                                                            \
    case LINK_TYPE_##id:                                                                                               \
        n = brace_##type##_encode(out, 0, max, &msg->member);                                                          \
        break;
        LINK_TYPES(LINK_TYPE_ENCODE_)
#undef LINK_TYPE_ENCODE_
        case LINK_TYPE_COUNT:
            break;
    }
    return n > 0 ? (size_t)n : 0u;
}

static int link_decode_body(link_type type, const uint8_t *p, int len, link_message *msg) {
    switch (type) {
#define LINK_TYPE_DECODE_(id, member, type)                                                                            \
    case LINK_TYPE_##id:                                                                                               \
        return brace_##type##_decode(p, 0, len, &msg->member);
        LINK_TYPES(LINK_TYPE_DECODE_)
#undef LINK_TYPE_DECODE_
        case LINK_TYPE_COUNT:
            break;
    }
    return -1;
}

uint32_t link_crc32(const uint8_t *data, size_t len) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        for (uint32_t bit = 0; bit < 8u; bit++) {
            crc = (crc & 1u) != 0u ? (crc >> 1) ^ 0xEDB88320u : crc >> 1;
        }
    }
    return crc ^ 0xFFFFFFFFu;
}

int64_t link_payload_fingerprint(const uint8_t *payload, size_t len) {
    uint64_t fp = 0;
    if (payload == NULL || len < LINK_FINGERPRINT_SIZE) {
        return 0;
    }
    for (size_t i = 0; i < LINK_FINGERPRINT_SIZE; i++) {
        fp = (fp << 8) | payload[i];
    }
    return (int64_t)fp;
}

brace_err link_message_decode(const uint8_t *payload, size_t len, link_type *type, link_message *msg) {
    if (payload == NULL || type == NULL || msg == NULL) {
        return BRACE_ERR_BAD_ARG;
    }
    if (len < LINK_FINGERPRINT_SIZE || len > LINK_MAX_PAYLOAD) {
        return BRACE_ERR_SIZE;
    }
    const int64_t fp = link_payload_fingerprint(payload, len);
    for (unsigned t = 0; t < (unsigned)LINK_TYPE_COUNT; t++) {
        if (link_type_fingerprint((link_type)t) == fp) {
            memset(msg, 0, sizeof(*msg));
            const int n = link_decode_body((link_type)t, payload, (int)len, msg);
            if (n < 0 || (size_t)n != len) {
                return BRACE_ERR_DECODE; /* truncated, or trailing bytes */
            }
            *type = (link_type)t;
            return BRACE_OK;
        }
    }
    return BRACE_ERR_UNKNOWN_TYPE;
}

void link_types_fill_fingerprints(brace_hello_t *hello) {
    memset(hello->type_fingerprint, 0, sizeof(hello->type_fingerprint));
    for (unsigned t = 0; t < (unsigned)LINK_TYPE_COUNT; t++) {
        hello->type_fingerprint[t] = link_type_fingerprint((link_type)t);
    }
    hello->num_types = (int8_t)LINK_TYPE_COUNT;
}
