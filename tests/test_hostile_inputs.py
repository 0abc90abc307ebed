"""Hostile but realistic inputs: every one refused with a clear error, none with a traceback.

Three tables:

- API: a bad argument of a public function raises ``ValidationError`` naming the parameter;
- CLI: a bad command line exits with status 2 and one line on stderr naming the option,
  before any work (nothing is written, nothing simulated), and never a Python traceback;
- files: a damaged ``.npz`` raises ``FileFormatError`` naming the file and what is wrong.
"""

import json
import math
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.cli import main

P = mg.presets.paper()


# ============================================================================== API
def _replace(**kw):
    return lambda: P.replace(**kw)


def _sim(**kw):
    return lambda: mg.simulate(P, **{"T": 0.01, **kw})


def _mc(unc=None, **kw):
    return lambda: mg.monte_carlo(P, {"K": 0.05} if unc is None else unc, **{"n": 2, "seed": 0, "T": 0.01, **kw})


def _sw(grid=None, **kw):
    return lambda: mg.sweep(P, {"u_min": [0.5]} if grid is None else grid, **{"T": 0.01, "progress": False, **kw})


API_CASES = [
    # -- parameters: numbers must be numbers (no bools, no numeric strings), finite, in range
    ("tau bool", _replace(tau=True), "DSCParams.tau"),
    ("tau strings", _replace(tau=("0.01", "0.02")), "DSCParams.tau"),
    ("tau string", _replace(tau="0.01"), "DSCParams.tau"),
    ("tau huge int", _replace(tau=10**400), "DSCParams.tau"),
    ("tau negative", _replace(tau=-0.01), "DSCParams.tau"),
    ("tau zero", _replace(tau=0), "DSCParams.tau"),
    ("tau nan", _replace(tau=math.nan), "DSCParams.tau"),
    ("tau inf", _replace(tau=math.inf), "DSCParams.tau"),
    ("tau triple", _replace(tau=(0.1, 0.1, 0.1)), "DSCParams.tau"),
    ("tau matrix", _replace(tau=[[0.1, 0.1], [0.1, 0.1]]), "DSCParams.tau"),
    ("tau None", _replace(tau=None), "DSCParams.tau"),
    ("tau numpy bool", _replace(tau=np.bool_(True)), "DSCParams.tau"),
    ("tau complex", _replace(tau=1j), "DSCParams.tau"),
    ("Omega_z string", _replace(Omega_z="0.1"), "PlantParams.Omega_z"),
    ("Omega_z bool", _replace(Omega_z=False), "PlantParams.Omega_z"),
    ("Omega_z huge", _replace(Omega_z=-(10**500)), "PlantParams.Omega_z"),
    ("k1 bool pair", _replace(k1=(True, 150.0)), "LawParams.k1"),
    ("k2 negative", _replace(k2=(-1.0, 150.0)), "LawParams.k2"),
    ("beta1 string", _replace(beta1="10"), "LawParams.beta1"),
    ("K string", _replace(K="abc"), "PlantParams.K"),
    ("K ragged", _replace(K=[[1.0, 2.0], [3.0]]), "PlantParams.K"),
    ("K string entry", _replace(K=[["355.3", 70.0], [70.0, 532.9]]), "PlantParams.K"),
    ("K bool entry", _replace(K=[[True, 70.0], [70.0, 532.9]]), "PlantParams.K"),
    ("K nan entry", _replace(K=[[math.nan, 70.0], [70.0, 532.9]]), "PlantParams.K"),
    ("K 3x3", _replace(K=np.eye(3)), "PlantParams.K"),
    ("D huge entry", _replace(D=[[10**400, 0.0], [0.0, 0.01]]), "PlantParams.D"),
    ("levels bool", _replace(levels=True), "QuantizerParams.levels"),
    ("levels float", _replace(levels=1.5), "QuantizerParams.levels"),
    ("levels zero", _replace(levels=0), "QuantizerParams.levels"),
    ("levels negative", _replace(levels=-3), "QuantizerParams.levels"),
    ("levels huge", _replace(levels=10**400), "QuantizerParams.levels"),
    ("levels top level overflows", _replace(levels=100_000), "QuantizerParams.levels"),
    ("levels string", _replace(levels="91"), "QuantizerParams.levels"),
    ("n_nodes bool", _replace(n_nodes=True), "EstimatorParams.n_nodes"),
    ("n_nodes zero", _replace(n_nodes=0), "EstimatorParams.n_nodes"),
    ("n_nodes float", _replace(n_nodes=2.0), "EstimatorParams.n_nodes"),
    ("n_nodes huge", _replace(n_nodes=10**9), "EstimatorParams.n_nodes"),
    ("width zero", _replace(width=0.0), "EstimatorParams.width"),
    ("width string", _replace(width="1.5"), "EstimatorParams.width"),
    ("centers wrong shape", _replace(centers=[[0.0, 0.0]]), "EstimatorParams.centers"),
    ("centers string", _replace(centers="ab"), "EstimatorParams.centers"),
    ("centers string entry", _replace(n_nodes=1, centers=[["0", 0.0]]), "EstimatorParams.centers"),
    ("Gamma negative", _replace(Gamma=-1.0), "EstimatorParams.Gamma"),
    ("kappa negative", _replace(kappa=-0.1), "EstimatorParams.kappa"),
    ("level_ratio one", _replace(level_ratio=1.0), "QuantizerParams.level_ratio"),
    ("level_ratio zero", _replace(level_ratio=0.0), "QuantizerParams.level_ratio"),
    ("u_min zero", _replace(u_min=0.0), "QuantizerParams.u_min"),
    ("gain_mode unknown", _replace(gain_mode="bogus"), "LawParams.gain_mode"),
    ("gain_mode number", _replace(gain_mode=1), "LawParams.gain_mode"),
    ("x_p0 outside the funnel", _replace(x_p0=(5.0, 0.0)), "PlantParams.x_p0"),
    ("rho_0 below rho_inf", _replace(rho_0=0.01), "FunnelParams.rho_0"),
    ("unknown flat name", _replace(bogus=1.0), "Config.replace"),
    ("name not a string", _replace(name=3), "Config.name"),
    ("from_dict unknown group", lambda: mg.Config.from_dict({"bogus": {}}), "Config.from_dict"),
    ("from_dict unknown field", lambda: mg.Config.from_dict({"dsc": {"tau": 0.1, "foo": 1}}), "Config.from_dict"),
    ("from_dict group not a dict", lambda: mg.Config.from_dict({"dsc": [0.1]}), "Config.from_dict"),
    ("from_dict not a dict", lambda: mg.Config.from_dict([1, 2]), "Config.from_dict"),
    ("from_json invalid", lambda: mg.Config.from_json("{not json"), "Config.from_json"),
    ("PhysicalGyro string", lambda: mg.PhysicalGyro(m="1e-7"), "PhysicalGyro.m"),
    ("nondimensionalize omega_0 bool", lambda: mg.nondimensionalize(omega_0=True), "nondimensionalize.omega_0"),
    # -- simulate
    ("T bool", _sim(T=True), "T"),
    ("T string", _sim(T="1"), "T"),
    ("T negative", _sim(T=-1.0), "T"),
    ("T zero", _sim(T=0.0), "T"),
    ("T nan", _sim(T=math.nan), "T"),
    ("T inf", _sim(T=math.inf), "T"),
    ("T huge int", _sim(T=10**400), "T"),
    ("T not a multiple of dt", _sim(T=0.01005), "T"),
    ("dt bool", _sim(dt=True), "dt"),
    ("dt string", _sim(dt="1e-4"), "dt"),
    ("dt zero", _sim(dt=0.0), "dt"),
    ("engine unknown", _sim(engine="turbo"), "engine"),
    ("mode unknown", _sim(mode="discrete"), "mode"),
    ("controller unknown", _sim(controller="pid"), "controller"),
    ("estimator unknown", _sim(estimator="lstm"), "estimator"),
    ("quantizer unknown", _sim(quantizer="mu-law"), "quantizer"),
    ("on_violation unknown", _sim(on_violation="ignore"), "on_violation"),
    ("stride zero", _sim(stride=0), "stride"),
    ("stride bool", _sim(stride=True), "stride"),
    ("stride float", _sim(stride=1.5), "stride"),
    ("divergence_bound negative", _sim(divergence_bound=-1.0), "divergence_bound"),
    ("divergence_bound bool", _sim(divergence_bound=True), "divergence_bound"),
    ("cfg None", lambda: mg.simulate(None, T=0.01), "system"),
    ("cfg dict", lambda: mg.simulate(P.to_dict(), T=0.01), "system"),
    ("params with the fast engine", _sim(params={"x": 1}), "params"),
    ("max_wall_time with the fast engine", _sim(max_wall_time=1.0), "max_wall_time"),
    ("control engine sampled mode", _sim(engine="control", mode="sampled"), "mode"),
    ("control engine stride", _sim(engine="control", stride=2), "stride"),
    ("control engine negative wall time", _sim(engine="control", max_wall_time=-1.0), "max_wall_time"),
    # -- monte_carlo
    ("mc uncertainty string", _mc({"K": "0.1"}), "uncertainty['K']"),
    ("mc uncertainty bool", _mc({"K": True}), "uncertainty['K']"),
    ("mc uncertainty above 1", _mc({"K": 1.5}), "uncertainty['K']"),
    ("mc uncertainty negative", _mc({"D": -0.1}), "uncertainty['D']"),
    ("mc uncertainty unknown group", _mc({"bogus": 0.1}), "uncertainty"),
    ("mc uncertainty empty", _mc({}), "uncertainty"),
    ("mc n zero", _mc(n=0), "n"),
    ("mc n bool", _mc(n=True), "n"),
    ("mc n huge", _mc(n=10**9), "n"),
    ("mc seed negative", _mc(seed=-1), "seed"),
    ("mc seed float", _mc(seed=1.5), "seed"),
    ("mc distribution unknown", _mc(distribution="cauchy"), "distribution"),
    ("mc normal too wide", _mc({"K": 0.5}, distribution="normal"), "uncertainty['K']"),
    ("mc chunk_size zero", _mc(chunk_size=0), "chunk_size"),
    ("mc T string", _mc(T="1"), "T"),
    # -- sweep
    ("sweep empty grid", _sw({}), "grid"),
    ("sweep unknown name", _sw({"bogus": [1]}), "grid"),
    ("sweep values a string", _sw({"tau": "0.1"}), "grid['tau']"),
    ("sweep no values", _sw({"tau": []}), "grid['tau']"),
    ("sweep the same point twice", _sw([{"tau": 0.01}, {"tau": 0.01}]), "grid"),
    ("sweep the same configuration under two keys", _sw({"tau": [0.01, (0.01, 0.01)]}), "grid"),
    ("sweep too many points", _sw({"u_min": list(range(1, 1002)), "tau": list(range(1, 1002))}), "grid"),
    ("sweep points with other names", _sw([{"tau": 0.01}, {"u_min": 0.5}]), "grid"),
    ("sweep invalid value", _sw({"tau": [-1.0]}), "grid point 0"),
    ("sweep T bool", _sw(T=True), "T"),
    ("sweep t_from string", _sw(t_from="0.005"), "t_from"),
    ("sweep t_from negative", _sw(t_from=-1.0), "t_from"),
    ("sweep chunk_size zero", _sw(chunk_size=0), "chunk_size"),
    ("sweep retries negative", _sw(retries=-1), "retries"),
    ("sweep resume and overwrite", _sw(out="x.csv", resume=True, overwrite=True), "overwrite"),
    ("sweep resume without a file", _sw(resume=True), "out"),
    ("sweep mode unknown", _sw(mode="x"), "mode"),
    # -- the study's settings
    ("study T negative", lambda: mg.study.StudySettings(T=-1.0), "StudySettings.T"),
    ("study node_counts bool", lambda: mg.study.StudySettings(node_counts=(True,)), "StudySettings.node_counts"),
]


