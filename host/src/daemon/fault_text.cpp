// Operator texts: controller faults (what, which servo, the fix), refused requests, ack codes.
#include <cstdio>

#include "brace/daemon.hpp"

namespace brace::daemon {
namespace {

// AX-12 error byte, bits 0..6 (e-Manual, status packet).
const char *const kServoErrors[] = {"input voltage", "angle limit", "overheating", "range",
                                    "checksum",      "overload",    "instruction"};
const char *const kServoFixes[] = {
    "check the servo supply voltage (9-12 V)",
    "the goal is outside the servo's angle limits: check the arm file's min/max_position",
    "let the servo cool down and lower the load",
    "a command was out of range: check the plan's limits",
    "bus noise: check the servo cable and connectors",
    "remove the obstruction or reduce the load",
    "the controller sent an invalid instruction: report it with the firmware version",
};

std::string joint_text(int joint, int servo_id, const std::vector<std::string> &names) {
    if (joint < 0) {
        return "";
    }
    std::string name = joint < static_cast<int>(names.size()) ? names[joint] : "j" + std::to_string(joint);
    return " on servo " + std::to_string(servo_id) + " (joint " + std::to_string(joint) + " '" + name + "')";
}

int first_bit(int bits) {
    for (int i = 0; i < 7; i++) {
        if (bits & (1 << i)) {
            return i;
        }
    }
    return -1;
}

} // namespace

std::string ack_code_name(int code) {
    static const char *const names[] = {"OK",           "QUEUE_FULL",     "JOINT_LIMIT", "FAULTED",    "BAD_MESSAGE",
                                        "UNKNOWN_TYPE", "NOT_CONFIGURED", "BAD_STATE",   "BAD_LIMITS", "DUPLICATE"};
    return code >= 0 && code < 10 ? names[code] : "code " + std::to_string(code);
}

std::string servo_error_names(int bits) {
    std::string out;
    for (int i = 0; i < 7; i++) {
        if (bits & (1 << i)) {
            out += (out.empty() ? "" : ",") + std::string(kServoErrors[i]);
        }
    }
    return out.empty() ? "none" : out;
}

std::string describe_fault(int32_t fault, int joint, int servo_id, int error_bits, int32_t detail,
                           const std::vector<std::string> &joint_names) {
    const std::string where = joint_text(joint, servo_id, joint_names);
    const std::string clear = "; then send BRACE_COMMAND CLEAR_FAULTS";
    switch (fault) {
        case BRACE_CONTROLLER_STATUS_T_FAULT_WATCHDOG:
            // detail: the configured watchdog time (a fault message); < 0: unknown (from a status)
            return "watchdog: the controller heard nothing from the host for " +
                   (detail >= 0 ? std::to_string(detail) + " ms" : std::string("longer than its watchdog time")) +
                   " and stopped the arm; check the link and that braced is running (an emulated controller on a "
                   "host that stalls needs braced --watchdog-ms)" +
                   clear;
        case BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_ALARM: {
            const int b = first_bit(error_bits);
            return "servo alarm" + where + ": " + servo_error_names(error_bits) + "; " +
                   (b >= 0 ? kServoFixes[b] : "check the servo") + clear;
        }
        case BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING:
            return "servo missing" + where + ": it does not answer on the bus; check its cable, power and ID" + clear;
        case BRACE_CONTROLLER_STATUS_T_FAULT_BUS_TIMEOUT:
            return "bus timeouts" + where +
                   (detail >= 0 ? " (" + std::to_string(detail) + " in a row)" : std::string()) +
                   "; check the bus wiring and the servo's baud rate" + clear;
        case BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP:
            return "emergency stop: the arm holds still; when it is safe" + clear.substr(1);
        case BRACE_CONTROLLER_STATUS_T_FAULT_LIMIT:
            return "a segment could not be planned within the joint limits" + where +
                   "; check the plan against the arm file" + clear;
        case BRACE_CONTROLLER_STATUS_T_FAULT_TICK_OVERRUN:
            return "control tick overrun: the bus cannot keep up with control_hz; lower control_hz in the arm file" +
                   clear;
        default:
            return "controller fault " + std::to_string(fault) + where + clear;
    }
}

std::string describe_status_faults(const brace_controller_status_t &st, const std::vector<std::string> &joint_names,
                                   const std::vector<int> &servo_ids) {
    for (int bit = 0; bit < 7; bit++) {
        const int32_t f = 1 << bit;
        if (st.faults & f) {
            const int j = st.fault_joint;
            const int id = j >= 0 && j < static_cast<int>(servo_ids.size()) ? servo_ids[j] : 0;
            return "controller fault: " + describe_fault(f, j, id, st.fault_error_bits, -1, joint_names);
        }
    }
    return "controller fault";
}

std::string describe_refusal(const brace_link_ack_t &ack, int index, int count,
                             const std::vector<std::string> &joint_names) {
    std::string out = "controller refused segment " + std::to_string(index + 1) + " of " + std::to_string(count) +
                      ": " + ack_code_name(ack.code);
    if (ack.joint >= 0) {
        char value[32];
        std::snprintf(value, sizeof(value), "%.4g", static_cast<double>(ack.value));
        const std::string name =
            ack.joint < static_cast<int>(joint_names.size()) ? " '" + joint_names[ack.joint] + "'" : "";
        out += " (joint " + std::to_string(ack.joint) + name + ", value " + value + ")";
    }
    return out;
}

} // namespace brace::daemon
