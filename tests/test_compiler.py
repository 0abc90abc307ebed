"""The diagram compiler: user blocks, ordering, algebraic loops, parameters, both worlds agreeing."""

import hashlib
import itertools
import math
import os

import control as ct
import numba
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.compiler import AlgebraicLoopError, UncompilableBlockError
from memsgyro_ctrl.signals import vec

STRUCTURES = list(itertools.product(("ppc", "backstepping"), ("mlp", "rbf"), ("log", "uniform", None)))


# ----------------------------------------------------------------------------- user blocks of the tests
@numba.njit
def deadband_out(t, x, u, p, y):
    for i in range(2):
        y[i] = 0.0 if abs(u[i]) < p[i] else u[i]


@numba.njit
def zero_out(t, x, u, p, y):
    y[0] = 0.0
    y[1] = 0.0


def deadband(band=(0.5, 0.5), name="quant"):
    return mg.kernel_block(deadband_out, inputs=vec("u"), outputs=vec("u_q"), params={"band": band}, name=name)


def zero_estimator(name="est"):
    return mg.kernel_block(zero_out, inputs=vec("x_p") + vec("x_v") + vec("e_v"), outputs=vec("F_hat"),
                           feedthrough=False, name=name)


@numba.njit
def lowpass_out(t, x, u, p, y):
    y[0] = x[0]


@numba.njit
def lowpass_rhs(t, x, u, p, dx):
    dx[0] = (u[0] - x[0]) / p[0]


def test_user_block_is_an_ordinary_python_control_system():
    q = deadband()
    assert isinstance(q, ct.NonlinearIOSystem)
    np.testing.assert_array_equal(q.output(0.0, [], [0.2, -3.0]), [0.0, -3.0])
    np.testing.assert_array_equal(q.output(0.0, [], [0.2, -3.0], params={"band": (0.1, 5.0)}), [0.2, 0.0])
    lp = mg.kernel_block(lowpass_out, lowpass_rhs, inputs=["r"], outputs=["y"], states=["s"], params={"tau": 0.5},
                         feedthrough=False)
    assert lp.dynamics(0.0, [1.0], [3.0]) == pytest.approx([4.0])  # (3 - 1)/0.5


def test_user_blocks_run_compiled_and_agree_with_input_output_response(smooth):
    """A dead-band quantizer and a zero estimator in the paper's loop, compiled, against python-control."""
    cfg = smooth
    sys = mg.build_closed_loop(cfg, estimator=zero_estimator(), quantizer=deadband())
    fast = mg.simulate(sys, T=0.05, dt=1e-5, mode="continuous")
    ctrl = mg.simulate(sys, T=0.05, dt=1e-3, engine="control", method="LSODA", rtol=1e-10, atol=1e-12, max_step=1e-4)
    k = np.searchsorted(fast.t, ctrl.t)
    assert np.allclose(fast.t[k], ctrl.t)
    err = np.abs(fast.e_p[k] - ctrl.e_p).max()
    assert err < 1e-7, err
    assert np.all(fast.F_hat == 0.0)  # the zero estimator
    u, uq = fast.u, fast.u_q
    assert np.all((np.abs(u) < 0.5) == (uq == 0.0)) and np.all(uq[np.abs(u) >= 0.5] == u[np.abs(u) >= 0.5])


def test_a_user_state_block_runs_compiled_and_in_python_control():
    """A first-order low-pass of a step, compiled: exp(-t/tau) in closed form."""
    lp = mg.kernel_block(lowpass_out, lowpass_rhs, inputs=["r"], outputs=["y"], states=["s"], params={"tau": 0.25},
                         feedthrough=False, name="lp")

    @numba.njit
    def step_out(t, x, u, p, y):
        y[0] = 1.0

    src = mg.kernel_block(step_out, inputs=[], outputs=["r"], name="src")
    sys = ct.interconnect([src, lp], inplist=[], outlist=["y"])
    res = mg.simulate(sys, T=1.0, dt=1e-3, mode="continuous")
    np.testing.assert_allclose(res.y, 1.0 - np.exp(-res.t / 0.25), atol=1e-12)
    # a parameter override reaches the kernel through the record
    res2 = mg.simulate(sys, T=1.0, dt=1e-3, mode="continuous", params={"tau": 0.5})
    np.testing.assert_allclose(res2.y, 1.0 - np.exp(-res2.t / 0.5), atol=1e-12)


