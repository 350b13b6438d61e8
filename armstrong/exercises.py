"""Which implementation of the workshop's exercises the kit uses, chosen in one place.

``ARMSTRONG_UTILS`` (see ``shared/conventions.md``):

- unset: the student's own ``armstrong/utils.py``;
- ``solutions``: the reference solutions (instructors and the kit's own tests);
- a path to a ``utils.py``: any other file, e.g. a submission being graded.

The library never calls a student's function directly: it goes through :func:`load`, a
live handle (each call runs the file as it is now, imported again when it changed), whose
wrappers turn a stub's ``NotImplementedError`` into "implement ... in armstrong/utils.py
(notebook NN)" and check what comes back, so a half-finished file gives a message a student
can act on instead of a deep traceback. Which exercises there are, and what each returns,
comes from their records (:mod:`armstrong.grading.records`) in the instructors' checkout and
from the release's data (``armstrong/grading/public_checks.json``) in a student bundle.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import importlib.util
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from armstrong import settings
from armstrong.errors import ArmstrongError, ExerciseError, ExerciseNotImplementedError, TransformError
from armstrong.transforms import as_points, as_rotation, as_transform

PACKAGE_DIR = Path(__file__).resolve().parent
STUDENT_UTILS = PACKAGE_DIR / "utils.py"
SOLUTIONS_UTILS = PACKAGE_DIR.parent / "solutions" / "utils.py"
#: The exercise records (instructors' checkout only; ``armstrong release`` drops them).
RECORDS_DIR = PACKAGE_DIR / "grading" / "records"
#: The public checks as data, written by ``armstrong release`` (student bundle only).
PUBLIC_CHECKS = PACKAGE_DIR / "grading" / "public_checks.json"
#: A file modified less than this long ago (ns) is compared by content, not only by its stat.
RACY_NS = 2_000_000_000
#: The layout of that data (the release writes it, the bundle's checks read it).
PUBLIC_CHECKS_FORMAT = 1


@dataclass(frozen=True)
class Exercise:
    """What one exercise function returns and where it is taught (from its record).

    ``returns`` is ``"transform"`` (4, 4, rigid), ``"affine"`` (4, 4, bottom row
    ``[0, 0, 0, 1]``), ``"rotation"`` (3, 3), ``"point"`` (3,), ``"points"`` (N, 3) or
    ``"dict"`` (named floats, ``keys``); ``calls`` are the other exercises it calls.
    """

    name: str
    notebook: str
    returns: str
    keys: tuple[str, ...] = ()
    calls: tuple[str, ...] = ()


def _exercise_table() -> dict[str, Exercise]:
    """The records where this copy has them (a checkout), else the release's data (a bundle)."""
    if RECORDS_DIR.is_dir():
        from armstrong.grading.records import load_records

        entries = [
            {"name": r.name, "notebook": r.notebook, "returns": r.returns, "keys": r.keys, "calls": r.calls}
            for r in load_records().values()
        ]
    elif PUBLIC_CHECKS.is_file():
        entries = json.loads(PUBLIC_CHECKS.read_text(encoding="utf-8"))["exercises"]
    else:
        return {}
    return {
        e["name"]: Exercise(e["name"], e["notebook"], e["returns"], tuple(e["keys"]), tuple(e["calls"]))
        for e in entries
    }


#: The exercises in notebook order: name -> where it is taught, what it returns.
EXERCISES: dict[str, Exercise] = _exercise_table()


def callers(name: str) -> set[str]:
    """The exercises that call ``name``, directly or through another (they fail when it does).

    Examples
    --------
    >>> sorted(callers("get_gripper_to_tag"))
    ['calibration_simplified']
    """
    found: set[str] = set()
    while True:
        more = {other for other, e in EXERCISES.items() if {name, *found} & set(e.calls)} - found
        if not more:
            return found
        found |= more


def utils_path(choice: str | os.PathLike[str] | None = None) -> Path:
    """The ``utils.py`` the kit uses: ``choice``, else ``$ARMSTRONG_UTILS``, else the student's.

    ``choice`` may be ``"student"``, ``"solutions"``, a path, or ``"auto"``: as
    ``$ARMSTRONG_UTILS`` says if set, else the reference solutions if present, else the student's.

    Examples
    --------
    >>> utils_path("solutions").name
    'utils.py'
    """
    value = os.fspath(choice) if choice is not None else settings.UTILS.raw()
    if value == "auto":
        # For whole-job commands (``armstrong demo``): what ARMSTRONG_UTILS says, else the
        # reference where this copy of the kit has one (an instructor's or developer's
        # checkout), else the student's file (a student bundle).
        value = settings.UTILS.raw() or ("solutions" if SOLUTIONS_UTILS.is_file() else "")
    if value in ("", "student"):
        return STUDENT_UTILS
    if value == "solutions":
        if not SOLUTIONS_UTILS.is_file():
            raise ArmstrongError(
                "ARMSTRONG_UTILS=solutions, but this copy of the kit has no solutions/ "
                "(student bundles leave them out). Unset ARMSTRONG_UTILS to use your own utils.py."
            )
        return SOLUTIONS_UTILS
    path = Path(value).expanduser()
    if path.is_dir():
        path = path / "utils.py"
    if not path.is_file():
        raise ArmstrongError(f"ARMSTRONG_UTILS points at {path}, which is not a file")
    return path.resolve()


