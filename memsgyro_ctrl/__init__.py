"""memsgyro_ctrl: MLP-based neural prescribed-performance control of a MEMS gyroscope with a
logarithmic quantizer, as python-control blocks compiled into one engine.

The whole public API is re-exported here::

    import memsgyro_ctrl as mg
    cfg = mg.presets.paper()
    sys = mg.build_closed_loop(cfg, controller="ppc", estimator="mlp", quantizer="log")
    res = mg.simulate(cfg, T=1.0, dt=1e-4, engine="fast", mode="continuous")
    mg.metrics.transmissions(res), mg.metrics.steady_std(res, t_from=0.5)
"""

from . import blocks, kernels, metrics, presets, rate, signals
from .batch import BatchResult, simulate_batch
from .closed_loop import build_closed_loop, closed_loop_outputs, initial_state
from .compiler import CompiledDiagram, compile
from .errors import (
    DivergenceError,
    FileFormatError,
    FunnelViolation,
    NonFiniteStateError,
    OutputLockedError,
    SimulationError,
    ValidationError,
)
from .kernel_block import KernelBlock, kernel_block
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
from .result import SimulationResult
from .simulate import simulate
from .sweeps import MonteCarloResult, SweepResult, monte_carlo, sweep

__version__ = "0.1.0"

# the heavier parts (matplotlib, pandas, the analysis) load when first used: mg.study, mg.analysis, mg.plotting
_LAZY_SUBPACKAGES = ("plotting", "study", "analysis")


def __getattr__(name):
    if name in _LAZY_SUBPACKAGES:
        import importlib

        mod = importlib.import_module(f".{name}", __name__)
        globals()[name] = mod
        return mod
    raise AttributeError(f"module 'memsgyro_ctrl' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY_SUBPACKAGES))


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
