"""``simulate``: one call, two engines, one result type, on any diagram of kernel blocks."""

from __future__ import annotations

import math
import re
import time as _time

import control as ct
import numpy as np

from .closed_loop import _check_structure, build_closed_loop, initial_state, loop_structure, structure_label
from .compiler import CompiledDiagram
from .compiler import compile as compile_diagram
from .errors import DivergenceError, FunnelViolation, NonFiniteStateError, SimulationError, ValidationError
from .params import Config
from .result import SimulationResult

__all__ = ["ENGINES", "MODES", "SimulationResult", "simulate"]

ENGINES = ("fast", "control")
#: Wall-time budget of ``engine="control"`` when none is given, in seconds (the API and the CLI).
DEFAULT_MAX_WALL_TIME = 600.0
MODES = ("continuous", "sampled")
#: The mode when none is given: the paper's 10 kHz digital controller with the compiled engine;
#: ``engine="control"`` integrates the continuous-time diagram, its only mode.
DEFAULT_MODE = {"fast": "sampled", "control": "continuous"}
#: ``scipy.integrate.solve_ivp``'s methods by name (a subclass of ``OdeSolver`` is accepted too).
SOLVE_IVP_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: A record (states and signals of every sample) above this many bytes is refused: pass stride=.
RECORD_LIMIT_BYTES = 4 * 1024**3


