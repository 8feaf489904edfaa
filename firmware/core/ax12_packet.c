/* AX-12 (Dynamixel protocol 1.0) instruction builders and the incremental status parser. */
#include "ax12_packet.h"

#include <string.h>

/* Parser states: where the next byte goes. */
enum { PARSE_HEADER1 = 0, PARSE_HEADER2, PARSE_ID, PARSE_LENGTH, PARSE_ERROR, PARSE_PARAMS, PARSE_CHECKSUM };

#define AX12_ERR_BIT7 0x80u /* always 0 on an AX-12 (e-Manual); set means "not a status packet" */

uint8_t ax12_checksum(const uint8_t *from_id, size_t n) {
    uint32_t sum = 0;
    for (size_t i = 0; i < n; i++) {
        sum += from_id[i];
    }
    return (uint8_t)(~sum & 0xFFu);
}

/* FF FF id len inst params.. chk; params may be split in a prefix (head) and a body. */
static size_t build_packet(uint8_t id, uint8_t inst, const uint8_t *head, size_t n_head, const uint8_t *body,
                           size_t n_body, uint8_t *out, size_t out_size) {
    size_t n_params = n_head + n_body;
    size_t total = n_params + 6u;
    if (out == NULL || id > AX12_BROADCAST_ID || n_params > AX12_MAX_PARAMS || total > out_size) {
        return 0;
    }
    out[0] = AX12_HEADER_BYTE;
    out[1] = AX12_HEADER_BYTE;
    out[2] = id;
    out[3] = (uint8_t)(n_params + 2u);
    out[4] = inst;
    if (n_head > 0) {
        memcpy(out + 5, head, n_head);
    }
    if (n_body > 0) {
        memcpy(out + 5 + n_head, body, n_body);
    }
    out[5 + n_params] = ax12_checksum(out + 2, n_params + 3u);
    return total;
}

size_t ax12_build_ping(uint8_t id, uint8_t *out, size_t out_size) {
    return build_packet(id, AX12_INST_PING, NULL, 0, NULL, 0, out, out_size);
}

size_t ax12_build_read(uint8_t id, uint8_t addr, uint8_t len, uint8_t *out, size_t out_size) {
    /* The reply must fit a status packet we can parse. */
    if (len == 0 || len > AX12_MAX_PARAMS) {
        return 0;
    }
    const uint8_t params[2] = {addr, len};
    return build_packet(id, AX12_INST_READ, params, sizeof params, NULL, 0, out, out_size);
}

static size_t build_addressed_write(uint8_t inst, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n,
                                    uint8_t *out, size_t out_size) {
    if (data == NULL || n == 0) {
        return 0;
    }
    return build_packet(id, inst, &addr, 1, data, n, out, out_size);
}

size_t ax12_build_write(uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n, uint8_t *out, size_t out_size) {
    return build_addressed_write(AX12_INST_WRITE, id, addr, data, n, out, out_size);
}

size_t ax12_build_reg_write(uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n, uint8_t *out, size_t out_size) {
    return build_addressed_write(AX12_INST_REG_WRITE, id, addr, data, n, out, out_size);
}

size_t ax12_build_action(uint8_t id, uint8_t *out, size_t out_size) {
    return build_packet(id, AX12_INST_ACTION, NULL, 0, NULL, 0, out, out_size);
}

size_t ax12_build_sync_write(uint8_t addr, uint8_t data_len, const uint8_t *ids, const uint8_t *data, uint8_t n,
                             uint8_t *out, size_t out_size) {
    if (ids == NULL || data == NULL || data_len == 0 || n == 0 || out == NULL) {
        return 0;
    }
    size_t n_params = 2u + (size_t)n * ((size_t)data_len + 1u);
    size_t total = n_params + 6u;
    if (n_params > AX12_MAX_PARAMS || total > out_size) {
        return 0;
    }
    out[0] = AX12_HEADER_BYTE;
    out[1] = AX12_HEADER_BYTE;
    out[2] = AX12_BROADCAST_ID;
    out[3] = (uint8_t)(n_params + 2u);
    out[4] = AX12_INST_SYNC_WRITE;
    out[5] = addr;
    out[6] = data_len;
    size_t pos = 7;
    for (uint8_t i = 0; i < n; i++) {
        if (ids[i] > AX12_MAX_ID) {
            return 0; /* each entry addresses one servo: never broadcast */
        }
        out[pos++] = ids[i];
        memcpy(out + pos, data + (size_t)i * data_len, data_len);
        pos += data_len;
    }
    out[pos] = ax12_checksum(out + 2, n_params + 3u);
    return total;
}

void ax12_parser_reset(ax12_parser *p) {
    memset(p, 0, sizeof *p);
    p->state = PARSE_HEADER1;
}

/* A rejected packet: reset, but a byte that was 0xFF may begin the next header. */
static brace_err parser_reject(ax12_parser *p, uint8_t byte, brace_err why) {
    ax12_parser_reset(p);
    if (byte == AX12_HEADER_BYTE) {
        p->state = PARSE_HEADER2;
    }
    return why;
}

static brace_err parse_header1(ax12_parser *p, uint8_t byte) {
    if (byte == AX12_HEADER_BYTE) {
        p->state = PARSE_HEADER2;
    }
    return BRACE_ERR_EMPTY;
}

