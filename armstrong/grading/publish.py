"""Turn the records and the reference into expected values and data (instructors only).

For a case, :func:`expect` runs the reference (``solutions/utils.py``) on its inputs and the
record's mistake variants on the same inputs: an :class:`~armstrong.grading.diagnose.Expected`.
:func:`public_data` does that for every public case and returns it as plain JSON data: what
``armstrong release`` writes into the student bundle (``armstrong/grading/public_checks.json``),
so that the bundle's checks compare with data and never compute an answer. In the
instructors' checkout the checks use the same data, computed here on the fly.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import math
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from armstrong.errors import ArmstrongError
from armstrong.exercises import PUBLIC_CHECKS_FORMAT, SOLUTIONS_UTILS, import_utils
from armstrong.grading.diagnose import Expected
from armstrong.grading.harness import encode_input
from armstrong.grading.records import Record, load_records

#: Share of an exercise's points for its public, edge-case and random tests.
SHARES = {"public": 0.2, "edge": 0.3, "random": 0.5}


@functools.lru_cache(maxsize=2)
def _reference(stamp: tuple[int, ...]) -> Any:
    return import_utils(SOLUTIONS_UTILS)


def reference_stamp() -> tuple[int, ...]:
    """What tells one version of ``solutions/utils.py`` from the next (for caches)."""
    try:
        stat = SOLUTIONS_UTILS.stat()
    except OSError:
        raise ArmstrongError("the reference solutions/utils.py is not in this copy of the kit") from None
    return stat.st_mtime_ns, stat.st_ctime_ns, stat.st_size, stat.st_ino


def reference() -> Any:
    """The reference solutions module, re-imported when the file changes."""
    return _reference(reference_stamp())


def as_value(record: Record, value: Any) -> np.ndarray:
    """A return value as the float array the judge compares (a ``dict``'s values in ``keys`` order)."""
    if record.returns == "dict" and isinstance(value, dict):
        return np.array([float(value[k]) for k in record.keys])
    return np.asarray(value, dtype=float)


def _forms(result: Any) -> list[Any]:
    if result is None:
        return []
    return list(result) if isinstance(result, list) else [result]


_ON_RIG = threading.Lock()


def received(value: Any) -> Any:
    """An argument as a worker receives it: ``decode_input(encode_input(value, packed=True))``, without the text.

    The same types and the same bits (an array as a fresh C-ordered float64 copy, a pose as
    ``Pose``, a tuple as a list), at a fifth of the round trip's cost.

    Examples
    --------
    >>> received(({"x": 1, "y": 2, "z": 3, "r": 90}, [1, 2]))[1]
    array([1., 2.])
    """
    if isinstance(value, dict) and set(value) == {"x", "y", "z", "r"}:
        from armstrong.arm import Pose

        return Pose.from_xyzr(*(float(value[k]) for k in "xyzr"))
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, tuple):
        return [received(v) for v in value]
    if isinstance(value, dict) and "scripted_rig" in value:  # its world is built from the numbers of its spec
        from armstrong.scripted_rig import rig_part

        return rig_part(value["scripted_rig"])
    return np.array(value, dtype=float, order="C")


def reference_answer(
    record: Record,
    args: tuple[Any, ...],
    mount: str = "",
    *,
    module: Any = None,
    drawings: dict[str, np.ndarray] | None = None,
) -> Any:
    """The reference's answer to ``record.name(*args)``; with ``mount``, on a rig carrying that mount.

    A student's ``get_gripper_to_tag`` returns their own rig's mount drawing, and their
    ``calibration_simplified`` calls it; so does the reference's, and on a rig with ``mount``
    (a name of :func:`armstrong.markers.tag.mounts_in_use`) it returns that rig's drawing.
    ``module`` (default :func:`reference`) and ``drawings`` (default ``mounts_in_use()``) let
    a caller with many cases look them up once.

    Examples
    --------
    >>> from armstrong.grading.records import load_records
    >>> reference_answer(load_records()["get_gripper_to_tag"], (), "half-turn")[:3, :3].diagonal()
    array([ 1., -1., -1.])
    """
    live = [received(a) for a in args]
    module = reference() if module is None else module
    if not mount:
        return getattr(module, record.name)(*live)
    from armstrong.markers.tag import mounts_in_use

    drawing = (mounts_in_use() if drawings is None else drawings)[mount]
    with _ON_RIG:  # the reference is one module: one rig at a time
        own = module.get_gripper_to_tag
        module.get_gripper_to_tag = lambda: drawing.copy()
        try:
            return getattr(module, record.name)(*live)
        finally:
            module.get_gripper_to_tag = own


