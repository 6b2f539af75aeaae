"""Figures of the loop views (``loop-view``: pz, rlocus, nyquist, nichols; bode's additions),
the requirements' forbidden regions and the pinned designs' ghost traces (on the response,
current and every loop view).

Pure (no Dash): figure dicts as in :mod:`.figures`.  On the loop graph every shape but a
handle is drawn ``layer="below"`` or as a trace, because that graph lets the user drag its
shapes (``edits.shapePosition``): only the handles (:mod:`.handles`) sit above the plot's
drag surface.  Each builder returns ``{"figure", "handles", "clicks"}``: the handle shapes
(first in ``layout.shapes``, so ``shapes[i]`` of a relayout is ``handles[i]``) and, per
trace index, the parameter a click on that trace sets (``"gain"`` for the root locus).
"""
from __future__ import annotations

import copy
import math

import numpy as np

from ... import analysis, loci
from ...controllers import LeadLag
from ...plant import QuarterCar
from . import figures as fg
from .handles import handle_shape

LOOP_VIEWS = ("bode", "pz", "rlocus", "nyquist", "nichols")
VIEW_LABELS = ("Bode", "pole-zero (drag C)", "root locus (click)", "Nyquist", "Nichols")
DEFAULT_VIEW = "bode"
#: The -Re(s) axis of the s-plane views, rad/s (log scale).
S_AXIS_RANGE = (0.1, 1e4)
GHOST = "rgba(90,90,90,0.55)"
#: Points of each Nyquist curve drawn, and of a pinned design's ghost curves (dimmed, for
#: comparison: fewer points keep what travels small, ~3 KB a pin).
NYQUIST_POINTS = 700
GHOST_POINTS = 300
FORBIDDEN = "rgba(211,47,47,0.13)"
CL_COLOR = fg.OKABE_ITO["vermillion"]
C_COLOR = fg.OKABE_ITO["blue"]


def _axis(**kw) -> dict:
    return dict(fg._AXIS, **kw)


def _markers(points, name, symbol, color, size=11, text="", **kw) -> dict:
    p = np.asarray(points, complex)
    return dict(type="scatter", mode="markers", x=fg._f32(-p.real), y=fg._f32(p.imag), name=name,
                marker=dict(symbol=symbol, color=color, size=size, line=dict(width=2, color=color)),
                hovertemplate=f"{text}s = -%{{x:.4g}} %{{y:+.4g}}j<extra>{name}</extra>", **kw)


def _lhp(points) -> np.ndarray:
    """The points of the open left half-plane drawable on the log -Re axis."""
    p = np.asarray(points, complex).ravel()
    return p[(-p.real >= S_AXIS_RANGE[0] * 1e-3) & np.isfinite(p)]


def _rhp_note(points) -> str:
    p = np.asarray(points, complex).ravel()
    n = int(np.sum(p.real >= 0))
    return f" ({n} closed-loop pole{'s' if n != 1 else ''} in the right half-plane, not drawn)" \
        if n else ""


def _s_plane_layout() -> dict:
    lo, hi = S_AXIS_RANGE
    return dict(xaxis=_axis(type="log", range=[math.log10(lo), math.log10(hi)],
                            title=dict(text="−Re s (rad/s, log):<br>the left half-plane")),
                yaxis=_axis(title=dict(text="Im s (rad/s)"), zeroline=True,
                            zerolinecolor="#bbb"),
                hovermode="closest")


def no_loop(noun: str) -> dict:
    """The loop view of a nonlinear controller (``noun``: its name in a sentence)."""
    return {"figure": fg.empty_figure(f"The {noun} controller is nonlinear: no poles, zeros or "
                                      f"loop transfer function to draw."),
            "handles": [], "clicks": {}}


# --- pole-zero map with C's roots as handles ---------------------------------------------------
def leadlag_handles(ctrl: LeadLag) -> list[dict]:
    """C's zeros (circles) and poles (crosses) as handles on the log -Re axis, named by param."""
    hs = [handle_shape(f"ll-z{i + 1}", z, 0.0, symbol="circle", color=C_COLOR, label=f"z{i + 1}")
          for i, z in enumerate(ctrl.zeros_rad_s)]
    hs += [handle_shape(f"ll-p{i + 1}", p, 0.0, symbol="x", color=C_COLOR, label=f"p{i + 1}")
           for i, p in enumerate(ctrl.poles_rad_s)]
    return hs


