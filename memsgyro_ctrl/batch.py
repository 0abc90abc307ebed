"""Batches in the fast engine: B scenarios of one structure in one compiled call.

A batch is a list of configurations that share the loop's structure (controller,
estimator, quantizer, mode, and the number of estimator nodes) but may differ in every
parameter and initial state. :func:`simulate_batch` packs them into one parameter matrix
and runs them in one call of the structure's compiled diagram (:func:`memsgyro_ctrl.compile`:
its ``run_batch`` or ``run_batch_metrics``), the scenarios spread over threads.

Two ways to record:

- ``record="full"``: every signal of every scenario, as one
  :class:`~memsgyro_ctrl.SimulationResult` each, identical to what :func:`simulate` returns
  for that configuration (``B x T/dt`` samples of every state and signal: fine for tens of scenarios);
- ``record="metrics"``: only the figures of merit, accumulated inside the compiled loop
  (transmissions, steady std and max of ``e_p``, funnel margin, peak ``|u|``, status): a few
  numbers a scenario, so that B = 1000 needs kilobytes, not gigabytes.

A scenario that fails (leaves the funnel, turns non-finite, diverges) never aborts the
batch: its status, time, axis and value are recorded in its row, and its metrics cover the
run up to that point.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from types import SimpleNamespace

import control as ct
import numpy as np

from . import metrics as _metrics
from .closed_loop import structure_label
from .compiler import CompiledDiagram
from .compiler import compile as compile_diagram
from .errors import ValidationError
from .params import Config
from .simulate import (
    _discretisation,
    _raise_or_stop,
    check_run_arguments,
    describe_failure,
    limits_by_name,
    make_result,
    record_steps,
    structure_diagram,
)

__all__ = ["METRIC_COLUMNS", "RECORDS", "STATUS_NAMES", "BatchResult", "metrics_job", "metrics_row", "simulate_batch"]

RECORDS = ("full", "metrics")

#: Engine status codes by name, as they appear in the ``status`` column.
STATUS_NAMES = {0: "ok", 1: "funnel", 2: "nonfinite", 3: "diverged"}

#: Columns of the metrics table, in order. Per-axis figures are indexed as python-control
#: indexes signals, ``[0]`` the drive axis and ``[1]`` the sense axis (``steady_std[1]``).
METRIC_COLUMNS = (
    "status", "t_violation", "violation_axis", "violation_where", "violation_value",
    *(f"{name}[{i}]" for name in ("transmissions", "steady_std", "steady_max", "funnel_margin", "peak_u")
      for i in (0, 1)),
    "steady_points",
)

#: Full records above this many bytes are refused (use ``record="metrics"``).
FULL_RECORD_LIMIT_BYTES = 2 * 1024**3


@dataclass
class BatchResult:
    """What :func:`simulate_batch` returns.

    Attributes
    ----------
    metrics : pandas.DataFrame
        One row per scenario (index ``0 .. B-1``), columns ``METRIC_COLUMNS``: ``status``
        (``"ok"``, ``"funnel"``, ``"nonfinite"``, ``"diverged"``), ``t_violation`` (s, NaN
        when ok), ``violation_axis`` (0 drive or 1 sense for a funnel violation, -1 when the
        run did not leave the funnel),
        ``violation_where`` (the state or axis named), ``violation_value`` (zeta for the
        funnel), then the figures of merit per axis. ``steady_std``/``steady_max`` are NaN
        exactly when ``steady_points`` is 0 (the run stopped before ``t_from``).
    results : list of SimulationResult or None
        With ``record="full"``: one result per scenario, stopped at its failure if it
        failed (``result.violation`` set). ``None`` with ``record="metrics"``.
    configs : list of Config
    info : dict
        ``wall_time_s``, ``B``, ``n_steps``, the structure and the settings.
    """

    metrics: object
    results: list | None
    configs: list
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.configs)

    def __getitem__(self, b):
        """Scenario ``b``: its :class:`SimulationResult` (``record="full"`` only)."""
        if self.results is None:
            raise ValidationError("BatchResult[...]", b, "used on a batch run with record='full'",
                                  hint="This batch kept only metrics: see BatchResult.metrics.")
        return self.results[b]

    @property
    def in_funnel(self) -> np.ndarray:
        """Boolean per scenario: the run reached T with every check passed."""
        return (self.metrics["status"] == "ok").to_numpy()

    def __repr__(self) -> str:
        ok = int(self.in_funnel.sum())
        return (f"BatchResult(B={len(self)}, record={self.info.get('record')}, ok={ok}/{len(self)}, "
                f"wall={self.info.get('wall_time_s', math.nan):.3g} s)")


def _as_configs(cfgs) -> list:
    if isinstance(cfgs, Config):
        return [cfgs]
    try:
        out = list(cfgs)
    except TypeError:
        raise ValidationError("cfgs", type(cfgs).__name__, "a list of memsgyro_ctrl.Config") from None
    if not out:
        raise ValidationError("cfgs", cfgs, "a non-empty list of memsgyro_ctrl.Config")
    for k, c in enumerate(out):
        if not isinstance(c, Config):
            raise ValidationError(f"cfgs[{k}]", type(c).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    n0 = out[0].estimator.n_nodes
    for k, c in enumerate(out):
        if c.estimator.n_nodes != n0:
            raise ValidationError(
                f"cfgs[{k}].n_nodes", c.estimator.n_nodes,
                f"the same as every configuration of the batch (cfgs[0].n_nodes = {n0})",
                hint="A batch runs one structure: group configurations by n_nodes and run one batch per group.",
            )
    from .closed_loop import loop_structure

    s0 = loop_structure(out[0])
    for k, c in enumerate(out):
        if loop_structure(c) != s0:
            raise ValidationError(
                f"cfgs[{k}]", c.name, "a configuration with the blocks of cfgs[0]: the same time-varying rate "
                f"(or not), sensor stages and readout (cfgs[0]: {s0}, this one: {loop_structure(c)})",
                hint="A batch runs one structure: a rate_profile other than 'constant', noise_std_p/v > 0, adc_bits "
                     "and compute_delay, and readout each add a block. A step of rate_amp=0 runs a constant rate "
                     "on the profile's structure.")
    return out


def pack_batch(cd, cfgs, by_params: bool = False):
    """The engine's arrays of a batch: ``P`` (B x np), ``X0`` (B x nx), the limits ``lo, hi`` (B x nl).

    ``cfgs`` are configurations, or (``by_params``) parameter overrides of the diagram.
    """
    if by_params:
        P = np.ascontiguousarray(np.stack([cd.pack(p) for p in cfgs]))
        X0 = np.ascontiguousarray(np.stack([cd.x0(P[b]) for b in range(len(cfgs))]))
    else:
        P = np.ascontiguousarray(np.stack([cd.pack_config(c) for c in cfgs]))
        X0 = np.ascontiguousarray(np.stack([cd.x0(P[b], cfg=c) for b, c in enumerate(cfgs)]))
    lims = [cd.limits(P[b]) for b in range(len(cfgs))]
    idx, on = lims[0][0], lims[0][3]
    lo = np.ascontiguousarray(np.stack([lm[1] for lm in lims]).reshape(len(cfgs), -1))
    hi = np.ascontiguousarray(np.stack([lm[2] for lm in lims]).reshape(len(cfgs), -1))
    return P, X0, (idx, lo, hi, on)


def _metric_signals(cd):
    """Signal indices of the in-loop figures: transmissions of the held (else ``u_q``) signals,
    accuracy of ``e_p``, peak of ``u``; absent signals give NaN columns."""
    def fam(base):
        names = [f"{base}[{i}]" for i in range(2)]
        return [cd.signal_names.index(n) for n in names if n in cd.signal_names]
    trans = [cd.signal_names.index(h) for h in cd.hold] if cd.hold else fam("u_q")
    return (np.array(trans, np.int64), np.array(fam("e_p"), np.int64), np.array(fam("u"), np.int64))


def metrics_row(out: np.ndarray, dt: float, cd, lim, sizes) -> dict:
    """One row of the metrics table from the engine's metrics vector ``out`` (``compiler/_loops.py``)."""
    nt, na, nm, npk = sizes
    status = int(out[0])
    failed = status != 0
    axis, where = -1, ""
    if failed:
        _, where, ax, _ = describe_failure(cd, status, int(out[2]), out[3], lim)
        axis = ax if ax is not None else -1

    def pair(vals, n):
        v = list(vals[:n]) + [math.nan] * (2 - min(n, 2))
        return v[0], v[1]

    o = 6
    tr = pair(out[o:o + nt], nt)
    o += nt
    std = pair(out[o:o + na], na)
    mx = pair(out[o + na:o + 2 * na], na)
    o += 2 * na
    mg = pair(out[o:o + nm], nm)
    o += nm
    pk = pair(out[o:o + npk], npk)
    row = {
        "status": STATUS_NAMES[status],
        "t_violation": float(out[1]) * dt if failed else math.nan,
        "violation_axis": axis if status == 1 else -1,
        "violation_where": where,
        "violation_value": float(out[3]) if failed else math.nan,
        "transmissions[0]": int(tr[0]) if nt else -1, "transmissions[1]": int(tr[1]) if nt > 1 else -1,
    }
    for name, pair in (("steady_std", std), ("steady_max", mx), ("funnel_margin", mg), ("peak_u", pk)):
        row[f"{name}[0]"], row[f"{name}[1]"] = float(pair[0]), float(pair[1])
    row["steady_points"] = int(out[5])
    return row


