"""Monte Carlo runs: the loop under relative uncertainty of the plant and the disturbance.

Each run multiplies the uncertain parameters of the nominal configuration by independent
factors ``1 + r * xi`` (``xi`` uniform on [-1, 1], or standard normal), with a relative
size ``r`` per group:

==============  ===========================================================================
name            what is perturbed (each entry by its own factor)
==============  ===========================================================================
``K``           stiffness ``K11``, ``K22`` and the coupling ``K12 = K21`` (K stays symmetric)
``D``           damping ``D11``, ``D22`` and ``D12 = D21``
``Omega_z``     the angular rate
``disturbance`` the four amplitudes of (60): ``dist_cos_amp`` and ``dist_sin_amp`` of both axes
==============  ===========================================================================

The draws come from ``numpy.random.default_rng(seed)`` in a fixed layout (one column per
entry above, whether its group is uncertain or not), so a seed gives the same runs on
every machine, and changing the size of one group does not change the draws of another.
"""

from __future__ import annotations

import math
import time as _time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..batch import METRIC_COLUMNS, metrics_job, simulate_batch
from ..errors import ValidationError
from ..params import Config

__all__ = ["DRAW_COLUMNS", "MAX_RUNS", "UNCERTAIN_NAMES", "MonteCarloResult", "monte_carlo"]

#: The groups that can be uncertain.
UNCERTAIN_NAMES = ("K", "D", "Omega_z", "disturbance")

#: One column of random draws per perturbed entry, in this order, and its group.
DRAW_COLUMNS = (
    ("K11", "K"), ("K22", "K"), ("K12", "K"), ("D11", "D"), ("D22", "D"), ("D12", "D"), ("Omega_z", "Omega_z"),
    ("dist_cos_amp[0]", "disturbance"), ("dist_cos_amp[1]", "disturbance"),
    ("dist_sin_amp[0]", "disturbance"), ("dist_sin_amp[1]", "disturbance"),
)

DISTRIBUTIONS = ("uniform", "normal")

#: Largest number of runs of one call (the table of draws and metrics stays below a few hundred MB).
MAX_RUNS = 1_000_000

#: Metric columns summarised by :attr:`MonteCarloResult.summary`: the per-axis figures of merit.
SUMMARY_COLUMNS = tuple(c for c in METRIC_COLUMNS if c.endswith(("[0]", "[1]")))


@dataclass
class MonteCarloResult:
    """What :func:`monte_carlo` returns.

    Attributes
    ----------
    runs : pandas.DataFrame
        One row per run (index ``run``): the perturbed values (``K11`` ... ``dist_sin_amp[1]``)
        and the metrics columns of :data:`memsgyro_ctrl.batch.METRIC_COLUMNS`.
    nominal : dict
        The metrics of the unperturbed configuration (run in the same batch).
    summary : pandas.DataFrame
        Statistics of each metric over the runs (count, mean, std, min, 5 %, 50 %, 95 %, max).
        ``count`` is the number of runs that have the metric: a run that left the funnel
        before ``t_from`` has no steady-state figures.
    in_funnel_share : float
        Share of the runs that stayed inside the funnel (and finite) up to ``T``.
    seed, n, uncertainty, distribution, settings, info
        How the runs were made.
    """

    runs: object
    nominal: dict
    seed: int
    n: int
    uncertainty: dict
    distribution: str
    settings: dict
    info: dict = field(default_factory=dict)

    @property
    def in_funnel_share(self) -> float:
        return float((self.runs["status"] == "ok").mean())

    @property
    def summary(self):
        s = self.runs[list(SUMMARY_COLUMNS)].describe(percentiles=[0.05, 0.5, 0.95])
        return s

    def __repr__(self) -> str:
        return (f"MonteCarloResult(n={self.n}, seed={self.seed}, uncertainty={self.uncertainty}, "
                f"in_funnel_share={self.in_funnel_share:.3f})")

    def _repr_html_(self) -> str:
        """How the runs were drawn and the spread of each figure of merit, for notebooks."""
        from .._repr import montecarlo_html

        return montecarlo_html(self)


