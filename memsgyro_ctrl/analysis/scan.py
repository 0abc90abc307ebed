"""A dense frozen-time scan of the loop along a window of its orbit.

The 24 points of :func:`~.linearize.frozen_linearization` are samples: between two of them
the frozen loop can go unstable and come back (next to the law's boundary layer, where the
local gain of (45) changes fastest, in intervals a few ms long). :func:`frozen_scan` linearises
at ``n`` points (10,000 by default) and reports where the frozen loop is stable, the unstable
intervals, and the margins along the window, each from an exact norm.

A frozen-time picture is only a heuristic for a time-varying loop: a loop whose frozen
linearisations are all stable can be unstable, and one that is unstable at some frozen
instants can be exponentially stable, which the Floquet analysis of the disturbance-free orbit
(:func:`~.floquet.orbit_floquet`) shows for this loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from ..errors import ValidationError
from ..params import Config
from ..signals import E_V, U_Q, U, V, vec
from .linearize import (
    DEFAULT_OMEGA,
    _diagram_system,
    _orbit_at,
    _sector_eta,
    default_window,
    open_at_plant_input,
)
from .norms import _dm_from_alpha, _freq_response, linf_norm, mu_peak

__all__ = ["SCAN_COLUMNS", "FrozenScan", "frozen_scan"]

#: The columns of :attr:`FrozenScan.table`, with their units.
SCAN_COLUMNS = {
    "t": "time of the point [s]",
    "max_re_pole": "largest real part of the frozen closed loop's poles [1/s]",
    "stable": "the frozen closed loop (quantizer as gain 1) is stable",
    "w_slow": "imaginary part of that pole [rad/s]",
    "S_peak_db": "||S||_inf, S = (I + L)^-1 [dB] (exact)",
    "w_S_peak": "its frequency [rad/s]",
    "T_peak": "||T||_inf, T = L (I + L)^-1 [-] (exact)",
    "circle_margin": "1/(max(eta) ||T||_inf) [-]; > 1: the circle test for the LQ's sector holds",
    "pm1_deg": "phase margin of the drive loop at a time [deg] (grid)",
    "pm2_deg": "phase margin of the sense loop at a time [deg] (grid)",
    "dm1": "balanced disk margin of the drive loop at a time [-] (exact)",
    "dm2": "balanced disk margin of the sense loop at a time [-] (exact)",
    "dm": "multiloop balanced disk margin, both loops at once [-]",
    "dgm_db": "its gain margin [dB]",
    "dpm_deg": "its phase margin [deg]",
    "in_layer1": "|e_v1 v1| < beta1: the drive axis in the law's boundary layer",
    "in_layer2": "|e_v2 v2| < beta1: the sense axis in the law's boundary layer",
}


def _phase_margins(Lw, omega):
    """Smallest phase margin of SISO responses ``Lw`` (m, nw) at their gain crossovers on the grid (deg).

    Crossovers of ``|L| = 1`` are located by linear interpolation of ``log |L|`` in ``log w`` and
    the phase interpolated there; ``inf`` where the gain never crosses 1. (The same as
    ``control.stability_margins`` on an FRD, which the tests check; that call takes about 40 ms a
    loop, too slow for 10^4 points.)
    """
    lg = np.log(np.abs(Lw))
    out = np.full(Lw.shape[0], math.inf)
    for r in range(Lw.shape[0]):
        k = np.nonzero(np.sign(lg[r, :-1]) * np.sign(lg[r, 1:]) <= 0)[0]
        k = k[lg[r, k] != lg[r, k + 1]]
        if k.size == 0:
            continue
        f = lg[r, k] / (lg[r, k] - lg[r, k + 1])
        ph0 = np.angle(Lw[r, k])
        dph = np.angle(Lw[r, k + 1] / Lw[r, k])
        ph = ph0 + f * dph
        pm = np.degrees(np.mod(ph + math.pi, 2 * math.pi))  # 180 + phase, wrapped to [0, 360)
        pm = np.where(pm > 180, pm - 360, pm)
        out[r] = pm[np.argmin(np.abs(pm))]
    return out


def _point_margins(A, B, C, D, eta_max, omega, poles):
    """The scan's margins at one point, from ``G = (A, B, C, D)`` (du/du_q)."""
    I2 = np.eye(2)
    Mi = np.linalg.inv(I2 - D)  # S = (I - G)^-1 = (I + L)^-1
    As = A + B @ Mi @ C
    Bs, Cs, Ds = B @ Mi, Mi @ C, Mi
    S_peak, wS = linf_norm((As, Bs, Cs, Ds))
    T_peak, _ = linf_norm((As, Bs, -Cs, I2 - Ds))
    Gw = _freq_response((A, B, C, D), omega)  # (nw, 2, 2)
    Lw = np.empty((2, omega.size), complex)
    dm_i = np.empty(2)
    for i in range(2):
        j = 1 - i
        Lw[i] = -(Gw[:, i, i] + Gw[:, i, j] * Gw[:, j, i] / (1.0 - Gw[:, j, j]))
        # the loop at channel i, channel j closed: S_i - 1/2 as a state space, for the exact disk margin
        Ej = np.zeros((2, 2))
        Ej[j, j] = 1.0
        Mj = np.linalg.inv(I2 - D @ Ej)
        Ac = A + B @ Ej @ Mj @ C
        bi = (B + B @ Ej @ Mj @ D)[:, [i]]
        ci = (Mj @ C)[[i], :]
        di = (Mj @ D)[i, i]
        # L_i = -(ci, bi, di): S_i = 1/(1 + L_i) = 1/(1 - g_i)
        si = 1.0 / (1.0 - di)
        Asi = Ac + bi @ ci * si
        g, _ = linf_norm((Asi, bi * si, ci * si, np.array([[si - 0.5]])))
        dm_i[i] = 1.0 / g
    pm = _phase_margins(Lw, omega)
    # multiloop disk margin: mu of S - I/2 on the grid and the closed-loop poles' frequencies, refined
    best, _ = mu_peak((As, Bs, Cs, Ds - 0.5 * I2), omega, poles, refine=1)
    dm = 1.0 / best
    dgm, dpm = _dm_from_alpha(dm)
    return {"S_peak_db": 20 * math.log10(S_peak), "w_S_peak": wS, "T_peak": T_peak,
            "circle_margin": 1.0 / (eta_max * T_peak) if eta_max > 0 else math.inf,
            "pm1_deg": float(pm[0]), "pm2_deg": float(pm[1]), "dm1": float(dm_i[0]), "dm2": float(dm_i[1]),
            "dm": dm, "dgm_db": dgm, "dpm_deg": dpm}


