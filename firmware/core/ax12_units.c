/* SI <-> AX-12 raw units. Position: 1024 units over 300 degrees, increasing counter-clockwise
 * (CW Angle Limit is the minimum Goal Position). Speed: 0.111 rpm per unit. Present Speed and
 * Present Load: bits 0..9 magnitude, bit 10 set = clockwise. */
#include "ax12_units.h"

#include <math.h>

#include "ax12_table.h"

#define UNITS_PI              3.14159265358979323846
#define RAD_PER_POSITION_UNIT ((float)(AX12_DEGREES_PER_UNIT * UNITS_PI / 180.0))
#define RAD_S_PER_SPEED_UNIT  ((float)(AX12_RPM_PER_SPEED_UNIT * 2.0 * UNITS_PI / 60.0))
#define MAGNITUDE_MASK        0x3FFu
#define SPEED_ROUND_SLACK     1e-3f /* absorbs float error so an exact unit does not round up */

static float sign_of(int8_t direction) {
    return direction < 0 ? -1.0f : 1.0f;
}

uint16_t ax12_position_from_rad(float rad, int16_t center, int8_t direction) {
    float raw = (float)center;
    if (!isnan(rad)) {
        raw += sign_of(direction) * rad / RAD_PER_POSITION_UNIT;
    }
    if (!(raw > 0.0f)) {
        return 0; /* also -inf */
    }
    if (raw >= (float)AX12_POSITION_MAX) {
        return AX12_POSITION_MAX;
    }
    return (uint16_t)lroundf(raw);
}

float ax12_position_to_rad(uint16_t raw, int16_t center, int8_t direction) {
    return sign_of(direction) * (float)((int32_t)raw - (int32_t)center) * RAD_PER_POSITION_UNIT;
}

uint16_t ax12_speed_from_rad_s(float rad_s) {
    if (isnan(rad_s)) {
        return 1; /* unknown: the slowest controlled speed, never 0 (= uncontrolled maximum) */
    }
    float units = fabsf(rad_s) / RAD_S_PER_SPEED_UNIT;
    /* Round up: the servo's own speed limit must not be slower than the plan. */
    float up = ceilf(units - SPEED_ROUND_SLACK);
    if (up >= (float)AX12_SPEED_MAX) {
        return AX12_SPEED_MAX;
    }
    if (up < 1.0f) {
        return 1;
    }
    return (uint16_t)up;
}

/* bit 10 set = clockwise = decreasing position. */
static float signed_magnitude(uint16_t raw) {
    float magnitude = (float)(raw & MAGNITUDE_MASK);
    return (raw & AX12_LOAD_DIRECTION_BIT) != 0u ? -magnitude : magnitude;
}

float ax12_speed_to_rad_s(uint16_t raw, int8_t direction) {
    return sign_of(direction) * signed_magnitude(raw) * RAD_S_PER_SPEED_UNIT;
}

float ax12_load_to_fraction(uint16_t raw, int8_t direction) {
    float fraction = signed_magnitude(raw) / (float)MAGNITUDE_MASK;
    return sign_of(direction) * fraction;
}
