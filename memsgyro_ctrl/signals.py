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
RHO_DOT = "rho_dot"  # its time derivative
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
    RHO_DOT: "its time derivative rho' (14)",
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
}


def vec(name: str) -> list[str]:
    """``[name[0], name[1]]``: the per-axis signal names of ``name``."""
    return [f"{name}[0]", f"{name}[1]"]
