"""The files of the Export menu, as ``dcc.Download`` data: pure, no Dash import.

:func:`export_download` builds one file of the current design with :mod:`qcar_web.export`
(the standalone Python script, the notebook script, the MATLAB/Octave script, the C
controller as a zip of its two files), named for the design: the controller and the short
hash of the design state (:func:`qcar_web.ui.viewmodels.state.design_hash`), so two different
designs
never share a file name and the same design always gets the same one.
"""
from __future__ import annotations

import base64
import io
import zipfile

from ... import export
from ...kinds import KINDS as CONTROLLER_KINDS
from ...params import clean_controller, clean_params, controller_from_params, scenario_from_params
from .. import ids
from . import state

#: Button id -> (kind, button label, what the file is).
EXPORTS = {
    ids.EXPORT_PYTHON: ("python", "Python script (.py)",
                        "numpy, scipy and python-control only: margins, attenuation, Bode"),
    ids.EXPORT_NOTEBOOK: ("notebook", "Notebook script (.py)",
                          "the same with the qcar_web API, cells marked # %%"),
    ids.EXPORT_MATLAB: ("matlab", "MATLAB / Octave (.m)",
                        "tf, c2d, margin, lsim (Octave: pkg load control)"),
    ids.EXPORT_C: ("c", "C controller (.zip)",
                   "qcar_controller.h/.c, C99, for the bed's 1 kHz board"),
}
KINDS = tuple(kind for kind, _, _ in EXPORTS.values())


def file_name(kind: str, controller: str, params: dict) -> str:
    """The download's name: ``qcar-<controller>-<hash>.py``, ``...-notebook.py``, ``-c.zip``,
    and ``qcar_<controller>_<hash>.m`` (a MATLAB script's name must be an identifier)."""
    if kind not in KINDS:
        raise ValueError(f"unknown export {kind!r}")
    controller, _ = clean_controller(controller)
    h = state.design_hash(controller, params)
    return {"python": f"qcar-{controller}-{h}.py",
            "notebook": f"qcar-{controller}-{h}-notebook.py",
            "matlab": f"qcar_{controller}_{h}.m",
            "c": f"qcar-{controller}-{h}-c.zip"}[kind]


def _zip(files: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(2009, 1, 1, 0, 0, 0))  # same bytes each time
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, files[name])
    return buf.getvalue()


def export_download(kind: str, controller, params) -> dict:
    """``{"content", "filename", "type"[, "base64"]}`` of one export of the design.

    The design is cleaned first (as everywhere); ``ValueError`` with the reason when the
    design cannot be built (an infeasible LQ setting, say) or ``kind`` is not one of
    :data:`KINDS`.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown export {kind!r}")
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    ctrl = controller_from_params(key, params)
    CONTROLLER_KINDS[key].check(ctrl)
    scen = scenario_from_params(params)
    name = file_name(kind, key, params)
    if kind == "python":
        return dict(content=export.python_script(ctrl, scen), filename=name,
                    type="text/x-python")
    if kind == "notebook":
        return dict(content=export.notebook_script(ctrl, scen), filename=name,
                    type="text/x-python")
    if kind == "matlab":
        return dict(content=export.matlab_script(ctrl, scen), filename=name,
                    type="text/x-matlab")
    data = _zip(export.c_source(ctrl))
    return dict(content=base64.b64encode(data).decode("ascii"), filename=name,
                type="application/zip", base64=True)