def test_renaming_every_block_changes_no_number(paper):
    base = mg.build_closed_loop(paper)
    renamed = ct.interconnect([b.copy(name=f"b{k}_{b.name}") for k, b in enumerate(base.syslist)], inplist=[],
                              outlist=base.output_labels)
    a = mg.simulate(base, T=0.1, dt=1e-4, mode="sampled")
    b = mg.simulate(renamed, T=0.1, dt=1e-4, mode="sampled")
    assert b.state_labels != a.state_labels
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.e_p, b.e_p)
    np.testing.assert_array_equal(a.u_q, b.u_q)
    # and the initial state of python-control's world follows the blocks, not their names
    np.testing.assert_array_equal(mg.initial_state(paper, base), mg.initial_state(paper, renamed))
    assert mg.initial_state(paper, renamed)[4] != 0.0  # abar(0) = alpha(0)


@pytest.mark.parametrize("change", [{"level_ratio": 0.8}, {"k1": 100.0}, {"tau": (0.004, 0.006)},
                                    {"Gamma": 1000.0, "gain_mode": "as_printed"}])
def test_params_overrides_equal_cfg_replace(paper, change):
    sys = mg.build_closed_loop(paper)
    via_params = mg.simulate(sys, T=0.05, dt=1e-4, mode="sampled", params=change)
    via_cfg = mg.simulate(paper.replace(**change), T=0.05, dt=1e-4, mode="sampled")
    np.testing.assert_array_equal(via_params.u, via_cfg.u)
    np.testing.assert_array_equal(via_params.states, via_cfg.states)
    # python-control's own evaluation of the diagram sees the same derived quantities (g of the law)
    x = mg.initial_state(paper.replace(**change), sys)
    sys_rhs = sys.dynamics(0.0, x, [], params=change)
    ref = mg.build_closed_loop(paper.replace(**change))
    np.testing.assert_array_equal(sys_rhs, ref.dynamics(0.0, x, []))


def test_bad_override_is_a_validation_error(paper):
    sys = mg.build_closed_loop(paper)
    with pytest.raises(mg.ValidationError, match="tau"):
        mg.simulate(sys, T=0.01, params={"tau": -1.0})
    with pytest.raises(mg.ValidationError, match="params"):
        mg.simulate(sys, T=0.01, params={"no_such_parameter": 1.0})
    with pytest.raises(mg.ValidationError, match="band"):
        deadband().output(0.0, [], [1.0, 1.0], params={"band": (1.0, 2.0, 3.0)})


def test_a_parameter_name_shared_with_other_values_is_refused(paper):
    """python-control gives every block the diagram's params: a user's 'width' would replace the basis width."""
    q = mg.kernel_block(deadband_out, inputs=vec("u"), outputs=vec("u_q"), params={"width": (5.0, 5.0)}, name="dz")
    with pytest.raises(mg.ValidationError, match=r"'dz'.params\['width'\].*block 'est'"):
        mg.build_closed_loop(paper, quantizer=q)
    # the toolbox's own blocks share u_min (law and quantizer) with one value: accepted
    sys = mg.build_closed_loop(paper)
    by_name = {b.name: b for b in sys.syslist}
    assert by_name["law"].params["u_min"] == by_name["quant"].params["u_min"]


