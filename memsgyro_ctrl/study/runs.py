"""The simulations of the paper's Section V, run on the fast engine.

:func:`run_study` makes every run the figures and tables of the study need and returns them
in a :class:`Study`. Every run goes through :func:`memsgyro_ctrl.simulate` with
``on_violation="stop"``: a run that leaves the funnel is kept up to that point (its
``violation`` says where), and the tables and the report say so instead of failing.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import presets
from ..errors import ValidationError
from ..simulate import SimulationResult, simulate
from .timing import TIMING_METHOD, update_times

__all__ = ["FULL", "QUICK", "Study", "StudySettings", "run_study", "study_steps"]


@dataclass(frozen=True)
class StudySettings:
    """What the study runs.

    Parameters
    ----------
    T, dt : float
        Final time and sample interval of every run (the paper: 1 s at 1e-4 s, 10,000 samples).
    t_steady : float
        Start of the steady-state window of the accuracy figures (std, max).
    node_counts : tuple of int
        Numbers of nodes of Table 3.
    main_mode : {"sampled", "continuous"}
        Fast-engine mode of Figs 3-7, Table 3 and the audit (Table 2 uses both).
    timing_iters, timing_repeats : int
        Basis evaluations per timed loop (a loop has ``max(2000, timing_iters / n)`` updates,
        so every loop takes about the same time) and number of timed loops of Table 3
        (see :mod:`.timing`).
    name : str
        ``"full"`` or ``"quick"`` (written into the outputs).
    """

    T: float = 1.0
    dt: float = 1e-4
    t_steady: float = 0.5
    node_counts: tuple = (5, 10, 20, 50, 100, 200)
    main_mode: str = "sampled"
    timing_iters: int = 1_000_000
    timing_repeats: int = 9
    name: str = "full"

    def __post_init__(self):
        for k in ("T", "dt"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValidationError(f"StudySettings.{k}", v, "a finite number > 0")
        if not (0 <= self.t_steady < self.T):
            raise ValidationError("StudySettings.t_steady", self.t_steady, f"in [0, T) = [0, {self.T:g})")
        if self.main_mode not in ("sampled", "continuous"):
            raise ValidationError("StudySettings.main_mode", self.main_mode, "'sampled' or 'continuous'")
        nc = tuple(self.node_counts)
        if not nc or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 for n in nc):
            raise ValidationError("StudySettings.node_counts", self.node_counts, "a non-empty tuple of whole numbers >= 1")
        object.__setattr__(self, "node_counts", tuple(int(n) for n in nc))
        for k in ("timing_iters", "timing_repeats"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValidationError(f"StudySettings.{k}", v, "a whole number >= 1")

    @property
    def n_samples(self) -> int:
        """Samples the actuator holds in a run (Table 2's data size without the LQ)."""
        return round(self.T / self.dt)

    @property
    def timing_method(self) -> str:
        return TIMING_METHOD.format(n_iter=self.timing_iters, repeats=self.timing_repeats)


#: The full study: the paper's horizon and every node count of Table 3.
FULL = StudySettings()
#: A smaller study for tests: 0.3 s, three node counts, shorter timing loops.
QUICK = StudySettings(T=0.3, t_steady=0.15, node_counts=(5, 10, 20), timing_iters=200_000, timing_repeats=3,
                      name="quick")


@dataclass
class Study:
    """The runs of the study and the measured estimator timings.

    Attributes
    ----------
    settings : StudySettings
    cfg : Config
        The runnable preset (:func:`memsgyro_ctrl.presets.paper`).
    printed : Config
        Table 1 as printed (:func:`memsgyro_ctrl.presets.paper_as_printed`).
    runs : dict of str to SimulationResult
        Every run by name (see :func:`study_steps` for the names).
    audit_labels : dict of str to str
        Audit run name -> a label for tables and figures.
    timing : pandas.DataFrame
        Columns ``estimator, nodes, update_time_ns, weights_time_ns``.
    wall_times : dict
        Seconds spent on the simulations and on the timing.
    """

    settings: StudySettings
    cfg: object
    printed: object
    runs: dict = field(default_factory=dict)
    audit_labels: dict = field(default_factory=dict)
    timing: pd.DataFrame | None = None
    wall_times: dict = field(default_factory=dict)

    def run(self, name: str) -> SimulationResult:
        if name not in self.runs:
            raise ValidationError("name", name, f"one of {sorted(self.runs)}")
        return self.runs[name]


def _audit_configs(printed):
    """Table 1 as printed, and printed with each single deviation of the runnable preset."""
    out = {"printed": ("Table 1 as printed", printed)}
    for key, (value, _why) in presets.PAPER_DEVIATIONS.items():
        label = f"printed, only {key} = {value if not isinstance(value, tuple) else value[0]:g}"
        out[f"printed_only_{key}"] = (label, printed.replace(**{key: value}))
    return out


def study_steps(settings: StudySettings):
    """The list of ``(run name, description, simulate keywords)`` of the study, in order.

    The names: ``proposed_{mode}`` and ``nolq_{mode}`` (Table 2, both modes; the main mode's
    proposed run is Figs 3-6), ``backstepping`` (Fig. 7), ``mlp_n{n}`` / ``rbf_n{n}``
    (Table 3), ``audit_*`` (the parameter audit; ``audit_printed_{mode}`` in both modes).
    """
    cfg, printed = presets.paper(), presets.paper_as_printed()
    mm = settings.main_mode
    steps = []
    for mode in ("sampled", "continuous"):
        steps.append((f"proposed_{mode}", f"proposed scheme, LQ, {mode}", {"cfg": cfg, "mode": mode}))
        steps.append((f"nolq_{mode}", f"proposed scheme without LQ, {mode}", {"cfg": cfg, "mode": mode, "quantizer": None}))
    steps.append(("backstepping", "backstepping, same gains, no LQ", {"cfg": cfg, "mode": mm, "controller": "backstepping",
                                                                            "quantizer": None}))
    for n in settings.node_counts:
        c = cfg.replace(n_nodes=n)
        for est in ("mlp", "rbf"):
            steps.append((f"{est}_n{n}", f"{est.upper()} with {n} nodes", {"cfg": c, "mode": mm, "estimator": est}))
    for key, (label, c) in _audit_configs(printed).items():
        steps.append((f"audit_{key}", label, {"cfg": c, "mode": mm}))
    other = "continuous" if mm == "sampled" else "sampled"
    steps.append((f"audit_printed_{other}", f"Table 1 as printed, {other}", {"cfg": printed, "mode": other}))
    return steps


def run_study(settings: StudySettings = FULL, progress=None) -> Study:
    """Run every simulation and timing of the study.

    Parameters
    ----------
    settings : StudySettings
        :data:`FULL` (default) or :data:`QUICK`, or your own.
    progress : callable, optional
        Called as ``progress(description)`` after each step (e.g. a tqdm bar's update).

    Returns
    -------
    Study
    """
    if not isinstance(settings, StudySettings):
        raise ValidationError("settings", type(settings).__name__, "a StudySettings (study.FULL or study.QUICK)")
    tick = progress or (lambda desc: None)
    study = Study(settings=settings, cfg=presets.paper(), printed=presets.paper_as_printed())
    study.audit_labels = {f"audit_{k}": lab for k, (lab, _c) in _audit_configs(study.printed).items()}
    other = "continuous" if settings.main_mode == "sampled" else "sampled"
    study.audit_labels[f"audit_printed_{other}"] = f"Table 1 as printed ({other})"
    t0 = time.perf_counter()
    for name, desc, kw in study_steps(settings):
        study.runs[name] = simulate(kw.pop("cfg"), T=settings.T, dt=settings.dt, on_violation="stop", **kw)
        tick(desc)
    study.wall_times["simulations_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = []
    cfg = study.cfg
    kw = {"width": cfg.estimator.width, "Gamma": cfg.estimator.Gamma[0], "kappa": cfg.estimator.kappa[0],
              "repeats": settings.timing_repeats}
    for n in settings.node_counts:
        kw["n_iter"] = max(2000, settings.timing_iters // n)
        times = update_times(n, **kw)
        for est, label in (("mlp", "MLP"), ("rbf", "RBFNN")):
            rows.append({"estimator": label, "nodes": n, "update_time_ns": 1e9 * times[(est, "update")],
                         "weights_time_ns": 1e9 * times[(est, "weights")]})
        tick(f"timing of the estimator updates, n = {n}")
    study.timing = pd.DataFrame(rows)
    study.wall_times["timing_s"] = time.perf_counter() - t0
    return study


def replace_settings(settings: StudySettings, **changes) -> StudySettings:
    """A copy of ``settings`` with ``changes`` (validated)."""
    return dataclasses.replace(settings, **changes)
