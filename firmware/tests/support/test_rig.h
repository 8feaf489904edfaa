/* The controller under test: 5 factory AX-12s behind the fake bus, and a host link session wired
 * to the controller's link UART. Shared by the controller unit tests and the controller fuzz target. */
#ifndef TEST_RIG_H
#define TEST_RIG_H
#include <stdint.h>

#include "controller.h"
#include "link_session.h"

/* Reset the fake HAL and the servos, boot the controller, and send the host's hello (the caller
 * steps until the answer arrives). */
void test_rig_start(controller *ctl, link_session *host, uint32_t boot_id);
/* The same on a bus whose HAL reports bus_latency_us of reply latency (an emulated bus). */
void test_rig_start_bus(controller *ctl, link_session *host, uint32_t boot_id, uint32_t bus_latency_us);

/* One controller main-loop iteration, then move the bytes both ways: controller -> host session
 * (events to fn), host session -> controller. */
void test_rig_step(controller *ctl, link_session *host, link_event_fn fn, void *ctx);

#endif
