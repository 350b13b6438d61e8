"""Issue #18 item 11, third round: a batch graded in processes of its own, and copy detection made cheaper.

The grader's own process used to grade, judge, save and fingerprint every submission in its
threads (one GIL for the whole batch); these tests pin where that work runs now and that the
shortcuts give what the long way gives. Throughput is measured by
``benchmarks/bench_grading.py``, never timed here.
"""

import csv
import io
import os
import pickle
from pathlib import Path

import numpy as np
from copydetect import CodeFingerprint, compare_files
from copydetect.utils import filter_code
from hypothesis import given, settings
from hypothesis import strategies as st

from armstrong.exercises import reference_for_rig
from armstrong.grading import grade, runner, similarity
from armstrong.grading.release import library_sources

REPO = Path(__file__).resolve().parents[1]
STUB, LIBRARY = library_sources()
AXXB = LIBRARY["armstrong/methods/axxb.py"]
WINDOW = similarity.GUARANTEE_TOKENS - similarity.NOISE_TOKENS + 1


def _batch(root: Path, files: dict[str, str]) -> Path:
    for student, text in files.items():
        (root / student).mkdir(parents=True)
        (root / student / "utils.py").write_text(text)
    return root


def _class_of_eight() -> dict[str, str]:
    """Two students sharing one file, one pasting kit code for exec, and five untouched stubs."""
    shared = reference_for_rig("ann")
    files = {"ann": shared, "ben": shared, "cal": STUB + "\n\nKIT_CODE = " + repr(AXXB) + "\nexec(KIT_CODE)\n"}
    files |= {f"s{index}": STUB for index in range(grade.IN_PROCESSES_FROM - len(files))}
    return files


def test_a_batch_is_judged_and_fingerprinted_outside_the_grader_s_process(tmp_path, monkeypatch):
    """Old code: every judge_report and every fingerprint ran in the grader's process (its threads)."""
    log = tmp_path / "pids.txt"
    real_judge, real_print = runner.judge_report, similarity.fingerprint

    def judge(*args, **kwargs):
        with log.open("a") as handle:
            handle.write(f"judge {os.getpid()}\n")
        return real_judge(*args, **kwargs)

    def fingerprint(*args, **kwargs):
        with log.open("a") as handle:
            handle.write(f"print {os.getpid()}\n")
        return real_print(*args, **kwargs)

    monkeypatch.setattr(runner, "judge_report", judge)
    monkeypatch.setattr(similarity, "fingerprint", fingerprint)
    files = _class_of_eight()
    out = tmp_path / "out"
    rows = grade.grade_submissions([_batch(tmp_path / "in", files)], out, jobs=2, progress=False, isolation="none")
    calls = [line.split() for line in log.read_text().splitlines()]
    grader = str(os.getpid())
    assert sorted(what for what, _ in calls) == ["judge"] * len(files) + ["print"] * len(files)
    assert [pid for _, pid in calls if pid == grader] == []  # all of it in the grading processes
    assert len({pid for _, pid in calls}) <= 2  # --jobs 2: at most two of them
    # Their fingerprints compare with the kit's, made here: the same string-hash secret (forked).
    with open(out / "grades.csv", newline="") as handle:
        table = {row["student"]: row for row in csv.DictReader(handle)}
    assert table["ann"]["similarity"] == "REVIEW ben 1.00" and table["ben"]["similarity"] == "REVIEW ann 1.00"
    assert table["cal"]["similarity"].startswith("REVIEW armstrong/methods/axxb.py")
    assert table["s0"]["similarity"] == "" and rows["ann"]["score"] == 100


