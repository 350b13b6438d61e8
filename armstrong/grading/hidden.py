"""The hidden tests: edge cases and random cases seeded from the student's id and the exercise (instructors only).

Every student gets different random inputs (so hard-coding answers is futile), yet grading
the same student again gives the same inputs. Cases, points and diagnosis come from the
exercise records (:mod:`armstrong.grading.records`); expected values from the reference.
Not shipped in the student bundle.
"""

from __future__ import annotations

import functools

import numpy as np

from armstrong.grading.cases import Case, Test, public_tests, seed_for
from armstrong.grading.diagnose import Expected
from armstrong.grading.publish import SHARES, expect, points, reference, reference_stamp
from armstrong.grading.records import Record, load_records


def student_mount(student_id: str) -> str:
    """The name of the tag mount on the student's own rig: the simulated rig their id seeds.

    Examples
    --------
    >>> student_mount("0")   # seed 0: the lab's mount (the slides' without a rig file)
    'slides'
    """
    from armstrong.markers.tag import mount_for_seed, mount_name
    from armstrong.settings import seed_from

    return mount_name(mount_for_seed(seed_from(student_id)))


def hidden_tests(student_id: str) -> list[Test]:
    """Edge-case and seeded random tests for one student, in notebook order.

    A case made on a rig (``calibration_simplified``'s, which calls the student's own
    ``get_gripper_to_tag``) is made on the student's own rig (:func:`student_mount`).

    Examples
    --------
    >>> a, b = hidden_tests("alice"), hidden_tests("bob")
    >>> a[1].name
    'rotation_x: random cases'
    >>> a[1].cases[0].args == b[1].cases[0].args
    False
    """
    return in_order(_edge_tests(load_records(), student_mount(student_id)) + random_tests(student_id))


def _edge_tests(records: dict[str, Record], mount: str) -> list[Test]:
    """Every record's edge cases, those made on a rig only for a rig with ``mount``."""
    tests = []
    for record in records.values():
        if record.random is None:
            continue  # no inputs: its public test is the whole test
        name = record.name
        edge = Test(
            f"{name}: edge cases",
            name,
            round(points(record) * SHARES["edge"], 2),
            "edge",
            time_limit_s=record.time_limit_s,
        )
        edge.cases = [
            Case(f"{name}/edge/{i}", name, e.args, e.label, e.mount)
            for i, e in enumerate(record.edge)
            if e.mount in ("", mount)
        ]
        tests.append(edge)
    return tests


def random_tests(student_id: str) -> list[Test]:
    """One student's own tests: each exercise's random cases, drawn from :func:`case_stream` on the student's rig."""
    from armstrong.grading.records.build import on_mount
    from armstrong.markers.tag import mounts_in_use

    mount = student_mount(student_id)
    drawing = mounts_in_use()[mount]
    tests = []
    for record in load_records().values():
        if record.random is None:
            continue
        name = record.name
        rng = case_stream(student_id, name)
        random = Test(
            f"{name}: random cases",
            name,
            round(points(record) * SHARES["random"], 2),
            "random",
            time_limit_s=record.time_limit_s,
        )
        on_rig = mount if any(e.mount for e in record.edge) else ""  # only its expected values need the rig
        with on_mount(drawing):
            random.cases = [
                Case(
                    f"{name}/random/{i}",
                    name,
                    record.random(rng),
                    f"random case {i + 1} ({record.random_family})",
                    on_rig,
                )
                for i in range(record.random_cases)
            ]
        tests.append(random)
    return tests


def case_stream(student_id: str, exercise: str) -> np.random.Generator:
    """The random stream of one student's cases of one exercise.

    One stream per exercise, seeded from both names: adding, removing or reordering an
    exercise (or a record drawing more numbers) leaves every other exercise's cases as they were.

    Examples
    --------
    >>> a, b = case_stream("alice", "compose"), case_stream("alice", "compose")
    >>> a.uniform() == b.uniform() != case_stream("alice", "invert_transform").uniform()
    True
    """
    return np.random.default_rng([seed_for(student_id), seed_for(f"exercise:{exercise}")])


def all_tests(student_id: str) -> list[Test]:
    """Public and hidden tests for one student, grouped by exercise in notebook order.

    A rig fact (Practice 2's mount, and what calls it) is checked against the student's own
    rig: the simulated rig their id seeds (:func:`student_mount`).
    """
    return in_order(fixed_tests(student_id) + random_tests(student_id))


def fixed_tests(student_id: str) -> list[Test]:
    """The public tests of the student's rig and the edge-case tests: the same objects for
    every student of a rig (read-only), so that what is made of them once (a call's line,
    :attr:`~armstrong.grading.cases.Case.wire`) serves the whole batch."""
    return _fixed_tests(reference_stamp(), student_mount(student_id))


@functools.lru_cache(maxsize=16)
def _fixed_tests(stamp: tuple[int, ...], mount: str) -> list[Test]:
    return public_tests(mount=mount) + _edge_tests(load_records(), mount)


def in_order(tests: list[Test]) -> list[Test]:
    """``tests`` grouped by exercise in notebook order: public, edge, random."""
    order = {name: index for index, name in enumerate(load_records())}
    kinds = ["public", "edge", "random"]
    return sorted(tests, key=lambda t: (order[t.exercise], kinds.index(t.kind)))


def expected_values(tests: list[Test]) -> dict[str, Expected]:
    """Case id -> the reference's answer and each classic mistake's, computed in this (trusted) process.

    Public and edge cases are the same for every student: they are computed once per version
    of the reference; only the random cases are computed for each student, and their
    mistakes' answers only for a student whose answer is wrong (``expect(..., deferred=True)``).
    """
    from armstrong.markers.tag import mounts_in_use

    records, stamp = load_records(), reference_stamp()
    module, drawings = reference(), mounts_in_use()  # once for all the cases
    found = {}
    for test in tests:
        for case in test.cases:
            if test.kind == "random":
                found[case.id] = expect(
                    records[case.exercise], case.args, case.mount, deferred=True, module=module, drawings=drawings
                )
            else:  # the record's example the id names (a test holds only its rig's: not all, in order)
                found[case.id] = _fixed_expected(stamp, case.exercise, test.kind, int(case.id.rsplit("/", 1)[1]))
    return found


@functools.lru_cache(maxsize=1024)
def _fixed_expected(stamp: tuple[int, ...], exercise: str, kind: str, index: int) -> Expected:
    record = load_records()[exercise]
    example = (record.public if kind == "public" else record.edge)[index]
    return expect(record, example.args, example.mount)
