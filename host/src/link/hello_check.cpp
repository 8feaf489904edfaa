// The handshake check of protocol/LINK.md step 3 and the host's own hello.
#include <cstdio>
#include <cstring>
#include <vector>

extern "C" {
#include "crc16.h"
}
#include "brace/link.hpp"

namespace brace::link {

brace_hello_t host_hello(uint64_t now_us) {
    brace_hello_t h;
    std::memset(&h, 0, sizeof(h));
    h.utime = static_cast<int64_t>(now_us);
    h.role = BRACE_HELLO_T_ROLE_HOST;
    h.protocol_version = BRACE_HELLO_T_PROTOCOL_VERSION;
    link_types_fill_fingerprints(&h);
    return h;
}

std::string schema_id(const int64_t *fingerprints, int count) {
    std::vector<uint8_t> bytes;
    for (int i = 0; i < count; i++) {
        const auto v = static_cast<uint64_t>(fingerprints[i]);
        for (int b = 7; b >= 0; b--) {
            bytes.push_back(static_cast<uint8_t>(v >> (8 * b)));
        }
    }
    char text[8];
    std::snprintf(text, sizeof(text), "%04x", crc16_ccitt(bytes.data(), bytes.size()));
    return text;
}

std::optional<std::string> check_hello(const brace_hello_t &theirs) {
    const brace_hello_t ours = host_hello(0);
    int n = theirs.num_types;
    n = n < 0 ? 0 : (n > BRACE_HELLO_T_MAX_TYPES ? BRACE_HELLO_T_MAX_TYPES : n);
    bool same = theirs.protocol_version == ours.protocol_version && n == ours.num_types;
    for (int i = 0; same && i < n; i++) {
        same = theirs.type_fingerprint[i] == ours.type_fingerprint[i];
    }
    if (same) {
        return std::nullopt;
    }
    return "controller speaks link protocol " + std::to_string(theirs.protocol_version) + " with schema " +
           schema_id(theirs.type_fingerprint, n) + ", this host speaks " + std::to_string(ours.protocol_version) +
           " with schema " + schema_id(ours.type_fingerprint, ours.num_types) +
           " (firmware and host built from different protocol/ revisions); "
           "flash firmware built from this tree (make flash)";
}

std::string firmware_version_text(int32_t version) {
    const auto v = static_cast<uint32_t>(version);
    return std::to_string((v >> 16) & 0xFFu) + "." + std::to_string((v >> 8) & 0xFFu) + "." + std::to_string(v & 0xFFu);
}

} // namespace brace::link
