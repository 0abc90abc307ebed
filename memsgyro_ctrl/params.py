"""Parameters of the gyroscope, the reference, the disturbance and the controller.

Every group is a frozen dataclass that validates itself when it is made; a bad value raises
:class:`~memsgyro_ctrl.errors.ValidationError` naming the parameter, the value and what is
allowed. :class:`Config` holds one of each and offers :meth:`Config.replace` with the flat
names of the paper's symbols (``tau``, ``k1``, ``level_ratio`` ...).

Per-axis values are pairs ``(axis1, axis2)`` (1 = drive, 2 = sense); a scalar given to
:meth:`Config.replace` is used for both axes.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .errors import ValidationError
from .kernels.quantizers import log_level, sector_bound

__all__ = [
    "EVENT_COMPARE",
    "GAIN_MODES",
    "RATE_PROFILES",
    "Config",
    "DSCParams",
    "DisturbanceParams",
    "EstimatorParams",
    "FunnelParams",
    "LawParams",
    "PhysicalGyro",
    "PlantParams",
    "QuantizerParams",
    "RateProfile",
    "ReadoutParams",
    "ReferenceParams",
    "SensorParams",
    "default_centers",
    "nondimensionalize",
]

GAIN_MODES = ("sector", "as_printed")
#: What the event-triggered sender compares with its value at the last transmission: u, or Q(u).
EVENT_COMPARE = ("input", "quantized")


# ----------------------------------------------------------------------------- helpers
#: Largest number of estimator nodes (each node is a Gaussian basis function evaluated at every step).
MAX_NODES = 100_000


def _is_real(value) -> bool:
    """A real number: int, float or a numpy scalar of those; not a bool, not a string."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.dtype.kind in "fiu"
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _finite_float(owner: str, name: str, value) -> float:
    """``value`` as a float: a real number (strings and bools are refused, not converted), finite."""
    if type(value) is float and math.isfinite(value):  # the common case, decided without the checks below
        return value
    if not _is_real(value):
        if isinstance(value, (str, bytes)):
            hint = "This is a string: give the number itself, e.g. 0.1 rather than '0.1'."
        elif isinstance(value, (bool, np.bool_)):
            hint = "This is a bool, which is not read as a number."
        else:
            hint = f"This is a {type(value).__name__}."
        raise ValidationError(f"{owner}.{name}", value, "a real number", hint=hint)
    try:
        x = float(value)
    except OverflowError:
        raise ValidationError(f"{owner}.{name}", value, "a finite real number (this one is too large for a float)") \
            from None
    if not math.isfinite(x):
        raise ValidationError(f"{owner}.{name}", value, "a finite real number")
    return x


def _whole(owner: str, name: str, value, lo: int, hi: int | None = None, extra: str = "") -> int:
    """``value`` as an int in ``[lo, hi]``: a whole number (bools and floats are refused)."""
    allowed = f"a whole number >= {lo}" + (f" and <= {hi:,}" if hi is not None else "") + extra
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValidationError(f"{owner}.{name}", value, allowed)
    if value < lo or (hi is not None and value > hi):
        raise ValidationError(f"{owner}.{name}", value, allowed)
    return int(value)


def _pair(owner: str, name: str, value, *, positive=False, nonneg=False, open01=False) -> tuple:
    """Coerce ``value`` to a pair of finite floats and check its sign/range."""
    if isinstance(value, str):
        raise ValidationError(f"{owner}.{name}", value, "a pair of numbers (axis1, axis2)")
    if type(value) is tuple and len(value) == 2 and type(value[0]) is float and type(value[1]) is float:
        items = value  # a pair of floats (what a validated record holds): no array needed to tell
    else:
        items = _pair_items(owner, name, value)
    out = tuple(_finite_float(owner, name, v) for v in items)
    for v in out:
        if positive and not v > 0:
            raise ValidationError(f"{owner}.{name}", value, "> 0 on both axes")
        if nonneg and not v >= 0:
            raise ValidationError(f"{owner}.{name}", value, ">= 0 on both axes")
        if open01 and not 0 < v < 1:
            raise ValidationError(f"{owner}.{name}", value, "in the open interval (0, 1) on both axes")
    return out


def _pair_items(owner: str, name: str, value) -> list:
    """The two items of a pair given as a sequence, or one number twice."""
    arr = np.asarray(value, dtype=object)
    if arr.ndim == 0:
        items = [value, value]
    elif arr.shape == (2,):
        items = list(value)
    else:
        raise ValidationError(
            f"{owner}.{name}", value, "a pair (axis1, axis2) or a single number for both axes"
        )
    return items


