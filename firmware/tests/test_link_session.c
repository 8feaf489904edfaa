/* Reliable link session: two sessions (host, controller) wired back to back through a channel that
 * can lose, corrupt, duplicate and reorder frames; plus the session cases of protocol/vectors. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "link_session.h"
#include "../build/host/gen/link_vectors.h"

#define MAX_LOG 512u

/* ---- an end of the link: its session, what it was told, and its auto-answers ---- */
typedef struct {
    link_session s;
    uint64_t *now;
    uint32_t events[4];         /* by link_event_kind */
    uint32_t hellos;            /* hellos delivered with RESET */
    int32_t delivered[MAX_LOG]; /* command_t.arg of delivered commands, in order */
    uint32_t n_delivered;
    uint8_t last_flags;
    brace_err last_error;
    bool answer_hello;     /* controller: answer a host hello */
    bool answer_commands;  /* controller: answer each command with a link_ack_t */
    uint32_t answers_sent; /* link_ack_t the window took */
} end;

static end host_end, ctl_end;
static uint64_t now_us;

static void on_event(void *ctx, const link_event *ev) {
    end *e = ctx;
    e->events[ev->kind]++;
    e->last_flags = ev->flags;
    e->last_error = ev->error;
    if (ev->kind != LINK_EVENT_MESSAGE) {
        return;
    }
    if (ev->type == LINK_TYPE_HELLO && (ev->flags & LINK_FLAG_RESET) != 0u) {
        e->hellos++;
        if (e->answer_hello) {
            brace_hello_t h;
            memset(&h, 0, sizeof(h));
            h.role = BRACE_HELLO_T_ROLE_CONTROLLER;
            h.protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
            h.boot_id = 1234;
            link_types_fill_fingerprints(&h);
            assert_int_equal(link_session_send_hello(&e->s, &h, *e->now), BRACE_OK);
        }
    } else if (ev->type == LINK_TYPE_COMMAND && e->n_delivered < MAX_LOG) {
        e->delivered[e->n_delivered++] = ev->msg->command.arg;
        if (e->answer_commands) {
            link_message a;
            memset(&a, 0, sizeof(a));
            a.link_ack.request_seq = (int8_t)ev->seq;
            a.link_ack.ref = ev->msg->command.op;
            if (link_session_send(&e->s, LINK_TYPE_LINK_ACK, &a, *e->now, NULL) == BRACE_OK) {
                e->answers_sent++; /* (a full window drops the answer: this harness has no queue) */
            }
        }
    }
}

static void setup_ends(void) {
    memset(&host_end, 0, sizeof(host_end));
    memset(&ctl_end, 0, sizeof(ctl_end));
    now_us = 1000000u;
    link_session_init(&host_end.s, true, 0);
    link_session_init(&ctl_end.s, false, 0);
    host_end.now = &now_us;
    ctl_end.now = &now_us;
    ctl_end.answer_hello = true;
}

/* ---- the channel: split what a session sent into frames and decide each frame's fate ---- */
typedef enum { FATE_DELIVER, FATE_DROP, FATE_CORRUPT, FATE_DUPLICATE, FATE_HOLD } fate;
typedef fate (*fate_fn)(void *ctx, uint32_t frame_no);

typedef struct {
    uint32_t frames; /* frames seen so far in this direction */
    uint8_t held[LINK_MAX_WIRE];
    size_t held_len;
} channel;

static channel to_ctl, to_host;

static void deliver(end *to, const uint8_t *b, size_t n) {
    link_session_receive(&to->s, b, n, now_us, on_event, to);
}

/* Move everything `from` queued to `to`; returns the number of frames moved. */
static uint32_t transfer(end *from, end *to, channel *ch, fate_fn fn, void *ctx) {
    static uint8_t bytes[LINK_TX_BUFFER];
    size_t n = 0;
    const uint8_t *p;
    size_t k;
    while ((k = link_session_tx_peek(&from->s, &p)) > 0u) {
        memcpy(&bytes[n], p, k);
        n += k;
        link_session_tx_consume(&from->s, k);
    }
    uint32_t moved = 0;
    size_t start = 0;
    for (size_t i = 0; i < n; i++) {
        if (bytes[i] != 0u) {
            continue;
        }
        uint8_t *frame = &bytes[start];
        const size_t len = i + 1u - start;
        start = i + 1u;
        if (len == 1u) {
            continue; /* the 0x00 a sender puts before each frame */
        }
        const fate f = fn != NULL ? fn(ctx, ch->frames) : FATE_DELIVER;
        ch->frames++;
        moved++;
        switch (f) {
            case FATE_DELIVER:
                deliver(to, frame, len);
                break;
            case FATE_DROP:
                break;
            case FATE_CORRUPT:
                if (len > 2u) {
                    frame[len / 2u] ^= 0x10u;
                    if (frame[len / 2u] == 0u) {
                        frame[len / 2u] = 0x10u;
                    }
                }
                deliver(to, frame, len);
                break;
            case FATE_DUPLICATE:
                deliver(to, frame, len);
                deliver(to, frame, len);
                break;
            case FATE_HOLD:
                if (ch->held_len == 0u && len <= sizeof(ch->held)) {
                    memcpy(ch->held, frame, len);
                    ch->held_len = len;
                    continue; /* delivered after the next frame */
                }
                deliver(to, frame, len);
                break;
        }
        if (f != FATE_HOLD && ch->held_len > 0u) {
            deliver(to, ch->held, ch->held_len);
            ch->held_len = 0;
        }
    }
    if (ch->held_len > 0u && n == 0u) {
        deliver(to, ch->held, ch->held_len);
        ch->held_len = 0;
    }
    return moved;
}

