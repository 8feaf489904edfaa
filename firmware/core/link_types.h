/* The link types of protocol/LINK.md: their fingerprints, and LCM encode/decode by type with no
 * allocation (every link type has fixed-size arrays only). */
#ifndef LINK_TYPES_H
#define LINK_TYPES_H
#include <stddef.h>
#include <stdint.h>
#include "brace_err.h"
#include "brace_hello_t.h"
#include "brace_joint_config_t.h"
#include "brace_segment_t.h"
#include "brace_command_t.h"
#include "brace_link_ack_t.h"
#include "brace_controller_status_t.h"
#include "brace_controller_fault_t.h"

/* The link types in protocol/LINK.md order: X(identifier, link_message member, lcm-gen type). The
 * enum, the union, the names and every per-type dispatch of link_types.c are generated from it. */
/* clang-format off: one row per type */
#define LINK_TYPES(X)                                                                                                  \
    X(HELLO, hello, hello_t)                                                                                           \
    X(JOINT_CONFIG, joint_config, joint_config_t)                                                                      \
    X(SEGMENT, segment, segment_t)                                                                                     \
    X(COMMAND, command, command_t)                                                                                     \
    X(LINK_ACK, link_ack, link_ack_t)                                                                                  \
    X(STATUS, status, controller_status_t)                                                                             \
    X(FAULT, fault, controller_fault_t)
/* clang-format on */

#define LINK_TYPE_ENUM_(id, member, type)   LINK_TYPE_##id,
#define LINK_TYPE_MEMBER_(id, member, type) brace_##type member;
typedef enum { LINK_TYPES(LINK_TYPE_ENUM_) LINK_TYPE_COUNT } link_type;
typedef union {
    LINK_TYPES(LINK_TYPE_MEMBER_)
} link_message;

/* LCM fingerprint of a link type (what the encoding starts with). */
int64_t link_type_fingerprint(link_type type);
/* Encoded size of a message of this type, fingerprint included (every link type has one size). */
size_t link_type_size(link_type type);
/* Name of the type ("segment_t"), for diagnostics. */
const char *link_type_name(link_type type);

/* Encode msg of the given type into out. Returns bytes written, 0 if it does not fit. */
size_t link_message_encode(link_type type, const link_message *msg, uint8_t *out, size_t out_size);
/* Decode an LCM payload: finds the type by its fingerprint. BRACE_ERR_SIZE (shorter than a
 * fingerprint or longer than LINK_MAX_PAYLOAD), BRACE_ERR_UNKNOWN_TYPE, or BRACE_ERR_DECODE (body
 * does not decode, or trailing bytes). *msg is zeroed before decoding. */
brace_err link_message_decode(const uint8_t *payload, size_t len, link_type *type, link_message *msg);

/* v2 message check: CRC-32 (IEEE 802.3: poly 0x04C11DB7 reflected, init and final xor 0xFFFFFFFF;
 * check value of ASCII "123456789" = 0xCBF43926). A DATA message is its LCM encoding followed by this
 * CRC of it, big-endian (LINK.md "Messages and fragments"). */
#define LINK_MSG_CHECK_SIZE 4u
uint32_t link_crc32(const uint8_t *data, size_t len);

/* The big-endian fingerprint a payload starts with (0 if len < 8), e.g. for link_ack_t.request_type. */
int64_t link_payload_fingerprint(const uint8_t *payload, size_t len);

/* Fill hello->type_fingerprint / num_types with this build's list. */
void link_types_fill_fingerprints(brace_hello_t *hello);

#endif
