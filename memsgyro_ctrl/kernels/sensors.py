"""The measurements of a digital implementation: noise, an ADC (``docs/rate.md``).

Beyond the paper, which feeds the controller the exact states. The noise is counter-based: the
normal deviates of sample ``k`` come from outputs ``4k .. 4k+3`` of the SplitMix64 generator
(Steele, Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014) seeded with
``splitmix64(seed)``, through the Box-Muller transform. A sample's deviates depend only on
``(seed, k)``: runs are reproducible, and scenarios with different seeds are independent streams.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_ONE = np.uint64(1)
_TWO_M53 = 2.0**-53


@kernel
def splitmix64_mix(z):
    """SplitMix64's output function of a 64-bit state ``z`` (uint64 arithmetic, wrapping)."""
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@kernel
def stream_key(seed):
    """The generator's starting state of a seed (a whole number >= 0 held as a float)."""
    return splitmix64_mix(np.uint64(seed))


@kernel
def unit_open(key, n):
    """Output ``n`` (from 0) of SplitMix64 seeded with ``key``, as a float in ``(0, 1]`` (53 bits)."""
    z = splitmix64_mix(np.uint64(key) + (np.uint64(n) + _ONE) * _GAMMA)  # uint64 throughout: it wraps
    return (float(z >> _S11) + 1.0) * _TWO_M53


@kernel
def normal_pair(key, n):
    """Two independent standard normal deviates from outputs ``2n, 2n+1`` (Box-Muller)."""
    u1 = unit_open(key, 2 * n)
    u2 = unit_open(key, 2 * n + 1)
    r = math.sqrt(-2.0 * math.log(u1))
    return r * math.cos(2.0 * math.pi * u2), r * math.sin(2.0 * math.pi * u2)


@kernel
def adc_quantize(v, bits, full_scale):
    """A mid-tread ADC of ``bits`` bits over ``[-full_scale, full_scale)``.

    Step ``lsb = 2 full_scale / 2^bits``; code ``round(v / lsb)`` (halves up), clipped to
    ``[-2^(bits-1), 2^(bits-1) - 1]``; output ``code * lsb``.
    """
    lsb = 2.0 * full_scale / 2.0**bits
    top = 2.0 ** (bits - 1.0)
    code = math.floor(v / lsb + 0.5)
    if code > top - 1.0:
        code = top - 1.0
    elif code < -top:
        code = -top
    return code * lsb
