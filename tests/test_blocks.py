"""The python-control blocks: signals, linearisation, one source with the kernels, interchangeability."""

import control as ct
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import blocks
from memsgyro_ctrl.kernels import funnel, quantizers
from memsgyro_ctrl.signals import vec


def test_plant_linearize_equals_hand_built_statespace(paper):
    sys = blocks.gyroscope(paper, disturbance="input")
    lin = ct.linearize(sys, np.zeros(4), np.zeros(4))
    K = np.asarray(paper.plant.K)
    Dm = np.asarray(paper.plant.D)
    Oz = paper.plant.Omega_z
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2:, :2] = -K
    A[2:, 2:] = -(Dm + 2 * np.array([[0, -Oz], [Oz, 0]]))
    B = np.zeros((4, 4))
    B[2, 0] = B[3, 1] = B[2, 2] = B[3, 3] = 1.0
    assert np.allclose(lin.A, A, atol=1e-6)
    assert np.allclose(lin.B, B, atol=1e-6)
    assert np.allclose(lin.C[:4], np.eye(4), atol=1e-9)
    ss = blocks.gyroscope_linear(paper)
    assert np.allclose(ss.A, A) and np.allclose(ss.B, B)
    assert ss.input_labels == vec("u_q") + vec("xi")


def test_block_signals_are_the_contract(paper):
    g = blocks.gyroscope(paper)
    assert g.input_labels == vec("u_q") and g.output_labels == vec("x_p") + vec("x_v") + vec("F") + vec("xi")
    g2 = blocks.gyroscope(paper, disturbance="input")
    assert g2.input_labels == vec("u_q") + vec("xi") and g2.output_labels == vec("x_p") + vec("x_v") + vec("F")
    p = blocks.ppc(paper)
    assert p.output_labels == vec("e_p") + vec("rho") + vec("zeta") + vec("z") + vec("alpha")
    for est in (blocks.mlp_estimator(paper), blocks.rbf_estimator(paper)):
        assert est.input_labels == vec("x_p") + vec("x_v") + vec("e_v")
        assert est.output_labels[:2] == vec("F_hat")
    assert blocks.mlp_estimator(paper).output_labels == vec("F_hat") + vec("h_sq")
    for q in (blocks.log_quantizer(paper), blocks.uniform_quantizer(paper), blocks.no_quantizer(paper)):
        assert q.input_labels == vec("u") and q.output_labels == vec("u_q")
    assert blocks.rbf_estimator(paper).nstates == 2 * paper.estimator.n_nodes
    assert blocks.mlp_estimator(paper).nstates == 2


def test_blocks_call_the_kernels(paper):
    """A block's output at a point equals the kernel's (one source of truth)."""
    p = blocks.ppc(paper)
    u = np.array([0.2, -0.1, 0.1, 0.0, 4.0, 0.0])
    y = p.output(0.05, [], u)
    f = paper.funnel
    for i in range(2):
        exp = funnel.ppc(0.05, u[i], u[2 + i], u[4 + i], f.rho_0[i], f.rho_inf[i], f.l[i], f.eps_lo[i], f.eps_up[i],
                         paper.law.k1[i])
        assert np.allclose(y[i::2], exp)
    q = blocks.log_quantizer(paper)
    assert q.output(0, [], [123.4, -0.3])[0] == quantizers.log_quantize(123.4, 0.5, 0.9, 95.0)


