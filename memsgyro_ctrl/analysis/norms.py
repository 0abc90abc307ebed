"""Exact peak gains of linear systems: the L-infinity norm, and the disk margins built on it.

A frequency grid steps over a lightly damped closed-loop resonance (a pole ``-1.2 +- 381j``
has a half-power width of 2.3 rad/s, where the analysis' log grid steps 3.5 rad/s), so the
peaks of ``|S|``, ``|T|`` and the circle margin come from the L-infinity norm here, not from a
grid.

Why not ``control.linfnorm``: it calls SLICOT's ``AB13DD`` through slycot, which is not a
dependency of the toolbox (slycot, when installed, also changes which solvers and
realisations python-control uses everywhere else). :func:`linf_norm` is the same algorithm
family in numpy/scipy: the Hamiltonian bisection of Boyd, Balakrishnan (1990) with the
quadratically convergent midpoint update of Bruinsma, Steinbuch (1990). ``gamma`` is a
singular value of ``G(j w)`` exactly when the Hamiltonian ``H(gamma)`` has the eigenvalue
``j w``, so the lower bound (a true value of ``sigma_max(G(j w))`` at a frequency) and the
upper bound (no imaginary eigenvalue at ``gamma``) bracket the peak.

Why not ``control.disk_margins`` for the MIMO margin: its MIMO branch also needs slycot
(``AB13MD``, an upper bound of mu). For two scalar complex uncertainties (one per loop) mu
has a closed form (:func:`mu_diag2`), used here; the loop-at-a-time disk margins go through
``control.disk_margins`` itself (its SISO branch needs no slycot) at the exact worst frequency.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import ValidationError

__all__ = ["disk_margin_mimo", "disk_margin_siso", "linf_norm", "mu_diag2", "mu_peak", "sigma_max"]


def _abcd(sys):
    if isinstance(sys, ct.TransferFunction):
        sys = ct.ss(sys)
    if isinstance(sys, ct.StateSpace):
        if not sys.isctime():
            raise ValidationError("sys", "a discrete-time system", "a continuous-time system")
        return tuple(np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    if isinstance(sys, (tuple, list)) and len(sys) == 4:
        return tuple(np.atleast_2d(np.asarray(m, float)) for m in sys)
    raise ValidationError("sys", type(sys).__name__, "a control.StateSpace, a TransferFunction or (A, B, C, D)")


def sigma_max(A, B, C, D, omega) -> np.ndarray:
    """Largest singular value of ``G(j w) = C (j w I - A)^-1 B + D`` at each ``w`` of ``omega``."""
    if A.shape[0] == 0:
        w = np.atleast_1d(np.asarray(omega, float))
        return np.full(w.size, np.linalg.svd(D, compute_uv=False)[0] if D.size else 0.0)
    return np.linalg.svd(_freq_response((A, B, C, D), omega), compute_uv=False)[:, 0]


def _hamiltonian(A, B, C, D, g):
    R = D.T @ D - g * g * np.eye(D.shape[1])
    S = D @ D.T - g * g * np.eye(D.shape[0])
    Ri = np.linalg.inv(R)
    Si = np.linalg.inv(S)
    return np.block([[A - B @ Ri @ D.T @ C, -g * B @ Ri @ B.T],
                     [g * C.T @ Si @ C, -A.T + C.T @ D @ Ri @ B.T]])


def linf_norm(sys, tol: float = 1e-9, max_iter: int = 200) -> tuple[float, float]:
    """L-infinity norm ``sup_w sigma_max(G(j w))`` and the frequency of the peak.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or (A, B, C, D)
        Continuous time. (For a stable system the L-infinity norm is the H-infinity norm; for
        an unstable one it is the peak of the frequency response, finite unless a pole is on
        the imaginary axis: then ``(inf, |Im pole|)``.)
    tol : float
        Relative accuracy of the returned peak: the true norm lies in ``[g, (1 + 2 tol) g]``.
    max_iter : int
        Bound on the iterations (each is one ``2n x 2n`` eigenvalue problem; a few suffice).

    Returns
    -------
    gpeak : float
        The norm (a value of ``sigma_max(G(j w))`` attained at ``wpeak``).
    wpeak : float
        Frequency of the peak, rad/s (``0`` for a static or a low-pass peak; ``inf`` when the
        peak is the feedthrough at infinite frequency).

    Notes
    -----
    Bruinsma and Steinbuch's algorithm: start from the largest of ``sigma_max`` at ``w = 0``,
    at infinity and at the natural frequencies ``|lambda_i|`` and the damped ones
    ``|Im lambda_i|`` of the poles; at ``gamma = (1 + 2 tol) g`` the imaginary eigenvalues of
    ``H(gamma)`` are the frequencies where a singular value crosses ``gamma``; the midpoints of
    the intervals between them give the next ``g``. With none left, ``g`` is the norm.

    Examples
    --------
    >>> import control as ct
    >>> from memsgyro_ctrl.analysis.norms import linf_norm
    >>> z = 0.1
    >>> g, w = linf_norm(ct.tf(1, [1, 2 * z, 1]))
    >>> round(g, 9), round(w, 6)   # 1/(2 z sqrt(1 - z^2)) at sqrt(1 - 2 z^2)
    (5.025189076, 0.989949)
    """
    A, B, C, D = _abcd(sys)
    n = A.shape[0]
    if not (tol > 0 and math.isfinite(tol)):
        raise ValidationError("tol", tol, "a finite number > 0")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C)) and np.all(np.isfinite(D))):
        raise ValidationError("sys", "a system with non-finite entries", "finite A, B, C, D")
    d_inf = float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0
    if n == 0:
        return d_inf, 0.0
    lam = np.linalg.eigvals(A)
    scale = max(1.0, float(np.abs(lam).max()))
    on_axis = np.abs(lam.real) <= 1e-12 * scale
    if np.any(on_axis):  # the response is unbounded at that pole's frequency (a margin of 0, not an error)
        return math.inf, float(np.abs(lam.imag[on_axis]).min())
    cand = np.unique(np.concatenate([[0.0], np.abs(lam), np.abs(lam.imag)]))
    s = sigma_max(A, B, C, D, cand)
    k = int(np.argmax(s))
    g, wpk = float(s[k]), float(cand[k])
    if d_inf > g:
        g, wpk = d_inf, math.inf
    if g == 0.0:
        return 0.0, 0.0
    for _ in range(max_iter):
        gam = (1.0 + 2.0 * tol) * g
        ev = np.linalg.eigvals(_hamiltonian(A, B, C, D, gam))
        hscale = max(1.0, float(np.abs(ev).max()))
        on_axis = np.abs(ev.real) <= 1e-8 * np.maximum(np.abs(ev), 1.0) + 1e-13 * hscale
        wj = np.unique(np.abs(ev.imag[on_axis]))
        if wj.size < 2 and not (wj.size == 1 and wj[0] > 0):
            return g, wpk
        wj = np.concatenate([[0.0], wj]) if wj.size == 1 else wj
        mids = 0.5 * (wj[:-1] + wj[1:])
        sm = sigma_max(A, B, C, D, mids)
        k = int(np.argmax(sm))
        if sm[k] <= g * (1.0 + tol):
            return g, wpk  # imaginary eigenvalues at the resolution of eig only: converged
        g, wpk = float(sm[k]), float(mids[k])
    raise RuntimeError(f"linf_norm did not converge in {max_iter} iterations (last bound {g:.6g}); "
                       "raise max_iter or tol.")


def mu_diag2(M) -> np.ndarray:
    """mu of 2x2 matrices for the structure ``diag(delta_1, delta_2)``, ``delta_i`` complex.

    For two scalar complex blocks the D-scaled upper bound ``inf_x sigma_max(D M D^-1)``,
    ``D = diag(x, 1)``, equals mu (Doyle 1982: at most three blocks). ``det(D M D^-1) = det M``
    and ``sigma_max^2 = (F + sqrt(F^2 - 4 |det M|^2))/2`` grows with the squared Frobenius norm
    ``F``, whose minimum over ``x`` is ``|m11|^2 + |m22|^2 + 2 |m12| |m21|``: a closed form.

    Parameters
    ----------
    M : array_like (..., 2, 2)

    Returns
    -------
    ndarray (...)
    """
    M = np.asarray(M, complex)
    if M.shape[-2:] != (2, 2):
        raise ValidationError("M", f"array of shape {M.shape}", "2x2 matrices (shape (..., 2, 2))")
    a, b, c, d = (np.abs(M[..., i, j]) for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    F = a * a + d * d + 2.0 * b * c
    det = np.abs(M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0])
    return np.sqrt(0.5 * (F + np.sqrt(np.clip(F * F - 4.0 * det * det, 0.0, None))))


def _freq_response(sys, omega) -> np.ndarray:
    """``G(j w)`` at each ``w``, shape ``(nw, p, m)``.

    One eigendecomposition of ``A`` and a diagonal solve per frequency (python-control's
    ``frequency_response`` solves a dense system per frequency, 20-30 times slower for the
    thousands of responses of a scan); a dense solve per frequency when ``A`` is badly
    diagonalisable.
    """
    A, B, C, D = _abcd(sys)
    w = np.atleast_1d(np.asarray(omega, float))
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) < 1e8:
        Bt = np.linalg.solve(V, B)
        return np.einsum("ik,fk,kj->fij", C @ V, 1.0 / (1j * w[:, None] - lam[None, :]), Bt) + D
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(1j * wk * eye - A, B) + D for wk in w])


def disk_margin_siso(L, tol: float = 1e-9) -> dict:
    """Balanced (skew 0) disk margin of a SISO loop ``L`` (negative feedback), exactly.

    ``alpha = 1 / ||S - 1/2||_inf`` with ``S = 1/(1 + L)`` (Seiler, Packard, Gahinet 2020); the
    peak comes from :func:`linf_norm`, and the disk-based gain and phase margins from
    ``control.disk_margins`` evaluated at that frequency.

    Returns
    -------
    dict
        ``alpha``, ``dgm_db`` (the loop tolerates gains in ``[1/g, g]``, ``g = (1 + alpha/2)/(1 -
        alpha/2)``, simultaneous with phases up to ``dpm_deg``), ``dpm_deg``, ``w`` (rad/s).
        ``alpha`` is meaningful for a stable closed loop.
    """
    S = ct.feedback(ct.ss([], [], [], [[1.0]]), ct.ss(L))
    M = S - 0.5
    g, w = linf_norm(M, tol)
    alpha = 1.0 / g if g > 0 else math.inf
    if not math.isfinite(g):  # a closed-loop pole on the imaginary axis: no margin at all
        dgm, dpm = 0.0, 0.0
    elif math.isfinite(w):
        _dm, dgm, dpm = ct.disk_margins(ct.ss(L), np.array([w]))
    else:  # the peak is the feedthrough: the formulas of control.disk_margins with alpha
        dgm = 20 * math.log10((1 + alpha / 2) / (1 - alpha / 2)) if alpha < 2 else math.inf
        dpm = math.degrees(2 * math.atan(alpha / 2)) if alpha < 2 else 90.0
    return {"alpha": float(alpha), "dgm_db": float(dgm), "dpm_deg": float(dpm), "w": float(w)}


def _dm_from_alpha(alpha):
    """Disk-based gain (dB) and phase (deg) margins of a balanced disk of size ``alpha`` (skew 0)."""
    if alpha >= 2:
        return math.inf, 90.0
    g = (1 + alpha / 2) / (1 - alpha / 2)
    return 20 * math.log10(g), math.degrees(2 * math.atan(alpha / 2))


def mu_peak(M, omega, poles=None, refine: int = 3) -> tuple[float, float]:
    """``sup_w mu(M(j w))`` of a 2x2 system ``M`` (:func:`mu_diag2`) and its frequency.

    Taken on ``omega`` with the damped frequencies ``|Im p|`` of ``poles`` added (where the
    resonances are), and the ``refine`` largest interior local maxima refined by a bounded
    scalar search (scipy).
    """
    w = np.asarray(omega, float)
    if poles is not None:
        w = np.concatenate([w, np.abs(np.imag(poles))])
    w = np.unique(w[w >= 0])
    mu = mu_diag2(_freq_response(M, w))
    best_w, best = float(w[np.argmax(mu)]), float(mu.max())
    interior = np.nonzero((mu[1:-1] >= mu[:-2]) & (mu[1:-1] >= mu[2:]))[0] + 1
    for k in interior[np.argsort(-mu[interior])][:refine]:
        r = minimize_scalar(lambda x: -mu_diag2(_freq_response(M, [x]))[0], bounds=(w[k - 1], w[k + 1]),
                            method="bounded", options={"xatol": 1e-9 * w[k]})
        if -r.fun > best:
            best, best_w = float(-r.fun), float(r.x)
    return best, best_w


def disk_margin_mimo(L, omega, poles=None, refine: int = 3) -> dict:
    """Balanced multiloop disk margin: independent, simultaneous disk perturbations in every loop.

    ``alpha = 1 / sup_w mu(S(j w) - I/2)``, ``S = (I + L)^-1``, ``mu`` for a diagonal complex
    structure (:func:`mu_diag2`, 2x2 loops only). The supremum is taken on ``omega`` together
    with the damped frequencies of ``poles`` (closed-loop poles, where the resonances are) and
    the ``refine`` largest local maxima refined by a bounded scalar search; it is not a
    certificate like :func:`linf_norm`, but the unstructured bound ``1/||S - I/2||_inf`` below it
    is exact, and both are returned.

    Returns
    -------
    dict
        ``alpha``, ``dgm_db``, ``dpm_deg``, ``w`` and ``alpha_unstructured`` (<= ``alpha``).
    """
    Lss = ct.ss(L)
    if Lss.ninputs != 2 or Lss.noutputs != 2:
        raise ValidationError("L", f"{Lss.noutputs}x{Lss.ninputs}", "a 2x2 loop")
    I2 = ct.ss([], [], [], np.eye(2))
    S = ct.feedback(I2, Lss)
    M = S - 0.5 * I2
    best, best_w = mu_peak(M, omega, poles, refine)
    gu, _ = linf_norm(M)
    alpha = 1.0 / best
    dgm, dpm = _dm_from_alpha(alpha)
    return {"alpha": alpha, "dgm_db": dgm, "dpm_deg": dpm, "w": best_w, "alpha_unstructured": 1.0 / gu}
