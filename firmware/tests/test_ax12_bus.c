/* AX-12 bus transactions over the fake HAL: a test servo (the responder) answers the bytes the
 * driver writes the way the e-Manual says an AX-12 does, and can misbehave on demand (silent,
 * corrupt checksum, wrong ID, echo, noise). Timeouts expire on the fake clock. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <stdbool.h>
#include <string.h>

#include "ax12_bus.h"
#include "support/fake_hal.h"
#include "support/test_servos.h"

static ax12_bus bus;
static const uint8_t ids[] = {1, 2};

static int setup(void **state) {
    (void)state;
    test_bench_bus(&bus, 2);
    return 0;
}

static size_t written(const uint8_t **bytes) {
    size_t n = 0;
    *bytes = fake_hal_bus_written(&n);
    return n;
}

/* ---- timing --------------------------------------------------------------------------------- */

static void test_reply_timeout_is_byte_time_plus_return_delay_plus_margin(void **state) {
    (void)state;
    assert_int_equal(bus.baud, 1000000u); /* from hal_bus_baud() */
    bus.margin_us = 100;
    bus.return_delay_us = 0;
    assert_int_equal(ax12_bus_reply_timeout_us(&bus, 6), 60u + 0u + 100u);
    bus.return_delay_us = 500;
    assert_int_equal(ax12_bus_reply_timeout_us(&bus, 12), 120u + 500u + 100u);
    bus.baud = 57600; /* 10 bits per byte: 6 bytes = 1041.67 us, rounded up */
    assert_int_equal(ax12_bus_reply_timeout_us(&bus, 6), 1042u + 500u + 100u);
}

static void test_transaction_time_on_the_wire_at_1_mbps(void **state) {
    (void)state;
    bus.return_delay_us = 0;
    /* SYNC_WRITE goal position + moving speed to 5 servos: 6 + 2 + 5 x 5 = 33 bytes, no reply */
    assert_int_equal(ax12_bus_transaction_us(&bus, 33, 0), 330u);
    /* READ of 6 bytes: 8-byte instruction, 12-byte status */
    assert_int_equal(ax12_bus_transaction_us(&bus, 8, 12), 200u);
    bus.return_delay_us = 20;
    assert_int_equal(ax12_bus_transaction_us(&bus, 8, 12), 220u);
}

/* ---- transactions --------------------------------------------------------------------------- */

static void test_ping_sends_emanual_packet_and_accepts_status(void **state) {
    (void)state;
    uint8_t err = 0xAA;
    assert_int_equal(ax12_bus_ping(&bus, 1, &err), BRACE_OK);
    assert_int_equal(err, 0);
    const uint8_t want[] = {0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB};
    const uint8_t *b;
    assert_int_equal(written(&b), sizeof want);
    assert_memory_equal(b, want, sizeof want);
    assert_int_equal(bus.counters.packets, 1);
    assert_int_equal(bus.counters.timeouts, 0);
}

static void test_read_returns_the_servo_data(void **state) {
    (void)state;
    uint8_t t = 0, err = 0xAA;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, &err), BRACE_OK);
    assert_int_equal(t, 0x20);
    assert_int_equal(err, 0);
    const uint8_t want[] = {0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC};
    const uint8_t *b;
    assert_int_equal(written(&b), sizeof want);
    assert_memory_equal(b, want, sizeof want);
    uint8_t pos[2];
    assert_int_equal(ax12_bus_read(&bus, 2, AX12_ADDR_PRESENT_POSITION, 2, pos, NULL), BRACE_OK);
    assert_int_equal(pos[0] | (pos[1] << 8), 512);
}

