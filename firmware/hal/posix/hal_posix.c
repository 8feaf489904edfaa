/* hal.h for the native emulated controller: the host link and the AX-12 bus on ptys, serial
 * devices or Unix sockets; time from CLOCK_MONOTONIC; the control tick from that clock. */
#define _GNU_SOURCE
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "hal.h"
#include "posix_port.h"

#define ECHO_GRACE_US      2000u
#define BUS_WRITE_SLACK_US 2000u

static posix_port link_port = {-1, -1, ""};
static posix_port bus_port = {-1, -1, ""};
static struct timespec t0;
static uint32_t bus_baud = 1000000u;
/* The simulator is a process the OS schedules (on a shared virtual machine it can be descheduled for
 * 100-250 ms): how late a reply may be and still count. The tick never waits for it. */
static uint32_t bus_latency_us = 150000u;
static uint16_t watchdog_default_ms = 1000u; /* see hal_watchdog_default_ms in hal.h */
static int bus_echo;                         /* the bus echoes our own bytes (single-wire UART): discard them */
static uint64_t tick_period_us;
static uint64_t next_tick_us;
static volatile sig_atomic_t exit_requested;

static void on_signal(int sig) {
    (void)sig;
    exit_requested = 1;
}

static void usage(FILE *out) {
    fprintf(out, "usage: brace-fw-emu --bus PORT [--link PORT] [--bus-baud N] [--bus-latency-us N] [--bus-echo]\n"
                 "                    [--watchdog-ms N] [--feedback=tick|fill] [--announce-protocol N]\n"
                 "\n"
                 "The brace arm controller firmware, built as a native process.\n"
                 "\n"
                 "  --link PORT    host link: 'pty' (default: create one and print LINK=<path> on stdout),\n"
                 "                 a tty or pty device path, or unix:/path (connect to a listening socket)\n"
                 "  --bus PORT     AX-12 bus, same forms (e.g. the BUS= path printed by brace-ax12sim --pty)\n"
                 "  --bus-baud N   bus bit rate used for reply timeouts (default 1000000)\n"
                 "  --bus-latency-us N  extra time a reply may take beyond the wire and still count (default\n"
                 "                 150000: the simulator is a process; a real bus needs 0). The control tick\n"
                 "                 never waits for it: a READ still unanswered when the next tick needs the\n"
                 "                 bus is a missed reply; a servo is missing after 3 misses in a row spanning\n"
                 "                 3 reply deadlines (each including this allowance)\n"
                 "  --bus-echo     the bus echoes what we send (single-wire half duplex): discard it\n"
                 "  --watchdog-ms N  the watchdog until a host configures one, 50..10000 (default 1000; the\n"
                 "                 board's is 200: an emulator's host may stall for hundreds of ms)\n"
                 "  --feedback=M   tick: one READ per servo per control tick (default);\n"
                 "                 fill: READ round-robin while the tick's bus budget lasts\n"
                 "  --announce-protocol N  claim link protocol N in the hello (tests of the version check)\n");
}

static uint64_t now_us(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)(t.tv_sec - t0.tv_sec) * 1000000u + (uint64_t)((t.tv_nsec - t0.tv_nsec) / 1000);
}

brace_err hal_init(int argc, char **argv) {
    clock_gettime(CLOCK_MONOTONIC, &t0);
    const char *link_spec = "pty";
    const char *bus_spec = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            exit(0);
        } else if (strcmp(a, "--link") == 0 && i + 1 < argc) {
            link_spec = argv[++i];
        } else if (strcmp(a, "--bus") == 0 && i + 1 < argc) {
            bus_spec = argv[++i];
        } else if (strcmp(a, "--bus-baud") == 0 && i + 1 < argc) {
            bus_baud = (uint32_t)strtoul(argv[++i], NULL, 10);
        } else if (strcmp(a, "--bus-latency-us") == 0 && i + 1 < argc) {
            bus_latency_us = (uint32_t)strtoul(argv[++i], NULL, 10);
        } else if (strcmp(a, "--watchdog-ms") == 0 && i + 1 < argc) {
            unsigned long ms = strtoul(argv[++i], NULL, 10);
            if (ms < 50u || ms > 10000u) {
                fprintf(stderr, "brace-fw-emu: error: --watchdog-ms %s out of range (50..10000)\n", argv[i]);
                exit(2);
            }
            watchdog_default_ms = (uint16_t)ms;
        } else if (strcmp(a, "--bus-echo") == 0) {
            bus_echo = 1;
        } else {
            fprintf(stderr,
                    "brace-fw-emu: error: unknown option '%s' (not an option of the emulated controller); "
                    "see brace-fw-emu --help\n",
                    a);
            exit(2);
        }
    }
    if (bus_spec == NULL) {
        fprintf(stderr, "brace-fw-emu: error: no AX-12 bus given (--bus is required); start brace-ax12sim --pty "
                        "and pass its BUS= path, or use brace-emu which does both\n");
        exit(2);
    }
    if (bus_baud < 9600u || bus_baud > 4500000u) {
        fprintf(stderr, "brace-fw-emu: error: --bus-baud %u out of range (9600..4500000)\n", bus_baud);
        exit(2);
    }
    char err[300];
    if (posix_port_open(&bus_port, bus_spec, bus_baud, err, sizeof(err)) != 0) {
        fprintf(stderr, "brace-fw-emu: error: AX-12 bus: %s; check the --bus path (is brace-ax12sim running?)\n", err);
        return BRACE_ERR_IO;
    }
    if (posix_port_open(&link_port, link_spec, 1000000u, err, sizeof(err)) != 0) {
        fprintf(stderr, "brace-fw-emu: error: host link: %s; check the --link path\n", err);
        return BRACE_ERR_IO;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);
    printf("LINK=%s\n", link_port.name);
    fflush(stdout);
    return BRACE_OK;
}

