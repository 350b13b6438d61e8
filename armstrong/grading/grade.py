"""Grade submissions (files or folders) into a folder of results.

Each PATH is a utils.py or a folder holding one (the folder's name is the student's id,
else the file's stem); a folder of such folders grades them all (a folder in it without a
utils.py gets a row that says so; hidden folders are skipped and named). Any folder name
works: an id that is not a safe file name is stored under a hashed one. Writes DIR/grades.csv
(student, score, max_score, a column per test, the isolation used, grader_error, the closest
other file: similarity) and per student DIR/<student>/results.json (Gradescope's format) and
DIR/<student>/feedback.md; then compares every submission with every other and with the
kit's library (DIR/similarity.html: copies flagged for review, never a grade). Every
submission runs in its own isolated worker process (--isolation, default bwrap: bubblewrap
namespaces); a batch that is interrupted resumes where it stopped.

Exit code 0 when grading worked, whatever the students scored; 1 when the grader itself
failed on some submissions (each still has its row, score 0, the cause in the grader_error
column; the batch went on): they are named at the end, and the next run regrades them.

Examples:
  armstrong grade submissions/* --out grades/
  armstrong grade /autograder/submission --out /autograder/results --isolation container
"""

from __future__ import annotations

import argparse
import contextlib
import os
import queue
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from armstrong.errors import ArmstrongError
from armstrong.grading import slots
from armstrong.grading.cases import Test
from armstrong.grading.check import plural
from armstrong.grading.gradebook import previous, save_result, write_grades_csv
from armstrong.grading.hidden import all_tests, expected_values, fixed_tests, in_order, random_tests
from armstrong.grading.protocol import safe_text
from armstrong.grading.runner import SubmissionResult, grade_source, grader_failure, source_sha256
from armstrong.grading.sandbox import (
    DEFAULT_LIMITS,
    ISOLATIONS,
    Limits,
    Runtime,
    hidden_folders,
)
from armstrong.grading.source import read_submission
from armstrong.grading.students import same_student, storage_names, student_id


@dataclass(frozen=True)
class Submission:
    """One student's file: ``student`` is the id used for the row and the seed.

    ``problem`` says why there is nothing to run (no utils.py in the folder, another
    submission for the same id); such a submission still gets a row. ``folder`` is where its
    results go in the gradebook (:func:`~armstrong.grading.students.storage_names`).
    """

    student: str
    path: Path
    problem: str = ""
    folder: str = ""


def _has_utils(folder: Path) -> bool:
    return (folder / "utils.py").exists() or (folder / "utils.py").is_symlink()


def _missing(folder: Path) -> str:
    return f"no utils.py in {student_id(folder.name)}/: hand in your armstrong/utils.py (the file itself)"


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _folder_of_folders(path: Path, warn: Callable[[str], None]) -> list[Submission]:
    children = sorted((c for c in path.iterdir() if c.is_dir()), key=lambda c: os.fsencode(c.name))
    hidden = [c for c in children if c.name.startswith(".")]
    if hidden:
        names = ", ".join(student_id(c.name) + (" (it holds a utils.py)" if _has_utils(c) else "") for c in hidden)
        warn(f"skipped the hidden folders in {path}: {names}; to grade one, rename it without its leading dot")
    return [
        Submission(student_id(child.name), child / "utils.py", "" if _has_utils(child) else _missing(child))
        for child in children
        if not child.name.startswith(".")
    ]


def _unique(found: list[Submission]) -> list[Submission]:
    """Refuse, each with a row, the submissions whose ids are one student's; give every id a folder."""
    groups: dict[str, list[Submission]] = {}
    for submission in found:
        groups.setdefault(same_student(submission.student), []).append(submission)
    kept: list[Submission] = []
    taken: set[str] = set()
    for group in groups.values():
        where = " and ".join(str(s.path) for s in group[:3]) + (" ..." if len(group) > 3 else "")
        for submission in group:
            student = submission.student
            for n in range(2, len(found) + 2):
                if student not in taken:
                    break
                student = f"{submission.student} ({n})"
            taken.add(student)
            problem = submission.problem
            if len(group) > 1:
                problem = f"{len(group)} submissions for student {group[0].student!r} ({where}): keep one, grade again"
            kept.append(replace(submission, student=student, problem=problem))
    folders = storage_names([s.student for s in kept])
    return sorted((replace(s, folder=folders[s.student]) for s in kept), key=lambda s: s.student)


