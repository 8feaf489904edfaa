/* Raising a controller fault (see faults.h). */
#include "faults.h"

#include <string.h>

#include "hal.h"

void faults_raise(controller *c, int32_t fault, int8_t joint, uint8_t bits, int32_t detail) {
    const joint_config *cfg = &c->cfg;
    if (!motion_fault(&c->motion, cfg, c->feedback.position, fault, joint, bits)) {
        return; /* already reported; the status keeps showing it */
    }
    link_message m;
    memset(&m, 0, sizeof(m));
    m.fault.utime = (int64_t)hal_micros();
    m.fault.fault = fault;
    m.fault.joint = joint;
    m.fault.servo_id = (joint >= 0 && (uint8_t)joint < cfg->n) ? cfg->id[joint] : 0;
    m.fault.error_bits = bits;
    m.fault.detail = detail;
    outbox_put(&c->host.outbox, LINK_TYPE_FAULT, &m);
}
