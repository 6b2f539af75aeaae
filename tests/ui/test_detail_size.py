"""The Tune tab's detail figures stay small enough to travel with a slider change (issue 16)
and keep what they show: the LQ's estimates keep every trace's min and max at
:data:`~qcar_web.ui.plots.figures.DETAIL_COLUMNS` columns, the sliding-mode phase plane keeps one
marker per occupied screen cell (:func:`~qcar_web.ui.plots.figures.cell_points`) with its extent
and each group's first and last sample.  (That a Patch of these figures still gives the
whole figure is tested with the other figures in ``test_figpatch.py``.)"""
import json

import numpy as np
import pytest

from qcar_web import sliding
from qcar_web.params import DEFAULTS
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import views
from qcar_web.ui.viewmodels.views import (
    ESTIMATE_STATES,
    MEAS_SPRUNG_POS,
    MEAS_SPRUNG_VEL,
    clean_params,
)


@pytest.fixture(scope="module")
def lq_run():
    params, _ = clean_params(dict(DEFAULTS))
    return views._build_and_run("lq", params)


@pytest.fixture(scope="module")
def smc_run():
    params, _ = clean_params(dict(DEFAULTS))
    return views._build_and_run("smc", params)


def test_lq_detail_keeps_every_traces_extremes_in_fewer_bytes(lq_run):
    res = lq_run[3]
    fig = views.detail("lq", dict(DEFAULTS))
    dec = fg.decode(fig)
    data = {"truth": res.state[:, :4], "estimate": res.controller_states[:, list(ESTIMATE_STATES)]}
    assert len(dec["data"]) == 8
    for i, tr in enumerate(dec["data"]):
        k = i // 2
        want = data[tr["name"]][:, k] * fg.ESTIMATED_STATES[k][2]
        # min and max of each column: 2 per column, the last run padded
        assert tr["y"].size <= 2 * fg.DETAIL_COLUMNS + 2 < want.size
        assert np.isclose(tr["y"].max(), want.max(), rtol=1e-6, atol=1e-9)
        assert np.isclose(tr["y"].min(), want.min(), rtol=1e-6, atol=1e-9)
        # placed on the run's time axis: first value at t0, the last within one column of the end
        end = tr["x0"] + tr["dx"] * (tr["y"].size - 1)
        assert tr["x0"] == pytest.approx(res.t[0])
        assert res.t[-1] - end < (res.t[-1] - res.t[0]) / fg.DETAIL_COLUMNS
    # 8 traces x (2 x 320 + 2) float32 as base64 is 27.4 KB; the axes, annotations and
    # title ~4 KB: 36 KB bounds it (59 KB at 640 columns)
    assert len(json.dumps(fig)) < 36_000


def _groups(res, ctrl):
    meas = res.measurements
    y, yd, _, _ = ctrl.phase_plane(meas[:, MEAS_SPRUNG_POS], meas[:, MEAS_SPRUNG_VEL])
    phases = sliding.phase_labels(sliding.surface_signal(ctrl, meas), ctrl.eps, res.dt_s,
                                  res.controller_on)
    at_limit = sliding.at_limit_mask(res.phase_currents,
                                     res.actuator.phase_limits_a(hardware=not res.ideal))
    masks = {"controller off": phases == sliding.OFF,
             "force at the limit": at_limit & res.controller_on,
             **{sliding.PHASE_NAMES[k]: phases == k for k in
                (sliding.REACHING, sliding.SLIDING, sliding.LEAVING)}}
    return y, yd, masks


def test_phase_plane_keeps_its_extent_and_each_groups_ends_in_fewer_bytes(smc_run):
    ctrl, _, _, res = smc_run
    fig = views.detail("smc", dict(DEFAULTS))
    y, yd, masks = _groups(res, ctrl)
    markers = [tr for tr in fg.decode(fig)["data"] if tr.get("mode") == "markers"]
    assert {tr["name"] for tr in markers} == {n for n, m in masks.items() if m.any()}
    for tr in markers:
        idx = np.flatnonzero(masks[tr["name"]])
        xs, vs = y[idx] * 1e3, yd[idx]
        assert tr["x"].size < idx.size or idx.size < 10
        for arr, ref in ((tr["x"], xs), (tr["y"], vs)):
            assert np.isclose(arr.max(), ref.max(), rtol=1e-6)
            assert np.isclose(arr.min(), ref.min(), rtol=1e-6)
        # in time order, from the group's first sample to its last
        for got, ref in ((tr["x"], xs), (tr["y"], vs)):
            assert np.isclose(got[0], ref[0], rtol=1e-6, atol=1e-9)
            assert np.isclose(got[-1], ref[-1], rtol=1e-6, atol=1e-9)
    # one marker per marker-sized cell of the 680 x 320 px plot sends fewer markers than the
    # stride alone would (its 1500 per group, extremes kept): about 3000 against 5000 for this
    # run under the printed reading, whose phases fill more of the plane
    sent = sum(tr["x"].size for tr in markers)
    stride_alone = sum(fg.stride_points(np.flatnonzero(m), 1500, y, yd).size
                       for m in masks.values() if m.any())
    assert sent < 0.75 * stride_alone, (sent, stride_alone)
    assert len(json.dumps(fig)) < 40_000


def test_cell_points_keeps_one_sample_per_occupied_cell_in_time_order():
    t = np.linspace(0.0, 30.0, 30_000)              # 30 times round nearly the same orbit
    x = np.cos(2 * np.pi * t) * (1 + 0.002 * t)
    y = np.sin(2 * np.pi * t) * (1 + 0.002 * t)
    idx = np.arange(5, t.size - 7)                   # a group that is not the whole run
    rx, ry, cells = (-1.2, 1.2), (-1.2, 1.2), (120, 60)
    kept = fg.cell_points(idx, x, y, rx, ry, cells)
    assert np.all(np.diff(kept) > 0) and set(kept) <= set(idx)
    assert kept[0] == idx[0] and kept[-1] == idx[-1]
    for v in (x, y):
        assert v[kept].max() == v[idx].max() and v[kept].min() == v[idx].min()

    def cell(i):
        cx = ((x[i] - rx[0]) / (rx[1] - rx[0]) * cells[0]).astype(int)
        cy = ((y[i] - ry[0]) / (ry[1] - ry[0]) * cells[1]).astype(int)
        return set(zip(cx.tolist(), cy.tolist(), strict=True))
    occupied = cell(idx)
    assert cell(kept) == occupied                     # every occupied cell keeps a sample
    assert len(kept) <= len(occupied) + 6 < idx.size / 20
    # short groups pass through
    assert list(fg.cell_points(np.array([3, 9]), x, y, rx, ry, cells)) == [3, 9]
