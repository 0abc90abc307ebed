"""The equations of the paper, each written once as a plain (numba-compiled) function.

One module per block. The blocks (:mod:`memsgyro_ctrl.blocks`) call them from their kernels,
so python-control and the compiled diagram (:mod:`memsgyro_ctrl.compiler`) run the same functions.
"""

from . import dsc, estimators, funnel, law, plant, quantizers, rate, reference, sensors

__all__ = ["dsc", "estimators", "funnel", "law", "plant", "quantizers", "rate", "reference", "sensors"]
