"""The lane-wise engine on other structures than the paper's: the comparison law and the RBFNN
(kernels with loops of varying length, kept as they are), the quantizers with sampled memory
(hysteresis, the event-triggered sender: the ``update`` path), and a diagram with a user's own
block (one file of the user's code, run in both engines)."""

import math

import control as ct
import numba
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import batch
from memsgyro_ctrl.kernels.vmath import grid_lane_form, lane_form, lane_passes
from memsgyro_ctrl.signals import vec

T, DT, T_FROM = 0.03, 1e-4, 0.015


def _same(a, b, exact_counts, rel=1e-9):
    assert a["status"] == b["status"]
    for col in batch.METRIC_COLUMNS:
        x, y = a[col], b[col]
        if col.startswith("transmissions") and not exact_counts:
            assert abs(x - y) <= 2, col
        elif isinstance(y, float) and math.isnan(y):
            assert math.isnan(x), col
        elif isinstance(y, float):
            assert x == pytest.approx(y, rel=rel, abs=1e-12), col
        else:
            assert x == y, col


@pytest.fixture(scope="module")
def scenarios(paper):
    return [paper.replace(Omega_z=w, level_ratio=d, name=f"w{k}")
            for k, (w, d) in enumerate(zip(np.linspace(0.08, 0.12, 5), np.linspace(0.75, 0.9, 5)))]


@pytest.mark.parametrize("structure", [("backstepping", "rbf", "event"), ("ppc", "mlp", "hysteresis")])
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_other_structures_in_lanes(scenarios, structure, mode):
    c, e, q = structure
    kw = {"T": T, "dt": DT, "mode": mode, "controller": c, "estimator": e, "quantizer": q, "record": "metrics",
          "t_from": T_FROM}
    lanes = mg.simulate_batch(scenarios, lanes=True, **kw)
    scalar = mg.simulate_batch(scenarios, **kw)
    assert lanes.info["lanes"] == len(scenarios)
    for b in range(len(scenarios)):
        _same(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=mode == "sampled")
    assert lanes.metrics["steady_std[0]"].nunique() == len(scenarios)


# ----------------------------------------------------------------------------- a user's block
@numba.njit
def soft_deadband_out(t, x, u, p, y):
    """A smooth dead band: u (1 - exp(-(u/b)^2)), per axis."""
    for i in range(2):
        r = u[i] / p[i]
        y[i] = u[i] * (1.0 - math.exp(-r * r))


def test_a_users_block_runs_lane_wise_from_the_same_file(paper):
    q = mg.kernel_block(soft_deadband_out, inputs=vec("u"), outputs=vec("u_q"), params={"band": (0.05, 0.05)},
                        name="quant")
    sys = mg.build_closed_loop(paper, quantizer=q)
    params = [{"band": (b, 2 * b)} for b in (0.01, 0.03, 0.1)]
    kw = {"T": T, "dt": DT, "record": "metrics", "t_from": T_FROM, "params": params, "mode": "continuous"}
    lanes = mg.simulate_batch(sys, lanes=True, **kw)
    scalar = mg.simulate_batch(sys, **kw)
    assert lanes.info["lanes"] == 3
    # This loop is sensitive to rounding: the dead band lets u reach 1.6e4 in the first steps, and
    # over T = 0.03 s one ulp more in x_p0 moves the scalar engine's steady_std[1] by 1.1e-8 (sampled
    # mode). The engines round differently (the lane loops fuse multiply-adds: 1.9e-8 here, in the
    # continuous mode), so they are held to 1e-6, which no error of the wiring or of a kernel meets.
    for b in range(3):
        _same(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=False, rel=1e-6)
    assert lanes.metrics["steady_std[0]"].nunique() == 3  # the bands change the loop
    # and the block is the python-control system it was (its kernel unchanged by the lane form)
    assert isinstance(sys, ct.InterconnectedSystem)
    np.testing.assert_allclose(q.output(0.0, [], [0.1, -0.2]),
                               [0.1 * (1 - math.exp(-4.0)), -0.2 * (1 - math.exp(-16.0))], rtol=1e-15)


# ----------------------------------------------------------------------------- a user's lane form
@numba.njit
def _series(a, n):
    """sum_{k < n} a^k / k!: a loop whose length is a parameter (it would keep the kernel scalar)."""
    s = 0.0
    term = 1.0
    for k in range(int(n)):
        s += term
        term *= a / (k + 1)
    return s


@lane_form(_series, interleave=2)
@numba.njit(inline="always")
def _series_lanes(a, n):
    """The same terms in the same order for n <= 8: eight fixed steps, the ones past n adding 0."""
    s = 0.0
    term = 1.0
    for k in range(8):
        s += term if k < n else 0.0
        term *= a / (k + 1)
    return s


@numba.njit
def series_gain_out(t, x, u, p, y):
    """u_q = g u, with g the exponential series of p[1] truncated at p[0] terms, per axis."""
    g = _series(p[1], p[0])
    for i in range(2):
        y[i] = g * u[i]


