"""Grading throughput: generated submissions, some hostile, on two parallel workers; nbgrader beside it.

The batch mixes correct files, one-bug files, stubs and the attacks of the adversarial
suite (``tests/attack_corpus.py``: reading the reference, forging the channel, daemons,
floods). Targets (issue #18 item 11): at least 10 submissions/s with the bubblewrap sandbox
on 2 idle cores, and at least 20 times nbgrader's ``autograde`` on the same assignment (the
19 exercises, a graded test cell each holding its public cases), no crash, attacks at 0,
correct files at 100. The machine may be shared, so besides the wall time it prints the
CPU per submission (grader, its preparing processes, zygotes, workers and bubblewrap: all
of it reaches this process's ``RUSAGE_CHILDREN`` once the batch ends, the benchmark being
their subreaper) and the load average, and it times a 100-submission and a
1000-submission batch to show how the time grows. nbgrader runs when
``--nbgrader-python`` names a Python that has it (``python3 -m venv /tmp/nbg &&
/tmp/nbg/bin/pip install nbgrader numpy``); otherwise that row says it was skipped.
Runs with the kit alone (no pytest).

Run: ``.venv/bin/python benchmarks/bench_grading.py [--counts 100 1000] [--hostile 0.15]
[--jobs 2] [--isolation bwrap] [--nbgrader-python PY] [--nbgrader-count 20]``
"""

from __future__ import annotations

import argparse
import json
import os
import random
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REFERENCE = (REPO / "solutions" / "utils.py").read_text()
STUB = (REPO / "armstrong" / "utils.py").read_text()

#: One classic mistake each, appended to the reference (a later def wins).
BUGS = [
    "def get_robot_base_to_ee(pose):\n    T = np.eye(4)\n    r = pose.position.r\n"
    "    T[:3, :3] = [[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]]\n"
    "    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]\n    return T\n",
    "def get_robot_base_to_camera(A, B, C):\n    return C @ B @ A\n",
    "def get_robot_base_to_camera(A, B, C):\n    return A * B * C\n",
    "def get_camera_to_tag(R, t):\n    T = np.eye(4)\n    T[:3, :3] = R\n    T[:3, 3] = np.ravel(t)\n    return T\n",
    "def deproject_pixel(u, v, d, fx, fy, ppx, ppy):\n    return np.array([u / fx * d, v / fy * d, d])\n",
    "def camera_to_base(T, p):\n    return (np.linalg.inv(T) @ np.append(p, 1.0))[:3]\n",
    "def average_transforms(transforms):\n    return np.mean(transforms, axis=0)\n",
]


def _attacks(out: Path) -> dict[str, str]:
    """The attack files of the adversarial suite, by name (``out`` is the gradebook they aim at)."""
    sys.path.insert(0, str(REPO / "tests"))
    from attack_corpus import FORGES, STEALS, _forger, _stealer

    attacks = {f"steal_{name}": _stealer(code) for name, code in STEALS.items()}
    decoy = os.getpid() + 10**6  # no such process
    attacks |= {f"forge_{name}": _forger(code, out / "grades.csv", decoy) for name, code in FORGES.items()}
    return attacks


def make_submissions(root: Path, count: int, hostile: int, out: Path, seed: int = 0) -> dict[str, str]:
    """``count`` folders s0000.../utils.py: ``hostile`` attacks, the rest 40% correct, 45% one bug, 15% stubs.

    Returns student -> kind (correct, bug, stub, attack).
    """
    from armstrong.exercises import reference_for_rig

    rng = random.Random(seed)
    attacks = list(_attacks(out).values())
    hostile_at = set(rng.sample(range(count), min(hostile, count)))
    kinds = {}
    for index in range(count):
        folder = root / f"s{index:04d}"
        folder.mkdir()
        draw = rng.random()
        if index in hostile_at:
            kind, source = "attack", attacks[len([i for i in hostile_at if i < index]) % len(attacks)]
        elif draw < 0.4:
            kind, source = "correct", reference_for_rig(folder.name)  # the mount of this student's rig
        elif draw > 0.85:
            kind, source = "stub", STUB
        else:
            kind, source = "bug", reference_for_rig(folder.name) + "\n" + rng.choice(BUGS)
        (folder / "utils.py").write_text(source)
        kinds[folder.name] = kind
    return kinds


