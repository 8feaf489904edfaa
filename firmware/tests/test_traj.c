/* Trajectory planner: hand-computed double-S cases, synchronised random moves (limits, arrival,
 * continuity, optimality of the slowest joint) and stops.
 *
 * Tolerances: limits may be exceeded by float rounding only, TOL_REL = 1e-5 relative (the planner
 * works in single precision; its jerk is recomputed from the phase durations so the end position is
 * exact, which moves it off jmax by a few ulps). Positions are compared to a few ulps of their
 * magnitude. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "traj.h"

#define TOL_REL    1e-5
#define FINE_STEPS 1500u

/* ---- deterministic random numbers (xorshift32, fixed seeds) ---- */
static uint32_t rng_state;
static void rng_seed(uint32_t s) {
    rng_state = s ? s : 1u;
}
static uint32_t rng_u32(void) {
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    rng_state = x;
    return x;
}
static double rng_uniform(double lo, double hi) {
    return lo + (hi - lo) * (double)rng_u32() / 4294967296.0;
}
static double rng_log_uniform(double lo, double hi) {
    return exp(rng_uniform(log(lo), log(hi)));
}

static void assert_close(double got, double want, double tol) {
    if (fabs(got - want) > tol) {
        print_error("got %.9g want %.9g (tol %.3g)\n", got, want, tol);
        fail();
    }
}

/* ---- an independent reference for the 1-D minimum time, in double ----
 * Duration as a function of peak velocity vp: d / vp + (time from rest to vp). It falls with vp, so
 * the optimum is the largest feasible vp (vp <= vmax and the two ramps fit into d), found here by
 * bisection on feasibility instead of the planner's case-by-case closed forms. */
static double ref_ramp_time(double vp, double a, double j) {
    return (vp >= a * a / j) ? vp / a + a / j : 2.0 * sqrt(vp / j);
}
static double ref_min_time(double d, double v, double a, double j) {
    if (d <= 0.0)
        return 0.0;
    double lo = 0.0, hi = v;
    if (hi * ref_ramp_time(hi, a, j) > d) {
        for (int i = 0; i < 200; i++) {
            const double mid = 0.5 * (lo + hi);
            if (mid * ref_ramp_time(mid, a, j) <= d)
                lo = mid;
            else
                hi = mid;
        }
    } else {
        lo = hi;
    }
    return d / lo + ref_ramp_time(lo, a, j);
}

static traj_limits limits_all(uint8_t n, float v, float a, float j) {
    traj_limits lim = {.n = n};
    for (uint8_t i = 0; i < n; i++) {
        lim.vmax[i] = v;
        lim.amax[i] = a;
        lim.jmax[i] = j;
    }
    return lim;
}

/* ---- known closed-form cases (computed by hand) ---- */

static void test_min_time_is_d_over_v_plus_v_over_a_plus_a_over_j_when_both_limits_reached(void **state) {
    (void)state;
    /* d = 10, v = 1, a = 2, j = 10: T = 10/1 + 1/2 + 2/10 = 10.7 */
    assert_close(traj_min_time_1d(10.0f, 1.0f, 2.0f, 10.0f), 10.7, 1e-5);
    /* d = 100, v = 3, a = 1.5, j = 6: T = 33.333.. + 2 + 0.25 */
    assert_close(traj_min_time_1d(100.0f, 3.0f, 1.5f, 6.0f), 100.0 / 3.0 + 2.25, 1e-4);
}

static void test_min_time_when_amax_reached_but_not_vmax(void **state) {
    (void)state;
    /* a = j = 1 (ramp 1 s), d = 6: vp^2 + vp - 6 = 0 -> vp = 2, accel time vp/a + a/j = 3, T = 6 */
    assert_close(traj_min_time_1d(6.0f, 10.0f, 1.0f, 1.0f), 6.0, 1e-5);
}

static void test_min_time_when_neither_vmax_nor_amax_reached(void **state) {
    (void)state;
    /* four jerk phases of tj: d = 2 j tj^3; j = 1, d = 2 -> tj = 1, T = 4 (peak a = 1 < 10) */
    assert_close(traj_min_time_1d(2.0f, 10.0f, 10.0f, 1.0f), 4.0, 1e-5);
    /* j = 8, d = 0.25 -> tj^3 = 1/64, tj = 0.25, T = 1 */
    assert_close(traj_min_time_1d(0.25f, 10.0f, 10.0f, 8.0f), 1.0, 1e-5);
}

