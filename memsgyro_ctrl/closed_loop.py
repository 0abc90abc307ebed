"""The closed loop of the paper (Fig. 2) as one python-control ``InterconnectedSystem``."""

from __future__ import annotations

import control as ct
import numpy as np

from . import blocks
from .blocks._common import check_choice
from .errors import ValidationError
from .kernel_block import KernelBlock
from .params import Config
from .signals import (
    ABAR,
    ABAR_DOT,
    ALPHA,
    ALPHA_DOT,
    E_P,
    E_V,
    F_HAT,
    H_SQ,
    RHO,
    U_Q,
    X_P,
    X_PD,
    X_PD_DDOT,
    X_PD_DOT,
    X_V,
    XI,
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
QUANTIZERS = ("log", "uniform", "hysteresis", "event", None)


def _is_block(v) -> bool:
    return isinstance(v, ct.NonlinearIOSystem)


def _check_structure(controller, estimator, quantizer) -> None:
    if not _is_block(controller):
        check_choice("controller", controller, CONTROLLERS)
    if not _is_block(estimator):
        check_choice("estimator", estimator, ESTIMATORS)
    if quantizer == "none":
        quantizer = None
    if not _is_block(quantizer):
        check_choice("quantizer", quantizer, QUANTIZERS)


def structure_label(controller, estimator, quantizer) -> tuple:
    """``(controller, estimator, quantizer)`` as names: a block given in place of a name is named by its name."""
    def lab(v):
        return v.name if _is_block(v) else v
    return lab(controller), lab(estimator), lab(quantizer)


def closed_loop_outputs(controller: str, estimator: str = "mlp") -> list[str]:
    """The output signals of :func:`build_closed_loop` with built-in blocks (per-axis names)."""
    names = [X_P, X_V, F, XI, X_PD, X_PD_DOT, X_PD_DDOT, E_P, ALPHA, E_V, F_HAT, U, U_Q, RHO, ZETA]
    if estimator == "mlp":
        names += [H_SQ]
    if controller == "ppc":
        names += [Z, ABAR, ABAR_DOT, V]
    else:
        names += [ALPHA_DOT]
    return [s for n in names for s in vec(n)]


def build_closed_loop(cfg: Config, controller="ppc", estimator="mlp", quantizer="log",
                      name: str | None = None) -> ct.InterconnectedSystem:
    """The paper's closed loop, or one of its comparison loops, as an ``InterconnectedSystem``.

    Parameters
    ----------
    cfg : Config
        Parameters (e.g. ``presets.paper()``).
    controller : {"ppc", "backstepping"} or block
        ``"ppc"``: funnel + DSC + quantized law (45), the proposed scheme. ``"backstepping"``:
        the baseline [7] with the same gains, no funnel, no filter (a funnel monitor measures the
        funnel beside it). A block in its place replaces the law (``blocks.ppc_law``'s signals).
    estimator : {"mlp", "rbf"} or block
        MLP (21)-(23), one adapted number per axis, or the RBFNN of (19), n per axis; or a block
        with the estimator's signals (inputs ``x_p, x_v, e_v``, output ``F_hat``).
    quantizer : {"log", "uniform", "hysteresis", "event", None} or block
        Logarithmic (5), uniform, the LQ with hysteresis (``hyst_margin``), the event-triggered
        sender in front of the LQ (``event_threshold``, ``event_floor``, ``event_compare``), or none
        (the loop free of the LQ); or a block from ``u`` to ``u_q``. The hysteresis and the sender
        keep a memory that changes only at sample instants (the compiled engine runs them;
        ``engine="control"`` refuses them).
    name : str, optional

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs every signal of the blocks (:func:`closed_loop_outputs` for
        the built-in ones). Its initial state is :func:`initial_state`.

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
    if _is_block(estimator):
        est = estimator
    else:
        est = blocks.mlp_estimator(cfg) if estimator == "mlp" else blocks.rbf_estimator(cfg)
    if _is_block(quantizer):
        quant = quantizer
    else:
        quant = {"log": blocks.log_quantizer, "uniform": blocks.uniform_quantizer,
                 "hysteresis": blocks.hysteresis_quantizer, "event": blocks.event_quantizer,
                 None: blocks.no_quantizer}[quantizer](cfg)
    if controller == "backstepping":
        syslist = [gyro, ref, est, blocks.backstepping(cfg), quant, blocks.funnel_monitor(cfg)]
    else:
        law = controller if _is_block(controller) else blocks.ppc_law(cfg)
        syslist = [gyro, ref, blocks.ppc(cfg), blocks.dsc_filter(cfg), est, law, quant]
    names = {}
    for b in syslist:
        if b.name in names:
            raise ValidationError(f"block '{b.name}'", b.name, "a name no other block of the loop has",
                                  hint="Give the block another name= (the toolbox's blocks are named "
                                       "gyro, ref, ppc, dsc, est, law, quant and funnel).")
        names[b.name] = b
    from .compiler import check_shared_params

    check_shared_params(None, syslist)
    outs = []
    for b in syslist:
        outs += [s for s in b.output_labels if s not in outs]
    c, e, q = structure_label(controller, estimator, quantizer)
    sysname = name or f"{c}_{e}_{q or 'noq'}"
    # connections=None: every input is connected to the output of the same name.
    return ct.interconnect(syslist, inplist=[], outlist=outs, outputs=outs, name=sysname)


def initial_state(cfg: Config | None, sys: ct.InterconnectedSystem, t0: float = 0.0, params: dict | None = None,
                  x0: dict | None = None) -> np.ndarray:
    """Initial state vector of ``sys`` in its own state order, from its blocks.

    Each block's ``x0`` (of ``cfg`` for the toolbox's blocks when ``cfg`` is given: ``x_p(0),
    x_v(0)`` from the plant parameters, weights zero), then each block's ``init`` kernel at ``t0``
    (``abar(0) = alpha(0)``, (27)) with the diagram's parameters updated by ``params``. Blocks
    without kernels start at zero. ``x0`` (a dict by state label or state name) sets states first;
    the ``init`` kernels then see them, and a state ``x0`` names is kept as given. States are found
    by the blocks, never by their names, so renaming a block changes nothing.
    """
    parts = []
    for b in sys.syslist:
        if isinstance(b, KernelBlock):
            parts.append(b.x0_of(cfg) if cfg is not None and getattr(b, "x0_of", None) else b.x0_default)
        else:
            parts.append(np.zeros(b.nstates))
    x = np.concatenate(parts) if parts else np.zeros(0)
    given = None
    if x0:
        from .compiler import state_vector_of

        names = [s for b in sys.syslist for s in b.state_labels]
        x = state_vector_of(x0, x, list(sys.state_labels), names)
        given = x.copy()
        keep = np.zeros(x.size, bool)
        for n in x0:
            keep[list(sys.state_labels).index(n) if n in sys.state_labels else names.index(n)] = True
    if not any(isinstance(b, KernelBlock) and b.init_kernel is not None for b in sys.syslist):
        return x
    sys._update_params(params or {})
    try:
        ulist, _ = sys._compute_static_io(t0, x, np.zeros(sys.ninputs))
    except RuntimeError as exc:  # python-control's words for a NaN among the block outputs
        if "algebraic loop" not in str(exc):
            raise
        from .errors import NonFiniteStateError

        raise NonFiniteStateError(float(t0), "a block output at the initial state",
                                  context="(python-control's evaluation of the diagram, which reports a NaN as "
                                          "'algebraic loop detected'; check the parameters, e.g. a tau or a gain "
                                          "at the edge of floating point)") from None
    for bi, b in enumerate(sys.syslist):
        if isinstance(b, KernelBlock) and b.init_kernel is not None:
            u = np.ascontiguousarray(ulist[sys.input_offset[bi]:sys.input_offset[bi] + b.ninputs])
            xs = np.ascontiguousarray(x[sys.state_offset[bi]:sys.state_offset[bi] + b.nstates]).copy()
            b.init_kernel(float(t0), u, b.record.pack(b._current_params), xs)
            x[sys.state_offset[bi]:sys.state_offset[bi] + b.nstates] = xs
    if given is not None:
        x[keep] = given[keep]
    return x
