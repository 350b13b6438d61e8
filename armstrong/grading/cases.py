"""What the checks feed the exercise functions: cases, tests (groups of cases), and the public ones.

A :class:`Case` is one call: an exercise and its arguments as plain Python values (a pose is
a dict ``{"x", "y", "z", "r"}``, arrays are NumPy arrays, a tuple becomes a list for the
student), so the same case can be sent to a worker
(:func:`armstrong.grading.harness.encode_input`). A :class:`Test` is a named group of cases
worth some points: one row of Gradescope's results, one column of ``grades.csv``.

The **public** tests (the same for everyone: what ``armstrong check``, the bundle's pytest and
the notebooks' check cells run) are data: inputs, expected values and each classic mistake's
values, written by ``armstrong release`` from the records and the reference into
``armstrong/grading/public_checks.json``. This module only reads them; nothing here computes
an answer. In the instructors' checkout (which has the records) the same data is computed on
the fly by :mod:`armstrong.grading.publish`. The hidden tests are in
:mod:`armstrong.grading.hidden`, which the bundle leaves out.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armstrong.errors import ArmstrongError
from armstrong.exercises import PUBLIC_CHECKS, PUBLIC_CHECKS_FORMAT, RECORDS_DIR
from armstrong.grading.diagnose import Expected
from armstrong.grading.harness import encode_input, pack_array


@dataclass(frozen=True)
class Case:
    """One call of an exercise function: ``exercise(*args)``; ``label`` says what it tests.

    ``mount`` names the rig's tag mount a case is made on, where that matters (see
    :class:`~armstrong.grading.records.Example`).
    """

    id: str
    exercise: str
    args: tuple[Any, ...]
    label: str = ""
    mount: str = ""

    @functools.cached_property
    def wire(self) -> str:
        """The arguments as the JSON text a worker reads (:func:`~armstrong.grading.harness.encode_input`'s
        packed form), made once per case: a batch shares its public and edge cases'.

        Examples
        --------
        >>> Case("c", "rotation_z", (90.0,)).wire
        '[{"t": "float", "v": 90.0}]'
        """
        return "[" + ", ".join(packed_json(a) for a in self.args) + "]"


def packed_json(value: Any) -> str:
    """``json.dumps(encode_input(value, packed=True))``, the same text, written directly (a third of the cost).

    Examples
    --------
    >>> packed_json((2, {"x": 1, "y": 2, "z": 3, "r": 4}))
    '{"t": "list", "v": [{"t": "float", "v": 2.0}, {"t": "pose", "v": [1.0, 2.0, 3.0, 4.0]}]}'
    """
    if isinstance(value, dict) and set(value) == {"x", "y", "z", "r"}:
        return '{"t": "pose", "v": [' + ", ".join(_number(value[k]) for k in "xyzr") + "]}"
    if isinstance(value, (int, float)):
        return '{"t": "float", "v": ' + _number(value) + "}"
    if isinstance(value, tuple):
        return '{"t": "list", "v": [' + ", ".join(packed_json(v) for v in value) + "]}"
    if isinstance(value, dict):  # a scripted rig: its description as JSON writes it
        return json.dumps(encode_input(value, packed=True))
    return json.dumps(pack_array(value))


def _number(value: Any) -> str:
    """A number as ``json.dumps`` writes a float (``NaN`` and ``Infinity`` for the non-finite)."""
    number = float(value)
    if number != number:
        return "NaN"
    if number in (math.inf, -math.inf):
        return "Infinity" if number > 0 else "-Infinity"
    return float.__repr__(number)


@dataclass
class Test:
    """A named group of cases worth ``points``; the score is the share of cases passed."""

    name: str
    exercise: str
    points: float
    kind: str  # "public", "edge" or "random"
    cases: list[Case] = field(default_factory=list)
    time_limit_s: float = 2.0


def seed_for(student_id: str) -> int:
    """A reproducible 64-bit seed from a student id (not Python's salted ``hash``).

    Examples
    --------
    >>> seed_for("alice") == seed_for("alice") != seed_for("bob")
    True
    """
    return int.from_bytes(hashlib.sha256(f"armstrong:{student_id}".encode()).digest()[:8], "big")


def plain(data: dict[str, Any]) -> Any:
    """An argument back from :func:`~armstrong.grading.harness.encode_input`'s form, as plain data.

    Examples
    --------
    >>> plain({"t": "pose", "v": [200, 0, 50, 90]})
    {'x': 200.0, 'y': 0.0, 'z': 50.0, 'r': 90.0}
    >>> plain({"t": "list", "v": [{"t": "float", "v": 1}]})
    (1.0,)
    """
    kind, value = data["t"], data["v"]
    if kind == "pose":
        return dict(zip("xyzr", map(float, value), strict=True))
    if kind == "float":
        return float(value)
    if kind == "rig":
        return {"scripted_rig": value}
    if kind == "list":
        return tuple(plain(v) for v in value)
    return np.array(value, dtype=float)


def show(value: Any, limit: int = 16) -> str:
    """A case's argument or expected value on one line, for a student: small arrays in full, big ones by shape.

    Examples
    --------
    >>> show({"x": 200.0, "y": 0.0, "z": 50.0, "r": 90.0}), show(np.eye(2)), show(np.zeros((60, 80)))
    ('pose(x=200, y=0, z=50, r=90)', '[[1, 0], [0, 1]]', 'an array of shape (60, 80)')
    >>> show((np.eye(4), np.eye(4)))
    'a list of 2 arrays of shape (4, 4)'
    """
    if isinstance(value, dict) and set(value) == {"x", "y", "z", "r"}:
        return "pose(" + ", ".join(f"{k}={value[k]:g}" for k in "xyzr") + ")"
    if isinstance(value, dict):  # e.g. a scripted rig's description
        return f"a {value.get('part', 'description')} ({len(value)} fields)"
    if isinstance(value, (int, float, np.floating)):
        return f"{float(value):g}"
    if isinstance(value, tuple):
        shapes = {np.shape(v) for v in value}
        if len(value) > 3 or len(shapes) == 1 and all(isinstance(v, np.ndarray) for v in value):
            return f"a list of {len(value)} " + (f"arrays of shape {shapes.pop()}" if len(shapes) == 1 else "items")
        return "[" + ", ".join(show(v, limit) for v in value) + "]"
    array = np.asarray(value, dtype=float)
    if array.size > limit:
        return f"an array of shape {array.shape}"
    rounded = np.round(array, 4) + 0.0
    if 0 in array.shape:  # NumPy's own way of writing an empty array
        return " ".join(np.array2string(rounded, separator=", ").split())
    return _nested(rounded.tolist())


def _nested(value: Any) -> str:
    """Numbers as ``np.array2string(..., separator=", ", formatter={"float": "{:g}".format})`` writes them
    on one line, without its layout pass (a tenth of its cost: feedback shows inputs of every failing test)."""
    return "[" + ", ".join(map(_nested, value)) + "]" if isinstance(value, list) else f"{value:g}"


def show_inputs(args: tuple[Any, ...]) -> str:
    """A case's inputs on one line, for feedback (public and hidden: inputs are never the answer).

    Examples
    --------
    >>> show_inputs(({"x": 1.0, "y": 2.0, "z": 3.0, "r": 90.0}, 2.5)), show_inputs(())
    ('pose(x=1, y=2, z=3, r=90), 2.5', 'none')
    """
    return ", ".join(show(a) for a in args) if args else "none"


def public_data() -> dict[str, Any]:
    """The public checks as data: the release's file in a bundle, computed from the records in a checkout.

    Raises
    ------
    ArmstrongError
        If this copy of the kit has neither, or the file is of another format.
    """
    if RECORDS_DIR.is_dir():
        from armstrong.grading.publish import public_data as computed

        return computed()
    try:
        data = json.loads(PUBLIC_CHECKS.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ArmstrongError(
            f"the public checks ({PUBLIC_CHECKS}) cannot be read ({exc}): download the student kit again"
        ) from None
    if data.get("format") != PUBLIC_CHECKS_FORMAT:
        raise ArmstrongError(
            f"{PUBLIC_CHECKS} is of format {data.get('format')}, this kit reads {PUBLIC_CHECKS_FORMAT}"
        )
    return data


def current_mount() -> str:
    """The name of the tag mount of the rig in use: the lab's on hardware, the simulated rig's on the sim.

    Examples
    --------
    >>> current_mount()   # seed 0: the lab's mount, the slides' unless a rig file says otherwise
    'slides'
    """
    from armstrong import settings
    from armstrong.backend import resolve
    from armstrong.markers.tag import lab_mount, mount_for_seed, mount_name

    if resolve() == "hardware":
        return mount_name(lab_mount())
    from armstrong.settings import seed_from

    return mount_name(mount_for_seed(seed_from(settings.SEED.get())))


def public_tests(data: dict[str, Any] | None = None, mount: str | None = None) -> list[Test]:
    """The public tests: the same for every student (but a rig fact's: their rig's), what ``armstrong check`` runs.

    ``mount`` (default :func:`current_mount`) picks, for an exercise whose answer is a fact
    of the rig (Practice 2's mount), the one case of that rig.

    Examples
    --------
    >>> [t.name for t in public_tests()][:2]
    ['rotation_x: public examples', 'rotation_y: public examples']
    """
    data = public_data() if data is None else data
    mount = current_mount() if mount is None else mount
    tests = []
    for exercise in data["exercises"]:
        name = exercise["name"]
        test = Test(
            f"{name}: public examples", name, exercise["public_points"], "public", time_limit_s=exercise["time_limit_s"]
        )
        test.cases = [
            Case(f"{name}/public/{index}", name, tuple(plain(a) for a in case["args"]), case["label"], mount)
            for index, case in enumerate(exercise["cases"])
            if case.get("mount", mount) == mount
        ]
        tests.append(test)
    return tests


def public_expected(data: dict[str, Any] | None = None) -> dict[str, Expected]:
    """Case id -> :class:`~armstrong.grading.diagnose.Expected` of every public case, from the data."""
    data = public_data() if data is None else data
    found = {}
    for exercise in data["exercises"]:
        messages = {key: (title, hint) for key, (title, hint) in exercise["messages"].items()}
        for index, case in enumerate(exercise["cases"]):
            found[f"{exercise['name']}/public/{index}"] = Expected(
                exercise["returns"],
                np.array(case["expected"], dtype=float),
                [(key, np.array(value, dtype=float)) for key, value in case["mistakes"]],
                messages,
                tuple(exercise["keys"]),
                [np.array(value, dtype=float) for value in case.get("accepted", [])],
            )
    return found
