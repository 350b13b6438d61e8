"""Where a submission's code runs: the worker process, its isolation and its limits.

One worker per submission runs all its calls; :mod:`armstrong.grading.channel` is how the
grader talks to it. Three isolations, named by the instructor (``armstrong grade
--isolation``), recorded in ``results.json`` and ``grades.csv``:

``bwrap`` (the default)
    `bubblewrap <https://github.com/containers/bubblewrap>`_ starts the worker in new pid,
    network, ipc, uts and mount namespaces (and a user namespace when the grader is not
    root), with ``--die-with-parent`` and ``--new-session``. Its root is read-only and holds
    only the system libraries, the interpreter and its standard library, NumPy and the
    runtime folder (the harness and the kit modules graded code may use), every package
    folder hidden (:mod:`armstrong.grading.bwrap`): no checkout, ``.git``, home, host
    ``/tmp`` or ``/run``; grading refuses to start when the reference, the records or the
    gradebook lie in what it shows. Scratch is a private tmpfs with a size cap. When the
    grader is root, the worker switches to an unprivileged uid of its own
    (``ARMSTRONG_SANDBOX_UID_BASE`` + slot) before the student's code runs, and it is forked
    by its slot's pre-imported zygote (:mod:`armstrong.grading.zygote`) in a mount namespace
    of its own. Where bubblewrap cannot run, grading stops and says why.
``container``
    For a grader already inside a container of its own (Gradescope): no namespaces; the
    grader must be root and the worker runs as an unprivileged uid that can read neither the
    reference, nor the grader, nor the results. Grading checks that before it starts (and
    stops, naming the folder to ``chmod``), and removes what that uid left in the
    world-writable folders after each worker.
``none``
    No operating-system isolation: resource limits and the audit hook only. For a student's
    own ``armstrong check`` on their own code, never for grading others'.

In every isolation the wall clock of each call and of each submission is enforced from
here (the worker is killed, with everything it started), and the harness sets rlimits
(memory, CPU, file size, open files, processes) and an audit hook as a second layer.
"""

from __future__ import annotations

import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armstrong import settings
from armstrong.errors import ArmstrongError
from armstrong.grading.allowlist import Allowlist, current
from armstrong.grading.bwrap import command as bwrap_args
from armstrong.grading.bwrap import inside, mounted, package_folders, stdlib
from armstrong.grading.zygote import Forked, Zygote, ZygoteError

PACKAGE_DIR = Path(__file__).resolve().parent
ARMSTRONG_DIR = PACKAGE_DIR.parent
#: Kit modules every worker has: ``Pose`` (how poses arrive), the errors it may raise and the
#: scripted rig the collection loop is graded on.
BASE_RUNTIME_FILES = ("errors.py", "arm.py", "scripted_rig.py")
#: The isolations, strongest first (see the module docstring).
ISOLATIONS = ("bwrap", "container", "none")
#: World-writable host folders a ``container`` worker could leave files in.
SHARED_FOLDERS = ("/tmp", "/var/tmp", "/dev/shm", "/run/lock")
#: Where bubblewrap shows NumPy to the worker (its own folder may be anywhere, /tmp included).
SITE_INSIDE = "/sandbox/site"
#: The runtime's empty folder, bound over the package folders bubblewrap must not show.
EMPTY = "empty"
#: NumPy's folders in its site folder: all a worker sees of the installed packages.
NUMPY_FOLDERS = ("numpy", "numpy.libs")
#: Distinct uids per grader process (one per parallel slot).
UID_STRIDE = 64


class SandboxError(ArmstrongError):
    """The grader itself could not run a worker (not the student's fault): grading stops."""


@dataclass(frozen=True)
class Limits:
    """Resource limits of one submission's worker.

    Attributes
    ----------
    timeout_s : float
        Wall-clock time one call may take.
    submission_timeout_s : float
        Wall-clock time for all of a submission's calls, restarts included.
    import_timeout_s : float
        Wall-clock time for the worker to start and import the student's module.
    memory_mb, cpu_s, file_size_mb : float
        ``RLIMIT_AS``, ``RLIMIT_CPU`` and ``RLIMIT_FSIZE`` of the worker.
    scratch_mb, scratch_files : int
        Size of the private scratch tmpfs, and how many files may be made in it.
    output_bytes : int
        How much of what the worker prints is kept (the rest is counted, then dropped).
    """

    timeout_s: float = 2.0
    submission_timeout_s: float = 30.0
    import_timeout_s: float = 10.0
    memory_mb: int = 1024
    cpu_s: float = 30.0
    file_size_mb: int = 1
    scratch_mb: int = 16
    scratch_files: int = 256
    output_bytes: int = 4096


