"""Byte links to a controller in the loop: the same frames over each (:mod:`.protocol`).

- :class:`FdTransport`: a pair of file descriptors (a child's pipes, a pseudo-terminal's
  master side);
- :class:`SerialTransport`: a serial port through pyserial (a board on ``/dev/ttyACM0``, or
  a pseudo-terminal's slave side: what the board emulator's test uses), port and baud given;
- :class:`TcpTransport`: a TCP connection (loopback), Nagle off.

Each has ``write(data)``, ``read(timeout_s) -> bytes`` (what is there within the timeout,
possibly nothing) and ``close()``.  :func:`open_pty` makes a raw pseudo-terminal pair.
"""
from __future__ import annotations

import os
import select
import socket
import termios
import tty


class FdTransport:
    """Reads ``rfd``, writes ``wfd`` (non-blocking reads with a timeout)."""

    def __init__(self, rfd: int, wfd: int | None = None, owns: bool = True):
        self.rfd = rfd
        self.wfd = rfd if wfd is None else wfd
        self._owns = owns

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.wfd, view)
            view = view[n:]

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self.rfd], [], [], max(0.0, timeout_s))
        if not ready:
            return b""
        try:
            data = os.read(self.rfd, 65536)
        except OSError:  # a pty whose other side closed reads EIO
            return b""
        return data

    def close(self) -> None:
        if self._owns:
            for fd in {self.rfd, self.wfd}:
                try:
                    os.close(fd)
                except OSError:
                    pass


class SerialTransport:
    """A serial port (pyserial): ``port`` such as ``/dev/ttyACM0``, ``baud`` bits/s."""

    def __init__(self, port: str, baud: int = 1_000_000):
        import serial

        self.port = serial.Serial(port, baudrate=int(baud), timeout=0, write_timeout=1.0)
        self.port.reset_input_buffer()

    def write(self, data: bytes) -> None:
        self.port.write(data)

    def read(self, timeout_s: float) -> bytes:
        try:
            n = self.port.in_waiting
            if n:
                return self.port.read(n)
            ready, _, _ = select.select([self.port.fileno()], [], [], max(0.0, timeout_s))
            if not ready:
                return b""
            return self.port.read(max(1, self.port.in_waiting))
        except OSError:  # the other side hung up (a pty reads EIO; SerialException is one)
            return b""

    def close(self) -> None:
        self.port.close()


class TcpTransport:
    """A connected TCP socket (``TCP_NODELAY``: a frame leaves at once)."""

    def __init__(self, sock: socket.socket):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock = sock

    @classmethod
    def connect(cls, host: str, port: int, timeout_s: float = 5.0) -> TcpTransport:
        return cls(socket.create_connection((host, int(port)), timeout=timeout_s))

    def write(self, data: bytes) -> None:
        self.sock.sendall(data)

    def read(self, timeout_s: float) -> bytes:
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        if not ready:
            return b""
        try:
            return self.sock.recv(65536)
        except OSError:
            return b""

    def close(self) -> None:
        self.sock.close()


def tcp_listener(host: str = "127.0.0.1") -> socket.socket:
    """A listening socket on a free loopback port (``getsockname()[1]``)."""
    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.bind((host, 0))
    srv.listen(1)
    return srv


def open_pty() -> tuple[int, str]:
    """A raw pseudo-terminal: ``(master_fd, slave_path)`` (no echo, no line discipline)."""
    master, slave = os.openpty()
    path = os.ttyname(slave)
    tty.setraw(slave)
    attrs = termios.tcgetattr(slave)
    attrs[3] &= ~termios.ECHO
    termios.tcsetattr(slave, termios.TCSANOW, attrs)
    os.close(slave)
    return master, path
