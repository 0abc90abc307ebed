"""The `memsgyro simulate` command and the package entry point."""

import subprocess
import sys

import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.cli import main


def test_simulate_prints_metrics(capsys):
    assert main(["simulate", "--T", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "transmissions" in out and "steady_std" in out and "complete" in out


def test_simulate_reports_the_violation(capsys):
    assert main(["simulate", "--preset", "paper_as_printed", "--T", "0.1"]) == 1
    err = capsys.readouterr().err
    assert "left the prescribed funnel" in err and "axis 1 (sense)" in err


def test_simulate_save_refuses_to_overwrite(tmp_path, capsys):
    p = tmp_path / "r.npz"
    assert main(["simulate", "--T", "0.01", "--save", str(p)]) == 0
    before = p.read_bytes()
    capsys.readouterr()
    assert main(["simulate", "--T", "0.01", "--save", str(p)]) == 2  # refused before the run
    captured = capsys.readouterr()
    assert "--save" in captured.err and "--force" in captured.err and "Nothing was run" in captured.err
    assert "complete" not in captured.out and p.read_bytes() == before
    assert main(["simulate", "--T", "0.02", "--save", str(p), "--force"]) == 0
    assert mg.SimulationResult.load(p).n == 201


@pytest.mark.slow
def test_python_dash_m_entry_point():
    out = subprocess.run([sys.executable, "-m", "memsgyro_ctrl", "--help"], capture_output=True, text=True, check=True)
    assert "simulate" in out.stdout


def test_a_broken_subcommand_module_does_not_break_the_others(monkeypatch, capsys):
    from memsgyro_ctrl import cli

    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", ("memsgyro_ctrl.no_such_part",) + cli.SUBCOMMAND_MODULES)
    assert cli.main(["simulate", "--T", "0.01"]) == 0
    assert "memsgyro_ctrl.no_such_part are unavailable" in capsys.readouterr().err


def test_simulate_bad_arguments_exit_2_with_the_message(capsys):
    assert main(["simulate", "--T", "0.10005"]) == 2
    assert "T: must be a whole multiple of dt" in capsys.readouterr().err
    assert main(["simulate", "--engine", "control", "--mode", "sampled", "--T", "0.001"]) == 2
    assert "mode: must be 'continuous' with engine='control'" in capsys.readouterr().err


def test_simulate_control_engine_smooth(capsys):
    assert main(["simulate", "--engine", "control", "--quantizer", "none", "--T", "0.002"]) == 0
    assert "engine=control" in capsys.readouterr().out
