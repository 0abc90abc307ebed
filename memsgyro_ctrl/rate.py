"""The gyroscope's output: the angular rate read from a run, and its figures of merit.

Beyond the paper, which tracks the reference and never reads the rate back. In closed loop the
sense force balances the Coriolis force (``docs/rate.md``)::

    Q(u_2) = x_v2' + (D_12 + 2 Omega_z) x_v1 + D_22 x_v2 + K_12 x_p1 + K_22 x_p2 - xi_2      (2)-(4)

so the coefficient of the drive velocity ``x_v1`` in ``Q(u_2)`` is ``D_12 + 2 Omega_z`` plus what the
loop's residual sense motion and the disturbance contribute. This module

- fits that relation on a run (:func:`rate_estimate`, a least-squares check of the readout block
  ``blocks.rate_readout``) and splits the fitted coefficient into its terms (:func:`rate_budget`);
- gives a rate sensor's figures of merit: :func:`rate_output` (one number per run),
  :func:`zero_rate_output`, :func:`scale_factor` (with its nonlinearity), :func:`resolution`,
  :func:`bandwidth` from a rate step and :func:`allan_deviation` (with ``allantools``).

Rates are in the plant's nondimensional units, as ``Omega_z`` (``rate * omega_0`` in rad/s); times
in seconds. ``mg.metrics`` re-exports these functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ValidationError

__all__ = [
    "AllanDeviation",
    "Bandwidth",
    "RateBudget",
    "RateEstimate",
    "ScaleFactor",
    "allan_deviation",
    "bandwidth",
    "fit_scale_factor",
    "rate_budget",
    "rate_estimate",
    "rate_output",
    "resolution",
    "scale_factor",
    "zero_rate_output",
]

#: The signals the fit reads by default: the applied sense force, the drive velocity and position.
DEFAULT_SIGNALS = ("u_q[1]", "x_v[0]", "x_p[0]")


# ----------------------------------------------------------------------------- helpers
def _check_result(res, what="res"):
    from .result import SimulationResult

    if not isinstance(res, SimulationResult):
        raise ValidationError(what, type(res).__name__, "a SimulationResult (mg.simulate(...))")


def _number(name, value, allowed="a finite number"):
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValidationError(name, value, allowed)
    x = float(value)
    if math.isnan(x):
        raise ValidationError(name, value, allowed)
    return x


def _window(res, t_from, t_to, least=3):
    t_from = _number("t_from", t_from)
    t_to = _number("t_to", t_to, "a number (math.inf: to the end)")
    m = res.window(t_from, t_to)
    if m.sum() < least:
        raise ValidationError("t_from", t_from, f"a window [t_from, t_to] with at least {least} samples of the run "
                              f"(its time span is [{res.t[0]:g}, {res.t[-1]:g}])")
    return m, t_from, t_to


def _signal(res, name):
    if not res.has(name):
        raise ValidationError("signals", name, f"a signal of this run {res.signal_families()}")
    x = np.asarray(res.signal(name), dtype=float)
    if x.ndim != 1:
        raise ValidationError("signals", name, "the name of one signal (e.g. 'x_v[0]'), not a family")
    return x


def _config_value(res, what, getter, given):
    if given is not None:
        return _number(what, given)
    if res.config is None:
        raise ValidationError(what, None, "a number (this run has no configuration to take it from)")
    return float(getter(res.config))


def true_rate(res) -> np.ndarray:
    """``Omega_z`` at each sample of a run: its ``Omega_z`` signal (a time-varying rate), else the
    configuration's constant ``Omega_z``; NaN without either."""
    _check_result(res)
    if res.has("Omega_z"):
        return np.asarray(res.signal("Omega_z"), dtype=float)
    if res.config is not None:
        return np.full(res.n, float(res.config.plant.Omega_z))
    return np.full(res.n, math.nan)


def _held_average(x):
    """Each sample's value averaged over the sample that follows it (trapezoid), the last dropped."""
    return 0.5 * (x[:-1] + x[1:])


def _consecutive(res, m):
    t = res.t[m]
    if t.size < 2 or not np.allclose(np.diff(t), res.dt, rtol=1e-6, atol=0.0):
        raise ValidationError("zoh", True, "False for a run recorded with stride > 1 (the averages over each sample "
                              "need consecutive samples)",
                              hint="Record every sample (stride=1) in the window, or pass zoh=False.")