static void test_missing_servo_times_out_on_the_clock_and_retries_are_counted(void **state) {
    (void)state;
    bench.servo[0].present = false;
    uint32_t timeout = ax12_bus_reply_timeout_us(&bus, AX12_STATUS_OVERHEAD);
    uint64_t t0 = hal_micros();
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_ERR_TIMEOUT);
    uint64_t elapsed = hal_micros() - t0;
    /* 1 try + 2 retries, each waiting out its whole deadline, and not much more */
    assert_true(elapsed >= 3u * timeout);
    assert_true(elapsed <= 3u * (timeout + 10u));
    assert_int_equal(bus.counters.packets, 3);
    assert_int_equal(bus.counters.retries, 2);
    assert_int_equal(bus.counters.timeouts, 3);
    ax12_servo_stats *s = ax12_bus_servo(&bus, 1);
    assert_non_null(s);
    assert_int_equal(s->timeouts, 3);
    assert_int_equal(s->consecutive_timeouts, 3);
    assert_int_equal(ax12_bus_servo(&bus, 2)->timeouts, 0);
    assert_null(ax12_bus_servo(&bus, 9));
}

static void test_a_reply_after_one_timeout_succeeds_and_resets_consecutive_timeouts(void **state) {
    (void)state;
    ax12_servo_stats *s = ax12_bus_servo(&bus, 1);
    bench.servo[0].silent_next = 1;
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_OK);
    assert_int_equal(bus.counters.timeouts, 1);
    assert_int_equal(bus.counters.retries, 1);
    assert_int_equal(s->timeouts, 1);
    assert_int_equal(s->consecutive_timeouts, 0);
    bench.servo[0].silent_next = 3; /* more than max_retries + 1 */
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_ERR_TIMEOUT);
    assert_int_equal(s->consecutive_timeouts, 3);
    bench.servo[0].silent_next = 0;
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_OK);
    assert_int_equal(s->consecutive_timeouts, 0);
    assert_int_equal(s->timeouts, 4);
}

static void test_corrupt_checksum_is_retried_and_counted(void **state) {
    (void)state;
    bench.servo[0].corrupt_next = 1;
    uint8_t t = 0;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_OK);
    assert_int_equal(t, 0x20);
    assert_int_equal(bus.counters.checksum_errors, 1);
    assert_int_equal(bus.counters.retries, 1);
    assert_int_equal(bus.counters.packets, 2);
    assert_int_equal(ax12_bus_servo(&bus, 1)->checksum_errors, 1);
    /* always corrupt: the checksum error, not a timeout, is what the caller hears */
    bench.servo[0].corrupt_next = 10;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_ERR_CHECKSUM);
    assert_int_equal(bus.counters.checksum_errors, 4);
    assert_int_equal(bus.counters.retries, 3);
    assert_int_equal(bus.counters.timeouts, 0);
}

static void test_status_from_another_id_is_ignored(void **state) {
    (void)state;
    bench.servo[0].wrong_id_first = true;
    bench.servo[0].mem[AX12_ADDR_PRESENT_TEMPERATURE] = 41;
    uint8_t t = 0;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_OK);
    assert_int_equal(t, 41);
    assert_int_equal(bus.counters.retries, 0);
    /* only someone else answers: that is no answer */
    bench.servo[0].wrong_id_first = false;
    bench.servo[0].wrong_id_only = true;
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_ERR_TIMEOUT);
    assert_int_equal(bus.counters.timeouts, 3);
    assert_int_equal(bus.counters.bad_packets, 0);
}

static void test_status_with_wrong_length_is_a_bad_packet(void **state) {
    (void)state;
    bench.servo[0].wrong_length_next = 1;
    uint8_t pos[2];
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2, pos, NULL), BRACE_OK);
    assert_int_equal(bus.counters.bad_packets, 1);
    assert_int_equal(bus.counters.retries, 1);
    bench.servo[0].wrong_length_next = 10;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2, pos, NULL), BRACE_ERR_BAD_PACKET);
}

