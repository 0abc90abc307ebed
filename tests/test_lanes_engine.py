"""The lane-wise engine (``compiler/_lanes.py``) on the paper's structure: ``simulate_batch(lanes=True)``
against the scalar engine's figures of single runs, scenario by scenario, in both modes; a
scenario that fails among others that do not; groups that are not full; what it refuses."""

import math

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import batch
from memsgyro_ctrl.compiler import _lanes

T, DT, T_FROM = 0.05, 1e-4, 0.025


@pytest.fixture(scope="module")
def scenarios(paper):
    """More scenarios than one group of lanes holds (the second group is not full), all different."""
    rng = np.random.default_rng(11)
    n = _lanes.LANES + 5
    out = []
    for k in range(n):
        f = 1.0 + 0.2 * rng.uniform(-1, 1, 3)
        out.append(paper.replace(Omega_z=paper.plant.Omega_z * f[0], level_ratio=0.75 + 0.2 * rng.uniform(),
                                 x_p0=(0.5 * f[1], -0.3 * f[2]), name=f"s{k}"))
    return out


def _compare(lanes_row, scalar_row, exact_counts=True):
    assert lanes_row["status"] == scalar_row["status"]
    for col in batch.METRIC_COLUMNS:
        a, b = lanes_row[col], scalar_row[col]
        if col.startswith("transmissions") and not exact_counts:
            assert abs(a - b) <= 2, col  # a level may switch a step apart where u sits at a cell edge
        elif isinstance(b, float):
            if math.isnan(b):
                assert math.isnan(a), col
            else:
                assert a == pytest.approx(b, rel=1e-9, abs=1e-12), col
        else:
            assert a == b, col


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_lanes_give_the_scalar_engines_figures_scenario_by_scenario(scenarios, mode):
    lanes = mg.simulate_batch(scenarios, T=T, dt=DT, mode=mode, record="metrics", t_from=T_FROM, lanes=True)
    assert lanes.info["lanes"] == len(scenarios)
    scalar = mg.simulate_batch(scenarios, T=T, dt=DT, mode=mode, record="metrics", t_from=T_FROM)
    assert scalar.info["lanes"] == 0
    for b in range(len(scenarios)):
        _compare(lanes.metrics.iloc[b], scalar.metrics.iloc[b], exact_counts=mode == "sampled")
    # the scenarios differ, so a lane mixed up with another would show
    assert lanes.metrics["steady_std[0]"].nunique() == len(scenarios)
    # and against an independent path: the full record of one run and metrics computed from it
    res = mg.simulate(scenarios[-1], T=T, dt=DT, mode=mode)
    row = lanes.metrics.iloc[-1]
    np.testing.assert_allclose([row["steady_std[0]"], row["steady_std[1]"]], mg.metrics.steady_std(res, T_FROM),
                               rtol=1e-9)
    np.testing.assert_allclose([row["funnel_margin[0]"], row["funnel_margin[1]"]], mg.metrics.funnel_margin(res),
                               rtol=1e-9)
    if mode == "sampled":
        np.testing.assert_array_equal([row["transmissions[0]"], row["transmissions[1]"]],
                                      mg.metrics.transmissions(res))


def test_threads_and_one_thread_give_the_same_lanes(scenarios):
    a = mg.simulate_batch(scenarios, T=0.01, dt=DT, record="metrics", t_from=0.005, lanes=True, parallel=True)
    b = mg.simulate_batch(scenarios, T=0.01, dt=DT, record="metrics", t_from=0.005, lanes=True, parallel=False)
    assert a.metrics.equals(b.metrics)


def test_a_lane_that_leaves_the_funnel_is_reported_as_the_scalar_engine_reports_it(scenarios, printed):
    cfgs = [*scenarios[:3], printed, scenarios[3]]
    lanes = mg.simulate_batch(cfgs, T=T, dt=DT, mode="continuous", record="metrics", t_from=T_FROM, lanes=True)
    assert list(lanes.metrics["status"]) == ["ok", "ok", "ok", "funnel", "ok"]
    with pytest.raises(mg.FunnelViolation) as err:
        mg.simulate(printed, T=T, dt=DT, mode="continuous")
    bad = lanes.metrics.iloc[3]
    assert bad["t_violation"] == pytest.approx(err.value.t, abs=1e-12)
    assert bad["violation_axis"] == err.value.axis
    assert bad["violation_value"] == pytest.approx(err.value.zeta, rel=1e-9)
    assert bad["steady_points"] == 0 and math.isnan(bad["steady_std[0]"])
    # the lane after it ran to the end with its own figures, as alone
    alone = mg.simulate_batch([scenarios[3]], T=T, dt=DT, mode="continuous", record="metrics", t_from=T_FROM,
                              lanes=True).metrics.iloc[0]
    _compare(lanes.metrics.iloc[4], alone)


