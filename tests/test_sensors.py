"""The measurements of a digital implementation: noise, ADC, one-sample delay, each against an
independent computation, alone and in the loop.

Structures compiled here: a chain source -> noise -> ADC -> delay -> integrator, and the paper's
loop with all three stages and the readout.
"""

import itertools
import math

import control as ct
import numba
import numpy as np
import pytest

import memsgyro_ctrl as mg
from memsgyro_ctrl.blocks.sensors import MEASURED
from memsgyro_ctrl.closed_loop import loop_structure
from memsgyro_ctrl.kernels import sensors as ks

_MASK = (1 << 64) - 1


# ----------------------------------------------------------------------------- the generator, by hand
def _mix(z):
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def _normals(seed, k):
    """The four deviates of sample k: SplitMix64 outputs 4k..4k+3 of the seed's key, Box-Muller, in
    Python integers and the math module."""
    key = _mix(seed)
    u = [((_mix((key + (4 * k + j + 1) * 0x9E3779B97F4A7C15) & _MASK) >> 11) + 1) * 2.0**-53 for j in range(4)]
    out = []
    for a, b in ((u[0], u[1]), (u[2], u[3])):
        r = math.sqrt(-2.0 * math.log(a))
        out += [r * math.cos(2 * math.pi * b), r * math.sin(2 * math.pi * b)]
    return out


def test_splitmix64_and_box_muller_match_a_computation_by_hand():
    # SplitMix64's published first output for seed 0 (the state advanced once, then mixed)
    assert _mix(0x9E3779B97F4A7C15) == 0xE220A8397B1DCDAF
    for seed in (0, 1, 12345, 2**53):
        key = np.uint64(ks.stream_key(float(seed)))
        assert int(key) == _mix(seed)
        for k in (0, 1, 99, 10**9):
            n0, n1 = ks.normal_pair(key, 2 * k)
            n2, n3 = ks.normal_pair(key, 2 * k + 1)
            np.testing.assert_allclose([n0, n1, n2, n3], _normals(seed, k), rtol=1e-15, atol=0)


def test_adc_staircase_by_hand():
    # 3 bits over [-1, 1): step 0.25, codes -4..3, halves rounded up, clipped at the ends
    table = {0.0: 0.0, 0.12: 0.0, 0.125: 0.25, 0.3: 0.25, -0.13: -0.25, -0.125: 0.0, 0.874: 0.75, 0.9: 0.75,
             5.0: 0.75, -1.0: -1.0, -1.2: -1.0, -0.99: -1.0}
    for v, want in table.items():
        assert ks.adc_quantize(v, 3.0, 1.0) == want, v
    # 12 bits over [-2, 2): within half a step inside the range, 4096 levels in all, never decreasing
    v = np.linspace(-2.5, 2.5, 20001)
    q = np.array([ks.adc_quantize(x, 12.0, 2.0) for x in v])
    inside = np.abs(v) < 2.0 - 4.0 / 4096
    assert np.max(np.abs(q[inside] - v[inside])) <= 0.5 * 4.0 / 4096 + 1e-15
    assert np.all(np.diff(q) >= 0) and np.unique(q).size == 4096 and q.min() == -2.0


# ----------------------------------------------------------------------------- the blocks alone
@numba.njit(cache=True)
def _source_out(t, x, u, p, y):
    y[0] = 0.8 * math.sin(3.0 * t)
    y[1] = -0.3 + 0.1 * t
    y[2] = 2.4 * math.cos(3.0 * t)
    y[3] = 0.1


@numba.njit(cache=True)
def _integ_out(t, x, u, p, y):
    y[0] = x[0]


@numba.njit(cache=True)
def _integ_rhs(t, x, u, p, dx):
    dx[0] = u[0]


@pytest.fixture(scope="module")
def chain_cfg(paper):
    return paper.replace(noise_std_p=(0.01, 0.02), noise_std_v=(0.03, 0.0), noise_seed=7, adc_bits=10,
                         adc_fs_p=1.0, adc_fs_v=3.0, x_p0=(0.0, 0.0), x_v0=(0.0, 0.0))