def _check_uncertainty(uncertainty, distribution) -> dict:
    if not isinstance(uncertainty, dict) or not uncertainty:
        raise ValidationError("uncertainty", uncertainty, f"a non-empty dict with keys among {list(UNCERTAIN_NAMES)}")
    out = {}
    for k, v in uncertainty.items():
        if k not in UNCERTAIN_NAMES:
            raise ValidationError("uncertainty", k, f"a key among {list(UNCERTAIN_NAMES)}")
        if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValidationError(f"uncertainty[{k!r}]", v, "a relative size, a number in [0, 1)",
                                  hint="Give a number (not a string or a bool), e.g. 0.1 for 10 %.")
        r = float(v)
        if not (math.isfinite(r) and 0.0 <= r < 1.0):
            raise ValidationError(
                f"uncertainty[{k!r}]", v, "a relative size in [0, 1) (0.1 = 10 %)",
                hint="A factor 1 + r*xi must stay positive for a uniform xi in [-1, 1].",
            )
        if distribution == "normal" and r > 0.25:
            raise ValidationError(f"uncertainty[{k!r}]", v, "at most 0.25 with distribution='normal' "
                                  "(a larger relative standard deviation makes factors <= 0 likely)")
        out[k] = r
    return out


def sample_configs(cfg: Config, uncertainty: dict, n: int, seed, distribution: str = "uniform"):
    """The ``n`` perturbed configurations and the table of their perturbed values.

    Returns
    -------
    configs : list of Config
    values : dict of numpy.ndarray
        One array of length ``n`` per entry of :data:`DRAW_COLUMNS`.
    """
    vals = _draws(cfg, uncertainty, n, seed, distribution)
    return _perturbed(cfg, vals), {name: vals[:, j] for j, (name, _) in enumerate(DRAW_COLUMNS)}


def _draws(cfg: Config, uncertainty: dict, n: int, seed, distribution: str) -> np.ndarray:
    """The ``(n, len(DRAW_COLUMNS))`` perturbed values, in the fixed layout of the seed."""
    rng = np.random.default_rng(seed)
    shape = (n, len(DRAW_COLUMNS))
    xi = rng.uniform(-1.0, 1.0, size=shape) if distribution == "uniform" else rng.standard_normal(shape)
    r = np.array([uncertainty.get(g, 0.0) for _, g in DRAW_COLUMNS])
    f = 1.0 + xi * r
    K, D = np.asarray(cfg.plant.K, float), np.asarray(cfg.plant.D, float)
    d = cfg.disturbance
    nominal = np.array([K[0, 0], K[1, 1], K[0, 1], D[0, 0], D[1, 1], D[0, 1], cfg.plant.Omega_z,
                        d.cos_amp[0], d.cos_amp[1], d.sin_amp[0], d.sin_amp[1]])
    return nominal * f


def _perturbed(cfg: Config, vals: np.ndarray) -> list:
    cfgs = []
    for row in vals:
        k11, k22, k12, d11, d22, d12, oz, ca1, ca2, sa1, sa2 = row.tolist()
        cfgs.append(cfg.replace(K=((k11, k12), (k12, k22)), D=((d11, d12), (d12, d22)), Omega_z=oz,
                                dist_cos_amp=(ca1, ca2), dist_sin_amp=(sa1, sa2)))
    return cfgs


