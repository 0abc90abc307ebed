"""Quantizers as blocks: logarithmic (5), uniform, a pass-through, and two channels with sampled
memory built on (5): the hysteresis LQ and the event-triggered sender."""

from __future__ import annotations

import math

import numpy as np

from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.quantizers import (
    TABLE_SIZE,
    event_triggers,
    hysteresis_index,
    log_quantize,
    log_quantize_table,
    log_table,
    signed_level,
    uniform_quantize,
)
from ..signals import U_Q, U, vec
from ._common import toolbox_block

LOG_NAMES = ("u_min", "level_ratio", "levels")
#: ``table``: per axis, the cells' edges and levels (:func:`~memsgyro_ctrl.kernels.quantizers.log_table`),
#: derived from ``u_min`` and ``level_ratio`` when the block is packed.
LOG_LAYOUT = ParamLayout(("u_min", 2), ("level_ratio", 2), ("levels", 1), ("table", 2 * TABLE_SIZE))
_UMIN, _LR, _LEVELS, _TAB = LOG_LAYOUT.u_min, LOG_LAYOUT.level_ratio, LOG_LAYOUT.levels, LOG_LAYOUT.table


def pack_log(cfg) -> np.ndarray:
    q = cfg.quantizer
    return LOG_LAYOUT.pack({"u_min": q.u_min, "level_ratio": q.level_ratio,
                            "levels": math.inf if q.levels is None else float(q.levels),
                            "table": np.concatenate([log_table(q.u_min[i], q.level_ratio[i]) for i in range(2)])})


@kernel
def log_out(t, x, u, p, y):
    """(5) on both axes (``levels = inf``: unbounded), by the table of its cells (the same levels)."""
    for i in range(2):
        y[i] = log_quantize_table(u[i], p[_UMIN + i], p[_LR + i], p[_LEVELS],
                                  p[_TAB + i * TABLE_SIZE:_TAB + (i + 1) * TABLE_SIZE])


def log_quantizer(cfg, name: str = "quant"):
    """Logarithmic quantizer (5) on each axis: input ``u``, output ``u_q``.

    Levels ``u_r = d^(1-r) u_min``, r = 1..N; dead zone ``|u| <= u_min/(1+eta)``; above the
    top cell the output saturates at ``u_N`` (open choice E3); ``levels=None`` is unbounded.
    """
    return toolbox_block(cfg, kind="log_quantizer", names=LOG_NAMES, packer=pack_log, out=log_out, inputs=vec(U),
                         outputs=vec(U_Q), name=name)


UQ_NAMES = ("uq_step",)
UQ_LAYOUT = ParamLayout(("uq_step", 2))
_STEP = UQ_LAYOUT.uq_step


def pack_uniform(cfg) -> np.ndarray:
    return UQ_LAYOUT.pack({"uq_step": cfg.quantizer.uq_step})


@kernel
def uniform_out(t, x, u, p, y):
    """Mid-tread uniform quantizer on both axes."""
    for i in range(2):
        y[i] = uniform_quantize(u[i], p[_STEP + i])


def uniform_quantizer(cfg, name: str = "quant"):
    """Mid-tread uniform quantizer with step ``uq_step`` (the UQ the paper compares the LQ with)."""
    return toolbox_block(cfg, kind="uniform_quantizer", names=UQ_NAMES, packer=pack_uniform, out=uniform_out,
                         inputs=vec(U), outputs=vec(U_Q), name=name)


@kernel
def pass_out(t, x, u, p, y):
    """``u_q = u``."""
    y[0] = u[0]
    y[1] = u[1]


def _pack_none(cfg) -> np.ndarray:
    return np.zeros(0)


def no_quantizer(cfg=None, name: str = "quant"):
    """Pass-through ``u_q = u`` (the loop free of the LQ, Table 2's "without LQ")."""
    if cfg is None:
        from ..presets import paper

        cfg = paper()
    return toolbox_block(cfg, kind="no_quantizer", names=(), packer=_pack_none, out=pass_out, inputs=vec(U),
                         outputs=vec(U_Q), name=name)


# ----------------------------------------------------------------------------- sampled memory
# Both blocks below keep a memory that changes only at the sample instants t_k (an update kernel,
# docs/writing_a_block.md "Blocks with sampled memory"): out() computes u_q(t_k) from u(t_k) and the
# memory from before the sample, update() writes the memory after it, and the compiled engine holds
# u_q over [t_k, t_k+1) in both of its modes. python-control sees the memory as states of zero
# derivative; at the initial memory (nothing kept, nothing sent) both blocks are the LQ (5).

