"""simulate(): the result type, its conversions and files, errors that say when, where and why."""


import control as ct
import numpy as np
import pytest

import memsgyro_ctrl as mg


@pytest.fixture(scope="module")
def run(paper):
    return mg.simulate(paper, T=0.2, dt=1e-4, mode="sampled")


def test_result_has_every_signal(run):
    n = 2001
    for name in ("x_p", "x_v", "x_pd", "e_p", "u", "u_q", "rho", "F", "F_hat", "z", "alpha", "abar", "zeta", "e_v"):
        arr = getattr(run, name)
        assert arr.shape == (n, 2), name
        assert np.all(np.isfinite(arr)), name
    assert run.t.shape == (n,) and run.t[-1] == pytest.approx(0.2)
    assert run.est_state.shape == (n, 2, 1)
    assert np.allclose(run.e_p, run.x_p - run.x_pd)
    assert np.allclose(run.x_pd[:, 0], np.sin(4.17 * run.t))
    assert np.allclose(run.zeta, run.e_p / run.rho)
    assert np.allclose(run.abar[0], run.alpha[0])  # (27): abar(0) = alpha(0)
    assert np.all(run.est_state[0] == 0)
    assert run.completed and "sampled" in repr(run)


def test_F_is_the_lumped_disturbance(run, paper):
    K, D, Oz = np.asarray(paper.plant.K), np.asarray(paper.plant.D), paper.plant.Omega_z
    Om = np.array([[0, -Oz], [Oz, 0]])
    F = -(run.x_v @ (D + 2 * Om).T) - run.x_p @ K.T + run.xi
    assert np.allclose(run.F, F, rtol=1e-12, atol=1e-9)


def test_to_timeresponse_and_pandas(run):
    tr = run.to_timeresponse()
    assert isinstance(tr, ct.TimeResponseData)
    assert np.allclose(tr.outputs[tr.output_labels.index("e_p[1]")], run.e_p[:, 1])
    df = run.to_pandas()
    assert df.index.name == "t" and len(df) == run.n
    assert np.allclose(df["u_q[0]"].to_numpy(), run.u_q[:, 0])


def test_save_load_roundtrip_without_pickle(run, tmp_path):
    path = run.save(tmp_path / "run")
    assert path.endswith(".npz")
    back = mg.SimulationResult.load(path)
    assert back.config == run.config and back.mode == "sampled"
    assert np.array_equal(back.e_p, run.e_p) and np.array_equal(back.est_state, run.est_state)
    with np.load(path, allow_pickle=False) as z:  # plain arrays only
        assert all(z[k].dtype != object for k in z.files)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        run.save(path)
    before = (tmp_path / "run.npz").read_bytes()
    run.save(path, overwrite=True)
    assert (tmp_path / "run.npz").read_bytes() == before


def test_load_rejects_foreign_file(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, meta=np.array('{"format": "other"}'))
    with pytest.raises(mg.ValidationError, match="SimulationResult.save"):
        mg.SimulationResult.load(p)


def test_stride_records_every_kth_sample(paper, run):
    r = mg.simulate(paper, T=0.2, dt=1e-4, mode="sampled", stride=10)
    assert r.n == 201
    assert np.array_equal(r.e_p, run.e_p[::10])


# ------------------------------------------------------------------ failures: when, where, why
def test_funnel_violation_says_when_and_where(printed):
    with pytest.raises(mg.FunnelViolation) as info:
        mg.simulate(printed, T=1.0)
    e = info.value
    assert e.axis == 1 and 0.01 < e.t < 0.03 and e.zeta < -0.9
    assert e.bounds == (-0.9, 0.9)
    assert "t = 0.0183 s on axis 1 (sense): zeta[1]" in str(e) and "on_violation='stop'" in str(e)
    assert e.partial is not None and e.partial.t[-1] == pytest.approx(e.t)


def test_on_violation_stop_returns_the_partial_run(printed):
    r = mg.simulate(printed, T=1.0, on_violation="stop")
    assert not r.completed and r.violation["kind"] == "funnel" and r.violation["axis"] == 1
    assert r.t[-1] == pytest.approx(r.violation["t"])
    inside = r.zeta[:-1]
    assert np.all((inside > -np.asarray(printed.funnel.eps_lo)) & (inside < np.asarray(printed.funnel.eps_up)))