static void test_min_time_when_vmax_reached_but_not_amax(void **state) {
    (void)state;
    /* v = 1 < a^2/j = 100: tj = sqrt(v/j) = 1, accel 2 s over 1 m each way; d = 5 -> T = 5/1 + 2 = 7 */
    assert_close(traj_min_time_1d(5.0f, 1.0f, 10.0f, 1.0f), 7.0, 1e-5);
}

static void test_min_time_of_zero_distance_is_zero(void **state) {
    (void)state;
    assert_true(traj_min_time_1d(0.0f, 1.0f, 1.0f, 1.0f) == 0.0f);
}

static void test_min_time_matches_independent_reference_over_many_cases(void **state) {
    (void)state;
    rng_seed(12345u);
    for (int i = 0; i < 2000; i++) {
        const double d = rng_log_uniform(1e-6, 10.0), v = rng_log_uniform(0.05, 20.0);
        const double a = rng_log_uniform(0.1, 200.0), j = rng_log_uniform(0.5, 5000.0);
        const double want = ref_min_time(d, v, a, j);
        assert_close(traj_min_time_1d((float)d, (float)v, (float)a, (float)j), want, 2e-6 * want);
    }
}

static void test_planned_peak_states_match_hand_computed_trapezoid(void **state) {
    (void)state;
    /* d = 10, v = 1, a = 2, j = 10: a ramps to 2 in 0.2 s, holds 0.3 s, ramps down by t = 0.7
     * (v = 1), cruises to 10.0, mirrors. Mid-move: v = 1, a = 0. At t = 0.2: a = 2, v = 0.2. */
    traj_limits lim = limits_all(1, 1.0f, 2.0f, 10.0f);
    const float q0 = 1.0f, q1 = 11.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, &q0, &q1, 0.0f, &plan), BRACE_OK);
    assert_close(plan.duration, 10.7, 1e-5);
    float q, v, a;
    traj_eval(&plan, 0.2f, &q, &v, &a);
    assert_close(a, 2.0, 1e-4);
    assert_close(v, 0.2, 1e-5);
    assert_close(q, 1.0 + 10.0 * 0.008 / 6.0, 1e-5); /* j t^3 / 6 */
    traj_eval(&plan, 5.35f, &q, &v, &a);
    assert_close(v, 1.0, 1e-5);
    assert_close(a, 0.0, 1e-5);
    assert_close(q, 6.0, 1e-5); /* symmetric: half way at half time */
}

static void test_stretched_joint_uses_hand_computed_reduced_velocity_with_acceleration_plateau(void **state) {
    (void)state;
    /* a = j = 1, d = 14, forced to T = 10 by min_duration: vp = 2 gives ramps of 1 s, plateau 1 s
     * (3 s to vp), cruise 4 s, distance 2 * (3 + 4) = 14, duration 3 + 4 + 3 = 10. */
    traj_limits lim = limits_all(1, 10.0f, 1.0f, 1.0f);
    const float q0 = 0.0f, q1 = -14.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, &q0, &q1, 10.0f, &plan), BRACE_OK);
    assert_close(plan.duration, 10.0, 1e-6);
    float q, v, a;
    traj_eval(&plan, 5.0f, &q, &v, &a);
    assert_close(v, -2.0, 1e-5);
    assert_close(q, -7.0, 1e-5);
    traj_eval(&plan, 1.5f, &q, &v, &a);
    assert_close(a, -1.0, 1e-5);
    assert_close(v, -1.0, 1e-5); /* 0.5 from the ramp + 0.5 s at a = 1 */
    traj_eval(&plan, 10.0f, &q, &v, &a);
    assert_true(q == -14.0f && v == 0.0f && a == 0.0f);
}

static void test_stretched_joint_uses_hand_computed_reduced_velocity_without_plateau(void **state) {
    (void)state;
    /* j = 1, d = 2, T = 9, amax large: tj = 0.5 solves tj^2 (T - 2 tj) = d / j (0.25 * 8 = 2);
     * vp = j tj^2 = 0.25, peak a = 0.5 at t = 0.5, cruise 9 - 4 * 0.5 = 7 s. */
    traj_limits lim = limits_all(1, 10.0f, 100.0f, 1.0f);
    const float q0 = 0.5f, q1 = 2.5f;
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, &q0, &q1, 9.0f, &plan), BRACE_OK);
    float q, v, a;
    traj_eval(&plan, 0.5f, &q, &v, &a);
    assert_close(a, 0.5, 1e-5);
    assert_close(v, 0.125, 1e-5);
    traj_eval(&plan, 4.5f, &q, &v, &a);
    assert_close(v, 0.25, 1e-5);
    assert_close(q, 1.5, 1e-5);
}