def closed_loop_view(loop, plant: QuarterCar | None = None, title: str = "Pole-zero map") -> dict:
    """A linear loop's s-plane without handles: G's poles and zeros, the closed-loop poles."""
    plant = plant or QuarterCar()
    g = plant.g()
    cl = analysis.closed_loop_poles(loop)
    traces = [
        _markers(_lhp(g.poles()), "G poles", "x-thin", "#555", 12),
        _markers(_lhp(g.zeros()), "G zeros (one more at s = 0)", "circle-open", "#555", 11),
        _markers(_lhp(cl), "closed-loop poles", "diamond", CL_COLOR, 10),
    ]
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title=title + _rhp_note(cl), uirevision="pz", **_s_plane_layout())
    return {"figure": fig, "handles": [], "clicks": {}}


def pz_view(ctrl: LeadLag, plant: QuarterCar | None = None) -> dict:
    """The lead-lag loop's s-plane: G's poles and zeros, C's roots (draggable), the
    closed-loop poles."""
    plant = plant or QuarterCar()
    g = plant.g()
    cl = analysis.closed_loop_poles(analysis.continuous_loop(plant, ctrl))
    traces = [
        _markers(_lhp(g.poles()), "G poles", "x-thin", "#555", 12),
        _markers(_lhp(g.zeros()), "G zeros (one more at s = 0)", "circle-open", "#555", 11),
        _markers(_lhp(cl), "closed-loop poles", "diamond", CL_COLOR, 10),
        # C's roots as traces too (hover and legend); the handles drawn over them drag
        _markers(-np.asarray(ctrl.zeros_rad_s), "C zeros (drag)", "circle-open", C_COLOR, 1),
        _markers(-np.asarray(ctrl.poles_rad_s), "C poles (drag)", "x-thin", C_COLOR, 1),
    ]
    handles = leadlag_handles(ctrl)
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title="Pole-zero map: drag C's zeros (○) and poles (×) along the real "
                             "axis" + _rhp_note(cl),
                     shapes=handles, uirevision="pz", **_s_plane_layout())
    return {"figure": fig, "handles": handles, "clicks": {}}


def _segments(branch, gains):
    """Contiguous runs of a locus branch inside the drawable left half-plane."""
    ok = (-branch.real >= S_AXIS_RANGE[0] * 1e-2) & np.isfinite(branch)
    runs, start = [], None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = i
        if (not flag or i == ok.size - 1) and start is not None:
            stop = i + 1 if flag else i
            if stop - start >= 2:
                runs.append((branch[start:stop], gains[start:stop]))
            start = None
    return runs


def rlocus_view(ctrl: LeadLag, plant: QuarterCar | None = None) -> dict:
    """Root locus of ``1 + K C1 G`` with the design's closed-loop poles; a click sets K."""
    plant = plant or QuarterCar()
    cl = analysis.closed_loop_poles(analysis.continuous_loop(plant, ctrl))
    return gain_locus_view(loci.unit_gain_loop(plant, ctrl), ctrl.gain, cl, "gain")


def gain_locus_view(loop1, gain: float, closed_poles, click: str, unit: str = "N s/m",
                    gains=loci.LOCUS_GAINS) -> dict:
    """Root locus of ``1 + K L1`` over ``gains`` with the design's closed-loop poles at
    ``gain``; a click on the locus sets ``click`` (``"gain"``: the lead-lag's K at the clicked
    point; a parameter id: the locus gain there, its ``customdata``)."""
    lc = loci.root_locus(loop1, gains)
    traces, clicks = [], {}
    for j in range(lc.loci.shape[1]):
        for seg, gains in _segments(lc.loci[:, j], lc.gains):
            clicks[len(traces)] = click
            traces.append(dict(type="scatter", mode="lines", x=fg._f32(-seg.real),
                               y=fg._f32(seg.imag), customdata=fg._f32(gains),
                               name="root locus", legendgroup="locus",
                               showlegend=not any(t.get("legendgroup") == "locus"
                                                  for t in traces),
                               line=dict(color="#607d8b", width=2),
                               hovertemplate="K = %{customdata:.4g}: s = -%{x:.4g} "
                                             "%{y:+.4g}j<extra>click to set K</extra>"))
    cl = closed_poles
    traces += [_markers(_lhp(lc.open_poles), "open-loop poles", "x-thin", "#333", 12),
               _markers(_lhp(lc.open_zeros), "open-loop zeros (one more at s = 0)",
                        "circle-open", "#333", 11)]
    clicks[len(traces)] = click
    traces.append(_markers(_lhp(cl), f"closed-loop poles at K = {gain:.4g}", "diamond",
                           CL_COLOR, 11))
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title=f"Root locus in K (now {gain:.4g} {unit}): click the locus "
                             f"to move a closed-loop pole there" + _rhp_note(cl),
                     uirevision="rlocus", **_s_plane_layout())
    return {"figure": fig, "handles": [], "clicks": clicks}