def test_algebraic_loop_is_reported_with_the_block_names(paper):
    @numba.njit
    def echo(t, x, u, p, y):  # F_hat from e_v directly: est -> law -> est
        y[0] = u[4]
        y[1] = u[5]

    est = mg.kernel_block(echo, inputs=vec("x_p") + vec("x_v") + vec("e_v"), outputs=vec("F_hat"), name="echo")
    sys = mg.build_closed_loop(paper, estimator=est)
    with pytest.raises(AlgebraicLoopError) as exc:
        mg.compile(sys)
    msg = str(exc.value)
    assert "'echo'" in msg and "'law'" in msg and "algebraic loop" in msg


def test_plain_python_block_is_reported_and_runs_with_the_control_engine(smooth):
    plain = ct.nlsys(None, lambda t, x, u, p: np.asarray(u)[:2], inputs=vec("u"), outputs=vec("u_q"), name="myq")
    sys = mg.build_closed_loop(smooth, quantizer=plain)
    with pytest.raises(UncompilableBlockError, match="'myq'.*engine='control'"):
        mg.compile(sys)
    with pytest.raises(UncompilableBlockError):
        mg.simulate(sys, T=0.01)
    res = mg.simulate(sys, T=0.01, dt=1e-3, engine="control", method="LSODA")
    ref = mg.simulate(smooth, T=0.01, dt=1e-3, engine="control", method="LSODA", quantizer=None)
    np.testing.assert_allclose(res.e_p, ref.e_p, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("controller,estimator,quantizer", STRUCTURES)
def test_engine_rhs_equals_python_controls_at_random_states(paper, controller, estimator, quantizer):
    sys = mg.build_closed_loop(paper, controller, estimator, quantizer)
    cd = mg.compile(sys)
    P = cd.pack()
    rng = np.random.default_rng(7)
    x0 = mg.initial_state(paper, sys)
    sys._update_params({})
    for _ in range(5):
        x = x0 + rng.normal(scale=0.05, size=x0.size) * np.maximum(1.0, np.abs(x0))
        t = float(rng.uniform(0, 1))
        want = sys._rhs(t, x, np.zeros(0))
        got = cd.rhs(t, x, P)
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12)
        # every block output too
        _, ylist = sys._compute_static_io(t, x, np.zeros(0))
        np.testing.assert_allclose(cd.signals(t, x, P), ylist[:cd.ny], rtol=1e-13, atol=1e-12)


def test_blocks_are_ordered_by_feedthrough(paper):
    cd = mg.compile(mg.build_closed_loop(paper))
    order = cd.block_order
    for a, b in [("gyro", "ppc"), ("ref", "ppc"), ("ppc", "dsc"), ("dsc", "law"), ("est", "law"), ("law", "quant")]:
        assert order.index(a) < order.index(b)
    bs = mg.compile(mg.build_closed_loop(paper, controller="backstepping")).block_order
    assert bs.index("law") < bs.index("funnel") and bs.index("est") < bs.index("law")


def test_a_parameter_change_never_recompiles(paper):
    a = mg.compile(mg.build_closed_loop(paper))
    b = mg.compile(mg.build_closed_loop(paper.replace(k1=10.0, tau=0.02, level_ratio=0.7)))
    assert a.key == b.key and a.module is b.module
    c = mg.compile(mg.build_closed_loop(paper.replace(n_nodes=7)))
    assert c.key != a.key  # the estimator's state and parameter sizes are structure