def _chain(cfg):
    src = mg.kernel_block(_source_out, inputs=[], outputs=MEASURED, name="src")
    noise = mg.blocks.measurement_noise(cfg)
    adc = mg.blocks.adc(cfg, inputs=noise.output_labels)
    delay = mg.blocks.compute_delay(cfg, inputs=adc.output_labels)
    integ = mg.kernel_block(_integ_out, _integ_rhs, inputs=["x_p_noisy[0]"], outputs=["z"], states=["z"],
                            feedthrough=False, name="int")
    outs = MEASURED + noise.output_labels + adc.output_labels + delay.output_labels + ["z"]
    return ct.interconnect([src, noise, adc, delay, integ], inplist=[], outlist=outs, name="sensor_chain")


@pytest.fixture(scope="module")
def chain_run(chain_cfg):
    return mg.simulate(_chain(chain_cfg), T=2.0, dt=1e-3, mode="sampled")


def test_noise_is_one_draw_per_sample_from_the_seed(chain_cfg, chain_run):
    r = chain_run
    std = [0.01, 0.02, 0.03, 0.0]
    want = np.array([[r.signal(m)[k] + s * n for m, s, n in zip(MEASURED, std, _normals(7, k))] for k in range(r.n)])
    got = np.stack([r.signal(n) for n in mg.blocks.measurement_noise(chain_cfg).output_labels], axis=1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.signal("noise_k"), np.arange(r.n))  # the counter, before each sample's update
    # held over each sample: the integrator of x_p_noisy[0] is the sum of the held values
    z = np.concatenate([[0.0], np.cumsum(1e-3 * got[:-1, 0])])
    np.testing.assert_allclose(r.signal("z"), z, rtol=1e-12, atol=1e-15)


def test_adc_and_delay_in_the_chain(chain_run):
    r = chain_run
    noisy = np.stack([r.signal(f"{n}_noisy[{i}]") for n in ("x_p", "x_v") for i in (0, 1)], axis=1)
    adc = np.stack([r.signal(f"{n}_adc[{i}]") for n in ("x_p", "x_v") for i in (0, 1)], axis=1)
    fs = np.array([1.0, 1.0, 3.0, 3.0])
    lsb = 2 * fs / 2**10
    code = np.clip(np.floor(noisy / lsb + 0.5), -512, 511)
    np.testing.assert_array_equal(adc, code * lsb)
    delayed = np.stack([r.signal(f"{n}_delayed[{i}]") for n in ("x_p", "x_v") for i in (0, 1)], axis=1)
    np.testing.assert_array_equal(delayed[1:], adc[:-1])  # exactly one sample late
    np.testing.assert_array_equal(delayed[0], [0.0, 0.0, 0.0, 0.0])  # the memory starts at x_p0, x_v0


def test_noise_statistics_by_seed(paper):
    n = 20_000
    draws = {s: np.array([_block_noise(paper, s, k) for k in range(n)]) for s in (0, 1)}
    for d in draws.values():
        assert np.all(np.abs(d.mean(axis=0)) < 4 / math.sqrt(n))
        np.testing.assert_allclose(d.std(axis=0), 1.0, rtol=0.03)
        c = np.corrcoef(d.T)  # the four channels are independent
        assert np.max(np.abs(c - np.eye(4))) < 4 / math.sqrt(n)
    cross = np.corrcoef(draws[0][:, 0], draws[1][:, 0])[0, 1]  # other seeds, independent streams
    assert abs(cross) < 4 / math.sqrt(n)
    assert np.array_equal(draws[0][:50], np.array([_block_noise(paper, 0, k) for k in range(50)]))


_NOISE_BLOCKS = {}


def _block_noise(cfg, seed, k):
    """The noise block's four deviates at sample k (unit standard deviations, zero measurements)."""
    if seed not in _NOISE_BLOCKS:
        _NOISE_BLOCKS[seed] = mg.blocks.measurement_noise(cfg.replace(noise_std_p=1.0, noise_std_v=1.0,
                                                                      noise_seed=seed))
    blk = _NOISE_BLOCKS[seed]
    y = np.zeros(4)
    blk.out_kernel(0.0, np.array([float(k)]), np.zeros(4), blk.record.pack(), y)
    return y


