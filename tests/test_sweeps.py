"""Sweeps: every point once, written as it comes, resumable, on a dask cluster too."""

import csv
import doctest
import json
import os
import pathlib
import shutil
import signal
import sys

import numpy as np
import pandas as pd
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.batch import METRIC_COLUMNS
from memsgyro_ctrl.cli import main
from memsgyro_ctrl.sweeps import grid_points, pareto_mask, point_key

T, T_FROM = 0.05, 0.025
GRID = {"level_ratio": [0.8, 0.85, 0.9], "u_min": [0.2, 0.5]}


def _keys_in_file(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return [r[0] for r in rows[1:]]


def _metric_values(table):
    return table.set_index("key")[[c for c in METRIC_COLUMNS if c not in ("status", "violation_where")]]


@pytest.fixture(scope="module")
def reference(paper, tmp_path_factory):
    """The sweep run in one go, in this process."""
    path = tmp_path_factory.mktemp("ref") / "ref.csv"
    return mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, chunk_size=2, progress=False)


def test_every_point_is_written_once_in_grid_order(reference):
    keys = [point_key(p) for p in grid_points(GRID)]
    assert _keys_in_file(reference.path) == keys  # local chunks arrive in order
    assert list(reference.table["key"]) == keys
    assert reference.n_computed == 6 and reference.n_resumed == 0
    assert list(reference.table["level_ratio"]) == [0.8, 0.8, 0.85, 0.85, 0.9, 0.9]


def test_sweep_rows_equal_a_batch_of_the_same_configurations(paper, reference):
    cfgs = [paper.replace(**p) for p in grid_points(GRID)]
    direct = mg.simulate_batch(cfgs, T=T, dt=1e-4, mode="sampled", record="metrics", t_from=T_FROM).metrics
    for col in ("transmissions[0]", "transmissions[1]", "steady_std[0]", "steady_max[1]", "funnel_margin[0]"):
        np.testing.assert_allclose(reference.table[col].to_numpy(float), direct[col].to_numpy(float), rtol=1e-15)
    assert list(reference.table["status"]) == list(direct["status"])


def test_in_memory_sweep_equals_the_file(paper, reference):
    mem = mg.sweep(paper, GRID, None, T=T, t_from=T_FROM, chunk_size=4, progress=False)
    assert mem.path is None
    pd.testing.assert_frame_equal(_metric_values(mem.table), _metric_values(reference.table), check_dtype=False)


def test_an_interrupted_sweep_resumes_without_recomputing(paper, reference, tmp_path):
    path = tmp_path / "s.csv"

    def interrupt(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, chunk_size=2, progress=False, callback=interrupt)
    assert len(_keys_in_file(path)) == 2  # what was done is on disk
    res = mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, chunk_size=2, progress=False, resume=True)
    assert res.n_resumed == 2 and res.n_computed == 4
    keys = _keys_in_file(path)
    assert sorted(keys) == sorted(reference.table["key"]) and len(set(keys)) == len(keys)
    pd.testing.assert_frame_equal(_metric_values(res.table), _metric_values(reference.table), check_dtype=False)


def test_a_partly_written_last_line_is_cut_off_on_resume(paper, reference, tmp_path):
    path = str(tmp_path / "s.csv")
    with open(reference.path) as f:
        lines = f.read().splitlines(keepends=True)
    with open(path, "w") as f:
        f.writelines(lines[:4])  # header and three rows
        f.write(lines[4][: len(lines[4]) // 2])  # a crash in the middle of a write
    shutil.copy(reference.path + ".meta.json", path + ".meta.json")
    res = mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, chunk_size=2, progress=False, resume=True)
    assert res.n_resumed == 3 and res.n_computed == 3
    keys = _keys_in_file(path)
    assert len(keys) == 6 and len(set(keys)) == 6
    pd.testing.assert_frame_equal(_metric_values(res.table), _metric_values(reference.table), check_dtype=False)


def test_a_finished_sweep_resumes_to_nothing(paper, reference, tmp_path):
    path = str(tmp_path / "s.csv")
    shutil.copy(reference.path, path)
    shutil.copy(reference.path + ".meta.json", path + ".meta.json")
    res = mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, progress=False, resume=True)
    assert res.n_computed == 0 and res.n_resumed == 6