#: The limits used when none are given.
DEFAULT_LIMITS = Limits()


def _site_dir() -> str:
    import numpy

    return str(Path(numpy.__file__).resolve().parent.parent)


def _python() -> str:
    """The real interpreter (a venv's ``python`` is a symlink to it)."""
    return os.path.realpath(sys.executable)


class Runtime:
    """A folder holding the harness and the kit modules graded code may use; one per batch.

    Use as a context manager. ``allowlist`` (default: ``ARMSTRONG_GRADED_IMPORTS``) picks
    which kit modules are copied in, beside ``armstrong/{errors,arm}.py``.

    Examples
    --------
    >>> with Runtime() as runtime:
    ...     sorted(p.name for p in (runtime.root / "armstrong").iterdir())[:2]
    ['__init__.py', 'arm.py']
    """

    def __init__(self, allowlist: Allowlist | None = None) -> None:
        self.allowlist = allowlist or current()
        self.root = Path(tempfile.mkdtemp(prefix="armstrong-runtime-"))
        #: Whose uids the batch's workers get (:func:`worker_uid`): the process that made the
        #: runtime, also in the grading processes forked with it (:mod:`armstrong.grading.slots`).
        self.owner_pid = os.getpid()
        self._checked: set[tuple[str, tuple[str, ...]]] = set()
        self._zygotes: dict[int, Zygote] = {}
        self._lock = threading.Lock()
        try:
            self._fill()
        except BaseException:
            shutil.rmtree(self.root, ignore_errors=True)
            raise

    def _fill(self) -> None:
        package = self.root / "armstrong"
        package.mkdir()
        (package / "__init__.py").write_text('"""The kit\'s library, as much as a grading worker needs."""\n')
        for name in sorted({*BASE_RUNTIME_FILES, *self.allowlist.module_files()}):
            source = ARMSTRONG_DIR / name
            if not source.is_file():
                raise SandboxError(f"ARMSTRONG_GRADED_IMPORTS names armstrong/{name}, which the kit has not")
            (package / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, package / name)
        for script in ("harness.py", "audit_hook.py", "forkserver.py"):
            shutil.copy2(PACKAGE_DIR / script, self.root / script)
        (self.root / EMPTY).mkdir()
        for path in [self.root, *self.root.rglob("*")]:
            path.chmod(0o755 if path.is_dir() else 0o644)

    def __enter__(self) -> Runtime:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close_zygotes()
        shutil.rmtree(self.root, ignore_errors=True)

    def close_zygotes(self) -> None:
        """End this process's zygotes (a grading process forked with the runtime ends its own)."""
        with self._lock:
            for zygote in self._zygotes.values():
                zygote.close()
            self._zygotes.clear()

    def zygote(self, slot: int, job: dict[str, Any]) -> tuple[Forked, int]:
        """A child forked by ``slot``'s zygote (started, or restarted, here): it and its result pipe."""
        try:
            return self._zygote(slot, job).spawn()
        except ZygoteError:
            self._zygotes.pop(slot).close()  # it died: one fresh zygote more
        try:
            return self._zygote(slot, job).spawn()
        except ZygoteError as exc:
            raise SandboxError(f"the grader's zygote failed to fork a worker: {exc}") from None

    def _zygote(self, slot: int, job: dict[str, Any]) -> Zygote:
        with self._lock:
            zygote = self._zygotes.get(slot)
            if zygote is None or not zygote.alive:
                command = bwrap_command(self, DEFAULT_LIMITS, job["uid"], script="forkserver.py")
                first = {"sys_path": job["sys_path"], "allowlist": job["allowlist"]}
                try:
                    zygote = self._zygotes[slot] = Zygote(command, first, _environment(), timeout_s=60.0)
                except ZygoteError as exc:
                    raise SandboxError(f"the grader's zygote failed to start: {exc}") from None
            return zygote

    def path(self, isolation: str) -> str:
        """Where the worker sees this folder (bubblewrap binds it at ``/sandbox/<name>``)."""
        return f"/sandbox/{self.root.name}" if isolation == "bwrap" else str(self.root)

    def read_roots(self, isolation: str) -> list[str]:
        """Where the worker may read: the standard library (not its package folders), NumPy, the runtime."""
        site = SITE_INSIDE if isolation == "bwrap" else _site_dir()
        roots = {*stdlib(), self.path(isolation), *(os.path.join(site, name) for name in NUMPY_FOLDERS)}
        return sorted(roots) + ["/dev/null", "/dev/urandom"]

    def ensure(self, isolation: str, protect: list[str]) -> None:
        """Check once per batch that ``isolation`` can run here; raise :class:`SandboxError` if not."""
        key = (isolation, tuple(protect))
        if key in self._checked:
            return
        if isolation not in ISOLATIONS:
            raise SandboxError(f"unknown isolation {isolation!r}: choose one of {', '.join(ISOLATIONS)}")
        if isolation == "bwrap":
            _check_outside_mounts(self, protect)
            _check_bwrap(self)
        elif isolation == "container":
            _check_container(protect)
        self._checked.add(key)


