"""The zygote: one pre-imported interpreter inside bubblewrap that forks a child per submission.

Started by :class:`armstrong.grading.zygote.Zygote` as ``python -I -S -u -B forkserver.py``
in the same sandbox as a worker (root inside it, with only ``CAP_SETUID``, ``CAP_SETGID`` and
``CAP_SYS_ADMIN``). It imports what graded code may use once (:func:`harness.preimport`),
then serves its control socket (``SOCK_SEQPACKET``, one message a datagram):

- the grader sends ``spawn`` with three file descriptors (``SCM_RIGHTS``, see ``unix(7)``):
  the child's stdin, its output, its result pipe. The zygote forks; the child puts them on
  fds 0, 1 and 2, and 3, closes every other, and is then the harness of
  :mod:`armstrong.grading.harness` (its job is the first line on its stdin): a mount
  namespace and scratch tmpfs of its own, its own unprivileged uid, its limits, the audit hook;
- ``kill`` (or the grader gone) kills everything in the sandbox but the zygote;
- when the child ends the zygote kills whatever it left (``kill(-1, SIGKILL)`` reaches
  every process of the pid namespace but the caller and its init, ``kill(2)``) and answers
  ``exit N`` (N as bubblewrap reports it: 128 + the signal for a signal).

A child can neither signal nor trace the zygote (another uid, root), nor see another
child (one at a time, each killed with all it started before the next).
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys


def _kill_all() -> None:
    try:
        os.kill(-1, signal.SIGKILL)  # needs CAP_KILL: the children are other uids
    except ProcessLookupError:  # nothing left
        pass


def _child(control: socket.socket, fds: list[int]) -> None:
    control.close()
    high = [os.dup2(fd, 100 + index) for index, fd in enumerate(fds)]  # out of the way of 0..3
    for target, fd in zip((0, 1, 2, 3), (high[0], high[1], high[1], high[2]), strict=True):
        os.dup2(fd, target)
    os.closerange(4, 1 << 16)
    sys.stdin = open(0, encoding="utf-8", closefd=False)  # noqa: SIM115  (fd 0 is the child's now)
    for name in ("socket", "_socket", "select", "selectors"):
        sys.modules.pop(name, None)  # importing them again is an audited event
    import harness

    harness.main()


def _serve_one(control: socket.socket, pid: int) -> int:
    """Wait for the child (or a ``kill``); its exit code, the way bubblewrap reports it."""
    pidfd = os.pidfd_open(pid)
    try:
        while pidfd not in select.select([control, pidfd], [], [])[0]:
            message = control.recv(64)
            _kill_all()
            if not message:  # the grader is gone
                os._exit(0)
    finally:
        os.close(pidfd)
    _, status = os.waitpid(pid, 0)
    _kill_all()
    code = os.waitstatus_to_exitcode(status)
    return 128 - code if code < 0 else code


def main() -> None:
    """Read the zygote's job (sys.path, allowlist, control fd) from stdin, then serve."""
    job = json.loads(sys.stdin.buffer.readline())
    sys.path[:0] = job["sys_path"]
    import ctypes  # noqa: F401  (each child mounts its scratch with it)

    import harness

    harness.preimport(job)
    harness._import_rig_part()  # each child binds it before the kit is hidden: imported once, here
    control = socket.socket(fileno=job["control_fd"])
    control.send(b"ready")
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 64, 3)
        except OSError:
            os._exit(0)
        if not message:
            os._exit(0)
        if message != b"spawn" or len(fds) != 3:  # a late "kill": nothing runs
            for fd in fds:
                os.close(fd)
            continue
        pid = os.fork()
        if pid == 0:
            try:
                _child(control, fds)
            finally:
                os._exit(3)
        for fd in fds:
            os.close(fd)
        control.send(b"exit %d" % _serve_one(control, pid))


if __name__ == "__main__":
    main()
