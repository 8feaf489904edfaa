/* brace-traj: plan rest-to-rest moves with the firmware's own trajectory code and print samples.
 * Host tool only (stdio, clock_gettime); links core/traj*.c and nothing of the HAL. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tool_traj_motion.h"
#include "traj.h"

#define TOOL_MAX_SAMPLES 1000000.0 /* per move: T / dt above this is refused */
#define TOOL_FINE_MIN    2000u     /* fine evaluation points for max_abs_* at least ... */
#define TOOL_FINE_MAX    2000000u  /* ... and at most */
#define TOOL_TIMING_REPS 16u       /* planning is timed over this many repetitions */

static const char tool_usage[] =
    "usage: brace-traj [--stop-on-error] [--help]\n"
    "\n"
    "Reads JSON lines from stdin, one rest-to-rest move each (radians, seconds):\n"
    "  {\"q0\":[..],\"q1\":[..],\"vmax\":[..],\"amax\":[..],\"jmax\":[..],\"dt\":0.005}\n"
    "  (1..8 joints, every array the same length, limits > 0, dt > 0; optional \"min_duration\" >= 0)\n"
    "or one waypoint motion each, from q0 at rest through every waypoint, each passed within tolerance\n"
    "(rad, every joint) without stopping, at rest on the last (2..16 waypoints of n joints):\n"
    "  "
    "{\"q0\":[..],\"waypoints\":[[..],[..],..],\"tolerance\":0.01,\"vmax\":[..],\"amax\":[..],\"jmax\":[..],\"dt\":0."
    "005}\n"
    "  (optional \"vmax_each\", \"amax_each\", \"jmax_each\": one row of limits per waypoint, the limits\n"
    "   of the segment to it, as a host sends each segment's own)\n"
    "and prints one JSON line for each, planned and evaluated by the firmware's trajectory code:\n"
    "  {\"duration\":T,\"samples\":[[t,q1..qn],..],\"max_abs_v\":[..],\"max_abs_a\":[..],\"max_abs_j\":[..],\n"
    "   \"plan_time_us\":x}\n"
    "samples are at t = 0, dt, 2 dt, .. and at T; max_abs_* come from the plan's analytic velocity,\n"
    "acceleration and jerk on a fine grid (>= 10 points per dt) plus every phase boundary;\n"
    "plan_time_us is the mean time of one planning call on this machine.\n"
    "A waypoint motion runs through the firmware's motion state machine at ticks of dt, as the\n"
    "controller runs it; its line has samples at every tick, max_abs_v/a over the ticks, max_abs_j from\n"
    "the change of acceleration per tick, waypoint_error and pass_speed (the closest tick to each\n"
    "intermediate waypoint: its distance, rad, and largest joint speed there, rad/s) and run_time_us.\n"
    "Blank lines are skipped.\n"
    "\n"
    "A line that is not a valid move gets an error on stderr and {\"error\":\"...\"} on stdout (so output\n"
    "line i still answers input line i); processing continues with the next line, or stops there with\n"
    "--stop-on-error. Exit status: 0 all moves planned, 1 some line was rejected or unreadable,\n"
    "2 bad command line.\n";

typedef struct {
    uint32_t n;
    float q0[TRAJ_MAX_JOINTS], q1[TRAJ_MAX_JOINTS];
    traj_limits lim;
    double dt, min_duration;
    tool_motion motion; /* the waypoint form: motion.count > 0 */
} tool_move;

/* ---- a small parser for one flat JSON object of numbers and arrays of numbers ---- */

typedef struct {
    const char *s;
    const char *err; /* first error, static text */
    char key[32];    /* key being parsed, for messages */
} tool_json;

static void tool_skip_ws(tool_json *j) {
    while (*j->s == ' ' || *j->s == '\t' || *j->s == '\r' || *j->s == '\n')
        j->s++;
}

static int tool_expect(tool_json *j, char c, const char *err) {
    tool_skip_ws(j);
    if (*j->s != c) {
        j->err = err;
        return 0;
    }
    j->s++;
    return 1;
}

