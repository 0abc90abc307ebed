"""The README's tour runs as written, and its quickstart is what CI runs."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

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
    assert (tmp_path / "run.npz").exists()


def test_readme_quickstart_is_the_ci_command():
    text = (ROOT / "README.md").read_text()
    block = re.findall(r"```bash\n(.*?)```", text, re.DOTALL)[0].strip().splitlines()
    assert block[0] == "python -m pip install -e . && memsgyro reproduce --out results"
    assert block[1] == 'python -m pip install -e ".[test]" && python -m pytest'
    assert block[1] in (ROOT / ".ci" / "run").read_text()
