"""The angular rate as an input of the loop and as its output: rate profile and rate readout.

Beyond the paper (``docs/rate.md``): :func:`rate_profile` makes ``Omega_z(t)`` a signal that the
gyroscope's Coriolis term reads (``blocks.gyroscope(cfg, rate="input")``); :func:`rate_readout`
estimates the rate from the applied sense force ``Q(u_2)``, as a force-rebalance gyroscope does.
"""

from __future__ import annotations

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.rate import rate_profile as _profile
from ..kernels.rate import solve_normal3
from ..params import RATE_PROFILES
from ..signals import OMEGA_Z, OMEGA_Z_HAT, QUADRATURE, RATE_INPHASE, RATE_OFFSET, U_Q, X_P, X_V
from ._common import toolbox_block

# ----------------------------------------------------------------------------- the rate profile
PROFILE_NAMES = ("Omega_z", "rate_profile", "rate_amp", "rate_t0", "rate_slope", "rate_freq")
PROFILE_LAYOUT = ParamLayout(("Omega_z", 1), ("kind", 1), ("amp", 1), ("t0", 1), ("slope", 1), ("freq", 1))
_BASE, _KIND, _AMP, _T0, _SLOPE, _FREQ = (PROFILE_LAYOUT.Omega_z, PROFILE_LAYOUT.kind, PROFILE_LAYOUT.amp,
                                          PROFILE_LAYOUT.t0, PROFILE_LAYOUT.slope, PROFILE_LAYOUT.freq)


def pack_profile(cfg) -> np.ndarray:
    r = cfg.rate
    return PROFILE_LAYOUT.pack({"Omega_z": cfg.plant.Omega_z, "kind": float(RATE_PROFILES.index(r.kind)),
                                "amp": r.amp, "t0": r.t0, "slope": r.slope, "freq": r.freq})


@kernel
def profile_out(t, x, u, p, y):
    """``Omega_z(t)`` of the configured profile (``kernels.rate.rate_profile``)."""
    y[0] = _profile(t, p[_BASE], p[_KIND], p[_AMP], p[_T0], p[_SLOPE], p[_FREQ])


def rate_profile(cfg, name: str = "rate"):
    """The angular rate ``Omega_z(t)`` as a signal: a block of time only (no states, no inputs).

    ``Omega_z(t) = Omega_z + r(t)`` with ``r`` of ``cfg.rate`` (:class:`~memsgyro_ctrl.RateProfile`,
    flat names ``rate_profile, rate_amp, rate_t0, rate_slope, rate_freq``): 0, a step, a ramp or a
    sine. The kind is a parameter, not a structure: a batch may mix them.

    Returns
    -------
    KernelBlock
        Output ``Omega_z``; wire it to ``blocks.gyroscope(cfg, rate="input")``.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> cfg = mg.presets.paper().replace(rate_profile="step", rate_amp=0.05, rate_t0=1.0)
    >>> blk = mg.blocks.rate_profile(cfg)
    >>> [round(float(blk.output(t, [], [])[0]), 12) for t in (0.5, 1.0)]
    [0.1, 0.15]
    """
    return toolbox_block(cfg, kind="rate_profile", names=PROFILE_NAMES, packer=pack_profile, out=profile_out,
                         inputs=[], outputs=[OMEGA_Z], name=name)


# ----------------------------------------------------------------------------- the rate readout
#: Sections of the readout's low-pass filter: four first-order lags of time constant tau in cascade.
READOUT_ORDER = 4
#: The filtered products, in the order of the readout's states within a section.
READOUT_PRODUCTS = ("vv", "vp", "v", "pp", "p", "1", "qv", "qp", "q")
_NQ = len(READOUT_PRODUCTS)
READOUT_NAMES = ("readout_tau", "readout_t_on", "readout_d12", "D")
READOUT_LAYOUT = ParamLayout(("tau", 1), ("t_on", 1), ("d12", 1))
_TAU, _TON, _D12 = READOUT_LAYOUT.tau, READOUT_LAYOUT.t_on, READOUT_LAYOUT.d12
#: -3 dB bandwidth of the filter times tau: |1/(1 + j w tau)^4| = 1/sqrt(2) at w tau = sqrt(2^(1/4) - 1).
READOUT_BANDWIDTH_TAU = float(np.sqrt(2.0 ** (1.0 / READOUT_ORDER) - 1.0))


