"""The worker that runs one submission's functions, out of the grader's process.

Started by :mod:`armstrong.grading.sandbox` as ``python -I -S -u -B harness.py`` (inside
bubblewrap, or as an unprivileged uid, or plainly). It imports nothing of the grader: only
the standard library, NumPy and the kit modules in its runtime folder. It speaks the
protocol of :mod:`armstrong.grading.protocol`: the job is the first line on stdin, then one
call per line, each answered on the result pipe (``result_fd``) by one JSON line. Before
the student's code runs it

1. imports what a student may use (NumPy, the allowed kit helpers, common stdlib modules)
   and hides every other name of the kit (:mod:`armstrong.grading.allowlist`),
2. in bubblewrap as root: mounts the scratch tmpfs with a size and file-count cap, and
   switches to its unprivileged uid (``container``: only the uid switch),
3. sets resource limits (memory, CPU time, file size, open files, processes, no core dumps),
4. installs an audit hook (a second layer, :mod:`armstrong.grading.audit_hook`) that refuses
   file access outside the scratch folder (reads also inside the standard library, but not
   its package folders, and NumPy), more than ``scratch_files`` new files, subprocesses, sockets, ctypes, sqlite3,
   C extensions from elsewhere or under another name, new built-in modules, and frame or
   garbage-collector introspection.

Values cross back as plain JSON numbers, never pickle. Its ``encode``/``decode`` helpers are
also what the grader uses to describe inputs, so the two sides agree on the format.
"""

from __future__ import annotations

import binascii
import json
import math
import os
import sys
from typing import Any

#: A returned array with more numbers, dimensions or a longer side is reported, not sent
#: (the protocol's limits: :mod:`armstrong.grading.protocol`).
MAX_SIZE, MAX_NDIM, MAX_DIM = 256, 3, 16
#: Named numbers a function may return as a dict.
MAX_ITEMS = 16


#: Narrower types an array of at least :data:`NARROW_FROM` numbers travels in when every one of
#: its numbers converts back to the very same float64 bits (a depth image's whole numbers in
#: ``int16``: a quarter of the bytes to write, read and decode); tried in this order.
NARROW_TYPES = ("<i2", "<i4", "<f4")
NARROW_FROM = 64


def pack_array(array: Any) -> dict[str, Any]:
    """A float64 array as its bytes in base64, in the narrowest of :data:`NARROW_TYPES` that loses nothing.

    ``"d"`` names the narrower type, if any; :func:`decode_input` gives back the same float64
    bits either way (a NaN's payload and -0.0 included: such an array stays float64).

    Examples
    --------
    >>> pack_array([0.5, 2.0])
    {'t': 'f64', 'v': 'AAAAAAAA4D8AAAAAAAAAQA==', 's': [2]}
    >>> pack_array([4500.0] * 64)["d"], float(decode_input(pack_array([4500.0] * 64)).sum())
    ('<i2', 288000.0)
    """
    import numpy as np

    array = np.asarray(array, dtype="<f8")
    packed = {"t": "f64", "v": "", "s": [*array.shape]}
    data = array.tobytes()
    if array.size >= NARROW_FROM:
        with np.errstate(all="ignore"):  # a cast that overflows is a type that does not fit
            for narrow in NARROW_TYPES:
                candidate = array.astype(narrow)
                if candidate.astype("<f8").tobytes() == data:
                    data, packed["d"] = candidate.tobytes(), narrow
                    break
    packed["v"] = binascii.b2a_base64(data, newline=False).decode()
    return packed


