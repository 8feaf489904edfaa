#define _GNU_SOURCE
#include "posix_port.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <termios.h>
#include <unistd.h>

static speed_t speed_for(unsigned baud) {
    switch (baud) {
        case 115200:
            return B115200;
        case 230400:
            return B230400;
        case 460800:
            return B460800;
        case 921600:
            return B921600;
        case 2000000:
            return B2000000;
        default:
            return B1000000;
    }
}

static int make_raw(int fd, unsigned baud) {
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        return -1;
    }
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    cfsetispeed(&t, speed_for(baud));
    cfsetospeed(&t, speed_for(baud));
    return tcsetattr(fd, TCSANOW, &t);
}

static int open_pty(posix_port *p, char *err, size_t errlen) {
    int m = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0) {
        snprintf(err, errlen, "cannot create a pty (%s)", strerror(errno));
        return -1;
    }
    const char *slave = ptsname(m);
    if (slave == NULL) {
        snprintf(err, errlen, "cannot name the pty (%s)", strerror(errno));
        close(m);
        return -1;
    }
    snprintf(p->name, sizeof(p->name), "%s", slave);
    p->keep_fd = open(p->name, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (p->keep_fd < 0 || make_raw(p->keep_fd, 1000000u) != 0) {
        snprintf(err, errlen, "cannot open pty %s (%s)", p->name, strerror(errno));
        close(m);
        return -1;
    }
    p->fd = m;
    return 0;
}

static int open_unix(posix_port *p, const char *path, char *err, size_t errlen) {
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof(addr));
    addr.sun_family = AF_UNIX;
    if (strlen(path) >= sizeof(addr.sun_path)) {
        snprintf(err, errlen, "socket path too long: %s", path);
        return -1;
    }
    strcpy(addr.sun_path, path);
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    if (fd < 0 || connect(fd, (struct sockaddr *)&addr, sizeof(addr)) != 0) {
        snprintf(err, errlen, "cannot connect to unix socket %s (%s)", path, strerror(errno));
        if (fd >= 0) {
            close(fd);
        }
        return -1;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    p->fd = fd;
    snprintf(p->name, sizeof(p->name), "unix:%s", path);
    return 0;
}

int posix_port_open(posix_port *p, const char *spec, unsigned baud, char *err, size_t errlen) {
    p->fd = -1;
    p->keep_fd = -1;
    p->name[0] = '\0';
    if (strcmp(spec, "pty") == 0) {
        return open_pty(p, err, errlen);
    }
    if (strncmp(spec, "unix:", 5) == 0) {
        return open_unix(p, spec + 5, err, errlen);
    }
    int fd = open(spec, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(err, errlen, "cannot open %s (%s)", spec, strerror(errno));
        return -1;
    }
    if (isatty(fd) && make_raw(fd, baud) != 0) {
        snprintf(err, errlen, "cannot set raw mode on %s (%s)", spec, strerror(errno));
        close(fd);
        return -1;
    }
    p->fd = fd;
    snprintf(p->name, sizeof(p->name), "%s", spec);
    return 0;
}

void posix_port_close(posix_port *p) {
    if (p->fd >= 0) {
        close(p->fd);
    }
    if (p->keep_fd >= 0) {
        close(p->keep_fd);
    }
    p->fd = p->keep_fd = -1;
}
