/* AX-12 EEPROM set-up at boot: the settings the controller relies on in every servo's EEPROM
 * (Return Delay Time, angle limits, Status Return Level), written and read back only when the servo
 * does not hold them already (the usual case after the first boot: EEPROM writes are slow). */
#ifndef AX12_SETUP_H
#define AX12_SETUP_H
#include <stdbool.h>
#include <stdint.h>
#include "ax12_bus.h"
#include "brace_err.h"

/* Write and verify one servo: Return Delay Time (register units of 2 us, 0..254), angle limits
 * (raw, cw <= ccw <= 1023, not both 0 = wheel mode), Status Return Level (0..2). Order: read the
 * servo's present Status Return Level (PING if it does not answer READ: level 0), write Return Delay
 * Time + both angle limits in one WRITE (addresses 5..9) and read them back, then the Status
 * Return Level last, awaiting a possible reply so it can never collide with the next packet, and read
 * it back. Uses AX12_BUS_MAX_RETURN_DELAY_US for its own deadlines. Leaves bus-wide fields alone:
 * after setting up every servo, set bus->return_delay_us = 2 * return_delay and
 * bus->status_return_level = status_return_level. BRACE_ERR_RANGE: argument out of range;
 * BRACE_ERR_SERVO: the servo flagged an error or the read-back differs. */
brace_err ax12_setup_servo(ax12_bus *bus, uint8_t id, uint8_t return_delay, uint8_t status_return_level,
                           uint16_t cw_limit, uint16_t ccw_limit);

/* True when servo id answers a READ of addresses 5..16 showing exactly these settings (same units as
 * ax12_setup_servo); false when they differ or it does not answer READ at the bus-wide level. */
bool ax12_setup_matches(ax12_bus *bus, uint8_t id, uint8_t return_delay, uint8_t status_return_level, uint16_t cw_limit,
                        uint16_t ccw_limit);

#endif