def test_a_killed_grading_process_costs_no_row(tmp_path, monkeypatch, capsys):
    """A grading process killed from outside: the submissions it had are graded again, in threads."""
    grader, real = os.getpid(), grade.grade_one

    def killed_once(submission, **kwargs):
        if submission.student == "boom" and os.getpid() != grader:
            os.kill(os.getpid(), 9)
        return real(submission, **kwargs)

    monkeypatch.setattr(grade, "grade_one", killed_once)
    files = {f"s{index}": STUB for index in range(grade.IN_PROCESSES_FROM)} | {"boom": STUB}
    rows = grade.grade_submissions(
        [_batch(tmp_path / "in", files)], tmp_path / "out", jobs=2, progress=False, isolation="none"
    )
    assert sorted(rows) == sorted(files)
    assert not any(row["extra_data"].get("grader_error") for row in rows.values())
    assert "not implemented" in (tmp_path / "out" / "boom" / "feedback.md").read_text()
    assert "a grading process ended" in capsys.readouterr().err
    with open(tmp_path / "out" / "grades.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == len(files)


def _translate(offsets: np.ndarray, length: int) -> np.ndarray:
    """Where each position of a filtered text lies in the raw text (copydetect's ``compare_files`` mapping)."""
    positions = np.arange(length + 1)
    offsets = np.asarray(offsets).reshape(-1, 2)
    found = np.clip(np.searchsorted(offsets[:, 0], positions), 0, offsets.shape[0] - 1)
    return positions + offsets[found, 1]


def _same_filtering(text: str) -> None:
    whole, whole_offsets = filter_code(text, "utils.py", "python")
    pieces, piece_offsets = similarity.filtered(text)
    assert pieces == whole
    assert np.array_equal(_translate(piece_offsets, len(pieces)), _translate(whole_offsets, len(whole)))


def test_filtering_by_statement_is_copydetect_s_filtering_of_the_kit_s_files():
    texts = [
        (REPO / "solutions" / "utils.py").read_text(),
        STUB,
        reference_for_rig("ann"),
        AXXB,
        *[text for name, text in sorted(LIBRARY.items()) if "class " not in text][:12],
    ]
    assert sum(similarity._statement_starts(text) is not None for text in texts) >= 10  # most are split
    for text in texts:
        _same_filtering(similarity.unfold(text))


LINES = st.sampled_from(
    [
        "import numpy as np\n",
        "\n",
        "\n\n\n",
        "# a comment\n",
        "X = 1  # why\n",
        "@staticmethod\n",
        "def f(a, b):\n    '''Doc.'''\n    return a @ b  # product\n",
        'def g(R):\n    """Many\n\n    lines."""\n\n    T = np.eye(4)\n    T[:3, :3] = R\n    return T\n',
        "if X:\n    Y = [1,\n         2]\nelse:\n    Y = ()\n",
        "S = 'a string with def and class words'\n",
        "Z = f'{X!r} and {{braces}}'\n",
        "W = (X +\n     2) \\\n    * 3\n",
    ]
)


@settings(max_examples=40, deadline=None)
@given(st.lists(LINES, min_size=1, max_size=12))
def test_filtering_by_statement_is_copydetect_s_filtering(lines):
    text = "".join(lines)
    _same_filtering(text)


def _brute_force(sources: dict[str, str], stub: str) -> dict[str, tuple[str, float]]:
    """The comparison the long way (as before this change): every pair's shared fingerprints as
    Python sets, the nearest three by copydetect's full comparison, each file filtered whole."""
    boilerplate = sorted(similarity._fingerprint("stub.py", stub).hashes) if stub else []
    prints = {
        sid: similarity._fingerprint("utils.py", similarity.unfold(text), boilerplate) for sid, text in sources.items()
    }
    found = {}
    for sid, mine in prints.items():
        if mine.token_coverage == 0:
            continue
        nearest = sorted((o for o in prints if o != sid), key=lambda o: -len(mine.hashes & prints[o].hashes))
        best = None
        for other in nearest[: similarity.CANDIDATES]:
            share = float(compare_files(mine, prints[other])[1][0])
            if best is None or share > best[1]:
                best = (other, share)
        if best is not None:
            found[sid] = best
    return found


FUNCTIONS = [
    f"def helper_{n}(a, b):\n    total = a\n" + "".join(f"    total = total * {i} - b + {n}\n" for i in range(8 + n))
    for n in range(6)
]


@settings(max_examples=12, deadline=None)
@given(st.lists(st.lists(st.sampled_from(range(len(FUNCTIONS))), min_size=1, max_size=4), min_size=2, max_size=7))
def test_the_ranked_comparison_finds_what_every_pair_s_comparison_finds(choices):
    """Ranking by one sparse product, each distinct pair compared once: the same closest document and score."""
    stub = FUNCTIONS[0]  # boilerplate: what everyone has counts for nothing
    sources = {
        f"s{i}": "import numpy as np\n\n" + "\n".join(FUNCTIONS[n] for n in chosen) for i, chosen in enumerate(choices)
    }
    similarity.fingerprint.cache_clear()
    matches, _, _ = similarity.compare(sources, stub, {})
    assert {sid: (m.other, m.score) for sid, m in matches.items()} == _brute_force(sources, stub)


def test_a_fingerprint_crosses_to_the_grader_compact_and_compares_the_same():
    text = reference_for_rig("ann")
    boilerplate = similarity.boilerplate_of(STUB)
    compact = similarity.fingerprint(text, boilerplate)
    full = similarity._fingerprint("utils.py", similarity.unfold(text), list(boilerplate))
    crossed = pickle.loads(pickle.dumps(compact))
    # plain ints, not NumPy scalars (which pickled in 12 ms a submission, per hash)
    assert all(type(h) is int and all(type(i) is int for i in idx) for h, idx in crossed.where.items())
    kit = similarity._fingerprint("kit.py", AXXB, list(boilerplate))
    for other in (kit, full):
        _, shares, slices = compare_files(crossed.code_fingerprint(), other)
        _, expected_shares, expected_slices = compare_files(full, other)
        assert shares == expected_shares
        assert all(np.array_equal(a, b) for a, b in zip(slices, expected_slices, strict=True))


def test_the_random_cases_built_unchecked_are_those_the_checked_construction_gave(monkeypatch):
    """The records' random generators build their transforms unchecked (``build.T``, not ``make_transform``)."""
    from armstrong.grading.hidden import random_tests
    from armstrong.grading.records import (
        average_transforms,
        average_transforms_properly,
        calibration_simplified,
        solve_three_pose_eye_in_hand,
    )
    from armstrong.transforms import make_transform

    def wires(student):
        return {case.id: case.wire for test in random_tests(student) for case in test.cases}

    unchecked = {student: wires(student) for student in ("alice", "s0042")}
    for module in (
        average_transforms,
        average_transforms_properly,
        calibration_simplified,
        solve_three_pose_eye_in_hand,
    ):
        monkeypatch.setattr(module, "T", make_transform)
    assert {student: wires(student) for student in unchecked} == unchecked


def test_the_benchmark_s_nbgrader_notebook_passes_a_correct_file_on_every_rig():
    """bench_grading's nbgrader notebooks checked every rig's public case, so a correct file on a
    student's own rig failed Practice 2's cell and calibration_simplified's (12 cells over 6 notebooks)."""
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    from bench_grading import _notebook

    from armstrong.grading.hidden import student_mount

    students = {student_mount(f"s{index:04d}"): f"s{index:04d}" for index in range(40)}
    assert len(students) >= 3  # several rigs, not only the slides' mount
    for student in students.values():
        notebook = _notebook(reference_for_rig(student), student)
        namespace: dict = {}
        for cell in notebook["cells"]:  # as nbgrader's autograde runs them, in one kernel
            exec(compile(cell["source"], f"{student} cell", "exec"), namespace)


@settings(max_examples=400, deadline=None)
@given(
    st.lists(st.integers(0, 6) | st.integers(-(2**63), 2**63 - 1) | st.sampled_from([2**62, 2**62 + 1]), max_size=80),
    st.integers(2, 9),
)
def test_the_winnowing_selects_what_copydetect_s_loop_selects(hashes, window):
    """Ties (a small alphabet), hashes equal as float64 but not as ints (2**62 and 2**62 + 1), any window."""
    from copydetect.pywinnow import _winnow

    array = np.array(hashes, dtype=np.int64)
    assert similarity.winnow_positions(array, window).tolist() == _winnow(array, window).tolist()


def _copydetect_s(code, boilerplate):
    """copydetect's own fingerprint of the filtered ``code``: its hashes, its hash -> positions, its coverage."""
    found = CodeFingerprint("utils.py", similarity.NOISE_TOKENS, WINDOW, boilerplate, False, fp=io.StringIO(code))
    where = {int(h): [int(i) for i in idx] for h, idx in found.hash_idx.items()}
    return {int(h) for h in found.hashes}, where, float(found.token_coverage)


def _ours(code, boilerplate):
    found = similarity._compact(code, code, np.zeros((0, 2), int), boilerplate)
    assert found.hashes.dtype == found.positions.dtype == np.int64
    return set(found.keys.tolist()), found.where, found.coverage


def test_a_document_s_fingerprints_are_copydetect_s_on_the_kit_s_files():
    boilerplate = list(similarity.boilerplate_of(STUB))
    texts = [STUB, reference_for_rig("ann"), *list(LIBRARY.values())[:40]]
    for text in texts:
        code = filter_code(text, "utils.py", "python")[0]
        for plate in ([], boilerplate):
            assert _ours(code, plate) == _copydetect_s(code, plate)


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="VF=(),+ab\n", max_size=300), st.lists(st.integers(-(2**63), 2**63 - 1), max_size=5))
def test_a_document_s_fingerprints_are_copydetect_s(code, plate):
    """Repetitive texts (ties in every window), a boilerplate of some of their own hashes and of others."""
    from copydetect.utils import hashed_kgrams

    own = hashed_kgrams(code, similarity.NOISE_TOKENS).tolist()
    boilerplate = sorted(set(plate + own[::7]))
    assert _outcome(_ours, code, boilerplate) == _outcome(_copydetect_s, code, boilerplate)


