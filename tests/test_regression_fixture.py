"""The engine against its recorded results (``tests/fixtures/engine_v1.npz``).

The fixture was written by the hand-wired engine that preceded the diagram compiler
(``tests/fixtures/make_engine_fixture.py``, removed with that engine; see commit 118b6ce): the 12 built-in structures in
both modes, over the paper's 0.3 s transient. Every engine since must reproduce it.

The engine's arithmetic has changed since at the level of rounding (the grid recurrence of the
Gaussian basis, the tabulated time functions), so the records are held to the fixture within
1e-9 relative, or, where the loop itself amplifies rounding (the loops without a quantizer,
whose initial control reaches 2e4, amplify a rounding of the state a million times for a few
milliseconds before it decays again), within a thousand times the loop's own sensitivity:
the deviation of the run from itself when its initial state is changed by one part in 1e15.
With a quantizer in the sampled mode the quantized control u_q is identical, sample for sample.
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
RTOL = 1e-9


def _structure(key):
    controller, estimator, quantizer, mode = key.split("-")
    return controller, estimator, None if quantizer == "none" else quantizer, mode


def _close(a, b, envelope=0.0):
    scale = np.maximum(np.abs(b), 1.0)
    return np.all(np.abs(a - b) <= np.maximum(RTOL * scale, 1e3 * envelope))


def _run(key, x0=None):
    controller, estimator, quantizer, mode = _structure(key)
    return mg.simulate(mg.presets.paper(), T=SETTINGS["T"], dt=SETTINGS["dt"], mode=mode, controller=controller,
                       estimator=estimator, quantizer=quantizer, stride=SETTINGS["stride"], on_violation="stop",
                       x0=x0)


@pytest.mark.parametrize("key", KEYS)
def test_full_record_reproduces_the_fixture(key):
    _controller, _estimator, quantizer, mode = _structure(key)
    res = _run(key)
    # the loop's own sensitivity to rounding: the same run from an initial state changed by 1e-15
    x0 = res.states[0] * (1.0 + 1e-15) + 1e-300
    pert = _run(key, x0=x0)
    names = [k.split("/", 1)[1] for k in _Z.files if k.startswith(key + "/")]
    checked = 0
    for name in names:
        if name in ("metrics", "transmissions_full"):
            continue
        want = _Z[f"{key}/{name}"]
        got = res.est_state.reshape(res.n, -1) if name == "est_state" else getattr(res, name)
        other = pert.est_state.reshape(pert.n, -1) if name == "est_state" else getattr(pert, name)
        assert got.shape == want.shape, name
        envelope = np.max(np.abs(other - got), axis=0)
        assert _close(got, want, envelope), \
            f"{key}: {name} differs by {np.abs(got - want).max():.3g} (own sensitivity {envelope.max():.3g})"
        if name == "u_q" and mode == "sampled" and quantizer is not None:
            np.testing.assert_array_equal(got, want)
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
