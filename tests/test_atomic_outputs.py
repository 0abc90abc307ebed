"""Nothing lost, nothing half-written: fault injection into every write and rename, and locks.

A failure is injected at every ``os.replace`` (the renames that publish a file or a
directory) and into the writes of ``SimulationResult.save``, ``reproduce`` and ``sweep``; after
each, what is on disk is either the old complete state or the new complete one, and no
temporary file or staging directory is left behind. A run killed between the two renames of
a directory swap is put right by the next run. Two sweeps into one output: the second is
refused with a message naming the first.
"""

import csv
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl import _io, study
from memsgyro_ctrl.batch import METRIC_COLUMNS
from memsgyro_ctrl.cli import main
from memsgyro_ctrl.sweeps import point_key
from memsgyro_ctrl.sweeps.sweep import MalformedRowWarning

sweep_mod = sys.modules["memsgyro_ctrl.sweeps.sweep"]  # the package re-exports the function under this name

P = mg.presets.paper()
GRID = {"level_ratio": [0.8, 0.9], "u_min": [0.2, 0.5]}
T, T_FROM = 0.02, 0.01


class Injected(OSError):
    """The failure the tests inject."""


class Killed(BaseException):
    """A process killed at this point: nothing after it runs, not even an ``except`` clause's undo."""


