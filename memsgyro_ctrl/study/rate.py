"""The rate study (``memsgyro rate``): the readout against the true rate, and the actuator channels.

:func:`rate_study` runs :func:`~memsgyro_ctrl.study.rate_runs.run_rate_study`, builds the tables
(every number from :mod:`memsgyro_ctrl.metrics` on the runs), checks each claim against them, draws
the figures and writes it all into one directory, as ``memsgyro reproduce`` does::

    DIR/report.md          the report: every figure and table, each claim with its verdict
    DIR/figures/*.png|svg  the figures
    DIR/tables/*.csv|md    the tables; channel_runs.csv has one row per channel run
    DIR/runs/*.npz         the readout runs and the paper's study per channel (reduced to the
                           signals the study reads; SimulationResult.load)
    DIR/manifest.json      what was written, the settings, the claims

Examples
--------
>>> from memsgyro_ctrl.study import rate
>>> rate.RATE_QUICK.T, rate.RATE_QUICK.seeds
(4.0, (0, 1))
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pandas as pd
from scipy import signal as sps

from .. import _io, metrics, plotting
from ..blocks.rate import READOUT_BANDWIDTH_TAU, READOUT_ORDER
from ..errors import ValidationError
from ._output import (
    check_out,
    claims_markdown,
    log_outcome,
    progress_bar,
    publish,
    write_manifest,
    write_tables,
)
from .rate_runs import (
    CALIBRATION_SEED_OFFSET,
    CHANNELS,
    FLOAT_BITS,
    RATE_FULL,
    RATE_QUICK,
    RateSettings,
    RateStudy,
    n_progress_steps,
    run_rate_study,
)
from .tables import to_markdown

__all__ = ["CHANNELS", "RATE_FIGURES", "RATE_FULL", "RATE_QUICK", "RATE_TABLES", "RateSettings", "RateStudy", "filter_response",
           "make_rate_tables", "rate_claims", "rate_study", "run_rate_study", "sine_response"]

#: File stem -> caption.
RATE_FIGURES = {
    "readout_profiles": "The readout against the true rate: constant, step, sinusoid",
    "scale_factor": "Scale factor and nonlinearity of the readout",
    "allan_deviation": "Allan deviation of the readout",
    "channels_pareto": "Transmissions and bits per second against the rate error and the tracking errors",
    "paper_channels": "The paper's study with exact measurements: u and what each channel sends",
}

#: Table stem -> title.
RATE_TABLES = {
    "readout": "The readout's figures of merit",
    "scale_factor": "Constant rates: the readout, less the zero-rate run",
    "allan": "Allan deviation of the readout",
    "pareto": "The actuator channels: what each sends and the errors it leaves (means over the seeds)",
    "channel_runs": "Every channel run (rate runs and their zero-rate calibration runs)",
    "paper_channels": "The paper's study (1 s, exact measurements) with each channel at its defaults",
}


# ----------------------------------------------------------------------------- the filter's expectations
def filter_response(t, rate_change, tau: float) -> np.ndarray:
    """The readout filter ``1/(1 + tau s)^4`` driven by ``rate_change(t)`` from rest (``scipy.signal.lsim``)."""
    t = np.asarray(t, float)
    den = np.poly1d([tau, 1.0]) ** READOUT_ORDER
    _, y, _ = sps.lsim((np.array([1.0]), den.coeffs), np.asarray(rate_change, float), t - t[0])
    return y


def filter_rise_time(tau: float) -> float:
    """10 % to 90 % rise time of the filter's step response (s)."""
    t = np.linspace(0.0, 20.0 * tau, 20001)
    s = filter_response(t, np.ones_like(t), tau)
    return float(t[np.argmax(s >= 0.9)] - t[np.argmax(s >= 0.1)])


def sine_response(res, reference, t_from: float) -> tuple:
    """Amplitude ratio and phase (deg) of the readout's response to the configured sinusoidal rate.

    The readout of ``res`` less that of ``reference`` (the same loop at the constant rate, same seed)
    over ``t >= t_from`` is fitted by least squares to ``a sin(w (t - t0)) + b cos(w (t - t0)) + c``.
    """
    r = res.config.rate
    m = res.window(t_from)
    if reference.n != res.n or not np.allclose(reference.t, res.t):
        raise ValidationError("reference", "a run on other sample times", "a run on the same sample times")
    y = res.signal("Omega_z_hat")[m] - reference.signal("Omega_z_hat")[m]
    ph = r.freq * (res.t[m] - r.t0)
    A = np.stack([np.sin(ph), np.cos(ph), np.ones_like(ph)], axis=1)
    (a, b, _c), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(math.hypot(a, b) / r.amp), float(math.degrees(math.atan2(b, a)))