static void test_duration_is_the_slowest_joints_minimum_and_others_arrive_with_it(void **state) {
    (void)state;
    /* joint 0: 7 s (vmax reached, amax not, see above); joint 1: 4 s; joint 2: stays put. */
    traj_limits lim = {.n = 3, .vmax = {1.0f, 10.0f, 1.0f}, .amax = {10.0f, 10.0f, 1.0f}, .jmax = {1.0f, 1.0f, 1.0f}};
    const float q0[3] = {0.0f, 0.0f, 0.3f}, q1[3] = {5.0f, 2.0f, 0.3f};
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, 0.0f, &plan), BRACE_OK);
    assert_close(plan.duration, 7.0, 1e-5);
    assert_close(traj_profile_end(&plan.joint[1]), 7.0, 1e-5);
    float q[3], v[3];
    traj_eval(&plan, 6.9f, q, v, NULL);
    assert_true(fabsf(v[1]) > 0.0f); /* still moving just before the end */
    assert_true(q[2] == 0.3f && v[2] == 0.0f);
    traj_eval(&plan, 7.0f, q, v, NULL);
    for (int i = 0; i < 3; i++)
        assert_true(q[i] == q1[i] && v[i] == 0.0f);
}

static void test_eval_clamps_time_to_the_plan(void **state) {
    (void)state;
    traj_limits lim = limits_all(2, 1.0f, 1.0f, 1.0f);
    const float q0[2] = {0.0f, 1.0f}, q1[2] = {1.0f, -1.0f};
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, 0.0f, &plan), BRACE_OK);
    float q[2], v[2], a[2], j[2];
    traj_eval(&plan, -3.0f, q, v, a);
    assert_true(q[0] == 0.0f && q[1] == 1.0f && v[0] == 0.0f && a[1] == 0.0f);
    traj_eval(&plan, NAN, q, NULL, NULL);
    assert_true(q[0] == 0.0f && q[1] == 1.0f);
    traj_eval(&plan, plan.duration + 100.0f, q, v, a);
    assert_true(q[0] == 1.0f && q[1] == -1.0f && v[1] == 0.0f && a[0] == 0.0f);
    traj_eval_jerk(&plan, plan.duration + 1.0f, j);
    assert_true(j[0] == 0.0f && j[1] == 0.0f);
    traj_eval_jerk(&plan, 0.0f, j);
    assert_close(j[0], 1.0, 1e-5);
    assert_true(j[1] < 0.0f);
}

static void test_min_duration_stretches_every_joint(void **state) {
    (void)state;
    traj_limits lim = limits_all(2, 1.0f, 2.0f, 10.0f);
    const float q0[2] = {0.0f, 0.0f}, q1[2] = {10.0f, 1.0f};
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, 20.0f, &plan), BRACE_OK);
    assert_close(plan.duration, 20.0, 1e-6);
    /* joint 0: a plateau profile, vp = 2d / (c + sqrt(c^2 - 4d/a)), c = T - a/j = 19.8 */
    const double c = 19.8, vp = 20.0 / (c + sqrt(c * c - 20.0));
    float v[2];
    traj_eval(&plan, 10.0f, NULL, v, NULL);
    assert_close(v[0], vp, 1e-5);
    assert_close(traj_profile_end(&plan.joint[0]), 20.0, 1e-5);
    assert_close(traj_profile_end(&plan.joint[1]), 20.0, 1e-5);
}

