/* Safety rules: joint limits, segment limits clamped to the configuration, alarm bits, watchdog;
 * and the joint configuration's defaults and validation. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "ax12_table.h"
#include "brace_controller_status_t.h"
#include "joint_config.h"
#include "safety.h"

static void test_default_config_is_five_joints_centered_on_512(void **state) {
    (void)state;
    joint_config c;
    joint_config_default(&c);
    assert_int_equal(c.n, 5);
    for (uint8_t i = 0; i < 5; i++) {
        assert_int_equal(c.id[i], i + 1);
        assert_int_equal(c.center[i], 512);
        /* 512 units of 300/1024 degrees = 150 degrees = 2.618 rad */
        assert_true(fabsf(c.min_position[i] + 2.6180f) < 1e-3f);
        assert_true(fabsf(c.max_position[i] - 2.6129f) < 1e-3f);
    }
    assert_int_equal(c.control_hz, 200);
    assert_int_equal(c.watchdog_ms, 200);
}

static void test_target_outside_limits_names_the_joint(void **state) {
    (void)state;
    joint_config c;
    joint_config_default(&c);
    float q[5] = {0.0f, 0.5f, -0.5f, 2.7f, 0.0f};
    float bad = 0.0f;
    assert_int_equal(safety_check_targets(&c, q, 5, &bad), 3);
    assert_true(fabsf(bad - 2.7f) < 1e-6f);
    q[3] = 0.0f;
    assert_int_equal(safety_check_targets(&c, q, 5, &bad), -1);
    q[1] = NAN;
    assert_int_equal(safety_check_targets(&c, q, 5, &bad), 1);
}

static void test_segment_limits_never_exceed_config(void **state) {
    (void)state;
    joint_config c;
    joint_config_default(&c);
    brace_segment_t s;
    memset(&s, 0, sizeof(s));
    s.num_joints = 5;
    s.max_velocity[0] = 100.0f; /* above config: clamped */
    s.max_velocity[1] = 1.0f;   /* below: taken */
    traj_limits lim;
    int8_t bad = 0;
    assert_int_equal(safety_segment_limits(&c, &s, &lim, &bad), BRACE_OK);
    assert_true(lim.vmax[0] == c.limits.vmax[0]);
    assert_true(lim.vmax[1] == 1.0f);
    assert_true(lim.vmax[2] == c.limits.vmax[2]); /* 0 = config */
    s.max_jerk[4] = -1.0f;
    assert_int_equal(safety_segment_limits(&c, &s, &lim, &bad), BRACE_ERR_BAD_ARG);
    assert_int_equal(bad, 4);
}

static void test_alarm_bits_map_to_faults(void **state) {
    (void)state;
    assert_int_equal(safety_fault_from_servo_error(AX12_ERR_OVERLOAD), BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_ALARM);
    assert_int_equal(safety_fault_from_servo_error(AX12_ERR_OVERHEATING), BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_ALARM);
    assert_int_equal(safety_fault_from_servo_error(AX12_ERR_INPUT_VOLTAGE),
                     BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_ALARM);
    assert_int_equal(safety_fault_from_servo_error(AX12_ERR_ANGLE_LIMIT), BRACE_CONTROLLER_STATUS_T_FAULT_LIMIT);
    assert_int_equal(safety_fault_from_servo_error(AX12_ERR_CHECKSUM), 0);
    assert_int_equal(safety_fault_from_servo_error(0), 0);
}

static void test_watchdog_expires_only_after_its_time(void **state) {
    (void)state;
    assert_false(safety_watchdog_expired(1200000, 1000000, 200));
    assert_true(safety_watchdog_expired(1200001, 1000000, 200));
    assert_false(safety_watchdog_expired(9000000, 1000000, 0)); /* off */
}

static void test_config_message_validation_names_bad_joint(void **state) {
    (void)state;
    joint_config c;
    joint_config_default(&c);
    brace_joint_config_t m;
    joint_config_to_msg(&c, &m);
    joint_config next = c;
    int8_t bad = 0;
    assert_int_equal(joint_config_from_msg(&next, &m, &bad), BRACE_OK);
    m.max_position[2] = 3.5f; /* beyond the servo's reach */
    assert_int_equal(joint_config_from_msg(&next, &m, &bad), BRACE_ERR_RANGE);
    assert_int_equal(bad, 2);
    m.max_position[2] = 1.0f;
    m.servo_id[4] = m.servo_id[1]; /* two joints on one servo */
    assert_int_equal(joint_config_from_msg(&next, &m, &bad), BRACE_ERR_BAD_ARG);
    assert_int_equal(bad, 4);
    m.servo_id[4] = 5;
    m.telemetry_hz = 500; /* faster than the control tick */
    assert_int_equal(joint_config_from_msg(&next, &m, &bad), BRACE_ERR_RANGE);
    assert_int_equal(bad, -1);
}

static void test_max_control_rate_from_bus_time(void **state) {
    (void)state;
    joint_config c;
    joint_config_default(&c);
    /* 5 servos at 1 Mbps: (8 + 25 + 100) bytes x 10 us + 5 x 20 us turnaround = 1430 us -> 699 Hz */
    uint16_t hz = joint_config_max_control_hz(&c, 1000000u);
    assert_in_range(hz, 690, 705);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_config_is_five_joints_centered_on_512),
        cmocka_unit_test(test_target_outside_limits_names_the_joint),
        cmocka_unit_test(test_segment_limits_never_exceed_config),
        cmocka_unit_test(test_alarm_bits_map_to_faults),
        cmocka_unit_test(test_watchdog_expires_only_after_its_time),
        cmocka_unit_test(test_config_message_validation_names_bad_joint),
        cmocka_unit_test(test_max_control_rate_from_bus_time),
    };
    return cmocka_run_group_tests_name("safety", tests, NULL, NULL);
}
