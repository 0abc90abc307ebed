"""Parameters: presets, the nondimensional plant (58), replace(), validation messages."""

import dataclasses
import math

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.presets import PRINTED_58


def test_nondimensionalisation_reproduces_58_except_E1():
    nd = mg.nondimensionalize(mg.PhysicalGyro(), omega_0=1e3)
    K, D = np.asarray(nd["K"]), np.asarray(nd["D"])
    # by hand: 63.955 / (1.8e-7 * 1e6) = 355.305..., 12.779 / 0.18 = 70.994..., 1.8e-6 / 1.8e-4 = 0.01
    assert K[0, 0] == pytest.approx(PRINTED_58["k_x2"], abs=0.05)
    assert K[0, 1] == K[1, 0] == pytest.approx(PRINTED_58["k_xy"], abs=0.005)
    assert D[0, 0] == pytest.approx(PRINTED_58["D_x"], rel=1e-12)
    assert D[1, 1] == pytest.approx(PRINTED_58["D_y"], rel=1e-12)
    assert D[0, 1] == pytest.approx(PRINTED_58["D_xy"], rel=1e-12)
    assert nd["Omega_z"] == pytest.approx(PRINTED_58["Omega_z"], rel=1e-12)
    # E1: (58) prints k_y^2 = 355.3; (57) gives 95.92 / 0.18 = 532.888...
    assert K[1, 1] == pytest.approx(95.92 / 0.18, rel=1e-12)
    assert abs(K[1, 1] - PRINTED_58["k_y2"]) > 100


def test_nondimensionalisation_scales_with_omega0():
    a = mg.nondimensionalize(omega_0=1e3)
    b = mg.nondimensionalize(omega_0=2e3)
    assert np.allclose(np.asarray(b["K"]) * 4, a["K"])
    assert np.allclose(np.asarray(b["D"]) * 2, a["D"])
    assert b["Omega_z"] * 2 == pytest.approx(a["Omega_z"])


def test_presets_table1(printed, paper):
    assert printed.dsc.tau == (0.05, 0.05) and printed.quantizer.levels == 91
    assert printed.law.k2 == (80.0, 150.0) and printed.estimator.Gamma == (1800.0, 1850.0)
    assert printed.funnel.eps_lo == (1.0, 0.9) and printed.quantizer.level_ratio == (0.9, 0.9)
    # the runnable preset differs only in the named deviations (E5)
    diffs = {k for k in mg.Config.flat_names() if printed.get(k) != paper.get(k)}
    assert diffs == set(mg.presets.PAPER_DEVIATIONS)
    assert paper.dsc.tau == (0.005, 0.005) and paper.quantizer.levels == 95


def test_replace_scalar_broadcast_and_copy(paper):
    c = paper.replace(tau=0.01, k1=(100, 120))
    assert c.dsc.tau == (0.01, 0.01) and c.law.k1 == (100.0, 120.0)
    assert paper.dsc.tau == (0.005, 0.005)  # unchanged: frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.dsc.tau = (1, 1)


def test_replace_n_nodes_regenerates_centres(paper):
    c = paper.replace(n_nodes=5)
    assert np.allclose(np.asarray(c.estimator.centers)[:, 0], np.linspace(-1, 1, 5))


def test_config_roundtrip_json(paper):
    c = mg.Config.from_json(paper.to_json())
    assert c == paper


def test_sector_bound_and_gain(paper):
    eta = (1 - 0.9) / (1 + 0.9)
    assert paper.quantizer.eta[0] == pytest.approx(eta) == pytest.approx(0.05263157894736842)
    assert paper.gain_denominator[0] == pytest.approx(1 - eta)
    assert paper.replace(gain_mode="as_printed").gain_denominator[0] == pytest.approx(0.1)
    assert paper.quantizer.top_level[0] == pytest.approx(0.5 * 0.9 ** (1 - 95))
    assert paper.replace(levels=None).quantizer.top_level[0] == math.inf