def _row_from_result(res, t_from: float) -> dict:
    """The metrics row of a full record (the same figures, from :mod:`memsgyro_ctrl.metrics`)."""
    v = res.violation
    status = "ok" if v is None else v["kind"]
    steady = res.window(t_from)
    n_steady = int(steady.sum())
    std = _metrics.steady_std(res, t_from) if n_steady else np.full(2, math.nan)
    mx = _metrics.steady_max(res, t_from) if n_steady else np.full(2, math.nan)
    tr = _metrics.transmissions(res)
    fm = _metrics.funnel_margin(res)
    pu = np.abs(res.u).max(axis=0)
    if v is None:
        where, axis, value = "", -1, math.nan
    elif v["kind"] == "funnel":
        where, axis, value = str(v.get("where", f"zeta[{v['axis']}]")), int(v["axis"]), float(v["zeta"])
    else:
        where, axis, value = str(v.get("where", "")), -1, math.nan
    row = {"status": status, "t_violation": math.nan if v is None else float(v["t"]), "violation_axis": axis,
           "violation_where": where, "violation_value": value}
    for name, pair, kind in (("transmissions", tr, int), ("steady_std", std, float), ("steady_max", mx, float),
                             ("funnel_margin", fm, float), ("peak_u", pu, float)):
        row[f"{name}[0]"], row[f"{name}[1]"] = kind(pair[0]), kind(pair[1])
    row["steady_points"] = n_steady
    return row


