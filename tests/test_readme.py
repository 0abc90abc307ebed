"""The README's tour runs as written, and its quickstart is what CI runs."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_readme_tour_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "run.npz").exists()


def test_readme_quickstart_is_the_ci_command():
    text = (ROOT / "README.md").read_text()
    block = re.findall(r"```bash\n(.*?)```", text, re.S)[0].strip().splitlines()
    assert block[0] == "python -m pip install -e . && memsgyro reproduce --out results"
    assert block[1] == 'python -m pip install -e ".[test]" && python -m pytest'
    assert block[1] in (ROOT / ".ci" / "run").read_text()
