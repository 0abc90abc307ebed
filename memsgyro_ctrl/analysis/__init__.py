"""Linear analysis of the gyroscope loop: plant, frozen-time linearisation, Floquet, describing function.

- :mod:`.plant`: the gyroscope's transfer matrix from ``u`` to ``x_p``, its resonances, the
  Coriolis coupling;
- :mod:`.linearize`: the closed loop linearised along its orbit (``control.linearize``), the loop
  broken at the plant input, margins and sensitivity peaks, the circle-criterion check for the
  quantizer's sector;
- :mod:`.norms`: exact L-infinity norms (Hamiltonian bisection), mu and disk margins;
- :mod:`.scan`: the frozen loop at thousands of points of the orbit, stable fraction,
  unstable intervals, margins against time;
- :mod:`.floquet`: the variational equation along the periodic orbit, monodromy matrix, Floquet
  multipliers;
- :mod:`.describing`: the logarithmic quantizer as a ``control.DescribingFunctionNonlinearity``;
- :mod:`.report`: all of it as figures and tables (``memsgyro analyze``).
"""

from . import report
from .describing import LogQuantizerNonlinearity, describing_function_numeric, limit_cycles, sector
from .floquet import (
    FloquetResult,
    OrbitFloquet,
    PeriodicOrbit,
    floquet,
    monodromy,
    orbit_floquet,
    orbit_jacobian,
    periodic_orbit,
    qr_exponents,
    step_propagators,
)
from .linearize import (
    DEFAULT_OMEGA,
    FrozenLinearization,
    build_open_loop,
    close_unity,
    default_window,
    frozen_linearization,
    linearize_open,
    loop_at_a_time,
    loop_margins,
    open_at_plant_input,
    orbit_states,
    state_vector,
)
from .norms import disk_margin_mimo, disk_margin_siso, linf_norm, mu_diag2
from .plant import Resonances, coriolis_coupling, plant_ss, plant_tf, resonances
from .scan import SCAN_COLUMNS, FrozenScan, frozen_scan

__all__ = [
    "DEFAULT_OMEGA",
    "SCAN_COLUMNS",
    "FloquetResult",
    "FrozenLinearization",
    "FrozenScan",
    "LogQuantizerNonlinearity",
    "OrbitFloquet",
    "PeriodicOrbit",
    "Resonances",
    "build_open_loop",
    "close_unity",
    "coriolis_coupling",
    "default_window",
    "describing_function_numeric",
    "disk_margin_mimo",
    "disk_margin_siso",
    "floquet",
    "frozen_linearization",
    "frozen_scan",
    "limit_cycles",
    "linearize_open",
    "linf_norm",
    "loop_at_a_time",
    "loop_margins",
    "monodromy",
    "mu_diag2",
    "open_at_plant_input",
    "orbit_floquet",
    "orbit_jacobian",
    "orbit_states",
    "periodic_orbit",
    "plant_ss",
    "plant_tf",
    "qr_exponents",
    "report",
    "resonances",
    "sector",
    "state_vector",
    "step_propagators",
]