#: The LQ pole map's weights: parameter id, the sweep's label, its colour, the now-marker.
LQ_WEIGHTS = {"lq-r": ("state feedback vs R", fg.OKABE_ITO["orange"], "diamond",
                       fg.OKABE_ITO["vermillion"]),
              "lq-xi": ("estimator vs Xi", fg.OKABE_ITO["green"], "square",
                        fg.OKABE_ITO["black"])}
#: A pole of the design "moves with its weight" when some design of the sweep has no pole
#: within this distance of it in the log plane (:func:`_log_plane`; 0.05 is 5 %): the
#: servo's integrator leak (-0.01 rad/s, the same for every R) is not a handle.
LQ_MOVE_MIN = 0.05


def _log_plane(x, y) -> np.ndarray:
    """``ln(x + jy)`` of pole-map points (``x = -Re s > 0`` on the log axis, ``y = Im s``).

    The distance the LQ handles measure in: scale-free like the log axis (poles a decade
    apart are as far apart at 1 rad/s as at 100 rad/s), with the damping angle as the
    other coordinate, so a drop near a slow pole is not outweighed by the fast ones.
    """
    return np.log(np.asarray(x, complex) + 1j * np.asarray(y, float))


def lq_branches(paths):
    """``(param id, weights, poles)`` of every drawn branch of the LQ pole map: a column of
    :class:`qcar_web.loci.PolePaths`' feedback (``lq-r``) or estimator (``lq-xi``) rows,
    its left-half-plane samples only (at least 2)."""
    for pid, vals, rows in (("lq-r", paths.r_values, paths.feedback),
                            ("lq-xi", paths.xi_values, paths.estimator)):
        if rows.size == 0:
            continue
        for j in range(rows.shape[1]):
            p = rows[:, j]
            ok = (-p.real > 0) & np.isfinite(p)
            if ok.sum() >= 2:
                yield pid, vals[ok], p[ok]


def view_branches(out) -> list:
    """The LQ weights' branches as drawn in a loop view output (``{"figure", "clicks"}`` of
    :func:`lq_pole_map`, memoized or not): ``[(param id, weights, poles)]`` read back from
    the traces a click sets a weight on (their x, y and customdata)."""
    fig = out.get("figure") if isinstance(out, dict) else None
    clicks = out.get("clicks") if isinstance(out, dict) else None
    if not isinstance(fig, dict) or not isinstance(clicks, dict):
        return []
    data = fg.decode(fig).get("data") or []
    found = []
    for k, pid in clicks.items():
        i = int(k) if isinstance(k, (int, str)) and str(k).isdigit() else -1
        if pid not in LQ_WEIGHTS or not 0 <= i < len(data):
            continue
        tr = data[i]
        x, y, w = (np.asarray(tr.get(a, ()), float).ravel() for a in ("x", "y", "customdata"))
        if x.size >= 2 and x.size == y.size == w.size:
            found.append((pid, w, -x + 1j * y))
    return found