def _intervals(t, max_re, t_from, t_to):
    """Unstable intervals from the sign of ``max_re`` at the points, ends by linear interpolation."""
    bad = max_re >= 0
    out = []
    k = 0
    n = t.size
    while k < n:
        if not bad[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and bad[j + 1]:
            j += 1
        a = t_from if k == 0 else t[k - 1] + (t[k] - t[k - 1]) * (-max_re[k - 1]) / (max_re[k] - max_re[k - 1])
        b = t_to if j == n - 1 else t[j] + (t[j + 1] - t[j]) * max_re[j] / (max_re[j] - max_re[j + 1])
        out.append((float(a), float(b)))
        k = j + 1
    return out


@dataclass
class FrozenScan:
    """The frozen loop at many points of a window of the orbit.

    Attributes
    ----------
    table : pandas.DataFrame
        One row a point, the columns of :data:`SCAN_COLUMNS` (margins only where asked for).
    window : tuple of float
        ``(t_from, t_to)``.
    eta : ndarray (2,)
        Sector bound of the LQ per axis.
    unstable_intervals : list of (float, float)
        Where the frozen closed loop is unstable, ends interpolated between the points.
    info : dict
        ``n``, ``eps``, ``margins``, ``elapsed_s``.
    """

    table: object
    window: tuple
    eta: np.ndarray
    unstable_intervals: list
    info: dict = field(default_factory=dict)

    @property
    def stable_fraction(self) -> float:
        """Fraction of the points (evenly spaced: of the window's time) where the frozen loop is stable."""
        return float(self.table["stable"].mean())

    def extremes(self) -> dict:
        """Min, median and max of each margin over the stable points (and of ``max_re_pole`` over all)."""
        st = self.table[self.table["stable"]]
        out = {"max_re_pole": (float(self.table["max_re_pole"].min()), float(self.table["max_re_pole"].median()),
                               float(self.table["max_re_pole"].max()))}
        for c in ("pm1_deg", "pm2_deg", "dm1", "dm2", "dm", "dgm_db", "dpm_deg", "S_peak_db", "T_peak",
                  "circle_margin"):
            if c in st and len(st):
                v = st[c].to_numpy(float)
                out[c] = (float(v.min()), float(np.median(v)), float(v.max()))
        return out

    def layer_intervals(self, axis: int = 1) -> list:
        """Intervals where axis ``axis`` (0 drive, 1 sense) is in the law's boundary layer (sample ends)."""
        col = f"in_layer{axis + 1}"
        if col not in self.table:
            return []
        t = self.table["t"].to_numpy()
        m = self.table[col].to_numpy(bool)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m.astype(int), [0]])))
        return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2])]

    def plot(self, quantity: str = "max_re_pole", ax=None, mark: bool = True, **kw):
        """One column of the table against time, unstable intervals shaded, boundary layer marked.

        Parameters
        ----------
        quantity : str
            A column of :attr:`table` (see :data:`SCAN_COLUMNS`). Margins are drawn over the
            stable points only.
        ax : matplotlib Axes, optional
        mark : bool
            Shade the unstable intervals and mark the sense axis's boundary layer (once per axes:
            pass ``False`` for a second curve on the same axes).
        **kw
            Passed to ``ax.plot``.

        Returns
        -------
        matplotlib Axes
        """
        import matplotlib.pyplot as plt

        if quantity not in self.table or quantity in ("t", "stable") or quantity.startswith("in_layer"):
            raise ValidationError("quantity", quantity, "a numeric column of the scan's table: "
                                  + ", ".join(c for c in self.table.columns if c not in ("t", "stable")
                                              and not c.startswith("in_layer")))
        ax = plt.gca() if ax is None else ax
        t = self.table["t"].to_numpy()
        y = self.table[quantity].to_numpy(float)
        if quantity != "max_re_pole":  # margins mean nothing where the frozen loop is unstable
            y = np.where(self.table["stable"].to_numpy(bool), y, np.nan)
        kw.setdefault("lw", 1.0)
        ax.plot(t, y, label=kw.pop("label", SCAN_COLUMNS.get(quantity, quantity)), **kw)
        if mark:
            for k, (a, b) in enumerate(self.unstable_intervals):
                ax.axvspan(a, b, color="r", alpha=0.25, lw=0, label="frozen loop unstable" if k == 0 else None)
            for k, (a, b) in enumerate(self.layer_intervals(1)):
                ax.axvspan(a, max(b, a + 1e-4), ymin=0, ymax=0.04, color="k", alpha=0.8, lw=0,
                           label="sense axis in the boundary layer |e_v2 v2| < beta1" if k == 0 else None)
        if quantity == "max_re_pole":
            ax.axhline(0, color="k", lw=0.7)
            ax.set_yscale("symlog", linthresh=10.0)
        ax.set_xlabel("t [s] (point of the orbit, frozen)")
        unit = SCAN_COLUMNS.get(quantity, "").rsplit("[", 1)
        name = "max Re(frozen pole)" if quantity == "max_re_pole" else quantity
        ax.set_ylabel(f"{name} [{unit[1].split(']')[0]}]" if len(unit) == 2 else name)
        ax.set_xlim(*self.window)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7.5, loc="best")
        return ax

    def plot_summary(self, axes=None):
        """Four panels against time: slowest pole, phase and disk margins, ``|S|`` peak, circle margin.

        Returns the array of four Axes (``axes``, or a new figure's).
        """
        import matplotlib.pyplot as plt

        if axes is None:
            _fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True, constrained_layout=True)
        axes = np.asarray(axes).ravel()
        if axes.size != 4:
            raise ValidationError("axes", f"{axes.size} axes", "four axes")
        self.plot("max_re_pole", ax=axes[0], color="C4")
        axes[0].set_title(f"Frozen-time scan, {len(self.table)} points: stable over "
                          f"{100 * self.stable_fraction:.1f} % of [{self.window[0]:g}, {self.window[1]:.4g}] s")
        if "pm1_deg" in self.table:
            self.plot("pm1_deg", ax=axes[1], color="C0", label="PM1, drive loop at a time")
            self.plot("pm2_deg", ax=axes[1], mark=False, color="C1", label="PM2, sense loop at a time")
            self.plot("dpm_deg", ax=axes[1], mark=False, color="k", label="disk phase margin, both loops at once")
            axes[1].set_ylabel("phase margin [deg]")
            self.plot("S_peak_db", ax=axes[2], color="C3", label="||S||_inf (exact)")
            axes[2].set_ylabel("sensitivity peak [dB]")
            self.plot("circle_margin", ax=axes[3], color="C5", label="circle margin 1/(eta ||T||_inf)")
            axes[3].axhline(1.0, color="r", ls="--", lw=1, label="circle test limit (1)")
            axes[3].set_yscale("log")
            axes[3].set_ylabel("circle margin [-]")
            axes[3].legend(fontsize=7.5)
        for ax in axes[:-1]:
            ax.set_xlabel("")
        return axes


