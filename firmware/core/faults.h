/* Raising a controller fault, whoever finds it (the tick, a command, the boot scan): the motion
 * state machine stops into FAULT (motion_fault) and the host is told once, by a controller_fault_t
 * through the outbox; the status keeps showing the fault until CLEAR_FAULTS. */
#ifndef FAULTS_H
#define FAULTS_H
#include <stdint.h>
#include "controller.h"

/* fault: one BRACE_CONTROLLER_STATUS_T_FAULT_* bit; joint -1 if it concerns none; bits: that
 * servo's AX-12 error byte; detail: fault-specific (controller_fault_t.detail). */
void faults_raise(controller *c, int32_t fault, int8_t joint, uint8_t bits, int32_t detail);

#endif
