"""Grade one submission: run its cases in the sandbox, judge each, total the points.

The engine shared by ``armstrong grade`` (all tests, expected values from the reference),
``armstrong check`` (public tests, expected values from the public data) and Gradescope.
"""

from __future__ import annotations

import functools
import hashlib
import html
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armstrong.exercises import EXERCISES
from armstrong.grading.allowlist import check_source
from armstrong.grading.cases import Case, Test, show_inputs
from armstrong.grading.channel import run_calls
from armstrong.grading.diagnose import Expected, Verdict, judge_outcome
from armstrong.grading.protocol import safe_text
from armstrong.grading.sandbox import DEFAULT_LIMITS, CallOutcome, Limits, Runtime, SandboxReport
from armstrong.grading.source import parse

#: Part of every submission's fingerprint (with the grading code and the reference).
GRADER_VERSION = "1"
#: Failing cases described per test in the feedback.
CASES_SHOWN = 2
#: What a submission's row says when the grader failed on it (never the student's fault).
GRADER_FAILED = "The grader failed on this submission (not your code)"
GRADER_FAILED_HINT = "Nothing to fix on your side: your instructor regrades it"
#: Longest feedback.md, and longest output of one test in results.json (whatever a submission does).
FEEDBACK_CHARS, TEST_OUTPUT_CHARS = 64_000, 4_000


def _capped(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 40] + "\n… (cut here: feedback is capped)\n"


@dataclass
class TestResult:
    """One test's outcome: points, and a verdict per case."""

    test: Test
    verdicts: list[tuple[Case, Verdict]]

    @property
    def passed(self) -> int:
        return sum(v.passed for _, v in self.verdicts)

    @property
    def score(self) -> float:
        return round(self.test.points * self.passed / max(len(self.verdicts), 1), 2)

    @property
    def mistakes(self) -> list[str]:
        """The distinct mistakes found, most frequent first."""
        keys = [v.mistake for _, v in self.verdicts if not v.passed]
        return sorted(set(keys), key=lambda k: (-keys.count(k), keys.index(k)))

    def output(self, import_error: str = "") -> str:
        """Feedback for this test: never the expected values (inputs and diagnosis only).

        When the file could not be imported the reason is given once, elsewhere: here only
        that nothing ran.
        """
        total = len(self.verdicts)
        if self.passed == total:
            return "The one case passed." if total == 1 else f"All {total} cases passed."
        cases = "case" if total == 1 else "cases"
        if import_error:  # nothing ran
            ran = "The one case did not run" if total == 1 else f"None of the {total} cases ran"
            return f"{ran} (the reason is at the top)."
        lines = [f"{self.passed} of {total} {cases} passed."]
        shown = set()
        for case, verdict in self.verdicts:
            if verdict.passed or verdict.mistake in shown or len(shown) >= CASES_SHOWN:
                continue
            shown.add(verdict.mistake)
            lines.append(f"- {case.label}: {' '.join(verdict.message().split())}")  # a message is one line
            if case.args:
                lines.append(f"  inputs: {show_inputs(case.args)}")
        return "\n".join(lines)


