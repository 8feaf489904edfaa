"""Where the simulated bus meets the master: a new pty, an existing serial device, or a socket."""

from __future__ import annotations

import errno
import logging
import os
import socket
import tty

log = logging.getLogger("brace.ax12sim.transport")


class TransportError(OSError):
    """The bus endpoint could not be opened."""


class Transport:
    """A non-blocking byte pipe with a file descriptor for select()."""

    name = ""

    def fileno(self) -> int:
        raise NotImplementedError

    def read(self) -> bytes:
        """Available bytes (b"" if none); raises EOFError when the other end is gone for good."""
        raise NotImplementedError

    def write(self, data: bytes) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


class _FdTransport(Transport):
    def __init__(self, fd: int) -> None:
        self._fd = fd

    def fileno(self) -> int:
        return self._fd

    def read(self) -> bytes:
        try:
            return os.read(self._fd, 4096)
        except BlockingIOError:
            return b""
        except OSError as e:
            if e.errno == errno.EIO:  # pty: no slave open right now
                return b""
            raise

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._fd, view)
            except BlockingIOError:
                log.warning("bus output full: %d bytes lost (is anyone reading?)", len(view))
                return
            except OSError as e:
                if e.errno == errno.EIO:
                    return
                raise
            view = view[n:]


class PtyTransport(_FdTransport):
    """A new pseudo-terminal in raw mode; the master opens `name` (the slave side)."""

    def __init__(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line discipline: bytes pass unchanged
        os.set_blocking(master, False)
        super().__init__(master)
        self._slave = slave  # kept open so the master never sees a hang-up
        self.name = os.ttyname(slave)

    def close(self) -> None:
        for fd in (self._fd, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


class SerialTransport(_FdTransport):
    """An existing serial device (a USB-TTL adapter, a socat pty, ...) opened with pyserial."""

    def __init__(self, path: str, baud: int) -> None:
        import serial  # pyserial; imported here so --pty works without it

        try:
            self._serial = serial.Serial(path, baudrate=baud, timeout=0)
        except (serial.SerialException, ValueError) as e:
            raise TransportError(f"cannot open {path}: {e}") from e
        super().__init__(self._serial.fileno())
        os.set_blocking(self._fd, False)
        self.name = path

    def close(self) -> None:
        self._serial.close()


class SocketTransport(Transport):
    """A stream socket we connect to: 'unix:PATH' or 'HOST:PORT' (e.g. a QEMU chardev server)."""

    def __init__(self, address: str) -> None:
        try:
            if address.startswith("unix:"):
                self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
                self._sock.connect(address[5:])
            else:
                host, _, port = address.rpartition(":")
                if not host or not port.isdigit():
                    raise TransportError(f"{address!r} is neither unix:PATH nor HOST:PORT")
                self._sock = socket.create_connection((host, int(port)), timeout=5)
        except OSError as e:
            if isinstance(e, TransportError):
                raise
            raise TransportError(f"cannot connect to {address}: {e.strerror or e}") from e
        self._sock.setblocking(False)
        self.name = address

    def fileno(self) -> int:
        return self._sock.fileno()

    def read(self) -> bytes:
        try:
            data = self._sock.recv(4096)
        except BlockingIOError:
            return b""
        if not data:
            raise EOFError("peer closed the bus socket")
        return data

    def write(self, data: bytes) -> None:
        self._sock.setblocking(True)
        try:
            self._sock.sendall(data)
        finally:
            self._sock.setblocking(False)

    def close(self) -> None:
        self._sock.close()
