"""The channels with sampled memory: the hysteresis LQ and the event-triggered sender.

The kernels are driven step by step as the compiled engine drives them (``out`` at the sample
instant from the memory held so far, then ``update``), against the rules written out here from the
cells of (5); two short closed-loop runs check the funnel and the transmissions.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import memsgyro_ctrl as mg
from memsgyro_ctrl import blocks
from memsgyro_ctrl.kernels import quantizers as kq


def _drive(block, us):
    """Outputs and memories of a block with sampled memory over the input samples ``us`` ((n, 2))."""
    p = block.record.pack()
    x = np.asarray(block.x0_default, float).copy()
    ys, xs = [], []
    for k, u in enumerate(np.asarray(us, float)):
        y = np.zeros(2)
        block.out_kernel(k * 1e-4, x, u, p, y)
        xn = np.zeros_like(x)
        block.update_kernel(k * 1e-4, x, u, p, y, xn)
        ys.append(y)
        xs.append(x)
        x = xn
    return np.array(ys), np.array(xs)


# ------------------------------------------------------------------ the cells of (5), written out
def _level_index(q, u_min, d):
    """r with |q| = u_min d^(1-r), or 0 for q = 0 (None if q is no level)."""
    if q == 0.0:
        return 0
    r = 1.0 - math.log(abs(q) / u_min) / math.log(d)
    return round(r) if abs(r - round(r)) < 1e-7 and round(r) >= 1 else None


def _widened_cell(r, u_min, d, m, levels):
    """(lo, hi) of |u| for level index r >= 1, or (None, hi) for the dead zone, widened by m cells."""
    eta = (1 - d) / (1 + d)
    w = d ** m
    if r == 0:
        return None, u_min / (1 + eta) / w
    u_r = u_min * d ** (1 - r)
    hi = math.inf if r >= levels else u_r / (1 - eta) / w
    return u_r / (1 + eta) * w, hi


def _inside(u, q_prev, u_min, d, m, levels, tol):
    """+1: u strictly inside q_prev's widened cell (by the relative tol), -1 strictly outside, 0 on an edge."""
    r = _level_index(q_prev, u_min, d)
    lo, hi = _widened_cell(r, u_min, d, m, levels)
    a = abs(u)
    if lo is None:
        return 1 if a < hi * (1 - tol) else (-1 if a > hi * (1 + tol) else 0)
    if u == 0.0 or math.copysign(1, u) != math.copysign(1, q_prev):
        return -1
    if lo * (1 + tol) < a < hi * (1 - tol):
        return 1
    if a < lo * (1 - tol) or a > hi * (1 + tol):
        return -1
    return 0


def _log_walk(draw_steps, signs, u0):
    """A random walk in ln|u| (so it wanders across neighbouring cells), with sign flips and zeros."""
    out, lu, s = [], math.log(u0), 1.0
    for step, flip in zip(draw_steps, signs):
        lu += step
        if flip == 1:
            s = -s
        out.append(0.0 if flip == 2 else s * math.exp(lu))
    return out


walks = st.tuples(st.lists(st.floats(-0.2, 0.2), min_size=2, max_size=60),
                  st.lists(st.sampled_from([0, 0, 0, 0, 0, 0, 0, 0, 1, 2]), min_size=60, max_size=60),
                  st.floats(0.05, 50.0))


@given(walk=walks, d=st.floats(0.5, 0.97), um=st.floats(0.05, 2.0), m=st.floats(0.0, 0.99),
       levels=st.sampled_from([3.0, 12.0, math.inf]))
@settings(max_examples=300, deadline=None)
def test_hysteresis_kernel_levels_and_changes(walk, d, um, m, levels):
    """Output always a level of (5) or 0; kept while u stays in the kept level's widened cell; when it
    changes, u has left that cell and the new output is (5) of u."""
    us = _log_walk(*walk)
    kept, rs, prev = 0.0, 0.0, None
    for u in us:
        r_new = kq.hysteresis_index(u, kept, rs, um, d, levels, m)
        q = kq.signed_level(r_new, um, d)
        r = _level_index(q, um, d)
        assert r is not None and r <= levels, (u, q)
        assert q == 0.0 or math.copysign(1, q) == math.copysign(1, u)
        if prev is None:
            assert q == kq.log_quantize(u, um, d, levels)  # nothing kept: the LQ itself
        else:
            where = _inside(u, prev, um, d, m, levels, 1e-9)
            if q != prev:
                assert where <= 0, (u, prev, q)
                assert q == kq.log_quantize(u, um, d, levels)
            if where == 1:
                assert q == prev
            if where == -1:  # left the widened cell: the LQ of u, whether or not it is another level
                assert q == kq.log_quantize(u, um, d, levels)
        kept, rs, prev = 1.0, r_new, q


