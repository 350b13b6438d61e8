"""The suite's isolation: a test file starts on a fresh simulator whatever file ran before it."""

import shutil
import subprocess
import sys
from pathlib import Path

CONFTEST = Path(__file__).with_name("conftest.py")

_LEAVES_A_MESS = """
import os
import armstrong.sim

def test_leaves_the_world_moved_and_a_setting_changed():
    armstrong.sim.reset(7).arm.move_to(220, 30, 20, 10)
    os.environ["ARMSTRONG_SIM_PROFILE"] = "realistic"
    os.environ["ARMSTRONG_SEED"] = "5"
"""

_EXPECTS_A_FRESH_START = """
import os
import armstrong.sim
from armstrong.robots.magician import HOME_POSITION

def test_starts_on_seed_0_at_home_with_the_suite_s_settings():
    world = armstrong.sim.get_world()
    assert world.seed == 0
    assert tuple(world.arm.get_pose().position) == HOME_POSITION
    assert os.environ["ARMSTRONG_SIM_PROFILE"] == "ideal"
    assert "ARMSTRONG_SEED" not in os.environ
"""


def test_a_file_does_not_inherit_the_simulator_or_settings_the_file_before_it_left(tmp_path: Path) -> None:
    shutil.copy(CONFTEST, tmp_path / "conftest.py")
    (tmp_path / "test_a_first.py").write_text(_LEAVES_A_MESS)
    (tmp_path / "test_b_second.py").write_text(_EXPECTS_A_FRESH_START)
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist", "-p", "no:randomly"]
        + ["test_a_first.py", "test_b_second.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "2 passed" in run.stdout