def readout_d12(cfg) -> float:
    """The in-phase offset the readout subtracts: ``readout_d12``, or the plant's ``D[1][0]`` if None."""
    d = cfg.readout.d12
    return float(cfg.plant.D[1][0]) if d is None else float(d)


def pack_readout(cfg) -> np.ndarray:
    r = cfg.readout
    return READOUT_LAYOUT.pack({"tau": r.tau, "t_on": r.t_on, "d12": readout_d12(cfg)})


@kernel
def readout_out(t, x, u, p, y):
    """The least-squares coefficients of ``Q(u_2)`` on ``x_v1, x_p1, 1`` from the filtered products.

    ``Omega_z_hat = (c_v - D_12)/2``; ``rate_inphase = c_v``, ``quadrature = c_p``, ``rate_offset = c_1``.
    """
    o = (READOUT_ORDER - 1) * _NQ
    cv, cp, c1 = solve_normal3(x[o], x[o + 1], x[o + 2], x[o + 3], x[o + 4], x[o + 5], x[o + 6], x[o + 7],
                               x[o + 8])
    y[0] = 0.5 * (cv - p[_D12])
    y[1] = cv
    y[2] = cp
    y[3] = c1


@kernel
def readout_rhs(t, x, u, p, dx):
    """Four first-order lags ``tau s' + s = input`` in cascade on each product of the regression."""
    q, v, d = u[0], u[1], u[2]
    g = 1.0 if t >= p[_TON] else 0.0
    tau = p[_TAU]
    dx[0] = (g * v * v - x[0]) / tau
    dx[1] = (g * v * d - x[1]) / tau
    dx[2] = (g * v - x[2]) / tau
    dx[3] = (g * d * d - x[3]) / tau
    dx[4] = (g * d - x[4]) / tau
    dx[5] = (g - x[5]) / tau
    dx[6] = (g * q * v - x[6]) / tau
    dx[7] = (g * q * d - x[7]) / tau
    dx[8] = (g * q - x[8]) / tau
    for s in range(1, READOUT_ORDER):
        for j in range(_NQ):
            k = s * _NQ + j
            dx[k] = (x[k - _NQ] - x[k]) / tau


def rate_readout(cfg, name: str = "readout"):
    """The force-rebalance rate readout: ``Omega_z_hat`` from the applied sense force.

    In closed loop the sense force balances the Coriolis force: ``Q(u_2) = (D_12 + 2 Omega_z) x_v1
    + K_12 x_p1 + (the loop's residual sense motion) - xi_2`` (``docs/rate.md``). The block
    demodulates ``Q(u_2)`` against the drive velocity ``x_v1`` (in phase) and position ``x_p1``
    (quadrature): it low-pass filters the products of the regression ``Q ~ c_v x_v1 + c_p x_p1 +
    c_1`` (four first-order sections of time constant ``readout_tau``, inputs zero before
    ``readout_t_on``) and solves the filtered normal equations, which normalises by the demodulated
    power of ``x_v1`` and removes the leak of the large quadrature into the rate channel.

    Returns
    -------
    KernelBlock
        Inputs ``u_q[1], x_v[0], x_p[0]``; 36 states (the nine filtered products in four
        sections); outputs ``Omega_z_hat = (c_v - readout_d12)/2``, ``rate_inphase = c_v``,
        ``quadrature = c_p``, ``rate_offset = c_1`` (zero until the normal equations are
        positive definite). Its outputs depend on its state only.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> blk = mg.blocks.rate_readout(mg.presets.paper())
    >>> blk.ninputs, blk.nstates, blk.output_labels
    (3, 36, ['Omega_z_hat', 'rate_inphase', 'quadrature', 'rate_offset'])
    """
    states = [f"lp_{q}[{s}]" for s in range(READOUT_ORDER) for q in READOUT_PRODUCTS]
    return toolbox_block(cfg, kind="rate_readout", names=READOUT_NAMES, packer=pack_readout, out=readout_out,
                         rhs=readout_rhs, inputs=[f"{U_Q}[1]", f"{X_V}[0]", f"{X_P}[0]"],
                         outputs=[OMEGA_Z_HAT, RATE_INPHASE, QUADRATURE, RATE_OFFSET], states=states, name=name,
                         feedthrough=False)
