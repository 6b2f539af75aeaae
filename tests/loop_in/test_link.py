"""The bed's bookkeeping of commands, shared by the lockstep and the real-time runner."""
from __future__ import annotations

import subprocess
import sys

import numpy as np

from qcar_web.loop_in import protocol as P
from qcar_web.loop_in.link import CommandBook, LinkStats, end_process


class _Cmd:
    """A CMD frame's fields as the reader gives them: (sample, status, _, force)."""

    def __init__(self, k, force_n, status=0):
        self.fields = (k, status, 0, force_n)


def test_an_answer_is_applied_and_a_missing_one_holds_the_last():
    on = np.array([True, True, True, False])
    book, stats = CommandBook(4, on), LinkStats()
    assert book.flags(0) == P.FLAG_ON | P.FLAG_FIRST
    assert book.settle(0, _Cmd(0, 12.5), stats) == 12.5
    assert book.settle(1, None, stats) == 12.5          # held
    assert book.flags(2) & P.FLAG_HELD
    assert book.settle(2, _Cmd(2, -3.0, P.STATUS_SATURATED), stats) == -3.0
    assert not book.flags(3) & P.FLAG_HELD and not book.flags(3) & P.FLAG_ON
    assert book.settle(3, _Cmd(3, 7.0), stats) == 0.0   # switched off: nothing applied
    assert np.isnan(book.commands[1]) and book.commands[3] == 7.0
    np.testing.assert_array_equal(book.applied, [12.5, 12.5, -3.0, 0.0])
    assert (stats.received, stats.lost, stats.saturated, stats.held_samples) == (3, 1, 1, [1])


def test_end_process_ends_a_program_that_ignores_its_input():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    end_process(proc, timeout_s=0.2)
    assert proc.returncode is not None and proc.stdout.closed
