"""Ready-made configurations.

- :func:`paper_as_printed`: Table 1 of the paper verbatim. It leaves the funnel early
  (erratum E5); it is kept so that the failure can be reproduced and studied.
- :func:`paper`: the runnable preset, Table 1 with the two deviations of erratum E5.

Both derive the nondimensional plant from the physical device (57) with omega_0 = 1 kHz
(erratum E1: (58) misprints k_y^2).
"""

from __future__ import annotations

from .params import (
    Config,
    DSCParams,
    EstimatorParams,
    FunnelParams,
    LawParams,
    PhysicalGyro,
    PlantParams,
    QuantizerParams,
)

__all__ = ["PAPER_TABLE2", "PRINTED_58", "paper", "paper_as_printed"]

#: The nondimensional values exactly as printed in (58), for reference and tests.
PRINTED_58 = {
    "k_x2": 355.3, "k_y2": 355.3, "k_xy": 70.99,
    "D_x": 0.01, "D_y": 0.01, "D_xy": 0.002, "Omega_z": 0.1,
}

#: Table 2 of the paper: data size and steady std with and without the LQ.
PAPER_TABLE2 = {
    "transmissions_without_lq": (10000, 10000),
    "transmissions_with_lq": (1559, 2547),
    "variation_percent": (-84.41, -74.53),
    "std_without_lq": (0.0194, 0.0075),
    "std_with_lq": (0.0195, 0.0075),
}


def paper_as_printed() -> Config:
    """Table 1 verbatim, plant from (57), reference (59), disturbance (60).

    With ``tau = 0.05`` and ``N = 91`` this loop leaves the prescribed funnel in its first
    tenth of a second (erratum E5); simulating it raises :class:`~memsgyro_ctrl.FunnelViolation`.
    """
    return Config(
        plant=PlantParams.from_physical(PhysicalGyro(), omega_0=1e3, x_p0=(-0.9, 0.5), x_v0=(0.0, 0.0)),
        funnel=FunnelParams(l=(20, 20), rho_0=(1.1, 0.8), rho_inf=(0.15, 0.1), eps_up=(1, 0.9), eps_lo=(1, 0.9)),
        quantizer=QuantizerParams(u_min=(0.5, 0.5), level_ratio=(0.9, 0.9), levels=91),
        estimator=EstimatorParams(n_nodes=10, width=1.5, Gamma=(1800, 1850), kappa=(0.1056, 0.0568)),
        dsc=DSCParams(tau=(0.05, 0.05)),
        law=LawParams(k1=(150, 150), k2=(80, 150), beta1=(10, 10), beta2=(20, 20), gain_mode="sector"),
        name="paper_as_printed",
    )


#: The deviations of :func:`paper` from Table 1 (erratum E5), by flat name.
PAPER_DEVIATIONS = {
    "tau": ((0.005, 0.005), ("Table 1: 0.05. The filtered virtual control lags k1 = 150 too far: the "
                            "sense error leaves the funnel at t = 0.018 s, whatever N (even unbounded).")),
    "levels": (95, ("Table 1: N = 91. The top level 0.5*0.9^-90 = 6.6e3 is below the control effort of "
                    "the initial transient (1.7e4 on the drive axis, 2.2e4 on the sense axis); at "
                    "tau = 0.005 the saturated loop leaves the funnel at t = 0.059 s with N = 91, "
                    "stays inside from N = 93; N = 95 keeps two levels of margin.")),
}


def paper() -> Config:
    """The runnable preset: Table 1 with ``tau = 0.005`` and ``N = 95`` (erratum E5).

    Every other value is Table 1's. ``docs/paper_errata.md`` gives the evidence for each change.
    """
    cfg = paper_as_printed()
    return cfg.replace(**{k: v for k, (v, _) in PAPER_DEVIATIONS.items()}, name="paper")
