/* Waypoint motions in the motion state machine: a motion through joint-space waypoints runs as one
 * continuous trajectory (sampled every tick: limits, continuity, waypoint tolerance, speed at each
 * waypoint, rest at the end), runs only once all of it is queued, survives pause and resume, and a
 * bad one is refused with its reason and waypoint index with nothing of it run. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "brace_controller_status_t.h"
#include "brace_link_ack_t.h"
#include "motion.h"

#define N        5u
#define DT       0.005f /* the 200 Hz tick */
#define MAX_WP   12u
#define MAX_TICK 40000u
#define REL      1e-4f /* float rounding on the limits */

static joint_config cfg;
static motion m;
static int32_t next_id;
static uint32_t rng = 12345u;

static float uniform(float lo, float hi) {
    rng = rng * 1664525u + 1013904223u; /* Numerical Recipes' LCG: a fixed, portable sequence */
    return lo + (hi - lo) * (float)(rng >> 8) / 16777216.0f;
}

static int setup(void **state) {
    (void)state;
    joint_config_default(&cfg);
    motion_init(&m);
    float rest[N] = {0};
    motion_hold(&m, rest, N);
    m.state = BRACE_CONTROLLER_STATUS_T_STATE_IDLE;
    next_id = 1;
    return 0;
}

static brace_segment_t waypoint_segment(const float *q, int16_t index, float tolerance, const float *start) {
    brace_segment_t s;
    memset(&s, 0, sizeof s);
    s.segment_id = next_id;
    s.num_joints = (int8_t)N;
    s.waypoint = index;
    s.blend_tolerance = tolerance;
    for (uint8_t i = 0; i < N; i++) {
        s.position[i] = q[i];
        s.start_position[i] = start ? start[i] : 0.0f;
    }
    return s;
}

/* Queue waypoints wp[0..count-1] as one motion from `start`; the last ends at rest. */
static void queue_motion(const float wp[][N], uint8_t count, float tolerance, const float *start) {
    for (uint8_t k = 0; k < count; k++) {
        brace_segment_t s = waypoint_segment(wp[k], (int16_t)k, k + 1u < count ? tolerance : 0.0f, start);
        int8_t joint = -1;
        float value = 0.0f;
        assert_int_equal(motion_accept_segment(&m, &cfg, &s, &joint, &value), BRACE_LINK_ACK_T_OK);
        next_id++;
    }
}

typedef struct {
    float closest[MAX_WP];    /* max-norm distance of the closest sample to each waypoint */
    float pass_speed[MAX_WP]; /* largest joint speed at that sample */
    float duration;           /* s until the motion ended */
} run_report;

static float max_abs_diff(const float *a, const float *b) {
    float d = 0.0f;
    for (uint8_t i = 0; i < N; i++) {
        d = fmaxf(d, fabsf(a[i] - b[i]));
    }
    return d;
}

/* Every joint within its limits, position and velocity continuous from the last tick. */
static void assert_sample_within_limits(const float *q0, const float *v0, const float *a0) {
    const traj_limits *l = &cfg.limits;
    for (uint8_t i = 0; i < N; i++) {
        assert_true(fabsf(m.goal_v[i]) <= l->vmax[i] * (1.0f + REL));
        assert_true(fabsf(m.goal_a[i]) <= l->amax[i] * (1.0f + REL));
        assert_true(fabsf(m.goal_a[i] - a0[i]) <= l->jmax[i] * DT * (1.0f + REL) + 1e-5f);
        assert_true(fabsf(m.goal_v[i] - v0[i]) <= l->amax[i] * DT * (1.0f + REL) + 1e-6f);
        assert_true(fabsf(m.goal[i] - q0[i]) <= l->vmax[i] * DT * (1.0f + REL) + 1e-6f);
    }
}

