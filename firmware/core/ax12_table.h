/* AX-12 / AX-12A control table, instructions and error bits (Dynamixel protocol 1.0), from the
 * ROBOTIS e-Manual. The one place these numbers live: the firmware and the host include this header
 * and the Python tools (tools/brace_tools/ax12sim) parse its X(...) rows, so keep each row on one
 * line. */
#ifndef AX12_TABLE_H
#define AX12_TABLE_H

/* X(name, address, size in bytes, access R/RW, area EEPROM/RAM, default (-1: see note), min, max) */
/* clang-format off: one aligned row per register, as in the e-Manual */
#define AX12_CONTROL_TABLE(X)                                                                                          \
    X(MODEL_NUMBER, 0, 2, R, EEPROM, 12, 0, 0)                                                                         \
    X(FIRMWARE_VERSION, 2, 1, R, EEPROM, -1, 0, 0)                                                                     \
    X(ID, 3, 1, RW, EEPROM, 1, 0, 253)                                                                                 \
    X(BAUD_RATE, 4, 1, RW, EEPROM, 1, 0, 254)                                                                          \
    X(RETURN_DELAY_TIME, 5, 1, RW, EEPROM, 250, 0, 254)                                                                \
    X(CW_ANGLE_LIMIT, 6, 2, RW, EEPROM, 0, 0, 1023)                                                                    \
    X(CCW_ANGLE_LIMIT, 8, 2, RW, EEPROM, 1023, 0, 1023)                                                                \
    X(TEMPERATURE_LIMIT, 11, 1, RW, EEPROM, 70, 0, 100)                                                                \
    X(MIN_VOLTAGE_LIMIT, 12, 1, RW, EEPROM, 60, 50, 250)                                                               \
    X(MAX_VOLTAGE_LIMIT, 13, 1, RW, EEPROM, 140, 50, 250)                                                              \
    X(MAX_TORQUE, 14, 2, RW, EEPROM, 1023, 0, 1023)                                                                    \
    X(STATUS_RETURN_LEVEL, 16, 1, RW, EEPROM, 2, 0, 2)                                                                 \
    X(ALARM_LED, 17, 1, RW, EEPROM, 36, 0, 127)                                                                        \
    X(SHUTDOWN, 18, 1, RW, EEPROM, 36, 0, 127)                                                                         \
    X(TORQUE_ENABLE, 24, 1, RW, RAM, 0, 0, 1)                                                                          \
    X(LED, 25, 1, RW, RAM, 0, 0, 1)                                                                                    \
    X(CW_COMPLIANCE_MARGIN, 26, 1, RW, RAM, 1, 0, 255)                                                                 \
    X(CCW_COMPLIANCE_MARGIN, 27, 1, RW, RAM, 1, 0, 255)                                                                \
    X(CW_COMPLIANCE_SLOPE, 28, 1, RW, RAM, 32, 0, 254)                                                                 \
    X(CCW_COMPLIANCE_SLOPE, 29, 1, RW, RAM, 32, 0, 254)                                                                \
    X(GOAL_POSITION, 30, 2, RW, RAM, -1, 0, 1023)                                                                      \
    X(MOVING_SPEED, 32, 2, RW, RAM, -1, 0, 2047)                                                                       \
    X(TORQUE_LIMIT, 34, 2, RW, RAM, -1, 0, 1023)                                                                       \
    X(PRESENT_POSITION, 36, 2, R, RAM, -1, 0, 1023)                                                                    \
    X(PRESENT_SPEED, 38, 2, R, RAM, -1, 0, 2047)                                                                       \
    X(PRESENT_LOAD, 40, 2, R, RAM, -1, 0, 2047)                                                                        \
    X(PRESENT_VOLTAGE, 42, 1, R, RAM, -1, 0, 255)                                                                      \
    X(PRESENT_TEMPERATURE, 43, 1, R, RAM, -1, 0, 255)                                                                  \
    X(REGISTERED, 44, 1, R, RAM, 0, 0, 1)                                                                              \
    X(MOVING, 46, 1, R, RAM, 0, 0, 1)                                                                                  \
    X(LOCK, 47, 1, RW, RAM, 0, 0, 1)                                                                                   \
    X(PUNCH, 48, 2, RW, RAM, 32, 32, 1023)