# ----------------------------------------------------------------------------- validation
def _check_positive(name, value, allowed="a finite number > 0"):
    """``value`` as a float if it is a real number (not a bool, not a string), finite and > 0."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValidationError(name, value, allowed, hint="Give a number (not a string or a bool).")
    try:
        x = float(value)
    except OverflowError:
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


# ----------------------------------------------------------------------------- diagrams
_STRUCTURES: dict[tuple, CompiledDiagram] = {}


def structure_diagram(cfg: Config, controller="ppc", estimator="mlp", quantizer="log", hold=None) -> CompiledDiagram:
    """The compiled diagram of a built-in structure (or one with a user's block in it) for ``cfg``.

    Built-in structures are compiled once per structure (and ``n_nodes``, and the blocks the
    configuration adds: :func:`~memsgyro_ctrl.closed_loop.loop_structure`); a parameter change only
    repacks the parameter vector (:meth:`CompiledDiagram.pack_config`).
    """
    named = all(not isinstance(v, ct.NonlinearIOSystem) for v in (controller, estimator, quantizer))
    key = (controller, estimator, quantizer, cfg.estimator.n_nodes, None if hold is None else tuple(hold),
           loop_structure(cfg))
    if named and key in _STRUCTURES:
        return _STRUCTURES[key]
    cd = compile_diagram(build_closed_loop(cfg, controller, estimator, quantizer), hold=hold)
    if named:
        _STRUCTURES[key] = cd
    return cd


def _as_diagram(system, controller, estimator, quantizer, hold):
    """``(compiled diagram, cfg or None, structure labels)`` of what ``simulate`` was given."""
    if isinstance(system, Config):
        _check_structure(controller, estimator, quantizer)
        q = None if quantizer == "none" else quantizer
        return structure_diagram(system, controller, estimator, q, hold), system, structure_label(controller,
                                                                                                  estimator, q)
    if isinstance(system, CompiledDiagram):
        cd = system if hold is None or tuple(hold) == system.hold else compile_diagram(system.system, hold=hold)
        return cd, None, (None, None, None)
    if isinstance(system, ct.InterconnectedSystem):
        return compile_diagram(system, hold=hold), None, (None, None, None)
    raise ValidationError("system", type(system).__name__,
                          "a memsgyro_ctrl.Config (e.g. mg.presets.paper()) or a diagram "
                          "(control.InterconnectedSystem of kernel blocks, e.g. mg.build_closed_loop(cfg))")


def record_steps(n_steps: int, stride: int, k_fail: int | None = None) -> np.ndarray:
    """The step indices a run records: every ``stride``-th, the last, and a failing step."""
    idx = np.arange(0, n_steps + 1, stride)
    if idx[-1] != n_steps:
        idx = np.append(idx, n_steps)
    if k_fail is not None and k_fail >= 0:
        idx = idx[idx < k_fail]
        idx = np.append(idx, k_fail)
    return idx


def _discretisation(mode: str, dt: float, hold) -> str:
    if mode == "continuous":
        return f"RK4 over the whole diagram, every block at every stage, dt={dt:g}"
    return f"zero-order hold of {', '.join(hold)} over each sample, RK4 within it, dt={dt:g}"


def describe_failure(cd: CompiledDiagram, status: int, where: int, value: float, lim) -> tuple:
    """``(kind, where name, axis or None, bounds or None)`` of an engine status."""
    if status == 1:
        idx, lo, hi, _ = lim
        name = cd.signal_names[int(idx[int(where)])]
        m = re.match(r".*\[(\d+)\]$", name)
        return "funnel", name, int(m.group(1)) if m else 0, (float(lo[int(where)]), float(hi[int(where)]))
    w = int(where)
    name = cd.state_labels[w] if w < cd.nx else cd.signal_names[w - cd.nx]
    return ("nonfinite" if status == 2 else "diverged"), name, None, None


def _raise_or_stop(res: SimulationResult, kind: str, k: int, where, value, on_violation: str, ctx="", axis=None,
                   bounds=None, bound=math.nan):
    t = float(res.t[k])
    if kind == "funnel":
        # axis 0 drive, 1 sense, as the signals are indexed
        res.violation = {"t": t, "axis": int(axis), "zeta": float(value), "kind": "funnel", "where": str(where)}
        err = FunnelViolation(t, int(axis), float(value), bounds, partial=res, context=ctx)
    elif kind == "nonfinite":
        if k > 0:  # the partial run ends at the last finite sample: no row of NaN or inf is returned
            res = res.truncated(k - 1)
        res.violation = {"t": t, "axis": None, "zeta": None, "kind": "nonfinite", "where": str(where)}
        err = NonFiniteStateError(t, str(where), partial=res, context=ctx)
    else:
        res.violation = {"t": t, "axis": None, "zeta": None, "kind": "diverged", "where": str(where)}
        err = DivergenceError(t, str(where), float(value), bound, partial=res, context=ctx)
    if on_violation == "raise":
        raise err
    return res


def limits_by_name(cd: CompiledDiagram, lim) -> dict:
    """``{signal name: (lo, hi)}`` of the diagram's limited signals (the funnel on ``zeta``)."""
    idx, lo, hi, _ = lim
    return {cd.signal_names[int(k)]: (float(a), float(b)) for k, a, b in zip(idx, lo, hi)}


def make_result(cd: CompiledDiagram, t, X, Y, cfg, labels, engine, mode, dt) -> SimulationResult:
    c, e, q = labels
    return SimulationResult(t, X, Y, cd.state_labels, cd.state_names, cd.signal_names, cfg, c, e, q, engine, mode,
                            dt, None, {}, cd.system.name)


# ----------------------------------------------------------------------------- simulate
def simulate(system, T: float = 1.0, dt: float = 1e-4, engine: str = "fast", mode: str | None = None,
             controller="ppc", estimator="mlp", quantizer="log", *, on_violation: str = "raise",
             divergence_bound: float = 1e9, stride: int = 1, hold=None, x0=None, params: dict | None = None,
             solve_ivp_method=None, solve_ivp_kwargs: dict | None = None, method=None, rtol: float | None = None,
             atol: float | None = None, max_step: float | None = None,
             max_wall_time: float | None = None) -> SimulationResult:
    """Simulate the closed loop, or any diagram of kernel blocks.

    Parameters
    ----------
    system : Config or control.InterconnectedSystem or CompiledDiagram
        A configuration (``presets.paper()``, or a changed copy), run on the structure named by
        ``controller, estimator, quantizer``; or a diagram (``mg.build_closed_loop(...)``,
        ``control.interconnect`` of blocks, a user's blocks included), whose initial state comes from
        its blocks.
    T, dt : float
        Final time and sample interval (``T`` a whole multiple of ``dt``). The result has
        ``T/dt + 1`` samples (every ``stride``-th of them).
    engine : {"fast", "control"}
        ``"fast"``: the diagram compiled into one step (:func:`memsgyro_ctrl.compile`).
        ``"control"``: ``control.input_output_response`` on the same diagram (the reference path;
        it also runs blocks without kernels).
    mode : {"sampled", "continuous"}, optional
        ``"sampled"`` (the default with the fast engine, the paper's 10 kHz digital controller): the
        ``hold`` signals (Q(u)) are computed at each sample and held over it; ``"continuous"``: RK4
        with step dt, every block at every stage (the only mode, and the default, of
        ``engine="control"``).
    controller, estimator, quantizer
        The structure when ``system`` is a Config, as for :func:`build_closed_loop` (names or blocks).
    on_violation : {"raise", "stop"}
        What to do when the accepted trajectory leaves the funnel (or turns non-finite, or
        diverges): raise (:class:`FunnelViolation`, :class:`NonFiniteStateError`,
        :class:`DivergenceError`, each carrying ``.partial``), or stop and return the run up
        to that point with ``result.violation`` set.
    divergence_bound : float
        A state of larger magnitude counts as divergence.
    stride : int
        Fast engine: record every ``stride``-th sample (the step stays ``dt``; every step is checked).
    hold : sequence of str, optional
        ``mode="sampled"``: the signals held over each sample (default every ``u_q[...]``).
    x0 : array_like or dict, optional
        Initial state (in the order of the diagram's state labels, or a dict by state name); default
        the blocks' own (``x_p0, x_v0`` of the configuration, ``abar(0) = alpha(0)``, weights zero).
    params : dict, optional
        Parameter overrides by name, as python-control's ``params=``: they reach every block that has
        the parameter, through its record (so ``params={"level_ratio": 0.8}`` changes the law's
        divisor g with the quantizer, exactly as ``cfg.replace(level_ratio=0.8)`` does).
    solve_ivp_method, solve_ivp_kwargs
        ``engine="control"`` only, as for ``control.input_output_response``: the solver of
        ``scipy.integrate.solve_ivp`` (default ``"RK45"``) and its keywords (default
        ``rtol=1e-8, atol=1e-10, max_step=dt``).
    method, rtol, atol, max_step
        Short aliases of ``solve_ivp_method`` and of the ``solve_ivp_kwargs`` of the same names.
        Giving any solver setting with ``engine="fast"`` (whose fixed step has none) is an error.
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
    if engine not in ENGINES:
        raise ValidationError("engine", engine, f"one of {list(ENGINES)}")
    if on_violation not in ("raise", "stop"):
        raise ValidationError("on_violation", on_violation, "'raise' or 'stop'")
    if mode is None:
        mode = DEFAULT_MODE[engine]
    named = (controller, estimator, quantizer) if isinstance(system, Config) else ("ppc", "mlp", "log")
    quantizer_, T, dt, n_steps, divergence_bound = check_run_arguments(mode, *named, T, dt, divergence_bound)
    if isinstance(system, Config):
        quantizer = quantizer_
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValidationError("stride", stride, "a whole number >= 1")
    solver = {"solve_ivp_method": solve_ivp_method, "solve_ivp_kwargs": solve_ivp_kwargs, "method": method,
              "rtol": rtol, "atol": atol, "max_step": max_step}
    if engine == "fast":
        for name, value in solver.items():
            if value is not None:
                raise ValidationError(name, value, "None with engine='fast' (its fixed step dt has no solver settings)",
                                      hint="Solver settings are engine='control''s; the fast engine's accuracy is "
                                           "set by dt.")
        if max_wall_time is not None:
            raise ValidationError("max_wall_time", max_wall_time, "None with engine='fast' (it always finishes)")
        cd, cfg, labels = _as_diagram(system, controller, estimator, quantizer, hold)
        if mode == "sampled" and not cd.hold and not cd.plan.mem_blocks:
            raise ValidationError("hold", hold, "the signals to hold over each sample in mode='sampled'",
                                  hint="This diagram has no u_q signal: pass hold=['name', ...].")
        check_record_size(n_steps, stride, cd.nx + cd.ny, dt)
        return _simulate_fast(cd, cfg, labels, n_steps, dt, mode, on_violation, divergence_bound, int(stride),
                              x0, params)
    if mode != "continuous":
        raise ValidationError("mode", mode, "'continuous' with engine='control' (the sampled mode is the fast engine's)")
    if stride != 1:
        raise ValidationError("stride", stride, "1 with engine='control'")
    if hold is not None:
        raise ValidationError("hold", hold, "None with engine='control' (nothing is held in continuous time)")
    if max_wall_time is None:
        max_wall_time = DEFAULT_MAX_WALL_TIME
    elif isinstance(max_wall_time, bool) or not (isinstance(max_wall_time, (int, float, np.floating, np.integer))
                                                 and max_wall_time > 0):
        raise ValidationError("max_wall_time", max_wall_time, "a number of seconds > 0 (math.inf: no limit), or None")
    method, kw = solver_settings(dt, **solver)
    check_record_size(n_steps, 1, 0, dt)
    return _simulate_control(system, controller, estimator, quantizer, n_steps, dt, on_violation, divergence_bound,
                             method, kw, params, max_wall_time, x0)


def solver_settings(dt, solve_ivp_method=None, solve_ivp_kwargs=None, method=None, rtol=None, atol=None,
                    max_step=None):
    """``(method, kwargs)`` of ``solve_ivp`` from python-control's names and their short aliases, validated."""
    import inspect

    from scipy.integrate import OdeSolver

    if solve_ivp_method is not None and method is not None and solve_ivp_method != method:
        raise ValidationError("method", method, f"left out, or equal to solve_ivp_method = {solve_ivp_method!r}")
    m = solve_ivp_method if solve_ivp_method is not None else (method if method is not None else "RK45")
    if not (m in SOLVE_IVP_METHODS or (inspect.isclass(m) and issubclass(m, OdeSolver))):
        raise ValidationError("solve_ivp_method", m, f"one of {list(SOLVE_IVP_METHODS)} or an OdeSolver subclass")
    if solve_ivp_kwargs is not None and not isinstance(solve_ivp_kwargs, dict):
        raise ValidationError("solve_ivp_kwargs", solve_ivp_kwargs, "a dict of solve_ivp keywords, or None")
    kw = {"rtol": 1e-8, "atol": 1e-10, "max_step": dt}
    kw.update(solve_ivp_kwargs or {})
    for name, value in (("rtol", rtol), ("atol", atol), ("max_step", max_step)):
        if value is not None:
            if solve_ivp_kwargs and name in solve_ivp_kwargs and solve_ivp_kwargs[name] != value:
                raise ValidationError(name, value, f"left out, or equal to solve_ivp_kwargs['{name}']")
            kw[name] = value
    for name in ("rtol", "atol", "max_step"):
        if name in kw:
            _check_positive(name, kw[name])
    return m, kw


def check_record_size(n_steps: int, stride: int, width: int, dt: float) -> None:
    """Refuse a run whose record would not fit in memory, naming its size and ``stride=``."""
    m = n_steps // stride + 2
    need = m * (max(width, 1) + 1) * 8
    if need > RECORD_LIMIT_BYTES:
        k = math.ceil(need / RECORD_LIMIT_BYTES * stride)
        raise ValidationError(
            "T", n_steps * dt, f"short enough for its record to fit in {RECORD_LIMIT_BYTES / 1024**3:.0f} GiB "
            f"(this one: {m:,} samples of {width} values, {need / 1024**3:.1f} GiB)",
            hint=f"Record every k-th sample with stride= (e.g. stride={k}), or shorten T.")


def _simulate_fast(cd, cfg, labels, n_steps, dt, mode, on_violation, bound, stride, x0, params):
    if params:
        P = cd.pack(params) if cfg is None else cd.pack_config(_config_with(cfg, params))
    else:
        P = cd.pack() if cfg is None else cd.pack_config(cfg)
    if params and cfg is not None:
        cfg = _config_with(cfg, params)
    x = cd.x0(P, cfg=cfg, x0=x0)
    lim = cd.limits(P)
    m = len(record_steps(n_steps, stride))
    out_x = np.zeros((m + 1, cd.nx))
    out_y = np.zeros((m + 1, cd.ny))
    info = np.zeros(6)
    uext = np.zeros(cd.ninputs)
    t0 = _time.perf_counter()
    cd.module.run_one(x, P, uext, 0.0, dt, n_steps, stride, bound, mode == "sampled", lim[0], lim[1], lim[2], lim[3],
                      out_x, out_y, info)
    wall = _time.perf_counter() - t0
    status, k_fail, rec = int(info[0]), int(info[1]), int(info[5])
    steps = record_steps(n_steps, stride, k_fail if status else None)
    res = make_result(cd, steps * dt, out_x[:rec].copy(), out_y[:rec].copy(), cfg, labels, "fast", mode, dt)
    res.info.update({"wall_time_s": wall, "divergence_bound": bound, "discretisation": _discretisation(mode, dt, cd.hold),
                     "structure_key": cd.key, "limits": limits_by_name(cd, lim)})
    if status != 0:
        kind, where, axis, bounds = describe_failure(cd, status, int(info[2]), info[3], lim)
        name = getattr(cfg, "name", None) or cd.system.name
        return _raise_or_stop(res, kind, rec - 1, where, info[3], on_violation,
                              ctx=f"(engine='fast', mode='{mode}', dt={dt:g}, configuration '{name}')",
                              axis=axis, bounds=bounds, bound=bound)
    return res


def _config_with(cfg: Config, params: dict) -> Config:
    from .params import FLAT_NAMES

    if not isinstance(params, dict):
        raise ValidationError("params", params, "a dict of parameter names to values, or None")
    unknown = sorted(set(params) - set(FLAT_NAMES))
    if unknown:
        raise ValidationError("params", unknown[0], f"one of the parameter names {sorted(FLAT_NAMES)}")
    return cfg.replace(**params)


def _simulate_control(system, controller, estimator, quantizer, n_steps, dt, on_violation, bound, method, kw,
                      params, max_wall_time=None, x0=None):
    if isinstance(system, Config):
        cfg = system
        sys = build_closed_loop(cfg, controller, estimator, quantizer)
        labels = structure_label(controller, estimator, quantizer)
    elif isinstance(system, CompiledDiagram):
        cfg, sys, labels = None, system.system, (None, None, None)
    elif isinstance(system, ct.InterconnectedSystem):
        cfg, sys, labels = None, system, (None, None, None)
    else:
        raise ValidationError("system", type(system).__name__, "a memsgyro_ctrl.Config or a control.InterconnectedSystem")
    for b in sys.syslist:
        if getattr(b, "has_memory", False):
            raise ValidationError(
                "engine", "control", f"'fast' for a diagram with block '{b.name}' ({b.kind}), whose states are "
                "sampled memory", hint="python-control's continuous solver has no sample instants at which the memory "
                "would change; the compiled engine updates it at every step (both modes).")
    try:
        cd = compile_diagram(sys)
    except ValidationError:
        cd = None  # a block without kernels: python-control alone runs it
    if x0 is None:
        xinit = initial_state(cfg, sys) if not params else _initial_with_params(sys, cfg, params)
    else:
        xinit = _control_x0(sys, x0)
    t = np.arange(n_steps + 1) * dt
    name = getattr(cfg, "name", None) or sys.name
    mname = getattr(method, "__name__", method)
    ctx = f"(engine='control', solver {mname}, rtol={kw.get('rtol', math.nan):g}, configuration '{name}')"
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
                "quantizer, switches faster than an adaptive step can follow: try solve_ivp_method='LSODA', "
                "quantizer=None, a smooth start, or engine='fast'.", float(tk))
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
    try:
        resp = ct.input_output_response(sys, t, np.zeros((sys.ninputs, t.size)), xinit, params=params,
                                        solve_ivp_method=method, solve_ivp_kwargs=kw, return_states=True,
                                        ignore_errors=True)
    finally:
        del sys._rhs  # the instance attribute shadowed the method
    wall = _time.perf_counter() - t0
    tt = resp.time
    X = np.asarray(resp.states).T.reshape(tt.size, -1)
    Y = _signals_along(sys, cd, tt, X, params, cfg)
    if cd is not None:
        state_names, signal_names = cd.state_names, cd.signal_names
    else:
        state_names = [s for b in sys.syslist for s in b.state_labels]
        bare = [s for b in sys.syslist for s in b.output_labels]
        qual = [f"{b.name}.{s}" for b in sys.syslist for s in b.output_labels]
        signal_names = [s if bare.count(s) == 1 else q for s, q in zip(bare, qual)]
    c, e, q = labels
    res = SimulationResult(tt, X, Y, list(sys.state_labels), state_names, signal_names, cfg, c, e, q, "control",
                           "continuous", dt, None, {}, sys.name)
    res.info.update({"wall_time_s": wall, "solver": mname, "solve_ivp_kwargs": {k: v for k, v in kw.items()
                                                                               if isinstance(v, (int, float))},
                     "divergence_bound": bound, "solver_message": str(getattr(resp, "message", "")),
                     "discretisation": f"solve_ivp {mname}, " + ", ".join(f"{k}={v:g}" for k, v in kw.items()
                                                                         if isinstance(v, (int, float)))})
    # first bad accepted sample, in time order: non-finite, diverged or outside an enforced limit
    bad_nf = ~np.all(np.isfinite(X), axis=1) | ~np.all(np.isfinite(Y), axis=1)
    bad_div = np.any(np.abs(np.where(np.isfinite(X), X, 0.0)) > bound, axis=1)
    lim = _control_limits(sys, cd, params)
    res.info["limits"] = {signal_names[k]: (lo, hi) for (k, lo, hi) in lim}
    bad_f = np.zeros(tt.size, bool)
    for (k, lo, hi) in lim:
        bad_f |= ~((Y[:, k] > lo) & (Y[:, k] < hi))
    bad = bad_nf | bad_div | bad_f
    if np.any(bad):
        k = int(np.argmax(bad))
        part = res.truncated(k)
        if bad_nf[k]:
            row = np.concatenate([X[k], Y[k]])
            j = int(np.argmax(~np.isfinite(row)))
            where = res.state_labels[j] if j < X.shape[1] else signal_names[j - X.shape[1]]
            return _raise_or_stop(part, "nonfinite", k, where, math.nan, on_violation, ctx)
        if bad_div[k]:
            j = int(np.argmax(np.abs(X[k])))
            return _raise_or_stop(part, "diverged", k, res.state_labels[j], X[k, j], on_violation, ctx, bound=bound)
        for (j, lo, hi) in lim:
            if not (lo < Y[k, j] < hi):
                name = signal_names[j]
                m = re.match(r".*\[(\d+)\]$", name)
                return _raise_or_stop(part, "funnel", k, name, Y[k, j], on_violation, ctx,
                                      axis=int(m.group(1)) if m else 0, bounds=(lo, hi))
    if tt.size < n_steps + 1:
        msg = (f"the solver stopped at t = {tt[-1]:.6g} s before T = {n_steps * dt:g} s: "
               f"{res.info['solver_message']} {ctx}. The loop is stiff in its transient (see docs/theory.md); "
               "try solve_ivp_method='LSODA' or 'Radau', or the fast engine.")
        raise SimulationError(msg, float(tt[-1]), partial=res)
    return res