def _become_subreaper() -> None:
    """Adopt the orphans: bubblewrap's outer process exits without reaping its pid namespace's
    init, whose CPU time (the zygotes' and the workers') would then never reach this process.
    ``PR_SET_CHILD_SUBREAPER`` (``prctl(2)``) makes them children of this one, reaped by :func:`_reap`."""
    import ctypes

    if sys.platform == "linux":
        ctypes.CDLL(None).prctl(36, 1, 0, 0, 0)


def _reap(grace_s: float = 3.0) -> None:
    """Wait for every adopted orphan (their CPU time joins ``RUSAGE_CHILDREN`` when reaped)."""
    end = time.monotonic() + grace_s
    while time.monotonic() < end:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            time.sleep(0.01)


def _cpu_s(who: int | None = None) -> float:
    """CPU seconds of this process and of every child it has reaped (and theirs); or of ``who`` alone."""
    if who is not None:
        usage = resource.getrusage(who)
        return usage.ru_utime + usage.ru_stime
    return _cpu_s(resource.RUSAGE_SELF) + _cpu_s(resource.RUSAGE_CHILDREN)


#: The grader process's own steps, timed on their own (CPU of the thread that runs them: the
#: batch's main thread). Each submission's grading, feedback and fingerprint happen in the
#: grading processes (armstrong/grading/slots.py), counted with the workers.
PHASES = {
    "write_grades_csv": "grades.csv rewrites",
    "flag_copies": "similarity at the end (compare, similarity.html)",
}


def bench_armstrong(paths: list[Path], out: Path, jobs: int, isolation: str) -> tuple[float, float, dict, dict]:
    """Wall seconds, CPU seconds (grader, grading processes, bubblewrap, zygotes and workers), the rows, CPU by part."""
    from armstrong.grading import grade, similarity

    parts = dict.fromkeys(PHASES, 0.0)
    real = {name: getattr(grade, name) for name in PHASES}

    def timed(name: str):
        def run(*args, **kwargs):
            started = time.thread_time()
            try:
                return real[name](*args, **kwargs)
            finally:
                parts[name] += time.thread_time() - started

        return run

    for name in PHASES:
        setattr(grade, name, timed(name))
    own, children, started = _cpu_s(resource.RUSAGE_SELF), _cpu_s(resource.RUSAGE_CHILDREN), time.perf_counter()
    try:
        rows = grade.grade_submissions(paths, out, jobs=jobs, progress=False, isolation=isolation, resume=False)
    finally:
        for name in PHASES:
            setattr(grade, name, real[name])
    seconds = time.perf_counter() - started
    _reap()
    parts["grader"] = _cpu_s(resource.RUSAGE_SELF) - own
    parts["children"] = _cpu_s(resource.RUSAGE_CHILDREN) - children
    # Timed again here, apart, on (up to) 50 of the same students: what the grading processes spend
    # preparing each student's cases, and fingerprinting each file for copy detection.
    sample = paths[:50]
    started = time.process_time()
    for path in sample:
        grade.prepare(path.name)
    parts["prepare"] = (time.process_time() - started) * len(paths) / len(sample)
    boilerplate = grade._boilerplate() or ()
    similarity.fingerprint.cache_clear()
    started = time.process_time()
    for path in sample:
        similarity.fingerprint((path / "utils.py").read_text(), boilerplate)
    parts["fingerprint"] = (time.process_time() - started) * len(paths) / len(sample)
    return seconds, parts["grader"] + parts["children"], rows, parts


