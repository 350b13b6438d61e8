"""Issue #18 item 11, fourth and fifth rounds: a submission graded cheaper, to the same results.

Each shortcut (the preparation's unchecked constructions, the reference's arguments without
their text, the call's text written directly, arrays in a narrower type where no bit is lost,
the worker's answers written together, the mistakes' answers computed as read, the channel's
one-pass number check, the judge's exact-match pass, the feedback's number text) is pinned
here to the long way it replaces. Throughput is measured by ``benchmarks/bench_grading.py``,
never timed here.
"""

import json
import os
import signal
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from armstrong.grading import publish
from armstrong.grading.cases import packed_json
from armstrong.grading.harness import NARROW_FROM, answer_pipe, decode_input, encode_input, pack_array
from armstrong.grading.hidden import expected_values, random_tests
from armstrong.grading.records import build, calibration_simplified, click_and_go, solve_three_pose_eye_in_hand
from armstrong.transforms import axis_angle_from_rotation, invert, make_transform, rotation_from_axis_angle

numbers = st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(10**6), 10**6)
arrays = hnp.arrays(
    np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=5), elements=st.floats(allow_nan=True)
)
poses = st.fixed_dictionaries({k: numbers for k in "xyzr"})
plain = st.recursive(
    st.none() | st.booleans() | numbers | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6,
)
rigs = st.fixed_dictionaries({"scripted_rig": st.dictionaries(st.text(max_size=4) | st.integers(0, 9), plain)})


def _nested(leaves):
    return st.recursive(leaves, lambda inner: st.tuples(inner, inner) | st.tuples(inner), max_leaves=4)


arguments = _nested(numbers | arrays | poses | rigs)  # what a case's text holds
live = _nested(numbers | arrays | poses)  # what the reference receives (a rig's world is built from its spec)


def _prepared(students):
    """Every random case's text and the bits of every expected value, for ``students``."""
    found = {}
    for student in students:
        tests = random_tests(student)
        expected = expected_values(tests)
        for test in tests:
            for case in test.cases:
                value = expected[case.id]
                full = value.alternatives()
                found[case.id + student] = (
                    case.wire,
                    np.asarray(value.value).tobytes(),
                    [(key, np.asarray(m).tobytes()) for key, m in full.mistakes],
                    [np.asarray(a).tobytes() for a in full.accepted],
                )
    return found


def test_the_cheaper_preparation_gives_the_long_way_s_bits(monkeypatch):
    """Unchecked matrices, Rodrigues and rotation logarithms, and the arguments without their text, change
    no bit of any case, of its mistakes' answers or of the other right answers (a proper rotation mean's)."""
    students = ("alice", "s0042", "0")
    quick = _prepared(students)
    monkeypatch.setattr(build, "T", make_transform)
    monkeypatch.setattr(build, "rotation_of", rotation_from_axis_angle)
    monkeypatch.setattr(build, "log_rotation", axis_angle_from_rotation)
    for module in (calibration_simplified, click_and_go):
        monkeypatch.setattr(module, "T", make_transform)
    monkeypatch.setattr(calibration_simplified, "inverse", invert)
    monkeypatch.setattr(calibration_simplified, "_estimates", calibration_simplified._variant_estimates)
    monkeypatch.setattr(solve_three_pose_eye_in_hand, "inverse", invert)
    monkeypatch.setattr(publish, "received", lambda value: decode_input(encode_input(value, packed=True)))
    assert _prepared(students) == quick


@settings(max_examples=300, deadline=None)
@given(arguments)
def test_a_case_s_text_is_json_s_text_of_its_packed_form(value):
    assert packed_json(value) == json.dumps(encode_input(value, packed=True))


whole_numbers = hnp.arrays(
    np.float64,
    hnp.array_shapes(min_dims=1, max_dims=3, min_side=4, max_side=9),
    elements=st.integers(-70000, 70000).map(float) | st.sampled_from([-0.0, 0.5, 1e-300, 3.0e38, np.nan, np.inf]),
)


@settings(max_examples=300, deadline=None)
@given(whole_numbers | arrays)
def test_an_array_sent_in_a_narrower_type_decodes_to_the_same_bits(array):
    """A narrower type is used exactly where every number survives it, -0.0 and NaN staying float64."""
    packed = pack_array(array)
    back = decode_input(json.loads(json.dumps(packed)))
    assert back.dtype == np.float64 and back.shape == array.shape and back.tobytes() == array.tobytes()
    assert back.flags.writeable and back.flags.owndata
    with np.errstate(all="ignore"):
        whole = np.isfinite(array) & (array == np.floor(array)) & (array >= -32768) & (array <= 32767)
    fits = array.size >= NARROW_FROM and whole.all() and not (np.signbit(array) & (array == 0)).any()
    assert (packed.get("d") == "<i2") == bool(fits)


