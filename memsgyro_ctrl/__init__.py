"""memsgyro_ctrl: MLP-based neural prescribed-performance control of a MEMS gyroscope with a
logarithmic quantizer, as python-control blocks compiled into one engine.

The whole public API is re-exported here::

    import memsgyro_ctrl as mg
    cfg = mg.presets.paper()
    sys = mg.build_closed_loop(cfg, controller="ppc", estimator="mlp", quantizer="log")
    res = mg.simulate(cfg, T=1.0, dt=1e-4, engine="fast", mode="continuous")
    mg.metrics.transmissions(res), mg.metrics.steady_std(res, t_from=0.5)
"""

import sys as _sys
import types as _types

from . import kernels, metrics, presets, rate, signals
from .errors import (
    DivergenceError,
    FileFormatError,
    FunnelViolation,
    NonFiniteStateError,
    OutputLockedError,
    SimulationError,
    ValidationError,
)
from .params import (
    Config,
    DisturbanceParams,
    DSCParams,
    EstimatorParams,
    FunnelParams,
    LawParams,
    PhysicalGyro,
    PlantParams,
    QuantizerParams,
    RateProfile,
    ReadoutParams,
    ReferenceParams,
    SensorParams,
    nondimensionalize,
)

__version__ = "0.1.0"

# What needs python-control (most of the import's time: scipy.signal and matplotlib with it), and
# the heavier parts (pandas, the analysis), load when first used: ``mg.simulate`` imports them,
# ``import memsgyro_ctrl`` does not. Name -> (module, attribute or None for the module itself).
_LAZY = {
    "blocks": ("blocks", None),
    "plotting": ("plotting", None),
    "study": ("study", None),
    "analysis": ("analysis", None),
    "BatchResult": ("batch", "BatchResult"),
    "simulate_batch": ("batch", "simulate_batch"),
    "build_closed_loop": ("closed_loop", "build_closed_loop"),
    "closed_loop_outputs": ("closed_loop", "closed_loop_outputs"),
    "initial_state": ("closed_loop", "initial_state"),
    "compiler": ("compiler", None),
    "CompiledDiagram": ("compiler", "CompiledDiagram"),
    "compile": ("compiler", "compile"),
    "KernelBlock": ("kernel_block", "KernelBlock"),
    "kernel_block": ("kernel_block", "kernel_block"),
    "SimulationResult": ("result", "SimulationResult"),
    "simulate": ("simulate", "simulate"),
    "sweeps": ("sweeps", None),
    "MonteCarloResult": ("sweeps", "MonteCarloResult"),
    "SweepResult": ("sweeps", "SweepResult"),
    "monte_carlo": ("sweeps", "monte_carlo"),
    "sweep": ("sweeps", "sweep"),
}


# Two of those functions share their name with the module that defines them. Importing such a
# module binds the module to the package's attribute; the package keeps the function there.
_SHADOWED = ("simulate", "kernel_block")


class _Package(_types.ModuleType):
    def __setattr__(self, name, value):
        if name in _SHADOWED and isinstance(value, _types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package


def __getattr__(name):
    if name in _LAZY:
        import importlib

        modname, attr = _LAZY[name]
        mod = importlib.import_module(f".{modname}", __name__)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'memsgyro_ctrl' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BatchResult",
    "CompiledDiagram",
    "Config",
    "DSCParams",
    "DisturbanceParams",
    "DivergenceError",
    "EstimatorParams",
    "FileFormatError",
    "FunnelParams",
    "FunnelViolation",
    "KernelBlock",
    "LawParams",
    "MonteCarloResult",
    "NonFiniteStateError",
    "OutputLockedError",
    "PhysicalGyro",
    "PlantParams",
    "QuantizerParams",
    "RateProfile",
    "ReadoutParams",
    "ReferenceParams",
    "SensorParams",
    "SimulationError",
    "SimulationResult",
    "SweepResult",
    "ValidationError",
    "analysis",
    "blocks",
    "build_closed_loop",
    "closed_loop_outputs",
    "compile",
    "initial_state",
    "kernel_block",
    "kernels",
    "metrics",
    "monte_carlo",
    "nondimensionalize",
    "plotting",
    "presets",
    "rate",
    "signals",
    "simulate",
    "simulate_batch",
    "study",
    "sweep",
]