def simulate_batch(cfgs, T: float = 1.0, dt: float = 1e-4, mode: str = "sampled", controller: str = "ppc",
                   estimator: str = "mlp", quantizer: str | None = "log", *, record: str = "full",
                   t_from: float | None = None, stride: int = 1, divergence_bound: float = 1e9,
                   parallel: bool = True, params=None, lanes: bool = False) -> BatchResult:
    """Run B scenarios of one structure in one compiled call of the fast engine.

    Parameters
    ----------
    cfgs : sequence of Config, or a diagram
        The scenarios. They may differ in every parameter and initial state, but must share
        ``n_nodes`` (the size of the estimator's state). Or a diagram (a
        ``control.InterconnectedSystem`` of kernel blocks, or a compiled one) whose scenarios are
        ``params``.
    params : sequence of dict, optional
        With a diagram: one parameter override per scenario, by name, as ``simulate(sys,
        params=...)`` takes it (default one scenario, the diagram's own parameters).
    T, dt, mode, controller, estimator, quantizer
        As for :func:`memsgyro_ctrl.simulate` with ``engine="fast"``; one structure for all.
    record : {"full", "metrics"}
        ``"full"``: every signal of every scenario (``BatchResult.results``);
        ``"metrics"``: only the figures of merit, computed inside the compiled loop.
    t_from : float, optional
        Start of the steady-state window of ``steady_std``/``steady_max`` (s, ``0 <= t_from <= T``);
        default ``min(0.5, T/2)``.
    stride : int
        ``record="full"``: keep every ``stride``-th sample (the metrics of the table then
        use those samples, as :mod:`memsgyro_ctrl.metrics` would). Must be 1 with ``"metrics"``.
    divergence_bound : float
        A state of larger magnitude counts as divergence.
    parallel : bool
        Spread the scenarios over numba's threads (``numba.set_num_threads`` sets how many);
        ``False`` runs them one after the other in this thread (useful inside a process pool).
        A batch of one scenario always runs in this thread.
    lanes : bool
        With ``record="metrics"``: run the scenarios in the lane-wise engine, ``LANES`` (32) at a
        time with SIMD across them (``compiler/_lanes.py``; compiled once per structure, on first
        use, which takes about 40 s, then cached on disk). Its figures are the scalar
        engine's to rounding (its ``exp`` and ``log`` are within 1 ulp of the C library's); a
        scenario that a block's lane form does not cover (the basis on centres other than the
        even diagonal grid, more than ``GRID_LANES`` nodes, or Gaussians so narrow beside their
        spacing that the grid sum's single walk does not hold, ``kernels.estimators.grid_walk_ok``:
        for 10 nodes a width below 1.32 times their spacing) runs in the scalar engine.
        ``info["lanes"]`` says how many ran lane-wise.

    Returns
    -------
    BatchResult
        ``.metrics`` (a pandas table, one row per scenario) and, for ``record="full"``,
        ``.results`` (one :class:`SimulationResult` per scenario, the same arrays as
        :func:`simulate` gives for that configuration).

    Raises
    ------
    ValidationError
        For a bad argument, configurations of different ``n_nodes``, or a full record that
        would need more than 2 GiB (use ``record="metrics"``).

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> cfg = mg.presets.paper()
    >>> cfgs = [cfg.replace(level_ratio=d) for d in (0.8, 0.9)]
    >>> out = mg.simulate_batch(cfgs, T=0.05, dt=1e-4, record="metrics", t_from=0.02)
    >>> list(out.metrics["status"])
    ['ok', 'ok']
    """
    b = _prepare(cfgs, T, dt, mode, controller, estimator, quantizer, record, t_from, stride, divergence_bound,
                 parallel, params, lanes)
    if record == "metrics":
        job = _MetricsJob(**b.job)
        job.run()
        return job.finish()
    j = b.job  # the arguments as _prepare normalised them (dt and the bound floats, t_from's default)
    cd, cfgs, P, X0, uext, info, sampled = b.cd, j["cfgs"], j["P"], j["X0"], j["uext"], j["info"], b.sampled
    dt, n_steps, divergence_bound, t_from = j["dt"], j["n_steps"], j["bound"], j["t_from"]
    idx, lo, hi, on = j["lim"]
    B, (c, e, q) = len(cfgs), b.label

    mod = cd.module
    t0 = _time.perf_counter()
    m = len(record_steps(n_steps, stride))
    need = B * (m + 1) * (cd.nx + cd.ny) * 8
    if need > FULL_RECORD_LIMIT_BYTES:
        raise ValidationError(
            "record", record, f"'metrics' for this batch: a full record of B = {B} scenarios of {m} samples "
            f"needs {need / 1024**3:.1f} GiB (the limit is {FULL_RECORD_LIMIT_BYTES / 1024**3:.0f} GiB)",
            hint="Pass record='metrics' (figures of merit computed in the loop) or a larger stride.",
        )
    out_x = np.zeros((B, m + 1, cd.nx))
    out_y = np.zeros((B, m + 1, cd.ny))
    out_info = np.zeros((B, 6))
    if parallel and B > 1:
        mod.run_batch(X0, P, uext, 0.0, dt, n_steps, int(stride), divergence_bound, sampled, idx, lo, hi, on,
                      out_x, out_y, out_info)
    else:
        for b in range(B):
            mod.run_one(X0[b], P[b], uext, 0.0, dt, n_steps, int(stride), divergence_bound, sampled, idx, lo[b], hi[b],
                        on, out_x[b], out_y[b], out_info[b])
    wall = _time.perf_counter() - t0
    info["wall_time_s"] = wall
    results, rows = [], []
    disc = _discretisation(mode, dt, cd.hold)
    for b, cfg in enumerate(cfgs):
        status, k_fail, rec = int(out_info[b, 0]), int(out_info[b, 1]), int(out_info[b, 5])
        steps = record_steps(n_steps, int(stride), k_fail if status else None)
        res = make_result(cd, steps * dt, out_x[b, :rec].copy(), out_y[b, :rec].copy(), cfg, (c, e, q), "fast", mode,
                          dt)
        res.info.update({"wall_time_s": wall / B, "divergence_bound": divergence_bound, "discretisation": disc,
                         "batch_index": b, "structure_key": cd.key,
                         "limits": limits_by_name(cd, (idx, lo[b], hi[b], on))})
        if status != 0:
            kind, where, axis, bounds = describe_failure(cd, status, int(out_info[b, 2]), out_info[b, 3],
                                                         (idx, lo[b], hi[b], on))
            res = _raise_or_stop(res, kind, rec - 1, where, out_info[b, 3], "stop",
                                 ctx=f"(engine='fast', mode='{mode}', dt={dt:g}, batch scenario {b})",
                                 axis=axis, bounds=bounds, bound=divergence_bound)
        results.append(res)
        rows.append(_row_from_result(res, t_from))
    return BatchResult(metrics=_table(rows), results=results, configs=cfgs, info=info)


