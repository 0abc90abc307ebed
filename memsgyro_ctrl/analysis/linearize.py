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

from .. import blocks
from ..blocks._common import check_choice
from ..closed_loop import CONTROLLERS, ESTIMATORS, build_closed_loop
from ..errors import ValidationError
from ..kernels.quantizers import sector_bound
from ..params import Config
from ..signals import U_Q, U, vec

__all__ = [
    "DEFAULT_OMEGA",
    "FrozenLinearization",
    "build_open_loop",
    "frozen_linearization",
    "loop_at_a_time",
    "loop_margins",
    "orbit_states",
    "state_vector",
]

#: Default frequency grid of the loop analysis, rad/s.
DEFAULT_OMEGA = np.logspace(-1, 5, 1500)


def _check_cfg(cfg):
    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")


def build_open_loop(cfg: Config, controller: str = "ppc", estimator: str = "mlp",
                    name: str | None = None) -> ct.InterconnectedSystem:
    """The closed loop without its quantizer: input ``u_q``, output ``u`` (loop broken at the plant input).

    Parameters
    ----------
    cfg : Config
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
    _check_cfg(cfg)
    check_choice("controller", controller, CONTROLLERS)
    check_choice("estimator", estimator, ESTIMATORS)
    est = blocks.mlp_estimator(cfg) if estimator == "mlp" else blocks.rbf_estimator(cfg)
    if controller == "ppc":
        syslist = [blocks.gyroscope(cfg), blocks.reference(cfg), blocks.ppc(cfg), blocks.dsc_filter(cfg), est,
                   blocks.ppc_law(cfg)]
    else:
        syslist = [blocks.gyroscope(cfg), blocks.reference(cfg), est, blocks.backstepping(cfg)]
    return ct.interconnect(syslist, inplist=vec(U_Q), inputs=vec(U_Q), outlist=vec(U), outputs=vec(U), check_unused=False,
                           name=name or f"{controller}_{estimator}_open_at_u")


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
        cands = [lab[m + 1:] for m in range(len(lab)) if lab[m] == "_"]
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
        Kg = np.diag(g)
        M = np.linalg.solve(np.eye(2) - G.D @ Kg, G.C)
        return ct.ss(G.A + G.B @ Kg @ M, np.zeros((G.nstates, 0)), np.zeros((0, G.nstates)), np.zeros((0, 0)),
                     states=G.state_labels, name=f"closed_gain_{k}")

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

        ``corners_stable``: the loop closed through constant gains at the four corners of the
        sector box is stable (necessary for the circle criterion, not sufficient).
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
            row |= {"S_peak_db": m["S_peak_db"], "w_S_peak": m["w_S_peak"], "T_peak": m["T_peak"],
                    "circle_margin": m["circle_margin"], "circle_ok": m["circle_ok"],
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


def _margins_siso(Lresp, omega):
    gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(ct.frd(Lresp, omega))
    d = np.abs(1 + Lresp)
    return {
        "gm": float(gm), "gm_db": float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else math.inf,
        "pm_deg": float(pm), "sm": float(d.min()), "wpc": float(wpc), "wgc": float(wgc),
        "wms": float(omega[np.argmin(d)]), "response": Lresp,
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
        Frequency grid, rad/s (default :data:`DEFAULT_OMEGA`).

    Returns
    -------
    dict
        ``axes``: per input channel (loop at a time), ``gm`` (absolute), ``gm_db``, ``pm_deg``,
        ``wgc``, ``wpc`` (rad/s, from ``control.stability_margins`` on the grid; ``inf``/``nan``
        when there is no crossing; ``gm < 1`` is a gain-decrease margin), ``sm = min |1 + L_i(jw)|``
        and ``response`` (``L_i(jw)`` on the grid); ``S_peak_db`` and ``w_S_peak``:
        peak of ``sigma_max(S(jw))``, ``S = (I + L)^-1``; ``T_peak``: peak of ``sigma_max(T(jw))``;
        ``circle_margin = 1 / (max(eta) T_peak)`` and ``circle_ok = circle_margin > 1``
        (circle criterion for the sector ``[1 - eta, 1 + eta]``, valid when the nominal closed
        loop is stable, which ``nominal_stable`` reports).
    """
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, float)
    eta = np.asarray(eta, float).reshape(-1)
    if eta.size != 2 or not np.all((eta >= 0) & (eta < 1)):
        raise ValidationError("eta", eta, "two sector bounds in [0, 1)")
    resp = G(1j * omega)  # (2, 2, nw)
    I2 = np.eye(2)
    s_S = np.empty(omega.size)
    s_T = np.empty(omega.size)
    for k in range(omega.size):
        Lk = -resp[:, :, k]
        S = np.linalg.inv(I2 + Lk)
        s_S[k] = np.linalg.svd(S, compute_uv=False)[0]
        s_T[k] = np.linalg.svd(Lk @ S, compute_uv=False)[0]
    Acl = G.A + G.B @ np.linalg.solve(I2 - G.D, G.C)  # u_q = u closes the loop
    nominal_stable = bool(np.max(np.linalg.eigvals(Acl).real) < 0)
    kS = int(np.argmax(s_S))
    T_peak = float(s_T.max())
    circle = 1.0 / (eta.max() * T_peak) if eta.max() > 0 else math.inf
    return {
        "axes": [_margins_siso(_loop_response(resp, i), omega) for i in range(2)],
        "S_peak": float(s_S[kS]), "S_peak_db": float(20 * np.log10(s_S[kS])), "w_S_peak": float(omega[kS]),
        "T_peak": T_peak, "w_T_peak": float(omega[int(np.argmax(s_T))]), "sigma_S": s_S, "sigma_T": s_T,
        "circle_margin": float(circle), "circle_ok": bool(nominal_stable and circle > 1.0),
        "nominal_stable": nominal_stable,
    }