static void test_servo_error_bits_are_reported(void **state) {
    (void)state;
    bench.servo[1].error = AX12_ERR_OVERLOAD | AX12_ERR_OVERHEATING;
    uint8_t err = 0;
    uint8_t t;
    assert_int_equal(ax12_bus_read(&bus, 2, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, &err), BRACE_OK);
    assert_int_equal(err, 0x24);
    assert_int_equal(ax12_bus_servo(&bus, 2)->last_error, 0x24);
    assert_int_equal(bus.counters.servo_errors, 1);
    bench.servo[1].error = 0;
    assert_int_equal(ax12_bus_ping(&bus, 2, &err), BRACE_OK);
    assert_int_equal(err, 0);
    assert_int_equal(ax12_bus_servo(&bus, 2)->last_error, 0);
}

static void test_echo_of_our_own_packet_is_skipped(void **state) {
    (void)state;
    bench.servo[0].echo = true;
    uint8_t pos[2];
    /* the echo of this READ would parse as a status from ID 1 with 2 params: 0x24 0x02 */
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION] = 0x34;
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION + 1] = 0x01;
    uint8_t err = 0xAA;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2, pos, &err), BRACE_OK);
    assert_int_equal(pos[0] | (pos[1] << 8), 0x134);
    assert_int_equal(err, 0);
    assert_int_equal(ax12_bus_ping(&bus, 1, &err), BRACE_OK);
    assert_int_equal(err, 0);
    assert_int_equal(bus.counters.bad_packets, 0);
    assert_int_equal(bus.counters.retries, 0);
}

static void test_ping_answer_identical_to_the_ping_is_accepted(void **state) {
    (void)state;
    /* Input voltage error alone makes the status FF FF 01 02 01 FB: the PING's own bytes. */
    bench.servo[0].error = AX12_ERR_INPUT_VOLTAGE;
    uint8_t err = 0;
    assert_int_equal(ax12_bus_ping(&bus, 1, &err), BRACE_OK);
    assert_int_equal(err, AX12_ERR_INPUT_VOLTAGE);
    assert_int_equal(ax12_bus_servo(&bus, 1)->last_error, AX12_ERR_INPUT_VOLTAGE);
}

static void test_noise_before_the_status_is_skipped(void **state) {
    (void)state;
    bench.servo[0].noise_first = true;
    uint8_t t = 0;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_OK);
    assert_int_equal(t, 0x20);
}

static void test_stale_bytes_are_flushed_before_a_transaction(void **state) {
    (void)state;
    /* A late status of an earlier transaction (temperature 99) is still in the receiver. */
    const uint8_t stale[] = {0xFF, 0xFF, 0x01, 0x03, 0x00, 99, (uint8_t) ~(0x01 + 0x03 + 99)};
    fake_hal_bus_reply(stale, sizeof stale);
    uint8_t t = 0;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_OK);
    assert_int_equal(t, 0x20);
}

static void test_write_waits_for_status_only_at_return_level_2(void **state) {
    (void)state;
    uint8_t err = 0xAA;
    /* level 2 (factory): the WRITE is answered and awaited */
    assert_int_equal(ax12_bus_write_u16(&bus, 1, AX12_ADDR_GOAL_POSITION, 500, &err), BRACE_OK);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_GOAL_POSITION], 0xF4);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_GOAL_POSITION + 1], 0x01);
    assert_int_equal(err, 0);
    bench.servo[0].silent_next = 5;
    assert_int_equal(ax12_bus_write_u8(&bus, 1, AX12_ADDR_LED, 1, NULL), BRACE_ERR_TIMEOUT);
    /* level 1: nothing answers a WRITE, so nothing is awaited */
    bench.servo[0].silent_next = 0;
    bench.servo[0].mem[AX12_ADDR_STATUS_RETURN_LEVEL] = 1;
    bus.status_return_level = 1;
    uint32_t timeouts = bus.counters.timeouts;
    uint64_t t0 = hal_micros();
    assert_int_equal(ax12_bus_write_u8(&bus, 1, AX12_ADDR_TORQUE_ENABLE, 1, &err), BRACE_OK);
    assert_true(hal_micros() - t0 < ax12_bus_reply_timeout_us(&bus, 6));
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_TORQUE_ENABLE], 1);
    assert_int_equal(bus.counters.timeouts, timeouts);
    /* but a READ still is */
    uint8_t t;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_OK);
}