def test_a_depth_image_travels_as_whole_numbers_in_a_quarter_of_the_text():
    """click_and_go's 80 x 60 depth images were 51 kB of base64 float64 a call, 60 % of what a worker read."""
    example = click_and_go.RECORD.public[0]
    image = example.args[2]
    wire = _wire_of(example.args)
    assert image.size == 4800 and '"d": "<i2"' in wire
    assert len(wire) < 0.3 * image.size * 8 * 4 / 3


def _wire_of(args):
    from armstrong.grading.cases import Case

    return Case("c", "click_and_go", args).wire


@pytest.fixture
def restore_sigalrm():
    previous = signal.getsignal(signal.SIGALRM)
    yield
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.signal(signal.SIGALRM, previous)


def test_answers_are_held_together_and_written_within_the_hold_time(restore_sigalrm):
    """Held, not lost: the timer writes them whatever runs meanwhile (here a sleep), and flush writes at once."""
    read, write = os.pipe()
    os.set_blocking(read, False)
    try:
        send, flush = answer_pipe(write, hold_s=0.05)
        lines = [f'{{"event": "result", "id": "c{i}"}}\n' for i in range(50)]
        for line in lines:
            send(line)
        with pytest.raises(BlockingIOError):
            os.read(read, 1 << 16)  # nothing written yet
        time.sleep(0.3)  # interrupted by the timer, whose handler writes, and resumed
        assert os.read(read, 1 << 16) == "".join(lines).encode()
        send("last\n")
        flush()
        assert os.read(read, 64) == b"last\n"
    finally:
        os.close(read)
        os.close(write)


STOPS = {  # a call that never ends (Python code: the timer still writes), one that ends its worker
    "hangs": ("        while True:\n            pass\n", "timeout", "within 0.5 s"),
    "exits": ("        os._exit(7)\n", "crash", "exit"),
}


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.text(st.characters(blacklist_categories=("Cs",)), max_size=300), st.sampled_from("-fs")),
        max_size=40,
    )
)
def test_held_answers_arrive_once_each_and_in_order(steps):
    """Whatever the timer interrupts (a line being held, a flush, a pause), each line arrives once, in order."""
    previous = signal.getsignal(signal.SIGALRM)
    read, write = os.pipe()
    try:
        send, flush = answer_pipe(write, hold_s=0.0002)
        for text, then in steps:
            send(text + "\n")
            if then == "f":
                flush()
            elif then == "s":
                time.sleep(0.0005)  # long enough for the timer to fire
        flush()
        os.set_blocking(read, False)
        received = b""
        while True:
            try:
                received += os.read(read, 1 << 16)
            except BlockingIOError:
                break
        assert received == "".join(text + "\n" for text, _ in steps).encode()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.close(read)
        os.close(write)


@pytest.mark.parametrize("isolation", ["none", "bwrap"])
@pytest.mark.parametrize("stop", STOPS)
def test_the_answers_before_a_call_that_stops_its_worker_still_count(isolation, stop):
    """Quick calls of one function, then one that hangs or ends the worker: only it fails (and the rest of
    its function, judged alike), never the quick ones before it, whose answers the worker may have held."""
    from armstrong.grading.channel import run_calls
    from armstrong.grading.sandbox import Limits, Runtime

    body, status, words = STOPS[stop]
    source = f"import os\ndef f(x):\n    if x > 5:\n{body}    return x\n"
    values = [1.0, 2.0, 3.0, 9.0, 4.0]
    calls = [{"id": f"c{i}", "function": "f", "args": [encode_input(x)]} for i, x in enumerate(values)]
    calls.insert(0, {"id": "other", "function": "g", "args": []})  # no such function: an answer all the same
    with Runtime() as runtime:
        report = run_calls(source, calls, runtime=runtime, limits=Limits(timeout_s=0.5), isolation=isolation)
    statuses = [report.outcomes[f"c{i}"].status for i in range(len(values))]
    assert report.outcomes["other"].status == "error" and report.outcomes["other"].error_type == "missing"
    assert statuses == ["ok", "ok", "ok", status, status], report.outcomes
    assert [report.outcomes[f"c{i}"].value["data"] for i in range(3)] == [[1.0], [2.0], [3.0]]
    assert words in report.outcomes["c3"].message and "not run" in report.outcomes["c4"].message


