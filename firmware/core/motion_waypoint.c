/* Waypoint motions (segment_t.lcm): what a motion's segments must satisfy to be queued, in the order
 * the host learns about them, and how a refused one takes the rest of its motion with it, so that
 * nothing of a bad motion runs (a motion runs only once all of it is queued). */
#include <math.h>

#include "brace_link_ack_t.h"
#include "motion.h"

/* Below this a blend would begin with the joints all but at rest: no flow to speak of. */
#define WAYPOINT_TOLERANCE_MIN_RAD 1e-4f

/* Where the next segment starts: the last queued target, else the running segment's, else the goals. */
static const float *expected_start(const motion *m) {
    const uint8_t n = seg_queue_count(&m->queue);
    if (n > 0u) {
        return seg_queue_peek(&m->queue, (uint8_t)(n - 1u))->position;
    }
    return m->have_current ? m->current.position : m->goal;
}

/* The largest joint displacement of a move from `from` to s's target, rad. */
static float move_length(const brace_segment_t *s, const float *from, uint8_t n) {
    float d = 0.0f;
    for (uint8_t i = 0; i < n; i++) {
        const float e = fabsf(s->position[i] - from[i]);
        d = e > d ? e : d;
    }
    return d;
}

/* Waypoint 0 of a motion that flows states where it starts: it must be where the last one ends. */
static int8_t check_start(const motion *m, const brace_segment_t *s, int8_t *joint, float *value) {
    const float *from = expected_start(m);
    for (uint8_t i = 0; i < (uint8_t)s->num_joints; i++) {
        if (!isfinite(s->start_position[i]) || fabsf(s->start_position[i] - from[i]) > s->blend_tolerance) {
            *joint = (int8_t)i;
            *value = from[i];
            return BRACE_LINK_ACK_T_BAD_START;
        }
    }
    return BRACE_LINK_ACK_T_OK;
}

/* A tolerance of at most half of each move it joins: more would cut a waypoint by most of a move. */
static int8_t check_tolerance(const motion *m, const brace_segment_t *s, float *value) {
    const float tol = s->blend_tolerance;
    if (!isfinite(tol) || tol < 0.0f) {
        *value = tol;
        return BRACE_LINK_ACK_T_BAD_TOLERANCE;
    }
    const float half = 0.5f * move_length(s, expected_start(m), (uint8_t)s->num_joints);
    if (tol > 0.0f && tol < WAYPOINT_TOLERANCE_MIN_RAD) {
        *value = WAYPOINT_TOLERANCE_MIN_RAD;
        return BRACE_LINK_ACK_T_BAD_TOLERANCE;
    }
    if (tol > half || (m->open_count > 0u && m->open_tolerance > half)) {
        *value = half;
        return BRACE_LINK_ACK_T_BAD_TOLERANCE;
    }
    return BRACE_LINK_ACK_T_OK;
}

int8_t motion_check_waypoint(const motion *m, const brace_segment_t *s, int8_t *joint, float *value) {
    const int16_t expected = (int16_t)m->open_count;
    if (s->waypoint != expected) {
        *value = (float)expected;
        return BRACE_LINK_ACK_T_BAD_WAYPOINT;
    }
    if (s->waypoint >= (int16_t)SEG_QUEUE_CAPACITY) {
        *value = (float)SEG_QUEUE_CAPACITY;
        return BRACE_LINK_ACK_T_TOO_MANY_WAYPOINTS;
    }
    const int8_t code = check_tolerance(m, s, value);
    if (code != BRACE_LINK_ACK_T_OK || s->waypoint != 0 || !(s->blend_tolerance > 0.0f)) {
        return code;
    }
    return check_start(m, s, joint, value);
}

void motion_note_waypoint(motion *m, const brace_segment_t *s) {
    if (!(s->blend_tolerance > 0.0f)) {
        m->open_count = 0; /* a lone segment, or the last of a motion: it may run */
        return;
    }
    if (s->waypoint == 0) {
        m->open_first_id = s->segment_id;
    }
    m->open_count++;
    m->open_tolerance = s->blend_tolerance;
}

void motion_drop_open(motion *m) {
    if (m->open_count == 0u) {
        return;
    }
    seg_queue_drop_newest(&m->queue, m->open_count);
    m->open_count = 0;
    m->last_accepted_segment = (int32_t)((uint32_t)m->open_first_id - 1u);
    m->any_accepted = true;
}
