"""Helpers shared by the block factories."""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError
from ..kernel_block import ConfigRecord, KernelBlock


def check_choice(parameter: str, value, choices) -> None:
    if value not in choices:
        raise ValidationError(parameter, value, f"one of {list(choices)}")


def check_config(cfg) -> None:
    from ..params import Config

    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")


def toolbox_block(cfg, *, kind: str, names, packer, out, rhs=None, init=None, inputs, outputs, states=(),
                  name: str, feedthrough=None, x0_of=None, limits=None, enforce_limits=True,
                  update=None, grid=None, partial=None) -> KernelBlock:
    """A block of the toolbox: a :class:`KernelBlock` whose record reads ``cfg`` by flat names.

    ``x0_of(cfg)`` gives the initial state of a configuration (a batch packs it per scenario).
    """
    check_config(cfg)
    blk = KernelBlock(out, rhs, inputs=inputs, outputs=outputs, states=states,
                      record=ConfigRecord(cfg, names, packer), name=name,
                      x0=None if x0_of is None else x0_of(cfg), feedthrough=feedthrough, init=init,
                      limits=limits, enforce_limits=enforce_limits, kind=kind, update=update, grid=grid,
                      partial=partial)
    blk.x0_of = x0_of
    return blk


def pairs(*values) -> np.ndarray:
    """Concatenate per-axis pairs, matrices and scalars into one float64 vector."""
    return np.concatenate([np.asarray(v, dtype=float).reshape(-1) for v in values])