HYST_NAMES = ("u_min", "level_ratio", "levels", "hyst_margin")
HYST_LAYOUT = ParamLayout(("u_min", 2), ("level_ratio", 2), ("levels", 1), ("hyst_margin", 2))
_HUMIN, _HLR, _HLEVELS, _HM = HYST_LAYOUT.u_min, HYST_LAYOUT.level_ratio, HYST_LAYOUT.levels, HYST_LAYOUT.hyst_margin
#: Memory of the hysteresis LQ: ``kept`` (0 before the first sample, then 1) and the signed cell
#: index ``r`` of the level it applies on each axis (0: the dead zone).
HYST_STATES = ("kept", "r[0]", "r[1]")


def pack_hysteresis(cfg) -> np.ndarray:
    q = cfg.quantizer
    return HYST_LAYOUT.pack({"u_min": q.u_min, "level_ratio": q.level_ratio,
                             "levels": math.inf if q.levels is None else float(q.levels), "hyst_margin": q.hyst_margin})


@kernel
def hysteresis_out(t, x, u, p, y):
    """The kept level while u stays in its widened cell, else (5) of u, on both axes."""
    for i in range(2):
        rs = hysteresis_index(u[i], x[0], x[1 + i], p[_HUMIN + i], p[_HLR + i], p[_HLEVELS], p[_HM + i])
        y[i] = signed_level(rs, p[_HUMIN + i], p[_HLR + i])


@kernel
def hysteresis_update(t, x, u, p, y, xn):
    """The level applied at this sample becomes the kept one."""
    xn[0] = 1.0
    for i in range(2):
        xn[1 + i] = hysteresis_index(u[i], x[0], x[1 + i], p[_HUMIN + i], p[_HLR + i], p[_HLEVELS], p[_HM + i])


def hysteresis_quantizer(cfg, name: str = "quant"):
    """Logarithmic quantizer (5) with hysteresis on each axis: input ``u``, output ``u_q``.

    The rule, per axis, at each sample instant t_k, with the cells of (5) (cell r >= 1:
    ``u_r/(1+eta) < |u| <= u_r/(1-eta)``, ``u_r = d^(1-r) u_min``, the top cell r = N open above,
    E3; the dead zone ``|u| <= u_1/(1+eta)``, output 0):

    - at the first sample nothing is kept: ``u_q = Q(u)``, the LQ (5);
    - afterwards, with ``s u_r`` the level applied at the previous sample (s its sign, 0 for the
      dead zone), ``u_q`` stays ``s u_r`` while u lies in the cell of r widened by the margin
      m = ``hyst_margin`` (a fraction of a cell on the logarithmic axis: each edge moved outwards
      by the factor ``d^m``, since a cell spans the factor ``1/d``), i.e. while
      ``sign(u) = s`` and ``d^m u_r/(1+eta) < |u| <= u_r/((1-eta) d^m)`` (for the dead zone:
      ``|u| <= u_1/((1+eta) d^m)``); once u leaves it, ``u_q = Q(u)``, the LQ (5) of u.

    So the output is always a level of (5) or 0, and it changes only when u has left the kept
    level's cell by the margin; m = 0 is the LQ itself. The price is a wider sector: the kept level
    is within ``[(1-eta) d^m, (1+eta) d^-m)`` of u instead of ``[1-eta, 1+eta]``, which law (45)
    (dividing by ``1 - eta``) does not know about; the funnel check of a run says whether the loop
    copes (``docs/paper_errata.md``, "Channels beyond the paper").

    The memory (states ``kept, r[0], r[1]``) changes only at sample instants (an ``update``
    kernel): the compiled engine holds ``u_q`` over each step in both modes; python-control sees
    states of zero derivative, and with the initial memory the block is the LQ (5).
    """
    return toolbox_block(cfg, kind="hysteresis_quantizer", names=HYST_NAMES, packer=pack_hysteresis,
                         out=hysteresis_out, update=hysteresis_update, states=HYST_STATES, inputs=vec(U),
                         outputs=vec(U_Q), name=name, x0_of=lambda c: np.zeros(len(HYST_STATES)))


EVENT_NAMES = ("u_min", "level_ratio", "levels", "event_threshold", "event_floor", "event_compare")
EVENT_LAYOUT = ParamLayout(("u_min", 2), ("level_ratio", 2), ("levels", 1), ("event_threshold", 2),
                           ("event_floor", 2), ("compare_q", 1))