def expect(
    record: Record,
    args: tuple[Any, ...],
    mount: str = "",
    *,
    deferred: bool = False,
    module: Any = None,
    drawings: dict[str, np.ndarray] | None = None,
) -> Expected:
    """The reference's answer to ``record.name(*args)`` and each of the record's mistakes' answers.

    With ``mount`` (the case's rig, see :class:`~armstrong.grading.records.Example`) both are
    computed on a rig carrying that mount (:func:`reference_answer`,
    :func:`~armstrong.grading.records.build.on_mount`). ``deferred`` leaves the mistakes'
    answers and the other accepted ones to be computed when a student's answer is not the
    reference's (:meth:`~armstrong.grading.diagnose.Expected.alternatives`): most are, and
    those cost three times the reference's answer. ``module`` and ``drawings`` are
    :func:`reference_answer`'s.

    Examples
    --------
    >>> from armstrong.grading.records import load_records
    >>> E = expect(load_records()["rotation_z"], (30.0,))
    >>> E.kind, E.value.shape, E.mistakes[0][0]
    ('rotation', (3, 3), 'transposed')
    >>> later = expect(load_records()["rotation_z"], (30.0,), deferred=True)
    >>> later.mistakes, later.alternatives().mistakes[0][0]
    ([], 'transposed')
    """
    value = as_value(record, reference_answer(record, args, mount, module=module, drawings=drawings))
    if deferred:  # by name: a record's functions do not pickle (a preparing process sends it)
        complete = functools.partial(_alternatives_of, record.name, args, mount, value)
        return Expected(record.returns, value, messages=_messages(record), keys=record.keys, complete=complete)
    return _alternatives(record, args, mount, value)


def _messages(record: Record) -> dict[str, tuple[str, str]]:
    return {m.key: (m.title, m.hint) for m in record.mistakes}


def _alternatives_of(name: str, args: tuple[Any, ...], mount: str, value: np.ndarray) -> Expected:
    """A deferred case's whole :class:`Expected`, each answer computed only when the judge reads it
    (:class:`OnDemand`): a wrong answer that is the first mistake costs only the accepted ones and it."""
    return _alternatives(load_records()[name], args, mount, value, on_demand=True)


class OnDemand(Sequence):
    """A sequence whose items are computed as they are read, in order, and kept.

    Examples
    --------
    >>> made = []
    >>> items = OnDemand(made.append(n) or n for n in range(5))
    >>> next(n for n in items if n == 1), made
    (1, [0, 1])
    >>> items[3], len(items), list(items) == made == [0, 1, 2, 3, 4]
    (3, 5, True)
    """

    def __init__(self, items: Iterable[Any]) -> None:
        self._made: list[Any] = []
        self._pending = iter(items)

    def _make(self, count: float) -> None:
        """Compute items until ``count`` are made (or all are)."""
        while len(self._made) < count:
            try:
                self._made.append(next(self._pending))
            except StopIteration:
                return

    def __iter__(self) -> Iterator[Any]:
        index = 0
        while True:
            self._make(index + 1)
            if index >= len(self._made):
                return
            yield self._made[index]
            index += 1

    def __getitem__(self, index: Any) -> Any:
        self._make(math.inf if isinstance(index, slice) or index < 0 else index + 1)
        return self._made[index]

    def __len__(self) -> int:
        self._make(math.inf)
        return len(self._made)