uint64_t hal_micros(void) {
    return now_us();
}

uint32_t hal_cycles(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint32_t)((uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec);
}
uint32_t hal_cycles_per_us(void) {
    return 1000u;
} /* "cycles" are nanoseconds here */

static size_t read_nonblocking(int fd, uint8_t *buf, size_t max) {
    if (fd < 0) {
        return 0;
    }
    ssize_t n = read(fd, buf, max);
    return n > 0 ? (size_t)n : 0u; /* EAGAIN, EIO (no peer yet): nothing */
}

size_t hal_link_read(uint8_t *buf, size_t max) {
    return read_nonblocking(link_port.fd, buf, max);
}

size_t hal_link_write(const uint8_t *buf, size_t len) {
    if (link_port.fd < 0) {
        return 0;
    }
    ssize_t n = write(link_port.fd, buf, len);
    return n > 0 ? (size_t)n : 0u;
}

static void discard_echo(const uint8_t *sent, size_t len) {
    uint64_t deadline = now_us() + (uint64_t)len * 10000000u / bus_baud + ECHO_GRACE_US;
    size_t got = 0;
    uint8_t b[64];
    while (got < len && now_us() < deadline) {
        size_t want = len - got < sizeof(b) ? len - got : sizeof(b);
        size_t n = read_nonblocking(bus_port.fd, b, want);
        if (n == 0) {
            struct pollfd p = {bus_port.fd, POLLIN, 0};
            poll(&p, 1, 1);
            continue;
        }
        if (memcmp(b, sent + got, n) != 0) {
            break; /* not our echo: leave the rest for the reader */
        }
        got += n;
    }
}

brace_err hal_bus_write(const uint8_t *buf, size_t len) {
    size_t done = 0;
    /* the wire time and a little: a peer that has not drained the pty by then is not reading, and
     * waiting longer (this was 50 ms) would only stall the control tick */
    uint64_t deadline = now_us() + (uint64_t)len * 10000000u / bus_baud + BUS_WRITE_SLACK_US;
    while (done < len) {
        ssize_t n = write(bus_port.fd, buf + done, len - done);
        if (n > 0) {
            done += (size_t)n;
            continue;
        }
        if (n < 0 && errno != EAGAIN && errno != EINTR) {
            return BRACE_ERR_IO;
        }
        if (now_us() > deadline) {
            return BRACE_ERR_TIMEOUT;
        }
        struct pollfd p = {bus_port.fd, POLLOUT, 0};
        poll(&p, 1, 1);
    }
    if (bus_echo) {
        discard_echo(buf, len);
    }
    return BRACE_OK;
}

size_t hal_bus_read(uint8_t *buf, size_t max) {
    return read_nonblocking(bus_port.fd, buf, max);
}

void hal_bus_flush(void) {
    uint8_t b[256];
    for (int i = 0; i < 16 && read_nonblocking(bus_port.fd, b, sizeof(b)) > 0; i++) {
    }
}

uint32_t hal_bus_baud(void) {
    return bus_baud;
}
uint32_t hal_bus_latency_us(void) {
    return bus_latency_us;
}

uint16_t hal_watchdog_default_ms(void) {
    return watchdog_default_ms;
}

brace_err hal_tick_start(uint32_t hz) {
    if (hz == 0 || hz > 10000u) {
        return BRACE_ERR_RANGE;
    }
    tick_period_us = 1000000u / hz;
    next_tick_us = now_us() + tick_period_us;
    return BRACE_OK;
}

bool hal_tick_take(uint32_t *missed) {
    uint64_t t = now_us();
    if (tick_period_us == 0 || t < next_tick_us) {
        return false;
    }
    uint64_t late = (t - next_tick_us) / tick_period_us;
    if (missed != NULL) {
        *missed = (uint32_t)late;
    }
    next_tick_us += tick_period_us * (late + 1u);
    return true;
}

void hal_wait(uint32_t max_us) {
    uint64_t t = now_us();
    uint64_t until = t + max_us;
    if (tick_period_us != 0 && next_tick_us < until) {
        until = next_tick_us;
    }
    if (until <= t) {
        return;
    }
    uint64_t dt = until - t;
    struct timespec ts = {(time_t)(dt / 1000000u), (long)((dt % 1000000u) * 1000u)};
    struct pollfd p[2] = {{link_port.fd, POLLIN, 0}, {bus_port.fd, POLLIN, 0}};
    ppoll(p, 2, &ts, NULL);
}

void hal_led(bool on) {
    (void)on;
}

uint32_t hal_boot_id(void) {
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (uint32_t)getpid() * 2654435761u ^ (uint32_t)t.tv_nsec;
}

bool hal_should_exit(void) {
    return exit_requested != 0;
}