/* Tick until nothing moves and nothing more will; report the approach to each waypoint. */
static run_report run_to_rest(const float wp[][N], uint8_t count) {
    run_report r;
    for (uint8_t k = 0; k < MAX_WP; k++) {
        r.closest[k] = INFINITY;
        r.pass_speed[k] = 0.0f;
    }
    uint32_t tick = 0;
    for (; tick < MAX_TICK; tick++) {
        float q0[N], v0[N], a0[N];
        memcpy(q0, m.goal, sizeof q0);
        memcpy(v0, m.goal_v, sizeof v0);
        memcpy(a0, m.goal_a, sizeof a0);
        int8_t bad = -1;
        assert_int_equal(motion_advance(&m, &cfg, DT, &bad), BRACE_OK);
        assert_sample_within_limits(q0, v0, a0);
        for (uint8_t k = 0; k < count; k++) {
            const float d = max_abs_diff(m.goal, wp[k]);
            if (d < r.closest[k]) {
                r.closest[k] = d;
                r.pass_speed[k] = 0.0f;
                for (uint8_t i = 0; i < N; i++) {
                    r.pass_speed[k] = fmaxf(r.pass_speed[k], fabsf(m.goal_v[i]));
                }
            }
        }
        const bool runnable = seg_queue_count(&m.queue) > m.open_count;
        if (!motion_moving(&m) && (m.state != BRACE_CONTROLLER_STATUS_T_STATE_RUNNING || !runnable)) {
            break;
        }
    }
    assert_true(tick < MAX_TICK);
    r.duration = (float)tick * DT;
    return r;
}

/* A slide of 10 waypoints 0.05 rad apart on joint 0 while joint 1 turns the other way. */
static uint8_t slide(float wp[][N]) {
    for (uint8_t k = 0; k < 10u; k++) {
        memset(wp[k], 0, sizeof(float) * N);
        wp[k][0] = 0.05f * (float)(k + 1u);
        wp[k][1] = -0.03f * (float)(k + 1u);
        wp[k][2] = 0.2f;
    }
    return 10u;
}

static void assert_ends_at_rest_on(const float *q) {
    for (uint8_t i = 0; i < N; i++) {
        assert_true(fabsf(m.goal[i] - q[i]) <= 1e-5f);
        assert_true(m.goal_v[i] == 0.0f && m.goal_a[i] == 0.0f);
    }
}

static void test_waypoint_motion_flows_through_every_waypoint_within_limits_and_ends_at_rest(void **state) {
    (void)state;
    float wp[MAX_WP][N];
    const uint8_t count = slide(wp);
    const float tol = 0.01f;
    queue_motion((const float(*)[N])wp, count, tol, m.goal);
    assert_int_equal(motion_start(&m, true), BRACE_LINK_ACK_T_OK);
    run_report r = run_to_rest((const float(*)[N])wp, count);
    for (uint8_t k = 0; k + 1u < count; k++) {
        assert_true(r.closest[k] <= tol);
        assert_true(r.pass_speed[k] > 0.05f); /* it does not stop there */
    }
    assert_ends_at_rest_on(wp[count - 1u]);
    assert_int_equal(m.segments_done, count);
    assert_int_equal(m.last_done_segment, next_id - 1);
}

/* The same waypoints each reached at rest take longer than the motion that flows through them. */
static void test_flowing_motion_is_faster_than_stop_and_go(void **state) {
    (void)state;
    float wp[MAX_WP][N];
    const uint8_t count = slide(wp);
    queue_motion((const float(*)[N])wp, count, 0.02f, m.goal);
    assert_int_equal(motion_start(&m, true), BRACE_LINK_ACK_T_OK);
    const float flowing = run_to_rest((const float(*)[N])wp, count).duration;
    float stop_and_go = 0.0f, from[N] = {0};
    for (uint8_t k = 0; k < count; k++) {
        stop_and_go += traj_sync_duration(&cfg.limits, from, wp[k], 0.0f);
        memcpy(from, wp[k], sizeof from);
    }
    print_message("flowing %.3f s, stop and go %.3f s\n", (double)flowing, (double)stop_and_go);
    assert_true(flowing < 0.85f * stop_and_go); /* 0.79 with this design: docs/trajectories.md */
}

static void test_motion_waits_until_its_last_waypoint_is_queued(void **state) {
    (void)state;
    float wp[MAX_WP][N];
    const uint8_t count = slide(wp);
    for (uint8_t k = 0; k + 1u < count; k++) {
        brace_segment_t s = waypoint_segment(wp[k], (int16_t)k, 0.01f, m.goal);
        int8_t joint = -1;
        float value = 0.0f;
        assert_int_equal(motion_accept_segment(&m, &cfg, &s, &joint, &value), BRACE_LINK_ACK_T_OK);
        next_id++;
    }
    assert_int_equal(motion_start(&m, true), BRACE_LINK_ACK_T_OK);
    int8_t bad = -1;
    for (int i = 0; i < 20; i++) {
        assert_int_equal(motion_advance(&m, &cfg, DT, &bad), BRACE_OK);
    }
    assert_false(motion_moving(&m));
    brace_segment_t last = waypoint_segment(wp[count - 1u], (int16_t)(count - 1u), 0.0f, NULL);
    int8_t joint = -1;
    float value = 0.0f;
    assert_int_equal(motion_accept_segment(&m, &cfg, &last, &joint, &value), BRACE_LINK_ACK_T_OK);
    run_to_rest((const float(*)[N])wp, count);
    assert_ends_at_rest_on(wp[count - 1u]);
}