def hidden_folders(extra: list[str | os.PathLike[str]] = ()) -> list[str]:
    """Folders a worker must not read: the reference, the grading package, the tests, ``extra``.

    Examples
    --------
    >>> str(PACKAGE_DIR) in hidden_folders()
    True
    """
    repo = ARMSTRONG_DIR.parent
    folders = [repo / "solutions", PACKAGE_DIR, repo / "tests", *map(Path, extra)]
    return [str(Path(f).resolve()) for f in folders if Path(f).is_dir()]


def worker_uid(slot: int, owner_pid: int | None = None) -> int | None:
    """The unprivileged uid of parallel slot ``slot`` when the grader is root, else None.

    ``owner_pid`` (default: this process) is the grader's process: each grader's slots get
    uids of their own (:data:`UID_STRIDE` per grader).

    Examples
    --------
    >>> worker_uid(0) is None or worker_uid(1) == worker_uid(0) + 1
    True
    """
    if os.geteuid() != 0:
        return None
    owner_pid = os.getpid() if owner_pid is None else owner_pid
    return settings.SANDBOX_UID_BASE.get() + (owner_pid % 500) * UID_STRIDE + slot % UID_STRIDE


@dataclass
class CallOutcome:
    """What became of one call: ``status`` is ok, error, timeout, crash, import_error, protocol or not_run."""

    status: str
    value: dict[str, Any] | None = None
    error_type: str = ""
    message: str = ""
    output: str = ""
    refused: list[str] = field(default_factory=list)


@dataclass
class SandboxReport:
    """All calls of one submission, what the worker printed (capped), and how it was isolated."""

    outcomes: dict[str, CallOutcome]
    import_error: str = ""
    output: str = ""
    output_truncated: bool = False
    isolation: str = ""
    isolation_layers: list[str] = field(default_factory=list)
    protocol_error: str = ""


# --- bubblewrap ----------------------------------------------------------------------


def mounted_folders(runtime: Runtime) -> tuple[list[str], list[str]]:
    """What bubblewrap shows every worker: the host folders bound, and those hidden under them.

    Examples
    --------
    >>> with Runtime() as runtime:
    ...     shown, hidden = mounted_folders(runtime)
    >>> any(folder.endswith("site-packages") for folder in hidden)
    True
    """
    return mounted(bwrap_command(runtime, DEFAULT_LIMITS, worker_uid(0)), str(runtime.root / EMPTY))


def _check_outside_mounts(runtime: Runtime, protect: list[str]) -> None:
    from armstrong.exercises import SOLUTIONS_UTILS

    shown, hidden = mounted_folders(runtime)
    for path in [str(SOLUTIONS_UTILS), str(PACKAGE_DIR / "records"), *protect]:
        real = os.path.realpath(path)
        folder = next((f for f in shown if inside(real, [f])), None)
        if folder is not None and not inside(real, hidden):
            raise SandboxError(
                f"grading stopped: {path} lies in {folder}, which bubblewrap shows every worker (read-only); "
                f"keep the reference, the records and the gradebook (--out) outside it"
            )