def encode_input(value: Any, packed: bool = False) -> dict[str, Any]:
    """Describe an exercise argument as plain data (tagged JSON).

    ``packed``: an array as its bytes in base64 (:func:`pack_array`: the line to a worker, where
    a depth image is 4800 numbers, which JSON writes and reads ten times slower), else a list of
    numbers (the public data a student's bundle reads). :func:`decode_input` reads both, to the same array.

    Examples
    --------
    >>> encode_input(1.5)
    {'t': 'float', 'v': 1.5}
    >>> encode_input([0.5, 2.0], packed=True)
    {'t': 'f64', 'v': 'AAAAAAAA4D8AAAAAAAAAQA==', 's': [2]}
    """
    import numpy as np

    if isinstance(value, dict) and set(value) == {"x", "y", "z", "r"}:
        return {"t": "pose", "v": [float(value[k]) for k in "xyzr"]}
    if isinstance(value, dict) and "scripted_rig" in value:  # a stand-in device (armstrong.scripted_rig)
        return {"t": "rig", "v": json.loads(json.dumps(value["scripted_rig"]))}
    if isinstance(value, (int, float)):
        return {"t": "float", "v": float(value)}
    if isinstance(value, tuple):
        return {"t": "list", "v": [encode_input(v, packed) for v in value]}
    if packed:
        return pack_array(value)
    return {"t": "array", "v": np.asarray(value, dtype=float).tolist()}


def decode_input(data: dict[str, Any]) -> Any:
    """Rebuild an argument from :func:`encode_input`'s form (``Pose``, array, float, list).

    Examples
    --------
    >>> decode_input({"t": "pose", "v": [200, 0, 50, 90]}).position.r
    90.0
    """
    import numpy as np

    kind, value = data["t"], data["v"]
    if kind == "pose":
        from armstrong.arm import Pose

        return Pose.from_xyzr(*value)
    if kind == "rig":
        return (_RIG_PART or _import_rig_part())(value)
    if kind == "float":
        return float(value)
    if kind == "list":
        return [decode_input(v) for v in value]
    if kind == "f64":  # a copy: writable, and the machine's own float64
        raw = np.frombuffer(binascii.a2b_base64(value), dtype=data.get("d", "<f8"))
        return raw.reshape(data["s"]).astype(float)
    return np.array(value, dtype=float)


#: :func:`armstrong.scripted_rig.rig_part`, bound in the worker before the kit's names are hidden.
_RIG_PART: Any = None


def _import_rig_part() -> Any:
    from armstrong.scripted_rig import rig_part

    return rig_part


def _plain(number: float) -> float | str:
    """A float JSON can carry strictly: non-finite values as ``"nan"``, ``"inf"``, ``"-inf"``."""
    if math.isfinite(number):
        return number
    return "nan" if math.isnan(number) else ("inf" if number > 0 else "-inf")


def encode_output(value: Any) -> dict[str, Any]:
    """What a student's function returned, as plain data the grader can check.

    The type is named (for feedback); the numbers are copied out of whatever array-like
    came back into a plain float64 list, so an ndarray subclass's overridden ``__eq__``
    plays no part in grading. A dict of named numbers (``error_statistics``) comes back
    as ``keys`` and ``data``.

    Examples
    --------
    >>> encode_output([1, 2, float("nan")])["data"]
    [1.0, 2.0, 'nan']
    >>> encode_output(None)["kind"]
    'none'
    >>> encode_output({"rms_mm": 1.5})["data"]
    [1.5]
    """
    import numpy as np

    out: dict[str, Any] = {"type": f"{type(value).__module__}.{type(value).__qualname__}"[:200]}
    if value is None:
        out["kind"] = "none"
        return out
    try:
        if type(value) is dict:
            if len(value) > MAX_ITEMS or any(type(k) is not str for k in value):
                raise ValueError(f"a dict of at most {MAX_ITEMS} numbers named by strings")
            data = [_plain(float(np.float64(v))) for v in value.values()]
            out["kind"] = "dict"
            out["keys"] = [k[:100] for k in value]
            out["data"] = data
            return out
        array = np.array(value, dtype=np.float64, subok=False)
    except Exception as exc:  # any object may come back; say why it is not numbers
        out["kind"] = "not_numbers"
        out["error"] = f"{type(exc).__name__}: {str(exc)[:200]}"
        return out
    out["shape"] = [int(n) for n in array.shape][:32]
    if array.size > MAX_SIZE or array.ndim > MAX_NDIM or any(n > MAX_DIM for n in array.shape):
        out["kind"] = "too_big"
        return out
    out["kind"] = "array"
    out["data"] = array.ravel().tolist() if np.isfinite(array).all() else [_plain(x) for x in array.ravel().tolist()]
    return out


# --- inside the worker ---------------------------------------------------------------