def _snapshot(root):
    """Every file under root and its bytes (the lock files, which only hold a lock, left out)."""
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            if f.startswith(_io.LOCK_NAME):
                continue
            p = os.path.join(dirpath, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = fh.read()
    return out


def _fail_at(monkeypatch, k, exc=Injected, target=os, name="replace"):
    """Make the k-th call (0-based) of ``target.name`` raise ``exc``; returns the list of calls."""
    real = getattr(target, name)
    calls = []

    def wrapped(*a, **kw):
        calls.append(a)
        if len(calls) - 1 == k:
            raise exc(f"injected failure at call {k} of {name}")
        return real(*a, **kw)

    monkeypatch.setattr(target, name, wrapped)
    return calls


def _count_calls(monkeypatch, fn, target=os, name="replace"):
    calls = _fail_at(monkeypatch, -1, target=target, name=name)
    fn()
    monkeypatch.undo()
    return len(calls)


def _side_files(d):
    return [n for n in os.listdir(d) if ".staging-" in n or ".old-" in n or n.endswith(".tmp")]


# ============================================================================ SimulationResult.save
@pytest.fixture(scope="module")
def runs():
    return mg.simulate(P, T=0.01), mg.simulate(P, T=0.02)


@pytest.mark.parametrize("where", ["replace", "fsync", "write"])
def test_a_failed_save_leaves_the_old_file(runs, tmp_path, monkeypatch, where):
    old, new = runs
    path = old.save(tmp_path / "r.npz")
    before = pathlib.Path(path).read_bytes()
    if where == "replace":
        _fail_at(monkeypatch, 0)
    elif where == "fsync":
        _fail_at(monkeypatch, 0, name="fsync")
    else:
        real = np.savez_compressed

        def half(fh, **arrays):  # a write that dies half way through the archive
            real(fh, **{k: arrays[k] for k in list(arrays)[:5]})
            raise Injected("disk full")

        monkeypatch.setattr(np, "savez_compressed", half)
    with pytest.raises(Injected):
        new.save(path, overwrite=True)
    monkeypatch.undo()
    assert pathlib.Path(path).read_bytes() == before
    assert mg.SimulationResult.load(path).n == old.n
    assert os.listdir(tmp_path) == ["r.npz"]  # no temporary file left


def test_atomic_files_get_the_usual_permissions(runs, tmp_path):
    mask = os.umask(0o022)
    try:
        path = runs[0].save(tmp_path / "r.npz")
        assert os.stat(path).st_mode & 0o777 == 0o644  # not mkstemp's 0600
        os.chmod(path, 0o640)
        runs[1].save(path, overwrite=True)
        assert os.stat(path).st_mode & 0o777 == 0o640  # a replaced file keeps its permissions
    finally:
        os.umask(mask)


def test_a_failed_first_save_leaves_no_file(runs, tmp_path, monkeypatch):
    _fail_at(monkeypatch, 0)
    with pytest.raises(Injected):
        runs[0].save(tmp_path / "r.npz")
    assert os.listdir(tmp_path) == []


@pytest.mark.slow
def test_a_save_killed_at_any_moment_leaves_a_complete_file(tmp_path):
    """The issue's case: SIGKILL while overwriting a large file. The file loads, old or new."""
    path = tmp_path / "big.npz"
    script = textwrap.dedent(f"""
        import memsgyro_ctrl as mg, sys
        res = mg.simulate(mg.presets.paper(), T=4.0, dt=1e-4)
        res.save({str(path)!r}, overwrite=True)
        print("first", flush=True)
        while True:
            res.save({str(path)!r}, overwrite=True)
    """)
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "first"
    for delay in (0.1, 0.37, 0.5):
        time.sleep(delay)
        res = mg.SimulationResult.load(path)  # a reader in between sees a complete file
        assert res.n == 40001
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert mg.SimulationResult.load(path).n == 40001  # the killed write never replaced the complete file


# ============================================================================ directories
def _tree(root, files):
    for rel, text in files.items():
        p = os.path.join(root, rel)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        with open(p, "w") as f:
            f.write(text)


OLD = {"report.md": "old report", "runs/a.npz": "old a", "runs/gone.npz": "old, not written again",
       "notes.txt": "the user's"}
NEW = {"report.md": "new report", "runs/a.npz": "new a", "runs/b.npz": "new b"}
NEW_FULL = {**NEW, "notes.txt": "the user's"}  # the new state keeps the user's file, drops runs/gone.npz


def _publish(tmp_path, old):
    out = tmp_path / "out"
    if old is not None:
        _tree(out, old)
    with _io.staging_directory(out) as stage:
        _tree(stage, NEW)
        return _io.publish_directory(stage, out, remove={"runs/gone.npz"})


@pytest.mark.parametrize("old", [None, {}, OLD], ids=["absent", "empty", "full"])
def test_publish_directory_moves_in_the_new_state(tmp_path, old):
    if old == {}:
        (tmp_path / "out").mkdir()
    moved = _publish(tmp_path, old)
    want = NEW_FULL if old else NEW
    assert {k: v.decode() for k, v in _snapshot(tmp_path / "out").items()} == want
    assert _side_files(tmp_path) == []
    if old:
        assert moved == {"replaced": ["report.md", "runs/a.npz"], "removed": ["runs/gone.npz"], "kept": ["notes.txt"]}


@pytest.mark.parametrize("old", [None, OLD], ids=["absent", "full"])
def test_publish_directory_fails_at_every_rename_without_a_mix(tmp_path, monkeypatch, old):
    n = _count_calls(monkeypatch, lambda: _publish(tmp_path / "count", old))
    assert n == (1 if old is None else 2)  # one rename; or out aside, then the stage in
    for k in range(n):
        d = tmp_path / f"k{k}"
        d.mkdir()
        _fail_at(monkeypatch, k)
        with pytest.raises(Injected):
            _publish(d, old)
        monkeypatch.undo()
        got = {k2: v.decode() for k2, v in _snapshot(d / "out").items()}
        assert got == (old or {}), k  # a failed publish changes nothing
        assert _side_files(d) == [], k


def test_a_kill_between_the_two_renames_is_put_right_by_the_next_run(tmp_path, monkeypatch):
    calls = []
    real = os.replace

    def killed_after_the_first(*a):
        calls.append(a)
        if len(calls) > 1:
            raise Killed()
        return real(*a)

    monkeypatch.setattr(os, "replace", killed_after_the_first)
    with pytest.raises(Killed):
        _publish(tmp_path, OLD)
    monkeypatch.undo()
    assert not (tmp_path / "out").exists()  # killed between the renames: the old state is aside
    aside = [n for n in os.listdir(tmp_path) if ".old-" in n]
    assert len(aside) == 1
    # the process that was killed is gone: make the names look like a dead process's
    for n in os.listdir(tmp_path):
        if f"-{os.getpid()}-" in n:
            os.rename(tmp_path / n, tmp_path / n.replace(f"-{os.getpid()}-", "-999999999-"))
    done = _io.recover_directory(tmp_path / "out")
    assert any("restored" in line for line in done)
    assert {k: v.decode() for k, v in _snapshot(tmp_path / "out").items()} == OLD
    assert _side_files(tmp_path) == []


def test_stale_staging_directories_are_removed(tmp_path):
    out = tmp_path / "study"
    stale = tmp_path / ".study.staging-999999999-abcd"
    _tree(stale, {"runs/x.npz": "x" * 1000})
    alive = tmp_path / f".study.staging-{os.getppid()}-efgh"  # a live process's staging is left alone
    alive.mkdir()
    done = _io.recover_directory(out)
    assert not stale.exists() and alive.exists() and len(done) == 1


# ============================================================================ reproduce
@pytest.fixture(scope="module")
def quick_study():
    return study.run_study(study.QUICK)


@pytest.fixture
def cheap_reproduce(quick_study, monkeypatch):
    """reproduce on the cached study, with figures replaced by small files (they are not under test)."""
    import memsgyro_ctrl.study as st

    monkeypatch.setattr(st, "run_study", lambda settings, progress=None: quick_study)

    def figures(s, fig_dir, progress=None):
        for name in st.FIGURES:
            for ext in ("png", "svg"):
                with open(os.path.join(fig_dir, f"{name}.{ext}"), "w") as f:
                    f.write(name)

    monkeypatch.setattr(st, "make_figures", figures)

    def run(out, force=False):
        return st.reproduce(out, quick=True, force=force, progress=False, log=lambda s: None)

    return run


def _complete(out):
    """Files of out are exactly what its manifest lists (and the files it kept), sizes equal."""
    man = json.loads((out / "manifest.json").read_text())
    files = {f: s for f, s in man["files"].items() if f != "manifest.json"}
    for f, size in files.items():
        assert (out / f).stat().st_size == size, f
    return set(files) | {"manifest.json"}


def test_reproduce_moves_in_with_one_rename_when_out_is_new(cheap_reproduce, tmp_path, monkeypatch):
    calls = _fail_at(monkeypatch, -1)
    cheap_reproduce(tmp_path / "s")
    outs = [a for a in calls if os.fspath(a[1]) == str(tmp_path / "s")]
    assert len(outs) == 1 and ".staging-" in os.fspath(outs[0][0])  # the whole directory, one rename
    assert _complete(tmp_path / "s") == set(_snapshot(tmp_path / "s"))


@pytest.mark.slow
def test_reproduce_fails_at_its_renames_leaving_the_old_study(cheap_reproduce, tmp_path):
    base = tmp_path / "base"
    cheap_reproduce(base)
    (base / "notes.txt").write_text("the user's")
    old = _snapshot(base)
    # the failures are injected through a monkeypatch of their own: undoing it must not undo the
    # fixture's, or every reproduce after the first would run the real study and figures
    with pytest.MonkeyPatch.context() as mp:
        n = _count_calls(mp, lambda: cheap_reproduce(_copy(base, tmp_path / "count"), force=True))
    assert n == len(quick_study_runs(base)) + 2  # every run's .npz (in the staging directory), then the swap
    shutil.rmtree(tmp_path / "count")
    # every rename: each run's into the staging directory, then the swap's two
    for k in range(n):
        out = _copy(base, tmp_path / f"k{k}")
        with pytest.MonkeyPatch.context() as mp:
            _fail_at(mp, k)
            with pytest.raises(Injected):
                cheap_reproduce(out, force=True)
        assert _snapshot(out) == old, k
        assert _side_files(tmp_path) == [], k
        shutil.rmtree(out)
    # and without a failure: the new complete state, the user's file kept
    out = _copy(base, tmp_path / "ok")
    cheap_reproduce(out, force=True)
    assert _complete(out) | {"notes.txt"} == set(_snapshot(out)) and (out / "notes.txt").read_text() == "the user's"


@pytest.mark.parametrize("step", ["save", "report", "manifest"])
def test_a_failed_write_in_reproduce_leaves_nothing(cheap_reproduce, tmp_path, monkeypatch, step):
    import memsgyro_ctrl.study as st

    if step == "save":
        real = mg.SimulationResult.save
        count = []

        def save(self, path, overwrite=False):
            count.append(path)
            if len(count) == 5:
                raise Injected("disk full")
            return real(self, path, overwrite)

        monkeypatch.setattr(mg.SimulationResult, "save", save)
    elif step == "report":
        monkeypatch.setattr(st, "render_report", lambda *a: (_ for _ in ()).throw(Injected("disk full")))
    else:
        from memsgyro_ctrl.study import _output

        monkeypatch.setattr(_output.json, "dump", lambda *a, **k: (_ for _ in ()).throw(Injected("disk full")))
    with pytest.raises(Injected):
        cheap_reproduce(tmp_path / "s")
    assert os.listdir(tmp_path) == []


def test_reproduce_into_a_read_only_place_fails_before_the_work(tmp_path, monkeypatch, capsys):
    import memsgyro_ctrl.study as st

    ran = []
    monkeypatch.setattr(st, "run_study", lambda *a, **k: ran.append(1))
    assert main(["reproduce", "--out", "/proc/memsgyro_study", "--quick", "--no-progress"]) == 2
    assert not ran and "--out" in capsys.readouterr().err


def quick_study_runs(out):
    return os.listdir(out / "runs")


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


# ============================================================================ sweep
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    path = tmp_path_factory.mktemp("ref") / "ref.csv"
    return mg.sweep(P, GRID, path, T=T, t_from=T_FROM, chunk_size=1, progress=False)


def _metrics(table):
    return table.set_index("key")[[c for c in METRIC_COLUMNS if c not in ("status", "violation_where")]]


def _sweep(path, **kw):
    return mg.sweep(P, GRID, path, **{"T": T, "t_from": T_FROM, "chunk_size": 1, "progress": False, **kw})


def _keys(path):
    with open(path, newline="") as f:
        return [r[0] for r in list(csv.reader(f))[1:]]


@pytest.mark.parametrize("start", ["new", "overwrite"])
def test_sweep_fails_at_every_rename_and_resumes_to_the_same_table(reference, tmp_path, monkeypatch, start):
    old_grid = {"level_ratio": [0.7], "u_min": [0.2]}

    def setup(d):
        path = d / "s.csv"
        if start == "overwrite":
            mg.sweep(P, old_grid, path, T=T, t_from=T_FROM, progress=False)
        return path

    d0 = tmp_path / "count"
    d0.mkdir()
    p0 = setup(d0)
    n = _count_calls(monkeypatch, lambda: _sweep(p0, overwrite=start == "overwrite"))
    assert n == 3  # the lock's holder record, the header, then the settings
    for k in range(n):
        d = tmp_path / f"k{k}"
        d.mkdir()
        path = setup(d)
        before = _snapshot(d)
        _fail_at(monkeypatch, k)
        with pytest.raises(Injected):
            _sweep(path, overwrite=start == "overwrite")
        monkeypatch.undo()
        if k <= 1:
            assert _snapshot(d) == before  # the old sweep is untouched
        res = _sweep(path, resume=True) if _has_meta_for(path) else _sweep(path, overwrite=True)
        pd.testing.assert_frame_equal(_metrics(res.table), _metrics(reference.table), check_dtype=False)
        assert sorted(_keys(path)) == sorted(reference.table["key"])
        assert [n for n in os.listdir(d) if n.endswith(".tmp")] == []


def _has_meta_for(path):
    try:
        meta = json.loads(pathlib.Path(str(path) + ".meta.json").read_text())
    except FileNotFoundError:
        return True  # a header without rows and settings: resume starts it afresh
    return meta["names"] == list(GRID) and meta["points"] == [
        {"level_ratio": a, "u_min": b} for a in GRID["level_ratio"] for b in GRID["u_min"]]


def test_a_header_without_rows_is_resumed_as_a_new_sweep(reference, tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("key,whatever\n")
    res = _sweep(path, resume=True)
    assert res.n_computed == 4 and sorted(_keys(path)) == sorted(reference.table["key"])


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_sweep_killed_in_the_middle_of_a_row_resumes_exactly(reference, tmp_path, monkeypatch, k):
    real = sweep_mod._write_rows
    calls = []

    def write_rows(f, writer, names, points_by_key, rows):
        calls.append(1)
        if len(calls) - 1 == k:
            f.write(f"{rows[0][0]},0.8,0.2,o")  # half a row reaches the disk, then the process dies
            f.flush()
            raise Killed()
        return real(f, writer, names, points_by_key, rows)

    path = tmp_path / "s.csv"
    monkeypatch.setattr(sweep_mod, "_write_rows", write_rows)
    with pytest.raises(Killed):
        _sweep(path)
    monkeypatch.undo()
    assert len(_keys(path)) == k + 1  # the rows before and the partial line
    res = _sweep(path, resume=True)
    assert res.n_resumed == k and res.n_computed == 4 - k
    assert sorted(_keys(path)) == sorted(reference.table["key"])
    pd.testing.assert_frame_equal(_metrics(res.table), _metrics(reference.table), check_dtype=False)


def _lines(reference):
    with open(reference.path, "rb") as f:
        return [line.rstrip(b"\r") for line in f.read().split(b"\n")[:-1]]  # csv writes \r\n


def _bad(line: bytes, how: str) -> bytes:
    fields = line.split(b",")
    if how == "invalid UTF-8":
        return line[:20] + b"\xff\xfe" + line[22:]
    if how == "half a row":
        return line[: len(line) // 2]
    if how == "a number replaced by 12x34":
        i = 3 + list(METRIC_COLUMNS).index("steady_std[0]")
        return b",".join(fields[:i] + [b"12x34"] + fields[i + 1:])
    if how == "status bogus":
        return b",".join(fields[:3] + [b"bogus"] + fields[4:])
    if how == "a key that is not its values'":
        return b",".join([b"0123456789abcdef"] + fields[1:])
    if how == "an extra field":
        return line + b",1"
    if how == "grid value not JSON":
        return b",".join(fields[:1] + [b"{0.8"] + fields[2:])
    raise AssertionError(how)


BAD_ROWS = ["invalid UTF-8", "half a row", "a number replaced by 12x34", "status bogus",
            "a key that is not its values'", "an extra field", "grid value not JSON"]


@pytest.mark.parametrize("how", BAD_ROWS)
def test_a_malformed_row_is_quarantined_named_and_run_again(reference, tmp_path, how):
    lines = _lines(reference)
    path = tmp_path / "s.csv"
    bad = _bad(lines[2], how)
    path.write_bytes(b"\n".join([lines[0], lines[1], bad, lines[3]]) + b"\n")
    shutil.copy(reference.path + ".meta.json", str(path) + ".meta.json")
    with pytest.warns(MalformedRowWarning, match=r"line 3: ") as rec:
        res = _sweep(path, resume=True)
    assert len(rec) == 1 and "quarantine" in str(rec[0].message)
    assert res.n_resumed == 2 and res.n_computed == 2  # the bad row's point is run again
    assert (tmp_path / "s.csv.quarantine").read_bytes() == bad + b"\n"
    assert sorted(_keys(path)) == sorted(reference.table["key"]) and len(set(_keys(path))) == 4
    pd.testing.assert_frame_equal(_metrics(res.table), _metrics(reference.table), check_dtype=False)
    assert _sweep(path, resume=True).n_computed == 0  # and the next resume finds everything done


def test_a_malformed_row_on_the_command_line_is_one_warning_line(reference, tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--out", str(out), "--T", str(T), "--t-from", str(T_FROM), "--grid", "level_ratio=0.8,0.9",
            "--grid", "u_min=0.2,0.5", "--no-progress"]
    assert main(argv) == 0
    with open(out / "sweep.csv", "ab") as f:
        f.write(b"\xff\xfe not a row\n")
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "line 6" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_repeated_rows_are_dropped(reference, tmp_path):
    lines = _lines(reference)
    path = tmp_path / "s.csv"
    path.write_bytes(b"\n".join([lines[0], lines[1], lines[1], lines[2]]) + b"\n")
    shutil.copy(reference.path + ".meta.json", str(path) + ".meta.json")
    res = _sweep(path, resume=True)
    assert res.n_resumed == 2 and len(_keys(path)) == 4 == len(set(_keys(path)))


# ============================================================================ two writers
HOLD = textwrap.dedent("""
    import importlib, os, sys, time
    import memsgyro_ctrl as mg
    from memsgyro_ctrl.cli import main
    sw = importlib.import_module("memsgyro_ctrl.sweeps.sweep")
    real = sw.run_chunk
    go = sys.argv[1]
    def slow(payload):
        print("running", flush=True)
        while not os.path.exists(go):
            time.sleep(0.02)
        return real(payload)
    sw.run_chunk = slow
    sys.argv = ["memsgyro", *sys.argv[2:]]
    sys.exit(main(sys.argv[1:]))
""")


def _start_holder(tmp_path, argv):
    go = tmp_path / "go"
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(go), *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline().strip() == "running", proc.stderr.read()
    return proc, go


def test_two_concurrent_sweeps_the_second_is_refused_naming_the_holder(reference, tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--out", str(out), "--T", str(T), "--t-from", str(T_FROM), "--grid", "level_ratio=0.8,0.9",
            "--grid", "u_min=0.2,0.5", "--chunk-size", "1", "--no-progress"]
    proc, go = _start_holder(tmp_path, argv)
    try:
        for second in ([*argv, "--resume"], [*argv, "--force"]):
            assert main(second) == 2
            err = capsys.readouterr().err
            assert f"process {proc.pid}" in err and "being written by another run" in err, err
            assert len(err.strip().splitlines()) == 1
        with pytest.raises(mg.OutputLockedError, match=f"process {proc.pid}"):
            _sweep(out / "sweep.csv", resume=True)
    finally:
        go.write_text("")
        proc.wait(timeout=120)
    assert proc.returncode == 0, proc.stderr.read()
    keys = _keys(out / "sweep.csv")
    assert len(keys) == 4 == len(set(keys))  # every point once: nobody wrote twice
    assert main([*argv, "--resume"]) == 0  # the lock is free again
    assert "0 points run, 4 found done" in capsys.readouterr().out


def test_a_killed_holder_releases_its_lock(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "--out", str(out), "--T", str(T), "--t-from", str(T_FROM), "--grid", "level_ratio=0.8,0.9",
            "--chunk-size", "1", "--no-progress"]
    proc, _ = _start_holder(tmp_path, argv)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert main([*argv, "--resume"]) == 0  # the operating system released the lock
    assert len(_keys(out / "sweep.csv")) == 2


def test_montecarlo_holds_its_lock_and_writes_all_or_nothing(tmp_path, monkeypatch, capsys):
    out = tmp_path / "mc"
    argv = ["montecarlo", "--out", str(out), "--T", str(T), "--t-from", str(T_FROM), "--n", "3", "--no-progress"]
    with _io.output_lock(out.parent / "x.lock", "x"):
        pass
    out.mkdir()
    with _io.output_lock(out / _io.LOCK_NAME, str(out)):
        assert main(argv) == 2
        assert f"process {os.getpid()}" in capsys.readouterr().err
    assert main(argv) == 0
    before = _snapshot(out)
    _fail_at(monkeypatch, 1)  # the swap of a forced run: DIR aside, then the new one in
    assert main([*argv, "--force", "--seed", "5"]) == 2
    monkeypatch.undo()
    assert _snapshot(out) == before and _side_files(tmp_path) == []
    assert "injected failure" in capsys.readouterr().err


def test_point_keys_of_the_reference_are_its_grid(reference):
    assert sorted(reference.table["key"]) == sorted(
        point_key({"level_ratio": a, "u_min": b}) for a in GRID["level_ratio"] for b in GRID["u_min"])
