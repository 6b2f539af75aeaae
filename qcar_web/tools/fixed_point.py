"""The fixed-point export's effect, measured in software in the loop:
``python -m qcar_web.tools.fixed_point [--json PATH]``.

For every controller kind (its default design; a 10 s bed run on the 3.5 Hz cam, the
controller off at 5 s, as :func:`qcar_web.simulate`), the exported C in double and in
Q-format integers (:func:`qcar_web.export.fixedpoint.c_source_fixed`) each close the bed's
loop (:func:`qcar_web.loop_in.sil.run_sil`).  Per kind: the attenuation and the peak phase
current of each, their differences, the largest difference between the two controllers'
force commands and between the plant states (relative to their peak), the samples in
which a fixed-point value saturated, and the Q formats.  Figures go to stdout and to
``bench-results/fixed-point.json``.
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

from ..export.fixedpoint import c_source_fixed
from ..kinds import KINDS
from ..loop_in.sil import compare, run_sil
from ..plant import QuarterCar


def measure(keys=None) -> dict:
    rows = {}
    for key in keys or KINDS:
        ctrl = KINDS[key].cls()
        fl = run_sil(ctrl, numeric="float")
        fx = run_sil(ctrl, numeric="fixed")
        c = compare(fx.results, fl.results)
        header = c_source_fixed(ctrl, QuarterCar(), 1e-3)["qcar_controller.h"]
        formats = sorted(set(re.findall(r"Q\.\d+", header)), key=lambda q: int(q[2:]))
        both = ~np.isnan(fl.commands_n) & ~np.isnan(fx.commands_n)
        rows[key] = {
            "float_attenuation_pct": c["simulated_attenuation_pct"],
            "fixed_attenuation_pct": c["loop_attenuation_pct"],
            "attenuation_diff_pct_points": (None if None in (c["loop_attenuation_pct"],
                                                             c["simulated_attenuation_pct"])
                                            else c["loop_attenuation_pct"]
                                            - c["simulated_attenuation_pct"]),
            "float_peak_current_a": c["simulated_peak_current_a"],
            "fixed_peak_current_a": c["loop_peak_current_a"],
            "peak_current_diff_a": c["loop_peak_current_a"] - c["simulated_peak_current_a"],
            "max_command_diff_n": float(np.max(np.abs(fx.commands_n[both]
                                                      - fl.commands_n[both]))),
            "state_rel_diff": c["state_rel_diff"],
            "dac_samples_differing": c.get("dac_samples_differing"),
            "saturated_samples": fx.stats.saturated,
            "q_formats_in_header": formats,
        }
    return {"what": "exported C controller in software in the loop, float64 vs Q-format "
                    "fixed point (32-bit words, 64-bit products, saturating)",
            "run": "10 s bed mode, CamRoad(3.5 Hz, 0.03 m), controller on 0-5 s, seed 0",
            "command": "python -m qcar_web.tools.fixed_point", "kinds": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web.tools.fixed_point")
    ap.add_argument("--json", default="bench-results/fixed-point.json")
    a = ap.parse_args(argv)
    data = measure()
    for key, r in data["kinds"].items():
        print(f"{key:8s} attenuation {r['float_attenuation_pct']:.3f} % float, "
              f"{r['fixed_attenuation_pct']:.3f} % fixed; peak current "
              f"{r['float_peak_current_a']:.4f} / {r['fixed_peak_current_a']:.4f} A; "
              f"commands differ by {r['max_command_diff_n']:.3g} N at most; "
              f"{r['saturated_samples']} saturated")
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
