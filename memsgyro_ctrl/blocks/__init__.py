"""The blocks of the closed loop, each a factory returning a ``control.NonlinearIOSystem``.

Every factory takes a :class:`~memsgyro_ctrl.Config` and a ``name``; signal names come from
:mod:`memsgyro_ctrl.signals`. The equations are the kernels' (:mod:`memsgyro_ctrl.kernels`).
"""

from .dsc import dsc_filter
from .estimators import mlp_estimator, rbf_estimator
from .gyroscope import gyroscope, gyroscope_linear
from .law import backstepping, ppc_law
from .ppc import ppc
from .quantizers import log_quantizer, no_quantizer, uniform_quantizer
from .reference import reference

__all__ = [
    "gyroscope", "gyroscope_linear", "reference", "ppc", "dsc_filter", "mlp_estimator", "rbf_estimator",
    "ppc_law", "backstepping", "log_quantizer", "uniform_quantizer", "no_quantizer",
]
