// termios serial port: raw 8N1, no flow control, VMIN=0/VTIME=0, non-blocking descriptor.
#include "brace/serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace brace::link {
namespace {

speed_t speed_for(unsigned baud) {
    switch (baud) {
        case 9600:
            return B9600;
        case 57600:
            return B57600;
        case 115200:
            return B115200;
        case 230400:
            return B230400;
        case 460800:
            return B460800;
        case 500000:
            return B500000;
        case 921600:
            return B921600;
        case 1000000:
            return B1000000;
        case 2000000:
            return B2000000;
        default:
            return B0;
    }
}

bool make_raw(int fd, unsigned baud, std::string *error) {
    termios t{};
    if (tcgetattr(fd, &t) != 0) {
        *error = std::string("not a serial device (") + std::strerror(errno) + ")";
        return false;
    }
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
    t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    const speed_t speed = speed_for(baud);
    if (speed == B0) {
        *error = "unsupported baud rate " + std::to_string(baud);
        return false;
    }
    cfsetispeed(&t, speed);
    cfsetospeed(&t, speed);
    if (tcsetattr(fd, TCSANOW, &t) != 0) {
        *error = std::string("cannot configure the port (") + std::strerror(errno) + ")";
        return false;
    }
    return true;
}

} // namespace

std::optional<SerialPort> SerialPort::open(const std::string &path, unsigned baud, std::string *error) {
    const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        *error = "cannot open " + path + " (" + std::strerror(errno) + ")";
        return std::nullopt;
    }
    std::string why;
    if (!make_raw(fd, baud, &why)) {
        ::close(fd);
        *error = "cannot open " + path + " (" + why + ")";
        return std::nullopt;
    }
    tcflush(fd, TCIOFLUSH);
    return SerialPort(fd, path);
}

SerialPort::SerialPort(SerialPort &&other) noexcept : fd_(other.fd_), path_(std::move(other.path_)) {
    other.fd_ = -1;
}

SerialPort &SerialPort::operator=(SerialPort &&other) noexcept {
    if (this != &other) {
        if (fd_ >= 0) {
            ::close(fd_);
        }
        fd_ = other.fd_;
        path_ = std::move(other.path_);
        other.fd_ = -1;
    }
    return *this;
}

SerialPort::~SerialPort() {
    if (fd_ >= 0) {
        ::close(fd_);
    }
}

SerialPort::Io SerialPort::read_some(std::vector<uint8_t> &out, int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0) {
        return errno == EINTR ? Io::ok : Io::hangup;
    }
    if (r == 0) {
        return Io::ok;
    }
    if ((p.revents & (POLLERR | POLLNVAL)) != 0) {
        return Io::hangup;
    }
    uint8_t buf[4096];
    for (;;) {
        const ssize_t n = ::read(fd_, buf, sizeof(buf));
        if (n > 0) {
            out.insert(out.end(), buf, buf + n);
            if (static_cast<size_t>(n) < sizeof(buf)) {
                return Io::ok;
            }
            continue;
        }
        if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
            // POLLHUP with nothing to read: the other end is gone
            return (p.revents & POLLHUP) != 0 ? Io::hangup : Io::ok;
        }
        return Io::hangup; // 0 (end of file) or EIO/ENODEV: unplugged or the pty master closed
    }
}

SerialPort::Io SerialPort::write_all(const uint8_t *data, size_t n, int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (n > 0) {
        const ssize_t w = ::write(fd_, data, n);
        if (w > 0) {
            data += w;
            n -= static_cast<size_t>(w);
            continue;
        }
        if (w < 0 && errno != EAGAIN && errno != EINTR) {
            return Io::hangup;
        }
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
        if (left <= 0) {
            return Io::hangup; // the port has not accepted bytes for timeout_ms: treat as gone
        }
        pollfd p{fd_, POLLOUT, 0};
        if (::poll(&p, 1, static_cast<int>(left)) < 0 && errno != EINTR) {
            return Io::hangup;
        }
        if ((p.revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
            return Io::hangup;
        }
    }
    return Io::ok;
}

bool device_present(const std::string &path) {
    struct stat st {};
    return ::stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

} // namespace brace::link
