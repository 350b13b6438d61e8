"""Issue #18 item 11's grader-side work: what a submission's preparation leaves out, and what it keeps stable.

The throughput itself is measured by ``benchmarks/bench_grading.py`` (never timed here); these
tests pin the shortcuts it relies on to the results of the long way.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from armstrong.grading import hidden, publish
from armstrong.grading.diagnose import judge_value
from armstrong.grading.harness import encode_output
from armstrong.grading.hidden import expected_values, hidden_tests
from armstrong.grading.records import load_records

RECORDS = load_records()
REPO = Path(__file__).resolve().parents[1]


def _random_cases(student):
    return {c.id: c for t in hidden_tests(student) if t.kind == "random" for c in t.cases}


def _args(tests, exercise):
    return [repr(c.args) for t in tests if t.exercise == exercise for c in t.cases]


@pytest.mark.parametrize("change", ["remove", "add"])
def test_adding_or_removing_an_exercise_leaves_another_s_cases_unchanged(monkeypatch, change):
    """Each exercise draws from its own stream (student id + exercise name), not one stream per student."""
    before = hidden_tests("s7654321")
    records = dict(RECORDS)
    first = next(name for name, r in records.items() if r.random is not None)
    if change == "remove":
        del records[first]
    else:  # an instructor's new exercise, drawing first, in front of all the others
        records = {"aaa_new": RECORDS[first], **records}
    monkeypatch.setattr(hidden, "load_records", lambda: records)
    after = hidden_tests("s7654321")
    later = [name for name, r in RECORDS.items() if r.random is not None and name != first]
    assert len(later) > 10
    for name in later:
        assert _args(after, name) == _args(before, name), name
    assert _args(before, "compose") != _args(hidden_tests("s7654322"), "compose")  # still per student


def test_a_right_answer_never_computes_the_mistakes_answers(monkeypatch):
    """The mistakes' and the other accepted answers of a random case are computed only for a wrong answer."""
    calls = []
    real = publish._alternatives_of
    monkeypatch.setattr(publish, "_alternatives_of", lambda *a: calls.append(a[0]) or real(*a))
    cases = _random_cases("s1111111")
    expected = expected_values(hidden_tests("s1111111"))
    for case_id in cases:
        E = expected[case_id]
        assert E.mistakes == [] and E.complete is not None
        value = E.value if E.kind != "dict" else dict(zip(E.keys, E.value, strict=True))
        assert judge_value(E, encode_output(value), hidden=True).passed, case_id
    assert calls == []
    wrong = next(iter(cases))
    assert not judge_value(expected[wrong], encode_output(np.zeros((2, 2))), hidden=True).passed
    assert calls == [cases[wrong].exercise]  # and a wrong one does


def test_deferred_cases_judge_every_answer_as_the_eager_ones_do():
    """For each random case: the reference's answer, each mistake's and each accepted one get the same verdict."""
    cases = _random_cases("s2222222")
    expected = expected_values(hidden_tests("s2222222"))
    judged = 0
    for case_id, case in cases.items():
        record = RECORDS[case.exercise]
        lazy, eager = expected[case_id], publish.expect(record, case.args, case.mount)
        np.testing.assert_array_equal(lazy.value, eager.value)
        full = lazy.alternatives()
        assert [k for k, _ in full.mistakes] == [k for k, _ in eager.mistakes], case_id
        for answer in [eager.value, *(v for _, v in eager.mistakes), *eager.accepted]:
            value = answer if record.returns != "dict" else dict(zip(record.keys, answer, strict=True))
            a = judge_value(lazy, encode_output(value), hidden=True)
            b = judge_value(eager, encode_output(value), hidden=True)
            assert (a.passed, a.mistake, a.detail) == (b.passed, b.mistake, b.detail), case_id
            judged += 1
    assert judged > 3 * len(cases)


def test_feedback_and_check_describe_inputs_with_one_function():
    """``armstrong check``'s lines and a graded test's feedback show a case's inputs alike (one renderer)."""
    from armstrong.grading.cases import show_inputs
    from armstrong.grading.check import describe_case
    from armstrong.grading.diagnose import Verdict
    from armstrong.grading.runner import TestResult

    test = next(t for t in hidden_tests("s3333333") if t.exercise == "click_and_go" and t.kind == "random")
    case = test.cases[0]
    inputs = show_inputs(case.args)
    assert inputs.startswith(f"{case.args[0]:g}, {case.args[1]:g}, an array of shape (60, 80), 0.0001")
    failed = TestResult(test, [(c, Verdict(False, "wrong_values")) for c in test.cases])
    assert f"inputs: {inputs}" in failed.output()
    assert f"inputs: {inputs}" in describe_case(case)


