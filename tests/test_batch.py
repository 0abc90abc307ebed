"""Batches in the fast engine: one compiled call, the same results as single runs."""

import doctest
import math

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import batch

T, DT, T_FROM = 0.08, 1e-4, 0.04
SIGNALS = ("t", "x_p", "x_v", "e_p", "u", "u_q", "rho", "zeta", "F", "F_hat", "abar", "est_state")


@pytest.fixture(scope="module")
def scenarios(paper, printed):
    """Four scenarios of one structure: different parameters and initial states; the last
    (Table 1 as printed) leaves the funnel near t = 0.018 s."""
    return [
        paper,
        paper.replace(level_ratio=0.8, x_p0=(-0.5, 0.3), x_v0=(0.5, -0.2)),
        paper.replace(k1=100, u_min=(0.2, 0.4), Omega_z=0.15, dist_cos_amp=(10.0, 5.0)),
        printed,
    ]


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_full_batch_equals_single_runs(scenarios, mode):
    out = mg.simulate_batch(scenarios, T=T, dt=DT, mode=mode, t_from=T_FROM)
    assert len(out) == len(scenarios)
    for cfg, res in zip(scenarios, out.results):
        single = mg.simulate(cfg, T=T, dt=DT, mode=mode, on_violation="stop")
        for name in SIGNALS:
            np.testing.assert_array_equal(getattr(res, name), getattr(single, name), err_msg=name)
        assert res.violation == single.violation


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
@pytest.mark.parametrize("structure", [("ppc", "mlp", "log"), ("ppc", "rbf", "uniform"), ("backstepping", "mlp", None),
                                       ("ppc", "mlp", "hysteresis"), ("backstepping", "rbf", "event")])
def test_metrics_in_the_loop_equal_metrics_of_single_runs(scenarios, mode, structure):
    ctrl, est, q = structure
    cfgs = scenarios[:3]
    out = mg.simulate_batch(cfgs, T=T, dt=DT, mode=mode, controller=ctrl, estimator=est, quantizer=q,
                            record="metrics", t_from=T_FROM)
    assert out.results is None
    table = out.metrics
    assert list(table.columns) == list(batch.METRIC_COLUMNS)
    for b, cfg in enumerate(cfgs):
        res = mg.simulate(cfg, T=T, dt=DT, mode=mode, controller=ctrl, estimator=est, quantizer=q)
        row = table.iloc[b]
        assert row["status"] == "ok"
        np.testing.assert_array_equal([row["transmissions[0]"], row["transmissions[1]"]], mg.metrics.transmissions(res))
        np.testing.assert_allclose([row["steady_std[0]"], row["steady_std[1]"]], mg.metrics.steady_std(res, T_FROM),
                                   rtol=1e-9)
        np.testing.assert_array_equal([row["steady_max[0]"], row["steady_max[1]"]], mg.metrics.steady_max(res, T_FROM))
        np.testing.assert_array_equal([row["funnel_margin[0]"], row["funnel_margin[1]"]], mg.metrics.funnel_margin(res))
        np.testing.assert_array_equal([row["peak_u[0]"], row["peak_u[1]"]], np.abs(res.u).max(axis=0))
        assert row["steady_points"] == int(res.window(T_FROM).sum())


@pytest.mark.parametrize("t_from", [T_FROM, None], ids=["t_from given", "t_from by default"])
def test_metrics_table_equals_the_table_of_full_records(scenarios, t_from):
    full = mg.simulate_batch(scenarios, T=T, dt=DT, mode="sampled", t_from=t_from, record="full").metrics
    met = mg.simulate_batch(scenarios, T=T, dt=DT, mode="sampled", t_from=t_from, record="metrics").metrics
    for col in batch.METRIC_COLUMNS:
        a, b = full[col].to_numpy(), met[col].to_numpy()
        if a.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=1e-9, equal_nan=True, err_msg=col)
        else:
            assert list(a) == list(b), col