def _initial_with_params(sys, cfg, params):
    return initial_state(None if cfg is None else _config_with(cfg, params), sys, params=params)


def _control_x0(sys, x0):
    from .compiler import state_vector_of

    if isinstance(x0, dict):  # the blocks' own x0 and init kernels, with the named states as given
        return initial_state(None, sys, x0=x0)
    names = [s for b in sys.syslist for s in b.state_labels]
    return state_vector_of(x0, None, list(sys.state_labels), names)


def _signals_along(sys, cd, t, X, params, cfg):
    """Every block output at the accepted points ``(t_k, x_k)``."""
    if cd is not None:
        if params:
            P = cd.pack(params) if cfg is None else cd.pack_config(_config_with(cfg, params))
        else:
            P = cd.pack() if cfg is None else cd.pack_config(cfg)
        return np.array([cd.signals(tk, xk, P) for tk, xk in zip(t.tolist(), X)]).reshape(t.size, cd.ny)
    sys._update_params(params or {})
    ny = sum(b.noutputs for b in sys.syslist)
    out = np.zeros((t.size, ny))
    for k, (tk, xk) in enumerate(zip(t.tolist(), X)):
        _, ylist = sys._compute_static_io(tk, xk, np.zeros(sys.ninputs))
        out[k] = ylist[:ny]
    return out


def _control_limits(sys, cd, params):
    """``[(signal index, lo, hi)]`` of the enforced limits of the diagram's kernel blocks."""
    from .kernel_block import KernelBlock

    out = []
    off = 0
    for b in sys.syslist:
        if isinstance(b, KernelBlock) and b.limits is not None and b.enforce_limits:
            eff = dict(b.params)
            eff.update(sys.params)
            if params:
                eff.update(params)
            i, lo, hi = b.limit_arrays(b.record.pack(eff))
            out += [(off + int(a), float(c), float(d)) for a, c, d in zip(i, lo, hi)]
        off += b.noutputs
    return out
