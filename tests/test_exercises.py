"""The exercise loader: ARMSTRONG_UTILS selects the implementation; stubs and bad results explain."""

import ast
import os
import re
import textwrap

import numpy as np
import pytest

from armstrong import exercises
from armstrong.arm import Pose
from armstrong.errors import ArmstrongError, ExerciseError, ExerciseNotImplementedError
from armstrong.grading.cases import public_tests
from armstrong.grading.harness import decode_input, encode_input
from armstrong.markers.tag import T_EE_TAG

#: One call per exercise, as the student's function receives it (a Pose, lists, arrays).
STUB_CALLS = {
    test.exercise: tuple(decode_input(encode_input(a)) for a in test.cases[0].args) for test in public_tests()
}


def test_every_exercise_is_listed_and_both_files_define_it():
    assert set(STUB_CALLS) == set(exercises.EXERCISES)
    for path in (exercises.STUDENT_UTILS, exercises.SOLUTIONS_UTILS):
        names = {n.name for n in ast.parse(path.read_text()).body if isinstance(n, ast.FunctionDef)}
        assert names == set(exercises.EXERCISES), path


def test_selection_follows_armstrong_utils(monkeypatch, tmp_path):
    monkeypatch.setenv("ARMSTRONG_UTILS", "solutions")
    assert exercises.utils_path() == exercises.SOLUTIONS_UTILS
    monkeypatch.delenv("ARMSTRONG_UTILS")
    assert exercises.utils_path() == exercises.STUDENT_UTILS
    other = tmp_path / "alice" / "utils.py"
    other.parent.mkdir()
    other.write_text("")
    monkeypatch.setenv("ARMSTRONG_UTILS", str(other.parent))
    assert exercises.utils_path() == other.resolve()
    monkeypatch.setenv("ARMSTRONG_UTILS", str(tmp_path / "missing.py"))
    with pytest.raises(ArmstrongError, match="not a file"):
        exercises.utils_path()


@pytest.mark.parametrize("name", sorted(STUB_CALLS))
def test_every_stub_raises_a_message_naming_the_function_and_the_notebook(name):
    stub = exercises.load("student")
    function = getattr(stub.module, name)
    with pytest.raises(NotImplementedError, match="TODO"):
        function(*STUB_CALLS[name])
    with pytest.raises(ExerciseNotImplementedError) as excinfo:
        getattr(stub, name)(*STUB_CALLS[name])
    assert f"implement {name} in armstrong/utils.py" in str(excinfo.value)
    assert exercises.EXERCISES[name].notebook in str(excinfo.value)


def test_reference_mount_is_the_simulated_rigs_mount():
    np.testing.assert_array_equal(exercises.load("solutions").get_gripper_to_tag(), T_EE_TAG)


def write_utils(tmp_path, body: str):
    path = tmp_path / "utils.py"
    path.write_text(textwrap.dedent(body))
    return exercises.load(path)


def test_bad_results_are_explained(tmp_path):
    ex = write_utils(
        tmp_path,
        """
        import numpy as np
        def get_gripper_to_tag():
            return np.eye(3)
        def get_robot_base_to_ee(pose):
            pass
        def deproject_pixel(u, v, depth_mm, fx, fy, ppx, ppy):
            return [1, 2]
        def camera_to_base(T, p):
            return 1 / 0
        """,
    )
    with pytest.raises(ExerciseError, match=r"got shape \(3, 3\).*fix get_gripper_to_tag"):
        ex.get_gripper_to_tag()
    with pytest.raises(ExerciseError, match="returned None: did you forget the return"):
        ex.get_robot_base_to_ee(Pose.from_xyzr(0, 0, 0, 0))
    with pytest.raises(ExerciseError, match="deproject_pixel"):
        ex.deproject_pixel(0, 0, 1, 1, 1, 0, 0)
    with pytest.raises(ExerciseError, match="raised ZeroDivisionError"):
        ex.camera_to_base(np.eye(4), [0, 0, 0])
    with pytest.raises(ExerciseNotImplementedError, match="has no function get_camera_to_tag"):
        ex.get_camera_to_tag(np.eye(3), [0, 0, 0])


def test_a_file_that_does_not_import_is_explained(tmp_path):
    (tmp_path / "utils.py").write_text("def get_gripper_to_tag(:\n")
    with pytest.raises(ExerciseError, match="syntax error on line 1"):
        exercises.load(tmp_path / "utils.py")


def test_edits_are_picked_up_without_restarting(tmp_path):
    path = tmp_path / "utils.py"
    path.write_text("import numpy as np\ndef get_gripper_to_tag():\n    return np.eye(4)\n")
    assert exercises.load(path).get_gripper_to_tag()[2, 3] == 0
    path.write_text("import numpy as np\ndef get_gripper_to_tag():\n    T = np.eye(4); T[2, 3] = 9\n    return T\n")
    import os

    os.utime(path, ns=(1, 10**18))  # make sure the change is seen even within one mtime tick
    assert exercises.load(path).get_gripper_to_tag()[2, 3] == 9