# ----------------------------------------------------------------------------- the fit
@dataclass(frozen=True)
class RateEstimate:
    """The least-squares fit ``Q(u_2) ~ inphase x_v1 + quadrature x_p1 + offset`` of one run.

    Attributes
    ----------
    Omega_z_hat : float
        ``(inphase - d12) / 2``: the rate estimate.
    inphase, quadrature, offset : float
        The fitted coefficients of ``x_v1`` (``D_12 + 2 Omega_z`` and the loop's part), of ``x_p1``
        (the quadrature, ``K_12`` and the loop's part) and the constant term.
    residual : float
        Root mean square of the fit's residual (the part of ``Q(u_2)`` the three terms do not explain:
        the disturbance ``xi_2``, the sense axis' own motion, the quantizer's steps).
    d12 : float
        The in-phase offset subtracted (``D_12``).
    Omega_z : float
        The true rate averaged over the window (NaN if the run does not say).
    t_from, t_to : float
        The window.
    n : int
        Samples fitted.
    zoh : bool
        The regressors were averaged over each sample, the force held (a sampled-mode run).
    """

    Omega_z_hat: float
    inphase: float
    quadrature: float
    offset: float
    residual: float
    d12: float
    Omega_z: float
    t_from: float
    t_to: float
    n: int
    zoh: bool

    @property
    def error(self) -> float:
        """``Omega_z_hat - Omega_z``."""
        return self.Omega_z_hat - self.Omega_z


def _regression(res, m, signals, zoh):
    q, v, p = (_signal(res, s) for s in signals)
    q, v, p = q[m], v[m], p[m]
    if zoh:
        _consecutive(res, m)
        q, v, p = q[:-1], _held_average(v), _held_average(p)
    A = np.stack([v, p, np.ones_like(v)], axis=1)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(q))):
        raise ValidationError("res", "a run with non-finite samples in the window", "finite signals to fit")
    return A, q


def _solve(A, y):
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef


def rate_estimate(res, t_from: float = 1.0, t_to: float = math.inf, *, d12=None, signals=DEFAULT_SIGNALS,
                  zoh=None) -> RateEstimate:
    """The rate of a run by least squares: ``Q(u_2)`` on ``x_v1``, ``x_p1`` and 1 over a window.

    Parameters
    ----------
    res : SimulationResult
    t_from, t_to : float
        The window (s); leave out the loop's initial transient. The disturbance ``xi_2`` is 27 times
        the Coriolis force at ``Omega_z = 0.1`` and is rejected only by the window's length: a 9 s
        window leaves about 1e-3 of it, a 2 s window about 0.1.
    d12 : float, optional
        The in-phase offset to subtract (the damping coupling ``D_12``); default the configuration's
        ``readout_d12`` (None there: the plant's ``D[1][0]``). ``d12=0`` gives the uncalibrated rate.
    signals : (str, str, str)
        The force, velocity and position signals (default ``u_q[1], x_v[0], x_p[0]``, the gyroscope's
        own states; ``("u_q[1]", "x_v_noisy[0]", "x_p_noisy[0]")`` fits what a noisy sensor measures).
    zoh : bool, optional
        Average the regressors over each sample (trapezoid), the force being held over it: the fit
        consistent with a zero-order hold, which the readout block (a continuous filter) also sees.
        Default: True for a sampled-mode run. Fitting the samples themselves instead shifts the drive
        by half a sample against the held force, which adds ``K_12 dt / 4`` to ``Omega_z_hat``
        (1.8e-3 at dt = 1e-4). Pass False for regressors that are held themselves (sensor outputs).

    Returns
    -------
    RateEstimate

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> res = mg.simulate(mg.presets.paper(), T=10.0, dt=1e-4)
    >>> est = mg.metrics.rate_estimate(res, t_from=1.0)
    >>> abs(est.Omega_z_hat - 0.1) < 0.01, round(est.quadrature)
    (True, 71)
    """
    _check_result(res)
    if not (isinstance(signals, (tuple, list)) and len(signals) == 3):
        raise ValidationError("signals", signals, "three signal names (force, velocity, position)")
    if zoh is None:
        zoh = res.mode == "sampled"
    elif not isinstance(zoh, (bool, np.bool_)):
        raise ValidationError("zoh", zoh, "True, False or None")
    m, t_from, t_to = _window(res, t_from, t_to, least=4)
    from .blocks.rate import readout_d12

    d12 = _config_value(res, "d12", readout_d12, d12)
    A, q = _regression(res, m, signals, bool(zoh))
    cv, cp, c1 = _solve(A, q)
    resid = q - A @ np.array([cv, cp, c1])
    om = true_rate(res)[m]
    om_mean = float(np.mean(_held_average(om) if zoh else om))
    return RateEstimate(Omega_z_hat=0.5 * (float(cv) - d12), inphase=float(cv), quadrature=float(cp),
                        offset=float(c1), residual=float(np.sqrt(np.mean(resid**2))), d12=d12, Omega_z=om_mean,
                        t_from=t_from, t_to=min(t_to, float(res.t[-1])), n=int(q.size), zoh=bool(zoh))


