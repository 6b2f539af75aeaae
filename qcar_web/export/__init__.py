"""Take a design away: runnable scripts and a C controller for the bed (no Dash).

- :func:`python_script`: a script that needs numpy, scipy, python-control and matplotlib;
- :func:`notebook_script`: the same with the qcar_web API (and matplotlib);
- :func:`matlab_script`: a ``.m`` file (Control System Toolbox, or GNU Octave's control);
- :func:`c_source`: the sampled controller as C99 for the bed's controller board.
"""
from .csource import c_source
from .matlab import matlab_script
from .scripts import notebook_script, python_script

__all__ = ["c_source", "matlab_script", "notebook_script", "python_script"]