def discover(paths: list[str | os.PathLike[str]], *, warn: Callable[[str], None] = _stderr) -> list[Submission]:
    """The submissions named by ``paths`` (see the module docstring), sorted by student id.

    Every folder gets a row: one without a utils.py, or whose id is another's after Unicode
    normalisation (:func:`~armstrong.grading.students.same_student`), is refused in its own
    row with the reason. Hidden folders (``.name``) in a folder of folders are skipped and
    named through ``warn``; named on the command line, they are graded.

    Raises
    ------
    ArmstrongError
        A path that does not exist.
    """
    found: list[Submission] = []
    for raw in paths:
        path = Path(raw)
        if path.is_file() or path.is_symlink() and not path.is_dir():
            name = path.stem if path.name != "utils.py" else Path(os.path.abspath(path)).parent.name
            found.append(Submission(student_id(name), path))
        elif path.is_dir() and _has_utils(path):
            found.append(Submission(student_id(Path(os.path.abspath(path)).name), path / "utils.py"))
        elif path.is_dir() and (
            any(_has_utils(c) for c in path.iterdir() if c.is_dir())
            or any(c.is_dir() for c in path.iterdir())
            and not any(c.is_file() for c in path.iterdir())
        ):
            found += _folder_of_folders(path, warn)
        elif path.is_dir():  # a student's folder without the file
            found.append(Submission(student_id(Path(os.path.abspath(path)).name), path / "utils.py", _missing(path)))
        else:
            raise ArmstrongError(f"{path}: no such file or folder: give utils.py files or folders holding one")
    return _unique(found)


def submission_folders(submissions: list[Submission]) -> list[Path]:
    """The folders holding the submissions, to hide from every worker (no peeking at classmates).

    A folder that holds Python or NumPy itself (e.g. the kit's own checkout) is not hidden:
    the worker still needs to read it.
    """
    import numpy

    keep = [Path(sys.prefix).resolve(), Path(numpy.__file__).resolve()]
    folders = set()
    for submission in submissions:
        path = submission.path.resolve()
        folders.add(path.parent.parent if path.name == "utils.py" else path.parent)
    return sorted(f for f in folders if f != Path(f.anchor) and not any(k == f or k.is_relative_to(f) for k in keep))


#: Seconds between rewrites of grades.csv while a batch runs (it is written at the end too), at
#: least; and at least :data:`GRADES_CSV_SPACING` times as long as the last rewrite took.
GRADES_CSV_EVERY_S = 2.0
#: A rewrite costs O(rows) (30 ms at 1000 rows): spaced by this many times its own length,
#: rewriting takes at most 1/200 of the batch's time however big it is (every 2 s, it cost
#: 2.6 ms of CPU a submission at 1000, growing with the batch).
GRADES_CSV_SPACING = 200.0
#: Batches of at least this many submissions are graded in processes of their own, one per
#: slot (:mod:`armstrong.grading.slots`); smaller ones in the grader's threads.
IN_PROCESSES_FROM = 8


def prepare(student: str) -> tuple[list[Test], dict[str, Any]]:
    """A student's own tests (the random cases seeded from the id), the reference's answers, each call's line made.

    What every student shares (:func:`~armstrong.grading.hidden.fixed_tests`) is not here:
    :func:`student_tests` adds it.

    Examples
    --------
    >>> tests, expected = prepare("alice")
    >>> {test.kind for test in tests}, all(case.id in expected for test in tests for case in test.cases)
    ({'random'}, True)
    """
    tests = random_tests(student)
    for test in tests:
        for case in test.cases:
            case.wire  # noqa: B018  (made now, with the rest of the preparation)
    return tests, expected_values(tests)


def student_tests(student: str) -> tuple[list[Test], dict[str, Any]]:
    """All of a student's tests and their expected values: :func:`prepare` and the tests every student shares."""
    tests, expected = prepare(student)
    fixed = fixed_tests(student)
    return in_order(fixed + tests), expected_values(fixed) | expected


def grade_one(
    submission: Submission,
    *,
    runtime: Runtime,
    limits: Limits = DEFAULT_LIMITS,
    slot: int = 0,
    hide: list[Path] = (),
    isolation: str = "bwrap",
    audit_hook: bool = True,
    read: tuple[str, str] | None = None,
) -> SubmissionResult:
    """Grade one submission with all tests (public, edge, random seeded from the id).

    ``hide`` (the gradebook, the submissions' folders) is kept from the worker, with the
    reference and the tests; ``isolation`` is one of
    :data:`~armstrong.grading.sandbox.ISOLATIONS`. A file that cannot be read safely
    (:func:`read_submission`) scores 0 with the reason; ``read`` is what
    :func:`read_submission` gave already, if it ran.
    """
    tests, expected = student_tests(submission.student)
    if submission.problem:
        source, problem = "", submission.problem
    else:
        source, problem = read or read_submission(submission.path)
    return grade_source(
        source,
        submission.student,
        tests,
        expected,
        runtime=runtime,
        limits=limits,
        slot=slot,
        hide=hidden_folders(list(hide)),
        isolation=isolation,
        filename=safe_text(submission.path.name),  # a name given on the command line may not be UTF-8
        audit_hook=audit_hook,
        problem=problem,
    )