static void test_pause_in_a_blend_stops_within_limits_and_resume_reaches_the_end(void **state) {
    (void)state;
    float wp[MAX_WP][N];
    const uint8_t count = slide(wp);
    queue_motion((const float(*)[N])wp, count, 0.01f, m.goal);
    assert_int_equal(motion_start(&m, true), BRACE_LINK_ACK_T_OK);
    int8_t bad = -1;
    while (!m.tail_active) {
        assert_int_equal(motion_advance(&m, &cfg, DT, &bad), BRACE_OK);
    }
    const float here[N] = {0};
    assert_int_equal(motion_pause(&m, &cfg, here), BRACE_LINK_ACK_T_OK);
    assert_false(m.tail_active); /* the stop starts from the summed goals */
    run_to_rest((const float(*)[N])wp, count);
    assert_int_equal(m.state, BRACE_CONTROLLER_STATUS_T_STATE_PAUSED);
    assert_int_equal(motion_resume(&m), BRACE_LINK_ACK_T_OK);
    run_to_rest((const float(*)[N])wp, count);
    assert_ends_at_rest_on(wp[count - 1u]);
    assert_int_equal(m.segments_done, count);
}

/* Sends waypoints 0..bad_at of a motion, the one at bad_at changed by `spoil`; expects code there. */
static void assert_refused(uint8_t bad_at, void (*spoil)(brace_segment_t *), int8_t code) {
    float wp[MAX_WP][N];
    const uint8_t count = slide(wp);
    const int32_t first = next_id;
    for (uint8_t k = 0; k <= bad_at && k < count; k++) {
        brace_segment_t s = waypoint_segment(wp[k], (int16_t)k, k + 1u < count ? 0.01f : 0.0f, m.goal);
        if (k == bad_at) {
            spoil(&s);
        }
        int8_t joint = -1;
        float value = 0.0f;
        const int8_t got = motion_accept_segment(&m, &cfg, &s, &joint, &value);
        assert_int_equal(got, k == bad_at ? code : BRACE_LINK_ACK_T_OK);
        next_id++;
    }
    assert_int_equal(seg_queue_count(&m.queue), 0u); /* nothing of the motion stays queued */
    brace_segment_t again = waypoint_segment(wp[0], 0, 0.0f, NULL);
    again.segment_id = first; /* the motion may be sent again with the same ids */
    int8_t joint = -1;
    float value = 0.0f;
    assert_int_equal(motion_accept_segment(&m, &cfg, &again, &joint, &value), BRACE_LINK_ACK_T_OK);
    motion_flush_queue(&m);
}

static void beyond_limit(brace_segment_t *s) {
    s->position[3] = 4.0f;
}
static void not_a_number(brace_segment_t *s) {
    s->position[1] = NAN;
}
static void infinite_tolerance(brace_segment_t *s) {
    s->blend_tolerance = INFINITY;
}
static void tolerance_beyond_half_the_move(brace_segment_t *s) {
    s->blend_tolerance = 0.04f; /* the moves are 0.05 rad */
}
static void tolerance_too_small_to_flow(brace_segment_t *s) {
    s->blend_tolerance = 1e-6f;
}
static void skipped_waypoint(brace_segment_t *s) {
    s->waypoint++;
}
static void starts_elsewhere(brace_segment_t *s) {
    s->start_position[2] = 0.5f;
}

static void test_bad_waypoint_motions_are_refused_and_nothing_of_them_runs(void **state) {
    (void)state;
    assert_refused(4, beyond_limit, BRACE_LINK_ACK_T_JOINT_LIMIT);
    assert_refused(3, not_a_number, BRACE_LINK_ACK_T_JOINT_LIMIT);
    assert_refused(2, infinite_tolerance, BRACE_LINK_ACK_T_BAD_TOLERANCE);
    assert_refused(5, tolerance_beyond_half_the_move, BRACE_LINK_ACK_T_BAD_TOLERANCE);
    assert_refused(1, tolerance_too_small_to_flow, BRACE_LINK_ACK_T_BAD_TOLERANCE);
    assert_refused(6, skipped_waypoint, BRACE_LINK_ACK_T_BAD_WAYPOINT);
    assert_refused(0, starts_elsewhere, BRACE_LINK_ACK_T_BAD_START);
}