def filter_gain_phase(freq: float, tau: float) -> tuple:
    """``|H(j w)|`` and its phase (deg) for ``H = 1/(1 + tau s)^4``."""
    wt = freq * tau
    return float((1.0 + wt * wt) ** (-READOUT_ORDER / 2)), float(-READOUT_ORDER * math.degrees(math.atan(wt)))


# ----------------------------------------------------------------------------- tables
def _const_runs(study: RateStudy) -> dict:
    return {om: study.readout[f"rate_{om:g}"] for om in study.settings.rates}


def readout_analysis(study: RateStudy) -> dict:
    """Every figure of the readout section, from the readout runs."""
    s = study.settings
    w = s.t_window
    const = _const_runs(study)
    zero = const[0.0]
    nominal = study.readout[f"rate_{s.Omega_z:g}"]
    sf = metrics.scale_factor(list(const.values()), t_from=w, source="readout", reference=zero)
    bw = metrics.bandwidth(study.readout["step"], reference=nominal)
    gain, phase = sine_response(study.readout["sine"], nominal, w)
    g_f, p_f = filter_gain_phase(s.sine_freq, s.readout_tau)
    ad = metrics.allan_deviation(study.readout["allan"], t_from=w)
    out = {
        "sf": sf, "bw": bw, "gain": gain, "phase": phase, "filter_gain": g_f, "filter_phase": p_f,
        "filter_bandwidth": READOUT_BANDWIDTH_TAU / s.readout_tau, "filter_rise": filter_rise_time(s.readout_tau),
        "allan": ad, "bias": metrics.zero_rate_output(zero, w, source="readout"),
        "resolution": metrics.resolution(nominal, w), "resolution_rel": metrics.resolution(nominal, w, reference=zero),
        "nominal_error": metrics.rate_output(nominal, w, source="readout", reference=zero) - s.Omega_z,
    }
    return out


def readout_table(study: RateStudy, ra: dict) -> pd.DataFrame:
    s = study.settings
    rows = [
        ("scale factor (less the zero-rate run)", ra["sf"].scale_factor, 1.0, "", "scale_factor(rate runs, reference=zero)"),
        ("nonlinearity", 1e6 * ra["sf"].nonlinearity, math.nan, "ppm of full scale", "largest residual / full scale"),
        ("zero-rate output (bias)", ra["bias"], math.nan, "nondim. rate", "zero_rate_output(rate 0 run)"),
        (f"error at Omega_z = {s.Omega_z:g}, less the zero-rate run", ra["nominal_error"], 0.0, "nondim. rate",
         "rate_output(reference=zero) - Omega_z"),
        (f"resolution at Omega_z = {s.Omega_z:g} (std of the readout)", ra["resolution"], math.nan, "nondim. rate",
         "resolution(run)"),
        ("resolution, less the zero-rate run", ra["resolution_rel"], math.nan, "nondim. rate", "resolution(run, reference=zero)"),
        ("bandwidth from the rate step", ra["bw"].bandwidth, ra["filter_bandwidth"], "rad/s",
         "bandwidth(step run, reference=constant run); expected: the filter's 0.435/tau"),
        ("rise time (10-90 %) of the step", ra["bw"].rise_time, ra["filter_rise"], "s",
         "expected: the filter's step response"),
        (f"gain at the sine's {s.sine_freq:g} rad/s", ra["gain"], ra["filter_gain"], "",
         "least-squares sine fit of (sine run - constant run); expected |1/(1 + j w tau)^4|"),
        (f"phase at the sine's {s.sine_freq:g} rad/s", ra["phase"], ra["filter_phase"], "deg",
         "expected -4 atan(w tau)"),
        ("Allan deviation: peak", float(ra["allan"].adev.max()), math.nan, "nondim. rate",
         f"at tau = {float(ra['allan'].taus[int(np.argmax(ra['allan'].adev))]):.3g} s"),
        ("Allan deviation: at the longest tau", float(ra["allan"].adev[-1]), math.nan, "nondim. rate",
         f"tau = {float(ra['allan'].taus[-1]):.3g} s"),
    ]
    return pd.DataFrame(rows, columns=["figure", "value", "expected", "unit", "how"])


def scale_factor_table(study: RateStudy, ra: dict) -> pd.DataFrame:
    sf = ra["sf"]
    w = study.settings.t_window
    rows = []
    for (om, res), cal, resid in zip(_const_runs(study).items(), sf.outputs, sf.residuals):
        rows.append({"Omega_z": om, "readout": metrics.rate_output(res, w, source="readout"),
                     "readout_less_zero_rate": float(cal), "error": float(cal) - om, "residual": float(resid)})
    return pd.DataFrame(rows)