def test_a_handle_made_once_calls_the_file_as_it_is_now(tmp_path):
    """A notebook's first cell makes ``ex``; the student edits utils.py; the next cell sees the edit."""
    path = tmp_path / "utils.py"
    path.write_text("def rotation_z(angle_deg):\n    raise NotImplementedError('TODO')\n")
    ex = exercises.load(path)  # the first cell, run once
    bound = ex.rotation_z  # even a function taken from the handle earlier stays live
    with pytest.raises(ExerciseNotImplementedError, match="implement rotation_z"):
        ex.rotation_z(90)
    # Same size and same mtime as far as the clock can tell: only the content differs.
    stat = path.stat()
    path.write_text("import numpy as np\ndef rotation_z(angle_deg):\n    return np.eye(3) * 2 - np.eye(3)\n")
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    np.testing.assert_array_equal(ex.rotation_z(90), np.eye(3))
    path.write_text("import numpy as np\ndef rotation_z(angle_deg):\n    return np.diag([1.0, -1.0, -1.0])\n")
    assert bound(0)[1, 1] == -1.0
    with pytest.raises(AttributeError, match="no exercise named 'rotatoin_z'"):
        ex.rotatoin_z  # noqa: B018  (a typo gets the list of exercises)


def test_an_old_file_edited_behind_a_kept_mtime_is_still_reloaded(tmp_path):
    path = tmp_path / "utils.py"
    path.write_text("import numpy as np\ndef rotation_x(angle_deg):\n    return np.eye(3)\n")
    hour_ago = exercises.time.time_ns() - 3600 * 10**9
    os.utime(path, ns=(hour_ago, hour_ago))  # old: its stat alone is trusted
    ex = exercises.load(path)
    assert ex.rotation_x(0)[1, 1] == 1.0
    path.write_text("import numpy as np\ndef rotation_x(angle_deg):\n    return np.diag([1.0, -1, -1])\n")
    os.utime(path, ns=(hour_ago, hour_ago))  # an editor that keeps the mtime: the ctime still moves
    assert ex.rotation_x(0)[1, 1] == -1.0


def test_dict_and_rotation_results_are_checked(tmp_path):
    ex = write_utils(
        tmp_path,
        """
        import numpy as np
        def rotation_x(angle_deg):
            return np.eye(4)
        def rotation_y(angle_deg):
            return np.diag([1.0, 1.0, -1.0])
        """,
    )
    with pytest.raises(ExerciseError, match=r"rotation_x\(\) returned.*fix rotation_x"):
        ex.rotation_x(0)
    with pytest.raises(ExerciseError, match="reflection"):
        ex.rotation_y(0)
    named = exercises.Exercise("stats", "10_methods", "dict", keys=("rms_mm", "max_mm"))
    assert exercises._check_result(named, {"rms_mm": 1, "max_mm": np.float32(2)}) == {"rms_mm": 1.0, "max_mm": 2.0}
    with pytest.raises(ExerciseError, match="expected a dict with the keys rms_mm, max_mm"):
        exercises._check_result(named, {"rms": 1})
    affine = exercises.Exercise("fit", "10_methods", "affine")
    scaled = np.diag([2.0, 1.0, 1.0, 1.0])  # not rigid, still a valid affine map
    np.testing.assert_array_equal(exercises._check_result(affine, scaled.tolist()), scaled)
    projective = scaled.copy()
    projective[3, 0] = 1.0
    with pytest.raises(ExerciseError, match=r"bottom row \[1.0, 0.0, 0.0, 1.0\]"):
        exercises._check_result(affine, projective)


def test_auto_prefers_the_environment_then_the_reference(monkeypatch, tmp_path):
    monkeypatch.delenv("ARMSTRONG_UTILS", raising=False)
    assert exercises.utils_path("auto") == exercises.SOLUTIONS_UTILS  # this checkout has solutions/
    monkeypatch.setattr(exercises, "SOLUTIONS_UTILS", tmp_path / "absent.py")
    assert exercises.utils_path("auto") == exercises.STUDENT_UTILS  # a student bundle has none
    monkeypatch.setenv("ARMSTRONG_UTILS", "student")
    assert exercises.utils_path("auto") == exercises.STUDENT_UTILS


#: Formulas a stub may state because they fix a convention the answer is written in, not its recipe.
CONVENTIONS = {
    "average_transforms": ["R = R_z(rz) @ R_y(ry) @ R_x(rx)"],  # which roll-pitch-yaw angles the slides read
}
#: A formula: something assigned from a matrix product or a linear-algebra routine.
FORMULA = re.compile(r"[\w\]\)]\s*=\s*[^=\n]*(@|\bsvd\b|\bpinv\b|\blstsq\b|\binv\(|\bdet\()")


def _stub_words(node: ast.FunctionDef) -> str:
    """What a stub says to the student: its docstring before the Examples, and its TODO message."""
    prose = (ast.get_docstring(node) or "").split("Examples\n--------")[0]
    todo = [
        n.args[0].value
        for n in ast.walk(node)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "NotImplementedError"
    ]
    return "\n".join([prose, *todo])


