"""Helpers shared by the block factories."""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError


def check_choice(parameter: str, value, choices) -> None:
    if value not in choices:
        raise ValidationError(parameter, value, f"one of {list(choices)}")


def axis(prm: dict, key: str, i: int) -> float:
    return float(np.asarray(prm[key]).reshape(-1)[i])