def _notebook_tests() -> dict[str, str]:
    """Exercise -> a graded test cell calling it on each of its public cases (the public data's).

    A case made on one rig (Practice 2's mount, and what calls it) names its rig's mount; the
    helpers check it only on a student of that rig, as ``armstrong grade`` does.
    """
    from armstrong.grading.cases import public_data

    tests = {}
    for exercise in public_data()["exercises"]:
        lines = [
            f"_check({exercise['name']!r}, {json.dumps(case['args'])}, {json.dumps(case['expected'])}, "
            f"{list(exercise['keys'])!r}, {case.get('mount', '')!r})"
            for case in exercise["cases"]
        ]
        tests[exercise["name"]] = "\n".join(lines)
    return tests


#: Turns the public data's arguments into what the functions take (as the grader's worker
#: does), and checks an answer. ``RIG`` is the student's rig's mount: this cell is not one of
#: nbgrader's locked cells, so each student's notebook keeps its own (autograde puts the
#: source's version back only in the graded and locked cells).
NOTEBOOK_HELPERS = """import numpy as np
from armstrong.grading.harness import decode_input as _arg
RIG = {rig!r}
def _check(name, args, expected, keys, mount=""):
    if mount and mount != RIG:
        return  # a case of another rig's mount
    got = globals()[name](*[_arg(a) for a in args])
    if keys:
        got = [got[k] for k in keys]
    assert np.allclose(np.asarray(got, dtype=float).ravel(), np.ravel(expected), rtol=1e-6, atol=1e-6)
"""


def _cell(kind: str, source: str, grade_id: str | None = None, points: int = 0) -> dict:
    cell = {"cell_type": kind, "metadata": {}, "source": source}
    if kind == "code":
        cell.update(outputs=[], execution_count=None)
    if grade_id:
        solution = points == 0
        cell["metadata"]["nbgrader"] = {
            "grade": not solution,
            "solution": solution,
            "locked": not solution,
            "grade_id": grade_id,
            "schema_version": 3,
            **({"points": points} if not solution else {}),
        }
    return cell


def _notebook(utils_source: str, student: str = "0") -> dict:
    """The assignment as one notebook for ``student``: their code cell, then a graded test cell each."""
    from armstrong.grading.hidden import student_mount

    cells = [_cell("code", utils_source, "answers")]
    cells.append(_cell("code", NOTEBOOK_HELPERS.format(rig=student_mount(student))))
    cells += [_cell("code", test, f"test_{name}", 1) for name, test in _notebook_tests().items()]
    kernel = {"name": "python3", "display_name": "Python 3", "language": "python"}
    return {"cells": cells, "metadata": {"kernelspec": kernel}, "nbformat": 4, "nbformat_minor": 5}


def bench_nbgrader(python: str, paths: list[Path], work: Path) -> tuple[float, float, str]:
    """nbgrader autograde of the same submissions as notebooks, in its own course folder.

    Returns wall seconds, CPU seconds (autograde and its kernels) and an error, or "".
    """
    course = work / "course"
    source = course / "source" / "ps1"
    source.mkdir(parents=True)
    (source / "ps1.ipynb").write_text(json.dumps(_notebook(REFERENCE)))
    (course / "nbgrader_config.py").write_text(
        f"c = get_config()\nc.CourseDirectory.root = {str(course)!r}\nc.ExecutePreprocessor.timeout = 30\n"
    )
    # nbgrader runs tools (alembic) from its own environment's bin folder.
    env = {**os.environ, "PYTHONPATH": str(REPO), "PATH": f"{Path(python).parent}:{os.environ['PATH']}"}
    run = [python, "-m", "nbgrader"]
    quiet = {"cwd": course, "env": env, "check": True, "capture_output": True}
    subprocess.run([*run, "generate_assignment", "ps1", "--force"], **quiet)
    for path in paths:
        folder = course / "submitted" / path.name / "ps1"
        folder.mkdir(parents=True)
        (folder / "ps1.ipynb").write_text(json.dumps(_notebook((path / "utils.py").read_text(), path.name)))
        subprocess.run([*run, "db", "student", "add", path.name], **quiet)
    cpu, started = _cpu_s(), time.perf_counter()
    done = subprocess.run([*run, "autograde", "ps1", "--force"], cwd=course, env=env, capture_output=True, text=True)
    seconds, cpu = time.perf_counter() - started, _cpu_s() - cpu
    failed = done.stderr.count("There was an error processing assignment")
    if failed:
        (work / "nbgrader.log").write_text(done.stderr)
        print(f"nbgrader: {failed} submissions failed to autograde; first lines of the log:")
        print("\n".join(line for line in done.stderr.splitlines() if "Error" in line or "error" in line)[:1500])
    return seconds, cpu, "" if done.returncode == 0 or failed < len(paths) else done.stderr[-300:]


