"""The grading worker's audit hook (PEP 578): the second layer, behind the operating system's.

Runs inside the worker only: :class:`~armstrong.grading.sandbox.Runtime` copies it beside
``harness.py``, whose ``main`` installs it (:func:`make_audit_hook`) after the imports, the
scratch mount, the uid switch and the limits, and before the student's code runs; then
:func:`close_create_builtin`. Like the harness it imports nothing of the grader.
"""

from __future__ import annotations

import os
import sys
from typing import Any

#: Audit events refused outright (prefix match), and modules that may not be imported.
DENY_EVENTS = (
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
DENY_IMPORTS = frozenset(
    "_posixsubprocess subprocess socket _socket ssl multiprocessing _multiprocessing "
    "asyncio concurrent ctypes _ctypes mmap pty fcntl solutions armstrong.grading "
    "armstrong.exercises urllib http sqlite3 _sqlite3 _xxsubinterpreters _xxinterpchannels _interpreters "
    "_testcapi _testinternalcapi _testmultiphase _testsinglephase _testbuffer _testimportmultiple _ctypes_test "
    "_xxtestfuzz".split()  # a subinterpreter has no audit hook; the _test* modules poke memory
)
PATH_EVENTS = frozenset(
    "os.remove os.rename os.rmdir os.mkdir os.chmod os.chown os.link os.symlink os.truncate "
    "os.utime os.listdir os.scandir os.chdir os.chflags os.mkfifo os.mknod glob.glob "
    "os.removexattr os.setxattr".split()
)
WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND


def make_audit_hook(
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
    deny_events, deny_imports, path_events, write_flags = DENY_EVENTS, DENY_IMPORTS, PATH_EVENTS, WRITE_FLAGS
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


def close_create_builtin() -> None:
    """No more built-in modules: ``_imp.create_builtin`` raises no audit event of its own.

    Every allowed built-in module is imported already (:func:`harness.preimport`), so this refuses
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