def test_a_kernels_lane_form_and_vmath_are_part_of_the_cache_key(paper, monkeypatch):
    # numba's cache knows only the generated file: whatever is compiled into it without appearing in
    # its text (a kernel, the lane form that stands in for it, vmath's exp) must change the file's name
    import memsgyro_ctrl.compiler as comp
    from memsgyro_ctrl.blocks.estimators import _hsq, mlp_out
    from memsgyro_ctrl.kernel_block import kernel_identity
    from memsgyro_ctrl.kernels import vmath
    from memsgyro_ctrl.kernels.estimators import grid_gauss_sum

    before = kernel_identity(mlp_out)
    monkeypatch.setitem(vmath._LANE_FORMS, _hsq.py_func, grid_gauss_sum)  # another lane form of _hsq
    assert kernel_identity(mlp_out) != before
    monkeypatch.undo()
    assert kernel_identity(mlp_out) == before
    # the lane-wise form of a grid kernel too
    from memsgyro_ctrl.blocks.gyroscope import disturbance_grid_out
    from memsgyro_ctrl.blocks.reference import grid as reference_grid

    before = kernel_identity(disturbance_grid_out)
    monkeypatch.setitem(vmath._GRID_LANE_FORMS, disturbance_grid_out.py_func, reference_grid)
    assert kernel_identity(disturbance_grid_out) != before
    monkeypatch.undo()
    assert kernel_identity(disturbance_grid_out) == before

    # and its lane passes: another pass, another scratch size
    from memsgyro_ctrl.blocks.ppc import _out_alpha, _out_ratios, _out_transform, out_given_funnel

    before = kernel_identity(out_given_funnel)
    monkeypatch.setitem(vmath._LANE_PASSES, out_given_funnel.py_func,
                        ((_out_ratios, _out_transform, _out_ratios), 2, 1))
    assert kernel_identity(out_given_funnel) != before
    monkeypatch.setitem(vmath._LANE_PASSES, out_given_funnel.py_func, ((_out_ratios, _out_transform, _out_alpha), 3, 1))
    assert kernel_identity(out_given_funnel) != before
    monkeypatch.undo()
    assert kernel_identity(out_given_funnel) == before

    cd = mg.compile(mg.build_closed_loop(paper))
    lm = comp.lane_module(cd)
    assert os.path.basename(lm.__file__) == f"lanes_{cd.key}_{comp._vmath_digest()}.py"
    with open(vmath.__file__, "rb") as fh:
        assert comp._vmath_digest() == hashlib.sha256(fh.read()).hexdigest()[:8]


def test_generated_module_is_regenerated_identically(paper):
    import memsgyro_ctrl.compiler as comp

    cd = mg.compile(mg.build_closed_loop(paper))
    src = cd.plan.source(cd.key)
    with open(f"{comp.cache_dir()}/step_{cd.key}.py", encoding="utf-8") as fh:
        assert fh.read() == src
    assert "k0_out(t, x[0:4]" in src and "    if not sampled:" in src  # the quantizer, while held
    assert "def fill_time" in src and "_grid(t0, h, n" in src  # the functions of time alone, tabulated


def test_sampled_mode_holds_the_quantizer_output_over_each_sample(paper):
    """Between samples the plant sees the value computed at the sample: x_v' - F is constant on [t_k, t_k+1)."""
    cd = mg.compile(mg.build_closed_loop(paper))
    res = mg.simulate(paper, T=0.01, dt=1e-4, mode="sampled")
    P = cd.pack_config(paper)
    k = 40
    x = res.states[k]
    hbuf = res.u_q[k].copy()
    Y = np.zeros(cd.ny)
    U = np.zeros(cd.plan.nu)
    dx = np.zeros(cd.nx)
    # an inner stage at a perturbed state with the hold on: the plant input is the held value
    TB = np.zeros((1, max(cd.plan.nt, 1)))
    cd.module.fill_time(float(res.t[k]) + 5e-5, 0.0, 1, P, TB)  # the functions of time at that instant
    cd.module.evaluate_inner(float(res.t[k]) + 5e-5, x + 1e-3, P, np.zeros(0), dx, Y, U, True, hbuf, TB, 0)
    i_uq = cd.signal_index(["u_q[0]", "u_q[1]"])
    np.testing.assert_array_equal(Y[i_uq], hbuf)
    i_F = cd.signal_index(["F[0]", "F[1]"])
    np.testing.assert_array_equal(dx[2:4], hbuf + Y[i_F])