def lq_weight_at(branches, pid: str, x: float, y: float) -> float | None:
    """The weight ``pid`` (``"lq-r"`` or ``"lq-xi"``) whose pole path passes nearest the
    pole-map point ``(x, y)``: what a click on a path and a dropped handle both set.

    ``branches``: ``(param id, weights, poles)`` of each drawn branch (:func:`lq_branches`,
    :func:`view_branches`).  Each branch of ``pid`` is a polyline; the point is projected
    onto each segment in the log plane (:func:`_log_plane`) and the weight interpolated
    along it, log-linearly (the sweep is log-spaced), so a point on a sample gives that
    sample's weight and a point between samples the weight between.  Past either end of a
    branch the projection runs on along the end segment, up to one segment's length: a drop
    beyond the path gives a weight beyond the sweep (= beyond the parameter's range), which
    the state path clamps with its notice.  None for a point off the plane (``x <= 0``,
    non-finite) or a weight with no drawn branch.
    """
    if not (isinstance(x, float) and isinstance(y, float) and math.isfinite(x)
            and math.isfinite(y) and x > 0):
        return None
    z = complex(_log_plane(x, y))
    best = None
    for name, vals, poles in branches:
        vals, poles = np.asarray(vals, float), np.asarray(poles, complex)
        if name != pid or vals.size < 2 or not np.all(vals > 0) or not np.all(poles.real < 0):
            continue
        q = _log_plane(-poles.real, poles.imag)
        lw = np.log(vals)
        a, d = q[:-1], np.diff(q)
        dd = np.abs(d) ** 2
        t = np.divide(((z - a) * np.conj(d)).real, dd, out=np.zeros_like(dd), where=dd > 0)
        lo = np.zeros_like(t)
        hi = np.ones_like(t)
        lo[0], hi[-1] = -1.0, 2.0                # on past the ends, one segment at most
        t = np.clip(t, lo, hi)
        dist = np.abs(z - (a + t * d))
        k = int(np.argmin(dist))
        if best is None or dist[k] < best[0]:
            best = (dist[k], lw[k] + t[k] * (lw[k + 1] - lw[k]))
    return None if best is None else float(np.exp(best[1]))


def _dominant(now, rows) -> complex | None:
    """The slowest pole of ``now`` (of a pair, the one above the axis) that the weight's
    sweep ``rows`` moves (:data:`LQ_MOVE_MIN`), else None."""
    cand = sorted((p for p in np.asarray(now, complex).ravel()
                   if np.isfinite(p) and p.real < 0 and p.imag >= 0), key=lambda p: -p.real)
    rows = np.asarray(rows, complex)
    for p in cand:
        z = _log_plane(-p.real, p.imag)
        moved = max((np.min(np.abs(_log_plane(-r.real, r.imag) - z)) for r in rows
                     if r.size and np.all(np.isfinite(r)) and np.all(r.real < 0)), default=0.0)
        if moved > LQ_MOVE_MIN:
            return complex(p)
    return None


def lq_handles(paths) -> list[dict]:
    """The dominant state-feedback pole (``lq-r``, a diamond) and estimator pole (``lq-xi``,
    a square) of the design as handles: dropped, each sets its weight by
    :func:`lq_weight_at`."""
    hs = []
    for pid, now, rows, label in (("lq-r", paths.feedback_now, paths.feedback, "R"),
                                  ("lq-xi", paths.estimator_now, paths.estimator, "Xi")):
        p = _dominant(now, rows)
        if p is not None:
            _, _, symbol, color = LQ_WEIGHTS[pid]
            hs.append(handle_shape(pid, -p.real, p.imag, symbol=symbol, color=color,
                                   size_px=8.0, label=label))
    return hs


def lq_pole_map(servo, plant: QuarterCar | None = None) -> dict:
    """The LQ servo's state-feedback poles against R and estimator poles against Xi; a click
    on a path, or a drop of the dominant pole's handle (:func:`lq_handles`), sets that weight
    (:func:`lq_weight_at`).  The gains depend on Q/R and Xi/Theta only (scaling both of a
    pair leaves the poles where they are), so the R path is also the path of Q scaled as a
    whole and the Xi path that of Theta inversely."""
    paths = loci.lq_pole_paths(servo, plant)
    traces, clicks, seen = [], {}, set()
    for pid, vals, p in lq_branches(paths):
        label, color, _, _ = LQ_WEIGHTS[pid]
        clicks[len(traces)] = pid
        traces.append(dict(type="scatter", mode="lines+markers", x=fg._f32(-p.real),
                           y=fg._f32(p.imag), customdata=fg._f32(vals),
                           name=label, legendgroup=label, showlegend=pid not in seen,
                           line=dict(color=color, width=1.5), marker=dict(size=4),
                           hovertemplate=f"{pid[3:]} = %{{customdata:.3g}}<extra>click to "
                                         f"set {pid}</extra>"))
        seen.add(pid)
    traces += [_markers(_lhp(paths.feedback_now), "state-feedback poles now", "diamond",
                        LQ_WEIGHTS["lq-r"][3], 11),
               _markers(_lhp(paths.estimator_now), "estimator poles now", "square",
                        LQ_WEIGHTS["lq-xi"][3], 10)]
    handles = lq_handles(paths)
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title="LQ poles: state feedback vs R (= all of Q scaled), estimator vs "
                             "Xi (= Theta inversely); drag the slowest pole (R, Xi) or click "
                             "a path",
                     shapes=handles, uirevision="lqmap", **_s_plane_layout())
    return {"figure": fig, "handles": handles, "clicks": clicks}


