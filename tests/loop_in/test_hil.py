"""Hardware in the loop, with no board: the bed in real time against (a) the exported sketch
compiled against the board stub, on a pseudo-terminal, and (b) the Python board emulator on a
pseudo-terminal injecting latency, jitter, dropped, late and corrupted answers.  The checks
are properties of what was injected and counted, never of this machine's speed: corrupted
answers are counted exactly and never applied, every injected fault is a held sample, each
round trip is at least the delay injected into it, and the histograms hold every answer."""
from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.loop_in.board import build_board, start_on_pty
from qcar_web.loop_in.hil import HIST_EDGES_S, run_hil
from qcar_web.loop_in.link import end_process
from qcar_web.loop_in.sil import dac_codes
from qcar_web.loop_in.transport import SerialTransport

needs_cxx = pytest.mark.skipif(shutil.which("cc") is None or shutil.which("c++") is None,
                               reason="no C/C++ compiler")


@needs_cxx
@pytest.mark.parametrize("numeric", ["float", "fixed"])
def test_the_sketch_compiles_against_the_stub_and_closes_the_loop(tmp_path, numeric):
    ctrl = qw.LeadLag()
    exe = build_board(ctrl, tmp_path, numeric=numeric)
    ino = (tmp_path / "qcar_board" / "qcar_board.ino").read_text()
    assert "Serial.available()" in ino and "qp_answer" in ino
    proc, path = start_on_pty([str(exe), "pty"])
    link = SerialTransport(path, 1_000_000)
    try:
        # a deadline long enough that nothing is lost however loaded this machine is
        run = run_hil(ctrl, link, duration_s=0.5, deadline_s=5.0)
    finally:
        link.close()
        end_process(proc, timeout_s=10.0)
    s = run.stats
    assert s.controller == "leadlag"
    assert s.numeric == ("float64" if numeric == "float" else "fixed-point")
    assert (s.received, s.lost, s.late, s.bad_frames) == (500, 0, 0, 0)
    assert (s.board_frames, s.board_bad, s.board_cmds) == (502, 0, 500)
    if numeric == "float":
        # the board's code is the exported controller: the simulated run, D/A code for code
        ref = qw.simulate(ctrl, duration_s=0.5)
        assert np.array_equal(dac_codes(run.results), dac_codes(ref))
    t = run.timing.summary()
    assert sum(t["round_trip_histogram"]) == 500
    assert sum(t["tick_late_histogram"]) == 500


def test_the_emulator_faults_are_the_statistics(tmp_path):
    log_path = tmp_path / "log.json"
    latency_us, jitter_us = 300.0, 400.0
    proc, path = start_on_pty([sys.executable, "-m", "qcar_web.loop_in.emulator", "pty",
                               "--latency-us", str(latency_us), "--jitter-us", str(jitter_us),
                               "--corrupt-every", "37", "--drop-every", "53",
                               "--late-every", "71", "--late-us", "4000",
                               "--log", str(log_path)])
    link = SerialTransport(path, 1_000_000)
    try:
        run = run_hil(qw.LeadLag(), link, duration_s=1.0)
    finally:
        link.close()
        end_process(proc, timeout_s=30.0)
    log = json.loads(log_path.read_text())
    s, tm = run.stats, run.timing
    n = len(run.results.t)
    assert n == 1000 and log["corrupted"] and log["dropped"] and log["late"]
    # corrupted answers: each counted as one bad CRC, none applied, the last command held
    assert s.bad_crc == len(log["corrupted"]) and s.bad_header == 0
    for k in log["corrupted"]:
        assert np.isnan(run.commands_n[k])
        prev = run.commands_n[:k][~np.isnan(run.commands_n[:k])]
        assert run.applied_n[k] == ((prev[-1] if prev.size else 0.0)
                                    if run.results.controller_on[k] else 0.0)
    # every injected fault is a held sample; every answer sent came in time, late or bad
    faults = set(log["corrupted"]) | set(log["dropped"]) | set(log["late"])
    assert faults <= set(s.held_samples)
    assert s.lost == len(s.held_samples) == n - s.received
    assert len(log["answered"]) == s.received + s.late + s.bad_crc
    assert s.late >= len(log["late"])
    # round trips: never shorter than the delay injected into that answer
    delay = dict(zip(log["answered"], log["delay_s"], strict=True))
    timed = np.flatnonzero(np.isfinite(tm.round_trip_s))
    assert timed.size == s.received
    for k in timed:
        assert tm.round_trip_s[k] >= delay[int(k)]
    assert min(log["delay_s"]) >= latency_us * 1e-6
    # the histogram: every answer in time, none below the injected latency
    t = tm.summary()
    hist = t["round_trip_histogram"]
    assert sum(hist) == s.received
    below = [i for i, e in enumerate(HIST_EDGES_S[1:]) if e <= latency_us * 1e-6]
    assert all(hist[i] == 0 for i in below)
    assert t["round_trip_min_s"] >= latency_us * 1e-6
    # the board's own count: every frame the bed sent reached it whole
    assert s.board_frames == s.sent and s.board_bad == 0


def test_the_cli_refuses_a_missing_port(capsys):
    from qcar_web.__main__ import main

    assert main(["hil", "--port", "/dev/nonexistent-qcar", "--duration", "0.1"]) == 2
    assert "cannot open /dev/nonexistent-qcar" in capsys.readouterr().err