@pytest.mark.parametrize("call, parameter", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_bad_api_arguments_raise_a_validation_error_naming_the_parameter(call, parameter):
    with pytest.raises(mg.ValidationError) as exc:
        call()
    assert exc.value.parameter.startswith(parameter), (exc.value.parameter, str(exc.value))
    msg = str(exc.value)
    assert "must be" in msg and len(msg) < 1000


# ============================================================================== CLI
@pytest.fixture(scope="module")
def places(tmp_path_factory):
    """A file, a non-empty directory, an existing .npz and a directory for new outputs."""
    root = tmp_path_factory.mktemp("hostile")
    (root / "afile.txt").write_text("not a directory")
    (root / "full").mkdir()
    (root / "full" / "floquet.csv").write_text("the user's")
    (root / "existing.npz").write_bytes(b"the user's run")
    (root / "adir.npz").mkdir()
    (root / "new").mkdir()
    return root


def _snapshot(root):
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            p = os.path.join(dirpath, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, root)] = fh.read()
    return out


SIM = ["simulate"]
SW = ["sweep", "--no-progress", "--T", "0.01"]
MC = ["montecarlo", "--no-progress", "--T", "0.01", "--n", "2"]
AN = ["analyze", "--quick", "--points", "1"]
RE = ["reproduce", "--quick", "--no-progress"]

