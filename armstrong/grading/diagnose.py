"""Compare a student's answer with the expected one and name the mistake, if it is a classic.

An :class:`Expected` holds, for one case, the right value and what each classic mistake
returns on the same inputs (computed from the exercise's record and the reference by
:mod:`armstrong.grading.hidden`, or read from the data the release wrote). An answer that
matches a mistake is told it by name, with the hint the record words for that exercise.
Comparison happens here, in the grader's process, on plain numbers the worker sent back;
nothing here computes an exercise's answer.

A **hidden** case (edge or random: ``hidden=True``) is told only what is wrong, in coarse
words: which output, which property (shape, units, direction, orthonormality), never an
expected value nor how far off the answer is (:func:`describe_property`). Two wrong answers
with the same faults get the same words, so resubmitting gives a student nothing to
converge on. Public cases, whose answers the bundle ships anyway, may say how far off.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Tolerances (absolute): rotation entries, translations and points in mm. Loose enough for
#: float32 answers (7 significant digits), tight enough to catch any real mistake.
ROTATION_TOL = 1e-5
TRANSLATION_TOL_MM = 1e-3

#: Mistakes any exercise can make: key -> (what is wrong, what to look at). A record's own
#: mistakes (worded for its exercise) come first; see :mod:`armstrong.grading.records`.
MISTAKES: dict[str, tuple[str, str]] = {
    "missing_bottom_row": (
        "the bottom row [0, 0, 0, 1] is missing (got a 3x4)",
        "start from np.eye(4) and fill in T[:3, :3] and T[:3, 3]",
    ),
    "rotation_only": (
        "a 3x3 came back where a 4x4 transform was expected",
        "return the whole homogeneous matrix, not only its rotation",
    ),
    "transform_not_rotation": (
        "a 4x4 came back where a 3x3 rotation was expected",
        "return only the rotation matrix, shape (3, 3)",
    ),
    "homogeneous_point": (
        "a homogeneous (4,) point came back where (x, y, z) was expected",
        "drop the trailing 1: return p[:3]",
    ),
    "missing_keys": (
        "the result does not have the names asked for",
        "return a dict with exactly the keys the docstring's Returns section lists",
    ),
    "wrong_shape": ("the result has the wrong shape", "the docstring's Returns section says the shape"),
    "nan": (
        "the result contains NaN or infinity",
        "look for a division by zero, an uninitialised array (np.empty) or a NaN input",
    ),
    "not_implemented": (
        "not implemented yet",
        "replace the raise NotImplementedError line in armstrong/utils.py with your code",
    ),
    "missing_function": ("the function is missing from the file", "add it back from the stub (same name)"),
    "raised": ("the function raised an exception", "run it on the inputs shown and read the error"),
    "returned_none": ("the function returned None", "did you forget the return statement?"),
    "not_numbers": ("the result is not an array of numbers", "return a NumPy array (or a nested list of numbers)"),
    "too_big": ("the result is far too big", "the docstring's Returns section says the shape"),
    "timeout": ("the function did not finish in time", "look for a loop that never ends"),
    "crash": ("the function ended the whole process", "do not call sys.exit/os._exit or code that crashes Python"),
    "import_error": ("your utils.py could not be imported", "run `python armstrong/utils.py` and fix the first error"),
    "refused": (
        "the function tried something the grader does not allow",
        "exercises need only NumPy: no files, processes, sockets or introspection",
    ),
    "wrong_values": ("the values are wrong", "compare with the docstring's example, step by step"),
}


@dataclass(frozen=True)
class Expected:
    """What one case should return, and what each classic mistake returns on its inputs.

    Attributes
    ----------
    kind : str
        The exercise's return kind: ``"transform"``, ``"affine"``, ``"rotation"``, ``"point"``
        or ``"dict"`` (see :data:`armstrong.grading.records.KINDS`).
    value : numpy.ndarray
        The right answer (for ``"dict"``, the values in the order of ``keys``).
    mistakes : list of (str, numpy.ndarray)
        ``(mistake key, what it returns)``, most specific first.
    messages : dict
        ``key -> (title, hint)`` for this exercise's own mistakes.
    keys : tuple of str
        For ``"dict"``: the names of the values.
    accepted : list of numpy.ndarray
        Other answers that are right too (e.g. a proper rotation mean beside the angle average).
    complete : callable or None
        ``complete() -> Expected``: the same case with ``mistakes`` and ``accepted`` filled in,
        for one whose alternatives are computed only when an answer is not ``value`` (most
        answers are right, and the alternatives cost most of a hidden case's preparation).
        Picklable when it is a ``functools.partial`` of a module's function.
    """

    kind: str
    value: np.ndarray
    mistakes: list[tuple[str, np.ndarray]] = field(default_factory=list)
    messages: dict[str, tuple[str, str]] = field(default_factory=dict)
    keys: tuple[str, ...] = ()
    accepted: list[np.ndarray] = field(default_factory=list)
    complete: Callable[[], Expected] | None = field(default=None, repr=False, compare=False)

    def alternatives(self) -> Expected:
        """This case with its mistakes' values and the other right answers (computed now if they were deferred)."""
        return self if self.complete is None else self.complete()

    def words(self, key: str) -> tuple[str, str]:
        """``(title, hint)`` of a mistake: the exercise's own wording, else the generic one."""
        return self.messages.get(key) or MISTAKES[key]


@dataclass
class Verdict:
    """The result of one case: passed or not, the mistake's key, its words and details."""

    passed: bool
    mistake: str = ""
    detail: str = ""
    title: str = ""
    hint: str = ""

    def __post_init__(self) -> None:
        if self.mistake and not self.title:
            self.title, self.hint = MISTAKES[self.mistake]
        if self.passed and not self.title:
            self.title = "correct"

    def message(self) -> str:
        """One paragraph for a student: what is wrong, why it matters, what to look at."""
        if self.passed:
            return "correct"
        text = f"{self.title}" + (f" ({self.detail})" if self.detail else "")
        return f"{text}. Hint: {self.hint}."


def _near(a: np.ndarray, b: np.ndarray, atol: float, rtol: float = 0.0) -> bool:
    """``np.allclose`` without its overhead (the judge compares thousands of candidates)."""
    return bool((np.abs(a - b) <= atol + rtol * np.abs(b)).all())  # the method: np.all dispatches first


def _close(kind: str, a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or not np.isfinite(a).all():
        return False
    if kind in ("transform", "affine") and a.shape == (4, 4):
        return (
            _near(a[:3, :3], b[:3, :3], ROTATION_TOL)
            and _near(a[:3, 3], b[:3, 3], TRANSLATION_TOL_MM, 1e-7)
            and _near(a[3], b[3], ROTATION_TOL)
        )
    if kind == "rotation" and a.shape == (3, 3):
        return _near(a, b, ROTATION_TOL)
    return _near(a, b, TRANSLATION_TOL_MM, 1e-7)


def _as_answer(expected: Expected, array: np.ndarray) -> np.ndarray:
    """The student's array in the expected shape where the form is only a matter of taste."""
    if expected.kind == "point" and array.size == 3:
        return array.reshape(3)  # (3,), (3, 1) and (1, 3) are all fine for a point
    return array


def _shape_mistake(kind: str, shape: tuple[int, ...]) -> str:
    wanted = {"transform": (4, 4), "affine": (4, 4), "rotation": (3, 3)}.get(kind)
    if kind in ("transform", "affine") and shape != wanted:
        return {(3, 4): "missing_bottom_row", (3, 3): "rotation_only"}.get(shape, "wrong_shape")
    if kind == "rotation" and shape != wanted:
        return "transform_not_rotation" if shape == (4, 4) else "wrong_shape"
    if kind == "point" and int(np.prod(shape)) != 3:
        return "homogeneous_point" if int(np.prod(shape)) == 4 else "wrong_shape"
    if kind == "points" and (len(shape) != 2 or shape[-1:] != (3,)):
        return "wrong_shape"
    return ""


def _dict_answer(expected: Expected, value: dict[str, Any]) -> np.ndarray | Verdict:
    """A ``dict`` result's values in the order of ``expected.keys``, or what is wrong with it."""
    keys = [str(k) for k in value.get("keys", [])]
    if set(keys) != set(expected.keys):
        missing, extra = sorted(set(expected.keys) - set(keys)), sorted(set(keys) - set(expected.keys))
        detail = "; ".join(
            part
            for part in (
                f"missing {', '.join(missing)}" if missing else "",
                f"unexpected {', '.join(extra[:5])}" if extra else "",
            )
            if part
        )
        return Verdict(False, "missing_keys", detail)
    data = dict(zip(keys, value.get("data", []), strict=False))
    return np.array([data[k] for k in expected.keys], dtype=float)


def judge_value(expected: Expected, value: dict[str, Any], *, hidden: bool = False) -> Verdict:
    """Judge what a worker sent back (:func:`~armstrong.grading.harness.encode_output`'s form).

    ``hidden`` words a wrong value coarsely (:func:`describe_property`): no distance.

    Examples
    --------
    >>> import numpy as np
    >>> R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    >>> E = Expected("rotation", R, [("transposed", R.T)], {"transposed": ("turns the wrong way", "check signs")})
    >>> judge_value(E, {"kind": "array", "shape": [3, 3], "data": R.astype(np.float32).ravel().tolist()}).passed
    True
    >>> verdict = judge_value(E, {"kind": "array", "shape": [3, 3], "data": R.T.ravel().tolist()})
    >>> verdict.mistake, verdict.title
    ('transposed', 'turns the wrong way')
    """
    kind = value.get("kind")
    if kind == "none":
        return Verdict(False, "returned_none")
    if kind == "not_numbers":
        return Verdict(False, "not_numbers", f"got {value.get('type')}: {value.get('error')}")
    if kind == "too_big":
        return Verdict(False, "too_big", f"shape {tuple(value.get('shape', ()))}")
    E = np.asarray(expected.value, dtype=float)
    # the shortcut only where the long way would take the reference's numbers as they are (a point
    # expected as (1, 3) is reshaped to (3,) there, and then fails: so here too)
    exact = kind == "array" and expected.kind != "dict" and value.get("shape") == [*E.shape]
    exact = exact and _as_answer(expected, E).shape == E.shape
    if exact and value.get("data") == E.ravel().tolist():
        return Verdict(True)  # the reference's very numbers (most right answers): no tolerance to weigh
    try:
        if expected.kind == "dict":
            if kind != "dict":
                return Verdict(False, "not_numbers", f"got {value.get('type')}, expected a dict")
            answer = _dict_answer(expected, value)
            if isinstance(answer, Verdict):
                return answer
            array = answer
        else:
            if kind != "array":
                return Verdict(False, "not_numbers", f"got {value.get('type')}")
            array = np.array(value["data"], dtype=float).reshape([int(n) for n in value["shape"]])
    except (KeyError, TypeError, ValueError):
        return Verdict(False, "not_numbers", "the worker's reply was not numbers")
    if not np.isfinite(array).all():
        return Verdict(False, "nan")
    answer = _as_answer(expected, array)
    if _close(expected.kind, answer, E):
        return Verdict(True)
    expected = expected.alternatives()
    if any(_close(expected.kind, answer, np.asarray(a)) for a in expected.accepted):
        return Verdict(True)
    for key, candidate in expected.mistakes:
        candidate = np.asarray(candidate, dtype=float)
        if _close(expected.kind, answer, candidate):
            return Verdict(False, key, "", *expected.words(key))
    shape_problem = _shape_mistake(expected.kind, answer.shape)
    if shape_problem or answer.shape != E.shape:
        return Verdict(False, shape_problem or "wrong_shape", f"got shape {array.shape}, expected {E.shape}")
    if hidden:
        return Verdict(False, "wrong_values", describe_property(expected, answer, E))
    return Verdict(False, "wrong_values", _describe_difference(expected, answer, E))


#: How far from 1000 (or 1/1000) a ratio of sizes may be and still read as mm against metres.
_UNIT_SLACK = 0.02


def _units(answer: np.ndarray, E: np.ndarray) -> str:
    """ "looks like metres, not mm" when the answer is the right one over 1000 (or the reverse)."""
    if np.linalg.norm(E) < 1.0:  # a tiny vector's scale says nothing
        return ""
    for factor, words in ((1e-3, "looks like metres, not mm"), (1e3, "is 1000 times too large (mm multiplied again?)")):
        if np.allclose(answer / factor, E, rtol=_UNIT_SLACK, atol=TRANSLATION_TOL_MM):
            return words
    return ""


def _vector_words(name: str, answer: np.ndarray, E: np.ndarray) -> str:
    """What is wrong with a vector, in words: units, the opposite direction, or just wrong."""
    units = _units(answer, E)
    if units:
        return f"{name} {units}"
    if np.linalg.norm(E) > 1.0 and np.allclose(answer, -E, rtol=_UNIT_SLACK, atol=TRANSLATION_TOL_MM):
        return f"{name} points the opposite way"
    return f"{name} is wrong"


def _rotation_words(name: str, R: np.ndarray, R_expected: np.ndarray, rigid: bool = True) -> str:
    """What is wrong with a 3x3 part: not orthonormal, a reflection, transposed, or another rotation."""
    if rigid and not np.allclose(R.T @ R, np.eye(3), atol=1e-4):
        return f"{name} is not orthonormal (R.T @ R is not the identity)"
    if rigid and np.linalg.det(R) < 0:
        return f"{name} is a reflection (det -1), not a rotation"
    if np.allclose(R, R_expected.T, atol=ROTATION_TOL):
        return f"{name} turns the wrong way (it is transposed)"
    return f"{name} is {'another rotation' if rigid else 'wrong'}"


def describe_property(expected: Expected, answer: np.ndarray, E: np.ndarray) -> str:
    """What is wrong with a hidden case's answer: the output and the property, never a number.

    Parameters
    ----------
    expected : Expected
        The case's expectation (its ``kind`` and ``keys``).
    answer, E : numpy.ndarray
        The student's answer and the right one, of the same shape (already checked).

    Returns
    -------
    str
        Coarse words (``"translation looks like metres, not mm"``): the same for every answer
        with the same faults, however near or far it is.

    Examples
    --------
    >>> E = np.eye(4); E[:3, 3] = [100.0, -20.0, 300.0]
    >>> near, far = E.copy(), E.copy()
    >>> near[0, 3] += 0.01; far[0, 3] += 250.0
    >>> describe_property(Expected("transform", E), near, E) == describe_property(Expected("transform", E), far, E)
    True
    >>> metres = E.copy(); metres[:3, 3] /= 1000
    >>> describe_property(Expected("transform", E), metres, E)
    'translation looks like metres, not mm'
    """
    if expected.kind in ("transform", "affine"):
        parts = []
        if not _near(answer[:3, :3], E[:3, :3], ROTATION_TOL):
            parts.append(_rotation_words("rotation part", answer[:3, :3], E[:3, :3], expected.kind == "transform"))
        if not _near(answer[:3, 3], E[:3, 3], TRANSLATION_TOL_MM, 1e-7):
            parts.append(_vector_words("translation", answer[:3, 3], E[:3, 3]))
        if not _near(answer[3], E[3], ROTATION_TOL):
            parts.append("bottom row is not [0, 0, 0, 1]")
        return "; ".join(parts) or "the values are wrong"
    if expected.kind == "rotation":
        return _rotation_words("the rotation", answer, E)
    if expected.kind == "dict":
        wrong = [
            k for k, a, e in zip(expected.keys, answer, E, strict=True) if not _near(a, e, TRANSLATION_TOL_MM, 1e-7)
        ]
        return ", ".join(wrong) + (" is wrong" if len(wrong) == 1 else " are wrong")
    return _vector_words("the point", answer, E)


def _describe_difference(expected: Expected, answer: np.ndarray, E: np.ndarray) -> str:
    if expected.kind in ("transform", "affine"):
        parts = []
        if not np.allclose(answer[:3, :3], E[:3, :3], rtol=0, atol=ROTATION_TOL):
            parts.append(f"rotation part off by up to {np.max(np.abs(answer[:3, :3] - E[:3, :3])):.3g}")
        if not np.allclose(answer[:3, 3], E[:3, 3], rtol=0, atol=TRANSLATION_TOL_MM):
            parts.append(f"translation off by {np.linalg.norm(answer[:3, 3] - E[:3, 3]):.3g} mm")
        if not np.allclose(answer[3], E[3]):
            parts.append(f"bottom row is {np.round(answer[3], 4).tolist()}, not [0, 0, 0, 1]")
        return "; ".join(parts) or "off by a little more than the tolerance"
    if expected.kind == "rotation":
        return f"entries off by up to {np.max(np.abs(answer - E)):.3g}"
    if expected.kind == "dict":
        worst = int(np.argmax(np.abs(answer - E)))
        return f"{expected.keys[worst]} is off by {abs(answer[worst] - E[worst]):.3g}"
    return f"off by {np.linalg.norm(answer - E):.3g} mm"


def judge_outcome(expected: Expected, outcome: Any, *, hidden: bool = False) -> Verdict:
    """Judge one call's :class:`~armstrong.grading.sandbox.CallOutcome` (or the same fields).

    ``hidden``: a hidden case, worded without distances (see :func:`judge_value`).
    """
    status = outcome.status
    refused = f"; it tried: {', '.join(outcome.refused[:3])}" if outcome.refused else ""
    if status == "ok":
        verdict = judge_value(expected, outcome.value or {}, hidden=hidden)
        if not verdict.passed and outcome.refused:
            return Verdict(False, "refused", f"{verdict.title}{refused}")
        return verdict
    if status == "error":
        if outcome.error_type == "NotImplementedError":
            return Verdict(False, "not_implemented")
        if outcome.error_type == "missing":
            return Verdict(False, "missing_function")
        if outcome.refused:
            return Verdict(False, "refused", f"it tried: {', '.join(outcome.refused[:3])}")
        what = f"{outcome.error_type}: {outcome.message}"
        if outcome.error_type == "SystemExit":
            what = "it called sys.exit()"
        return Verdict(False, "raised", what)
    if status == "timeout":
        return Verdict(False, "timeout", outcome.message)
    if status == "import_error":
        return Verdict(False, "import_error", outcome.message)
    return Verdict(False, "crash", outcome.message + refused)