# --- Nyquist and Nichols ---------------------------------------------------------------------
def _circle(cx, cy, r, n=181):
    t = np.linspace(0.0, 2.0 * np.pi, n)
    return cx + r * np.cos(t), cy + r * np.sin(t)


def _on_view(h, n: int = NYQUIST_POINTS) -> np.ndarray:
    """Indices of at most ``n`` points of a Nyquist curve, evenly spread, leaving out its far
    excursions (``|L| >= 1000``, off the view)."""
    keep = np.flatnonzero(np.abs(h) < 1e3)
    return keep[np.unique(np.linspace(0, keep.size - 1, min(keep.size, n)).astype(int))] \
        if keep.size else keep


def nyquist_view(loop, loop_d, title_name: str = "L") -> dict:
    """Nyquist plot of the continuous loop and the sampled 1 kHz loop, -1, the unit circle,
    the modulus-margin circle and the encirclement count (Nyquist criterion Z = N + P)."""
    ny = loci.nyquist_data(loop, loop_d)
    mg = analysis.margins(loop)
    traces = []
    for h, w, name, color in ((ny.h, ny.omega_rad_s, f"{title_name}(jω), continuous", C_COLOR),
                              (ny.h_d, ny.omega_d_rad_s, f"{title_name}(e^jωT), sampled 1 kHz",
                               fg.OKABE_ITO["orange"])):
        if h.size == 0:
            continue
        keep = _on_view(h)
        traces.append(dict(type="scatter", mode="lines", x=fg._f32(h.real[keep]),
                           y=fg._f32(h.imag[keep]), customdata=fg._f32(w[keep]), name=name,
                           line=dict(color=color, width=2), meta="freq",
                           hovertemplate="ω = %{customdata:.4g} rad/s<extra></extra>"))
        traces.append(dict(type="scatter", mode="lines", x=fg._f32(h.real[keep]),
                           y=fg._f32(-h.imag[keep]), name=f"{name}, ω < 0",
                           line=dict(color=color, width=1, dash="dot"), hoverinfo="skip",
                           showlegend=False))
    ux, uy = _circle(0.0, 0.0, 1.0)
    traces.append(fg._line(ux, uy, "|L| = 1 (phase margin read here)", "#9e9e9e", 1, "dot",
                           hoverinfo="skip"))
    mx, my = _circle(-1.0, 0.0, ny.modulus_margin)
    traces.append(fg._line(mx, my, f"modulus margin 1/max|S| = {ny.modulus_margin:.3g}",
                           fg.OKABE_ITO["purple"], 1.5, "dash", hoverinfo="skip"))
    gm_pts = [-10 ** (-g / 20.0) for g in mg.gain_margins_db]
    if gm_pts:
        traces.append(dict(type="scatter", mode="markers", x=gm_pts, y=[0.0] * len(gm_pts),
                           name="phase crossovers (gain margin)",
                           marker=dict(symbol="line-ns-open", size=14, color=fg.OKABE_ITO["purple"],
                                       line=dict(width=3))))
    traces.append(dict(type="scatter", mode="markers", x=[-1.0], y=[0.0], name="−1",
                       marker=dict(symbol="x", size=12, color=CL_COLOR)))
    words = (f"N = {ny.encirclements} clockwise encirclement(s) of −1, P = {ny.open_unstable} "
             f"open-loop unstable pole(s): Z = {ny.closed_unstable} unstable closed-loop "
             f"pole(s); sampled loop Z = {ny.closed_unstable_d}")
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title=f"Nyquist: {words}", hovermode="closest", uirevision="nyquist",
                     xaxis=_axis(range=[-3.0, 1.5], title=dict(text="Re L"), zeroline=True,
                                 zerolinecolor="#bbb"),
                     yaxis=_axis(range=[-2.5, 2.5], title=dict(text="Im L"), zeroline=True,
                                 zerolinecolor="#bbb", scaleanchor="x", scaleratio=1))
    return {"figure": fig, "handles": [], "clicks": {}, "nyquist": ny}


