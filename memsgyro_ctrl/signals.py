"""Signal names: the wiring contract of the block diagram.

Every block names its inputs and outputs with these constants, and
:func:`memsgyro_ctrl.build_closed_loop` connects signals of the same name. Vector signals
have one entry per axis, ``name[0]`` (drive) and ``name[1]`` (sense), as python-control
spells them.
"""

from __future__ import annotations

__all__ = ["SIGNAL_DOC", "vec"]

X_P = "x_p"  # displacement (plant output)
X_V = "x_v"  # velocity (plant output)
F = "F"  # true lumped disturbance (2), a plant output for comparison with F_hat
XI = "xi"  # external disturbance (60), when it is an input of the plant
X_PD = "x_pd"  # reference (59)
X_PD_DOT = "x_pd_dot"
X_PD_DDOT = "x_pd_ddot"
E_P = "e_p"  # tracking error (12)
RHO = "rho"  # performance function (14)
ZETA = "zeta"  # normalised error e_p / rho
Z = "z"  # transformed error (18)
ALPHA = "alpha"  # virtual control (26)
ABAR = "abar"  # filtered virtual control (27)
ABAR_DOT = "abar_dot"
ALPHA_DOT = "alpha_dot"  # analytic alpha' of the backstepping baseline
E_V = "e_v"  # velocity error x_v - abar
V = "v"  # auxiliary control (43)
F_HAT = "F_hat"  # estimate of F, (22) or (10)
H_SQ = "h_sq"  # ||h(x)||^2 of the basis (11), an output of the MLP estimator
U = "u"  # control (45), before the quantizer
U_Q = "u_q"  # quantized control Q(u), (5)
# beyond the paper: the rate as an input and an output, the measurements of a digital implementation
OMEGA_Z = "Omega_z"  # angular rate Omega_z(t), an input of the gyroscope when it varies in time
OMEGA_Z_HAT = "Omega_z_hat"  # the rate readout's estimate of Omega_z
RATE_INPHASE = "rate_inphase"  # the readout's coefficient of x_v[0] in Q(u_2): D_12 + 2 Omega_z (+ the loop's)
QUADRATURE = "quadrature"  # the readout's coefficient of x_p[0] in Q(u_2): K_12 (+ the loop's)
RATE_OFFSET = "rate_offset"  # the readout's constant term of Q(u_2)
X_P_NOISY, X_V_NOISY = "x_p_noisy", "x_v_noisy"  # measurements with noise
X_P_ADC, X_V_ADC = "x_p_adc", "x_v_adc"  # measurements through the ADC
X_P_DELAYED, X_V_DELAYED = "x_p_delayed", "x_v_delayed"  # measurements one sample late

SIGNAL_DOC = {
    X_P: "displacement x_p (plant output)",
    X_V: "velocity x_v (plant output)",
    F: "lumped disturbance F (2)",
    XI: "external disturbance xi (60)",
    X_PD: "reference x_pd (59)",
    X_PD_DOT: "reference velocity x_pd'",
    X_PD_DDOT: "reference acceleration x_pd''",
    E_P: "tracking error e_p = x_p - x_pd (12)",
    RHO: "performance function rho (14)",
    ZETA: "normalised error zeta = e_p/rho",
    Z: "transformed error z (18)",
    ALPHA: "virtual control alpha (26)",
    ABAR: "filtered virtual control abar (27)",
    ABAR_DOT: "abar' = (alpha - abar)/tau (27)",
    ALPHA_DOT: "analytic alpha' (backstepping baseline)",
    E_V: "velocity error e_v = x_v - abar",
    V: "auxiliary control v (43)",
    F_HAT: "estimate F_hat of F, (22) or (10)",
    H_SQ: "||h(x)||^2 of the Gaussian basis (11)",
    U: "control u (45)",
    U_Q: "quantized control Q(u) (5)",
    OMEGA_Z: "angular rate Omega_z(t) (rate profile)",
    OMEGA_Z_HAT: "rate estimate of the force-rebalance readout",
    RATE_INPHASE: "readout: coefficient of x_v[0] in Q(u_2), D_12 + 2 Omega_z",
    QUADRATURE: "readout: coefficient of x_p[0] in Q(u_2), the quadrature K_12",
    RATE_OFFSET: "readout: constant term of Q(u_2)",
    X_P_NOISY: "measured x_p with noise", X_V_NOISY: "measured x_v with noise",
    X_P_ADC: "measured x_p through the ADC", X_V_ADC: "measured x_v through the ADC",
    X_P_DELAYED: "measured x_p one sample late", X_V_DELAYED: "measured x_v one sample late",
}


def vec(name: str) -> list[str]:
    """``[name[0], name[1]]``: the per-axis signal names of ``name``."""
    return [f"{name}[0]", f"{name}[1]"]
