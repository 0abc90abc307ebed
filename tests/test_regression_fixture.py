"""The engine against its recorded results (``tests/fixtures/engine_v1.npz``).

The fixture was written by the hand-wired engine that preceded the diagram compiler
(``tests/fixtures/make_engine_fixture.py``, removed with that engine; see commit 118b6ce): the 12 built-in structures in
both modes, over the paper's 0.3 s transient. Every engine since must reproduce it.
"""

import json
import pathlib

import numpy as np
import pytest

import memsgyro_ctrl as mg

FIXTURE = pathlib.Path(__file__).parent / "fixtures" / "engine_v1.npz"
_Z = np.load(FIXTURE, allow_pickle=False)
KEYS = json.loads(str(_Z["index"]))
SETTINGS = json.loads(str(_Z["settings"]))
RTOL = 1e-12


def _structure(key):
    controller, estimator, quantizer, mode = key.split("-")
    return controller, estimator, None if quantizer == "none" else quantizer, mode


def _close(a, b):
    scale = np.maximum(np.abs(b), 1.0)
    return np.all(np.abs(a - b) <= RTOL * scale)


@pytest.mark.parametrize("key", KEYS)
def test_full_record_reproduces_the_fixture(key):
    controller, estimator, quantizer, mode = _structure(key)
    res = mg.simulate(mg.presets.paper(), T=SETTINGS["T"], dt=SETTINGS["dt"], mode=mode, controller=controller,
                      estimator=estimator, quantizer=quantizer, stride=SETTINGS["stride"], on_violation="stop")
    names = [k.split("/", 1)[1] for k in _Z.files if k.startswith(key + "/")]
    checked = 0
    for name in names:
        if name in ("metrics", "transmissions_full"):
            continue
        want = _Z[f"{key}/{name}"]
        got = res.est_state.reshape(res.n, -1) if name == "est_state" else getattr(res, name)
        assert got.shape == want.shape, name
        assert _close(got, want), f"{key}: {name} differs by {np.abs(got - want).max():.3g}"
        checked += 1
    assert checked >= 14


@pytest.mark.parametrize("key", KEYS)
def test_in_loop_metrics_reproduce_the_fixture(key):
    controller, estimator, quantizer, mode = _structure(key)
    b = mg.simulate_batch([mg.presets.paper()], T=SETTINGS["T"], dt=SETTINGS["dt"], mode=mode, controller=controller,
                          estimator=estimator, quantizer=quantizer, record="metrics", t_from=SETTINGS["t_from"])
    want = json.loads(str(_Z[f"{key}/metrics"]))
    row = b.metrics.iloc[0]
    assert row["status"] == want["status"] == "ok"
    # the fixture names the axes 1-based (transmissions_1 ...), the table 0-based (transmissions[0] ...)
    for name in ("transmissions",):
        for i in (0, 1):
            assert int(row[f"{name}[{i}]"]) == int(want[f"{name}_{i + 1}"]), name
    for name in ("steady_std", "steady_max", "funnel_margin", "peak_u"):
        for i in (0, 1):
            got, exp = float(row[f"{name}[{i}]"]), float(want[f"{name}_{i + 1}"])
            assert abs(got - exp) <= RTOL * max(1.0, abs(exp)), (name, i)
    assert list(_Z[f"{key}/transmissions_full"]) == [int(want["transmissions_1"]), int(want["transmissions_2"])]
