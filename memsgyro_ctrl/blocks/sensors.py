"""The measurements as a digital implementation sees them: noise, an ADC, a one-sample delay.

Beyond the paper, whose controller reads the exact states. Each is a block from four
measurements (``x_p[0], x_p[1], x_v[0], x_v[1]`` by default, or the outputs of the stage before)
to four; :func:`memsgyro_ctrl.build_closed_loop` puts the stages that the configuration switches on
between the gyroscope and the controller, in the order noise, ADC, delay (``docs/rate.md``).
"""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError
from ..kernel_block import ParamLayout
from ..kernels._jit import kernel
from ..kernels.sensors import adc_quantize, normal_pair, stream_key
from ..signals import X_P, X_P_ADC, X_P_DELAYED, X_P_NOISY, X_V, X_V_ADC, X_V_DELAYED, X_V_NOISY, vec
from ._common import toolbox_block

#: The measurements in the order of the sensor blocks' inputs and outputs.
MEASURED = vec(X_P) + vec(X_V)


def _inputs(inputs):
    names = MEASURED if inputs is None else list(inputs)
    if len(names) != 4 or not all(isinstance(n, str) for n in names):
        raise ValidationError("inputs", inputs, "four signal names (x_p[0], x_p[1], x_v[0], x_v[1] or the outputs "
                              "of the stage before), or None")
    return names


# ----------------------------------------------------------------------------- noise
NOISE_NAMES = ("noise_std_p", "noise_std_v", "noise_seed")
NOISE_LAYOUT = ParamLayout(("std_p", 2), ("std_v", 2), ("seed", 1))
_SP, _SV, _SEED = NOISE_LAYOUT.std_p, NOISE_LAYOUT.std_v, NOISE_LAYOUT.seed


def pack_noise(cfg) -> np.ndarray:
    s = cfg.sensor
    return NOISE_LAYOUT.pack({"std_p": s.noise_std_p, "std_v": s.noise_std_v, "seed": float(s.noise_seed)})


@kernel
def noise_out(t, x, u, p, y):
    """Sample ``k = x[0]``: each measurement plus its standard deviation times a normal deviate
    (outputs ``4k .. 4k+3`` of the seed's stream: ``x_p[0], x_p[1], x_v[0], x_v[1]``)."""
    key = stream_key(p[_SEED])
    k = int(x[0])
    n0, n1 = normal_pair(key, 2 * k)
    n2, n3 = normal_pair(key, 2 * k + 1)
    y[0] = u[0] + p[_SP] * n0
    y[1] = u[1] + p[_SP + 1] * n1
    y[2] = u[2] + p[_SV] * n2
    y[3] = u[3] + p[_SV + 1] * n3


@kernel
def noise_update(t, x, u, p, y, xn):
    """The sample counter, after the sample."""
    xn[0] = x[0] + 1.0


def measurement_noise(cfg, inputs=None, name: str = "noise"):
    """White Gaussian measurement noise, one draw per sample, reproducible from a seed.

    ``x_p_noisy = x_p + noise_std_p n_p``, ``x_v_noisy = x_v + noise_std_v n_v`` with the standard
    normal deviates of sample ``k`` taken from a counter-based generator (SplitMix64 seeded by
    ``noise_seed``, Box-Muller; ``kernels.sensors``): they depend on ``(noise_seed, k)`` only.

    The block has sampled memory (its state is the sample counter): its outputs are computed at
    each sample instant and held over the sample, in both modes of the compiled engine, as an
    ADC's samples are.

    Parameters
    ----------
    cfg : Config
    inputs : list of four str, optional
        The measurements it reads (default ``x_p[0], x_p[1], x_v[0], x_v[1]``).
    name : str

    Returns
    -------
    KernelBlock
        Outputs ``x_p_noisy[0..1], x_v_noisy[0..1]``; state ``k``, the number of samples taken.
    """
    return toolbox_block(cfg, kind="measurement_noise", names=NOISE_NAMES, packer=pack_noise, out=noise_out,
                         update=noise_update, inputs=_inputs(inputs), outputs=vec(X_P_NOISY) + vec(X_V_NOISY),
                         states=["k"], name=name)