@dataclass
class _MetricsJob:
    """A batch with ``record="metrics"`` in three parts: packed (the constructor's arguments, from
    :func:`simulate_batch`), :meth:`run` (the compiled calls alone, which release the GIL: a thread
    can run them while Python packs the next batch, as :func:`memsgyro_ctrl.monte_carlo` does),
    :meth:`finish` (the table)."""

    cd: object
    cfgs: list
    X0: np.ndarray
    P: np.ndarray
    lim: tuple
    uext: np.ndarray
    dt: float
    n_steps: int
    t_from: float
    bound: float
    sampled: bool
    parallel: bool
    lanes: bool
    info: dict
    out: np.ndarray = field(init=False)

    def __post_init__(self):
        cd = self.cd
        self.signals = _metric_signals(cd)
        trans, acc, peak = self.signals
        self.sizes = (trans.size, acc.size, self.lim[0].size, peak.size)
        self.out = np.zeros((self.P.shape[0], 6 + self.sizes[0] + 2 * self.sizes[1] + self.sizes[2] + self.sizes[3]))
        self.lane_rows = np.zeros(0, np.int64)
        if self.lanes:
            from .compiler import lane_module

            lane_module(cd)  # compiled or loaded here, in the caller's thread
            self.lane_rows = np.flatnonzero(cd.lanes_accept(self.P))

    def run(self) -> None:
        """The compiled calls: the figures of merit of every scenario into ``out``."""
        cd, X0, P, out = self.cd, self.X0, self.P, self.out
        idx, lo, hi, on = self.lim
        trans, acc, peak = self.signals
        B = P.shape[0]
        t0 = _time.perf_counter()
        scalar = np.arange(B)
        self.info["lanes"] = 0
        if self.lane_rows.size:
            scalar = np.setdiff1d(scalar, self.lane_rows)
            _run_lanes(cd, self.lane_rows, X0, P, self.uext, self.dt, self.n_steps, self.t_from, self.bound,
                       self.sampled, self.lim, self.signals, out, self.parallel)
            self.info["lanes"] = int(self.lane_rows.size)
        mod = cd.module
        args = (self.uext, 0.0, self.dt, self.n_steps, self.t_from, self.bound, self.sampled, idx)
        if self.parallel and scalar.size > 1:  # one scenario: no threads to start
            sub = np.zeros((scalar.size, out.shape[1]))
            mod.run_batch_metrics(X0[scalar], P[scalar], *args, lo[scalar], hi[scalar], on, trans, acc, peak, sub)
            out[scalar] = sub
        else:
            for b in scalar:
                mod.run_metrics(X0[b], P[b], *args, lo[b], hi[b], on, trans, acc, peak, out[b])
        self.info["wall_time_s"] = _time.perf_counter() - t0

    def finish(self) -> BatchResult:
        idx, lo, hi, on = self.lim
        rows = [metrics_row(self.out[b], self.dt, self.cd, (idx, lo[b], hi[b], on), self.sizes)
                for b in range(self.P.shape[0])]
        return BatchResult(metrics=_table(rows), results=None, configs=self.cfgs, info=self.info)


