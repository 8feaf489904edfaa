/* brace-link-codec: the C link codec on stdin/stdout, for cross-language tests and debugging.
 *
 *   brace-link-codec sample      write one frame of every link type (LINK.md order), filled with the
 *                                pattern below
 *   brace-link-codec echo        read wire bytes; for each valid frame decode the message with the C
 *                                codec and write it back re-encoded by C in a new frame with the same
 *                                seq/ack/flags (frames without payload are re-encoded as they are);
 *                                rejected frames are counted and dropped
 *   brace-link-codec check       read wire bytes; every frame must carry exactly what `sample` would
 *                                write for its type (header and message); one line per frame on stdout
 *   --stats                      print the receiver's counters as one JSON line on stderr at the end
 *
 * The sample pattern (also in protocol/vectors/README.md): frame k (k = the LINK.md index of its type)
 * has seq = k, ack = 0x80 + k and flags DATA, except hello_t (DATA|RESET, seq 0) and
 * controller_status_t (DATAGRAM, seq 0). Its message's scalar values, counted i = 0, 1, ... in
 * declaration order with arrays element by element, are n = (k + 1) * 1000 + i, v = n for even i and
 * -n for odd i, stored as: int8_t and byte v mod 256 (two's complement), int16_t v, int32_t v * 65537,
 * int64_t v * 4294967297, float v / 4.
 *
 * Exit: 0 ok, 1 runtime error (check: a frame differed, was rejected, or none arrived), 2 usage.
 * Depends only on firmware/core (no HAL). */
#include <errno.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "link_frame.h"
#include "link_types.h"

/* ---- the sample pattern ---- */
typedef struct {
    int32_t k;
    int32_t i;
} pattern;

static int32_t pattern_next(pattern *p) {
    const int32_t n = (p->k + 1) * 1000 + p->i;
    const int32_t v = (p->i % 2 == 0) ? n : -n;
    p->i++;
    return v;
}
static void fill_i8(pattern *p, int8_t *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = (int8_t)(uint8_t)((uint32_t)pattern_next(p) & 0xFFu);
    }
}
static void fill_u8(pattern *p, uint8_t *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = (uint8_t)((uint32_t)pattern_next(p) & 0xFFu);
    }
}
static void fill_i16(pattern *p, int16_t *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = (int16_t)pattern_next(p);
    }
}
static void fill_i32(pattern *p, int32_t *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = pattern_next(p) * 65537;
    }
}
static void fill_i64(pattern *p, int64_t *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = (int64_t)pattern_next(p) * INT64_C(4294967297);
    }
}
static void fill_f32(pattern *p, float *d, size_t count) {
    for (size_t j = 0; j < count; j++) {
        d[j] = (float)pattern_next(p) / 4.0f;
    }
}
#define N(a) (sizeof(a) / sizeof((a)[0]))