def nichols_view(loop, loop_d, pm_min_deg: float, gm_min_db: float) -> dict:
    """Nichols chart (phase, magnitude) of the continuous and sampled loops with the
    forbidden region of the margin requirements around (−180°, 0 dB)."""
    traces = []
    for sysl, name, color, omega in ((loop, "L continuous", C_COLOR, None),
                                     (loop_d, "L sampled 1 kHz", fg.OKABE_ITO["orange"],
                                      analysis.default_omega(dt_s=1e-3, n=600))):
        if sysl is None:
            continue
        w, ph, mag = loci.nichols_data(sysl, omega)
        ok = np.isfinite(ph) & np.isfinite(mag)
        traces.append(dict(type="scatter", mode="lines", x=fg._f32(ph[ok]), y=fg._f32(mag[ok]),
                           customdata=fg._f32(w[ok]), name=name, meta="freq",
                           line=dict(color=color, width=2),
                           hovertemplate="ω = %{customdata:.4g} rad/s: %{y:.1f} dB, "
                                         "%{x:.1f}°<extra></extra>"))
    pm, gm = max(float(pm_min_deg), 0.0), max(float(gm_min_db), 0.0)
    x0, x1, y0, y1 = -180.0 - pm, -180.0 + pm, -gm, gm
    traces.insert(0, dict(type="scatter", mode="lines", fill="toself", fillcolor=FORBIDDEN,
                          x=[x0, x1, x1, x0, x0], y=[y0, y0, y1, y1, y0],
                          line=dict(color="rgba(211,47,47,0.5)", width=1),
                          name=f"forbidden: PM < {pm:g}°, GM < {gm:g} dB", hoverinfo="skip"))
    traces.append(dict(type="scatter", mode="markers", x=[-180.0], y=[0.0], name="(−180°, 0 dB)",
                       marker=dict(symbol="x", size=12, color=CL_COLOR)))
    fig = fg._figure(
        traces, **fg.foot_legend(),
        title="Nichols chart: the loop must pass outside the shaded region",
                     hovermode="closest", uirevision="nichols",
                     xaxis=_axis(title=dict(text="phase (deg)")),
                     yaxis=_axis(title=dict(text="magnitude (dB)")))
    return {"figure": fig, "handles": [], "clicks": {}}


# --- the Bode view's additions: the gain handle, the PM band, the ghosts ------------------------
GAIN_HANDLE_DEFAULT_RAD_S = 30.0


def gain_handle(ctrl: LeadLag | None = None, plant: QuarterCar | None = None,
                point: tuple | None = None) -> dict:
    """The ``ll-gain`` handle on |L|: at ``point`` ``(rad/s, dB)`` when given (the design's
    cached one, :func:`qcar_web.ui.viewmodels.views.loop_analysis`), else at the first gain
    crossover
    of ``ctrl``'s loop (else 30 rad/s)."""
    if point is None:
        plant = plant or QuarterCar()
        loop = analysis.continuous_loop(plant, ctrl)
        mg = analysis.margins(loop)
        w = mg.gain_crossovers_rad_s[0] if mg.gain_crossovers_rad_s else \
            GAIN_HANDLE_DEFAULT_RAD_S
        point = (w, analysis.loop_gain_at(loop, w))
    return handle_shape("ll-gain", float(point[0]), float(point[1]), symbol="square",
                        color=fg.OKABE_ITO["green"], label="K: drag |L| up/down")


def _below(shapes) -> list[dict]:
    return [dict(s, layer="below") for s in shapes or ()]


