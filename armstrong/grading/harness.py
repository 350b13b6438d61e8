"""The worker that runs one submission's functions, out of the grader's process.

Started by :mod:`armstrong.grading.sandbox` as ``python -I -S -u -B harness.py`` (inside
bubblewrap, or as an unprivileged uid, or plainly). It imports nothing of the grader: only
the standard library, NumPy and the kit modules in its runtime folder. It speaks the
protocol of :mod:`armstrong.grading.channel`: the job is the first line on stdin, then one
call per line, each answered on the result pipe (``result_fd``) by one JSON line. Before
the student's code runs it

1. imports what a student may use (NumPy, the allowed kit helpers, common stdlib modules)
   and hides every other name of the kit (:mod:`armstrong.grading.allowlist`),
2. in bubblewrap as root: mounts the scratch tmpfs with a size and file-count cap, and
   switches to its unprivileged uid (``container``: only the uid switch),
3. sets resource limits (memory, CPU time, file size, open files, processes, no core dumps),
4. installs an audit hook (a second layer) that refuses file access outside the scratch
   folder (reads also inside the standard library, but not its package folders, and
   NumPy), more than ``scratch_files`` new files, subprocesses, sockets, ctypes, sqlite3,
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
#: (the channel's limits: :mod:`armstrong.grading.channel`).
MAX_SIZE, MAX_NDIM, MAX_DIM = 256, 3, 16
#: Named numbers a function may return as a dict.
MAX_ITEMS = 16


def encode_input(value: Any, packed: bool = False) -> dict[str, Any]:
    """Describe an exercise argument as plain data (tagged JSON).

    ``packed``: an array as its float64 bytes in base64 (the line to a worker: a depth image
    is 4800 numbers, which JSON writes and reads ten times slower), else a list of numbers
    (the public data a student's bundle reads). :func:`decode_input` reads both, to the same array.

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
    array = np.asarray(value, dtype=float)
    if packed:
        return {
            "t": "f64",
            "v": binascii.b2a_base64(array.astype("<f8").tobytes(), newline=False).decode(),
            "s": [*array.shape],
        }
    return {"t": "array", "v": array.tolist()}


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
        return np.frombuffer(binascii.a2b_base64(value), dtype="<f8").reshape(data["s"]).astype(float)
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

#: Audit events refused outright (prefix match), and modules that may not be imported.
_DENY_EVENTS = (
    "socket.",
    "ctypes.",
    "subprocess.",
    "os.exec",
    "os.spawn",
    "os.posix_spawn",
    "os.fork",
    "os.forkpty",
    "os.system",
    "os.kill",
    "os.killpg",
    "signal.pthread_kill",
    "pty.",
    "mmap.",
    "gc.get_",
    "sys._getframe",
    "sys._current_frames",
    "sys.settrace",
    "sys.setprofile",
    "object.__getattr__",
    "code.__new__",
    "function.__new__",
    "sys.addaudithook",
    "os.setuid",
    "os.setgid",
    "resource.setrlimit",
    "shutil.",
    "urllib.",
    "http.",
    "ftplib.",
    "smtplib.",
    "telnetlib.",
    "webbrowser.",
    "os.startfile",
    "sqlite3.",  # a connection opens files, and ATTACHes more, with no "open" event
)
_DENY_IMPORTS = frozenset(
    "_posixsubprocess subprocess socket _socket ssl multiprocessing _multiprocessing "
    "asyncio concurrent ctypes _ctypes mmap pty fcntl solutions armstrong.grading "
    "armstrong.exercises urllib http sqlite3 _sqlite3 _xxsubinterpreters _xxinterpchannels _interpreters "
    "_testcapi _testinternalcapi _testmultiphase _testsinglephase _testbuffer _testimportmultiple _ctypes_test "
    "_xxtestfuzz".split()  # a subinterpreter has no audit hook; the _test* modules poke memory
)
_PATH_EVENTS = frozenset(
    "os.remove os.rename os.rmdir os.mkdir os.chmod os.chown os.link os.symlink os.truncate "
    "os.utime os.listdir os.scandir os.chdir os.chflags os.mkfifo os.mknod glob.glob "
    "os.removexattr os.setxattr".split()
)
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND


def _make_audit_hook(
    scratch: str, read_roots: tuple[str, ...], send: Any, max_files: int, hidden: tuple[str, ...] = ()
) -> Any:
    """The audit hook; it uses only names bound here, before the student's code runs.

    Module attributes (``os.path.realpath``, ``builtins.any`` ...) can be monkeypatched by
    the student, so the hook resolves paths itself with the ``posix`` functions and the
    unbound ``str`` methods captured below, and refuses what it cannot judge (path objects,
    ``str`` subclasses, a path too long to check): an exception in the hook always means
    "refused". The ``open`` event does not carry a ``dir_fd``, so no directory may be opened
    at all, scratch included: with no directory fd, every relative path is relative to the
    working folder, which is what the hook resolves against. An extension module is loaded
    only from the standard library or NumPy (never from scratch, where the student could
    write one, nor from a package folder), and only under its own name (``_imp.create_dynamic`` runs ``PyInit_<last
    part of the name>``, so ``x._socket`` would load ``_socket``). CPython 3.11 audits
    neither thread starts nor signal handlers, so a second thread could still swap a checked
    path before the kernel opens it: the operating system's isolation is the first layer.
    """
    import posix

    lstat, readlink, getcwd = posix.lstat, posix.readlink, posix.getcwd
    type_, str_, bytes_, int_, len_ = type, str, bytes, int, len
    split, join, startswith, decode = str.split, str.join, str.startswith, bytes.decode
    deny_events, deny_imports, path_events, write_flags = _DENY_EVENTS, _DENY_IMPORTS, _PATH_EVENTS, _WRITE_FLAGS
    scratch_roots, listable = (scratch,), (scratch, *read_roots)
    extension_roots = tuple(r for r in read_roots if r != scratch and not startswith(r, "/dev/"))
    missing = (2, 20)  # ENOENT, ENOTDIR: not there (yet); any other error: cannot judge
    two_paths = ("os.rename", "os.link", "os.symlink")
    S_IFMT, S_IFLNK, S_IFDIR = 0o170000, 0o120000, 0o040000
    denied: list[str] = []
    made = [0]  # files and folders created in scratch
    creating = ("os.mkdir", "os.symlink", "os.link", "os.mkfifo", "os.mknod")

    def refuse(what: str) -> None:
        # Tell the grader (the student may catch the exception; the report stays).
        if len_(denied) < 20:
            denied.append(what)
            send({"event": "refused", "what": what})
        raise PermissionError(f"the grader's sandbox refused: {what}")

    def resolve(path: Any) -> str | None:
        """Absolute, normalised, symlinks followed; None for anything else than a plain path."""
        if type_(path) is bytes_:
            path = decode(path, "utf-8", "surrogateescape")
        if type_(path) is not str_:
            return None
        if not startswith(path, "/"):
            path = getcwd() + "/" + path
        pending, parts, hops, index = split(path, "/"), [], 0, 0
        while index < len_(pending):
            part = pending[index]
            index += 1
            if part == "" or part == ".":
                continue
            if part == "..":
                if parts:
                    parts.pop()
                continue
            parts.append(part)
            try:
                mode = lstat("/" + join("/", parts)).st_mode
            except OSError as exc:
                if exc.errno in missing:
                    continue  # not there (yet): taken literally
                return None  # e.g. over PATH_MAX: the kernel would resolve it from the working folder
            if mode & S_IFMT == S_IFLNK:
                hops += 1
                if hops > 40:
                    return None
                target = readlink("/" + join("/", parts))
                parts.pop()
                if startswith(target, "/"):
                    parts = []
                pending, index = split(target, "/") + pending[index:], 0
        return "/" + join("/", parts)

    def inside(path: str | None, roots: tuple[str, ...]) -> bool:
        """In one of ``roots``, unless a deeper ``hidden`` folder holds it (the standard
        library's site-packages, where e.g. cffi would call C freely; NumPy is a root of its own)."""
        if path is None:
            return False
        deepest, found = -1, False
        for group, verdict in ((roots, True), (hidden, False)):
            for root in group:
                if (path == root or startswith(path, root + "/")) and len_(root) > deepest:
                    deepest, found = len_(root), verdict
        return found

    def is_dir(path: str) -> bool:
        try:
            return lstat(path).st_mode & S_IFMT == S_IFDIR
        except OSError:
            return False

    def exists(path: str) -> bool:
        try:
            lstat(path)
            return True
        except OSError:
            return False

    def link_target(content: Any, link: Any) -> str | None:
        if type_(content) is bytes_:
            content = decode(content, "utf-8", "surrogateescape")
        if type_(link) is bytes_:
            link = decode(link, "utf-8", "surrogateescape")
        if type_(content) is not str_ or type_(link) is not str_:
            return None
        if startswith(content, "/"):
            return content
        return join("/", split(link, "/")[:-1] + [content])

    def count_new(what: str) -> None:
        made[0] += 1
        if made[0] > max_files:
            refuse(f"making more than {max_files} files ({what})")

    def hook(event: str, args: tuple) -> None:
        if event == "open":
            path, mode, flags = args
            if type_(path) is int_:
                return  # an fd it already has
            where = resolve(path)
            writing = (type_(mode) is str_ and ("w" in mode or "a" in mode or "x" in mode or "+" in mode)) or (
                type_(flags) is int_ and flags & write_flags != 0
            )
            if where is not None and is_dir(where):
                refuse(f"opening the folder {where}")  # a dir_fd would anchor relative paths anywhere
            if inside(where, scratch_roots):
                if writing and where is not None and not exists(where):
                    count_new(where)
                return
            if not writing and inside(where, read_roots):
                return
            refuse(f"{'writing' if writing else 'reading'} {where or repr(path)}")
        elif event == "import":
            name, filename = args[0], args[1] if len_(args) > 1 else None
            if type_(name) is not str_:
                refuse(f"import {name!r}")
            parts = split(name, ".")
            for index in range(len_(parts)):
                if join(".", parts[: index + 1]) in deny_imports or parts[index] in deny_imports:
                    refuse(f"import {name!r}")
            if filename is not None:  # _imp.create_dynamic: a C extension's file
                where = resolve(filename)
                stem = split(split(where or "", "/")[-1], ".")[0]
                if stem != parts[-1] or not inside(where, extension_roots):
                    refuse(f"loading {filename!r} as the module {name!r}")
        elif event == "armstrong.create_builtin":
            refuse(f"creating the built-in module {args[0]!r}")
        elif event in path_events:
            target = args[0] if args else None
            if target is None and (event == "os.listdir" or event == "os.scandir"):
                return  # the current folder, which is scratch
            roots = listable if event in ("os.listdir", "os.scandir") else scratch_roots
            if event == "os.symlink" and len_(args) > 1:
                target = link_target(args[0], args[1])  # the kernel reads it from the link's folder
            ok = inside(resolve(target), roots)
            if event in two_paths:
                ok = ok and len_(args) > 1 and inside(resolve(args[1]), scratch_roots)
            if not ok:
                refuse(f"{event}({target!r})")
            if event in creating:
                count_new(f"{event}({target!r})")
        else:
            for prefix in deny_events:
                if startswith(event, prefix):
                    refuse(event)

    return hook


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


def _close_create_builtin() -> None:
    """No more built-in modules: ``_imp.create_builtin`` raises no audit event of its own.

    Every allowed built-in module is imported already (:func:`_prepare`), so this refuses
    only what the import rules deny (``_posixsubprocess``, ``_socket`` and ``fcntl`` are
    built into Debian's ``python3``), reached without an import statement, e.g. through
    ``importlib.machinery.BuiltinImporter.create_module``. Nothing keeps the original.
    """
    import _imp

    audit = sys.audit

    def create_builtin(spec: Any) -> None:
        audit("armstrong.create_builtin", str(getattr(spec, "name", "?"))[:100])
        raise ImportError("the grader's sandbox refused creating a built-in module")

    _imp.create_builtin = create_builtin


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
    for name in sys.builtin_module_names:  # all of them now: _imp.create_builtin is closed later
        if name not in sys.modules and name not in _DENY_IMPORTS:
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


def main() -> None:
    """Run the job and calls read from stdin; answer on ``result_fd``."""
    readline = sys.stdin.buffer.readline
    loads, dumps = json.loads, json.dumps
    job = loads(readline())
    result = os.fdopen(job["result_fd"], "w", buffering=1)
    write_line = result.write

    def send(message: dict[str, Any]) -> None:
        write_line(dumps(message) + "\n")

    try:
        layers = _prepare(job)
        if job["audit_hook"]:
            sys.addaudithook(
                _make_audit_hook(
                    os.path.realpath(job["scratch"]),
                    tuple(job["read_roots"]),
                    send,
                    int(job["limits"]["scratch_files"]),
                    tuple(job.get("read_hidden", ())),
                )
            )
            _close_create_builtin()
            layers.append("audit hook")
        import types

        module = types.ModuleType("utils")
        module.__file__ = job["filename"]
        sys.modules["utils"] = module
    except Exception as exc:  # the grader's own failure, not the student's: say so
        send({"event": "harness_error", "message": f"{type(exc).__name__}: {exc}"})
        os._exit(3)
    send({"event": "ready", "isolation": layers})
    try:
        code = compile(job.pop("source"), job["filename"], "exec")
        exec(code, module.__dict__)
    except BaseException as exc:  # the student's import may fail in any way, exit included
        send({"event": "import_error", "type": type(exc).__name__, "message": _message(exc)})
        os._exit(0)
    send({"event": "imported"})
    while True:
        line = readline()
        if not line:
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
    os._exit(0)


def _message(exc: BaseException) -> str:
    try:
        text = str(exc)
    except BaseException:  # a hostile exception's __str__
        text = "?"
    return text[:300]


if __name__ == "__main__":
    main()
