/* Time-synchronised, jerk-limited joint trajectories (what the control tick evaluates).
 * Rest-to-rest moves between waypoints: every joint starts and arrives together, |v| <= vmax,
 * |a| <= amax, |j| <= jmax, position/velocity/acceleration continuous, duration as close to the time
 * optimum as the limits allow. Also a stop from any moving state within the limits.
 * Single precision (the Cortex-M4F FPU); planning runs in the main loop, never in an ISR. */
#ifndef TRAJ_H
#define TRAJ_H
#include <stdint.h>
#include "brace_err.h"

#define TRAJ_MAX_JOINTS 8u
#define TRAJ_PHASES     7u

typedef struct {
    uint8_t n;
    float vmax[TRAJ_MAX_JOINTS]; /* rad/s, > 0 */
    float amax[TRAJ_MAX_JOINTS]; /* rad/s^2, > 0 */
    float jmax[TRAJ_MAX_JOINTS]; /* rad/s^3, > 0 */
} traj_limits;

/* One joint: piecewise-constant jerk over up to 7 phases from a start state. */
typedef struct {
    float p0, v0, a0;     /* state at t = 0 */
    float t[TRAJ_PHASES]; /* phase durations, s (>= 0) */
    float j[TRAJ_PHASES]; /* jerk in each phase */
    /* state at the start of each phase, precomputed so evaluation is O(1) per phase */
    float ps[TRAJ_PHASES], vs[TRAJ_PHASES], as[TRAJ_PHASES], ts[TRAJ_PHASES];
    float p1; /* final position (held after the last phase) */
} traj_profile;

typedef struct {
    uint8_t n;
    float duration; /* s, the same for every joint */
    traj_profile joint[TRAJ_MAX_JOINTS];
} traj_plan;

/* Plan a rest-to-rest move from q0 to q1 (rad) with the given limits, taking at least min_duration.
 * duration = max(min_duration, slowest joint's traj_min_time_1d); every other joint is re-planned
 * with a lower peak velocity (same a/j limits) to arrive exactly then; zero-distance joints hold.
 * Limits hold to float rounding (relative 1e-5). Arrays hold lim->n values; *out is written only on
 * BRACE_OK. BRACE_ERR_BAD_ARG for NULL pointers, n == 0 or n > TRAJ_MAX_JOINTS, non-positive or
 * non-finite limits, non-finite targets, negative or non-finite min_duration; BRACE_ERR_RANGE when the
 * duration would not be a finite float. */
brace_err traj_plan_rest_to_rest(const traj_limits *lim, const float *q0, const float *q1, float min_duration,
                                 traj_plan *out);

/* The duration traj_plan_rest_to_rest gives the move (s): min_duration or the slowest joint's optimum.
 * Not finite when some joint's optimum is not. Arguments are not validated. */
float traj_sync_duration(const traj_limits *lim, const float *q0, const float *q1, float min_duration);

/* Plan the fastest stop (v = a = 0) from each joint's state q, v, a within the limits; joints stop
 * independently and the plan lasts until the slowest has stopped. |a| above amax is first ramped back
 * to amax; |a| and |j| never exceed amax/jmax afterwards (|v| may grow past v while a decays: that
 * is physics, not a choice). BRACE_ERR_BAD_ARG for NULL pointers, bad n/limits, non-finite states. */
brace_err traj_plan_stop(const traj_limits *lim, const float *q, const float *v, const float *a, traj_plan *out);

/* State of every joint at time t (clamped to [0, duration]). Any pointer may be NULL. Output arrays
 * hold plan->n values (rad, rad/s, rad/s^2). O(TRAJ_PHASES) per joint, no sqrt, no double. */
void traj_eval(const traj_plan *plan, float t, float *q, float *v, float *a);

/* Jerk (rad/s^3) of every joint at time t: the constant jerk of the phase holding t, 0 when holding.
 * At a phase boundary the later phase wins. For tests and tools (limit checks). */
void traj_eval_jerk(const traj_plan *plan, float t, float *j);

/* Minimum rest-to-rest time of one joint moving distance d (>= 0) with limits v, a, j. */
float traj_min_time_1d(float d, float vmax, float amax, float jmax);

/* ---- 1-D building blocks (traj_profile.c); the multi-joint calls above are made of these ---- */

/* Hold position q forever (all phases empty). */
void traj_profile_hold(traj_profile *p, float q);

/* Rest-to-rest from q0 to q1 arriving exactly at duration (s) with |v|,|a|,|j| within the limits.
 * BRACE_ERR_RANGE if duration is below traj_min_time_1d for this move (beyond float rounding).
 * Limits and arguments are not validated here (traj_plan_rest_to_rest does). */
brace_err traj_profile_rest(traj_profile *p, float q0, float q1, float vmax, float amax, float jmax, float duration);

/* Fastest jerk-limited stop from (q, v, a); returns its duration (s). See traj_plan_stop. */
float traj_profile_stop(traj_profile *p, float q, float v, float a, float amax, float jmax);

/* Time (s) at which the profile's last phase ends; it holds p1 at rest afterwards. */
float traj_profile_end(const traj_profile *p);

/* State at time t (s from the profile start; t < 0 reads the start). Any pointer may be NULL. */
void traj_profile_eval(const traj_profile *p, float t, float *q, float *v, float *a);

/* The largest |acceleration| from time t to the end (exact: a is linear within each phase). */
float traj_profile_max_abs_a(const traj_profile *p, float t);

/* Jerk at time t (0 before the start and after the end). */
float traj_profile_jerk(const traj_profile *p, float t);

#endif