def frozen_linearization(cfg: Config, times=None, controller: str = "ppc", estimator: str = "mlp",
                         t_from: float = 0.5, t_to: float | None = None, n_points: int = 8, dt: float = 1e-5,
                         omega=None, eps: float = 1e-8) -> FrozenLinearization:
    """Linearise the closed loop (quantizer as gain) at points of its orbit, with ``control.linearize``.

    Parameters
    ----------
    cfg : Config
    times : array_like, optional
        Times of the points. Default: ``n_points`` times evenly spread over one reference
        period from ``t_from`` (after the funnel's transient: ``exp(-l t_from)`` is 5e-5 at 0.5).
    controller, estimator
        The structure (see :func:`memsgyro_ctrl.build_closed_loop`).
    t_from, t_to, n_points
        The default grid (``t_to`` defaults to ``t_from`` plus one period ``2 pi / freq_1``).
    dt : float
        Step of the simulation that gives the orbit.
    omega : array_like, optional
        Frequency grid of the margins (rad/s).
    eps : float
        Step of ``control.linearize``'s forward differences. The law's boundary layer makes the
        loop sharply curved on the sense axis (an entry of A of about -3e5 changes by 6 % between
        central differences of step 1e-4 and 1e-6), so the default is 1e-8, below
        python-control's 1e-6 (whose error there is about 2e-3 of the largest entry).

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
    _check_cfg(cfg)
    if times is None:
        if not (isinstance(n_points, (int, np.integer)) and n_points >= 1):
            raise ValidationError("n_points", n_points, "a whole number >= 1")
        if t_to is None:
            t_to = t_from + 2 * math.pi / cfg.reference.freq[0]
        if not (0 <= t_from < t_to):
            raise ValidationError("t_to", t_to, f"a time > t_from = {t_from}")
        times = np.linspace(t_from, t_to, n_points, endpoint=False) if n_points > 1 else np.array([t_from])
    cl = build_closed_loop(cfg, controller, estimator, quantizer=None)
    ol = build_open_loop(cfg, controller, estimator)
    if list(ol.state_labels) != list(cl.state_labels):  # pragma: no cover - a wiring contract
        raise RuntimeError("the open loop and the closed loop order their states differently")
    t, X, res = orbit_states(cfg, times, cl.state_labels, controller, estimator, None, dt)
    closed, Gs, margins = [], [], []
    eta = np.array([sector_bound(d) for d in cfg.quantizer.level_ratio])
    uidx = [res.t.searchsorted(tk - 1e-12) for tk in t]
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, float)
    for k, tk in enumerate(t):
        lin_cl = ct.linearize(cl, X[k], [], t=float(tk), eps=eps)
        u_op = res.u[uidx[k]]
        lin_ol = ct.linearize(ol, X[k], u_op, t=float(tk), eps=eps)
        for s in (lin_cl, lin_ol):
            if not (np.all(np.isfinite(s.A)) and np.all(np.isfinite(s.C))):
                raise ValidationError("times", float(tk), "points of the orbit where the loop is finite")
        closed.append(lin_cl)
        Gs.append(ct.ss(lin_ol.A, lin_ol.B, lin_ol.C, lin_ol.D, inputs=vec(U_Q), outputs=vec(U),
                        states=list(cl.state_labels), name=f"G_{k}"))
        margins.append(loop_margins(Gs[-1], eta, omega))
    return FrozenLinearization(times=np.asarray(t), states=X, closed=closed, G=Gs, eta=eta,
                               state_labels=list(cl.state_labels), omega=omega, margins=margins)