def test_scenarios_outside_the_lane_forms_run_in_the_scalar_engine(paper):
    c = np.linspace(-2.0, 2.0, 10)
    off_grid = paper.replace(centers=np.column_stack([c, c[::-1]]))  # not the even diagonal grid
    narrow = paper.replace(width=0.2)  # Gaussians too narrow for the lane form's single walk
    cfgs = [paper, off_grid, paper.replace(level_ratio=0.8), narrow]
    out = mg.simulate_batch(cfgs, T=0.01, dt=DT, record="metrics", t_from=0.005, lanes=True)
    assert out.info["lanes"] == 2
    ref = mg.simulate_batch(cfgs, T=0.01, dt=DT, record="metrics", t_from=0.005)
    assert out.metrics.iloc[1].equals(ref.metrics.iloc[1])  # the scalar engine's own numbers
    assert out.metrics.iloc[3].equals(ref.metrics.iloc[3])
    _compare(out.metrics.iloc[0], ref.metrics.iloc[0])


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_scenarios_with_their_own_disturbance(paper, mode):
    """Scenarios whose disturbance (60) differs (amplitudes and frequencies): the disturbance's
    table comes from its grid kernel's lane-wise form, every lane at once; some with a reference or a
    funnel of their own (those lanes' tables one by one); a group whose lanes share them all reads
    lane 0's tables. The figures are the scalar engine's."""
    from memsgyro_ctrl.compiler import lane_source
    from memsgyro_ctrl.simulate import structure_diagram

    cd = structure_diagram(paper)
    di = next(bi for bi, b in enumerate(cd.plan.blocks) if b.name == "dist")
    src = lane_source(cd)
    assert f"k{di}_grid_lanes = _get(" in src and f"k{di}_grid_lanes(t0, h, n, P[" in src
    rng = np.random.default_rng(11)
    f = 1 + 0.3 * rng.uniform(-1, 1, (40, 3))
    cfgs = [paper.replace(dist_cos_amp=(20 * a, 10 * b), dist_sin_amp=(30 * b, 20 * a), dist_cos_freq=(30 * c, 40.0),
                          name=f"d{k}") for k, (a, b, c) in enumerate(f)]
    cfgs[32:] = [paper] * 8  # the second group of 32 lanes: all the paper's disturbance (lane 0's table)
    # and in the first group, five lanes with a reference of their own (its grid kernel has no lane-wise
    # form: those lanes' tables one by one, the others lane 0's) and three with another funnel rate
    for k in (3, 4, 9, 17, 30):
        cfgs[k] = cfgs[k].replace(ref_amp=(1.0 + 0.01 * k, 0.0), ref_freq=(4.17 - 0.01 * k, 4.17))
    for k in (5, 6, 7):
        cfgs[k] = cfgs[k].replace(l=(4.0 + 0.1 * k, 4.0))
    kw = {"T": 0.02, "dt": DT, "record": "metrics", "t_from": 0.01, "mode": mode}
    lanes = mg.simulate_batch(cfgs, lanes=True, **kw)
    scalar = mg.simulate_batch(cfgs, **kw)
    assert lanes.info["lanes"] == 40
    for b in range(40):
        _compare(lanes.metrics.iloc[b], scalar.metrics.iloc[b])
    assert lanes.metrics["steady_std[0]"].nunique() == 33


def test_monte_carlo_in_lanes(paper):
    kw = {"T": 0.02, "t_from": 0.01, "chunk_size": 40}
    a = mg.monte_carlo(paper, {"K": 0.05, "Omega_z": 0.2}, n=45, seed=3, lanes=True, **kw)
    b = mg.monte_carlo(paper, {"K": 0.05, "Omega_z": 0.2}, n=45, seed=3, **kw)
    assert a.info["lanes"] is True and b.info["lanes"] is False
    np.testing.assert_allclose(a.runs["steady_std[0]"], b.runs["steady_std[0]"], rtol=1e-9)
    assert list(a.runs["status"]) == list(b.runs["status"])


