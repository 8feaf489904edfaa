/* brace firmware entry point: the same wiring for the STM32F405 and the native emulated controller.
 * The only global state of the firmware lives here. */
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#include "controller.h"
#include "hal.h"

#define MAX_ARGS 32

static controller the_controller;

typedef struct {
    feedback_mode feedback;
    int announce_protocol; /* -1: the real one */
} app_options;

static int parse_uint(const char *s) {
    int v = 0;
    for (; *s >= '0' && *s <= '9'; s++) {
        v = v * 10 + (*s - '0');
    }
    return v;
}

/* Takes the application's options out of argv (the native build's command line; the STM32 gets
 * argc = 0) and leaves the rest, for hal_init, in hal_argv. */
static int take_app_options(int argc, char **argv, app_options *opt, char **hal_argv) {
    int n = 0;
    opt->feedback = FEEDBACK_PER_TICK;
    opt->announce_protocol = -1;
    for (int i = 0; i < argc && n < MAX_ARGS - 1; i++) {
        if (strcmp(argv[i], "--feedback=fill") == 0) {
            opt->feedback = FEEDBACK_FILL;
        } else if (strcmp(argv[i], "--feedback=tick") == 0) {
            opt->feedback = FEEDBACK_PER_TICK;
        } else if (strcmp(argv[i], "--announce-protocol") == 0 && i + 1 < argc) {
            opt->announce_protocol = parse_uint(argv[++i]); /* test hook: claim another version */
        } else {
            hal_argv[n++] = argv[i];
        }
    }
    hal_argv[n] = NULL;
    return n;
}

int main(int argc, char **argv) {
    char *hal_argv[MAX_ARGS];
    app_options opt;
    int hal_argc = take_app_options(argc, argv, &opt, hal_argv);
    if (hal_init(hal_argc, hal_argv) != BRACE_OK) {
        return 1;
    }
    hal_led(true);
    controller_init(&the_controller, hal_boot_id(), opt.feedback);
    if (opt.announce_protocol >= 0) {
        the_controller.host.protocol_version = (int16_t)opt.announce_protocol;
    }
    while (!hal_should_exit()) {
        controller_step(&the_controller);
    }
    return 0;
}