def allan_table(ra: dict) -> pd.DataFrame:
    a = ra["allan"]
    return pd.DataFrame({"tau_s": a.taus, "adev": a.adev, "adev_error": a.adev_error, "n": a.n})


def _front_flags(x, y):
    flags = np.zeros(len(x), bool)
    ok = np.isfinite(x) & np.isfinite(y)
    idx = np.nonzero(ok)[0]
    flags[idx[plotting._front(np.asarray(x)[ok], np.asarray(y)[ok])]] = True
    return flags


def pareto_table(channel_runs: pd.DataFrame) -> pd.DataFrame:
    """One row per channel variant from the per-run rows: means over the seeds' rate runs, the rate
    error after the zero-rate calibration (RMS over the seeds), the funnel over every run, the fronts."""
    rows = []
    for label, g in channel_runs.groupby("label", sort=False):
        rate = g[g["role"] == "rate"].sort_values("seed")
        cal = g[g["role"] == "calibration"].sort_values("seed")
        if list(rate["seed"]) != list(cal["seed"]):
            raise ValidationError("channel_runs", label, "a calibration run for every rate run")
        err = rate["readout"].to_numpy() - cal["readout"].to_numpy() - rate["Omega_z"].to_numpy()
        raw = rate["readout"].to_numpy() - rate["Omega_z"].to_numpy()
        first = g.iloc[0]
        tx = [float(rate[f"tx_per_s[{i}]"].mean()) for i in range(2)]
        row = {"channel": first["channel"], "parameter": first["parameter"], "value": first["value"],
               "default": bool(first["default"]), "label": label, "bits_per_tx": int(first["bits_per_tx"]),
               "tx_per_s[0]": tx[0], "tx_per_s[1]": tx[1], "tx_per_s": tx[0] + tx[1],
               "bits_per_s": (tx[0] + tx[1]) * int(first["bits_per_tx"]),
               "rate_error": float(np.sqrt(np.mean(err ** 2))), "rate_error_mean": float(np.mean(err)),
               "rate_error_se": float(np.std(err, ddof=1) / math.sqrt(err.size)) if err.size > 1 else math.nan,
               "rate_error_uncalibrated": float(np.sqrt(np.mean(raw ** 2))),
               "rms_e_p[0]": float(rate["rms_e_p[0]"].mean()), "rms_e_p[1]": float(rate["rms_e_p[1]"].mean()),
               "funnel_margin": float(np.nanmin(g[["funnel_margin[0]", "funnel_margin[1]"]].to_numpy())),
               "all_in_funnel": bool(g["completed"].all()), "seeds": len(rate)}
        rows.append(row)
    df = pd.DataFrame(rows)
    for col, yc in (("front_rate", "rate_error"), ("front_drive", "rms_e_p[0]"), ("front_sense", "rms_e_p[1]")):
        df[col] = _front_flags(df["tx_per_s"].to_numpy(float), df[yc].to_numpy(float))
    return df


def paper_table(study: RateStudy) -> pd.DataFrame:
    """The paper's study (exact measurements) per channel: transmissions, against the LQ's, funnel, accuracy."""
    lq = metrics.transmissions(study.paper["LQ"])
    rows = []
    for name, res in study.paper.items():
        tq = metrics.transmissions(res)
        fm = metrics.funnel_margin(res)
        sd = metrics.steady_std(res, 0.5) if res.completed else np.full(2, math.nan)
        row = {"channel": name, "completed": bool(res.completed)}
        for i in range(2):
            row[f"transmissions[{i}]"] = int(tq[i])
            row[f"fraction_of_lq[{i}]"] = float(tq[i] / lq[i])
        for i in range(2):
            row[f"funnel_margin[{i}]"] = float(fm[i])
        for i in range(2):
            row[f"steady_std[{i}]"] = float(sd[i])
        rows.append(row)
    return pd.DataFrame(rows)


def make_rate_tables(study: RateStudy) -> dict:
    """Every table of the study, stem -> DataFrame (``readout`` carries the analysis in ``attrs``)."""
    ra = readout_analysis(study)
    tabs = {"readout": readout_table(study, ra), "scale_factor": scale_factor_table(study, ra),
            "allan": allan_table(ra), "pareto": pareto_table(study.channel_runs),
            "channel_runs": study.channel_runs.copy(), "paper_channels": paper_table(study)}
    tabs["readout"].attrs["analysis"] = ra
    return tabs


