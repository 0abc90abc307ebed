"""The time-varying view: linearisation along the periodic orbit, monodromy matrix, Floquet multipliers.

With the reference (59) alone (no disturbance) and the funnel decayed to ``rho_inf``, the
closed loop is periodic with the reference's period ``T = 2 pi / freq``, and so is its steady
orbit ``x*(t)``. The variational equation ``Phi' = A(t) Phi``, ``A(t) = df/dx(t, x*(t))``,
``Phi(t0) = I``, gives the monodromy matrix ``M = Phi(t0 + T)``; its eigenvalues (Floquet
multipliers ``mu``) decide the orbit's stability (all ``|mu| < 1``), and
``-ln(max |mu|)/T`` is its decay rate, the stability margin of the orbit.

The multipliers of this loop are tiny (``|mu| ~ exp(-80 T)``): only the ones within about 12
decades of the largest are resolved by ``eig(M)`` in double precision. The characteristic
exponents of all of them (real parts of the Floquet exponents) come from a QR product of the
one-step propagators over several periods (:func:`qr_exponents`), which has no such limit.

Two integrators of the variational equation, to check each other:

- ``method="solve_ivp"``: ``scipy.integrate.solve_ivp`` (implicit Radau by default, with the
  exact Jacobian ``I (x) A(t)`` of the linear system), tolerances exposed;
- ``method="magnus"``: exponential midpoint rule ``Phi = prod_k expm(h A(t_k + h/2))``, second
  order, unconditionally stable on the stiff modes; :func:`monodromy` with ``n_steps`` and
  ``2 n_steps`` gives its error estimate.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.linalg import expm

from ..blocks._common import check_choice
from ..closed_loop import ESTIMATORS, build_closed_loop
from ..errors import ValidationError
from ..params import Config

__all__ = [
    "FloquetResult",
    "OrbitFloquet",
    "PeriodicOrbit",
    "floquet",
    "monodromy",
    "orbit_floquet",
    "orbit_jacobian",
    "periodic_orbit",
    "qr_exponents",
    "step_propagators",
]


def _check_period(period):
    try:
        T = float(period)
    except (TypeError, ValueError):
        raise ValidationError("period", period, "a finite number > 0") from None
    if not (math.isfinite(T) and T > 0):
        raise ValidationError("period", period, "a finite number > 0")
    return T


def _check_A(A, n, t):
    A = np.asarray(A, float)
    if A.shape != (n, n):
        raise ValidationError("jac", f"A({t:g}) of shape {A.shape}", f"an ({n}, {n}) matrix")
    if not np.all(np.isfinite(A)):
        raise ValidationError("jac", f"A({t:g}) with non-finite entries", "finite Jacobians along the orbit")
    return A


def step_propagators(jac, period: float, n: int, t0: float = 0.0, n_steps: int = 2000) -> np.ndarray:
    """One-step propagators ``expm(h A(t_k + h/2))``, ``k = 0..n_steps-1``, ``h = period/n_steps``."""
    h = period / n_steps
    return np.array([expm(h * _check_A(jac(t0 + (k + 0.5) * h), n, t0 + (k + 0.5) * h)) for k in range(n_steps)])


def monodromy(jac, period: float, n: int, t0: float = 0.0, method: str = "solve_ivp", *, solver: str = "Radau",
              rtol: float = 1e-9, atol: float = 1e-12, max_step: float = math.inf, n_steps: int = 2000,
              n_segments: int = 1) -> np.ndarray:
    """Monodromy matrix ``Phi(t0 + T)`` of ``Phi' = A(t) Phi``, ``Phi(t0) = I``.

    Parameters
    ----------
    jac : callable
        ``jac(t) -> (n, n)`` array, the system matrix ``A(t)`` (T-periodic for a Floquet analysis).
    period : float
        ``T``.
    n : int
        State dimension.
    t0 : float
        Start of the period.
    method : {"solve_ivp", "magnus"}
        See the module notes.
    solver, rtol, atol, max_step
        ``method="solve_ivp"``: scipy's method and tolerances.
    n_steps : int
        ``method="magnus"``: number of steps over the period.
    n_segments : int
        ``method="solve_ivp"``: the period is cut into this many pieces, each integrated from
        the identity and the pieces multiplied, so that ``atol`` stays meaningful when ``Phi``
        decays by many decades over the period.

    Returns
    -------
    ndarray (n, n)

    Examples
    --------
    >>> import numpy as np
    >>> from memsgyro_ctrl.analysis import monodromy
    >>> A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    >>> M = monodromy(lambda t: A, 1.0, 2, method="magnus", n_steps=10)
    >>> bool(np.allclose(M, __import__("scipy.linalg").linalg.expm(A)))
    True
    """
    T = _check_period(period)
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValidationError("n", n, "a whole number >= 1")
    check_choice("method", method, ("solve_ivp", "magnus"))
    if method == "magnus":
        if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 1):
            raise ValidationError("n_steps", n_steps, "a whole number >= 1")
        M = np.eye(n)
        for P in step_propagators(jac, T, n, t0, n_steps):
            M = P @ M
        return M
    eye = np.eye(n)

    def rhs(t, y):
        return (_check_A(jac(t), n, t) @ y.reshape(n, n)).ravel()

    def jac_flat(t, y):
        return np.kron(_check_A(jac(t), n, t), eye)  # d vec_row(A Phi)/d vec_row(Phi)

    if not (isinstance(n_segments, (int, np.integer)) and n_segments >= 1):
        raise ValidationError("n_segments", n_segments, "a whole number >= 1")
    kw = {"jac": jac_flat} if solver in ("Radau", "BDF", "LSODA") else {}
    edges = t0 + T * np.arange(n_segments + 1) / n_segments
    M = eye
    for a, b in itertools.pairwise(edges):
        sol = solve_ivp(rhs, (a, b), eye.ravel(), method=solver, rtol=rtol, atol=atol, max_step=max_step, **kw)
        if not sol.success:
            raise RuntimeError(f"the variational equation could not be integrated over [{a:g}, {b:g}]: "
                               f"{sol.message} (solver={solver}, rtol={rtol:g}); try method='magnus'.")
        M = sol.y[:, -1].reshape(n, n) @ M
    return M


def qr_exponents(propagators: np.ndarray, period: float, n_periods: int = 20) -> np.ndarray:
    """Characteristic exponents (real parts of the Floquet exponents) by a QR product.

    ``propagators`` are the one-step matrices of one period (:func:`step_propagators`); the
    product over ``n_periods`` periods is re-orthogonalised at each step, and the logarithms of
    the diagonal of R, averaged over the time, are the exponents, descending (1/s).
    """
    T = _check_period(period)
    n = propagators.shape[1]
    Q = np.eye(n)
    acc = np.zeros(n)
    for _ in range(n_periods):
        for P in propagators:
            Q, R = np.linalg.qr(P @ Q)
            d = np.diag(R)
            s = np.sign(d)
            s[s == 0] = 1.0
            Q = Q * s
            acc += np.log(np.abs(d))
    return np.sort(acc / (n_periods * T))[::-1]


@dataclass
class FloquetResult:
    """Floquet multipliers of a monodromy matrix.

    Attributes
    ----------
    monodromy : ndarray (n, n)
    period : float
    multipliers : ndarray (n,)
        Eigenvalues of the monodromy matrix, by decreasing modulus.
    exponents : ndarray (n,)
        ``log(mu)/T`` (complex, principal branch), same order.
    resolved : ndarray of bool (n,)
        ``|mu| > rtol_resolve * max|mu|``: multipliers that ``eig`` resolves in double precision.
    spectral_radius : float
        ``max |mu|``.
    decay_rate : float
        ``-ln(max |mu|)/T`` (1/s): > 0 for a stable orbit; the stability margin of the orbit.
    """

    monodromy: np.ndarray
    period: float
    multipliers: np.ndarray
    exponents: np.ndarray
    resolved: np.ndarray
    spectral_radius: float
    decay_rate: float
    info: dict = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        return bool(self.spectral_radius < 1.0)


def floquet(M, period: float, rtol_resolve: float = 1e-12) -> FloquetResult:
    """Floquet multipliers and exponents of a monodromy matrix ``M`` over the period ``period``."""
    T = _check_period(period)
    M = np.asarray(M, float)
    if M.ndim != 2 or M.shape[0] != M.shape[1] or not np.all(np.isfinite(M)):
        raise ValidationError("M", f"array of shape {M.shape}", "a finite square matrix")
    mu = np.linalg.eigvals(M)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    rho = float(np.abs(mu[0]))
    with np.errstate(divide="ignore"):
        expo = np.log(mu.astype(complex)) / T
    return FloquetResult(monodromy=M, period=T, multipliers=mu, exponents=expo,
                         resolved=np.abs(mu) > rtol_resolve * rho, spectral_radius=rho,
                         decay_rate=-math.log(rho) / T if rho > 0 else math.inf)


# ----------------------------------------------------------------------------- the gyroscope's orbit
@dataclass
class PeriodicOrbit:
    """The steady periodic orbit of the closed loop over one period.

    Attributes
    ----------
    t0, period : float
        The period ``[t0, t0 + period]`` (``t0`` a whole number of periods after the start).
    t : ndarray (m,)
    x : ndarray (m, n)
        Engine state order ``[x_p, x_v, abar, estimator]`` (the same as the closed loop's
        ``state_labels``).
    periodicity : float
        ``max |x(t0 + T) - x(t0)|``, how far the run is from periodic.
    rho_gap : float
        ``max_i (rho_i(t0) - rho_inf_i)/rho_inf_i``: how far the funnel is from its end value.
    cfg : Config
    """

    t0: float
    period: float
    t: np.ndarray
    x: np.ndarray
    periodicity: float
    rho_gap: float
    cfg: Config
    estimator: str = "mlp"
    spline: object = None

    def __call__(self, t):
        """``x*(t)``, extended periodically."""
        tt = self.t0 + np.mod(np.asarray(t, float) - self.t0, self.period)
        return self.spline(tt)


class _EngineRHS:
    """The closed loop's right-hand side ``f(t, x)`` (no quantizer), from its compiled diagram."""

    def __init__(self, cfg, estimator):
        from ..simulate import structure_diagram

        self.cd = structure_diagram(cfg, "ppc", estimator, None)
        self.P = self.cd.pack_config(cfg)
        self.n = self.cd.nx

    def __call__(self, t, x):
        return self.cd.rhs(float(t), x, self.P)


