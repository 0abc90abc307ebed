"""The rate as an input (Omega_z(t)) and as an output (the force-rebalance readout, the rate metrics).

Diagram structures compiled here: the paper's loop with the readout, the same with a rate-profile
block, and a three-block open-loop gyroscope driven by a user's rate block.
"""

import math

import control as ct
import numba
import numpy as np
import pytest
from scipy import signal as sps
from scipy.integrate import solve_ivp

import memsgyro_ctrl as mg
from memsgyro_ctrl.blocks.rate import READOUT_BANDWIDTH_TAU
from memsgyro_ctrl.closed_loop import loop_structure

RATES = (0.05, 0.1, 0.2)
T_RUN = 10.0


# ----------------------------------------------------------------------------- the configuration
def test_rate_profile_block_is_the_closed_form(paper):
    t = np.array([0.0, 0.4, 0.5, 0.7, 2.0])
    cases = {
        "constant": np.full(t.size, 0.1),
        "step": np.where(t >= 0.5, 0.1 + 0.03, 0.1),
        "ramp": 0.1 + 0.2 * np.maximum(t - 0.5, 0.0),
        "sine": np.where(t >= 0.5, 0.1 + 0.03 * np.sin(3.0 * (t - 0.5)), 0.1),
    }
    for kind, want in cases.items():
        cfg = paper.replace(rate_profile=kind, rate_amp=0.03, rate_t0=0.5, rate_slope=0.2, rate_freq=3.0)
        blk = mg.blocks.rate_profile(cfg)
        got = [blk.output(tk, [], [])[0] for tk in t]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15, err_msg=kind)
        assert cfg.rate.time_varying == (kind != "constant")


@pytest.mark.parametrize("name,value", [
    ("rate_profile", "square"), ("rate_t0", -1.0), ("rate_freq", 0.0), ("rate_amp", math.nan),
    ("readout", 1), ("readout_tau", 0.0), ("readout_t_on", -0.1), ("readout_d12", "0.002"),
])
def test_bad_rate_and_readout_settings_are_named(paper, name, value):
    with pytest.raises(mg.ValidationError) as err:
        paper.replace(**{name: value})
    assert err.value.parameter.split(".")[0] in ("RateProfile", "ReadoutParams")


def test_the_paper_loop_is_unchanged_by_default(paper):
    assert loop_structure(paper) == (False, (), False)
    sys = mg.build_closed_loop(paper)
    assert [b.name for b in sys.syslist] == ["gyro", "dist", "ref", "funnel", "ppc", "dsc", "est", "law", "quant"]
    assert sys.syslist[0].kind == "gyroscope/input" and "Omega_z" not in sys.syslist[0].input_labels
    with pytest.raises(mg.ValidationError, match="rate"):
        mg.build_closed_loop(paper.replace(rate_profile="step"), rate="constant")
    with pytest.raises(mg.ValidationError, match="readout"):
        mg.build_closed_loop(paper, readout="yes")


# ----------------------------------------------------------------------------- Omega_z(t) in the plant
@numba.njit(cache=True)
def _my_rate_out(t, x, u, p, y):
    y[0] = p[0] + p[1] * math.sin(p[2] * t)


@numba.njit(cache=True)
def _zero_force_out(t, x, u, p, y):
    y[0] = 0.0
    y[1] = 0.0