# ----------------------------------------------------------------------------- claims
def _verdict(full: bool, part: bool) -> str:
    return "supported" if full else ("partly supported" if part else "not supported")


def _row(tab, label):
    r = tab[tab["label"] == label]
    if r.empty:
        raise ValidationError("label", label, f"one of {list(tab['label'])}")
    return r.iloc[0]


def _axes_pair(a, b, fmt="{:.0f}"):
    return f"{fmt.format(a)} / {fmt.format(b)}"


def rate_claims(study: RateStudy, tabs: dict) -> list[dict]:
    """Each claim of the report with its verdict and the numbers behind it (all from ``tabs``)."""
    s = study.settings
    ra = tabs["readout"].attrs["analysis"]
    out = []
    # 1. constant rates
    sf = ra["sf"]
    dev = abs(sf.scale_factor - 1.0)
    out.append({"claim": "The readout recovers constant rates: scale factor within 1 % of 1 and nonlinearity below "
                         "0.5 % of full scale, after the zero-rate output.",
                "verdict": _verdict(dev <= 0.01 and sf.nonlinearity <= 5e-3, dev <= 0.05 and sf.nonlinearity <= 0.02),
                "evidence": f"rates {', '.join(f'{r:g}' for r in s.rates)} (noise seed {s.seeds[0]}, averaged over "
                            f"t >= {s.t_window:g} s): scale factor {sf.scale_factor:.5f}, nonlinearity "
                            f"{1e6 * sf.nonlinearity:.0f} ppm, zero-rate output {ra['bias']:.3e}."})
    # 2. step
    bw, fb = ra["bw"].bandwidth, ra["filter_bandwidth"]
    rel = abs(bw / fb - 1.0) if math.isfinite(bw) else math.inf
    out.append({"claim": "The readout follows a rate step with the bandwidth of its filter, 0.435/tau (within 10 %).",
                "verdict": _verdict(rel <= 0.10, rel <= 0.25),
                "evidence": f"step of {s.step_amp:g} at t = {s.step_t0:g} s, tau = {s.readout_tau:g} s: bandwidth "
                            f"{bw:.4g} rad/s against the filter's {fb:.4g} rad/s ({100 * (bw / fb - 1):+.1f} %); rise "
                            f"time {ra['bw'].rise_time:.3g} s against {ra['filter_rise']:.3g} s."})
    # 3. sine
    dg = ra["gain"] / ra["filter_gain"] - 1.0
    dp = ra["phase"] - ra["filter_phase"]
    out.append({"claim": "The readout follows a sinusoidal rate as its filter does (gain within 5 %, phase within 5 deg).",
                "verdict": _verdict(abs(dg) <= 0.05 and abs(dp) <= 5.0, abs(dg) <= 0.15 and abs(dp) <= 15.0),
                "evidence": f"{s.sine_amp:g} sin({s.sine_freq:g} (t - {s.step_t0:g})): gain {ra['gain']:.4f} against "
                            f"{ra['filter_gain']:.4f} ({100 * dg:+.1f} %), phase {ra['phase']:.1f} deg against "
                            f"{ra['filter_phase']:.1f} deg ({dp:+.1f} deg)."})
    # 4. Allan
    ad = ra["allan"]
    k = int(np.argmax(ad.adev))
    peak, last = float(ad.adev[k]), float(ad.adev[-1])
    out.append({"claim": "Averaging the readout longer makes it more precise: beyond its peak the Allan deviation falls, "
                         "at the longest averaging time to less than half the peak.",
                "verdict": _verdict(last < 0.5 * peak and k < ad.adev.size - 1, last < peak),
                "evidence": f"{s.T_allan:g} s run from t = {s.t_window:g} s: peak {peak:.3g} at tau = "
                            f"{float(ad.taus[k]):.3g} s, {last:.3g} at tau = {float(ad.taus[-1]):.3g} s "
                            f"({last / peak:.2f} of the peak)."})
    # 5, 6. the paper's study with exact measurements
    pt = tabs["paper_channels"].set_index("channel")
    for name, what in (("hysteresis", "The hysteresis LQ (default margin)"), ("event", ("The event-triggered sender "
                                                                                        "(default threshold)"))):
        r = pt.loc[name]
        half = bool(r["fraction_of_lq[0]"] <= 0.5 and r["fraction_of_lq[1]"] <= 0.5)
        inside = bool(r["completed"] and min(r["funnel_margin[0]"], r["funnel_margin[1]"]) > 0)
        out.append({"claim": f"{what} keeps the paper's study (1 s, exact measurements) in the funnel and sends at most "
                             "half the LQ's transmissions on each axis.",
                    "verdict": _verdict(half and inside, inside and (r["fraction_of_lq[0]"] < 1 and
                                                                      r["fraction_of_lq[1]"] < 1)),
                    "evidence": f"transmissions (drive / sense) {int(r['transmissions[0]'])} / "
                                f"{int(r['transmissions[1]'])} against the LQ's {int(pt.loc['LQ', 'transmissions[0]'])} / "
                                f"{int(pt.loc['LQ', 'transmissions[1]'])} ({100 * r['fraction_of_lq[0]']:.0f} % / "
                                f"{100 * r['fraction_of_lq[1]']:.0f} %); funnel margin {r['funnel_margin[0]']:.3f} / "
                                f"{r['funnel_margin[1]']:.3f}; steady std of e_p {r['steady_std[0]']:.3g} / "
                                f"{r['steady_std[1]']:.3g} against {pt.loc['LQ', 'steady_std[0]']:.3g} / "
                                f"{pt.loc['LQ', 'steady_std[1]']:.3g}."})
    # 7. the channels with noise: the funnel
    pa = tabs["pareto"]
    runs = tabs["channel_runs"]
    n_out = int((~runs["completed"]).sum())
    out.append({"claim": "With measurement noise every channel variant keeps the tracking error inside the funnel.",
                "verdict": _verdict(n_out == 0, n_out < len(runs) / 2),
                "evidence": f"{len(runs)} runs ({len(pa)} variants x {len(s.seeds)} seeds x rate and calibration, "
                            f"noise std {s.noise_std_p:g} on x_p, {s.noise_std_v:g} on x_v): {n_out} leave the funnel; "
                            f"smallest margin {float(pa['funnel_margin'].min()):.3f}."})
    # 8. with noise: hysteresis and event against the LQ
    lq = pa[(pa["channel"] == "LQ") & pa["default"]].iloc[0]
    for ch in ("hysteresis", "event"):
        d = pa[(pa["channel"] == ch) & pa["default"]].iloc[0]
        f0, f1 = d["tx_per_s[0]"] / lq["tx_per_s[0]"], d["tx_per_s[1]"] / lq["tx_per_s[1]"]
        best = pa[pa["channel"] == ch].sort_values("tx_per_s").iloc[0]
        out.append({"claim": f"With measurement noise the {ch} channel (default) still sends at most half the LQ's "
                             "transmissions on each axis.",
                    "verdict": _verdict(f0 <= 0.5 and f1 <= 0.5, f0 < 1 and f1 < 1),
                    "evidence": f"transmissions per second (drive / sense) {_axes_pair(d['tx_per_s[0]'], d['tx_per_s[1]'])} "
                                f"against the LQ's {_axes_pair(lq['tx_per_s[0]'], lq['tx_per_s[1]'])} "
                                f"({100 * f0:.0f} % / {100 * f1:.0f} %); rate error {d['rate_error']:.2e} against "
                                f"{lq['rate_error']:.2e}. Its sparsest variant ({best['label']}) sends "
                                f"{_axes_pair(best['tx_per_s[0]'], best['tx_per_s[1]'])} with rate error "
                                f"{best['rate_error']:.2e}."})
    # 9. what the memory costs in rate accuracy
    parts, ok, near = [], True, True
    for ch in ("hysteresis", "event"):
        d = pa[(pa["channel"] == ch) & pa["default"]].iloc[0]
        se = math.hypot(d["rate_error_se"], lq["rate_error_se"])
        fewer = bool(d["tx_per_s[0]"] < lq["tx_per_s[0]"] and d["tx_per_s[1]"] < lq["tx_per_s[1]"])
        within = bool(d["rate_error"] <= lq["rate_error"] + 2 * se)
        ok &= fewer and within
        near &= fewer and d["rate_error"] <= 2 * lq["rate_error"] + 2 * se
        parts.append(f"{d['label']}: {d['tx_per_s']:.0f} transmissions/s against the LQ's {lq['tx_per_s']:.0f}, rate "
                     f"error {d['rate_error']:.2e} against {lq['rate_error']:.2e} (standard error of the difference "
                     f"over the seeds {se:.1e})")
    front = ", ".join(pa.loc[pa["front_rate"], "label"])
    out.append({"claim": "At their defaults the channels with memory send fewer values than the LQ on each axis at no "
                         "cost in rate accuracy (rate error within two standard errors of the LQ's).",
                "verdict": _verdict(ok, near),
                "evidence": "; ".join(parts) + f". The Pareto front of transmissions against rate error: {front}."})
    # 10. bits
    none = pa[pa["channel"] == "none"].iloc[0]
    ratio = lq["bits_per_s"] / none["bits_per_s"]
    lowest = pa.sort_values("bits_per_s").iloc[0]
    out.append({"claim": "The LQ needs less than a quarter of the bits per second of an unquantized 32-bit channel.",
                "verdict": _verdict(ratio < 0.25, ratio < 1.0),
                "evidence": f"LQ ({lq['label']}, {int(lq['bits_per_tx'])} bits a value): {lq['bits_per_s']:.4g} bit/s "
                            f"against {none['bits_per_s']:.4g} bit/s ({100 * ratio:.1f} %); the fewest: "
                            f"{lowest['label']}, {lowest['bits_per_s']:.4g} bit/s."})
    return out


