/* The control tick's bus schedule against late and silent servos, on the fake clock with real tick
 * timing (fake_hal clock mode: a tick taken more than a period late counts as missed, exactly as the
 * posix and STM32 HALs count tick_overruns). The bus is an emulated one: its HAL reports 20 ms of
 * reply latency allowance, as the native emulator's does. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <string.h>

#include "ax12_units.h"
#include "brace_controller_status_t.h"
#include "controller.h"
#include "link_session.h"
#include "safety.h"
#include "support/fake_hal.h"
#include "support/test_rig.h"
#include "support/test_servos.h"

#define EMU_LATENCY_US 20000u

static controller ctl;
static link_session host;
static test_rig_heard heard;

static void step(void) {
    test_rig_step(&ctl, &host, test_rig_record, &heard);
}

static void torque_on(void) {
    link_message m;
    memset(&m, 0, sizeof m);
    m.command.op = BRACE_COMMAND_T_TORQUE_ON;
    int before = heard.acks;
    assert_int_equal(link_session_send(&host, LINK_TYPE_COMMAND, &m, hal_micros(), NULL), BRACE_OK);
    for (int i = 0; i < 20 && heard.acks == before; i++) {
        step();
    }
    assert_int_equal(heard.acks, before + 1);
    assert_true(ctl.torque_on);
}

/* Boot on a bus with the given latency allowance, handshake, torque on, then real tick timing. */
static void start(uint32_t bus_latency_us) {
    memset(&heard, 0, sizeof heard);
    test_rig_start_bus(&ctl, &host, 42u, bus_latency_us);
    for (int i = 0; i < 4; i++) {
        step();
    }
    ctl.cfg.watchdog_ms = 0; /* the host of these tests sends nothing while the clock runs */
    torque_on();
    fake_hal_set_tick_clock(true);
}

static int setup_emulated(void **state) {
    (void)state;
    start(EMU_LATENCY_US);
    return 0;
}

static int setup_real_bus(void **state) {
    (void)state;
    start(0u);
    return 0;
}

/* Run the main loop until the fake clock has advanced by us (or stop() says so). */
static void run_for(uint64_t us, bool (*stop)(void)) {
    uint64_t end = hal_micros() + us;
    for (uint32_t guard = 0; hal_micros() < end && guard < 1000000u; guard++) {
        step();
        if (stop != NULL && stop()) {
            return;
        }
    }
}

static bool servo_missing(void) {
    return (ctl.motion.faults & BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING) != 0;
}

static void test_late_replies_cost_feedback_never_tick_time(void **state) {
    (void)state;
    uint32_t ticks0 = ctl.tick.count;
    /* servo 3: three replies 12 ms late (within the 20 ms allowance, over two ticks); servo 1: one
     * reply 4.5 ms late (past the tick's 3.5 ms bus budget) */
    bench.servo[2].late_next = 3;
    bench.servo[2].late_us = 12000;
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = 4500;
    run_for(1000000u, NULL);
    assert_int_equal(ctl.tick.overruns, 0);
    assert_true(ctl.tick.count - ticks0 >= 199u);
    /* a late reply is given up when the next tick needs the bus (one that arrives while servo 3's
     * next READ waits is taken as its answer: protocol 1.0 has no sequence numbers) */
    ax12_servo_stats *s3 = ax12_bus_servo(&ctl.bus, 3);
    assert_true(s3->missed >= 1u && s3->missed <= 3u);
    assert_int_equal(ctl.bus.counters.missed, s3->missed);
    assert_int_equal(ax12_bus_servo(&ctl.bus, 1)->missed, 0); /* carried over: it came before the next tick */
    assert_int_equal(ctl.motion.faults, 0);
    for (int i = 0; i < 5; i++) {
        assert_int_equal(ctl.feedback.servo_ok[i], 1);
    }
}

static void test_servo_always_late_within_the_allowance_is_not_declared_missing(void **state) {
    (void)state;
    /* every answer of servo 3 comes 12 ms late: each READ is given up when the next tick needs the
     * bus, but the answers still come within the 20 ms allowance, so it is alive */
    bench.servo[2].late_next = -1;
    bench.servo[2].late_us = 12000;
    run_for(1000000u, NULL);
    assert_int_equal(ctl.tick.overruns, 0);
    assert_int_equal(ctl.motion.faults, 0);
    assert_int_equal(ctl.feedback.servo_ok[2], 1);
    ax12_servo_stats *s3 = ax12_bus_servo(&ctl.bus, 3);
    assert_true(s3->missed >= 20u);
    assert_true(s3->late_answers >= 10u);
    /* once it stops answering at all, it is missing within the bound */
    bench.servo[2].present = false;
    uint64_t t0 = hal_micros();
    run_for(1000000u, servo_missing);
    assert_true(servo_missing());
    assert_int_equal(ctl.motion.fault_joint, 2);
    assert_true(hal_micros() - t0 <= feedback_missing_after_us(&ctl.bus) + 5u * ctl.tick.period_us);
}

static void test_reply_after_the_bus_budget_is_still_taken_before_the_next_tick(void **state) {
    (void)state;
    run_for(20000u, NULL);
    bench.servo[0].late_next = 1;
    bench.servo[0].late_us = 4000; /* the budget ends 3.5 ms into the tick, the next tick at 5 ms */
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION] = 0x00;
    bench.servo[0].mem[AX12_ADDR_PRESENT_POSITION + 1] = 0x03; /* 768 */
    run_for(12000u, NULL);
    float want = ax12_position_to_rad(768, ctl.cfg.center[0], ctl.cfg.direction[0]);
    assert_true(ctl.feedback.position[0] == want);
    ax12_servo_stats *s1 = ax12_bus_servo(&ctl.bus, 1);
    assert_int_equal(s1->missed, 0);
    assert_int_equal(s1->timeouts, 0);
    assert_int_equal(ctl.tick.overruns, 0);
}