static void test_read_at_return_level_0_is_refused_without_sending(void **state) {
    (void)state;
    bus.status_return_level = 0;
    uint8_t t;
    assert_int_equal(ax12_bus_read(&bus, 1, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL), BRACE_ERR_STATE);
    const uint8_t *b;
    assert_int_equal(written(&b), 0);
    /* PING is answered at every level */
    bench.servo[0].mem[AX12_ADDR_STATUS_RETURN_LEVEL] = 0;
    assert_int_equal(ax12_bus_ping(&bus, 1, NULL), BRACE_OK);
}

static void test_broadcast_never_waits(void **state) {
    (void)state;
    uint64_t t0 = hal_micros();
    assert_int_equal(ax12_bus_write_u8(&bus, AX12_BROADCAST_ID, AX12_ADDR_LED, 1, NULL), BRACE_OK);
    assert_int_equal(ax12_bus_ping(&bus, AX12_BROADCAST_ID, NULL), BRACE_OK);
    assert_int_equal(ax12_bus_action(&bus), BRACE_OK);
    assert_true(hal_micros() - t0 < 20u);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_LED], 1);
    assert_int_equal(bench.servo[1].mem[AX12_ADDR_LED], 1);
    assert_int_equal(bus.counters.timeouts, 0);
    assert_int_equal(bus.counters.packets, 3);
    uint8_t t;
    assert_int_equal(ax12_bus_read(&bus, AX12_BROADCAST_ID, AX12_ADDR_PRESENT_TEMPERATURE, 1, &t, NULL),
                     BRACE_ERR_BAD_ARG);
}

static void test_sync_write_sends_emanual_vector_and_moves_both_servos(void **state) {
    (void)state;
    bench.servo[0].id = 0; /* the e-Manual example uses IDs 0 and 1 */
    bench.servo[1].id = 1;
    const uint8_t sids[] = {0, 1};
    const uint8_t data[] = {0x10, 0x00, 0x50, 0x01, 0x20, 0x02, 0x60, 0x03};
    assert_int_equal(ax12_bus_sync_write(&bus, AX12_ADDR_GOAL_POSITION, 4, sids, data, 2), BRACE_OK);
    const uint8_t want[] = {0xFF, 0xFF, 0xFE, 0x0E, 0x83, 0x1E, 0x04, 0x00, 0x10,
                            0x00, 0x50, 0x01, 0x01, 0x20, 0x02, 0x60, 0x03, 0x67};
    const uint8_t *b;
    assert_int_equal(written(&b), sizeof want);
    assert_memory_equal(b, want, sizeof want);
    assert_memory_equal(bench.servo[0].mem + AX12_ADDR_GOAL_POSITION, data, 4);
    assert_memory_equal(bench.servo[1].mem + AX12_ADDR_GOAL_POSITION, data + 4, 4);
    assert_int_equal(bus.counters.timeouts, 0);
}

static void test_reg_write_waits_for_action(void **state) {
    (void)state;
    const uint8_t goal[] = {0xF4, 0x01};
    uint8_t err = 0xAA;
    assert_int_equal(ax12_bus_reg_write(&bus, 1, AX12_ADDR_GOAL_POSITION, goal, 2, &err), BRACE_OK);
    assert_int_equal(err, 0);
    const uint8_t want[] = {0xFF, 0xFF, 0x01, 0x05, 0x04, 0x1E, 0xF4, 0x01, 0xE2};
    const uint8_t *b;
    assert_int_equal(written(&b), sizeof want);
    assert_memory_equal(b, want, sizeof want);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_GOAL_POSITION], 0);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_REGISTERED], 1);
    fake_hal_bus_clear_written();
    assert_int_equal(ax12_bus_action(&bus), BRACE_OK);
    const uint8_t action[] = {0xFF, 0xFF, 0xFE, 0x02, 0x05, 0xFA};
    assert_int_equal(written(&b), sizeof action);
    assert_memory_equal(b, action, sizeof action);
    assert_memory_equal(bench.servo[0].mem + AX12_ADDR_GOAL_POSITION, goal, 2);
    assert_int_equal(bench.servo[0].mem[AX12_ADDR_REGISTERED], 0);
}

