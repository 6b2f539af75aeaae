"""Print docs/REPRODUCTION.md §10: the thesis's eight measured velocities as a record.

Run: ``.venv/bin/python docs/thesis_fit.py`` (``calibration.fit_thesis`` from each assumption
set, with all five uncertain assumptions free and with the two that the data can separate).
"""
import warnings

import numpy as np

from qcar_web import calibration as cal
from qcar_web.report import THESIS_P2P_M_S

FITS = (("as-run", cal.THESIS_FREE), ("printed", cal.THESIS_FREE),
        ("as-run", ("c_inv_a_per_n", cal.FUZZY_OUTPUT_SCALE)))

for base, free in FITS:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", cal.NotIdentifiableWarning)
        f = cal.fit_thesis(free=free, base=base)
    print(f"\n### from {base}, free: {', '.join(free)}  (dof {f.dof}, "
          f"{f.n_evaluations} evaluations, success {f.success})\n")
    print("| parameter | fitted | 95 % interval | identifiable |")
    print("|---|---|---|---|")
    for k, v in f.values.items():
        lo, hi = f.ci95[k]
        print(f"| {k} | {v:.4g} | {lo:.3g} to {hi:.3g} | "
              f"{'no' if k in f.unidentifiable else 'yes'} |")
    print("\n| controller | thesis on / off m/s | model on / off m/s | residual on / off |")
    print("|---|---|---|---|")
    for key, th in THESIS_P2P_M_S.items():
        m = f.model_p2p_m_s[key]
        print(f"| {key} | {th['on']:.2f} / {th['off']:.2f} | {m['on']:.3f} / {m['off']:.3f} | "
              f"{m['on'] - th['on']:+.3f} / {m['off'] - th['off']:+.3f} |")
    print(f"\nresidual RMS {f.residual_rms_m_s:.3f} m/s (start {f.start_residual_rms_m_s:.3f})")
    print("correlation:\n", np.round(f.correlation, 2))
