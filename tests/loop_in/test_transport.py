"""The same frames over each transport: pipes, a pseudo-terminal through pyserial, TCP on
loopback; bytes arrive whole and in order, a read with nothing there returns nothing."""
from __future__ import annotations

import os
import threading

from qcar_web.loop_in import protocol as p
from qcar_web.loop_in import transport as t


def _frames():
    return [p.meas(k, p.FLAG_ON, (k * 1e-3, -k * 1e-3, 1e-4, 2e-4), 0.5 * k) for k in range(200)]


def _pump(src, dst, n_frames):
    """Send the frames on ``src``; read them back on ``dst`` (bounded waits)."""
    frames = _frames()[:n_frames]
    # written from a thread while this one reads: a link's buffer may hold less than all
    writer = threading.Thread(target=src.write, args=(b"".join(frames),))
    writer.start()
    r = p.FrameReader()
    got = []
    for _ in range(1000):
        got += r.feed(dst.read(0.5))
        if len(got) >= len(frames):
            break
    writer.join(10)
    return got, r


def test_pipes():
    r1, w1 = os.pipe()
    a, b = t.FdTransport(r1, w1), t.FdTransport(r1, w1, owns=False)
    try:
        got, r = _pump(a, b, 50)
        assert [f.sample for f in got] == list(range(50)) and r.stats.bad_frames == 0
        assert b.read(0.0) == b""
    finally:
        a.close()


def test_pty_through_pyserial():
    master, path = t.open_pty()
    bed = t.FdTransport(master)
    board = t.SerialTransport(path, baud=115200)
    try:
        got, r = _pump(bed, board, 200)
        assert [f.sample for f in got] == list(range(200)) and r.stats.bad_frames == 0
        got, r = _pump(board, bed, 200)
        assert [f.sample for f in got] == list(range(200)) and r.stats.bad_frames == 0
        assert board.read(0.0) == b""
    finally:
        board.close()
        bed.close()


def test_tcp_loopback():
    srv = t.tcp_listener()
    port = srv.getsockname()[1]
    box = {}

    def accept():
        conn, _ = srv.accept()
        box["server"] = t.TcpTransport(conn)

    th = threading.Thread(target=accept)
    th.start()
    client = t.TcpTransport.connect("127.0.0.1", port)
    th.join(10)
    server = box["server"]
    try:
        got, r = _pump(client, server, 200)
        assert [f.sample for f in got] == list(range(200)) and r.stats.bad_frames == 0
        got, r = _pump(server, client, 10)
        assert [f.sample for f in got] == list(range(10))
    finally:
        client.close()
        server.close()
        srv.close()