static void test_bad_arguments_send_nothing(void **state) {
    (void)state;
    uint8_t d[4] = {0};
    assert_int_equal(ax12_bus_ping(&bus, 0xFF, NULL), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_read(&bus, 1, 36, 0, d, NULL), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_read(&bus, 1, 36, 2, NULL, NULL), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_write(&bus, 1, 30, d, 0, NULL), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_sync_write(&bus, 30, 4, ids, d, 0), BRACE_ERR_BAD_ARG);
    const uint8_t *b;
    assert_int_equal(written(&b), 0);
    assert_int_equal(bus.counters.packets, 0);
}

/* ---- non-blocking READ (the control tick's feedback) ----------------------------------------- */

static void test_nonblocking_read_returns_at_once_and_takes_the_answer_when_it_arrives(void **state) {
    (void)state;
    bus.margin_us = 1000; /* an emulated bus's latency allowance */
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = 500;
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION] = 0x21;
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION + 1] = 0x01;
    uint64_t t0 = hal_micros();
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2), BRACE_OK);
    assert_true(hal_micros() - t0 < 10u); /* sent, not awaited */
    /* READ address 36, 2 bytes; checksum ~(01 + 04 + 02 + 24 + 02) per the e-Manual */
    const uint8_t want[] = {0xFF, 0xFF, 0x01, 0x04, 0x02, 0x24, 0x02, 0xD2};
    const uint8_t *b;
    assert_int_equal(written(&b), sizeof want);
    assert_memory_equal(b, want, sizeof want);
    assert_true(ax12_bus_read_pending(&bus));
    uint8_t d[2] = {0, 0}, err = 0xAA;
    assert_int_equal(ax12_bus_read_poll(&bus, d, &err), BRACE_ERR_EMPTY);
    fake_hal_advance_us(400);
    assert_int_equal(ax12_bus_read_poll(&bus, d, &err), BRACE_ERR_EMPTY);
    fake_hal_advance_us(100);
    assert_int_equal(ax12_bus_read_poll(&bus, d, &err), BRACE_OK);
    assert_int_equal(d[0] | (d[1] << 8), 0x121);
    assert_int_equal(err, 0);
    assert_false(ax12_bus_read_pending(&bus));
    assert_int_equal(bus.counters.packets, 1);
    assert_int_equal(bus.counters.timeouts, 0);
    assert_int_equal(ax12_bus_read_poll(&bus, d, &err), BRACE_ERR_EMPTY); /* nothing in flight */
}

static void test_nonblocking_read_times_out_at_its_deadline_and_is_counted(void **state) {
    (void)state;
    bench.servo[0].present = false;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 6), BRACE_OK);
    uint64_t sent = bus.pending.sent_us;
    assert_int_equal(bus.pending.deadline_us, sent + ax12_bus_reply_timeout_us(&bus, 12));
    uint8_t d[6];
    fake_hal_set_time_us(bus.pending.deadline_us - 5u);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_EMPTY);
    fake_hal_set_time_us(bus.pending.deadline_us);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_TIMEOUT);
    assert_false(ax12_bus_read_pending(&bus));
    ax12_servo_stats *s = ax12_bus_servo(&bus, 1);
    assert_int_equal(bus.counters.timeouts, 1);
    assert_int_equal(bus.counters.retries, 0); /* one attempt: the next round is the retry */
    assert_int_equal(s->consecutive_timeouts, 1);
    assert_int_equal(s->failing_since_us, sent);
    assert_int_equal(s->missed, 0);
    /* a second failure keeps the start of the run; an answer ends it */
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 6), BRACE_OK);
    fake_hal_advance_us(ax12_bus_reply_timeout_us(&bus, 12));
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_TIMEOUT);
    assert_int_equal(s->consecutive_failures, 2);
    assert_int_equal(s->failing_since_us, sent);
    bench.servo[0].present = true;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 6), BRACE_OK);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_OK);
    assert_int_equal(s->consecutive_failures, 0);
    assert_int_equal(s->consecutive_timeouts, 0);
}