def test_control_engine_reports_the_violation_too(printed):
    with pytest.raises(mg.FunnelViolation) as info:
        mg.simulate(printed.replace(x_p0=(-0.9, 0.5)), T=0.03, engine="control", quantizer=None, method="LSODA",
                    rtol=1e-6, atol=1e-9)
    assert info.value.axis == 1 and 0.01 < info.value.t < 0.03


def test_divergence_is_reported(paper):
    # an unstable plant with a tiny control gain runs away
    cfg = paper.replace(K=[[-1e4, 0], [0, -1e4]], k2=1e-3, k1=1e-3, rho_0=100, rho_inf=50, eps_up=1e6, eps_lo=1e6)
    with pytest.raises(mg.DivergenceError) as info:
        mg.simulate(cfg, T=1.0, divergence_bound=1e3)
    assert info.value.t > 0 and "x_" in info.value.where and "1e+03" in str(info.value)


@pytest.fixture(scope="module")
def overflowing(paper):
    """A violently unstable plant whose state overflows to inf within milliseconds."""
    return paper.replace(K=[[-1e12, 0], [0, -1e12]], k2=1e-3, k1=1e-3, rho_0=100, rho_inf=50, eps_up=1e300,
                         eps_lo=1e300)


def test_nonfinite_is_reported_by_the_fast_engine(overflowing):
    with pytest.raises(mg.NonFiniteStateError) as info:
        mg.simulate(overflowing, T=1.0, divergence_bound=1e308)
    e = info.value
    assert 0 < e.t < 0.01 and e.where and "non-finite value in" in str(e) and "engine='fast'" in str(e)
    assert e.partial is not None and np.all(np.isfinite(e.partial.x_p[:-1]))


def test_nonfinite_is_reported_by_the_control_engine_not_as_algebraic_loop(overflowing):
    with pytest.raises(mg.NonFiniteStateError) as info:
        mg.simulate(overflowing, T=0.01, engine="control", quantizer=None, divergence_bound=1e308)
    assert "algebraic loop" not in str(info.value)
    assert 0 <= info.value.t < 0.01 and "engine='control'" in str(info.value)


def test_control_engine_stops_at_its_wall_time_budget(paper):
    with pytest.raises(mg.SimulationError) as info:
        mg.simulate(paper, T=1.0, engine="control", max_wall_time=0.5)
    msg = str(info.value)
    assert "max_wall_time = 0.5 s" in msg and "engine='fast'" in msg
    assert 0 <= info.value.t < 1.0


BAD_CALLS = [
    ({"engine": "gpu"}, "engine"),
    ({"mode": "discrete"}, "mode"),
    ({"T": 0}, "T"),
    ({"T": -1}, "T"),
    ({"dt": 0}, "dt"),
    ({"dt": float("nan")}, "dt"),
    ({"T": 0.10005, "dt": 1e-4}, "T"),
    ({"controller": "lqr"}, "controller"),
    ({"estimator": "cnn"}, "estimator"),
    ({"quantizer": "mu-law"}, "quantizer"),
    ({"on_violation": "ignore"}, "on_violation"),
    ({"stride": 0}, "stride"),
    ({"divergence_bound": -1}, "divergence_bound"),
    ({"engine": "control", "mode": "sampled"}, "mode"),
    ({"engine": "fast", "params": {"k_one": 1}}, "params"),
    ({"engine": "fast", "max_wall_time": 10}, "max_wall_time"),
    ({"engine": "control", "max_wall_time": -1}, "max_wall_time"),
]


@pytest.mark.parametrize("kwargs,param", BAD_CALLS, ids=[p + "-" + str(i) for i, (_, p) in enumerate(BAD_CALLS)])
def test_bad_calls_get_clear_errors(paper, kwargs, param):
    with pytest.raises(mg.ValidationError) as info:
        mg.simulate(paper, **({"T": 0.01} | kwargs))
    assert info.value.parameter == param
    assert str(info.value).startswith(f"{param}: must be")