static int tool_parse_key(tool_json *j) {
    if (!tool_expect(j, '"', "expected a quoted key"))
        return 0;
    size_t len = 0;
    while (*j->s && *j->s != '"') {
        if (*j->s == '\\' || len + 1u >= sizeof j->key) {
            j->err = "unknown key";
            return 0;
        }
        const char c = *j->s++;
        j->key[len++] = (c >= ' ' && c != 0x7f) ? c : '?'; /* the key is echoed in messages */
    }
    j->key[len] = '\0';
    if (*j->s != '"') {
        j->err = "unterminated key";
        return 0;
    }
    j->s++;
    return tool_expect(j, ':', "expected ':' after the key");
}

static int tool_parse_number(tool_json *j, double *out) {
    tool_skip_ws(j);
    const char c = *j->s;
    if (!(c == '-' || (c >= '0' && c <= '9'))) { /* also refuses strtod's nan, inf and hex */
        j->err = "expected a number";
        return 0;
    }
    char *end = NULL;
    errno = 0;
    const double v = strtod(j->s, &end);
    if (end == j->s || errno == ERANGE || !isfinite(v)) {
        j->err = "number out of range";
        return 0;
    }
    j->s = end;
    *out = v;
    return 1;
}

/* [x, ...] with 1..TRAJ_MAX_JOINTS numbers; returns the count, 0 on error. */
static uint32_t tool_parse_array(tool_json *j, float *out) {
    if (!tool_expect(j, '[', "expected an array of numbers"))
        return 0;
    uint32_t n = 0;
    for (;;) {
        double v;
        if (n >= TRAJ_MAX_JOINTS) {
            j->err = "more than 8 joints";
            return 0;
        }
        if (!tool_parse_number(j, &v))
            return 0;
        if (fabs(v) > 3.0e38) {
            j->err = "number too large for a float";
            return 0;
        }
        out[n++] = (float)v;
        tool_skip_ws(j);
        if (*j->s == ',') {
            j->s++;
            continue;
        }
        if (!tool_expect(j, ']', "expected ',' or ']' in the array"))
            return 0;
        return n;
    }
}

/* [[x, ..], ..] with 1..TOOL_MAX_WAYPOINTS rows of n numbers; returns the row count, 0 on error. */
static uint32_t tool_parse_rows(tool_json *j, float (*rows)[TRAJ_MAX_JOINTS], uint32_t *n) {
    if (!tool_expect(j, '[', "expected an array of waypoints"))
        return 0;
    for (uint32_t k = 0;; k++) {
        if (k >= TOOL_MAX_WAYPOINTS) {
            j->err = "more waypoints than the controller's queue holds (16)";
            return 0;
        }
        const uint32_t len = tool_parse_array(j, rows[k]);
        if (len == 0u)
            return 0;
        if (k > 0u && len != *n) {
            j->err = "waypoints of different lengths";
            return 0;
        }
        *n = len;
        tool_skip_ws(j);
        if (*j->s == ',') {
            j->s++;
            continue;
        }
        if (!tool_expect(j, ']', "expected ',' or ']' in the waypoints"))
            return 0;
        return k + 1u;
    }
}

enum {
    TOOL_K_Q0,
    TOOL_K_Q1,
    TOOL_K_VMAX,
    TOOL_K_AMAX,
    TOOL_K_JMAX,
    TOOL_K_DT,
    TOOL_K_MIN_DURATION,
    TOOL_K_WAYPOINTS,
    TOOL_K_TOLERANCE,
    TOOL_K_VMAX_EACH,
    TOOL_K_AMAX_EACH,
    TOOL_K_JMAX_EACH,
    TOOL_K_COUNT
};
static const char *const tool_keys[TOOL_K_COUNT] = {"q0",        "q1",        "vmax",         "amax",
                                                    "jmax",      "dt",        "min_duration", "waypoints",
                                                    "tolerance", "vmax_each", "amax_each",    "jmax_each"};
#define TOOL_EACH_KEYS ((1u << TOOL_K_VMAX_EACH) | (1u << TOOL_K_AMAX_EACH) | (1u << TOOL_K_JMAX_EACH))

/* The keys a line must have: either a move (q1) or a waypoint motion (waypoints and tolerance, at
 * least 2 waypoints), never both. 0 with the reason in j. */