def test_the_coriolis_term_uses_a_users_rate_at_every_instant(paper):
    """Open loop, no disturbance: x'' = -(D + 2 Omega(t)) x' - K x against scipy at tight tolerance."""
    cfg = paper.replace(x_p0=(0.3, -0.1), x_v0=(0.5, 0.2))
    om = mg.kernel_block(_my_rate_out, inputs=[], outputs=["Omega_z"], params={"om_a": 0.3, "om_b": 0.5,
                                                                                "om_c": 7.0}, name="myrate")
    zero = mg.kernel_block(_zero_force_out, inputs=[], outputs=["u_q[0]", "u_q[1]"], name="zero")
    gyro = mg.blocks.gyroscope(cfg, disturbance="none", rate="input")
    assert gyro.input_labels[-1] == "Omega_z" and gyro.kind == "gyroscope/none/rate_input"
    sys = ct.interconnect([om, zero, gyro], inplist=[], outlist=["Omega_z", "u_q[0]", "u_q[1]"] + gyro.output_labels,
                          name="open_loop")
    res = mg.simulate(sys, T=1.0, dt=1e-4, mode="continuous")
    K, D = np.asarray(cfg.plant.K), np.asarray(cfg.plant.D)

    def f(t, z):
        w = 0.3 + 0.5 * math.sin(7.0 * t)
        Om = np.array([[0.0, -w], [w, 0.0]])
        return np.concatenate([z[2:], -(D + 2 * Om) @ z[2:] - K @ z[:2]])

    ref = solve_ivp(f, (0, 1.0), [0.3, -0.1, 0.5, 0.2], t_eval=res.t, rtol=1e-12, atol=1e-13, method="DOP853")
    np.testing.assert_allclose(res.x_p, ref.y[:2].T, atol=2e-9)
    np.testing.assert_allclose(res.signal("Omega_z"), 0.3 + 0.5 * np.sin(7.0 * res.t), atol=1e-15)
    # the rate frozen at its mean gives another trajectory: the test sees the time variation
    frozen = solve_ivp(lambda t, z: _frozen(z, K, D), (0, 1.0),
                       [0.3, -0.1, 0.5, 0.2], t_eval=res.t, rtol=1e-12, atol=1e-13, method="DOP853")
    assert np.max(np.abs(res.x_p - frozen.y[:2].T)) > 1e-4


def _frozen(z, K, D, w=0.3):
    Om = np.array([[0.0, -w], [w, 0.0]])
    return np.concatenate([z[2:], -(D + 2 * Om) @ z[2:] - K @ z[:2]])


def test_a_users_rate_block_goes_where_the_profile_goes(paper):
    om = mg.kernel_block(_my_rate_out, inputs=[], outputs=["Omega_z"], params={"om_a": 0.3, "om_b": 0.5,
                                                                                "om_c": 7.0}, name="myrate")
    sys = mg.build_closed_loop(paper, rate=om)
    gyro = sys.syslist[0]
    assert gyro.kind == "gyroscope/input/rate_input" and sys.syslist[1] is om
    gi = sys.input_offset[0] + gyro.input_labels.index("Omega_z")
    src = int(np.flatnonzero(sys.connect_map[gi])[0])
    assert src == sys.output_offset[1]  # the user's block's only output
    with pytest.raises(mg.ValidationError, match="Omega_z"):
        mg.build_closed_loop(paper, rate=mg.blocks.reference(paper, name="notarate"))


# ----------------------------------------------------------------------------- constant rates
@pytest.fixture(scope="module")
def readout_cfg(paper):
    return paper.replace(readout=True)


@pytest.fixture(scope="module")
def constant_runs(readout_cfg):
    """The paper's loop with the readout at Omega_z = 0 and the RATES, T = 10 s, sampled."""
    return {om: mg.simulate(readout_cfg.replace(Omega_z=om), T=T_RUN, dt=1e-4) for om in (0.0,) + RATES}


def test_readout_recovers_constant_rates_within_2_percent_after_the_zero_rate_output(constant_runs):
    zero = constant_runs[0.0]
    for om in RATES:
        r = constant_runs[om]
        # the block: its mean over the last two seconds, and its last value, less the zero-rate run's
        blk = mg.metrics.rate_output(r, 8.0, source="readout", reference=zero)
        assert abs(blk - om) < 0.02 * om, (om, blk)
        assert abs((r.Omega_z_hat[-1] - zero.Omega_z_hat[-1]) - om) < 0.02 * om
        # the least-squares fit over t >= 1 s, less the zero-rate run's fit
        fit = mg.metrics.rate_output(r, 1.0, reference=zero)
        assert abs(fit - om) < 0.02 * om, (om, fit)
        est = mg.metrics.rate_estimate(r, t_from=1.0)
        assert est.Omega_z == pytest.approx(om) and est.n == 90_000
        assert est.quadrature == pytest.approx(r.config.plant.K[1][0], rel=0.01)  # K_12 in the x_p1 channel