static void sample_message(link_type t, link_message *m) {
    pattern p = {(int32_t)t, 0};
    memset(m, 0, sizeof(*m));
    switch (t) {
        case LINK_TYPE_HELLO: {
            brace_hello_t *h = &m->hello;
            fill_i64(&p, &h->utime, 1);
            fill_i8(&p, &h->role, 1);
            fill_i16(&p, &h->protocol_version, 1);
            fill_i32(&p, &h->firmware_version, 1);
            fill_i32(&p, &h->boot_id, 1);
            fill_i8(&p, &h->num_types, 1);
            fill_i64(&p, h->type_fingerprint, N(h->type_fingerprint));
            fill_i8(&p, &h->num_joints, 1);
            fill_i8(&p, &h->num_servos, 1);
            fill_u8(&p, h->servo_id, N(h->servo_id));
            fill_i8(&p, h->servo_joint, N(h->servo_joint));
            fill_u8(&p, h->servo_found, N(h->servo_found));
            fill_i16(&p, &h->control_hz, 1);
            fill_i16(&p, &h->queue_capacity, 1);
            break;
        }
        case LINK_TYPE_JOINT_CONFIG: {
            brace_joint_config_t *c = &m->joint_config;
            fill_i64(&p, &c->utime, 1);
            fill_i8(&p, &c->num_joints, 1);
            fill_u8(&p, c->servo_id, N(c->servo_id));
            fill_i16(&p, c->center, N(c->center));
            fill_i8(&p, c->direction, N(c->direction));
            fill_f32(&p, c->min_position, N(c->min_position));
            fill_f32(&p, c->max_position, N(c->max_position));
            fill_f32(&p, c->max_velocity, N(c->max_velocity));
            fill_f32(&p, c->max_acceleration, N(c->max_acceleration));
            fill_f32(&p, c->max_jerk, N(c->max_jerk));
            fill_i16(&p, &c->control_hz, 1);
            fill_i16(&p, &c->telemetry_hz, 1);
            fill_i16(&p, &c->watchdog_ms, 1);
            fill_i8(&p, &c->estop_mode, 1);
            fill_u8(&p, &c->return_delay, 1);
            fill_u8(&p, &c->status_return_level, 1);
            fill_u8(&p, c->pair_id, N(c->pair_id));
            fill_i16(&p, c->pair_center, N(c->pair_center));
            fill_i8(&p, c->pair_direction, N(c->pair_direction));
            fill_f32(&p, &c->pair_tolerance, 1);
            break;
        }
        case LINK_TYPE_SEGMENT: {
            brace_segment_t *s = &m->segment;
            fill_i64(&p, &s->utime, 1);
            fill_i32(&p, &s->segment_id, 1);
            fill_i32(&p, &s->plan_id, 1);
            fill_i8(&p, &s->num_joints, 1);
            fill_f32(&p, s->position, N(s->position));
            fill_f32(&p, s->max_velocity, N(s->max_velocity));
            fill_f32(&p, s->max_acceleration, N(s->max_acceleration));
            fill_f32(&p, s->max_jerk, N(s->max_jerk));
            fill_f32(&p, &s->min_duration, 1);
            fill_i16(&p, &s->waypoint, 1);
            fill_f32(&p, &s->blend_tolerance, 1);
            fill_f32(&p, s->start_position, N(s->start_position));
            break;
        }
        case LINK_TYPE_COMMAND: {
            brace_command_t *c = &m->command;
            fill_i64(&p, &c->utime, 1);
            fill_i8(&p, &c->op, 1);
            fill_i32(&p, &c->arg, 1);
            break;
        }
        case LINK_TYPE_LINK_ACK: {
            brace_link_ack_t *a = &m->link_ack;
            fill_i64(&p, &a->utime, 1);
            fill_i8(&p, &a->request_seq, 1);
            fill_i64(&p, &a->request_type, 1);
            fill_i32(&p, &a->ref, 1);
            fill_i8(&p, &a->code, 1);
            fill_i8(&p, &a->joint, 1);
            fill_f32(&p, &a->value, 1);
            fill_i16(&p, &a->queue_free, 1);
            fill_i16(&p, &a->waypoint, 1);
            break;
        }
        case LINK_TYPE_STATUS: {
            brace_controller_status_t *s = &m->status;
            fill_i64(&p, &s->utime, 1);
            fill_i8(&p, &s->state, 1);
            fill_i32(&p, &s->faults, 1);
            fill_i8(&p, &s->fault_joint, 1);
            fill_u8(&p, &s->fault_error_bits, 1);
            fill_u8(&p, &s->torque_on, 1);
            fill_i8(&p, &s->num_joints, 1);
            fill_f32(&p, s->position, N(s->position));
            fill_f32(&p, s->velocity, N(s->velocity));
            fill_f32(&p, s->load, N(s->load));
            fill_f32(&p, s->goal, N(s->goal));
            fill_u8(&p, s->temperature, N(s->temperature));
            fill_u8(&p, s->voltage, N(s->voltage));
            fill_u8(&p, s->error_bits, N(s->error_bits));
            fill_u8(&p, s->servo_ok, N(s->servo_ok));
            fill_i16(&p, &s->queue_depth, 1);
            fill_i16(&p, &s->queue_capacity, 1);
            fill_i32(&p, &s->active_segment, 1);
            fill_f32(&p, &s->segment_progress, 1);
            fill_i32(&p, &s->segments_done, 1);
            fill_i32(&p, &s->last_done_segment, 1);
            fill_i32(&p, &s->rx_frames, 1);
            fill_i32(&p, &s->tx_frames, 1);
            fill_i32(&p, &s->rx_crc_errors, 1);
            fill_i32(&p, &s->rx_cobs_errors, 1);
            fill_i32(&p, &s->rx_size_errors, 1);
            fill_i32(&p, &s->rx_duplicates, 1);
            fill_i32(&p, &s->rx_out_of_order, 1);
            fill_i32(&p, &s->rx_unknown_type, 1);
            fill_i32(&p, &s->retransmits, 1);
            fill_i32(&p, &s->bus_packets, 1);
            fill_i32(&p, &s->bus_timeouts, 1);
            fill_i32(&p, &s->bus_checksum_errors, 1);
            fill_i32(&p, &s->bus_retries, 1);
            fill_i16(&p, s->servo_timeouts, N(s->servo_timeouts));
            fill_i32(&p, &s->ticks, 1);
            fill_i32(&p, &s->tick_overruns, 1);
            fill_i32(&p, &s->tick_cycles_max, 1);
            fill_i32(&p, &s->tick_cycles_last, 1);
            fill_i32(&p, &s->accept_cycles_max, 1);
            fill_i16(&p, &s->control_hz, 1);
            break;
        }
        case LINK_TYPE_FAULT: {
            brace_controller_fault_t *f = &m->fault;
            fill_i64(&p, &f->utime, 1);
            fill_i32(&p, &f->fault, 1);
            fill_i8(&p, &f->joint, 1);
            fill_u8(&p, &f->servo_id, 1);
            fill_u8(&p, &f->error_bits, 1);
            fill_i32(&p, &f->detail, 1);
            fill_i16(&p, &f->pair_servo_id, 1);
            break;
        }
        case LINK_TYPE_COUNT:
            break;
    }
}