@dataclass(frozen=True)
class Batch:
    """What every submission of a batch is graded with (:func:`grade_and_save`'s arguments but the submission)."""

    out: Path
    limits: Limits
    hide: list[Path]
    isolation: str
    audit_hook: bool
    #: The tests' names and points, for a row the grader failed on.
    skeleton: list[Test]
    #: The stub's fingerprints (:func:`~armstrong.grading.similarity.boilerplate_of`), or None:
    #: then copy detection fingerprints the files at the end.
    boilerplate: tuple[int, ...] | None


def grade_and_save(
    submission: Submission, read: tuple[str, str], batch: Batch, runtime: Runtime, slot: int
) -> tuple[dict[str, Any], Any]:
    """Grade one submission, write its feedback.md and results.json; its row and its fingerprint.

    Any grader-side exception becomes the row (:func:`~armstrong.grading.runner.grader_failure`):
    the batch goes on. The fingerprint (:func:`~armstrong.grading.similarity.fingerprint`, or
    None) is made here so that a batch's files are lexed in its grading processes, not at its end.
    """
    try:
        result = grade_one(
            submission,
            runtime=runtime,
            limits=batch.limits,
            slot=slot,
            hide=batch.hide,
            isolation=batch.isolation,
            audit_hook=batch.audit_hook,
            read=read,
        )
    except Exception as exc:  # the grader's own failure: this submission's row, and the batch goes on
        result = _failed(submission, exc, batch)
    try:
        data = save_result(batch.out, result, submission.folder)
    except Exception as exc:  # e.g. feedback that cannot be written: the row says so
        data = save_result(batch.out, _failed(submission, exc, batch), submission.folder)
    found = None
    if batch.boilerplate is not None and read[0]:
        try:
            from armstrong.grading.similarity import fingerprint

            found = fingerprint(read[0], batch.boilerplate)
        except Exception:  # advisory: the comparison at the end tries again, and says why it cannot
            pass
    return data, found


def _failed(submission: Submission, exc: Exception, batch: Batch) -> SubmissionResult:
    from tqdm import tqdm

    tqdm.write(f"the grader failed on {submission.student}:\n{traceback.format_exc()}", file=sys.stderr)
    return grader_failure(submission.student, exc, batch.skeleton, batch.isolation)


def _in_slot(submission: Submission, read: tuple[str, str]) -> tuple[dict[str, Any], Any]:
    """:func:`grade_and_save` in a grading process (:mod:`~armstrong.grading.slots`): its slot, runtime and batch."""
    slot, runtime = slots.current()
    return grade_and_save(submission, read, slots.shared(), runtime, slot)


Graded = Iterator[tuple[Submission, dict[str, Any], Any]]


def _in_processes(
    pool: Executor, runtime: Runtime, todo: list[Submission], reads: dict[str, tuple[str, str]], batch: Batch, jobs: int
) -> Graded:
    """Grade ``todo`` in the grading processes; each row as it comes (a broken pool: the rest in threads)."""
    futures = {pool.submit(_in_slot, s, reads[s.student]): s for s in todo}  # the batch: forked with the pool
    left = []
    try:
        for future in as_completed(futures):
            submission = futures.pop(future)
            try:
                data, found = future.result()
            except BrokenProcessPool:  # a grading process was killed (from outside): grade it again here
                left.append(submission)
                continue
            yield submission, data, found
    finally:
        for future in futures:
            future.cancel()
    if left:
        print(f"a grading process ended: {plural(len(left), 'submission')} graded again in threads", file=sys.stderr)
        yield from _in_threads(runtime, sorted(left, key=lambda s: s.student), reads, batch, jobs)