@dataclass(frozen=True)
class RateBudget:
    """The fitted in-phase coefficient split into the terms of the sense equation, in rate units.

    Each term is half the least-squares coefficient of ``x_v1`` (regressors ``x_v1, x_p1, 1``, averaged
    over each sample) in one term of ``Q(u_2) = x_v2' + (D_12 + 2 Omega_z) x_v1 + D_22 x_v2 + K_12 x_p1
    + K_22 x_p2 - xi_2``, computed from the gyroscope's states (``x_v2'`` as the change of ``x_v2``
    over the sample), so that ``inphase / 2 = damping_coupling + rate + loop + unexplained``.

    Attributes
    ----------
    inphase : float
        Half the fitted coefficient of ``x_v1`` in ``Q(u_2)`` (what :func:`rate_estimate` fits).
    damping_coupling : float
        ``D_12 / 2``: the bias the damping coupling puts in the rate channel.
    rate : float
        The rate's own term (``Omega_z`` for a constant rate).
    sense_inertia, sense_damping, sense_stiffness, disturbance : float
        The loop's terms: ``x_v2'``, ``D_22 x_v2``, ``K_22 x_p2`` and ``-xi_2`` (the residual motion of
        the sense axis that the controller leaves, and the disturbance's correlation with the drive).
    unexplained : float
        What the terms leave of ``inphase`` (the trapezoid averages' error; ~1e-9 in a sampled run).
    """

    inphase: float
    damping_coupling: float
    rate: float
    sense_inertia: float
    sense_damping: float
    sense_stiffness: float
    disturbance: float
    unexplained: float

    @property
    def loop(self) -> float:
        """The loop's part of the zero-rate output: the four sense-axis and disturbance terms."""
        return self.sense_inertia + self.sense_damping + self.sense_stiffness + self.disturbance

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["loop"] = self.loop
        return d


def rate_budget(res, t_from: float = 1.0, t_to: float = math.inf) -> RateBudget:
    """Where the in-phase coefficient of a sampled-mode run comes from: D_12, the rate, the loop.

    Over each sample ``[t_k, t_k+1)`` the sense force ``Q_k`` is held and the plant (4) integrates
    exactly to ``Q_k = (x_v2(t_k+1) - x_v2(t_k))/dt - mean(F_2)``, with ``mean(x_v) = (x_p(t_k+1) -
    x_p(t_k))/dt`` exactly and ``mean(x_p)``, ``mean(xi_2)``, ``mean(Omega_z x_v1)`` by the trapezoid.
    The fit of each term on the averaged regressors splits the coefficient of :func:`rate_estimate`
    (``zoh=True``) into its sources. Needs the run's configuration (K, D) and every sample (stride 1).

    Returns
    -------
    RateBudget

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> zero = mg.simulate(mg.presets.paper().replace(Omega_z=0.0), T=10.0)
    >>> b = mg.metrics.rate_budget(zero, t_from=1.0)
    >>> b.damping_coupling, bool(abs(b.inphase - (b.damping_coupling + b.loop)) < 1e-7)
    (0.001, True)
    """
    _check_result(res)
    if res.config is None:
        raise ValidationError("res", "a run without its configuration", "a run of a Config (K and D are needed)")
    if res.mode != "sampled":
        raise ValidationError("res.mode", res.mode, "'sampled' (the budget integrates the plant over held samples)")
    m, t_from, t_to = _window(res, t_from, t_to, least=4)
    _consecutive(res, m)
    dt = res.dt
    K = np.asarray(res.config.plant.K, float)
    D = np.asarray(res.config.plant.D, float)
    xp, xv = res.x_p[m], res.x_v[m]
    q = res.u_q[m, 1][:-1]
    xi2 = res.signal("xi[1]")[m] if res.has("xi[1]") else np.zeros(xp.shape[0])
    om = true_rate(res)[m]
    mean_v1 = np.diff(xp[:, 0]) / dt  # exact: the mean of x_v1 over the sample
    mean_p1 = _held_average(xp[:, 0])
    A = np.stack([mean_v1, mean_p1, np.ones_like(mean_v1)], axis=1)

    def half_coef(y):
        return 0.5 * float(_solve(A, y)[0])

    inphase = half_coef(q)
    terms = {
        "sense_inertia": half_coef(np.diff(xv[:, 1]) / dt),
        "sense_damping": half_coef(D[1, 1] * np.diff(xp[:, 1]) / dt),
        "sense_stiffness": half_coef(K[1, 1] * _held_average(xp[:, 1])),
        "disturbance": half_coef(-_held_average(xi2)),
    }
    coupling = 0.5 * float(D[1, 0])
    rate = half_coef(2.0 * _held_average(om) * mean_v1)
    # K_12 x_p1 is a regressor itself and D_12 x_v1 too: they add nothing to the coefficient but K_12, D_12
    unexplained = float(inphase - coupling - rate - sum(terms.values()))
    return RateBudget(inphase=inphase, damping_coupling=coupling, rate=rate, unexplained=unexplained, **terms)