/* Let time pass in steps, polling both ends and moving bytes both ways. */
static void run(uint64_t duration_us, uint64_t step_us, fate_fn h2c, fate_fn c2h, void *ctx) {
    const uint64_t end_us = now_us + duration_us;
    while (now_us < end_us) {
        now_us += step_us;
        link_session_poll(&host_end.s, now_us, on_event, &host_end);
        link_session_poll(&ctl_end.s, now_us, on_event, &ctl_end);
        (void)transfer(&host_end, &ctl_end, &to_ctl, h2c, ctx);
        (void)transfer(&ctl_end, &host_end, &to_host, c2h, ctx);
    }
}

static void handshake(void) {
    brace_hello_t h;
    memset(&h, 0, sizeof(h));
    h.role = BRACE_HELLO_T_ROLE_HOST;
    h.protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
    link_types_fill_fingerprints(&h);
    assert_int_equal(link_session_send_hello(&host_end.s, &h, now_us), BRACE_OK);
    run(5000, 100, NULL, NULL, NULL);
    assert_true(host_end.s.in_session);
    assert_true(ctl_end.s.in_session);
}

static brace_err send_command(int32_t arg) {
    link_message m;
    memset(&m, 0, sizeof(m));
    m.command.op = BRACE_COMMAND_T_KEEPALIVE;
    m.command.arg = arg;
    return link_session_send(&host_end.s, LINK_TYPE_COMMAND, &m, now_us, NULL);
}

/* Send n commands (args 0..n-1) as fast as the window allows, through the given channel fates. */
static void stream_commands(uint32_t n, fate_fn h2c, fate_fn c2h, void *ctx, uint64_t max_us) {
    uint32_t next = 0;
    const uint64_t deadline = now_us + max_us;
    while ((next < n || !link_session_idle(&host_end.s)) && now_us < deadline) {
        while (next < n && send_command((int32_t)next) == BRACE_OK) {
            next++;
        }
        run(200, 100, h2c, c2h, ctx);
    }
    assert_int_equal(next, n);
    assert_true(link_session_idle(&host_end.s));
}

static void assert_delivered_once_in_order(uint32_t n) {
    assert_int_equal(ctl_end.n_delivered, n);
    for (uint32_t i = 0; i < n; i++) {
        assert_int_equal(ctl_end.delivered[i], (int32_t)i);
    }
}

/* ---- fates ---- */
static uint32_t rng;
static uint32_t rnd(void) {
    rng ^= rng << 13;
    rng ^= rng >> 17;
    rng ^= rng << 5;
    return rng;
}
static fate lose_one_in_four(void *ctx, uint32_t i) {
    (void)ctx;
    (void)i;
    return (rnd() % 4u) == 0u ? FATE_DROP : FATE_DELIVER;
}
/* Random, not every third frame: resends go out in bursts, and a fixed period would hit the same
 * frame of every burst (no line does that). */
static fate corrupt_one_in_three(void *ctx, uint32_t i) {
    (void)ctx;
    (void)i;
    return (rnd() % 3u) == 0u ? FATE_CORRUPT : FATE_DELIVER;
}
static fate duplicate_all(void *ctx, uint32_t i) {
    (void)ctx;
    (void)i;
    return FATE_DUPLICATE;
}
static fate swap_pairs(void *ctx, uint32_t i) {
    (void)ctx;
    return (i % 2u) == 0u ? FATE_HOLD : FATE_DELIVER;
}
static fate drop_all(void *ctx, uint32_t i) {
    (void)ctx;
    (void)i;
    return FATE_DROP;
}
static fate drop_listed(void *ctx, uint32_t i) {
    const uint32_t *list = ctx; /* frame numbers to drop, terminated by UINT32_MAX */
    for (; *list != UINT32_MAX; list++) {
        if (*list == i) {
            return FATE_DROP;
        }
    }
    return FATE_DELIVER;
}
static fate mixed_faults(void *ctx, uint32_t i) {
    (void)ctx;
    (void)i;
    const uint32_t r = rnd() % 10u;
    return r == 0u ? FATE_DROP : r == 1u ? FATE_CORRUPT : r == 2u ? FATE_DUPLICATE : r == 3u ? FATE_HOLD : FATE_DELIVER;
}

static int setup(void **state) {
    (void)state;
    setup_ends();
    memset(&to_ctl, 0, sizeof(to_ctl));
    memset(&to_host, 0, sizeof(to_host));
    rng = 0x2545F491u;
    return 0;
}

/* ---- tests ---- */

static void test_handshake_sets_both_ends_in_session_and_acknowledges_both_hellos(void **state) {
    (void)state;
    handshake();
    /* each hello (210 bytes + its 4-byte check) goes out in 16-byte fragments: seq 0 .. 13 */
    const uint8_t k = (uint8_t)link_session_fragments(&host_end.s, link_type_size(LINK_TYPE_HELLO) + 4u);
    assert_int_equal(k, 14);
    assert_int_equal(ctl_end.hellos, 1);
    assert_int_equal(host_end.hellos, 1);
    assert_int_equal(host_end.s.tx_seq, k);
    assert_int_equal(host_end.s.rx_expected, k);
    assert_int_equal(ctl_end.s.tx_seq, k);
    assert_int_equal(ctl_end.s.rx_expected, k);
    assert_true(link_session_idle(&host_end.s));
    assert_true(link_session_idle(&ctl_end.s)); /* the host's pure ack released the controller hello */
}