def _matrix(owner: str, name: str, value) -> tuple:
    if isinstance(value, (str, bytes)):
        raise ValidationError(f"{owner}.{name}", value, "a 2x2 matrix of real numbers")
    if (type(value) is tuple and len(value) == 2 and type(value[0]) is tuple and type(value[1]) is tuple
            and len(value[0]) == 2 and len(value[1]) == 2):
        # nested pairs (what a validated record holds): no array needed to tell the shape
        return tuple(tuple(_finite_float(owner, name, v) for v in row) for row in value)
    try:
        arr = np.asarray(value, dtype=object)
    except (TypeError, ValueError):
        raise ValidationError(f"{owner}.{name}", value, "a 2x2 matrix of real numbers") from None
    if arr.shape != (2, 2):
        raise ValidationError(f"{owner}.{name}", value, "a 2x2 matrix")
    return tuple(tuple(_finite_float(owner, name, v) for v in row) for row in arr.tolist())


class _Group:
    """Mixin: conversion to plain dicts."""

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# ----------------------------------------------------------------------------- plant
@dataclass(frozen=True)
class PhysicalGyro:
    """A z-axis vibratory MEMS gyroscope in SI units, as in (57).

    Defaults are the paper's device (57), which is Fei's standard set.
    ``Omega_z`` is the angular rate in rad/s.
    """

    m: float = 1.8e-7
    k_xx: float = 63.955
    k_yy: float = 95.92
    k_xy: float = 12.779
    d_xx: float = 1.8e-6
    d_yy: float = 1.8e-6
    d_xy: float = 3.6e-7
    Omega_z: float = 100.0

    def __post_init__(self):
        for f in fields(self):
            v = _finite_float("PhysicalGyro", f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, v)
        if not self.m > 0:
            raise ValidationError("PhysicalGyro.m", self.m, "> 0 (a mass in kg)")
        for n in ("k_xx", "k_yy", "d_xx", "d_yy"):
            if not getattr(self, n) > 0:
                raise ValidationError(f"PhysicalGyro.{n}", getattr(self, n), "> 0")


def nondimensionalize(phys: PhysicalGyro | None = None, omega_0: float = 1e3) -> dict:
    """Nondimensional plant matrices from a physical device, (2)-(3) and (58).

    Parameters
    ----------
    phys : PhysicalGyro, optional
        The device in SI units; default the paper's (57).
    omega_0 : float
        Reference angular frequency in rad/s (the paper uses 1 kHz, i.e. 1e3).

    Returns
    -------
    dict
        ``{"K": 2x2, "D": 2x2, "Omega_z": float}`` with ``K = k/(m omega_0^2)``,
        ``D = d/(m omega_0)`` and ``Omega_z = Omega_z/omega_0``.

    Notes
    -----
    Erratum E1: (3) prints a square root on the diagonal of K, and (58) prints
    ``k_y^2 = 355.3``. The diagonal is ``k/(m omega_0^2)`` itself; for the paper's device
    ``k_yy/(m omega_0^2) = 532.9`` (``docs/paper_errata.md``).

    Examples
    --------
    >>> nd = nondimensionalize()
    >>> round(nd["K"][0][0], 1), round(nd["K"][1][1], 1), round(nd["K"][0][1], 2)
    (355.3, 532.9, 70.99)
    """
    phys = PhysicalGyro() if phys is None else phys
    omega_0 = _finite_float("nondimensionalize", "omega_0", omega_0)
    if not omega_0 > 0:
        raise ValidationError("nondimensionalize.omega_0", omega_0, "> 0 (rad/s)")
    mw2 = phys.m * omega_0**2
    mw = phys.m * omega_0
    K = ((phys.k_xx / mw2, phys.k_xy / mw2), (phys.k_xy / mw2, phys.k_yy / mw2))  # (3), E1
    D = ((phys.d_xx / mw, phys.d_xy / mw), (phys.d_xy / mw, phys.d_yy / mw))  # (3)
    return {"K": K, "D": D, "Omega_z": phys.Omega_z / omega_0}