# ----------------------------------------------------------------------------- one number per run
SOURCES = ("fit", "readout")


def rate_output(res, t_from: float = 1.0, t_to: float = math.inf, *, source: str = "fit", d12=None,
                reference=None) -> float:
    """The rate a run reports: one number.

    ``source="fit"``: ``Omega_z_hat`` of :func:`rate_estimate` over the window; ``"readout"``: the
    mean of the readout block's ``Omega_z_hat`` signal over the window (the readout must be in the
    loop: ``cfg.replace(readout=True)``). ``reference``: a run of the same loop whose output over the
    same window is subtracted (a zero-rate run: its disturbance-driven part is common to both).
    """
    _check_result(res)
    if source not in SOURCES:
        raise ValidationError("source", source, f"one of {list(SOURCES)}")
    if source == "fit":
        out = rate_estimate(res, t_from, t_to, d12=d12).Omega_z_hat
    else:
        if d12 is not None:
            raise ValidationError("d12", d12, "None with source='readout' (the block subtracts its readout_d12)")
        if not res.has("Omega_z_hat"):
            raise ValidationError("source", source, "'fit' for a run without the readout block",
                                  hint="Put it in the loop with cfg.replace(readout=True).")
        m, _, _ = _window(res, t_from, t_to, least=1)
        out = float(np.mean(res.signal("Omega_z_hat")[m]))
    if reference is not None:
        _check_result(reference, "reference")
        out -= rate_output(reference, t_from, t_to, source=source, d12=d12)
    return float(out)


def zero_rate_output(res, t_from: float = 1.0, t_to: float = math.inf, *, source: str = "fit", d12=None) -> float:
    """The zero-rate output (bias): what a run at ``Omega_z = 0`` reports (:func:`rate_output`).

    With ``d12=0`` (``source="fit"``) it is the uncalibrated bias, ``D_12/2`` plus the loop's part
    (:func:`rate_budget`); with the default ``d12`` (the plant's ``D_12``) the loop's part alone.
    Refuses a run whose true rate is not zero.
    """
    _check_result(res)
    om = true_rate(res)[res.window(t_from, t_to)]
    if om.size and not np.all(om == 0.0):
        raise ValidationError("res", f"a run at Omega_z = {float(np.max(np.abs(om))):g}", "a run at Omega_z = 0",
                              hint="cfg.replace(Omega_z=0.0) (and rate_profile='constant').")
    return rate_output(res, t_from, t_to, source=source, d12=d12)


# ----------------------------------------------------------------------------- scale factor
@dataclass(frozen=True)
class ScaleFactor:
    """The straight line ``output = scale_factor * rate + bias`` through a rate sweep, and how far
    the points lie from it.

    Attributes
    ----------
    scale_factor, bias : float
        Least-squares slope and intercept (the bias is the line's zero-rate output).
    nonlinearity : float
        Largest distance of a point from the line as a fraction of the full-scale output
        ``max |scale_factor * rate|`` (IEEE Std 528's definition; times 1e6 for ppm).
    rates, outputs, residuals : ndarray
        The points and their distances from the line.
    """

    scale_factor: float
    bias: float
    nonlinearity: float
    rates: np.ndarray = field(repr=False)
    outputs: np.ndarray = field(repr=False)
    residuals: np.ndarray = field(repr=False)


