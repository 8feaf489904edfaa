// The C++ link: handshake check texts, and a ControllerClient over a pty against a controller-role
// C session (the same codec as the firmware): hello, requests answered by link_ack_t, keepalives,
// hangup when the other end closes.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>

#include "brace/link.hpp"

using namespace brace::link;

TEST(HelloCheck, SameBuildIsAccepted) {
    brace_hello_t h = host_hello(0);
    h.role = BRACE_HELLO_T_ROLE_CONTROLLER;
    EXPECT_FALSE(check_hello(h));
}

TEST(HelloCheck, OtherProtocolIsRefusedNamingBothVersions) {
    brace_hello_t h = host_hello(0);
    h.protocol_version = 7;
    const auto err = check_hello(h);
    ASSERT_TRUE(err);
    const std::string ours = schema_id(h.type_fingerprint, h.num_types);
    EXPECT_EQ(*err, "controller speaks link protocol 7 with schema " + ours + ", this host speaks " +
                        std::to_string(BRACE_HELLO_T_PROTOCOL_VERSION) + " with schema " + ours +
                        " (firmware and host built from different protocol/ revisions); "
                        "flash firmware built from this tree (make flash)");
}

TEST(HelloCheck, OtherSchemaIsRefused) {
    brace_hello_t h = host_hello(0);
    h.type_fingerprint[2] ^= 1;
    EXPECT_TRUE(check_hello(h));
    h = host_hello(0);
    h.num_types = 6;
    EXPECT_TRUE(check_hello(h));
}

TEST(SchemaId, IsTheCrcOfTheBigEndianFingerprints) {
    // One fingerprint whose big-endian bytes spell "12345678"; the expected CRC is computed bitwise
    // from the CRC-16/CCITT-FALSE definition (poly 0x1021, init 0xFFFF, no reflection, no xor).
    const int64_t fp = 0x3132333435363738;
    uint16_t crc = 0xFFFF;
    for (char c : std::string("12345678")) {
        crc ^= static_cast<uint16_t>(static_cast<uint8_t>(c) << 8);
        for (int b = 0; b < 8; b++) {
            crc = static_cast<uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
        }
    }
    char want[8];
    std::snprintf(want, sizeof(want), "%04x", crc);
    EXPECT_EQ(schema_id(&fp, 1), want);
}

TEST(FirmwareVersion, IsMajorMinorPatch) {
    EXPECT_EQ(firmware_version_text((1 << 16) | (2 << 8) | 3), "1.2.3");
}

namespace {

// A controller-role session on the pty master, answering hello and every request with link_ack_t.
struct FakeController {
    int fd;
    Session s{false, 0};
    int requests = 0;
    int keepalives = 0;

    void step() {
        uint8_t buf[4096];
        const ssize_t n = ::read(fd, buf, sizeof(buf));
        std::vector<Event> evs;
        if (n > 0) {
            evs = s.receive(buf, static_cast<size_t>(n), monotonic_us());
        }
        for (const Event &ev : evs) {
            if (ev.kind != LINK_EVENT_MESSAGE) {
                continue;
            }
            if (ev.type == LINK_TYPE_HELLO) {
                brace_hello_t h = host_hello(monotonic_us());
                h.role = BRACE_HELLO_T_ROLE_CONTROLLER;
                h.boot_id = 1234;
                s.send_hello(h, monotonic_us());
            } else {
                requests++;
                if (ev.type == LINK_TYPE_COMMAND && ev.msg.command.op == BRACE_COMMAND_T_KEEPALIVE) {
                    keepalives++;
                }
                link_message m;
                std::memset(&m, 0, sizeof(m));
                m.link_ack.request_seq = static_cast<int8_t>(ev.seq);
                m.link_ack.code = BRACE_LINK_ACK_T_OK;
                m.link_ack.queue_free = 3;
                s.send(LINK_TYPE_LINK_ACK, m, monotonic_us(), nullptr);
            }
        }
        s.poll(monotonic_us());
        const auto tx = s.take_tx();
        if (!tx.empty()) {
            ASSERT_EQ(::write(fd, tx.data(), tx.size()), static_cast<ssize_t>(tx.size()));
        }
    }
};

struct PtyPair {
    int master = -1;
    std::string slave;
    PtyPair() {
        int s = -1;
        char name[128];
        EXPECT_EQ(openpty(&master, &s, name, nullptr, nullptr), 0);
        termios t{};
        tcgetattr(s, &t);
        cfmakeraw(&t);
        tcsetattr(s, TCSANOW, &t);
        ::close(s);
        fcntl(master, F_SETFL, O_NONBLOCK);
        slave = name;
    }
    ~PtyPair() {
        if (master >= 0) {
            ::close(master);
        }
    }
};

} // namespace