def test_x0_by_state_name_and_compiled_initial_state_equals_python_controls(paper):
    sys = mg.build_closed_loop(paper)
    cd = mg.compile(sys)
    np.testing.assert_array_equal(cd.x0(cd.pack(), cfg=paper), mg.initial_state(paper, sys))
    res = mg.simulate(sys, T=0.001, dt=1e-4, x0={"x_p[0]": -0.5, "W[1]": 2.0})
    assert res.states[0, 0] == -0.5 and res.signal("W[1]")[0] == 2.0
    rc = mg.simulate(sys, T=0.001, dt=1e-4, engine="control", x0={"x_p[0]": -0.5, "W[1]": 2.0})
    np.testing.assert_array_equal(rc.states[0], res.states[0])  # the same initial state in both worlds
    np.testing.assert_array_equal(res.abar[0], res.alpha[0])  # (27) at the state given: abar(0) = alpha(0)
    x = res.states[0] + np.array([0, 0, 0, 0, 1.0, -1.0, 0.5, 0])
    whole = mg.simulate(sys, T=0.001, dt=1e-4, x0=x)
    np.testing.assert_array_equal(whole.states[0], x)  # a whole state is used as given, abar included
    with pytest.raises(mg.ValidationError, match="x0"):
        mg.simulate(sys, T=0.001, x0={"no_state[0]": 1.0})


def test_result_signals_by_name(paper):
    res = mg.simulate(paper, T=0.01, dt=1e-4)
    assert res.signal("e_p[1]").shape == (101,)
    np.testing.assert_array_equal(res.signal("e_p"), res.e_p)
    np.testing.assert_array_equal(res.e_p, res.x_p - res.x_pd)  # (12)
    np.testing.assert_array_equal(res.signal("gyro_x_p[0]"), res.x_p[:, 0])
    with pytest.raises(AttributeError, match="no signal 'nonsense'"):
        res.nonsense  # noqa: B018
    tr = res.to_timeresponse()
    assert tr.states.shape == (8, 101) and "dsc_abar[0]" in tr.state_labels and "u_q[1]" in tr.output_labels
    sel = res.to_timeresponse(["e_p", "u_q[1]"])
    assert sel.output_labels == ["e_p[0]", "e_p[1]", "u_q[1]"]
    np.testing.assert_array_equal(sel.outputs[2], res.u_q[:, 1])
    cp = sel.plot()  # python-control's own plot: one axes per selected output
    assert cp.lines.shape == (3, 1)
    with pytest.raises(mg.ValidationError, match="signals"):
        res.to_timeresponse(["no_such"])


# ----------------------------------------------------------------------------- sampled memory
@numba.njit(cache=True)
def _ramp_out(t, x, u, p, y):
    y[0] = p[0] * t


@numba.njit(cache=True)
def _delay_out(t, x, u, p, y):
    y[0] = x[0]


@numba.njit(cache=True)
def _delay_update(t, x, u, p, y, xn):
    xn[0] = u[0]


@numba.njit(cache=True)
def _integ_out(t, x, u, p, y):
    y[0] = x[0]


@numba.njit(cache=True)
def _integ_rhs(t, x, u, p, dx):
    dx[0] = u[0]


def _delay_loop():
    r = mg.kernel_block(_ramp_out, inputs=[], outputs=["r"], params={"slope": 2.0}, name="ramp")
    d = mg.kernel_block(_delay_out, inputs=["r"], outputs=["rd"], states=["m"], update=_delay_update,
                        feedthrough=False, name="delay")
    i = mg.kernel_block(_integ_out, _integ_rhs, inputs=["rd"], outputs=["z"], states=["z"], feedthrough=False,
                        name="int")
    return ct.interconnect([r, d, i], inplist=[], outlist=["r", "rd", "z"], name="delay_loop")


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_sampled_memory_is_a_one_sample_delay_in_both_modes(mode):
    """A block with update(): the output at t_k is the memory from before the sample (r(t_k-1)),
    held over the step, so the integrator sees a staircase: z(t_k) = sum_{j<k} dt * r(t_j-1)."""
    sys = _delay_loop()
    dt, n = 1e-3, 20
    res = mg.simulate(sys, T=n * dt, dt=dt, mode=mode)
    t = np.arange(n + 1) * dt
    r_prev = np.concatenate([[0.0], 2.0 * t[:-1]])
    np.testing.assert_allclose(res.signal("rd"), r_prev, rtol=0, atol=1e-15)
    z = np.concatenate([[0.0], np.cumsum(dt * r_prev[:-1])])
    np.testing.assert_allclose(res.signal("z"), z, rtol=1e-12, atol=1e-18)
    # the memory recorded at t_k is what the block held coming into the sample
    np.testing.assert_allclose(res.signal("delay_m") if res.has("delay_m") else res.states[:, 0], r_prev, atol=1e-15)


