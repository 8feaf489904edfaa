// A serial port for the controller link: termios raw 8N1, non-blocking, any tty, USB-serial
// adapter or pty. RAII: the descriptor closes with the object. Errors are returned, not thrown.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace brace::link {

constexpr unsigned kLinkBaud = 1000000; // protocol/LINK.md default

class SerialPort {
public:
    // Opens path (following symlinks such as /dev/brace-controller) raw at baud. On failure returns
    // nullopt and sets *error to "cannot open PATH (reason)".
    static std::optional<SerialPort> open(const std::string &path, unsigned baud, std::string *error);

    SerialPort(SerialPort &&other) noexcept;
    SerialPort &operator=(SerialPort &&other) noexcept;
    SerialPort(const SerialPort &) = delete;
    SerialPort &operator=(const SerialPort &) = delete;
    ~SerialPort();

    enum class Io { ok, hangup };
    // Appends whatever bytes are available (waiting at most timeout_ms for the first) to out.
    // hangup: the device went away (unplugged, the pty's other end closed).
    Io read_some(std::vector<uint8_t> &out, int timeout_ms);
    // Writes all n bytes, waiting at most timeout_ms in total for the port to accept them.
    Io write_all(const uint8_t *data, size_t n, int timeout_ms);

    int fd() const { return fd_; }
    const std::string &path() const { return path_; }

private:
    SerialPort(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
    int fd_ = -1;
    std::string path_;
};

// True when path names an existing device (a dangling symlink is not one).
bool device_present(const std::string &path);

} // namespace brace::link
