"""The kernels of each compiled structure, by structure key, for the generated modules to import.

A generated module (``compiler/_codegen.py``) reads its blocks' kernels from here when it is
imported, so a user's kernels defined in a notebook reach compiled code without being importable
by module path.
"""

from __future__ import annotations

_KERNELS: dict[str, dict[tuple[int, str], object]] = {}


def register(key: str, kernels: dict) -> None:
    _KERNELS[key] = dict(kernels)


def get(key: str, index: int, role: str):
    return _KERNELS[key][(index, role)]


def add(key: str, kernels: dict) -> None:
    """More kernels of a structure (its lane-wise forms, compiled on first use)."""
    _KERNELS.setdefault(key, {}).update(kernels)
