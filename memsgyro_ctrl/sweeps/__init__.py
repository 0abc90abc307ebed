"""The design space at scale: parameter sweeps and Monte Carlo runs on the fast engine.

- :func:`sweep`: a grid over any configuration names (``Config.flat_names()``), written to
  a CSV file row by row as results arrive, resumable, optionally on a ``dask.distributed``
  cluster; :func:`pareto_mask` and :func:`plot_pareto` for the transmissions/accuracy
  trade-off.
- :func:`monte_carlo`: relative uncertainty on ``K``, ``D``, ``Omega_z`` and the disturbance
  amplitudes, reproducible from a seed; per-run metrics, summary, share inside the funnel.

Both run their scenarios through :func:`memsgyro_ctrl.simulate_batch` with
``record="metrics"``. The command line is ``memsgyro sweep`` and ``memsgyro montecarlo``
(:mod:`memsgyro_ctrl.sweeps.cli`).
"""

from .montecarlo import UNCERTAIN_NAMES, MonteCarloResult, monte_carlo
from .sweep import SweepResult, grid_points, pareto_mask, plot_pareto, point_key, sweep

__all__ = [
    "UNCERTAIN_NAMES", "MonteCarloResult", "SweepResult", "grid_points", "monte_carlo", "pareto_mask",
    "plot_pareto", "point_key", "sweep",
]