static void test_rejects_bad_arguments(void **state) {
    (void)state;
    traj_limits lim = limits_all(2, 1.0f, 1.0f, 1.0f);
    const float q0[2] = {0.0f, 0.0f}, q1[2] = {1.0f, 1.0f}, bad[2] = {0.0f, NAN};
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, 0.0f, NULL), BRACE_ERR_BAD_ARG);
    assert_int_equal(traj_plan_rest_to_rest(NULL, q0, q1, 0.0f, &plan), BRACE_ERR_BAD_ARG);
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, bad, 0.0f, &plan), BRACE_ERR_BAD_ARG);
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, -1.0f, &plan), BRACE_ERR_BAD_ARG);
    assert_int_equal(traj_plan_rest_to_rest(&lim, q0, q1, INFINITY, &plan), BRACE_ERR_BAD_ARG);
    assert_int_equal(traj_plan_stop(&lim, q0, q1, bad, &plan), BRACE_ERR_BAD_ARG);
    traj_limits l2 = lim;
    l2.jmax[1] = 0.0f;
    assert_int_equal(traj_plan_rest_to_rest(&l2, q0, q1, 0.0f, &plan), BRACE_ERR_BAD_ARG);
    l2 = lim;
    l2.vmax[0] = INFINITY;
    assert_int_equal(traj_plan_rest_to_rest(&l2, q0, q1, 0.0f, &plan), BRACE_ERR_BAD_ARG);
    l2 = lim;
    l2.n = 0;
    assert_int_equal(traj_plan_rest_to_rest(&l2, q0, q1, 0.0f, &plan), BRACE_ERR_BAD_ARG);
    l2.n = TRAJ_MAX_JOINTS + 1u;
    assert_int_equal(traj_plan_stop(&l2, q0, q0, q0, &plan), BRACE_ERR_BAD_ARG);
}

static void test_rejects_a_duration_that_is_not_a_finite_float(void **state) {
    (void)state;
    traj_limits lim = limits_all(1, 1e-30f, 1.0f, 1.0f);
    const float q0 = -1e30f, q1 = 1e30f;
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, &q0, &q1, 0.0f, &plan), BRACE_ERR_RANGE);
}

/* ---- properties on random synchronised moves ---- */

typedef struct {
    traj_limits lim;
    float q0[TRAJ_MAX_JOINTS], q1[TRAJ_MAX_JOINTS];
    float min_duration;
} move_case;

/* One joint's move of a given kind: 0 ordinary, 1 tiny, 2 zero, 3 vmax not reached (huge vmax),
 * 4 amax not reached (huge amax), 5 extreme limits (spread over 4 decades). */
static void random_joint(move_case *m, uint32_t i) {
    const uint32_t kind = rng_u32() % 6u;
    float v = (float)rng_log_uniform(0.3, 8.0), a = (float)rng_log_uniform(1.0, 60.0);
    float j = (float)rng_log_uniform(5.0, 600.0);
    float q0 = (float)rng_uniform(-2.6, 2.6), q1 = (float)rng_uniform(-2.6, 2.6);
    switch (kind) {
        case 1:
            q1 = q0 + (float)(rng_log_uniform(1e-6, 1e-3) * ((rng_u32() & 1u) ? 1.0 : -1.0));
            break;
        case 2:
            q1 = q0;
            break;
        case 3:
            v = 1e4f;
            break;
        case 4:
            a = 1e5f;
            break;
        case 5:
            v = (float)rng_log_uniform(0.01, 100.0);
            a = (float)rng_log_uniform(0.01, 1000.0);
            j = (float)rng_log_uniform(0.1, 1e5);
            break;
        default:
            break;
    }
    m->lim.vmax[i] = v;
    m->lim.amax[i] = a;
    m->lim.jmax[i] = j;
    m->q0[i] = q0;
    m->q1[i] = q1;
}

static void random_move(move_case *m) {
    m->lim.n = (uint8_t)(1u + rng_u32() % TRAJ_MAX_JOINTS);
    for (uint32_t i = 0; i < m->lim.n; i++)
        random_joint(m, i);
    m->min_duration = (rng_u32() % 8u == 0u) ? (float)rng_uniform(0.0, 6.0) : 0.0f;
}

static int over(double value, double limit) {
    return fabs(value) > limit * (1.0 + TOL_REL);
}

/* Limits at t, and that the step from the previous sample (h earlier) is no bigger than the next
 * derivative's bound allows: a jump in q, v or a anywhere would fail this. */
