// braced: the host daemon. Parses the command line, installs SIGINT/SIGTERM handlers, runs the bridge.
// Exit codes: 0 clean shutdown, 1 runtime error (no controller, firmware mismatch, LCM), 2 usage error.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "brace/daemon.hpp"
#include "brace/link.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
volatile int g_stop_flag = 0;

void on_signal(int) {
    g_stop = 1;
    g_stop_flag = 1;
}

const char *const kUsage =
    "usage: braced --port PATH [--lcm-url URL] [--arm ARM.yaml] [--state-hz N] [--connect-timeout S]\n"
    "              [--ledger FILE|none] [--link-fragment N] [--watchdog-ms N]\n"
    "\n"
    "Bridges LCM and the arm controller's serial link (protocol/LINK.md).\n"
    "  --port PATH          controller link: a tty, USB-serial adapter (/dev/brace-controller) or pty\n"
    "  --lcm-url URL        LCM provider (default: $LCM_DEFAULT_URL, else LCM's udpm default)\n"
    "  --arm ARM.yaml       joint configuration to upload (default: keep the controller's)\n"
    "  --state-hz N         BRACE_ARM_STATE rate, 1..1000 (default 100)\n"
    "  --connect-timeout S  how long to wait for the controller at start-up (default 5)\n"
    "  --ledger FILE|none   accepted plan ids, kept so a restarted braced never runs a plan id twice\n"
    "                       (default: $STATE_DIRECTORY/plan_ledger under systemd, else none: memory)\n"
    "  --link-fragment N    payload bytes per link frame braced sends, 16..320 (default 16; LINK.md\n"
    "                       'Messages and fragments': small frames survive a noisy line, large ones cost\n"
    "                       less framing)\n"
    "  --watchdog-ms N      replace the arm file's control.watchdog_ms, 50..10000 (needs --arm); for an\n"
    "                       emulated controller on a host that can stall for hundreds of ms\n"
    "                       (docs/emulation.md, 'Timing in emulation'); keep the arm file's value on a\n"
    "                       real arm\n"
    "\n"
    "Subscribes BRACE_PLAN (plan_t) and BRACE_COMMAND (command_t); publishes BRACE_ARM_STATE,\n"
    "BRACE_PLAN_STATUS, BRACE_FAULT and BRACE_LINK_STATS. SIGINT/SIGTERM stop the arm and exit 0.\n";

int usage_error(const std::string &what) {
    std::fprintf(stderr, "brace: error: %s; see braced --help\n", what.c_str());
    return 2;
}

bool parse_number(const char *text, double lo, double hi, double *out) {
    char *end = nullptr;
    const double v = std::strtod(text, &end);
    if (end == text || *end != '\0' || !(v >= lo && v <= hi)) {
        return false;
    }
    *out = v;
    return true;
}

// What the command line gives, before the arm file is read.
struct CommandLine {
    brace::daemon::Options opt;
    bool ledger_given = false;
    double watchdog_ms = 0.0; // 0: the arm file's
};

// One "--name value" pair into cl; 0, or the usage error's exit code.
int apply_option(const std::string &a, const char *value, CommandLine &cl) {
    brace::daemon::Options &opt = cl.opt;
    if (a == "--port") {
        opt.port = value;
    } else if (a == "--lcm-url") {
        opt.lcm_url = value;
    } else if (a == "--arm") {
        opt.arm_path = value;
    } else if (a == "--ledger") {
        opt.ledger_path = std::string(value) == "none" ? "" : value;
        cl.ledger_given = true;
    } else if (a == "--state-hz") {
        if (!parse_number(value, 1.0, 1000.0, &opt.state_hz)) {
            return usage_error(std::string("--state-hz ") + value + " (must be a number in 1..1000)");
        }
    } else if (a == "--connect-timeout") {
        if (!parse_number(value, 0.1, 3600.0, &opt.connect_timeout_s)) {
            return usage_error(std::string("--connect-timeout ") + value + " (must be seconds in 0.1..3600)");
        }
    } else if (a == "--link-fragment") {
        double n = 0.0;
        if (!parse_number(value, LINK_FRAGMENT_MIN, LINK_MAX_PAYLOAD, &n) ||
            n != static_cast<double>(static_cast<size_t>(n))) {
            return usage_error(std::string("--link-fragment ") + value + " (must be an integer in " +
                               std::to_string(LINK_FRAGMENT_MIN) + ".." + std::to_string(LINK_MAX_PAYLOAD) + ")");
        }
        opt.link_fragment = static_cast<size_t>(n);
    } else if (a == "--watchdog-ms") {
        if (!parse_number(value, 50.0, 10000.0, &cl.watchdog_ms) ||
            cl.watchdog_ms != static_cast<double>(static_cast<int>(cl.watchdog_ms))) {
            return usage_error(std::string("--watchdog-ms ") + value + " (must be an integer in 50..10000)");
        }
    } else {
        return usage_error("unknown option " + a);
    }
    return 0;
}

// The options that depend on each other or on the environment; 0, or the usage error's exit code.
int complete_options(CommandLine &cl) {
    brace::daemon::Options &opt = cl.opt;
    if (opt.port.empty()) {
        return usage_error("--port is required (the controller's serial device)");
    }
    // systemd's StateDirectory= (host/daemon/braced.service) names where state survives restarts.
    if (const char *state = std::getenv("STATE_DIRECTORY"); !cl.ledger_given && state != nullptr && *state != '\0') {
        opt.ledger_path = std::string(state) + "/plan_ledger";
    }
    if (cl.watchdog_ms > 0 && opt.arm_path.empty()) {
        return usage_error("--watchdog-ms needs --arm (it replaces a value of the arm file's configuration)");
    }
    return 0;
}

// The --arm file into cl.opt.arm; false (after the error line) when it is bad.
bool load_arm(CommandLine &cl) {
    const auto arm = brace::arm::load_arm_file(cl.opt.arm_path);
    if (!arm) {
        std::fprintf(stderr, "brace: error: bad arm file (%s); fix it or leave out --arm\n", arm.error.c_str());
        return false;
    }
    cl.opt.arm = *arm;
    if (cl.watchdog_ms > 0) {
        cl.opt.arm->control.watchdog_ms = static_cast<int>(cl.watchdog_ms);
    }
    return true;
}

void install_signal_handlers() {
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);
}

} // namespace

int main(int argc, char **argv) {
    CommandLine cl;
    for (int i = 1; i < argc; i++) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            return usage_error("unknown option or missing value: " + a);
        }
        if (const int rc = apply_option(a, argv[++i], cl); rc != 0) {
            return rc;
        }
    }
    if (const int rc = complete_options(cl); rc != 0) {
        return rc;
    }
    if (!cl.opt.arm_path.empty() && !load_arm(cl)) {
        return 1;
    }
    install_signal_handlers();
    return brace::daemon::run_daemon(cl.opt, &g_stop_flag);
}
