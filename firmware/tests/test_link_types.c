/* Link types: fingerprints and LCM decode/encode against protocol/vectors/frames.json. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "link_frame.h"
#include "link_types.h"
#include "../build/host/gen/link_vectors.h"

static int64_t utime_of(link_type t, const link_message *m) {
    switch (t) {
        case LINK_TYPE_HELLO:
            return m->hello.utime;
        case LINK_TYPE_JOINT_CONFIG:
            return m->joint_config.utime;
        case LINK_TYPE_SEGMENT:
            return m->segment.utime;
        case LINK_TYPE_COMMAND:
            return m->command.utime;
        case LINK_TYPE_LINK_ACK:
            return m->link_ack.utime;
        case LINK_TYPE_STATUS:
            return m->status.utime;
        case LINK_TYPE_FAULT:
            return m->fault.utime;
        case LINK_TYPE_COUNT:
            break;
    }
    return -12345;
}

static void test_link_type_fingerprints_match_vector_table_in_link_md_order(void **state) {
    (void)state;
    assert_int_equal(sizeof(lv_fingerprints) / sizeof(lv_fingerprints[0]), LINK_TYPE_COUNT);
    for (unsigned t = 0; t < (unsigned)LINK_TYPE_COUNT; t++) {
        assert_true((uint64_t)link_type_fingerprint((link_type)t) == lv_fingerprints[t]);
    }
    assert_string_equal(link_type_name(LINK_TYPE_SEGMENT), "segment_t");
    assert_string_equal(link_type_name(LINK_TYPE_COUNT), "unknown");
}

static void test_every_vector_payload_decodes_to_its_type_and_reencodes_byte_exact(void **state) {
    (void)state;
    unsigned seen = 0;
    for (size_t i = 0; i < LV_FRAMES_COUNT; i++) {
        const lv_frame *v = &lv_frames[i];
        if (v->type < 0) {
            continue;
        }
        link_type t = LINK_TYPE_COUNT;
        link_message m;
        const brace_err err = link_message_decode(v->payload, v->payload_len, &t, &m);
        if (err != BRACE_OK || (int)t != v->type) {
            fail_msg("%s: err %d type %d want %d", v->name, (int)err, (int)t, v->type);
        }
        assert_true(utime_of(t, &m) == v->utime);
        uint8_t out[LINK_MAX_PAYLOAD];
        const size_t n = link_message_encode(t, &m, out, sizeof(out));
        assert_int_equal(n, v->payload_len);
        assert_memory_equal(out, v->payload, n);
        seen |= 1u << (unsigned)t;
    }
    assert_int_equal(seen, (1u << LINK_TYPE_COUNT) - 1u); /* every link type has a vector */
}

static void test_message_level_rejects_of_the_vectors_give_their_reason(void **state) {
    (void)state;
    uint8_t scratch[LINK_MAX_FRAME];
    unsigned checked = 0;
    for (size_t i = 0; i < LV_REJECTS_COUNT; i++) {
        const lv_reject *v = &lv_rejects[i];
        if (!v->message) {
            continue;
        }
        link_frame f;
        assert_int_equal(link_frame_decode(v->stuffed, v->len, scratch, sizeof(scratch), &f), BRACE_OK);
        link_type t;
        link_message m;
        if (link_message_decode(f.payload, f.payload_len, &t, &m) != v->reason) {
            fail_msg("%s: not rejected with %d", v->name, (int)v->reason);
        }
        checked++;
    }
    assert_true(checked >= 4u);
}

static void test_message_check_is_crc32_and_matches_every_vector(void **state) {
    (void)state;
    assert_true(link_crc32((const uint8_t *)"123456789", 9) == 0xCBF43926u); /* the published check value */
    for (size_t i = 0; i < LV_CRC32S_COUNT; i++) {
        if (link_crc32(lv_crc32s[i].data, lv_crc32s[i].len) != lv_crc32s[i].crc) {
            fail_msg("%s: crc32 differs from the vector", lv_crc32s[i].name);
        }
    }
}

static void test_decode_rejects_short_and_oversized_payloads(void **state) {
    (void)state;
    uint8_t buf[LINK_MAX_PAYLOAD + 1u] = {0};
    link_type t;
    link_message m;
    assert_int_equal(link_message_decode(buf, 7, &t, &m), BRACE_ERR_SIZE);
    assert_int_equal(link_message_decode(buf, sizeof(buf), &t, &m), BRACE_ERR_SIZE);
    assert_int_equal(link_message_decode(NULL, 8, &t, &m), BRACE_ERR_BAD_ARG);
}

static void test_encode_returns_zero_when_the_buffer_is_too_small(void **state) {
    (void)state;
    link_message m;
    memset(&m, 0, sizeof(m));
    uint8_t out[LINK_MAX_PAYLOAD];
    assert_int_equal(link_message_encode(LINK_TYPE_COMMAND, &m, out, 20), 0);
    assert_int_equal(link_message_encode(LINK_TYPE_COMMAND, &m, out, 21), 21);
    assert_int_equal(link_message_encode(LINK_TYPE_COUNT, &m, out, sizeof(out)), 0);
}

static void test_fill_fingerprints_lists_the_link_types_and_zeroes_the_rest(void **state) {
    (void)state;
    brace_hello_t h;
    memset(&h, 0x5A, sizeof(h));
    link_types_fill_fingerprints(&h);
    assert_int_equal(h.num_types, LINK_TYPE_COUNT);
    for (unsigned i = 0; i < 16u; i++) {
        const uint64_t want = i < (unsigned)LINK_TYPE_COUNT ? lv_fingerprints[i] : 0u;
        assert_true((uint64_t)h.type_fingerprint[i] == want);
    }
}

static void test_payload_fingerprint_reads_big_endian(void **state) {
    (void)state;
    const uint8_t p[8] = {0xa0, 0xa3, 0x95, 0x6f, 0x99, 0x5d, 0x23, 0x5e};
    assert_true((uint64_t)link_payload_fingerprint(p, 8) == 0xa0a3956f995d235eull);
    assert_true(link_payload_fingerprint(p, 7) == 0);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_link_type_fingerprints_match_vector_table_in_link_md_order),
        cmocka_unit_test(test_every_vector_payload_decodes_to_its_type_and_reencodes_byte_exact),
        cmocka_unit_test(test_message_check_is_crc32_and_matches_every_vector),
        cmocka_unit_test(test_message_level_rejects_of_the_vectors_give_their_reason),
        cmocka_unit_test(test_decode_rejects_short_and_oversized_payloads),
        cmocka_unit_test(test_encode_returns_zero_when_the_buffer_is_too_small),
        cmocka_unit_test(test_fill_fingerprints_lists_the_link_types_and_zeroes_the_rest),
        cmocka_unit_test(test_payload_fingerprint_reads_big_endian),
    };
    return cmocka_run_group_tests_name("link_types", tests, NULL, NULL);
}