def _in_threads(
    runtime: Runtime, todo: list[Submission], reads: dict[str, tuple[str, str]], batch: Batch, jobs: int
) -> Graded:
    """Grade ``todo`` in ``jobs`` threads of the grader's process; each row as it comes."""
    free: queue.Queue[int] = queue.Queue()
    for slot in range(max(jobs, 1)):
        free.put(slot)

    def work(submission: Submission) -> tuple[dict[str, Any], Any]:
        slot = free.get()
        try:
            return grade_and_save(submission, reads[submission.student], batch, runtime, slot)
        finally:
            free.put(slot)

    with ThreadPoolExecutor(max_workers=max(jobs, 1)) as pool:
        futures = {pool.submit(work, s): s for s in todo}
        try:
            for future in as_completed(futures):
                # popped: a graded submission's row is all that is kept to the batch's end
                submission = futures.pop(future)
                yield submission, *future.result()
        finally:
            for future in futures:
                future.cancel()


def grade_submissions(
    paths: list[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    *,
    jobs: int = 2,
    timeout_s: float = 2.0,
    submission_timeout_s: float = 30.0,
    resume: bool = True,
    progress: bool = True,
    isolation: str = "bwrap",
    audit_hook: bool = True,
) -> dict[str, dict[str, Any]]:
    """Grade ``paths`` into ``out_dir``; returns ``student -> results.json`` data.

    Parameters
    ----------
    paths : list of path
        utils.py files, or folders holding one (or folders of such folders).
    out_dir : path
        Where grades.csv and the per-student folders go (created if needed).
    jobs : int
        Submissions graded in parallel (one worker process each; from
        :data:`IN_PROCESSES_FROM` submissions, each slot in a grading process of its own).
    timeout_s, submission_timeout_s : float
        Wall clock per call and per submission.
    resume : bool
        Skip students whose results.json came from the same file and grader version.
    progress : bool
        Show a tqdm progress bar (on stderr).
    isolation : str
        ``bwrap`` (bubblewrap namespaces; grading stops where it cannot run), ``container``
        (an unprivileged uid, inside a container that isolates the grader) or ``none``
        (see :mod:`armstrong.grading.sandbox`). Recorded in results.json and grades.csv.
    audit_hook : bool
        The worker's in-process second layer; off only to test the operating system's alone.

    Raises
    ------
    SandboxError
        The isolation cannot run here (before any submission is graded), with the reason.
    """
    from tqdm import tqdm

    submissions = discover(paths)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if isolation == "container":
        out.chmod(0o700)  # the workers' uid must not read the gradebook
    skeleton = all_tests("names")  # the tests' names and points, for a row the grader failed on
    test_names = [t.name for t in skeleton]
    rows: dict[str, dict[str, Any]] = {}
    reads = {s.student: ("", s.problem) if s.problem else read_submission(s.path) for s in submissions}
    sources = {student: text for student, (text, _) in reads.items() if text}  # for copy detection
    todo = []
    for submission in submissions:
        keep = resume and not submission.problem
        sha = source_sha256(reads[submission.student][0])
        data = previous(out, submission.folder, submission.student, sha, isolation) if keep else None
        if data is not None:
            rows[submission.student] = data
        else:
            todo.append(submission)
    if rows:  # say so: the summary line counts them with the rest
        print(
            f"{plural(len(rows), 'submission')} already graded in {out} from the same file by the same grader: "
            "kept (--no-resume regrades them)",
            file=sys.stderr,
        )
    hide = [out, *submission_folders(submissions)]
    limits = Limits(timeout_s=timeout_s, submission_timeout_s=submission_timeout_s)
    batch = Batch(out, limits, hide, isolation, audit_hook, skeleton, _boilerplate())
    prints: dict[str, Any] = {}
    with Runtime() as runtime:
        runtime.ensure(isolation, hidden_folders(hide))  # stop before the first submission, saying why
        # Forked before any thread of this process (the progress bar's included).
        pool = slots.start(jobs, runtime, batch) if len(todo) >= IN_PROCESSES_FROM else None
        with pool or contextlib.nullcontext():
            graded = (
                _in_processes(pool, runtime, todo, reads, batch, jobs)
                if pool
                else _in_threads(runtime, todo, reads, batch, jobs)
            )
            bar = tqdm(total=len(submissions), initial=len(rows), unit="sub", disable=not progress, desc="grading")
            written, every = time.monotonic(), GRADES_CSV_EVERY_S
            try:
                for submission, data, found in graded:
                    rows[submission.student] = data
                    if found is not None:
                        prints[submission.student] = found
                        if found.text == sources.get(submission.student):
                            sources[submission.student] = found.text  # one copy of the text kept, not two
                    # Every few seconds, not after each one: a rewrite costs O(rows) (45 ms at 1000).
                    # results.json is each student's record (a resumed batch reads those).
                    if time.monotonic() - written >= every:
                        started = time.monotonic()
                        write_grades_csv(out, rows, test_names)
                        written = time.monotonic()
                        every = max(GRADES_CSV_EVERY_S, GRADES_CSV_SPACING * (written - started))
                    bar.update(1)
                    bar.set_postfix_str(f"{submission.student}: {data['score']:g}")
            finally:
                graded.close()
                bar.close()
    write_grades_csv(out, rows, test_names, flag_copies(out, sources, prints))
    return rows


def _boilerplate() -> tuple[int, ...] | None:
    """The stub's fingerprints for the grading processes, or None (copy detection then says why, at the end)."""
    try:
        from armstrong.grading.release import library_sources
        from armstrong.grading.similarity import boilerplate_of

        return boilerplate_of(library_sources()[0])
    except Exception:
        return None


def flag_copies(out: Path, sources: dict[str, str], prints: dict[str, Any] | None = None) -> dict[str, str]:
    """Compare the batch (:mod:`armstrong.grading.similarity`): ``similarity.html``, and each row's cell.

    ``prints`` holds the fingerprints made while grading (student -> fingerprint); the
    others are made here.
    """
    from armstrong.grading.release import library_sources
    from armstrong.grading.similarity import write_report

    try:
        stub, library = library_sources()
        matches = write_report(out, sources, stub, library, prints)
    except Exception as exc:  # advisory only: a failure here must never cost the gradebook
        print(
            f"copy detection did not run ({type(exc).__name__}: {exc}); grades.csv has no similarity", file=sys.stderr
        )
        return {}
    flagged = sorted(sid for sid, match in matches.items() if match.flagged)
    if flagged:
        print(
            f"{plural(len(flagged), 'submission')} flagged for review as copies: {', '.join(flagged[:10])}"
            f"{' ...' if len(flagged) > 10 else ''} (see {out / 'similarity.html'}; a flag is not a grade)",
            file=sys.stderr,
        )
    return {sid: match.cell() for sid, match in matches.items()}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``armstrong grade`` options: :func:`grade_submissions`'s keyword arguments and their defaults."""
    defaults = grade_submissions.__kwdefaults__
    parser.add_argument("paths", nargs="*", metavar="PATH", help="utils.py files or folders holding one")
    parser.add_argument("--out", metavar="DIR", help="folder for grades.csv and per-student results")
    parser.add_argument(
        "--jobs",
        type=int,
        default=defaults["jobs"],
        help=f"submissions graded in parallel (default {defaults['jobs']})",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=defaults["timeout_s"],
        help=f"seconds per call (default {defaults['timeout_s']:g})",
    )
    parser.add_argument(
        "--submission-timeout",
        type=float,
        default=defaults["submission_timeout_s"],
        help=f"seconds per submission (default {defaults['submission_timeout_s']:g})",
    )
    parser.add_argument("--no-resume", action="store_true", help="regrade students already graded in DIR")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--isolation",
        choices=ISOLATIONS,
        default=defaults["isolation"],
        help="bwrap: bubblewrap namespaces, grading stops where they cannot run; container: an unprivileged uid, "
        "for a grader inside its own container (Gradescope); none: no OS isolation "
        f"(default {defaults['isolation']})",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``armstrong grade``."""
    if not args.paths or not args.out:
        raise ArmstrongError("give the submissions and --out DIR, e.g. `armstrong grade submissions/* --out grades/`")
    rows = grade_submissions(
        args.paths,
        args.out,
        jobs=args.jobs,
        timeout_s=args.timeout,
        submission_timeout_s=args.submission_timeout,
        resume=not args.no_resume,
        progress=not args.no_progress,
        isolation=args.isolation,
    )
    scores = [r["score"] for r in rows.values()]
    mean = sum(scores) / len(scores) if scores else 0.0
    csv_path = Path(args.out) / "grades.csv"
    print(f"graded {plural(len(rows), 'submission')} into {args.out} (mean score {mean:.1f}); see {csv_path}")
    failed = {
        s: r["extra_data"]["grader_error"] for s, r in rows.items() if r.get("extra_data", {}).get("grader_error")
    }
    if not failed:
        return 0
    named = "; ".join(f"{student}: {cause}" for student, cause in list(failed.items())[:5])
    print(
        f"armstrong grade: the grader failed on {plural(len(failed), 'submission')} (not the students' code): "
        f"{named}{' ...' if len(failed) > 5 else ''}. Those rows score 0, the cause in grades.csv's grader_error "
        "column; fix it and run the same command again to regrade only them",
        file=sys.stderr,
    )
    return 1
