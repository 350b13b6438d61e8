"""Build the student bundle: stubs, notebooks without outputs, public checks as data; no answers.

The stub utils.py in the bundle is generated from the reference (solutions/utils.py):
its signatures and docstrings, with the student-facing header and TODO lines of the
committed armstrong/utils.py, so the two never drift. The public checks go in as data
(armstrong/grading/public_checks.json: inputs, expected values, each classic mistake's
values), written now from the exercise records and the reference. The bundle leaves out
solutions/, the records, the hidden tests and the instructors' grading code. Before the
command says it is done it fails if any of them is there, if a bundled module imports one,
if a line of the reference's function bodies appears anywhere, or if the bundle's own
checks do not pass the reference and fail the stubs using the bundle alone, or if a
bundled function or constant computes an assessed exercise's answer on its hidden cases
(armstrong/grading/leaks.py). The import rule graded code follows is recorded from the
shipped stub (armstrong/grading/graded_imports.json). The lab's rig file (its tag mount,
docs/rig-file.md), when one is set, goes in as the bundle's rig.json, so that the students'
simulated and real rigs and their checks use the lab's mount.

Examples:
  armstrong release --out dist/student-kit
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import posixpath
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from armstrong.errors import ArmstrongError
from armstrong.exercises import PACKAGE_DIR, PUBLIC_CHECKS
from armstrong.grading.allowlist import RECORDED_PATH, recorded_text
from armstrong.grading.leaks import find_leaks
from armstrong.grading.publish import public_data
from armstrong.markers.tag import rig_facts, rig_file

REPO = Path(__file__).resolve().parents[2]
#: Top-level files and folders copied into the bundle (when present).
INCLUDE = (
    "armstrong",
    "notebooks",
    "README.md",
    "LICENSE",
    "pyproject.toml",
    "environment.yml",
    "scripts",
    "docs",
    "binder",
)
#: What is never shipped: instructor-only modules, docs and caches.
EXCLUDE = {
    "armstrong/grading/grade.py",
    "armstrong/grading/gradebook.py",
    "armstrong/grading/slots.py",
    "armstrong/grading/hidden.py",
    "armstrong/grading/publish.py",
    "armstrong/grading/gradescope.py",
    "armstrong/grading/release.py",
    "armstrong/grading/leaks.py",
    "armstrong/grading/similarity.py",
    "armstrong/teaching/site.py",  # builds the site with the reference solutions: an instructor's tool
    "docs/grading.md",
    "docs/adding-an-exercise.md",
    "docs/student-readme.md",  # becomes the bundle's README.md
}
#: The bundle's README: written for students, in place of the instructors' README.
STUDENT_README = "docs/student-readme.md"
#: A Markdown link or image: ``[text](target)`` / ``![alt](target)``.
MARKDOWN_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")
#: Instructor-only folders (everything under them stays out).
EXCLUDE_DIRS = ("armstrong/grading/records/", "solutions/")
#: Modules no bundled module may import at its top level: they hold or compute answers.
INSTRUCTOR_MODULES = (
    "solutions",
    "armstrong.grading.records",
    "armstrong.grading.hidden",
    "armstrong.grading.publish",
    "armstrong.grading.oracle",
    "armstrong.grading.grade",
    "armstrong.grading.leaks",
)
EXCLUDE_NAMES = {"__pycache__", ".ipynb_checkpoints", ".pytest_cache"}
#: Files allowed to share reference lines, and why. The simulator must know the tag mount it
#: simulates, and ``armstrong.sim.truth()["T_ee_tag"]`` returns it anyway; nothing else may.
ALLOWED_SHARED = {
    "armstrong/markers/tag.py": (
        "the physical mount T_EE_TAG, which the simulator renders, is Practice 2's answer by nature"
    ),
}

PUBLIC_TESTS = '''"""The public checks of your exercises (run: pytest tests/). The graders use other inputs."""

import pytest

from armstrong.exercises import EXERCISES
from armstrong.grading.check import notebook_check


@pytest.mark.parametrize("name", list(EXERCISES))
def test_exercise(name):
    notebook_check(name)
'''


def _functions(source: str) -> dict[str, ast.FunctionDef]:
    return {node.name: node for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)}


def _signature(node: ast.FunctionDef) -> str:
    return f"{node.name}({ast.unparse(node.args)})"


def stub_drift(stub_source: str, reference_source: str) -> list[str]:
    """How the stubs differ from the reference: names, signatures, docstrings, non-stub bodies.

    Examples
    --------
    >>> stub_drift("def f(a):\\n    'Doc.'\\n    raise NotImplementedError", "def f(a, b):\\n    'Doc.'\\n    return a")
    ['f: signature f(a) differs from the reference f(a, b)']
    """
    stubs, reference = _functions(stub_source), _functions(reference_source)
    problems = [f"{name}: missing from the stubs" for name in reference if name not in stubs]
    problems += [f"{name}: not in the reference" for name in stubs if name not in reference]
    for name in [n for n in reference if n in stubs]:
        stub, ref = stubs[name], reference[name]
        if _signature(stub) != _signature(ref):
            problems.append(f"{name}: signature {_signature(stub)} differs from the reference {_signature(ref)}")
        if ast.get_docstring(stub) != ast.get_docstring(ref):
            problems.append(f"{name}: docstring differs from the reference's")
        body = stub.body[1:] if ast.get_docstring(stub) is not None else stub.body
        raises = len(body) == 1 and isinstance(body[0], ast.Raise) and "NotImplementedError" in ast.unparse(body[0])
        if not raises:
            problems.append(f"{name}: the stub's body must be only `raise NotImplementedError(...)`")
    return problems


def generate_stubs(reference_source: str, stub_source: str) -> str:
    """The stub file: the reference's signatures and docstrings, the stub file's header and TODOs.

    Parameters
    ----------
    reference_source : str
        solutions/utils.py.
    stub_source : str
        The committed armstrong/utils.py: its text before the first function (the
        student-facing module docstring and imports) and each function's ``raise`` line
        are kept; a function new in the reference gets a generic TODO.
    """
    reference_lines = reference_source.splitlines()
    stub_lines = stub_source.splitlines()
    stubs = _functions(stub_source)
    first = min((n.lineno for n in stubs.values()), default=len(stub_lines) + 1)
    header = "\n".join(stub_lines[: first - 1]).rstrip() + "\n"
    parts = [header]
    for name, node in _functions(reference_source).items():
        docstring_node = node.body[0] if ast.get_docstring(node) is not None else None
        end = docstring_node.end_lineno if docstring_node else node.body[0].lineno - 1
        text = "\n".join(reference_lines[node.lineno - 1 : end])
        if name in stubs and isinstance(stubs[name].body[-1], ast.Raise):
            raise_line = stub_lines[stubs[name].body[-1].lineno - 1].strip()
        else:
            raise_line = f'raise NotImplementedError("TODO: implement {name} (see its docstring)")'
        parts.append(f"\n\n{text}\n    {raise_line}\n")
    return "".join(parts)


def solution_lines(reference_source: str, min_length: int = 12) -> list[str]:
    """The reference's function-body lines (no docstrings), stripped, that are long enough to tell.

    These must appear nowhere in the bundle.
    """
    lines = reference_source.splitlines()
    found = []
    for node in _functions(reference_source).values():
        body = node.body[1:] if ast.get_docstring(node) is not None else node.body
        for statement in body:
            for line in lines[statement.lineno - 1 : statement.end_lineno]:
                text = line.strip()
                if len(text) >= min_length and text not in found and not _generic(text):
                    found.append(text)
    return found


def _generic(line: str) -> bool:
    """A line that tells nothing about a solution: an identity row, ``T = np.eye(4)``, a ``return``.

    Examples
    --------
    >>> _generic("[0.0, 0.0, 0.0, 1.0],"), _generic("T_mean = np.eye(4)"), _generic("return T_mean")
    (True, True, True)
    >>> _generic("T[:3, 3] = -R_t @ t")
    False
    """
    if re.fullmatch(r"\w+ = np\.eye\([34]\)|return \w+", line):
        return True
    try:
        row = ast.literal_eval(line.rstrip(","))
    except (ValueError, SyntaxError):
        return False
    identity_rows = ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1])
    return isinstance(row, list) and row in identity_rows


def find_solution_text(bundle: Path, reference_source: str) -> list[str]:
    """``"path: line"`` for every reference body line found in a text file of ``bundle``."""
    needles = solution_lines(reference_source)
    hits = []
    for path in sorted(bundle.rglob("*")):
        if not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        stripped = {line.strip() for line in text.splitlines()}
        # Notebooks keep code lines inside JSON strings: look at their source too.
        if path.suffix == ".ipynb":
            try:
                cells = json.loads(text).get("cells", [])
                stripped |= {line.strip() for c in cells for line in "".join(c.get("source", [])).splitlines()}
            except ValueError:
                pass
        hits += [f"{path.relative_to(bundle)}: {needle}" for needle in needles if needle in stripped]
    return hits


def clear_notebook(source: str, markdown: Callable[[str], str] | None = None) -> str:
    """A notebook's JSON with every code cell's outputs and execution counts cleared.

    ``markdown``, if given, rewrites each Markdown cell's text (the release drops dead links with it).
    """
    notebook = json.loads(source)
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
        elif cell.get("cell_type") == "markdown" and markdown is not None:
            text = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
            cell["source"] = markdown(text)
    return json.dumps(notebook, indent=1, ensure_ascii=False) + "\n"


def drop_dead_links(markdown: str, folder: str, shipped: Callable[[str], bool]) -> str:
    """``markdown`` with every relative link to a file the bundle does not ship turned into its text.

    ``folder`` is where the Markdown lives, relative to the bundle's top (``""`` for the top);
    web links, anchors and links to shipped files stay as they are.

    Examples
    --------
    >>> shipped = {"docs/simulator.md"}.__contains__
    >>> drop_dead_links("See [grading](grading.md#isolation), [sim](simulator.md), [web](https://x.org).",
    ...                 "docs", shipped)
    'See grading, [sim](simulator.md), [web](https://x.org).'
    """

    def replace(match: re.Match[str]) -> str:
        bang, text, target = match.groups()
        if re.match(r"[a-z][a-z0-9+.-]*:|#", target):
            return match.group(0)
        path = posixpath.normpath(posixpath.join(folder, target.split("#", 1)[0]))
        return match.group(0) if shipped(path) else ("" if bang else text)

    return MARKDOWN_LINK.sub(replace, markdown)


def _shipped(relative: str) -> bool:
    parts = Path(relative).parts
    return (
        relative not in EXCLUDE
        and not relative.startswith(EXCLUDE_DIRS)
        and not any(p in EXCLUDE_NAMES or p.startswith(".") for p in parts)
    )


#: Bundled packages that compute no exercise: the checks' engine and the notebooks' figures.
NO_ANSWERS = ("armstrong/grading/", "armstrong/teaching/")


def library_sources(repo: str | os.PathLike[str] = REPO) -> tuple[str, dict[str, str]]:
    """The stub the bundle ships, and each library module it ships (``path -> text``), for copy detection.

    Left out: the packages of :data:`NO_ANSWERS`, which hold no code a student could paste
    for an answer.

    Examples
    --------
    >>> stub, library = library_sources()
    >>> "raise NotImplementedError" in stub, "armstrong/methods/axxb.py" in library, "armstrong/utils.py" in library
    (True, True, False)
    """
    repo = Path(repo)
    stub = generate_stubs(
        (repo / "solutions" / "utils.py").read_text(encoding="utf-8"),
        (repo / "armstrong" / "utils.py").read_text(encoding="utf-8"),
    )
    library = {}
    for path in sorted((repo / "armstrong").rglob("*.py")):
        relative = path.relative_to(repo).as_posix()
        if _shipped(relative) and relative != "armstrong/utils.py" and not relative.startswith(NO_ANSWERS):
            library[relative] = path.read_text(encoding="utf-8")
    return stub, library


def instructor_imports(bundle: Path) -> list[str]:
    """``"path: module"`` for every top-level import of an instructor-only module in the bundle.

    (An import inside a function, reached only where the records exist, is allowed: the
    bundle's own checks are run to prove it is never reached there.)

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "peek.py").write_text("from solutions.utils import compose\\n")
    >>> instructor_imports(folder)
    ['peek.py: solutions.utils']
    """
    found = []
    for path in sorted(bundle.rglob("*.py")):
        try:
            tree = ast.parse(path.read_text(encoding="utf-8"))
        except (SyntaxError, UnicodeDecodeError):
            continue
        for node in tree.body:
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            found += [
                f"{path.relative_to(bundle)}: {name}"
                for name in names
                if any(name == m or name.startswith(m + ".") for m in INSTRUCTOR_MODULES)
            ]
    return found


#: Run in the bundle (only the bundle on the path): the public checks of one file, and which
#: instructor-only modules got imported while they ran.
_PROBE = """
import json, sys
from armstrong.exercises import EXERCISES
from armstrong.grading.check import CheckFailed, notebook_check
passed = []
for name in EXERCISES:
    try:
        notebook_check(name, utils=sys.argv[1])
        passed.append(name)
    except CheckFailed:
        pass
