"""The closed loop of the paper (Fig. 2) as one python-control ``InterconnectedSystem``."""

from __future__ import annotations

import control as ct
import numpy as np

from . import blocks
from .blocks._common import check_choice
from .engine import initial_state as _engine_initial_state
from .errors import ValidationError
from .params import Config
from .signals import (
    ABAR,
    ABAR_DOT,
    ALPHA,
    ALPHA_DOT,
    E_P,
    E_V,
    F_HAT,
    RHO,
    U_Q,
    X_P,
    X_PD,
    X_PD_DDOT,
    X_PD_DOT,
    X_V,
    ZETA,
    F,
    U,
    V,
    Z,
    vec,
)

__all__ = ["CONTROLLERS", "ESTIMATORS", "QUANTIZERS", "build_closed_loop", "closed_loop_outputs", "initial_state"]

CONTROLLERS = ("ppc", "backstepping")
ESTIMATORS = ("mlp", "rbf")
QUANTIZERS = ("log", "uniform", None)


def _check_structure(controller, estimator, quantizer) -> None:
    check_choice("controller", controller, CONTROLLERS)
    check_choice("estimator", estimator, ESTIMATORS)
    if quantizer == "none":
        quantizer = None
    check_choice("quantizer", quantizer, QUANTIZERS)


def closed_loop_outputs(controller: str) -> list[str]:
    """The output signals of :func:`build_closed_loop` (per-axis names)."""
    names = [X_P, X_V, F, X_PD, X_PD_DOT, X_PD_DDOT, E_P, ALPHA, E_V, F_HAT, U, U_Q]
    if controller == "ppc":
        names += [RHO, ZETA, Z, ABAR, ABAR_DOT, V]
    else:
        names += [ALPHA_DOT]
    return [s for n in names for s in vec(n)]


def build_closed_loop(cfg: Config, controller: str = "ppc", estimator: str = "mlp", quantizer: str | None = "log",
                      name: str | None = None) -> ct.InterconnectedSystem:
    """The paper's closed loop, or one of its comparison loops, as an ``InterconnectedSystem``.

    Parameters
    ----------
    cfg : Config
        Parameters (e.g. ``presets.paper()``).
    controller : {"ppc", "backstepping"}
        ``"ppc"``: funnel + DSC + quantized law (45), the proposed scheme. ``"backstepping"``:
        the baseline [7] with the same gains, no funnel, no filter.
    estimator : {"mlp", "rbf"}
        MLP (21)-(23), one adapted number per axis, or the RBFNN of (19), n per axis.
    quantizer : {"log", "uniform", None}
        Logarithmic (5), uniform, or none (the loop free of the LQ).
    name : str, optional

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs :func:`closed_loop_outputs`. Its initial state is
        :func:`initial_state`.

    Notes
    -----
    Blocks are wired by signal name (``memsgyro_ctrl.signals``)::

        proposed scheme (controller="ppc")

                 x_pd, x_pd'                                   F_hat
          ref ---------------> ppc --alpha--> dsc --abar, abar'--> law --u--> quant --u_q--> gyro --+--> x_p, x_v
                                ^                                  ^  |                             |
                                |                                  |  e_v         +---- est <-------+
                                +---------------- x_p -------------+--+---------> | (mlp|rbf)       |
                                                                   ^  x_v         +--> F_hat        |
                                                                   +-------------------------------+

        baseline (controller="backstepping")

          ref --x_pd, x_pd', x_pd''--> law(backstepping) --u--> quant --u_q--> gyro --> x_p, x_v
                                         ^  ^     |e_v=z2                          |
                                         |  +-- est <--- x_p, x_v -----------------+
                                         +---- x_p, x_v -----------------------------+

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> sys = mg.build_closed_loop(mg.presets.paper(), estimator="rbf", quantizer=None)
    >>> sys.nstates, sys.ninputs
    (26, 0)
    """
    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    _check_structure(controller, estimator, quantizer)
    if quantizer == "none":
        quantizer = None
    gyro = blocks.gyroscope(cfg)
    ref = blocks.reference(cfg)
    est = blocks.mlp_estimator(cfg) if estimator == "mlp" else blocks.rbf_estimator(cfg)
    quant = {"log": blocks.log_quantizer, "uniform": blocks.uniform_quantizer, None: blocks.no_quantizer}[quantizer](cfg)
    if controller == "ppc":
        syslist = [gyro, ref, blocks.ppc(cfg), blocks.dsc_filter(cfg), est, blocks.ppc_law(cfg), quant]
    else:
        syslist = [gyro, ref, est, blocks.backstepping(cfg), quant]
    outs = closed_loop_outputs(controller)
    sysname = name or f"{controller}_{estimator}_{quantizer or 'noq'}"
    # connections=None: every input is connected to the output of the same name.
    return ct.interconnect(syslist, inplist=[], outlist=outs, outputs=outs, name=sysname)


def initial_state(cfg: Config, sys: ct.InterconnectedSystem, controller: str = "ppc", estimator: str = "mlp") -> np.ndarray:
    """Initial state vector of ``sys`` in its own state order.

    ``x_p(0), x_v(0)`` from the plant parameters, ``abar(0) = alpha(0)`` (27), weights zero.
    """
    x_eng = _engine_initial_state(cfg, controller, estimator)
    by_name = {"gyro_x_p[0]": x_eng[0], "gyro_x_p[1]": x_eng[1], "gyro_x_v[0]": x_eng[2], "gyro_x_v[1]": x_eng[3]}
    if controller == "ppc":
        by_name |= {"dsc_abar[0]": x_eng[4], "dsc_abar[1]": x_eng[5]}
    x0 = np.zeros(sys.nstates)
    for k, label in enumerate(sys.state_labels):
        if label in by_name:
            x0[k] = by_name[label]
    return x0
