"""Every example script runs headless and writes its outputs; the walkthrough notebook executes."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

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
}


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


@pytest.mark.slow
def test_walkthrough_notebook_executes():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(EXAMPLES / "paper_walkthrough.ipynb", as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLES.parent)}})
    os.environ.setdefault("PYTHONPATH", str(EXAMPLES.parent))
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4
