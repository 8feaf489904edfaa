/* The link type table (LINK.md order) over the lcm-gen C code. Every link type has fixed-size
 * arrays only, so the generated decoders never allocate. */
#include "link_types.h"

#include <string.h>

#include "link_frame.h"

static const char *const link_type_names[LINK_TYPE_COUNT] = {
    "hello_t", "joint_config_t", "segment_t", "command_t", "link_ack_t", "controller_status_t", "controller_fault_t",
};

int64_t link_type_fingerprint(link_type type) {
    switch (type) {
        case LINK_TYPE_HELLO:
            return __brace_hello_t_get_hash();
        case LINK_TYPE_JOINT_CONFIG:
            return __brace_joint_config_t_get_hash();
        case LINK_TYPE_SEGMENT:
            return __brace_segment_t_get_hash();
        case LINK_TYPE_COMMAND:
            return __brace_command_t_get_hash();
        case LINK_TYPE_LINK_ACK:
            return __brace_link_ack_t_get_hash();
        case LINK_TYPE_STATUS:
            return __brace_controller_status_t_get_hash();
        case LINK_TYPE_FAULT:
            return __brace_controller_fault_t_get_hash();
        case LINK_TYPE_COUNT:
            break;
    }
    return 0;
}

size_t link_type_size(link_type type) {
    static const link_message zero;
    int n = -1;
    switch (type) {
        case LINK_TYPE_HELLO:
            n = brace_hello_t_encoded_size(&zero.hello);
            break;
        case LINK_TYPE_JOINT_CONFIG:
            n = brace_joint_config_t_encoded_size(&zero.joint_config);
            break;
        case LINK_TYPE_SEGMENT:
            n = brace_segment_t_encoded_size(&zero.segment);
            break;
        case LINK_TYPE_COMMAND:
            n = brace_command_t_encoded_size(&zero.command);
            break;
        case LINK_TYPE_LINK_ACK:
            n = brace_link_ack_t_encoded_size(&zero.link_ack);
            break;
        case LINK_TYPE_STATUS:
            n = brace_controller_status_t_encoded_size(&zero.status);
            break;
        case LINK_TYPE_FAULT:
            n = brace_controller_fault_t_encoded_size(&zero.fault);
            break;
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
        case LINK_TYPE_HELLO:
            n = brace_hello_t_encode(out, 0, max, &msg->hello);
            break;
        case LINK_TYPE_JOINT_CONFIG:
            n = brace_joint_config_t_encode(out, 0, max, &msg->joint_config);
            break;
        case LINK_TYPE_SEGMENT:
            n = brace_segment_t_encode(out, 0, max, &msg->segment);
            break;
        case LINK_TYPE_COMMAND:
            n = brace_command_t_encode(out, 0, max, &msg->command);
            break;
        case LINK_TYPE_LINK_ACK:
            n = brace_link_ack_t_encode(out, 0, max, &msg->link_ack);
            break;
        case LINK_TYPE_STATUS:
            n = brace_controller_status_t_encode(out, 0, max, &msg->status);
            break;
        case LINK_TYPE_FAULT:
            n = brace_controller_fault_t_encode(out, 0, max, &msg->fault);
            break;
        case LINK_TYPE_COUNT:
            break;
    }
    return n > 0 ? (size_t)n : 0u;
}

static int link_decode_body(link_type type, const uint8_t *p, int len, link_message *msg) {
    switch (type) {
        case LINK_TYPE_HELLO:
            return brace_hello_t_decode(p, 0, len, &msg->hello);
        case LINK_TYPE_JOINT_CONFIG:
            return brace_joint_config_t_decode(p, 0, len, &msg->joint_config);
        case LINK_TYPE_SEGMENT:
            return brace_segment_t_decode(p, 0, len, &msg->segment);
        case LINK_TYPE_COMMAND:
            return brace_command_t_decode(p, 0, len, &msg->command);
        case LINK_TYPE_LINK_ACK:
            return brace_link_ack_t_decode(p, 0, len, &msg->link_ack);
        case LINK_TYPE_STATUS:
            return brace_controller_status_t_decode(p, 0, len, &msg->status);
        case LINK_TYPE_FAULT:
            return brace_controller_fault_t_decode(p, 0, len, &msg->fault);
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