# ----------------------------------------------------------------------------- figures
def make_rate_figures(study: RateStudy, tabs: dict, fig_dir: str, progress=None) -> dict:
    """Draw every figure into ``fig_dir`` (PNG and SVG); stem -> paths."""
    s = study.settings
    ra = tabs["readout"].attrs["analysis"]
    nominal = study.readout[f"rate_{s.Omega_z:g}"]
    runs = {f"constant rate {s.Omega_z:g}": nominal,
            f"rate step of {s.step_amp:g} at t = {s.step_t0:g} s": study.readout["step"],
            f"sinusoidal rate, {s.sine_amp:g} sin({s.sine_freq:g} (t - {s.step_t0:g}))": study.readout["sine"]}
    predicted = {}
    for label, res in list(runs.items())[1:]:
        change = res.signal("Omega_z") - s.Omega_z
        predicted[label] = nominal.signal("Omega_z_hat") + filter_response(res.t, change, s.readout_tau)
    tag = f"(noise {s.noise_std_p:g} / {s.noise_std_v:g}, tau = {s.readout_tau:g} s, seed {s.seeds[0]})"
    figs = {
        "readout_profiles": plotting.rate_readout(runs, predicted, t_from=0.5 * s.step_t0, settled=s.t_window,
                                                  title=f"The rate readout against the true rate {tag}"),
        "scale_factor": plotting.scale_factor_fit(ra["sf"], title=f"Constant rates {tag}",
                                                  ylabel=r"readout less the zero-rate run (nondim.)"),
        "allan_deviation": plotting.allan({f"readout at $\\Omega_z$ = {s.Omega_z:g}": ra["allan"]},
                                          title=f"{s.T_allan:g} s run {tag}"),
        "channels_pareto": plotting.channel_pareto(
            tabs["pareto"], title=f"Actuator channels, {len(s.seeds)} noise seeds each, window t >= {s.t_window:g} s"),
        "paper_channels": plotting.channel_zoom(
            {k: study.paper[k] for k in ("LQ", "hysteresis", "event")}, t0=0.5,
            title="The paper's study (exact measurements), 0.5-0.505 s"),
    }
    out = {}
    for stem, fig in figs.items():
        out[stem] = plotting.save_figure(fig, os.path.join(fig_dir, stem))
        if progress:
            progress(f"figure {stem}")
    return out


