"""The lane-wise reference of ``bench_batch.py`` (``benchmarks/_lanes.py``): its loop of L
scenarios against the compiled diagram run scenario by scenario (its ``exp``, ``log`` and grid sum
are the toolbox's, tested in ``test_vmath.py``)."""

import os
import sys

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.simulate import structure_diagram

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
from _lanes import lanes_batch, lanes_inputs, lanes_run


def _scenarios(paper, L, seed=0):
    rng = np.random.default_rng(seed)
    return [paper.replace(Omega_z=float(w)) for w in paper.plant.Omega_z * (1 + 0.2 * rng.uniform(-1, 1, L))]


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_lanes_are_the_compiled_diagram_run_one_by_one(paper, mode):
    T, dt, L = 0.05, 1e-4, 5
    n = round(T / dt)
    cfgs = _scenarios(paper, L)
    C, grid, tabs = lanes_inputs(cfgs)
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    E = np.full((n + 1, 2, L), np.nan)
    peak = np.empty((2, L))
    stop = np.empty(L, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, dt, n, mode == "sampled", n // 2, E, peak, stop)
    assert (stop == n + 1).all()
    for lane, cfg in enumerate(cfgs):
        res = mg.simulate(cfg, T=T, dt=dt, mode=mode)
        np.testing.assert_allclose(E[:, :, lane], res.e_p, rtol=0, atol=1e-12 * np.abs(res.e_p).max())
        np.testing.assert_allclose(peak[:, lane], np.abs(res.e_p[n // 2:]).max(axis=0), rtol=1e-12)
    assert np.ptp(E[:, 0, 0]) > 0.0
    assert not np.array_equal(E[:, 0, 0], E[:, 0, 1])  # the lanes are different scenarios


def test_the_threaded_batch_is_the_lanes(paper):
    T, dt, B = 0.02, 1e-4, 7
    n = round(T / dt)
    cfgs = _scenarios(paper, B, seed=3)
    C, grid, tabs = lanes_inputs(cfgs)
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    peak, stop = np.empty((2, B)), np.empty(B, dtype=np.int64)
    lanes_batch(C, grid, tabs, X0, dt, n, True, 3, 0, peak, stop)  # groups of 3, 3, 1
    pk1, st1 = np.empty((2, B)), np.empty(B, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, dt, n, True, 0, np.empty((0, 2, B)), pk1, st1)
    np.testing.assert_array_equal(peak, pk1)
    np.testing.assert_array_equal(stop, st1)


def test_a_lane_that_leaves_the_funnel_is_reported_at_its_step(paper):
    cfgs = [paper, paper.replace(x_p0=(0.9, 0.0))]
    C, grid, tabs = lanes_inputs(cfgs)
    C[16 + 9, 1] = C[16 + 10, 1] = 1e-3  # lane 1: a funnel far too narrow for its start
    cd = structure_diagram(paper)
    X0 = np.ascontiguousarray(np.stack([cd.x0(cd.pack_config(c), cfg=c)[:8] for c in cfgs], axis=1))
    peak, stop = np.empty((2, 2)), np.empty(2, dtype=np.int64)
    lanes_run(C, grid, tabs, X0, 1e-4, 100, True, 0, np.empty((0, 2, 2)), peak, stop)
    assert stop[0] == 101 and stop[1] == 1


def test_lanes_refuse_scenarios_that_do_not_share_the_functions_of_time(paper):
    with pytest.raises(ValueError, match="share"):
        lanes_inputs([paper, paper.replace(rho_0=1.5)])