static void test_a_motion_longer_than_the_queue_is_refused(void **state) {
    (void)state;
    float q[N] = {0};
    for (uint8_t k = 0; k < SEG_QUEUE_CAPACITY; k++) {
        q[0] = 0.05f * (float)(k + 1u);
        brace_segment_t s = waypoint_segment(q, (int16_t)k, 0.01f, m.goal);
        int8_t joint = -1;
        float value = 0.0f;
        assert_int_equal(motion_accept_segment(&m, &cfg, &s, &joint, &value), BRACE_LINK_ACK_T_OK);
        next_id++;
    }
    q[0] = 1.0f;
    brace_segment_t s = waypoint_segment(q, (int16_t)SEG_QUEUE_CAPACITY, 0.0f, NULL);
    int8_t joint = -1;
    float value = 0.0f;
    assert_int_equal(motion_accept_segment(&m, &cfg, &s, &joint, &value), BRACE_LINK_ACK_T_TOO_MANY_WAYPOINTS);
    assert_true(value == (float)SEG_QUEUE_CAPACITY);
    assert_int_equal(seg_queue_count(&m.queue), 0u);
}

/* Random sharp turns (every joint may reverse at every waypoint), steps of 0.05-0.3 rad, random
 * tolerances up to what the checks allow, limits per joint over a decade: every limit holds at
 * every tick, every waypoint is passed within its tolerance, the motion ends at rest on the last. */
static void test_random_waypoint_motions_hold_every_limit_and_tolerance(void **state) {
    (void)state;
    unsigned flowed = 0;
    for (int run = 0; run < 60; run++) {
        setup(NULL);
        for (uint8_t i = 0; i < N; i++) {
            cfg.limits.vmax[i] = uniform(0.5f, 5.0f);
            cfg.limits.amax[i] = uniform(2.0f, 30.0f);
            cfg.limits.jmax[i] = uniform(20.0f, 400.0f);
        }
        float wp[MAX_WP][N], prev[N] = {0}, shortest = INFINITY;
        const uint8_t count = 6;
        for (uint8_t k = 0; k < count; k++) {
            float d[N], big = 0.0f;
            for (uint8_t i = 0; i < N; i++) {
                d[i] = uniform(-1.0f, 1.0f);
                big = fmaxf(big, fabsf(d[i]));
            }
            const float step = uniform(0.05f, 0.3f) / big;
            for (uint8_t i = 0; i < N; i++) {
                wp[k][i] = fmaxf(-2.0f, fminf(2.0f, prev[i] + step * d[i]));
            }
            shortest = fminf(shortest, max_abs_diff(wp[k], prev));
            memcpy(prev, wp[k], sizeof prev);
        }
        const float tol = uniform(0.002f, 0.45f * shortest);
        queue_motion((const float(*)[N])wp, count, tol, m.goal);
        assert_int_equal(motion_start(&m, true), BRACE_LINK_ACK_T_OK);
        run_report r = run_to_rest((const float(*)[N])wp, count);
        for (uint8_t k = 0; k + 1u < count; k++) {
            assert_true(r.closest[k] <= tol);
            flowed += r.pass_speed[k] > 0.01f;
        }
        assert_ends_at_rest_on(wp[count - 1u]);
        assert_int_equal(m.segments_done, count);
    }
    print_message("%u of 300 waypoints passed at over 0.01 rad/s\n", flowed);
    assert_true(flowed > 150u);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_waypoint_motion_flows_through_every_waypoint_within_limits_and_ends_at_rest, setup),
        cmocka_unit_test_setup(test_flowing_motion_is_faster_than_stop_and_go, setup),
        cmocka_unit_test_setup(test_motion_waits_until_its_last_waypoint_is_queued, setup),
        cmocka_unit_test_setup(test_pause_in_a_blend_stops_within_limits_and_resume_reaches_the_end, setup),
        cmocka_unit_test_setup(test_bad_waypoint_motions_are_refused_and_nothing_of_them_runs, setup),
        cmocka_unit_test_setup(test_a_motion_longer_than_the_queue_is_refused, setup),
        cmocka_unit_test_setup(test_random_waypoint_motions_hold_every_limit_and_tolerance, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