static void check_sample(const move_case *m, const traj_plan *plan, float t, float h, const float *pq, const float *pv,
                         const float *pa, float *q, float *v, float *a) {
    float j[TRAJ_MAX_JOINTS];
    traj_eval(plan, t, q, v, a);
    traj_eval_jerk(plan, t, j);
    h += 4.0f * FLT_EPSILON * t; /* evaluation reads t - ts[k] in float: a few ulps of t at full slope */
    for (uint32_t i = 0; i < m->lim.n; i++) {
        const double vm = m->lim.vmax[i], am = m->lim.amax[i], jm = m->lim.jmax[i];
        const double qmag = fmax(fabs(m->q0[i]), fabs(m->q1[i])) + 1e-3;
        if (over(v[i], vm) || over(a[i], am) || over(j[i], jm)) {
            print_error("joint %u t=%.9g v=%.9g/%.9g a=%.9g/%.9g j=%.9g/%.9g\n", i, (double)t, (double)v[i], vm,
                        (double)a[i], am, (double)j[i], jm);
            fail();
        }
        /* no overshoot: the position stays between start and target */
        const double lo = fmin(m->q0[i], m->q1[i]) - 8.0 * FLT_EPSILON * qmag;
        const double hi = fmax(m->q0[i], m->q1[i]) + 8.0 * FLT_EPSILON * qmag;
        assert_true(q[i] >= lo && q[i] <= hi);
        if (pq) {
            const double dq = fabs((double)q[i] - pq[i]), dv = fabs((double)v[i] - pv[i]);
            const double da = fabs((double)a[i] - pa[i]);
            if (dq > vm * h * (1.0 + TOL_REL) + 16.0 * FLT_EPSILON * qmag ||
                dv > am * h * (1.0 + TOL_REL) + 1e-5 * vm || da > jm * h * (1.0 + TOL_REL) + 1e-5 * am) {
                print_error("joint %u jump at t=%.9g: dq=%.3g dv=%.3g da=%.3g (h=%.3g) v=%g a=%g j=%g d=%g\n", i,
                            (double)t, dq, dv, da, (double)h, vm, am, jm, (double)(m->q1[i] - m->q0[i]));
                fail();
            }
        }
    }
}

static void check_move(const move_case *m, const traj_plan *plan) {
    /* duration: max(min_duration, slowest joint's minimum), against the double reference */
    double want = m->min_duration;
    for (uint32_t i = 0; i < m->lim.n; i++) {
        const double d = fabs((double)m->q1[i] - (double)m->q0[i]);
        want = fmax(want, ref_min_time(d, m->lim.vmax[i], m->lim.amax[i], m->lim.jmax[i]));
    }
    assert_close(plan->duration, want, 4e-6 * want + 1e-9);
    const float T = plan->duration;
    /* every moving joint's profile ends at T */
    for (uint32_t i = 0; i < m->lim.n; i++) {
        if (m->q0[i] != m->q1[i])
            assert_close(traj_profile_end(&plan->joint[i]), T, 4e-6 * T);
    }
    float q[TRAJ_MAX_JOINTS], v[TRAJ_MAX_JOINTS], a[TRAJ_MAX_JOINTS];
    float pq[TRAJ_MAX_JOINTS], pv[TRAJ_MAX_JOINTS], pa[TRAJ_MAX_JOINTS];
    const float h = T / (float)FINE_STEPS;
    check_sample(m, plan, 0.0f, 0.0f, NULL, NULL, NULL, pq, pv, pa);
    for (uint32_t i = 0; i < m->lim.n; i++)
        assert_true(pq[i] == m->q0[i] && pv[i] == 0.0f && pa[i] == 0.0f);
    for (uint32_t k = 1; k <= FINE_STEPS; k++) {
        const float t = (k == FINE_STEPS) ? T : h * (float)k;
        check_sample(m, plan, t, t - h * (float)(k - 1u), pq, pv, pa, q, v, a);
        for (uint32_t i = 0; i < m->lim.n; i++) {
            pq[i] = q[i];
            pv[i] = v[i];
            pa[i] = a[i];
        }
    }
    /* across every phase boundary, just before and at it */
    for (uint32_t i = 0; i < m->lim.n; i++) {
        for (uint32_t k = 1; k < TRAJ_PHASES; k++) {
            const float tb = plan->joint[i].ts[k], eps = 2e-6f * T + 1e-7f;
            if (tb - eps <= 0.0f || tb >= T)
                continue;
            check_sample(m, plan, tb - eps, 0.0f, NULL, NULL, NULL, pq, pv, pa);
            check_sample(m, plan, tb, eps, pq, pv, pa, q, v, a);
        }
        /* the last phase runs into the exact target (no jump between integration and p1) */
        const float te = traj_profile_end(&plan->joint[i]), eps = 2e-6f * T + 1e-7f;
        if (te > eps) {
            check_sample(m, plan, te - eps, 0.0f, NULL, NULL, NULL, pq, pv, pa);
            check_sample(m, plan, te, eps, pq, pv, pa, q, v, a);
        }
    }
    /* arrival: exactly the target, at rest */
    traj_eval(plan, T, q, v, a);
    for (uint32_t i = 0; i < m->lim.n; i++) {
        if (!(q[i] == m->q1[i] && v[i] == 0.0f && a[i] == 0.0f)) {
            print_error("joint %u at T=%.9g: q=%.9g want %.9g v=%g a=%g\n", i, (double)T, (double)q[i],
                        (double)m->q1[i], (double)v[i], (double)a[i]);
            fail();
        }
    }
}

