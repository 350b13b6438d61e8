"""The zygote (issue #18 item 11): one pre-imported interpreter per slot forks each worker, and
every child still has a scratch, a uid and limits of its own (the attack suites check the rest)."""

from __future__ import annotations

import os
import shutil
import signal

import pytest
from attack_corpus import call_once

from armstrong.grading.sandbox import Runtime, worker_uid

pytestmark = [
    pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap is not installed"),
    pytest.mark.skipif(os.geteuid() != 0, reason="the zygote runs where the grader is root"),
]

#: Leaves a file in its scratch and reports what it sees there, its uid, pid and capabilities.
PROBE = (
    "import os\n"
    "def probe():\n"
    "    seen = len(os.listdir('.'))\n"
    "    open('left-behind', 'w').write('x')\n"
    "    try:  # the audit hook refuses /proc\n"
    "        caps = [line.split()[1] for line in open('/proc/self/status') if line.startswith(('CapEff', 'CapPrm'))]\n"
    "    except PermissionError:\n"
    "        caps = ['-1']\n"
    "    return {'seen': float(seen), 'uid': float(os.getuid()), 'pid': float(os.getpid()),\n"
    "            'caps': float(sum(int(c, 16) for c in caps))}\n"
)


def _probe(runtime: Runtime, audit_hook: bool = False) -> dict[str, float]:
    value = call_once(PROBE, "probe", runtime, audit_hook=audit_hook)
    return dict(zip(value["keys"], value["data"], strict=True))


def test_each_child_has_a_fresh_scratch_and_the_slot_s_uid():
    with Runtime() as runtime:
        first, second = _probe(runtime), _probe(runtime, audit_hook=True)
        assert len(runtime._zygotes) == 1  # both forked by slot 0's zygote
    assert first["seen"] == second["seen"] == 0  # the first one's file went with its tmpfs
    assert first["uid"] == second["uid"] == worker_uid(0)
    assert first["caps"] == 0  # the zygote's CAP_KILL, CAP_SYS_ADMIN... went with the uid switch
    assert first["pid"] != second["pid"]


def test_a_dead_zygote_is_replaced():
    with Runtime() as runtime:
        _probe(runtime)
        zygote = runtime._zygotes[0]
        os.killpg(zygote.process.pid, signal.SIGKILL)
        zygote.process.wait()
        assert _probe(runtime)["seen"] == 0
        assert runtime._zygotes[0] is not zygote


def test_the_zygotes_end_with_the_runtime():
    with Runtime() as runtime:
        _probe(runtime)
        process = runtime._zygotes[0].process
    assert process.poll() is not None


def test_students_graded_in_processes_grade_as_in_threads(tmp_path, monkeypatch):
    """A batch of at least IN_PROCESSES_FROM is graded in processes of their own (one per slot), alike."""
    from armstrong.exercises import reference_for_rig
    from armstrong.grading import grade

    for index in range(grade.IN_PROCESSES_FROM):
        reference = reference_for_rig(f"s{index}")  # the reference as student s<index> writes it (their mount)
        wrong = reference + "\ndef get_robot_base_to_camera(A, B, C):\n    return C @ B @ A\n"
        (tmp_path / "subs" / f"s{index}").mkdir(parents=True)
        (tmp_path / "subs" / f"s{index}" / "utils.py").write_text(wrong if index % 2 else reference)
    pooled = grade.grade_submissions([tmp_path / "subs"], tmp_path / "pooled", progress=False)
    monkeypatch.setattr(grade, "IN_PROCESSES_FROM", 10**6)
    threaded = grade.grade_submissions([tmp_path / "subs"], tmp_path / "threaded", progress=False)
    assert {s: r["score"] for s, r in pooled.items()} == {s: r["score"] for s, r in threaded.items()}
    assert {r["score"] for r in pooled.values()} == {100, pooled["s1"]["score"]} and pooled["s1"]["score"] < 100
