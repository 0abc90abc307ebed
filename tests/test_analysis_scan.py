"""The dense frozen-time scan, and the analysis of a diagram whose blocks are renamed or a user's."""

import math

import control as ct
import matplotlib
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import blocks
from memsgyro_ctrl.analysis import frozen_linearization, frozen_scan, open_at_plant_input, state_vector
from memsgyro_ctrl.analysis.scan import SCAN_COLUMNS, _intervals, _phase_margins
from memsgyro_ctrl.signals import vec

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def orbit(paper):
    return mg.simulate(paper, T=1.0, dt=1e-4, engine="fast", mode="continuous", quantizer=None)


@pytest.fixture(scope="module")
def scan(paper, orbit):
    # across the first boundary-layer episode of the sense axis (the frozen loop goes unstable near 0.70 s)
    return frozen_scan(paper, t_from=0.68, t_to=0.74, n=60, orbit=orbit)


def test_scan_finds_the_unstable_interval_and_reports_consistently(scan):
    tb = scan.table
    assert len(tb) == 60 and set(SCAN_COLUMNS) <= set(tb.columns)
    assert tb["t"].iloc[0] == pytest.approx(0.68) and tb["t"].iloc[-1] < 0.74
    assert scan.stable_fraction == pytest.approx(np.mean(tb["max_re_pole"] < 0))
    assert 0 < scan.stable_fraction < 1
    assert scan.unstable_intervals, "the frozen loop is unstable next to 0.70 s"
    for a, b in scan.unstable_intervals:
        inside = tb[(tb["t"] > a) & (tb["t"] < b)]
        assert len(inside) and (inside["max_re_pole"] >= 0).all()
    # between the intervals the loop is stable
    t = tb["t"].to_numpy()
    out = np.ones(t.size, bool)
    for a, b in scan.unstable_intervals:
        out &= ~((t >= a) & (t <= b))
    assert tb.loc[out, "stable"].all()
    # every unstable point of this window has the sense axis in the law's boundary layer
    assert tb.loc[~tb["stable"], "in_layer2"].all()
    ex = scan.extremes()
    assert ex["max_re_pole"][2] > 0 and ex["dm"][0] <= ex["dm"][2]


def test_interval_ends_are_interpolated_zero_crossings():
    t = np.arange(10) * 0.1
    y = np.array([-2.0, -1.0, 1.0, 3.0, -1.0, -1.0, -1.0, 2.0, 2.0, 2.0])
    iv = _intervals(t, y, 0.0, 1.0)
    # -1 -> 1 between 0.1 and 0.2 crosses at 0.15; 3 -> -1 between 0.3 and 0.4 at 0.375; the last runs to the end
    assert iv == [pytest.approx((0.15, 0.375)), pytest.approx((0.6 + 0.1 / 3, 1.0))]
    assert _intervals(t, -np.ones(10), 0, 1) == [] and _intervals(t, np.ones(10), 0, 1) == [(0.0, 1.0)]


def test_scan_agrees_with_the_frozen_linearisation_at_its_points(paper, orbit, scan):
    k = [3, 40]
    fl = frozen_linearization(paper, times=scan.table["t"].to_numpy()[k], orbit=orbit)
    for row, r in zip(fl.table(), scan.table.iloc[k].to_dict("records")):
        assert r["max_re_pole"] == pytest.approx(row["max_re_pole"], rel=1e-9, abs=1e-9)
        for c in ("S_peak_db", "T_peak", "circle_margin", "dm1", "dm2"):
            assert r[c] == pytest.approx(row[c], rel=1e-6), c
        assert r["dm"] == pytest.approx(row["dm"], rel=1e-4)
        for i in (1, 2):  # interpolated crossovers against control.stability_margins on the same grid
            assert r[f"pm{i}_deg"] == pytest.approx(row[f"pm{i}_deg"], abs=0.05)


def test_phase_margins_against_control_stability_margins():
    w = np.logspace(-2, 2, 3000)
    loops = [ct.tf(2, [1, 3, 3, 1]), ct.tf([10, 5], [1, 2, 0, 0]), ct.tf(0.5, [1, 1])]
    Lw = np.array([L(1j * w) for L in loops])
    pm = _phase_margins(Lw, w)
    for k, L in enumerate(loops[:2]):
        assert pm[k] == pytest.approx(ct.stability_margins(ct.frd(Lw[k], w))[1], abs=0.02)
    assert pm[2] == math.inf  # |L| < 1 everywhere: no crossover


