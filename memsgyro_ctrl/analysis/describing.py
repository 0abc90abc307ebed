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

__all__ = ["LogQuantizerNonlinearity", "describing_function_numeric", "sector"]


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

    def describing_function(self, A):
        """Exact describing function ``N(A)`` (real: Q is static and odd).

        Parameters
        ----------
        A : float
            Amplitude (> 0; ``A = 0`` gives 0, the limit).

        Returns
        -------
        float
        """
        try:
            A = float(A)
        except (TypeError, ValueError):
            raise ValidationError("A", A, "a finite amplitude >= 0") from None
        if not (math.isfinite(A) and A >= 0):
            raise ValidationError("A", A, "a finite amplitude >= 0")
        if A == 0.0:
            return 0.0
        e, J = self.edges_and_jumps(A)
        if e.size == 0:
            return 0.0
        c = np.sqrt(np.clip(1.0 - (e / A) ** 2, 0.0, None))
        return float(4.0 / (math.pi * A) * np.dot(J, c))

    def __repr__(self):
        return (f"LogQuantizerNonlinearity(u_min={self.u_min:g}, level_ratio={self.level_ratio:g}, "
                f"levels={self.levels}, sector=[{self.sector[0]:.6g}, {self.sector[1]:.6g}])")


def describing_function_numeric(F, A, n_points: int = 20000) -> float:
    """First Fourier sine coefficient of ``F(A sin th)`` over one period, divided by A.

    A plain midpoint rule (an independent check of the exact formula; its error is of the
    order of one jump over ``n_points``).
    """
    A = float(A)
    if not (math.isfinite(A) and A > 0):
        raise ValidationError("A", A, "a finite amplitude > 0")
    th = (np.arange(n_points) + 0.5) * (2 * math.pi / n_points)
    y = np.asarray(F(A * np.sin(th)), float)
    return float(np.sum(y * np.sin(th)) * (2 * math.pi / n_points) / (math.pi * A))
