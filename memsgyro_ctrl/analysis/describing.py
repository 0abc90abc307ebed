"""The logarithmic quantizer (5) as a describing-function nonlinearity.

For a static odd nonlinearity the describing function is real,

    N(A) = (1/(pi A)) int_0^{2 pi} Q(A sin th) sin th dth = (4/(pi A)) int_0^{pi/2} Q(A sin th) sin th dth.

The LQ is a staircase: it jumps by ``J_r`` where ``|u|`` crosses the lower edge ``e_r`` of
cell r (``J_1 = u_1``, ``J_r = u_r - u_{r-1}``), so, exactly,

    N(A) = (4/(pi A)) sum_{r: e_r < A} J_r sqrt(1 - (e_r/A)^2).

Edges and levels come from the kernels (:func:`~memsgyro_ctrl.kernels.quantizers.log_cell_lower`,
:func:`~memsgyro_ctrl.kernels.quantizers.log_quantize`); nothing of (5) is retyped.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ..errors import ValidationError
from ..kernels.quantizers import log_cell_lower, log_level_index, log_quantize, sector_bound
from ..params import Config

__all__ = ["LogQuantizerNonlinearity", "describing_function_numeric", "limit_cycles", "sector"]


def sector(level_ratio: float) -> tuple[float, float]:
    """The sector ``[1 - eta, 1 + eta]`` of the LQ, ``eta = (1 - d)/(1 + d)`` (Lemma 1, erratum E2)."""
    d = float(level_ratio)
    if not (0.0 < d < 1.0):
        raise ValidationError("level_ratio", level_ratio, "a number in (0, 1)")
    eta = sector_bound(d)
    return 1.0 - eta, 1.0 + eta


class LogQuantizerNonlinearity(ct.DescribingFunctionNonlinearity):
    """The logarithmic quantizer (5) of one axis, for python-control's describing-function tools.

    Parameters
    ----------
    u_min : float
        Smallest level ``u_1`` (> 0).
    level_ratio : float
        ``d`` in (0, 1), the ratio of successive levels (the paper's delta).
    levels : int or None
        N, the number of positive levels; ``None``: unbounded.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> F = mg.analysis.LogQuantizerNonlinearity(0.5, 0.9, None)
    >>> F(0.5), F(-0.5), F.describing_function(0.3)
    (0.5, -0.5, 0.0)
    >>> lo, hi = F.sector
    >>> bool(lo <= F.describing_function(123.4) <= hi)
    True
    """

    def __init__(self, u_min: float = 0.5, level_ratio: float = 0.9, levels: int | None = None):
        super().__init__()
        try:
            u_min = float(u_min)
        except (TypeError, ValueError):
            raise ValidationError("u_min", u_min, "a finite number > 0") from None
        if not (math.isfinite(u_min) and u_min > 0):
            raise ValidationError("u_min", u_min, "a finite number > 0")
        self.sector = sector(level_ratio)
        if levels is not None and (isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 1):
            raise ValidationError("levels", levels, "a whole number >= 1, or None for unbounded")
        self.u_min = u_min
        self.level_ratio = float(level_ratio)
        self.levels = None if levels is None else int(levels)
        self.eta = sector_bound(self.level_ratio)

    @classmethod
    def from_config(cls, cfg: Config, axis: int = 0) -> LogQuantizerNonlinearity:
        """The LQ of axis ``axis`` (0 drive, 1 sense) of a configuration."""
        if not isinstance(cfg, Config):
            raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config")
        if axis not in (0, 1):
            raise ValidationError("axis", axis, "0 (drive) or 1 (sense)")
        q = cfg.quantizer
        return cls(q.u_min[axis], q.level_ratio[axis], q.levels)

    @property
    def _N(self) -> float:
        return math.inf if self.levels is None else float(self.levels)

    @property
    def dead_zone(self) -> float:
        """``u_min/(1+eta)``: below this amplitude the output is zero, and so is N(A)."""
        return log_cell_lower(1.0, self.u_min, self.level_ratio)

    def __call__(self, x):
        """Q(x) by the kernel (scalar or array)."""
        if np.ndim(x) == 0:
            return log_quantize(float(x), self.u_min, self.level_ratio, self._N)
        xa = np.asarray(x, float)
        return np.vectorize(lambda v: log_quantize(v, self.u_min, self.level_ratio, self._N), otypes=[float])(xa)

    def _isstatic(self):
        return True

    def edges_and_jumps(self, A: float) -> tuple[np.ndarray, np.ndarray]:
        """Edges ``e_r < A`` of the staircase and the jump ``J_r`` of Q at each."""
        r_top = int(log_level_index(float(A), self.u_min, self.level_ratio, math.inf))
        if r_top == 0:
            return np.zeros(0), np.zeros(0)
        if self.levels is not None:
            r_top = min(r_top, self.levels)
        r = np.arange(1, r_top + 1, dtype=float)
        edges = np.array([log_cell_lower(rk, self.u_min, self.level_ratio) for rk in r])
        # the level of cell r is Q at its upper edge (which belongs to cell r, (5))
        lev = np.array([log_quantize(log_cell_lower(rk + 1.0, self.u_min, self.level_ratio), self.u_min,
                                     self.level_ratio, self._N) for rk in r])
        jumps = np.diff(np.concatenate([[0.0], lev]))
        return edges, jumps

    def describing_function(self, A, bias: float = 0.0):
        """Exact describing function ``N(A)`` (real: Q is static and odd).

        Parameters
        ----------
        A : float
            Amplitude (>= 0; ``A = 0`` gives 0, the limit: Q is flat almost everywhere).
        bias : float
            A constant ``B`` under the sinusoid, input ``B + A sin th`` (the operating point of
            a loop whose ``u`` is not zero-mean). The gain of the fundamental is then
            ``(2/(pi A)) sum_r J_r [sqrt(1 - ((e_r - B)/A)^2) + sqrt(1 - ((e_r + B)/A)^2)]``,
            a term counting where ``|e_r -+ B| < A``; ``bias=0`` is the classical DF.

        Returns
        -------
        float
        """
        try:
            A = float(A)
            B = float(bias)
        except (TypeError, ValueError):
            raise ValidationError("A", A, "a finite amplitude >= 0 and a finite bias") from None
        if not (math.isfinite(A) and A >= 0):
            raise ValidationError("A", A, "a finite amplitude >= 0")
        if not math.isfinite(B):
            raise ValidationError("bias", bias, "a finite number")
        if A == 0.0:
            return 0.0
        e, J = self.edges_and_jumps(abs(B) + A)
        if e.size == 0:
            return 0.0
        c = np.sqrt(np.clip(1.0 - ((e - B) / A) ** 2, 0.0, None)) + np.sqrt(np.clip(1.0 - ((e + B) / A) ** 2, 0.0, None))
        return float(2.0 / (math.pi * A) * np.dot(J, c))

    def __repr__(self):
        return (f"LogQuantizerNonlinearity(u_min={self.u_min:g}, level_ratio={self.level_ratio:g}, "
                f"levels={self.levels}, sector=[{self.sector[0]:.6g}, {self.sector[1]:.6g}])")


def describing_function_numeric(F, A, n_points: int = 20000, bias: float = 0.0) -> float:
    """First Fourier sine coefficient of ``F(bias + A sin th)`` over one period, divided by A.

    A plain midpoint rule, kept beside ``control.describing_function`` on purpose: it is the
    independent check of the exact staircase formula (its error is of the order of one jump
    over ``n_points``), and unlike the library it takes a ``bias``. The report and the tests
    compare all three.
    """
    A = float(A)
    if not (math.isfinite(A) and A > 0):
        raise ValidationError("A", A, "a finite amplitude > 0")
    th = (np.arange(n_points) + 0.5) * (2 * math.pi / n_points)
    y = np.asarray(F(float(bias) + A * np.sin(th)), float)
    return float(np.sum(y * np.sin(th)) * (2 * math.pi / n_points) / (math.pi * A))


def _closed_stable(L, k: float) -> bool:
    """Is the SISO loop ``k L`` stable under unity negative feedback?"""
    return bool(np.linalg.eigvals(ct.feedback(k * ct.ss(L), 1).A).real.max() < 0)


def limit_cycles(fl, cfg: Config, amplitudes=None) -> list[dict]:
    """Harmonic-balance predictions: where ``-1/N(A)`` meets the Nyquist curve of a frozen loop.

    For each point of a :class:`~.linearize.FrozenLinearization` and each loop-at-a-time
    ``L_i`` (other channel closed, quantizer as gain 1) with the LQ of axis ``i``: N is real,
    so ``L_i(jw) = -1/N(A)`` holds at a phase crossover ``w_pc`` (``Im L_i = 0``,
    ``Re L_i < 0``) with ``N(A) = -1/Re L_i(j w_pc)``. Crossovers are refined by root finding on
    ``Im L_i``, amplitudes by root finding on ``N(A) - target`` over a grid of ``amplitudes``.
    (The same intersections as ``control.describing_function_response``, which the tests check.)

    Returns
    -------
    list of dict
        One row per predicted oscillation: ``t``, ``loop`` (1, 2), ``A`` (amplitude of ``u``),
        ``omega`` (rad/s), ``N`` (= N(A)) and ``stable``: the loop with the gain
        ``N(0.98 A)`` is unstable and with ``N(1.02 A)`` stable, so the amplitude is restored
        from both sides (Loeb's criterion, checked on the closed-loop poles).

    Notes
    -----
    The DF assumes a zero-mean sinusoid at the quantizer; along the orbit ``u`` is mostly far
    from zero, where the small-signal gain of the staircase is 0 (see the ``bias`` argument of
    :meth:`LogQuantizerNonlinearity.describing_function`). A prediction here says what the loop
    would do in an oscillation about ``u = 0`` at that frozen time, nothing more.
    """
    from scipy.optimize import brentq

    from .linearize import loop_at_a_time

    rows = []
    for i in range(2):
        F = LogQuantizerNonlinearity.from_config(cfg, i)
        A = (np.geomspace(F.dead_zone * (1 + 1e-9), 1e3, 1500) if amplitudes is None
             else np.sort(np.asarray(amplitudes, float)))
        NA = np.array([F.describing_function(a) for a in A])
        for k, t in enumerate(fl.times):
            w = fl.omega
            Lw = fl.margins[k]["axes"][i]["response"]
            L = loop_at_a_time(fl.G[k], i)
            im = Lw.imag
            for m in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
                if Lw.real[m] >= 0 and Lw.real[m + 1] >= 0:
                    continue
                wpc = brentq(lambda x, L=L: complex(L(1j * x)).imag, w[m], w[m + 1], xtol=1e-12 * w[m])
                re = complex(L(1j * wpc)).real
                if re >= 0:
                    continue
                target = -1.0 / re
                g = NA - target
                for q in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
                    a = brentq(lambda x, F=F, y=target: F.describing_function(x) - y, A[q], A[q + 1],
                               xtol=1e-12 * A[q])
                    grows = not _closed_stable(L, F.describing_function(0.98 * a))
                    decays = _closed_stable(L, F.describing_function(1.02 * a))
                    rows.append({"t": float(t), "loop": i + 1, "A": float(a), "omega": float(wpc),
                                 "N": float(target), "stable": bool(grows and decays)})
    rows.sort(key=lambda r: (r["t"], r["loop"], r["A"]))
    return rows