def bode_tools(loop_fig: dict, bode_handles, ctrl, pm_min_deg: float, point=None) -> dict:
    """The cached Bode figure with the PM requirement's band on the phase row and the kind's
    handles (``bode_handles(ctrl, point)``, :mod:`.kinds`; None: none) first among its shapes
    (the others moved below the drag surface); ``point``: the gain handle's ``(rad/s, dB)``
    if known (else computed from ``ctrl``)."""
    fig = {"data": list(loop_fig.get("data", [])), "layout": dict(loop_fig.get("layout", {}))}
    lay = fig["layout"]
    if "xaxis2" not in lay:                       # an empty figure: nothing to add
        return {"figure": fig, "handles": [], "clicks": {}}
    pm = max(float(pm_min_deg), 0.0)
    band = [dict(type="rect", xref="x2 domain", x0=0, x1=1, yref="y2", y0=-180.0 - pm,
                 y1=-180.0 + pm, fillcolor=FORBIDDEN, line=dict(width=0), layer="below",
                 name="req-pm")] if pm > 0 else []
    handles = [] if bode_handles is None else bode_handles(ctrl, point)
    lay["shapes"] = handles + _below(lay.get("shapes")) + band
    if pm > 0:
        notes = list(lay.get("annotations") or [])
        notes.append(dict(x=0.0, xref="x2 domain", y=-180.0 + pm, yref="y2", xanchor="left",
                          yanchor="bottom", showarrow=False,
                          font=dict(color=fg.OKABE_ITO["vermillion"], size=11),
                          text=f"phase margin below {pm:g}° at a crossover fails"))
        lay["annotations"] = notes
    return {"figure": fig, "handles": handles, "clicks": {}}


def gain_from_bode_move(ctrl: LeadLag, x_rad_s: float, y_db: float,
                        plant: QuarterCar | None = None) -> float:
    """The gain that makes |L| pass through the dragged point ``(x_rad_s, y_db)``."""
    plant = plant or QuarterCar()
    if not (x_rad_s > 0 and math.isfinite(x_rad_s) and math.isfinite(y_db)):
        raise ValueError("the gain handle left the plot")
    now = analysis.loop_gain_at(analysis.continuous_loop(plant, ctrl), x_rad_s)
    return float(ctrl.gain * 10.0 ** ((y_db - now) / 20.0))


# --- requirements drawn where they live ---------------------------------------------------------
def _rect(x0, x1, y0, y1, xref="x", yref="y", name="") -> dict:
    return dict(type="rect", xref=xref, x0=x0, x1=x1, yref=yref, y0=y0, y1=y1,
                fillcolor=FORBIDDEN, line=dict(width=0), layer="below", name=name)


def _with(fig: dict, shapes=(), traces=(), notes=()) -> dict:
    """A shallow copy of ``fig`` with shapes, traces and annotations appended."""
    if not isinstance(fig, dict) or "xaxis" not in fig.get("layout", {}) or \
            fig["layout"].get("xaxis", {}).get("visible") is False:
        return fig
    lay = dict(fig["layout"])
    lay["shapes"] = list(lay.get("shapes") or []) + list(shapes)
    lay["annotations"] = list(lay.get("annotations") or []) + list(notes)
    return {"data": list(fig.get("data", [])) + fg._encode(list(traces)), "layout": lay}


def _note(text, x, xref, y, yref, anchor="bottom", xanchor="left") -> dict:
    return dict(text=text, x=x, xref=xref, y=y, yref=yref, showarrow=False, xanchor=xanchor,
                yanchor=anchor, font=dict(color=fg.OKABE_ITO["vermillion"], size=11))


def sensitivity_requirement(fig: dict, s_max_db: float, s_peak_db) -> dict:
    """|S| above the allowed peak shaded on the sensitivity plot."""
    top = max(float(s_max_db), float(s_peak_db or s_max_db)) + 6.0
    return _with(fig, [_rect(0, 1, float(s_max_db), top, xref="x domain", name="req-s-peak")],
                 notes=[_note(f"|S| above {s_max_db:g} dB fails", 0.01, "x domain",
                              float(s_max_db), "y")])


def current_requirement(fig: dict, i_max_a: float, peak_a) -> dict:
    """Phase currents beyond the allowed peak shaded above and below; the note under the
    bound's line at the left (the limits' labels sit over their lines at the right)."""
    i_max = float(i_max_a)
    top = max(i_max, float(peak_a or i_max)) * 1.15 + 0.2
    return _with(fig, [_rect(0, 1, i_max, top, xref="x domain", name="req-current"),
                       _rect(0, 1, -top, -i_max, xref="x domain", name="req-current")],
                 notes=[_note(f"|i| above {i_max:g} A fails", 0.01, "x domain", i_max, "y",
                              "top")])


