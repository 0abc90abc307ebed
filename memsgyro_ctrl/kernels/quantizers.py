"""Quantizers: logarithmic (5)-(8), uniform (the paper's UQ comparison), none; and two channels
with sampled memory built on (5): the hysteresis LQ and the event-triggered sender (not in the
paper; ``docs/paper_errata.md``, "Channels beyond the paper")."""

from __future__ import annotations

import functools
import math

import numpy as np

from ._jit import kernel

#: Integer codes of the quantizers in the fast engine.
NONE, LOG, UNIFORM = 0, 1, 2


@kernel
def sector_bound(level_ratio):
    """``eta = (1 - d)/(1 + d)``: the sector bound of the LQ with level ratio ``d`` (E2)."""
    return (1.0 - level_ratio) / (1.0 + level_ratio)


@kernel
def log_level(r, u_min, level_ratio):
    """Level r of (5): ``u_r = d^(1-r) u_min`` (r = 1 is the smallest level ``u_min``)."""
    return u_min * level_ratio ** (1.0 - r)


@kernel
def log_cell_lower(r, u_min, level_ratio):
    """Lower edge of cell ``r`` of (5), ``u_r/(1+eta)`` with ``u_r = d^(1-r) u_min``.

    The upper edge of cell r, ``u_r/(1-eta)``, is the lower edge of cell r+1 (one formula,
    so the cells tile the axis exactly in floating point).
    """
    return log_level(r, u_min, level_ratio) / (1.0 + sector_bound(level_ratio))


@kernel
def log_level_index(u, u_min, level_ratio, levels):
    """Index r in 1..N of the cell of (5) that holds ``|u|``, 0 in the dead zone.

    ``levels`` is N as a float (``inf``: unbounded). Above the top cell the index is N
    (open choice E3: saturation at ``u_N``).
    """
    a = abs(u)
    if not a > log_cell_lower(1.0, u_min, level_ratio):
        return 0.0
    # |u| in (u_r/(1+eta), u_r/(1-eta)]  <=>  r - 1 < ln(|u|(1+eta)/u_min)/ln(1/d) <= r
    eta = sector_bound(level_ratio)
    r = math.ceil(math.log(a * (1.0 + eta) / u_min) / -math.log(level_ratio))
    r = max(r, 1.0)
    # the logarithm may round across an edge: settle r on the exact edges
    while r > 1.0 and not a > log_cell_lower(r, u_min, level_ratio):
        r -= 1.0
    while a > log_cell_lower(r + 1.0, u_min, level_ratio):
        r += 1.0
    r = min(r, levels)
    return r


@kernel
def log_quantize(u, u_min, level_ratio, levels):
    """Logarithmic quantizer (5): ``sign(u) u_r`` on cell r, 0 in the dead zone, ``+-u_N`` above."""
    r = log_level_index(u, u_min, level_ratio, levels)
    if r == 0.0:
        return 0.0
    q = log_level(r, u_min, level_ratio)
    return q if u > 0 else -q


# ----------------------------------------------------------------------------- the same levels by table
#: Cells of (5) whose edges and levels :func:`log_table` tabulates per axis; above them the table
#: quantizer falls back to :func:`log_quantize` (same result, by the logarithm).
TABLE_CELLS = 128
#: Length of one axis's table: edges of cells 1..T+1, levels 1..T, and two numbers of the guess.
TABLE_SIZE = 2 * TABLE_CELLS + 3


@kernel
def _fill_table(u_min, level_ratio, T, tab):
    for r in range(1, T + 2):
        tab[r - 1] = log_cell_lower(float(r), u_min, level_ratio)
    for r in range(1, T + 1):
        tab[T + r] = log_level(float(r), u_min, level_ratio)


@functools.lru_cache(maxsize=256)
def _log_table(u_min: float, level_ratio: float):
    import numpy as np

    T = TABLE_CELLS
    tab = np.empty(TABLE_SIZE)
    _fill_table(u_min, level_ratio, T, tab)
    # the guess g = bits(|u|) c1 - c0 of log_quantize_table: c1 = 2^-52 / log2(1/d), and
    # c0 = (1023 + log2(edge of cell 1)) / log2(1/d)
    inv = 1.0 / -math.log2(level_ratio)
    tab[2 * T + 1] = (1023.0 + math.log2(tab[0])) * inv
    tab[2 * T + 2] = inv * 2.0 ** -52
    tab.setflags(write=False)
    return tab