def test_montecarlo_command_in_lanes(tmp_path, capsys):
    """``memsgyro montecarlo --lanes``: the lane-wise engine from the command line, the same runs."""
    import json

    import pandas as pd

    from memsgyro_ctrl.cli import main

    argv = ["montecarlo", "--T", "0.02", "--t-from", "0.01", "--n", "40", "--seed", "2", "--K", "0.05",
            "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "lanes"), "--lanes"]) == 0
    assert main([*argv, "--out", str(tmp_path / "scalar")]) == 0
    capsys.readouterr()
    meta = [json.loads((tmp_path / d / "montecarlo.json").read_text()) for d in ("lanes", "scalar")]
    assert [m["lanes"] for m in meta] == [True, False]
    a, b = (pd.read_csv(tmp_path / d / "runs.csv") for d in ("lanes", "scalar"))
    assert list(a["status"]) == list(b["status"]) == ["ok"] * 40
    assert (a["transmissions[0]"] == b["transmissions[0]"]).all()
    np.testing.assert_allclose(a["steady_std[1]"], b["steady_std[1]"], rtol=1e-9)


def test_a_sweep_in_lanes(paper, tmp_path, capsys):
    """``mg.sweep(..., lanes=True)`` and ``memsgyro sweep --lanes``: the quantizer's trade-off in the
    lane-wise engine (every point its own table of levels), the scalar engine's figures."""
    import pandas as pd

    from memsgyro_ctrl.cli import main

    grid = {"level_ratio": [0.7, 0.8, 0.85, 0.9], "u_min": [0.1, 0.25, 0.5, 1.0, 2.0]}
    kw = {"T": 0.02, "t_from": 0.01, "chunk_size": 64, "progress": False}
    a = mg.sweep(paper, grid, lanes=True, **kw)
    b = mg.sweep(paper, grid, **kw)
    assert a.info["lanes"] is True and b.info["lanes"] is False
    assert list(a.table["status"]) == list(b.table["status"])
    for col in ("transmissions[0]", "transmissions[1]"):
        assert (a.table[col] == b.table[col]).all()
    np.testing.assert_allclose(a.table["steady_std[0]"], b.table["steady_std[0]"], rtol=1e-9)
    assert a.table["transmissions[0]"].nunique() > 5
    with pytest.raises(mg.ValidationError) as err:
        mg.sweep(paper, grid, lanes="yes", **kw)
    assert err.value.parameter == "lanes"
    argv = ["sweep", "--grid", "level_ratio=0.8,0.9", "--grid", "u_min=0.25,0.5", "--T", "0.02", "--t-from", "0.01",
            "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "lanes"), "--lanes", "--chunk-size", "64"]) == 0
    assert main([*argv, "--out", str(tmp_path / "scalar")]) == 0
    capsys.readouterr()
    x, y = (pd.read_csv(tmp_path / d / "sweep.csv") for d in ("lanes", "scalar"))
    assert (x["transmissions[1]"] == y["transmissions[1]"]).all() and len(x) == 4
    np.testing.assert_allclose(x["steady_max[1]"], y["steady_max[1]"], rtol=1e-9)


@pytest.mark.parametrize(("kw", "name"), [({"lanes": "yes"}, "lanes"), ({"lanes": True, "record": "full"}, "lanes")])
def test_bad_lane_arguments(paper, kw, name):
    kw = {"record": "metrics", **kw}
    with pytest.raises(mg.ValidationError) as err:
        mg.simulate_batch([paper], T=0.01, dt=DT, **kw)
    assert err.value.parameter == name


def test_the_lane_module_is_generated_from_the_diagram(paper):
    from memsgyro_ctrl.simulate import structure_diagram

    cd = structure_diagram(paper)
    src = cd.plan.source(cd.key, lanes=True)
    for bi, b in enumerate(cd.blocks):  # every block's kernels, lane-wise
        assert f"k{bi}_out = _get({cd.key!r}, {bi}, 'out:lanes')" in src
    assert f"LANES = {_lanes.LANES}" in src
    # one function per block and evaluation at most; the blocks without states shared by both
    assert src.count("def lanes_") < 2 * len(cd.blocks) + 4


def test_lanes_with_their_own_functions_of_time(paper):
    """Each lane's table of the functions of time from its own parameters: lanes that share lane 0's
    copy its table, the others compute their own (disturbance, reference, funnel)."""
    cfgs = [paper, paper.replace(dist_cos_amp=(10.0, 5.0)), paper, paper.replace(ref_amp=(0.8, 1.2)),
            paper.replace(rho_0=(1.3, 0.9), l=8.0), paper.replace(dist_cos_amp=(10.0, 5.0), ref_freq=(3.0, 5.0))]
    kw = {"T": 0.03, "dt": DT, "record": "metrics", "t_from": 0.015, "mode": "continuous"}
    lanes = mg.simulate_batch(cfgs, lanes=True, **kw).metrics
    scalar = mg.simulate_batch(cfgs, **kw).metrics
    for b in range(len(cfgs)):
        _compare(lanes.iloc[b], scalar.iloc[b], exact_counts=False)
    assert lanes.iloc[0].equals(lanes.iloc[2])  # the same scenario twice
    assert lanes["steady_std[0]"].nunique() == len(cfgs) - 1


@pytest.mark.parametrize("bound", [0.5, 194.0])
def test_a_diverged_lane_is_reported_as_simulate_reports_it(paper, bound):
    """A bound below |x_p(0)| fails at the first sample; 194 fails in the transient (|abar_1| peaks at
    195): every lane diverges at the scalar engine's step, where and with the figures up to it."""
    cfgs = [paper, paper.replace(level_ratio=0.85), paper]
    res = mg.simulate(paper, T=T, dt=DT, on_violation="stop", divergence_bound=bound)
    assert res.violation["kind"] == "diverged"
    kw = {"T": T, "dt": DT, "t_from": T_FROM, "record": "metrics", "divergence_bound": bound}
    lanes = mg.simulate_batch(cfgs, lanes=True, **kw).metrics
    scalar = mg.simulate_batch(cfgs, **kw).metrics
    for b in range(len(cfgs)):
        _compare(lanes.iloc[b], scalar.iloc[b])
    row = lanes.iloc[0]
    assert row["status"] == "diverged"
    assert row["t_violation"] == pytest.approx(res.violation["t"], abs=1e-12)
    assert row["violation_where"] == res.violation["where"]
    np.testing.assert_array_equal([row["transmissions[0]"], row["transmissions[1]"]], mg.metrics.transmissions(res))


def test_the_estimators_lane_loop_is_compiled_interleaved(paper):
    """The estimator's lane passes ask for two vectors of scenarios side by side
    (``vmath.lane_passes(interleave=2)``): the module names the estimator's lane function, and only it,
    in ``INTERLEAVE``, and ``lane_module`` compiles it for the lane functions' argument types before
    any loop calls it (the loops then link that code, as their own calls use the same types)."""
    import ast
    import re

    from memsgyro_ctrl import compiler
    from memsgyro_ctrl.simulate import structure_diagram

    cd = structure_diagram(paper)
    est = next(bi for bi, b in enumerate(cd.plan.blocks) if b.name == "est")
    assert compiler.lane_interleaved(cd) == {(est, "out"): 2}
    src = compiler.lane_source(cd)
    il = ast.literal_eval(re.search(r"^INTERLEAVE = (.*)$", src, flags=re.MULTILINE).group(1))
    assert list(il.values()) == [2]
    (name,) = il
    body = src[src.index(f"def {name}("):src.index("\n\n\n", src.index(f"def {name}("))]
    # the estimator's output, in its three lane passes (vmath.lane_passes), each a loop of its own
    calls = [f"k{est}_out_{j}(" for j in range(3)]
    assert all(c in body for c in calls) and f"k{est}_rhs(" not in body
    assert body.count("    for l in range(LANES):") == 3
    for other in re.findall(r"^def (lanes_\d+)\(", src, flags=re.MULTILINE):
        if other != name:
            o = src[src.index(f"def {other}("):src.index("\n\n\n", src.index(f"def {other}("))]
            assert not any(c in o for c in calls) and f"k{est}_out(" not in o
    lm = compiler.lane_module(cd)
    assert lm.INTERLEAVE == il
    assert compiler._lane_signature() in getattr(lm, name).overloads
    # the loops call the lane functions with exactly these types: no second, uninterleaved version
    mg.simulate_batch([paper] * 3, T=0.002, dt=DT, record="metrics", lanes=True)
    assert len(getattr(lm, name).overloads) == 1


def test_only_the_blocks_lane_loops_fuse_multiply_adds(paper):
    """The block loops are compiled with ``LANE_FASTMATH`` ("contract" alone: no flag that assumes
    NaN or inf away, none that reassociates); the time table, RK4's sums, the check and the loops
    keep the scalar engine's arithmetic (``tests/test_vmath.py`` holds vexp and vlog compiled with
    these flags to numpy's)."""
    import re

    from memsgyro_ctrl import compiler
    from memsgyro_ctrl.simulate import structure_diagram

    assert _lanes.LANE_FASTMATH == {"contract"}
    cd = structure_diagram(paper)
    lm = compiler.lane_module(cd)
    src = compiler.lane_source(cd)
    names = re.findall(r"^def (\w+)\(", src, flags=re.MULTILINE)
    blocks = [n for n in names if re.fullmatch(r"lanes_\d+", n)]
    assert blocks and "fill_time" in names and "advance" in names
    for n in names:
        fm = getattr(lm, n).targetoptions.get("fastmath")
        flags = set(getattr(fm, "flags", fm) or ())
        assert flags == (set(_lanes.LANE_FASTMATH) if n in blocks else set()), n


def test_the_lane_wise_fast_check_flags_exactly_the_failing_lanes(paper):
    """``ok`` of the lane module against its definition, lane by lane: a state past the bound, an
    infinite or NaN signal or state, a monitored signal at or past its limit fail; finite signals of
    any size and sign (1e308, -0.0, subnormal) pass."""
    import numba

    from memsgyro_ctrl import compiler
    from memsgyro_ctrl.compiler._stack import data_pointer
    from memsgyro_ctrl.simulate import structure_diagram

    cd = structure_diagram(paper)
    lm = compiler.lane_module(cd)
    ok = lm.ok

    @numba.njit
    def call(W, bound, lo, hi, OK):
        ok(data_pointer(W), bound, lo, hi, OK)

    L, nx, ny = lm.LANES, lm.NX, lm.NY
    mon = [k for k, enforced in cd.plan.mon if enforced]
    assert mon  # the paper's loop enforces its funnel
    W = np.zeros((lm.NWROWS, L))
    rng = np.random.default_rng(3)
    W[lm.R_X:lm.R_X + nx] = rng.uniform(-1, 1, (nx, L))
    W[lm.R_Y:lm.R_Y + ny] = rng.uniform(-1, 1, (ny, L))
    lo, hi = np.full((max(len(cd.plan.mon), 1), L), -2.0), np.full((max(len(cd.plan.mon), 1), L), 2.0)
    bound = 10.0
    expect = np.ones(L)
    W[lm.R_X + 2, 1] = 10.5
    W[lm.R_X + 0, 2] = -np.inf
    W[lm.R_X + nx - 1, 3] = np.nan
    W[lm.R_Y + 5, 4] = np.inf
    W[lm.R_Y + ny - 1, 5] = -np.inf
    W[lm.R_Y + 17, 6] = np.nan
    W[lm.R_Y + mon[0], 7] = 2.0  # at the limit: the limit is strict
    W[lm.R_Y + mon[-1], 8] = -2.5
    expect[1:9] = 0.0
    W[lm.R_X + 1, 9] = 10.0  # at the bound: within it
    W[lm.R_Y:lm.R_Y + ny, 10] = 1e308  # finite however large: the test of finiteness must not overflow
    W[lm.R_Y + np.array(mon), 10] = 1.0
    W[lm.R_Y:lm.R_Y + ny, 11] = -0.0
    W[lm.R_Y:lm.R_Y + ny, 12] = 5e-324
    OK = np.full(L, -1.0)
    call(W, bound, lo, hi, OK)
    np.testing.assert_array_equal(OK, expect)
