"""The Examples sections of the core docstrings run as doctests."""

import doctest
import importlib

import pytest

MODULES = ["memsgyro_ctrl.params", "memsgyro_ctrl.presets", "memsgyro_ctrl.closed_loop", "memsgyro_ctrl.simulate",
           "memsgyro_ctrl.kernel_block", "memsgyro_ctrl.compiler", "memsgyro_ctrl.result",
           "memsgyro_ctrl.rate", "memsgyro_ctrl.blocks.rate", "memsgyro_ctrl.blocks.sensors", "memsgyro_ctrl.study.rate"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0
