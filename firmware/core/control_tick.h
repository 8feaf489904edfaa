/* The control tick: advance the motion, one SYNC_WRITE of goal position and moving speed for all
 * joints, the round of feedback READs (feedback.h), the host watchdog, telemetry. A tick that
 * starts late is counted as an overrun. Faults it finds are raised here (faults.h). */
#ifndef CONTROL_TICK_H
#define CONTROL_TICK_H
#include <stdint.h>
#include "controller.h"

/* One tick; missed: ticks that passed since the last one was taken (overruns). */
void control_tick_run(controller *c, uint32_t missed);
/* The feedback READs in flight, never waiting: take an answer that has arrived, end a READ whose
 * deadline passed, start the next READ while the tick's bus budget lasts. Call it from every
 * main-loop iteration (control_tick_run calls it too). */
void control_tick_service_bus(controller *c);
/* The status datagram (telemetry); it stays in c->host.scratch for a reliable copy. */
void control_tick_send_status(controller *c);

#endif