# ----------------------------------------------------------------------------- report
def _img(stem):
    return f"![{RATE_FIGURES[stem]}](figures/{stem}.png)"


def render_rate_report(study: RateStudy, tabs: dict, claim_list: list, command: str, elapsed: dict) -> str:
    """The ``report.md`` of the rate study (Markdown; figures as ``figures/<stem>.png``)."""
    s = study.settings
    ra = tabs["readout"].attrs["analysis"]
    pa = tabs["pareto"]
    L = ["# The rate study: the readout and the actuator channels\n"]
    L.append(f"Made by `{command}` ({s.name} study). The loop is `presets.paper()` with the force-rebalance readout "
             f"(`readout=True`, `readout_tau` = {s.readout_tau:g} s), a rate profile block and measurement noise of "
             f"standard deviation {s.noise_std_p:g} on `x_p` and {s.noise_std_v:g} on `x_v` (`docs/rate.md`), sampled "
             f"at dt = {s.dt:g} s (the fast engine's sampled mode). Rates are nondimensional (0.1 = 100 rad/s). Every "
             f"figure of a run is taken over its window t >= {s.t_window:g} s, after the readout has settled. Wall "
             f"time: readout runs {elapsed['readout_s']:.1f} s, channel runs {elapsed['channels_s']:.1f} s, the paper's "
             f"study {elapsed['paper_s']:.1f} s, figures {elapsed.get('figures_s', math.nan):.1f} s; in all "
             f"{elapsed['total_s']:.1f} s.\n")
    L.append("## Claims\n")
    L.append(claims_markdown(claim_list, header="| claim | verdict | numbers |"))
    L.append("\n## 1. The readout against the true rate\n")
    L.append(_img("readout_profiles"))
    L.append(f"\nRuns of {s.T_profile:g} s on noise seed {s.seeds[0]}: a constant rate {s.Omega_z:g}, a step of "
             f"{s.step_amp:g} at t = {s.step_t0:g} s and a sine of amplitude {s.sine_amp:g} at {s.sine_freq:g} rad/s "
             f"from the same time. The dotted curve is the readout's filter `1/(1 + tau s)^{READOUT_ORDER}` "
             "(`scipy.signal.lsim`) driven by the change of the true rate, added to the constant-rate run's readout: "
             "the readout follows it, so what it adds to the true rate is its filter and the wander that the "
             "constant run shows too.\n")
    L.append(_img("scale_factor"))
    L.append(f"\nScale factor {ra['sf'].scale_factor:.5f}, nonlinearity {1e6 * ra['sf'].nonlinearity:.0f} ppm of full "
             f"scale, from the constant rates {', '.join(f'{r:g}' for r in s.rates)}, each less the zero-rate run "
             f"(its output, the bias, is {ra['bias']:.3e}).\n")
    L.append(to_markdown(tabs["scale_factor"], {"Omega_z": "true rate", "readout": "readout (mean)",
                                                "readout_less_zero_rate": "less the zero-rate run", "error": "error",
                                                "residual": "residual from the line"}))
    L.append("\n" + _img("allan_deviation"))
    ad = ra["allan"]
    kp = int(np.argmax(ad.adev))
    L.append(f"\nThe overlapping Allan deviation (`allantools.oadev`) of the readout over {s.T_allan:g} s (recorded every "
             f"{s.stride} samples, from t = {s.t_window:g} s). Below the filter's time scale the readout is smooth and "
             f"the deviation rises with tau; it peaks at {float(ad.adev[kp]):.3g} at tau = {float(ad.taus[kp]):.3g} s "
             f"and falls beyond, to {float(ad.adev[-1]):.3g} at tau = {float(ad.taus[-1]):.3g} s.\n")
    L.append(to_markdown(tabs["readout"], {"figure": "figure", "value": "value", "expected": "expected", "unit": "unit",
                                           "how": "how"}))
    L.append("\n## 2. The actuator channels\n")
    L.append(_img("channels_pareto"))
    L.append(f"\nEvery variant runs {s.T:g} s on the noise seeds {', '.join(map(str, s.seeds))} at Omega_z = "
             f"{s.Omega_z:g}, and each such run beside a zero-rate run of the same variant on the seed + "
             f"{CALIBRATION_SEED_OFFSET} (its calibration, an independent noise stream). **Rate error**: the readout's "
             "mean over the window, less the calibration run's, minus the true rate; RMS over the seeds (the "
             "uncalibrated error, the readout less the true rate, is in the table). **Tracking error**: RMS of e_p "
             "over the window, mean over the seeds. **Transmissions per second**: the changes of the value the "
             "actuator holds in the window (`metrics.transmission_rate`, both axes added); without a quantizer every "
             "sample. **Bits per second**: transmissions per second times the bits of a value: a magnitude index "
             "of `ceil(log2(M + 1))` bits for the M levels and 0, and a sign bit, where the LQ, the hysteresis LQ and "
             "the event sender send levels of (5) (M = N, and every LQ of the sweep has the N that reaches the "
             f"preset's top level u_N = {study.cfg.quantizer.top_level[0]:.4g}), the uniform quantizer "
             f"M = ceil(u_N / uq_step), and no quantizer a {FLOAT_BITS}-bit float. The grey staircase is each "
             "panel's Pareto front; black edges mark the defaults.\n")
    cols = {"label": "channel", "bits_per_tx": "bits", "tx_per_s[0]": "tx/s drive", "tx_per_s[1]": "tx/s sense",
            "bits_per_s": "bit/s", "rate_error": "rate error", "rate_error_mean": "mean error",
            "rate_error_se": "std. error", "rate_error_uncalibrated": "uncalibrated", "rms_e_p[0]": "RMS e_p drive", "rms_e_p[1]": "RMS e_p sense",
            "funnel_margin": "funnel margin", "front_rate": "front (rate)", "front_sense": "front (sense)"}
    L.append(to_markdown(pa, cols))
    L.append("\n## 3. The paper's study with exact measurements\n")
    L.append(_img("paper_channels"))
    L.append("\nThe paper's 1 s study (`presets.paper()`, no readout, no noise) with each channel at its defaults, "
             "as `mg.simulate(cfg, quantizer=...)` runs it; transmissions as Table 2 counts them "
             "(`metrics.transmissions`).\n")
    L.append(to_markdown(tabs["paper_channels"]))
    L.append("\n## Files\n")
    L.append("`figures/` (PNG and SVG), `tables/` (CSV and Markdown; `channel_runs` has one row per channel run, from "
             "which `pareto` is computed), `runs/` (the readout runs and the paper's study per channel, reduced to the "
             "signals the study reads: `memsgyro_ctrl.SimulationResult.load`), `manifest.json`. The study is "
             "described in the project's `docs/rate_study.md`.\n")
    return "\n".join(L)


