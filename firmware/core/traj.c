/* Multi-joint trajectories: the synchronised rest-to-rest plan (every joint lasts as long as the
 * slowest one's time optimum), the independent stop, and evaluation for the control tick.
 * The 1-D profiles are in traj_profile.c. */
#include <math.h>
#include "traj.h"

static int traj_positive(float x) {
    return isfinite(x) && x > 0.0f;
}

static brace_err traj_check_limits(const traj_limits *lim) {
    if (!lim || lim->n == 0u || lim->n > TRAJ_MAX_JOINTS)
        return BRACE_ERR_BAD_ARG;
    for (uint32_t i = 0; i < lim->n; i++) {
        if (!traj_positive(lim->vmax[i]) || !traj_positive(lim->amax[i]) || !traj_positive(lim->jmax[i])) {
            return BRACE_ERR_BAD_ARG;
        }
    }
    return BRACE_OK;
}

static brace_err traj_check_finite(const float *x, uint32_t n) {
    if (!x)
        return BRACE_ERR_BAD_ARG;
    for (uint32_t i = 0; i < n; i++) {
        if (!isfinite(x[i]))
            return BRACE_ERR_BAD_ARG;
    }
    return BRACE_OK;
}

float traj_sync_duration(const traj_limits *lim, const float *q0, const float *q1, float min_duration) {
    float duration = min_duration;
    for (uint32_t i = 0; i < lim->n; i++) {
        const float t = traj_min_time_1d(fabsf(q1[i] - q0[i]), lim->vmax[i], lim->amax[i], lim->jmax[i]);
        if (!(t <= duration))
            duration = t; /* also a non-finite t, which then stays */
        if (!isfinite(duration))
            return duration;
    }
    return duration;
}

brace_err traj_plan_rest_to_rest(const traj_limits *lim, const float *q0, const float *q1, float min_duration,
                                 traj_plan *out) {
    brace_err err = traj_check_limits(lim);
    if (err != BRACE_OK)
        return err;
    if (!out || traj_check_finite(q0, lim->n) != BRACE_OK || traj_check_finite(q1, lim->n) != BRACE_OK) {
        return BRACE_ERR_BAD_ARG;
    }
    if (!isfinite(min_duration) || min_duration < 0.0f)
        return BRACE_ERR_BAD_ARG;
    const float duration = traj_sync_duration(lim, q0, q1, min_duration);
    if (!isfinite(duration))
        return BRACE_ERR_RANGE;
    for (uint32_t i = 0; i < lim->n; i++) {
        err = traj_profile_rest(&out->joint[i], q0[i], q1[i], lim->vmax[i], lim->amax[i], lim->jmax[i], duration);
        if (err != BRACE_OK)
            return err; /* not reached: duration is at least every joint's minimum */
    }
    out->n = lim->n;
    out->duration = duration;
    return BRACE_OK;
}

brace_err traj_plan_stop(const traj_limits *lim, const float *q, const float *v, const float *a, traj_plan *out) {
    brace_err err = traj_check_limits(lim);
    if (err != BRACE_OK)
        return err;
    if (!out || traj_check_finite(q, lim->n) != BRACE_OK || traj_check_finite(v, lim->n) != BRACE_OK ||
        traj_check_finite(a, lim->n) != BRACE_OK) {
        return BRACE_ERR_BAD_ARG;
    }
    float duration = 0.0f;
    for (uint32_t i = 0; i < lim->n; i++) {
        const float t = traj_profile_stop(&out->joint[i], q[i], v[i], a[i], lim->amax[i], lim->jmax[i]);
        if (t > duration)
            duration = t;
    }
    out->n = lim->n;
    out->duration = duration;
    return BRACE_OK;
}

static float traj_clamp_time(const traj_plan *plan, float t) {
    if (!(t > 0.0f))
        return 0.0f; /* also NaN */
    return (t > plan->duration) ? plan->duration : t;
}

void traj_eval(const traj_plan *plan, float t, float *q, float *v, float *a) {
    t = traj_clamp_time(plan, t);
    if (t >= plan->duration)
        t = INFINITY; /* the end of the plan is every joint's end, exactly */
    for (uint32_t i = 0; i < plan->n; i++) {
        traj_profile_eval(&plan->joint[i], t, q ? &q[i] : 0, v ? &v[i] : 0, a ? &a[i] : 0);
    }
}

void traj_eval_jerk(const traj_plan *plan, float t, float *j) {
    t = traj_clamp_time(plan, t);
    if (t >= plan->duration)
        t = INFINITY;
    for (uint32_t i = 0; i < plan->n; i++)
        j[i] = traj_profile_jerk(&plan->joint[i], t);
}