def test_sampled_memory_in_python_control_is_frozen_and_control_engine_refuses_it():
    sys = _delay_loop()
    d = sys.syslist[1]
    assert d.has_memory
    np.testing.assert_array_equal(d._rhs(0.0, np.array([3.0]), np.array([5.0])), [0.0])
    assert d.output(0.0, [3.0], [5.0])[0] == 3.0
    with pytest.raises(mg.ValidationError, match="sampled memory"):
        mg.simulate(sys, T=0.01, dt=1e-3, engine="control")


def test_update_kernel_is_checked():
    with pytest.raises(mg.ValidationError, match="update"):
        mg.kernel_block(_delay_out, _integ_rhs, inputs=["r"], outputs=["rd"], states=["m"], update=_delay_update)
    with pytest.raises(mg.ValidationError, match="update"):
        mg.kernel_block(_delay_out, inputs=["r"], outputs=["rd"], states=["m"], update=_integ_rhs)
    with pytest.raises(mg.ValidationError, match="states"):
        mg.kernel_block(_delay_out, inputs=["r"], outputs=["rd"], update=_delay_update)


# ----------------------------------------------------------------------------- what the step skips
def test_inner_stages_evaluate_only_what_the_derivatives_need(paper):
    cd = mg.compile(mg.build_closed_loop(paper))
    names = [b.name for b in cd.blocks]
    held = set(cd.plan.hold_idx)
    live_sampled = dict(zip(names, cd.plan.inner_live(held)))
    live_cont = dict(zip(names, cd.plan.inner_live(set())))
    assert set(live_cont.values()) == {"full"}  # continuous: the quantizer feeds the plant
    # sampled: the quantizer's output is held, so of the law only e_v (the adaptation's input)
    assert live_sampled.pop("quant") is None and live_sampled.pop("law") == "partial"
    assert set(live_sampled.values()) == {"full"}
    bs = mg.compile(mg.build_closed_loop(paper, controller="backstepping"))
    live = dict(zip([b.name for b in bs.blocks], bs.plan.inner_live(set())))
    assert not live["funnel"]  # the monitor: read by nothing, measured at the samples only
    res = mg.simulate(paper, T=0.02, dt=1e-4, controller="backstepping", mode="continuous")
    rho = [mg.kernels.funnel.performance(t, paper.funnel.rho_0[0], paper.funnel.rho_inf[0], paper.funnel.l[0])[0]
           for t in res.t]
    np.testing.assert_allclose(res.rho[:, 0], rho, rtol=1e-15)  # ... and recorded at every sample


@numba.njit(cache=True)
def _ref_direct(t, x, u, p, y):
    for i in range(2):
        a, b, c = mg.kernels.reference.reference(t, p[i], p[2 + i])
        y[i], y[2 + i], y[4 + i] = a, b, c


def test_a_users_function_of_time_without_grid_kernel_is_tabulated_by_its_out(paper):
    cl = mg.build_closed_loop(paper)
    r = paper.reference
    uref = mg.kernel_block(_ref_direct, inputs=[], outputs=vec("x_pd") + vec("x_pd_dot") + vec("x_pd_ddot"),
                           params={"a": r.amp, "w": r.freq}, name="ref")
    assert uref.time_only and uref.grid_kernel is None
    sys = ct.interconnect([uref if b.name == "ref" else b for b in cl.syslist], inplist=[],
                          outlist=vec("e_p") + vec("x_pd"), check_unused=False)
    cd = mg.compile(sys)
    assert "for i in range(n):  # ref: out at each time" in cd.plan.source(cd.key)
    a = mg.simulate(sys, T=0.3, dt=1e-4)
    b = mg.simulate(paper, T=0.3, dt=1e-4)
    t = a.t
    # out at the grid's times t_chunk + i dt/2, which are t to rounding
    np.testing.assert_allclose(a.x_pd, np.asarray(r.amp) * np.sin(np.outer(t, r.freq)), rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.e_p, b.e_p, rtol=0, atol=1e-12)  # the grid kernel's rotation: rounding