static void test_abandoned_read_is_a_missed_reply_and_its_late_answer_is_not_taken_for_the_next(void **state) {
    (void)state;
    bus.margin_us = 1000;
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = 300;
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION] = 0x11;
    bench.servo[1].late_next = 1;
    bench.servo[1].late_us = 600;
    bench.servo[1].mem[AX12_ADDR_PRESENT_POSITION] = 0x22;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2), BRACE_OK);
    assert_int_equal(ax12_bus_read_abandon(&bus), 1);
    assert_int_equal(ax12_bus_read_abandon(&bus), AX12_BROADCAST_ID); /* nothing left */
    ax12_servo_stats *s1 = ax12_bus_servo(&bus, 1);
    assert_int_equal(s1->missed, 1);
    assert_int_equal(bus.counters.missed, 1);
    assert_int_equal(s1->timeouts, 1); /* a missed reply is a timeout for the statistics */
    assert_int_equal(s1->consecutive_timeouts, 1);
    /* servo 1's status arrives at +300 us, in the middle of the READ of servo 2 */
    assert_int_equal(ax12_bus_read_start(&bus, 2, AX12_ADDR_PRESENT_POSITION, 2), BRACE_OK);
    uint8_t d[2] = {0, 0};
    fake_hal_advance_us(350);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_EMPTY);
    fake_hal_advance_us(300);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_OK);
    assert_int_equal(d[0], 0x22);
    /* servo 1's answer came within its READ's deadline: not servo 2's data, but servo 1 is alive */
    assert_int_equal(s1->late_answers, 1);
    assert_int_equal(s1->consecutive_timeouts, 0);
    assert_int_equal(s1->consecutive_failures, 0);
}

static void test_answer_after_the_given_up_reads_deadline_proves_nothing(void **state) {
    (void)state;
    bus.margin_us = 1000;
    uint32_t deadline = ax12_bus_reply_timeout_us(&bus, 8);
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = deadline + 50u;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2), BRACE_OK);
    assert_int_equal(ax12_bus_read_abandon(&bus), 1);
    fake_hal_advance_us(deadline + 100u);
    ax12_bus_idle(&bus); /* the late answer is read now: too late */
    ax12_servo_stats *s1 = ax12_bus_servo(&bus, 1);
    assert_int_equal(s1->late_answers, 0);
    assert_int_equal(s1->consecutive_timeouts, 1);
    /* the same answer within the deadline, read while the bus is idle, counts */
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = deadline - 50u;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 2), BRACE_OK);
    assert_int_equal(ax12_bus_read_abandon(&bus), 1);
    assert_int_equal(s1->consecutive_timeouts, 2);
    fake_hal_advance_us(deadline - 40u);
    ax12_bus_idle(&bus);
    assert_int_equal(s1->late_answers, 1);
    assert_int_equal(s1->consecutive_timeouts, 0);
}

static void test_blocking_call_gives_up_a_read_in_flight_first(void **state) {
    (void)state;
    bench.servo[0].present = false;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 6), BRACE_OK);
    assert_int_equal(ax12_bus_read_start(&bus, 2, AX12_ADDR_PRESENT_POSITION, 6), BRACE_ERR_STATE);
    assert_int_equal(bus.counters.packets, 1); /* the refused one was not sent */
    assert_int_equal(ax12_bus_ping(&bus, 2, NULL), BRACE_OK);
    assert_false(ax12_bus_read_pending(&bus));
    assert_int_equal(ax12_bus_servo(&bus, 1)->missed, 1);
}