@pytest.mark.parametrize("isolation", ["none", "bwrap"])
def test_a_submission_that_takes_the_alarm_signal_still_gets_its_answers(isolation):
    """The timer is not the only writer: the worker writes all it holds after the last call it was sent
    (the adversarial suite's frame-grabbing handler had held every answer until each call timed out)."""
    from armstrong.grading.channel import run_calls
    from armstrong.grading.sandbox import Limits, Runtime

    source = "import signal\nsignal.signal(signal.SIGALRM, signal.SIG_IGN)\ndef f(x):\n    return 2 * x\n"
    calls = [{"id": f"c{i}", "function": "f", "args": [encode_input(float(i))]} for i in range(5)]
    with Runtime() as runtime:
        report = run_calls(source, calls, runtime=runtime, limits=Limits(timeout_s=0.5), isolation=isolation)
    assert [report.outcomes[f"c{i}"].value["data"] for i in range(5)] == [[0.0], [2.0], [4.0], [6.0], [8.0]]


def test_a_submission_s_calls_fit_its_worker_s_pipe_at_once(monkeypatch):
    """The calls' pipe is widened to hold all of a submission's calls (280 kB, against Linux's 64 kB default)."""
    import fcntl

    from armstrong.exercises import reference_for_rig
    from armstrong.grading import channel
    from armstrong.grading.grade import student_tests
    from armstrong.grading.protocol import encode_call
    from armstrong.grading.sandbox import Runtime

    read, write = os.pipe()
    try:
        fcntl.fcntl(write, fcntl.F_SETPIPE_SZ, channel.CALLS_PIPE_BYTES)
    except OSError as exc:  # the grader then writes 64 kB at a time, as before
        pytest.skip(f"this system does not let a pipe grow to 1 MiB (/proc/sys/fs/pipe-max-size): {exc}")
    finally:
        os.close(read)
        os.close(write)
    sizes = []
    widen = channel._widen
    monkeypatch.setattr(channel, "_widen", lambda fd: widen(fd) or sizes.append(fcntl.fcntl(fd, fcntl.F_GETPIPE_SZ)))
    tests, _ = student_tests("s0042")
    calls = [{"id": c.id, "function": c.exercise, "args": c.wire} for t in tests for c in t.cases]
    text = sum(len(encode_call(c["id"], c["function"], c["args"])) for c in calls)
    with Runtime() as runtime:
        report = channel.run_calls(reference_for_rig("s0042"), calls, runtime=runtime, isolation="none")
    assert all(o.status == "ok" for o in report.outcomes.values())
    assert text > 1 << 16 and sizes and min(sizes) >= text


@pytest.mark.parametrize("isolation", ["none", "bwrap"])
def test_a_submission_s_own_alarm_is_left_alone(isolation):
    """A watchdog the student's module arms for itself is never re-armed or cancelled by the worker's timer."""
    from armstrong.grading.channel import run_calls
    from armstrong.grading.sandbox import Limits, Runtime

    source = (
        "import signal, time\n"
        "def _watchdog(signum, frame):\n    raise TimeoutError('the watchdog fired')\n"
        "signal.signal(signal.SIGALRM, _watchdog)\nsignal.setitimer(signal.ITIMER_REAL, 20.0)\n"
        "def f(x):\n    start = time.monotonic()\n    while time.monotonic() - start < 0.01:\n        pass\n"
        "    return signal.getitimer(signal.ITIMER_REAL)[0]\n"
    )
    calls = [{"id": f"c{i}", "function": "f", "args": [encode_input(float(i))]} for i in range(6)]
    with Runtime() as runtime:
        report = run_calls(source, calls, runtime=runtime, limits=Limits(timeout_s=2.0), isolation=isolation)
    left = [report.outcomes[f"c{i}"].value["data"][0] for i in range(6)]  # its timer's time left, call by call
    assert all(15.0 < s <= 20.0 for s in left) and left == sorted(left, reverse=True), report.outcomes


def _same(a, b):
    if isinstance(a, np.ndarray):
        flags = ("C_CONTIGUOUS", "WRITEABLE", "OWNDATA")
        return (
            type(b) is np.ndarray
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.tobytes() == b.tobytes()
            and all(a.flags[f] == b.flags[f] for f in flags)
        )
    if isinstance(a, list):
        return type(b) is list and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and repr(a) == repr(b)  # a float or a Pose: -0.0 and NaN alike


@settings(max_examples=300, deadline=None)
@given(live | arrays.map(lambda a: a.T))
def test_the_reference_receives_what_a_worker_receives(value):
    """The reference's arguments: the worker's decoding of the packed text, the same types, bits and flags."""
    assert _same(decode_input(json.loads(packed_json(value))), publish.received(value))


def test_a_wrong_calibration_is_judged_with_each_variant_of_its_estimates_made_once(monkeypatch):
    """The accepted means, one sample and the entry-by-entry mean ask for the same estimates: made once a case."""
    made = []
    real = calibration_simplified._variant_estimates
    monkeypatch.setattr(calibration_simplified, "_variant_estimates", lambda *a, **k: made.append(k) or real(*a, **k))
    tests = [t for t in random_tests("s0042") if t.exercise == "calibration_simplified"]
    expected = expected_values(tests)
    for case in tests[0].cases:
        made.clear()
        full = expected[case.id].alternatives()
        assert len(full.mistakes) >= 4 and full.accepted
        variants = [tuple(sorted(k.items())) for k in made]
        assert len(variants) == len(set(variants)) <= 4, variants