# ----------------------------------------------------------------------------- switches and wiring
@pytest.mark.parametrize("stages", [s for r in range(1, 4) for s in itertools.combinations(("noise", "adc", "delay"), r)])
def test_each_stage_switched_on_sits_between_the_gyroscope_and_the_controller(paper, stages):
    kw = {"noise": {"noise_std_v": 1e-3}, "adc": {"adc_bits": 16}, "delay": {"compute_delay": True}}
    cfg = paper.replace(**{k: v for st in stages for k, v in kw[st].items()})
    assert cfg.sensor.stages == stages and loop_structure(cfg)[1] == stages
    sys = mg.build_closed_loop(cfg)
    names = [b.name for b in sys.syslist]
    assert names[:1 + len(stages)] == ["gyro", *stages]
    last = sys.syslist[len(stages)]

    def source_of(block, inp):
        bi = names.index(block)
        gi = sys.input_offset[bi] + sys.syslist[bi].input_labels.index(inp)
        k = int(np.flatnonzero(sys.connect_map[gi])[0])
        owner = max(i for i in range(len(names)) if sys.output_offset[i] <= k)
        return names[owner], sys.syslist[owner].output_labels[k - sys.output_offset[owner]]

    for block, inp in [("ppc", "x_p[0]"), ("est", "x_v[1]"), ("law", "x_v[0]")]:
        assert source_of(block, inp) == (last.name, last.output_labels[MEASURED.index(inp)])
    assert source_of(stages[0], "x_p[1]") == ("gyro", "x_p[1]")
    assert source_of("gyro", "u_q[1]") == ("quant", "u_q[1]")


@pytest.mark.parametrize("name,value", [
    ("noise_std_p", -1e-3), ("noise_seed", -1), ("noise_seed", 2**53 + 1), ("noise_seed", 1.5), ("adc_bits", 0),
    ("adc_bits", 49), ("adc_bits", 12.0), ("adc_fs_v", 0.0), ("compute_delay", 1),
])
def test_bad_sensor_settings_are_named(paper, name, value):
    with pytest.raises(mg.ValidationError, match="SensorParams"):
        paper.replace(**{name: value})


def test_a_batch_is_one_structure(paper):
    with pytest.raises(mg.ValidationError, match="sensor stages"):
        mg.simulate_batch([paper, paper.replace(compute_delay=True)], T=0.01)
    with pytest.raises(mg.ValidationError, match="adc_bits"):
        mg.blocks.adc(paper)


# ----------------------------------------------------------------------------- in the loop
@pytest.fixture(scope="module")
def digital_cfg(paper):
    return paper.replace(noise_std_p=1e-4, noise_std_v=1e-3, noise_seed=11, adc_bits=16, compute_delay=True,
                         readout=True)


def test_the_controller_reads_the_last_stage(digital_cfg):
    r = mg.simulate(digital_cfg, T=0.5, dt=1e-4)
    noisy = r.x_p_noisy
    want = np.stack([r.x_p[:, i] + s * np.array([_normals(11, k)[i] for k in range(r.n)])
                     for i, s in enumerate((1e-4, 1e-4))], axis=1)
    np.testing.assert_allclose(noisy, want, rtol=0, atol=1e-15)
    lsb = 4.0 / 2**16
    np.testing.assert_array_equal(r.x_p_adc, np.floor(noisy / lsb + 0.5) * lsb)
    np.testing.assert_array_equal(r.x_p_delayed[1:], r.x_p_adc[:-1])
    np.testing.assert_array_equal(r.e_p, r.x_p_delayed - r.x_pd)  # the funnel sees the delayed measurement
    assert not np.array_equal(r.x_p_delayed, r.x_p)


def test_noisy_runs_are_reproducible_and_independent_by_seed(digital_cfg):
    a = mg.simulate(digital_cfg, T=0.2, dt=1e-4)
    b = mg.simulate(digital_cfg, T=0.2, dt=1e-4)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    batch = mg.simulate_batch([digital_cfg, digital_cfg.replace(noise_seed=12)], T=0.2, dt=1e-4, record="full")
    np.testing.assert_array_equal(batch.results[0].outputs, a.outputs)
    c = mg.simulate(digital_cfg.replace(noise_seed=12), T=0.2, dt=1e-4)
    np.testing.assert_array_equal(batch.results[1].outputs, c.outputs)
    d = (a.x_v_noisy - a.x_v)[:, 0], (c.x_v_noisy - c.x_v)[:, 0]
    assert abs(np.corrcoef(*d)[0, 1]) < 0.1