static void test_host_hello_is_resent_until_the_controller_answer_arrives(void **state) {
    (void)state;
    /* every fragment of the host's first hello is lost: the host's RTO resends the oldest, and each
     * fragment the controller then acknowledges makes the next one the oldest */
    const uint32_t drop[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, UINT32_MAX}; /* the hello's 14 frames */
    brace_hello_t h;
    memset(&h, 0, sizeof(h));
    assert_int_equal(link_session_send_hello(&host_end.s, &h, now_us), BRACE_OK);
    run(LINK_RTO_HOST_US * 16u, 500, drop_listed, NULL, (void *)drop);
    assert_true(host_end.s.in_session);
    assert_true(ctl_end.s.in_session);
    assert_int_equal(ctl_end.hellos, 1);
    assert_int_equal(host_end.s.counters.retransmits, 14); /* one resend per fragment, no more */
    assert_true(link_session_idle(&host_end.s));
    assert_true(link_session_idle(&ctl_end.s));
}

static void test_fragments_of_the_controller_answer_that_come_first_are_kept(void **state) {
    (void)state;
    /* the first fragment of the controller's answer is lost: the host keeps 1 .. 7, asks for 0 (NAK),
     * and the controller resends only that one */
    const uint32_t drop[] = {0, UINT32_MAX};
    brace_hello_t h;
    memset(&h, 0, sizeof(h));
    assert_int_equal(link_session_send_hello(&host_end.s, &h, now_us), BRACE_OK);
    run(LINK_RTO_CONTROLLER_US * 2u, 100, NULL, drop_listed, (void *)drop);
    assert_true(host_end.s.in_session);
    assert_int_equal(host_end.hellos, 1);
    assert_int_equal(ctl_end.s.counters.retransmits, 1);
    assert_true(host_end.s.counters.rx_buffered >= 13u);
    assert_true(link_session_idle(&ctl_end.s));
}

static void test_commands_arrive_once_in_order_despite_loss(void **state) {
    (void)state;
    handshake();
    stream_commands(200, lose_one_in_four, lose_one_in_four, NULL, 60000000u);
    assert_delivered_once_in_order(200);
    assert_true(host_end.s.counters.retransmits > 0u);
}

static void test_corrupted_frames_are_counted_and_recovered(void **state) {
    (void)state;
    handshake();
    stream_commands(60, corrupt_one_in_three, corrupt_one_in_three, NULL, 30000000u);
    assert_delivered_once_in_order(60);
    const link_rx_counters *c = &ctl_end.s.rx.counters;
    assert_true(c->crc_errors + c->cobs_errors + c->size_errors + c->flag_errors > 0u);
}

static void test_duplicated_frames_are_delivered_once_and_counted(void **state) {
    (void)state;
    handshake();
    stream_commands(40, duplicate_all, duplicate_all, NULL, 10000000u);
    assert_delivered_once_in_order(40);
    assert_true(ctl_end.s.counters.rx_duplicates >= 40u);
}

static void test_reordered_frames_are_naked_and_delivered_in_order(void **state) {
    (void)state;
    handshake();
    stream_commands(40, swap_pairs, NULL, NULL, 10000000u);
    assert_delivered_once_in_order(40);
    assert_true(ctl_end.s.counters.rx_out_of_order > 0u);
}

static void test_mixed_faults_both_ways_with_answers_still_deliver_exactly_once(void **state) {
    (void)state;
    ctl_end.answer_commands = true;
    handshake();
    stream_commands(150, mixed_faults, mixed_faults, NULL, 120000000u);
    run(LINK_RTO_CONTROLLER_US * 40u, 500, mixed_faults, mixed_faults, NULL);
    assert_delivered_once_in_order(150);
    assert_true(link_session_idle(&ctl_end.s)); /* every link_ack_t reached the host */
    assert_true(ctl_end.answers_sent > 0u);
    assert_int_equal(host_end.events[LINK_EVENT_MESSAGE], 1u + ctl_end.answers_sent);
}

static void test_window_takes_32_frames_of_at_most_8_messages_until_acked(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 24), BRACE_OK); /* the numbers below */
    for (int32_t i = 0; i < (int32_t)LINK_TX_MESSAGES; i++) {
        assert_int_equal(send_command(i), BRACE_OK);
    }
    assert_false(link_session_window_full(&host_end.s));
    assert_int_equal(send_command(99), BRACE_ERR_FULL); /* 8 messages in flight */
    run(3000, 100, NULL, NULL, NULL);
    link_message m;
    memset(&m, 0, sizeof(m));
    for (int i = 0; i < 3; i++) { /* 3 x 9 fragments (199 bytes with the check) */
        assert_int_equal(link_session_send(&host_end.s, LINK_TYPE_SEGMENT, &m, now_us, NULL), BRACE_OK);
    }
    assert_int_equal(link_session_send(&host_end.s, LINK_TYPE_SEGMENT, &m, now_us, NULL), BRACE_ERR_FULL);
    assert_int_equal(send_command(100), BRACE_OK); /* 29 frames */
    run(3000, 100, NULL, NULL, NULL);
    assert_true(link_session_idle(&host_end.s));
    assert_int_equal(ctl_end.n_delivered, LINK_TX_MESSAGES + 1u);
}

static void test_a_message_is_refused_whole_when_its_fragments_do_not_fit(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 24), BRACE_OK); /* the numbers below */
    link_message m;
    memset(&m, 0, sizeof(m));
    for (int i = 0; i < 2; i++) { /* 2 x 13 fragments: 6 slots left; a segment_t needs 7 */
        assert_int_equal(link_session_send(&host_end.s, LINK_TYPE_STATUS, &m, now_us, NULL), BRACE_OK);
    }
    const uint8_t tx_seq = host_end.s.tx_seq;
    assert_false(link_session_can_send(&host_end.s, LINK_TYPE_SEGMENT));
    assert_true(link_session_can_send(&host_end.s, LINK_TYPE_COMMAND));
    assert_int_equal(link_session_send(&host_end.s, LINK_TYPE_SEGMENT, &m, now_us, NULL), BRACE_ERR_FULL);
    assert_int_equal(host_end.s.tx_seq, tx_seq); /* nothing of it was sent */
    run(3000, 100, NULL, NULL, NULL);
    assert_true(link_session_can_send(&host_end.s, LINK_TYPE_SEGMENT));
}