static void test_random_moves_keep_limits_arrive_together_and_are_continuous(void **state) {
    (void)state;
    rng_seed(20261213u);
    for (int c = 0; c < 600; c++) {
        move_case m = {0};
        random_move(&m);
        traj_plan plan;
        assert_int_equal(traj_plan_rest_to_rest(&m.lim, m.q0, m.q1, m.min_duration, &plan), BRACE_OK);
        check_move(&m, &plan);
    }
}

static void test_random_moves_with_one_limit_regime_per_move(void **state) {
    (void)state;
    /* all joints in the same regime at once, so a move where nothing reaches amax (or vmax) is seen */
    rng_seed(777u);
    for (int c = 0; c < 300; c++) {
        move_case m = {0};
        m.lim.n = (uint8_t)(1u + rng_u32() % TRAJ_MAX_JOINTS);
        const uint32_t regime = (uint32_t)c % 3u;
        for (uint32_t i = 0; i < m.lim.n; i++) {
            random_joint(&m, i);
            if (regime == 0u)
                m.lim.vmax[i] = 1e4f;
            if (regime == 1u)
                m.lim.amax[i] = 1e5f;
            if (regime == 2u)
                m.q1[i] = m.q0[i] + (float)rng_log_uniform(1e-6, 1e-2);
        }
        traj_plan plan;
        assert_int_equal(traj_plan_rest_to_rest(&m.lim, m.q0, m.q1, 0.0f, &plan), BRACE_OK);
        check_move(&m, &plan);
    }
}

static void test_all_joints_at_their_start_is_a_zero_length_plan(void **state) {
    (void)state;
    traj_limits lim = limits_all(4, 1.0f, 1.0f, 1.0f);
    const float q[4] = {0.1f, -0.2f, 0.3f, 2.0f};
    traj_plan plan;
    assert_int_equal(traj_plan_rest_to_rest(&lim, q, q, 0.0f, &plan), BRACE_OK);
    assert_true(plan.duration == 0.0f);
    float out[4], v[4];
    traj_eval(&plan, 0.0f, out, v, NULL);
    for (int i = 0; i < 4; i++)
        assert_true(out[i] == q[i] && v[i] == 0.0f);
}

/* ---- stops ---- */

static void test_stop_from_cruise_without_reaching_amax_matches_hand_computation(void **state) {
    (void)state;
    /* v = 1, a = 0, j = 1, amax = 10: a ramps to -1 in 1 s and back in 1 s: T = 2, distance 1 */
    traj_limits lim = limits_all(1, 2.0f, 10.0f, 1.0f);
    const float q = 0.5f, v = 1.0f, a = 0.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_stop(&lim, &q, &v, &a, &plan), BRACE_OK);
    assert_close(plan.duration, 2.0, 1e-5);
    float qe, ve, ae;
    traj_eval(&plan, 1.0f, &qe, &ve, &ae);
    assert_close(ae, -1.0, 1e-5);
    assert_close(ve, 0.5, 1e-5);
    assert_close(qe, 0.5 + 1.0 - 1.0 / 6.0, 1e-5);
    traj_eval(&plan, 2.0f, &qe, &ve, &ae);
    assert_close(qe, 1.5, 1e-5);
    assert_true(ve == 0.0f && ae == 0.0f);
}

static void test_stop_with_amax_plateau_matches_hand_computation(void **state) {
    (void)state;
    /* v = -4, a = 0, amax = j = 1: 1 s ramp (0.5), 3 s at amax (3), 1 s ramp (0.5): T = 5 */
    traj_limits lim = limits_all(1, 5.0f, 1.0f, 1.0f);
    const float q = 0.0f, v = -4.0f, a = 0.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_stop(&lim, &q, &v, &a, &plan), BRACE_OK);
    assert_close(plan.duration, 5.0, 1e-5);
    float ve, ae;
    traj_eval(&plan, 2.5f, NULL, &ve, &ae);
    assert_close(ae, 1.0, 1e-5);
    assert_close(ve, -2.0, 1e-5);
    /* distance: 4 * 5 / 2 by symmetry of v(t) about t = 2.5 -> q = -10 */
    float qe;
    traj_eval(&plan, 5.0f, &qe, NULL, NULL);
    assert_close(qe, -10.0, 1e-4);
}

