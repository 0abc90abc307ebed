"""``simulate``: one call, two engines, one result type."""

from __future__ import annotations

import json
import math
import os
import time as _time
from dataclasses import dataclass, field

import control as ct
import numpy as np

from . import engine as _eng
from .closed_loop import _check_structure, build_closed_loop, initial_state
from .errors import DivergenceError, FunnelViolation, NonFiniteStateError, SimulationError, ValidationError
from .kernels.funnel import performance
from .kernels.plant import disturbance
from .params import Config
from .signals import vec

__all__ = ["ENGINES", "MODES", "SimulationResult", "simulate"]

ENGINES = ("fast", "control")
#: Wall-time budget of ``engine="control"`` when none is given, in seconds.
DEFAULT_MAX_WALL_TIME = 600.0
MODES = ("continuous", "sampled")

#: Per-axis signals of a result (each an (n, 2) array), in the order they are saved.
AXIS_SIGNALS = (
    "x_p", "x_v", "x_pd", "x_pd_dot", "e_p", "u", "u_q", "rho", "zeta", "F", "F_hat", "z", "alpha", "abar",
    "abar_dot", "e_v", "v", "xi",
)


@dataclass
class SimulationResult:
    """Every signal of a run, by name, on the sample times ``t``.

    Per-axis signals are ``(n, 2)`` arrays (column 0 drive, column 1 sense): ``x_p, x_v,
    x_pd, x_pd_dot, e_p, u, u_q, rho, zeta, F, F_hat, z, alpha, abar, abar_dot, e_v, v, xi``.
    ``est_state`` is ``(n, 2, ne)``: W per axis (MLP, ne = 1) or the weight vectors (RBFNN).

    For the backstepping baseline ``z`` is ``z1 = e_p``, ``abar`` is the unfiltered ``alpha``,
    ``abar_dot`` is ``alpha'`` and ``rho``/``zeta`` are the funnel of the configuration
    (drawn for comparison; the baseline does not use it).

    ``violation`` is ``None`` or a dict ``{t, axis, zeta, kind}`` when the run was stopped
    early with ``on_violation="stop"``.
    """

    t: np.ndarray
    x_p: np.ndarray
    x_v: np.ndarray
    x_pd: np.ndarray
    x_pd_dot: np.ndarray
    e_p: np.ndarray
    u: np.ndarray
    u_q: np.ndarray
    rho: np.ndarray
    zeta: np.ndarray
    F: np.ndarray
    F_hat: np.ndarray
    z: np.ndarray
    alpha: np.ndarray
    abar: np.ndarray
    abar_dot: np.ndarray
    e_v: np.ndarray
    v: np.ndarray
    xi: np.ndarray
    est_state: np.ndarray
    config: Config
    controller: str = "ppc"
    estimator: str = "mlp"
    quantizer: str | None = "log"
    engine: str = "fast"
    mode: str = "continuous"
    dt: float = 1e-4
    violation: dict | None = None
    info: dict = field(default_factory=dict)

    # -- convenience -----------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.t.shape[0]

    @property
    def completed(self) -> bool:
        """True when the run reached its final time."""
        return self.violation is None

    @property
    def eps_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Funnel bounds ``(-eps_lo rho, eps_up rho)`` as two (n, 2) arrays."""
        f = self.config.funnel
        return -np.asarray(f.eps_lo) * self.rho, np.asarray(f.eps_up) * self.rho

    def window(self, t_from: float = 0.0, t_to: float = math.inf) -> np.ndarray:
        """Boolean mask of the samples with ``t_from <= t <= t_to``."""
        return (self.t >= t_from - 1e-12) & (self.t <= t_to + 1e-12)

    def plot(self, signals=None, ax=None):
        """The usual view: ``plotting.result_view`` (errors in their funnels, u and Q(u)); returns the Axes."""
        from .plotting import result_view

        return result_view(self, signals=signals, ax=ax)

    def _repr_html_(self) -> str:
        from ._repr import result_html

        return result_html(self)

    def __repr__(self) -> str:
        state = "complete" if self.completed else f"stopped at t={self.violation['t']:.4g} ({self.violation['kind']})"
        return (f"SimulationResult({self.controller}/{self.estimator}/{self.quantizer or 'none'}, engine={self.engine}"
                f", mode={self.mode}, n={self.n}, t=[{self.t[0]:.4g}, {self.t[-1]:.4g}], {state})")

    # -- conversions -----------------------------------------------------------------
    def to_timeresponse(self) -> ct.TimeResponseData:
        """The run as python-control ``TimeResponseData`` (outputs: every per-axis signal)."""
        names = [s for n in AXIS_SIGNALS for s in vec(n)]
        outputs = np.concatenate([getattr(self, n).T for n in AXIS_SIGNALS], axis=0)
        states = self.est_state.reshape(self.n, -1).T
        ne = self.est_state.shape[2]
        state_labels = [f"est{i + 1}[{j}]" for i in range(2) for j in range(ne)]
        return ct.TimeResponseData(self.t, outputs, states, None, output_labels=names, state_labels=state_labels,
                                   title=repr(self), sysname=f"{self.controller}_{self.estimator}", issiso=False)

    def to_pandas(self):
        """The run as a ``pandas.DataFrame`` indexed by ``t``, one column per signal and axis (``e_p[0]`` ...)."""
        import pandas as pd

        data = {f"{n}[{i}]": getattr(self, n)[:, i] for n in AXIS_SIGNALS for i in range(2)}
        return pd.DataFrame(data, index=pd.Index(self.t, name="t"))

    # -- files ---------------------------------------------------------------------------
    def save(self, path, overwrite: bool = False) -> str:
        """Write the run as a compressed ``.npz`` (arrays plus JSON metadata; no pickle).

        Refuses to replace an existing file unless ``overwrite=True``.
        """
        path = os.fspath(path)
        if not path.endswith(".npz"):
            path += ".npz"
        if os.path.exists(path) and not overwrite:
            raise FileExistsError(f"{path} exists; pass overwrite=True to replace it.")
        meta = {
            "config": self.config.to_dict(), "controller": self.controller, "estimator": self.estimator,
            "quantizer": self.quantizer, "engine": self.engine, "mode": self.mode, "dt": self.dt,
            "violation": self.violation, "info": self.info, "format": "memsgyro_ctrl.SimulationResult/1",
        }
        arrays = {n: getattr(self, n) for n in ("t",) + AXIS_SIGNALS + ("est_state",)}
        np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read a run written by :meth:`save` (``allow_pickle=False``)."""
        with np.load(os.fspath(path), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != "memsgyro_ctrl.SimulationResult/1":
                raise ValidationError("path", os.fspath(path), "a file written by SimulationResult.save")
            arrays = {n: z[n] for n in ("t",) + AXIS_SIGNALS + ("est_state",)}
        return cls(**arrays, config=Config.from_dict(meta["config"]), controller=meta["controller"],
                   estimator=meta["estimator"], quantizer=meta["quantizer"], engine=meta["engine"],
                   mode=meta["mode"], dt=meta["dt"], violation=meta["violation"], info=meta["info"])


# ----------------------------------------------------------------------------- validation
def _check_positive(name, value, allowed="a finite number > 0"):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValidationError(name, value, allowed) from None
    if not (math.isfinite(x) and x > 0):
        raise ValidationError(name, value, allowed)
    return x


def check_run_arguments(mode, controller, estimator, quantizer, T, dt, divergence_bound):
    """Validate what every run of the engines takes; returns ``(quantizer, T, dt, n_steps, bound)``."""
    if mode not in MODES:
        raise ValidationError("mode", mode, f"one of {list(MODES)}")
    _check_structure(controller, estimator, quantizer)
    T = _check_positive("T", T)
    dt = _check_positive("dt", dt)
    n_steps = _steps(T, dt)
    bound = _check_positive("divergence_bound", divergence_bound)
    return (None if quantizer == "none" else quantizer), T, dt, n_steps, bound


def _steps(T: float, dt: float) -> int:
    n = round(T / dt)
    if n < 1 or abs(n * dt - T) > 1e-9 * max(T, 1.0):
        raise ValidationError("T", T, f"a whole multiple of dt = {dt:g}", hint=f"Try T = {max(n, 1) * dt:g}.")
    return n


# ----------------------------------------------------------------------------- simulate
def simulate(cfg: Config, T: float = 1.0, dt: float = 1e-4, engine: str = "fast", mode: str = "continuous",
             controller: str = "ppc", estimator: str = "mlp", quantizer: str | None = "log", *,
             on_violation: str = "raise", divergence_bound: float = 1e9, stride: int = 1,
             method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-10, max_step: float | None = None,
             params: dict | None = None, max_wall_time: float | None = None) -> SimulationResult:
    """Simulate the closed loop.

    Parameters
    ----------
    cfg : Config
        The configuration (``presets.paper()``, or a changed copy).
    T, dt : float
        Final time and sample interval (``T`` a whole multiple of ``dt``). The result has
        ``T/dt + 1`` samples (every ``stride``-th of them).
    engine : {"fast", "control"}
        ``"fast"``: the compiled fused loop (:mod:`memsgyro_ctrl.engine`). ``"control"``:
        ``control.input_output_response`` on :func:`build_closed_loop` (the reference path).
    mode : {"continuous", "sampled"}
        Fast engine only. ``"continuous"``: RK4 with step dt, the quantizer at every stage;
        ``"sampled"``: a digital controller holding Q(u) over each sample (see the engine).
    controller, estimator, quantizer
        The structure, as for :func:`build_closed_loop`.
    on_violation : {"raise", "stop"}
        What to do when the accepted trajectory leaves the funnel (or turns non-finite, or
        diverges): raise (:class:`FunnelViolation`, :class:`NonFiniteStateError`,
        :class:`DivergenceError`, each carrying ``.partial``), or stop and return the run up
        to that point with ``result.violation`` set.
    divergence_bound : float
        A state of larger magnitude counts as divergence.
    stride : int
        Fast engine: record every ``stride``-th sample (the step stays ``dt``).
    method, rtol, atol, max_step
        ``engine="control"``: solver of ``scipy.integrate.solve_ivp`` and its tolerances;
        ``max_step`` defaults to ``dt``.
    params : dict, optional
        ``engine="control"``: parameter overrides passed to ``input_output_response``.
    max_wall_time : float, optional
        ``engine="control"``: stop with a :class:`SimulationError` (saying how far the solver
        got) when the run takes longer than this many seconds of wall time. Default (None):
        600 s; ``math.inf`` removes the limit.

    Returns
    -------
    SimulationResult

    Notes
    -----
    The paper's loop is stiff in its first tens of milliseconds: law (45) has a boundary layer
    whose local gain reaches 1e7 while |u| is above 1e4. Without a quantizer
    ``engine="control"`` gets through the 0.2 s transient in about 8 s with
    ``method="LSODA"`` (40 s with RK45). With the quantizer, the continuous-time loop switches
    between levels faster than any adaptive step can follow in that transient, and no solver
    of ``solve_ivp`` gets through it in reasonable time; use the control engine with the
    quantizer on a smooth start (``cfg.replace(x_p0=(0, 0), x_v0=(4.17, 0))``), or the fast
    engine, whose fixed step is the discretisation of a digital controller.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> res = mg.simulate(mg.presets.paper(), T=0.1, dt=1e-4)
    >>> res.e_p.shape
    (1001, 2)
    """
    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    if engine not in ENGINES:
        raise ValidationError("engine", engine, f"one of {list(ENGINES)}")
    if on_violation not in ("raise", "stop"):
        raise ValidationError("on_violation", on_violation, "'raise' or 'stop'")
    quantizer, T, dt, n_steps, divergence_bound = check_run_arguments(
        mode, controller, estimator, quantizer, T, dt, divergence_bound)
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValidationError("stride", stride, "a whole number >= 1")
    if engine == "fast":
        if params is not None:
            raise ValidationError("params", params, "None with engine='fast' (change cfg with cfg.replace instead)")
        if max_wall_time is not None:
            raise ValidationError("max_wall_time", max_wall_time, "None with engine='fast' (it always finishes)")
        return _simulate_fast(cfg, n_steps, dt, mode, controller, estimator, quantizer, on_violation,
                              divergence_bound, int(stride))
    if mode != "continuous":
        raise ValidationError("mode", mode, "'continuous' with engine='control' (the sampled mode is the fast engine's)")
    if stride != 1:
        raise ValidationError("stride", stride, "1 with engine='control'")
    if max_wall_time is None:
        max_wall_time = DEFAULT_MAX_WALL_TIME
    elif not (isinstance(max_wall_time, (int, float, np.floating, np.integer)) and max_wall_time > 0):
        raise ValidationError("max_wall_time", max_wall_time, "a number of seconds > 0 (math.inf: no limit), or None")
    return _simulate_control(cfg, n_steps, dt, controller, estimator, quantizer, on_violation, divergence_bound,
                             method, rtol, atol, max_step, params, max_wall_time)


def _series(fn, t):
    """(n, 2) array of a scalar kernel ``fn(t_k, axis)`` along ``t``."""
    return np.array([[fn(tk, 0), fn(tk, 1)] for tk in t.tolist()])


def _est_ne(estimator, cfg):
    return 1 if estimator == "mlp" else cfg.estimator.n_nodes


def _raise_or_stop(res: SimulationResult, kind: str, k: int, where, value, on_violation: str, cfg: Config, ctx=""):
    t = float(res.t[k])
    if kind == "funnel":
        axis = int(where)  # 0 drive, 1 sense, as the signals are indexed
        f = cfg.funnel
        bounds = (-f.eps_lo[axis], f.eps_up[axis])
        res.violation = {"t": t, "axis": axis, "zeta": float(value), "kind": "funnel"}
        err = FunnelViolation(t, axis, float(value), bounds, partial=res, context=ctx)
    elif kind == "nonfinite":
        res.violation = {"t": t, "axis": None, "zeta": None, "kind": "nonfinite", "where": str(where)}
        err = NonFiniteStateError(t, str(where), partial=res, context=ctx)
    else:
        res.violation = {"t": t, "axis": None, "zeta": None, "kind": "diverged", "where": str(where)}
        err = DivergenceError(t, str(where), float(value), res.info.get("divergence_bound", math.nan),
                              partial=res, context=ctx)
    if on_violation == "raise":
        raise err
    return res


def _state_name(j: int, estimator: str, ne: int) -> str:
    base = ["x_p[0]", "x_p[1]", "x_v[0]", "x_v[1]", "abar[0]", "abar[1]"]
    if j >= 0:
        if j < 6:
            return base[j]
        i, k = divmod(j - 6, ne)
        return f"W[{i}]" if estimator == "mlp" else f"w{i + 1}[{k}]"
    return f"u[{-j - 1}]"


def _simulate_fast(cfg, n_steps, dt, mode, controller, estimator, quantizer, on_violation, bound, stride):
    p = _eng.pack_params(cfg)
    C = np.asarray(cfg.estimator.centers, float)
    x0 = _eng.initial_state(cfg, controller, estimator)
    m = _eng.record_length(n_steps, stride)
    out_x = np.zeros((m, x0.size))
    out_sig = np.zeros((m, _eng.NSIG, 2))
    info = np.zeros(6)
    t0 = _time.perf_counter()
    _eng.run_one(p, C, x0, _eng.CONTROLLERS[controller], _eng.ESTIMATORS[estimator], _eng.QUANTIZERS[quantizer],
                 _eng.MODES[mode], 0.0, dt, n_steps, stride, bound, out_x, out_sig, info)
    wall = _time.perf_counter() - t0
    rec = int(info[5])
    idx = np.arange(0, n_steps + 1, stride)
    if idx[-1] != n_steps:
        idx = np.append(idx, n_steps)
    t = idx[:rec] * dt
    res = _result_from_engine(cfg, t, out_x[:rec], out_sig[:rec], controller, estimator, quantizer, "fast", mode, dt)
    res.info.update({"wall_time_s": wall, "guarded_stage_evaluations": int(info[4]), "divergence_bound": bound,
                     "discretisation": f"{'RK4, quantizer at every stage' if mode == 'continuous' else 'zero-order hold of Q(u), RK4 within each sample'}, dt={dt:g}"})
    status = int(info[0])
    if status != _eng.STATUS_OK:
        kind = {_eng.STATUS_FUNNEL: "funnel", _eng.STATUS_NONFINITE: "nonfinite", _eng.STATUS_DIVERGED: "diverged"}[status]
        where = int(info[2]) if kind == "funnel" else _state_name(int(info[2]), estimator, _est_ne(estimator, cfg))
        return _raise_or_stop(res, kind, rec - 1, where, info[3], on_violation, cfg,
                              ctx=f"(engine='fast', mode='{mode}', dt={dt:g}, configuration '{cfg.name}')")
    return res


def _result_from_engine(cfg, t, X, S, controller, estimator, quantizer, engine, mode, dt):
    E = _eng
    ne = _est_ne(estimator, cfg)
    sig = {name: S[:, k, :].copy() for k, name in enumerate(E.SIGNALS)}
    return SimulationResult(
        t=t, x_p=X[:, 0:2].copy(), x_v=X[:, 2:4].copy(), x_pd=sig["x_pd"], x_pd_dot=sig["x_pd_dot"], e_p=sig["e_p"],
        u=sig["u"], u_q=sig["u_q"], rho=sig["rho"], zeta=sig["zeta"], F=sig["F"], F_hat=sig["F_hat"], z=sig["z"],
        alpha=sig["alpha"], abar=sig["abar"], abar_dot=sig["abar_dot"], e_v=sig["e_v"], v=sig["v"], xi=sig["xi"],
        est_state=X[:, 6:].reshape(len(t), 2, ne).copy(), config=cfg, controller=controller, estimator=estimator,
        quantizer=quantizer, engine=engine, mode=mode, dt=dt,
    )


def _simulate_control(cfg, n_steps, dt, controller, estimator, quantizer, on_violation, bound, method, rtol, atol,
                      max_step, params, max_wall_time=None):
    sys = build_closed_loop(cfg, controller, estimator, quantizer)
    x0 = initial_state(cfg, sys, controller, estimator)
    t = np.arange(n_steps + 1) * dt
    kw = {"rtol": rtol, "atol": atol, "max_step": dt if max_step is None else max_step}
    ctx = f"(engine='control', solver {method}, rtol={rtol:g}, configuration '{cfg.name}')"
    # python-control reports a NaN inside a block as "algebraic loop detected" (its fixed-point
    # iteration of the static signals cannot converge on NaN). Watch every right-hand side
    # evaluation so that the run stops with the time and the states instead.
    rhs = sys._rhs
    deadline = math.inf if max_wall_time is None else _time.perf_counter() + max_wall_time
    T_end = n_steps * dt

    def watched_rhs(tk, xk, uk):
        if _time.perf_counter() > deadline:
            raise SimulationError(
                f"engine='control' stopped after max_wall_time = {max_wall_time:g} s of wall time, with the solver "
                f"at t = {tk:.6g} s of T = {T_end:g} s {ctx}. The loop is stiff in its transient and, with a "
                "quantizer, switches faster than an adaptive step can follow: try method='LSODA', quantizer=None, "
                "a smooth start, or engine='fast'.", float(tk))
        try:
            dx = rhs(tk, xk, uk)
        except RuntimeError as exc:
            if "algebraic loop" not in str(exc):
                raise
            dx = None
        if dx is None or not np.all(np.isfinite(dx)):
            bad = [lab for lab, v in zip(sys.state_labels, xk) if not np.isfinite(v)]
            where = ", ".join(bad) if bad else "a block output or state derivative (all states finite)"
            raise NonFiniteStateError(float(tk), where, context=ctx + " during a solver stage")
        return dx

    sys._rhs = watched_rhs
    t0 = _time.perf_counter()
    resp = ct.input_output_response(sys, t, 0.0, x0, params=params, solve_ivp_method=method, solve_ivp_kwargs=kw,
                                    return_states=True, ignore_errors=True)
    wall = _time.perf_counter() - t0
    y = {lab: resp.outputs[k] for k, lab in enumerate(sys.output_labels)}
    nt = resp.time.shape[0]
    tt = resp.time

    def pair(name):
        return np.stack([y[f"{name}[0]"], y[f"{name}[1]"]], axis=1)

    ne = _est_ne(estimator, cfg)
    est_labels = [lab for lab in sys.state_labels if lab.startswith("est_")]
    est = resp.states[[sys.state_labels.index(lab) for lab in est_labels]].T.reshape(nt, 2, ne)
    f = cfg.funnel
    rho = _series(lambda tk, i: performance(tk, f.rho_0[i], f.rho_inf[i], f.l[i])[0], tt) \
        if controller != "ppc" else pair("rho")
    d = cfg.disturbance
    xi = _series(lambda tk, i: disturbance(tk, d.cos_amp[i], d.cos_freq[i], d.sin_amp[i], d.sin_freq[i]), tt)
    e_p = pair("e_p")
    if controller == "ppc":
        z, zeta, abar, abar_dot, v = pair("z"), pair("zeta"), pair("abar"), pair("abar_dot"), pair("v")
    else:
        z, zeta, abar, abar_dot, v = e_p, e_p / rho, pair("alpha"), pair("alpha_dot"), np.zeros_like(e_p)
    res = SimulationResult(
        t=tt, x_p=pair("x_p"), x_v=pair("x_v"), x_pd=pair("x_pd"), x_pd_dot=pair("x_pd_dot"), e_p=e_p, u=pair("u"),
        u_q=pair("u_q"), rho=rho, zeta=zeta, F=pair("F"), F_hat=pair("F_hat"), z=z, alpha=pair("alpha"), abar=abar,
        abar_dot=abar_dot, e_v=pair("e_v"), v=v, xi=xi, est_state=est, config=cfg, controller=controller,
        estimator=estimator, quantizer=quantizer, engine="control", mode="continuous", dt=dt,
    )
    res.info.update({"wall_time_s": wall, "solver": method, "rtol": rtol, "atol": atol, "max_step": kw["max_step"],
                     "divergence_bound": bound, "solver_message": str(getattr(resp, "message", "")),
                     "discretisation": f"solve_ivp {method}, rtol={rtol:g}, atol={atol:g}, max_step={kw['max_step']:g}"})
    # first bad accepted sample, in time order: non-finite, diverged or outside the funnel
    X = np.concatenate([res.x_p, res.x_v, res.u], axis=1)
    bad_nf = ~np.all(np.isfinite(X), axis=1)
    bad_div = np.any(np.abs(np.where(np.isfinite(X), X, 0.0))[:, :4] > bound, axis=1)
    if controller == "ppc":
        lo, hi = -np.asarray(f.eps_lo), np.asarray(f.eps_up)
        bad_f = np.any(~((zeta > lo) & (zeta < hi)), axis=1)
    else:
        bad_f = np.zeros(nt, bool)
    bad = bad_nf | bad_div | bad_f
    if np.any(bad):
        k = int(np.argmax(bad))
        sl = slice(0, k + 1)
        part = _truncate(res, sl)
        names = ["x_p[0]", "x_p[1]", "x_v[0]", "x_v[1]", "u[0]", "u[1]"]
        if bad_nf[k]:
            return _raise_or_stop(part, "nonfinite", k, names[int(np.argmax(~np.isfinite(X[k])))], math.nan,
                                  on_violation, cfg, ctx)
        if bad_div[k]:
            j = int(np.argmax(np.abs(X[k, :4])))
            return _raise_or_stop(part, "diverged", k, names[j], X[k, j], on_violation, cfg, ctx)
        ax = int(np.argmax(~((zeta[k] > lo) & (zeta[k] < hi))))
        return _raise_or_stop(part, "funnel", k, ax, zeta[k, ax], on_violation, cfg, ctx)
    if nt < n_steps + 1:
        part = res
        msg = (f"the solver stopped at t = {tt[-1]:.6g} s before T = {n_steps * dt:g} s: "
               f"{res.info['solver_message']} {ctx}. The loop is stiff in its transient (see docs/theory.md); "
               "try method='LSODA' or 'Radau', or the fast engine.")
        raise SimulationError(msg, float(tt[-1]), partial=part)
    return res


def _truncate(res: SimulationResult, sl: slice) -> SimulationResult:
    kw = {n: getattr(res, n)[sl] for n in ("t",) + AXIS_SIGNALS + ("est_state",)}
    out = SimulationResult(**kw, config=res.config, controller=res.controller, estimator=res.estimator,
                           quantizer=res.quantizer, engine=res.engine, mode=res.mode, dt=res.dt)
    out.info = dict(res.info)
    return out