def test_a_wrong_answer_computes_the_mistakes_only_up_to_the_one_it_made(monkeypatch):
    """Old code: the first wrong answer of a random case computed every mistake's answers (nine for this one)."""
    from armstrong.grading.diagnose import judge_value
    from armstrong.grading.harness import encode_output
    from armstrong.grading.records import load_records

    record = load_records()["get_robot_base_to_camera"]
    case = next(c for t in random_tests("alice") if t.exercise == record.name for c in t.cases)
    expected = expected_values([t for t in random_tests("alice") if t.exercise == record.name])[case.id]
    first = record.mistakes[0]
    answer = first.variant(expected.value, *case.args)
    made, real = [], publish._forms
    monkeypatch.setattr(publish, "_forms", lambda result: made.append(result) or real(result))
    verdict = judge_value(expected, encode_output(answer), hidden=True)
    assert verdict.mistake == first.key
    assert len(made) == 1 < len(record.mistakes)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats() | st.integers(-(2**1100), 2**1100) | st.sampled_from(["nan", "inf", "-inf", "x"]), max_size=20)
)
def test_a_result_s_numbers_are_checked_as_one_by_one(data):
    """The channel's shortcut for plain finite floats accepts and refuses what checking each number does."""
    from armstrong.grading.protocol import ProtocolViolation, _number, _numbers

    def outcome(check):
        try:
            return [repr(x) for x in check(list(data))]
        except ProtocolViolation as exc:
            return str(exc)

    assert outcome(_numbers) == outcome(lambda items: [_number(x) for x in items])


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=6) | st.binary(max_size=6).map(lambda b: b"{" + b))
def test_a_line_s_encoding_is_json_s_detection(line):
    from armstrong.grading.protocol import _encoding

    assert _encoding(line) == json.detect_encoding(line)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-3, 2**41) | st.booleans() | st.floats(0, 20) | st.text(max_size=2), max_size=34))
def test_a_shape_is_refused_exactly_where_checking_each_size_refuses_it(shape):
    from armstrong.grading.protocol import ProtocolViolation, _value

    sizes = len(shape) <= 32 and all(type(n) is int and 0 <= n < 2**40 for n in shape)
    try:
        _value({"kind": "too_big", "type": "numpy.ndarray", "shape": shape})
        kept = True
    except ProtocolViolation:
        kept = False
    assert kept == sizes


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(["transform", "rotation", "point", "points", "dict", "affine", "array"]),
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=4), elements=st.floats(-1e3, 1e3)),
    st.data(),
)
def test_an_answer_equal_to_the_reference_s_numbers_gets_the_long_way_s_verdict(kind, value, data):
    """The judge's shortcut for the reference's very numbers: the verdict the tolerances give, whatever the shape."""
    from armstrong.grading.diagnose import Expected, judge_value
    from armstrong.grading.harness import encode_output

    keys = tuple(f"k{i}" for i in range(value.size)) if kind == "dict" else ()
    expected = Expected(kind, value, keys=keys)
    answer = data.draw(st.sampled_from([value, value.reshape(-1), value.reshape(-1, 1), value.T]))
    sent = encode_output(answer)
    long_way = {**sent, "data": tuple(sent["data"])}  # a tuple is never the shortcut's list: judged in full
    a, b = judge_value(expected, sent), judge_value(expected, long_way)
    assert (a.passed, a.mistake, a.detail) == (b.passed, b.mistake, b.detail)


@settings(max_examples=300, deadline=None)
@given(
    hnp.arrays(
        np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4), elements=st.floats()
    ).filter(
        lambda array: array.size <= 16  # larger ones are named by their shape
    )
)
def test_an_input_is_shown_as_numpy_writes_it(array):
    """Feedback's inputs: NumPy's text of the rounded numbers on one line, NaN, infinities and empty arrays too."""
    from armstrong.grading.cases import show

    text = np.array2string(
        np.round(array, 4) + 0.0, separator=", ", max_line_width=10_000, formatter={"float": "{:g}".format}
    )
    assert show(array) == " ".join(text.split())


def test_a_point_expected_as_a_row_gets_the_long_way_s_verdict_from_the_shortcut_too():
    # Hypothesis found it in the merged full run: the shortcut passed what the long way fails
    from armstrong.grading.diagnose import Expected, judge_value
    from armstrong.grading.harness import encode_output

    expected = Expected("point", np.zeros((1, 3)))
    sent = encode_output(np.zeros((1, 3)))
    long_way = {**sent, "data": tuple(sent["data"])}
    assert judge_value(expected, sent).passed == judge_value(expected, long_way).passed