static void test_fragment_size_is_bounded_by_the_window_and_the_payload(void **state) {
    (void)state;
    assert_int_equal(LINK_FRAGMENT_MIN, 16);
    assert_int_equal(link_session_set_fragment(&host_end.s, 15), BRACE_ERR_BAD_ARG);
    assert_int_equal(link_session_set_fragment(&host_end.s, LINK_MAX_PAYLOAD + 1u), BRACE_ERR_BAD_ARG);
    assert_int_equal(link_session_set_fragment(&host_end.s, 16), BRACE_OK);
    assert_int_equal(link_session_fragments(&host_end.s, link_type_size(LINK_TYPE_STATUS) + 4u), 19);
    assert_int_equal(link_session_set_fragment(&host_end.s, LINK_MAX_PAYLOAD), BRACE_OK);
    assert_int_equal(link_session_fragments(&host_end.s, link_type_size(LINK_TYPE_STATUS)), 1);
}

static void test_lost_frame_is_resent_unchanged_after_the_rto(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 32), BRACE_OK); /* a command in one frame */
    assert_int_equal(send_command(7), BRACE_OK);
    const uint8_t *p;
    static uint8_t first[LINK_MAX_WIRE];
    const size_t n = link_session_tx_peek(&host_end.s, &p);
    memcpy(first, p, n);
    link_session_tx_consume(&host_end.s, n); /* lost on the wire */
    const uint64_t sent = now_us;
    link_session_poll(&host_end.s, sent + LINK_RTO_HOST_US - 1u, on_event, &host_end);
    assert_int_equal(link_session_tx_peek(&host_end.s, &p), 0);
    link_session_poll(&host_end.s, sent + LINK_RTO_HOST_US, on_event, &host_end);
    assert_int_equal(link_session_tx_peek(&host_end.s, &p), n);
    assert_memory_equal(p, first, n);
    assert_int_equal(host_end.s.counters.retransmits, 1);
    now_us = sent + LINK_RTO_HOST_US;
    run(3000, 100, NULL, NULL, NULL);
    assert_int_equal(ctl_end.n_delivered, 1);
    assert_int_equal(ctl_end.delivered[0], 7);
}

static void test_nak_resends_exactly_the_missing_frame_before_the_rto(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 32), BRACE_OK); /* a command in one frame */
    const uint32_t drop[] = {to_ctl.frames, UINT32_MAX};                    /* the first of three commands is lost */
    for (int32_t i = 0; i < 3; i++) {
        assert_int_equal(send_command(i), BRACE_OK);
    }
    (void)transfer(&host_end, &ctl_end, &to_ctl, drop_listed, (void *)drop);
    assert_int_equal(ctl_end.s.counters.rx_out_of_order, 2);
    assert_int_equal(ctl_end.s.counters.rx_buffered, 2); /* kept, not dropped */
    assert_int_equal(ctl_end.s.counters.tx_naks, 1);
    (void)transfer(&ctl_end, &host_end, &to_host, NULL, NULL); /* one NAK */
    assert_int_equal(host_end.s.counters.retransmits, 1);      /* only the lost one */
    (void)transfer(&host_end, &ctl_end, &to_ctl, NULL, NULL);
    assert_delivered_once_in_order(3);
    run(3000, 100, NULL, NULL, NULL);
    assert_true(link_session_idle(&host_end.s));
    assert_int_equal(host_end.s.counters.retransmits, 1);
}

static void test_timeout_resends_every_frame_that_waited_an_rto_on_a_damaging_line(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 32), BRACE_OK); /* a command in one frame */
    for (int32_t i = 0; i < 3; i++) {
        assert_int_equal(send_command(i), BRACE_OK);
    }
    (void)transfer(&host_end, &ctl_end, &to_ctl, drop_all, NULL); /* all three lost */
    now_us += LINK_RTO_HOST_US / 2u;
    assert_int_equal(send_command(3), BRACE_OK); /* sent half an RTO later: not due yet */
    (void)transfer(&host_end, &ctl_end, &to_ctl, drop_all, NULL);
    now_us += LINK_RTO_HOST_US / 2u;
    const uint8_t garbage[] = {0x05, 0x11, 0x22, 0x33, 0x44, 0x00}; /* a frame that fails its CRC */
    link_session_receive(&host_end.s, garbage, sizeof(garbage), now_us, on_event, &host_end);
    link_session_ack_now(&ctl_end.s); /* the controller is there: heard within the RTO */
    (void)transfer(&ctl_end, &host_end, &to_host, NULL, NULL);
    const uint32_t frames = to_ctl.frames;
    link_session_poll(&host_end.s, now_us, on_event, &host_end);
    assert_int_equal(host_end.s.counters.retransmits, 3);
    assert_int_equal(transfer(&host_end, &ctl_end, &to_ctl, NULL, NULL), 3);
    assert_int_equal(to_ctl.frames, frames + 3u);
    assert_int_equal(ctl_end.n_delivered, 3);
}

/* QEMU: acks late, telemetry flowing, nothing damaged; resending the whole window every RTO would
 * bury the emulated UART in duplicates. */