# ----------------------------------------------------------------------------- ADC
ADC_NAMES = ("adc_bits", "adc_fs_p", "adc_fs_v")
ADC_LAYOUT = ParamLayout(("bits", 1), ("fs_p", 2), ("fs_v", 2))
_BITS, _FSP, _FSV = ADC_LAYOUT.bits, ADC_LAYOUT.fs_p, ADC_LAYOUT.fs_v


def pack_adc(cfg) -> np.ndarray:
    s = cfg.sensor
    if s.adc_bits is None:
        raise ValidationError("adc_bits", None, "a whole number of bits for an ADC block",
                              hint="cfg.replace(adc_bits=16) switches the ADC on.")
    return ADC_LAYOUT.pack({"bits": float(s.adc_bits), "fs_p": s.adc_fs_p, "fs_v": s.adc_fs_v})


@kernel
def adc_out(t, x, u, p, y):
    """Each measurement through a mid-tread ADC of ``adc_bits`` over ``[-fs, fs)`` (``kernels.sensors``)."""
    y[0] = adc_quantize(u[0], p[_BITS], p[_FSP])
    y[1] = adc_quantize(u[1], p[_BITS], p[_FSP + 1])
    y[2] = adc_quantize(u[2], p[_BITS], p[_FSV])
    y[3] = adc_quantize(u[3], p[_BITS], p[_FSV + 1])


def adc(cfg, inputs=None, name: str = "adc"):
    """ADC quantization of the measurements: memoryless, ``adc_bits`` bits over ``[-adc_fs, adc_fs)``.

    Step ``2 adc_fs / 2^adc_bits``, values rounded to the nearest step (halves up) and clipped to
    the converter's codes ``[-2^(bits-1), 2^(bits-1) - 1]`` (``adc_fs_p`` for the positions,
    ``adc_fs_v`` for the velocities, per axis).

    Returns
    -------
    KernelBlock
        Outputs ``x_p_adc[0..1], x_v_adc[0..1]``.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> blk = mg.blocks.adc(mg.presets.paper().replace(adc_bits=3, adc_fs_p=1.0, adc_fs_v=1.0))
    >>> [float(v) for v in blk.output(0.0, [], [0.3, -5.0, 5.0, 0.12])]
    [0.25, -1.0, 0.75, 0.0]
    """
    return toolbox_block(cfg, kind="adc", names=ADC_NAMES, packer=pack_adc, out=adc_out, inputs=_inputs(inputs),
                         outputs=vec(X_P_ADC) + vec(X_V_ADC), name=name)


# ----------------------------------------------------------------------------- delay
def _pack_none(cfg) -> np.ndarray:
    return np.zeros(0)


def _delay_x0(cfg) -> np.ndarray:
    return np.array([*cfg.plant.x_p0, *cfg.plant.x_v0], dtype=float)


@kernel
def delay_out(t, x, u, p, y):
    """The measurements of the sample before (the memory)."""
    y[0], y[1], y[2], y[3] = x[0], x[1], x[2], x[3]


@kernel
def delay_update(t, x, u, p, y, xn):
    """The memory after the sample: this sample's measurements."""
    xn[0], xn[1], xn[2], xn[3] = u[0], u[1], u[2], u[3]


def compute_delay(cfg, inputs=None, name: str = "delay"):
    """A one-sample computation delay of the measurements (sampled memory).

    At ``t_k`` the controller reads the measurements of ``t_(k-1)``, as a controller whose
    computation takes one sample does; the memory starts at the initial state ``x_p0, x_v0``.

    Returns
    -------
    KernelBlock
        Outputs ``x_p_delayed[0..1], x_v_delayed[0..1]``; states ``m[0..3]``, the memory.
    """
    return toolbox_block(cfg, kind="compute_delay", names=(), packer=_pack_none, out=delay_out, update=delay_update,
                         inputs=_inputs(inputs), outputs=vec(X_P_DELAYED) + vec(X_V_DELAYED),
                         states=[f"m[{i}]" for i in range(4)], name=name, feedthrough=False, x0_of=_delay_x0)


#: The factories of the sensor stages, by the names of ``SensorParams.stages``.
STAGES = {"noise": measurement_noise, "adc": adc, "delay": compute_delay}