static void sample_header(link_type t, link_frame *f) {
    f->seq = (uint8_t)t;
    f->ack = (uint8_t)(0x80u + (unsigned)t);
    f->flags = LINK_FLAG_DATA;
    if (t == LINK_TYPE_HELLO) {
        f->seq = 0;
        f->flags = LINK_FLAG_DATA | LINK_FLAG_RESET;
    } else if (t == LINK_TYPE_STATUS) {
        f->seq = 0;
        f->flags = LINK_FLAG_DATAGRAM;
    }
}

/* ---- I/O ---- */
static int write_all(const uint8_t *b, size_t n) {
    while (n > 0u) {
        const ssize_t w = write(STDOUT_FILENO, b, n);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            fprintf(stderr, "brace: error: cannot write stdout (%s); check the pipe\n", strerror(errno));
            return 1;
        }
        b += (size_t)w;
        n -= (size_t)w;
    }
    return 0;
}

static int write_frame(const link_frame *f) {
    uint8_t wire[LINK_MAX_WIRE];
    const size_t n = link_frame_encode(f, wire, sizeof(wire));
    if (n == 0u) {
        fprintf(stderr, "brace: error: cannot encode a frame (flags %#x, %zu-byte payload); this is a bug\n", f->flags,
                f->payload_len);
        return 1;
    }
    return write_all(wire, n);
}

static int cmd_sample(void) {
    for (unsigned t = 0; t < (unsigned)LINK_TYPE_COUNT; t++) {
        link_message m;
        uint8_t payload[LINK_MAX_PAYLOAD];
        link_frame f;
        sample_message((link_type)t, &m);
        sample_header((link_type)t, &f);
        f.payload = payload;
        f.payload_len = link_message_encode((link_type)t, &m, payload, sizeof(payload));
        if (write_frame(&f) != 0) {
            return 1;
        }
    }
    return 0;
}

typedef struct {
    uint32_t unknown_type, decode, echoed, matched, mismatched;
} tool_counts;