#: Imported before the student's code (the rest of the standard library and of NumPy, e.g.
#: ``numpy.random``, is imported on first use: each costs start-up time for every submission).
_PREIMPORT = (
    "numpy",
    "numpy.linalg",
    "math",
    "cmath",
    "itertools",
    "functools",
    "collections",
    "dataclasses",
    "typing",
    "copy",
    "operator",
    "re",
    "string",
    "warnings",
    "importlib.util",
    "traceback",
    "armstrong",
    "armstrong.errors",
    "armstrong.arm",
)


def _mount_scratch(scratch: str, limits: dict[str, Any], own_mounts: bool) -> str:
    """A fresh tmpfs on ``scratch`` with a size and a file-count cap (needs CAP_SYS_ADMIN).

    ``own_mounts``: first a mount namespace of this process's own (a child of the zygote),
    so that the tmpfs is seen by no other child and goes when this one ends.
    """
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    MS_NOSUID, MS_NODEV, MS_REC, MS_PRIVATE, CLONE_NEWNS = 2, 4, 0x4000, 0x40000, 0x20000
    if own_mounts and (libc.unshare(CLONE_NEWNS) != 0 or libc.mount(None, b"/", None, MS_REC | MS_PRIVATE, None) != 0):
        raise OSError(ctypes.get_errno(), "a mount namespace of its own")
    options = f"size={int(limits['scratch_mb'])}m,nr_inodes={int(limits['scratch_files']) + 1},mode=1777"
    if libc.mount(b"tmpfs", scratch.encode(), b"tmpfs", MS_NOSUID | MS_NODEV, options.encode()) != 0:
        raise OSError(ctypes.get_errno(), f"mount tmpfs on {scratch}")
    for name in ("ctypes", "_ctypes", "ctypes._endian"):
        sys.modules.pop(name, None)  # importing it again is an audited event
    return f"scratch tmpfs {limits['scratch_mb']} MB, {limits['scratch_files']} files"


def _set_limits(limits: dict[str, Any], own_uid: bool) -> None:
    import resource  # already imported by _prepare, before the uid switch

    def cap(which: int, value: int) -> None:
        soft, hard = resource.getrlimit(which)
        if hard != resource.RLIM_INFINITY:
            value = min(value, hard)
        try:
            resource.setrlimit(which, (value, value))
        except (ValueError, OSError):
            if own_uid:
                raise  # root on Linux: every limit must hold
            # A student's own machine (macOS refuses some limits): the wall clock still holds.

    cap(resource.RLIMIT_AS, int(limits["memory_mb"]) << 20)
    cap(resource.RLIMIT_CPU, int(math.ceil(limits["cpu_s"])))
    cap(resource.RLIMIT_FSIZE, int(limits["file_size_mb"]) << 20)
    cap(resource.RLIMIT_CORE, 0)
    cap(resource.RLIMIT_NOFILE, 64)
    if own_uid:
        # The uid is this worker's alone: its tasks are exactly our threads, so no fork.
        cap(resource.RLIMIT_NPROC, len(os.listdir("/proc/self/task")))


def _hide_kit(allowlist: dict[str, list[str]]) -> None:
    """Let graded code see only the allowed kit names; anything else fails with a clear line."""
    import types

    names, modules = frozenset(allowlist["names"]), frozenset(allowlist["modules"])
    real = {n: m for n, m in sys.modules.items() if n == "armstrong" or n.startswith("armstrong.")}
    proxies = {n: types.ModuleType(n, m.__doc__) for n, m in real.items()}
    for name, module in real.items():
        proxy = proxies[name]
        for attr, value in vars(module).items():
            if name in modules or f"{name}.{attr}" in names:
                setattr(proxy, attr, value)

        def refuse(attr: str, name: str = name) -> Any:
            if attr.startswith("__"):
                raise AttributeError(attr)
            raise ImportError(f"{name}.{attr} is not available to graded code: write it with numpy")

        proxy.__getattr__ = refuse
        if "." in name and name.rsplit(".", 1)[0] in proxies:
            setattr(proxies[name.rsplit(".", 1)[0]], name.rsplit(".", 1)[1], proxy)
    if "armstrong" in proxies:
        proxies["armstrong"].__path__ = []  # a package still, so that a submodule reaches the finder below
    sys.modules.update(proxies)

    class RefuseKit:
        """Any other module of the kit: the same clear line, also for ``importlib.import_module``."""

        @staticmethod
        def find_spec(name: str, path: Any = None, target: Any = None) -> None:
            if name.startswith("armstrong."):
                raise ImportError(f"{name} is not available to graded code: write it with numpy")

    sys.meta_path.insert(0, RefuseKit)


