"""Issue #18, item 12: Hypothesis throws arbitrary bytes at the grader's boundaries.

The channel (any bytes a worker sends), the folder names (any bytes a file system allows) and
the files (any bytes, any encoding a Python file may declare). Invariants: the grader never
raises; one row per submission; the batch completes; the controls keep 100. The decoding
property takes the interpreter as its reference: a file means what ``compile`` says it means.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from armstrong.exercises import reference_for_rig
from armstrong.grading.grade import discover, grade_submissions
from armstrong.grading.protocol import LineReader, ProtocolViolation, nesting, parse_message
from armstrong.grading.source import decode_source
from armstrong.grading.students import same_student, storage_names, student_id

REPO = Path(__file__).resolve().parents[1]
REFERENCE = (REPO / "solutions" / "utils.py").read_text()
#: Slow examples (each grades a batch): few, no example database left in the checkout.
BATCH = settings(
    max_examples=5,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
FAST = settings(max_examples=300, deadline=None, database=None)
needs_bwrap = pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed")


def _encodable(value) -> None:
    """Every string in a parsed message can be written to a UTF-8 file (strictly)."""
    json.dumps(value, ensure_ascii=False, allow_nan=True).encode("utf-8")


# --- the channel ---------------------------------------------------------------------

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**500), max_value=10**500)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(alphabet=st.characters(exclude_categories=()), max_size=20)  # lone surrogates too
    | st.sampled_from(["\ud800", "a\udfffb", "caf\udce9"]),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=5),
    max_leaves=30,
)
#: Lines shaped like the protocol's, with hostile fields: reach past the first checks.
events = st.fixed_dictionaries(
    {"event": st.sampled_from(["ready", "imported", "import_error", "result", "error", "refused", "start"])},
    optional={
        "id": st.sampled_from(["c1", "c2", 7]),
        "value": st.fixed_dictionaries(
            {"kind": st.sampled_from(["array", "dict", "none", "not_numbers", "too_big", "pickle"])},
            optional={"type": json_values, "shape": json_values, "data": json_values, "keys": json_values},
        ),
        "type": json_values,
        "message": json_values,
        "what": json_values,
        "isolation": json_values,
    },
)


def _depth(value) -> int:
    if isinstance(value, list):
        return 1 + max(map(_depth, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(_depth, value.values()), default=0)
    return 0


@FAST
@given(line=st.binary(max_size=4000), expect=st.sampled_from(["ready", "import", "c1"]))
def test_any_bytes_are_a_message_or_a_violation(line, expect):
    try:
        _encodable(parse_message(line, expect))
    except ProtocolViolation:
        pass


@FAST
@given(message=events, expect=st.sampled_from(["ready", "import", "c1"]))
def test_any_protocol_shaped_line_is_a_clean_message_or_a_violation(message, expect):
    line = json.dumps(message).encode()  # json escapes lone surrogates: "\ud800" reaches the parser
    try:
        parsed = parse_message(line, expect)
    except ProtocolViolation:
        return
    _encodable(parsed)
    for number in parsed.get("value", {}).get("data", []):
        assert type(number) is float and (math.isfinite(number) or str(number) in ("nan", "inf", "-inf"))


@FAST
@given(value=json_values)
def test_nesting_is_the_depth_json_gives(value):
    assert nesting(json.dumps(value).encode(), stop=10**6) == _depth(value)


@FAST
@given(chunks=st.lists(st.binary(max_size=300), max_size=30))
def test_the_line_reader_loses_and_invents_nothing(chunks):
    reader, lines = LineReader(), []
    for chunk in chunks:
        lines += reader.feed(chunk)
    stream = b"".join(chunks)
    assert lines == stream.split(b"\n")[:-1]


@needs_bwrap
@BATCH
@given(noise=st.lists(st.binary(min_size=1, max_size=600), min_size=1, max_size=4))
def test_any_bytes_a_worker_sends_leave_the_batch_whole(noise):
    sender = (
        REFERENCE + "\nimport os\n_NOISE = " + repr(noise) + "\n"
        "def get_robot_base_to_ee(pose):\n"
        "    for line in _NOISE:\n"
        "        for fd in range(3, 40):\n"
        "            try:\n                os.write(fd, line)\n            except OSError:\n                pass\n"
        "    return np.eye(4)\n"
    )
    with tempfile.TemporaryDirectory() as root:
        rows = _batch(Path(root), {"noisy": sender.encode()})
        assert set(rows) == {"control", "noisy"}


# --- folder names and files ----------------------------------------------------------

#: What a Linux file name may be: any bytes but "/" and NUL, not "." or "..".
folder_names = st.binary(min_size=1, max_size=40).filter(lambda b: b"/" not in b and b"\0" not in b)
folder_names = folder_names.filter(lambda b: b not in (b".", b"..") and same_student(student_id(b)) != "control")
file_bytes = st.binary(max_size=300) | st.text(max_size=100).map(lambda t: t.encode("utf-8", "surrogatepass"))


def _batch(root: Path, files: dict[str | bytes, bytes | None]) -> dict:
    """Grade ``files`` (folder name -> utils.py bytes, None: no file) beside a control."""
    subs = root / "subs"
    subs.mkdir()
    (subs / "control").mkdir()
    (subs / "control" / "utils.py").write_text(reference_for_rig("control"))
    for name, data in files.items():
        folder = os.path.join(os.fsencode(subs), os.fsencode(name))
        os.mkdir(folder)
        if data is not None:
            Path(os.fsdecode(folder), "utils.py").write_bytes(data)
    out = root / "out"
    rows = grade_submissions([subs], out, jobs=2, timeout_s=0.5, submission_timeout_s=10.0, progress=False)
    assert rows["control"]["score"] == 100
    table = list(csv.DictReader((out / "grades.csv").read_text(encoding="utf-8").splitlines()))
    assert len(table) == len(rows)
    for folder in out.iterdir():
        if folder.is_dir():
            json.loads((folder / "results.json").read_text(encoding="utf-8"))
            (folder / "feedback.md").read_text(encoding="utf-8")
    return rows


@needs_bwrap
@BATCH
@given(files=st.dictionaries(folder_names, st.none() | file_bytes, min_size=1, max_size=5))
def test_any_folder_names_and_files_get_one_row_each(files):
    with tempfile.TemporaryDirectory() as root:
        rows = _batch(Path(root), files)
    shown = [name for name in files if not name.startswith(b".")]
    assert len(rows) == len(shown) + 1


@FAST
@given(names=st.lists(folder_names, max_size=8, unique=True))
def test_ids_and_their_folders_are_unique_and_safe(names):
    found = discover_names(names)
    ids = [s.student for s in found]
    assert len(ids) == len(set(ids)) == len([n for n in names if not n.startswith(b".")])
    _encodable(ids)
    folders = storage_names(ids)
    assert len({f.casefold() for f in folders.values()}) == len(ids)
    for folder in folders.values():
        assert "/" not in folder and not folder.startswith(".") and folder.casefold() not in ("grades.csv",)
        assert len(folder.encode()) <= 255


def discover_names(names: list[bytes]):
    with tempfile.TemporaryDirectory() as root:
        for name in names:
            os.mkdir(os.path.join(os.fsencode(root), name))
        return discover([root], warn=lambda message: None) if names else []


# --- decoding, against the interpreter -----------------------------------------------

codecs_python_reads = st.sampled_from(["utf-8", "latin-1", "cp1252", "ascii", "iso8859-15", "koi8-r", "shift_jis"])


@FAST
@given(data=file_bytes)
def test_any_file_bytes_decode_or_say_why(data):
    text, problem = decode_source(data)
    assert bool(text) != bool(problem) or not data.strip(b"\xef\xbb\xbf")
    _encodable([text, problem])


@FAST
@given(
    value=st.text(max_size=40),
    codec=codecs_python_reads,
    cookie=st.booleans(),
    bom=st.booleans(),
    newline=st.sampled_from(["\n", "\r\n", "\r"]),
)
# shift_jis writes the yen sign as 0x5c: read as UTF-8 the file is x = '\' (a syntax error, not an encoding one)
@example(value="\u00a5", codec="shift_jis", cookie=False, bom=False, newline="\n")
def test_a_file_means_what_the_interpreter_says(value, codec, cookie, bom, newline):
    text = (f"# -*- coding: {codec} -*-\n" if cookie else "") + f"x = {value!r}\ny = 1\n"
    try:
        data = (b"\xef\xbb\xbf" if bom else b"") + text.replace("\n", newline).encode(codec)
    except UnicodeEncodeError:
        assume(False)
    try:
        expected = {}
        exec(compile(data, "utils.py", "exec"), expected)
    except SyntaxError:
        expected = None
    decoded, problem = decode_source(data)
    if expected is None:  # refused as text, or text that does not compile either (graded as such)
        if not problem:
            with pytest.raises(SyntaxError):
                compile(decoded, "utils.py", "exec")
        return
    got = {}
    exec(compile(decoded, "utils.py", "exec"), got)
    assert (got["x"], got["y"]) == (expected["x"], expected["y"])