_EUMIN, _ELR, _ELEVELS = EVENT_LAYOUT.u_min, EVENT_LAYOUT.level_ratio, EVENT_LAYOUT.levels
_ETHR, _EFLOOR, _ECMP = EVENT_LAYOUT.event_threshold, EVENT_LAYOUT.event_floor, EVENT_LAYOUT.compare_q
#: Memory of the event-triggered sender: ``sent`` (0 before the first transmission, then 1), the
#: value ``s`` the actuator holds (the last transmitted Q(u)) and the compared quantity ``c_ref`` at
#: that transmission (u, or Q(u), by ``event_compare``), on each axis.
EVENT_STATES = ("sent", "s[0]", "s[1]", "c_ref[0]", "c_ref[1]")


def pack_event(cfg) -> np.ndarray:
    q = cfg.quantizer
    return EVENT_LAYOUT.pack({"u_min": q.u_min, "level_ratio": q.level_ratio,
                              "levels": math.inf if q.levels is None else float(q.levels),
                              "event_threshold": q.event_threshold, "event_floor": q.event_floor,
                              "compare_q": 1.0 if q.event_compare == "quantized" else 0.0})


@kernel
def event_out(t, x, u, p, y):
    """Q(u) when the trigger fires (or nothing was sent yet), else the value last sent."""
    for i in range(2):
        q = log_quantize(u[i], p[_EUMIN + i], p[_ELR + i], p[_ELEVELS])
        c = q if p[_ECMP] != 0.0 else u[i]
        if x[0] == 0.0 or event_triggers(c, x[3 + i], p[_ETHR + i], p[_EFLOOR + i]):
            y[i] = q
        else:
            y[i] = x[1 + i]


@kernel
def event_update(t, x, u, p, y, xn):
    """A transmission (a first sample, or a held value that changed) records the value and c_ref."""
    xn[0] = 1.0
    for i in range(2):
        c = y[i] if p[_ECMP] != 0.0 else u[i]
        if x[0] == 0.0 or y[i] != x[1 + i]:
            xn[1 + i] = y[i]
            xn[3 + i] = c
        else:
            xn[1 + i] = x[1 + i]
            xn[3 + i] = x[3 + i]


def event_quantizer(cfg, name: str = "quant"):
    """An event-triggered sender in front of the LQ (5) on each axis: input ``u``, output ``u_q``.

    The actuator holds the last value sent. Per axis, at each sample instant t_k, with Q the LQ
    (5), c = u (``event_compare="input"``, the default) or c = Q(u) (``"quantized"``), and
    ``c_ref`` the value of c at the last transmission:

    - the first sample is sent: ``u_q = Q(u)``;
    - afterwards the trigger fires when ``|c - c_ref| > event_threshold |c_ref| + event_floor``;
      then ``u_q = Q(u)``, otherwise ``u_q`` keeps the value last sent;
    - a transmission is a change of the held value (or the first sample): a trigger whose Q(u)
      equals the value the actuator holds sends nothing and leaves ``c_ref`` as it was. So
      :func:`memsgyro_ctrl.metrics.transmissions` (the changes of ``u_q``, the first sample
      counted) counts exactly what the sender sends.

    The output is always a level of (5) or 0. With threshold and floor 0 the sender is the LQ
    itself (every change of Q(u) is sent). With ``"input"`` the held value s = Q(u_ref) stays
    within ``|s - u| <= (eta + event_threshold) |u_ref| + event_floor`` of u between
    transmissions, a wider sector than the law (45) assumes (``docs/paper_errata.md``, "Channels
    beyond the paper"); with ``"quantized"`` a change of Q(u) by less than the threshold is not
    sent (one level up is a change of ``1/d - 1``, one level down of ``1 - d``, relative to the held
    value: with d = 0.9 a threshold below 0.1 sends every change of level).

    The memory (states ``sent, s[0], s[1], c_ref[0], c_ref[1]``) changes only at sample instants
    (an ``update`` kernel); python-control sees states of zero derivative, and with the initial
    memory the block is the LQ (5).
    """
    return toolbox_block(cfg, kind="event_quantizer", names=EVENT_NAMES, packer=pack_event, out=event_out,
                         update=event_update, states=EVENT_STATES, inputs=vec(U), outputs=vec(U_Q), name=name,
                         x0_of=lambda c: np.zeros(len(EVENT_STATES)))