static void test_silent_servo_on_an_emulated_bus_is_faulted_within_the_bound(void **state) {
    (void)state;
    run_for(20000u, NULL);
    uint32_t bound_lo = feedback_missing_after_us(&ctl.bus);
    assert_int_equal(bound_lo, SAFETY_MISSING_AFTER_TIMEOUTS * ax12_bus_reply_timeout_us(&ctl.bus, 14));
    assert_true(bound_lo >= SAFETY_MISSING_AFTER_TIMEOUTS * EMU_LATENCY_US);
    uint64_t bound_hi = bound_lo + 2u * ctl.tick.period_us;
    uint64_t t0 = hal_micros();
    bench.servo[4].present = false;
    run_for(1000000u, servo_missing);
    uint64_t elapsed = hal_micros() - t0;
    assert_true(servo_missing());
    assert_true(elapsed >= bound_lo); /* not before the latency allowance says so */
    assert_true(elapsed <= bound_hi); /* and not later than the documented bound */
    assert_int_equal(ctl.motion.fault_joint, 4);
    assert_int_equal(ctl.feedback.servo_ok[4], 0);
    assert_int_equal(ctl.tick.overruns, 0); /* ten-odd missed replies of 20 ms allowance: no late tick */
    for (int i = 0; i < 4; i++) {
        assert_int_equal(ctl.feedback.servo_ok[i], 1);
    }
    run_for(20000u, NULL);
    assert_int_equal(heard.faults, 1);
    assert_int_equal(heard.last_fault.fault, BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING);
    assert_int_equal(heard.last_fault.servo_id, 5);
}

static void test_silent_servo_on_a_real_bus_is_faulted_after_three_missed_reads(void **state) {
    (void)state;
    run_for(20000u, NULL);
    uint64_t t0 = hal_micros();
    bench.servo[1].present = false;
    run_for(1000000u, servo_missing);
    uint64_t elapsed = hal_micros() - t0;
    assert_true(servo_missing());
    assert_int_equal(ctl.motion.fault_joint, 1);
    /* one READ per tick: the third miss comes within three ticks of the first */
    assert_true(elapsed <= 4u * ctl.tick.period_us);
    assert_int_equal(ax12_bus_servo(&ctl.bus, 2)->consecutive_timeouts, SAFETY_MISSING_AFTER_TIMEOUTS);
    assert_int_equal(ctl.tick.overruns, 0);
}

static bool bus_fault(void) {
    return (ctl.motion.faults & BRACE_CONTROLLER_STATUS_T_FAULT_BUS_TIMEOUT) != 0;
}

static void test_garbage_fault_comes_after_three_answers_not_the_allowance(void **state) {
    (void)state;
    run_for(20000u, NULL);
    uint64_t t0 = hal_micros();
    bench.servo[1].corrupt_next = 1000;
    run_for(1000000u, bus_fault);
    assert_true(bus_fault());
    assert_true(hal_micros() - t0 <= 4u * ctl.tick.period_us);
    assert_false(servo_missing());
    assert_int_equal(ctl.motion.fault_joint, 1);
    assert_int_equal(ctl.tick.overruns, 0);
}

static void test_garbage_mixed_with_late_garbage_is_a_bus_fault_not_a_missing_servo(void **state) {
    (void)state;
    run_for(20000u, NULL);
    /* every answer of servo 2 corrupted, and every other one so late that its READ is given up
     * first (a timeout): the run holds timeouts, but the servo is on the bus */
    bench.servo[1].corrupt_next = 100000;
    uint64_t t0 = hal_micros();
    for (uint32_t k = 0; k < 400u && !bus_fault() && !servo_missing(); k++) {
        bench.servo[1].late_next = (k % 2u == 0u) ? 1 : 0;
        bench.servo[1].late_us = 30000;
        run_for(ctl.tick.period_us, NULL);
    }
    ax12_servo_stats *s2 = ax12_bus_servo(&ctl.bus, 2);
    assert_true(s2->consecutive_timeouts >= SAFETY_MISSING_AFTER_TIMEOUTS);
    assert_true(bus_fault());
    assert_false(servo_missing());
    assert_int_equal(ctl.motion.fault_joint, 1);
    assert_true(hal_micros() - t0 <= feedback_missing_after_us(&ctl.bus) + 4u * ctl.tick.period_us);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_late_replies_cost_feedback_never_tick_time, setup_emulated),
        cmocka_unit_test_setup(test_servo_always_late_within_the_allowance_is_not_declared_missing, setup_emulated),
        cmocka_unit_test_setup(test_reply_after_the_bus_budget_is_still_taken_before_the_next_tick, setup_emulated),
        cmocka_unit_test_setup(test_silent_servo_on_an_emulated_bus_is_faulted_within_the_bound, setup_emulated),
        cmocka_unit_test_setup(test_silent_servo_on_a_real_bus_is_faulted_after_three_missed_reads, setup_real_bus),
        cmocka_unit_test_setup(test_garbage_fault_comes_after_three_answers_not_the_allowance, setup_emulated),
        cmocka_unit_test_setup(test_garbage_mixed_with_late_garbage_is_a_bus_fault_not_a_missing_servo, setup_emulated),
    };
    return cmocka_run_group_tests_name("control_tick", tests, NULL, NULL);
}