# ----------------------------------------------------------------------------- the command
def rate_study(out, quick: bool = False, force: bool = False, progress: bool = True,
               settings: RateSettings | None = None, command: str | None = None, log=None) -> dict:
    """Run the rate study and write its figures, tables, runs and ``report.md`` into ``out``.

    Staged and published as :func:`memsgyro_ctrl.study.reproduce` does: ``out`` must be new or empty
    unless ``force``; it holds the old study or the new one, never a mix; whether it can be written is
    checked before any run.

    Parameters
    ----------
    out : str or path
    quick : bool
        :data:`RATE_QUICK` instead of :data:`RATE_FULL`.
    force : bool
        Write into a non-empty ``out`` (the study's files are replaced, an earlier study's others
        removed, foreign files kept).
    progress : bool
        Show a progress bar (stderr).
    settings : RateSettings, optional
        Overrides ``quick``.
    command : str, optional
        The command line recorded in the report.
    log : callable, optional
        Receives the lines reporting what was written (default print).

    Returns
    -------
    dict
        ``{"out", "report", "files", "replaced", "removed", "kept", "claims", "elapsed", "tables"}``.
    """
    log = log or print
    settings = settings or (RATE_QUICK if quick else RATE_FULL)
    if not isinstance(settings, RateSettings):
        raise ValidationError("settings", type(settings).__name__, "a RateSettings")
    out, existing = check_out(out, force)
    command = command or f"memsgyro rate --out {out}{' --quick' if settings is RATE_QUICK else ''}"
    t_start = time.perf_counter()
    bar, tick = progress_bar(n_progress_steps(settings) + len(RATE_FIGURES) + 2, "memsgyro rate", progress)
    try:
        with _io.staging_directory(out) as stage:
            study = run_rate_study(settings, progress=tick)
            for sub in ("figures", "tables", "runs"):
                os.makedirs(os.path.join(stage, sub))
            tabs = make_rate_tables(study)
            write_tables(os.path.join(stage, "tables"), tabs, RATE_TABLES)
            tick("tables")
            t0 = time.perf_counter()
            make_rate_figures(study, tabs, os.path.join(stage, "figures"), progress=tick)
            t_fig = time.perf_counter() - t0
            for name, res in study.readout.items():
                res.save(os.path.join(stage, "runs", f"readout_{name}.npz"))
            for name, res in study.paper.items():
                res.save(os.path.join(stage, "runs", f"paper_{name}.npz"))
            tick("runs")
            claim_list = rate_claims(study, tabs)
            elapsed = dict(study.wall_times, figures_s=t_fig, total_s=time.perf_counter() - t_start)
            with open(os.path.join(stage, "report.md"), "w", encoding="utf-8") as fh:
                fh.write(render_rate_report(study, tabs, claim_list, command, elapsed))
            settings_dict = {k: getattr(settings, k) for k in settings.__dataclass_fields__}
            write_manifest(stage, "memsgyro_ctrl.rate_study/1", settings_dict, command, claim_list, elapsed)
            bar.close()
            moved, new_files = publish(stage, out, existing)
    finally:
        bar.close()
    elapsed["total_s"] = time.perf_counter() - t_start
    log_outcome(log, out, moved, new_files, elapsed["total_s"], [
        f"report    {os.path.join(out, 'report.md')}",
        f"figures   {os.path.join(out, 'figures')}  ({len(RATE_FIGURES)} figures, PNG and SVG)",
        f"tables    {os.path.join(out, 'tables')}  ({len(RATE_TABLES)} tables, CSV and Markdown)",
        f"runs      {os.path.join(out, 'runs')}  ({len(study.readout) + len(study.paper)} runs, .npz)"], claim_list)
    return {"out": out, "report": os.path.join(out, "report.md"), "files": sorted(new_files),
            "replaced": moved["replaced"], "removed": moved["removed"], "kept": moved["kept"], "claims": claim_list,
            "elapsed": elapsed, "tables": tabs}