static void test_corrupt_answer_is_what_a_nonblocking_read_reports_at_its_deadline(void **state) {
    (void)state;
    bench.servo[0].corrupt_next = 1;
    assert_int_equal(ax12_bus_read_start(&bus, 1, AX12_ADDR_PRESENT_POSITION, 6), BRACE_OK);
    uint8_t d[6];
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_EMPTY); /* a valid one may follow */
    fake_hal_set_time_us(bus.pending.deadline_us);
    assert_int_equal(ax12_bus_read_poll(&bus, d, NULL), BRACE_ERR_CHECKSUM);
    assert_false(ax12_bus_read_pending(&bus));
    ax12_servo_stats *s = ax12_bus_servo(&bus, 1);
    assert_int_equal(s->checksum_errors, 1);
    assert_int_equal(s->consecutive_failures, 1);
    assert_int_equal(s->consecutive_timeouts, 0);
    assert_int_equal(bus.counters.timeouts, 0);
}

static void test_nonblocking_read_refuses_bad_arguments_and_level_0(void **state) {
    (void)state;
    assert_int_equal(ax12_bus_read_start(&bus, AX12_BROADCAST_ID, 36, 6), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_read_start(&bus, 1, 36, 0), BRACE_ERR_BAD_ARG);
    assert_int_equal(ax12_bus_read_start(&bus, 1, 36, 9), BRACE_ERR_BAD_ARG);
    bus.status_return_level = AX12_SRL_PING_ONLY;
    assert_int_equal(ax12_bus_read_start(&bus, 1, 36, 6), BRACE_ERR_STATE);
    assert_int_equal(bus.counters.packets, 0);
}

#define T(f) cmocka_unit_test_setup(f, setup)

int main(void) {
    const struct CMUnitTest tests[] = {
        T(test_reply_timeout_is_byte_time_plus_return_delay_plus_margin),
        T(test_transaction_time_on_the_wire_at_1_mbps),
        T(test_ping_sends_emanual_packet_and_accepts_status),
        T(test_read_returns_the_servo_data),
        T(test_missing_servo_times_out_on_the_clock_and_retries_are_counted),
        T(test_a_reply_after_one_timeout_succeeds_and_resets_consecutive_timeouts),
        T(test_corrupt_checksum_is_retried_and_counted),
        T(test_status_from_another_id_is_ignored),
        T(test_status_with_wrong_length_is_a_bad_packet),
        T(test_servo_error_bits_are_reported),
        T(test_echo_of_our_own_packet_is_skipped),
        T(test_ping_answer_identical_to_the_ping_is_accepted),
        T(test_noise_before_the_status_is_skipped),
        T(test_stale_bytes_are_flushed_before_a_transaction),
        T(test_write_waits_for_status_only_at_return_level_2),
        T(test_read_at_return_level_0_is_refused_without_sending),
        T(test_broadcast_never_waits),
        T(test_sync_write_sends_emanual_vector_and_moves_both_servos),
        T(test_reg_write_waits_for_action),
        T(test_bad_arguments_send_nothing),
        T(test_nonblocking_read_returns_at_once_and_takes_the_answer_when_it_arrives),
        T(test_nonblocking_read_times_out_at_its_deadline_and_is_counted),
        T(test_abandoned_read_is_a_missed_reply_and_its_late_answer_is_not_taken_for_the_next),
        T(test_answer_after_the_given_up_reads_deadline_proves_nothing),
        T(test_blocking_call_gives_up_a_read_in_flight_first),
        T(test_corrupt_answer_is_what_a_nonblocking_read_reports_at_its_deadline),
        T(test_nonblocking_read_refuses_bad_arguments_and_level_0),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