def test_readout_block_and_least_squares_fit_agree(readout_cfg, constant_runs):
    """Where the disturbance is off the readout has almost no ripple: the block's filtered normal
    equations and the fit of the same run give the same rate, both the true one plus the loop's bias."""
    cfg = readout_cfg.replace(dist_cos_amp=0.0, dist_sin_amp=0.0)
    r = mg.simulate(cfg, T=T_RUN, dt=1e-4)
    blk = r.Omega_z_hat[r.t >= 8.0]
    assert np.ptp(blk) < 1e-4
    fit = mg.metrics.rate_estimate(r, t_from=3.0)
    assert abs(blk.mean() - fit.Omega_z_hat) < 5e-5
    assert abs(fit.Omega_z_hat - 0.1) < 0.03 * 0.1
    assert r.signal("quadrature")[-1] == pytest.approx(fit.quadrature, rel=1e-4)
    # with the disturbance on, each window leaves some of it (3e-3 here); less a zero-rate run's, they agree
    on, zero = constant_runs[0.1], constant_runs[0.0]
    blk_on = mg.metrics.rate_output(on, 8.0, source="readout", reference=zero)
    assert abs(blk_on - mg.metrics.rate_output(on, 1.0, reference=zero)) < 1e-3
    # the samples' fit without the zero-order-hold averages is K_12 dt / 4 higher (half a sample of phase)
    raw = mg.metrics.rate_estimate(on, 1.0, zoh=False).Omega_z_hat
    assert raw - mg.metrics.rate_estimate(on, 1.0).Omega_z_hat == pytest.approx(on.config.plant.K[1][0] * 1e-4 / 4,
                                                                                 rel=0.05)


def test_zero_rate_output_is_the_damping_coupling_and_the_loop(readout_cfg, constant_runs):
    zero = constant_runs[0.0]
    raw = mg.metrics.zero_rate_output(zero, d12=0.0)
    cal = mg.metrics.zero_rate_output(zero)
    D12 = zero.config.plant.D[1][0]
    assert raw - cal == pytest.approx(D12 / 2, rel=1e-12)
    b = mg.metrics.rate_budget(zero, t_from=1.0)
    assert b.damping_coupling == D12 / 2 and b.rate == 0.0
    # the terms of the sense equation, from the states alone, add up to the fitted coefficient
    assert abs(b.unexplained) < 1e-7 and b.inphase == pytest.approx(raw, abs=1e-7)
    assert raw == pytest.approx(b.damping_coupling + b.loop, abs=1e-7)
    assert abs(b.loop) > 1e-4  # the loop's part is not negligible against D_12/2 = 1e-3
    # doubling D_12 moves the uncalibrated output by the added D_12/2 (the loop's part barely moves)
    D = np.array(zero.config.plant.D)
    D[0, 1] = D[1, 0] = 2 * D12
    z2 = mg.simulate(readout_cfg.replace(Omega_z=0.0, D=D), T=T_RUN, dt=1e-4)
    assert mg.metrics.zero_rate_output(z2, d12=0.0) - raw == pytest.approx(D12 / 2, rel=0.1)
    assert mg.metrics.zero_rate_output(z2) == pytest.approx(cal, abs=1e-4)  # the readout's D_12 follows D
    with pytest.raises(mg.ValidationError, match="Omega_z = 0"):
        mg.metrics.zero_rate_output(constant_runs[0.1])


def test_scale_factor_and_nonlinearity(constant_runs):
    runs = [constant_runs[om] for om in (0.0,) + RATES]
    sf = mg.metrics.scale_factor(runs, t_from=1.0)
    outs = [mg.metrics.rate_estimate(r, 1.0).Omega_z_hat for r in runs]
    slope, icpt = np.polyfit([0.0, *RATES], outs, 1)
    assert sf.scale_factor == pytest.approx(slope, rel=1e-10) and sf.bias == pytest.approx(icpt, abs=1e-12)
    resid = np.asarray(outs) - (slope * np.array([0.0, *RATES]) + icpt)
    assert sf.nonlinearity == pytest.approx(np.abs(resid).max() / (slope * 0.2), rel=1e-8)
    assert abs(sf.scale_factor - 1.0) < 0.01 and sf.nonlinearity < 0.01
    blk = mg.metrics.scale_factor(runs, t_from=8.0, source="readout", reference=constant_runs[0.0])
    assert abs(blk.scale_factor - 1.0) < 0.01 and abs(blk.bias) < 1e-3
    with pytest.raises(mg.ValidationError, match="three"):
        mg.metrics.fit_scale_factor([0.1, 0.1, 0.2], [1, 2, 3])