@dataclass(frozen=True)
class PlantParams(_Group):
    """Nondimensional gyroscope (1)-(4) and its initial state.

    ``K`` and ``D`` are 2x2; ``Omega_z`` the nondimensional angular rate.
    """

    K: Any = ((355.3, 70.99), (70.99, 532.9))
    D: Any = ((0.01, 0.002), (0.002, 0.01))
    Omega_z: float = 0.1
    x_p0: Any = (-0.9, 0.5)
    x_v0: Any = (0.0, 0.0)

    def __post_init__(self):
        o = "PlantParams"
        object.__setattr__(self, "K", _matrix(o, "K", self.K))
        object.__setattr__(self, "D", _matrix(o, "D", self.D))
        object.__setattr__(self, "Omega_z", _finite_float(o, "Omega_z", self.Omega_z))
        object.__setattr__(self, "x_p0", _pair(o, "x_p0", self.x_p0))
        object.__setattr__(self, "x_v0", _pair(o, "x_v0", self.x_v0))

    @classmethod
    def from_physical(cls, phys: PhysicalGyro | None = None, omega_0: float = 1e3, **kw):
        """The plant of a physical device (see :func:`nondimensionalize`)."""
        return cls(**nondimensionalize(phys, omega_0), **kw)


@dataclass(frozen=True)
class DisturbanceParams(_Group):
    """External disturbance (60): ``xi_i = a_i cos(w_i t) + b_i sin(v_i t)``."""

    cos_amp: Any = (20.0, 10.0)
    cos_freq: Any = (30.0, 40.0)
    sin_amp: Any = (30.0, 20.0)
    sin_freq: Any = (20.0, 20.0)

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _pair("DisturbanceParams", f.name, getattr(self, f.name)))


@dataclass(frozen=True)
class ReferenceParams(_Group):
    """Reference (59): ``x_pd_i = amp_i sin(freq_i t)``; the paper's is ``[sin(4.17 t), 0]``."""

    amp: Any = (1.0, 0.0)
    freq: Any = (4.17, 4.17)

    def __post_init__(self):
        object.__setattr__(self, "amp", _pair("ReferenceParams", "amp", self.amp))
        object.__setattr__(self, "freq", _pair("ReferenceParams", "freq", self.freq))


@dataclass(frozen=True)
class FunnelParams(_Group):
    """Prescribed performance (13)-(14): ``rho = (rho_0 - rho_inf) e^{-l t} + rho_inf``.

    The funnel is ``-eps_lo rho < e_p < eps_up rho``. Table 1's ``eps_3 = 1, eps_2 = 0.9``
    are the lower bounds ``eps_lo``.
    """

    l: Any = (20.0, 20.0)
    rho_0: Any = (1.1, 0.8)
    rho_inf: Any = (0.15, 0.1)
    eps_up: Any = (1.0, 0.9)
    eps_lo: Any = (1.0, 0.9)

    def __post_init__(self):
        o = "FunnelParams"
        for n in ("l", "rho_0", "rho_inf", "eps_up", "eps_lo"):
            object.__setattr__(self, n, _pair(o, n, getattr(self, n), positive=True))
        for i in range(2):
            if not self.rho_0[i] >= self.rho_inf[i]:
                raise ValidationError(
                    f"{o}.rho_0", self.rho_0, f">= rho_inf = {self.rho_inf} on both axes (a funnel narrows)"
                )


