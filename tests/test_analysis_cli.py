"""``memsgyro analyze``: registered, writes its figures and tables, refuses to overwrite."""

import argparse
import csv
import os
import pathlib
import re

import pytest

from memsgyro_ctrl import cli
from memsgyro_ctrl.analysis.cli import add_parser
from memsgyro_ctrl.analysis.report import FIGURES


def _main(argv):
    # the analyze subcommand alone (the other subcommands are not under test here)
    parser = argparse.ArgumentParser(prog="memsgyro")
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_analyze_is_registered():
    assert "memsgyro_ctrl.analysis.cli" in cli.SUBCOMMAND_MODULES
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["analyze", "--out", "x"])
    assert callable(args.func) and args.points == 24 and not args.quick


@pytest.fixture(scope="module")
def outdir(tmp_path_factory):
    out = tmp_path_factory.mktemp("analyze")
    assert _main(["analyze", "--out", str(out), "--points", "2", "--quick", "--scan-points", "40"]) == 0
    return out


@pytest.mark.slow
def test_analyze_writes_figures_and_tables(outdir):
    for name in FIGURES + ("analysis_summary.md", "resonances.csv", "frozen_margins.csv", "floquet.csv",
                           "describing_function.csv"):
        assert (outdir / name).stat().st_size > 0, name
    rows = list(csv.DictReader((outdir / "frozen_margins.csv").read_text().splitlines()))
    assert len(rows) == 2 and {"t", "pm1_deg", "pm2_deg", "S_peak_db", "circle_margin"} <= set(rows[0])
    fq = list(csv.DictReader((outdir / "floquet.csv").read_text().splitlines()))
    assert float(fq[0]["abs"]) < 1.0  # the orbit is stable
    md = (outdir / "analysis_summary.md").read_text()
    assert "Floquet" in md and "sqrt eig K" in md and not re.search(r"\bnan\b", md.lower())
    sc = list(csv.DictReader((outdir / "frozen_scan.csv").read_text().splitlines()))
    assert len(sc) == 40 and {"t", "max_re_pole", "stable", "S_peak_db", "dm", "circle_margin"} <= set(sc[0])
    # the summary states the scan, that frozen time is a heuristic, and the Floquet result beside it
    assert "Dense frozen-time scan (40 points" in md and "only a heuristic" in md and "decay rate" in md
    assert "disk margin, both loops at once" in md


def test_analyze_rejects_a_scan_of_one_point(tmp_path, capsys):
    from memsgyro_ctrl.cli import main

    assert main(["analyze", "--out", str(tmp_path / "x"), "--scan-points", "1"]) == 2
    err = capsys.readouterr().err
    assert "--scan-points" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_analyze_refuses_to_overwrite(outdir, capsys):
    assert _main(["analyze", "--out", str(outdir), "--points", "1", "--quick"]) == 2
    assert "--force" in capsys.readouterr().err


def test_analyze_refuses_a_non_empty_directory_and_keeps_the_users_file(tmp_path, capsys):
    (tmp_path / "floquet.csv").write_text("mine")
    assert _main(["analyze", "--out", str(tmp_path), "--points", "1", "--quick"]) == 2
    assert "--out" in capsys.readouterr().err
    assert (tmp_path / "floquet.csv").read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == [
        "floquet.csv"]


def test_a_failed_analysis_leaves_nothing_behind(tmp_path, monkeypatch):
    from memsgyro_ctrl.analysis import report

    def fail(*a, **k):
        raise RuntimeError("injected failure after the first figure")

    monkeypatch.setattr(report, "frozen_linearization", fail)
    out = tmp_path / "a"
    with pytest.raises(RuntimeError, match="injected"):
        report.analyze(out=out, n_points=1, quick=True)
    assert not out.exists() and os.listdir(tmp_path) == []  # no plant_bode.png, no staging left


def test_forced_analysis_replaces_its_files_and_keeps_others(outdir, tmp_path, monkeypatch):
    import shutil

    from memsgyro_ctrl.analysis import report

    out = tmp_path / "b"
    shutil.copytree(outdir, out)
    (out / "notes.txt").write_text("mine")

    def fresh(stage, out_, *a, **k):  # the analysis itself is tested above: here only its files
        for name in report.OUTPUTS:
            if name != "limit_cycles.csv":  # a table with no rows this time is not written
                (pathlib.Path(stage) / name).write_text("new " + name)
        return {"files": []}

    monkeypatch.setattr(report, "_analyze_into", fresh)
    report.analyze(out=out, overwrite=True)
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "floquet.csv").read_text() == "new floquet.csv"
    assert not (out / "limit_cycles.csv").exists()  # the earlier analysis's table does not linger
    with pytest.raises(FileExistsError, match="overwrite=True"):
        report.analyze(out=out, overwrite=False)
