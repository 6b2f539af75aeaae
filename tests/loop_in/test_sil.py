"""Software in the loop: the exported C controller, compiled with the generated host program,
closes the bed's loop over the frame protocol and gives the in-process run of the same design
(``qw.simulate``, same defaults) for every controller kind: D/A codes identical, plant states
within 1e-12 of their peak.  And the bed's side of the protocol against a Python peer:
handshake refusals, lost and corrupted answers held and counted, never applied."""
from __future__ import annotations

import shutil
import socket
import threading

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.kinds import KINDS
from qcar_web.loop_in import protocol as P
from qcar_web.loop_in.bed import SteppedBed
from qcar_web.loop_in.emulator import Injection, LoopController, serve
from qcar_web.loop_in.link import LinkError, LinkStats
from qcar_web.loop_in.sil import compare, dac_codes, lockstep, run_sil
from qcar_web.loop_in.transport import TcpTransport
from qcar_web.record import Record
from qcar_web.simulation import design_loop, prepare_simulation

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")
STATE_RTOL = 1e-12


@needs_cc
@pytest.mark.parametrize("key", list(KINDS))
def test_every_kind_in_the_loop_is_the_simulated_run(key):
    ctrl = KINDS[key].cls()
    lr = run_sil(ctrl)
    ref = qw.simulate(ctrl)
    assert len(lr.results.t) == len(ref.t) == 10_000
    assert np.array_equal(dac_codes(lr.results), dac_codes(ref))
    peak = np.max(np.abs(ref.state), axis=0)
    assert np.all(np.abs(lr.results.state - ref.state) <= STATE_RTOL * peak)
    s = lr.stats
    assert s.controller == key and s.numeric == "float64"
    assert s.n_states == design_loop(ctrl, qw.QuarterCar(), 1e-3).n_states
    assert (s.received, s.lost, s.late, s.bad_frames) == (10_000, 0, 0, 0)
    assert (s.board_frames, s.board_bad, s.board_cmds) == (10_002, 0, 10_000)
    # the controller worked: the commands it sent are the forces the bed was asked for
    on = ref.controller_on
    assert np.array_equal(lr.applied_n[on], lr.commands_n[on])
    assert np.all(lr.applied_n[~on] == 0.0)


@needs_cc
def test_tcp_and_ideal_mode_too():
    ctrl = qw.LQServo()
    lr = run_sil(ctrl, transport="tcp", duration_s=2.0, ideal=True)
    ref = qw.simulate(ctrl, duration_s=2.0, ideal=True)
    c = compare(lr.results, ref)
    assert c["same_length"] and c["state_rel_diff"] <= STATE_RTOL
    assert lr.stats.received == 2000 and lr.stats.bad_frames == 0


@needs_cc
def test_cli_writes_the_traces_csv(tmp_path, capsys):
    from qcar_web.__main__ import main

    out = tmp_path / "run.csv"
    assert main(["sil", "--controller", "skyhook", "--duration", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "D/A codes identical" in text and "0 lost" in text
    rec = Record.from_csv(out)
    assert rec.t.size == 1000
    ref = qw.simulate(KINDS["skyhook"].cls(), duration_s=1.0)
    assert np.allclose(rec.channels["sprung_velocity"], ref.sprung_velocity, rtol=1e-6,
                       atol=1e-9)
    lines = out.read_text().splitlines()
    assert lines[0].startswith("t_s,") and lines[2].startswith("# software in the loop:")


def test_cli_refuses_bad_input_with_a_sentence(capsys):
    from qcar_web.__main__ import main

    with pytest.raises(SystemExit):
        main(["sil", "--controller", "nope"])
    assert "invalid choice" in capsys.readouterr().err


# --- the bed's side of the protocol against a Python peer -----------------------------------

def _peer_run(inj: Injection, ctrl_name="leadlag", period_s=None, duration_s=0.5,
              timeout_s=0.2, version=None):
    """The lockstep bed against the Python controller on a socket pair."""
    design = qw.LeadLag()
    inp = prepare_simulation(design, duration_s=duration_s, switch_off_s=0.4)
    loop = inp.loop
    a, b = socket.socketpair()
    bed_link, peer_link = TcpTransport.__new__(TcpTransport), TcpTransport.__new__(TcpTransport)
    bed_link.sock, peer_link.sock = a, b
    peer = LoopController(loop, ctrl_name)
    box = {}

    def run_peer():
        if period_s is not None or version is not None:
            # a peer that answers the handshake wrongly
            r = P.FrameReader()
            while not r.feed(peer_link.read(1.0)):
                pass
            peer_link.write(P.encode(P.HELLO_ACK, version or P.VERSION, 0, 0,
                                     period_s or loop.dt_s, b"odd"))
            return
        box["log"] = serve(peer_link, peer, inj, timeout_s=5.0)

    th = threading.Thread(target=run_peer)
    th.start()
    stats = LinkStats()
    bed = SteppedBed(inp)
    try:
        _, _, commands, applied = lockstep(bed, bed_link, stats, timeout_s)
    finally:
        th.join(10)
        a.close()
        b.close()
    return inp, stats, commands, applied, box.get("log")


def test_the_python_peer_closes_the_loop_too():
    inp, stats, _, _, log = _peer_run(Injection())
    assert stats.received == inp.n and stats.lost == 0
    assert log.answered == list(range(inp.n))


def test_lost_and_corrupted_answers_are_held_counted_and_never_applied():
    inp, stats, commands, applied, log = _peer_run(Injection(corrupt_every=7, drop_every=11))
    assert log.corrupted and log.dropped
    faulty = sorted(log.corrupted + log.dropped)
    assert stats.bad_crc == len(log.corrupted) and stats.bad_header == 0
    assert stats.lost == len(faulty) and stats.held_samples == faulty
    assert np.all(np.isnan(commands[faulty]))
    for k in faulty:
        # the last command received before k is what the bed applied (0 while off)
        prev = commands[:k][~np.isnan(commands[:k])]
        expect = (prev[-1] if prev.size else 0.0) if inp.on[k] else 0.0
        assert applied[k] == expect
    good = np.setdiff1d(np.arange(inp.n), faulty)
    assert np.array_equal(applied[good], np.where(inp.on[good], commands[good], 0.0))


@pytest.mark.parametrize("kw, words", [
    ({"period_s": 2e-3}, "2 ms sample period"),
    ({"version": 9}, "protocol version 9"),
])
def test_a_wrong_handshake_is_refused_with_a_sentence(kw, words):
    with pytest.raises(LinkError, match=words):
        _peer_run(Injection(), **kw)
