"""The grading protocol between the grader and a worker: its messages and their strict parser.

The worker runs a student's code, so every byte it sends is hostile. The grader writes
the calls (a JSON line each, all at once) on the worker's stdin; the worker runs them in
order and answers each on its result pipe with one JSON line, several written together (an
answer waits at most :data:`~armstrong.grading.harness.HOLD_S` while Python code runs). Each
call's clock is the grader's: it starts when the previous answer arrives. The grader never
lets the worker steer it:

- a line is at most :data:`MAX_LINE` bytes and nests at most :data:`MAX_DEPTH` levels
  (``json`` would recurse on 200 000 ``[``);
- each message matches a schema: a known ``event``, the id of the call being run, strings
  of bounded length, arrays of at most 256 numbers, no dimension over 16, finite numbers (a NaN or an
  infinity the student returned travels as the string ``"nan"``, ``"inf"`` or ``"-inf"``);
- a call may send at most :data:`MAX_MESSAGES` messages (the audit hook's ``refused``
  notes included);
- there is no message that starts, stops or re-arms a clock: the grader owns them.

Any violation raises :class:`ProtocolViolation`;
:func:`~armstrong.grading.channel.run_calls`, the grader's side of the conversation, then ends
that submission with :data:`BROKE_PROTOCOL` and the batch goes on to the next one.

Examples
--------
>>> parse_message(b'{"event": "result", "id": "c1", "value": {"type": "float", "kind": "array",'
...               b' "shape": [], "data": ["nan"]}}', "c1")["value"]["data"]
[nan]
>>> parse_message(b'{"event": "start", "id": "x"}', "c1")
Traceback (most recent call last):
...
armstrong.grading.protocol.ProtocolViolation: unknown event 'start'
"""

from __future__ import annotations

import functools
import json
import math
import re
import sys
from typing import Any

#: Longest line the worker may send (a 16x16 result is about 6 kB).
MAX_LINE = 32 * 1024
#: Deepest nesting of ``[`` and ``{`` in one line (a result needs 3).
MAX_DEPTH = 6
#: Messages one call (or the import) may send before the submission is stopped.
MAX_MESSAGES = 64
#: Largest dimension, most dimensions and most numbers of a returned array.
MAX_DIM, MAX_NDIM, MAX_SIZE = 16, 3, 256
#: Longest text field kept (messages, type names, what was refused).
MAX_TEXT = 300
#: Named numbers a function may return as a dict.
MAX_ITEMS = 16
#: Largest finite float: an integer beyond it is a violation, like a literal ``1e999``.
FLOAT_MAX = sys.float_info.max
#: What the feedback says when a worker broke any rule of this module.
BROKE_PROTOCOL = "the submission broke the grading protocol"

_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_SURROGATE = re.compile("[\ud800-\udfff]")
_KINDS = frozenset(("none", "array", "dict", "not_numbers", "too_big"))
_INT, _FLOAT = frozenset((int,)), frozenset((float,))


class ProtocolViolation(Exception):  # noqa: N818  (the name says what happened)
    """A message from the worker broke the protocol; ``str()`` says which rule."""


def safe_text(text: str) -> str:
    """``text`` with every lone surrogate (which no UTF-8 file can hold) replaced by U+FFFD.

    JSON's ``"\\ud800"`` escape decodes to a lone surrogate, and so does a folder name that is
    not UTF-8 (``os.fsdecode``'s surrogateescape); either would make a strict UTF-8 write raise.

    Examples
    --------
    >>> safe_text("caf\\udce9 \\ud800 ok") == "caf\\ufffd \\ufffd ok"
    True
    """
    return _SURROGATE.sub("\ufffd", text)


def _text(message: dict[str, Any], key: str, required: bool = True) -> str:
    value = message.get(key, None if required else "")
    if type(value) is not str:
        raise ProtocolViolation(f"{key!r} is not a string")
    return safe_text(value[:MAX_TEXT])