def test_resolution_is_the_spread_of_the_readout(constant_runs):
    r, zero = constant_runs[0.1], constant_runs[0.0]
    assert mg.metrics.resolution(r, 8.0) == pytest.approx(np.std(r.Omega_z_hat[r.window(8.0)]))
    # less a zero-rate run of the same loop, what remains is what the rate changes: far smaller
    assert mg.metrics.resolution(r, 8.0, reference=zero) < 0.1 * mg.metrics.resolution(r, 8.0)


def test_a_saved_run_keeps_its_rate_settings(constant_runs, tmp_path):
    r = constant_runs[0.1]
    r.save(tmp_path / "run.npz")
    back = mg.SimulationResult.load(tmp_path / "run.npz")
    assert back.config == r.config and back.config.readout.enabled
    assert mg.metrics.rate_estimate(back, 1.0) == mg.metrics.rate_estimate(r, 1.0)


def test_rate_metrics_refuse_what_they_cannot_read(constant_runs, paper):
    r = constant_runs[0.1]
    with pytest.raises(mg.ValidationError, match="SimulationResult"):
        mg.metrics.rate_estimate(r.Omega_z_hat)
    with pytest.raises(mg.ValidationError, match="source"):
        mg.metrics.rate_output(r, source="sense")
    with pytest.raises(mg.ValidationError, match="t_from"):
        mg.metrics.rate_estimate(r, t_from=20.0)
    with pytest.raises(mg.ValidationError, match="signals"):
        mg.metrics.rate_estimate(r, signals=("u_q[1]", "x_v[0]", "nothing"))
    with pytest.raises(mg.ValidationError, match="readout"):
        mg.metrics.rate_output(mg.simulate(paper, T=0.05), 0.0, source="readout")
    strided = mg.simulate(r.config, T=2.0, dt=1e-4, stride=10)
    with pytest.raises(mg.ValidationError, match="stride"):
        mg.metrics.rate_estimate(strided, t_from=1.0)
    assert math.isfinite(mg.metrics.rate_estimate(strided, t_from=1.0, zoh=False).Omega_z_hat)
    with pytest.raises(mg.ValidationError, match="step"):
        mg.metrics.bandwidth(r)


# ----------------------------------------------------------------------------- a rate that varies
@pytest.fixture(scope="module")
def step_cfg(readout_cfg):
    return readout_cfg.replace(rate_profile="step", rate_amp=0.1, rate_t0=2.0, readout_tau=0.5)


def test_a_constant_profile_block_reproduces_the_constant_loop_bit_for_bit(readout_cfg):
    a = mg.simulate(readout_cfg, T=0.3, dt=1e-4)
    sys = mg.build_closed_loop(readout_cfg, rate="profile")
    assert [b.name for b in sys.syslist][:2] == ["gyro", "rate"]
    b = mg.simulate(sys, T=0.3, dt=1e-4)
    for name in a.output_labels:
        np.testing.assert_array_equal(a.signal(name), b.signal(name), err_msg=name)
    np.testing.assert_array_equal(b.signal("Omega_z"), 0.1)


def test_python_control_and_the_compiled_step_agree_on_the_rate_blocks(step_cfg):
    """The profile, the gyroscope with the rate as an input and the readout: the compiled right-hand
    side and signals equal python-control's at random states (after the step, readout gate open)."""
    sys = mg.build_closed_loop(step_cfg)
    cd = mg.compile(sys)
    P = cd.pack()
    x0 = mg.initial_state(step_cfg, sys)
    sys._update_params({})
    rng = np.random.default_rng(9)
    for _ in range(3):
        x = x0 + rng.normal(scale=0.05, size=x0.size) * np.maximum(1.0, np.abs(x0))
        t = float(rng.uniform(2.0, 3.0))
        np.testing.assert_allclose(cd.rhs(t, x, P), sys._rhs(t, x, np.zeros(0)), rtol=1e-13, atol=1e-12)
        _, ylist = sys._compute_static_io(t, x, np.zeros(0))
        np.testing.assert_allclose(cd.signals(t, x, P), ylist[:cd.ny], rtol=1e-13, atol=1e-12)