def test_dsc_step_response_closed_form(paper):
    """(27): the filter's response to a unit step of alpha from rest is 1 - exp(-t/tau)."""
    cfg = paper.replace(tau=(0.01, 0.02))
    sys = blocks.dsc_filter(cfg)
    t = np.linspace(0, 0.1, 201)
    resp = ct.input_output_response(sys, t, np.ones((2, t.size)), [0, 0], solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    assert np.allclose(resp.outputs[0], 1 - np.exp(-t / 0.01), atol=1e-8)
    assert np.allclose(resp.outputs[1], 1 - np.exp(-t / 0.02), atol=1e-8)
    assert np.allclose(resp.outputs[2], np.exp(-t / 0.01) / 0.01, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("controller", ["ppc", "backstepping"])
@pytest.mark.parametrize("quantizer", ["log", "uniform", "hysteresis", "event", None])
def test_every_combination_builds(paper, controller, quantizer):
    for est in ("mlp", "rbf"):
        sys = mg.build_closed_loop(paper, controller=controller, estimator=est, quantizer=quantizer)
        assert isinstance(sys, ct.InterconnectedSystem)
        assert sys.ninputs == 0
        assert set(vec("e_p") + vec("u_q") + vec("F_hat")) <= set(sys.output_labels)
        x0 = mg.initial_state(paper, sys)
        assert np.all(np.isfinite(sys.dynamics(0.0, x0, [])))


def test_mlp_and_rbf_are_interchangeable(paper):
    """Same diagram, same signals: only the estimator's states differ."""
    a = mg.build_closed_loop(paper, estimator="mlp")
    b = mg.build_closed_loop(paper, estimator="rbf")
    common = [s for s in a.output_labels if s in b.output_labels]
    assert set(a.output_labels) - set(common) == set(vec("h_sq"))  # the MLP also gives ||h||^2
    assert b.nstates - a.nstates == 2 * paper.estimator.n_nodes - 2
    # with zero weights both estimate F_hat = 0 and give the same closed-loop rates for the plant
    xa, xb = mg.initial_state(paper, a), mg.initial_state(paper, b)
    ya, yb = a.output(0.0, xa, []), b.output(0.0, xb, [])
    ia = [a.output_labels.index(s) for s in common]
    ib = [b.output_labels.index(s) for s in common]
    assert np.allclose(ya[ia], yb[ib])
    assert np.allclose(a.dynamics(0.0, xa, [])[:6], b.dynamics(0.0, xb, [])[:6])


def test_bad_structure_names(paper):
    with pytest.raises(mg.ValidationError, match=r"controller: must be one of \['ppc', 'backstepping'\]"):
        mg.build_closed_loop(paper, controller="pid")
    with pytest.raises(mg.ValidationError, match="estimator"):
        mg.build_closed_loop(paper, estimator="mlpp")
    with pytest.raises(mg.ValidationError, match="quantizer"):
        mg.build_closed_loop(paper, quantizer="logarithmic")
    with pytest.raises(mg.ValidationError, match="cfg"):
        mg.build_closed_loop({"tau": 1})
    with pytest.raises(mg.ValidationError, match="disturbance"):
        blocks.gyroscope(paper, disturbance="outside")


def test_nan_free_outside_the_funnel(paper):
    """A solver's trial state outside the funnel gives finite outputs (no false 'algebraic loop')."""
    sys = mg.build_closed_loop(paper)
    x = mg.initial_state(paper, sys)
    x[sys.state_labels.index("gyro_x_p[1]")] = -5.0  # far below the funnel
    assert np.all(np.isfinite(sys.dynamics(0.0, x, [])))
    assert np.all(np.isfinite(sys.output(0.0, x, [])))


def _perturbed(v):
    """A nearby value of a configuration field (numbers moved by 1 %), or None for a non-number."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return None
    if isinstance(v, (int, float)):
        return type(v)(v * 1.01 + (1 if isinstance(v, int) else 1e-3))
    if isinstance(v, tuple):
        parts = [_perturbed(x) for x in v]
        return None if any(p is None for p in parts) else tuple(parts)
    return None


@pytest.mark.parametrize("structure", [("ppc", "mlp", "log"), ("backstepping", "rbf", "event"),
                                       ("ppc", "mlp", "hysteresis"), ("ppc", "rbf", "uniform")])
def test_every_packer_reads_only_its_blocks_names(paper, structure):
    """ConfigRecord.pack_config reuses the last p when the block's names have the same values: sound
    only if p depends on nothing else of the configuration. Every other parameter, moved, leaves
    each toolbox block's p as it was, or moves one of its names with it (n_nodes moves the centres);
    and pack_config gives the packer's p, alternating between two configurations."""
    from memsgyro_ctrl.kernel_block import ConfigRecord
    from memsgyro_ctrl.params import Config

    c, e, q = structure
    cd = mg.compile(mg.build_closed_loop(paper, controller=c, estimator=e, quantizer=q))
    records = [b.record for b in cd.plan.blocks if isinstance(b.record, ConfigRecord)]
    assert len(records) >= 6
    moved = 0
    for name in Config.flat_names():
        v = _perturbed(paper.get(name))
        if v is None:
            continue
        try:
            other = paper.replace(**{name: v})
        except mg.ValidationError:
            continue
        moved += 1
        for rec in records:
            before, after = rec.packer(paper), rec.packer(other)
            if name not in rec.names and not np.array_equal(after, before):
                assert [other.get(n) for n in rec.names] != [paper.get(n) for n in rec.names], \
                    f"{name} changes the p of {rec.names} and none of them"
            np.testing.assert_array_equal(rec.pack_config(other), after)
            np.testing.assert_array_equal(rec.pack_config(paper), before)
    assert moved >= 30
