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
    RHO_DOT,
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

__all__ = ["CONTROLLERS", "ESTIMATORS", "QUANTIZERS", "build_closed_loop", "closed_loop_outputs", "initial_state",
           "loop_structure"]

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
        names += [RHO_DOT, Z, ABAR, ABAR_DOT, V]
    else:
        names += [ALPHA_DOT]
    return [s for n in names for s in vec(n)]


def loop_structure(cfg: Config) -> tuple:
    """What of a configuration changes the blocks of its loop (and so the compiled structure).

    ``(time-varying rate, sensor stages, readout)``: the rate-profile block when
    ``rate_profile != "constant"``, the sensor stages switched on (``SensorParams.stages``), the
    rate readout when ``readout=True``. The paper's configuration gives ``(False, (), False)``.
    """
    return (cfg.rate.time_varying, cfg.sensor.stages, cfg.readout.enabled)


def _rate_source(cfg: Config, rate):
    """The block that makes ``Omega_z(t)``, or None for the gyroscope's constant rate."""
    if rate is None:
        rate = "profile" if cfg.rate.time_varying else "constant"
    if _is_block(rate):
        if "Omega_z" not in rate.output_labels:
            raise ValidationError("rate", rate.name, "a block with an output 'Omega_z' (or 'constant', 'profile', None)")
        return rate
    check_choice("rate", rate, ("constant", "profile", None))
    if rate == "constant":
        if cfg.rate.time_varying:
            raise ValidationError("rate", rate, "'profile' or None for a configuration whose rate varies in time "
                                  f"(rate_profile = {cfg.rate.kind!r})",
                                  hint="rate='constant' would leave the configured profile out of the loop.")
        return None
    return blocks.rate_profile(cfg)


def _wire(syslist, stages) -> list:
    """Connections by signal name, except that every block after the sensors reads their last stage.

    Each input is connected to the output of the same name; the measurements ``x_p, x_v`` that the
    controller, the estimator and the readout read come from the last sensor stage instead of the
    gyroscope (the stages themselves are chained by name).
    """
    from .blocks.sensors import MEASURED

    last = stages[-1]
    owner = {}
    for b in syslist:
        for o in b.output_labels:
            owner.setdefault(o, b)
    conns = []
    for b in syslist:
        for s in b.input_labels:
            if b not in stages and s in MEASURED:
                conns.append([f"{b.name}.{s}", f"{last.name}.{last.output_labels[MEASURED.index(s)]}"])
            elif s in owner:
                conns.append([f"{b.name}.{s}", f"{owner[s].name}.{s}"])
    return conns


def build_closed_loop(cfg: Config, controller="ppc", estimator="mlp", quantizer="log",
                      name: str | None = None, *, rate=None, readout=None) -> ct.InterconnectedSystem:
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
    rate : {None, "constant", "profile"} or block
        Where ``Omega_z`` comes from. None (default): the configuration says (the gyroscope's
        constant ``Omega_z``, the paper's loop, unless ``rate_profile`` is not ``"constant"``, then
        ``"profile"``); ``"profile"``: a ``blocks.rate_profile`` block feeds the gyroscope's
        Coriolis term (``blocks.gyroscope(cfg, rate="input")``); a block of your own with an output
        ``Omega_z`` (no inputs needed) in its place.
    readout : bool, optional
        Add the force-rebalance readout ``blocks.rate_readout`` (outputs ``Omega_z_hat`` ...).
        Default: the configuration's ``readout``.

    Returns
    -------
    control.InterconnectedSystem
        No external inputs; outputs every signal of the blocks (:func:`closed_loop_outputs` for
        the built-in ones). Its initial state is :func:`initial_state`.
        The sensor stages the configuration switches on (``noise_std_p/v > 0``, ``adc_bits``,
        ``compute_delay``: ``blocks.measurement_noise``, ``adc``, ``compute_delay``) sit between the
        gyroscope and every block that reads ``x_p, x_v``, in that order (``docs/rate.md``); the
        gyroscope's own ``x_p, x_v`` stay the signals of those names.

    Notes
    -----
    Blocks are wired by signal name (``memsgyro_ctrl.signals``). The functions of time alone are
    blocks of their own: ``ref`` (59), ``dist`` (60, the plant's input ``xi``) and, in the proposed
    scheme, ``funnel`` (14, the inputs ``rho, rho_dot`` of ``ppc``)::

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

        beyond the paper, each when the configuration (or rate=, readout=) asks for it

          rate --Omega_z(t)--> gyro
          gyro --x_p, x_v--> noise --> adc --> delay --measured x_p, x_v--> ppc, est, law, readout
          quant --u_q[1]--> readout --> Omega_z_hat, rate_inphase, quadrature, rate_offset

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
    if readout is None:
        readout = cfg.readout.enabled
    elif not isinstance(readout, (bool, np.bool_)):
        raise ValidationError("readout", readout, "True, False or None (the configuration's readout)")
    rate_src = _rate_source(cfg, rate)
    # the functions of time alone are blocks of their own (the compiled engine tabulates them)
    gyro = blocks.gyroscope(cfg, disturbance="input", rate="internal" if rate_src is None else "input")
    dist = blocks.disturbance(cfg)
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
        syslist = [gyro, dist, ref, est, blocks.backstepping(cfg), quant, blocks.funnel_monitor(cfg)]
    else:
        law = controller if _is_block(controller) else blocks.ppc_law(cfg)
        syslist = [gyro, dist, ref, blocks.funnel(cfg), blocks.ppc(cfg, funnel="input"),
                   blocks.dsc_filter(cfg), est, law, quant]
    from .blocks.sensors import MEASURED, STAGES

    stages, inputs = [], MEASURED
    for st in cfg.sensor.stages:
        stages.append(STAGES[st](cfg, inputs=inputs))
        inputs = stages[-1].output_labels
    syslist[1:1] = stages
    if rate_src is not None:
        syslist.insert(1, rate_src)
    if readout:
        syslist.append(blocks.rate_readout(cfg))
    names = {}
    for b in syslist:
        if b.name in names:
            raise ValidationError(f"block '{b.name}'", b.name, "a name no other block of the loop has",
                                  hint="Give the block another name= (the toolbox's blocks are named "
                                       "gyro, dist, ref, funnel, ppc, dsc, est, law and quant; funnel_monitor: "
                                       "funnel; rate, noise, adc, delay and readout).")
        names[b.name] = b
    from .compiler import check_shared_params

    check_shared_params(None, syslist)
    outs = []
    for b in syslist:
        outs += [s for s in b.output_labels if s not in outs]
    c, e, q = structure_label(controller, estimator, quantizer)
    sysname = name or f"{c}_{e}_{q or 'noq'}"
    # connections=None: every input is connected to the output of the same name (with sensor
    # stages, the same list written out, the measurements read from the last stage).
    conns = _wire(syslist, stages) if stages else None
    return ct.interconnect(syslist, connections=conns, inplist=[], outlist=outs, outputs=outs, name=sysname)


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
