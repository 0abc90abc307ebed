"""The blocks of the closed loop, each a factory returning a :class:`~memsgyro_ctrl.KernelBlock`.

A :class:`~memsgyro_ctrl.KernelBlock` is an ordinary ``control.NonlinearIOSystem`` that also
carries its numba kernels and its parameter record, so the compiler (:func:`memsgyro_ctrl.compile`)
can fuse a diagram of them. Every factory takes a :class:`~memsgyro_ctrl.Config` and a ``name``;
signal names come from :mod:`memsgyro_ctrl.signals`. The equations are the kernels'
(:mod:`memsgyro_ctrl.kernels`).
"""

from .dsc import dsc_filter
from .estimators import mlp_estimator, rbf_estimator
from .gyroscope import disturbance, gyroscope, gyroscope_linear
from .law import backstepping, ppc_law
from .ppc import funnel, funnel_monitor, ppc
from .quantizers import event_quantizer, hysteresis_quantizer, log_quantizer, no_quantizer, uniform_quantizer
from .rate import rate_profile, rate_readout
from .reference import reference
from .sensors import adc, compute_delay, measurement_noise

__all__ = [
    "adc",
    "backstepping",
    "compute_delay",
    "disturbance",
    "dsc_filter",
    "event_quantizer",
    "funnel",
    "funnel_monitor",
    "gyroscope",
    "gyroscope_linear",
    "hysteresis_quantizer",
    "log_quantizer",
    "measurement_noise",
    "mlp_estimator",
    "no_quantizer",
    "ppc",
    "ppc_law",
    "rate_profile",
    "rate_readout",
    "rbf_estimator",
    "reference",
    "uniform_quantizer",
]
