/* One joint's jerk-limited profile: the time-optimal rest-to-rest double-S (7 phases), the same shape
 * stretched to a longer duration, the fastest stop from a moving state, and their evaluation.
 *
 * Rest-to-rest shape (distance d > 0, limits V, A, J), symmetric about the cruise phase:
 *   +J for tj, 0 for tc, -J for tj, cruise for tv, -J for tj, 0 for tc, +J for tj.
 * The peak velocity is vp = J tj (tj + tc), the distance d = vp (2 tj + tc + tv).
 * Once the phase durations are chosen, the jerk magnitude is recomputed from them as
 * d / (tj (tj + tc) (2 tj + tc + tv)), so the profile ends exactly at q1 whatever rounding the shape
 * solve had; that value equals J up to float rounding, which is why limits hold to ~1e-6 relative. */
#include <float.h>
#include <math.h>
#include "traj.h"

#define TRAJ_BISECT_MAX 64u /* bisection steps: float runs out of bits long before this */

typedef struct {
    float tj; /* jerk ramp, s */
    float tc; /* constant acceleration, s */
    float tv; /* cruise, s */
} traj_shape;

static float traj_shape_duration(const traj_shape *s) {
    return 2.0f * (2.0f * s->tj + s->tc) + s->tv;
}

/* Acceleration part (tj, tc) that takes the joint from rest to peak velocity vp and back to a = 0. */
static void traj_accel_part(float vp, float amax, float jmax, traj_shape *s) {
    const float v_tri = amax * amax / jmax; /* peak velocity of a pulse that just touches amax */
    if (vp >= v_tri) {
        s->tj = amax / jmax;
        s->tc = vp / amax - s->tj;
    } else {
        s->tj = sqrtf(vp / jmax);
        s->tc = 0.0f;
    }
    if (s->tc < 0.0f)
        s->tc = 0.0f;
}

/* The time-optimal shape for distance d > 0. */
static void traj_min_shape(float d, float vmax, float amax, float jmax, traj_shape *s) {
    traj_accel_part(vmax, amax, jmax, s);
    const float ta = 2.0f * s->tj + s->tc; /* time from rest to vmax */
    if (vmax * ta <= d) {                  /* vmax reached: cruise for the rest of the distance */
        s->tv = d / vmax - ta;
        if (s->tv < 0.0f)
            s->tv = 0.0f;
        return;
    }
    s->tv = 0.0f;
    const float tj = amax / jmax;
    if (d >= 2.0f * amax * tj * tj) { /* amax reached, vmax not: vp^2 + vp A^2/J - A d = 0 */
        const float b = amax * tj;
        const float vp = 2.0f * amax * d / (b + sqrtf(b * b + 4.0f * amax * d));
        s->tj = tj;
        s->tc = vp / amax - tj;
        if (s->tc < 0.0f)
            s->tc = 0.0f;
    } else { /* neither reached: d = 2 J tj^3 */
        s->tj = cbrtf(d / (2.0f * jmax));
        s->tc = 0.0f;
    }
}

float traj_min_time_1d(float d, float vmax, float amax, float jmax) {
    if (!(d > 0.0f))
        return 0.0f;
    traj_shape s;
    traj_min_shape(d, vmax, amax, jmax, &s);
    return traj_shape_duration(&s);
}

/* Shape for distance d > 0 lasting exactly T, T above the minimum: the same a/j limits and a lower
 * peak velocity vp. The duration d / vp + (accel time of vp) falls strictly as vp grows over the
 * feasible range, so there is exactly one vp. Where vp reaches amax it is a quadratic (closed form);
 * below, with s = tj = sqrt(vp / J), it is the cubic s^2 (T - 2 s) = d / J, solved by bisection. */
