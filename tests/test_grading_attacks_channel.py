"""The channel's strict parser, line by line: every forged or malformed line is a violation.

(The same lines sent by real submissions, in a batch, are in ``test_grading_attacks.py``.)
"""

from __future__ import annotations

import math

import pytest

from armstrong.grading.harness import encode_output
from armstrong.grading.protocol import MAX_LINE, LineReader, ProtocolViolation, encode_call, parse_message


def _result(value: str, call_id: str = "c1") -> bytes:
    return f'{{"event": "result", "id": "{call_id}", "value": {value}}}'.encode()


GOOD = _result('{"type": "numpy.ndarray", "kind": "array", "shape": [2, 2], "data": [1, 2, 3, "-inf"]}')

FORGED = {
    "unknown event": b'{"event": "start", "id": "c1"}',
    "result for another call": _result('{"type": "t", "kind": "none"}', "c2"),
    "200 000 brackets": b"[" * 200_000,
    "deep but short": b"[" * 100 + b"]" * 100,
    "Infinity in a shape": _result('{"type": "t", "kind": "array", "shape": [Infinity], "data": []}'),
    "NaN literal in data": _result('{"type": "t", "kind": "array", "shape": [1], "data": [NaN]}'),
    "huge number": _result('{"type": "t", "kind": "array", "shape": [1], "data": [1e999]}'),
    "bool as a size": _result('{"type": "t", "kind": "array", "shape": [true], "data": [1]}'),
    "shape over 16": _result('{"type": "t", "kind": "array", "shape": [17], "data": [' + "1," * 16 + "1]}"),
    "data not matching shape": _result('{"type": "t", "kind": "array", "shape": [3], "data": [1]}'),
    "string number": _result('{"type": "t", "kind": "array", "shape": [1], "data": ["1"]}'),
    "wrong type of event": b'{"event": ["result"], "id": 7}',
    "not an object": b'"result"',
    "not JSON": b"\xff\xfe garbage",
    "ready while a call runs": b'{"event": "ready", "isolation": []}',
    "import error while a call runs": b'{"event": "import_error", "type": "X", "message": "y"}',
    "value not an object": _result('"all"'),
    "unknown kind": _result('{"type": "t", "kind": "pickle"}'),
    "type not a string": _result('{"type": 5, "kind": "none"}'),
    "dict of too many": _result(
        '{"type": "t", "kind": "dict", "keys": ['
        + ", ".join(f'"k{i}"' for i in range(17))
        + '], "data": ['
        + ", ".join("1" for _ in range(17))
        + "]}"
    ),
    "dict keys and data apart": _result('{"type": "t", "kind": "dict", "keys": ["a", "b"], "data": [1]}'),
}


def test_a_good_result_is_rebuilt_with_plain_types():
    message = parse_message(GOOD, "c1")
    assert message["value"]["shape"] == [2, 2]
    assert message["value"]["data"][:3] == [1.0, 2.0, 3.0] and message["value"]["data"][3] == -math.inf


@pytest.mark.parametrize("name", list(FORGED))
def test_a_forged_line_is_a_violation_not_a_crash(name):
    with pytest.raises(ProtocolViolation):
        parse_message(FORGED[name], "c1")


def test_turns_are_enforced():
    assert parse_message(b'{"event": "ready", "isolation": ["x"]}', "ready")["isolation"] == ["x"]
    with pytest.raises(ProtocolViolation, match="out of turn"):
        parse_message(b'{"event": "imported"}', "ready")
    with pytest.raises(ProtocolViolation, match="out of turn"):
        parse_message(b'{"event": "refused", "what": "x"}', "ready")  # no student code runs before ready
    with pytest.raises(ProtocolViolation):
        parse_message(GOOD, "import")
    assert parse_message(b'{"event": "harness_error", "message": "m"}', "ready")["event"] == "harness_error"
    with pytest.raises(ProtocolViolation):
        parse_message(b'{"event": "harness_error", "message": "m"}', "c1")  # a student cannot stop the batch


def test_long_text_is_cut():
    message = parse_message(
        ('{"event": "error", "id": "c1", "type": "E", "message": "' + "x" * 5000 + '"}').encode(), "c1"
    )
    assert len(message["message"]) == 300


def test_the_line_reader_never_holds_more_than_a_line():
    reader = LineReader()
    assert reader.feed(b'{"a": 1}\n{"b"') == [b'{"a": 1}']
    assert reader.feed(b": 2}\n") == [b'{"b": 2}']
    with pytest.raises(ProtocolViolation):
        for _ in range(MAX_LINE // 1000 + 2):
            reader.feed(b"x" * 1000)


@pytest.mark.parametrize(
    "value",
    [[[1.0, float("nan")], [float("inf"), 2.0]], 3.5, {"rms_mm": float("nan")}, None, "text", [[1] * 17], [[[1.0]]]],
)
def test_what_the_harness_encodes_the_parser_accepts(value):
    import json

    line = json.dumps({"event": "result", "id": "c1", "value": encode_output(value)}).encode()
    assert parse_message(line, "c1")["value"]["kind"] in ("array", "dict", "none", "not_numbers", "too_big")


def test_calls_are_one_line_each():
    line = encode_call("c1", "f", [{"t": "float", "v": 1.0}])
    assert line.endswith(b"\n") and line.count(b"\n") == 1