def _number(value: Any) -> float:
    if type(value) is str and value in _NONFINITE:
        return _NONFINITE[value]
    if type(value) is float and math.isfinite(value):
        return value
    if type(value) is int and -FLOAT_MAX <= value <= FLOAT_MAX:  # compared exactly: math.isfinite(10**400) raises
        return float(value)
    raise ProtocolViolation("a number is not a finite int or float")


def _value(raw: Any) -> dict[str, Any]:
    """Check a returned value's description and rebuild it with plain types."""
    if type(raw) is not dict:
        raise ProtocolViolation("'value' is not an object")
    kind = raw.get("kind")
    if kind not in _KINDS:
        raise ProtocolViolation(f"unknown value kind {str(kind)[:40]!r}")
    value: dict[str, Any] = {"kind": kind, "type": _text(raw, "type")}
    if kind == "not_numbers":
        value["error"] = _text(raw, "error")
    if kind in ("array", "too_big"):
        shape = raw.get("shape")
        if (
            type(shape) is not list
            or len(shape) > 32
            or not set(map(type, shape)) <= _INT  # a bool is no size
            or shape
            and (min(shape) < 0 or max(shape) >= 2**40)
        ):
            raise ProtocolViolation("'shape' is not a short list of sizes")
        value["shape"] = list(shape)
    if kind == "array":
        shape = value["shape"]
        if len(shape) > MAX_NDIM or max(shape, default=0) > MAX_DIM or math.prod(shape) > MAX_SIZE:
            raise ProtocolViolation(f"an array result larger than {MAX_DIM}x{MAX_DIM}")
        data = raw.get("data")
        if type(data) is not list or len(data) != math.prod(value["shape"]):
            raise ProtocolViolation("'data' does not match 'shape'")
        value["data"] = _numbers(data)
    if kind == "dict":
        keys, data = raw.get("keys"), raw.get("data")
        if (
            type(keys) is not list
            or type(data) is not list
            or len(keys) != len(data)
            or len(keys) > MAX_ITEMS
            or any(type(k) is not str for k in keys)
        ):
            raise ProtocolViolation(f"'keys' and 'data' are not at most {MAX_ITEMS} names and as many numbers")
        value["keys"] = [safe_text(k[:MAX_TEXT]) for k in keys]
        value["data"] = _numbers(data)
    return value


def _numbers(data: list[Any]) -> list[float]:
    """Each of ``data`` checked by :func:`_number`; all floats with a finite sum are all finite: kept as they are."""
    if set(map(type, data)) <= _FLOAT and math.isfinite(sum(data)):
        return data
    return [_number(x) for x in data]


def nesting(line: bytes, stop: int = MAX_DEPTH) -> int:
    """How deep ``[`` and ``{`` nest outside strings, in one pass (stops once past ``stop``).

    A scan, not a regex: the string-skipping pattern this replaced backtracked quadratically on
    a line of escaped quotes (6-15 s of the grader's CPU for 32 kB).

    Examples
    --------
    >>> nesting(b'{"a": [1, "[[[", {"b": "\\\\"}]}')
    3
    """
    depth = deepest = 0
    in_string = escaped = False
    for byte in line:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:  # closing quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte == 0x5B or byte == 0x7B:  # [ {
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > stop:
                    break
        elif byte == 0x5D or byte == 0x7D:  # ] }
            depth -= 1
    return deepest


def _refuse_constant(name: str) -> float:
    raise ProtocolViolation(f"{name} is not a finite number")


_DECODER = json.JSONDecoder(parse_constant=_refuse_constant)


def _encoding(line: bytes) -> str:
    """``json.detect_encoding(line)``, at once for what a worker sends: ``{`` then a byte that is not 0."""
    if line[:1] == b"{" and line[1:2] not in (b"\x00", b""):
        return "utf-8"
    return json.detect_encoding(line)