def periodic_orbit(cfg: Config, estimator: str = "mlp", n_settle: int = 3, samples_per_period: int = 150000,
                   ) -> PeriodicOrbit:
    """The steady orbit with the reference alone: run ``n_settle`` periods, keep the last one.

    The disturbance must be off (``cfg.replace(dist_cos_amp=0, dist_sin_amp=0)``), else the
    loop is not periodic with the reference's period. The run is the fast engine's RK4 at
    ``dt = T / samples_per_period`` (about 1e-5 by default), quantizer as gain 1; ``x*(t)``
    between samples is a cubic Hermite interpolant with the exact ``f(t, x)`` as slopes.
    """
    from ..simulate import simulate

    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config")
    check_choice("estimator", estimator, ESTIMATORS)
    d = cfg.disturbance
    if any(a != 0 for a in d.cos_amp + d.sin_amp):
        raise ValidationError("cfg.disturbance", (d.cos_amp, d.sin_amp), "zero amplitudes for a periodic orbit",
                              hint="Use cfg.replace(dist_cos_amp=0, dist_sin_amp=0).")
    fr = cfg.reference.freq
    if cfg.reference.amp[1] != 0 and fr[0] != fr[1]:
        raise ValidationError("cfg.reference.freq", fr, "one frequency on both axes (one period)")
    if not (isinstance(n_settle, (int, np.integer)) and n_settle >= 1):
        raise ValidationError("n_settle", n_settle, "a whole number >= 1")
    T = 2 * math.pi / fr[0]
    dt = T / samples_per_period
    res = simulate(cfg, T=(n_settle + 1) * T, dt=dt, engine="fast", mode="continuous", controller="ppc",
                   estimator=estimator, quantizer=None)
    k0 = n_settle * samples_per_period
    X = res.states[k0:]
    t = res.t[k0:]
    f = _EngineRHS(cfg, estimator)
    dX = np.array([f(tk, xk) for tk, xk in zip(t, X)])
    rho_inf = np.asarray(cfg.funnel.rho_inf)
    orb = PeriodicOrbit(t0=float(t[0]), period=T, t=t, x=X, periodicity=float(np.abs(X[-1] - X[0]).max()),
                        rho_gap=float(np.max((res.rho[k0] - rho_inf) / rho_inf)), cfg=cfg, estimator=estimator)
    orb.spline = CubicHermiteSpline(t, X, dX, axis=0)
    return orb


