"""The package's namespace: what ``import memsgyro_ctrl`` loads, and that every public name resolves."""

import subprocess
import sys

import memsgyro_ctrl as mg


def _run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_import_leaves_python_control_and_matplotlib_until_first_use():
    out = _run("import sys, memsgyro_ctrl as mg; cfg = mg.presets.paper(); "
               "print(sorted(m for m in ('control', 'matplotlib', 'scipy.signal', 'pandas') if m in sys.modules)); "
               "mg.build_closed_loop(cfg); print('control' in sys.modules)")
    assert out.splitlines() == ["[]", "True"]


def test_every_public_name_resolves_and_functions_stay_functions_after_their_modules_load():
    out = _run("import memsgyro_ctrl as mg, memsgyro_ctrl.simulate, memsgyro_ctrl.kernel_block; "
               "from memsgyro_ctrl.simulate import structure_diagram; "
               "print(callable(mg.simulate) and not isinstance(mg.simulate, type(mg)), "
               "callable(mg.kernel_block) and not isinstance(mg.kernel_block, type(mg)))")
    assert out == "True True"
    for name in mg.__all__:
        assert getattr(mg, name) is not None, name
    assert set(mg.__all__) <= set(dir(mg))
    assert mg.simulate.__module__ == "memsgyro_ctrl.simulate" and mg.KernelBlock.__name__ == "KernelBlock"
