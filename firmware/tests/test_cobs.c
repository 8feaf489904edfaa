/* COBS: the paper/Wikipedia examples of protocol/vectors/frames.json, malformed input, buffer limits. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "cobs.h"
#include "../build/host/gen/link_vectors.h"

static void test_cobs_encode_matches_published_examples(void **state) {
    (void)state;
    uint8_t out[600];
    for (size_t i = 0; i < LV_COBS_CASES_COUNT; i++) {
        const lv_cobs *c = &lv_cobs_cases[i];
        const size_t n = cobs_encode(c->dec, c->dec_len, out, sizeof(out));
        if (n != c->enc_len || memcmp(out, c->enc, n) != 0) {
            fail_msg("%s: encoded %zu bytes, want %zu", c->name, n, c->enc_len);
        }
        assert_true(n <= COBS_MAX_ENCODED(c->dec_len));
        assert_null(memchr(out, 0, n));
    }
}

static void test_cobs_decode_matches_published_examples(void **state) {
    (void)state;
    uint8_t out[600];
    for (size_t i = 0; i < LV_COBS_CASES_COUNT + LV_COBS_DECODE_ONLY_COUNT; i++) {
        const lv_cobs *c = i < LV_COBS_CASES_COUNT ? &lv_cobs_cases[i] : &lv_cobs_decode_only[i - LV_COBS_CASES_COUNT];
        size_t n = 9999;
        const brace_err err = cobs_decode(c->enc, c->enc_len, out, sizeof(out), &n);
        if (err != BRACE_OK || n != c->dec_len || (n > 0 && memcmp(out, c->dec, n) != 0)) {
            fail_msg("%s: err %d, decoded %zu bytes, want %zu", c->name, (int)err, n, c->dec_len);
        }
    }
}

static void test_cobs_decode_rejects_malformed_vectors(void **state) {
    (void)state;
    uint8_t out[600];
    size_t n = 0;
    for (size_t i = 0; i < LV_COBS_INVALID_COUNT; i++) {
        const lv_cobs_bad *c = &lv_cobs_invalid[i];
        if (cobs_decode(c->enc, c->enc_len, out, sizeof(out), &n) != BRACE_ERR_COBS) {
            fail_msg("%s: not rejected as a stuffing error", c->name);
        }
    }
}

static void test_cobs_encode_returns_zero_when_output_too_small(void **state) {
    (void)state;
    const uint8_t in[4] = {0x11, 0x22, 0x00, 0x33};
    uint8_t out[8];
    assert_int_equal(cobs_encode(in, sizeof(in), out, 4), 0);
    assert_int_equal(cobs_encode(in, sizeof(in), out, 0), 0);
    assert_int_equal(cobs_encode(in, sizeof(in), out, 5), 5); /* exact fit */
}

static void test_cobs_decode_size_error_when_output_too_small_and_structure_checked_first(void **state) {
    (void)state;
    const uint8_t good[5] = {0x03, 0x11, 0x22, 0x02, 0x33};
    const uint8_t bad[5] = {0x03, 0x11, 0x22, 0x09, 0x33};
    uint8_t out[3];
    size_t n = 0;
    assert_int_equal(cobs_decode(good, sizeof(good), out, sizeof(out), &n), BRACE_ERR_SIZE);
    assert_int_equal(cobs_decode(bad, sizeof(bad), out, sizeof(out), &n), BRACE_ERR_COBS);
}

static void test_cobs_round_trips_every_length_and_zero_pattern(void **state) {
    (void)state;
    static uint8_t in[700], enc[720], dec[700];
    for (size_t len = 0; len <= sizeof(in); len += (len < 520u ? 1u : 37u)) {
        for (uint32_t pattern = 0; pattern < 4u; pattern++) {
            for (size_t i = 0; i < len; i++) {
                in[i] = (uint8_t)((pattern == 0u)   ? 0u
                                  : (pattern == 1u) ? (i % 255u) + 1u
                                  : (pattern == 2u) ? ((i % 97u) == 0u ? 0u : 0x5Au)
                                                    : (uint8_t)(i * 7u));
            }
            const size_t n = cobs_encode(in, len, enc, sizeof(enc));
            assert_true(n >= 1u && n <= COBS_MAX_ENCODED(len));
            assert_null(memchr(enc, 0, n));
            size_t m = 0;
            assert_int_equal(cobs_decode(enc, n, dec, sizeof(dec), &m), BRACE_OK);
            assert_int_equal(m, len);
            assert_memory_equal(dec, in, len);
        }
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cobs_encode_matches_published_examples),
        cmocka_unit_test(test_cobs_decode_matches_published_examples),
        cmocka_unit_test(test_cobs_decode_rejects_malformed_vectors),
        cmocka_unit_test(test_cobs_encode_returns_zero_when_output_too_small),
        cmocka_unit_test(test_cobs_decode_size_error_when_output_too_small_and_structure_checked_first),
        cmocka_unit_test(test_cobs_round_trips_every_length_and_zero_pattern),
    };
    return cmocka_run_group_tests_name("cobs", tests, NULL, NULL);
}