def test_a_failing_scenario_is_recorded_and_does_not_stop_the_batch(scenarios, printed):
    out = mg.simulate_batch(scenarios, T=T, dt=DT, mode="continuous", t_from=T_FROM, record="metrics")
    table = out.metrics
    assert list(table["status"]) == ["ok", "ok", "ok", "funnel"]
    assert list(out.in_funnel) == [True, True, True, False]
    with pytest.raises(mg.FunnelViolation) as err:
        mg.simulate(printed, T=T, dt=DT, mode="continuous")
    bad = table.iloc[3]
    assert bad["t_violation"] == pytest.approx(err.value.t, abs=1e-12)
    assert bad["violation_axis"] == err.value.axis == 1  # the sense axis, counted from 0 as zeta[1] is
    assert bad["violation_where"] == "zeta[1]"
    assert bad["violation_value"] == pytest.approx(err.value.zeta, rel=1e-12)
    assert bad["funnel_margin[1]"] < 0
    # it stopped before the steady window: no steady figures, and they are said to be missing
    assert bad["steady_points"] == 0 and math.isnan(bad["steady_std[0]"])
    # the other scenarios ran to T with finite figures
    ok = table.iloc[:3]
    assert np.all(np.isfinite(ok[["steady_std[0]", "steady_std[1]", "funnel_margin[0]"]].to_numpy()))
    assert (ok["t_violation"].isna()).all()
    assert list(ok["violation_axis"]) == [-1, -1, -1]  # no violation: no axis (documented)


def test_parallel_and_serial_batches_agree(scenarios):
    a = mg.simulate_batch(scenarios, T=T, dt=DT, record="metrics", t_from=T_FROM, parallel=True).metrics
    b = mg.simulate_batch(scenarios, T=T, dt=DT, record="metrics", t_from=T_FROM, parallel=False).metrics
    assert a.equals(b)


def test_a_large_batch_in_metrics_mode(paper):
    rng = np.random.default_rng(0)
    cfgs = [paper.replace(Omega_z=float(w)) for w in 0.1 * (1 + 0.2 * rng.uniform(-1, 1, 64))]
    out = mg.simulate_batch(cfgs, T=0.02, dt=DT, record="metrics", t_from=0.01)
    assert len(out.metrics) == 64 and (out.metrics["status"] == "ok").all()
    assert out.metrics["transmissions[0]"].min() >= 1


def test_structures_must_match(paper):
    with pytest.raises(mg.ValidationError, match="n_nodes"):
        mg.simulate_batch([paper, paper.replace(n_nodes=5)], T=T, dt=DT)


@pytest.mark.parametrize("kw, name", [
    ({"record": "everything"}, "record"), ({"mode": "exact"}, "mode"), ({"t_from": 1.0}, "t_from"),
    ({"T": 0.08005}, "T"), ({"stride": 2, "record": "metrics"}, "stride"), ({"estimator": "gp"}, "estimator"),
    ({"parallel": "yes"}, "parallel"),
])
def test_bad_arguments(paper, kw, name):
    args = {"T": T, "dt": DT, **kw}
    with pytest.raises(mg.ValidationError) as err:
        mg.simulate_batch([paper], **args)
    assert name in str(err.value)


def test_bad_configuration_lists(paper):
    with pytest.raises(mg.ValidationError, match="cfgs"):
        mg.simulate_batch([], T=T, dt=DT)
    with pytest.raises(mg.ValidationError, match=r"cfgs\[1\]"):
        mg.simulate_batch([paper, "paper"], T=T, dt=DT)


def test_full_records_too_large_are_refused(paper, monkeypatch):
    monkeypatch.setattr(batch, "FULL_RECORD_LIMIT_BYTES", 10_000)
    with pytest.raises(mg.ValidationError, match="metrics"):
        mg.simulate_batch([paper] * 3, T=T, dt=DT)