static void test_timeout_resends_only_the_oldest_to_a_slow_peer_on_a_clean_line(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 32), BRACE_OK);
    for (int32_t i = 0; i < 3; i++) {
        assert_int_equal(send_command(i), BRACE_OK);
    }
    (void)transfer(&host_end, &ctl_end, &to_ctl, drop_all, NULL);
    now_us += LINK_RTO_HOST_US;
    link_session_ack_now(&ctl_end.s); /* heard, but the line damaged nothing */
    (void)transfer(&ctl_end, &host_end, &to_host, NULL, NULL);
    link_session_poll(&host_end.s, now_us, on_event, &host_end);
    assert_int_equal(host_end.s.counters.retransmits, 1);
}

static void test_timeout_probes_a_silent_peer_with_the_oldest_frame_only(void **state) {
    (void)state;
    handshake();
    assert_int_equal(link_session_set_fragment(&host_end.s, 32), BRACE_OK);
    for (int32_t i = 0; i < 3; i++) {
        assert_int_equal(send_command(i), BRACE_OK);
    }
    (void)transfer(&host_end, &ctl_end, &to_ctl, drop_all, NULL);
    now_us += LINK_RTO_HOST_US; /* nothing from the controller meanwhile (busy, or gone) */
    link_session_poll(&host_end.s, now_us + LINK_RTO_HOST_US, on_event, &host_end);
    assert_int_equal(host_end.s.counters.retransmits, 1);
    assert_int_equal(transfer(&host_end, &ctl_end, &to_ctl, NULL, NULL), 1);
    assert_int_equal(ctl_end.n_delivered, 1);
}

static void test_fragmented_messages_cross_a_lossy_link_once_in_order(void **state) {
    (void)state;
    handshake();
    /* the controller sends 60 controller_status_t reliably (13 fragments each), one in four frames lost
     * both ways (acks and NAKs included) */
    uint32_t sent = 0;
    const uint64_t deadline = now_us + 120000000u;
    link_message m;
    while ((sent < 60u || !link_session_idle(&ctl_end.s)) && now_us < deadline) {
        memset(&m, 0, sizeof(m));
        m.status.utime = (int64_t)sent;
        m.status.num_joints = 5;
        if (sent < 60u && link_session_send(&ctl_end.s, LINK_TYPE_STATUS, &m, now_us, NULL) == BRACE_OK) {
            sent++;
        }
        run(1000, 100, lose_one_in_four, lose_one_in_four, NULL);
    }
    assert_int_equal(sent, 60u);
    assert_true(link_session_idle(&ctl_end.s));
    assert_int_equal(host_end.events[LINK_EVENT_MESSAGE], 1u + 60u); /* the hello, then every status */
    assert_int_equal(host_end.events[LINK_EVENT_BAD_MESSAGE], 0u);
    assert_true(host_end.s.counters.rx_buffered > 0u);
    assert_true(ctl_end.s.counters.retransmits > 0u);
}

static void test_pure_ack_leaves_within_the_ack_delay(void **state) {
    (void)state;
    handshake();
    const uint32_t tx_before = ctl_end.s.counters.tx_frames;
    assert_int_equal(send_command(1), BRACE_OK);
    (void)transfer(&host_end, &ctl_end, &to_ctl, NULL, NULL);
    const uint64_t rx_at = now_us;
    const uint8_t *p;
    assert_int_equal(link_session_tx_peek(&ctl_end.s, &p), 0); /* held for a piggyback */
    uint64_t t = rx_at;
    while (link_session_tx_peek(&ctl_end.s, &p) == 0u && t < rx_at + 10000u) {
        t += 10u;
        link_session_poll(&ctl_end.s, t, on_event, &ctl_end);
    }
    assert_true(t - rx_at < LINK_ACK_DELAY_US);
    assert_int_equal(ctl_end.s.counters.tx_frames, tx_before + 1u);
    now_us = t;
    (void)transfer(&ctl_end, &host_end, &to_host, NULL, NULL);
    assert_true(link_session_idle(&host_end.s));
}

static void test_answer_in_the_callback_carries_the_ack_and_no_pure_ack_follows(void **state) {
    (void)state;
    ctl_end.answer_commands = true;
    handshake();
    const uint32_t tx_before = ctl_end.s.counters.tx_frames;
    assert_int_equal(send_command(1), BRACE_OK);
    (void)transfer(&host_end, &ctl_end, &to_ctl, NULL, NULL);
    link_session_poll(&ctl_end.s, now_us + LINK_ACK_DELAY_US, on_event, &ctl_end);
    /* the link_ack_t's fragments only */
    assert_int_equal(ctl_end.s.counters.tx_frames,
                     tx_before + link_session_fragments(&ctl_end.s, link_type_size(LINK_TYPE_LINK_ACK)));
}

static void test_datagram_is_delivered_without_ack_or_sequence(void **state) {
    (void)state;
    handshake();
    link_message m;
    memset(&m, 0, sizeof(m));
    m.status.utime = 99;
    const uint8_t rx_before = host_end.s.rx_expected;
    const uint32_t msgs = host_end.events[LINK_EVENT_MESSAGE];
    const uint32_t host_tx = host_end.s.counters.tx_frames;
    assert_int_equal(link_session_send_datagram(&ctl_end.s, LINK_TYPE_STATUS, &m), BRACE_OK);
    assert_true(link_session_idle(&ctl_end.s));
    run(5000, 100, NULL, NULL, NULL);
    assert_int_equal(host_end.events[LINK_EVENT_MESSAGE], msgs + 1u);
    assert_int_equal(host_end.last_flags, LINK_FLAG_DATAGRAM);
    assert_int_equal(host_end.s.rx_expected, rx_before);
    assert_int_equal(host_end.s.counters.tx_frames, host_tx); /* never acknowledged */
}