def test_scan_plots(scan, tmp_path):
    import matplotlib.pyplot as plt

    _, ax = plt.subplots()
    assert scan.plot("max_re_pole", ax=ax) is ax
    assert "[1/s]" in ax.get_ylabel() and "[s]" in ax.get_xlabel()
    labels = ax.get_legend_handles_labels()[1]
    assert "frozen loop unstable" in labels and any("boundary layer" in s for s in labels)
    axes = scan.plot_summary()
    assert len(axes) == 4 and all(a.get_ylabel() for a in axes)
    axes[0].figure.savefig(tmp_path / "scan.png")
    plt.close("all")
    with pytest.raises(mg.ValidationError, match="quantity"):
        scan.plot("no_such_column")


def test_scan_validation(paper, orbit):
    with pytest.raises(mg.ValidationError, match="n"):
        frozen_scan(paper, n=1)
    with pytest.raises(mg.ValidationError, match="t_to"):
        frozen_scan(paper, t_from=0.7, t_to=0.6)
    with pytest.raises(mg.ValidationError, match="system"):
        frozen_scan("paper")
    sys = mg.build_closed_loop(paper, quantizer=None)
    # a diagram of plain python-control blocks cannot be simulated compiled: its orbit must be given
    plain = ct.nlsys(None, lambda t, x, u, p: np.asarray(u)[:2], inputs=vec("u"), outputs=vec("u_q"), name="myq")
    with pytest.raises(mg.ValidationError, match="orbit.*engine='control'"):
        frozen_scan(mg.build_closed_loop(paper, quantizer=plain), t_from=0.6, t_to=0.61, n=3, eta=0.05)
    with pytest.raises(mg.ValidationError, match="eta"):  # the pass-through quantizer carries no sector
        frozen_scan(sys, t_from=0.6, t_to=0.61, n=3, orbit=orbit)


# ------------------------------------------------------------------ diagrams: renamed blocks, a user's block
def _renamed_loop(cfg):
    """The paper's loop with every block under another name (states are found by their own names)."""
    syslist = mg.build_closed_loop(cfg).syslist
    assert [s.name for s in syslist] == ["gyro", "dist", "ref", "funnel", "ppc", "dsc", "est", "law", "quant"]
    names = ["plant", "xi_t", "traj", "rho_t", "prescribed", "filt", "nn", "control_law", "lq"]
    renamed = [s.copy(name=n) for s, n in zip(syslist, names)]
    outs = mg.closed_loop_outputs("ppc")
    return ct.interconnect(renamed, inplist=[], outlist=outs, outputs=outs, name="renamed")


def _user_plant(cfg):
    """The gyroscope (4) as a user would write it: its matrices in an nlsys of its own name, xi(t) of (60) added."""
    lin = blocks.gyroscope_linear(cfg)  # from [u_q, xi] to [x_p, x_v]
    A, Bu, Bxi = np.asarray(lin.A), np.asarray(lin.B)[:, :2], np.asarray(lin.B)[:, 2:]
    d = cfg.disturbance

    def xi(t):
        return np.array([d.cos_amp[i] * math.cos(d.cos_freq[i] * t) + d.sin_amp[i] * math.sin(d.sin_freq[i] * t)
                         for i in range(2)])

    def upd(t, x, u, prm):
        return A @ x + Bu @ u[:2] + Bxi @ xi(t)

    def out(t, x, u, prm):
        return np.concatenate([x, (A @ x + Bxi @ xi(t))[2:]])  # x_p, x_v and F = x_v' - u_q

    return ct.nlsys(upd, out, inputs=["u_q[0]", "u_q[1]"], outputs=["x_p[0]", "x_p[1]", "x_v[0]", "x_v[1]", "F[0]", "F[1]"],
                    states=["x_p[0]", "x_p[1]", "x_v[0]", "x_v[1]"], name="my_gyroscope")