def test_readout_bandwidth_from_a_rate_step(step_cfg):
    assert loop_structure(step_cfg) == (True, (), True)
    res = mg.simulate(step_cfg, T=12.0, dt=1e-4)
    ref = mg.simulate(step_cfg.replace(rate_amp=0.0), T=12.0, dt=1e-4)  # the same structure, no step
    np.testing.assert_allclose(res.signal("Omega_z"), np.where(res.t >= 2.0, 0.2, 0.1), atol=1e-15)
    bw = mg.metrics.bandwidth(res, reference=ref)
    # the readout follows the rate about as its filter 1/(1 + s tau)^4 does (-3 dB at 0.435/tau); the
    # weighted least squares with the x_p1 and constant regressors makes it a little faster
    assert bw.bandwidth == pytest.approx(READOUT_BANDWIDTH_TAU / 0.5, rel=0.05)
    t = bw.time
    _, want = sps.step(([16.0], np.poly([-2.0] * 4)), T=t)  # (1/(1 + 0.5 s))^4
    assert bw.rise_time == pytest.approx(_rise(t, want), rel=0.1)
    assert np.max(np.abs(bw.step - want)) < 0.12 and np.all(np.abs(bw.step[t > 6.0] - 1.0) < 0.01)
    # after the step the readout reads the new rate
    assert mg.metrics.rate_output(res, 10.0, source="readout", reference=ref) == pytest.approx(0.1, rel=0.02)


def test_step_bandwidth_of_known_responses():
    t = np.linspace(0.0, 40.0, 40001)
    assert mg.rate.step_bandwidth(t, 1.0 - np.exp(-t / 0.5)).bandwidth == pytest.approx(2.0, rel=2e-3)
    for tau in (0.5, 1.0):
        _, s = sps.step(([tau**-4], np.poly([-1.0 / tau] * 4)), T=t)
        bw = mg.rate.step_bandwidth(t, s)
        # |1/(1 + j w tau)^4| = 1/sqrt(2): w tau = sqrt(2^(1/4) - 1)
        assert bw.bandwidth * tau == pytest.approx(math.sqrt(2 ** 0.25 - 1), rel=2e-3)
        assert bw.rise_time == pytest.approx(_rise(t, s), abs=2e-3)
    with pytest.raises(mg.ValidationError):
        mg.rate.step_bandwidth(t[:5], t[:5])


def _rise(t, s):
    return t[np.argmax(s >= 0.9)] - t[np.argmax(s >= 0.1)]


# ----------------------------------------------------------------------------- Allan deviation
def _oadev_by_hand(y, m):
    """The overlapping Allan deviation of rate samples y at tau = m samples (NIST SP 1065, eq. 11)."""
    x = np.concatenate([[0.0], np.cumsum(y)])  # phase, in sample units
    d = x[2 * m:] - 2 * x[m:-m] + x[:-2 * m]
    return math.sqrt(np.mean(d**2) / (2 * m**2))


def test_allan_deviation_of_white_noise_and_by_hand():
    rng = np.random.default_rng(3)
    y = 0.02 * rng.standard_normal(50_000)
    a = mg.metrics.allan_deviation(y, dt=0.01, taus=[0.01, 0.1, 1.0])
    np.testing.assert_allclose(a.taus, [0.01, 0.1, 1.0])
    for tau, ad in zip(a.taus, a.adev):
        m = round(tau / 0.01)
        assert ad == pytest.approx(_oadev_by_hand(y, m), rel=1e-9)
        assert ad == pytest.approx(0.02 / math.sqrt(m), rel=0.1)  # white rate noise: sigma / sqrt(tau / tau0)
    with pytest.raises(mg.ValidationError, match="dt"):
        mg.metrics.allan_deviation(y)
    with pytest.raises(mg.ValidationError, match="taus"):
        mg.metrics.allan_deviation(y, dt=0.01, taus="weekly")


def test_allan_deviation_of_a_run(constant_runs):
    r = constant_runs[0.1]
    a = mg.metrics.allan_deviation(r, t_from=2.0, taus=[0.001, 0.01, 0.1])
    y = r.Omega_z_hat[r.window(2.0)]
    for tau, ad in zip(a.taus, a.adev):
        assert ad == pytest.approx(_oadev_by_hand(y, round(tau / 1e-4)), rel=1e-9)
    tau_min, ad_min = a.minimum
    assert ad_min == a.adev.min() and tau_min in a.taus