def _prepare(cfgs, T, dt, mode, controller, estimator, quantizer, record, t_from, stride, divergence_bound, parallel,
             params, lanes):
    """:func:`simulate_batch`'s arguments checked and its scenarios packed: what a run needs."""
    diagram = None
    if isinstance(cfgs, (ct.InterconnectedSystem, CompiledDiagram)):
        diagram = cfgs if isinstance(cfgs, CompiledDiagram) else compile_diagram(cfgs)
        scenarios = [{}] if params is None else list(params)
        if not scenarios or not all(isinstance(p_, dict) for p_ in scenarios):
            raise ValidationError("params", params, "a non-empty list of dicts, one parameter override per scenario")
        cfgs = [None] * len(scenarios)
        controller = estimator = quantizer = None
    elif params is not None:
        raise ValidationError("params", params, "None with a list of configurations (change them with cfg.replace)")
    else:
        cfgs = _as_configs(cfgs)
    if record not in RECORDS:
        raise ValidationError("record", record, f"one of {list(RECORDS)}")
    named = ("ppc", "mlp", "log") if diagram is not None else (controller, estimator, quantizer)
    quantizer_, T, dt, n_steps, divergence_bound = check_run_arguments(mode, *named, T, dt, divergence_bound)
    if diagram is None:
        quantizer = quantizer_
    if t_from is None:
        t_from = min(0.5, T / 2)
    try:
        t_from = float(t_from)
    except (TypeError, ValueError):
        raise ValidationError("t_from", t_from, f"a number in [0, T = {T:g}]") from None
    if not (0.0 <= t_from <= T):
        raise ValidationError("t_from", t_from, f"a number in [0, T = {T:g}]")
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValidationError("stride", stride, "a whole number >= 1")
    if record == "metrics" and stride != 1:
        raise ValidationError("stride", stride, "1 with record='metrics' (the in-loop metrics use every sample)")
    if not isinstance(parallel, (bool, np.bool_)):
        raise ValidationError("parallel", parallel, "True or False")
    if not isinstance(lanes, (bool, np.bool_)):
        raise ValidationError("lanes", lanes, "True or False")
    if lanes and record != "metrics":
        raise ValidationError("lanes", lanes, "False with record='full' (the lane-wise engine keeps the "
                              "figures of merit only)", hint="Pass record='metrics' with lanes=True.")

    B = len(cfgs)
    if diagram is None:
        cd = structure_diagram(cfgs[0], controller, estimator, quantizer)
        P, X0, lim = pack_batch(cd, cfgs)
    else:
        cd = diagram
        if mode == "sampled" and not cd.hold:
            raise ValidationError("mode", mode, "'continuous' for a diagram without held signals (no u_q)")
        P, X0, lim = pack_batch(cd, scenarios, by_params=True)
    sampled = mode == "sampled"
    uext = np.zeros(cd.ninputs)
    c, e, q = structure_label(controller, estimator, quantizer)
    info = {"B": B, "n_steps": n_steps, "dt": dt, "T": T, "mode": mode, "controller": c,
            "estimator": e, "quantizer": q, "record": record, "t_from": t_from,
            "parallel": bool(parallel), "structure_key": cd.key}
    job = {"cd": cd, "cfgs": cfgs, "X0": X0, "P": P, "lim": lim, "uext": uext, "dt": dt, "n_steps": n_steps,
           "t_from": t_from, "bound": divergence_bound, "sampled": sampled, "parallel": bool(parallel),
           "lanes": bool(lanes), "info": info}
    return SimpleNamespace(cd=cd, job=job, sampled=sampled, label=(c, e, q))


