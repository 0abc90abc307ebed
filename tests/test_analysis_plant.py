"""The plant analysis against hand-built matrices and closed forms."""

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.analysis import coriolis_coupling, plant_ss, plant_tf, resonances


def _hand_built(cfg):
    K = np.array(cfg.plant.K)
    D = np.array(cfg.plant.D)
    Oz = cfg.plant.Omega_z
    Om = np.array([[0.0, -Oz], [Oz, 0.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -(D + 2 * Om)]])  # (4)
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return K, D, Om, A, B, C


def test_plant_matrices_are_the_hand_built_ones(paper):
    _K, _D, _Om, A, B, C = _hand_built(paper)
    P = plant_ss(paper)
    np.testing.assert_allclose(P.A, A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(P.B, B, rtol=0, atol=0)
    np.testing.assert_allclose(P.C, C, rtol=0, atol=0)
    assert P.input_labels == ["u_q[0]", "u_q[1]"] and P.output_labels == ["x_p[0]", "x_p[1]"]


@pytest.mark.parametrize("w", [0.0, 1.0, 4.17, 18.0, 23.7, 100.0])
def test_transfer_matrix_is_inverse_of_dynamic_stiffness(paper, w):
    K, D, Om, *_ = _hand_built(paper)
    expected = np.linalg.inv(K - w**2 * np.eye(2) + 1j * w * (D + 2 * Om))
    got = plant_ss(paper)(1j * w)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-14)
    tf = plant_tf(paper)(1j * w)
    np.testing.assert_allclose(tf, expected, rtol=1e-7, atol=1e-12)


def test_resonances_against_eigenvalues_of_K(paper):
    K = np.array(paper.plant.K)
    k11, k12, k22 = K[0, 0], K[0, 1], K[1, 1]
    # closed form of the eigenvalues of a symmetric 2x2 matrix
    m, r = (k11 + k22) / 2, np.hypot((k11 - k22) / 2, k12)
    und = np.sqrt([m - r, m + r])
    res = resonances(paper)
    np.testing.assert_allclose(res.undamped, und, rtol=1e-12)
    # light damping (zeta ~ 2.4e-4) and a slow rotation move the resonances by < 1e-4 relative
    np.testing.assert_allclose(res.damped, und, rtol=1e-4)
    np.testing.assert_allclose(res.peaks, res.damped, rtol=1e-6)
    assert np.all(res.damping_ratio > 0) and np.all(res.damping_ratio < 1e-3)
    # without damping and rotation the poles are exactly +-j sqrt(eig K)
    bare = resonances(paper.replace(D=((0.0, 0.0), (0.0, 0.0)), Omega_z=0.0))
    np.testing.assert_allclose(bare.damped, und, rtol=1e-10)


def test_coriolis_signature_closed_form(paper):
    K, D, Om, *_ = _hand_built(paper)
    w = np.array([0.5, 4.17, 20.0, 60.0])
    cc = coriolis_coupling(paper, w)
    Oz = paper.plant.Omega_z
    det = np.array([np.linalg.det(K - x**2 * np.eye(2) + 1j * x * (D + 2 * Om)) for x in w])
    np.testing.assert_allclose(cc["P21"] - cc["P12"], -4j * w * Oz / det, rtol=1e-9)
    no_rot = coriolis_coupling(paper.replace(Omega_z=0.0), w)
    assert np.all(no_rot["asym"] <= 1e-12 * np.abs(no_rot["P12"]))  # roundoff only
    np.testing.assert_allclose(cc["P12_norot"], cc["P21_norot"], rtol=1e-12)
    at0 = coriolis_coupling(paper, [0.0])
    assert at0["asym"][0] <= 1e-14 * abs(at0["P12"][0])  # the Coriolis term vanishes at w = 0


def test_bad_arguments_raise_validation_error(paper):
    with pytest.raises(mg.ValidationError, match="cfg"):
        plant_ss("paper")
    with pytest.raises(mg.ValidationError, match="outputs"):
        plant_ss(paper, outputs="x_v")
    with pytest.raises(mg.ValidationError, match="omega"):
        coriolis_coupling(paper, [-1.0])