# (id, argv with {root} for the fixture's directory, what the one error line must name)
CLI_CASES = [
    ("simulate T not a number", SIM + ["--T", "abc"], "--T"),
    ("simulate T nan", SIM + ["--T", "nan"], "--T"),
    ("simulate T inf", SIM + ["--T", "inf"], "--T"),
    ("simulate T negative", SIM + ["--T", "-1"], "--T"),
    ("simulate T zero", SIM + ["--T", "0"], "--T"),
    ("simulate T too long for memory", SIM + ["--T", "1e9"], "--stride"),
    ("simulate T not a multiple of dt", SIM + ["--T", "0.10005"], "--T"),
    ("simulate dt zero", SIM + ["--dt", "0"], "--dt"),
    ("simulate dt text", SIM + ["--dt", "fast"], "--dt"),
    ("simulate stride zero", SIM + ["--stride", "0"], "--stride"),
    ("simulate stride float", SIM + ["--stride", "1.5"], "--stride"),
    ("simulate engine unknown", SIM + ["--engine", "turbo"], "--engine"),
    ("simulate mode unknown", SIM + ["--mode", "discrete"], "--mode"),
    ("simulate preset unknown", SIM + ["--preset", "mine"], "--preset"),
    ("simulate wall time negative", SIM + ["--max-wall-time", "-1"], "--max-wall-time"),
    ("simulate wall time text", SIM + ["--max-wall-time", "soon"], "--max-wall-time"),
    ("simulate unknown option", SIM + ["--bogus"], "--bogus"),
    ("simulate control engine sampled", SIM + ["--engine", "control", "--mode", "sampled", "--T", "0.001"], "--mode"),
    ("simulate save into a missing directory", SIM + ["--T", "0.01", "--save", "{root}/missing/r.npz"], "--save"),
    ("simulate save over an existing file", SIM + ["--T", "0.01", "--save", "{root}/existing.npz"], "--save"),
    ("simulate save onto a directory", SIM + ["--T", "0.01", "--save", "{root}/adir.npz"], "--save"),
    ("simulate save through a file", SIM + ["--T", "0.01", "--save", "{root}/afile.txt/r.npz"], "--save"),
    ("simulate save under /proc", SIM + ["--T", "0.01", "--save", "/proc/memsgyro_r.npz"], "--save"),
    ("sweep unknown name", SW + ["--out", "{root}/new/s1", "--grid", "nonsense=1"], "grid"),
    ("sweep grid without values", SW + ["--out", "{root}/new/s2", "--grid", "u_min"], "--grid"),
    ("sweep the same grid name twice", SW + ["--out", "{root}/new/s3", "--grid", "tau=0.01", "--grid", "tau=0.02"],
     "--grid"),
    ("sweep a billion points", SW + ["--out", "{root}/new/s4", "--grid", "u_min=0.1:1:1000000000"], "--grid"),
    ("sweep count zero", SW + ["--out", "{root}/new/s5", "--grid", "u_min=0.1:1:0"], "--grid"),
    ("sweep range of text", SW + ["--out", "{root}/new/s6", "--grid", "u_min=a:b:3"], "--grid"),
    ("sweep range to inf", SW + ["--out", "{root}/new/s6b", "--grid", "u_min=0.1:inf:3"], "--grid"),
    ("sweep one configuration twice", SW + ["--out", "{root}/new/s7", "--grid", "tau=[0.01,[0.01,0.01]]"], "grid"),
    ("sweep invalid value", SW + ["--out", "{root}/new/s8", "--grid", "level_ratio=1.5"], "level_ratio"),
    ("sweep T text", SW + ["--out", "{root}/new/s9", "--T", "abc"], "--T"),
    ("sweep T nan", SW + ["--out", "{root}/new/s10", "--T", "nan"], "--T"),
    ("sweep dt zero", SW + ["--out", "{root}/new/s11", "--dt", "0"], "--dt"),
    ("sweep t-from negative", SW + ["--out", "{root}/new/s12", "--t-from", "-1"], "--t-from"),
    ("sweep t-from nan", SW + ["--out", "{root}/new/s13", "--t-from", "nan"], "--t-from"),
    ("sweep t-from after T", SW + ["--out", "{root}/new/s14", "--t-from", "5"], "--t-from"),
    ("sweep chunk size zero", SW + ["--out", "{root}/new/s15", "--chunk-size", "0"], "--chunk-size"),
    ("sweep out is a file", SW + ["--out", "{root}/afile.txt"], "--out"),
    ("sweep out through a file", SW + ["--out", "{root}/afile.txt/sub"], "--out"),
    ("sweep out under /proc", SW + ["--out", "/proc/memsgyro_sweep"], "--out"),
    ("sweep out not empty", SW + ["--out", "{root}/full"], "--out"),
    ("sweep resume nothing", SW + ["--out", "{root}/new/s16", "--resume"], "--resume"),
    ("sweep resume and force", SW + ["--out", "{root}/new/s17", "--resume", "--force"], "--force"),
    ("sweep scheduler unreachable", SW + ["--out", "{root}/new/s18", "--scheduler", "tcp://127.0.0.1:9",
                                          "--scheduler-timeout", "2"], "--scheduler"),
    ("sweep scheduler timeout zero", SW + ["--out", "{root}/new/s19", "--scheduler-timeout", "0"],
     "--scheduler-timeout"),
    ("montecarlo n zero", MC + ["--out", "{root}/new/m1", "--n", "0"], "--n"),
    ("montecarlo n a billion", MC + ["--out", "{root}/new/m2", "--n", "1000000000"], "--n"),
    ("montecarlo n text", MC + ["--out", "{root}/new/m3", "--n", "many"], "--n"),
    ("montecarlo seed negative", MC + ["--out", "{root}/new/m4", "--seed", "-1"], "--seed"),
    ("montecarlo K above 1", MC + ["--out", "{root}/new/m5", "--K", "1.5"], "--K"),
    ("montecarlo K negative", MC + ["--out", "{root}/new/m6", "--K", "-0.1"], "--K"),
    ("montecarlo K nan", MC + ["--out", "{root}/new/m7", "--K", "nan"], "--K"),
    ("montecarlo D text", MC + ["--out", "{root}/new/m8", "--D", "abc"], "--D"),
    ("montecarlo normal too wide", MC + ["--out", "{root}/new/m9", "--distribution", "normal", "--Omega-z", "0.5"],
     "--Omega-z"),
    ("montecarlo distribution unknown", MC + ["--out", "{root}/new/m10", "--distribution", "cauchy"],
     "--distribution"),
    ("montecarlo T zero", MC + ["--out", "{root}/new/m11", "--T", "0"], "--T"),
    ("montecarlo out through a file", MC + ["--out", "{root}/afile.txt/sub"], "--out"),
    ("montecarlo out under /proc", MC + ["--out", "/proc/memsgyro_mc"], "--out"),
    ("montecarlo out not empty", MC + ["--out", "{root}/full"], "--out"),
    ("analyze t-from negative", AN + ["--out", "{root}/new/a1", "--t-from", "-1"], "--t-from"),
    ("analyze t-from nan", AN + ["--out", "{root}/new/a2", "--t-from", "nan"], "--t-from"),
    ("analyze t-from huge", AN + ["--out", "{root}/new/a3", "--t-from", "1e6"], "--t-from"),
    ("analyze points zero", AN + ["--out", "{root}/new/a4", "--points", "0"], "--points"),
    ("analyze points text", AN + ["--out", "{root}/new/a5", "--points", "some"], "--points"),
    ("analyze out not empty", AN + ["--out", "{root}/full"], "--out"),
    ("analyze out through a file", AN + ["--out", "{root}/afile.txt/sub"], "--out"),
    ("analyze out under /proc", AN + ["--out", "/proc/memsgyro_analysis"], "--out"),
    ("reproduce out is a file", RE + ["--out", "{root}/afile.txt"], "--out"),
    ("reproduce out through a file", RE + ["--out", "{root}/afile.txt/sub"], "--out"),
    ("reproduce out under /proc", RE + ["--out", "/proc/memsgyro_study"], "--out"),
    ("reproduce out not empty", RE + ["--out", "{root}/full"], "--out"),
    ("unknown command", ["bogus"], "bogus"),
]