def monte_carlo(cfg: Config, uncertainty: dict, n: int, seed, *, T: float = 1.0, dt: float = 1e-4,
                mode: str = "sampled", controller: str = "ppc", estimator: str = "mlp",
                quantizer: str | None = "log", t_from: float | None = None, distribution: str = "uniform",
                chunk_size: int = 256, progress: bool = False, lanes: bool = False) -> MonteCarloResult:
    """Run the loop ``n`` times under relative uncertainty of the plant and the disturbance.

    Parameters
    ----------
    cfg : Config
        The nominal configuration.
    uncertainty : dict
        Relative sizes by group, keys among ``UNCERTAIN_NAMES`` (``"K"``, ``"D"``,
        ``"Omega_z"``, ``"disturbance"``), values in [0, 1): ``{"K": 0.05, "D": 0.2}``.
        For ``distribution="uniform"`` a factor lies in ``[1 - r, 1 + r]``; for ``"normal"``
        ``r`` is its relative standard deviation (at most 0.25).
    n : int
        Number of runs (>= 1).
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the same runs.
    T, dt, mode, controller, estimator, quantizer, t_from
        The run (see :func:`memsgyro_ctrl.simulate_batch`; ``t_from`` defaults to
        ``min(0.5, T/2)``); the default mode is ``"sampled"``.
    distribution : {"uniform", "normal"}
    chunk_size : int
        Runs per compiled batch call (memory stays a few numbers a run whatever ``n``). The
        default, 256, is a whole number of the lane-wise engine's groups of 32 for each of 2, 4 or 8
        threads.
    progress : bool
        Show a tqdm progress bar over the chunks.
    lanes : bool
        Run in the lane-wise engine (see :func:`memsgyro_ctrl.simulate_batch`): several times
        faster for large ``n``, after a compile of about 40 s the first time.

    Returns
    -------
    MonteCarloResult
        ``.runs`` (pandas, one row per run), ``.summary``, ``.in_funnel_share``, ``.nominal``.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> mc = mg.monte_carlo(mg.presets.paper(), {"K": 0.05, "Omega_z": 0.2}, n=4, seed=1, T=0.05, t_from=0.02)
    >>> len(mc.runs), 0.0 <= mc.in_funnel_share <= 1.0
    (4, True)
    """
    import pandas as pd
    from tqdm.auto import tqdm

    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    if distribution not in DISTRIBUTIONS:
        raise ValidationError("distribution", distribution, f"one of {list(DISTRIBUTIONS)}")
    uncertainty = _check_uncertainty(uncertainty, distribution)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_RUNS:
        raise ValidationError("n", n, f"a whole number in [1, {MAX_RUNS:,}]",
                              hint="Split a larger study into several seeds.")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValidationError("seed", seed, "a whole number >= 0 (the seed of numpy.random.default_rng)")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ValidationError("chunk_size", chunk_size, "a whole number >= 1")
    n, seed = int(n), int(seed)
    if t_from is None and isinstance(T, (int, float)) and not isinstance(T, bool):
        t_from = min(0.5, T / 2)
    vals = _draws(cfg, uncertainty, n, seed, distribution)
    values = {name: vals[:, j] for j, (name, _) in enumerate(DRAW_COLUMNS)}
    kw = {"T": T, "dt": dt, "mode": mode, "controller": controller, "estimator": estimator, "quantizer": quantizer,
          "t_from": t_from}
    t0 = _time.perf_counter()
    if not isinstance(lanes, (bool, np.bool_)):
        raise ValidationError("lanes", lanes, "True or False")
    nominal = simulate_batch([cfg], record="metrics", **kw).metrics.iloc[0].to_dict()
    tables = []
    starts = range(0, n, chunk_size)
    # The configurations of one chunk at a time: memory stays that of a few chunks whatever n. A chunk's
    # compiled run (job.run, without the GIL) goes on in a thread while this one makes and packs the
    # next chunk's configurations and tabulates the last one's figures: that Python, about 0.13 ms a
    # run, then uses a core the compiled run leaves idle between chunks.
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="monte_carlo") as pool, \
            tqdm(total=len(starts), desc="monte carlo", unit="chunk", disable=not progress) as bar:
        last = None  # the chunk running: (its job, its future)
        for s in starts:
            job = metrics_job(_perturbed(cfg, vals[s:s + chunk_size]), lanes=bool(lanes), **kw)
            if last is not None:
                last[1].result()  # the last chunk's run is over (its error raised here, if it had one)
            running = (job, pool.submit(job.run))
            if last is not None:
                tables.append(last[0].finish().metrics)
                bar.update()
            last = running
        last[1].result()
        tables.append(last[0].finish().metrics)
        bar.update()
    wall = _time.perf_counter() - t0
    met = pd.concat(tables, ignore_index=True)
    runs = pd.concat([pd.DataFrame(values), met], axis=1)
    runs.index.name = "run"
    runs = runs[[c for c, _ in DRAW_COLUMNS] + list(METRIC_COLUMNS)]
    settings = {**kw, "quantizer": quantizer}
    return MonteCarloResult(runs=runs, nominal=nominal, seed=seed, n=n, uncertainty=uncertainty,
                            distribution=distribution, settings=settings,
                            info={"wall_time_s": wall, "chunks": len(starts), "lanes": bool(lanes)})
