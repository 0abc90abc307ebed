"""Every example script runs headless and writes its outputs; the walkthrough notebook executes."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import memsgyro_ctrl as mg

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))

#: What each script must write into its output directory.
OUTPUTS = {
    "compare_backstepping.py": ["compare_backstepping.png"],
    "proposed_scheme_figs.py": [f"{s}.{e}" for s in ("fig3_tracking_errors", "fig4_tracking",
                                                      "fig5_disturbance_estimate", "fig6_quantized_input")
                                for e in ("png", "svg")],
    "quantizer_table2.py": ["table2.csv"],
    "estimators_table3.py": ["table3.csv", "table3.png", "table3.svg"],
    "parameter_audit.py": ["parameter_audit.png", "parameter_audit.svg"],
    "rate_readout.py": ["rate_readout.csv", "rate_readout.png"],
}


def _numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?", line)]


def _line(stdout: str, start: str) -> str:
    found = [ln for ln in stdout.splitlines() if ln.startswith(start)]
    assert found, f"no line starting with {start!r} in:\n{stdout}"
    return found[0]


def _check_analysis(stdout: str) -> None:
    """The Bode peaks of the plant the script prints sit at sqrt(eig K) (light damping, numpy's eigenvalues)."""
    peaks = _numbers(_line(stdout, "Bode peaks"))[:2]
    K = np.asarray(mg.presets.paper().plant.K, float)
    np.testing.assert_allclose(peaks, np.sqrt(np.linalg.eigvalsh(K)), rtol=5e-4)
    # and the quantizer's sector [1 - eta, 1 + eta], eta = (1 - delta)/(1 + delta), delta = 0.9
    lo, hi = _numbers(_line(stdout, "sector"))[:2]
    assert (lo, hi) == pytest.approx((1 - 0.1 / 1.9, 1 + 0.1 / 1.9), rel=1e-12)


def _check_rate(stdout: str) -> None:
    """The readout within 2 % of each constant rate after the zero-rate output; the zero-rate output's
    terms add up; the bandwidth near its filter's."""
    assert _numbers(_line(stdout, "largest error after the zero-rate output"))[0] < 2.0
    assert abs(_numbers(_line(stdout, "zero-rate output, uncalibrated").split("unexplained")[1])[0]) < 1e-6
    bw, _, _, filt = _numbers(_line(stdout, "bandwidth from a rate step"))[:4]
    assert bw == pytest.approx(filt, rel=0.1)


#: A number each script prints that would be wrong if the code were wrong.
CHECKS = {"analysis_frequency.py": _check_analysis, "rate_readout.py": _check_rate}


def _env():
    env = dict(os.environ, MPLBACKEND="Agg")
    root = str(EXAMPLES.parent)
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_the_studys_scripts_are_there():
    assert set(OUTPUTS) <= set(SCRIPTS)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS)
def test_example_script_runs(script, tmp_path):
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), str(tmp_path)], env=_env(), capture_output=True, check=False,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in OUTPUTS.get(script, []):  # scripts of other parts of the toolbox: it is enough that they run
        assert (tmp_path / name).stat().st_size > 0, name
    if script in OUTPUTS:
        assert "wrote" in proc.stdout
    if script in CHECKS:
        CHECKS[script](proc.stdout)


def _run_notebook(name):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(EXAMPLES / name, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLES.parent)}})
    os.environ.setdefault("PYTHONPATH", str(EXAMPLES.parent))
    client.execute()
    return nb


@pytest.mark.slow
def test_walkthrough_notebook_executes():
    nb = _run_notebook("paper_walkthrough.ipynb")
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(images) == 5  # engines compared, res.plot(), Figs 3, 7 and 6
    tables = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "text/html" in o.get("data", {})]
    assert len(tables) == 2 and "[1] sense" in tables[0]["data"]["text/html"]  # cfg and res as tables
    # the hand-wired python-control loop and the fast engine at dt = 1e-6 agree (|e_p| is about 1.6e-2 there)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    gap = float(re.search(r"max \|e_p\(control\) - e_p\(fast, dt = 1e-6\)\| = (\S+)", text).group(1))
    assert gap < 1e-5


def test_walkthrough_notebook_is_committed_with_its_outputs():
    """It reads on the web: every code cell ran, in order, and the figures are there."""
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(EXAMPLES / "paper_walkthrough.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for c in code for o in c.outputs) == 5


@pytest.mark.slow
def test_compose_your_own_notebook_executes():
    nb = _run_notebook("compose_your_own.ipynb")
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for c in code for o in c.outputs)
    # the loop composed by hand is the toolbox's, number for number
    assert float(re.search(r"largest \|e_p difference\| against mg.simulate\(cfg\): (\S+)", text).group(1)) == 0.0
    assert "['gyro', 'ref', 'ppc', 'dsc', 'est', 'law', 'quant']" in text
    assert "python-control evaluates it too: [ 0. -7.]" in text  # the dead band of 5 on (2, -7)
    table = next(o["data"]["text/plain"] for c in code for o in c.outputs if "transmissions u_q[0]" in
                 o.get("data", {}).get("text/plain", ""))
    rows = {line.split("  ")[0].strip(): line for line in table.splitlines()}
    assert "10000" in rows["no quantizer (MLP)"]  # Table 2, without the LQ
    assert sum("image/png" in o.get("data", {}) for c in code for o in c.outputs) == 1


def test_compose_your_own_notebook_is_committed_with_its_outputs():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(EXAMPLES / "compose_your_own.ipynb", as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))
    assert not [o for c in code for o in c.outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for c in code for o in c.outputs) == 1