def attenuation_requirement(fig: dict, att_min_pct: float, windows) -> dict:
    """In the controller-on steady window, the velocity band a design meeting the
    attenuation bound stays inside: outside it shaded (p2p on <= (1 - A) p2p off)."""
    windows = windows if isinstance(windows, dict) else {}
    on, off = windows.get("on"), windows.get("off")
    if not on or not off:
        return fig
    t0, t1, lo, hi = (float(v) for v in on)
    _, _, off_lo, off_hi = (float(v) for v in off)
    half = 0.5 * (1.0 - float(att_min_pct) / 100.0) * (off_hi - off_lo)
    mid = 0.5 * (lo + hi)
    span = max(off_hi - off_lo, hi - lo) * 0.6
    # the note just over the band's edge, ending where the window ends: clear of the
    # phases' labels along the top of the plot
    return _with(fig, [_rect(t0, t1, mid + half, mid + half + span, name="req-att"),
                       _rect(t0, t1, mid - half - span, mid - half, name="req-att")],
                 notes=[_note(f"attenuation ≥ {att_min_pct:g} %<br>keeps xs' inside", t1, "x",
                              mid + half, "y", "bottom", "right")])


# --- pinned designs as ghost traces --------------------------------------------------------------
def ghost(trace: dict, name: str, first: bool = True) -> dict:
    """A pinned design's copy of a trace: grey, thin, dashed, in its own legend group; the
    pin's name (a user's text) drawn as plain text (:func:`.figures.plain_text`)."""
    g = copy.copy(trace)
    name = fg.plain_text(name)
    g.update(name=name, legendgroup=name, showlegend=first, opacity=0.8,
             line=dict(color=GHOST, width=1.2, dash="dash"), hoverinfo="skip")
    g.pop("hovertemplate", None)
    g.pop("customdata", None)
    return g


def pole_ghost(poles) -> list[dict]:
    """A pinned design's closed-loop poles for the s-plane views (pz, root locus, the LQ
    pole map): hollow grey diamonds (the live design's are filled), none if none is drawable."""
    p = _lhp(poles)
    if not p.size:
        return []
    tr = _markers(p, "closed-loop poles", "diamond-open", GHOST, 11)
    return fg._encode([tr])


def nyquist_ghost(loop) -> list[dict]:
    """A pinned design's continuous Nyquist curve ``L(jω)``, ω > 0, on the live view's grid."""
    w = np.asarray(loci.NYQUIST_OMEGA, float)
    h = analysis.freq_resp(loop, w)
    keep = _on_view(h, GHOST_POINTS)
    if not keep.size:
        return []
    return fg._encode([fg._line(h.real[keep], h.imag[keep], "L(jω), continuous")])


def nichols_ghost(loop) -> list[dict]:
    """A pinned design's continuous loop on the Nichols chart (phase, magnitude)."""
    _, ph, mag = loci.nichols_data(loop, analysis.default_omega(n=GHOST_POINTS))
    ok = np.isfinite(ph) & np.isfinite(mag)
    return fg._encode([fg._line(ph[ok], mag[ok], "L continuous")]) if ok.any() else []


def add_ghosts(fig, named_traces) -> dict:
    """``fig`` with each ``(pin name, traces)`` drawn as that pin's ghosts, after the
    figure's own traces (a loop view's click map, trace index -> parameter, still holds).

    A new dict (``fig`` itself, cached, is left alone); a figure with no data (an empty
    one: a nonlinear controller's loop view) stays as it is.
    """
    if not isinstance(fig, dict) or not fig.get("data"):
        return fig
    extra = [ghost(t, name, k == 0) for name, traces in named_traces
             for k, t in enumerate(traces)]
    return {"data": list(fig["data"]) + extra, "layout": fig["layout"]} if extra else fig


def _loop_traces(fig: dict) -> list[dict]:
    """The loop curves L (magnitude and phase) of a cached Bode figure."""
    return [t for t in fig.get("data", []) if isinstance(t, dict)
            and str(t.get("name", "")).startswith("L") and t.get("mode") == "lines"]


def with_ghosts(figs: dict, pins_out: list[tuple[str, dict]]) -> dict:
    """``figs`` (response, current, loop) with each pin's xs', ia and L drawn as ``pin k``."""
    out = dict(figs)
    for which, pick in (("response", lambda f: f.get("data", [])[:1]),
                        ("current", lambda f: f.get("data", [])[:1]),
                        ("loop", _loop_traces)):
        srcs = [(name, po.get(which)) for name, po in pins_out if isinstance(po, dict)]
        out[which] = add_ghosts(out.get(which), [(name, pick(src)) for name, src in srcs
                                                 if isinstance(src, dict)])
    return out