def import_utils(path: str | os.PathLike[str]) -> ModuleType:
    """Import a ``utils.py`` from a path as a fresh module (not cached in ``sys.modules``)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"armstrong_exercises_{abs(hash(str(path)))}", path)
    if spec is None or spec.loader is None:
        raise ArmstrongError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        raise ExerciseError(f"{path} has a syntax error on line {exc.lineno}: {exc.msg}") from None
    except Exception as exc:  # a student's file may fail in any way on import
        raise ExerciseError(f"importing {path} failed: {type(exc).__name__}: {exc}") from None
    return module


def _check_result(exercise: Exercise, value: Any) -> Any:
    label = f"{exercise.name}() returned"
    if value is None:
        raise ExerciseError(f"{label} None: did you forget the return statement?")
    try:
        if exercise.returns == "transform":
            return as_transform(value, name=label)
        if exercise.returns == "rotation":
            return as_rotation(value, name=label)
        if exercise.returns == "affine":
            return _as_affine(value, label)
        if exercise.returns == "dict":
            return _as_named_floats(exercise, value, label)
        if exercise.returns == "points":
            return as_points(np.atleast_2d(np.asarray(value, dtype=float)), name=label)
        return as_points(np.asarray(value, dtype=float).reshape(-1), name=label)
    except (TransformError, ExerciseError) as exc:
        raise ExerciseError(
            f"{exc} (fix {exercise.name} in armstrong/utils.py; notebook {exercise.notebook} explains it)"
        ) from None


def _as_affine(value: Any, label: str) -> np.ndarray:
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ExerciseError(f"{label} {type(value).__name__}, not a 4x4 array of numbers") from None
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise ExerciseError(f"{label} shape {M.shape}{'' if np.all(np.isfinite(M)) else ' with NaN'}, expected (4, 4)")
    if not np.allclose(M[3], [0.0, 0.0, 0.0, 1.0]):
        raise ExerciseError(f"{label} a bottom row {M[3].round(4).tolist()}, expected [0, 0, 0, 1]")
    return M


def _as_named_floats(exercise: Exercise, value: Any, label: str) -> dict[str, float]:
    if not isinstance(value, dict) or set(value) != set(exercise.keys):
        got = sorted(map(str, value)) if isinstance(value, dict) else type(value).__name__
        raise ExerciseError(f"{label} {got}, expected a dict with the keys {', '.join(exercise.keys)}")
    try:
        return {key: float(value[key]) for key in exercise.keys}
    except (TypeError, ValueError):
        raise ExerciseError(f"{label} a dict whose values are not all numbers") from None


class Exercises:
    """The exercise functions of one ``utils.py``, live: every call runs the file as it is now.

    Attributes are the wrapped functions, e.g. ``load().get_robot_base_to_ee(pose)``. The file
    is imported again whenever its content changes, so a notebook's ``ex = load()``, made
    once, calls what the student saved last, with no cell to re-run. The wrappers explain
    stubs and check what comes back.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._stamp: tuple[int, ...] = ()
        self._digest = b""
        self._module: ModuleType | None = None

    @property
    def module(self) -> ModuleType:
        """The file's module as it is now (imported again if the file changed since last time)."""
        try:
            stat = self.path.stat()
            stamp = (stat.st_mtime_ns, stat.st_ctime_ns, stat.st_size, stat.st_ino)
            # Trust an unchanged stat unless the file is young enough that a second write could
            # have landed in the same clock tick (git's "racily clean" rule): then compare content.
            racy = time.time_ns() - stat.st_mtime_ns < RACY_NS
            if self._module is not None and stamp == self._stamp and not racy:
                return self._module
            digest = hashlib.sha256(self.path.read_bytes()).digest()
        except OSError as exc:
            raise ExerciseError(f"cannot read {self.path}: {exc.strerror}") from None
        if self._module is None or digest != self._digest:
            self._module = import_utils(self.path)
            self._digest = digest
        self._stamp = stamp
        return self._module

    def __dir__(self) -> list[str]:
        return [*super().__dir__(), *EXERCISES]

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if name not in EXERCISES:
            raise AttributeError(f"no exercise named {name!r}; the exercises are: {', '.join(EXERCISES)}")
        return self._wrap(name)

    def _wrap(self, name: str) -> Callable[..., Any]:
        exercise = EXERCISES[name]
        where = "armstrong/utils.py" if self.path == STUDENT_UTILS else str(self.path)
        current = getattr(self.module, name, None)

        @functools.wraps(current if callable(current) else _missing)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            function = getattr(self.module, name, None)  # the file as it is at this call
            if not callable(function):
                raise ExerciseNotImplementedError(f"{where} has no function {name}(); add it back from the bundle")
            try:
                value = function(*args, **kwargs)
            except NotImplementedError:
                raise ExerciseNotImplementedError(
                    f"implement {name} in {where} first (notebook {exercise.notebook} walks you through it)"
                ) from None
            except ArmstrongError:
                raise
            except Exception as exc:
                raise ExerciseError(
                    f"{name} in {where} raised {type(exc).__name__}: {exc} "
                    f"(notebook {exercise.notebook} has a check cell for it)"
                ) from exc
            return _check_result(exercise, value)

        return wrapper