def test_simulate_needs_a_config():
    with pytest.raises(mg.ValidationError, match="system: must be a memsgyro_ctrl.Config .* or a diagram"):
        mg.simulate({"tau": 0.005})


def test_a_stopped_nonfinite_run_has_no_row_of_nan(overflowing):
    res = mg.simulate(overflowing, T=1.0, divergence_bound=1e308, on_violation="stop")
    assert res.violation["kind"] == "nonfinite" and res.violation["t"] > res.t[-1]
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.outputs))


def test_one_default_mode_the_digital_controller(paper):
    """mode=None is 'sampled' with the fast engine (the paper's digital controller), 'continuous' with control."""
    a = mg.simulate(paper, T=0.01)
    b = mg.simulate(paper, T=0.01, mode="sampled")
    assert a.mode == "sampled"
    np.testing.assert_array_equal(a.states, b.states)
    assert mg.simulate(paper.replace(x_p0=(0.0, 0.0), x_v0=(4.17, 0.0)), T=0.001, engine="control",
                       quantizer=None).mode == "continuous"
    import inspect

    assert inspect.signature(mg.simulate_batch).parameters["mode"].default == "sampled"
    assert inspect.signature(mg.monte_carlo).parameters["mode"].default == "sampled"
    assert inspect.signature(mg.sweep).parameters["mode"].default == "sampled"


@pytest.mark.parametrize("kwargs,param", [
    ({"method": "BDF"}, "method"), ({"rtol": 1e-6}, "rtol"), ({"max_step": 1e-5}, "max_step"),
    ({"solve_ivp_method": "LSODA"}, "solve_ivp_method"), ({"solve_ivp_kwargs": {"rtol": 1e-6}}, "solve_ivp_kwargs"),
])
def test_solver_settings_are_refused_by_the_fast_engine(paper, kwargs, param):
    with pytest.raises(mg.ValidationError, match=f"{param}: must be None with engine='fast'"):
        mg.simulate(paper, T=0.01, **kwargs)


@pytest.mark.parametrize("kwargs,param", [
    ({"method": "XYZ"}, "solve_ivp_method"), ({"solve_ivp_method": "rk4"}, "solve_ivp_method"),
    ({"rtol": -1.0}, "rtol"), ({"atol": 0.0}, "atol"), ({"solve_ivp_kwargs": {"max_step": -1}}, "max_step"),
    ({"solve_ivp_kwargs": "tight"}, "solve_ivp_kwargs"), ({"method": "BDF", "solve_ivp_method": "LSODA"}, "method"),
])
def test_bad_solver_settings_are_refused_before_the_run(smooth, kwargs, param):
    with pytest.raises(mg.ValidationError) as info:
        mg.simulate(smooth, T=0.01, engine="control", quantizer=None, **kwargs)
    assert info.value.parameter == param


def test_python_controls_solver_names_equal_the_short_aliases(smooth):
    a = mg.simulate(smooth, T=0.005, dt=1e-3, engine="control", quantizer=None, solve_ivp_method="LSODA",
                    solve_ivp_kwargs={"rtol": 1e-9, "atol": 1e-11})
    b = mg.simulate(smooth, T=0.005, dt=1e-3, engine="control", quantizer=None, method="LSODA", rtol=1e-9, atol=1e-11)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.info["solver"] == "LSODA" and a.info["solve_ivp_kwargs"]["rtol"] == 1e-9


def test_a_record_too_large_for_memory_is_refused_naming_stride(paper):
    with pytest.raises(mg.ValidationError, match=r"stride=") as info:
        mg.simulate(paper, T=1e5, dt=1e-4)
    assert info.value.parameter == "T" and "GiB" in str(info.value)


def test_a_nan_at_the_initial_state_is_not_called_an_algebraic_loop(smooth):
    with pytest.raises(mg.NonFiniteStateError, match="initial state") as info:
        mg.simulate(smooth.replace(tau=1e-300), T=0.01, engine="control", quantizer=None)
    assert "algebraic loop detected'" in str(info.value) and info.value.t == 0.0