def fit_scale_factor(rates, outputs) -> ScaleFactor:
    """The scale factor, bias and nonlinearity of rate/output pairs (at least three distinct rates).

    Examples
    --------
    >>> sf = fit_scale_factor([0.0, 0.1, 0.2], [0.001, 0.1011, 0.2009])
    >>> round(sf.scale_factor, 4), round(sf.bias, 5), round(sf.nonlinearity, 5)
    (0.9995, 0.00105, 0.0005)
    """
    r = np.asarray(rates, dtype=float).reshape(-1)
    y = np.asarray(outputs, dtype=float).reshape(-1)
    if r.size != y.size:
        raise ValidationError("outputs", f"{y.size} values", f"one per rate ({r.size})")
    if np.unique(r).size < 3 or not (np.all(np.isfinite(r)) and np.all(np.isfinite(y))):
        raise ValidationError("rates", rates, "at least three distinct finite rates, with finite outputs")
    A = np.stack([r, np.ones_like(r)], axis=1)
    sf, b = _solve(A, y)
    resid = y - (sf * r + b)
    full = float(np.max(np.abs(sf * r)))
    if not full > 0:
        raise ValidationError("outputs", outputs, "outputs that change with the rate (the fitted scale factor is 0)")
    return ScaleFactor(float(sf), float(b), float(np.max(np.abs(resid)) / full), r, y, resid)


def scale_factor(results, t_from: float = 1.0, t_to: float = math.inf, *, source: str = "fit", d12=None,
                 reference=None) -> ScaleFactor:
    """Scale factor and nonlinearity from runs at several constant rates (their true rates from
    their configurations), each reduced to :func:`rate_output`.

    ``reference``: a zero-rate run of the same loop, subtracted from each run's output over the same
    window (so that the fitted bias is the departure from it).

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> runs = [mg.simulate(mg.presets.paper().replace(Omega_z=w), T=10.0) for w in (0.0, 0.1, 0.2)]
    >>> sf = mg.metrics.scale_factor(runs, t_from=1.0)
    >>> bool(abs(sf.scale_factor - 1.0) < 0.01), bool(sf.nonlinearity < 0.01)
    (True, True)
    """
    runs = list(results)
    if len(runs) < 3:
        raise ValidationError("results", f"{len(runs)} runs", "at least three runs at distinct rates")
    rates, outs = [], []
    for k, r in enumerate(runs):
        _check_result(r, f"results[{k}]")
        om = true_rate(r)[r.window(t_from, t_to)]
        if om.size == 0 or not np.all(np.isfinite(om)) or np.ptp(om) != 0.0:
            raise ValidationError(f"results[{k}]", "a run without one known constant rate in the window",
                                  "runs at constant rates, made from a Config")
        rates.append(float(om[0]))
        outs.append(rate_output(r, t_from, t_to, source=source, d12=d12, reference=reference))
    return fit_scale_factor(rates, outs)


# ----------------------------------------------------------------------------- noise and bandwidth
def resolution(res, t_from: float = 1.0, t_to: float = math.inf, *, reference=None,
               signal: str = "Omega_z_hat") -> float:
    """The smallest rate change the readout resolves: the standard deviation of its output over the window.

    The readout's output wanders with what it does not reject (the disturbance's correlation with the
    drive, the measurement noise) at its own bandwidth; this is the 1-sigma of that wandering.
    ``reference``: a run of the same loop (the same configuration without noise, or another rate) whose
    output is subtracted sample by sample first: what remains is the part that differs between the runs
    (with a noise-free reference, the noise's alone).
    """
    _check_result(res)
    m, _, _ = _window(res, t_from, t_to, least=2)
    x = _signal(res, signal)[m]
    if reference is not None:
        _check_result(reference, "reference")
        mr = reference.window(t_from, t_to)
        if mr.sum() != m.sum() or not np.allclose(reference.t[mr], res.t[m], rtol=0, atol=1e-9):
            raise ValidationError("reference", "a run on other sample times", "a run on the same sample times")
        x = x - _signal(reference, signal)[mr]
    return float(np.std(x))