@dataclass(frozen=True)
class QuantizerParams(_Group):
    """The actuator channel: logarithmic quantizer (5), the uniform comparison quantizer, and the
    two channels with sampled memory built on (5).

    ``level_ratio`` is the paper's delta (the ratio of successive levels, Table 1: 0.9);
    ``levels`` is N, the number of positive levels (``None``: unbounded; open choice E3:
    above the top level the output saturates at ``u_N``). ``uq_step`` is the step of the
    uniform quantizer (mid-tread, unbounded).

    ``hyst_margin`` (in [0, 1)) is the hysteresis LQ's margin (``quantizer="hysteresis"``): the
    level is kept until u leaves its cell of (5) by this fraction of a cell on the logarithmic
    axis (0: the LQ itself). ``event_threshold`` (>= 0), ``event_floor`` (>= 0) and
    ``event_compare`` (``"input"`` or ``"quantized"``) set the event-triggered sender
    (``quantizer="event"``): it transmits (5) of u when ``|c - c_ref| > event_threshold |c_ref| +
    event_floor``, with c = u (``"input"``) or c = Q(u) (``"quantized"``) and c_ref its value at
    the last transmission (0 and 0: the LQ itself). See :mod:`memsgyro_ctrl.blocks.quantizers`.
    """

    u_min: Any = (0.5, 0.5)
    level_ratio: Any = (0.9, 0.9)
    levels: int | None = 91
    uq_step: Any = (0.5, 0.5)
    hyst_margin: Any = (0.2, 0.2)
    event_threshold: Any = (0.05, 0.05)
    event_floor: Any = (0.0, 0.0)
    event_compare: str = "input"

    def __post_init__(self):
        o = "QuantizerParams"
        object.__setattr__(self, "u_min", _pair(o, "u_min", self.u_min, positive=True))
        object.__setattr__(self, "level_ratio", _pair(o, "level_ratio", self.level_ratio, open01=True))
        object.__setattr__(self, "uq_step", _pair(o, "uq_step", self.uq_step, positive=True))
        hm = _pair(o, "hyst_margin", self.hyst_margin, nonneg=True)
        if not all(v < 1 for v in hm):
            raise ValidationError(f"{o}.hyst_margin", self.hyst_margin, "in [0, 1) on both axes (a fraction of a cell)",
                                  hint="At 1 the widened cell covers both neighbouring cells, so the level could "
                                       "only jump two cells at a time.")
        object.__setattr__(self, "hyst_margin", hm)
        object.__setattr__(self, "event_threshold", _pair(o, "event_threshold", self.event_threshold, nonneg=True))
        object.__setattr__(self, "event_floor", _pair(o, "event_floor", self.event_floor, nonneg=True))
        if not isinstance(self.event_compare, str) or self.event_compare not in EVENT_COMPARE:
            raise ValidationError(f"{o}.event_compare", self.event_compare, f"one of {EVENT_COMPARE}")
        if self.levels is not None:
            n = _whole(o, "levels", self.levels, 1, extra=", or None for unbounded")
            for um, d in zip(self.u_min, self.level_ratio):
                # u_N = d^(1-N) u_min must be a finite float (log10 of the largest float is 308.25)
                n_max = int((308 - math.log10(um)) / -math.log10(d))
                if n > n_max:
                    raise ValidationError(
                        f"{o}.levels", self.levels,
                        f"a whole number in [1, {n_max:,}] for level_ratio {d:g} and u_min {um:g}, or None",
                        hint="Above that the top level u_N = level_ratio**(1 - N) * u_min overflows; "
                             "levels=None is the unbounded quantizer.")
            object.__setattr__(self, "levels", n)

    @property
    def eta(self) -> tuple:
        """Sector bound ``eta = (1 - d)/(1 + d)`` of each axis (erratum E2)."""
        return tuple(float(sector_bound(d)) for d in self.level_ratio)

    @property
    def top_level(self) -> tuple:
        """``u_N = d^(1-N) u_min`` of each axis (``inf`` when unbounded)."""
        if self.levels is None:
            return (math.inf, math.inf)
        return tuple(float(log_level(float(self.levels), um, d)) for um, d in zip(self.u_min, self.level_ratio))


def default_centers(n: int) -> tuple:
    """Open choice E4: ``n`` centres evenly spaced on [-1, 1], ``c_j = [s_j, s_j]``."""
    s = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    return tuple((float(v), float(v)) for v in s)


@dataclass(frozen=True)
class EstimatorParams(_Group):
    """Neural estimator (19)-(23): Gaussian basis (11) with ``n_nodes`` centres and width b.

    ``centers`` is an ``(n_nodes, 2)`` array of centres in ``[x_p_i, x_v_i]``, shared by both
    axes; ``None`` gives the default of open choice E4.
    """

    n_nodes: int = 10
    width: float = 1.5
    centers: Any = None
    Gamma: Any = (1800.0, 1850.0)
    kappa: Any = (0.1056, 0.0568)

    def __post_init__(self):
        o = "EstimatorParams"
        object.__setattr__(self, "n_nodes", _whole(o, "n_nodes", self.n_nodes, 1, MAX_NODES))
        w = _finite_float(o, "width", self.width)
        if not w > 0:
            raise ValidationError(f"{o}.width", self.width, "> 0")
        object.__setattr__(self, "width", w)
        if self.centers is None:
            object.__setattr__(self, "centers", default_centers(self.n_nodes))
        else:
            try:
                c = np.asarray(self.centers, dtype=object)
            except (TypeError, ValueError):
                raise ValidationError(f"{o}.centers", self.centers, "an (n_nodes, 2) array of numbers") from None
            if isinstance(self.centers, (str, bytes)) or c.shape != (self.n_nodes, 2):
                raise ValidationError(
                    f"{o}.centers", f"array of shape {c.shape}", f"of shape (n_nodes, 2) = ({self.n_nodes}, 2)",
                    hint="Give one [x_p, x_v] centre per node, or centers=None for the default.",
                )
            object.__setattr__(self, "centers", tuple(tuple(_finite_float(o, "centers", v) for v in row)
                                                      for row in c.tolist()))
        object.__setattr__(self, "Gamma", _pair(o, "Gamma", self.Gamma, positive=True))
        object.__setattr__(self, "kappa", _pair(o, "kappa", self.kappa, nonneg=True))