static void traj_sync_shape(float d, float vmax, float amax, float jmax, float T, traj_shape *s) {
    const float tj_a = amax / jmax;
    const float v_tri = amax * tj_a;
    /* Constant-acceleration branch: d / vp + vp / A + A / J = T, smaller root. */
    const float c = T - tj_a;
    const float disc = c * c - 4.0f * d / amax;
    if (c > 0.0f && disc >= 0.0f) {
        float vp = 2.0f * d / (c + sqrtf(disc));
        if (vp >= v_tri) {
            if (vp > vmax)
                vp = vmax;
            s->tj = tj_a;
            s->tc = vp / amax - tj_a;
            if (s->tc < 0.0f)
                s->tc = 0.0f;
            s->tv = T - 2.0f * (2.0f * s->tj + s->tc);
            if (s->tv < 0.0f)
                s->tv = 0.0f;
            return;
        }
    }
    /* Triangular-acceleration branch. g(s) = s^2 (T - 2 s) - d / J rises on [0, T / 3]; the root lies
     * in [sqrt(d / (J T)), sqrt(2 d / (J T))] (g <= 0 at the first, >= 0 at the second while s <= T / 4)
     * and below tj_a, sqrt(vmax / J) and the no-cruise tj = cbrt(d / (2 J)). */
    const float dj = d / jmax;
    float lo = sqrtf(dj / T);
    float hi = sqrtf(2.0f * dj / T);
    const float caps[3] = {tj_a, sqrtf(vmax / jmax), cbrtf(dj * 0.5f)};
    for (uint32_t i = 0; i < 3u; i++) {
        if (hi > caps[i])
            hi = caps[i];
    }
    if (lo > hi)
        lo = hi;
    for (uint32_t i = 0; i < TRAJ_BISECT_MAX; i++) {
        const float mid = 0.5f * (lo + hi);
        if (mid <= lo || mid >= hi)
            break;
        if (mid * mid * (T - 2.0f * mid) < dj)
            lo = mid;
        else
            hi = mid;
    }
    s->tj = 0.5f * (lo + hi);
    s->tc = 0.0f;
    s->tv = T - 4.0f * s->tj;
    if (s->tv < 0.0f)
        s->tv = 0.0f;
}

/* Fill the per-phase start states by integrating from (p0, v0, a0). */
static void traj_profile_integrate(traj_profile *p) {
    float pos = p->p0, vel = p->v0, acc = p->a0, t0 = 0.0f;
    for (uint32_t k = 0; k < TRAJ_PHASES; k++) {
        const float dt = p->t[k], jk = p->j[k];
        p->ps[k] = pos;
        p->vs[k] = vel;
        p->as[k] = acc;
        p->ts[k] = t0;
        pos += dt * (vel + dt * (0.5f * acc + dt * (jk / 6.0f)));
        vel += dt * (acc + dt * (0.5f * jk));
        acc += dt * jk;
        t0 += dt;
    }
    p->p1 = pos;
}

void traj_profile_hold(traj_profile *p, float q) {
    p->p0 = q;
    p->v0 = 0.0f;
    p->a0 = 0.0f;
    for (uint32_t k = 0; k < TRAJ_PHASES; k++) {
        p->t[k] = 0.0f;
        p->j[k] = 0.0f;
    }
    traj_profile_integrate(p);
}

brace_err traj_profile_rest(traj_profile *p, float q0, float q1, float vmax, float amax, float jmax, float duration) {
    const float d = fabsf(q1 - q0);
    if (!(d > 0.0f)) {
        traj_profile_hold(p, q0);
        return BRACE_OK;
    }
    traj_shape s;
    traj_min_shape(d, vmax, amax, jmax, &s);
    const float tmin = traj_shape_duration(&s);
    if (!(duration >= tmin * (1.0f - 8.0f * FLT_EPSILON)))
        return BRACE_ERR_RANGE;
    if (duration > tmin) {
        traj_sync_shape(d, vmax, amax, jmax, duration, &s);
    }
    /* Whatever rounding left over goes into the cruise, so the phases add up to the duration. */
    s.tv = duration - 2.0f * (2.0f * s.tj + s.tc);
    if (s.tv < 0.0f)
        s.tv = 0.0f;
    const float jerk = d / (s.tj * (s.tj + s.tc) * (2.0f * s.tj + s.tc + s.tv));
    if (!(s.tj > 0.0f) || !isfinite(jerk)) {
        /* d so small (a denormal, ~1e-44 rad) that d / jmax underflows and the shape degenerates to
         * tj = 0 (jerk = d / 0, a NaN plan): nothing to move, so hold and end exactly at the
         * target. */
        traj_profile_hold(p, q0);
        p->p1 = q1;
        return BRACE_OK;
    }
    const float sj = (q1 > q0) ? jerk : -jerk;
    const float tk[TRAJ_PHASES] = {s.tj, s.tc, s.tj, s.tv, s.tj, s.tc, s.tj};
    const float jk[TRAJ_PHASES] = {sj, 0.0f, -sj, 0.0f, -sj, 0.0f, sj};
    p->p0 = q0;
    p->v0 = 0.0f;
    p->a0 = 0.0f;
    for (uint32_t k = 0; k < TRAJ_PHASES; k++) {
        p->t[k] = tk[k];
        p->j[k] = jk[k];
    }
    traj_profile_integrate(p);
    p->p1 = q1; /* the integration lands within rounding of q1; hold the exact target */
    return BRACE_OK;
}