def metrics_job(cfgs, T: float = 1.0, dt: float = 1e-4, mode: str = "sampled", controller: str = "ppc",
                estimator: str = "mlp", quantizer: str | None = "log", *, t_from: float | None = None,
                divergence_bound: float = 1e9, parallel: bool = True, params=None, lanes: bool = False) -> _MetricsJob:
    """The batch ``simulate_batch(cfgs, ..., record="metrics")`` would run, its arguments checked and
    its scenarios packed, but not run (the arguments as :func:`simulate_batch` takes them).

    ``job.run()`` makes the compiled calls, which hold no lock of Python's, so that another thread
    can pack the next batch meanwhile; ``job.finish()`` then gives the :class:`BatchResult`.
    :func:`memsgyro_ctrl.monte_carlo` runs its chunks so.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> from memsgyro_ctrl.batch import metrics_job
    >>> job = metrics_job([mg.presets.paper()], T=0.02, t_from=0.01)
    >>> job.run()
    >>> list(job.finish().metrics["status"])
    ['ok']
    """
    b = _prepare(cfgs, T, dt, mode, controller, estimator, quantizer, "metrics", t_from, 1, divergence_bound, parallel,
                 params, lanes)
    return _MetricsJob(**b.job)


def _run_lanes(cd, rows, X0, P, uext, dt, n_steps, t_from, bound, sampled, lim, signals, out, parallel):
    """The scenarios ``rows`` in the lane-wise engine, their figures into those rows of ``out``."""
    from .compiler import lane_module
    from .compiler._lanes import LANES

    lm = lane_module(cd)
    idx, lo, hi, on = lim
    trans, acc, peak = signals
    Xs, Ps = np.ascontiguousarray(X0[rows]), np.ascontiguousarray(P[rows])
    los, his = np.ascontiguousarray(lo[rows]), np.ascontiguousarray(hi[rows])
    sub = np.zeros((rows.size, out.shape[1]))
    if parallel and rows.size > LANES:
        lm.run_batch_lanes_metrics(Xs, Ps, uext, 0.0, dt, n_steps, t_from, bound, sampled, idx, los, his, on,
                                   trans, acc, peak, sub)
    else:
        for g in range(0, rows.size, LANES):
            s = slice(g, g + LANES)
            lm.run_lanes_metrics(Xs[s], Ps[s], uext, 0.0, dt, n_steps, t_from, bound, sampled, idx, los[s], his[s],
                                 on, trans, acc, peak, sub[s])
    out[rows] = sub


def _table(rows):
    import pandas as pd

    return pd.DataFrame(rows, columns=list(METRIC_COLUMNS))
