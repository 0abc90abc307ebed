"""memsgyro_ctrl: MLP-based neural prescribed-performance control of a MEMS gyroscope with a
logarithmic quantizer, as python-control blocks with a compiled engine.

The whole public API is re-exported here::

    import memsgyro_ctrl as mg
    cfg = mg.presets.paper()
    sys = mg.build_closed_loop(cfg, controller="ppc", estimator="mlp", quantizer="log")
    res = mg.simulate(cfg, T=1.0, dt=1e-4, engine="fast", mode="continuous")
    mg.metrics.transmissions(res), mg.metrics.steady_std(res, t_from=0.5)
"""

from . import blocks, kernels, metrics, presets, signals
from .closed_loop import build_closed_loop, closed_loop_outputs, initial_state
from .errors import DivergenceError, FunnelViolation, NonFiniteStateError, SimulationError, ValidationError
from .params import (
    Config, DisturbanceParams, DSCParams, EstimatorParams, FunnelParams, LawParams, PhysicalGyro, PlantParams,
    QuantizerParams, ReferenceParams, nondimensionalize,
)
from .simulate import SimulationResult, simulate

# --- extensions: one import line per part of the toolbox (study, analysis, sweeps) ---
from .batch import BatchResult, simulate_batch  # noqa: E402
from .sweeps import MonteCarloResult, SweepResult, monte_carlo, sweep  # noqa: E402
from . import plotting, study  # noqa: E402
from . import analysis  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "blocks", "kernels", "metrics", "presets", "signals",
    "build_closed_loop", "closed_loop_outputs", "initial_state", "simulate", "SimulationResult",
    "Config", "PlantParams", "DisturbanceParams", "ReferenceParams", "FunnelParams", "QuantizerParams",
    "EstimatorParams", "DSCParams", "LawParams", "PhysicalGyro", "nondimensionalize",
    "ValidationError", "SimulationError", "FunnelViolation", "NonFiniteStateError", "DivergenceError",
]
