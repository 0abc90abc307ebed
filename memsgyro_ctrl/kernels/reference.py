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