def _outcome(function, *args):
    """What ``function`` returns, or the type of what it raises (copydetect's numpy may raise: so must ours)."""
    try:
        return function(*args)
    except Exception as exc:
        return type(exc)


def test_the_long_strings_unfolded_are_those_ast_walk_finds_in_the_kit_s_files():
    """Every .py file of the kit, its tests and benchmarks: the same literals, in the same order."""
    import ast

    for path in sorted(REPO.glob("**/*.py")):
        if ".venv" in path.parts:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        walked = [
            node.value
            for node in ast.walk(tree)
            if isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and len(node.value) >= similarity.MIN_HIDDEN_CHARS
        ]
        assert similarity._long_strings(tree) == walked, path


def test_a_batch_goes_to_its_grading_processes_with_their_fork_not_with_each_submission(tmp_path, monkeypatch):
    """Old code: each submission's task pickled the whole Batch (its tests: half a megabyte, 10 ms a submission)."""

    def refuse(self):
        raise AssertionError("a Batch was pickled")

    monkeypatch.setattr(grade.Batch, "__reduce__", refuse)
    files = {f"s{index}": STUB for index in range(grade.IN_PROCESSES_FROM)}
    rows = grade.grade_submissions(
        [_batch(tmp_path / "subs", files)], tmp_path / "out", jobs=2, progress=False, isolation="none"
    )
    assert sorted(rows) == sorted(files)
    assert not any(row["extra_data"].get("grader_error") for row in rows.values())