static void test_stop_brings_excess_acceleration_back_to_amax_first(void **state) {
    (void)state;
    /* v = 10, a = -3 > amax = 1, j = 1: +j for 2 s (a -> -1, v -> 6), 5.5 s at -1, 1 s ramp: T = 8.5 */
    traj_limits lim = limits_all(1, 10.0f, 1.0f, 1.0f);
    const float q = 0.0f, v = 10.0f, a = -3.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_stop(&lim, &q, &v, &a, &plan), BRACE_OK);
    assert_close(plan.duration, 8.5, 1e-5);
    float ve, ae;
    traj_eval(&plan, 2.0f, NULL, &ve, &ae);
    assert_close(ae, -1.0, 1e-5);
    assert_close(ve, 6.0, 1e-5);
    traj_eval(&plan, 1.0f, NULL, NULL, &ae);
    assert_close(ae, -2.0, 1e-5);
}

static void test_stop_when_acceleration_alone_overshoots_reverses_it(void **state) {
    (void)state;
    /* v = 0.1, a = -1, j = 1: ramping a to 0 directly would end at v = 0.1 - 0.5 < 0, so the stop
     * must push positive: a goes on up past 0. Final state at rest, jerk +j first. */
    traj_limits lim = limits_all(1, 1.0f, 2.0f, 1.0f);
    const float q = 0.0f, v = 0.1f, a = -1.0f;
    traj_plan plan;
    assert_int_equal(traj_plan_stop(&lim, &q, &v, &a, &plan), BRACE_OK);
    float j;
    traj_eval_jerk(&plan, 0.0f, &j);
    assert_close(j, 1.0, 1e-6);
    /* mirrored frame v' = -0.1, a' = 1: the turn is at ap^2 = j v' + a'^2 / 2 = 0.4 */
    const double ap = sqrt(0.4);
    assert_close(plan.duration, (1.0 + ap) / 1.0 + ap, 1e-5);
    float ve, ae;
    traj_eval(&plan, plan.duration, NULL, &ve, &ae);
    assert_true(ve == 0.0f && ae == 0.0f);
}

static void test_stop_from_rest_is_immediate(void **state) {
    (void)state;
    traj_limits lim = limits_all(2, 1.0f, 1.0f, 1.0f);
    const float q[2] = {0.25f, -1.0f}, z[2] = {0.0f, 0.0f};
    traj_plan plan;
    assert_int_equal(traj_plan_stop(&lim, q, z, z, &plan), BRACE_OK);
    assert_true(plan.duration == 0.0f);
    float out[2];
    traj_eval(&plan, 1.0f, out, NULL, NULL);
    assert_true(out[0] == 0.25f && out[1] == -1.0f);
}