BAD = [
    ({"tau": 0}, "DSCParams.tau"),
    ({"tau": -0.1}, "DSCParams.tau"),
    ({"tau": (0.1, 0.2, 0.3)}, "DSCParams.tau"),
    ({"tau": "fast"}, "DSCParams.tau"),
    ({"k1": (150, float("nan"))}, "LawParams.k1"),
    ({"k2": -1}, "LawParams.k2"),
    ({"beta1": 0}, "LawParams.beta1"),
    ({"beta2": float("inf")}, "LawParams.beta2"),
    ({"gain_mode": "fancy"}, "LawParams.gain_mode"),
    ({"level_ratio": 1.0}, "QuantizerParams.level_ratio"),
    ({"level_ratio": 0}, "QuantizerParams.level_ratio"),
    ({"u_min": -0.5}, "QuantizerParams.u_min"),
    ({"levels": 0}, "QuantizerParams.levels"),
    ({"levels": 9.5}, "QuantizerParams.levels"),
    ({"levels": True}, "QuantizerParams.levels"),
    ({"uq_step": 0}, "QuantizerParams.uq_step"),
    ({"n_nodes": 0}, "EstimatorParams.n_nodes"),
    ({"width": -1.5}, "EstimatorParams.width"),
    ({"centers": [[0, 0]] * 3}, "EstimatorParams.centers"),
    ({"Gamma": 0}, "EstimatorParams.Gamma"),
    ({"kappa": -0.1}, "EstimatorParams.kappa"),
    ({"rho_0": (0.1, 0.1)}, "FunnelParams.rho_0"),
    ({"rho_inf": 0}, "FunnelParams.rho_inf"),
    ({"eps_up": -1}, "FunnelParams.eps_up"),
    ({"l": 0}, "FunnelParams.l"),
    ({"K": [[1, 2, 3]]}, "PlantParams.K"),
    ({"D": [[0, 0], [0, float("nan")]]}, "PlantParams.D"),
    ({"Omega_z": "x"}, "PlantParams.Omega_z"),
    ({"x_p0": (5.0, 0.0)}, "PlantParams.x_p0"),
    ({"tua": 0.1}, "Config.replace"),
    # non-finite and negative values inside pairs and matrices of Python floats
    ({"K": ((1.0, 2.0), (2.0, float("inf")))}, "PlantParams.K"),
    ({"D": ((0.01, 0.0), (0.0, float("nan")))}, "PlantParams.D"),
    ({"dist_cos_amp": (1.0, float("nan"))}, "DisturbanceParams.cos_amp"),
    ({"Omega_z": float("-inf")}, "PlantParams.Omega_z"),
    ({"tau": (0.01, -0.02)}, "DSCParams.tau"),
    # what the checks of tuples of Python floats must still refuse
    ({"dist_cos_amp": (True, 1.0)}, "DisturbanceParams.cos_amp"),
    ({"dist_sin_amp": ((1.0, 2.0), (3.0, 4.0))}, "DisturbanceParams.sin_amp"),
    ({"K": ((1.0, 2.0), (2.0, "3"))}, "PlantParams.K"),
    ({"K": ((1.0, 2.0), (2.0,))}, "PlantParams.K"),
    ({"D": ((0.01, 0.0), (0.0, 0.01, 0.0))}, "PlantParams.D"),
    ({"K": ((1.0, 2.0), (2.0, True))}, "PlantParams.K"),
]


@pytest.mark.parametrize("change,param", BAD, ids=[f"{k}" for k, _ in ((next(iter(c)), p) for c, p in BAD)])
def test_bad_parameters_name_themselves(paper, change, param):
    with pytest.raises(mg.ValidationError) as info:
        paper.replace(**change)
    msg = str(info.value)
    assert info.value.parameter == param
    assert msg.startswith(param + ": must be")
    assert "got" in msg
    assert isinstance(info.value, ValueError)


def test_pairs_and_matrices_read_the_same_in_every_form(paper):
    """Tuples of Python floats (checked without an array) give the same record as lists, arrays,
    ints and numpy scalars."""
    forms = [((355.0, 71.0), (71.0, 533.0)), [[355.0, 71.0], [71.0, 533.0]], np.array([[355, 71], [71, 533]]),
             ((355, 71), (71, 533)), ((np.float64(355.0), 71.0), (71.0, np.float32(533.0)))]
    recs = [paper.replace(K=k, dist_cos_amp=(np.float64(20.0), 10)).plant for k in forms]
    assert all(r == recs[0] for r in recs)
    assert all(type(v) is float for r in recs for row in r.K for v in row)
    amps = [paper.replace(dist_cos_amp=a).disturbance.cos_amp for a in ((20.0, 10.0), [20, 10], np.array([20.0, 10.0]))]
    assert amps == [(20.0, 10.0)] * 3 and all(type(v) is float for a in amps for v in a)
    assert paper.replace(dist_cos_amp=5.0).disturbance.cos_amp == (5.0, 5.0)


def test_unknown_name_lists_valid_names(paper):
    with pytest.raises(mg.ValidationError, match="level_ratio"):
        paper.replace(delta=0.9)


def test_physical_validation():
    with pytest.raises(mg.ValidationError, match="PhysicalGyro.m"):
        mg.PhysicalGyro(m=0)
    with pytest.raises(mg.ValidationError, match="omega_0"):
        mg.nondimensionalize(omega_0=-1)