def orbit_jacobian(cfg: Config, orbit: PeriodicOrbit | None = None, estimator: str = "mlp", source: str = "engine",
                   eps: float | None = None):
    """``A(t) = df/dx`` of the closed loop (quantizer as gain 1) at ``(t, x*(t))``.

    Parameters
    ----------
    cfg : Config
    orbit : PeriodicOrbit, optional
        Where to evaluate; without it the returned function takes ``(t, x)``.
    source : {"engine", "control"}
        ``"engine"``: central differences of the fused compiled right-hand side (fast);
        ``"control"``: ``control.linearize`` of :func:`memsgyro_ctrl.build_closed_loop`
        (slow, ~100x; the reference the tests hold the engine's against).
    eps : float, optional
        Difference step: relative central step for ``"engine"`` (default 1e-7), absolute
        forward step of ``control.linearize`` for ``"control"`` (default 1e-8). The law's
        boundary layer curves the loop sharply (see :func:`~.linearize.frozen_linearization`).

    Returns
    -------
    callable
        ``A(t)`` (with ``orbit``) or ``A(t, x)``.
    """
    check_choice("source", source, ("engine", "control"))
    if source == "engine":
        f = _EngineRHS(cfg, estimator)
        eps = 1e-7 if eps is None else float(eps)

        # Central differences written here, not scipy.differentiate.jacobian: at a boundary-layer
        # point of the orbit (t = 0.8767) scipy's default (initial step 0.5, Richardson
        # extrapolation) does not converge and is off by 3.5e-3 of the largest entry; with an
        # initial step of 1e-4 it agrees with these to 2e-8 but takes 17 ms a Jacobian against
        # 0.06 ms, and the Floquet analysis needs about 10^4 of them.
        def A_tx(t, x):
            x = np.asarray(x, float)
            J = np.empty((x.size, x.size))
            for j in range(x.size):
                h = eps * max(1.0, abs(x[j]))
                xp, xm = x.copy(), x.copy()
                xp[j] += h
                xm[j] -= h
                J[:, j] = (f(t, xp) - f(t, xm)) / (2 * h)
            return J
    else:
        import control as ct

        sys = build_closed_loop(cfg, "ppc", estimator, quantizer=None)
        eps = 1e-8 if eps is None else float(eps)

        def A_tx(t, x):
            return ct.linearize(sys, np.asarray(x, float), [], t=float(t), eps=eps).A

    if orbit is None:
        return A_tx
    return lambda t: A_tx(t, orbit(t))