def bwrap_command(runtime: Runtime, limits: Limits, uid: int | None, script: str = "harness.py") -> list[str]:
    """The ``bwrap`` command line that starts ``script`` of the runtime (see the module docstring).

    Parameters
    ----------
    runtime : Runtime
    limits : Limits
        For the scratch tmpfs's size.
    uid : int or None
        The worker's uid when the grader is root (the harness switches to it); None when the
        grader is not root, and bubblewrap maps the grader's uid in a new user namespace.
    script : str
        ``harness.py`` (one submission), or ``forkserver.py`` (the zygote that forks them).

    Returns
    -------
    list of str
        The command, ending with the interpreter running ``script``.

    Examples
    --------
    >>> with Runtime() as runtime:
    ...     command = bwrap_command(runtime, DEFAULT_LIMITS, None)
    >>> command[0], "--unshare-net" in command, command[-1].endswith("/harness.py")
    ('bwrap', True, True)
    """
    site = _site_dir()
    binds = [(os.path.join(site, n), f"{SITE_INSIDE}/{n}") for n in NUMPY_FOLDERS]
    return bwrap_args(
        python=_python(),
        binds=[(source, target) for source, target in binds if os.path.isdir(source)],
        runtime=(str(runtime.root), runtime.path("bwrap")),
        empty=str(runtime.root / EMPTY),
        scratch_bytes=limits.scratch_mb << 20,
        uid=uid,
        script=script,
    )


def _check_bwrap(runtime: Runtime) -> None:
    weaker = (
        "inside a container that already isolates the grader (Gradescope), name the weaker isolation on "
        "purpose: --isolation container"
    )
    if shutil.which("bwrap") is None:
        raise SandboxError(
            f"grading stopped: bubblewrap (bwrap) is not installed; install it "
            f"(Debian: apt-get install bubblewrap, or bash scripts/install.sh), or, {weaker}"
        )
    probe = f"import sys; sys.path.insert(0, {SITE_INSIDE!r}); import numpy"
    command = bwrap_command(runtime, DEFAULT_LIMITS, worker_uid(0))[:-2] + ["-c", probe]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=30, env=_environment())
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SandboxError(f"grading stopped: bubblewrap could not start a worker ({exc}); {weaker}") from None
    if done.returncode != 0:
        why = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
        raise SandboxError(
            f"grading stopped: bubblewrap cannot run here ({why}); user namespaces may be off "
            f"(sysctl kernel.unprivileged_userns_clone=1) or forbidden by a container; or, {weaker}"
        )


# --- container -----------------------------------------------------------------------


def _readable_by(uid: int, paths: list[str]) -> list[str]:
    """The first of ``paths`` (or of what they hold) that the unprivileged ``uid`` could read.

    ``find -readable`` runs as that uid (a process of its own: the grader's threads keep root).
    """
    if not paths:
        return []
    done = subprocess.run(
        ["find", *paths, "-readable", "-print", "-quit"],
        user=uid,
        group=uid,
        extra_groups=[],
        capture_output=True,
        text=True,
        timeout=60,
        cwd="/",
    )
    return done.stdout.splitlines()[:1]


def _check_container(protect: list[str]) -> None:
    if os.geteuid() != 0:
        raise SandboxError(
            "grading stopped: --isolation container needs the grader to run as root (it starts each worker as an "
            "unprivileged user); run it as root inside the container, or use --isolation bwrap"
        )
    from armstrong.exercises import SOLUTIONS_UTILS

    uid = worker_uid(0)
    readable = _readable_by(uid, [p for p in [str(SOLUTIONS_UTILS), *protect] if os.path.exists(p)])
    if readable:
        raise SandboxError(
            f"grading stopped: with --isolation container the worker's uid {uid} could read {readable[0]}; "
            f"make the reference, the grader and the results readable by root only "
            f"(chmod -R go-rwx {os.path.dirname(readable[0]) if os.path.isfile(readable[0]) else readable[0]})"
        )


def clean_leftovers(uid: int) -> None:
    """Kill what still runs as ``uid`` and delete what it left in :data:`SHARED_FOLDERS`."""
    kill_uid(uid)
    for folder in SHARED_FOLDERS:
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for entry in entries:
            try:
                if entry.stat(follow_symlinks=False).st_uid != uid:
                    continue
                if stat.S_ISDIR(entry.stat(follow_symlinks=False).st_mode):
                    shutil.rmtree(entry.path, ignore_errors=True)
                else:
                    os.unlink(entry.path)
            except OSError:
                pass


# --- the worker process --------------------------------------------------------------


def _environment() -> dict[str, str]:
    env = {
        "PATH": "/usr/bin:/bin",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "PYTHONHASHSEED": "0",
        "LANG": "C.UTF-8",
    }
    for name in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):  # see the machine's notes
        if name in os.environ:
            env[name] = os.environ[name]
    return env


