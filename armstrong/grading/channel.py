"""The grader's side of a conversation with a worker: its calls out, its answers in, every clock.

The grader writes a submission's calls (a JSON line each, all at once) on the worker's
stdin; the worker runs them in order and answers each on its result pipe with one JSON line,
several written together (an answer waits at most :data:`~armstrong.grading.harness.HOLD_S`
while Python code runs). Each call's clock is the grader's: it starts when the previous answer
arrives, and no message the worker can send starts, stops or re-arms one. Every line is
checked by :mod:`armstrong.grading.protocol`; a violation ends that submission with
:data:`~armstrong.grading.protocol.BROKE_PROTOCOL`, and the batch goes on to the next one.
"""

from __future__ import annotations

import os
import selectors
import time
from typing import Any

from armstrong.grading.protocol import (
    BROKE_PROTOCOL,
    MAX_MESSAGES,
    LineReader,
    ProtocolViolation,
    encode_call,
    parse_message,
)
from armstrong.grading.sandbox import (
    DEFAULT_LIMITS,
    CallOutcome,
    Limits,
    Runtime,
    SandboxError,
    SandboxReport,
    Worker,
    describe_exit,
    hidden_folders,
)

#: ``refused`` notes kept per call (the rest are counted against :data:`MAX_MESSAGES` only).
REFUSED_KEPT = 20


class _Timeout(Exception):
    pass


class _Ended(Exception):
    pass


#: How big a worker's stdin pipe is made where the system lets it (Linux's ``F_SETPIPE_SZ``,
#: ``fcntl(2)``; at most ``/proc/sys/fs/pipe-max-size``, 1 MiB by default): a submission's calls
#: (about 280 kB) then go in one write, not 64 kB at a time with a wake-up of each side between.
CALLS_PIPE_BYTES = 1 << 20


def _widen(fd: int) -> None:
    try:
        import fcntl

        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, CALLS_PIPE_BYTES)
    except (ImportError, AttributeError, OSError):  # another system, or a lower cap: 64 kB at a time
        pass


class _Conversation:
    """Reads one worker's result pipe (strictly) and its output (capped) until a deadline."""

    def __init__(self, worker: Worker, report_output: bytearray, limits: Limits) -> None:
        self.worker = worker
        self.lines: list[bytes] = []
        self.reader = LineReader()
        self.output = report_output
        self.call_output = bytearray()
        self.dropped = 0
        self.cap = limits.output_bytes
        self.selector = selectors.DefaultSelector()
        self.selector.register(worker.results, selectors.EVENT_READ, "results")
        self.selector.register(worker.process.stdout, selectors.EVENT_READ, "output")
        self.results_open = True
        # Calls wait here, not in a blocking write: a worker that shrinks its stdin pipe and stops
        # reading would otherwise hold the grader with no clock running. The job line went first.
        self.stdin = worker.process.stdin.fileno()
        os.set_blocking(self.stdin, False)
        _widen(self.stdin)
        self.outbox = bytearray()
        self.writing = False

    def send(self, line: bytes) -> None:
        """Queue ``line`` for the worker's stdin; :meth:`receive` writes it as the pipe takes it."""
        self.outbox += line
        self._flush()

    def _flush(self) -> None:
        try:
            del self.outbox[: os.write(self.stdin, self.outbox)]
        except BlockingIOError:
            pass
        except OSError:  # the worker is gone: its result pipe says so
            self.outbox.clear()
        if self.writing != bool(self.outbox):
            self.writing = bool(self.outbox)
            if self.writing:
                self.selector.register(self.stdin, selectors.EVENT_WRITE, "stdin")
            else:
                self.selector.unregister(self.stdin)

    def receive(self, expect: str, deadline: float) -> dict[str, Any]:
        """The next checked message; raises _Timeout, _Ended or ProtocolViolation."""
        while not self.lines:
            wait = deadline - time.monotonic()
            if wait <= 0:
                raise _Timeout
            if not self.results_open:
                raise _Ended
            for key, _ in self.selector.select(timeout=wait):
                if key.data == "stdin":
                    self._flush()
                    continue
                chunk = os.read(key.fd, 65536)
                if key.data == "output":
                    if not chunk:
                        self.selector.unregister(key.fileobj)
                    room = max(self.cap - len(self.output), 0)
                    self.output += chunk[:room]
                    self.call_output += chunk[: max(self.cap - len(self.call_output), 0)]
                    self.dropped += len(chunk) - min(len(chunk), room)
                elif chunk:
                    self.lines += self.reader.feed(chunk)
                else:
                    self.selector.unregister(key.fileobj)
                    self.results_open = False
        return parse_message(self.lines.pop(0), expect)

    def close(self, ended: bool) -> int:
        """Kill the worker; its exit code (bubblewrap's 128 + N read as signal N)."""
        self.selector.close()
        self.worker.close(grace_s=1.0 if ended else 0.0)
        code = self.worker.process.returncode or 0
        return -(code - 128) if self.worker.isolation == "bwrap" and 128 < code < 160 else code


