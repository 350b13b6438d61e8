"""The gradebook ``armstrong grade`` writes: ``grades.csv``, and per student ``results.json`` and ``feedback.md``.

A student's ``results.json`` is written last (its presence marks the student done), each file
atomically; a later run keeps a row whose file, grader and isolation are unchanged
(:func:`previous`). Every cell of ``grades.csv`` is spreadsheet-safe
(:func:`~armstrong.grading.students.spreadsheet_cell`).
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

from armstrong.grading.runner import SubmissionResult
from armstrong.grading.students import spreadsheet_cell


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` through a temporary file beside it: never half a file."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def previous(out_dir: Path, folder: str, student: str, sha: str, isolation: str) -> dict[str, Any] | None:
    """The results.json an earlier run wrote in ``out_dir/folder`` for this very file, student and isolation, if any.

    A row the grader failed on is never kept: the next run regrades it.
    """
    try:
        data = json.loads((out_dir / folder / "results.json").read_text(encoding="utf-8"))
        extra = data.get("extra_data", {})
        same = [extra.get("source_sha256"), extra.get("isolation"), extra.get("student")]
    except (OSError, ValueError, AttributeError):
        return None
    if same != [sha, isolation, student] or extra.get("grader_error"):
        return None
    return data


def write_grades_csv(
    out_dir: Path, rows: dict[str, dict[str, Any]], test_names: list[str], similarity: dict[str, str] | None = None
) -> Path:
    """Write ``grades.csv`` (atomically) from ``student -> results.json`` data.

    ``similarity`` (student -> :meth:`~armstrong.grading.similarity.Match.cell`) fills the
    last column once the batch is compared; empty until then.

    Examples
    --------
    >>> import tempfile
    >>> row = {"score": 2.0, "tests": [{"name": "t", "score": 2.0, "max_score": 4.0}], "extra_data": {}}
    >>> path = write_grades_csv(Path(tempfile.mkdtemp()), {"=1+1": row}, ["t"])
    >>> path.read_text().splitlines()[1]
    "'=1+1,2,4,2,,,"
    """
    similarity = similarity or {}
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["student", "score", "max_score", *test_names, "isolation", "grader_error", "similarity"])
    for student in sorted(rows):
        data = rows[student]
        scores = {t["name"]: t["score"] for t in data["tests"]}
        max_score = round(sum(t["max_score"] for t in data["tests"]), 2)
        per_test = [f"{scores.get(n, 0):g}" for n in test_names]
        isolation = data.get("extra_data", {}).get("isolation", "")
        failed = data.get("extra_data", {}).get("grader_error", "")
        cells = [student, f"{data['score']:g}", f"{max_score:g}", *per_test, isolation, failed]
        cells.append(similarity.get(student, ""))
        writer.writerow([spreadsheet_cell(cell) for cell in cells])  # no cell runs as a formula
    path = out_dir / "grades.csv"
    write_atomic(path, buffer.getvalue())
    return path


def save_result(out_dir: Path, result: SubmissionResult, folder: str = "") -> dict[str, Any]:
    """Write feedback.md, then results.json (its presence marks the student done), in ``out_dir/folder``.

    ``folder`` defaults to the student's id (see :class:`~armstrong.grading.grade.Submission`).
    Returns the results.json data.
    """
    folder_path = out_dir / (folder or result.student)
    folder_path.mkdir(parents=True, exist_ok=True)
    write_atomic(folder_path / "feedback.md", result.feedback_markdown())
    data = result.to_gradescope()
    write_atomic(folder_path / "results.json", json.dumps(data))  # no indent: json's C encoder
    return data