def _same_comparison(got, expected):
    (overlap, shares, slices), (expected_overlap, expected_shares, expected_slices) = got, expected
    return (
        overlap == expected_overlap
        and shares == expected_shares
        and all(
            np.array_equal(a, b) and np.asarray(a).dtype == np.asarray(b).dtype
            for a, b in zip(slices, expected_slices, strict=True)
        )
    )


def test_a_pair_compares_as_copydetect_compares_it_on_the_kit_s_files():
    """Submissions against each other and against kit files, stub and all: copydetect's numbers and slices."""
    boilerplate = similarity.boilerplate_of(STUB)
    texts = [STUB, reference_for_rig("ann"), reference_for_rig("ann") + "\n" + AXXB, *list(LIBRARY.values())[:12]]
    documents = [similarity._fingerprint(f"{i}.py", text, list(boilerplate)) for i, text in enumerate(texts)]
    documents += [similarity.fingerprint(text, boilerplate).code_fingerprint() for text in texts[:3]]
    compact = [similarity.Fingerprint.of(found) for found in documents]
    for a, x in zip(documents, compact, strict=True):
        for b, y in zip(documents, compact, strict=True):
            assert _same_comparison(similarity.compare_pair(x, y), compare_files(a, b))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.sampled_from(sorted(set(AXXB.split("\n")))), min_size=1, max_size=60), st.data())
def test_a_pair_compares_as_copydetect_compares_it(lines, data):
    """Two files sharing some of the same lines (the kit's), in any order: copydetect's numbers and slices."""
    other = data.draw(st.lists(st.sampled_from(lines), max_size=60))
    a, b = ("\n".join(chosen) + "\n" for chosen in (lines, other))
    prints = [similarity.fingerprint(text) for text in (a, b)]
    if None in prints:
        return  # a file the lexer cannot read is left out of copy detection
    x, y = prints
    assert _same_comparison(similarity.compare_pair(x, y), compare_files(x.code_fingerprint(), y.code_fingerprint()))


def test_grades_csv_is_rewritten_less_often_as_its_rewrite_grows_longer(tmp_path, monkeypatch):
    """Old code: a rewrite every GRADES_CSV_EVERY_S whatever it cost (O(rows): 2.6 ms a submission at 1000)."""
    import time

    real, calls = grade.write_grades_csv, []

    def slow(*args, **kwargs):
        calls.append(time.monotonic())
        time.sleep(0.05)  # as a big batch's rewrite would take
        return real(*args, **kwargs)

    monkeypatch.setattr(grade, "GRADES_CSV_EVERY_S", 0.0)
    monkeypatch.setattr(grade, "write_grades_csv", slow)
    files = {f"s{index}": STUB for index in range(grade.IN_PROCESSES_FROM)}
    started = time.monotonic()
    rows = grade.grade_submissions(
        [_batch(tmp_path / "subs", files)], tmp_path / "out", jobs=2, progress=False, isolation="none"
    )
    spacing = grade.GRADES_CSV_SPACING * 0.05
    assert len(rows) == len(files)
    # the first row's rewrite, one a spacing after it, and the batch's end (old code: one a row)
    assert 2 <= len(calls) <= 2 + (time.monotonic() - started) / spacing < len(files), calls
