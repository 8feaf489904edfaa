/* The C link session's handshake under loss: a controller hello resent because the host's
 * acknowledgement was late or lost is a duplicate, not a new session. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <string.h>

#include "link_session.h"

static link_session host, ctl;
static int delivered[LINK_TYPE_COUNT];

static void count_event(void *ctx, const link_event *ev) {
    (void)ctx;
    if (ev->kind == LINK_EVENT_MESSAGE && ev->type < LINK_TYPE_COUNT) {
        delivered[ev->type]++;
    }
}

/* Move everything a has queued into b (or drop it). */
static void carry(link_session *a, link_session *b, uint64_t now, int drop) {
    const uint8_t *p = NULL;
    size_t n;
    while ((n = link_session_tx_peek(a, &p)) > 0u) {
        if (!drop) {
            link_session_receive(b, p, n, now, count_event, NULL);
        }
        link_session_tx_consume(a, n);
    }
}

static void test_resent_controller_hello_is_a_duplicate_not_a_new_session(void **state) {
    (void)state;
    memset(delivered, 0, sizeof delivered);
    link_session_init(&host, true, 0);
    link_session_init(&ctl, false, 0);
    link_message m;
    memset(&m, 0, sizeof m);
    m.hello.role = BRACE_HELLO_T_ROLE_HOST;
    m.hello.protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
    link_types_fill_fingerprints(&m.hello);
    assert_int_equal(link_session_send_hello(&host, &m.hello, 0), BRACE_OK);
    carry(&host, &ctl, 0, 0);
    memset(delivered, 0, sizeof delivered); /* from here on: what the host delivers */
    m.hello.role = BRACE_HELLO_T_ROLE_CONTROLLER;
    assert_int_equal(link_session_send_hello(&ctl, &m.hello, 0), BRACE_OK);
    memset(&m, 0, sizeof m);
    assert_int_equal(link_session_send(&ctl, LINK_TYPE_LINK_ACK, &m, 0, NULL), BRACE_OK); /* after the hello */
    carry(&ctl, &host, 10, 0);
    assert_int_equal(delivered[LINK_TYPE_HELLO], 1);
    assert_int_equal(delivered[LINK_TYPE_LINK_ACK], 1);
    link_session_poll(&host, 2000, count_event, NULL);
    carry(&host, &ctl, 2000, 1);                       /* the host's acknowledgement is lost */
    link_session_poll(&ctl, 25000, count_event, NULL); /* RTO: the oldest frame (the hello's first) again */
    carry(&ctl, &host, 25010, 0);
    assert_int_equal(delivered[LINK_TYPE_HELLO], 1);    /* not a new session ... */
    assert_int_equal(delivered[LINK_TYPE_LINK_ACK], 1); /* ... and nothing delivered twice */
    /* (v2: the hello and the link_ack_t are fragmented; selective repeat resends one frame) */
    const size_t frames = link_session_fragments(&ctl, link_type_size(LINK_TYPE_HELLO)) +
                          link_session_fragments(&ctl, link_type_size(LINK_TYPE_LINK_ACK));
    assert_int_equal(host.rx_expected, frames);
    assert_int_equal(host.counters.rx_duplicates, 1);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resent_controller_hello_is_a_duplicate_not_a_new_session),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
