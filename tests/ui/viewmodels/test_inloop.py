"""The "Controller in the loop" tab's pure views: the current design's exported C in the loop
beside its simulated run, and every failure a sentence."""
from __future__ import annotations

import shutil

import pytest

from qcar_web.design import Design
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import inloop

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")


@needs_cc
def test_the_design_in_the_loop_is_its_simulated_run():
    seen = []
    v = inloop.execute(Design.of("lq", {"duration": 2.0, "switch-off": 1.0}).store(),
                       lambda done, total: seen.append((done, total)))
    assert v["error"] is None
    text = " ".join(v["summary"])
    assert "2000 samples" in text and "0 lost" in text
    assert "The D/A codes are those of the simulated run, every one" in text
    assert "Fixed point" in text and "saturated" in text
    fig = fg.decode(v["figure"])
    assert [t["name"] for t in fig["data"]] == ["simulated (qw.simulate)",
                                                "C in the loop, double",
                                                "C in the loop, fixed point"]
    # progress: the double run, then the fixed-point one, of 2 x 2000 samples
    assert seen[0] == (1000, 4000) and seen[-1] == (4000, 4000)


@needs_cc
def test_a_design_that_cannot_be_made_is_a_sentence():
    v = inloop.execute({"controller": "lq", "params": {"lq-rho": 1e-30, "duration": 1.0}})
    if v["error"] is None:  # the value was clamped into range: still a run, not a traceback
        assert v["summary"]
    else:
        assert v["error"].endswith(".") or ":" in v["error"]


def test_an_unknown_port_is_a_sentence():
    v = inloop.execute_hil(Design.of("leadlag", {}).store(), "/dev/nonexistent-qcar")
    assert v["error"] == "There is no serial port '/dev/nonexistent-qcar' on this server."


def test_serial_ports_is_a_list():
    assert isinstance(inloop.serial_ports(), list)
