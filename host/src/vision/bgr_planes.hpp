// Splitting 16 interleaved B, G, R pixels (48 bytes) into one 16-byte vector per channel with byte
// shuffles (SSSE3): the first step of the vector lookups.
#pragma once

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>

#include <cstdint>

namespace brace::vision {

// The shuffle of each channel out of each of the three source vectors (-128: no byte).
struct BgrShuffles {
    __m128i m[3][3]; // [channel][source vector]
    BgrShuffles() {
        for (int c = 0; c < 3; ++c) {
            for (int v = 0; v < 3; ++v) {
                alignas(16) std::int8_t lanes[16];
                for (int j = 0; j < 16; ++j) {
                    const int byte = 3 * j + c;
                    lanes[j] = byte / 16 == v ? static_cast<std::int8_t>(byte % 16) : static_cast<std::int8_t>(-128);
                }
                m[c][v] = _mm_load_si128(reinterpret_cast<const __m128i *>(lanes));
            }
        }
    }
};

// ch[0], ch[1], ch[2] = the B, G, R bytes of the 16 pixels at q.
__attribute__((target("ssse3"))) inline void split_bgr16(const BgrShuffles &sh, const std::uint8_t *q, __m128i ch[3]) {
    const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i *>(q));
    const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i *>(q + 16));
    const __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i *>(q + 32));
    for (int c = 0; c < 3; ++c) {
        ch[c] = _mm_or_si128(_mm_or_si128(_mm_shuffle_epi8(a0, sh.m[c][0]), _mm_shuffle_epi8(a1, sh.m[c][1])),
                             _mm_shuffle_epi8(a2, sh.m[c][2]));
    }
}

} // namespace brace::vision
#endif
