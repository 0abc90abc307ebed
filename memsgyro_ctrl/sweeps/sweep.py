"""Parameter sweeps: a grid over configuration names, written as it comes, resumable.

Every point of the grid has a stable key (a hash of its values), and every finished point
is one CSV row, appended and flushed to disk as soon as its chunk returns. An interrupted
sweep is resumed by calling :func:`sweep` again with ``resume=True``: the keys already in
the file are read back and only the missing points are run. Every row read back is checked
(its key against its values, its status, every number); a partly written last line (a crash
in the middle of a write) is dropped, and a malformed row is moved to ``FILE.quarantine``
with a :class:`MalformedRowWarning` naming its line, and its point is run again. The file
is then rewritten atomically (temporary file, ``fsync``, :func:`os.replace`) with the good
rows only; the header and the ``.meta.json`` beside it are written the same way.

A sweep holds an exclusive lock (``filelock``) on its file for as long as it runs: a second
sweep into the same file is refused with an :class:`~memsgyro_ctrl.errors.OutputLockedError`
naming the process that holds it. The lock file ``.memsgyro.lock-NAME`` stays beside the file.

With a ``dask.distributed`` ``Client`` the chunks are submitted to the cluster
(``client.submit`` per chunk, with ``retries``) and the rows are written by the calling
process only, each key once: a chunk that is run twice (its worker died after finishing
part of the work, or a retry) cannot duplicate a row.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import itertools
import json
import math
import os
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .. import _io
from ..batch import METRIC_COLUMNS, STATUS_NAMES, simulate_batch
from ..errors import ValidationError
from ..params import Config

__all__ = ["MAX_POINTS", "RUN_SETTINGS", "MalformedRowWarning", "SweepResult", "grid_points", "pareto_mask",
           "plot_pareto", "point_key", "sweep"]

#: Largest number of points of one sweep.
MAX_POINTS = 1_000_000


class MalformedRowWarning(UserWarning):
    """A row of a sweep file could not be read back; it was quarantined and its point will run again."""

#: The settings that, with the base configuration and the grid names, define a sweep file.
RUN_SETTINGS = ("T", "dt", "mode", "controller", "estimator", "quantizer", "t_from")

META_FORMAT = "memsgyro_ctrl.sweep/2"
#: Files of this format name their per-axis columns 1-based (``steady_std_1``): not resumable.
_OLD_FORMATS = ("memsgyro_ctrl.sweep/1",)


# ----------------------------------------------------------------------------- points and keys
def _plain(value):
    """A JSON-ready copy of a parameter value (tuples and arrays as lists, numpy scalars as Python)."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, (bool, int, float, str)) or value is None:
        if isinstance(value, float) and not math.isfinite(value):
            raise ValidationError("grid value", value, "a finite number")
        return value
    raise ValidationError("grid value", value, "a number, None, a string or a list of those")