static void test_host_reports_peer_reset_when_the_controller_rebooted(void **state) {
    (void)state;
    handshake();
    link_session_init(&ctl_end.s, false, 0); /* the controller reboots */
    assert_int_equal(send_command(1), BRACE_OK);
    run(3000, 100, NULL, NULL, NULL);
    assert_int_equal(host_end.events[LINK_EVENT_PEER_RESET], 1);
    assert_false(host_end.s.in_session);
    assert_true(link_session_idle(&host_end.s));
    assert_int_equal(send_command(2), BRACE_ERR_STATE);
    assert_int_equal(ctl_end.n_delivered, 0); /* never acted upon */
    handshake();                              /* and the host can start again */
    assert_int_equal(send_command(3), BRACE_OK);
    run(3000, 100, NULL, NULL, NULL);
    assert_int_equal(ctl_end.n_delivered, 1);
}

static void ignore_event(void *ctx, const link_event *ev) {
    (void)ctx;
    (void)ev;
}

static void test_retransmit_timeout_does_not_back_off(void **state) {
    (void)state;
    link_session h;
    link_session_init(&h, true, 1000u);
    brace_hello_t hello;
    memset(&hello, 0, sizeof hello);
    assert_int_equal(link_session_send_hello(&h, &hello, 0u), BRACE_OK);
    /* no answer: the oldest frame is resent every RTO (v2: no doubling) */
    uint32_t seen = 0;
    for (uint64_t t = 0; t <= 5000u; t += 100u) {
        uint32_t before = h.counters.retransmits;
        link_session_poll(&h, t, ignore_event, NULL);
        if (h.counters.retransmits != before) {
            seen++;
            assert_int_equal(t, 1000u * seen);
        }
    }
    assert_int_equal(seen, 5u);
    assert_int_equal(h.rto_us, 1000u);
}

static void test_link_down_after_link_down_us_without_progress(void **state) {
    (void)state;
    handshake();
    assert_int_equal(send_command(1), BRACE_OK);
    const uint64_t sent = now_us;
    uint64_t down_at = 0;
    while (host_end.events[LINK_EVENT_LINK_DOWN] == 0u && now_us < sent + 2u * LINK_DOWN_US) {
        run(1000, 1000, drop_all, drop_all, NULL);
        down_at = now_us;
    }
    assert_int_equal(host_end.events[LINK_EVENT_LINK_DOWN], 1);
    assert_true(down_at - sent >= LINK_DOWN_US && down_at - sent < LINK_DOWN_US + LINK_RTO_HOST_US + 1000u);
    /* a silent peer gets the oldest frame only, once per RTO (a probe, no backoff) */
    assert_int_equal(host_end.s.counters.retransmits, LINK_DOWN_US / LINK_RTO_HOST_US);
    assert_false(host_end.s.in_session);
    assert_true(link_session_idle(&host_end.s));
}

static void test_undecodable_in_order_frame_is_acked_and_reported_not_delivered(void **state) {
    (void)state;
    handshake();
    /* a frame with a valid CRC and message check whose fingerprint is not a link type */
    uint8_t payload[20] = {0x01, 0x23, 0x45, 0x67, 0x89, 0xab, 0xcd, 0xef, 1, 2, 3, 4, 5, 6, 7, 8};
    const uint32_t check = link_crc32(payload, 16);
    for (uint32_t i = 0; i < 4u; i++) {
        payload[16u + i] = (uint8_t)(check >> (24u - 8u * i));
    }
    uint8_t wire[LINK_MAX_WIRE];
    const uint8_t seq = ctl_end.s.rx_expected;
    const link_frame f = {seq, 1, LINK_FLAG_DATA, payload, sizeof(payload)};
    const size_t n = link_frame_encode(&f, wire, sizeof(wire));
    deliver(&ctl_end, wire, n);
    assert_int_equal(ctl_end.events[LINK_EVENT_BAD_MESSAGE], 1);
    assert_int_equal(ctl_end.last_error, BRACE_ERR_UNKNOWN_TYPE);
    assert_int_equal(ctl_end.s.counters.rx_unknown_type, 1);
    assert_int_equal(ctl_end.s.rx_expected, (uint8_t)(seq + 1u));
    assert_int_equal(ctl_end.n_delivered, 0);
    payload[19] ^= 0x01u; /* the same with a wrong message check: rejected before decoding */
    const link_frame g = {(uint8_t)(seq + 1u), 1, LINK_FLAG_DATA, payload, sizeof(payload)};
    deliver(&ctl_end, wire, link_frame_encode(&g, wire, sizeof(wire)));
    assert_int_equal(ctl_end.events[LINK_EVENT_BAD_MESSAGE], 2);
    assert_int_equal(ctl_end.last_error, BRACE_ERR_CRC);
    assert_int_equal(ctl_end.s.counters.rx_msg_check_errors, 1);
    assert_int_equal(ctl_end.s.counters.rx_unknown_type, 1);
}

static void test_stale_ack_outside_the_window_releases_nothing(void **state) {
    (void)state;
    handshake();
    assert_int_equal(send_command(1), BRACE_OK); /* seq 1 in flight */
    uint8_t wire[LINK_MAX_WIRE];
    const link_frame stale = {0, 200, 0, NULL, 0};
    const size_t n = link_frame_encode(&stale, wire, sizeof(wire));
    deliver(&host_end, wire, n);
    assert_false(link_session_idle(&host_end.s));
}

