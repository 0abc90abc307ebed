"""``memsgyro reproduce``: its outputs, its directory rules, and the paper's claims on its runs.

One ``reproduce --quick`` run (T = 0.3 s) is shared by the module. The claims are checked on
the numbers that run writes; where the quick horizon does not show what the paper claims, the
test says what it shows, and a separate test checks the paper's own horizon (T = 1 s, cheap
on the fast engine).
"""

import hashlib
import json
import os

import numpy as np
import pandas as pd
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import study
from memsgyro_ctrl.cli import main
from memsgyro_ctrl.study.runs import study_steps
from memsgyro_ctrl.study.timing import update_time

QUICK = study.QUICK


def _snapshot(root):
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            p = os.path.join(dirpath, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = (os.stat(p).st_mtime_ns, hashlib.sha256(fh.read()).hexdigest())
    return out


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "quick"
    lines = []
    info = study.reproduce(out, quick=True, progress=False, log=lines.append)
    return out, info, lines


@pytest.fixture(scope="module")
def table2(quick_run):
    return pd.read_csv(quick_run[0] / "tables" / "table2_lq.csv")


@pytest.fixture(scope="module")
def report(quick_run):
    return (quick_run[0] / "report.md").read_text(encoding="utf-8")


# ------------------------------------------------------------------------------- outputs
@pytest.mark.slow
def test_every_output_exists_and_is_not_empty(quick_run):
    out, _info, _ = quick_run
    expected = {"report.md", "manifest.json"}
    expected |= {f"figures/{s}.{e}" for s in study.FIGURES for e in ("png", "svg")}
    expected |= {f"tables/{s}.{e}" for s in study.TABLES for e in ("csv", "md")}
    expected |= {f"runs/{name}.npz" for name, _d, _k in study_steps(QUICK)}
    written = {os.path.relpath(os.path.join(d, f), out).replace(os.sep, "/") for d, _s, fs in os.walk(out) for f in fs}
    assert expected <= written
    assert not [p for p in written if p.startswith(".") or "staging" in p]
    for rel in written:
        assert (out / rel).stat().st_size > 0, rel
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["files"]) == written
    assert manifest["settings"]["T"] == QUICK.T


@pytest.mark.slow
def test_png_outputs_are_images(quick_run):
    for stem in study.FIGURES:
        head = (quick_run[0] / "figures" / f"{stem}.png").read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (quick_run[0] / "figures" / f"{stem}.svg").read_bytes()[:2000]


@pytest.mark.slow
def test_raw_runs_load_back(quick_run):
    res = mg.SimulationResult.load(quick_run[0] / "runs" / "proposed_sampled.npz")
    assert res.completed and res.mode == "sampled" and res.n == QUICK.n_samples + 1
    printed = mg.SimulationResult.load(quick_run[0] / "runs" / "audit_printed.npz")
    assert printed.violation["kind"] == "funnel"


@pytest.mark.slow
def test_report_shows_every_figure_and_table_and_every_claim(quick_run, report):
    for stem in study.FIGURES:
        assert f"](figures/{stem}.png)" in report
    for header in ("## Table 2", "## Table 3", "## Fig. 7", "## Parameter audit", "## The paper's claims"):
        assert header in report
    for c in quick_run[1]["claims"]:
        assert c["claim"] in report and f"**{c['verdict']}**" in report
        assert c["verdict"] in ("supported", "partly supported", "not supported",
                                "supported with the runnable preset only")
    assert "Timing method:" in report and "numba-compiled loop" in report
    assert "nan" not in report.lower().replace("nanoseconds", "")


@pytest.mark.slow
def test_tables_have_no_nan_where_the_runs_completed(quick_run):
    for stem in ("table2_lq", "fig7_backstepping", "table3_estimators"):
        df = pd.read_csv(quick_run[0] / "tables" / f"{stem}.csv")
        assert not df.select_dtypes("number").isna().any().any(), stem


@pytest.mark.slow
def test_progress_and_where_it_wrote(quick_run):
    lines = quick_run[2]
    assert any(str(quick_run[0]) in line and line.startswith("wrote") for line in lines)
    assert any("report.md" in line for line in lines)