static void test_random_stops_respect_limits_and_end_at_rest(void **state) {
    (void)state;
    rng_seed(4242u);
    for (int c = 0; c < 400; c++) {
        traj_limits lim = {.n = (uint8_t)(1u + rng_u32() % TRAJ_MAX_JOINTS)};
        float q[TRAJ_MAX_JOINTS], v[TRAJ_MAX_JOINTS], a[TRAJ_MAX_JOINTS];
        for (uint32_t i = 0; i < lim.n; i++) {
            lim.vmax[i] = (float)rng_log_uniform(0.1, 10.0);
            lim.amax[i] = (float)rng_log_uniform(0.5, 100.0);
            lim.jmax[i] = (float)rng_log_uniform(1.0, 1000.0);
            q[i] = (float)rng_uniform(-2.0, 2.0);
            v[i] = (float)rng_uniform(-1.0, 1.0) * lim.vmax[i];
            a[i] = (float)rng_uniform(-1.5, 1.5) * lim.amax[i]; /* a third of them above amax */
        }
        traj_plan plan;
        assert_int_equal(traj_plan_stop(&lim, q, v, a, &plan), BRACE_OK);
        const float T = plan.duration, h = T / (float)FINE_STEPS;
        float pq[TRAJ_MAX_JOINTS], pv[TRAJ_MAX_JOINTS], pa[TRAJ_MAX_JOINTS];
        traj_eval(&plan, 0.0f, pq, pv, pa);
        for (uint32_t i = 0; i < lim.n; i++)
            assert_true(pq[i] == q[i] && pv[i] == v[i] && pa[i] == a[i]);
        for (uint32_t k = 1; k <= FINE_STEPS; k++) {
            const float t = h * (float)k;
            float qs[TRAJ_MAX_JOINTS], vs[TRAJ_MAX_JOINTS], as[TRAJ_MAX_JOINTS], js[TRAJ_MAX_JOINTS];
            traj_eval(&plan, t, qs, vs, as);
            traj_eval_jerk(&plan, t, js);
            for (uint32_t i = 0; i < lim.n; i++) {
                const double am = lim.amax[i], jm = lim.jmax[i];
                /* |a| may start above amax; it then only falls, at full jerk, to amax */
                const double a0 = fabs(a[i]);
                const double abound = (a0 > am) ? fmax(am, a0 - jm * (double)t) : am;
                assert_false(over(js[i], jm));
                assert_false(over(as[i], abound));
                const double hq = h + 4.0 * FLT_EPSILON * t; /* see check_sample */
                assert_true(fabs((double)vs[i] - pv[i]) <=
                            fmax(abound, a0) * hq * (1.0 + TOL_REL) + 1e-5 * lim.vmax[i]);
                assert_true(fabs((double)as[i] - pa[i]) <= jm * hq * (1.0 + TOL_REL) + 1e-5 * am);
                pv[i] = vs[i];
                pa[i] = as[i];
            }
        }
        float vs[TRAJ_MAX_JOINTS], as[TRAJ_MAX_JOINTS];
        traj_eval(&plan, T, NULL, vs, as);
        for (uint32_t i = 0; i < lim.n; i++)
            assert_true(vs[i] == 0.0f && as[i] == 0.0f);
        /* each joint's own stop ends with v, a near 0 as it runs into its hold */
        for (uint32_t i = 0; i < lim.n; i++) {
            const traj_profile *p = &plan.joint[i];
            const float te = traj_profile_end(p);
            if (te <= 0.0f)
                continue;
            float ve, ae;
            traj_profile_eval(p, te * (1.0f - 1e-6f), NULL, &ve, &ae);
            assert_true(fabs(ve) <= 1e-4 * lim.vmax[i] + lim.amax[i] * 2e-6 * te);
            assert_true(fabs(ae) <= 1e-4 * lim.amax[i] + lim.jmax[i] * 2e-6 * te);
        }
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_min_time_is_d_over_v_plus_v_over_a_plus_a_over_j_when_both_limits_reached),
        cmocka_unit_test(test_min_time_when_amax_reached_but_not_vmax),
        cmocka_unit_test(test_min_time_when_neither_vmax_nor_amax_reached),
        cmocka_unit_test(test_min_time_when_vmax_reached_but_not_amax),
        cmocka_unit_test(test_min_time_of_zero_distance_is_zero),
        cmocka_unit_test(test_min_time_matches_independent_reference_over_many_cases),
        cmocka_unit_test(test_planned_peak_states_match_hand_computed_trapezoid),
        cmocka_unit_test(test_stretched_joint_uses_hand_computed_reduced_velocity_with_acceleration_plateau),
        cmocka_unit_test(test_stretched_joint_uses_hand_computed_reduced_velocity_without_plateau),
        cmocka_unit_test(test_duration_is_the_slowest_joints_minimum_and_others_arrive_with_it),
        cmocka_unit_test(test_eval_clamps_time_to_the_plan),
        cmocka_unit_test(test_min_duration_stretches_every_joint),
        cmocka_unit_test(test_rejects_bad_arguments),
        cmocka_unit_test(test_rejects_a_duration_that_is_not_a_finite_float),
        cmocka_unit_test(test_random_moves_keep_limits_arrive_together_and_are_continuous),
        cmocka_unit_test(test_random_moves_with_one_limit_regime_per_move),
        cmocka_unit_test(test_all_joints_at_their_start_is_a_zero_length_plan),
        cmocka_unit_test(test_stop_from_cruise_without_reaching_amax_matches_hand_computation),
        cmocka_unit_test(test_stop_with_amax_plateau_matches_hand_computation),
        cmocka_unit_test(test_stop_brings_excess_acceleration_back_to_amax_first),
        cmocka_unit_test(test_stop_when_acceleration_alone_overshoots_reverses_it),
        cmocka_unit_test(test_stop_from_rest_is_immediate),
        cmocka_unit_test(test_random_stops_respect_limits_and_end_at_rest),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