static int tool_check_form(uint32_t seen, tool_json *j) {
    const int motion = (seen & (1u << TOOL_K_WAYPOINTS)) != 0u;
    const uint32_t need = (1u << TOOL_K_Q0) | (1u << TOOL_K_VMAX) | (1u << TOOL_K_AMAX) | (1u << TOOL_K_JMAX) |
                          (1u << TOOL_K_DT) | (motion ? (1u << TOOL_K_TOLERANCE) : (1u << TOOL_K_Q1));
    const uint32_t refuse =
        motion ? (1u << TOOL_K_Q1) | (1u << TOOL_K_MIN_DURATION) : (1u << TOOL_K_TOLERANCE) | TOOL_EACH_KEYS;
    j->key[0] = '\0';
    for (uint32_t k = 0; k < TOOL_K_COUNT; k++) {
        if ((need & (1u << k)) && !(seen & (1u << k))) {
            snprintf(j->key, sizeof j->key, "%s", tool_keys[k]);
            j->err = "missing";
            return 0;
        }
        if ((refuse & (1u << k)) && (seen & (1u << k))) {
            snprintf(j->key, sizeof j->key, "%s", tool_keys[k]);
            j->err = motion ? "not with waypoints" : "only with waypoints";
            return 0;
        }
    }
    return 1;
}

/* Parses one line into m; on failure returns 0 with a reason in why (static text) and the key. */
static int tool_parse_move(const char *line, tool_move *m, const char **why, char *key, size_t key_size) {
    tool_json j = {.s = line, .err = NULL, .key = ""};
    uint32_t seen = 0, counts[TOOL_K_COUNT] = {0}, each_len[3] = {0};
    float *arrays[5] = {m->q0, m->q1, m->lim.vmax, m->lim.amax, m->lim.jmax};
    m->min_duration = 0.0;
    m->motion.count = 0;
    m->motion.each_given = 0;
    int ok = tool_expect(&j, '{', "expected a JSON object");
    tool_skip_ws(&j);
    if (ok && *j.s == '}') {
        j.s++;
    } else {
        while (ok) {
            ok = tool_parse_key(&j);
            if (!ok)
                break;
            uint32_t k = 0;
            while (k < TOOL_K_COUNT && strcmp(j.key, tool_keys[k]) != 0)
                k++;
            if (k == TOOL_K_COUNT) {
                j.err = "unknown key";
                ok = 0;
                break;
            }
            if (seen & (1u << k)) {
                j.err = "key given twice";
                ok = 0;
                break;
            }
            seen |= 1u << k;
            if (k < 5u) {
                counts[k] = tool_parse_array(&j, arrays[k]);
                ok = counts[k] > 0u;
            } else if (k == TOOL_K_WAYPOINTS) {
                m->motion.count = tool_parse_rows(&j, m->motion.waypoint, &counts[k]);
                ok = m->motion.count > 0u;
            } else if (k >= TOOL_K_VMAX_EACH) {
                tool_motion *mo = &m->motion;
                counts[k] = tool_parse_rows(&j, mo->each[k - TOOL_K_VMAX_EACH], &each_len[k - TOOL_K_VMAX_EACH]);
                mo->each_given |= 1u << (k - TOOL_K_VMAX_EACH);
                ok = counts[k] > 0u;
            } else if (k == TOOL_K_TOLERANCE) {
                ok = tool_parse_number(&j, &m->motion.tolerance);
            } else {
                ok = tool_parse_number(&j, k == TOOL_K_DT ? &m->dt : &m->min_duration);
            }
            if (!ok)
                break;
            tool_skip_ws(&j);
            if (*j.s == ',') {
                j.s++;
                continue;
            }
            ok = tool_expect(&j, '}', "expected ',' or '}'");
            break;
        }
    }
    if (ok) {
        tool_skip_ws(&j);
        if (*j.s != '\0') {
            j.key[0] = '\0';
            j.err = "text after the object";
            ok = 0;
        }
    }
    j.key[sizeof j.key - 1u] = '\0';
    if (ok) {
        ok = tool_check_form(seen, &j);
    }
    if (ok) {
        m->n = counts[0];
        if (m->motion.count > 0u) {
            counts[TOOL_K_Q1] = counts[TOOL_K_WAYPOINTS];
        }
        for (uint32_t k = 1; k < 5u && ok; k++) {
            if (counts[k] != m->n) {
                snprintf(j.key, sizeof j.key, "%s", tool_keys[k]);
                j.err = "array length differs from q0";
                ok = 0;
            }
        }
        for (uint32_t k = TOOL_K_VMAX_EACH; k < TOOL_K_COUNT && ok; k++) {
            if ((seen & (1u << k)) && (counts[k] != m->motion.count || each_len[k - TOOL_K_VMAX_EACH] != m->n)) {
                snprintf(j.key, sizeof j.key, "%s", tool_keys[k]);
                j.err = "needs one row per waypoint, each as long as q0";
                ok = 0;
            }
        }
    }
    if (ok && !(m->dt > 0.0)) {
        snprintf(j.key, sizeof j.key, "dt");
        j.err = "must be > 0";
        ok = 0;
    }
    if (ok && m->min_duration < 0.0) {
        snprintf(j.key, sizeof j.key, "min_duration");
        j.err = "must be >= 0";
        ok = 0;
    }
    *why = j.err;
    snprintf(key, key_size, "%s", j.key);
    m->lim.n = (uint8_t)m->n;
    return ok;
}