print(json.dumps({"exercises": list(EXERCISES), "passed": passed, "modules": sorted(sys.modules)}))
"""


def probe_checks(bundle: Path, utils: Path) -> dict[str, Any]:
    """Run the bundle's public checks on ``utils`` with only the bundle (and NumPy) importable."""
    env = {key: value for key, value in os.environ.items() if not key.startswith(("ARMSTRONG_", "PYTHON"))}
    env.update(PYTHONPATH=str(bundle), PYTHONDONTWRITEBYTECODE="1")  # leave no caches in the bundle
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, str(utils)], cwd=bundle, env=env, capture_output=True, text=True, timeout=300
    )
    if done.returncode != 0:
        raise ArmstrongError(f"the bundle's checks do not run on their own: {done.stderr.strip()[-500:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


#: Why the bundle's checks may fail the reference on an exercise, and what to edit.
_FAILED_REFERENCE = {
    "get_gripper_to_tag": (
        " (the rig file's mount is not the one solutions/utils.py's get_gripper_to_tag returns: write the lab's "
        "mount there, as its students will, see docs/rig-file.md)"
    ),
}


def audit_bundle(bundle: Path, reference_source: str) -> list[str]:
    """Everything that makes ``bundle`` unfit to ship (empty when it is fine)."""
    problems = [
        f"{hit} (a reference line)"
        for hit in find_solution_text(bundle, reference_source)
        if hit.split(": ")[0] not in ALLOWED_SHARED
    ]
    shipped = [p.relative_to(bundle).as_posix() for p in bundle.rglob("*") if p.is_file()]
    problems += [f"{name} is instructor-only" for name in shipped if not _shipped(name)]
    problems += [f"{hit} is imported" for hit in instructor_imports(bundle)]
    if problems:
        return problems
    with tempfile.TemporaryDirectory() as scratch:
        solved = Path(scratch) / "utils.py"
        solved.write_text(reference_source, encoding="utf-8")
        good = probe_checks(bundle, solved)
    stub = probe_checks(bundle, bundle / "armstrong" / "utils.py")
    stubs = _functions((bundle / "armstrong" / "utils.py").read_text(encoding="utf-8"))
    problems += [f"{name} has no public checks in the bundle" for name in stubs if name not in good["exercises"]]
    problems += [
        f"the bundle's checks fail the reference on {name}" + _FAILED_REFERENCE.get(name, "")
        for name in good["exercises"]
        if name not in good["passed"]
    ]
    problems += [f"the bundle's checks pass the stub of {name}" for name in stub["passed"]]
    problems += [
        f"the bundle's checks imported {m}"
        for m in good["modules"]
        if any(m == i or m.startswith(i + ".") for i in INSTRUCTOR_MODULES)
    ]
    return problems + find_leaks(bundle)  # no library function computes an assessed answer


#: The bundle's pytest settings: its public checks only (the kit's own doctests use the
#: reference solutions, which the bundle does not have).
STUDENT_PYTEST = """[tool.pytest.ini_options]
testpaths = ["tests"]
addopts = "-p no:cacheprovider"
"""


def student_pyproject(text: str) -> str:
    """``pyproject.toml`` for the bundle: the same, but pytest runs only the public checks.

    Examples
    --------
    >>> print(student_pyproject('[project]\\nname = "x"\\n\\n[tool.pytest.ini_options]\\naddopts = "-q"\\n'))
    [project]
    name = "x"
    <BLANKLINE>
    [tool.pytest.ini_options]
    testpaths = ["tests"]
    addopts = "-p no:cacheprovider"
    <BLANKLINE>
    """
    section = re.compile(r"^\[tool\.pytest\.ini_options\]\n(?:(?!^\[).*\n?)*", flags=re.M)
    if not section.search(text):
        return text.rstrip("\n") + "\n\n" + STUDENT_PYTEST
    return section.sub(lambda _: STUDENT_PYTEST, text, count=1)


def lab_rig_text() -> str | None:
    """The lab's rig file as the bundle ships it (its text, checked), or None when the lab has none.

    It is the rig file the kit reads now (:func:`armstrong.markers.tag.rig_file`), so the bundle's
    rig and its public checks (computed from the same file) agree.

    Raises
    ------
    ArmstrongError
        If the rig file is set but unreadable or invalid: fix it before releasing.

    Examples
    --------
    >>> lab_rig_text() is None   # this checkout has no rig file: the bundle ships none
    True
    """
    rig_facts()  # an invalid file, or ARMSTRONG_RIG_FILE naming a missing one, is refused with the kit's message
    path = rig_file()
    return path.read_text(encoding="utf-8") if path.is_file() else None


def build_bundle(out_dir: str | os.PathLike[str], *, repo: str | os.PathLike[str] = REPO) -> Path:
    """Write the student bundle into ``out_dir`` (emptied first if it is an old bundle).

    The lab's rig file, when one is set (:func:`lab_rig_text`), becomes the bundle's ``rig.json``.

    Raises
    ------
    ArmstrongError
        If the committed stubs drifted from the reference, if the lab's rig file is invalid, or
        if a reference line is found anywhere in the bundle (nothing is left half-written: the
        folder is removed).
    """
    repo = Path(repo)
    rig = lab_rig_text()
    reference = (repo / "solutions" / "utils.py").read_text(encoding="utf-8")
    stubs = (repo / "armstrong" / "utils.py").read_text(encoding="utf-8")
    generated = generate_stubs(reference, stubs)
    drift = stub_drift(generated, reference)
    if drift:
        raise ArmstrongError("the stubs cannot be generated from the reference: " + "; ".join(drift))
    out = Path(out_dir).resolve()
    if out == repo.resolve() or repo.resolve().is_relative_to(out):
        raise ArmstrongError(f"--out {out} would overwrite the kit itself; choose a new folder")
    if out.exists():
        if any(out.iterdir()) and not (out / "armstrong" / "utils.py").is_file():
            raise ArmstrongError(f"{out} exists and is not an earlier bundle; choose a new or empty folder")
        shutil.rmtree(out)
    out.mkdir(parents=True)

    def shipped(relative: str) -> bool:
        return _shipped(relative) and (repo / relative).exists()

    try:
        for name in INCLUDE:
            source = repo / name
            files = [source] if source.is_file() else sorted(p for p in source.rglob("*") if p.is_file())
            for path in files:
                relative = path.relative_to(repo).as_posix()
                if not _shipped(relative):
                    continue
                target = out / relative
                target.parent.mkdir(parents=True, exist_ok=True)
                folder = posixpath.dirname(relative)
                if relative == "armstrong/utils.py":
                    target.write_text(generated, encoding="utf-8")
                elif relative == "README.md":
                    readme = (repo / STUDENT_README).read_text(encoding="utf-8")
                    target.write_text(drop_dead_links(readme, "", shipped), encoding="utf-8")
                elif path.suffix == ".md":
                    target.write_text(drop_dead_links(path.read_text(encoding="utf-8"), folder, shipped), "utf-8")
                elif relative == "pyproject.toml":
                    target.write_text(student_pyproject(path.read_text(encoding="utf-8")), encoding="utf-8")
                elif path.suffix == ".ipynb":
                    notebook = clear_notebook(
                        path.read_text(encoding="utf-8"), lambda md, folder=folder: drop_dead_links(md, folder, shipped)
                    )
                    target.write_text(notebook, encoding="utf-8")
                else:
                    shutil.copy2(path, target)
        if rig is not None:
            (out / "rig.json").write_text(rig, encoding="utf-8")
        (out / "tests").mkdir(exist_ok=True)
        (out / "tests" / "test_exercises.py").write_text(PUBLIC_TESTS, encoding="utf-8")
        data = public_data()
        (out / PUBLIC_CHECKS.relative_to(PACKAGE_DIR.parent)).write_text(json.dumps(data), encoding="utf-8")
        # The import rule, from the stub shipped here: the student's edited copy never decides it.
        (out / RECORDED_PATH).write_text(recorded_text(out / "armstrong" / "utils.py"), encoding="utf-8")
        problems = audit_bundle(out, reference)
        if problems:
            raise ArmstrongError("the bundle is not fit to ship, nothing released: " + "; ".join(problems[:5]))
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``armstrong release`` options."""
    parser.add_argument("--out", required=True, metavar="DIR", help="folder to write the bundle into")


def run(args: argparse.Namespace) -> int:
    """Run ``armstrong release``."""
    out = build_bundle(args.out)
    count = sum(1 for p in out.rglob("*") if p.is_file())
    rig = "the lab's rig file as rig.json" if (out / "rig.json").is_file() else "no rig file: the slides' mount"
    print(f"wrote the student bundle to {out} ({count} files; no solutions, no hidden tests; {rig})")
    return 0