def parse_message(line: bytes, expect: str) -> dict[str, Any]:
    """Parse and check one line from the worker, given what the grader waits for.

    Parameters
    ----------
    line : bytes
        One line, without its newline.
    expect : str
        ``"ready"`` while the worker starts, ``"import"`` while it imports the student's
        module, else the id of the call being run.

    Returns
    -------
    dict
        The message with plain, checked types (numbers as floats, NaN restored).

    Raises
    ------
    ProtocolViolation
        Whatever rule the line broke.
    """
    if len(line) > MAX_LINE:
        raise ProtocolViolation(f"a line over {MAX_LINE} bytes")
    if line.count(b"[") + line.count(b"{") > MAX_DEPTH and nesting(line) > MAX_DEPTH:
        raise ProtocolViolation(f"a line nested deeper than {MAX_DEPTH}")
    try:  # json.loads(line, parse_constant=...), without making a decoder for each line
        message = _DECODER.decode(line.decode(_encoding(line), "surrogatepass"))
    except ProtocolViolation:
        raise
    except (ValueError, RecursionError) as exc:
        raise ProtocolViolation(f"a line that is not JSON ({type(exc).__name__})") from None
    if type(message) is not dict or type(message.get("event")) is not str:
        raise ProtocolViolation("a line that is not an event object")
    event = message["event"]
    if event == "refused" and expect != "ready":
        return {"event": event, "what": _text(message, "what")}
    if event in ("ready", "harness_error") and expect == "ready":
        if event == "harness_error":
            return {"event": event, "message": _text(message, "message")}
        layers = message.get("isolation")
        if type(layers) is not list or len(layers) > 16 or any(type(x) is not str for x in layers):
            raise ProtocolViolation("a malformed 'ready'")
        return {"event": event, "isolation": [safe_text(x[:MAX_TEXT]) for x in layers]}
    if event in ("imported", "import_error") and expect == "import":
        if event == "imported":
            return {"event": event}
        return {"event": event, "type": _text(message, "type"), "message": _text(message, "message")}
    if event in ("result", "error") and expect not in ("ready", "import"):
        if message.get("id") != expect:
            raise ProtocolViolation(f"a {event!r} for a call that is not running")
        if event == "result":
            return {"event": event, "id": expect, "value": _value(message.get("value"))}
        return {"event": event, "id": expect, "type": _text(message, "type"), "message": _text(message, "message")}
    if event in ("refused", "ready", "harness_error", "imported", "import_error", "result", "error"):
        raise ProtocolViolation(f"{event!r} out of turn")
    raise ProtocolViolation(f"unknown event {event[:40]!r}")


class LineReader:
    """Split the worker's result stream into lines, never holding more than one line's cap."""

    def __init__(self) -> None:
        self._buffer = b""

    def feed(self, chunk: bytes) -> list[bytes]:
        """The complete lines in ``chunk`` (with what came before); raises on an overlong line."""
        *lines, self._buffer = (self._buffer + chunk).split(b"\n")
        if len(self._buffer) > MAX_LINE:
            raise ProtocolViolation(f"a line over {MAX_LINE} bytes")
        return lines


def encode_call(call_id: str, function: str, args: list[Any] | str, last: bool = False) -> bytes:
    """One call as the line the grader writes to the worker's stdin.

    ``args`` is the list of arguments in :func:`~armstrong.grading.harness.encode_input`'s
    form, or its JSON text already (:attr:`~armstrong.grading.cases.Case.wire`): the same line.
    ``last``: no call follows it for now (the worker writes every answer it holds after it).

    Examples
    --------
    >>> encode_call("c1", "get_gripper_to_tag", [])
    b'{"id": "c1", "function": "get_gripper_to_tag", "args": []}\\n'
    >>> args = [{"t": "float", "v": 9.0}]
    >>> encode_call("c1", "rotation_z", json.dumps(args)) == encode_call("c1", "rotation_z", args)
    True
    """
    text = args if type(args) is str else json.dumps(args)
    end = ', "last": true}' if last else "}"
    return f'{{"id": {_json_text(call_id)}, "function": {_json_text(function)}, "args": {text}{end}\n'.encode()


@functools.lru_cache(maxsize=4096)
def _json_text(text: str) -> str:
    """``json.dumps(text)``, once per id and name (every student's cases have the same ids)."""
    return json.dumps(text)