def test_renaming_every_block_changes_nothing(paper, orbit):
    sys = _renamed_loop(paper)
    assert sys.state_labels[0] == "plant_x_p[0]"
    times = [0.6, 0.7]
    ref = frozen_linearization(paper, times=times, orbit=orbit)
    fl = frozen_linearization(sys, times=times, orbit=orbit)  # eta from the LQ block's parameters
    np.testing.assert_allclose(fl.eta, ref.eta)
    np.testing.assert_array_equal(fl.states, ref.states)
    for a, b in zip(fl.G, ref.G):
        np.testing.assert_allclose(a.A, b.A, rtol=1e-12, atol=0)
        np.testing.assert_allclose(a.C, b.C, rtol=1e-12, atol=0)
    for ra, rb in zip(fl.table(), ref.table()):
        assert ra == pytest.approx(rb)
    sc = frozen_scan(sys, t_from=0.6, t_to=0.7, n=4, orbit=orbit)
    sr = frozen_scan(paper, t_from=0.6, t_to=0.7, n=4, orbit=orbit)
    np.testing.assert_allclose(sc.table["max_re_pole"], sr.table["max_re_pole"], rtol=1e-12)
    assert sc.table["in_layer2"].tolist() == sr.table["in_layer2"].tolist()  # beta1 from the law block


def test_a_users_block_in_the_loop_is_linearised_the_same_way(paper, orbit):
    syslist = [_user_plant(paper), blocks.reference(paper), blocks.ppc(paper), blocks.dsc_filter(paper),
               blocks.mlp_estimator(paper), blocks.ppc_law(paper), blocks.no_quantizer(paper, name="pass")]
    have = {s for b in syslist for s in b.output_labels}
    outs = [s for s in mg.closed_loop_outputs("ppc") if s in have]  # this plant gives no xi
    sys = ct.interconnect(syslist, inplist=[], outlist=outs, outputs=outs)
    ol = open_at_plant_input(sys)
    assert ol.input_labels == ["u_q[0]", "u_q[1]"] and ol.nstates == 8
    eta = 0.1 / 1.9
    fl = frozen_linearization(sys, times=[0.65], orbit=orbit, eta=eta)
    ref = frozen_linearization(paper, times=[0.65], orbit=orbit)
    # forward differences of the same loop written twice: equal to their rounding (eps = 1e-8)
    scale = np.abs(ref.G[0].A).max()
    np.testing.assert_allclose(fl.G[0].A, ref.G[0].A, rtol=0, atol=1e-6 * scale)
    assert fl.table()[0]["S_peak_db"] == pytest.approx(ref.table()[0]["S_peak_db"], rel=1e-4)
    # an orbit given as arrays in the diagram's own state order
    X = np.array([state_vector(orbit, k, sys.state_labels) for k in range(orbit.n)])
    fa = frozen_linearization(sys, times=[0.65], orbit=(orbit.t, X), eta=eta)
    np.testing.assert_allclose(fa.G[0].A, fl.G[0].A, rtol=1e-12)


def test_state_names_not_block_names(orbit):
    a = state_vector(orbit, 10, ["gyro_x_p[1]", "est_W[0]", "dsc_abar[1]"])
    b = state_vector(orbit, 10, ["my_plant_x_p[1]", "W[0]", "filter_2_abar[1]"])
    np.testing.assert_array_equal(a, b)
    assert a[0] == orbit.x_p[10, 1] and a[1] == orbit.est_state[10, 0, 0]
    with pytest.raises(mg.ValidationError, match="state_labels"):
        state_vector(orbit, 10, ["gyro_q[0]"])


def test_a_diagram_is_scanned_along_its_own_compiled_orbit(paper):
    """No orbit given: the diagram (here with a user's quantizer-free pass-through block) is simulated compiled."""
    import numba

    @numba.njit
    def passthrough(t, x, u, p, y):
        y[0] = u[0]
        y[1] = u[1]

    q = mg.kernel_block(passthrough, inputs=vec("u"), outputs=vec("u_q"), name="quant")
    sys = mg.build_closed_loop(paper, quantizer=q)
    eta = 0.1 / 1.9  # the sector of the LQ the Config scan uses; a pass-through block has none of its own
    sc = frozen_scan(sys, t_from=0.6, t_to=0.61, n=3, dt=1e-4, eta=eta)
    res = mg.simulate(sys, T=0.61, dt=1e-4, mode="continuous")
    ref = frozen_scan(sys, t_from=0.6, t_to=0.61, n=3, orbit=res, eta=eta)
    np.testing.assert_allclose(sc.table["max_re_pole"], ref.table["max_re_pole"], rtol=1e-12)
    # the same loop as the toolbox's own without a quantizer
    cfg_scan = frozen_scan(paper, t_from=0.6, t_to=0.61, n=3, dt=1e-4)
    np.testing.assert_allclose(sc.table["max_re_pole"], cfg_scan.table["max_re_pole"], rtol=1e-9)
