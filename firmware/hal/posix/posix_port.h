/* Opening the native controller's serial ports: a new pty, an existing tty/pty device, or a
 * Unix-domain socket. Raw mode, non-blocking. */
#ifndef POSIX_PORT_H
#define POSIX_PORT_H
#include <stddef.h>

typedef struct {
    int fd;         /* what we read and write */
    int keep_fd;    /* pty: our own handle on the slave, so a host closing it never hangs up the master */
    char name[256]; /* pty: the slave path for the host; else the spec */
} posix_port;

/* spec: "pty" (create one), "unix:/path" (connect to a listening socket), or a device path.
 * Returns 0, or -1 with a one-line reason in err. */
int posix_port_open(posix_port *p, const char *spec, unsigned baud, char *err, size_t errlen);
void posix_port_close(posix_port *p);

#endif
