/* A simulated AX-12 for unit tests behind fake_hal's bus responder: answers the bytes the driver
 * writes the way the e-Manual says an AX-12 does, and misbehaves on demand (silent, corrupt
 * checksum, wrong ID, echo, noise). Shared by the bus and controller tests. */
#ifndef TEST_SERVOS_H
#define TEST_SERVOS_H
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "ax12_bus.h"
#include "ax12_table.h"

typedef struct {
    uint8_t id;
    bool present;
    uint8_t mem[AX12_TABLE_END];
    uint8_t error;           /* error byte of every status */
    bool eeprom_locked;      /* ignores writes below address 24 */
    bool reply_at_old_level; /* a write to Status Return Level is answered per the old level */
    int silent_next;         /* do not answer the next n instructions */
    int corrupt_next;        /* answer the next n with a bad checksum */
    int wrong_length_next;   /* answer the next n READs with one byte too few */
    bool wrong_id_first;     /* send a status from another ID before the real one */
    bool wrong_id_only;      /* answer with another ID only */
    bool echo;               /* our own bytes come back first (a HAL that keeps the echo) */
    bool noise_first;        /* a few noise bytes before the status */
    int late_next;           /* the next n statuses arrive late_us after the instruction (-1: all) */
    uint32_t late_us;
    uint8_t reg_addr, reg_len, reg_data[8];
    bool registered;
    int instructions; /* valid instruction packets addressed to it (or broadcast) */
} test_servo;

typedef struct {
    test_servo servo[8];
    int n;
} test_bench;

extern test_bench bench;

/* fake_hal responder: ctx is a test_bench. */
void test_bench_responder(void *ctx, const uint8_t *tx, size_t len);
/* A servo as it leaves the factory (ID, baud 1 Mbps, return delay 250, level 2, position 512). */
void test_servo_factory(test_servo *s, uint8_t id);
/* n factory servos with IDs 1..n on the bench, answering through fake_hal (after fake_hal_reset). */
void test_bench_start(int n);
/* A fresh fake HAL, n factory servos and a bus driver for them (2 retries, no return delay). */
void test_bench_bus(ax12_bus *bus, int n);
/* Instruction byte of the k-th packet the driver wrote to the bus (0 if there are fewer), and its
 * first parameter (the address of a READ or WRITE) into *addr_out when not NULL. */
uint8_t test_bench_written_inst(size_t k, uint8_t *addr_out);

#endif