/* clang-format on */
/* Defaults of -1 (the e-Manual's "-"): GOAL_POSITION starts at the present position, TORQUE_LIMIT
 * is copied from MAX_TORQUE at power-on, MOVING_SPEED has no listed initial value, PRESENT_* are
 * measured, FIRMWARE_VERSION is the servo's own.
 * Ranges (e-Manual, AX-12A page and its control-table includes): MOVING_SPEED 0..1023 in joint mode
 * (0 = no speed control), 0..2047 in wheel mode (bit 10 = CW); PRESENT_SPEED/PRESENT_LOAD bit 10 =
 * CW; compliance slope accepts 0..254 and uses 7 steps (2, 4, .. 128); ALARM_LED/SHUTDOWN bit 7 is
 * always 0; TEMPERATURE_LIMIT 0..100 degC. Status Return Level 0 still answers PING. */

#define AX12_ADDR_ENUM_(name, addr, size, access, area, def, lo, hi) AX12_ADDR_##name = addr,
#define AX12_SIZE_ENUM_(name, addr, size, access, area, def, lo, hi) AX12_SIZE_##name = size,
enum { AX12_CONTROL_TABLE(AX12_ADDR_ENUM_) AX12_TABLE_END = 50 };
enum { AX12_CONTROL_TABLE(AX12_SIZE_ENUM_) AX12_SIZE_DUMMY_ = 0 };

/* Instructions (protocol 1.0) */
#define AX12_INST_PING       0x01
#define AX12_INST_READ       0x02
#define AX12_INST_WRITE      0x03
#define AX12_INST_REG_WRITE  0x04
#define AX12_INST_ACTION     0x05
#define AX12_INST_RESET      0x06
#define AX12_INST_SYNC_WRITE 0x83

#define AX12_BROADCAST_ID 0xFE
#define AX12_MAX_ID       0xFD
#define AX12_HEADER_BYTE  0xFF

/* Status packet error byte: X(identifier, bit, name), lowest bit first. The one list of the 7 error
 * bits: AX12_ERR_<identifier> and every name printed for a bit (firmware, host fault texts, Python
 * tools, which parse these rows too) come from it. Bit 7 is always 0 on an AX-12. */
/* clang-format off: one row per bit */
#define AX12_ERROR_BITS(X)                                                                                             \
    X(INPUT_VOLTAGE, 0x01, "input voltage")                                                                            \
    X(ANGLE_LIMIT, 0x02, "angle limit")                                                                                \
    X(OVERHEATING, 0x04, "overheating")                                                                                \
    X(RANGE, 0x08, "range")                                                                                            \
    X(CHECKSUM, 0x10, "checksum")                                                                                      \
    X(OVERLOAD, 0x20, "overload")                                                                                      \
    X(INSTRUCTION, 0x40, "instruction")
/* clang-format on */
#define AX12_ERR_ENUM_(id, bit, name)  AX12_ERR_##id = bit,
#define AX12_ERR_COUNT_(id, bit, name) +1
enum { AX12_ERROR_BITS(AX12_ERR_ENUM_) AX12_ERR_DUMMY_ = 0 };
enum { AX12_ERROR_BIT_COUNT = 0 AX12_ERROR_BITS(AX12_ERR_COUNT_) };

/* Units */
#define AX12_POSITION_MAX             1023 /* 0..1023 covers 0..300 degrees */
#define AX12_POSITION_CENTER          512
#define AX12_DEGREES_PER_UNIT         0.29296875 /* 300 / 1024 */
#define AX12_RPM_PER_SPEED_UNIT       0.111      /* Moving Speed, joint mode; 0 = no speed control (max) */
#define AX12_SPEED_MAX                1023
#define AX12_LOAD_DIRECTION_BIT       0x400 /* Present Load bit 10: 1 = clockwise */
#define AX12_RETURN_DELAY_US_PER_UNIT 2     /* Return Delay Time register unit */
#define AX12_BAUD_1M                  1     /* Baud Rate register: 2000000 / (value + 1) bps */

#endif
