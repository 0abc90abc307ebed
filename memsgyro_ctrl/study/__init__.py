"""The paper's Section V study, reproduced and checked (``memsgyro reproduce``); the rate study
(``memsgyro rate``, :mod:`memsgyro_ctrl.study.rate`).

:func:`reproduce` runs every simulation of the study on the runnable preset with the fast
engine (:func:`run_study`), draws Figs 3-7 and the audit figure, builds Tables 2 and 3, the
Fig. 7 table and the parameter audit, checks each of the paper's claims against the numbers,
and writes it all into one directory with a one-page ``report.md``::

    DIR/report.md          the report: every figure and table, each claim with its verdict
    DIR/figures/*.png|svg  the figures
    DIR/tables/*.csv|md    the tables
    DIR/runs/*.npz         every run (SimulationResult.save)
    DIR/manifest.json      what was written, with sizes

Examples
--------
>>> import memsgyro_ctrl as mg
>>> s = mg.study.QUICK
>>> (s.T, s.node_counts)
(0.3, (5, 10, 20))
"""

from __future__ import annotations

import os
import time

from .. import _io
from ..errors import ValidationError
from ._output import MANIFEST, check_out, log_outcome, progress_bar, publish, write_manifest, write_tables
from .rate import RATE_FULL, RATE_QUICK, RateSettings, RateStudy, rate_study, run_rate_study
from .report import FIGURES, TABLES, claims, make_figures, make_tables, render_report
from .runs import FULL, QUICK, Study, StudySettings, run_study, study_steps

__all__ = [
    "FIGURES",
    "FULL",
    "MANIFEST",
    "QUICK",
    "RATE_FULL",
    "RATE_QUICK",
    "TABLES",
    "RateSettings",
    "RateStudy",
    "Study",
    "StudySettings",
    "claims",
    "make_tables",
    "rate_study",
    "reproduce",
    "run_rate_study",
    "run_study",
]


def reproduce(out, quick: bool = False, force: bool = False, progress: bool = True, settings: StudySettings | None = None,
              command: str | None = None, log=None) -> dict:
    """Run the study and write its figures, tables, runs and ``report.md`` into ``out``.

    Everything is first written into a staging directory next to ``out``
    (``.NAME.staging-PID-*``) and moved into place only when the whole study has succeeded,
    so a failed run leaves ``out`` as it was:

    - when ``out`` does not exist (or is empty) the staging directory becomes ``out`` in one
      rename: ``out`` is either absent or complete;
    - with ``force`` into a non-empty ``out``, the new directory is completed first (the
      files this study keeps from ``out`` are linked into it), then ``out`` is renamed aside
      and the new one renamed into place. ``out`` holds the old study or the new one, never a
      mix; if the second rename fails the first is undone, and a run killed between the two
      leaves the old directory as ``.NAME.old-PID-*``, which the next run renames back.

    Staging directories left by a killed run are removed by the next run. Whether ``out``
    can be written is checked before any simulation is run.

    Parameters
    ----------
    out : str or path
        Output directory. It must be new or empty unless ``force``.
    quick : bool
        Use :data:`QUICK` (0.3 s runs, three node counts) instead of :data:`FULL`.
    force : bool
        Write into a non-empty ``out``: files of the same name are replaced, files of an
        earlier study (listed in its ``manifest.json``) that this study does not write are
        removed, any other file is kept unchanged; each group is reported. The replacement
        is all or nothing (see above).
    progress : bool
        Show a progress bar (tqdm, on stderr).
    settings : StudySettings, optional
        Overrides ``quick``.
    command : str, optional
        The command line recorded in the report.
    log : callable, optional
        Receives the lines reporting what was written (default: print to stdout).

    Returns
    -------
    dict
        ``{"out", "report", "files", "replaced", "removed", "kept", "claims", "elapsed"}``.

    Raises
    ------
    ValidationError
        ``out`` is a file, or a non-empty directory without ``force``.
    """
    log = log or print
    settings = settings or (QUICK if quick else FULL)
    if not isinstance(settings, StudySettings):
        raise ValidationError("settings", type(settings).__name__, "a StudySettings")
    out, existing = check_out(out, force)
    command = command or f"memsgyro reproduce --out {out}{' --quick' if settings is QUICK else ''}"
    t_start = time.perf_counter()
    n_steps = len(study_steps(settings)) + len(settings.node_counts) + len(FIGURES) + 2
    bar, tick = progress_bar(n_steps, "memsgyro reproduce", progress)
    try:
        with _io.staging_directory(out) as stage:
            study = run_study(settings, progress=tick)
            for sub in ("figures", "tables", "runs"):
                os.makedirs(os.path.join(stage, sub))
            tabs = make_tables(study)
            write_tables(os.path.join(stage, "tables"), tabs, TABLES)
            tick("tables")
            t0 = time.perf_counter()
            make_figures(study, os.path.join(stage, "figures"), progress=tick)
            t_fig = time.perf_counter() - t0
            t0 = time.perf_counter()
            for name, res in study.runs.items():
                res.save(os.path.join(stage, "runs", f"{name}.npz"))
            t_runs = time.perf_counter() - t0
            tick("raw runs")
            claim_list = claims(study, tabs)
            elapsed = dict(study.wall_times, figures_s=t_fig, runs_files_s=t_runs,
                           total_s=time.perf_counter() - t_start)
            with open(os.path.join(stage, "report.md"), "w", encoding="utf-8") as fh:
                fh.write(render_report(study, tabs, claim_list, command, elapsed))
            write_manifest(stage, "memsgyro_ctrl.study/1", {k: getattr(settings, k) for k in (
                "T", "dt", "t_steady", "node_counts", "main_mode", "timing_iters", "timing_repeats", "name")},
                command, claim_list, elapsed)
            bar.close()
            # -- move into place: one rename, or an all-or-nothing swap with --force
            moved, new_files = publish(stage, out, existing)
    finally:
        bar.close()
    elapsed["total_s"] = time.perf_counter() - t_start
    log_outcome(log, out, moved, new_files, elapsed["total_s"], [
        f"report    {os.path.join(out, 'report.md')}",
        f"figures   {os.path.join(out, 'figures')}  ({len(FIGURES)} figures, PNG and SVG)",
        f"tables    {os.path.join(out, 'tables')}  ({len(TABLES)} tables, CSV and Markdown)",
        f"runs      {os.path.join(out, 'runs')}  ({len(study.runs)} runs, .npz)"], claim_list)
    replaced, removed, kept = moved["replaced"], moved["removed"], moved["kept"]
    return {"out": out, "report": os.path.join(out, "report.md"), "files": sorted(new_files), "replaced": replaced,
            "removed": removed, "kept": kept, "claims": claim_list, "elapsed": elapsed}