def test_metrics_result_has_no_records(paper):
    out = mg.simulate_batch([paper], T=T, dt=DT, record="metrics", t_from=T_FROM)
    with pytest.raises(mg.ValidationError, match="record='full'"):
        out[0]
    assert "B=1" in repr(out)


def test_a_metrics_job_packed_then_run_is_the_batch(scenarios):
    """``metrics_job`` (what monte_carlo packs while another chunk runs): the same checks of its
    arguments, nothing run before ``run``, then simulate_batch's table."""
    job = batch.metrics_job(scenarios, T=T, dt=DT, mode="continuous", t_from=T_FROM)
    assert not job.out.any()  # packed, not run
    job.run()
    got = job.finish()
    ref = mg.simulate_batch(scenarios, T=T, dt=DT, mode="continuous", record="metrics", t_from=T_FROM)
    assert got.metrics.equals(ref.metrics)
    assert got.info["B"] == len(scenarios) and got.info["wall_time_s"] > 0
    with pytest.raises(mg.ValidationError, match="lanes"):
        batch.metrics_job(scenarios, T=T, dt=DT, lanes="yes")


def test_docstring_example():
    res = doctest.testmod(batch, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0


@pytest.mark.parametrize("bound", [0.5, 194.0])
def test_divergence_is_recorded_like_simulate_reports_it(paper, bound):
    """A bound below |x_p(0)| fails at the first sample; 194 fails in the transient (|abar_1| peaks at 195)."""
    res = mg.simulate(paper, T=T, dt=DT, on_violation="stop", divergence_bound=bound)
    assert res.violation["kind"] == "diverged"
    for record in ("full", "metrics"):
        row = mg.simulate_batch([paper], T=T, dt=DT, t_from=T_FROM, record=record,
                                divergence_bound=bound).metrics.iloc[0]
        assert row["status"] == "diverged"
        assert row["t_violation"] == pytest.approx(res.violation["t"], abs=1e-12)
        assert row["violation_where"] == res.violation["where"]
        assert row["violation_axis"] == -1  # diverged, not a funnel violation: no axis
        np.testing.assert_array_equal([row["transmissions[0]"], row["transmissions[1]"]], mg.metrics.transmissions(res))
        np.testing.assert_array_equal([row["funnel_margin[0]"], row["funnel_margin[1]"]], mg.metrics.funnel_margin(res))


def test_a_batch_of_a_diagram_over_parameter_overrides(paper):
    """simulate_batch on a diagram: one scenario per params dict, each equal to simulate(sys, params=...)."""
    sys = mg.build_closed_loop(paper)
    scenarios = [{}, {"k1": 120.0}, {"level_ratio": 0.85, "tau": 0.004}]
    out = mg.simulate_batch(sys, T=0.05, dt=DT, params=scenarios, t_from=0.02)
    met = mg.simulate_batch(sys, T=0.05, dt=DT, params=scenarios, t_from=0.02, record="metrics").metrics
    for b, p in enumerate(scenarios):
        one = mg.simulate(sys, T=0.05, dt=DT, params=p)
        np.testing.assert_array_equal(out[b].states, one.states)
        assert list(mg.metrics.transmissions(one)) == [met["transmissions[0]"][b], met["transmissions[1]"][b]]
        assert met["funnel_margin[1]"][b] == pytest.approx(mg.metrics.funnel_margin(one)[1], rel=1e-12)
    with pytest.raises(mg.ValidationError, match="params"):
        mg.simulate_batch(sys, T=0.05, params=[{"k1": 1.0}, "k1"])
    with pytest.raises(mg.ValidationError, match="params"):
        mg.simulate_batch([paper], T=0.05, params=[{}])
    job = batch.metrics_job(sys, T=0.05, dt=DT, params=scenarios, t_from=0.02)  # packed, then run
    job.run()
    assert job.finish().metrics.equals(met)