@settings(max_examples=80, deadline=None)
@given(
    hnp.arrays(
        np.float64,
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=6),
        elements=st.floats(allow_nan=True, allow_infinity=True),
    )
)
def test_a_packed_argument_reaches_the_worker_as_the_same_array(array):
    """The worker's packed inputs (float64 bytes) decode to the very numbers the list form gives, NaN and -0.0 too."""
    from armstrong.grading.harness import decode_input, encode_input

    packed = decode_input(json.loads(json.dumps(encode_input(array, packed=True))))
    listed = decode_input(json.loads(json.dumps(encode_input(array))))
    assert packed.dtype == np.float64 and packed.shape == listed.shape == array.shape
    assert packed.tobytes() == array.tobytes()  # the very bits (a NaN's payload too, which the list form drops)
    numbers = ~np.isnan(array)
    assert np.array_equal(packed, listed, equal_nan=True)
    assert np.array_equal(np.signbit(packed[numbers]), np.signbit(listed[numbers]))  # -0.0 stays -0.0
    assert packed.flags.writeable and packed.flags.owndata  # a student may write into an input
    nested = decode_input(encode_input((array, 2.0, {"x": 1, "y": 2, "z": 3, "r": 4}), packed=True))
    assert nested[0].tobytes() == array.tobytes() and nested[1] == 2.0 and nested[2].position.r == 4.0


def _listed(data):
    """A packed argument in the list form (what the public data holds)."""
    from armstrong.grading.harness import decode_input

    if data["t"] == "f64":
        return {"t": "array", "v": decode_input(data).tolist()}
    if data["t"] == "list":
        return {"t": "list", "v": [_listed(v) for v in data["v"]]}
    return data


def test_every_case_s_line_carries_its_arguments_packed():
    """What a worker reads for a case is its arguments, the numbers the public data's list form holds."""
    from armstrong.grading.harness import encode_input
    from armstrong.grading.hidden import all_tests
    from armstrong.grading.protocol import encode_call

    for test in all_tests("s4444444"):
        for case in test.cases:
            line = encode_call(case.id, case.exercise, case.wire)
            call = json.loads(line)
            assert call["id"] == case.id and call["function"] == case.exercise
            assert [_listed(a) for a in call["args"]] == [encode_input(a) for a in case.args], case.id
            assert line == encode_call(case.id, case.exercise, json.loads(case.wire))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_the_import_scan_finds_every_import_ast_walk_finds(data):
    """The statement-only scan of the import check misses no import, however deeply nested."""
    import ast

    from armstrong.grading.allowlist import _imports

    blocks = [
        "def f():\n{}",
        "class C:\n{}",
        "if x:\n    pass\nelse:\n{}",
        "for i in y:\n    pass\nelse:\n{}",
        "while x:\n{}",
        "with x:\n{}",
        "try:\n    pass\nexcept E:\n{}",
        "try:\n    pass\nfinally:\n{}",
        "try:\n    pass\nexcept* E:\n{}",
        "match x:\n  case 1:\n{}",
        "async def g():\n  async with x:\n{}",
    ]
    code = "import numpy\n"
    for _ in range(data.draw(st.integers(1, 6))):
        inner = "\n".join("    " + line for line in (code + "from armstrong import transforms\n").splitlines())
        code = data.draw(st.sampled_from(blocks)).format(inner) + "\nimport math as m\n"
    tree = ast.parse(code)
    walked = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    assert sorted(line for *_, line in _imports(tree)) == sorted(n.lineno for n in walked)


def test_a_batch_keeps_no_graded_submission_s_tests_until_its_end(tmp_path, monkeypatch):
    """Each graded result is let go once saved (1000 submissions held 1.4 GB: every student's cases, to the end)."""
    import gc

    from armstrong.grading import grade
    from armstrong.grading.runner import SubmissionResult

    stub = (REPO / "armstrong" / "utils.py").read_text()
    for index in range(6):
        (tmp_path / "subs" / f"s{index}").mkdir(parents=True)
        (tmp_path / "subs" / f"s{index}" / "utils.py").write_text(stub)
    alive = []
    real = grade.save_result

    def save(out, result, folder=""):
        gc.collect()
        alive.append(sum(isinstance(o, SubmissionResult) for o in gc.get_objects()))
        return real(out, result, folder)

    monkeypatch.setattr(grade, "save_result", save)
    rows = grade.grade_submissions([tmp_path / "subs"], tmp_path / "out", jobs=1, progress=False, isolation="none")
    assert len(rows) == 6 and len(alive) == 6
    assert max(alive) <= 2, alive  # the one being saved (and one just graded), never the batch's