def preimport(job: dict[str, Any]) -> None:
    """Import what graded code may use (the zygote does it once for all its children)."""
    if job["sys_path"][0] not in sys.path:
        sys.path[:0] = job["sys_path"]
    import importlib
    import importlib.util
    import resource  # noqa: F401  (for _set_limits, after the uid switch)

    wanted = [
        *_PREIMPORT,
        *(m for m in job["allowlist"]["modules"]),
        *(n.rsplit(".", 1)[0] for n in job["allowlist"]["names"]),
    ]
    for name in dict.fromkeys(wanted):
        importlib.import_module(name)
    from audit_hook import DENY_IMPORTS  # beside this file in the worker's runtime folder

    for name in sys.builtin_module_names:  # all of them now: _imp.create_builtin is closed later
        if name not in sys.modules and name not in DENY_IMPORTS:
            importlib.import_module(name)


def _prepare(job: dict[str, Any]) -> list[str]:
    """Everything before the student's code: imports, scratch, uid, limits; returns the layers."""
    preimport(job)
    uid = job.get("uid") if os.geteuid() == 0 else None
    namespaces = "pid, network, ipc, uts and mount" if uid is not None else "user, pid, network, ipc, uts and mount"
    layers = {
        "bwrap": [f"bubblewrap: {namespaces} namespaces, read-only root"],
        "container": ["container: no namespaces"],
        "none": ["no operating-system isolation"],
    }[job["isolation"]]
    scratch = job["scratch"]
    if job["mount_scratch"]:
        layers.append(_mount_scratch(scratch, job["limits"], job.get("own_mounts", False)))
    elif job["isolation"] == "bwrap":
        layers.append(f"scratch tmpfs {job['limits']['scratch_mb']} MB")
    if uid is not None:
        os.setgroups([])
        os.setresgid(uid, uid, uid)
        os.setresuid(uid, uid, uid)
        layers.append(f"uid {uid}")
    _set_limits(job["limits"], uid is not None)
    layers.append("rlimits: memory, CPU, file size, open files" + (", processes" if uid is not None else ""))
    os.chdir(scratch)
    global _RIG_PART
    _RIG_PART = _import_rig_part()
    _hide_kit(job["allowlist"])
    return layers


#: Longest an answer waits in the worker before it is written (s), while Python code runs: answers
#: written together cost one write, and one wake-up of the grader, for many small calls. The grader's
#: clock of the next call starts when an answer arrives, so this is the most time moved between two calls.
HOLD_S = 0.002