def _job(source: str, filename: str, limits: Limits, runtime: Runtime, audit_hook: bool) -> dict[str, Any]:
    return {
        "source": source,
        "filename": filename,
        "audit_hook": audit_hook,
        "allowlist": runtime.allowlist.to_job(),
        "limits": {
            "memory_mb": limits.memory_mb,
            "cpu_s": limits.cpu_s,
            "file_size_mb": limits.file_size_mb,
            "scratch_mb": limits.scratch_mb,
            "scratch_files": limits.scratch_files,
        },
    }


def run_calls(
    source: str,
    calls: list[dict[str, Any]],
    *,
    runtime: Runtime,
    limits: Limits = DEFAULT_LIMITS,
    slot: int = 0,
    hide: list[str] | None = None,
    isolation: str = "bwrap",
    filename: str = "utils.py",
    audit_hook: bool = True,
) -> SandboxReport:
    """Run ``calls`` (``{"id", "function", "args"}``, args as :func:`encode_call` takes them) on ``source``.

    Parameters
    ----------
    source : str
        The text of the student's ``utils.py``.
    calls : list of dict
        In order; each id appears once. A call's optional ``"timeout_s"`` is its own clock
        (an exercise's record may need more time than ``limits.timeout_s``, the default).
    runtime : Runtime
        Harness folder shared by a batch.
    limits : Limits
    slot : int
        Which parallel worker this is (picks the unprivileged uid when root).
    hide : list of str, optional
        Folders the worker must not read (default :func:`~armstrong.grading.sandbox.hidden_folders`);
        ``container`` isolation checks that its uid cannot.
    isolation : str
        ``bwrap``, ``container`` or ``none`` (see :mod:`armstrong.grading.sandbox`).
    filename : str
        The name tracebacks and errors give the student's file.
    audit_hook : bool
        The in-process second layer; off only to test that the operating system's holds alone.

    Returns
    -------
    SandboxReport
        An outcome for every call id.

    Raises
    ------
    SandboxError
        The isolation cannot run here, or the harness failed before any student code ran.
    """
    runtime.ensure(isolation, hidden_folders() if hide is None else hide)
    report = SandboxReport(outcomes={}, isolation=isolation)
    pending = list(calls)
    deadline = time.monotonic() + limits.submission_timeout_s
    output = bytearray()
    dropped = 0
    job = _job(source, filename, limits, runtime, audit_hook)
    while pending and not report.import_error and not report.protocol_error:
        if time.monotonic() >= deadline:
            for call in pending:
                report.outcomes[call["id"]] = CallOutcome(
                    "timeout", message=f"not run: the submission used up its {limits.submission_timeout_s:g} s"
                )
            break
        output_before, dropped_before = len(output), dropped
        talk = _Conversation(Worker(runtime, job, isolation, limits, slot), output, limits)
        current: dict[str, Any] | None = None
        refused: list[str] = []
        failure = ""
        try:
            expect, count = "ready", 0
            start_deadline = min(deadline, time.monotonic() + limits.import_timeout_s)
            while expect in ("ready", "import"):
                message = talk.receive(expect, start_deadline)
                count += 1
                if count > MAX_MESSAGES:
                    raise ProtocolViolation(f"over {MAX_MESSAGES} messages while importing")
                if message["event"] == "harness_error":
                    raise SandboxError(f"the grader's worker failed to start: {message['message']}")
                if message["event"] == "ready":
                    report.isolation_layers = message["isolation"]
                    expect = "import"
                elif message["event"] == "import_error":
                    report.import_error = f"{message['type']}: {message['message']}"
                elif message["event"] == "imported":
                    expect = ""
                if report.import_error:
                    break
            order = [] if report.import_error else list(pending)
            # Every call written ahead at once, as the pipe takes them: a write and a wake-up per
            # call cost more than the smaller calls themselves. Each call's clock still starts
            # when the answer before it arrives (below).
            talk.send(
                b"".join(
                    encode_call(call["id"], call["function"], call["args"], last=call is order[-1]) for call in order
                )
            )
            for call in order:
                current, refused, count = call, [], 0
                talk.call_output = bytearray()
                # The worker runs its calls in order, so this one starts when the last answer came:
                # the grader's clock, armed by nothing the worker can send.
                call_deadline = min(deadline, time.monotonic() + call.get("timeout_s", limits.timeout_s))
                while True:
                    message = talk.receive(call["id"], call_deadline)
                    count += 1
                    if count > MAX_MESSAGES:
                        raise ProtocolViolation(f"over {MAX_MESSAGES} messages in one call")
                    if message["event"] == "refused":
                        refused += [message["what"]][: REFUSED_KEPT - len(refused)]
                        continue
                    report.outcomes[call["id"]] = CallOutcome(
                        "ok" if message["event"] == "result" else "error",
                        value=message.get("value"),
                        error_type=message.get("type", ""),
                        message=message.get("message", ""),
                        output=talk.call_output.decode("utf-8", "replace"),
                        refused=refused,
                    )
                    pending.remove(call)
                    current = None
                    break
        except _Timeout:
            failure = "timeout"
        except _Ended:
            failure = "ended"
        except ProtocolViolation as exc:
            report.protocol_error = f"{BROKE_PROTOCOL} ({exc})"
        finally:
            returncode = talk.close(failure == "ended" or not (failure or report.protocol_error))
            dropped += talk.dropped
        if failure == "ended" and current is not None and "hold_s" not in job:
            # It died in a call, maybe holding answers of calls before it (harness.answer_pipe):
            # those calls run again in a worker that answers each at once, and the death is its call's.
            job = {**job, "hold_s": 0.0}
            del output[output_before:]
            dropped = dropped_before
            continue
        if report.protocol_error:
            for call in pending:
                report.outcomes[call["id"]] = CallOutcome("protocol", message=report.protocol_error)
        elif failure and current is None and not report.outcomes:
            # Nothing ran: the worker died or hung while starting or importing the module.
            report.import_error = (
                f"importing your {filename} did not finish within {limits.import_timeout_s:g} s"
                if failure == "timeout" and time.monotonic() < deadline
                else f"not run: the submission used up its {limits.submission_timeout_s:g} s"
                if failure == "timeout"
                else f"importing your {filename} stopped: {describe_exit(returncode)}"
            )
        elif failure and current is not None:
            if failure == "timeout":
                limit_s = current.get("timeout_s", limits.timeout_s)
                why = (
                    f"did not finish within {limit_s:g} s"
                    if time.monotonic() < deadline
                    else f"did not finish: the submission used up its {limits.submission_timeout_s:g} s"
                )
                outcome = CallOutcome("timeout", message=why)
            else:
                outcome = CallOutcome("crash", message=describe_exit(returncode))
            outcome.output, outcome.refused = talk.call_output.decode("utf-8", "replace"), refused
            report.outcomes[current["id"]] = outcome
            # The other calls of a function that hung or killed its worker would only do
            # the same, one restart each: judge them alike and move on.
            for call in pending:
                if call["function"] == current["function"] and call["id"] not in report.outcomes:
                    report.outcomes[call["id"]] = CallOutcome(
                        outcome.status, message=f"not run: an earlier call {outcome.message}"
                    )
            pending = [c for c in pending if c["id"] not in report.outcomes]
        elif failure:
            for call in pending:  # a restarted worker did not start again: judge the rest alike
                report.outcomes[call["id"]] = CallOutcome("crash", message="not run: the worker did not restart")
            break
    if report.import_error:
        for call in pending:
            report.outcomes.setdefault(call["id"], CallOutcome("import_error", message=report.import_error))
    report.output = output.decode("utf-8", "replace")
    report.output_truncated = dropped > 0
    return report