static void test_tx_ring_wraps_and_counts_overflow(void **state) {
    (void)state;
    link_message m;
    memset(&m, 0, sizeof(m));
    uint32_t sent = 0;
    while (link_session_send_datagram(&ctl_end.s, LINK_TYPE_STATUS, &m) == BRACE_OK) {
        sent++;
    }
    assert_true(sent >= 2u);
    assert_int_equal(ctl_end.s.counters.tx_overflows, 1);
    /* drain one frame's worth, add another: it wraps around the end of the ring */
    const uint8_t *p;
    size_t k = link_session_tx_peek(&ctl_end.s, &p);
    link_session_tx_consume(&ctl_end.s, 400);
    assert_int_equal(link_session_send_datagram(&ctl_end.s, LINK_TYPE_STATUS, &m), BRACE_OK);
    link_rx rx;
    link_rx_init(&rx);
    uint32_t frames = 0;
    link_frame f;
    /* the first frame was cut by the partial consume: resync on its delimiter, then count */
    while ((k = link_session_tx_peek(&ctl_end.s, &p)) > 0u) {
        for (size_t i = 0; i < k; i++) {
            frames += link_rx_feed(&rx, p[i], &f) == BRACE_OK ? 1u : 0u;
        }
        link_session_tx_consume(&ctl_end.s, k);
    }
    /* consumed: the first frame and part of the second; seen: the rest of the second (rejected once)
     * and the other sent - 2 + 1 whole frames */
    assert_int_equal(frames, sent - 1u);
    assert_int_equal(
        rx.counters.cobs_errors + rx.counters.crc_errors + rx.counters.size_errors + rx.counters.flag_errors, 1);
}

static void test_controller_refuses_hello_answer_and_data_without_a_session(void **state) {
    (void)state;
    brace_hello_t h;
    memset(&h, 0, sizeof(h));
    assert_int_equal(link_session_send_hello(&ctl_end.s, &h, now_us), BRACE_ERR_STATE);
    link_message m;
    memset(&m, 0, sizeof(m));
    assert_int_equal(link_session_send(&ctl_end.s, LINK_TYPE_FAULT, &m, now_us, NULL), BRACE_ERR_STATE);
}

/* ---- the fragmented messages of protocol/vectors/frames.json: byte-exact from the sender ---- */
static void test_sender_fragments_every_vector_message_byte_exact(void **state) {
    (void)state;
    static uint8_t got[LINK_WINDOW * LINK_MAX_WIRE];
    for (size_t c = 0; c < LV_FRAGMENTED_CASES_COUNT; c++) {
        const lv_fragmented *v = &lv_fragmented_cases[c];
        link_session *s = &ctl_end.s;
        link_session_init(s, false, 0);
        s->in_session = s->rx_open = true;
        s->tx_seq = v->first_seq;
        s->rx_expected = v->ack;
        assert_int_equal(link_session_set_fragment(s, v->fragment), BRACE_OK);
        link_type t;
        link_message m;
        assert_int_equal(link_message_decode(v->payload, v->payload_len, &t, &m), BRACE_OK);
        assert_int_equal((int)t, v->type);
        if ((v->first_flags & LINK_FLAG_RESET) != 0u) {
            assert_int_equal(link_session_send_hello(s, &m.hello, 0u), BRACE_OK);
        } else {
            assert_int_equal(link_session_send(s, t, &m, 0u, NULL), BRACE_OK);
        }
        size_t n = 0;
        const uint8_t *p;
        size_t k;
        while ((k = link_session_tx_peek(s, &p)) > 0u) {
            memcpy(&got[n], p, k);
            n += k;
            link_session_tx_consume(s, k);
        }
        if (n != v->sent_len || memcmp(got, v->sent, n) != 0) {
            fail_msg("%s: %zu bytes sent differ from the vector's %zu", v->name, n, v->sent_len);
        }
        assert_int_equal(s->win_count, v->n_frames);
    }
}

/* ---- the session cases of protocol/vectors/frames.json ---- */
static void collect_headers(link_session *s, lv_hdr *out, size_t max, size_t *n) {
    link_rx rx;
    link_rx_init(&rx);
    *n = 0;
    const uint8_t *p;
    size_t k;
    while ((k = link_session_tx_peek(s, &p)) > 0u) {
        for (size_t i = 0; i < k; i++) {
            link_frame f;
            if (link_rx_feed(&rx, p[i], &f) == BRACE_OK && *n < max) {
                out[*n].seq = f.seq;
                out[*n].ack = f.ack;
                out[*n].flags = f.flags;
                (*n)++;
            }
        }
        link_session_tx_consume(s, k);
    }
}

static void assert_headers(const char *name, const lv_hdr *got, size_t n_got, const lv_hdr *want, size_t n_want) {
    if (n_got != n_want) {
        fail_msg("%s: %zu frames sent, vector says %zu", name, n_got, n_want);
    }
    for (size_t i = 0; i < n_got; i++) {
        if (got[i].seq != want[i].seq || got[i].ack != want[i].ack || got[i].flags != want[i].flags) {
            fail_msg("%s: frame %zu is seq %u ack %u flags %u, vector says %u %u %u", name, i, got[i].seq, got[i].ack,
                     got[i].flags, want[i].seq, want[i].ack, want[i].flags);
        }
    }
}