def log_table(u_min, level_ratio) -> np.ndarray:
    """The table of :func:`log_quantize_table` for one axis (plain Python, for packers).

    ``[lower edge of cell r for r = 1..T+1, level u_r for r = 1..T, c0, c1]``, with ``c0 = (1023 +
    log2(edge of cell 1)) / log2(1/d)`` and ``c1 = 2^-52 / log2(1/d)``, the two numbers of the
    guess. The edges and levels are computed by the kernels :func:`log_cell_lower` and
    :func:`log_level` themselves, so the table quantizer compares against the very numbers the
    logarithmic one does: the same cell, bit for bit (``tests/test_fast_kernels.py``). Kept per
    ``(u_min, level_ratio)``: a batch of scenarios packs it once.
    """
    return _log_table(float(u_min), float(level_ratio)).copy()


@kernel(inline=True)
def log_quantize_table(u, u_min, level_ratio, levels, tab):
    """:func:`log_quantize` by a table of the cells' edges (:func:`log_table`): no ``log``, no ``pow``.

    The cell is guessed from the float's bits read as an integer (``bits / 2^52 - 1023`` is the
    binary exponent plus the chord of log2 on the mantissa, within 0.09 of ``log2|u|``: within a cell
    or two) and settled by exact comparisons with the tabulated edges, the same comparisons
    :func:`log_level_index` makes: the same level for every ``u``, including at the
    cell edges. Above the table's cells (``|u|`` beyond cell ``TABLE_CELLS``, with more levels
    than that) it defers to :func:`log_quantize`.
    """
    T = TABLE_CELLS
    a = abs(u)
    if not a > tab[0]:  # dead zone (and NaN, as log_quantize)
        return 0.0
    if a > tab[T]:  # above the tabulated cells
        return _above_table(u, u_min, level_ratio, levels, tab)
    # a = (1 + f) 2^e: its bits as an integer are (e + 1023) 2^52 + f 2^52, so bits / 2^52 - 1023 =
    # e + f, log2(a) within 0.09 (the chord of log2 on [1, 2)): one conversion and a product, a short
    # chain before the table's loads. Only the guess depends on it (a subnormal a guesses low),
    # never the level: the comparisons below settle it.
    g = float(np.float64(a).view(np.int64)) * tab[2 * T + 2] - tab[2 * T + 1]
    # The guessed cell r and its two neighbours: their four edges and three levels loaded at once,
    # the cell chosen among them by two comparisons and selects, with no branch on where u lies in
    # its cell (such a branch, mispredicted whenever u moves to another part of the cell, was most of
    # this kernel's time inside the engine's loop). The search below only where the guess is more
    # than a cell off, or the levels stop below r + 1: the same comparisons, the same level.
    gc = g + 1.0
    gc = gc if gc > 2.0 else 2.0  # noqa: FURB136 (selects, not min/max: no branch)
    gc = gc if gc < T - 1.0 else T - 1.0  # noqa: FURB136
    r = int(gc)
    e0, e1, e2, e3 = tab[r - 2], tab[r - 1], tab[r], tab[r + 1]
    q_lo, q_mid, q_hi = tab[T + r - 1], tab[T + r], tab[T + r + 1]
    if (a > e0) & (a <= e3) & (r + 1.0 <= levels):  # the cell is r - 1, r or r + 1
        above_lo = a > e1
        above_mid = a > e2
        q = q_hi if above_mid else (q_mid if above_lo else q_lo)
        return q if u > 0 else -q
    q = _table_search(a, r, levels, tab)
    return q if u > 0 else -q


@kernel
def _above_table(u, u_min, level_ratio, levels, tab):
    """:func:`log_quantize_table` above the tabulated cells: the top level where the levels stop
    there, else :func:`log_quantize` (a call of its own: the kernel inlined into the engine's loop
    stays small)."""
    T = TABLE_CELLS
    if levels <= T:
        q = tab[T + int(levels)]
        return q if u > 0 else -q
    return log_quantize(u, u_min, level_ratio, levels)