@given(walk=walks, d=st.floats(0.5, 0.97), um=st.floats(0.05, 2.0))
@settings(max_examples=150, deadline=None)
def test_hysteresis_with_zero_margin_is_the_lq(walk, d, um):
    kept, rs = 0.0, 0.0
    for u in _log_walk(*walk):
        rs = kq.hysteresis_index(u, kept, rs, um, d, 40.0, 0.0)
        kept = 1.0
        assert kq.signed_level(rs, um, d) == kq.log_quantize(u, um, d, 40.0)


def test_hysteresis_block_by_hand(paper):
    """u crossing the edge between levels 14 and 15 of (5) (u_min 0.5, d 0.9) back and forth: the LQ
    switches at every crossing, the hysteresis (m = 0.2) only once u is a fifth of a cell beyond it."""
    d, eta = 0.9, 0.1 / 1.9
    L = lambda r: 0.5 * d ** (1 - r)
    edge = L(14) / (1 - eta)  # upper edge of cell 14 = lower edge of cell 15: 2.0763
    w = d ** 0.2
    a = [2.0, edge * 1.001, edge * 0.999, edge * 1.001, edge / w * 1.001, edge * 0.999, edge * w * 0.999, 2.0]
    us = np.column_stack([a, -np.array(a)])
    q = blocks.hysteresis_quantizer(paper)
    y, x = _drive(q, us)
    want = [L(14), L(14), L(14), L(14), L(15), L(15), L(14), L(14)]
    np.testing.assert_allclose(y[:, 0], want, rtol=1e-14)
    np.testing.assert_allclose(y[:, 1], -np.array(want), rtol=1e-14)
    lq = [kq.log_quantize(v, 0.5, 0.9, 91.0) for v in a]
    assert lq == pytest.approx([L(14), L(15), L(14), L(15), L(15), L(14), L(14), L(14)], rel=1e-14)
    # the memory: nothing kept before the first sample, then the signed index of the level applied
    assert x[0].tolist() == [0.0, 0.0, 0.0]
    assert x[5].tolist() == [1.0, 15.0, -15.0]


def test_event_sender_by_hand(paper):
    """Threshold 5 % of u at the last transmission, compare u: what is sent, sample by sample."""
    L = lambda r: 0.5 * 0.9 ** (1 - r)  # levels of (5); cells 13: (1.682, 1.869], 14: (1.869, 2.076]
    u = [2.0, 2.07, 2.08, 2.07, 2.0999, 2.1001, 2.05, 1.88, 1.87, 1.86, 1.80]
    # k: 0 first sample, sent. 1-4: |u - 2.0| < 0.1 held (the LQ alternates 14/15). 5: |0.1001| > 0.1, Q = L(15)
    # sent, ref 2.1001. 6: |0.0501| <= 0.105 held. 7: |0.2201| > 0.105, Q = L(14) sent, ref 1.88. 8, 9: within
    # 0.094 held (Q(1.86) = L(13) is not sent). 10: |0.08| <= 0.094 held.
    want = [L(14)] * 5 + [L(15)] * 2 + [L(14)] * 4
    sent = [0, 5, 7]
    q = blocks.event_quantizer(paper)
    us = np.column_stack([u, np.full(len(u), 0.3)])  # axis 1 in the dead zone throughout
    y, x = _drive(q, us)
    np.testing.assert_allclose(y[:, 0], want, rtol=1e-14)
    assert np.all(y[:, 1] == 0.0)
    changes = [0] + [k for k in range(1, len(u)) if y[k, 0] != y[k - 1, 0]]
    assert changes == sent
    # the memory after each transmission: the value held and u at the transmission
    np.testing.assert_allclose(x[6, [1, 3]], [L(15), 2.1001], rtol=1e-14)
    np.testing.assert_allclose(x[8, [1, 3]], [L(14), 1.88], rtol=1e-14)
    # a trigger whose Q(u) equals the held value sends nothing and keeps c_ref: ref stays 2.0 at k = 1..5
    ev = blocks.event_quantizer(paper.replace(event_threshold=0.02))
    y2, x2 = _drive(ev, np.column_stack([[2.0, 1.95, 1.90, 1.85], [0.0] * 4]))
    np.testing.assert_allclose(y2[:, 0], [L(14), L(14), L(14), L(13)], rtol=1e-14)
    np.testing.assert_allclose(x2[1:, 3], [2.0, 2.0, 2.0])
    # compare the quantized value: a change of one level (11 %) is below 15 % and is not sent
    qq = blocks.event_quantizer(paper.replace(event_compare="quantized", event_threshold=0.15))
    y3, _ = _drive(qq, np.column_stack([[2.0, 2.1, 2.3, 2.5, 1.9], [0.0] * 5]))
    np.testing.assert_allclose(y3[:, 0], [L(14), L(14), L(14), L(16), L(14)], rtol=1e-14)


@given(walk=walks, thr=st.floats(0.0, 0.5), floor=st.sampled_from([0.0, 0.05]),
       cmp=st.sampled_from(["input", "quantized"]))
