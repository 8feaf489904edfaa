#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <string.h>

#include "test_servos.h"
#include "fake_hal.h"

test_bench bench;

static uint8_t sum_checksum(const uint8_t *from_id, size_t n) {
    unsigned s = 0;
    for (size_t i = 0; i < n; i++) {
        s += from_id[i];
    }
    return (uint8_t)(~s & 0xFFu);
}

static void send_status(test_servo *s, uint8_t id, const uint8_t *params, uint8_t n, bool corrupt, uint32_t delay_us) {
    uint8_t pkt[80];
    pkt[0] = 0xFF;
    pkt[1] = 0xFF;
    pkt[2] = id;
    pkt[3] = (uint8_t)(n + 2u);
    pkt[4] = s->error;
    memcpy(pkt + 5, params, n);
    pkt[5 + n] = sum_checksum(pkt + 2, (size_t)n + 3u);
    if (corrupt) {
        pkt[5 + n] ^= 0x5Au;
    }
    fake_hal_bus_reply_after(pkt, (size_t)n + 6u, delay_us);
}

static void servo_write(test_servo *s, uint8_t addr, const uint8_t *data, size_t n) {
    for (size_t i = 0; i < n && addr + i < AX12_TABLE_END; i++) {
        if (s->eeprom_locked && addr + i < AX12_ADDR_TORQUE_ENABLE) {
            continue;
        }
        s->mem[addr + i] = data[i];
    }
}

/* Should s answer inst at level? (e-Manual: PING always; READ from level 1; the rest at 2.) */
static bool answers(uint8_t inst, uint8_t level) {
    return inst == AX12_INST_PING || (inst == AX12_INST_READ && level >= 1) || level >= 2;
}

static void servo_handle(test_servo *s, const uint8_t *tx, size_t len) {
    uint8_t id = tx[2], inst = tx[4];
    const uint8_t *p = tx + 5;
    size_t np = len - 6u;
    bool broadcast = id == AX12_BROADCAST_ID;
    if (!s->present || (!broadcast && id != s->id)) {
        return;
    }
    if (inst == AX12_INST_SYNC_WRITE) {
        uint8_t addr = p[0], dl = p[1];
        for (size_t off = 2; off + dl < np + 1u; off += (size_t)dl + 1u) {
            if (p[off] == s->id) {
                servo_write(s, addr, p + off + 1, dl);
            }
        }
        s->instructions++;
        return;
    }
    s->instructions++;
    uint8_t level_before = s->mem[AX12_ADDR_STATUS_RETURN_LEVEL];
    uint8_t reply[64];
    uint8_t nreply = 0;
    switch (inst) {
        case AX12_INST_READ:
            nreply = p[1];
            memcpy(reply, s->mem + p[0], nreply);
            if (s->wrong_length_next > 0) {
                s->wrong_length_next--;
                nreply--;
            }
            break;
        case AX12_INST_WRITE:
            servo_write(s, p[0], p + 1, np - 1u);
            break;
        case AX12_INST_REG_WRITE:
            s->reg_addr = p[0];
            s->reg_len = (uint8_t)(np - 1u);
            memcpy(s->reg_data, p + 1, s->reg_len);
            s->registered = true;
            s->mem[AX12_ADDR_REGISTERED] = 1;
            break;
        case AX12_INST_ACTION:
            if (s->registered) {
                servo_write(s, s->reg_addr, s->reg_data, s->reg_len);
                s->registered = false;
                s->mem[AX12_ADDR_REGISTERED] = 0;
            }
            break;
        default:
            break;
    }
    uint8_t level = s->reply_at_old_level ? level_before : s->mem[AX12_ADDR_STATUS_RETURN_LEVEL];
    if (broadcast || !answers(inst, level)) {
        return;
    }
    if (s->silent_next > 0) {
        s->silent_next--;
        return;
    }
    if (s->noise_first) {
        const uint8_t noise[] = {0x00, 0xFF, 0x13, 0x7E};
        fake_hal_bus_reply(noise, sizeof noise);
    }
    uint32_t delay_us = 0;
    if (s->late_next != 0) {
        delay_us = s->late_us;
        if (s->late_next > 0) {
            s->late_next--;
        }
    }
    if (s->wrong_id_first || s->wrong_id_only) {
        send_status(s, (uint8_t)(s->id + 1u), reply, nreply, false, delay_us);
    }
    if (s->wrong_id_only) {
        return;
    }
    bool corrupt = s->corrupt_next > 0;
    if (corrupt) {
        s->corrupt_next--;
    }
    send_status(s, s->id, reply, nreply, corrupt, delay_us);
}

void test_bench_responder(void *ctx, const uint8_t *tx, size_t len) {
    test_bench *b = ctx;
    if (len < 6 || tx[0] != 0xFF || tx[1] != 0xFF || tx[3] + 4u != len ||
        sum_checksum(tx + 2, len - 3u) != tx[len - 1]) {
        fail_msg("driver wrote a malformed packet");
    }
    bool echo = false;
    for (int i = 0; i < b->n; i++) {
        echo = echo || (b->servo[i].echo && b->servo[i].present);
    }
    if (echo) {
        fake_hal_bus_reply(tx, len);
    }
    for (int i = 0; i < b->n; i++) {
        servo_handle(&b->servo[i], tx, len);
    }
}

void test_servo_factory(test_servo *s, uint8_t id) {
    memset(s, 0, sizeof *s);
    s->id = id;
    s->present = true;
    s->mem[AX12_ADDR_MODEL_NUMBER] = 12;
    s->mem[AX12_ADDR_ID] = id;
    s->mem[AX12_ADDR_BAUD_RATE] = 1;
    s->mem[AX12_ADDR_RETURN_DELAY_TIME] = 250;
    s->mem[AX12_ADDR_CCW_ANGLE_LIMIT] = 0xFF;
    s->mem[AX12_ADDR_CCW_ANGLE_LIMIT + 1] = 0x03;
    s->mem[AX12_ADDR_TEMPERATURE_LIMIT] = 70;
    s->mem[AX12_ADDR_STATUS_RETURN_LEVEL] = 2;
    s->mem[AX12_ADDR_PRESENT_TEMPERATURE] = 0x20;
    s->mem[AX12_ADDR_PRESENT_POSITION] = 0x00;
    s->mem[AX12_ADDR_PRESENT_POSITION + 1] = 0x02; /* 512 */
}

void test_bench_start(int n) {
    memset(&bench, 0, sizeof bench);
    bench.n = n;
    for (int i = 0; i < n; i++) {
        test_servo_factory(&bench.servo[i], (uint8_t)(i + 1));
    }
    fake_hal_set_responder(test_bench_responder, &bench);
}

void test_bench_bus(ax12_bus *bus, int n) {
    uint8_t ids[8];
    fake_hal_reset();
    test_bench_start(n);
    for (int i = 0; i < n; i++) {
        ids[i] = (uint8_t)(i + 1);
    }
    ax12_bus_init(bus, 0, 0, 2, ids, (uint8_t)n);
}

uint8_t test_bench_written_inst(size_t k, uint8_t *addr_out) {
    size_t n = 0;
    const uint8_t *b = fake_hal_bus_written(&n);
    size_t pos = 0;
    for (size_t i = 0; pos + 4 < n; i++) {
        if (i == k) {
            if (addr_out != NULL) {
                *addr_out = b[pos + 5];
            }
            return b[pos + 4];
        }
        pos += (size_t)b[pos + 3] + 4u;
    }
    return 0;
}