/* ---- output ---- */

static double tool_now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

static void tool_track_max(const traj_plan *plan, float t, float *mv, float *ma, float *mj) {
    float v[TRAJ_MAX_JOINTS], a[TRAJ_MAX_JOINTS], j[TRAJ_MAX_JOINTS];
    traj_eval(plan, t, NULL, v, a);
    traj_eval_jerk(plan, t, j);
    for (uint32_t i = 0; i < plan->n; i++) {
        mv[i] = fmaxf(mv[i], fabsf(v[i]));
        ma[i] = fmaxf(ma[i], fabsf(a[i]));
        mj[i] = fmaxf(mj[i], fabsf(j[i]));
    }
}

static void tool_print_array(const char *name, const float *x, uint32_t n) {
    printf(",\"%s\":[", name);
    for (uint32_t i = 0; i < n; i++)
        printf(i ? ",%.9g" : "%.9g", (double)x[i]);
    putchar(']');
}

static void tool_print_samples(const traj_plan *plan, double dt) {
    const double T = plan->duration;
    const double steps = floor(T / dt);
    float q[TRAJ_MAX_JOINTS];
    fputs(",\"samples\":[", stdout);
    for (double k = 0.0; k <= steps + 1.0; k += 1.0) {
        double t = k * dt;
        if (t > T || k > steps)
            t = T;
        const float tf = (float)t;
        traj_eval(plan, tf, q, NULL, NULL);
        printf(k > 0.0 ? ",[%.9g" : "[%.9g", (double)tf);
        for (uint32_t i = 0; i < plan->n; i++)
            printf(",%.9g", (double)q[i]);
        putchar(']');
        if (t >= T)
            break;
    }
    putchar(']');
}

static void tool_print_plan(const traj_plan *plan, double dt, double plan_us) {
    float mv[TRAJ_MAX_JOINTS] = {0}, ma[TRAJ_MAX_JOINTS] = {0}, mj[TRAJ_MAX_JOINTS] = {0};
    const float T = plan->duration;
    double nf = ceil(10.0 * (double)T / dt);
    if (nf < TOOL_FINE_MIN)
        nf = TOOL_FINE_MIN;
    if (nf > TOOL_FINE_MAX)
        nf = TOOL_FINE_MAX;
    for (double k = 0.0; k <= nf; k += 1.0)
        tool_track_max(plan, (float)((double)T * k / nf), mv, ma, mj);
    for (uint32_t i = 0; i < plan->n; i++) {
        const traj_profile *p = &plan->joint[i];
        for (uint32_t k = 0; k < TRAJ_PHASES; k++) {
            tool_track_max(plan, p->ts[k], mv, ma, mj);
            tool_track_max(plan, p->ts[k] + 0.5f * p->t[k], mv, ma, mj);
        }
    }
    printf("{\"duration\":%.9g", (double)T);
    tool_print_samples(plan, dt);
    tool_print_array("max_abs_v", mv, plan->n);
    tool_print_array("max_abs_a", ma, plan->n);
    tool_print_array("max_abs_j", mj, plan->n);
    printf(",\"plan_time_us\":%.4g}\n", plan_us);
}

static const char *tool_err_name(brace_err e) {
    switch (e) {
        case BRACE_ERR_BAD_ARG:
            return "a limit is not > 0 or a value is not finite";
        case BRACE_ERR_RANGE:
            return "the duration would not fit a float";
        default:
            return "planning failed";
    }
}