def _missing(*args: Any, **kwargs: Any) -> None:
    """Placeholder for a function missing from a student's file."""


@functools.lru_cache(maxsize=8)
def _handle(path: Path) -> Exercises:
    return Exercises(path)


def load(choice: str | os.PathLike[str] | None = None) -> Exercises:
    """The exercises the kit uses (see the module docstring): a live handle on that file.

    The handle imports the file again whenever it changes, so it never goes stale. The file
    is imported now too, so that one that does not import says so at once.

    Examples
    --------
    >>> from armstrong.arm import Pose
    >>> ex = load("solutions")
    >>> ex.get_robot_base_to_ee(Pose.from_xyzr(200, 0, 50, 0))[:3, 3]
    array([200.,   0.,  50.])
    """
    handle = _handle(utils_path(choice))
    handle.module  # noqa: B018  (import it now: a broken file is reported here)
    return handle


def describe(choice: str | os.PathLike[str] | None = None) -> str:
    """One line for a banner: which ``utils.py`` is in use."""
    path = utils_path(choice)
    if path == STUDENT_UTILS:
        return f"your exercises ({path})"
    if path == SOLUTIONS_UTILS:
        return f"the reference solutions ({path})"
    return f"{path} (ARMSTRONG_UTILS)"


def reference_for_rig(seed: int | str) -> str:
    """The reference solutions as a student at simulated rig ``seed`` writes them (instructors only).

    The reference's ``get_gripper_to_tag`` is the slides' mount, a NumPy constant: the answer of
    seed 0 and of a lab without a rig file. A student at another rig reads that rig's drawing
    (notebook 05) and writes it as a constant; this is that submission, for what runs the
    reference as if it were a student there (the seed sweep, tests grading it as a student id).

    Parameters
    ----------
    seed : int or str
        The rig: a seed or a student id (:func:`armstrong.settings.seed_from`).

    Returns
    -------
    str
        The source of ``solutions/utils.py`` with ``get_gripper_to_tag`` returning the rig's
        drawing, :func:`armstrong.markers.tag.mount_for_seed` (``T_ee_tag``, 4x4, mm).

    Examples
    --------
    >>> "return np.array([[-1.0, 0.0, 0.0, 30.0]," in reference_for_rig(0)
    True
    """
    import ast

    from armstrong.markers.tag import mount_for_seed

    if not SOLUTIONS_UTILS.is_file():
        raise ArmstrongError(f"the reference solutions ({SOLUTIONS_UTILS}) are not in this copy of the kit")
    source = SOLUTIONS_UTILS.read_text(encoding="utf-8")
    (node,) = [n for n in ast.parse(source).body if getattr(n, "name", None) == "get_gripper_to_tag"]
    T_ee_tag = (mount_for_seed(settings.seed_from(seed)) + 0.0).round(6).tolist()
    mine = [
        "def get_gripper_to_tag():",
        f'    """Practice 2: ``T_ee_tag`` (mm), read off the drawing of rig {seed!r} (notebook 05)."""',
        f"    return np.array({T_ee_tag})",
    ]
    lines = source.splitlines()
    return "\n".join([*lines[: node.lineno - 1], *mine, *lines[node.end_lineno :]]) + "\n"


def load_on_rig(choice: str | os.PathLike[str] | None, seed: int | str | None) -> Exercises:
    """:func:`load`, but the kit's reference solutions on simulated rig ``seed`` as a student there writes them.

    A job that runs the reference on a rig (``armstrong demo``, ``armstrong calibrate`` on a
    simulated recording) needs that rig's mount, not the slides' constant: it gets
    :func:`reference_for_rig`, written once per process to a private temporary folder (made
    with mode 0700 and removed at exit, so users sharing a hub's ``/tmp`` never share it).
    Any other file, and ``seed`` ``None`` (the hardware: the lab's mount), is :func:`load`'s.

    Examples
    --------
    >>> load_on_rig("solutions", 3).get_gripper_to_tag()[:3, :3].diagonal()   # seed 3: the half-turned plate
    array([ 1., -1., -1.])
    """
    path = utils_path(choice)
    if seed is None or path != SOLUTIONS_UTILS:
        return load(choice)
    source = reference_for_rig(seed)
    mine = _reference_folder() / f"utils_{hashlib.sha256(source.encode()).hexdigest()[:16]}.py"
    if not mine.is_file():
        mine.write_text(source, encoding="utf-8")
    return load(mine)


@functools.cache
def _reference_folder() -> Path:
    """This process's private folder for :func:`load_on_rig`'s files, removed when it exits."""
    folder = tempfile.mkdtemp(prefix="armstrong-reference-")
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return Path(folder)