@dataclass(frozen=True)
class DSCParams(_Group):
    """Dynamic surface filter (27): ``tau abar' + abar = alpha``."""

    tau: Any = (0.05, 0.05)

    def __post_init__(self):
        object.__setattr__(self, "tau", _pair("DSCParams", "tau", self.tau, positive=True))


@dataclass(frozen=True)
class LawParams(_Group):
    """Gains of the virtual control (26) and the quantized law (45).

    ``gain_mode``: ``"sector"`` divides (45) by ``1 - eta`` (the theory, erratum E2);
    ``"as_printed"`` divides by ``1 - delta`` with delta the level ratio, as (45) is printed.
    """

    k1: Any = (150.0, 150.0)
    k2: Any = (80.0, 150.0)
    beta1: Any = (10.0, 10.0)
    beta2: Any = (20.0, 20.0)
    gain_mode: str = "sector"

    def __post_init__(self):
        o = "LawParams"
        for n in ("k1", "k2", "beta1", "beta2"):
            object.__setattr__(self, n, _pair(o, n, getattr(self, n), positive=True))
        if not isinstance(self.gain_mode, str) or self.gain_mode not in GAIN_MODES:
            raise ValidationError(f"{o}.gain_mode", self.gain_mode, f"one of {GAIN_MODES}")


# ----------------------------------------------------------------------------- beyond the paper: the rate
#: The kinds of angular-rate profile :class:`RateProfile` offers.
RATE_PROFILES = ("constant", "step", "ramp", "sine")

#: Largest seed of the measurement noise (seeds are carried in the kernels' float64 parameter vector).
MAX_SEED = 2**53


