"""Where a bed-mode sample's time goes: ``python -m qcar_web.tools.kernel_profile [--json PATH]``.

The kernel's stages are inlined into one loop and overlap in the processor, so timing them
one by one says little.  This benchmark instead removes one stage's work at a time (an
*ablation*: the engine's source with that stage replaced by a trivial stand-in, compiled as a
separate module in a temporary directory) and times the 10 s, 1 kHz bed-mode run of every
controller with and without it, interleaved in one process so that drift of a shared machine
hits all variants alike.  The saving of an ablation, against ``null`` (the unchanged source
compiled the same way), is what that stage costs on the loop's critical path; a stage whose
removal saves nothing runs in the shadow of another.

Two references bound what any rewrite could reach: the same loop in ideal mode (no sensor
chain, no converters), and ``bare``, the sampled plant under a static state feedback (one
5x5 product and one dot product per sample).  Figures go to stdout and JSON; nothing here
asserts a time, and the variants' results are not used for anything else.
"""
from __future__ import annotations

import importlib.util
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from .. import engine
from ..actuator import Actuator
from ..kinds import CONTROLLERS
from ..plant import QuarterCar
from ..road import CamRoad
from ..sensors import SP_ACCEL_NOISE_M_S2, SP_LVDT_NOISE_M, Sensors
from ..simulation import _run_mask, default_schedule, road_samples
from .bench import write_figures

#: name -> (what it removes, [(text of engine.py, stand-in), ...]).  ``null`` removes nothing:
#: the same source compiled as a variant, the control the others are measured against (in
#: one process the package's own loop ran 0.03-0.06 ms slower than this identical copy, so
#: a saving measured against the package's loop would carry that offset).
ABLATIONS = {
    "null": ("nothing: the engine's own source, compiled as a variant (the control)", [
        ("def _sign(s):\n", "def _sign(s):  # the control variant\n")]),
    "commutation": ("the commutation table's lookup (eq. 1; a fixed angle in its place)", [
        ("        i = min(max(int(code) + (n_codes - 1) // 2, 0), n_codes - 1)\n"
         "        return comm_table[i, CT_COS], comm_table[i, CT_SIN], comm_table[i, CT_U_MAX]\n",
         "        return 1.0, 0.0, comm_table[0, CT_U_MAX]\n")]),
    "quantizers": ("the A/D and D/A rounding (np.floor) of every converter", [
        ("    return np.floor(v * inv_lsb + 0.5)\n", "    return v * inv_lsb + 0.5\n")]),
    "sensor_chain": ("the bed's sensor chain (the ideal measurement in its place)", [
        ("                m, code, ss = _sense(k, q, x[2], f_prev, fs_prev, r_k, a_c, b_c, cf, sp,"
         " kc,\n                                     dt, ss, noise)\n",
         "                m = _ideal_measure(x)\n                code = 0.0\n")]),
    "stores": ("writing the measurements and controller states of every sample", [
        ("            _store4(out_m, k, m)\n            for j in range(nc):\n"
         "                out_xc[k, j] = xc[j]\n", "")]),
}
#: The variant every saving is measured against.
CONTROL = "null"


@numba.njit(cache=True)
def _bare(phi, gam_f, k_fb, n, out):
    """The sampled plant under ``f = -k_fb x``: the least a closed loop of this size does."""
    x = np.zeros(phi.shape[0])
    x[0] = 0.1
    xn = np.zeros(phi.shape[0])
    for s in range(n):
        f = 0.0
        for j in range(x.shape[0]):
            f -= k_fb[j] * x[j]
        for r in range(x.shape[0]):
            acc = gam_f[r] * f
            for j in range(x.shape[0]):
                acc += phi[r, j] * x[j]
            xn[r] = acc
        for r in range(x.shape[0]):
            x[r] = xn[r]
            out[s, r] = x[r]
    return x[0]