def point_key(point: dict) -> str:
    """The stable key of a grid point: 16 hex digits of the SHA-1 of its canonical JSON.

    The same values give the same key in every process and session (``(0.9, 0.9)`` and
    ``[0.9, 0.9]`` are the same point).

    Examples
    --------
    >>> point_key({"level_ratio": 0.9, "u_min": 0.5}) == point_key({"u_min": 0.5, "level_ratio": (0.9)})
    True
    """
    text = json.dumps({k: _plain(v) for k, v in point.items()}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def grid_points(grid) -> list[dict]:
    """The points of a grid: a dict ``name -> list of values`` (their cartesian product, in
    the order given) or a list of dicts (the points themselves).

    Names are checked against :meth:`Config.flat_names`.
    """
    names = set(Config.flat_names())
    if isinstance(grid, dict):
        if not grid:
            raise ValidationError("grid", grid, "a non-empty dict name -> list of values")
        axes = []
        size = 1
        for name, values in grid.items():
            if name not in names:
                raise ValidationError("grid", name, f"a configuration name, one of {sorted(names)}")
            if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
                raise ValidationError(f"grid[{name!r}]", values, "a list of values (e.g. [0.8, 0.9])")
            if hasattr(values, "__len__") and len(values) > MAX_POINTS:
                raise ValidationError(f"grid[{name!r}]", f"{len(values):,} values", f"at most {MAX_POINTS:,} values")
            vals = [_plain(v) for v in values]
            if not vals:
                raise ValidationError(f"grid[{name!r}]", values, "a non-empty list of values")
            size *= len(vals)
            if size > MAX_POINTS:
                raise ValidationError("grid", f"a product of more than {MAX_POINTS:,} points",
                                      f"at most {MAX_POINTS:,} points", hint="Split the sweep into several.")
            axes.append((name, vals))
        points = [dict(zip([a[0] for a in axes], combo)) for combo in itertools.product(*[a[1] for a in axes])]
    elif isinstance(grid, (list, tuple)):
        if not grid:
            raise ValidationError("grid", grid, "a non-empty list of points (dicts name -> value)")
        if len(grid) > MAX_POINTS:
            raise ValidationError("grid", f"{len(grid):,} points", f"at most {MAX_POINTS:,} points")
        points = []
        for i, pt in enumerate(grid):
            if not isinstance(pt, dict) or not pt:
                raise ValidationError(f"grid[{i}]", pt, "a non-empty dict name -> value")
            for name in pt:
                if name not in names:
                    raise ValidationError(f"grid[{i}]", name, f"a configuration name, one of {sorted(names)}")
            points.append({k: _plain(v) for k, v in pt.items()})
        if len({tuple(sorted(p)) for p in points}) != 1:
            raise ValidationError("grid", "points with different names", "points that all set the same names")
    else:
        raise ValidationError("grid", type(grid).__name__, "a dict name -> list of values, or a list of dicts")
    keys = [point_key(p) for p in points]
    if len(set(keys)) != len(keys):
        dup = next(p for p, k in zip(points, keys) if keys.count(k) > 1)
        raise ValidationError("grid", dup, "points that are all different (this point appears twice)")
    return points


def _configs(cfg: Config, points: list[dict]) -> list[Config]:
    """The configuration of every point; two points giving the same configuration are refused."""
    out = []
    seen: dict[str, int] = {}
    for i, pt in enumerate(points):
        try:
            c = cfg.replace(**pt)
        except ValidationError as exc:
            raise ValidationError(f"grid point {i} {pt}: {exc.parameter}", exc.value, exc.allowed) from exc
        text = c.to_json()
        if text in seen:
            j = seen[text]
            raise ValidationError(
                "grid", f"points {j} {points[j]} and {i} {pt}",
                "points that give different configurations",
                hint="These two are the same configuration (a scalar is the pair of it on both axes); "
                     "keep one of them.")
        seen[text] = i
        out.append(c)
    return out


def _setting_record(v):
    """A run setting as the sweep's settings file records it: a block by its name, kind and code."""
    from ..kernel_block import KernelBlock

    if isinstance(v, KernelBlock):
        return {"block": v.name, "kind": v.kind,
                "structure": hashlib.sha256(repr(v.structure_key()).encode()).hexdigest()[:16]}
    if isinstance(v, ct.NonlinearIOSystem):
        return {"block": v.name, "kind": type(v).__name__}
    return v


# ----------------------------------------------------------------------------- the worker side
def run_chunk(payload: dict) -> list[tuple[str, dict]]:
    """Run one chunk of a sweep (in this process or on a worker): ``[(key, metrics row), ...]``.

    ``payload`` holds plain data only: ``configs`` (``Config.to_dict()`` of each point),
    ``keys`` and ``settings`` (``RUN_SETTINGS`` plus ``parallel`` and ``lanes``).
    """
    s = payload["settings"]
    cfgs = [Config.from_dict(d) for d in payload["configs"]]
    out = simulate_batch(cfgs, T=s["T"], dt=s["dt"], mode=s["mode"], controller=s["controller"],
                         estimator=s["estimator"], quantizer=s["quantizer"], record="metrics", t_from=s["t_from"],
                         parallel=s.get("parallel", True), lanes=bool(s.get("lanes", False)))
    rows = out.metrics.to_dict(orient="records")
    return list(zip(payload["keys"], rows))


# ----------------------------------------------------------------------------- the file
def _columns(names) -> list[str]:
    return ["key", *names, *METRIC_COLUMNS]


def _meta_path(path: str) -> str:
    return path + ".meta.json"


def _has_rows(path: str) -> bool:
    """Whether ``path`` exists and holds more than a header line."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except FileNotFoundError:
        return False
    except IsADirectoryError:  # pragma: no cover - refused earlier
        return True
    first = head.find(b"\n")
    return first >= 0 and len(head) > first + 1


def _lock_path(path: str) -> str:
    d, base = os.path.split(os.path.abspath(path))
    return os.path.join(d, f"{_io.LOCK_NAME}-{base}")


_NUMERIC = [c for c in METRIC_COLUMNS if c not in ("status", "violation_where")]


def _row_problem(row: list[str], columns: list[str], names: list[str]) -> str | None:
    """Why a parsed CSV row is not a complete, consistent row of this sweep (None if it is)."""
    if len(row) != len(columns):
        return f"{len(row)} fields where the header has {len(columns)}"
    rec = dict(zip(columns, row))
    try:
        values = {nm: json.loads(rec[nm]) for nm in names}
    except ValueError:
        return "a grid value that is not valid JSON"
    try:
        if point_key(values) != rec["key"]:
            return f"the key {rec['key']!r} is not the key of its values {values}"
    except ValidationError:
        return f"grid values {values} that are not numbers, None, strings or lists"
    if rec["status"] not in STATUS_NAMES.values():
        return f"the status {rec['status']!r}, not one of {sorted(STATUS_NAMES.values())}"
    for c in _NUMERIC:
        try:
            float(rec[c])
        except ValueError:
            return f"{c} = {rec[c]!r}, not a number"
    return None


def _read_done(path: str, columns: list[str], names: list[str]) -> dict[str, dict]:
    """Rows of an existing sweep file by key; bad lines are quarantined and the file rewritten.

    A partly written last line (no newline) is dropped; a line that is not valid UTF-8 CSV,
    or whose fields are not a consistent row of this sweep, is appended to
    ``path + ".quarantine"`` and named in a :class:`MalformedRowWarning`; a repeated key
    keeps its first row. When anything was dropped the file is rewritten atomically.
    """
    import warnings

    with open(path, "rb") as f:
        data = f.read()
    lines = data.split(b"\n")
    partial = lines.pop()  # b"" when the file ends with a newline
    if not lines:
        if partial:
            raise ValidationError("out", path, f"a sweep file with the header {columns}",
                                  hint="It has no complete first line.")
        return {}
    try:
        header = next(csv.reader([lines[0].decode("utf-8").rstrip("\r")]))
    except (UnicodeDecodeError, StopIteration, csv.Error):
        header = None
    if header != columns:
        raise ValidationError("out", path, f"a sweep file with the columns {columns}",
                              hint=f"Its header is {header}: it was written by a different sweep.")
    done: dict[str, dict] = {}
    keep = [lines[0]]
    bad: list[tuple[int, bytes, str]] = []
    dropped = bool(partial)
    for lineno, raw in enumerate(lines[1:], start=2):
        try:
            rows = list(csv.reader([raw.decode("utf-8").rstrip("\r")]))
        except UnicodeDecodeError as exc:
            bad.append((lineno, raw, f"it is not valid UTF-8 ({exc.reason} at byte {exc.start})"))
            continue
        except csv.Error as exc:
            bad.append((lineno, raw, f"it is not a CSV row ({exc})"))
            continue
        if not rows or rows == [[]]:
            dropped = True  # an empty line
            continue
        why = _row_problem(rows[0], columns, names)
        if why:
            bad.append((lineno, raw, why))
            continue
        if rows[0][0] in done:
            dropped = True
            continue
        done[rows[0][0]] = dict(zip(columns, rows[0]))
        keep.append(raw)
    if bad:
        q = path + ".quarantine"
        try:
            with open(q, "rb") as f:
                old = f.read()
        except FileNotFoundError:
            old = b""
        with _io.atomic_file(q, "wb") as f:
            f.write(old + b"".join(raw + b"\n" for _, raw, _ in bad))
        for lineno, _raw, why in bad:
            warnings.warn(f"{path}, line {lineno}: {why}. The row was moved to {q} and its point will be run again.",
                          MalformedRowWarning, stacklevel=3)
    if bad or dropped:
        with _io.atomic_file(path, "wb") as f:
            f.write(b"".join(raw + b"\n" for raw in keep))
    return done


def _format(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _write_rows(f, writer, names, points_by_key, rows) -> int:
    n = 0
    for key, row in rows:
        pt = points_by_key[key]
        writer.writerow([key, *[json.dumps(pt[nm]) for nm in names], *[_format(row[c]) for c in METRIC_COLUMNS]])
        n += 1
    f.flush()
    os.fsync(f.fileno())
    return n


def _load_table(path: str, names):
    import pandas as pd

    df = pd.read_csv(path, dtype={"key": str, "status": str, "violation_where": str}, keep_default_na=False,
                     na_values={c: ["nan", "NaN"] for c in METRIC_COLUMNS if c not in ("status", "violation_where")})
    for nm in names:
        df[nm] = [json.loads(v) if isinstance(v, str) else v for v in df[nm]]
    return df


# ----------------------------------------------------------------------------- results
@dataclass
class SweepResult:
    """What :func:`sweep` returns.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per grid point, in grid order: ``key``, the grid names (their values), then
        the metrics columns of :data:`memsgyro_ctrl.batch.METRIC_COLUMNS`.
    path : str or None
        The CSV file the rows were written to.
    n_computed, n_resumed : int
        Points run by this call, and points found already done in the file.
    """

    table: object
    path: str | None
    names: list
    n_computed: int = 0
    n_resumed: int = 0
    info: dict = field(default_factory=dict)

    def pareto(self, axis: int = 0, x: str = "transmissions", y: str = "steady_std"):
        """The Pareto-optimal rows (fewest transmissions, smallest steady std) of one axis.

        ``axis`` is 0 (drive) or 1 (sense): the rows are ranked on the columns ``x[axis]``
        and ``y[axis]`` (``transmissions[0]`` and ``steady_std[0]`` by default).
        """
        if isinstance(axis, bool) or axis not in (0, 1):
            raise ValidationError("axis", axis, "0 (drive) or 1 (sense), as the table's columns are indexed")
        return self.table[pareto_mask(self.table, f"{x}[{axis}]", f"{y}[{axis}]")]

    def plot_pareto(self, path=None, x: str = "transmissions", y: str = "steady_std", *, ax=None):
        """:func:`plot_pareto` of this sweep (the front's points labelled by the grid names)."""
        return plot_pareto(self.table, path=path, x=x, y=y, label_by=self.names, ax=ax)

    def __repr__(self) -> str:
        ok = int((self.table["status"] == "ok").sum()) if "status" in self.table else 0
        return (f"SweepResult({len(self.table)} points over {', '.join(self.names)}; {ok} inside the funnel; "
                f"{self.n_computed} run, {self.n_resumed} resumed; path={self.path!r})")

    def _repr_html_(self) -> str:
        """The sweep's settings, its Pareto fronts and its first rows, for notebooks."""
        from .._repr import sweep_html

        return sweep_html(self)


def pareto_mask(table, x: str, y: str) -> np.ndarray:
    """Rows of ``table`` that no other row beats on both ``x`` and ``y`` (both minimised).

    Rows whose ``status`` is not ``"ok"`` (they left the funnel) or whose values are not
    finite are never on the front.
    """
    xs = np.asarray(table[x], float)
    ys = np.asarray(table[y], float)
    ok = np.isfinite(xs) & np.isfinite(ys)
    if "status" in table:
        ok &= np.asarray(table["status"] == "ok")
    mask = np.zeros(len(xs), bool)
    for i in np.nonzero(ok)[0]:
        dominated = ok & (xs <= xs[i]) & (ys <= ys[i]) & ((xs < xs[i]) | (ys < ys[i]))
        mask[i] = not dominated.any()
    return mask


def plot_pareto(table, path=None, x: str = "transmissions", y: str = "steady_std", label_by=None, *, ax=None):
    """The trade-off of a sweep: ``x`` against ``y`` per axis, the Pareto front drawn.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep table (``SweepResult.table``).
    path : str, optional
        Write the figure there (PNG, atomically); refuses nothing: the caller chooses the path.
    x, y : str
        Metric names without the axis index (``transmissions``, ``steady_std``, ``steady_max`` ...).
    label_by : list of str, optional
        Grid names used to label the front's points.
    ax : array of 2 matplotlib.axes.Axes, optional
        Draw on these (drive, sense); default a new figure (as :mod:`memsgyro_ctrl.plotting` makes them).

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes, shape (1, 2)
    """
    from .. import plotting

    axes, made = plotting._axes_grid(ax, 1, 2, width=10.0, row_height=4.0)
    with plotting._style():
        _draw_pareto(axes[0], table, x, y, label_by)
        fig = axes[0, 0].figure
        if made:
            fig.suptitle("Quantizer trade-off: data size against steady-state accuracy")
        if path is not None:
            from .._io import atomic_savefig

            atomic_savefig(fig, path, dpi=130)
    return axes


def _draw_pareto(axes, table, x, y, label_by):
    ok = np.asarray(table["status"] == "ok")
    for k, ax in enumerate(axes):
        cx, cy = f"{x}[{k}]", f"{y}[{k}]"
        xs, ys = np.asarray(table[cx], float), np.asarray(table[cy], float)
        ax.scatter(xs[ok], ys[ok], s=18, color="0.6", label="inside the funnel")
        fin = ~ok & np.isfinite(xs) & np.isfinite(ys)
        if fin.any():
            ax.scatter(xs[fin], ys[fin], s=24, marker="x", color="tab:red", label="left the funnel")
        m = pareto_mask(table, cx, cy)
        order = np.argsort(xs[m])
        ax.plot(xs[m][order], ys[m][order], "o-", color="tab:blue", label="Pareto front")
        if label_by:
            for i in np.nonzero(m)[0]:
                txt = ", ".join(f"{nm}={_short(table[nm].iloc[i])}" for nm in label_by)
                ax.annotate(txt, (xs[i], ys[i]), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(f"{cx} ({'drive' if k == 0 else 'sense'} axis)")
        ax.set_ylabel(f"{cy} of e_p")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)


def _short(v):
    if isinstance(v, list) and len(v) == 2 and v[0] == v[1]:
        v = v[0]
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# ----------------------------------------------------------------------------- sweep
def sweep(cfg: Config, grid, out=None, *, T: float = 1.0, dt: float = 1e-4, mode: str = "sampled",
          controller: str = "ppc", estimator: str = "mlp", quantizer: str | None = "log", t_from: float | None = None,
          chunk_size: int = 16, client=None, retries: int = 3, resume: bool = False, overwrite: bool = False,
          progress: bool = True, callback=None, lanes: bool = False) -> SweepResult:
    """Run the closed loop over a grid of configurations and collect the figures of merit.

    Parameters
    ----------
    cfg : Config
        The base configuration; each point changes it with ``cfg.replace(**point)``.
    grid : dict or list of dict
        ``{"level_ratio": [0.8, 0.85, 0.9], "u_min": [0.1, 0.5]}`` (the cartesian product,
        in this order) or an explicit list of points. Names: ``Config.flat_names()``;
        per-axis values as pairs or a scalar for both axes.
    out : str or path, optional
        The CSV file to write the rows to as they come (a ``.meta.json`` file beside it
        records the settings). ``None`` keeps the results in memory only.
    T, dt, mode, controller, estimator, quantizer, t_from
        The run of every point (see :func:`memsgyro_ctrl.simulate_batch`; ``t_from`` defaults
        to ``min(0.5, T/2)``); the default mode is ``"sampled"``, the digital controller whose
        transmissions the paper counts.
    chunk_size : int
        Points per compiled batch call (and per task on a cluster).
    client : dask.distributed.Client, optional
        Run the chunks on this cluster. Rows are written by this process, each key once.
    retries : int
        ``client.submit(..., retries=retries)``: how often a chunk that raised is run again.
        (A chunk whose worker died is rescheduled by the scheduler itself.)
    resume : bool
        Continue the sweep in ``out``: the keys already there are not run again. The
        settings must be those of the file (its ``.meta.json``).
    overwrite : bool
        Replace an existing ``out`` (without it, an existing file is refused).
    progress : bool
        Show a tqdm progress bar.
    callback : callable, optional
        ``callback(n_done, n_total)`` after each chunk is written.
    lanes : bool
        Run each chunk in the lane-wise engine (see :func:`memsgyro_ctrl.simulate_batch`): 32 points
        at once with SIMD across them, the same figures to rounding, after a compile of about 40 s
        the first time on a machine. Worth it with chunks of 32 points or more (``chunk_size=256``).
        Not a setting of the file: a sweep resumed with the other engine goes on.

    Returns
    -------
    SweepResult
        ``.table`` (pandas, one row per point in grid order), ``.n_computed``, ``.n_resumed``.

    Raises
    ------
    ValidationError
        Unknown names, invalid values (the point is named), or a file from a different sweep.
    FileExistsError
        ``out`` exists and neither ``resume`` nor ``overwrite`` was given.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> res = mg.sweep(mg.presets.paper(), {"level_ratio": [0.8, 0.9]}, T=0.05, t_from=0.02, progress=False)
    >>> list(res.table["status"])
    ['ok', 'ok']
    """
    from tqdm.auto import tqdm

    if not isinstance(cfg, Config):
        raise ValidationError("cfg", type(cfg).__name__, "a memsgyro_ctrl.Config (e.g. mg.presets.paper())")
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ValidationError("chunk_size", chunk_size, "a whole number >= 1")
    if isinstance(retries, bool) or not isinstance(retries, (int, np.integer)) or retries < 0:
        raise ValidationError("retries", retries, "a whole number >= 0")
    if not isinstance(lanes, (bool, np.bool_)):
        raise ValidationError("lanes", lanes, "True or False")
    if resume and overwrite:
        raise ValidationError("overwrite", overwrite, "False with resume=True (resume continues, overwrite replaces)")
    if resume and out is None:
        raise ValidationError("out", out, "the path of the sweep file to resume")
    if quantizer == "none":
        quantizer = None
    points = grid_points(grid)
    names = list(points[0])
    cfgs = _configs(cfg, points)
    settings = {"T": T, "dt": dt, "mode": mode, "controller": controller, "estimator": estimator,
                "quantizer": quantizer, "t_from": t_from}
    _check_settings(settings)  # before anything is written
    keys = [point_key(p) for p in points]
    by_key = dict(zip(keys, points))
    cfg_by_key = dict(zip(keys, cfgs))
    columns = _columns(names)
    blocks_given = [v for v in (controller, estimator, quantizer) if isinstance(v, ct.NonlinearIOSystem)]
    if blocks_given and client is not None:
        raise ValidationError("client", client, "None with a block of one's own in the loop",
                              hint="A cluster's workers receive plain data; run the sweep in this process.")
    meta = {"format": META_FORMAT, "base_config": cfg.to_dict(), "names": names,
            "settings": {k: _setting_record(v) for k, v in settings.items()}, "points": points}

    with contextlib.ExitStack() as lock:
        path = None
        if out is not None:
            path = os.fspath(out)
            if os.path.isdir(path):
                raise ValidationError("out", path, "the path of a CSV file (this is a directory)")
            _io.check_writable(os.path.dirname(os.path.abspath(path)), "out")
            os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            lock.enter_context(_io.output_lock(_lock_path(path), path))  # held until the table is read back
        done: dict[str, dict] = {}
        if path is not None:
            exists = _has_rows(path)  # a file with a header and no rows holds nothing to keep
            if exists and not (resume or overwrite):
                raise FileExistsError(f"{path} exists; pass resume=True to continue that sweep or overwrite=True to "
                                      "replace it.")
            if resume and exists:
                _check_meta(path, meta)
                done = _read_done(path, columns, names)
                unknown = set(done) - set(keys)
                if unknown:
                    raise ValidationError("grid", f"{len(unknown)} rows of {path} are not points of this grid",
                                          "the grid of the sweep that wrote the file (or a superset of it)")
            else:
                # the header first, then the settings: a failure between leaves a header without
                # rows and the old settings, which a resume with the old settings simply fills in
                buf = io.StringIO()
                csv.writer(buf).writerow(columns)
                _io.atomic_write_text(path, buf.getvalue())
                _io.atomic_write_text(_meta_path(path), json.dumps(meta, indent=1))
        n_resumed = len(done)
        pending = [k for k in keys if k not in done]
        # chunks never mix n_nodes or the blocks a configuration adds (a batch runs one structure)
        from ..closed_loop import loop_structure

        def structure(k):
            return cfg_by_key[k].estimator.n_nodes, repr(loop_structure(cfg_by_key[k]))

        pending.sort(key=structure)
        chunks, cur = [], []
        for k in pending:
            if cur and (len(cur) == chunk_size or structure(cur[0]) != structure(k)):
                chunks.append(cur)
                cur = []
            cur.append(k)
        if cur:
            chunks.append(cur)

        def payload(chunk):
            return {"keys": chunk, "configs": [cfg_by_key[k].to_dict() for k in chunk],
                    "settings": {**settings, "parallel": client is None, "lanes": bool(lanes)}}

        mem_rows: dict[str, dict] = {}
        written: set[str] = set(done)
        bar = tqdm(total=len(keys), initial=n_resumed, desc="sweep", unit="pt", disable=not progress)
        with contextlib.ExitStack() as stack:
            stack.callback(bar.close)
            f = stack.enter_context(open(path, "a", newline="")) if path is not None else None
            writer = csv.writer(f) if f is not None else None

            def accept(rows):
                fresh = [(k, r) for k, r in rows if k not in written]
                for k, r in fresh:
                    written.add(k)
                    mem_rows[k] = r
                if f is not None and fresh:
                    _write_rows(f, writer, names, by_key, fresh)
                bar.update(len(fresh))
                if callback is not None:
                    callback(len(written), len(keys))

            if client is None:
                for chunk in chunks:
                    accept(run_chunk(payload(chunk)))
            else:
                from distributed import as_completed

                futures = [client.submit(run_chunk, payload(c), retries=int(retries), pure=False) for c in chunks]
                for fut in as_completed(futures):
                    accept(fut.result())

        missing = [k for k in keys if k not in written]
        if missing:  # cannot happen unless a chunk returned fewer rows than points
            raise RuntimeError(f"the sweep finished with {len(missing)} points without a result (first: {by_key[missing[0]]}).")
        table = _assemble(path, names, keys, by_key, mem_rows)
        return SweepResult(table=table, path=path, names=names, n_computed=len(mem_rows), n_resumed=n_resumed,
                           info={"settings": settings, "chunks": len(chunks), "points": len(keys),
                                 "lanes": bool(lanes)})


def _check_settings(s: dict) -> None:
    """Validate the run settings (the checks simulate_batch makes), normalising ``s`` in place."""
    from ..closed_loop import _check_structure
    from ..simulate import _check_positive, _steps

    if s["mode"] not in ("continuous", "sampled"):
        raise ValidationError("mode", s["mode"], "one of ['continuous', 'sampled']")
    _check_structure(s["controller"], s["estimator"], s["quantizer"])
    T = s["T"] = _check_positive("T", s["T"])
    dt = s["dt"] = _check_positive("dt", s["dt"])
    _steps(T, dt)
    if s["t_from"] is None:
        s["t_from"] = min(0.5, T / 2)
    tf = s["t_from"]
    if isinstance(tf, (bool, np.bool_)) or not isinstance(tf, (int, float, np.integer, np.floating)):
        raise ValidationError("t_from", tf, f"a number in [0, T = {T:g}]")
    s["t_from"] = float(tf)
    if not (0.0 <= s["t_from"] <= T):
        raise ValidationError("t_from", s["t_from"], f"a number in [0, T = {T:g}]")


def _check_meta(path: str, meta: dict) -> None:
    mp = _meta_path(path)
    if not os.path.exists(mp):
        raise ValidationError("out", path, f"a sweep file with its settings beside it ({mp} is missing)")
    try:
        with open(mp, encoding="utf-8") as f:
            old = json.load(f)
    except (OSError, ValueError) as exc:
        raise ValidationError("out", path, f"a sweep file whose settings file {mp} can be read",
                              hint=f"Reading it fails ({exc}); pass overwrite=True (--force) to start again.") from None
    if not isinstance(old, dict):
        raise ValidationError("out", path, f"a sweep file whose settings file {mp} is a JSON object")
    if old.get("format") in _OLD_FORMATS:
        raise ValidationError(
            "resume", True, f"used on a sweep file of the current format ({META_FORMAT})",
            hint=f"{path} was written by an earlier version whose per-axis columns are 1-based (steady_std_1, "
                 "steady_std_2); the table now names them steady_std[0], steady_std[1]. Run the sweep again "
                 "with overwrite=True (or into a new file).",
        )
    for k in ("format", "names", "settings", "base_config"):
        if old.get(k) != json.loads(json.dumps(meta[k])):
            raise ValidationError(
                "resume", True, f"used with the same {k} as the sweep that wrote {path}",
                hint=f"The file has {k} = {old.get(k)!r}; this call has {meta[k]!r}.",
            )


def _assemble(path, names, keys, by_key, mem_rows):
    import pandas as pd

    if path is not None:
        df = _load_table(path, names)
        df = df.drop_duplicates("key").set_index("key").loc[keys].reset_index()
        return df
    rows = [{"key": k, **by_key[k], **mem_rows[k]} for k in keys]
    return pd.DataFrame(rows, columns=_columns(names))