static void test_session_vectors_give_their_outcomes_replies_and_counters(void **state) {
    (void)state;
    for (size_t c = 0; c < LV_SESSIONS_COUNT; c++) {
        const lv_session *v = &lv_sessions[c];
        end *e = v->is_host ? &host_end : &ctl_end;
        setup(NULL);
        e->answer_hello = false;
        e->s.in_session = v->in_session != 0;
        e->s.rx_open = v->in_session != 0;
        e->s.rx_expected = v->rx_expected;
        for (size_t i = 0; i < v->n_steps; i++) {
            const lv_step *st = &v->steps[i];
            const uint32_t before_msg = e->events[LINK_EVENT_MESSAGE];
            const uint32_t before_dup = e->s.counters.rx_duplicates;
            const uint32_t before_ooo = e->s.counters.rx_out_of_order;
            const uint32_t before_reset = e->events[LINK_EVENT_PEER_RESET];
            const uint32_t before_bad = e->events[LINK_EVENT_BAD_MESSAGE];
            link_session_receive(&e->s, st->wire, st->wire_len, 0, on_event, e);
            bool ok = false;
            switch (st->outcome) {
                case LV_DELIVER:
                    ok = e->events[LINK_EVENT_MESSAGE] == before_msg + st->messages;
                    break;
                case LV_FRAGMENT:
                    ok = e->events[LINK_EVENT_MESSAGE] == before_msg;
                    break;
                case LV_BAD_MESSAGE:
                    ok = e->events[LINK_EVENT_BAD_MESSAGE] == before_bad + 1u;
                    break;
                case LV_DUPLICATE:
                    ok = e->s.counters.rx_duplicates == before_dup + 1u;
                    break;
                case LV_ORDER:
                    ok =
                        e->s.counters.rx_out_of_order == before_ooo + 1u && e->events[LINK_EVENT_MESSAGE] == before_msg;
                    break;
                case LV_NO_SESSION:
                    ok = e->events[LINK_EVENT_MESSAGE] == before_msg;
                    break;
                case LV_PEER_RESET:
                    ok = e->events[LINK_EVENT_PEER_RESET] == before_reset + 1u;
                    break;
            }
            if (!ok || e->s.rx_expected != st->rx_expected) {
                fail_msg("%s step %zu: outcome %d not seen or rx_expected %u != %u", v->name, i, (int)st->outcome,
                         e->s.rx_expected, st->rx_expected);
            }
            lv_hdr got[8];
            size_t n = 0;
            collect_headers(&e->s, got, 8, &n);
            assert_headers(v->name, got, n, st->tx_now, st->n_tx_now);
        }
        link_session_poll(&e->s, LINK_ACK_DELAY_US, on_event, e);
        lv_hdr got[8];
        size_t n = 0;
        collect_headers(&e->s, got, 8, &n);
        assert_headers(v->name, got, n, v->tx_after, v->n_tx_after);
        assert_int_equal(e->s.counters.rx_duplicates, v->rx_duplicates);
        assert_int_equal(e->s.counters.rx_out_of_order, v->rx_out_of_order);
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_handshake_sets_both_ends_in_session_and_acknowledges_both_hellos, setup),
        cmocka_unit_test_setup(test_host_hello_is_resent_until_the_controller_answer_arrives, setup),
        cmocka_unit_test_setup(test_commands_arrive_once_in_order_despite_loss, setup),
        cmocka_unit_test_setup(test_corrupted_frames_are_counted_and_recovered, setup),
        cmocka_unit_test_setup(test_duplicated_frames_are_delivered_once_and_counted, setup),
        cmocka_unit_test_setup(test_reordered_frames_are_naked_and_delivered_in_order, setup),
        cmocka_unit_test_setup(test_mixed_faults_both_ways_with_answers_still_deliver_exactly_once, setup),
        cmocka_unit_test_setup(test_window_takes_32_frames_of_at_most_8_messages_until_acked, setup),
        cmocka_unit_test_setup(test_lost_frame_is_resent_unchanged_after_the_rto, setup),
        cmocka_unit_test_setup(test_nak_resends_exactly_the_missing_frame_before_the_rto, setup),
        cmocka_unit_test_setup(test_pure_ack_leaves_within_the_ack_delay, setup),
        cmocka_unit_test_setup(test_answer_in_the_callback_carries_the_ack_and_no_pure_ack_follows, setup),
        cmocka_unit_test_setup(test_datagram_is_delivered_without_ack_or_sequence, setup),
        cmocka_unit_test_setup(test_host_reports_peer_reset_when_the_controller_rebooted, setup),
        cmocka_unit_test_setup(test_link_down_after_link_down_us_without_progress, setup),
        cmocka_unit_test(test_retransmit_timeout_does_not_back_off),
        cmocka_unit_test_setup(test_undecodable_in_order_frame_is_acked_and_reported_not_delivered, setup),
        cmocka_unit_test_setup(test_stale_ack_outside_the_window_releases_nothing, setup),
        cmocka_unit_test_setup(test_tx_ring_wraps_and_counts_overflow, setup),
        cmocka_unit_test_setup(test_controller_refuses_hello_answer_and_data_without_a_session, setup),
        cmocka_unit_test_setup(test_session_vectors_give_their_outcomes_replies_and_counters, setup),
        cmocka_unit_test_setup(test_sender_fragments_every_vector_message_byte_exact, setup),
        cmocka_unit_test_setup(test_fragments_of_the_controller_answer_that_come_first_are_kept, setup),
        cmocka_unit_test_setup(test_a_message_is_refused_whole_when_its_fragments_do_not_fit, setup),
        cmocka_unit_test_setup(test_fragment_size_is_bounded_by_the_window_and_the_payload, setup),
        cmocka_unit_test_setup(test_timeout_resends_every_frame_that_waited_an_rto_on_a_damaging_line, setup),
        cmocka_unit_test_setup(test_timeout_resends_only_the_oldest_to_a_slow_peer_on_a_clean_line, setup),
        cmocka_unit_test_setup(test_timeout_probes_a_silent_peer_with_the_oldest_frame_only, setup),
        cmocka_unit_test_setup(test_fragmented_messages_cross_a_lossy_link_once_in_order, setup),
    };
    return cmocka_run_group_tests_name("link_session", tests, NULL, NULL);
}