@dataclass(frozen=True)
class Bandwidth:
    """The readout's response to a rate step, as a frequency response.

    Attributes
    ----------
    bandwidth : float
        The first frequency (rad/s) at which the gain of the rate-to-output response falls to 1/sqrt(2).
    rise_time : float
        10 % to 90 % of the normalised step response (s).
    omega, gain : ndarray
        The frequency grid (rad/s) and the gain ``|H(j omega)|`` on it.
    step : ndarray
        The normalised step response, from the step time on (``t - t_step`` in ``time``).
    time : ndarray
    """

    bandwidth: float
    rise_time: float
    omega: np.ndarray = field(repr=False)
    gain: np.ndarray = field(repr=False)
    step: np.ndarray = field(repr=False)
    time: np.ndarray = field(repr=False)

    @property
    def bandwidth_hz(self) -> float:
        """The bandwidth in Hz."""
        return self.bandwidth / (2 * math.pi)


def step_bandwidth(t, s, omega=None) -> Bandwidth:
    """The -3 dB bandwidth and rise time of a normalised step response ``s(t)`` (``s(0) = 0``,
    ``s -> 1``), settled by the end of the record.

    ``H(j w) = integral of s'(t) e^{-j w t} dt = s(T) e^{-j w T} + j w integral of s(t) e^{-j w t} dt``
    (by parts, trapezoid rule), evaluated on a grid of frequencies (``omega``, default 200 points
    from ``0.1/T`` to the record's Nyquist frequency or ``1000/T``); the first crossing of
    ``1/sqrt(2)`` is then found to 1e-10 relative by Brent's method between its grid neighbours.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 20.0, 20001)
    >>> round(step_bandwidth(t, 1.0 - np.exp(-t / 0.5)).bandwidth, 3)   # a first-order lag: 1/tau
    2.0
    """
    from scipy.optimize import brentq

    t = np.asarray(t, dtype=float).reshape(-1)
    s = np.asarray(s, dtype=float).reshape(-1)
    if t.size != s.size or t.size < 8 or not np.all(np.diff(t) > 0) or not np.all(np.isfinite(s)):
        raise ValidationError("step", f"{s.size} samples", "a finite step response on increasing times (8 or more)")
    t = t - t[0]
    T = t[-1]
    if omega is None:
        dtm = float(np.min(np.diff(t)))
        omega = np.geomspace(0.1 / T, min(math.pi / dtm, 1e3 / T), 200)
    omega = np.asarray(omega, dtype=float).reshape(-1)

    def gain_at(w):
        return abs(s[-1] * np.exp(-1j * w * T) + 1j * w * np.trapezoid(s * np.exp(-1j * w * t), t))

    gain = np.array([gain_at(w) for w in omega])
    level = 1.0 / math.sqrt(2.0)
    below = np.nonzero(gain <= level)[0]
    if below.size == 0 or below[0] == 0:
        bw = math.nan
    else:
        k = below[0]
        bw = float(brentq(lambda w: gain_at(w) - level, omega[k - 1], omega[k], rtol=1e-10))

    def crossing(lv):
        idx = np.nonzero(s >= lv)[0]
        return float(t[idx[0]]) if idx.size else math.nan

    return Bandwidth(bw, crossing(0.9) - crossing(0.1), omega, gain, s, t)


def bandwidth(res, *, reference=None, t_step=None, step=None, signal: str = "Omega_z_hat") -> Bandwidth:
    """The bandwidth of the rate readout from a run with a rate step (``rate_profile="step"``).

    The readout's output from the step on, less the value before it (or less a ``reference`` run of
    the same loop without the step, sample by sample: the better choice, since the readout's
    disturbance-driven wander is common to both), divided by the step, is the normalised step
    response; its frequency response gives the bandwidth (:func:`step_bandwidth`). The step time and
    height come from the run's configuration unless given. The run must last until the response settles.
    """
    _check_result(res)
    cfg = res.config
    if (t_step is None or step is None) and (cfg is None or cfg.rate.kind != "step"):
        raise ValidationError("res", "a run without a configured rate step", "a run of rate_profile='step', or "
                              "t_step= and step= given")
    t_step = cfg.rate.t0 if t_step is None else _number("t_step", t_step)
    step = cfg.rate.amp if step is None else _number("step", step)
    if step == 0:
        raise ValidationError("step", step, "a step height other than 0")
    y = _signal(res, signal)
    if reference is not None:
        _check_result(reference, "reference")
        if reference.n != res.n or not np.allclose(reference.t, res.t, rtol=0, atol=1e-9):
            raise ValidationError("reference", "a run on other sample times", "a run on the same sample times")
        y = y - _signal(reference, signal)
        before = 0.0
    after = res.t >= t_step - 1e-12
    if after.sum() < 8 or (~after).sum() < 1:
        raise ValidationError("t_step", t_step, "a time inside the run, with samples before and after it")
    if reference is None:
        pre = (~after) & (res.t >= t_step - 1.0)
        before = float(np.mean(y[pre]))
    return step_bandwidth(res.t[after], (y[after] - before) / step)