class Worker:
    """One worker process: its stdin (calls), result pipe and output pipe.

    ``job`` is the harness's first line (see :mod:`armstrong.grading.harness`); this class
    adds where the worker may read and write, its uid and how it is isolated.
    """

    def __init__(self, runtime: Runtime, job: dict[str, Any], isolation: str, limits: Limits, slot: int) -> None:
        import json

        self.isolation = isolation
        self.uid = worker_uid(slot, runtime.owner_pid) if isolation in ("bwrap", "container") else None
        self.scratch = None
        #: A child of the slot's zygote (bubblewrap as root), else a process of its own.
        self.forked = isolation == "bwrap" and self.uid is not None
        if isolation == "bwrap":
            scratch = "/tmp"
        else:
            self.scratch = tempfile.mkdtemp(prefix="armstrong-scratch-")
            if self.uid is not None:
                os.chown(self.scratch, self.uid, self.uid)
            scratch = self.scratch
        job = {
            **job,
            "scratch": scratch,
            "mount_scratch": self.forked,
            "own_mounts": self.forked,
            "sys_path": [runtime.path(isolation), SITE_INSIDE if isolation == "bwrap" else _site_dir()],
            "read_roots": runtime.read_roots(isolation) + [scratch],
            "read_hidden": package_folders(),
            "uid": self.uid,
            "isolation": isolation,
        }
        if self.forked:
            self.process, read_fd = runtime.zygote(slot, job)
            job["result_fd"] = 3
        elif isolation == "bwrap":  # bubblewrap of its own (the grader is not root)
            self.process, read_fd = self._start(bwrap_command(runtime, limits, self.uid), None, job)
        else:
            command = [_python(), "-I", "-S", "-u", "-B", str(runtime.root / "harness.py")]
            self.process, read_fd = self._start(command, self.scratch, job)
        self.results = os.fdopen(read_fd, "rb", buffering=0)
        self.send((json.dumps(job) + "\n").encode())

    def _start(self, command: list[str], cwd: str | None, job: dict[str, Any]) -> tuple[Any, int]:
        read_fd, write_fd = os.pipe()
        job["result_fd"] = write_fd
        try:
            process = subprocess.Popen(
                command,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                pass_fds=(write_fd,),
                env=_environment(),
                cwd=cwd,
                start_new_session=True,
            )
        except OSError as exc:
            os.close(read_fd)
            raise SandboxError(f"the grader could not start a worker: {exc}") from None
        finally:
            os.close(write_fd)
        return process, read_fd

    def send(self, line: bytes) -> bool:
        """Write a line to the worker's stdin; False if it is gone."""
        try:
            self.process.stdin.write(line)
            self.process.stdin.flush()
            return True
        except (BrokenPipeError, ValueError, OSError):
            return False

    def close(self, grace_s: float = 0.0) -> None:
        """Kill the worker (after ``grace_s`` to end by itself) and all it started; remove its leftovers."""
        try:
            self.process.stdin.close()  # no more calls: the harness exits by itself
        except OSError:
            pass
        try:
            self.process.wait(timeout=grace_s)  # an exit status of its own says why it ended
        except subprocess.TimeoutExpired:
            pass
        if self.forked:
            self.process.kill()  # the zygote kills it and all it started, in the sandbox
        else:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self.process.wait()
        if self.uid is not None and not self.forked:
            # The uid belongs to this slot alone: anything still running as it is a leftover.
            clean_leftovers(self.uid) if self.isolation == "container" else kill_uid(self.uid)
        for stream in (self.results, self.process.stdout, self.process.stdin):
            try:
                stream.close()
            except OSError:
                pass
        if self.scratch:
            shutil.rmtree(self.scratch, ignore_errors=True)


def kill_uid(uid: int) -> None:
    """Kill every process running as ``uid``."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if entry.stat().st_uid == uid:
                    os.kill(int(entry.name), signal.SIGKILL)
            except (FileNotFoundError, ProcessLookupError, PermissionError):
                pass


def describe_exit(returncode: int) -> str:
    """Why a worker ended, in words a student can act on.

    Examples
    --------
    >>> describe_exit(-11)
    'the worker process ended with a crash (segmentation fault)'
    """
    if returncode < 0:
        number = -returncode
        name = signal.Signals(number).name if number in signal.Signals._value2member_map_ else str(number)
        why = {
            "SIGSEGV": "a crash (segmentation fault)",
            "SIGXCPU": "the CPU-time limit",
            "SIGKILL": "being killed (memory or time limit)",
            "SIGABRT": "an abort",
            "SIGXFSZ": "writing a file over the size limit",
        }.get(name, f"signal {name}")
        return f"the worker process ended with {why}"
    return f"the worker process exited with code {returncode} (os._exit, or the interpreter itself failed)"