def test_existing_results_are_not_overwritten(paper, reference, tmp_path):
    path = str(tmp_path / "s.csv")
    shutil.copy(reference.path, path)
    with open(path) as f:
        before = f.read()
    with pytest.raises(FileExistsError, match="resume=True"):
        mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, progress=False)
    with open(path) as f:
        assert f.read() == before
    res = mg.sweep(paper, {"level_ratio": [0.8]}, path, T=T, t_from=T_FROM, progress=False, overwrite=True)
    assert len(_keys_in_file(res.path)) == 1


def test_resume_with_other_settings_is_refused(paper, reference, tmp_path):
    path = str(tmp_path / "s.csv")
    shutil.copy(reference.path, path)
    shutil.copy(reference.path + ".meta.json", path + ".meta.json")
    with pytest.raises(mg.ValidationError, match="settings"):
        mg.sweep(paper, GRID, path, T=2 * T, t_from=T_FROM, progress=False, resume=True)
    with pytest.raises(mg.ValidationError, match="names"):
        mg.sweep(paper, {"level_ratio": [0.8]}, path, T=T, t_from=T_FROM, progress=False, resume=True)


def test_point_keys_are_stable():
    assert point_key({"tau": (0.01, 0.01), "levels": None}) == point_key({"levels": None, "tau": [0.01, 0.01]})
    assert point_key({"u_min": 0.5}) != point_key({"u_min": 0.25})
    assert point_key({"levels": np.int64(100)}) == point_key({"levels": 100})
    assert len(point_key({"u_min": 0.5})) == 16


def test_grids_of_explicit_points_and_pairs(paper):
    pts = [{"tau": [0.005, 0.005], "levels": 100}, {"tau": [0.004, 0.006], "levels": None}]
    res = mg.sweep(paper, pts, T=T, t_from=T_FROM, progress=False)
    assert list(res.table["tau"]) == [[0.005, 0.005], [0.004, 0.006]]
    assert list(res.table["status"]) == ["ok", "ok"]


def test_points_with_different_n_nodes_run_in_separate_batches(paper):
    res = mg.sweep(paper, {"n_nodes": [5, 10]}, T=T, t_from=T_FROM, chunk_size=8, progress=False)
    assert list(res.table["n_nodes"]) == [5, 10] and res.info["chunks"] == 2


def test_points_that_add_blocks_run_in_separate_batches(paper):
    res = mg.sweep(paper, {"readout": [False, True]}, T=T, t_from=T_FROM, chunk_size=8, progress=False)
    assert list(res.table["readout"]) == [False, True] and res.info["chunks"] == 2
    assert list(res.table["status"]) == ["ok", "ok"]


@pytest.mark.parametrize("grid, match", [
    ({"lvl_ratio": [0.8]}, "configuration name"),
    ({"u_min": []}, "non-empty"),
    ({"u_min": 0.5}, "list of values"),
    ({"rho_0": [0.05]}, "grid point 0"),
    ({"u_min": [0.5, 0.5]}, "twice"),
    ([{"u_min": 0.5}, {"k1": 10.0}], "same names"),
    ("u_min", "dict"),
])
def test_bad_grids(paper, grid, match):
    with pytest.raises(mg.ValidationError, match=match):
        mg.sweep(paper, grid, T=T, progress=False)


def test_bad_settings_are_refused_before_anything_is_written(paper, tmp_path):
    path = tmp_path / "s.csv"
    with pytest.raises(mg.ValidationError, match="mode"):
        mg.sweep(paper, GRID, path, T=T, mode="exact", progress=False)
    with pytest.raises(mg.ValidationError, match="t_from"):
        mg.sweep(paper, GRID, path, T=T, t_from=1.0, progress=False)
    assert not path.exists()


def test_pareto_mask():
    table = pd.DataFrame({"x": [1, 2, 3, 2, 1], "y": [3.0, 2.0, 1.0, 3.0, np.nan],
                          "status": ["ok", "ok", "ok", "ok", "ok"]})
    assert list(pareto_mask(table, "x", "y")) == [True, True, True, False, False]
    table.loc[1, "status"] = "funnel"
    assert list(pareto_mask(table, "x", "y")) == [True, False, True, False, False]


