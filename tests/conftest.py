import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest

import memsgyro_ctrl as mg


@pytest.fixture(scope="session")
def paper():
    return mg.presets.paper()


@pytest.fixture(scope="session")
def printed():
    return mg.presets.paper_as_printed()


@pytest.fixture(scope="session")
def smooth(paper):
    """The paper's loop started on the reference: no stiff transient, for engine comparisons."""
    return paper.replace(x_p0=(0.0, 0.0), x_v0=(4.17, 0.0), name="smooth")