def _variant(name: str, subs, tmp: Path):
    """The engine with ``subs`` applied, imported as its own module from ``tmp``."""
    src = Path(engine.__file__).read_text(encoding="utf-8").replace("from .", "from qcar_web.")
    for old, new in subs:
        if old not in src:
            raise RuntimeError(f"ablation {name!r}: the engine no longer has {old[:50]!r}")
        src = src.replace(old, new)
    path = tmp / f"qcar_engine_{name}.py"
    path.write_text(src, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(f"qcar_engine_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def profile(repeat: int = 200) -> dict:
    """Median and best (ms) of every variant for every controller (see module doc)."""
    plant, dt, n = QuarterCar(), 1e-3, 10_000
    _, xr_dot = road_samples(CamRoad(), n, dt)
    _, on8 = _run_mask(n, dt, default_schedule(n * dt))
    sp, ap = Sensors().kernel_params(dt), Actuator().kernel_params()
    noise = engine.sensor_noise(0, n, sp[SP_ACCEL_NOISE_M_S2], sp[SP_LVDT_NOISE_M])
    out = {"duration_s": n * dt, "repeat": repeat, "machine": platform.machine(),
           "ablations": {k: v[0] for k, v in ABLATIONS.items()}, "controllers": {}}
    with tempfile.TemporaryDirectory() as tmp:
        mods = {"base": engine}
        mods.update({k: _variant(k, subs, Path(tmp)) for k, (_, subs) in ABLATIONS.items()})
        pk = engine.plant_kernel_arrays(engine.discretize(plant, dt))
        for key, cls in CONTROLLERS.items():
            loop = cls().loop(plant, dt)
            ka, ks = loop.kernel_arrays(), loop.kernel_stage()
            run = (dt, xr_dot, np.zeros(engine.N_PLANT), on8, noise, 0.0,
                   engine.commutation_table(ap, sp))

            def call(m, ideal, ka=ka, ks=ks, run=run, nc=loop.n_states):
                outs = engine.new_outputs(n, nc)
                return lambda: m.run_kernel(pk, ka, ks, ap, sp, run, ideal, True, outs)

            calls = {name: call(m, False) for name, m in mods.items()}
            calls["ideal_mode"] = call(engine, True)
            times = {name: [] for name in calls}
            for fn in calls.values():
                fn()
            for _ in range(repeat):
                for name, fn in calls.items():
                    t0 = time.perf_counter()
                    fn()
                    times[name].append(time.perf_counter() - t0)
            row = {name: {"median_ms": float(np.median(v) * 1e3), "best_ms": float(np.min(v) * 1e3)}
                   for name, v in times.items()}
            for name in ABLATIONS:
                if name != CONTROL:
                    row[name]["saving_ms"] = (row[CONTROL]["median_ms"]
                                              - row[name]["median_ms"])
            out["controllers"][key] = row
    phi, gam = pk[0], pk[1][engine.G_FORCE]
    k_fb = np.array([300.0, 0.0, 0.0, 0.0, 0.0])
    buf = np.empty((n, engine.N_PLANT))
    _bare(phi, gam, k_fb, n, buf)
    bare = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        _bare(phi, gam, k_fb, n, buf)
        bare.append(time.perf_counter() - t0)
    out["bare_loop"] = {"median_ms": float(np.median(bare) * 1e3),
                        "best_ms": float(np.min(bare) * 1e3)}
    return out


def format_profile(res: dict) -> str:
    names = ["base", *ABLATIONS, "ideal_mode"]
    lines = [f"10 s bed-mode kernel run, median of {res['repeat']} (ms); each column removes one "
             f"stage (its saving against '{CONTROL}', the same source, in brackets)",
             f"{'controller':10s} " +
             " ".join(f"{n:>18s}" for n in names)]
    for key, row in res["controllers"].items():
        cells = []
        for n in names:
            r = row[n]
            cells.append(f"{r['median_ms']:8.3f}" + (f" ({r['saving_ms']:+.3f})"
                                                      if "saving_ms" in r else " " * 9))
        lines.append(f"{key:10s} " + " ".join(f"{c:>18s}" for c in cells))
    lines += [f"  {n}: {d}" for n, d in res["ablations"].items()]
    lines.append(f"bare loop (plant + static feedback, same length): "
                 f"{res['bare_loop']['median_ms']:.3f} ms")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m qcar_web.tools.kernel_profile",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default="bench-results/kernel-stages.json")
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args(argv)
    res = profile(args.repeat)
    write_figures(args.json, res, format_profile(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
