/* brace-traj's waypoint form: a motion through waypoints run by the firmware's own motion state
 * machine (core/motion.c), tick by tick, as the controller runs it. */
#ifndef TOOL_TRAJ_MOTION_H
#define TOOL_TRAJ_MOTION_H
#include <stddef.h>
#include <stdint.h>

#include "seg_queue.h"
#include "traj.h"

#define TOOL_MAX_WAYPOINTS SEG_QUEUE_CAPACITY

typedef struct {
    uint32_t n, count; /* joints, waypoints */
    float q0[TRAJ_MAX_JOINTS];
    float waypoint[TOOL_MAX_WAYPOINTS][TRAJ_MAX_JOINTS];
    traj_limits lim;
    /* Optional per-waypoint limits (vmax, amax, jmax rows), as a host sends each segment's own;
     * bit k of each_given says row set k was given, else the segment uses lim. */
    float each[3][TOOL_MAX_WAYPOINTS][TRAJ_MAX_JOINTS];
    uint32_t each_given;
    double tolerance, dt;
} tool_motion;

/* Queue the motion, run it at ticks of dt until it rests and print its JSON line. 0 with a reason in
 * what (no quotes from the input) when the controller refuses it or it does not end. */
int tool_run_motion(const tool_motion *mo, double max_samples, char *what, size_t what_size);

#endif
