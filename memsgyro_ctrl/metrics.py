"""Figures of merit of a run: data size, accuracy, funnel margin, transient; the rate output.

Each function of the loop takes a :class:`~memsgyro_ctrl.SimulationResult` and returns one value
per axis as a ``(2,)`` array (column 0 drive, column 1 sense). The rate sensor's figures
(:func:`rate_estimate`, :func:`scale_factor`, :func:`allan_deviation` ...) are those of
:mod:`memsgyro_ctrl.rate`, re-exported here.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ValidationError
from .rate import (
    allan_deviation,
    bandwidth,
    fit_scale_factor,
    rate_budget,
    rate_estimate,
    rate_output,
    resolution,
    scale_factor,
    zero_rate_output,
)

__all__ = [
    "allan_deviation",
    "bandwidth",
    "bits_per_sample",
    "distinct_levels",
    "fit_scale_factor",
    "funnel_margin",
    "overshoot",
    "peak_error",
    "rate_budget",
    "rate_estimate",
    "rate_output",
    "resolution",
    "scale_factor",
    "settling_time",
    "steady_max",
    "steady_std",
    "summary",
    "transmission_rate",
    "transmissions",
    "zero_rate_output",
]


def _signal(res, name):
    if not hasattr(res, name):
        raise ValidationError("signal", name, "the name of a per-axis signal of the result (e.g. 'u_q', 'e_p')")
    return np.asarray(getattr(res, name))


def _window(res, t_from, t_to):
    mask = res.window(t_from, t_to)
    if not np.any(mask):
        raise ValidationError("t_from", t_from, f"inside the run's time span [{res.t[0]:g}, {res.t[-1]:g}]")
    return mask


def transmissions(res, signal: str = "u_q") -> np.ndarray:
    """Number of samples that must be sent to the actuator, per axis.

    A sample is transmitted when its value differs from the previous sample's; the first
    is always sent (MODEL.md). The samples counted are those the actuator holds, at
    ``t_k = k dt`` for ``t_k < T``: the last record, at ``t = T``, drives nothing. So a 1 s
    run at dt = 1e-4 has 10,000 samples, and without a quantizer every one of them is sent:
    Table 2's "data size without LQ". The channels with memory (``quantizer="hysteresis"``,
    ``"event"``) send exactly the changes of the value the actuator holds, so this counts what
    they send.
    """
    x = _signal(res, signal)
    if x.shape[0] > 1:
        x = x[:-1]
    if x.shape[0] == 0:
        return np.zeros(2, dtype=int)
    changed = np.diff(x, axis=0) != 0
    return 1 + changed.sum(axis=0).astype(int)


def transmission_rate(res, t_from: float = 0.0, t_to: float = math.inf, signal: str = "u_q") -> np.ndarray:
    """Transmissions per second over ``t_from <= t_k < t_to``, per axis.

    The samples the actuator holds in the window (``t_k`` in it, the run's last record excluded as
    in :func:`transmissions`) are counted as :func:`transmissions` counts them, except that the
    first sample of the window is sent only if it differs from the sample before it (the window
    continues the run); the count is divided by the window's duration, ``n dt`` for its n samples.
    Without a quantizer this is ``1/dt`` on each axis. The run must be recorded at every sample.
    """
    x = _signal(res, signal)
    t = np.asarray(res.t)
    if t.size < 2:
        raise ValidationError("res", res, "a run with at least two samples")
    dt = float(res.dt)
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0):
        raise ValidationError("res", "stride > 1", "a run recorded at every sample (stride=1)")
    k = np.nonzero((t[:-1] >= t_from - 1e-9 * dt) & (t[:-1] < t_to - 1e-9 * dt))[0]
    if k.size == 0:
        raise ValidationError("t_from", t_from, f"inside the run's time span [{t[0]:g}, {t[-2]:g}]")
    sent = np.zeros(2)
    for i in range(2):
        seq = x[k, i]
        changed = int((np.diff(seq) != 0).sum())
        first = 1 if k[0] == 0 or seq[0] != x[k[0] - 1, i] else 0
        sent[i] = changed + first
    return sent / (k.size * dt)


def distinct_levels(res, signal: str = "u_q") -> np.ndarray:
    """Number of distinct values the signal takes on each axis."""
    x = _signal(res, signal)
    return np.array([np.unique(x[:, i]).size for i in range(2)])


def bits_per_sample(res, signal: str = "u_q") -> np.ndarray:
    """Bits a fixed-length code of the values that actually occur needs: ``ceil(log2(levels))``.

    For a quantized signal this is the word length of its channel; for an unquantized
    signal it only counts the distinct samples of this run (a real-valued channel would
    carry 32 or 64 bits a sample).
    """
    lv = distinct_levels(res, signal)
    return np.array([max(1, math.ceil(math.log2(n))) if n > 1 else 1 for n in lv])


def steady_std(res, t_from: float = 0.5, t_to: float = math.inf, signal: str = "e_p") -> np.ndarray:
    """Standard deviation of ``signal`` (default e_p) over ``t_from <= t <= t_to`` (Table 2's accuracy)."""
    x = _signal(res, signal)[_window(res, t_from, t_to)]
    return x.std(axis=0)


def steady_max(res, t_from: float = 0.5, t_to: float = math.inf, signal: str = "e_p") -> np.ndarray:
    """Largest ``|signal|`` over the window."""
    x = _signal(res, signal)[_window(res, t_from, t_to)]
    return np.abs(x).max(axis=0)


def funnel_margin(res, t_from: float = 0.0, t_to: float = math.inf) -> np.ndarray:
    """Worst normalised distance to the funnel: ``min_t min(eps_up - zeta, zeta + eps_lo)``.

    Positive: the error stayed inside (13); it is the fraction of rho by which it did.
    """
    m = _window(res, t_from, t_to)
    zeta = res.e_p[m] / res.rho[m]
    if res.config is not None:
        f = res.config.funnel
        return np.minimum(np.asarray(f.eps_up) - zeta, zeta + np.asarray(f.eps_lo)).min(axis=0)
    lo, hi = (np.asarray(b)[0] / np.asarray(res.rho)[0] for b in res.eps_bounds)  # a diagram's own limits
    return np.minimum(hi - zeta, zeta - lo).min(axis=0)


def peak_error(res, t_from: float = 0.0, t_to: float = math.inf) -> np.ndarray:
    """Largest ``|e_p|`` over the window (the transient peak from t = 0)."""
    return steady_max(res, t_from, t_to)


def overshoot(res) -> np.ndarray:
    """Largest excursion of e_p to the side opposite its initial sign (0 if it never crosses).

    For an initial error of zero the largest ``|e_p|`` is returned.
    """
    e = res.e_p
    out = np.empty(2)
    for i in range(2):
        s = np.sign(e[0, i])
        out[i] = np.max(-s * e[:, i]).clip(min=0.0) if s != 0 else np.abs(e[:, i]).max()
    return out


def settling_time(res, band=None) -> np.ndarray:
    """First time after which ``|e_p| <= band`` for the rest of the run (default band rho_inf).

    ``inf`` on an axis that is outside the band at the last sample.
    """
    band = np.asarray(res.config.funnel.rho_inf if band is None else band, float) * np.ones(2)
    out = np.empty(2)
    for i in range(2):
        outside = np.abs(res.e_p[:, i]) > band[i]
        if outside[-1]:
            out[i] = math.inf
        elif not outside.any():
            out[i] = res.t[0]
        else:
            last = np.nonzero(outside)[0][-1]
            out[i] = res.t[last + 1]
    return out


def summary(res, t_from: float = 0.5) -> dict:
    """All of the above as a dict of ``(2,)`` arrays."""
    return {
        "transmissions": transmissions(res), "bits_per_sample": bits_per_sample(res),
        "steady_std": steady_std(res, t_from), "steady_max": steady_max(res, t_from),
        "funnel_margin": funnel_margin(res), "peak_error": peak_error(res), "overshoot": overshoot(res),
        "settling_time": settling_time(res),
    }