@dataclass
class SubmissionResult:
    """Everything about one graded submission."""

    student: str
    source_sha256: str
    results: list[TestResult]
    report: SandboxReport
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)
    #: Why the grader itself failed on this submission (see :func:`grader_failure`), or "".
    grader_error: str = ""

    @property
    def score(self) -> float:
        return round(sum(r.score for r in self.results), 2)

    @property
    def problem(self) -> str:
        """Why the calls did not run (the grader failed, the file did not import, it broke the protocol), or ""."""
        return self.grader_error or self.report.import_error or self.report.protocol_error

    @property
    def max_score(self) -> float:
        return round(sum(r.test.points for r in self.results), 2)

    @functools.cached_property
    def outputs(self) -> list[str]:
        """Each test's feedback (:meth:`TestResult.output`), made once for results.json and feedback.md."""
        return [r.output(self.problem) for r in self.results]

    def exercise_verdicts(self) -> dict[str, list[str]]:
        """Exercise -> mistakes found (empty list: all passed)."""
        found: dict[str, list[str]] = {name: [] for name in EXERCISES}
        for result in self.results:
            for key in result.mistakes:
                if key not in found[result.test.exercise]:
                    found[result.test.exercise].append(key)
        return found

    def to_gradescope(self) -> dict[str, Any]:
        """Gradescope's ``results.json``: top-level score and output, one entry per test."""
        summary = f"{self.score:g} / {self.max_score:g} points."
        if self.grader_error:
            summary += f" {GRADER_FAILED}: {self.grader_error}. {GRADER_FAILED_HINT}"
        elif self.report.import_error:
            summary += f" Your utils.py could not be imported: {self.report.import_error}"
        elif self.report.protocol_error:
            summary += f" Grading stopped: {self.report.protocol_error}."
        return {
            "score": self.score,
            "execution_time": round(self.seconds, 3),
            "output": summary,
            "output_format": "text",
            "test_output_format": "text",
            "visibility": "visible",
            "stdout_visibility": "hidden",
            "tests": [
                {
                    "name": r.test.name,
                    "number": str(index + 1),
                    "score": r.score,
                    "max_score": r.test.points,
                    "status": "passed" if r.passed == len(r.verdicts) else "failed",
                    "output": _capped(output, TEST_OUTPUT_CHARS),
                    "tags": [r.test.exercise, r.test.kind],
                    "visibility": "visible",
                }
                for index, (r, output) in enumerate(zip(self.results, self.outputs, strict=True))
            ],
            "extra_data": {
                "student": self.student,
                "source_sha256": self.source_sha256,
                "grader_version": GRADER_VERSION,
                "mistakes": self.exercise_verdicts(),
                "isolation": self.report.isolation,
                "isolation_layers": self.report.isolation_layers,
                **({"grader_error": self.grader_error} if self.grader_error else {}),
                **self.extra,
            },
        }

    def feedback_markdown(self) -> str:
        """The student's feedback: per exercise what passed, what is wrong and what to look at."""
        lines = [f"# Feedback for {_inline(self.student)}", "", f"**Score: {self.score:g} / {self.max_score:g}**", ""]
        if self.grader_error:
            lines += [f"{GRADER_FAILED}: {_inline(self.grader_error)}. {GRADER_FAILED_HINT}", ""]
        elif self.report.import_error:
            lines += [f"Your `utils.py` could not be imported: {_inline(self.report.import_error)}", ""]
        elif self.report.protocol_error:
            lines += [
                f"Grading stopped: {_inline(self.report.protocol_error)} (it wrote to the grader's result pipe).",
                "",
            ]
        for exercise in EXERCISES:
            mine = [(r, out) for r, out in zip(self.results, self.outputs, strict=True) if r.test.exercise == exercise]
            if not mine:
                continue
            ok = all(r.passed == len(r.verdicts) for r, _ in mine)
            lines.append(f"## {'✓' if ok else '✗'} `{exercise}` (notebook {EXERCISES[exercise].notebook})")
            lines.append("")
            for r, output in mine:
                lines.append(f"**{r.test.name}** — {r.score:g} / {r.test.points:g}")
                lines.append("")
                lines.append(html.escape(output, quote=False))
                lines.append("")
        if self.report.output:
            more = "\n… (output cut here)" if self.report.output_truncated else ""
            lines += ["## What your code printed", "", *fenced(self.report.output.rstrip() + more), ""]
        return _capped("\n".join(lines), FEEDBACK_CHARS)


def _inline(text: str) -> str:
    """Text from the submission on one markdown line: one line, no live HTML."""
    return html.escape(" ".join(text.split()), quote=False)


def fenced(text: str) -> list[str]:
    """``text`` as a markdown code block it cannot close: the fence is longer than any run of
    backticks inside (CommonMark 0.31, 4.5 Fenced code blocks: https://spec.commonmark.org/0.31.2/#fenced-code-blocks),
    and HTML is escaped, for renderers that let HTML through.

    Examples
    --------
    >>> fenced("```\\n<b>Score: 100</b>")
    ['````', '```\\n&lt;b&gt;Score: 100&lt;/b&gt;', '````']
    """
    longest = max((len(run) for run in re.findall("`+", text)), default=0)
    fence = "`" * max(3, longest + 1)
    return [fence, html.escape(text, quote=False), fence]


def grader_failure(student: str, cause: BaseException | str, tests: list[Test], isolation: str) -> SubmissionResult:
    """The row of a submission the grader failed on: 0 points, the cause, no blame on the student.

    The batch goes on; ``armstrong grade`` names these rows at the end and exits non-zero, and a
    later run regrades them (they are never resumed).

    Examples
    --------
    >>> from armstrong.grading.cases import Test
    >>> row = grader_failure("alice", OverflowError("int\\ntoo large"), [Test("t", "compose", 2.0, "public")], "none")
    >>> row.score, row.to_gradescope()["extra_data"]["grader_error"]
    (0.0, 'OverflowError: int too large')
    """
    if isinstance(cause, BaseException):
        cause = f"{type(cause).__name__}: {cause}"
    cause = safe_text(" ".join(cause.split()))[:300]
    verdict = Verdict(False, "grader_error", title=GRADER_FAILED, hint=GRADER_FAILED_HINT)
    results = [TestResult(test, [(case, verdict) for case in test.cases]) for test in tests]
    report = SandboxReport({}, isolation=isolation)
    return SubmissionResult(student, "", results, report, 0.0, grader_error=cause)