static brace_err parse_header2(ax12_parser *p, uint8_t byte) {
    p->state = (byte == AX12_HEADER_BYTE) ? PARSE_ID : PARSE_HEADER1;
    return BRACE_ERR_EMPTY;
}

static brace_err parse_id(ax12_parser *p, uint8_t byte) {
    if (byte == AX12_HEADER_BYTE) {
        return BRACE_ERR_EMPTY; /* FF FF FF ..: still in the header */
    }
    if (byte > AX12_MAX_ID) {
        return parser_reject(p, byte, BRACE_ERR_BAD_PACKET); /* 0xFE never answers */
    }
    p->id = byte;
    p->sum = byte;
    p->state = PARSE_LENGTH;
    return BRACE_ERR_EMPTY;
}

static brace_err parse_length(ax12_parser *p, uint8_t byte) {
    if (byte < 2u || (uint32_t)byte - 2u > AX12_MAX_PARAMS) {
        return parser_reject(p, byte, BRACE_ERR_BAD_PACKET);
    }
    p->len = byte;
    p->sum = (uint8_t)(p->sum + byte);
    p->state = PARSE_ERROR;
    return BRACE_ERR_EMPTY;
}

static brace_err parse_error(ax12_parser *p, uint8_t byte) {
    p->error = byte;
    p->sum = (uint8_t)(p->sum + byte);
    p->idx = 0;
    p->state = (p->len > 2u) ? PARSE_PARAMS : PARSE_CHECKSUM;
    return BRACE_ERR_EMPTY;
}

static brace_err parse_param(ax12_parser *p, uint8_t byte) {
    p->params[p->idx++] = byte;
    p->sum = (uint8_t)(p->sum + byte);
    if (p->idx >= (uint8_t)(p->len - 2u)) {
        p->state = PARSE_CHECKSUM;
    }
    return BRACE_ERR_EMPTY;
}

/* The last byte: the packet is complete, or rejected. */
static brace_err parse_checksum(ax12_parser *p, uint8_t byte, ax12_status *out) {
    uint8_t expect = (uint8_t)~p->sum;
    if (byte != expect || p->state != PARSE_CHECKSUM) {
        return parser_reject(p, byte, BRACE_ERR_CHECKSUM);
    }
    if ((p->error & AX12_ERR_BIT7) != 0u) {
        /* Checksum fine, but a servo never sets bit 7: not a status packet. */
        ax12_parser_reset(p);
        return BRACE_ERR_BAD_PACKET;
    }
    if (out != NULL) {
        out->id = p->id;
        out->error = p->error;
        out->n_params = (uint8_t)(p->len - 2u);
        memcpy(out->params, p->params, out->n_params);
    }
    ax12_parser_reset(p);
    return BRACE_OK;
}

/* Where each byte before the checksum goes, by parser state. */
static brace_err (*const parse_steps[PARSE_CHECKSUM])(ax12_parser *p, uint8_t byte) = {
    [PARSE_HEADER1] = parse_header1, [PARSE_HEADER2] = parse_header2, [PARSE_ID] = parse_id,
    [PARSE_LENGTH] = parse_length,   [PARSE_ERROR] = parse_error,     [PARSE_PARAMS] = parse_param,
};

brace_err ax12_parser_feed(ax12_parser *p, uint8_t byte, ax12_status *out) {
    if (p->state < PARSE_CHECKSUM) {
        return parse_steps[p->state](p, byte);
    }
    return parse_checksum(p, byte, out); /* a corrupted state ends like a bad checksum */
}

/* The name of one error bit (bit 7, never set by an AX-12, has none: NULL). */
static const char *error_bit_name(uint8_t bit) {
    switch (bit) {
#define AX12_ERR_CASE_(id, value, name)                                                                                \
    case value:                                                                                                        \
        return name;
        AX12_ERROR_BITS(AX12_ERR_CASE_)
#undef AX12_ERR_CASE_
        default:
            return NULL;
    }
}

/* Appends ",name" (or "name" first) when it fits whole; false when it does not. */
static bool append_name(char *buf, size_t size, size_t *pos, const char *name) {
    size_t len = strlen(name);
    size_t need = len + (*pos > 0 ? 1u : 0u);
    if (*pos + need >= size) {
        return false; /* truncate at a whole name, never mid-word */
    }
    if (*pos > 0) {
        buf[(*pos)++] = ',';
    }
    memcpy(buf + *pos, name, len);
    *pos += len;
    buf[*pos] = '\0';
    return true;
}

size_t ax12_error_names(uint8_t error, char *buf, size_t size) {
    if (buf == NULL || size == 0) {
        return 0;
    }
    size_t pos = 0;
    buf[0] = '\0';
    /* Highest bit first, so 0x24 reads "overload,overheating" as the e-Manual explains it. */
    for (int b = 7; b >= 0; b--) {
        const uint8_t bit = (uint8_t)(1u << b);
        if ((error & bit) == 0u) {
            continue;
        }
        const char *name = error_bit_name(bit);
        char unknown[] = "bit 0";
        unknown[4] = (char)('0' + b);
        if (!append_name(buf, size, &pos, name != NULL ? name : unknown)) {
            break;
        }
    }
    return pos;
}