def _alternatives(
    record: Record, args: tuple[Any, ...], mount: str, value: np.ndarray, *, on_demand: bool = False
) -> Expected:
    """The whole :class:`Expected` of a case whose right answer is ``value``: what each mistake and ``accept`` give.

    ``on_demand``: each mistake's answers (and the accepted ones) computed when first read.
    """
    from armstrong.grading.records.build import on_mount
    from armstrong.markers.tag import mounts_in_use

    plain = value if record.returns != "dict" else dict(zip(record.keys, value, strict=True))
    drawing = mounts_in_use()[mount] if mount else None

    def answers(make: Callable[[], Any], key: str | None = None) -> list[Any]:
        with on_mount(drawing):  # left before the answers are handed out: the caller's rig stays its own
            forms = [as_value(record, form) for form in _forms(make())]
        return forms if key is None else [(key, form) for form in forms]

    makers = [functools.partial(record.accept, plain, *args)] if record.accept else []
    accepted = itertools.chain.from_iterable(answers(make) for make in makers)
    mistakes = itertools.chain.from_iterable(
        answers(functools.partial(m.variant, plain, *args), m.key) for m in record.mistakes
    )
    kind = OnDemand if on_demand else list
    return Expected(record.returns, value, kind(mistakes), _messages(record), record.keys, kind(accepted))


def _json(value: np.ndarray) -> Any:
    return (np.asarray(value, dtype=float) + 0.0).tolist()


def points(record: Record) -> float:
    """An exercise's points out of 100: its record's points, scaled so that all records make 100.

    The kit's records add up to 100 and the scale is 1; an instructor's added or removed
    record changes the scale, not the others' records. Scaled points are rounded to 0.1
    (largest remainders first), so that a full score is exactly 100.

    Examples
    --------
    >>> round(sum(points(r) for r in load_records().values()), 9)
    100.0
    """
    return _scaled_points()[record.name]


@functools.lru_cache(maxsize=1)
def _scaled_points() -> dict[str, float]:
    records = load_records()
    total = sum(r.points for r in records.values())
    tenths = {name: r.points * 1000.0 / total for name, r in records.items()}
    whole = {name: int(value) for name, value in tenths.items()}
    by_remainder = sorted(tenths, key=lambda name: whole[name] - tenths[name])
    for name in by_remainder[: 1000 - sum(whole.values())]:
        whole[name] += 1
    return {name: count / 10.0 for name, count in whole.items()}


def public_points(record: Record) -> float:
    """The points of an exercise's public test: all of them when it has no hidden cases."""
    return points(record) if record.random is None else round(points(record) * SHARES["public"], 2)


def public_data() -> dict[str, Any]:
    """Every exercise's metadata, public cases, expected values and mistakes' values, as JSON data.

    Computed once per version of the reference (treat the result as read-only).

    Examples
    --------
    >>> data = public_data()
    >>> data["format"], data["exercises"][0]["name"], sorted(data["exercises"][0]["cases"][0])
    (1, 'rotation_x', ['args', 'expected', 'label', 'mistakes'])
    """
    return _public_data(reference_stamp())


@functools.lru_cache(maxsize=1)
def _public_data(stamp: tuple[int, ...]) -> dict[str, Any]:
    exercises = []
    for record in load_records().values():
        cases = []
        for example in record.public:
            expected = expect(record, example.args, example.mount)
            cases.append(
                {
                    **({"mount": example.mount} if example.mount else {}),
                    "label": example.label,
                    "args": [encode_input(a) for a in example.args],
                    "expected": _json(expected.value),
                    "mistakes": [[key, _json(value)] for key, value in expected.mistakes],
                    **({"accepted": [_json(value) for value in expected.accepted]} if expected.accepted else {}),
                }
            )
        exercises.append(
            {
                **metadata(record),
                "messages": {m.key: [m.title, m.hint] for m in record.mistakes},
                "cases": cases,
            }
        )
    digest = hashlib.sha256(SOLUTIONS_UTILS.read_bytes()).hexdigest()
    return {"format": PUBLIC_CHECKS_FORMAT, "reference_sha256": digest, "exercises": exercises}


def metadata(record: Record) -> dict[str, Any]:
    """What the student's side needs to know of an exercise (no cases, no answers)."""
    return {
        "name": record.name,
        "notebook": record.notebook,
        "returns": record.returns,
        "keys": list(record.keys),
        "calls": list(record.calls),
        "points": points(record),
        "public_points": public_points(record),
        "time_limit_s": record.time_limit_s,
    }