def test_a_users_lane_form_with_its_lanes_ok(paper):
    from memsgyro_ctrl import compiler
    from memsgyro_ctrl.kernels import vmath

    with pytest.raises(mg.ValidationError) as err:
        mg.kernel_block(series_gain_out, inputs=vec("u"), outputs=vec("u_q"), params={"n": 4.0, "a": 0.01},
                        lanes_ok=True)
    assert err.value.parameter == "lanes_ok"
    q = mg.kernel_block(series_gain_out, inputs=vec("u"), outputs=vec("u_q"), params={"n": 4.0, "a": 0.01},
                        name="quant", lanes_ok=lambda p: p[0] <= 8)
    sys = mg.build_closed_loop(paper, quantizer=q)
    cd = mg.compile(sys)
    qi = next(bi for bi, b in enumerate(cd.plan.blocks) if b.name == "quant")
    assert not vmath.scalar_in_lanes(series_gain_out)  # the lane form stands in for the loop
    assert qi not in compiler.scalar_lane_blocks(cd)
    assert compiler.lane_interleaved(cd)[(qi, "out")] == 2
    params = [{"n": n, "a": a} for n, a in ((3.0, 0.01), (5.0, -0.02), (8.0, 0.05), (12.0, 0.03))]
    kw = {"T": T, "dt": DT, "record": "metrics", "t_from": T_FROM, "params": params, "mode": "sampled"}
    lanes = mg.simulate_batch(sys, lanes=True, **kw)
    scalar = mg.simulate_batch(sys, **kw)
    assert lanes.info["lanes"] == 3  # n = 12 is beyond the lane form: the scalar engine ran it
    for b in range(4):
        _same(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=True)
    assert lanes.metrics["steady_std[0]"].nunique() == 4
    # python-control sees the kernel itself, n terms
    g = sum(0.03**k / math.factorial(k) for k in range(12))
    np.testing.assert_allclose(q.output(0.0, [], [0.5, -0.25], params={"n": 12.0, "a": 0.03}), [0.5 * g, -0.25 * g],
                               rtol=1e-15)


# ----------------------------------------------------------------------------- a user's grid lane form
@numba.njit
def wobble_out(t, x, u, p, y):
    """A rate of one's own: Omega_z = a + b sin(w t)."""
    y[0] = p[0] + p[1] * math.sin(p[2] * t)


@numba.njit
def wobble_grid(t0, h, n, p, Y):
    """wobble_out on the grid t0 + i h by a rotation."""
    s, c, sh, ch = math.sin(p[2] * t0), math.cos(p[2] * t0), math.sin(p[2] * h), math.cos(p[2] * h)
    for i in range(n):
        Y[i, 0] = p[0] + p[1] * s
        s, c = s * ch + c * sh, c * ch - s * sh


@numba.njit(inline="always")
def _wobble_row(y, a, b, s, c, sh, ch):
    for l in range(y.shape[0]):
        y[l] = a[l] + b[l] * s[l]
        s[l], c[l] = s[l] * ch[l] + c[l] * sh[l], c[l] * ch[l] - s[l] * sh[l]


@grid_lane_form(wobble_grid)
@numba.njit
def wobble_grid_lanes(t0, h, n, P, Y):
    """wobble_grid for every scenario at once: P[j, l], Y[i, 0, l]; the same operations."""
    R = np.empty((4, P.shape[1]))
    for l in range(P.shape[1]):
        w = P[2, l]
        R[0, l], R[1, l], R[2, l], R[3, l] = math.sin(w * t0), math.cos(w * t0), math.sin(w * h), math.cos(w * h)
    for i in range(n):
        _wobble_row(Y[i, 0], P[0], P[1], R[0], R[1], R[2], R[3])


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_users_grid_lane_form(paper, mode):
    """A user's block of time alone with a grid kernel and its lane-wise form (one file of the
    user's code): the lane-wise engine tabulates every scenario's rate at once and gives the scalar
    engine's figures; python-control runs the block's out kernel."""
    from memsgyro_ctrl.compiler import lane_source
    from memsgyro_ctrl.kernels import vmath

    om = mg.kernel_block(wobble_out, inputs=[], outputs=["Omega_z"], params={"wob_a": 0.1, "wob_b": 0.02, "wob_w": 9.0},
                         grid=wobble_grid, name="wobble")
    assert vmath.grid_lanes(wobble_grid) is wobble_grid_lanes
    sys = mg.build_closed_loop(paper, rate=om)
    cd = mg.compile(sys)
    wi = next(bi for bi, b in enumerate(cd.plan.blocks) if b.name == "wobble")
    assert f"k{wi}_grid_lanes(t0, h, n, P[" in lane_source(cd)
    params = [{"wob_a": 0.1 + 0.002 * k, "wob_b": 0.02 * (1 + k % 3), "wob_w": 5.0 + k} for k in range(6)]
    kw = {"T": T, "dt": DT, "record": "metrics", "t_from": T_FROM, "params": params, "mode": mode}
    lanes = mg.simulate_batch(sys, lanes=True, **kw)
    scalar = mg.simulate_batch(sys, **kw)
    assert lanes.info["lanes"] == 6
    for b in range(6):
        _same(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=mode == "sampled")
    assert lanes.metrics["steady_std[0]"].nunique() == 6
    np.testing.assert_allclose(om.output(0.3, [], []), [0.1 + 0.02 * math.sin(9.0 * 0.3)], rtol=1e-15)