@dataclass
class OrbitFloquet:
    """Floquet analysis of the gyroscope loop's periodic orbit, with the frozen-time picture beside it.

    Attributes
    ----------
    orbit : PeriodicOrbit
    result : FloquetResult
        From the primary method.
    check : FloquetResult
        From the other method (or a refined grid), for convergence.
    qr_exponents : ndarray (n,)
        All characteristic exponents (1/s), by the QR product.
    frozen_t : ndarray
        Times of the frozen-time eigenvalue samples over the period.
    frozen_max_re : ndarray
        ``max Re eig A(t)`` at those times (the frozen-time stability indicator).
    frozen_eigs : ndarray (m, n)
        All eigenvalues of ``A(t)`` at those times.
    """

    orbit: PeriodicOrbit
    result: FloquetResult
    check: FloquetResult
    qr_exponents: np.ndarray
    frozen_t: np.ndarray
    frozen_max_re: np.ndarray
    frozen_eigs: np.ndarray
    info: dict = field(default_factory=dict)

    def summary(self) -> dict:
        r, c = self.result, self.check
        return {
            "period": r.period, "t0": self.orbit.t0, "periodicity": self.orbit.periodicity,
            "spectral_radius": r.spectral_radius, "decay_rate": r.decay_rate,
            "decay_rate_check": c.decay_rate, "leading_multiplier": r.multipliers[0],
            "qr_leading_exponent": float(self.qr_exponents[0]),
            "frozen_max_re_max": float(self.frozen_max_re.max()),
            "frozen_max_re_mean": float(self.frozen_max_re.mean()),
            "frozen_unstable_fraction": float(np.mean(self.frozen_max_re > 0)),
        }