def test_grid_kernel_is_checked():
    with pytest.raises(mg.ValidationError, match="grid"):
        mg.kernel_block(_ref_direct, inputs=["u"], outputs=["y"], grid=_ref_direct)
    with pytest.raises(mg.ValidationError, match="grid"):  # six arguments: not grid(t0, h, n, p, Y)
        mg.kernel_block(_ref_direct, inputs=[], outputs=["y"], grid=_delay_update)


# ----------------------------------------------------------------------------- partial kernels
@numba.njit
def _slow_fast_out(t, x, u, p, y):
    y[0] = u[0] + 0.5 * math.sin(3.0 * u[0]) + u[1]  # the output a held quantizer consumes
    y[1] = p[0] * u[0]  # the one the state derivatives need


@numba.njit
def _slow_fast_partial(t, x, u, p, y):
    y[1] = p[0] * u[0]


@numba.njit
def _hold_out(t, x, u, p, y):
    y[0] = u[0]


@numba.njit
def _integrator_out(t, x, u, p, y):
    y[0] = x[0]


@numba.njit
def _integrator_rhs(t, x, u, p, dx):
    dx[0] = u[0] - x[0] - u[1]


def _partial_loop(with_partial):
    """x' = u_q - x - g x with u_q the held copy of y0 = x + 0.5 sin 3x + x, g x read by the state."""
    part = (["y1"], _slow_fast_partial, ["xin"]) if with_partial else None
    law = mg.kernel_block(_slow_fast_out, inputs=["xin", "xin2"], outputs=["y0", "y1"], params={"g": 0.7},
                          name="law", partial=part)
    q = mg.kernel_block(_hold_out, inputs=["y0"], outputs=["u_q[0]"], name="quant")
    plant = mg.kernel_block(_integrator_out, _integrator_rhs, inputs=["u_q[0]", "y1"], outputs=["xout"],
                            states=["x"], x0=[1.0], feedthrough=False, name="plant")
    return ct.interconnect([plant, law, q], connections=[["law.xin", "plant.xout"], ["law.xin2", "plant.xout"],
                                                         ["quant.y0", "law.y0"], ["plant.u_q[0]", "quant.u_q[0]"],
                                                         ["plant.y1", "law.y1"]],
                           inplist=[], outlist=["plant.xout", "law.y0", "law.y1"], name="partial_loop")


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_partial_kernel_changes_no_number_and_is_used_only_where_it_covers_the_need(mode):
    with_p, without = _partial_loop(True), _partial_loop(False)
    cd = mg.compile(with_p)
    live = dict(zip([b.name for b in cd.blocks], cd.plan.inner_live(set(cd.plan.hold_idx))))
    assert live["law"] == "partial" and live["quant"] is None
    assert dict(zip([b.name for b in cd.blocks], cd.plan.inner_live(set())))["law"] == "full"
    src = cd.plan.source(cd.key)
    inner = src[src.index("def evaluate_inner"):src.index("def capture")]
    assert "partial(t" in inner and "partial(t" not in src[:src.index("def evaluate_inner")]
    a = mg.simulate(with_p, T=0.5, dt=1e-3, mode=mode, hold=["quant.u_q[0]"])
    b = mg.simulate(without, T=0.5, dt=1e-3, mode=mode, hold=["quant.u_q[0]"])
    np.testing.assert_array_equal(a.outputs, b.outputs)
    # the sample instants use out: y0 is recorded, and the state follows its closed form in the
    # sampled mode over one step: x' = c - 1.7 x with c = y0 held
    x0, h = 1.0, 1e-3
    c = 2 * x0 + 0.5 * math.sin(3.0 * x0)
    assert a.outputs[0, 1] == c
    if mode == "sampled":
        exact = c / 1.7 + (x0 - c / 1.7) * math.exp(-1.7 * h)
        assert abs(a.outputs[1, 0] - exact) < 1e-13  # RK4's error at h = 1e-3: (1.7 h)^5 / 120