TEST(ControllerClient, HandshakeRequestAckAndKeepalivesOverAPty) {
    PtyPair pty;
    std::string error;
    auto port = SerialPort::open(pty.slave, kLinkBaud, &error);
    ASSERT_TRUE(port) << error;
    ControllerClient client(std::move(*port));
    FakeController ctl{pty.master};
    client.start_handshake();
    std::optional<brace_hello_t> hello;
    for (int i = 0; i < 200 && !hello; i++) {
        ctl.step();
        for (const Event &ev : client.pump(2)) {
            if (ev.kind == LINK_EVENT_MESSAGE && ev.type == LINK_TYPE_HELLO) {
                hello = ev.msg.hello;
            }
        }
    }
    ASSERT_TRUE(hello);
    EXPECT_EQ(hello->boot_id, 1234);
    EXPECT_TRUE(client.in_session());

    link_message m;
    std::memset(&m, 0, sizeof(m));
    m.command.op = BRACE_COMMAND_T_STATUS;
    auto seq = client.send(LINK_TYPE_COMMAND, m);
    ASSERT_TRUE(seq);
    std::optional<brace_link_ack_t> answer;
    for (int i = 0; i < 200 && !answer; i++) {
        ctl.step();
        for (const Event &ev : client.pump(2)) {
            if (ev.kind == LINK_EVENT_MESSAGE && ev.type == LINK_TYPE_LINK_ACK &&
                static_cast<uint8_t>(ev.msg.link_ack.request_seq) == *seq) {
                answer = ev.msg.link_ack;
            }
        }
    }
    ASSERT_TRUE(answer);
    EXPECT_EQ(answer->queue_free, 3);

    // Silence from the caller: the client keeps the link alive on its own, one keepalive per
    // kKeepaliveUs of quiet. Counted until 6 have come, not over a fixed time, so that a machine
    // that deschedules this process for a while (seen: 180 ms) only makes the test take longer.
    const uint64_t start = monotonic_us(), give_up = start + 5000000;
    const int before = ctl.keepalives;
    while (ctl.keepalives - before < 6 && monotonic_us() < give_up) {
        ctl.step();
        client.pump(2);
    }
    const uint64_t took = monotonic_us() - start;
    EXPECT_EQ(ctl.keepalives - before, 6);
    EXPECT_GE(took, 5 * kKeepaliveUs); // not more often than one per period
    const RttWindow rtt = client.take_rtt();
    EXPECT_GE(rtt.count, 5u);
    EXPECT_GT(rtt.max_ms, 0.0);
    EXPECT_EQ(client.take_rtt().count, 0u);
}

TEST(ControllerClient, ClosedOtherEndIsAHangup) {
    auto pty = std::make_unique<PtyPair>();
    std::string error;
    auto port = SerialPort::open(pty->slave, kLinkBaud, &error);
    ASSERT_TRUE(port) << error;
    ControllerClient client(std::move(*port));
    pty.reset(); // the controller end goes away
    for (int i = 0; i < 50 && !client.hung_up(); i++) {
        client.pump(5);
    }
    EXPECT_TRUE(client.hung_up());
}

TEST(SerialPort, MissingDeviceIsAClearError) {
    std::string error;
    EXPECT_FALSE(SerialPort::open("/nonexistent/brace-controller", kLinkBaud, &error));
    EXPECT_EQ(error, "cannot open /nonexistent/brace-controller (No such file or directory)");
    EXPECT_FALSE(device_present("/nonexistent/brace-controller"));
}