def test_python_control_refuses_the_digital_loop_and_agrees_on_its_right_hand_side(digital_cfg):
    sys = mg.build_closed_loop(digital_cfg)
    with pytest.raises(mg.ValidationError, match="sampled memory"):
        mg.simulate(sys, T=0.01, engine="control")
    cd = mg.compile(sys)
    P = cd.pack()
    x0 = mg.initial_state(digital_cfg, sys)
    sys._update_params({})
    rng = np.random.default_rng(5)
    for _ in range(3):
        x = x0 + rng.normal(scale=0.05, size=x0.size) * np.maximum(1.0, np.abs(x0))
        x[sys.state_labels.index("noise_k")] = 17.0
        t = float(rng.uniform(0.5, 1))
        np.testing.assert_allclose(cd.rhs(t, x, P), sys._rhs(t, x, np.zeros(0)), rtol=1e-13, atol=1e-12)
        _, ylist = sys._compute_static_io(t, x, np.zeros(0))
        np.testing.assert_allclose(cd.signals(t, x, P), ylist[:cd.ny], rtol=1e-13, atol=1e-12)


@pytest.mark.slow
def test_allan_deviation_of_the_readout_with_measurement_noise(digital_cfg):
    """Long noisy runs (120 s, recorded every 10 ms). The readout's output is low-pass filtered, so its
    Allan deviation grows as tau below the filter's time scale, peaks there (a few seconds: four sections
    of tau = 1 s) and falls beyond it; ten times the noise gives a larger deviation at every tau."""
    quiet = mg.simulate(digital_cfg, T=120.0, dt=1e-4, stride=100)
    loud = mg.simulate(digital_cfg.replace(noise_std_p=1e-3, noise_std_v=1e-2), T=120.0, dt=1e-4, stride=100)
    a = mg.metrics.allan_deviation(quiet, t_from=5.0, taus="octave")
    b = mg.metrics.allan_deviation(loud, t_from=5.0, taus="octave")
    assert a.taus[0] == pytest.approx(0.01) and a.taus[-1] > 20.0 and np.array_equal(a.taus, b.taus)
    assert np.all(np.isfinite(a.adev))
    np.testing.assert_allclose(a.adev[1:4] / a.adev[:3], 2.0, rtol=0.05)  # smooth at short tau: adev ~ tau
    k = int(np.argmax(a.adev))
    assert 1.0 <= a.taus[k] <= 10.0 and a.adev[-1] < 0.7 * a.adev[k]
    assert np.all(b.adev > a.adev)
    assert mg.metrics.resolution(loud, 5.0) > 3 * mg.metrics.resolution(quiet, 5.0)


@pytest.mark.parametrize("controller", ["ppc", "backstepping"])
def test_only_the_measurements_are_rewired(paper, controller):
    """With sensor stages, every input but the measurements is wired as by name; each input once."""
    cfg = paper.replace(compute_delay=True, readout=True, rate_profile="sine")
    sys = mg.build_closed_loop(cfg, controller=controller)
    auto = ct.interconnect(sys.syslist, inplist=[], outlist=list(sys.output_labels), outputs=list(sys.output_labels))
    assert np.all(np.abs(sys.connect_map).sum(axis=1) == 1)
    changed = set()
    for row in np.flatnonzero(np.any(sys.connect_map != auto.connect_map, axis=1)):
        bi = max(i for i in range(len(sys.syslist)) if sys.input_offset[i] <= row)
        changed.add((sys.syslist[bi].name, sys.syslist[bi].input_labels[row - sys.input_offset[bi]]))
    readers = {(b.name, s) for b in sys.syslist if b.name not in ("gyro", "delay") for s in b.input_labels
               if s in MEASURED}
    assert changed == readers and len(readers) >= 8
