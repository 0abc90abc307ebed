"""The equations of the paper, each written once as a plain (numba-compiled) function.

One module per block. The python-control blocks (:mod:`memsgyro_ctrl.blocks`) and the fast
engine (:mod:`memsgyro_ctrl.engine`) are both built from these functions.
"""

from . import dsc, estimators, funnel, law, plant, quantizers, reference

__all__ = ["dsc", "estimators", "funnel", "law", "plant", "quantizers", "reference"]
