"""What the studies (``memsgyro reproduce``, ``memsgyro rate``) share about their output directory.

A study checks its ``--out`` before any work, writes everything into a staging directory beside
it, and publishes it all or nothing (:func:`memsgyro_ctrl._io.publish_directory`); it shows a
progress bar, writes its tables as CSV and Markdown and a ``manifest.json``, and reports what it
wrote. Its claims are dicts ``{claim, verdict, evidence}`` shown as one table in its report.
"""

from __future__ import annotations

import json
import os
import sys

from .. import _io
from ..errors import ValidationError

__all__ = ["MANIFEST", "check_out", "claims_markdown", "log_outcome", "previous_manifest", "progress_bar", "publish",
           "write_manifest", "write_tables"]

MANIFEST = "manifest.json"


def check_out(out, force: bool) -> tuple[str, list[str]]:
    """``out`` as an absolute path and the files already in it; refused before the work when it
    cannot be written, is a file, or is not empty without ``force``."""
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


def previous_manifest(out: str) -> set[str]:
    """The files an earlier study listed in ``out``'s manifest (empty if there is none)."""
    p = os.path.join(out, MANIFEST)
    try:
        with open(p, encoding="utf-8") as fh:
            return set(json.load(fh).get("files", {}))
    except (OSError, ValueError, AttributeError):
        return set()


def progress_bar(total: int, desc: str, enabled: bool):
    """A tqdm bar on stderr and ``tick(description)``, which advances it by one step."""
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", file=sys.stderr, disable=not enabled, leave=True,
               dynamic_ncols=True)

    def tick(what):
        bar.set_postfix_str(what[:48], refresh=False)
        bar.update(1)

    return bar, tick


def write_tables(table_dir: str, tabs: dict, titles: dict) -> None:
    """Each table as ``<stem>.csv`` and ``<stem>.md`` (a title and the Markdown table)."""
    from .tables import to_markdown

    for stem, df in tabs.items():
        df.to_csv(os.path.join(table_dir, f"{stem}.csv"), index=False)
        with open(os.path.join(table_dir, f"{stem}.md"), "w", encoding="utf-8") as fh:
            fh.write(f"# {titles[stem]}\n\n{to_markdown(df)}\n")


def write_manifest(stage: str, fmt: str, settings: dict, command: str, claims: list, elapsed: dict) -> dict:
    """``manifest.json`` in ``stage``: every file with its size, the settings, the claims; returns it."""
    files = {f: os.path.getsize(os.path.join(stage, f)) for f in _io.listing(stage)}
    manifest = {"format": fmt, "settings": settings, "command": command, "files": files | {MANIFEST: 0},
                "claims": claims, "elapsed_s": elapsed}
    with open(os.path.join(stage, MANIFEST), "w", encoding="utf-8") as fh:
        json.dump(manifest, fh, indent=1, default=str)
    return manifest


def publish(stage: str, out: str, existing: list) -> tuple[dict, set]:
    """Move the staged study into ``out`` (one rename, or the all-or-nothing swap with ``--force``);
    the files of an earlier study that this one does not write are removed."""
    previous = previous_manifest(out) if existing else set()
    new_files = set(_io.listing(stage))
    moved = _io.publish_directory(stage, out, remove=previous - new_files)
    return moved, new_files


def log_outcome(log, out: str, moved: dict, new_files: set, total_s: float, lines: list, claims: list) -> None:
    """Report what was replaced, removed, kept and written, then each claim's verdict."""
    replaced, removed, kept = moved["replaced"], moved["removed"], moved["kept"]
    if replaced:
        log(f"replaced {len(replaced)} file(s) of the same name already in {out}"
            f" (e.g. {', '.join(replaced[:3])}{' ...' if len(replaced) > 3 else ''})")
    if removed:
        log(f"removed {len(removed)} file(s) of the earlier study that this one does not write: {', '.join(removed)}")
    if kept:
        log(f"left {len(kept)} file(s) that are not the study's untouched: {', '.join(kept[:10])}"
            f"{' ...' if len(kept) > 10 else ''}")
    log(f"wrote {len(new_files)} files into {out} in {total_s:.1f} s:")
    for line in lines:
        log(f"  {line}")
    for c in claims:
        log(f"  claim: {c['claim']} -> {c['verdict']}")


def claims_markdown(claim_list: list, header: str = "| claim | our run | numbers |") -> str:
    """The claims as one Markdown table: the claim, its verdict in bold, the numbers behind it."""
    rows = [header, "| --- | --- | --- |"]
    rows += [f"| {c['claim']} | **{c['verdict']}** | {c['evidence']} |" for c in claim_list]
    return "\n".join(rows)