/* The waypoint form's motion from the parsed line; 0 with the reason when it is not one. */
static int tool_motion_of(tool_move *m, char *what, size_t size) {
    tool_motion *mo = &m->motion;
    if (mo->count < 2u) {
        snprintf(what, size, "key 'waypoints': a waypoint motion has at least 2 waypoints");
        return 0;
    }
    for (uint32_t i = 0; i < m->n; i++) {
        if (!(m->lim.vmax[i] > 0.0f) || !(m->lim.amax[i] > 0.0f) || !(m->lim.jmax[i] > 0.0f)) {
            snprintf(what, size, "%s", tool_err_name(BRACE_ERR_BAD_ARG));
            return 0;
        }
    }
    for (uint32_t e = 0; e < 3u; e++) {
        for (uint32_t k = 0; (mo->each_given & (1u << e)) && k < mo->count; k++) {
            for (uint32_t i = 0; i < m->n; i++) {
                if (!(mo->each[e][k][i] > 0.0f) || !isfinite(mo->each[e][k][i])) {
                    snprintf(what, size, "key '%s': every limit must be > 0", tool_keys[TOOL_K_VMAX_EACH + e]);
                    return 0;
                }
            }
        }
    }
    mo->n = m->n;
    memcpy(mo->q0, m->q0, sizeof mo->q0);
    mo->lim = m->lim;
    mo->dt = m->dt;
    return 1;
}

/* Handles one input line; returns 1 when a plan was printed, 0 when the line was rejected. */
static int tool_handle_line(const char *line, unsigned long lineno) {
    tool_move m;
    const char *why = NULL;
    char key[32];
    char what[160];
    what[0] = '\0';
    if (!tool_parse_move(line, &m, &why, key, sizeof key)) {
        snprintf(what, sizeof what, "%s%s%s%s", key[0] ? "key '" : "", key, key[0] ? "': " : "", why);
    } else if (m.motion.count > 0u) {
        if (tool_motion_of(&m, what, sizeof what) && tool_run_motion(&m.motion, TOOL_MAX_SAMPLES, what, sizeof what)) {
            fflush(stdout);
            return 1;
        }
    } else {
        traj_plan plan;
        const double t0 = tool_now_us();
        brace_err err = BRACE_OK;
        for (uint32_t r = 0; r < TOOL_TIMING_REPS && err == BRACE_OK; r++) {
            err = traj_plan_rest_to_rest(&m.lim, m.q0, m.q1, (float)m.min_duration, &plan);
        }
        const double plan_us = (tool_now_us() - t0) / TOOL_TIMING_REPS;
        if (err != BRACE_OK) {
            snprintf(what, sizeof what, "%s", tool_err_name(err));
        } else if ((double)plan.duration / m.dt > TOOL_MAX_SAMPLES) {
            snprintf(what, sizeof what, "dt too small: more than %.0f samples", TOOL_MAX_SAMPLES);
        } else {
            tool_print_plan(&plan, m.dt, plan_us);
            fflush(stdout);
            return 1;
        }
    }
    fprintf(stderr, "brace: error: line %lu: move rejected (%s); see brace-traj --help for the input format\n", lineno,
            what);
    printf("{\"error\":\"line %lu: %s\"}\n", lineno, what); /* what never holds quotes from the input */
    fflush(stdout);
    return 0;
}

int main(int argc, char **argv) {
    int stop_on_error = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(tool_usage, stdout);
            return 0;
        }
        if (strcmp(argv[i], "--stop-on-error") == 0) {
            stop_on_error = 1;
            continue;
        }
        fprintf(stderr, "brace: error: unknown option %s (brace-traj reads moves from stdin); run brace-traj --help\n",
                argv[i]);
        return 2;
    }
    char *line = NULL;
    size_t cap = 0;
    unsigned long lineno = 0;
    int failed = 0;
    ssize_t len;
    while ((len = getline(&line, &cap, stdin)) >= 0) {
        lineno++;
        if (strspn(line, " \t\r\n") == (size_t)len)
            continue;
        if (strlen(line) != (size_t)len) {
            fprintf(stderr, "brace: error: line %lu: move rejected (NUL byte in the line); send JSON text\n", lineno);
            printf("{\"error\":\"line %lu: NUL byte\"}\n", lineno);
            failed = 1;
        } else if (!tool_handle_line(line, lineno)) {
            failed = 1;
        }
        if (failed && stop_on_error)
            break;
    }
    if (ferror(stdin)) {
        fprintf(stderr, "brace: error: cannot read stdin (%s); check the input pipe\n", strerror(errno));
        failed = 1;
    }
    free(line);
    return failed ? 1 : 0;
}
