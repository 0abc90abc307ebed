"""Frozen-time linearisation of the closed loop along its orbit, and loop margins at the plant input.

The closed loop of :func:`memsgyro_ctrl.build_closed_loop` takes the reference (59), the
disturbance (60) and the funnel (14) from time, so it is time-varying: a linearisation holds
at one time ``t`` and one state ``x(t)`` of the orbit ("frozen time"). The quantizer is taken as
a gain (``quantizer=None``: gain 1, the centre of its sector ``[1 - eta, 1 + eta]``).

Breaking the loop at the plant input gives the loop seen by the quantizer: the open loop
(every block but the quantizer) has input ``u_q`` and output ``u``; its linearisation
``G = du/du_q`` closes with ``u_q = u``, so ``L = -G`` is the loop transfer matrix in the
negative-feedback convention, ``S = (I + L)^-1`` the input sensitivity and
``T = L (I + L)^-1`` the input complementary sensitivity.

The LQ is a memoryless, time-varying gain in ``[1 - eta, 1 + eta]`` (plus the bounded dead-zone
term ``T(u)``, ``|T| <= u_min``, (6)-(7)); writing it as ``1 + Delta`` with ``|Delta| <= eta``,
the circle criterion for that sector, centred at the nominal loop, is the small-gain test
``eta * ||T||_inf < 1`` (MIMO: largest singular value; SISO: the Nyquist curve of ``L_i`` stays
out of the disk on the diameter ``[-1/(1 - eta), -1/(1 + eta)]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ..blocks._common import check_choice
from ..closed_loop import CONTROLLERS, ESTIMATORS, build_closed_loop
from ..errors import ValidationError
from ..kernels.quantizers import sector_bound
from ..params import Config
from ..signals import U_Q, U, vec
from .norms import disk_margin_mimo, disk_margin_siso, linf_norm

__all__ = [
    "DEFAULT_OMEGA",
    "FrozenLinearization",
    "build_open_loop",
    "close_unity",
    "default_window",
    "frozen_linearization",
    "linearize_open",
    "loop_at_a_time",
    "loop_margins",
    "open_at_plant_input",
    "orbit_states",
    "state_vector",
]

#: Default frequency grid of the loop analysis, rad/s.
DEFAULT_OMEGA = np.logspace(-1, 5, 1500)


def _diagram_system(system, controller="ppc", estimator="mlp"):
    """The closed loop to linearise: ``system`` itself (a diagram) or the built-in one of a Config."""
    if isinstance(system, Config):
        check_choice("controller", controller, CONTROLLERS)
        check_choice("estimator", estimator, ESTIMATORS)
        return build_closed_loop(system, controller, estimator, quantizer=None)
    if isinstance(system, ct.InterconnectedSystem):
        return system
    raise ValidationError("system", type(system).__name__,
                          "a memsgyro_ctrl.Config or a closed-loop control.InterconnectedSystem",
                          hint="Pass mg.presets.paper() or mg.build_closed_loop(cfg, quantizer=None).")


def open_at_plant_input(system: ct.InterconnectedSystem, name: str | None = None) -> ct.InterconnectedSystem:
    """A closed-loop diagram broken at the plant input: its blocks without the one that makes ``u_q``.

    The block whose outputs are ``u_q[0], u_q[1]`` (the quantizer, found by the signal it
    makes, whatever its name) is left out, and the others are interconnected again by signal
    name, with input ``u_q`` and output ``u``. A user's block anywhere else in the loop stays in.

    Parameters
    ----------
    system : control.InterconnectedSystem
        A closed loop wired by signal name (as :func:`memsgyro_ctrl.build_closed_loop`).
    name : str, optional

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``u_q[0], u_q[1]``, outputs ``u[0], u[1]``, the same states in the same order
        (the quantizer block must be static).
    """
    if not isinstance(system, ct.InterconnectedSystem):
        raise ValidationError("system", type(system).__name__, "a control.InterconnectedSystem")
    uq = vec(U_Q)
    makers = [s for s in system.syslist if set(uq) <= set(s.output_labels)]
    if len(makers) != 1:
        raise ValidationError("system", f"{len(makers)} blocks with outputs {uq}",
                              "exactly one block that makes u_q (the quantizer)")
    if makers[0].nstates:
        raise ValidationError("system", f"block {makers[0].name!r} with {makers[0].nstates} states",
                              "a static block making u_q (break the loop where no state is)")
    rest = [s for s in system.syslist if s is not makers[0]]
    ol = ct.interconnect(rest, inplist=uq, inputs=uq, outlist=vec(U), outputs=vec(U), check_unused=False,
                         name=name or f"{system.name}_open_at_u")
    if list(ol.state_labels) != list(system.state_labels):  # pragma: no cover - interconnect keeps the order
        raise RuntimeError("the open loop and the closed loop order their states differently")
    return ol


def build_open_loop(cfg, controller: str = "ppc", estimator: str = "mlp",
                    name: str | None = None) -> ct.InterconnectedSystem:
    """The closed loop without its quantizer: input ``u_q``, output ``u`` (loop broken at the plant input).

    Parameters
    ----------
    cfg : Config or control.InterconnectedSystem
        A configuration (the built-in loop of ``controller`` and ``estimator``) or a closed-loop
        diagram (see :func:`open_at_plant_input`).
    controller : {"ppc", "backstepping"}
    estimator : {"mlp", "rbf"}
    name : str, optional

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``u_q[0], u_q[1]``; outputs ``u[0], u[1]``; the same states, in the same order,
        as ``build_closed_loop(cfg, controller, estimator, quantizer=None)``.

    Notes
    -----
    The blocks of :func:`memsgyro_ctrl.build_closed_loop` without ``quant``::

        u_q --> gyro --> x_p, x_v --> (ref, ppc, dsc, est, law) --> u

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> ol = mg.analysis.build_open_loop(mg.presets.paper())
    >>> ol.input_labels, ol.output_labels, ol.nstates
    (['u_q[0]', 'u_q[1]'], ['u[0]', 'u[1]'], 8)
    """
    if not isinstance(cfg, (Config, ct.InterconnectedSystem)):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    cl = _diagram_system(cfg, controller, estimator)
    return open_at_plant_input(cl, name=name or (f"{controller}_{estimator}_open_at_u" if isinstance(cfg, Config)
                                                 else None))


def state_vector(res, k: int, state_labels) -> np.ndarray:
    """Sample ``k`` of a :class:`~memsgyro_ctrl.SimulationResult` as a state vector in the order ``state_labels``.

    A label is found among the run's state labels, else by the block's own state name (the part
    after a block prefix, ``x_p[0]`` of ``anyname_x_p[0]``), so the blocks' names do not matter.
    """
    out = np.empty(len(state_labels))
    for j, lab in enumerate(state_labels):
        if lab in res.state_labels:
            out[j] = res.states[k, res.state_labels.index(lab)]
            continue
        cands = [lab] + [lab[m + 1:] for m in range(len(lab)) if lab[m] == "_"]
        hits = [c for c in cands if list(res.state_names).count(c) == 1]
        if not hits:
            raise ValidationError("state_labels", lab, f"a state of the run {list(res.state_labels)}")
        out[j] = res.states[k, list(res.state_names).index(hits[0])]
    return out


def orbit_states(cfg: Config, times, state_labels, controller: str = "ppc", estimator: str = "mlp",
                 quantizer: str | None = None, dt: float = 1e-5):
    """States of the simulated orbit at ``times``, in the order ``state_labels``.

    The orbit is one run of the fast engine (``mode="continuous"``, RK4 at ``dt``; the default
    1e-5 is converged to about 1e-4 in the transient, MODEL.md, and far better after it).

    Returns
    -------
    t : ndarray (m,)
        The sample times used (``times`` rounded to the grid of ``dt``).
    X : ndarray (m, nstates)
    res : SimulationResult
    """
    from ..simulate import simulate

    times = np.atleast_1d(np.asarray(times, float))
    if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)) or np.any(times < 0):
        raise ValidationError("times", times, "a non-empty 1-D array of finite times >= 0")
    n = max(1, math.ceil(times.max() / dt - 1e-9))
    res = simulate(cfg, T=n * dt, dt=dt, engine="fast", mode="continuous", controller=controller,
                   estimator=estimator, quantizer=quantizer)
    idx = np.clip(np.rint(times / dt).astype(int), 0, res.n - 1)
    X = np.array([state_vector(res, k, state_labels) for k in idx])
    return res.t[idx], X, res


@dataclass
class FrozenLinearization:
    """Frozen-time linearisations of the closed loop at points of its orbit.

    Attributes
    ----------
    times : ndarray (m,)
    states : ndarray (m, n)
        The operating points, in the order of ``state_labels``.
    closed : list of control.StateSpace
        The closed loop (quantizer as gain 1) linearised at each point; no inputs.
    G : list of control.StateSpace
        The open loop ``du/du_q`` at each point (inputs ``u_q``, outputs ``u``); ``L = -G``.
    eta : ndarray (2,)
        Sector bound of the LQ per axis; the sector is ``[1 - eta, 1 + eta]``.
    state_labels : list of str
    omega : ndarray
        Frequency grid (rad/s) of ``margins``.
    margins : list of dict
        :func:`loop_margins` at each point.
    """

    times: np.ndarray
    states: np.ndarray
    closed: list
    G: list
    eta: np.ndarray
    state_labels: list
    omega: np.ndarray
    margins: list = field(default_factory=list)

    @property
    def sector(self) -> np.ndarray:
        """``[[1 - eta_1, 1 + eta_1], [1 - eta_2, 1 + eta_2]]``."""
        return np.stack([1 - self.eta, 1 + self.eta], axis=1)

    def L(self, k: int) -> ct.StateSpace:
        """Loop transfer matrix ``L = -G`` at point ``k`` (negative-feedback convention)."""
        return -self.G[k]

    def closed_at_gain(self, k: int, gain) -> ct.StateSpace:
        """Point ``k`` closed through a quantizer gain ``u_q = diag(gain) u`` instead of 1.

        ``gain`` is a number or one per axis; the corners of the sector are
        ``1 -+ eta`` on each axis.
        """
        g = np.broadcast_to(np.asarray(gain, float), (2,))
        if not np.all(np.isfinite(g)):
            raise ValidationError("gain", gain, "finite quantizer gains")
        G = self.G[k]
        return close_unity(G * np.diag(g), name=f"closed_gain_{k}", states=G.state_labels)  # u_q = diag(g) u

    def sector_corners_stable(self, k: int) -> bool:
        """Is the frozen loop at point ``k`` stable at the four corners of the sector box?"""
        lo, hi = 1 - self.eta, 1 + self.eta
        corners = [(a, b) for a in (lo[0], hi[0]) for b in (lo[1], hi[1])]
        return all(np.linalg.eigvals(self.closed_at_gain(k, c).A).real.max() < 0 for c in corners)

    def poles(self) -> np.ndarray:
        """(m, n) closed-loop eigenvalues at each point, sorted by real part (descending)."""
        out = []
        for s in self.closed:
            ev = np.linalg.eigvals(s.A)
            out.append(ev[np.argsort(-ev.real)])
        return np.array(out)

    def table(self) -> list[dict]:
        """One row per point: time, slowest closed-loop pole, per-axis margins, sensitivity peaks.

        ``gm*_db``, ``pm*_deg``, ``wgc*``: loop-at-a-time classical margins (on the grid);
        ``sm*``, ``S_peak_db``, ``T_peak``, ``circle_margin``: from exact L-infinity norms;
        ``dm*``, ``dgm*_db``, ``dpm*_deg``: loop-at-a-time balanced disk margins (exact);
        ``dm``, ``dgm_db``, ``dpm_deg``: the multiloop disk margin (both loops perturbed at once,
        the MIMO standard that loop-at-a-time margins overstate). ``corners_stable``: the loop
        closed through constant gains at the four corners of the sector box is stable
        (necessary for the circle criterion, not sufficient).
        """
        rows = []
        for k, t in enumerate(self.times):
            m = self.margins[k]
            ev = np.linalg.eigvals(self.closed[k].A)
            row = {"t": float(t), "max_re_pole": float(ev.real.max()), "nominal_stable": m["nominal_stable"]}
            for i in range(2):
                a = m["axes"][i]
                row |= {f"gm{i + 1}_db": a["gm_db"], f"pm{i + 1}_deg": a["pm_deg"], f"wgc{i + 1}": a["wgc"],
                        f"sm{i + 1}": a["sm"]}
            for i in range(2):
                d = m["axes"][i]["disk"]
                row |= {f"dm{i + 1}": d["alpha"], f"dgm{i + 1}_db": d["dgm_db"], f"dpm{i + 1}_deg": d["dpm_deg"]}
            d = m["disk"]
            row |= {"dm": d["alpha"], "dgm_db": d["dgm_db"], "dpm_deg": d["dpm_deg"],
                    "S_peak_db": m["S_peak_db"], "w_S_peak": m["w_S_peak"], "T_peak": m["T_peak"],
                    "w_T_peak": m["w_T_peak"], "circle_margin": m["circle_margin"], "circle_ok": m["circle_ok"],
                    "corners_stable": self.sector_corners_stable(k)}
            rows.append(row)
        return rows


def loop_at_a_time(G: ct.StateSpace, i: int) -> ct.StateSpace:
    """SISO loop ``L_i`` at input channel ``i`` with the other channel closed (``u_q[j] = u[j]``).

    ``G`` is ``du/du_q``; the returned loop is in the negative-feedback convention (``-G``).
    """
    if i not in (0, 1):
        raise ValidationError("i", i, "0 or 1")
    j = 1 - i
    E = np.zeros((2, 2))
    E[j, j] = 1.0
    Gc = ct.feedback(G, E, sign=+1)  # u_q[j] = ext[j] + u[j]: channel j closed
    Li = -Gc[i, i]
    return ct.ss(Li.A, Li.B, Li.C, Li.D, inputs=[f"{U_Q}[{i}]"], outputs=[f"-{U}[{i}]"], name=f"L{i + 1}")


def _loop_response(resp, i):
    """``L_i(jw)`` from ``G(jw)`` (2, 2, nw): channel ``j`` closed by ``u_q[j] = u[j]``."""
    j = 1 - i
    return -(resp[i, i] + resp[i, j] * resp[j, i] / (1.0 - resp[j, j]))


def _margins_siso(Lresp, omega, Li):
    gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(ct.frd(Lresp, omega))
    Si = ct.feedback(ct.ss([], [], [], [[1.0]]), Li)
    s_peak, wms = linf_norm(Si)
    return {
        "gm": float(gm), "gm_db": float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else math.inf,
        "pm_deg": float(pm), "sm": float(1.0 / s_peak), "wpc": float(wpc), "wgc": float(wgc),
        "wms": float(wms), "response": Lresp, "disk": disk_margin_siso(Li),
    }


def loop_margins(G: ct.StateSpace, eta, omega=None) -> dict:
    """Margins of the loop broken at the plant input.

    Parameters
    ----------
    G : control.StateSpace
        ``du/du_q`` (2x2), the linearised open loop.
    eta : array_like (2,)
        Sector bounds of the two quantizers.
    omega : array_like, optional
        Frequency grid, rad/s (default :data:`DEFAULT_OMEGA`), of the responses kept for the
        plots and of the classical gain and phase margins. The peaks do not depend on it.

    Returns
    -------
    dict
        ``axes``: per input channel (loop at a time), ``gm`` (absolute), ``gm_db``, ``pm_deg``,
        ``wgc``, ``wpc`` (rad/s, from ``control.stability_margins`` on the grid; ``inf``/``nan``
        when there is no crossing; ``gm < 1`` is a gain-decrease margin),
        ``sm = min_w |1 + L_i(jw)| = 1/||S_i||_inf`` (exact) and its frequency ``wms``,
        ``disk`` (:func:`~.norms.disk_margin_siso`) and ``response`` (``L_i(jw)`` on the grid);
        ``S_peak``, ``S_peak_db`` and ``w_S_peak``: ``||S||_inf``, ``S = (I + L)^-1``, and its
        frequency; ``T_peak``, ``w_T_peak``: ``||T||_inf``, ``T = L (I + L)^-1`` (both by
        :func:`~.norms.linf_norm`, exact); ``sigma_S``, ``sigma_T`` on the grid (for plots);
        ``disk``: the multiloop disk margin (:func:`~.norms.disk_margin_mimo`);
        ``circle_margin = 1 / (max(eta) T_peak)`` and ``circle_ok = circle_margin > 1``
        (circle criterion for the sector ``[1 - eta, 1 + eta]``, valid when the nominal closed
        loop is stable, which ``nominal_stable`` reports). For an unstable frozen loop the peaks
        are L-infinity norms (finite) and no margins.
    """
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, float)
    eta = np.asarray(eta, float).reshape(-1)
    if eta.size != 2 or not np.all((eta >= 0) & (eta < 1)):
        raise ValidationError("eta", eta, "two sector bounds in [0, 1)")
    L = -ct.ss(G)
    I2 = ct.ss([], [], [], np.eye(2))
    S = ct.feedback(I2, L)  # (I + L)^-1
    T = ct.feedback(L, I2)  # L (I + L)^-1
    resp = ct.frequency_response(G, omega).complex  # (2, 2, nw)
    s_S = ct.singular_values_response(S, omega).magnitude[0, 0]
    s_T = ct.singular_values_response(T, omega).magnitude[0, 0]
    poles = np.linalg.eigvals(S.A)
    nominal_stable = bool(poles.real.max() < 0)
    S_peak, wS = linf_norm(S)
    T_peak, wT = linf_norm(T)
    circle = 1.0 / (eta.max() * T_peak) if eta.max() > 0 else math.inf
    return {
        "axes": [_margins_siso(_loop_response(resp, i), omega, loop_at_a_time(G, i)) for i in range(2)],
        "S_peak": S_peak, "S_peak_db": float(20 * np.log10(S_peak)), "w_S_peak": wS,
        "T_peak": T_peak, "w_T_peak": wT, "sigma_S": s_S, "sigma_T": s_T,
        "disk": disk_margin_mimo(L, omega, poles=poles),
        "circle_margin": float(circle), "circle_ok": bool(nominal_stable and circle > 1.0),
        "nominal_stable": nominal_stable,
    }


def default_window(system, t_from: float = 0.5, t_to: float | None = None, orbit=None) -> tuple[float, float]:
    """The analysis window: ``[t_from, t_to]``, ``t_to`` defaulting to one reference period after ``t_from``.

    The period is ``2 pi / freq_1`` of the Config's reference (1.5068 s for the paper). With the
    disturbance (60) on, the loop is not periodic with it (the disturbance's joint period is
    0.628 s), so this is a window of the orbit, not one period of it. A diagram without a
    Config has no reference to read: give ``t_to``, or an orbit whose end is used.
    """
    try:
        t_from = float(t_from)
    except (TypeError, ValueError):
        raise ValidationError("t_from", t_from, "a finite time >= 0") from None
    if not (math.isfinite(t_from) and t_from >= 0):
        raise ValidationError("t_from", t_from, "a finite time >= 0")
    if t_to is None:
        if isinstance(system, Config):
            t_to = t_from + 2 * math.pi / system.reference.freq[0]
        elif orbit is not None:
            t_to = float(_orbit_arrays(orbit, None)[0][-1])
        else:
            raise ValidationError("t_to", t_to, "a time > t_from", hint="A diagram has no reference period to "
                                  "default to: pass t_to.")
    if not (math.isfinite(float(t_to)) and t_from < float(t_to)):
        raise ValidationError("t_to", t_to, f"a finite time > t_from = {t_from}")
    return t_from, float(t_to)


def _orbit_arrays(orbit, state_labels):
    """``(t, X)`` of an orbit: a SimulationResult (states matched by name) or a pair of arrays."""
    if isinstance(orbit, tuple) and len(orbit) == 2:
        t, X = (np.asarray(a, float) for a in orbit)
        if t.ndim != 1 or t.size < 1 or not np.all(np.diff(t) > 0):
            raise ValidationError("orbit", f"times of shape {t.shape}", "increasing sample times (1-D)")
        if state_labels is not None and X.shape != (t.size, len(state_labels)):
            raise ValidationError("orbit", f"states of shape {X.shape}",
                                  f"one row of {len(state_labels)} states (the system's order) per time")
        if not np.all(np.isfinite(X)):
            raise ValidationError("orbit", "states with non-finite entries", "a finite orbit")
        return t, X
    if hasattr(orbit, "x_p") and hasattr(orbit, "t"):
        if state_labels is None:
            return np.asarray(orbit.t), None
        return np.asarray(orbit.t), np.array([state_vector(orbit, k, state_labels) for k in range(orbit.n)])
    raise ValidationError("orbit", type(orbit).__name__, "a SimulationResult or a (t, X) pair of arrays")


def _orbit_at(system, cl, times, orbit, controller, estimator, dt):
    """Sample times (on the orbit's grid) and states at ``times``, in ``cl``'s state order."""
    times = np.atleast_1d(np.asarray(times, float))
    if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)) or np.any(times < 0):
        raise ValidationError("times", times, "a non-empty 1-D array of finite times >= 0")
    if orbit is None:
        if not isinstance(system, Config):
            orbit = _diagram_orbit(system, times, dt)
            tt = np.asarray(orbit.t)
            idx = np.clip(np.rint(times / dt).astype(int), 0, tt.size - 1)
            return tt[idx], np.array([state_vector(orbit, k, cl.state_labels) for k in idx])
        t, X, _res = orbit_states(system, times, cl.state_labels, controller, estimator, None, dt)
        return t, X
    if hasattr(orbit, "x_p") and hasattr(orbit, "t"):  # a SimulationResult: map only the samples used
        tt = np.asarray(orbit.t)
        idx = np.clip(np.rint((times - tt[0]) / (tt[1] - tt[0])).astype(int), 0, tt.size - 1)
        return tt[idx], np.array([state_vector(orbit, k, cl.state_labels) for k in idx])
    tt, XX = _orbit_arrays(orbit, cl.state_labels)
    if times.min() < tt[0] - 1e-12 or times.max() > tt[-1] + 1e-12:
        raise ValidationError("times", (float(times.min()), float(times.max())),
                              f"times within the orbit [{tt[0]:g}, {tt[-1]:g}]")
    idx = np.clip(np.searchsorted(tt, times), 1, tt.size - 1)
    idx = np.where(np.abs(tt[idx - 1] - times) <= np.abs(tt[idx] - times), idx - 1, idx)
    return tt[idx], XX[idx]


def _diagram_orbit(system, times, dt):
    """The orbit of a diagram, simulated compiled as it is (``mode="continuous"``, RK4 at ``dt``)."""
    from ..compiler import UncompilableBlockError
    from ..simulate import simulate

    n = max(1, math.ceil(float(np.max(times)) / dt - 1e-9))
    try:
        return simulate(system, T=n * dt, dt=dt, mode="continuous")
    except UncompilableBlockError as exc:
        raise ValidationError("orbit", None, "the orbit of the diagram (a SimulationResult or (t, X) arrays)",
                              hint=f"{exc} Simulate it with engine='control' and pass orbit=.") from None


def _uq_operating_point(cl, t, x):
    """``u_q`` of the closed loop at ``(t, x)``, from its outputs (the quantizer's output signal)."""
    labels = list(cl.output_labels)
    names = vec(U_Q) if set(vec(U_Q)) <= set(labels) else vec(U)
    if not set(names) <= set(labels):
        raise ValidationError("system", "a diagram without outputs u_q or u", "a closed loop that outputs u_q")
    y = np.asarray(cl.output(t, x, np.zeros(cl.ninputs)), float)
    return np.array([y[labels.index(n)] for n in names])


def linearize_open(cl, ol, t: float, x, eps: float = 1e-8) -> ct.StateSpace:
    """``G = du/du_q`` of the loop broken at the plant input, at ``(t, x)`` of the closed loop ``cl``.

    ``control.linearize`` of the open loop ``ol`` (:func:`open_at_plant_input`) at the state
    ``x`` and the closed loop's ``u_q`` there; the quantizer as gain 1 closes it
    (``u_q = u``: ``A + B (I - D)^-1 C`` is the closed loop's Jacobian).
    """
    lin = ct.linearize(ol, x, _uq_operating_point(cl, t, x), t=float(t), eps=eps)
    if not (np.all(np.isfinite(lin.A)) and np.all(np.isfinite(lin.C))):
        raise ValidationError("times", float(t), "points of the orbit where the loop is finite")
    return ct.ss(lin.A, lin.B, lin.C, lin.D, inputs=vec(U_Q), outputs=vec(U), states=list(cl.state_labels))


def close_unity(G: ct.StateSpace, name: str | None = None, states=None) -> ct.StateSpace:
    """The loop ``G = du/du_q`` closed by ``u_q = u`` (quantizer gain 1): ``control.feedback`` with +1.

    No inputs or outputs are kept: the closed loop of the frozen-time analysis is autonomous.
    ``states`` names its states (default ``G``'s).
    """
    cl = ct.feedback(G, np.eye(2), sign=+1)
    return ct.ss(cl.A, np.zeros((G.nstates, 0)), np.zeros((0, G.nstates)), np.zeros((0, 0)),
                 states=list(G.state_labels if states is None else states), name=name)


def frozen_linearization(system, times=None, controller: str = "ppc", estimator: str = "mlp",
                         t_from: float = 0.5, t_to: float | None = None, n_points: int = 8, dt: float = 1e-5,
                         omega=None, eps: float = 1e-8, orbit=None, eta=None) -> FrozenLinearization:
    """Linearise the closed loop (quantizer as gain) at points of its orbit, with ``control.linearize``.

    Parameters
    ----------
    system : Config or control.InterconnectedSystem
        A configuration (the built-in loop of ``controller`` and ``estimator``, its orbit
        simulated here) or a closed-loop diagram wired by signal name, with a user's blocks
        in it if need be (then ``orbit`` is needed). The loop is broken at the block that
        makes ``u_q`` (:func:`open_at_plant_input`); states are found by name.
    times : array_like, optional
        Times of the points. Default: ``n_points`` times evenly spread over the window
        :func:`default_window` (one reference period from ``t_from``, after the funnel's
        transient: ``exp(-l t_from)`` is 5e-5 at 0.5).
    controller, estimator
        The structure of a Config's loop (see :func:`memsgyro_ctrl.build_closed_loop`).
    t_from, t_to, n_points
        The default grid.
    dt : float
        Step of the simulation that gives a Config's orbit.
    omega : array_like, optional
        Frequency grid of the plotted responses and of the classical margins (rad/s).
    eps : float
        Step of ``control.linearize``'s forward differences. The law's boundary layer makes the
        loop sharply curved on the sense axis (an entry of A of about -3e5 changes by 6 % between
        central differences of step 1e-4 and 1e-6), so the default is 1e-8, below
        python-control's 1e-6 (whose error there is about 2e-3 of the largest entry).
    orbit : SimulationResult or (t, X), optional
        The orbit to linearise along (a result's states are matched to the system's by name;
        arrays are in the system's state order). Default: a Config's own run.
    eta : float or array_like (2,), optional
        Sector bound of the quantizer per axis. Default: from the Config, or from the
        ``level_ratio`` parameter of a diagram's ``u_q`` block.

    Returns
    -------
    FrozenLinearization

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> fl = mg.analysis.frozen_linearization(mg.presets.paper(), times=[0.6], dt=1e-4)
    >>> fl.closed[0].nstates, bool(fl.margins[0]["nominal_stable"])
    (8, True)
    """
    cl = _diagram_system(system, controller, estimator)
    if times is None:
        if not (isinstance(n_points, (int, np.integer)) and n_points >= 1):
            raise ValidationError("n_points", n_points, "a whole number >= 1")
        t_from, t_to = default_window(system, t_from, t_to, orbit)
        times = np.linspace(t_from, t_to, n_points, endpoint=False) if n_points > 1 else np.array([t_from])
    ol = open_at_plant_input(cl)
    t, X = _orbit_at(system, cl, times, orbit, controller, estimator, dt)
    eta = _sector_eta(system, cl, eta)
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, float)
    Gs = [linearize_open(cl, ol, float(tk), X[k], eps) for k, tk in enumerate(t)]
    closed = [close_unity(G, f"closed_{k}") for k, G in enumerate(Gs)]
    margins = [loop_margins(G, eta, omega) for G in Gs]
    for k, G in enumerate(Gs):
        G.name = f"G_{k}"
    return FrozenLinearization(times=np.asarray(t), states=X, closed=closed, G=Gs, eta=eta,
                               state_labels=list(cl.state_labels), omega=omega, margins=margins)


def _sector_eta(system, cl, eta=None) -> np.ndarray:
    """Sector bounds of the LQ per axis: given, from a Config, or from a diagram's quantizer block's parameters."""
    if eta is not None:
        e = np.broadcast_to(np.asarray(eta, float), (2,)).copy()
        if not np.all((e >= 0) & (e < 1)):
            raise ValidationError("eta", eta, "sector bounds in [0, 1)")
        return e
    if isinstance(system, Config):
        return np.array([sector_bound(d) for d in system.quantizer.level_ratio])
    for s in cl.syslist:
        if set(vec(U_Q)) <= set(s.output_labels):
            d = (getattr(s, "params", None) or {}).get("level_ratio")
            if d is not None:
                return np.array([sector_bound(float(v)) for v in np.broadcast_to(np.asarray(d, float), (2,))])
    raise ValidationError("system", "a diagram whose u_q block has no level_ratio parameter",
                          "a diagram whose quantizer block carries params['level_ratio']",
                          hint="Pass eta= (the sector bound, (1 - d)/(1 + d) for the LQ of ratio d).")