# --------------------------------------------------------------------------- directory rules
@pytest.mark.slow
def test_second_run_without_force_fails_and_leaves_the_first_untouched(quick_run):
    out = quick_run[0]
    before = _snapshot(out)
    with pytest.raises(mg.ValidationError) as exc:
        study.reproduce(out, quick=True, progress=False, log=lambda s: None)
    msg = str(exc.value)
    assert "out" in msg and "--force" in msg and "Nothing was written" in msg
    assert _snapshot(out) == before
    assert not [p for p in os.listdir(out.parent) if "staging" in p]


@pytest.mark.slow
def test_cli_refuses_a_non_empty_directory(quick_run, capsys):
    out = quick_run[0]
    before = _snapshot(out)
    code = main(["reproduce", "--out", str(out), "--quick", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert "memsgyro reproduce: error" in err and "--force" in err
    assert _snapshot(out) == before


def test_out_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(mg.ValidationError, match="is a file"):
        study.reproduce(f, quick=True, progress=False)
    assert f.read_text() == "x"


@pytest.mark.slow
def test_force_replaces_reports_and_keeps_foreign_files(tmp_path):
    out = tmp_path / "study"
    first = study.reproduce(out, quick=True, progress=False, log=lambda s: None)
    # a file of the user's, and a file the previous study wrote that this one will not
    (out / "notes.txt").write_text("mine")
    (out / "runs" / "obsolete.npz").write_bytes(b"old")
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["files"]["runs/obsolete.npz"] = 3
    (out / "manifest.json").write_text(json.dumps(manifest))
    lines = []
    second = study.reproduce(out, quick=True, force=True, progress=False, log=lines.append)
    assert set(second["replaced"]) == set(first["files"])
    assert second["removed"] == ["runs/obsolete.npz"] and not (out / "runs" / "obsolete.npz").exists()
    assert second["kept"] == ["notes.txt"] and (out / "notes.txt").read_text() == "mine"
    text = "\n".join(lines)
    assert "replaced" in text and "removed 1 file" in text and "notes.txt" in text


def test_study_settings_are_validated():
    with pytest.raises(mg.ValidationError, match="t_steady"):
        study.StudySettings(T=0.3, t_steady=0.5)
    with pytest.raises(mg.ValidationError, match="node_counts"):
        study.StudySettings(node_counts=(0, 10))
    with pytest.raises(mg.ValidationError, match="main_mode"):
        study.StudySettings(main_mode="fast")


# ------------------------------------------------------------------------------- the claims
@pytest.mark.slow
def test_claim_lq_cuts_transmissions_by_at_least_half(table2):
    """Both modes, both axes: at least 50 percent fewer transmissions with the LQ."""
    assert (table2["transmissions_without_lq"] == QUICK.n_samples).all()
    assert (table2["variation_percent"] <= -50).all(), table2[["mode", "input", "variation_percent"]]


@pytest.mark.slow
def test_claim_lq_accuracy_on_the_quick_run(table2, quick_run):
    """Steady std with and without the LQ on the quick run (steady window 0.15-0.3 s).

    What the quick run shows: on the drive axis the std changes by less than 5 percent; on the
    sense axis, whose std is about 1e-5 (1e-4 of rho_inf), the window is still in the
    estimator's transient and the change is larger (about 12-13 percent here), while the
    absolute change stays below 1e-3 rho_inf. The report must not call the claim fully
    supported when any change reaches 5 percent.
    """
    drive = table2[table2["input"] == "u[0]"]
    sense = table2[table2["input"] == "u[1]"]
    assert (drive["std_change_percent"].abs() < 5).all(), drive
    rho_inf2 = mg.presets.paper().funnel.rho_inf[1]
    assert ((sense["std_e_p_with_lq"] - sense["std_e_p_without_lq"]).abs() < 1e-3 * rho_inf2).all(), sense
    lq_claim = quick_run[1]["claims"][0]
    if (table2["std_change_percent"].abs() >= 5).any():
        assert lq_claim["verdict"] != "supported"
        assert "5% or more" in lq_claim["evidence"]


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_claim_lq_on_the_papers_horizon(mode):
    """T = 1 s as in the paper, steady window t >= 0.5 s: cut >= 50 percent, std change < 5 percent."""
    cfg = mg.presets.paper()
    q = mg.simulate(cfg, T=1.0, dt=1e-4, mode=mode, quantizer="log")
    nq = mg.simulate(cfg, T=1.0, dt=1e-4, mode=mode, quantizer=None)
    tq, tn = mg.metrics.transmissions(q), mg.metrics.transmissions(nq)
    assert np.all(tn == 10000) and np.all(tq <= 5000), tq
    change = mg.metrics.steady_std(q, 0.5) / mg.metrics.steady_std(nq, 0.5) - 1
    assert np.all(np.abs(change) < 0.05), change


@pytest.mark.slow
def test_claim_errors_inside_the_funnel(quick_run):
    """The proposed scheme's error is inside the funnel at every sample, and inside rho_inf after the transient."""
    cfg = mg.presets.paper()
    for name in ("proposed_sampled", "proposed_continuous", "rbf_n10"):
        res = mg.SimulationResult.load(quick_run[0] / "runs" / f"{name}.npz")
        assert res.completed, name
        lo, hi = res.eps_bounds
        assert np.all((res.e_p > lo) & (res.e_p < hi)), name
        after = res.window(0.1)  # the preset's transient: rho is within 15 % of rho_inf by t = 0.1 s
        assert np.all(np.abs(res.e_p[after]) < np.asarray(cfg.funnel.rho_inf)), name


@pytest.mark.slow
def test_claim_printed_table_leaves_the_funnel(quick_run):
    audit = pd.read_csv(quick_run[0] / "tables" / "audit.csv")
    printed = audit[audit["configuration"] == "Table 1 as printed"].iloc[0]
    assert not printed["stays_in_funnel"]
    assert int(printed["axis"]) == 1 and 0.0 < printed["leaves_at_t_s"] < 0.05
    assert audit.iloc[-1]["stays_in_funnel"]


@pytest.mark.slow
def test_claim_rbf_and_mlp_estimates_agree(quick_run):
    """Over the steady window the two estimators' F_hat differ by less than half the RMS of F on
    each axis, and the tracking errors they give differ by less than 1 percent of rho_inf."""
    m = mg.SimulationResult.load(quick_run[0] / "runs" / "mlp_n10.npz")
    r = mg.SimulationResult.load(quick_run[0] / "runs" / "rbf_n10.npz")
    w = m.window(QUICK.t_steady)
    rms = lambda x: np.sqrt(np.mean(x**2, axis=0))
    assert np.all(rms(m.F_hat[w] - r.F_hat[w]) < 0.5 * rms(m.F[w]))
    assert np.all(np.abs(m.e_p - r.e_p).max(axis=0) < 0.01 * np.asarray(m.config.funnel.rho_inf))


@pytest.mark.slow
def test_table3_counts_parameters_and_times_updates(quick_run):
    t3 = pd.read_csv(quick_run[0] / "tables" / "table3_estimators.csv")
    assert sorted(t3["nodes"].unique()) == list(QUICK.node_counts)
    mlp, rbf = t3[t3["estimator"] == "MLP"], t3[t3["estimator"] == "RBFNN"]
    assert (mlp["adapted_parameters"] == 2).all()
    assert (rbf["adapted_parameters"] == 2 * rbf["nodes"]).all()
    assert (t3["update_time_ns"] > 0).all() and (t3["weights_time_ns"] >= 0).all()


def test_update_time_is_measured_and_validated():
    t = update_time("rbf", 10, n_iter=2000, repeats=1)
    assert np.isfinite(t) and t >= 0
    with pytest.raises(mg.ValidationError, match="estimator"):
        update_time("lstm", 10)
    with pytest.raises(mg.ValidationError, match="n_nodes"):
        update_time("mlp", 0)
    with pytest.raises(mg.ValidationError, match="part"):
        update_time("mlp", 5, part="all")


def test_docs_study_page_shows_committed_figures():
    """docs/study.md is a full run's report: every figure it shows is committed under docs/figures/."""
    import re
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    text = (docs / "study.md").read_text(encoding="utf-8")
    refs = re.findall(r"\]\((figures/[^)]+\.png)\)", text)
    assert {f"figures/{s}.png" for s in study.FIGURES} == set(refs)
    for ref in refs:
        assert (docs / ref).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", ref
    assert "full study: T = 1 s" in text
