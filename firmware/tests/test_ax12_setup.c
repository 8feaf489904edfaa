/* AX-12 EEPROM set-up over the fake HAL: the order of the set-up's packets, servos left at any
 * Status Return Level, refusals (locked EEPROM, missing servo, bad arguments) and its deadlines. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <stdbool.h>
#include <string.h>

#include "ax12_setup.h"
#include "support/fake_hal.h"
#include "support/test_servos.h"

static ax12_bus bus;

static int setup(void **state) {
    (void)state;
    test_bench_bus(&bus, 2);
    return 0;
}

static void assert_configured(const test_servo *s, uint8_t rdt, uint8_t srl, uint16_t cw, uint16_t ccw) {
    assert_int_equal(s->mem[AX12_ADDR_RETURN_DELAY_TIME], rdt);
    assert_int_equal(s->mem[AX12_ADDR_STATUS_RETURN_LEVEL], srl);
    assert_int_equal(s->mem[AX12_ADDR_CW_ANGLE_LIMIT] | (s->mem[AX12_ADDR_CW_ANGLE_LIMIT + 1] << 8), cw);
    assert_int_equal(s->mem[AX12_ADDR_CCW_ANGLE_LIMIT] | (s->mem[AX12_ADDR_CCW_ANGLE_LIMIT + 1] << 8), ccw);
}

static void test_setup_factory_servo_writes_status_level_last(void **state) {
    (void)state;
    bus.return_delay_us = 0;
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 100, 900), BRACE_OK);
    assert_configured(&bench.servo[0], 0, 1, 100, 900);
    /* READ level, WRITE 5..9, WRITE 16, READ back 5..16 */
    uint8_t addr = 0;
    assert_int_equal(test_bench_written_inst(0, &addr), AX12_INST_READ);
    assert_int_equal(addr, AX12_ADDR_STATUS_RETURN_LEVEL);
    assert_int_equal(test_bench_written_inst(1, &addr), AX12_INST_WRITE);
    assert_int_equal(addr, AX12_ADDR_RETURN_DELAY_TIME);
    assert_int_equal(test_bench_written_inst(2, &addr), AX12_INST_WRITE);
    assert_int_equal(addr, AX12_ADDR_STATUS_RETURN_LEVEL);
    assert_int_equal(test_bench_written_inst(3, &addr), AX12_INST_READ);
    assert_int_equal(test_bench_written_inst(4, NULL), 0);
    assert_int_equal(bus.counters.timeouts, 0);
    /* bus-wide settings are the caller's to change */
    assert_int_equal(bus.return_delay_us, 0);
    assert_int_equal(bus.status_return_level, 2);
    /* the other servo was not touched */
    assert_configured(&bench.servo[1], 250, 2, 0, 1023);
}

static void test_setup_servo_left_at_level_0_by_an_earlier_boot(void **state) {
    (void)state;
    bench.servo[0].mem[AX12_ADDR_STATUS_RETURN_LEVEL] = 0;
    bench.servo[0].mem[AX12_ADDR_RETURN_DELAY_TIME] = 0;
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 200, 800), BRACE_OK);
    assert_configured(&bench.servo[0], 0, 1, 200, 800);
}

static void test_setup_works_whichever_level_answers_the_level_write(void **state) {
    (void)state;
    bench.servo[0].reply_at_old_level = true; /* 2 -> 1: this write is still answered */
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 0, 1023), BRACE_OK);
    assert_configured(&bench.servo[0], 0, 1, 0, 1023);
    bench.servo[1].reply_at_old_level = true; /* 2 -> 0: answered once more, drained */
    assert_int_equal(ax12_setup_servo(&bus, 2, 0, 0, 0, 1023), BRACE_OK);
    assert_configured(&bench.servo[1], 0, 0, 0, 1023);
    uint8_t left[8];
    assert_int_equal(hal_bus_read(left, sizeof left), 0); /* its answer was taken, not left to collide */
    assert_int_equal(bus.counters.timeouts, 0);
}

static void test_setup_reports_a_locked_eeprom(void **state) {
    (void)state;
    bench.servo[0].eeprom_locked = true;
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 100, 900), BRACE_ERR_SERVO);
}

static void test_setup_reports_a_missing_servo(void **state) {
    (void)state;
    bench.servo[0].present = false;
    uint32_t saved = bus.return_delay_us = 40;
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 100, 900), BRACE_ERR_TIMEOUT);
    assert_int_equal(bus.return_delay_us, saved);
}

static void test_setup_rejects_out_of_range_arguments(void **state) {
    (void)state;
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 900, 100), BRACE_ERR_RANGE);
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 0, 0), BRACE_ERR_RANGE); /* wheel mode */
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 0, 1024), BRACE_ERR_RANGE);
    assert_int_equal(ax12_setup_servo(&bus, 1, 255, 1, 0, 1023), BRACE_ERR_RANGE);
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 3, 0, 1023), BRACE_ERR_RANGE);
    assert_int_equal(ax12_setup_servo(&bus, AX12_BROADCAST_ID, 0, 1, 0, 1023), BRACE_ERR_RANGE);
    size_t n = 1;
    (void)fake_hal_bus_written(&n);
    assert_int_equal(n, 0);
}

static void test_setup_waits_for_a_servo_still_at_500_us_return_delay(void **state) {
    (void)state;
    /* The bus was told 0 us, but a factory servo answers after 500 us: the set-up must still hear
     * it. The fake answers at once, so check the deadline the set-up used instead. */
    bus.return_delay_us = 0;
    bench.servo[0].silent_next = 1; /* its first READ times out: measure how long that took */
    bus.max_retries = 1;
    uint64_t t0 = hal_micros();
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 100, 900), BRACE_OK);
    uint64_t elapsed = hal_micros() - t0;
    assert_true(elapsed >= 6u * 10u + AX12_BUS_MAX_RETURN_DELAY_US + bus.margin_us);
    assert_int_equal(bus.return_delay_us, 0);
}

static void test_setup_matches_only_a_servo_holding_every_setting(void **state) {
    (void)state;
    bus.status_return_level = AX12_SRL_READ;
    assert_false(ax12_setup_matches(&bus, 1, 0, 1, 100, 900)); /* factory settings */
    assert_int_equal(ax12_setup_servo(&bus, 1, 0, 1, 100, 900), BRACE_OK);
    assert_true(ax12_setup_matches(&bus, 1, 0, 1, 100, 900));
    assert_false(ax12_setup_matches(&bus, 1, 0, 1, 100, 901));
    assert_false(ax12_setup_matches(&bus, 1, 2, 1, 100, 900));
    assert_false(ax12_setup_matches(&bus, 1, 0, 2, 100, 900));
    bench.servo[0].present = false;
    assert_false(ax12_setup_matches(&bus, 1, 0, 1, 100, 900));
}

#define T(f) cmocka_unit_test_setup(f, setup)

int main(void) {
    const struct CMUnitTest tests[] = {
        T(test_setup_factory_servo_writes_status_level_last),
        T(test_setup_servo_left_at_level_0_by_an_earlier_boot),
        T(test_setup_works_whichever_level_answers_the_level_write),
        T(test_setup_reports_a_locked_eeprom),
        T(test_setup_reports_a_missing_servo),
        T(test_setup_rejects_out_of_range_arguments),
        T(test_setup_waits_for_a_servo_still_at_500_us_return_delay),
        T(test_setup_matches_only_a_servo_holding_every_setting),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
