/* The arm controller: boot scan and servo set-up, the host's requests and their answers, and the
 * main loop that runs the control tick. Its state is grouped by the module that owns each part:
 *   motion    motion.c        state machine, segment queue, plan, goals, faults
 *   feedback  feedback.c      what the servos report, the tick's non-blocking READs
 *   host      controller.c    the link session, the outbox (outbox.c), what the hello announces
 *   tick      control_tick.c  the tick's period and counters
 * Calls go one way: controller.c -> control_tick.c -> feedback.c; both -> faults.c -> motion.c and
 * outbox.c; the host's requests also drive motion.c. The app owns the only instance; hardware only
 * through hal.h. */
#ifndef CONTROLLER_H
#define CONTROLLER_H
#include <stdbool.h>
#include <stdint.h>
#include "ax12_bus.h"
#include "brace_err.h"
#include "feedback.h"
#include "joint_config.h"
#include "link_session.h"
#include "motion.h"
#include "outbox.h"

#define BRACE_FW_VERSION       ((0u << 16) | (1u << 8) | 0u) /* 0.1.0 */
#define CONTROLLER_RTO_US      20000u
#define CONTROLLER_BUS_RETRIES 1u

/* The host side: link, reliable output, what the hello announces. */
typedef struct {
    link_session link;
    outbox outbox;
    link_message scratch;     /* the status being sent */
    bool session;             /* a host hello arrived since boot */
    bool watchdog_tripped;    /* the host went silent: its fault is raised once per silence */
    int16_t protocol_version; /* what the hello announces (tests may change it) */
    uint32_t boot_id;
} controller_host;

typedef struct {
    uint32_t period_us;
    uint32_t count;                   /* ticks since boot */
    uint32_t overruns;                /* ticks that started a period or more late */
    uint32_t cycles_max, cycles_last; /* a tick's compute cost, CPU cycles */
    uint32_t accept_cycles_max;       /* the slowest segment acceptance (link handler), CPU cycles */
    uint32_t telemetry_every, telemetry_count;
} controller_ticks;

/* A paired joint's second servo: driven with its joint, or let go after the pair disagreed. */
typedef enum { PAIR_HELD = 0, PAIR_RELEASE_PENDING = 1, PAIR_RELEASED = 2 } pair_release_state;

typedef struct {
    joint_config cfg;
    ax12_bus bus;
    bool torque_on;
    uint8_t pair_release[JOINTS_MAX]; /* pair_release_state; PAIR_HELD after CLEAR_FAULTS */
    motion motion;
    feedback feedback;
    controller_host host;
    controller_ticks tick;
} controller;

/* Default configuration, bus scan (PING every configured ID), servo set-up, tick start.
 * Call after hal_init. */
void controller_init(controller *c, uint32_t boot_id, feedback_mode mode);
/* One main-loop iteration: link input, timers, the control tick when due, link output. */
void controller_step(controller *c);

#endif
