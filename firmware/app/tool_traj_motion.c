/* brace-traj's waypoint form (see tool_traj_motion.h): the motion is queued as the host would send
 * it and run by motion_advance at the given tick; what the tool prints is what the goals were. */
#include "tool_traj_motion.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "brace_controller_status_t.h"
#include "brace_link_ack_t.h"
#include "brace_names.h"
#include "motion.h"

typedef struct {
    float mv[TRAJ_MAX_JOINTS], ma[TRAJ_MAX_JOINTS], mj[TRAJ_MAX_JOINTS];
    float closest[TOOL_MAX_WAYPOINTS], pass_speed[TOOL_MAX_WAYPOINTS];
    double duration;
} tool_run;

/* A configuration with the move's limits whose joint range just holds the motion. */
static void tool_config(const tool_motion *mo, joint_config *cfg) {
    memset(cfg, 0, sizeof *cfg);
    cfg->n = (uint8_t)mo->n;
    cfg->limits = mo->lim;
    for (uint32_t i = 0; i < mo->n; i++) {
        float lo = mo->q0[i], hi = mo->q0[i];
        for (uint32_t k = 0; k < mo->count; k++) {
            lo = fminf(lo, mo->waypoint[k][i]);
            hi = fmaxf(hi, mo->waypoint[k][i]);
        }
        cfg->min_position[i] = lo - 0.1f;
        cfg->max_position[i] = hi + 0.1f;
    }
}

/* Queue every waypoint; 0 with the refusal in what. */
static int tool_queue(const tool_motion *mo, const joint_config *cfg, motion *m, char *what, size_t size) {
    for (uint32_t k = 0; k < mo->count; k++) {
        brace_segment_t s;
        memset(&s, 0, sizeof s);
        s.segment_id = (int32_t)k + 1;
        s.num_joints = (int8_t)mo->n;
        s.waypoint = (int16_t)k;
        s.blend_tolerance = k + 1u < mo->count ? (float)mo->tolerance : 0.0f;
        memcpy(s.position, mo->waypoint[k], sizeof(float) * mo->n);
        float *limits[3] = {s.max_velocity, s.max_acceleration, s.max_jerk};
        for (uint32_t e = 0; e < 3u; e++) {
            if (mo->each_given & (1u << e))
                memcpy(limits[e], mo->each[e][k], sizeof(float) * mo->n);
        }
        memcpy(s.start_position, mo->q0, sizeof(float) * mo->n);
        int8_t joint = -1;
        float value = 0.0f;
        const int8_t code = motion_accept_segment(m, cfg, &s, &joint, &value);
        if (code != BRACE_LINK_ACK_T_OK) {
            const char *name = brace_link_ack_t_name(code);
            snprintf(what, size, "waypoint %u refused: %s (joint %d, value %.6g)", (unsigned)k, name ? name : "?",
                     (int)joint, (double)value);
            return 0;
        }
    }
    return 1;
}

static void tool_track(const tool_motion *mo, const motion *m, const float *a_before, tool_run *r) {
    float speed = 0.0f;
    for (uint32_t i = 0; i < mo->n; i++) {
        r->mv[i] = fmaxf(r->mv[i], fabsf(m->goal_v[i]));
        r->ma[i] = fmaxf(r->ma[i], fabsf(m->goal_a[i]));
        r->mj[i] = fmaxf(r->mj[i], fabsf(m->goal_a[i] - a_before[i]) / (float)mo->dt);
        speed = fmaxf(speed, fabsf(m->goal_v[i]));
    }
    for (uint32_t k = 0; k < mo->count; k++) {
        float d = 0.0f;
        for (uint32_t i = 0; i < mo->n; i++) {
            d = fmaxf(d, fabsf(m->goal[i] - mo->waypoint[k][i]));
        }
        if (d < r->closest[k]) {
            r->closest[k] = d;
            r->pass_speed[k] = speed;
        }
    }
}

static void tool_print_sample(const motion *m, uint32_t n, double t, int first) {
    printf(first ? "[%.9g" : ",[%.9g", t);
    for (uint32_t i = 0; i < n; i++)
        printf(",%.9g", (double)m->goal[i]);
    putchar(']');
}

/* Run the motion from q0 at rest; print the samples when asked. 0 when it did not end in time. */
static int tool_execute(const tool_motion *mo, double max_samples, int print, tool_run *r, char *what, size_t size) {
    joint_config cfg;
    static motion m; /* ~6 KB: off the stack */
    tool_config(mo, &cfg);
    motion_init(&m);
    motion_hold(&m, mo->q0, (uint8_t)mo->n);
    m.state = BRACE_CONTROLLER_STATUS_T_STATE_IDLE;
    memset(r, 0, sizeof *r);
    for (uint32_t k = 0; k < TOOL_MAX_WAYPOINTS; k++)
        r->closest[k] = INFINITY;
    if (!tool_queue(mo, &cfg, &m, what, size) || motion_start(&m, true) != BRACE_LINK_ACK_T_OK)
        return 0;
    if (print)
        tool_print_sample(&m, mo->n, 0.0, 1);
    for (double k = 1.0; k <= max_samples; k += 1.0) {
        float a_before[TRAJ_MAX_JOINTS];
        memcpy(a_before, m.goal_a, sizeof a_before);
        int8_t bad = -1;
        if (motion_advance(&m, &cfg, (float)mo->dt, &bad) != BRACE_OK) {
            snprintf(what, size, "a segment cannot be planned (joint %d)", (int)bad);
            return 0;
        }
        tool_track(mo, &m, a_before, r);
        if (print)
            tool_print_sample(&m, mo->n, k * mo->dt, 0);
        if (!motion_moving(&m) && seg_queue_count(&m.queue) == 0u) {
            r->duration = k * mo->dt;
            return 1;
        }
    }
    snprintf(what, size, "dt too small: more than %.0f samples", max_samples);
    return 0;
}

static void tool_print_floats(const char *name, const float *x, uint32_t n) {
    printf(",\"%s\":[", name);
    for (uint32_t i = 0; i < n; i++)
        printf(i ? ",%.9g" : "%.9g", (double)x[i]);
    putchar(']');
}

static double tool_clock_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

int tool_run_motion(const tool_motion *mo, double max_samples, char *what, size_t what_size) {
    tool_run r;
    const double t0 = tool_clock_us();
    if (!tool_execute(mo, max_samples, 0, &r, what, what_size))
        return 0;
    const double run_us = tool_clock_us() - t0;
    printf("{\"duration\":%.9g,\"samples\":[", r.duration);
    (void)tool_execute(mo, max_samples, 1, &r, what, what_size);
    putchar(']');
    tool_print_floats("max_abs_v", r.mv, mo->n);
    tool_print_floats("max_abs_a", r.ma, mo->n);
    tool_print_floats("max_abs_j", r.mj, mo->n);
    tool_print_floats("waypoint_error", r.closest, mo->count - 1u);
    tool_print_floats("pass_speed", r.pass_speed, mo->count - 1u);
    printf(",\"run_time_us\":%.4g}\n", run_us);
    return 1;
}