def answer_pipe(fd: int, hold_s: float = HOLD_S) -> tuple[Any, Any]:
    """``send(line)`` and ``flush()`` for the result pipe ``fd``: lines are held, never longer than ``hold_s``.

    A line is written with the others held once the first of them is ``hold_s`` old, checked
    at each line; and the first line held arms a one-shot ``ITIMER_REAL`` (``setitimer(2)``)
    whose ``SIGALRM`` handler writes what is held while a long call runs (a student's loop, a
    sleep), unless the student's code has taken ``SIGALRM`` for itself (its own timer is then
    left alone). ``flush`` writes at once, the signal blocked meanwhile so the two writes never
    interleave; the worker flushes after the last call it was sent, before it waits for more.
    ``hold_s`` 0: each line is written as it comes. A worker that dies in a call loses what it
    held (the grader then runs those calls again with ``hold_s`` 0:
    :func:`~armstrong.grading.channel.run_calls`); one that hangs in Python code loses nothing,
    unless its code took ``SIGALRM`` for itself.

    Examples
    --------
    >>> read, write = os.pipe()
    >>> send, flush = answer_pipe(write)
    >>> send("a\\n"); send("b\\n"); flush(); os.read(read, 10)
    b'a\\nb\\n'
    >>> at_once, _ = answer_pipe(write, hold_s=0)
    >>> at_once("c\\n"); os.read(read, 10)
    b'c\\n'
    """
    import signal
    import time

    held: list[str] = []
    since = [0.0]  # when the first line held came
    write, join, monotonic = os.write, "".join, time.monotonic

    def write_held() -> None:
        data = join(held).encode()
        held.clear()
        while data:
            data = data[write(fd, data) :]

    if hold_s <= 0 or not hasattr(signal, "setitimer"):  # (Windows has no interval timer)
        return lambda line: held.append(line) or write_held(), lambda: None
    setitimer, block, handler = signal.setitimer, signal.pthread_sigmask, signal.getsignal
    timer, alarm, armed = signal.ITIMER_REAL, {signal.SIGALRM}, [False]

    def on_alarm(signum: int, frame: Any) -> None:
        armed[0] = False
        try:
            write_held()
        except BaseException:  # noqa: S110  (never into the student's code: the grader sees the pipe)
            pass

    def ours() -> bool:  # the student's code may take SIGALRM (and the timer) for itself: then it is theirs
        return handler(signal.SIGALRM) is on_alarm

    def flush() -> None:
        block(signal.SIG_BLOCK, alarm)
        try:
            write_held()
        finally:
            if armed[0] and ours():
                setitimer(timer, 0)
            armed[0] = False
            block(signal.SIG_UNBLOCK, alarm)

    def send(line: str) -> None:
        held.append(line)
        if len(held) == 1:
            since[0] = monotonic()
            if ours():
                armed[0] = True
                setitimer(timer, hold_s)
        elif monotonic() - since[0] >= hold_s:
            flush()

    signal.signal(signal.SIGALRM, on_alarm)
    return send, flush


def main() -> None:
    """Run the job and calls read from stdin; answer on ``result_fd`` (:func:`answer_pipe`)."""
    readline = sys.stdin.buffer.readline
    loads, dumps = json.loads, json.dumps
    job = loads(readline())
    hold, flush = answer_pipe(job["result_fd"], job.get("hold_s", HOLD_S))

    def send(message: dict[str, Any], now: bool = False) -> None:
        hold(dumps(message) + "\n")
        if now:
            flush()

    try:
        layers = _prepare(job)
        if job["audit_hook"]:
            from audit_hook import close_create_builtin, make_audit_hook  # beside this file (preimport's)

            sys.addaudithook(
                make_audit_hook(
                    os.path.realpath(job["scratch"]),
                    tuple(job["read_roots"]),
                    send,
                    int(job["limits"]["scratch_files"]),
                    tuple(job.get("read_hidden", ())),
                )
            )
            close_create_builtin()
            layers.append("audit hook")
        import types

        module = types.ModuleType("utils")
        module.__file__ = job["filename"]
        sys.modules["utils"] = module
    except Exception as exc:  # the grader's own failure, not the student's: say so
        send({"event": "harness_error", "message": f"{type(exc).__name__}: {exc}"}, now=True)
        os._exit(3)
    send({"event": "ready", "isolation": layers}, now=True)
    try:
        code = compile(job.pop("source"), job["filename"], "exec")
        exec(code, module.__dict__)
    except BaseException as exc:  # the student's import may fail in any way, exit included
        send({"event": "import_error", "type": type(exc).__name__, "message": _message(exc)}, now=True)
        os._exit(0)
    send({"event": "imported"}, now=True)
    while True:
        line = readline()
        if not line:
            flush()
            break
        call = loads(line)
        function = getattr(module, call["function"], None)
        if not callable(function):
            send({"event": "error", "id": call["id"], "type": "missing", "message": call["function"]})
            continue
        try:
            value = function(*[decode_input(a) for a in call["args"]])
            message = {"event": "result", "id": call["id"], "value": encode_output(value)}
        except BaseException as exc:  # sys.exit, KeyboardInterrupt and all: a failed test
            message = {"event": "error", "id": call["id"], "type": type(exc).__name__, "message": _message(exc)}
        send(message)
        if call.get("last"):  # no call is queued behind it: nothing may wait
            flush()
    os._exit(0)


def _message(exc: BaseException) -> str:
    try:
        text = str(exc)
    except BaseException:  # a hostile exception's __str__
        text = "?"
    return text[:300]


if __name__ == "__main__":
    main()
