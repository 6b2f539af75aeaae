"""Take a design away: runnable scripts and a C controller for the bed (no Dash).

- :func:`python_script`: a script that needs numpy, scipy, python-control and matplotlib;
- :func:`notebook_script`: the same with the qcar_web API (and matplotlib);
- :func:`matlab_script`: a ``.m`` file (Control System Toolbox, or GNU Octave's control);
- :func:`c_source`: the sampled controller as C99 for the bed's controller board;
- :func:`c_source_fixed`: the same in Q-format integers (a board without an FPU);
- :func:`host_main`: the loop protocol in C and a host program around the controller
  (software in the loop, ``docs/loop_in.md``);
- :func:`arduino_sketch`: the controller and the protocol as an Arduino-style sketch
  (hardware in the loop), :func:`board_stub` its serial API on a host.
"""
from .arduino import arduino_sketch, board_stub
from .csource import c_source
from .fixedpoint import c_source_fixed
from .hostmain import host_main
from .matlab import matlab_script
from .scripts import notebook_script, python_script

__all__ = ["arduino_sketch", "board_stub", "c_source", "c_source_fixed", "host_main",
           "matlab_script", "notebook_script", "python_script"]
