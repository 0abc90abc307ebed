"""``memsgyro rate``: the quick study end to end, and its numbers recomputed from what it wrote."""

import json
import math
import os

import numpy as np
import pandas as pd
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.cli import main
from memsgyro_ctrl.study import rate as R
from memsgyro_ctrl.study import rate_runs as RR


# ----------------------------------------------------------------------------- fast: the pieces by hand
def test_bits_and_levels_by_hand(paper):
    # the preset's top level u_N = 0.5 * 0.9^-94 = 1.0004e4; N(0.8) covers it: 0.5 * 0.8^(1-N) >= u_N
    n = RR.lq_levels(paper, 0.8)
    assert 0.5 * 0.8 ** (1 - n) >= paper.quantizer.top_level[0] > 0.5 * 0.8 ** (2 - n)
    assert RR.lq_levels(paper, 0.9) == paper.quantizer.levels == 95
    assert RR.bits_per_transmission(paper, "LQ") == 7 + 1  # 95 levels and 0: 96 values, 7 bits; a sign bit
    assert RR.bits_per_transmission(paper, "hysteresis") == RR.bits_per_transmission(paper, "event") == 8
    assert RR.bits_per_transmission(paper.replace(levels=127), "LQ") == 8  # 128 values: 7 bits, + sign
    assert RR.bits_per_transmission(paper.replace(levels=128), "LQ") == 9
    # uniform: ceil(1.0004e4 / 0.5) = 20009 magnitudes and 0: 15 bits, + sign
    assert RR.bits_per_transmission(paper, "uniform") == 16
    assert RR.bits_per_transmission(paper, "none") == 32


def test_pareto_table_by_hand():
    """Two seeds of one variant: the calibrated error, its RMS and standard error, the means, the front."""
    base = {"channel": "LQ", "parameter": "level_ratio", "value": 0.9, "default": True, "label": "LQ", "bits_per_tx": 8,
            "completed": True, "funnel_margin[0]": 0.2, "funnel_margin[1]": 0.3}
    rows = []
    for seed, ro, cal, tx in ((0, 0.103, 0.002, (100.0, 300.0)), (1, 0.099, 0.001, (120.0, 280.0))):
        rows.append(dict(base, seed=seed, role="rate", Omega_z=0.1, readout=ro, **{
            "tx_per_s[0]": tx[0], "tx_per_s[1]": tx[1], "rms_e_p[0]": 1e-3 * (1 + seed), "rms_e_p[1]": 1e-4}))
        rows.append(dict(base, seed=seed, role="calibration", Omega_z=0.0, readout=cal, **{
            "tx_per_s[0]": 1e6, "tx_per_s[1]": 1e6, "rms_e_p[0]": 1.0, "rms_e_p[1]": 1.0}))
    other = [dict(r, label="worse", channel="uniform", default=False, **{"tx_per_s[0]": 500.0, "funnel_margin[0]": 0.1})
             for r in rows]
    t = R.pareto_table(pd.DataFrame(rows + other)).set_index("label")
    err = np.array([0.103 - 0.002 - 0.1, 0.099 - 0.001 - 0.1])  # 1e-3, -2e-3
    assert t.loc["LQ", "rate_error"] == pytest.approx(math.sqrt(np.mean(err ** 2)))
    assert t.loc["LQ", "rate_error_mean"] == pytest.approx(-5e-4)
    assert t.loc["LQ", "rate_error_se"] == pytest.approx(np.std(err, ddof=1) / math.sqrt(2))
    assert t.loc["LQ", "tx_per_s[0]"] == 110.0 and t.loc["LQ", "tx_per_s"] == 400.0  # rate runs only
    assert t.loc["LQ", "bits_per_s"] == 3200.0
    assert t.loc["LQ", "rms_e_p[0]"] == pytest.approx(1.5e-3)
    assert t.loc["LQ", "funnel_margin"] == 0.2 and t.loc["worse", "funnel_margin"] == 0.1
    assert t.loc["LQ", "front_rate"] and not t.loc["worse", "front_rate"]  # more sent, same error