@pytest.mark.parametrize("argv, names", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_bad_command_lines_exit_2_with_one_line_before_any_work(places, capsys, argv, names):
    before = _snapshot(places)
    code = main([a.format(root=places) for a in argv])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, captured
    assert "Traceback" not in captured.err
    assert len(err.splitlines()) == 1, err
    assert names in err and "error" in err, err
    assert captured.out == ""  # nothing was run
    assert _snapshot(places) == before  # nothing was written
    assert not [d for d in os.listdir(places / "new")], os.listdir(places / "new")


def test_debug_shows_the_traceback(places):
    argv = SIM + ["--T", "0.01", "--save", f"{places}/missing/r.npz"]
    with pytest.raises(mg.ValidationError, match="--save"):
        main(["--debug", *argv])


def test_an_unexpected_error_is_one_line_too(monkeypatch, capsys):
    def boom(*a, **k):
        raise KeyError("something nobody expected")

    monkeypatch.setattr(mg, "simulate", boom)
    assert main(["simulate", "--T", "0.01"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--debug" in err and "KeyError" in err


def test_the_installed_entry_point_prints_no_traceback(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (os.getcwd(), os.environ.get("PYTHONPATH")) if p))
    for argv in (["simulate", "--T", "1e9"], ["sweep", "--out", str(tmp_path / "x" / "y"), "--grid", "tau=0.01",
                                               "--grid", "tau=0.02"]):
        r = subprocess.run([sys.executable, "-m", "memsgyro_ctrl", *argv], check=False, capture_output=True, text=True,
                           env=env)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


# ============================================================================== files
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    d = tmp_path_factory.mktemp("npz")
    res = mg.simulate(P, T=0.01, dt=1e-4)
    path = res.save(d / "good.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    return d, path, arrays, res


def _meta(arrays):
    return json.loads(str(arrays["meta"][()]))


def _with(arrays, **changes):
    out = dict(arrays)
    for k, v in changes.items():
        if v is None:
            out.pop(k)
        else:
            out[k] = v
    return out


def _meta_with(arrays, **changes):
    m = _meta(arrays)
    for k, v in changes.items():
        if v is None:
            m.pop(k)
        else:
            m[k] = v
    return _with(arrays, meta=np.array(json.dumps(m)))


def _bytes_of(path):
    with open(path, "rb") as f:
        return f.read()


def _corrupt_middle(data: bytes) -> bytes:
    b = bytearray(data)
    for i in range(len(b) // 2, len(b) // 2 + 64):
        b[i] ^= 0xFF
    return bytes(b)


# (id, how to make the file from (good bytes, good arrays), what the message says)
FILE_CASES = [
    ("empty", lambda raw, a: b"", "empty"),
    ("text file", lambda raw, a: b"t,x_p\n0,1\n", "not a .npz"),
    ("truncated to 10 %", lambda raw, a: raw[: len(raw) // 10], "not a .npz"),
    ("truncated to half", lambda raw, a: raw[: len(raw) // 2], "not a .npz"),
    ("truncated by one byte", lambda raw, a: raw[:-1], ""),
    ("corrupted in the middle", lambda raw, a: _corrupt_middle(raw), "corrupted"),
    ("missing key", lambda raw, a: _with(a, outputs=None), "no array outputs"),
    ("missing meta", lambda raw, a: _with(a, meta=None), "no array meta"),
    ("extra key", lambda raw, a: _with(a, surprise=np.zeros(3)), "surprise"),
    ("meta not JSON", lambda raw, a: _with(a, meta=np.array("{not json")), "not valid JSON"),
    ("meta a list", lambda raw, a: _with(a, meta=np.array("[1, 2]")), "format tag"),
    ("wrong format tag", lambda raw, a: _meta_with(a, format="something/2"), "format tag"),
    ("meta without config", lambda raw, a: _meta_with(a, config=None), "'config'"),
    ("meta with a bad config", lambda raw, a: _meta_with(a, config={"dsc": {"tau": -1.0}}), "DSCParams.tau"),
    ("meta with a controller not a name", lambda raw, a: _meta_with(a, controller=3), "controller"),
    ("meta with labels not names", lambda raw, a: _meta_with(a, output_labels=[1, 2]), "output_labels"),
    ("meta with dt a string", lambda raw, a: _meta_with(a, dt="1e-4"), "'dt'"),
    ("meta with dt negative", lambda raw, a: _meta_with(a, dt=-1.0), "dt"),
    ("meta with an unknown engine", lambda raw, a: _meta_with(a, engine="turbo"), "engine"),
    ("outputs with 10 rows", lambda raw, a: _with(a, outputs=a["outputs"][:10]), "outputs of shape (10,"),
    ("outputs with 3 columns", lambda raw, a: _with(a, outputs=np.zeros((a["t"].size, 3))), "outputs of shape"),
    ("states of the wrong shape", lambda raw, a: _with(a, states=a["states"][:, :2]), "states of shape"),
    ("t two-dimensional", lambda raw, a: _with(a, t=a["t"][:, None]), "t of shape"),
    ("t empty", lambda raw, a: _with(a, t=np.zeros(0)), "t of shape"),
    ("t not increasing", lambda raw, a: _with(a, t=a["t"][::-1].copy()), "increasing"),
    ("t with nan", lambda raw, a: _with(a, t=np.where(a["t"] > 0.005, np.nan, a["t"])), "increasing"),
    ("array of strings", lambda raw, a: _with(a, states=np.array([["a", "b"]] * a["t"].size)), "states of type"),
    ("object array (pickle)", lambda raw, a: _with(a, outputs=np.array([{"x": 1}] * 2, dtype=object)), "pickle"),
]


@pytest.mark.parametrize("make, says", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_damaged_files_raise_one_error_naming_the_file(saved, tmp_path, make, says):
    _d, good, arrays, _res = saved
    made = make(_bytes_of(good), arrays)
    path = tmp_path / "bad.npz"
    if isinstance(made, bytes):
        path.write_bytes(made)
    else:
        _savez(path, made)
    with pytest.raises(mg.FileFormatError) as exc:
        mg.SimulationResult.load(path)
    assert str(path) in str(exc.value) and says in str(exc.value)
    assert isinstance(exc.value, mg.ValidationError)  # one type to catch, also as a ValidationError


def _savez(path, arrays):
    # what np.savez writes, done by hand so that an object array can be written (by pickle) too
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in arrays.items():
            with zf.open(f"{k}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.asanyarray(v), allow_pickle=True)


def test_a_good_file_loads_back_equal(saved):
    _d, good, _arrays, res = saved
    back = mg.SimulationResult.load(good)
    for name in ("t", "e_p", "u_q", "est_state"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.config == res.config and back.dt == res.dt


def test_a_missing_file_and_a_directory(saved, tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing to load"):
        mg.SimulationResult.load(tmp_path / "none.npz")
    with pytest.raises(mg.FileFormatError, match="is a directory"):
        mg.SimulationResult.load(tmp_path)


def test_the_suite_has_at_least_100_cases():
    assert len(API_CASES) + len(CLI_CASES) + len(FILE_CASES) >= 100
