"""The README's tour runs as written, and its quickstart is what CI runs."""

import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

import memsgyro_ctrl as mg

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_readme_tour_runs(tmp_path):
    """The tour, written out as a script and run in its own interpreter, as a user would."""
    text = (ROOT / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.DOTALL)[0]
    script = tmp_path / "tour.py"
    script.write_text(code)
    subprocess.run([sys.executable, str(script)], cwd=tmp_path, check=True, capture_output=True, text=True,
                   env={**os.environ, "MPLBACKEND": "Agg"})
    # the run the tour saved: Q(u) only takes the levels of (5), u_min * delta^-k, or 0
    res = mg.SimulationResult.load(tmp_path / "run.npz")
    q = res.config.quantizer
    assert res.n == 10001 and res.completed
    for i in range(2):
        v = np.abs(res.u_q[:, i])
        k = np.log(v[v > 0] / q.u_min[i]) / np.log(1 / q.level_ratio[i])
        assert np.abs(k - np.round(k)).max() < 1e-9 and 0 <= k.min() and k.max() <= q.levels - 1
        assert 100 < mg.metrics.transmissions(res)[i] < 10000  # the quantizer holds Q(u) over many samples


def test_readme_quickstart_is_the_ci_command():
    text = (ROOT / "README.md").read_text()
    block = re.findall(r"```bash\n(.*?)```", text, re.DOTALL)[0].strip().splitlines()
    assert block[0] == "python -m pip install -e . && memsgyro reproduce --out results"
    assert block[1] == 'python -m pip install -e ".[test]" && python -m pytest'
    assert block[1] in (ROOT / ".ci" / "run").read_text()


@pytest.mark.slow
def test_readme_user_block_runs(tmp_path):
    """The README's block of one's own, as a script: the dead band runs compiled in the paper's loop."""
    text = (ROOT / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.DOTALL)[1]
    assert "mg.kernel_block" in code
    script = tmp_path / "user_block.py"
    script.write_text(code + '\nres.save("user_block.npz")\n')
    subprocess.run([sys.executable, str(script)], cwd=tmp_path, check=True, capture_output=True, text=True,
                   env={**os.environ, "MPLBACKEND": "Agg"})
    res = mg.SimulationResult.load(tmp_path / "user_block.npz")
    assert res.completed and res.mode == "sampled" and res.n == 10001
    u, uq = res.u, res.u_q
    small = np.abs(u) < 5.0
    assert np.all(uq[small] == 0.0) and np.all(uq[~small] == u[~small])  # the dead band of 5, sample by sample