@kernel
def _table_search(a, r, levels, tab):
    """The level of ``|u| = a`` by a search of the table from the cell ``r`` (:func:`log_quantize_table`)."""
    T = TABLE_CELLS
    while r > 1 and not a > tab[r - 1]:
        r -= 1
    while a > tab[r]:
        r += 1
    if r > levels:
        r = int(levels)
    return tab[T + r]


@kernel
def uniform_quantize(u, step):
    """Mid-tread uniform quantizer, odd: ``sign(u) step floor(|u|/step + 1/2)``."""
    q = step * math.floor(abs(u) / step + 0.5)
    return q if u >= 0 else -q


@kernel
def quantize(code, u, u_min, level_ratio, levels, step):
    """Dispatch on the quantizer code (``NONE``, ``LOG``, ``UNIFORM``)."""
    if code == 1:
        return log_quantize(u, u_min, level_ratio, levels)
    if code == 2:
        return uniform_quantize(u, step)
    return u


@kernel
def decomposition(u, q):
    """(6)-(7): ``Q(u) = iota(u) u + T(u)``; returns ``(iota, T)``."""
    if q != 0.0:
        return q / u, 0.0
    return 1.0, -u


# ----------------------------------------------------------------------------- sampled memory
@kernel
def signed_level_index(u, u_min, level_ratio, levels):
    """``sign(u) r`` with r the cell of (5) that holds ``|u|`` (0 in the dead zone)."""
    r = log_level_index(u, u_min, level_ratio, levels)
    return r if u > 0 else -r


@kernel
def signed_level(rs, u_min, level_ratio):
    """The output of (5) on the cell of signed index ``rs``: ``sign(rs) u_|rs|``, 0 for ``rs = 0``."""
    if rs == 0.0:
        return 0.0
    q = log_level(abs(rs), u_min, level_ratio)
    return q if rs > 0 else -q


@kernel
def hysteresis_keeps(u, rs, u_min, level_ratio, levels, margin):
    """Whether ``u`` lies in the cell of signed index ``rs`` of (5) widened by ``margin``.

    Cell r >= 1 of (5) is ``u_r/(1+eta) < |u| <= u_r/(1-eta)`` (upper edge ``+inf`` for the top cell
    r = N, E3), the dead zone r = 0 is ``|u| <= u_1/(1+eta)``. Each edge is moved outwards by the
    fraction ``margin`` of a cell on the logarithmic axis, i.e. by the factor ``d^margin`` (a cell
    spans the factor ``(1+eta)/(1-eta) = 1/d``): the widened cell r >= 1 is
    ``d^m u_r/(1+eta) < |u| <= u_r/((1-eta) d^m)`` with ``sign(u) = sign(rs)``; the widened dead
    zone is ``|u| <= u_1/((1+eta) d^m)`` on either sign.
    """
    w = level_ratio ** margin
    a = abs(u)
    if rs == 0.0:
        return a <= log_cell_lower(1.0, u_min, level_ratio) / w
    if (rs > 0 and not u > 0) or (rs < 0 and not u < 0):
        return False
    r = abs(rs)
    if not a > log_cell_lower(r, u_min, level_ratio) * w:
        return False
    if r >= levels:
        return True
    return a <= log_cell_lower(r + 1.0, u_min, level_ratio) / w


@kernel
def hysteresis_index(u, kept, rs, u_min, level_ratio, levels, margin):
    """Signed cell index of the hysteresis LQ's output: the kept ``rs`` while ``u`` stays in its
    widened cell (:func:`hysteresis_keeps`), else the cell of (5) that holds ``u``.

    ``kept`` is 0 before the first sample (nothing kept: the output is (5) itself).
    """
    if kept != 0.0 and hysteresis_keeps(u, rs, u_min, level_ratio, levels, margin):
        return rs
    return signed_level_index(u, u_min, level_ratio, levels)


@kernel
def event_triggers(c, ref, threshold, floor):
    """The event sender's trigger: ``|c - ref| > threshold |ref| + floor``."""
    return abs(c - ref) > threshold * abs(ref) + floor