@settings(max_examples=100, deadline=None)
def test_event_sender_properties(paper, walk, thr, floor, cmp):
    """Every output is (5) of the input at some sample not later than it, the output changes only at a
    trigger, and with threshold and floor 0 the sender is the LQ."""
    a = np.array(_log_walk(*walk))
    us = np.column_stack([a, a[::-1]])
    q = blocks.event_quantizer(paper.replace(event_threshold=thr, event_floor=floor, event_compare=cmp))
    y, x = _drive(q, us)
    lq = np.vectorize(lambda v: kq.log_quantize(v, 0.5, 0.9, 91.0))(us)
    for i in range(2):
        for k in range(len(a)):
            assert y[k, i] in lq[:k + 1, i]
            if k == 0:
                assert y[0, i] == lq[0, i]  # the first sample is sent
                continue
            c = lq[k, i] if cmp == "quantized" else us[k, i]
            ref = x[k, 3 + i]
            gap = abs(c - ref) - (thr * abs(ref) + floor)
            if abs(gap) < 1e-12 * (1 + abs(ref)):
                continue  # on the threshold itself: either is right
            if gap > 0:  # the trigger fires: (5) of u is applied, sent if it differs from the held value
                assert y[k, i] == lq[k, i]
            else:
                assert y[k, i] == y[k - 1, i]
    lq_only = blocks.event_quantizer(paper.replace(event_threshold=0.0, event_floor=0.0, event_compare=cmp))
    np.testing.assert_array_equal(_drive(lq_only, us)[0], lq)


def test_blocks_in_python_control_are_the_lq_at_their_initial_memory(paper):
    for make in (blocks.hysteresis_quantizer, blocks.event_quantizer):
        b = make(paper)
        assert b.has_memory
        x0 = b.x0_default
        for u in ([2.0, -0.3], [-150.0, 7.7]):
            np.testing.assert_array_equal(b.output(0.0, x0, u), [kq.log_quantize(v, 0.5, 0.9, 91.0) for v in u])
        np.testing.assert_array_equal(b._rhs(0.0, x0, np.array([2.0, 1.0])), np.zeros(b.nstates))
        sys = mg.build_closed_loop(paper, quantizer=b)
        assert np.all(np.isfinite(sys.dynamics(0.0, mg.initial_state(paper, sys), [])))
    with pytest.raises(mg.ValidationError, match="sampled memory"):
        mg.simulate(paper, T=0.01, engine="control", quantizer="hysteresis")


@pytest.mark.parametrize("change,param", [
    ({"hyst_margin": 1.0}, "QuantizerParams.hyst_margin"), ({"hyst_margin": -0.1}, "QuantizerParams.hyst_margin"),
    ({"event_threshold": -0.01}, "QuantizerParams.event_threshold"),
    ({"event_floor": float("nan")}, "QuantizerParams.event_floor"),
    ({"event_compare": "both"}, "QuantizerParams.event_compare"),
])
def test_bad_channel_parameters(paper, change, param):
    with pytest.raises(mg.ValidationError) as info:
        paper.replace(**change)
    assert info.value.parameter == param


def test_params_reach_the_blocks_by_flat_name(paper):
    c = paper.replace(hyst_margin=(0.1, 0.3), event_threshold=0.2, event_floor=(0.0, 0.5), event_compare="quantized")
    assert c.get("hyst_margin") == (0.1, 0.3)
    h = blocks.hysteresis_quantizer(c).record.pack()
    assert h[-2:].tolist() == [0.1, 0.3]
    e = blocks.event_quantizer(c).record.pack()
    assert e[-5:].tolist() == [0.2, 0.2, 0.0, 0.5, 1.0]


# ------------------------------------------------------------------ in the loop (one compile each)
@pytest.mark.parametrize("quantizer", ["hysteresis", "event"])
def test_closed_loop_stays_in_funnel_and_sends_less(paper, quantizer):
    """The paper's sampled study (1 s; after compilation a run takes milliseconds, so the claim of the
    default parameters is tested as it is made): inside the funnel, at most half the LQ's
    transmissions on each axis, and the record shows the memory: u_q at t_k is the memory held after t_k."""
    T = 1.0
    lq = mg.simulate(paper, T=T)
    res = mg.simulate(paper, T=T, quantizer=quantizer)
    assert res.completed and np.all(mg.metrics.funnel_margin(res) > 0)
    n_lq, n = mg.metrics.transmissions(lq), mg.metrics.transmissions(res)
    assert np.all(n <= n_lq / 2), (n, n_lq)
    # what the actuator holds over [t_k, t_k+1) is the memory written at t_k (recorded at t_k+1)
    for i in range(2):
        mem = res.signal(f"quant_r[{i}]") if quantizer == "hysteresis" else res.signal(f"quant_s[{i}]")
        held = res.u_q[:-1, i]
        if quantizer == "hysteresis":
            held = np.sign(held) * np.array([_level_index(v, 0.5, 0.9) for v in held])
        np.testing.assert_array_equal(mem[1:], held)
    # the steady accuracy stays within a factor 1.5 of the LQ's
    assert np.all(mg.metrics.steady_std(res, 0.5) < 1.5 * mg.metrics.steady_std(lq, 0.5))