@dataclass(frozen=True)
class AllanDeviation:
    """The overlapping Allan deviation of a rate signal (``allantools.oadev``).

    Attributes
    ----------
    taus, adev, adev_error : ndarray
        Averaging times (s), the deviation (rate units) and its error estimate.
    n : ndarray
        The number of terms in each estimate.
    """

    taus: np.ndarray
    adev: np.ndarray
    adev_error: np.ndarray
    n: np.ndarray

    @property
    def minimum(self) -> tuple:
        """``(tau, adev)`` at the curve's minimum: the bias instability's averaging time and level."""
        k = int(np.argmin(self.adev))
        return float(self.taus[k]), float(self.adev[k])


def allan_deviation(res, t_from: float = 1.0, t_to: float = math.inf, *, signal: str = "Omega_z_hat",
                    taus="octave", dt=None) -> AllanDeviation:
    """The overlapping Allan deviation of the rate output over a window (``allantools.oadev``).

    Parameters
    ----------
    res : SimulationResult or array_like
        A run (its ``signal``, sampled as recorded: a long run can be recorded with ``stride=``), or
        the rate samples themselves (then ``dt=`` is their spacing).
    t_from, t_to : float
        The window of a run.
    signal : str
        Default the readout's ``Omega_z_hat``.
    taus : "octave", "decade", "all" or array_like
        The averaging times (s), as ``allantools`` takes them.
    dt : float, optional
        The spacing of an array of samples.

    Returns
    -------
    AllanDeviation

    Examples
    --------
    White noise of standard deviation 1 sampled at 1 s: the Allan deviation falls as tau^-1/2.

    >>> import numpy as np
    >>> x = np.random.default_rng(0).standard_normal(100_000)
    >>> a = allan_deviation(x, dt=1.0, taus=[1.0, 100.0])
    >>> np.round(a.adev * np.sqrt(a.taus), 1)
    array([1., 1.])
    """
    import allantools

    from .result import SimulationResult

    if isinstance(res, SimulationResult):
        if dt is not None:
            raise ValidationError("dt", dt, "None for a run (its sample times are its own)")
        m, _, _ = _window(res, t_from, t_to, least=3)
        t = res.t[m]
        step = np.diff(t)
        if not np.allclose(step, step[0], rtol=1e-6, atol=0.0):
            raise ValidationError("res", "a run on uneven sample times", "evenly spaced samples in the window")
        x = _signal(res, signal)[m]
        dt = float(step[0])
    else:
        x = np.asarray(res, dtype=float).reshape(-1)
        if dt is None:
            raise ValidationError("dt", None, "the spacing (s) of the samples of an array")
        dt = _number("dt", dt)
        if not dt > 0:
            raise ValidationError("dt", dt, "> 0 (s)")
    if x.size < 3 or not np.all(np.isfinite(x)):
        raise ValidationError("res", f"{x.size} samples", "at least three finite samples")
    if isinstance(taus, str):
        if taus not in ("octave", "decade", "all"):
            raise ValidationError("taus", taus, "'octave', 'decade', 'all' or an array of times (s)")
    else:
        taus = np.asarray(taus, dtype=float).reshape(-1)
        if taus.size == 0 or not np.all(taus > 0):
            raise ValidationError("taus", taus, "averaging times > 0 (s)")
    tau, ad, ade, n = allantools.oadev(x, rate=1.0 / dt, data_type="freq", taus=taus)
    return AllanDeviation(np.asarray(tau), np.asarray(ad), np.asarray(ade), np.asarray(n))
