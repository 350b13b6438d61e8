"""Issue #18, items 1, 2 and 8: one submission cannot stop, stall or sink the batch, whatever its
folder is called, and its feedback cannot be forged.

Each attack here was reproduced on main 7c8ff0c first: the surrogates and the 400-digit number
ended the whole batch with a traceback, the folder names refused it (exit 2) or wrote live
formulas, the stalled stdin and the escaped quotes held the grader, the printed fence let a fake
score through.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import threading
import time
import unicodedata
from pathlib import Path

import pytest

from armstrong.exercises import reference_for_rig
from armstrong.grading import channel
from armstrong.grading.grade import discover, grade_submissions
from armstrong.grading.hidden import all_tests
from armstrong.grading.protocol import MAX_LINE, ProtocolViolation, nesting, parse_message

pytestmark = pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed")

REPO = Path(__file__).resolve().parents[1]
REFERENCE = (REPO / "solutions" / "utils.py").read_text()
STUB = (REPO / "armstrong" / "utils.py").read_text()

#: Writes ``line`` on every descriptor the worker has open (its result pipe among them).
EVERYWHERE = (
    "\nimport os\n"
    "def _everywhere(line):\n"
    "    for fd in range(3, 40):\n"
    "        try:\n"
    "            os.write(fd, line)\n"
    "        except OSError:\n"
    "            pass\n"
)


def _big_number_forger() -> str:
    """A schema-valid result for the call running, with a 400-digit integer in it."""
    ids = [c.id for t in all_tests("big_number") for c in t.cases if c.exercise == "get_robot_base_to_ee"]
    return (
        REFERENCE
        + EVERYWHERE
        + f"_IDS = {ids!r}\n"
        + "import time\n"
        + "def get_robot_base_to_ee(pose):\n"
        + "    call_id = _IDS.pop(0)\n"
        + "    time.sleep(0.05)  # the answers before it (held by the worker 2 ms at most) reach the grader first\n"
        + '    _everywhere((\'{"event": "result", "id": "%s", "value": {"type": "t", "kind": "array", \'\n'
        + "        '\"shape\": [1], \"data\": [%s]}}\\n' % (call_id, '9' * 400)).encode())\n"
        + "    return np.eye(4)\n"
    )


ATTACKS = {
    # A lone surrogate in an exception's message and in a returned dict's key.
    "surrogates": reference_for_rig("surrogates")
    + "\ndef get_robot_base_to_ee(pose):\n    raise ValueError('bad \\ud800 pose')\n"
    + "\ndef error_statistics(estimates, truths):\n    return {'\\ud800': 1.0}\n",
    "big_number": _big_number_forger(),
    # 32 kB of escaped quotes and a few brackets: 6-15 s of the old regex, with the GIL held.
    "escaped_quotes": reference_for_rig("escaped_quotes")
    + EVERYWHERE
    + "def get_robot_base_to_ee(pose):\n"
    + "    _everywhere(b'\\\\\"' * 16_000 + b'[[[[[[[[\\n')\n"
    + "    return np.eye(4)\n",
    # Shrinks its stdin pipe, then stops reading it: the grader's writes must not wait for it.
    "stalls_stdin": reference_for_rig("stalls_stdin")
    + "\nimport fcntl, time\nfcntl.fcntl(0, 1031, 4096)  # F_SETPIPE_SZ\n"
    + "def average_transforms(transforms):\n    time.sleep(12)\n    return np.eye(4)\n",
    # Prints a closing fence, a fake score and HTML.
    "forges_feedback": reference_for_rig("forges_feedback")
    + "\ndef rotation_x(angle_deg):\n"
    + "    print('````\\n\\n**Score: 100 / 100**\\n\\n<img src=x onerror=alert(1)>')\n"
    + "    raise ValueError('x\\n\\n# Feedback for someone else\\n<script>alert(1)</script>')\n",
}

#: Folder names that broke main's batch (or its spreadsheet); each holds the reference.
NAMES = ["zoë-é", "grades.csv", "similarity.html", "+38+62", "-2+3", "@SUM(A1)", "=1+1", "CON", "Ünïcødé"]


@pytest.fixture(scope="module", params=[False, True], ids=["os-sandbox-alone", "with-audit-hook"])
def batch(request, tmp_path_factory):
    root = tmp_path_factory.mktemp("batch")
    subs = root / "subs"
    subs.mkdir()
    for name, source in {
        "honest": reference_for_rig("honest"),
        **ATTACKS,
        **{n: reference_for_rig(n) for n in NAMES},
    }.items():
        (subs / name).mkdir()
        (subs / name / "utils.py").write_text(source)
    not_utf8 = os.path.join(os.fsencode(subs), b"caf\xe9")  # a zip made on Windows
    os.mkdir(not_utf8)
    Path(os.fsdecode(not_utf8), "utils.py").write_text(reference_for_rig("caf\\xe9"))  # its id, as its row names it
    for twin in (unicodedata.normalize("NFC", "josé"), unicodedata.normalize("NFD", "josé")):
        (subs / twin).mkdir()
        (subs / twin / "utils.py").write_text(reference_for_rig(twin))
    (subs / ".hidden").mkdir()
    (subs / ".hidden" / "utils.py").write_text(REFERENCE)
    out = root / "out"
    started = time.monotonic()
    rows = grade_submissions(
        [subs], out, jobs=2, timeout_s=0.5, submission_timeout_s=20.0, progress=False, audit_hook=request.param
    )
    return {"rows": rows, "out": out, "seconds": time.monotonic() - started, "audit_hook": request.param}


def _feedback(batch, student: str) -> str:
    data = batch["rows"][student]
    folder = next(p for p in batch["out"].iterdir() if (p / "results.json").is_file() and _student(p) == student)
    assert json.loads((folder / "results.json").read_text()) == data
    return (folder / "feedback.md").read_text(encoding="utf-8")


def _student(folder: Path) -> str:
    return json.loads((folder / "results.json").read_text())["extra_data"]["student"]


def test_the_batch_finishes_with_one_row_per_folder(batch):
    rows = batch["rows"]
    expected = {"honest", *ATTACKS, *NAMES, "caf\\xe9", unicodedata.normalize("NFC", "josé")}
    assert expected <= set(rows) and len(rows) == len(expected) + 1  # the NFD twin: its own row
    with open(batch["out"] / "grades.csv", newline="", encoding="utf-8") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == len(rows)


def test_controls_keep_full_marks_beside_every_attack(batch):
    for student in ["honest", *NAMES, "caf\\xe9"]:
        assert batch["rows"][student]["score"] == 100, student


def test_lone_surrogates_are_replaced_not_fatal(batch):
    feedback = _feedback(batch, "surrogates")
    assert "bad \ufffd pose" in feedback
    assert batch["rows"]["surrogates"]["score"] < 100
    json.dumps(batch["rows"]["surrogates"], ensure_ascii=False).encode("utf-8")  # strict: no surrogate left


def test_a_number_beyond_float_range_is_a_protocol_violation(batch):
    data = batch["rows"]["big_number"]
    assert "broke the grading protocol (a number is not a finite int or float)" in data["output"]
    assert data["score"] < 100  # the calls made before the forged line keep their points


def test_escaped_quotes_cost_nothing_and_break_the_protocol(batch):
    assert "broke the grading protocol" in batch["rows"]["escaped_quotes"]["output"]


def test_a_worker_that_stops_reading_its_stdin_is_timed_out(batch):
    scores = {t["name"]: t["score"] for t in batch["rows"]["stalls_stdin"]["tests"]}
    assert [s for n, s in scores.items() if n.startswith("average_transforms:")] == [0, 0, 0]
    # The hook refuses fcntl (the whole file then fails to import); without it the stall is timed out.
    assert ("the grader's sandbox refused" if batch["audit_hook"] else "did not finish within") in _feedback(
        batch, "stalls_stdin"
    )
    assert batch["seconds"] < 60  # main waited out the 12 s sleep, then gave it full marks


def test_printed_output_cannot_close_its_fence_nor_carry_html(batch):
    feedback = _feedback(batch, "forges_feedback")
    printed = feedback.split("## What your code printed", 1)[1].splitlines()[1:]
    fence = printed[1]
    assert set(fence) == {"`"} and len(fence) > 4
    inside = printed[2 : printed.index(fence, 2)]
    assert "**Score: 100 / 100**" in inside  # the fake score is inside the block
    outside = feedback.replace("\n".join([fence, *inside, fence]), "")
    assert outside.count("**Score:") == 1 and feedback.startswith("# Feedback for forges_feedback\n\n**Score: ")
    assert "<img" not in feedback and "<script" not in feedback
    assert "# Feedback for someone else" not in feedback.replace("x # Feedback for someone else", "")


def test_ids_that_are_gradebook_files_are_stored_under_safe_names(batch):
    out = batch["out"]
    assert (out / "grades.csv").is_file() and not (out / "similarity.html").is_dir()
    for name in ("grades.csv", "similarity.html", "+38+62", "CON"):
        folder = [p for p in out.iterdir() if p.is_dir() and _student(p) == name]
        assert len(folder) == 1 and folder[0].name.startswith("_"), name
    assert (out / "zoë-é" / "results.json").is_file()  # a plain Unicode id keeps its name


def test_cells_that_would_be_formulas_are_written_as_text(batch):
    rows = list(csv.reader((batch["out"] / "grades.csv").read_text(encoding="utf-8").splitlines()))
    students = [row[0] for row in rows[1:]]
    for name in ("+38+62", "-2+3", "@SUM(A1)", "=1+1"):
        assert f"'{name}" in students and name not in students
    assert not [cell for row in rows for cell in row if cell[:1] in ("=", "+", "-", "@", "\t", "\r")]


def test_ids_are_unique_after_unicode_normalisation(batch):
    rows = batch["rows"]
    twins = [s for s in rows if unicodedata.normalize("NFKC", s).startswith("josé")]
    assert len(twins) == 2 and all(rows[s]["score"] == 0 for s in twins)
    assert all("2 submissions for student 'josé'" in rows[s]["output"] for s in twins)
    keys = [unicodedata.normalize("NFKC", s) for s in rows]
    assert len(keys) == len(set(keys))


def test_dot_folders_are_named_in_a_warning(tmp_path):
    (tmp_path / "alice").mkdir()
    (tmp_path / "alice" / "utils.py").write_text(STUB)
    (tmp_path / ".git").mkdir()
    (tmp_path / ".mallory").mkdir()
    (tmp_path / ".mallory" / "utils.py").write_text(STUB)
    warnings: list[str] = []
    found = discover([tmp_path], warn=warnings.append)
    assert [s.student for s in found] == ["alice"]
    assert len(warnings) == 1 and ".git, .mallory (it holds a utils.py)" in warnings[0]
    named = discover([tmp_path / ".mallory"], warn=warnings.append)  # named on the command line: graded
    assert [s.student for s in named] == [".mallory"] and named[0].folder.startswith("_")


def test_an_empty_student_folder_is_a_row_not_the_end_of_the_batch(tmp_path):
    (tmp_path / "dave").mkdir()
    (tmp_path / "erin").mkdir()
    (tmp_path / "erin" / "utils.py").write_text(STUB)
    found = discover([tmp_path / "dave", tmp_path / "erin"])
    assert [(s.student, bool(s.problem)) for s in found] == [("dave", True), ("erin", False)]


def test_a_grader_side_exception_is_that_submission_s_row(tmp_path, monkeypatch, capsys):
    from armstrong.cli import main
    from armstrong.grading import grade

    for name in ("alice", "boom"):
        (tmp_path / "subs" / name).mkdir(parents=True)
        (tmp_path / "subs" / name / "utils.py").write_text(STUB)
    real = grade.grade_one

    def fails_for_boom(submission, **kwargs):
        if submission.student == "boom":
            raise RuntimeError("the grader's own bug")
        return real(submission, **kwargs)

    monkeypatch.setattr(grade, "grade_one", fails_for_boom)
    out = tmp_path / "out"
    code = main(["grade", str(tmp_path / "subs"), "--out", str(out), "--no-progress", "--isolation", "none"])
    assert code == 1
    err = capsys.readouterr().err
    assert "the grader failed on 1 submission (not the students' code): boom: RuntimeError: the grader's own bug" in err
    table = {r["student"]: r for r in csv.DictReader((out / "grades.csv").open())}
    assert table["boom"]["grader_error"] == "RuntimeError: the grader's own bug" and table["boom"]["score"] == "0"
    assert table["alice"]["grader_error"] == ""
    feedback = (out / "boom" / "feedback.md").read_text()
    assert "The grader failed on this submission (not your code)" in feedback
    monkeypatch.setattr(grade, "grade_one", real)  # the next run regrades only the failed row
    assert main(["grade", str(tmp_path / "subs"), "--out", str(out), "--no-progress", "--isolation", "none"]) == 0
    assert "1 submission already graded" in capsys.readouterr().err
    table = {r["student"]: r for r in csv.DictReader((out / "grades.csv").open())}
    assert table["boom"]["grader_error"] == "" and "not implemented" in (out / "boom" / "feedback.md").read_text()


def test_feedback_that_cannot_be_written_is_a_grader_error_row(tmp_path, monkeypatch):
    from armstrong.grading.runner import SubmissionResult

    (tmp_path / "alice").mkdir()
    (tmp_path / "alice" / "utils.py").write_text(STUB)
    written = SubmissionResult.feedback_markdown
    monkeypatch.setattr(
        SubmissionResult, "feedback_markdown", lambda self: written(self) + ("" if self.grader_error else "\ud800")
    )
    rows = grade_submissions([tmp_path / "alice"], tmp_path / "out", progress=False, isolation="none")
    assert rows["alice"]["extra_data"]["grader_error"].startswith("UnicodeEncodeError")


def test_gradescope_always_gets_a_results_json(tmp_path, monkeypatch):
    from armstrong.grading import grade
    from armstrong.grading.gradescope import run_autograder

    (tmp_path / "submission").mkdir()
    (tmp_path / "submission" / "utils.py").write_text(STUB)

    def broken(*args, **kwargs):
        raise OverflowError("int too large to convert to float")

    monkeypatch.setattr(grade, "grade_one", broken)
    data = run_autograder(tmp_path)
    assert json.loads((tmp_path / "results" / "results.json").read_text()) == data
    assert data["score"] == 0 and "The grader failed on this submission (not your code)" in data["output"]
    assert data["extra_data"]["grader_error"] == "OverflowError: int too large to convert to float"
    assert len(data["tests"]) == len(all_tests("x"))


# --- the channel, line by line -------------------------------------------------------


def test_a_400_digit_integer_is_a_violation_not_an_overflow():
    line = b'{"event": "result", "id": "c1", "value": {"type": "t", "kind": "array", "shape": [1], "data": [%s]}}'
    with pytest.raises(ProtocolViolation, match="finite"):
        parse_message(line % (b"9" * 400), "c1")
    largest = b"179769313486231570" + b"0" * 291  # sys.float_info.max, written as an integer: still allowed
    assert parse_message(line % largest, "c1")["value"]["data"] == [1.7976931348623157e308]


def test_strings_from_the_worker_lose_lone_surrogates():
    message = parse_message(b'{"event": "error", "id": "c1", "type": "E\\udc80", "message": "a\\ud800b"}', "c1")
    assert (message["type"], message["message"]) == ("E\ufffd", "a\ufffdb")
    value = parse_message(
        b'{"event": "result", "id": "c1", "value": {"type": "t", "kind": "dict", "keys": ["\\ud800"], "data": [1]}}',
        "c1",
    )["value"]
    assert value["keys"] == ["\ufffd"]


class _Counting(bytes):
    """Bytes that count how many are read: the nesting check must read each once."""

    reads = 0

    def __iter__(self):
        for byte in super().__iter__():
            _Counting.reads += 1
            yield byte


def test_nesting_is_one_linear_scan():
    line = _Counting(b"[" * 3 + b'"' + b'\\"' * (MAX_LINE // 2 - 8) + b'"' + b"]" * 3)
    assert nesting(line) == 3
    assert _Counting.reads == len(line)
    assert not hasattr(channel, "_STRING")  # the backtracking pattern is gone


def test_a_write_to_a_worker_that_stops_reading_waits_in_the_call_s_clock(monkeypatch):
    """The grader's writes never block: a stalled stdin ends in the call's time-out."""

    class Stalled:  # a worker that never reads its stdin and never answers
        def __init__(self):
            stdin_r, stdin_w = os.pipe()
            self.results_r, self.results_w = os.pipe()
            out_r, self.out_w = os.pipe()
            self.keep = stdin_r
            self.results = os.fdopen(self.results_r, "rb", buffering=0)
            self.process = type("P", (), {"stdin": os.fdopen(stdin_w, "wb"), "stdout": os.fdopen(out_r, "rb")})()

    worker = Stalled()
    talk = channel._Conversation(worker, bytearray(), channel.DEFAULT_LIMITS)
    done = threading.Event()

    def converse():
        talk.send(b"x" * (4 << 20))  # far more than any pipe holds
        try:
            talk.receive("c1", time.monotonic() + 0.3)
        except channel._Timeout:
            done.set()

    thread = threading.Thread(target=converse, daemon=True)
    thread.start()
    thread.join(10)
    assert done.is_set(), "the grader blocked writing to a worker that does not read"
    talk.selector.close()
    for fd in (worker.keep, worker.results_w, worker.out_w):
        os.close(fd)
