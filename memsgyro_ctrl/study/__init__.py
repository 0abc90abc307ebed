"""The paper's Section V study, reproduced and checked (``memsgyro reproduce``).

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

import json
import os
import sys
import time

from .. import _io
from ..errors import ValidationError
from .report import FIGURES, TABLES, claims, make_figures, make_tables, render_report
from .runs import FULL, QUICK, Study, StudySettings, run_study, study_steps

__all__ = [
    "FIGURES",
    "FULL",
    "MANIFEST",
    "QUICK",
    "TABLES",
    "Study",
    "StudySettings",
    "claims",
    "make_tables",
    "reproduce",
    "run_study",
]

MANIFEST = "manifest.json"


def _check_out(out, force: bool) -> tuple[str, list[str]]:
    if out is None or str(out) == "":
        raise ValidationError("out", out, "a directory path")
    out = os.path.abspath(os.fspath(out))
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValidationError("out", out, "a directory (this path is a file)", hint="Choose another --out.")
    _io.check_writable(out, "out")  # before the work, not after it
    _io.recover_directory(out)  # what a killed run left beside out: stale staging, a half-done swap
    existing = _io.listing(out)
    if existing and not force:
        shown = ", ".join(existing[:5]) + (" ..." if len(existing) > 5 else "")
        raise ValidationError(
            "out", out, "a new or empty directory",
            hint=f"It holds {len(existing)} file(s) ({shown}). Nothing was written. Pass --force (force=True) to "
                 "replace the study's files in it, or choose another directory.")
    return out, existing


def _previous_manifest(out: str) -> set[str]:
    p = os.path.join(out, MANIFEST)
    try:
        with open(p, encoding="utf-8") as fh:
            return set(json.load(fh).get("files", {}))
    except (OSError, ValueError, AttributeError):
        return set()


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
    from tqdm.auto import tqdm

    log = log or print
    settings = settings or (QUICK if quick else FULL)
    if not isinstance(settings, StudySettings):
        raise ValidationError("settings", type(settings).__name__, "a StudySettings")
    out, existing = _check_out(out, force)
    command = command or f"memsgyro reproduce --out {out}{' --quick' if settings is QUICK else ''}"
    t_start = time.perf_counter()
    n_steps = len(study_steps(settings)) + len(settings.node_counts) + len(FIGURES) + 2
    bar = tqdm(total=n_steps, desc="memsgyro reproduce", unit="step", file=sys.stderr, disable=not progress,
               leave=True, dynamic_ncols=True)

    def tick(desc):
        bar.set_postfix_str(desc[:48], refresh=False)
        bar.update(1)

    try:
        with _io.staging_directory(out) as stage:
            study = run_study(settings, progress=tick)
            for sub in ("figures", "tables", "runs"):
                os.makedirs(os.path.join(stage, sub))
            tabs = make_tables(study)
            from .tables import to_markdown

            for stem, df in tabs.items():
                df.to_csv(os.path.join(stage, "tables", f"{stem}.csv"), index=False)
                with open(os.path.join(stage, "tables", f"{stem}.md"), "w", encoding="utf-8") as fh:
                    fh.write(f"# {TABLES[stem]}\n\n{to_markdown(df)}\n")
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
            files = {f: os.path.getsize(os.path.join(stage, f)) for f in _io.listing(stage)}
            manifest = {"format": "memsgyro_ctrl.study/1", "settings": {k: getattr(settings, k) for k in (
                "T", "dt", "t_steady", "node_counts", "main_mode", "timing_iters", "timing_repeats", "name")},
                "command": command, "files": files | {MANIFEST: 0}, "claims": claim_list, "elapsed_s": elapsed}
            with open(os.path.join(stage, MANIFEST), "w", encoding="utf-8") as fh:
                json.dump(manifest, fh, indent=1, default=str)
            bar.close()
            # -- move into place: one rename, or an all-or-nothing swap with --force
            previous = _previous_manifest(out) if existing else set()
            new_files = set(_io.listing(stage))
            moved = _io.publish_directory(stage, out, remove=previous - new_files)
            replaced, removed, kept = moved["replaced"], moved["removed"], moved["kept"]
    finally:
        bar.close()
    elapsed["total_s"] = time.perf_counter() - t_start
    if replaced:
        log(f"replaced {len(replaced)} file(s) of the same name already in {out}"
            f" (e.g. {', '.join(replaced[:3])}{' ...' if len(replaced) > 3 else ''})")
    if removed:
        log(f"removed {len(removed)} file(s) of the earlier study that this one does not write: {', '.join(removed)}")
    if kept:
        log(f"left {len(kept)} file(s) that are not the study's untouched: {', '.join(kept[:10])}"
            f"{' ...' if len(kept) > 10 else ''}")
    log(f"wrote {len(new_files)} files into {out} in {elapsed['total_s']:.1f} s:")
    log(f"  report    {os.path.join(out, 'report.md')}")
    log(f"  figures   {os.path.join(out, 'figures')}  ({len(FIGURES)} figures, PNG and SVG)")
    log(f"  tables    {os.path.join(out, 'tables')}  ({len(TABLES)} tables, CSV and Markdown)")
    log(f"  runs      {os.path.join(out, 'runs')}  ({len(study.runs)} runs, .npz)")
    for c in claim_list:
        log(f"  claim: {c['claim']} -> {c['verdict']}")
    return {"out": out, "report": os.path.join(out, "report.md"), "files": sorted(new_files), "replaced": replaced,
            "removed": removed, "kept": kept, "claims": claim_list, "elapsed": elapsed}