def test_pareto_plot_is_written(reference, tmp_path):
    path = tmp_path / "pareto.png"
    axes = reference.plot_pareto(path)
    assert path.stat().st_size > 1000 and axes.shape == (1, 2)
    front = reference.pareto(axis=1)
    assert len(front) >= 1 and (front["status"] == "ok").all()
    # the front drawn on the sense axis's panel is the table's front of that axis
    line = next(ln for ln in axes[0, 1].get_lines() if ln.get_label() == "Pareto front")
    assert sorted(line.get_xdata()) == sorted(front["transmissions[1]"])


def test_pareto_plot_draws_on_the_axes_given(reference):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    before = plt.get_fignums()
    fig = Figure()
    given = fig.subplots(1, 2)
    out = reference.plot_pareto(ax=given)
    assert [a is b for a, b in zip(out.flat, given)] == [True, True] and fig.axes == list(given)
    assert plt.get_fignums() == before  # headless: nothing left in pyplot


def test_docstring_examples():
    # the package re-exports the function sweep under the module's name: take the module itself
    res = doctest.testmod(sys.modules["memsgyro_ctrl.sweeps.sweep"], optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0


# ----------------------------------------------------------------------------- the command
def test_sweep_command_writes_refuses_and_resumes(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--out", str(out), "--T", "0.05", "--grid", "level_ratio=0.8,0.9", "--grid", "u_min=0.2:0.5:2",
            "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for name in ("sweep.csv", "sweep.csv.meta.json", "pareto.png", "pareto.md"):
        assert (out / name).exists() and str(out / name) in printed
    assert len(_keys_in_file(out / "sweep.csv")) == 4
    before = (out / "sweep.csv").read_text()
    assert main(argv) == 2  # a non-empty DIR is refused
    assert "not empty" in capsys.readouterr().err
    assert (out / "sweep.csv").read_text() == before
    assert main([*argv, "--resume"]) == 0
    assert "0 points run, 4 found done" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == before
    assert main(["sweep", "--out", str(out), "--T", "0.05", "--resume", "--no-progress"]) == 0  # grid from the file
    assert "0 points run, 4 found done" in capsys.readouterr().out
    meta = json.loads((out / "sweep.csv.meta.json").read_text())
    assert meta["names"] == ["level_ratio", "u_min"] and meta["settings"]["T"] == 0.05


def test_sweep_command_errors(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path / "a"), "--T", "0.05", "--grid", "nonsense=1"]) == 2
    assert "configuration name" in capsys.readouterr().err
    assert main(["sweep", "--out", str(tmp_path / "b"), "--T", "0.05", "--grid", "u_min"]) == 2
    assert main(["sweep", "--out", str(tmp_path / "c"), "--T", "0.05", "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err


def test_grid_argument_parsing():
    from memsgyro_ctrl.sweeps.cli import parse_grid_arg

    assert parse_grid_arg("level_ratio=0.8,0.9") == ("level_ratio", [0.8, 0.9])
    assert parse_grid_arg("u_min=0.1:1:4") == ("u_min", [0.1, 0.4, 0.7, 1.0])
    assert parse_grid_arg("tau=[[0.005,0.005],[0.01,0.01]]") == ("tau", [[0.005, 0.005], [0.01, 0.01]])
    assert parse_grid_arg("levels=null,100") == ("levels", [None, 100])
    assert parse_grid_arg("gain_mode=sector,as_printed") == ("gain_mode", ["sector", "as_printed"])


# ----------------------------------------------------------------------------- on a cluster
@pytest.mark.slow
def test_sweep_on_a_local_cluster_survives_a_killed_worker(paper, tmp_path):
    distributed = pytest.importorskip("distributed")
    grid = {"level_ratio": [0.8, 0.85, 0.9], "u_min": [0.2, 0.35, 0.5, 1.0]}
    ref = mg.sweep(paper, grid, None, T=0.2, t_from=0.1, progress=False)
    path = tmp_path / "cluster.csv"
    killed = []
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:

        def kill_one(done, total):
            if not killed:
                pids = client.run(os.getpid)  # worker address -> pid
                pid = min(pids.values())
                os.kill(pid, signal.SIGKILL)
                killed.append((pid, done, total))

        res = mg.sweep(paper, grid, path, T=0.2, t_from=0.1, chunk_size=1, client=client, retries=2, progress=False,
                       callback=kill_one)
    assert killed and killed[0][1] < killed[0][2]  # the worker was killed with points still to come
    keys = _keys_in_file(path)
    assert sorted(keys) == sorted(ref.table["key"])  # every point arrived ...
    assert len(keys) == len(set(keys)) == 12  # ... exactly once
    pd.testing.assert_frame_equal(_metric_values(res.table), _metric_values(ref.table), check_dtype=False)


def test_metric_columns_count_axes_from_zero(reference):
    per_axis = [c for c in METRIC_COLUMNS if c.endswith("]")]
    assert per_axis[:2] == ["transmissions[0]", "transmissions[1]"] and len(per_axis) == 10
    assert not [c for c in reference.table.columns if c.endswith(("_1", "_2"))]
    front = reference.pareto(0)
    assert np.array_equal(front.index, np.nonzero(pareto_mask(reference.table, "transmissions[0]",
                                                              "steady_std[0]"))[0])
    with pytest.raises(mg.ValidationError, match="0 \\(drive\\) or 1 \\(sense\\)"):
        reference.pareto(2)


def test_resuming_a_file_with_the_old_one_based_columns_is_refused(paper, reference, tmp_path, capsys):
    """A sweep file of the earlier format (steady_std_1 ...) is refused, not misread, and left as it was."""
    path = str(tmp_path / "old.csv")
    with open(reference.path) as f:
        text = f.read()
    header, rest = text.split("\n", 1)
    old = header.replace("[0]", "_1").replace("[1]", "_2")
    with open(path, "w") as f:
        f.write(old + "\n" + rest)
    with open(reference.path + ".meta.json") as f:
        meta = json.load(f)
    meta["format"] = "memsgyro_ctrl.sweep/1"
    with open(path + ".meta.json", "w") as f:
        json.dump(meta, f)
    before = pathlib.Path(path).read_text()
    with pytest.raises(mg.ValidationError, match="1-based.*steady_std\\[0\\].*overwrite=True"):
        mg.sweep(paper, GRID, path, T=T, t_from=T_FROM, progress=False, resume=True)
    assert pathlib.Path(path).read_text() == before
    # the command line says it in one line, exit status 2
    out = tmp_path / "cli"
    out.mkdir()
    shutil.copy(path, out / "sweep.csv")
    shutil.copy(path + ".meta.json", out / "sweep.csv.meta.json")
    assert main(["sweep", "--out", str(out), "--T", str(T), "--t-from", str(T_FROM), "--resume",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "1-based" in err and err.count("\n") == 1


def test_sweep_result_repr_and_html(reference):
    text = repr(reference)
    assert len(text) < 200 and "6 points over level_ratio, u_min" in text
    html = reference._repr_html_()
    ok = int((reference.table["status"] == "ok").sum())
    assert f"{ok} of 6" in html and "steady_std[0]" in html and "Pareto front size (drive)" in html
    assert html.count("<tr") < 40


def test_a_sweep_with_a_users_block_writes_and_resumes(paper, tmp_path):
    import numba

    from memsgyro_ctrl.signals import vec

    @numba.njit
    def band(t, x, u, p, y):
        for i in range(2):
            y[i] = 0.0 if abs(u[i]) < p[i] else u[i]

    q = mg.kernel_block(band, inputs=vec("u"), outputs=vec("u_q"), params={"band": (1.0, 1.0)}, name="quant")
    path = str(tmp_path / "sw.csv")
    a = mg.sweep(paper, {"k1": [100.0, 150.0]}, path, T=0.01, quantizer=q, progress=False)
    meta = json.loads(pathlib.Path(path + ".meta.json").read_text())
    assert meta["settings"]["quantizer"]["block"] == "quant" and meta["settings"]["quantizer"]["kind"] == "user"
    b = mg.sweep(paper, {"k1": [100.0, 150.0, 200.0]}, path, T=0.01, quantizer=q, progress=False, resume=True)
    assert len(a.table) == 2 and len(b.table) == 3
    one = mg.simulate(paper.replace(k1=200.0), T=0.01, quantizer=q)
    row = b.table[b.table["k1"] == 200.0].iloc[0]
    assert int(row["transmissions[0]"]) == mg.metrics.transmissions(one)[0]
    with pytest.raises(mg.ValidationError, match="client"):
        mg.sweep(paper, {"k1": [100.0]}, T=0.01, quantizer=q, progress=False, client=object())
