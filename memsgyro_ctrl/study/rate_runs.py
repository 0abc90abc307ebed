"""The simulations of the rate study (``memsgyro rate``): the readout and the actuator channels.

Three groups of runs, all on the fast engine's sampled mode:

- **readout**: the paper's loop with the rate readout, a rate profile and seeded measurement noise
  (:data:`RateSettings` ``noise_std_p``, ``noise_std_v``), at constant rates (scale factor, zero-rate
  output), a rate step, a sinusoidal rate, and one long run for the Allan deviation;
- **channels**: the same loop with each actuator channel (no quantizer, the uniform quantizer, the
  LQ at several level ratios, the hysteresis LQ at several margins, the event-triggered sender at
  several thresholds), every variant on the same noise seeds, each run beside a zero-rate run of
  the same variant on an independent seed (its calibration);
- **paper**: the paper's 1 s study with exact measurements for each channel at its defaults.

Every structure (channel x sensor stages x readout) is one batch of :func:`memsgyro_ctrl.simulate_batch`,
split into chunks so that the full records stay small. The channel runs are reduced to one row of
figures each as they finish (:func:`channel_row`); the readout and paper runs are kept, reduced to
the signals the study reads (:func:`compact`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import metrics, presets
from ..batch import simulate_batch
from ..errors import ValidationError
from ..result import SimulationResult

__all__ = ["CHANNELS", "RATE_FULL", "RATE_QUICK", "RateSettings", "RateStudy", "bits_per_transmission",
           "channel_row", "channel_variants", "compact", "lq_levels", "run_rate_study", "study_config"]

#: The channels, in the order of the tables: name -> (``quantizer=``, its swept parameter or None).
CHANNELS = {
    "none": (None, None),
    "uniform": ("uniform", "uq_step"),
    "LQ": ("log", "level_ratio"),
    "hysteresis": ("hysteresis", "hyst_margin"),
    "event": ("event", "event_threshold"),
}

#: Bits of one sample of the channel without a quantizer: a single-precision float.
FLOAT_BITS = 32
#: Offset of the calibration runs' noise seeds from the rate runs' (independent streams).
CALIBRATION_SEED_OFFSET = 1000


def _positive(owner, name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not (math.isfinite(v) and v > 0):
        raise ValidationError(f"{owner}.{name}", v, "a finite number > 0")
    return float(v)


def _values(owner, name, v, check, allow_empty=False):
    try:
        out = tuple(v)
    except TypeError:
        raise ValidationError(f"{owner}.{name}", v, "a tuple of numbers") from None
    if not out and not allow_empty:
        raise ValidationError(f"{owner}.{name}", v, "a non-empty tuple of numbers")
    for x in out:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) or not check(x):
            raise ValidationError(f"{owner}.{name}", v, "a tuple of numbers in the allowed range")
    return tuple(float(x) for x in out)


@dataclass(frozen=True)
class RateSettings:
    """What the rate study runs.

    Parameters
    ----------
    T, dt : float
        Length and sample interval of the channel runs (s).
    t_window : float
        Start of the evaluation window ``[t_window, T]`` (s) of every figure of a run: the readout's
        mean, the transmissions per second, the tracking error. It lies after the readout has settled
        (the filter's inputs start at ``readout_t_on`` = 0.5 s; four sections of ``readout_tau``).
    readout_tau : float
        The readout filter's time constant (s); bandwidth ``0.435/readout_tau`` rad/s.
    noise_std_p, noise_std_v : float
        Measurement noise on ``x_p`` and ``x_v`` (both axes; ``docs/rate.md``), > 0.
    seeds : tuple of int
        Noise seeds of every channel variant (the same for all); the calibration runs use
        ``seed + 1000``.
    Omega_z : float
        The rate of the channel runs and of the readout's constant and profile runs (nondimensional).
    rates : tuple of float
        Constant rates of the scale-factor runs (0 among them: the zero-rate output).
    T_profile, step_t0, step_amp, sine_amp, sine_freq : float
        The profile runs: length, the step's time and height, the sine's amplitude and frequency (rad/s).
    T_allan : float
        Length of the Allan-deviation run (recorded every ``stride`` samples).
    stride : int
        Record every ``stride``-th sample of the readout runs (the channel runs record every sample).
    level_ratios, uq_steps, hyst_margins, event_thresholds : tuple of float
        The variants of the LQ, the uniform quantizer, the hysteresis LQ and the event sender.
    T_paper : float
        Length of the paper's study with exact measurements (1 s).
    chunk : int
        Scenarios per call of the compiled batch (bounds the memory of the full records).
    name : str
        ``"full"`` or ``"quick"``.
    """

    T: float = 8.0
    dt: float = 1e-4
    t_window: float = 5.0
    readout_tau: float = 0.5
    noise_std_p: float = 1e-5
    noise_std_v: float = 1e-4
    seeds: tuple = (0, 1, 2, 3)
    Omega_z: float = 0.1
    rates: tuple = (0.0, 0.05, 0.1, 0.15, 0.2)
    T_profile: float = 24.0
    step_t0: float = 4.0
    step_amp: float = 0.05
    sine_amp: float = 0.05
    sine_freq: float = 0.4
    T_allan: float = 200.0
    stride: int = 10
    level_ratios: tuple = (0.6, 0.7, 0.8, 0.9, 0.95)
    uq_steps: tuple = (0.25, 0.5, 1.0)
    hyst_margins: tuple = (0.1, 0.2, 0.4, 0.7, 0.95)
    event_thresholds: tuple = (0.02, 0.05, 0.1, 0.2, 0.5)
    T_paper: float = 1.0
    chunk: int = 4
    name: str = "full"

    def __post_init__(self):
        o = "RateSettings"
        for k in ("T", "dt", "readout_tau", "noise_std_p", "noise_std_v", "Omega_z", "T_profile", "step_t0",
                  "step_amp", "sine_amp", "sine_freq", "T_allan", "T_paper"):
            object.__setattr__(self, k, _positive(o, k, getattr(self, k)))
        if not (isinstance(self.t_window, (int, float)) and 0.5 < self.t_window < self.T):
            raise ValidationError(f"{o}.t_window", self.t_window, f"in (0.5, T) = (0.5, {self.T:g}) s")
        if not self.step_t0 < self.t_window < self.T_profile:
            raise ValidationError(f"{o}.step_t0", self.step_t0, "before t_window, and t_window before T_profile")
        if not self.t_window < self.T_allan:
            raise ValidationError(f"{o}.T_allan", self.T_allan, f"> t_window = {self.t_window:g} s")
        seeds = tuple(self.seeds)
        if not seeds or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s < 2**52
                            for s in seeds) or len(set(seeds)) != len(seeds):
            raise ValidationError(f"{o}.seeds", self.seeds, "distinct whole numbers in [0, 2**52)")
        object.__setattr__(self, "seeds", tuple(int(s) for s in seeds))
        rates = _values(o, "rates", self.rates, math.isfinite)
        if 0.0 not in rates or len(set(rates)) < 3:
            raise ValidationError(f"{o}.rates", self.rates, "at least three distinct rates, 0 among them")
        object.__setattr__(self, "rates", rates)
        object.__setattr__(self, "level_ratios", _values(o, "level_ratios", self.level_ratios, lambda x: 0 < x < 1))
        object.__setattr__(self, "uq_steps", _values(o, "uq_steps", self.uq_steps, lambda x: x > 0))
        object.__setattr__(self, "hyst_margins", _values(o, "hyst_margins", self.hyst_margins, lambda x: 0 <= x < 1))
        object.__setattr__(self, "event_thresholds", _values(o, "event_thresholds", self.event_thresholds,
                                                             lambda x: x >= 0))
        for k in ("stride", "chunk"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValidationError(f"{o}.{k}", v, "a whole number >= 1")


#: The full study.
RATE_FULL = RateSettings()
#: A smaller study for tests and quick looks: shorter runs, a faster readout, two seeds, fewer variants.
RATE_QUICK = RateSettings(T=4.0, t_window=2.5, readout_tau=0.25, seeds=(0, 1), rates=(0.0, 0.1, 0.2),
                          T_profile=10.0, step_t0=2.0, sine_freq=0.8, T_allan=30.0, level_ratios=(0.8, 0.9),
                          uq_steps=(0.5,), hyst_margins=(0.2, 0.7), event_thresholds=(0.05, 0.2), name="quick")


# ----------------------------------------------------------------------------- configurations
def study_config(settings: RateSettings):
    """The study's loop: the runnable preset with the readout, a rate profile block (a step of
    height 0 is a constant rate on the same structure) and seeded measurement noise."""
    return presets.paper().replace(readout=True, readout_tau=settings.readout_tau, rate_profile="step",
                                   rate_amp=0.0, rate_t0=settings.step_t0, Omega_z=settings.Omega_z,
                                   noise_std_p=settings.noise_std_p, noise_std_v=settings.noise_std_v,
                                   name=f"rate study ({settings.name})")


def lq_levels(cfg, level_ratio: float) -> int:
    """N of the LQ with ratio ``level_ratio`` whose top level reaches the preset's ``u_N``: every LQ
    of the study covers the same range ``[u_min, u_N]``."""
    u_min, top = cfg.quantizer.u_min[0], cfg.quantizer.top_level[0]
    return 1 + math.ceil(math.log(top / u_min) / -math.log(level_ratio) - 1e-9)


def bits_per_transmission(cfg, channel: str) -> int:
    """Bits of one transmitted value of a channel, for ``|u|`` up to the preset's top level ``u_N``.

    A quantized value is a magnitude index (the M levels and 0: ``ceil(log2(M + 1))`` bits) and a
    sign bit. The LQ, the hysteresis LQ and the event sender send levels of (5), M = N (``levels``);
    the uniform quantizer M = ``ceil(u_N / uq_step)`` (it is unbounded in the toolbox; the range is
    the LQ's, so that the words compare); no quantizer sends a 32-bit float.
    """
    if channel == "none":
        return FLOAT_BITS
    if channel == "uniform":
        m = math.ceil(cfg.quantizer.top_level[0] / cfg.quantizer.uq_step[0] - 1e-9)
    else:
        m = cfg.quantizer.levels
    return math.ceil(math.log2(m + 1)) + 1


def channel_variants(settings: RateSettings, base) -> list[dict]:
    """Every variant of the channel comparison: ``{channel, quantizer, parameter, value, default, cfg}``."""
    defaults = base.quantizer
    out = [{"channel": "none", "quantizer": None, "parameter": "", "value": math.nan, "default": True, "cfg": base}]
    for s in settings.uq_steps:
        out.append({"channel": "uniform", "quantizer": "uniform", "parameter": "uq_step", "value": s,
                    "default": s == defaults.uq_step[0], "cfg": base.replace(uq_step=s)})
    for d in settings.level_ratios:
        out.append({"channel": "LQ", "quantizer": "log", "parameter": "level_ratio", "value": d,
                    "default": d == defaults.level_ratio[0], "cfg": base.replace(level_ratio=d, levels=lq_levels(base, d))})
    for m in settings.hyst_margins:
        out.append({"channel": "hysteresis", "quantizer": "hysteresis", "parameter": "hyst_margin", "value": m,
                    "default": m == defaults.hyst_margin[0], "cfg": base.replace(hyst_margin=m)})
    for e in settings.event_thresholds:
        out.append({"channel": "event", "quantizer": "event", "parameter": "event_threshold", "value": e,
                    "default": e == defaults.event_threshold[0], "cfg": base.replace(event_threshold=e)})
    return out


# ----------------------------------------------------------------------------- reductions
#: The signals a kept run is reduced to (those the study's figures and tables read).
KEPT = ("u", "u_q", "e_p", "rho", "x_p", "x_v", "Omega_z", "Omega_z_hat")


def compact(res: SimulationResult) -> SimulationResult:
    """The run reduced to the signals the study reads (:data:`KEPT` that it has), as a result of its own."""
    sig = {}
    for name in KEPT:
        if res.has(name):
            sig[name] = res.signal(name)
    out = SimulationResult.from_signals(res.t, sig, config=res.config, dt=res.dt, controller=res.controller,
                                        estimator=res.estimator, quantizer=res.quantizer, mode=res.mode,
                                        engine=res.engine, violation=res.violation)
    out.info.update({k: v for k, v in res.info.items() if isinstance(v, (int, float, str))})
    return out


def tracking_rms(res, t_from: float) -> np.ndarray:
    """RMS of ``e_p`` over ``t >= t_from``, per axis."""
    m = res.window(t_from)
    return np.sqrt(np.mean(res.e_p[m] ** 2, axis=0))


def channel_row(res, t_window: float) -> dict:
    """The figures of one channel run over the window ``[t_window, T]``: transmissions per second per
    axis, the readout's mean, the tracking RMS per axis, the funnel margin over the whole run."""
    row = {"completed": bool(res.completed)}
    if res.completed:
        tr = metrics.transmission_rate(res, t_window)
        rms = tracking_rms(res, t_window)
        ro = metrics.rate_output(res, t_window, source="readout")
    else:
        tr = rms = np.full(2, math.nan)
        ro = math.nan
    fm = metrics.funnel_margin(res)
    for i in range(2):
        row[f"tx_per_s[{i}]"] = float(tr[i])
        row[f"rms_e_p[{i}]"] = float(rms[i])
        row[f"funnel_margin[{i}]"] = float(fm[i])
    row["readout"] = float(ro)
    return row


# ----------------------------------------------------------------------------- the study
@dataclass
class RateStudy:
    """The runs of the rate study.

    Attributes
    ----------
    settings : RateSettings
    cfg : Config
        The study's loop (:func:`study_config`).
    readout : dict of str to SimulationResult
        The readout runs, reduced (:func:`compact`): ``rate_{Omega}`` (constant rates), ``step``,
        ``sine``, ``allan``.
    channel_runs : pandas.DataFrame
        One row per channel run: the variant, its seed and role (``"rate"`` at ``Omega_z``,
        ``"calibration"`` at 0 on seed + 1000) and :func:`channel_row`'s figures.
    paper : dict of str to SimulationResult
        The paper's study (exact measurements) for each channel at its defaults, reduced.
    bits : dict of str to int
        Bits per transmission of each variant's label.
    wall_times : dict
    """

    settings: RateSettings
    cfg: object
    readout: dict = field(default_factory=dict)
    channel_runs: pd.DataFrame | None = None
    paper: dict = field(default_factory=dict)
    wall_times: dict = field(default_factory=dict)


def variant_label(v: dict) -> str:
    """``LQ, level_ratio = 0.9`` ... (``none`` alone)."""
    return v["channel"] if not v["parameter"] else f"{v['channel']}, {v['parameter']} = {v['value']:g}"


def _chunks(items, n):
    for k in range(0, len(items), n):
        yield items[k:k + n]


def _batch(cfgs, settings, T, quantizer, stride=1):
    return simulate_batch(cfgs, T=T, dt=settings.dt, mode="sampled", quantizer=quantizer, stride=stride).results


def readout_steps(settings: RateSettings) -> list:
    """The readout runs: ``(name, cfg changes, T, stride)``."""
    s = settings
    steps = [(f"rate_{om:g}", {"Omega_z": om}, s.T_profile, s.stride) for om in s.rates]
    if s.Omega_z not in s.rates:
        steps.append((f"rate_{s.Omega_z:g}", {"Omega_z": s.Omega_z}, s.T_profile, s.stride))
    steps.append(("step", {"rate_amp": s.step_amp}, s.T_profile, s.stride))
    steps.append(("sine", {"rate_profile": "sine", "rate_amp": s.sine_amp, "rate_freq": s.sine_freq},
                  s.T_profile, s.stride))
    steps.append(("allan", {}, s.T_allan, s.stride))
    return steps


def n_progress_steps(settings: RateSettings) -> int:
    """Steps of the progress bar: the run groups (below) and the outputs (figures, tables, report)."""
    base = study_config(settings)
    n_var = len(channel_variants(settings, base))
    return 2 + n_var + len(CHANNELS)


def run_rate_study(settings: RateSettings = RATE_FULL, progress=None) -> RateStudy:
    """Run every simulation of the rate study (see the module's docstring).

    ``progress(description)`` is called after each group of runs.
    """
    if not isinstance(settings, RateSettings):
        raise ValidationError("settings", type(settings).__name__, "a RateSettings (study.RATE_FULL or RATE_QUICK)")
    tick = progress or (lambda desc: None)
    s = settings
    base = study_config(s)
    study = RateStudy(settings=s, cfg=base)
    seed0 = s.seeds[0]
    # -- the readout: one batch on the LQ's structure (the profile's kind and height are parameters)
    t0 = time.perf_counter()
    steps = readout_steps(s)
    short = [st for st in steps if st[2] == s.T_profile]
    cfgs = [base.replace(noise_seed=seed0, **ch) for _, ch, _, _ in short]
    for (name, _, _, _), res in zip(short, _batch(cfgs, s, s.T_profile, "log", stride=s.stride)):
        study.readout[name] = compact(res)
    tick("readout: constant rates, step, sine")
    for name, ch, T, stride in steps:
        if T != s.T_profile:
            study.readout[name] = compact(_batch([base.replace(noise_seed=seed0, **ch)], s, T, "log", stride)[0])
    tick("readout: the Allan-deviation run")
    study.wall_times["readout_s"] = time.perf_counter() - t0
    # -- the channels: every variant on every seed, with its calibration run
    t0 = time.perf_counter()
    rows = []
    for v in channel_variants(s, base):
        scen = [(seed, "rate", v["cfg"].replace(noise_seed=seed)) for seed in s.seeds]
        scen += [(seed, "calibration", v["cfg"].replace(noise_seed=seed + CALIBRATION_SEED_OFFSET, Omega_z=0.0))
                 for seed in s.seeds]
        for part in _chunks(scen, s.chunk):
            for (seed, role, c), res in zip(part, _batch([c for _, _, c in part], s, s.T, v["quantizer"])):
                row = {"channel": v["channel"], "parameter": v["parameter"], "value": v["value"],
                       "default": v["default"], "label": variant_label(v), "seed": seed, "role": role,
                       "noise_seed": c.sensor.noise_seed, "Omega_z": c.plant.Omega_z,
                       "bits_per_tx": bits_per_transmission(c, v["channel"])}
                row.update(channel_row(res, s.t_window))
                rows.append(row)
                del res
        tick(f"channel {variant_label(v)}")
    study.channel_runs = pd.DataFrame(rows)
    study.wall_times["channels_s"] = time.perf_counter() - t0
    # -- the paper's study, exact measurements, each channel at its defaults
    t0 = time.perf_counter()
    paper = presets.paper()
    for name, (q, _) in CHANNELS.items():
        res = simulate_batch([paper], T=s.T_paper, dt=s.dt, mode="sampled", quantizer=q).results[0]
        study.paper[name] = compact(res)
        tick(f"the paper's study, {name}")
    study.wall_times["paper_s"] = time.perf_counter() - t0
    return study