float traj_profile_stop(traj_profile *p, float q, float v, float a, float amax, float jmax) {
    /* Velocity left if the acceleration is ramped to 0 at once; its sign says which way to push. */
    const float v_after = v + a * fabsf(a) / (2.0f * jmax);
    const float sg = (v_after < 0.0f) ? -1.0f : 1.0f;
    const float v0 = sg * v, a0 = sg * a; /* now v_after >= 0: decelerate with a <= 0 */
    float t1, j1, ap, t2;
    if (a0 < -amax) { /* already braking harder than allowed: back to -amax first */
        t1 = (-amax - a0) / jmax;
        j1 = jmax;
        ap = -amax;
        t2 = sg * v_after / amax;
    } else {
        float ap2 = jmax * v0 + 0.5f * a0 * a0; /* |a| at the turn when amax is not reached */
        if (ap2 < 0.0f)
            ap2 = 0.0f;
        if (ap2 <= amax * amax) {
            ap = -sqrtf(ap2);
            t2 = 0.0f;
        } else {
            ap = -amax;
            t2 = (v0 + (a0 * a0 - 2.0f * amax * amax) / (2.0f * jmax)) / amax;
        }
        t1 = (a0 - ap) / jmax;
        j1 = -jmax;
    }
    if (t1 < 0.0f)
        t1 = 0.0f;
    if (t2 < 0.0f)
        t2 = 0.0f;
    p->p0 = q;
    p->v0 = v;
    p->a0 = a;
    for (uint32_t k = 0; k < TRAJ_PHASES; k++) {
        p->t[k] = 0.0f;
        p->j[k] = 0.0f;
    }
    p->t[0] = t1;
    p->j[0] = sg * j1;
    p->t[1] = t2;
    p->t[2] = -ap / jmax;
    p->j[2] = sg * jmax;
    traj_profile_integrate(p);
    return traj_profile_end(p);
}

float traj_profile_end(const traj_profile *p) {
    return p->ts[TRAJ_PHASES - 1u] + p->t[TRAJ_PHASES - 1u];
}

/* Index of the phase holding t (t inside [0, end)); later phase at a boundary, skipping empty ones. */
static uint32_t traj_phase_at(const traj_profile *p, float t) {
    uint32_t k = 0;
    while (k + 1u < TRAJ_PHASES && t >= p->ts[k + 1u])
        k++;
    return k;
}

void traj_profile_eval(const traj_profile *p, float t, float *q, float *v, float *a) {
    float pq, pv, pa;
    if (t >= traj_profile_end(p)) {
        pq = p->p1;
        pv = 0.0f;
        pa = 0.0f;
    } else {
        if (t < 0.0f)
            t = 0.0f;
        const uint32_t k = traj_phase_at(p, t);
        float tau = t - p->ts[k];
        if (tau > p->t[k])
            tau = p->t[k]; /* float time rounding: never run past the phase's end */
        const float jk = p->j[k], ak = p->as[k], vk = p->vs[k];
        pq = p->ps[k] + tau * (vk + tau * (0.5f * ak + tau * (jk * (1.0f / 6.0f))));
        pv = vk + tau * (ak + tau * (0.5f * jk));
        pa = ak + tau * jk;
    }
    if (q)
        *q = pq;
    if (v)
        *v = pv;
    if (a)
        *a = pa;
}

float traj_profile_jerk(const traj_profile *p, float t) {
    if (t < 0.0f || t >= traj_profile_end(p))
        return 0.0f;
    return p->j[traj_phase_at(p, t)];
}

float traj_profile_max_abs_a(const traj_profile *p, float t) {
    if (t >= traj_profile_end(p))
        return 0.0f;
    float a = 0.0f;
    traj_profile_eval(p, t, 0, 0, &a);
    float peak = fabsf(a);
    for (uint32_t k = traj_phase_at(p, t < 0.0f ? 0.0f : t) + 1u; k < TRAJ_PHASES; k++) {
        peak = fmaxf(peak, fabsf(p->as[k]));
    }
    return peak;
}