def _linalg_calls(node: ast.FunctionDef) -> set[str]:
    """The np.linalg routines a reference body calls (np.linalg.svd -> "svd")."""
    return {
        n.attr
        for n in ast.walk(node)
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Attribute) and n.value.attr == "linalg"
    }


def _names(words: str, routine: str) -> bool:
    """Whether ``words`` name ``routine``: as a call, as ``linalg.routine``, or (a name no sentence uses) at all."""
    bare = routine not in ("det", "inv", "norm")  # "det +1" states a property of the answer, not a recipe
    return bool(re.search(rf"\b{routine}\(|linalg\.{routine}\b" + (rf"|\b{routine}\b" if bare else ""), words))


STUB_NODES = {n.name: n for n in ast.parse(exercises.STUDENT_UTILS.read_text()).body if isinstance(n, ast.FunctionDef)}
REFERENCE_NODES = {
    n.name: n for n in ast.parse(exercises.SOLUTIONS_UTILS.read_text()).body if isinstance(n, ast.FunctionDef)
}


@pytest.mark.parametrize("name", list(STUB_NODES))
def test_no_stub_s_docstring_or_todo_carries_its_exercise_s_recipe(name):
    """Hints, not answers: the recipe lives in the notebook's folded hints (issue 21, item 3)."""
    words = _stub_words(STUB_NODES[name])
    for allowed in CONVENTIONS.get(name, []):
        words = words.replace(allowed, "")
    formula = FORMULA.search(words)
    assert not formula, f"{name}'s stub states a formula: {words[max(0, formula.start() - 20) : formula.end() + 40]!r}"
    named = sorted(r for r in _linalg_calls(REFERENCE_NODES[name]) if _names(words, r))
    assert not named, f"{name}'s stub names the routine{'s' * (len(named) > 1)} its answer uses: {named}"


def test_the_recipe_check_would_catch_the_old_stubs():
    old = '''def fit_rigid_svd(p_from, p_to):
    """Centre both sets; ``R = Vt.T @ diag(1, 1, d) @ U.T``."""
    raise NotImplementedError("TODO (notebook 10): R from svd(H) with det +1; t = c_to - R @ c_from")
'''
    node = ast.parse(old).body[0]
    assert FORMULA.search(_stub_words(node)).group(0).startswith("R = Vt.T @")
    assert "svd" in _linalg_calls(REFERENCE_NODES["fit_rigid_svd"])
    assert _names(_stub_words(node), "svd") and not _names("a rotation (det +1)", "det")


@pytest.mark.parametrize("seed", ["0", "3", "s1998500"])
def test_the_reference_for_a_rig_returns_that_rig_s_drawing_and_is_the_reference_elsewhere(seed, tmp_path):
    from armstrong.markers.tag import mount_for_seed
    from armstrong.settings import seed_from

    source = exercises.reference_for_rig(seed)
    (tmp_path / "utils.py").write_text(source)
    mine = exercises.import_utils(tmp_path / "utils.py")
    np.testing.assert_array_equal(mine.get_gripper_to_tag(), mount_for_seed(seed_from(seed)))
    assert seed == "0" or not np.allclose(mine.get_gripper_to_tag(), T_EE_TAG)  # a turned plate: not the slides'

    def functions(text):
        return {n.name: ast.dump(n) for n in ast.parse(text).body if isinstance(n, ast.FunctionDef)}

    reference, written = functions(exercises.SOLUTIONS_UTILS.read_text()), functions(source)
    assert written.keys() == reference.keys()
    assert [name for name in reference if written[name] != reference[name]] == ["get_gripper_to_tag"]


def test_jobs_running_the_reference_on_a_rig_get_that_rig_s_mount(tmp_path):
    from armstrong.markers.tag import MOUNTS

    np.testing.assert_array_equal(
        exercises.load_on_rig("solutions", 3).get_gripper_to_tag(), MOUNTS["half-turn"].T_ee_tag
    )
    np.testing.assert_array_equal(exercises.load_on_rig("solutions", None).get_gripper_to_tag(), T_EE_TAG)  # hardware
    mine = tmp_path / "utils.py"
    mine.write_text("import numpy as np\ndef get_gripper_to_tag():\n    return np.eye(4)\n")
    np.testing.assert_array_equal(exercises.load_on_rig(mine, 3).get_gripper_to_tag(), np.eye(4))  # a student's own


def test_the_reference_on_a_rig_is_written_where_no_other_user_can_reach_it(tmp_path, monkeypatch):
    import stat
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    exercises._reference_folder.cache_clear()
    shared = tmp_path / "armstrong-reference"  # the old fixed name, made by another user on a shared hub
    shared.mkdir(mode=0o555)
    try:
        ex = exercises.load_on_rig("solutions", 3)
        from armstrong.markers.tag import MOUNTS

        np.testing.assert_array_equal(ex.get_gripper_to_tag(), MOUNTS["half-turn"].T_ee_tag)
        folder = ex.path.parent
        assert folder.parent == tmp_path and folder != shared
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700  # only this user reads or swaps the file it runs
    finally:
        shared.chmod(0o755)
        exercises._reference_folder.cache_clear()
