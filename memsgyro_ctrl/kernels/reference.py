"""Reference trajectory (59): ``x_pd_i(t) = amp_i sin(freq_i t)`` and its derivatives."""

from __future__ import annotations

import math

from ._jit import kernel


@kernel
def reference(t, amp, freq):
    """Return ``(x_pd, x_pd', x_pd'')`` of one axis at time ``t``. (59)"""
    s = math.sin(freq * t)
    c = math.cos(freq * t)
    return amp * s, amp * freq * c, -amp * freq * freq * s


@kernel
def rotation(w, t0, h):
    """``(sin(w t0), cos(w t0), sin(w h), cos(w h))``: the start and the step of a rotation
    recurrence for ``sin(w t), cos(w t)`` on the grid ``t0 + i h``."""
    return math.sin(w * t0), math.cos(w * t0), math.sin(w * h), math.cos(w * h)


@kernel
def rotate(s, c, sh, ch):
    """One step of the rotation: ``(sin(a + b), cos(a + b))`` from those of ``a`` and ``b``."""
    return s * ch + c * sh, c * ch - s * sh


@kernel
def reference_grid(t0, h, n, amp, freq, Y, col):
    """(59) of one axis on the grid ``t0 + i h``, i < n, by rotation: ``Y[i, col + 2 j]`` is the
    j-th derivative (j = 0, 1, 2; the block's layout). Within rounding of :func:`reference`
    (a rotation's error grows by about one rounding per step; the engine restarts every chunk)."""
    s, c, sh, ch = rotation(freq, t0, h)
    a1 = amp * freq
    a2 = -amp * freq * freq
    for i in range(n):
        Y[i, col] = amp * s
        Y[i, col + 2] = a1 * c
        Y[i, col + 4] = a2 * s
        s, c = rotate(s, c, sh, ch)
