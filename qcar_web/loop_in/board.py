"""Build the exported sketch against the board stub on this host, and start it on a new
pseudo-terminal: a board emulator in C, running the very code a board would
(:mod:`qcar_web.export.arduino`)."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from ..export.arduino import SKETCH, arduino_sketch, board_stub
from .link import LinkError

CXXFLAGS = ("-std=c++11", "-Wall", "-Wextra", "-Werror", "-O2")
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")


def build_board(controller, folder, numeric: str = "float") -> Path:
    """Write the sketch and the stub into ``folder`` and compile them: the program's path.
    :class:`LinkError` with the compiler's message when it fails or there is no compiler."""
    cc, cxx = shutil.which("cc"), shutil.which("c++")
    if cc is None or cxx is None:
        raise LinkError("building the sketch needs a C and a C++ compiler (cc, c++)")
    folder = Path(folder)
    (folder / "qcar_board").mkdir(parents=True, exist_ok=True)
    for name, text in {**arduino_sketch(controller, numeric=numeric), **board_stub()}.items():
        (folder / name).write_text(text)
    sketch = folder / "qcar_board"
    obj = folder / "qcar_controller.o"
    exe = folder / "qcar_board_stub"
    steps = [[cc, *CFLAGS, "-c", "-o", str(obj), str(sketch / "qcar_controller.c")],
             [cxx, *CXXFLAGS, "-I", str(folder), "-I", str(sketch), "-o", str(exe),
              "-x", "c++", str(folder / SKETCH), str(folder / "qcar_stub_main.cpp"),
              "-x", "none", str(obj), "-lm"]]
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode != 0:
            raise LinkError(f"the sketch did not compile: {proc.stderr.strip()}")
    return exe


def start_on_pty(args: list[str], timeout_s: float = 30.0) -> tuple[subprocess.Popen, str]:
    """Start a board emulator that makes a pseudo-terminal and prints ``ready <path>``:
    ``(process, path)``.  The process ends when its standard input is closed
    (:func:`~.link.end_process`)."""
    import select

    proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], timeout_s)
    line = proc.stdout.readline() if ready else ""
    if not line.startswith("ready "):
        proc.kill()
        err = proc.stderr.read() if proc.stderr else ""
        proc.wait()
        raise LinkError(f"the board emulator did not start: {line.strip()} {err.strip()}")
    return proc, line.split(" ", 1)[1].strip()