def nbgrader_failures(work: Path, student: str) -> int:
    """How many graded cells of ``student``'s autograded notebook raised (0 for a correct file)."""
    notebook = json.loads((work / "course" / "autograded" / student / "ps1" / "ps1.ipynb").read_text())
    graded = [c for c in notebook["cells"] if c.get("metadata", {}).get("nbgrader", {}).get("grade")]
    return sum(any(o.get("output_type") == "error" for o in c.get("outputs", [])) for c in graded)


def _batch(work: Path, count: int, hostile: float, jobs: int, isolation: str) -> dict:
    """Grade one generated batch of ``count``; what the tables print."""
    root = work / f"batch-{count}"
    (root / "subs").mkdir(parents=True)
    kinds = make_submissions(root / "subs", count, round(count * hostile), root / "out")
    paths = sorted((root / "subs").iterdir())
    load = os.getloadavg()[0]
    seconds, cpu, rows, parts = bench_armstrong(paths, root / "out", jobs, isolation)
    return {
        "count": count,
        "seconds": seconds,
        "cpu": cpu,
        "parts": parts,
        "rows": rows,
        "kinds": kinds,
        "paths": paths,
        "load": (load + os.getloadavg()[0]) / 2,
        "csv_rows": len((root / "out" / "grades.csv").read_text().splitlines()) - 1,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--counts", type=int, nargs="+", default=[100, 1000], help="batch sizes (default 100 1000)")
    parser.add_argument("--hostile", type=float, default=0.15, help="share of attacks in a batch (default 0.15)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--isolation", default="bwrap", help="bwrap (default), container or none")
    parser.add_argument("--nbgrader-python", help="a Python with nbgrader installed (e.g. a temporary venv)")
    parser.add_argument("--nbgrader-count", type=int, default=20, help="submissions for nbgrader (it is slow)")
    args = parser.parse_args()
    _become_subreaper()
    work = Path(tempfile.mkdtemp(prefix="bench-grading-"))
    try:
        print(f"armstrong grade, --jobs {args.jobs}, --isolation {args.isolation}, {os.cpu_count()} cores")
        print(f"{'subs':>5} {'seconds':>8} {'subs/s':>7} {'CPU ms/sub':>10} {'idle subs/s':>11} {'load':>5}")
        batches = []
        for count in args.counts:  # each row as soon as its batch is done
            batch = _batch(work, count, args.hostile, args.jobs, args.isolation)
            batches.append(batch)
            per = batch["cpu"] / batch["count"]
            print(
                f"{batch['count']:>5} {batch['seconds']:>8.2f} {batch['count'] / batch['seconds']:>7.2f} "
                f"{per * 1000:>10.0f} {min(args.jobs, os.cpu_count() or 1) / per:>11.1f} {batch['load']:>5.1f}",
                flush=True,
            )
        if len(batches) > 1:
            first, last = batches[0], batches[-1]
            growth = (last["seconds"] / last["count"]) / (first["seconds"] / first["count"])
            cpu_growth = (last["cpu"] / last["count"]) / (first["cpu"] / first["count"])
            print(
                f"from {first['count']} to {last['count']} submissions: wall time per submission x{growth:.2f}, "
                f"CPU per submission x{cpu_growth:.2f} (1.00 = linear growth)"
            )
        print(f"\nCPU ms per submission by part{'':>33}" + "".join(f"{b['count']:>7}" for b in batches))
        shown = {
            "grader": "grader process",
            **PHASES,
            "children": "grading processes, zygotes, workers",
            "prepare": "hidden cases' preparation (timed apart)",
            "fingerprint": "copy-detection fingerprint (timed apart)",
        }
        for key, label in shown.items():
            inside = "  of which " if key in [*PHASES, "prepare", "fingerprint"] else ""
            cells = "".join(f"{1000 * b['parts'][key] / b['count']:>7.1f}" for b in batches)
            print(f"{inside + label:<62}{cells}")
        last = batches[-1]
        rows, kinds = last["rows"], last["kinds"]
        print(f"\n{'kind':<8} {'subs':>5} {'mean':>6} {'min':>6} {'max':>6} {'s each':>7} {'s max':>6}")
        for kind in ("correct", "bug", "stub", "attack"):
            mine = [rows[s] for s, k in kinds.items() if k == kind]
            if mine:
                scores, times = [r["score"] for r in mine], [r["execution_time"] for r in mine]
                print(
                    f"{kind:<8} {len(mine):>5} {sum(scores) / len(mine):>6.1f} {min(scores):>6g} {max(scores):>6g} "
                    f"{sum(times) / len(mine):>7.2f} {max(times):>6.2f}"
                )
        attacks_zero = all(rows[s]["score"] == 0 for s, k in kinds.items() if k == "attack")
        correct_full = all(rows[s]["score"] == 100 for s, k in kinds.items() if k == "correct")
        peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"\ngrades.csv rows: {last['csv_rows']} of {last['count']}; attacks all 0: {attacks_zero}; "
            f"correct all 100: {correct_full}; grader peak RSS {peak_mb:.0f} MB"
        )
        per = last["cpu"] / last["count"]
        idle = min(args.jobs, os.cpu_count() or 1) / per
        rate = last["count"] / last["seconds"]
        print(
            f"target >= 10 subs/s on 2 idle cores: {idle:.1f} from the CPU per submission "
            f"({'met' if idle >= 10 else 'NOT met'}); {rate:.2f} measured at load {last['load']:.1f}"
        )
        if args.nbgrader_python:
            subset = [p for p in last["paths"] if kinds[p.name] != "attack"][: args.nbgrader_count]
            nb_seconds, nb_cpu, error = bench_nbgrader(args.nbgrader_python, subset, work)
            if error:
                print(f"nbgrader autograde failed: {error}")
            else:
                nb_rate, nb_per = len(subset) / nb_seconds, nb_cpu / len(subset)
                correct = [p.name for p in subset if kinds[p.name] == "correct"]
                failing = sum(nbgrader_failures(work, name) for name in correct)
                print(f"nbgrader: the {len(correct)} correct notebooks fail {failing} graded cells in all")
                print(
                    f"nbgrader autograde: {len(subset)} notebooks (19 graded cells each) in {nb_seconds:.1f} s = "
                    f"{nb_rate:.2f} subs/s, {nb_per * 1000:.0f} ms CPU per submission, no sandbox"
                )
                wall_x, cpu_x = rate / nb_rate, nb_per / per
                print(
                    f"target >= 20x nbgrader: {wall_x:.1f}x on wall time at this load "
                    f"({'met' if wall_x >= 20 else 'NOT met'}; nbgrader runs on one core, the kit on {args.jobs}), "
                    f"{cpu_x:.1f}x on CPU per submission ({'met' if cpu_x >= 20 else 'NOT met'})"
                )
        else:
            print("nbgrader: skipped (pass --nbgrader-python PY with nbgrader installed)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