# ----------------------------------------------------------------------------- a user's lane passes
@numba.njit
def _ripple_exponent(u, b):
    return -(u / b) * (u / b)


@numba.njit
def _ripple(u, e, a):
    return u * (1.0 + a * e)


@numba.njit
def ripple_out(t, x, u, p, y):
    """u_q = u (1 + a exp(-(u/b)^2)), per axis: a gain that rises near zero."""
    for i in range(2):
        y[i] = _ripple(u[i], math.exp(_ripple_exponent(u[i], p[1])), p[0])


@numba.njit
def _ripple_pass0(t, x, u, p, y, s):
    for i in range(2):
        s[i] = _ripple_exponent(u[i], p[1])


@numba.njit
def _ripple_pass1(t, x, u, p, y, s):
    for i in range(2):
        s[i] = math.exp(s[i])


@numba.njit
def _ripple_pass2(t, x, u, p, y, s):
    for i in range(2):
        y[i] = _ripple(u[i], s[i], p[0])


lane_passes(ripple_out, (_ripple_pass0, _ripple_pass1, _ripple_pass2), scratch=2)


@numba.njit
def ripple_whole_out(t, x, u, p, y):
    """ripple_out without lane passes: the lane-wise engine runs it in one loop."""
    for i in range(2):
        y[i] = _ripple(u[i], math.exp(_ripple_exponent(u[i], p[1])), p[0])


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_users_lane_passes(paper, mode):
    """A user's block whose kernel has lane passes, in one file: the lane-wise module runs the passes,
    each in a loop of its own, with the statements that gather the block's inputs before the first;
    the lanes give the scalar engine's figures (which runs the kernel itself), and python-control's
    view is the kernel."""
    import re

    from memsgyro_ctrl import compiler

    q = mg.kernel_block(ripple_out, inputs=vec("u"), outputs=vec("u_q"), params={"a": 0.2, "b": 0.5},
                        name="quant")
    sys = mg.build_closed_loop(paper, quantizer=q)
    cd = mg.compile(sys)
    qi = next(bi for bi, b in enumerate(cd.plan.blocks) if b.name == "quant")
    assert compiler.lane_passed(cd)[(qi, "out")] == (3, 2)
    src = compiler.lane_source(cd)
    (fn,) = {m.group(1) for m in re.finditer(rf"def (lanes_\d+)\([^\n]*\n(?:(?!\n\n\n).)*?k{qi}_out_0\(", src,
                                              flags=re.DOTALL)}
    body = src[src.index(f"def {fn}("):src.index("\n\n\n", src.index(f"def {fn}("))]
    loops = body.split("    for l in range(LANES):\n")[1:]
    assert len(loops) == 3
    assert re.search(r"U\[\d+, l\] = Y\[\d+, l\]", loops[0]) and f"k{qi}_out_0(" in loops[0]
    assert [f"k{qi}_out_{j}(" in loops[j] for j in range(3)] == [True] * 3
    assert "SC[0:2, l]" in loops[2] and f"k{qi}_out(" not in body
    params = [{"a": a, "b": b} for a, b in ((0.1, 20.0), (0.2, 50.0), (-0.2, 500.0))]  # b near |u|: it matters
    kw = {"T": T, "dt": DT, "record": "metrics", "t_from": T_FROM, "params": params, "mode": mode}
    lanes = mg.simulate_batch(sys, lanes=True, **kw)
    scalar = mg.simulate_batch(sys, **kw)
    whole = mg.simulate_batch(mg.build_closed_loop(paper, quantizer=mg.kernel_block(
        ripple_whole_out, inputs=vec("u"), outputs=vec("u_q"), params={"a": 0.2, "b": 0.5}, name="quant")),
        lanes=True, **kw)
    assert lanes.info["lanes"] == whole.info["lanes"] == 3
    # the passes are the kernel in the lanes bit for bit (the same operations in the same order)
    for col in batch.METRIC_COLUMNS:
        np.testing.assert_array_equal(lanes.metrics[col].to_numpy(), whole.metrics[col].to_numpy(), err_msg=col)
    # and the scalar engine's figures to 1e-6: without a quantizer's levels this loop is as sensitive
    # to rounding as test_a_users_block_runs_lane_wise_from_the_same_file's (up to 1.3e-8 here, in the
    # continuous mode, between the lanes' vexp and multiply-adds and the scalar engine's arithmetic)
    for b in range(3):
        _same(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=False, rel=1e-6)
    assert lanes.metrics["steady_std[0]"].nunique() == 3
    np.testing.assert_allclose(q.output(0.0, [], [0.1, -0.4]),
                               [0.1 * (1 + 0.2 * math.exp(-0.04)), -0.4 * (1 + 0.2 * math.exp(-0.64))], rtol=1e-15)