def orbit_floquet(cfg: Config, estimator: str = "mlp", n_settle: int = 3, n_steps: int = 6000,
                  samples_per_period: int = 150000, check: str = "solve_ivp", rtol: float = 1e-8,
                  n_periods_qr: int = 40, n_segments: int = 60, orbit: PeriodicOrbit | None = None) -> OrbitFloquet:
    """Monodromy and Floquet multipliers of the steady orbit of the loop, reference alone.

    The disturbance of ``cfg`` is switched off here (a periodic orbit needs it off). The
    primary monodromy is the exponential midpoint product with ``n_steps`` steps; ``check``
    is ``"solve_ivp"`` (Radau at ``rtol``, the period cut into ``n_segments`` pieces) or
    ``"refine"`` (the product with ``2 n_steps``). ``n_periods_qr`` periods go into the QR
    product of :func:`qr_exponents`.

    Returns
    -------
    OrbitFloquet
    """
    check_choice("check", check, ("solve_ivp", "refine"))
    cfg = cfg.replace(dist_cos_amp=0, dist_sin_amp=0)
    orb = orbit or periodic_orbit(cfg, estimator, n_settle, samples_per_period)
    n = orb.x.shape[1]
    A = orbit_jacobian(cfg, orb, estimator)
    props = step_propagators(A, orb.period, n, orb.t0, n_steps)
    M = np.eye(n)
    for P in props:
        M = P @ M
    res = floquet(M, orb.period)
    if check == "solve_ivp":
        M2 = monodromy(A, orb.period, n, orb.t0, method="solve_ivp", rtol=rtol, atol=rtol * 1e-4,
                       n_segments=n_segments)
    else:
        M2 = monodromy(A, orb.period, n, orb.t0, method="magnus", n_steps=2 * n_steps)
    chk = floquet(M2, orb.period)
    qr = qr_exponents(props, orb.period, n_periods_qr)
    h = orb.period / n_steps
    tf = orb.t0 + (np.arange(0, n_steps, max(1, n_steps // 600)) + 0.5) * h
    feig = np.array([np.linalg.eigvals(A(tk)) for tk in tf])
    return OrbitFloquet(orbit=orb, result=res, check=chk, qr_exponents=qr, frozen_t=tf,
                        frozen_max_re=feig.real.max(axis=1), frozen_eigs=feig,
                        info={"n_steps": n_steps, "check": check, "rtol": rtol, "n_periods_qr": n_periods_qr})
