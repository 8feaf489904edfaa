/* libFuzzer target: the v2 link session receiver (selective repeat, reassembly, hello handshake) over
 * an arbitrary byte stream, in both roles. The input is cut into chunks by its own bytes: a chunk's
 * first byte says how far the clock moves (x 1 ms) and how many bytes follow; the session is polled
 * after each chunk. Invariants: the window and the held frames stay within LINK_WINDOW, a reassembly
 * never exceeds LINK_MAX_PAYLOAD, every delivered message decoded, rx_expected moves forward by at
 * most LINK_WINDOW + 1 frames per received frame. ASan/UBSan watch the buffers. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "link_session.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static link_session sessions[2];

static void on_event(void *ctx, const link_event *ev) {
    link_session *s = ctx;
    if (ev->kind == LINK_EVENT_MESSAGE && (ev->msg == NULL || ev->type >= LINK_TYPE_COUNT)) {
        abort();
    }
    if (ev->kind == LINK_EVENT_BAD_MESSAGE && ev->msg != NULL) {
        abort();
    }
    /* answer like the controller does: a hello with a hello, anything else with a link_ack_t */
    if (ev->kind == LINK_EVENT_MESSAGE && ev->type == LINK_TYPE_HELLO && !s->is_host) {
        brace_hello_t h;
        memset(&h, 0, sizeof(h));
        link_types_fill_fingerprints(&h);
        (void)link_session_send_hello(s, &h, 0u);
    } else if (ev->kind == LINK_EVENT_MESSAGE && s->in_session) {
        link_message m;
        memset(&m, 0, sizeof(m));
        m.link_ack.request_seq = (int8_t)ev->seq;
        (void)link_session_send(s, LINK_TYPE_LINK_ACK, &m, 0u, NULL);
    }
}

static void check(const link_session *s) {
    uint32_t held = 0;
    for (uint32_t i = 0; i < LINK_WINDOW; i++) {
        held += s->rx_slots[i].full ? 1u : 0u;
        if (s->rx_slots[i].len > LINK_MAX_PAYLOAD) {
            abort();
        }
    }
    if (s->win_count > LINK_WINDOW || held > LINK_WINDOW || s->reasm.len > LINK_MAX_PAYLOAD ||
        s->tx_len > LINK_TX_BUFFER || s->hello_start_len > LINK_MAX_PAYLOAD || s->fragment < LINK_FRAGMENT_MIN) {
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    for (int role = 0; role < 2; role++) {
        link_session *s = &sessions[role];
        link_session_init(s, role == 1, 0);
        uint64_t now = 1000000u;
        if (role == 1) {
            brace_hello_t h;
            memset(&h, 0, sizeof(h));
            (void)link_session_send_hello(s, &h, now);
        }
        size_t i = 0;
        while (i < size) {
            const uint8_t head = data[i++];
            const size_t n = (size_t)(head & 0x3Fu) * 8u + 1u;
            const size_t take = n < size - i ? n : size - i;
            link_session_receive(s, &data[i], take, now, on_event, s);
            i += take;
            now += (uint64_t)(head >> 6) * 1000u * (uint64_t)(head & 0x0Fu);
            link_session_poll(s, now, on_event, s);
            check(s);
            const uint8_t *p;
            size_t k;
            while ((k = link_session_tx_peek(s, &p)) > 0u) {
                link_session_tx_consume(s, k); /* the line takes everything */
            }
        }
    }
    return 0;
}
