"""A batch's grading processes: one per parallel slot, forked before the grader starts a thread.

With threads, the grader's one process held the GIL for everything about a submission but
the worker's own run: its hidden cases, the worker's lines, the judging, the feedback, the
copy-detection fingerprint (150-160 ms a submission, measured on issue #18's benchmark: a
ceiling near 6 submissions a second whatever the cores). Here each slot is a process of its
own that grades whole submissions, through a zygote of its own
(:meth:`~armstrong.grading.sandbox.Runtime.zygote`), so a batch uses every core and the
grader's process only hands out submissions and collects their rows.

The processes are forked (``fork``), never spawned: each shares the grader's imports, its
:class:`~armstrong.grading.sandbox.Runtime` (checked once, before the fork), what every
submission of the batch is graded with (:func:`shared`: sent with each submission, the batch's
tests were half a megabyte of pickle, 10 ms a submission between the two processes) and Python's
string-hash secret, of which copydetect's fingerprints are made (``hash()`` of each k-gram: a
spawned interpreter would salt its own, and no fingerprint would match the grader's).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.util
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from armstrong.grading.sandbox import Runtime

#: This process's slot, runtime and what :func:`start` was given to share, once it forked it
#: (None in the grader's own).
_OWN: tuple[int, Runtime, Any] | None = None


def current() -> tuple[int, Runtime]:
    """This grading process's slot and the batch's runtime.

    Raises
    ------
    RuntimeError
        Outside a process :func:`start` made.
    """
    return _own()[:2]


def shared() -> Any:
    """What :func:`start` was given to share with its processes: copied by the fork, never pickled."""
    return _own()[2]


def _own() -> tuple[int, Runtime, Any]:
    if _OWN is None:
        raise RuntimeError("not a grading process of armstrong.grading.slots")
    return _OWN


def _take_slot(free: multiprocessing.SimpleQueue, runtime: Runtime, shared: Any) -> None:
    global _OWN
    _OWN = (free.get(), runtime, shared)
    # At the process's end (the pool shut down), its zygote ends too, reaped here: its CPU
    # time then reaches the grader's RUSAGE_CHILDREN through this process.
    multiprocessing.util.Finalize(None, runtime.close_zygotes, exitpriority=10)


def start(jobs: int, runtime: Runtime, shared: Any = None) -> ProcessPoolExecutor | None:
    """``jobs`` grading processes, each with its own slot (0 to ``jobs - 1``), all forked now.

    Call it before the grader starts any thread (a fork copies no other thread, but every
    lock as it was). ``shared`` is what each process reads with :func:`shared`. None where
    there can be none (no ``fork``, no POSIX semaphores): the caller grades in threads instead.

    Examples
    --------
    >>> with Runtime() as runtime, start(2, runtime, "batch") as pool:
    ...     pool.submit(slot).result() in (0, 1), pool.submit(shared).result()
    (True, 'batch')
    """
    try:
        context = multiprocessing.get_context("fork")
        free = context.SimpleQueue()
        for slot in range(max(jobs, 1)):
            free.put(slot)
        pool = ProcessPoolExecutor(
            max_workers=max(jobs, 1), mp_context=context, initializer=_take_slot, initargs=(free, runtime, shared)
        )
        pool.submit(int).result()  # forks every process of the pool (Python forks them all at once)
        return pool
    except (OSError, ValueError, BrokenProcessPool):
        return None


def slot() -> int:
    """This grading process's slot (see :func:`current`)."""
    return current()[0]
