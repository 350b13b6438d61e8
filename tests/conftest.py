"""Shared test setup: the kit runs with the reference solutions, headless, on the simulator."""

import os
import shutil
from pathlib import Path
from typing import NamedTuple

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["ARMSTRONG_UTILS"] = "solutions"
os.environ["ARMSTRONG_BACKEND"] = "sim"
os.environ.pop("ARMSTRONG_SEED", None)
# The mechanics of the simulator are tested on the ideal rig (no systematic errors); tests about
# the realistic profile and its faults ask for them by argument (sim.reset(profile=..., faults=...)).
os.environ["ARMSTRONG_SIM_PROFILE"] = "ideal"
os.environ.pop("ARMSTRONG_SIM_FAULTS", None)
_SUITE_SETTINGS = {name: value for name, value in os.environ.items() if name.startswith("ARMSTRONG_")}

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


class WorkshopRun(NamedTuple):
    """The workshop's notebooks after one run: the folder they ran in, and each by its stem."""

    folder: Path
    notebooks: dict


@pytest.fixture(scope="session")
def workshop_run(tmp_path_factory) -> WorkshopRun:
    """The workshop's notebooks run once, in order, as a student runs them: seed 0, realistic rig, solutions.

    Executing them all takes minutes, so the tests that read their outputs (the site, the text's
    claims, run-to-run repeatability) share this one run.
    """
    import nbformat

    from armstrong.teaching.site import execute_notebooks, notebook_paths

    folder = tmp_path_factory.mktemp("workshop") / "notebooks"
    shutil.copytree(NOTEBOOKS, folder, ignore=shutil.ignore_patterns("*.jsonl", "calibration.json", ".ipynb_*"))
    staged = notebook_paths(folder)
    execute_notebooks(staged, profile="realistic")  # seed 0: the notebooks' own setup(seed="0")
    return WorkshopRun(folder, {path.stem: nbformat.read(path, as_version=4) for path in staged})


@pytest.fixture(autouse=True, scope="module")
def _fresh_simulator() -> None:
    """Each test file starts on a fresh simulator and the suite's settings, whatever ran before it.

    Under xdist a file may follow any other on its worker; without this, a test that relies on
    the world as it finds it (the seed, the arm's pose, an ``ARMSTRONG_*`` variable another
    file set) passes or fails by the schedule.
    """
    import armstrong.sim
    import armstrong.sim.eye_in_hand

    for name in [name for name in os.environ if name.startswith("ARMSTRONG_")]:
        if name not in _SUITE_SETTINGS:
            del os.environ[name]
    os.environ.update(_SUITE_SETTINGS)
    armstrong.sim._world = None
    armstrong.sim.eye_in_hand._world = None


def pytest_collection_modifyitems(items: list) -> None:
    """With pytest-xdist (``-n auto --dist loadgroup``), keep each file's tests on one worker.

    A file's module fixtures (a graded batch, a built site) then run once, not once per worker;
    the tests that read the shared notebook run go together, so that run happens once too.
    """
    for item in items:
        group = "workshop_run" if "workshop_run" in getattr(item, "fixturenames", ()) else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(group))
