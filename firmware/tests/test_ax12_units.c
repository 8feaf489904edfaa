/* SI <-> AX-12 raw units: position (1024 units over 300 degrees, 0 rad at the center, direction),
 * Moving Speed (0.111 rpm per unit, never 0), Present Speed / Present Load with the bit-10 direction.
 * Reference values from the e-Manual's AX-12A page. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <math.h>

#include "ax12_units.h"

#define PI_F            3.14159265358979f
#define DEG(d)          ((float)(d)*PI_F / 180.0f)
#define RPM_TO_RAD_S(r) ((float)(r)*2.0f * PI_F / 60.0f)

static void assert_near(float got, float want, float tol) {
    if (!(fabsf(got - want) <= tol)) {
        fail_msg("got %.6f, want %.6f (tol %.6f)", (double)got, (double)want, (double)tol);
    }
}

static void test_zero_rad_is_the_center(void **state) {
    (void)state;
    assert_int_equal(ax12_position_from_rad(0.0f, 512, 1), 512);
    assert_int_equal(ax12_position_from_rad(0.0f, 500, -1), 500);
    assert_near(ax12_position_to_rad(512, 512, 1), 0.0f, 1e-7f);
}

static void test_90_degrees_is_307_units_from_center_in_the_given_direction(void **state) {
    (void)state;
    /* 90 deg / (300/1024 deg) = 307.2 units */
    assert_int_equal(ax12_position_from_rad(DEG(90), 512, 1), 819);
    assert_int_equal(ax12_position_from_rad(DEG(90), 512, -1), 205);
    assert_int_equal(ax12_position_from_rad(DEG(-90), 512, 1), 205);
    /* one unit = 0.29296875 deg */
    assert_near(ax12_position_to_rad(513, 512, 1), DEG(0.29296875), 1e-6f);
    assert_near(ax12_position_to_rad(513, 512, -1), -DEG(0.29296875), 1e-6f);
    /* the ends of the range: 0 and 1023 are -150 and +149.7 degrees from 512 */
    assert_near(ax12_position_to_rad(0, 512, 1), DEG(-150), 1e-5f);
    assert_near(ax12_position_to_rad(1023, 512, 1), DEG(149.70703125), 1e-5f);
}

static void test_positions_outside_the_range_clamp(void **state) {
    (void)state;
    assert_int_equal(ax12_position_from_rad(DEG(150), 512, 1), 1023);
    assert_int_equal(ax12_position_from_rad(DEG(200), 512, 1), 1023);
    assert_int_equal(ax12_position_from_rad(DEG(-151), 512, 1), 0);
    assert_int_equal(ax12_position_from_rad(DEG(-151), 512, -1), 1023);
    assert_int_equal(ax12_position_from_rad(INFINITY, 512, 1), 1023);
    assert_int_equal(ax12_position_from_rad(-INFINITY, 512, 1), 0);
    assert_int_equal(ax12_position_from_rad(NAN, 512, 1), 512);
}

static void test_every_raw_position_round_trips(void **state) {
    (void)state;
    const int16_t centers[] = {512, 480};
    const int8_t dirs[] = {1, -1};
    for (size_t c = 0; c < 2; c++) {
        for (size_t d = 0; d < 2; d++) {
            for (uint16_t raw = 0; raw <= 1023; raw++) {
                float rad = ax12_position_to_rad(raw, centers[c], dirs[d]);
                assert_int_equal(ax12_position_from_rad(rad, centers[c], dirs[d]), raw);
            }
        }
    }
}

static void test_moving_speed_300_units_is_33_3_rpm(void **state) {
    (void)state;
    /* e-Manual: Moving Speed 300 is about 33.3 rpm (0.111 rpm per unit). */
    assert_int_equal(ax12_speed_from_rad_s(RPM_TO_RAD_S(33.3)), 300);
    assert_int_equal(ax12_speed_from_rad_s(-RPM_TO_RAD_S(33.3)), 300); /* a magnitude */
    /* a little more than one unit needs two: the servo must not be slower than the plan */
    assert_int_equal(ax12_speed_from_rad_s(RPM_TO_RAD_S(0.111 * 1.5)), 2);
}

static void test_moving_speed_is_never_zero(void **state) {
    (void)state;
    /* 0 means "maximum, no speed control": a stop must be the slowest controlled speed. */
    assert_int_equal(ax12_speed_from_rad_s(0.0f), 1);
    assert_int_equal(ax12_speed_from_rad_s(1e-9f), 1);
    assert_int_equal(ax12_speed_from_rad_s(NAN), 1);
}

static void test_moving_speed_clamps_at_1023(void **state) {
    (void)state;
    /* 1023 is about 114 rpm */
    assert_int_equal(ax12_speed_from_rad_s(RPM_TO_RAD_S(114)), 1023);
    assert_int_equal(ax12_speed_from_rad_s(RPM_TO_RAD_S(500)), 1023);
    assert_int_equal(ax12_speed_from_rad_s(INFINITY), 1023);
}

static void test_present_speed_bit_10_is_clockwise(void **state) {
    (void)state;
    /* e-Manual: Present Speed 300 = CCW at about 33.3 rpm; 1024..2047 = CW; 0 and 1024 are equal. */
    float ccw = RPM_TO_RAD_S(300 * 0.111);
    assert_near(ax12_speed_to_rad_s(300, 1), ccw, 1e-4f);
    assert_near(ax12_speed_to_rad_s(1024 + 300, 1), -ccw, 1e-4f);
    assert_near(ax12_speed_to_rad_s(300, -1), -ccw, 1e-4f);
    assert_near(ax12_speed_to_rad_s(0, 1), 0.0f, 1e-9f);
    assert_near(ax12_speed_to_rad_s(1024, 1), 0.0f, 1e-9f);
}

static void test_present_load_512_is_half_torque_ccw(void **state) {
    (void)state;
    /* e-Manual: Present Load 512 = about 50 % of max torque, CCW; bit 10 = CW; 1024 equals 0. */
    assert_near(ax12_load_to_fraction(512, 1), 0.5f, 1e-3f);
    assert_near(ax12_load_to_fraction(1024 + 512, 1), -0.5f, 1e-3f);
    assert_near(ax12_load_to_fraction(512, -1), -0.5f, 1e-3f);
    assert_near(ax12_load_to_fraction(1023, 1), 1.0f, 1e-6f);
    assert_near(ax12_load_to_fraction(2047, 1), -1.0f, 1e-6f);
    assert_near(ax12_load_to_fraction(1024, 1), 0.0f, 1e-9f);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_zero_rad_is_the_center),
        cmocka_unit_test(test_90_degrees_is_307_units_from_center_in_the_given_direction),
        cmocka_unit_test(test_positions_outside_the_range_clamp),
        cmocka_unit_test(test_every_raw_position_round_trips),
        cmocka_unit_test(test_moving_speed_300_units_is_33_3_rpm),
        cmocka_unit_test(test_moving_speed_is_never_zero),
        cmocka_unit_test(test_moving_speed_clamps_at_1023),
        cmocka_unit_test(test_present_speed_bit_10_is_clockwise),
        cmocka_unit_test(test_present_load_512_is_half_torque_ccw),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