/* One valid frame: echo it, or check it against the sample. */
static int handle(const link_frame *f, bool check, tool_counts *c) {
    link_type t = LINK_TYPE_COUNT;
    link_message m;
    uint8_t payload[LINK_MAX_PAYLOAD];
    link_frame out = *f;
    if (f->payload_len > 0u) {
        const brace_err err = link_message_decode(f->payload, f->payload_len, &t, &m);
        if (err != BRACE_OK) {
            if (err == BRACE_ERR_UNKNOWN_TYPE) {
                c->unknown_type++;
            } else {
                c->decode++;
            }
            if (check) {
                c->mismatched++;
                printf("rejected %s\n", err == BRACE_ERR_UNKNOWN_TYPE ? "unknown_type" : "decode");
            }
            return 0;
        }
        out.payload = payload;
        out.payload_len = link_message_encode(t, &m, payload, sizeof(payload));
    }
    if (!check) {
        c->echoed++;
        return write_frame(&out);
    }
    if (t == LINK_TYPE_COUNT) {
        c->mismatched++;
        printf("mismatch frame without a message (flags %#x)\n", f->flags);
        return 0;
    }
    link_message want;
    link_frame hdr;
    uint8_t want_payload[LINK_MAX_PAYLOAD];
    sample_message(t, &want);
    sample_header(t, &hdr);
    const size_t n = link_message_encode(t, &want, want_payload, sizeof(want_payload));
    size_t at = 0;
    while (at < n && at < out.payload_len && want_payload[at] == payload[at]) {
        at++;
    }
    if (hdr.seq != f->seq || hdr.ack != f->ack || hdr.flags != f->flags) {
        c->mismatched++;
        printf("mismatch %s header seq %u ack %u flags %u\n", link_type_name(t), f->seq, f->ack, f->flags);
    } else if (at != n || out.payload_len != n) {
        c->mismatched++;
        printf("mismatch %s payload byte %zu\n", link_type_name(t), at);
    } else {
        c->matched++;
        printf("ok %s\n", link_type_name(t));
    }
    return 0;
}

static int cmd_stream(bool check, bool stats) {
    static link_rx rx;
    tool_counts c = {0, 0, 0, 0, 0};
    uint8_t buf[4096];
    link_rx_init(&rx);
    for (;;) {
        const ssize_t n = read(STDIN_FILENO, buf, sizeof(buf));
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            fprintf(stderr, "brace: error: cannot read stdin (%s); check the pipe\n", strerror(errno));
            return 1;
        }
        if (n == 0) {
            break;
        }
        for (size_t i = 0; i < (size_t)n; i++) {
            link_frame f;
            if (link_rx_feed(&rx, buf[i], &f) == BRACE_OK && handle(&f, check, &c) != 0) {
                return 1;
            }
        }
        fflush(stdout);
    }
    if (stats) {
        const link_rx_counters *k = &rx.counters;
        fprintf(stderr,
                "{\"frames\": %u, \"size\": %u, \"cobs\": %u, \"crc\": %u, \"flags\": %u, "
                "\"unknown_type\": %u, \"decode\": %u, \"echoed\": %u, \"matched\": %u, \"mismatched\": %u}\n",
                (unsigned)k->frames, (unsigned)k->size_errors, (unsigned)k->cobs_errors, (unsigned)k->crc_errors,
                (unsigned)k->flag_errors, (unsigned)c.unknown_type, (unsigned)c.decode, (unsigned)c.echoed,
                (unsigned)c.matched, (unsigned)c.mismatched);
    }
    if (check) {
        const link_rx_counters *k = &rx.counters;
        const uint32_t rejected = k->size_errors + k->cobs_errors + k->crc_errors + k->flag_errors;
        return (c.mismatched == 0u && rejected == 0u && c.matched > 0u) ? 0 : 1;
    }
    return 0;
}

static void usage(FILE *to) {
    fputs("usage: brace-link-codec [--stats] {sample|echo|check}\n"
          "  sample   write one frame of every link type (LINK.md order) with the documented pattern\n"
          "  echo     decode each frame on stdin with the C codec and write it back re-encoded by C\n"
          "  check    verify each frame on stdin carries what `sample` writes for its type\n"
          "  --stats  print the receiver's counters (JSON) on stderr at the end\n"
          "  --help   this text\n"
          "The pattern is described in protocol/vectors/README.md.\n",
          to);
}

int main(int argc, char **argv) {
    bool stats = false;
    const char *cmd = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "--stats") == 0) {
            stats = true;
        } else if (cmd == NULL && argv[i][0] != '-') {
            cmd = argv[i];
        } else {
            fprintf(stderr,
                    "brace: error: unexpected argument '%s' (see --help); "
                    "run brace-link-codec {sample|echo|check}\n",
                    argv[i]);
            return 2;
        }
    }
    if (cmd == NULL) {
        fprintf(stderr, "brace: error: no command given (need sample, echo or check); see brace-link-codec --help\n");
        return 2;
    }
    if (strcmp(cmd, "sample") == 0) {
        return cmd_sample();
    }
    if (strcmp(cmd, "echo") == 0 || strcmp(cmd, "check") == 0) {
        return cmd_stream(strcmp(cmd, "check") == 0, stats);
    }
    fprintf(stderr, "brace: error: unknown command '%s' (need sample, echo or check); see --help\n", cmd);
    return 2;
}
