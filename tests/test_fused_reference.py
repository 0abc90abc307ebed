"""The compiled diagram against the paper's loop fused by hand from the same kernels.

``benchmarks/_fused.py`` calls the toolbox's kernels in a loop written for one structure (the PPC
law, the MLP, the logarithmic quantizer by table), with the state in scalar locals and no signal
vector: the wiring of the diagram typed out by hand. The engine generates that wiring from the
diagram, so the two must give the same numbers bit for bit, in both modes; ``bench_engine.py``
times them against each other.
"""

import os
import sys

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.simulate import structure_diagram

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
from _fused import fused_inputs, fused_run

T, DT = 0.06, 1e-4


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("change", [{}, {"Omega_z": 0.13, "x_p0": (0.4, -0.3), "level_ratio": 0.7, "k1": 150.0}])
def test_the_compiled_loop_is_the_hand_fused_loop_bit_for_bit(paper, mode, change):
    cfg = paper.replace(**change)
    n = round(T / DT)
    cd = structure_diagram(cfg)
    x0 = cd.x0(cd.pack_config(cfg), cfg=cfg)
    e = np.full((n + 1, 2), np.nan)
    assert fused_run(*fused_inputs(cfg), x0, DT, n, mode == "sampled", e) == n + 1
    res = mg.simulate(cfg, T=T, dt=DT, mode=mode)
    assert res.n == n + 1
    np.testing.assert_array_equal(res.e_p, e)
    assert np.ptp(e[:, 0]) > 0.0  # a run that moves, not a constant


def test_the_fused_loop_needs_the_default_grid(paper):
    cfg = paper.replace(centers=[[0.1 * j, -0.1 * j] for j in range(paper.estimator.n_nodes)])
    with pytest.raises(ValueError, match="grid"):
        fused_inputs(cfg)
