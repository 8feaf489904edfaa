/* AX-12 EEPROM set-up (see ax12_setup.h): one WRITE for Return Delay Time and both angle limits,
 * the Status Return Level last, then one READ of addresses 5..16 to check what the EEPROM took. */
#include "ax12_setup.h"

#include <string.h>

#include "ax12_table.h"

/* Errors in a status byte that mean "this write was not taken". */
#define WRITE_REJECTED_BITS (AX12_ERR_RANGE | AX12_ERR_INSTRUCTION | AX12_ERR_CHECKSUM)

/* Addresses 5..16 in one READ: Return Delay Time up to the Status Return Level. */
enum { SETUP_FIRST = AX12_ADDR_RETURN_DELAY_TIME, SETUP_COUNT = AX12_ADDR_STATUS_RETURN_LEVEL - SETUP_FIRST + 1 };
#define AT(block, addr) ((block)[(addr)-SETUP_FIRST])

/* Return Delay Time (5), CW Angle Limit (6, 7), CCW Angle Limit (8, 9): the bytes of one WRITE. */
typedef struct {
    uint8_t bytes[5];
} eeprom_block;

static eeprom_block eeprom_bytes(uint8_t return_delay, uint16_t cw, uint16_t ccw) {
    eeprom_block b = {
        {return_delay, (uint8_t)(cw & 0xFFu), (uint8_t)(cw >> 8), (uint8_t)(ccw & 0xFFu), (uint8_t)(ccw >> 8)}};
    return b;
}

/* The servo's present Status Return Level: READ it; a servo that answers PING but not READ is at 0. */
static brace_err present_return_level(ax12_bus *bus, uint8_t id, uint8_t *level) {
    brace_err r = ax12_bus_read_any_level(bus, id, AX12_ADDR_STATUS_RETURN_LEVEL, 1, level, NULL);
    if (r != BRACE_ERR_TIMEOUT) {
        return r;
    }
    r = ax12_bus_ping(bus, id, NULL);
    if (r == BRACE_OK) {
        *level = AX12_SRL_PING_ONLY;
    }
    return r;
}

/* One WRITE of the set-up, refused (BRACE_ERR_SERVO) when the status says it was not taken. */
static brace_err write_checked(ax12_bus *bus, uint8_t id, uint8_t addr, const uint8_t *data, uint8_t n,
                               ax12_wait wait) {
    uint8_t error = 0;
    brace_err r = ax12_bus_write_wait(bus, id, addr, data, n, wait, &error);
    if (r != BRACE_OK) {
        return r;
    }
    return (error & WRITE_REJECTED_BITS) != 0u ? BRACE_ERR_SERVO : BRACE_OK;
}

/* Read addresses 5..16 back: the EEPROM may refuse silently (e.g. locked by Lock, address 47). */
static brace_err verify(ax12_bus *bus, uint8_t id, const eeprom_block *want, uint8_t srl) {
    uint8_t back[SETUP_COUNT];
    brace_err r = ax12_bus_read_any_level(bus, id, SETUP_FIRST, SETUP_COUNT, back, NULL);
    if (r != BRACE_OK) {
        return r;
    }
    if (memcmp(back, want->bytes, sizeof want->bytes) != 0 || AT(back, AX12_ADDR_STATUS_RETURN_LEVEL) != srl) {
        return BRACE_ERR_SERVO;
    }
    return BRACE_OK;
}

static brace_err configure(ax12_bus *bus, uint8_t id, uint8_t return_delay, uint8_t srl, uint16_t cw, uint16_t ccw) {
    uint8_t level = 0;
    brace_err r = present_return_level(bus, id, &level);
    if (r != BRACE_OK) {
        return r;
    }
    const eeprom_block eeprom = eeprom_bytes(return_delay, cw, ccw);
    r = write_checked(bus, id, AX12_ADDR_RETURN_DELAY_TIME, eeprom.bytes, (uint8_t)sizeof eeprom.bytes,
                      level >= AX12_SRL_ALL ? AX12_WAIT_REPLY : AX12_WAIT_NONE);
    if (r != BRACE_OK) {
        return r;
    }
    /* Status Return Level last: whether this very write is answered depends on old or new level. */
    r = write_checked(bus, id, AX12_ADDR_STATUS_RETURN_LEVEL, &srl, 1, AX12_WAIT_DRAIN);
    if (r != BRACE_OK) {
        return r;
    }
    if (srl < AX12_SRL_READ) {
        return BRACE_OK; /* nothing can be read back */
    }
    return verify(bus, id, &eeprom, srl);
}

brace_err ax12_setup_servo(ax12_bus *bus, uint8_t id, uint8_t return_delay, uint8_t status_return_level,
                           uint16_t cw_limit, uint16_t ccw_limit) {
    if (id > AX12_MAX_ID || return_delay > 254u || status_return_level > AX12_SRL_ALL ||
        ccw_limit > AX12_POSITION_MAX || cw_limit > ccw_limit || (cw_limit == 0u && ccw_limit == 0u)) {
        return BRACE_ERR_RANGE;
    }
    /* Until this servo runs the new Return Delay Time it may still wait up to 508 us. */
    uint32_t saved_delay = bus->return_delay_us;
    if (bus->return_delay_us < AX12_BUS_MAX_RETURN_DELAY_US) {
        bus->return_delay_us = AX12_BUS_MAX_RETURN_DELAY_US;
    }
    brace_err r = configure(bus, id, return_delay, status_return_level, cw_limit, ccw_limit);
    bus->return_delay_us = saved_delay;
    return r;
}

bool ax12_setup_matches(ax12_bus *bus, uint8_t id, uint8_t return_delay, uint8_t status_return_level, uint16_t cw_limit,
                        uint16_t ccw_limit) {
    uint8_t d[SETUP_COUNT];
    uint8_t err = 0;
    if (ax12_bus_read(bus, id, SETUP_FIRST, (uint8_t)sizeof d, d, &err) != BRACE_OK) {
        return false;
    }
    const eeprom_block want = eeprom_bytes(return_delay, cw_limit, ccw_limit);
    return memcmp(d, want.bytes, sizeof want.bytes) == 0 && AT(d, AX12_ADDR_STATUS_RETURN_LEVEL) == status_return_level;
}