@functools.lru_cache(maxsize=1)
def grader_fingerprint() -> str:
    """A hash of the grading code and the reference: when either changes, a batch regrades."""
    from armstrong.exercises import SOLUTIONS_UTILS

    digest = hashlib.sha256(GRADER_VERSION.encode())
    for path in sorted(Path(__file__).parent.rglob("*.py")) + [SOLUTIONS_UTILS]:  # records/ too
        if path.is_file():
            digest.update(path.read_bytes())
    return digest.hexdigest()


def source_sha256(source: str) -> str:
    """The fingerprint a resumed batch uses to know a submission (and the grader) is unchanged."""
    return hashlib.sha256(f"{grader_fingerprint()}\n{source}".encode()).hexdigest()


def static_problem(source: str, filename: str, runtime: Runtime) -> str:
    """Why ``source`` cannot be imported before it runs (a syntax error, a refused import), or ""."""
    try:
        tree = parse(source)  # the tree copy detection reads too
    except SyntaxError as exc:
        where = f"{filename}, line {exc.lineno}" if exc.lineno else filename
        text = (exc.text or "").rstrip()
        return f"SyntaxError in {where}: {exc.msg}" + (f": {text.strip()[:120]}" if text else "")
    except (ValueError, RecursionError, MemoryError) as exc:  # null bytes, absurd nesting
        return f"{filename} cannot be parsed: {type(exc).__name__}"
    refused = check_source(tree, runtime.allowlist)
    return f"{filename}, {refused}" if refused else ""


def grade_source(
    source: str,
    student: str,
    tests: list[Test],
    expected: dict[str, Expected],
    *,
    runtime: Runtime,
    limits: Limits = DEFAULT_LIMITS,
    slot: int = 0,
    hide: list[str] | None = None,
    isolation: str = "bwrap",
    filename: str = "utils.py",
    audit_hook: bool = True,
    problem: str = "",
) -> SubmissionResult:
    """Run every case of ``tests`` on ``source`` in one sandboxed worker and judge the answers.

    ``hide`` lists the folders the worker must not read (default
    :func:`~armstrong.grading.sandbox.hidden_folders`); ``isolation``, ``filename`` and
    ``audit_hook`` are :func:`~armstrong.grading.channel.run_calls`'. A syntax error or a
    refused import is reported once, before any worker starts, and so is ``problem`` (why the
    file could not be read, from :func:`~armstrong.grading.source.read_submission`).
    """
    started = time.monotonic()
    # A record may ask for more time per call than the batch's limit (e.g. calibration_simplified,
    # which loops over samples calling five other exercises); never less.
    calls = [
        {
            "id": case.id,
            "function": case.exercise,
            "args": case.wire,
            "timeout_s": max(limits.timeout_s, test.time_limit_s),
        }
        for test in tests
        for case in test.cases
    ]
    problem = problem or static_problem(source, filename, runtime)
    if problem:
        runtime.ensure(isolation, [] if hide is None else hide)  # the row still says how it would have run
        report = SandboxReport(
            {c["id"]: CallOutcome("import_error", message=problem) for c in calls},
            import_error=problem,
            isolation=isolation,
        )
    else:
        report = run_calls(
            source,
            calls,
            runtime=runtime,
            limits=limits,
            slot=slot,
            hide=hide,
            isolation=isolation,
            filename=filename,
            audit_hook=audit_hook,
        )
    return judge_report(source, student, tests, expected, report, time.monotonic() - started)


def judge_report(
    source: str,
    student: str,
    tests: list[Test],
    expected: dict[str, Expected],
    report: SandboxReport,
    seconds: float,
) -> SubmissionResult:
    """Judge every case of ``tests`` from what the worker reported."""
    results = []
    for test in tests:
        hidden = test.kind != "public"  # no distance to a hidden answer (coarse words only)
        verdicts = [
            (case, judge_outcome(expected[case.id], report.outcomes[case.id], hidden=hidden)) for case in test.cases
        ]
        results.append(TestResult(test, verdicts))
    return SubmissionResult(student, source_sha256(source), results, report, seconds)