def test_rate_settings_are_validated():
    with pytest.raises(mg.ValidationError, match="t_window"):
        RR.RateSettings(T=2.0, t_window=3.0)
    with pytest.raises(mg.ValidationError, match="rates"):
        RR.RateSettings(rates=(0.1, 0.2, 0.3))
    with pytest.raises(mg.ValidationError, match="seeds"):
        RR.RateSettings(seeds=(1, 1))
    with pytest.raises(mg.ValidationError, match="hyst_margins"):
        RR.RateSettings(hyst_margins=(1.0,))
    with pytest.raises(mg.ValidationError, match="settings"):
        R.rate_study("/tmp/never_written_x", settings="quick")


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    assert main(["rate", "--out", str(f), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("memsgyro rate: error: --out")


def test_an_unwritable_out_fails_before_the_work(monkeypatch, capsys):
    ran = []
    monkeypatch.setattr(R, "run_rate_study", lambda *a, **k: ran.append(1))
    assert main(["rate", "--out", "/proc/memsgyro_rate_study", "--quick", "--no-progress"]) == 2
    assert not ran and "--out" in capsys.readouterr().err


def test_a_failure_during_the_study_leaves_nothing(tmp_path, monkeypatch):
    class Injected(Exception):
        pass

    def fail(*a, **k):
        raise Injected("a run failed")

    monkeypatch.setattr(R, "run_rate_study", fail)
    with pytest.raises(Injected):
        R.rate_study(tmp_path / "s", quick=True, progress=False)
    assert os.listdir(tmp_path) == []


# ----------------------------------------------------------------------------- the quick study, end to end
@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("rate") / "study"
    lines = []
    info = R.rate_study(out, quick=True, progress=False, log=lines.append)
    return out, info, lines


def _csv(out, stem):
    return pd.read_csv(out / "tables" / f"{stem}.csv")


@pytest.mark.slow
def test_every_output_is_written(quick):
    out, info, lines = quick
    for stem in R.RATE_FIGURES:
        for ext in ("png", "svg"):
            p = out / "figures" / f"{stem}.{ext}"
            assert p.stat().st_size > 1000, p
        assert (out / "figures" / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for stem in R.RATE_TABLES:
        assert (out / "tables" / f"{stem}.csv").stat().st_size > 0
        assert (out / "tables" / f"{stem}.md").read_text().startswith(f"# {R.RATE_TABLES[stem]}")
    man = json.loads((out / "manifest.json").read_text())
    assert set(man["files"]) == set(info["files"])
    assert man["settings"]["name"] == "quick"
    report = (out / "report.md").read_text()
    for stem in R.RATE_FIGURES:
        assert f"figures/{stem}.png" in report
    assert any(line.startswith("wrote ") for line in lines)


@pytest.mark.slow
def test_pareto_table_is_computed_from_the_channel_runs(quick):
    out, _, _ = quick
    runs = _csv(out, "channel_runs")
    runs["parameter"] = runs["parameter"].fillna("")
    again = R.pareto_table(runs)
    saved = _csv(out, "pareto")
    num = [c for c in saved.columns if saved[c].dtype.kind == "f"]
    np.testing.assert_allclose(again[num].to_numpy(float), saved[num].to_numpy(float), rtol=1e-12)
    assert list(again["label"]) == list(saved["label"])
    # every variant ran on every seed, each with its calibration run on seed + 1000
    s = RR.RATE_QUICK
    for _, g in runs.groupby("label"):
        assert sorted(g[g.role == "rate"]["noise_seed"]) == list(s.seeds)
        assert sorted(g[g.role == "calibration"]["noise_seed"]) == [x + 1000 for x in s.seeds]


@pytest.mark.slow
@pytest.mark.parametrize("label,role,seed", [("hysteresis, hyst_margin = 0.2", "rate", 1),
                                             ("LQ, level_ratio = 0.8", "calibration", 0)])
def test_channel_rows_are_the_runs(quick, label, role, seed):
    """A row of channel_runs.csv, run again with mg.simulate from its configuration: the same numbers."""
    out, _, _ = quick
    runs = _csv(out, "channel_runs")
    row = runs[(runs.label == label) & (runs.role == role) & (runs.seed == seed)].iloc[0]
    s = RR.RATE_QUICK
    base = RR.study_config(s)
    v = next(v for v in RR.channel_variants(s, base) if RR.variant_label(v) == label)
    cfg = v["cfg"].replace(noise_seed=int(row["noise_seed"]), Omega_z=float(row["Omega_z"]))
    res = mg.simulate(cfg, T=s.T, dt=s.dt, quantizer=v["quantizer"])
    tr = mg.metrics.transmission_rate(res, s.t_window)
    np.testing.assert_allclose([row["tx_per_s[0]"], row["tx_per_s[1]"]], tr, rtol=0, atol=0)
    e = res.e_p[res.window(s.t_window)]
    np.testing.assert_allclose([row["rms_e_p[0]"], row["rms_e_p[1]"]], np.sqrt((e ** 2).mean(axis=0)), rtol=1e-12)
    m = res.window(s.t_window)
    assert row["readout"] == pytest.approx(float(res.signal("Omega_z_hat")[m].mean()), rel=1e-12)
    assert row["bits_per_tx"] == RR.bits_per_transmission(cfg, v["channel"])


@pytest.mark.slow
def test_readout_and_paper_tables_come_from_the_saved_runs(quick):
    out, _, _ = quick
    s = RR.RATE_QUICK
    load = {p[:-4]: mg.SimulationResult.load(out / "runs" / p) for p in os.listdir(out / "runs")}
    const = [load[f"readout_rate_{om:g}"] for om in s.rates]
    sf = mg.metrics.scale_factor(const, t_from=s.t_window, source="readout", reference=const[0])
    tab = _csv(out, "readout").set_index("figure")
    assert tab.loc["scale factor (less the zero-rate run)", "value"] == pytest.approx(sf.scale_factor, rel=1e-12)
    assert tab.loc["nonlinearity", "value"] == pytest.approx(1e6 * sf.nonlinearity, rel=1e-9)
    nominal = load[f"readout_rate_{s.Omega_z:g}"]
    bw = mg.metrics.bandwidth(load["readout_step"], reference=nominal)
    assert tab.loc["bandwidth from the rate step", "value"] == pytest.approx(bw.bandwidth, rel=1e-12)
    # the sine's gain, by an independent fit: numpy's polyfit-free projection on sin and cos over the window
    sine = load["readout_sine"]
    m = sine.window(s.t_window)
    y = sine.signal("Omega_z_hat")[m] - nominal.signal("Omega_z_hat")[m]
    ph = s.sine_freq * (sine.t[m] - s.step_t0)
    coef = np.linalg.solve(np.array([[np.sum(a * b) for b in (np.sin(ph), np.cos(ph), 1 + 0 * ph)]
                                     for a in (np.sin(ph), np.cos(ph), 1 + 0 * ph)]),
                           [np.sum(y * a) for a in (np.sin(ph), np.cos(ph), 1 + 0 * ph)])
    gain_row = next(k for k in tab.index if k.startswith("gain at"))
    assert tab.loc[gain_row, "value"] == pytest.approx(math.hypot(coef[0], coef[1]) / s.sine_amp, rel=1e-9)
    # the filter's expectations in closed form
    wt = s.sine_freq * s.readout_tau
    assert tab.loc[gain_row, "expected"] == pytest.approx((1 + wt * wt) ** -2, rel=1e-12)
    assert tab.loc["bandwidth from the rate step", "expected"] == pytest.approx(
        math.sqrt(2 ** 0.25 - 1) / s.readout_tau, rel=1e-12)
    # the paper's study per channel
    pt = _csv(out, "paper_channels").set_index("channel")
    lq = mg.metrics.transmissions(load["paper_LQ"])
    for ch in RR.CHANNELS:
        tq = mg.metrics.transmissions(load[f"paper_{ch}"])
        assert [pt.loc[ch, "transmissions[0]"], pt.loc[ch, "transmissions[1]"]] == list(tq)
        assert pt.loc[ch, "fraction_of_lq[1]"] == pytest.approx(tq[1] / lq[1], rel=1e-12)
    assert list(pt.loc["hysteresis", ["transmissions[0]", "transmissions[1]"]]) == [652, 1139]


@pytest.mark.slow
def test_claims_are_the_tables_numbers(quick):
    out, info, _ = quick
    report = (out / "report.md").read_text()
    man = json.loads((out / "manifest.json").read_text())
    assert [c["verdict"] for c in man["claims"]] == [c["verdict"] for c in info["claims"]]
    for c in info["claims"]:
        assert f"| {c['claim']} | **{c['verdict']}** | {c['evidence']} |" in report
    pt = _csv(out, "paper_channels").set_index("channel")
    hyst = next(c for c in info["claims"] if c["claim"].startswith("The hysteresis LQ (default margin)"))
    assert (f"{int(pt.loc['hysteresis', 'transmissions[0]'])} / {int(pt.loc['hysteresis', 'transmissions[1]'])} "
            f"against the LQ's {int(pt.loc['LQ', 'transmissions[0]'])} / {int(pt.loc['LQ', 'transmissions[1]'])}"
            in hyst["evidence"])
    assert hyst["verdict"] == "supported"
    pa = _csv(out, "pareto")
    lq = pa[pa.label == "LQ, level_ratio = 0.9"].iloc[0]
    none = pa[pa.label == "none"].iloc[0]
    bits = next(c for c in info["claims"] if "bits per second" in c["claim"])
    assert f"({100 * lq.bits_per_s / none.bits_per_s:.1f} %)" in bits["evidence"]


@pytest.mark.slow
def test_a_second_run_without_force_is_refused(quick, capsys):
    out, _, _ = quick
    before = sorted(os.listdir(out))
    assert main(["rate", "--out", str(out), "--quick", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("memsgyro rate: error: --out") and "--force" in err and err.count("\n") == 0
    assert sorted(os.listdir(out)) == before


def test_docs_rate_report_shows_committed_figures():
    """docs/rate_report.md is a full run's report: every figure it shows is committed under docs/figures/."""
    import re
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    text = (docs / "rate_report.md").read_text(encoding="utf-8")
    refs = re.findall(r"\]\((figures/[^)]+\.png)\)", text)
    assert {f"figures/{s}.png" for s in R.RATE_FIGURES} == set(refs)
    for ref in refs:
        assert (docs / ref).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", ref
    assert "(full study)" in text