def _flag(owner: str, name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValidationError(f"{owner}.{name}", value, "True or False")
    return bool(value)


@dataclass(frozen=True)
class RateProfile(_Group):
    """The angular rate as a function of time: ``Omega_z(t) = Omega_z + r(t)``.

    ``Omega_z`` is the plant's (:class:`PlantParams`), the rate before ``t0``; ``r(t)`` is
    ``0`` (``kind="constant"``, the paper's setting), a step ``amp H(t - t0)``, a ramp
    ``slope max(t - t0, 0)`` or a sine ``amp sin(freq (t - t0)) H(t - t0)`` (``freq`` in rad/s,
    as the reference's and the disturbance's). Nondimensional rate units, as ``Omega_z``.
    """

    kind: str = "constant"
    amp: float = 0.0
    t0: float = 0.0
    slope: float = 0.0
    freq: float = 1.0

    def __post_init__(self):
        o = "RateProfile"
        if not isinstance(self.kind, str) or self.kind not in RATE_PROFILES:
            raise ValidationError(f"{o}.kind", self.kind, f"one of {RATE_PROFILES}")
        for n in ("amp", "t0", "slope", "freq"):
            object.__setattr__(self, n, _finite_float(o, n, getattr(self, n)))
        if not self.t0 >= 0:
            raise ValidationError(f"{o}.t0", self.t0, ">= 0 (s)")
        if not self.freq > 0:
            raise ValidationError(f"{o}.freq", self.freq, "> 0 (rad/s)")

    @property
    def time_varying(self) -> bool:
        """The rate is not the plant's constant ``Omega_z`` (the diagram has a rate-profile block)."""
        return self.kind != "constant"


@dataclass(frozen=True)
class SensorParams(_Group):
    """The measurements as a digital implementation sees them (``docs/rate.md``).

    Each stage is a block between the gyroscope's ``x_p, x_v`` and the controller, present when
    switched on: measurement noise (``noise_std_p`` or ``noise_std_v`` > 0: white Gaussian, one
    draw per sample, reproducible from ``noise_seed``), an ADC (``adc_bits`` not None: a mid-tread
    converter of ``adc_bits`` bits over ``[-adc_fs, adc_fs)`` on each measurement) and a one-sample
    computation delay (``compute_delay``). Per-axis pairs, as everywhere.
    """

    noise_std_p: Any = (0.0, 0.0)
    noise_std_v: Any = (0.0, 0.0)
    noise_seed: int = 0
    adc_bits: int | None = None
    adc_fs_p: Any = (2.0, 2.0)
    adc_fs_v: Any = (150.0, 150.0)
    compute_delay: bool = False

    def __post_init__(self):
        o = "SensorParams"
        object.__setattr__(self, "noise_std_p", _pair(o, "noise_std_p", self.noise_std_p, nonneg=True))
        object.__setattr__(self, "noise_std_v", _pair(o, "noise_std_v", self.noise_std_v, nonneg=True))
        object.__setattr__(self, "noise_seed", _whole(o, "noise_seed", self.noise_seed, 0, MAX_SEED))
        if self.adc_bits is not None:
            object.__setattr__(self, "adc_bits", _whole(o, "adc_bits", self.adc_bits, 1, 48,
                                                        extra=", or None for no ADC"))
        object.__setattr__(self, "adc_fs_p", _pair(o, "adc_fs_p", self.adc_fs_p, positive=True))
        object.__setattr__(self, "adc_fs_v", _pair(o, "adc_fs_v", self.adc_fs_v, positive=True))
        object.__setattr__(self, "compute_delay", _flag(o, "compute_delay", self.compute_delay))

    @property
    def noise(self) -> bool:
        """Measurement noise is on (a standard deviation > 0)."""
        return any(v > 0 for v in self.noise_std_p + self.noise_std_v)

    @property
    def adc(self) -> bool:
        """The ADC is on."""
        return self.adc_bits is not None

    @property
    def stages(self) -> tuple:
        """The sensor stages that are on, in the order of the signal path."""
        return tuple(n for n, on in (("noise", self.noise), ("adc", self.adc), ("delay", self.compute_delay)) if on)


@dataclass(frozen=True)
class ReadoutParams(_Group):
    """The force-rebalance rate readout (``docs/rate.md``).

    ``enabled`` puts the readout block in the loop of :func:`~memsgyro_ctrl.build_closed_loop`;
    ``tau`` is the time constant (s) of each of the four first-order sections of its low-pass
    filter (bandwidth ``0.435/tau`` rad/s); the filter's inputs are zero before ``t_on`` (s), so
    the initial transient of the loop does not enter the estimate; ``d12`` is the in-phase
    coefficient's offset subtracted before halving, the damping coupling ``D_12`` (None: the
    plant's ``D[1][0]``; 0 gives the uncalibrated output).
    """

    enabled: bool = False
    tau: float = 1.0
    t_on: float = 0.5
    d12: float | None = None

    def __post_init__(self):
        o = "ReadoutParams"
        object.__setattr__(self, "enabled", _flag(o, "enabled", self.enabled))
        object.__setattr__(self, "tau", _finite_float(o, "tau", self.tau))
        if not self.tau > 0:
            raise ValidationError(f"{o}.tau", self.tau, "> 0 (s)")
        object.__setattr__(self, "t_on", _finite_float(o, "t_on", self.t_on))
        if not self.t_on >= 0:
            raise ValidationError(f"{o}.t_on", self.t_on, ">= 0 (s)")
        if self.d12 is not None:
            object.__setattr__(self, "d12", _finite_float(o, "d12", self.d12))


# ----------------------------------------------------------------------------- config
_GROUPS = {
    "plant": PlantParams,
    "disturbance": DisturbanceParams,
    "reference": ReferenceParams,
    "funnel": FunnelParams,
    "quantizer": QuantizerParams,
    "estimator": EstimatorParams,
    "dsc": DSCParams,
    "law": LawParams,
    "rate": RateProfile,
    "sensor": SensorParams,
    "readout": ReadoutParams,
}

# flat name -> (group, field). The paper's symbols spelled out (ARCHITECTURE.md), plus the
# reference, disturbance and uniform-quantizer names that the paper fixes in (59)-(60).
FLAT_NAMES: dict[str, tuple[str, str]] = {
    "K": ("plant", "K"), "D": ("plant", "D"), "Omega_z": ("plant", "Omega_z"),
    "x_p0": ("plant", "x_p0"), "x_v0": ("plant", "x_v0"),
    "l": ("funnel", "l"), "rho_0": ("funnel", "rho_0"), "rho_inf": ("funnel", "rho_inf"),
    "eps_up": ("funnel", "eps_up"), "eps_lo": ("funnel", "eps_lo"),
    "u_min": ("quantizer", "u_min"), "level_ratio": ("quantizer", "level_ratio"),
    "levels": ("quantizer", "levels"), "uq_step": ("quantizer", "uq_step"),
    "hyst_margin": ("quantizer", "hyst_margin"), "event_threshold": ("quantizer", "event_threshold"),
    "event_floor": ("quantizer", "event_floor"), "event_compare": ("quantizer", "event_compare"),
    "n_nodes": ("estimator", "n_nodes"), "width": ("estimator", "width"),
    "centers": ("estimator", "centers"), "Gamma": ("estimator", "Gamma"),
    "kappa": ("estimator", "kappa"),
    "tau": ("dsc", "tau"),
    "k1": ("law", "k1"), "k2": ("law", "k2"), "beta1": ("law", "beta1"),
    "beta2": ("law", "beta2"), "gain_mode": ("law", "gain_mode"),
    "ref_amp": ("reference", "amp"), "ref_freq": ("reference", "freq"),
    "dist_cos_amp": ("disturbance", "cos_amp"), "dist_cos_freq": ("disturbance", "cos_freq"),
    "dist_sin_amp": ("disturbance", "sin_amp"), "dist_sin_freq": ("disturbance", "sin_freq"),
    # beyond the paper: the rate as an input and an output, the measurements of a digital implementation
    "rate_profile": ("rate", "kind"), "rate_amp": ("rate", "amp"), "rate_t0": ("rate", "t0"),
    "rate_slope": ("rate", "slope"), "rate_freq": ("rate", "freq"),
    "noise_std_p": ("sensor", "noise_std_p"), "noise_std_v": ("sensor", "noise_std_v"),
    "noise_seed": ("sensor", "noise_seed"), "adc_bits": ("sensor", "adc_bits"), "adc_fs_p": ("sensor", "adc_fs_p"),
    "adc_fs_v": ("sensor", "adc_fs_v"), "compute_delay": ("sensor", "compute_delay"),
    "readout": ("readout", "enabled"), "readout_tau": ("readout", "tau"), "readout_t_on": ("readout", "t_on"),
    "readout_d12": ("readout", "d12"),
}


@dataclass(frozen=True)
class Config:
    """A complete configuration of the closed loop: one parameter group per block.

    Make one with a preset (:func:`memsgyro_ctrl.presets.paper`) and change it with
    :meth:`replace`, which takes the flat names (``cfg.replace(tau=(0.01, 0.01), levels=None)``).
    """

    plant: PlantParams = field(default_factory=PlantParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    funnel: FunnelParams = field(default_factory=FunnelParams)
    quantizer: QuantizerParams = field(default_factory=QuantizerParams)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)
    dsc: DSCParams = field(default_factory=DSCParams)
    law: LawParams = field(default_factory=LawParams)
    rate: RateProfile = field(default_factory=RateProfile)
    sensor: SensorParams = field(default_factory=SensorParams)
    readout: ReadoutParams = field(default_factory=ReadoutParams)
    name: str = "custom"

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise ValidationError("Config.name", self.name, "a string")
        for g, cls in _GROUPS.items():
            if not isinstance(getattr(self, g), cls):
                raise ValidationError(f"Config.{g}", getattr(self, g), f"a {cls.__name__}")
        # Theorem 1 needs the initial error inside the funnel: -eps_lo rho_0 < e_p(0) < eps_up rho_0.
        f, p, r = self.funnel, self.plant, self.reference
        for i in range(2):
            e0 = p.x_p0[i] - r.amp[i] * math.sin(0.0)  # x_pd(0) = amp sin(0)
            if not (-f.eps_lo[i] * f.rho_0[i] < e0 < f.eps_up[i] * f.rho_0[i]):
                raise ValidationError(
                    "PlantParams.x_p0", p.x_p0,
                    f"such that the initial error e_p(0) lies inside the funnel on axis {i + 1}: "
                    f"{-f.eps_lo[i] * f.rho_0[i]:.4g} < e_p(0) < {f.eps_up[i] * f.rho_0[i]:.4g} "
                    f"(e_p(0) = {e0:.4g})",
                    hint="Move x_p0 closer to the reference or widen rho_0.",
                )

    # -- changing a configuration --------------------------------------------------
    def replace(self, **changes) -> Config:
        """A copy with some parameters changed, by their flat names.

        Parameters
        ----------
        **changes
            Flat names (``tau``, ``k1``, ``levels`` ...; see ``Config.flat_names()``).
            A scalar given for a per-axis parameter is used on both axes. ``name`` renames.

        Raises
        ------
        ValidationError
            For an unknown name (the message lists the valid ones) or a bad value.

        Examples
        --------
        >>> from memsgyro_ctrl import presets
        >>> presets.paper().replace(tau=0.01).dsc.tau
        (0.01, 0.01)
        """
        per_group: dict[str, dict] = {}
        new_name = changes.pop("name", self.name)
        for key, value in changes.items():
            if key not in FLAT_NAMES:
                raise ValidationError(
                    "Config.replace", key, f"one of the parameter names {sorted(FLAT_NAMES)}"
                )
            g, f = FLAT_NAMES[key]
            per_group.setdefault(g, {})[f] = value
        est = per_group.get("estimator", {})
        if "n_nodes" in est and "centers" not in est:
            est["centers"] = None  # regenerate the default centres for the new size
        groups = {g: getattr(self, g) for g in _GROUPS}
        for g, ch in per_group.items():
            groups[g] = dataclasses.replace(groups[g], **ch)
        return Config(**groups, name=new_name)

    @staticmethod
    def flat_names() -> list[str]:
        """The names :meth:`replace` accepts."""
        return sorted(FLAT_NAMES)

    def get(self, flat_name: str):
        """The value of one parameter by its flat name."""
        if flat_name not in FLAT_NAMES:
            raise ValidationError("Config.get", flat_name, f"one of {sorted(FLAT_NAMES)}")
        g, f = FLAT_NAMES[flat_name]
        return getattr(getattr(self, g), f)

    # -- conversion ------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Nested plain-Python dict (JSON-serialisable)."""
        d = {g: getattr(self, g).to_dict() for g in _GROUPS}
        d["name"] = self.name
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, d: dict) -> Config:
        """Inverse of :meth:`to_dict`; validation applies."""
        if not isinstance(d, dict):
            raise ValidationError("Config.from_dict", type(d).__name__, "a dict as Config.to_dict() makes")
        unknown = set(d) - set(_GROUPS) - {"name"}
        if unknown:
            raise ValidationError("Config.from_dict", sorted(unknown), f"keys among {sorted(_GROUPS)} and 'name'")
        groups = {}
        for g, cls_ in _GROUPS.items():
            if g not in d:
                groups[g] = cls_()
                continue
            if not isinstance(d[g], dict):
                raise ValidationError(f"Config.from_dict[{g!r}]", d[g], f"a dict of the fields of {cls_.__name__}")
            known = {f.name for f in fields(cls_)}
            bad = sorted(set(d[g]) - known)
            if bad:
                raise ValidationError(f"Config.from_dict[{g!r}]", bad, f"field names of {cls_.__name__}: {sorted(known)}")
            groups[g] = cls_(**d[g])
        return cls(**groups, name=d.get("name", "custom"))

    @classmethod
    def from_json(cls, s: str) -> Config:
        """Inverse of :meth:`to_json`; validation applies."""
        try:
            d = json.loads(s)
        except (TypeError, ValueError) as exc:
            raise ValidationError("Config.from_json", s if isinstance(s, str) and len(s) < 80 else type(s).__name__,
                                  "a JSON text as Config.to_json() makes", hint=f"It does not parse: {exc}.") from None
        return cls.from_dict(d)

    # -- derived quantities ------------------------------------------------------------
    @property
    def gain_denominator(self) -> tuple:
        """``g`` of law (45): ``1 - eta`` (``"sector"``) or ``1 - delta`` (``"as_printed"``)."""
        if self.law.gain_mode == "sector":
            return tuple(1.0 - e for e in self.quantizer.eta)
        return tuple(1.0 - d for d in self.quantizer.level_ratio)

    def __str__(self) -> str:  # a compact table for the terminal
        lines = [f"Config '{self.name}'"]
        for k in sorted(FLAT_NAMES):
            if k == "centers":
                continue
            lines.append(f"  {k:14s} {self.get(k)}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        q, e = self.quantizer, self.estimator
        return (f"Config('{self.name}': {len(FLAT_NAMES)} parameters in {len(_GROUPS)} blocks; "
                f"N = {q.levels} levels, n = {e.n_nodes} nodes, gain_mode '{self.law.gain_mode}'; "
                "print(cfg) lists them)")

    def _repr_html_(self) -> str:
        """The configuration as a table grouped by block, for notebooks."""
        from ._repr import config_html

        return config_html(self)