def test_partial_kernel_is_checked():
    common = {"inputs": ["xin", "xin2"], "outputs": ["y0", "y1"], "params": {"g": 0.7}, "name": "law"}
    with pytest.raises(mg.ValidationError, match="law.partial"):
        mg.kernel_block(_slow_fast_out, partial=(["nope"], _slow_fast_partial), **common)
    with pytest.raises(mg.ValidationError, match="law.partial"):
        mg.kernel_block(_slow_fast_out, partial=(["y1"], _delay_update), **common)  # six arguments: not out(t, x, u, p, y)
    with pytest.raises(mg.ValidationError, match="law.partial"):
        mg.kernel_block(_slow_fast_out, partial=(["y1"], _slow_fast_partial.py_func), **common)  # not numba
    with pytest.raises(mg.ValidationError, match="feedthrough"):
        mg.kernel_block(_slow_fast_out, partial=(["y1"], _slow_fast_partial, ["xin2"]),
                        feedthrough=["xin"], **common)
    with pytest.raises(mg.ValidationError, match="law.partial"):
        mg.kernel_block(_slow_fast_out, partial=_slow_fast_partial, **common)


def test_the_toolbox_partial_kernels_write_what_out_writes(paper):
    rng = np.random.default_rng(7)
    seen = set()
    for controller, estimator, quantizer in STRUCTURES:
        for b in mg.build_closed_loop(paper, controller, estimator, quantizer).syslist:
            if b.partial_kernel is None:
                continue
            seen.add(b.kind)
            p = b.record.pack()
            for _ in range(50):
                x, u = rng.normal(size=b.nstates), rng.normal(scale=3.0, size=b.ninputs)
                y_full, y_part = np.zeros(b.noutputs), np.full(b.noutputs, np.nan)
                b.out_kernel(0.1, x, u, p, y_full)
                u_masked = np.full(b.ninputs, np.nan)  # the partial reads only its feedthrough
                u_masked[list(b.partial_feedthrough)] = u[list(b.partial_feedthrough)]
                b.partial_kernel(0.1, x, u_masked, p, y_part)
                idx = list(b.partial_outputs)
                np.testing.assert_array_equal(y_part[idx], y_full[idx])
                if b.kind == "ppc_law":  # e_v = x_v - abar, by hand
                    np.testing.assert_array_equal(y_part[2:4], u[0:2] - u[2:4])
    assert seen == {"ppc_law"}


def test_the_limited_outputs_are_structure(paper):
    # the generated check tests the limited outputs by their constant indices: a block's limits(p)
    # that names other outputs for other parameters is refused, not silently left unchecked
    cl = mg.build_closed_loop(paper)
    cd = mg.compile(cl)
    P = cd.pack_config(paper)
    idx, _, _, on = cd.limits(P)
    assert [cd.signal_labels[k] for k in idx] == ["ppc.zeta[0]", "ppc.zeta[1]"] and on.all()
    src = cd.plan.source(cd.key)
    assert "bad |= not (Y[20] > mon_lo[0] and Y[20] < mon_hi[0])" in src
    ppc = next(b for b in cl.syslist if b.name == "ppc")
    full = ppc.limits
    ppc.limits = lambda p: {k: v for k, v in full(p).items() if k.endswith("[0]")}
    try:
        with pytest.raises(mg.ValidationError, match="limits"):
            cd.limits(P)
    finally:
        ppc.limits = full