def frozen_scan(system, t_from: float = 0.5, t_to: float | None = None, n: int = 10000, *,
                controller: str = "ppc", estimator: str = "mlp", orbit=None, dt: float = 1e-5,
                eps: float = 1e-8, margins: bool = True, omega=None, eta=None) -> FrozenScan:
    """Linearise the loop at ``n`` evenly spaced points of ``[t_from, t_to]`` and tell where it is stable.

    Parameters
    ----------
    system : Config or control.InterconnectedSystem
        As in :func:`~.linearize.frozen_linearization`: a configuration (its orbit simulated by
        the fast engine, quantizer off) or a closed-loop diagram with ``orbit``.
    t_from, t_to : float
        The window (:func:`~.linearize.default_window`: one reference period by default; with
        the disturbance on, a window, not a period).
    n : int
        Number of points (``t_from + k (t_to - t_from)/n``, ``k = 0..n-1``).
    controller, estimator, orbit, dt, eps, eta
        See :func:`~.linearize.frozen_linearization`.
    margins : bool
        Also compute the margins at every point (about 10 ms a point; without them 5 ms).
    omega : array_like, optional
        Grid of the phase margins and of the multiloop disk margin's search (rad/s).

    Returns
    -------
    FrozenScan

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> sc = mg.analysis.frozen_scan(mg.presets.paper(), t_from=0.6, t_to=0.61, n=5, dt=1e-4)
    >>> sc.stable_fraction, sc.unstable_intervals, len(sc.table)
    (1.0, [], 5)
    """
    import time

    import pandas as pd

    t0 = time.perf_counter()
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValidationError("n", n, "a whole number >= 2")
    cl = _diagram_system(system, controller, estimator)
    t_from, t_to = default_window(system, t_from, t_to, orbit)
    times = t_from + (t_to - t_from) * np.arange(n) / n
    ol = open_at_plant_input(cl)
    t, X = _orbit_at(system, cl, times, orbit, controller, estimator, dt)
    eta = _sector_eta(system, cl, eta)
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, float)
    labels = list(cl.output_labels)
    uq_names = vec(U_Q) if set(vec(U_Q)) <= set(labels) else vec(U)
    iu = [labels.index(s) for s in uq_names]
    beta1 = _boundary_layer(system, cl)
    ilay = ([labels.index(s) for s in vec(E_V) + vec(V)]
            if beta1 is not None and set(vec(E_V) + vec(V)) <= set(labels) else None)
    rows = []
    for k, tk in enumerate(t):
        y = np.asarray(cl.output(float(tk), X[k], np.zeros(cl.ninputs)), float)
        lin = ct.linearize(ol, X[k], y[iu], t=float(tk), eps=eps)
        A, B, C, D = (np.asarray(m, float) for m in (lin.A, lin.B, lin.C, lin.D))
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(C))):
            raise ValidationError("times", float(tk), "points of the orbit where the loop is finite")
        Acl = A + B @ np.linalg.solve(np.eye(2) - D, C)
        ev = np.linalg.eigvals(Acl)
        ks = int(np.argmax(ev.real))
        row = {"t": float(tk), "max_re_pole": float(ev.real[ks]), "stable": bool(ev.real[ks] < 0),
               "w_slow": float(abs(ev.imag[ks]))}
        if margins:
            row |= _point_margins(A, B, C, D, float(eta.max()), omega, ev)
        if ilay is not None:
            ev_, v_ = y[ilay[:2]], y[ilay[2:]]
            row |= {"in_layer1": bool(abs(ev_[0] * v_[0]) < beta1[0]), "in_layer2": bool(abs(ev_[1] * v_[1]) < beta1[1])}
        rows.append(row)
    table = pd.DataFrame(rows)
    mr = table["max_re_pole"].to_numpy()
    return FrozenScan(table=table, window=(t_from, t_to), eta=eta,
                      unstable_intervals=_intervals(table["t"].to_numpy(), mr, t_from, t_to),
                      info={"n": n, "eps": eps, "margins": margins, "elapsed_s": time.perf_counter() - t0})


def _boundary_layer(system, cl):
    """``beta1`` per axis of the law (45): from a Config, or the ``beta1`` parameter of the block making ``u``."""
    if isinstance(system, Config):
        return np.asarray(system.law.beta1, float)
    for s in cl.syslist:
        if set(vec(U)) <= set(s.output_labels):
            b = (getattr(s, "params", None) or {}).get("beta1")
            if b is not None:
                return np.broadcast_to(np.asarray(b, float), (2,))
    return None
