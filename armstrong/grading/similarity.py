"""Flag copies for review: every submission against every other and against the kit (instructors only).

The fingerprints are `copydetect <https://github.com/blingenf/copydetect>`_'s (tokens through
Pygments, names and literals normalised, k-grams winnowed: Schleimer, Wilkerson and Aiken,
"Winnowing", SIGMOD 2003, the method of Stanford's MOSS). The shipped stub is boilerplate: its
docstrings and signatures match in every file and count for nothing. The kit's own library,
as the student bundle ships it, is one more document to compare with, so that "the stub with
kit code pasted in" is found as well as two students' shared file.

A submission's **score** is the share of its own (non-boilerplate) code found in the other
document; its row names the closest document (a classmate, or the kit file holding most of
the match). At :data:`FLAG_AT` or more the row is flagged in ``similarity.html``: a flag is
for the instructor to read the two files side by side, never a grade.
"""

from __future__ import annotations

import ast
import collections
import functools
import hashlib
import html
import io
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import copydetect
import numpy as np
from copydetect import CodeFingerprint
from copydetect.utils import filter_code, get_copied_slices, get_token_coverage, hashed_kgrams, highlight_overlap

from armstrong.grading.source import parse

#: copydetect's defaults: k-grams of 25 tokens, every 25-token match guaranteed to be found.
NOISE_TOKENS, GUARANTEE_TOKENS = 25, 30
#: From this share of a submission found elsewhere, the pair is flagged for review.
FLAG_AT = 0.5
#: Shortest string literal searched for code (shorter ones cannot carry a pasted function).
MIN_HIDDEN_CHARS = 40
#: Documents compared in full with each submission: those sharing the most fingerprints with it.
CANDIDATES = 3
#: The document that stands for the kit's library (every bundled module, one after another).
KIT = "kit library"


@dataclass(frozen=True)
class Match:
    """A submission's closest document: ``other`` (a student id, or a kit file), the share, flagged or not."""

    student: str
    other: str
    score: float
    slices: tuple[np.ndarray, np.ndarray] = (np.zeros((2, 0), int), np.zeros((2, 0), int))

    @property
    def flagged(self) -> bool:
        return self.score >= FLAG_AT

    def cell(self) -> str:
        """The ``similarity`` cell of ``grades.csv``: ``"bob 0.97"``, with ``REVIEW`` when flagged.

        Examples
        --------
        >>> Match("alice", "bob", 0.971).cell(), Match("alice", "bob", 0.2).cell()
        ('REVIEW bob 0.97', 'bob 0.20')
        """
        return ("REVIEW " if self.flagged else "") + f"{self.other} {self.score:.2f}"


def unfold(text: str) -> str:
    r"""``text`` with the code hidden in its string literals appended (code pasted as text for ``exec``).

    copydetect reads a string literal as one token, so kit code pasted into a string and run
    with ``exec`` would match nothing; a literal that parses as Python with a statement other
    than a bare expression is appended as code. (Encoded text, base64 and the like, is not undone.)

    Examples
    --------
    >>> unfold('K = "def f(a, b):\\n    return a @ b + a @ a - b\\n"\nexec(K)').endswith("return a @ b + a @ a - b\n")
    True
    >>> unfold("x = 'a sentence in a string literal, and no code in it'")
    "x = 'a sentence in a string literal, and no code in it'"
    """
    try:
        tree = parse(text)  # the import check's tree (one parse per file)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return text
    hidden = [literal for literal in _long_strings(tree) if _is_code(literal)]
    return "\n".join([text, *hidden])


def _long_strings(tree: ast.AST) -> list[str]:
    """The string constants of at least :data:`MIN_HIDDEN_CHARS` in ``tree``, in ``ast.walk``'s order.

    ``ast.walk``'s breadth-first order, without its two generators a node (a third of its cost).
    """
    found, pending, AST, Constant = [], collections.deque([tree]), ast.AST, ast.Constant
    while pending:
        node = pending.popleft()
        if type(node) is Constant:  # no node below a constant
            if isinstance(node.value, str) and len(node.value) >= MIN_HIDDEN_CHARS:
                found.append(node.value)
            continue
        for name in node._fields:
            child = getattr(node, name, None)
            if isinstance(child, AST):
                pending.append(child)
            elif type(child) is list:
                pending.extend(item for item in child if isinstance(item, AST))
    return found


@functools.lru_cache(maxsize=1024)
def _is_code(literal: str) -> bool:
    """Whether a string literal parses as Python with a statement other than a bare expression.

    Cached: the stub's docstrings are in every file (each tried once per process, not per file).
    """
    try:
        inner = ast.parse(literal)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return False
    return any(not isinstance(statement, ast.Expr) for statement in inner.body)


def _fingerprint(name: str, text: str, boilerplate: list[int] | None = None) -> CodeFingerprint:
    return CodeFingerprint(
        name,
        NOISE_TOKENS,
        GUARANTEE_TOKENS - NOISE_TOKENS + 1,
        boilerplate=boilerplate,
        fp=io.StringIO(text),
        language="python",
    )


def boilerplate_of(stub: str) -> tuple[int, ...]:
    """The stub's fingerprints: boilerplate, matched in every file and counted for nothing."""
    return tuple(sorted(int(h) for h in _fingerprint("stub.py", stub).hashes)) if stub else ()


@dataclass(frozen=True)
class Fingerprint:
    """One document's copydetect fingerprint, compact: what a grading process sends the grader.

    ``text`` is the document as compared (:func:`unfold`); ``hashes[i]`` is the fingerprint (a
    hash) of the k-gram at ``positions[i]`` in ``filtered``, in copydetect's order (its
    ``hash_idx``, flattened: :attr:`where`). As arrays, not copydetect's dict of NumPy scalars,
    it pickles in a fraction of a millisecond and holds under half the memory (81 kB against
    184 for a whole ``utils.py``; a batch keeps every submission's to its end). The hashes are
    Python's ``hash()`` of the k-grams, salted per interpreter: a fingerprint compares only
    with those of the same process or of one forked from it (:mod:`armstrong.grading.slots`).
    """

    text: str
    filtered: str
    offsets: np.ndarray
    hashes: np.ndarray
    positions: np.ndarray
    coverage: float

    @classmethod
    def of(cls, found: CodeFingerprint) -> Fingerprint:
        """The compact form of copydetect's fingerprint."""
        hashes = [int(h) for h, idx in found.hash_idx.items() for _ in idx]
        positions = [int(i) for idx in found.hash_idx.values() for i in idx]
        return cls(
            found.raw_code,
            found.filtered_code,
            np.asarray(found.offsets),
            np.array(hashes, dtype=np.int64),
            np.array(positions, dtype=np.int64),
            float(found.token_coverage),
        )

    @functools.cached_property
    def keys(self) -> np.ndarray:
        """The distinct fingerprints, sorted."""
        return np.unique(self.hashes)

    @property
    def where(self) -> dict[int, list[int]]:
        """Each fingerprint's k-gram positions (copydetect's ``hash_idx``), as plain ints."""
        where: dict[int, list[int]] = {}
        for value, position in zip(self.hashes.tolist(), self.positions.tolist(), strict=True):
            where.setdefault(value, []).append(position)
        return where

    def code_fingerprint(self) -> CodeFingerprint:
        """copydetect's own object again, for :func:`copydetect.compare_files`."""
        found = CodeFingerprint.__new__(CodeFingerprint)
        found.filename, found.raw_code, found.filtered_code = "utils.py", self.text, self.filtered
        where = self.where
        found.offsets, found.hashes, found.hash_idx = self.offsets, set(where), where
        found.k, found.token_coverage = NOISE_TOKENS, self.coverage
        return found


def winnow_positions(hashes: np.ndarray, window: int) -> np.ndarray:
    """copydetect's robust winnowing (``copydetect.pywinnow._winnow``, the same positions), without its per-hash loop.

    copydetect 0.5.0's wheel has no C extension, so its Python loop ran over every k-gram with a
    rescan of the window each time the minimum left it (2 ms a file). Its rule, read from that
    loop: a window's selection is kept while it stays in the window and no hash is strictly below
    it (a tie keeps the older one); a new hash strictly below it is selected; when the selection
    leaves the window, the window's rightmost minimum is. Hashes are compared as float64, as
    copydetect's buffer holds them. Each window's minimum and rightmost minimum are found with
    NumPy; only the selections (about one k-gram in three) are stepped through here.

    Examples
    --------
    >>> from copydetect.pywinnow import _winnow
    >>> hashes = np.array([5, 3, 3, 9, 4, 4, 8, 1, 7, 7, 2])
    >>> winnow_positions(hashes, 4).tolist() == _winnow(hashes, 4).tolist()
    True
    """
    count = len(hashes)
    if count == 0:
        return np.zeros(0, dtype=np.int64)
    values = np.concatenate([np.full(window - 1, np.inf), np.asarray(hashes).astype(np.float64)])
    windows = np.lib.stride_tricks.sliding_window_view(values, window)  # row j: positions j - window + 1 .. j
    minima = np.concatenate([[np.inf], windows.min(axis=1)])  # minima[j + 1]: window j's minimum
    rightmost = (np.arange(count) - np.argmin(windows[:, ::-1], axis=1)).tolist()
    below = np.flatnonzero(values[window - 1 :] < minima[:-1])  # a hash strictly below the window before it
    after = np.append(below, count)[np.searchsorted(below, np.arange(count), side="right")].tolist()
    selected = [0]  # the first hash is below the empty window's infinity
    chosen = now = 0
    while True:
        leaves, lower = chosen + window, after[now]
        if leaves <= lower and leaves < count:
            now = leaves
            chosen = rightmost[leaves]  # the new hash, if it is also strictly below
        elif lower < count:
            now = chosen = lower
        else:
            return np.array(selected, dtype=np.int64)
        selected.append(chosen)


def selected_hashes(code: str, boilerplate: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """copydetect's ``get_document_fingerprints(code, k, window, boilerplate)`` with :func:`winnow_positions`.

    The same k-gram hashes (``copydetect.utils.hashed_kgrams``), selections and boilerplate
    removal: each selected hash and its position (int64), in copydetect's order.
    """
    hashes = hashed_kgrams(code, NOISE_TOKENS)
    if GUARANTEE_TOKENS - NOISE_TOKENS + 1 > 1:
        positions = winnow_positions(hashes, GUARANTEE_TOKENS - NOISE_TOKENS + 1)
        hashes = hashes[positions]
    else:
        positions = np.arange(len(hashes))
    if len(boilerplate) > 0:  # as copydetect removes it (np.intersect1d's first indices, duplicates and all)
        _, overlap, _ = np.intersect1d(hashes, boilerplate, return_indices=True, assume_unique=True)
        positions, hashes = np.delete(positions, overlap), np.delete(hashes, overlap)
    return hashes.astype(np.int64), positions.astype(np.int64)


def _compact(text: str, code: str, offsets: np.ndarray, boilerplate: list[int]) -> Fingerprint:
    """The fingerprint of ``text``, filtered by copydetect into ``code`` and ``offsets``."""
    hashes, positions = selected_hashes(code, boilerplate)
    coverage = get_token_coverage({0: positions}, NOISE_TOKENS, len(code))  # it reads only the positions
    return Fingerprint(text, code, np.asarray(offsets), hashes, positions, float(coverage))


@functools.lru_cache(maxsize=64)
def fingerprint(text: str, boilerplate: tuple[int, ...] = ()) -> Fingerprint | None:
    """A submission's fingerprint (the code in its strings unfolded), or None for a file the lexer cannot read.

    Identical files (an untouched stub, two students' shared file) are lexed once per process:
    Pygments is most of the cost, about 50 ms for a whole ``utils.py``.

    Examples
    --------
    >>> found = fingerprint("def f(a, b):\\n" + "".join(f"    a = a * {i} - b\\n" for i in range(12)))
    >>> found.coverage > 0, found is fingerprint(found.text)
    (True, True)
    """
    try:
        unfolded = unfold(text)
        return _compact(unfolded, *filtered(unfolded), list(boilerplate))
    except Exception:  # a file the lexer cannot read is left out, never the batch
        return None


#: A ``class`` statement: copydetect's filter records a class name's entry as the name's length,
#: not as the running count of removed characters (copydetect 0.5.0, ``utils.filter_code``),
#: so statement-by-statement filtering could not be shifted into place; such a file is filtered whole.
_CLASS = re.compile(r"\bclass\b")


def filtered(text: str) -> tuple[str, np.ndarray]:
    """copydetect's ``filter_code(text, "utils.py", "python")``, made statement by statement, each one's cached.

    Pygments is most of copy detection's cost (about 50 ms for a whole ``utils.py``), and most
    of a class's functions are the same in many files: the stub's untouched exercises, a shared
    solution. Each piece runs from a top-level statement's first line to the next's; Pygments'
    Python lexer is at its root state there, so the tokens are those of the whole file, and each
    piece's filtered text and ``offsets`` (the characters filtered out before each point) are
    shifted into place (a piece costs about 10 % more than its share of the whole file the first
    time, and nothing after). The filtered text is identical; ``offsets`` maps
    every position to the same place (it only lacks entries that repeat a position). A text
    this cannot split exactly (a ``class``, a ``\\r``, a byte-order mark, a leading blank line, a
    syntax error) is filtered whole.

    Examples
    --------
    >>> text = "import numpy as np\\n\\n\\ndef f(a):\\n    'Doc.'\\n    return np.eye(4) @ a  # why\\n"
    >>> filtered(text)[0] == filter_code(text, "utils.py", "python")[0]
    True
    """
    starts = _statement_starts(text)
    if starts is None:
        return filter_code(text, "utils.py", "python")
    outs, entries, written, removed = [], [], 0, 0
    for index, (start, end) in enumerate(zip(starts, [*starts[1:], len(text)], strict=True)):
        piece = text[start:end]
        out, offsets = _filtered_piece(piece)
        entries.append(offsets[(0 if index == 0 else 1) :] + [written, removed])
        outs.append(out)
        written += len(out)
        removed += len(piece) - len(out)  # the lexer strips a piece's blank lines at its end: counted here
    return "".join(outs), np.concatenate(entries)


def _statement_starts(text: str) -> list[int] | None:
    """Where each line holding the start of a top-level statement begins (the first at 0), or None: filter whole."""
    if "\r" in text or text.startswith(("\ufeff", "\n")) or _CLASS.search(text):
        return None
    try:
        tree = parse(text)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return None
    line_starts = np.concatenate([[0], np.cumsum([len(line) + 1 for line in text.split("\n")])])
    lines = sorted({node.lineno for node in tree.body} - {1})  # finer pieces cost more in Pygments' set-up
    return [0, *(int(line_starts[line - 1]) for line in lines)]


@functools.lru_cache(maxsize=8192)
def _filtered_piece(piece: str) -> tuple[str, np.ndarray]:
    out, offsets = filter_code(piece, "utils.py", "python")
    return out, np.asarray(offsets, dtype=np.int64).reshape(-1, 2)


def _kit_fingerprint(text: str, boilerplate: list[int]) -> Fingerprint:
    """The kit document's fingerprint, its token filtering kept in the user's cache.

    Pygments takes seconds on the whole library; the filtered text (copydetect's
    ``filter_code``) is cached by the text's hash and copydetect's version, and the
    fingerprints are made from it here (Python salts ``hash``: they cannot be cached).
    """
    key = hashlib.sha256(f"{copydetect.__version__}\n{text}".encode()).hexdigest()[:32]
    path = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "armstrong" / f"kit-{key}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        filtered, offsets = str(data["filtered"]), np.array(data["offsets"], dtype=int).reshape(-1, 2)
    except (OSError, ValueError, KeyError, TypeError):
        filtered, offsets = filter_code(text, "kit.py", "python")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"filtered": filtered, "offsets": np.asarray(offsets).tolist()}), "utf-8")
            tmp.replace(path)
        except OSError:
            pass  # no cache here: the next batch filters again
    return _compact(text, filtered, offsets, boilerplate)


def compare_pair(a: Fingerprint, b: Fingerprint) -> tuple[Any, tuple[Any, Any], tuple[np.ndarray, np.ndarray]]:
    """``copydetect.compare_files`` of two documents, the same numbers and slices, the shared k-grams found by NumPy.

    copydetect's ``find_fingerprint_overlap`` makes an array for every shared hash (2 ms a pair of
    whole files); its result is a multiset of positions, which ``get_copied_slices`` sorts, so
    the positions of ``a`` whose hash ``b`` has, in any order, give the same slices.

    Examples
    --------
    >>> from copydetect import compare_files
    >>> body = "def f(a, b):\\n" + "".join(f"    a = a * {i} - b\\n" for i in range(12))
    >>> x, y = fingerprint(body), fingerprint(body + "    return a\\n")
    >>> compare_pair(x, y)[1] == compare_files(x.code_fingerprint(), y.code_fingerprint())[1]
    True
    """
    slices_a = get_copied_slices(a.positions[np.isin(a.hashes, b.keys)], NOISE_TOKENS)
    slices_b = get_copied_slices(b.positions[np.isin(b.hashes, a.keys)], NOISE_TOKENS)
    if len(slices_a[0]) == 0:
        return 0, (0, 0), (np.array([]), np.array([]))
    overlap_a, overlap_b = np.sum(slices_a[1] - slices_a[0]), np.sum(slices_b[1] - slices_b[0])
    share_a = overlap_a / a.coverage if len(a.filtered) > 0 else 0
    share_b = overlap_b / b.coverage if len(b.filtered) > 0 else 0
    for found, slices in ((a, slices_a), (b, slices_b)):  # to positions in the unfiltered text, as copydetect does
        if len(found.offsets) > 0:
            where = np.clip(np.searchsorted(found.offsets[:, 0], slices), 0, found.offsets.shape[0] - 1)
            slices += found.offsets[:, 1][where]
    return overlap_a, (share_a, share_b), (slices_a, slices_b)


def _shared_counts(documents: list[Fingerprint]) -> np.ndarray:
    """How many fingerprints each pair of documents shares (a sparse product: no n^2 set intersections)."""
    from scipy.sparse import csr_matrix

    hashes = [d.keys for d in documents]
    every = np.concatenate(hashes) if hashes else np.zeros(0, np.int64)
    columns = np.unique(every, return_inverse=True)[1].ravel()
    rows = np.repeat(np.arange(len(documents)), [len(h) for h in hashes])
    counts = csr_matrix((np.ones(len(every), np.int32), (rows, columns)), shape=(len(documents), columns.size))
    return (counts @ counts.T).toarray()


def compare(
    sources: dict[str, str], stub: str, kit: dict[str, str], prints: dict[str, Fingerprint | None] | None = None
) -> tuple[dict[str, Match], dict[str, str], dict[str, str]]:
    """Each submission's closest other submission or kit file, and the texts the report shows.

    Parameters
    ----------
    sources : dict
        Student id -> the submission's text.
    stub : str
        The shipped stub's text (boilerplate).
    kit : dict
        Kit file name (``armstrong/methods/axxb.py``) -> its text: the bundle's library.
    prints : dict, optional
        Student id -> :func:`fingerprint` of the text with ``boilerplate_of(stub)``, made
        already (in the grading processes); the others are made here.

    Returns
    -------
    matches : dict
        Student id -> :class:`Match` (only for students with code beyond the stub).
    texts : dict
        Document name -> its text, for the report (the students' and the kit's).
    owners : dict
        For the kit document: where each kit file starts, as ``{name: "start:end"}``.

    Examples
    --------
    >>> body = "def f(a, b):\\n    total = 0\\n" + "".join(f"    total += a * {i} - b\\n" for i in range(12))
    >>> found, _, _ = compare({"ann": body, "ben": body, "cy": "def f(a, b):\\n    return a\\n"}, "", {})
    >>> found["ann"].other, round(found["ann"].score, 2), "cy" in found
    ('ben', 1.0, False)
    """
    boilerplate = boilerplate_of(stub)
    made = prints or {}
    compact = {sid: made.get(sid) or fingerprint(text, boilerplate) for sid, text in sources.items()}
    compact = {sid: found for sid, found in compact.items() if found is not None}
    texts = {sid: found.text for sid, found in compact.items()}
    # One document per distinct text: identical files are ranked and compared once.
    distinct: dict[str, int] = {}
    documents: list[Fingerprint] = []
    row = {}
    for sid, found in compact.items():
        if found.text not in distinct:
            distinct[found.text] = len(documents)
            documents.append(found)
        row[sid] = distinct[found.text]
    owners: dict[str, str] = {}
    if kit:
        joined, start = [], 0
        for name, text in sorted(kit.items()):
            owners[name] = f"{start}:{start + len(text)}"
            joined.append(text)
            start += len(text) + 1
        texts[KIT] = "\n".join(joined)
        row[KIT] = len(documents)
        documents.append(_kit_fingerprint(texts[KIT], list(boilerplate)))
    names = list(row)  # the students in the given order, then the kit: ties go to the first
    rows = np.array([row[name] for name in names], dtype=int)
    shared = _shared_counts(documents) if documents else np.zeros((0, 0), int)
    compared: dict[tuple[int, int], tuple[float, tuple[np.ndarray, np.ndarray]]] = {}
    matches = {}
    for index, sid in enumerate(names):
        if sid == KIT or documents[row[sid]].coverage == 0:
            continue  # nothing beyond the stub: nothing to compare
        # Shared fingerprints rank the candidates cheaply; only the few nearest get
        # copydetect's full comparison.
        counts = shared[row[sid], rows]
        others = np.delete(np.arange(len(names)), index)
        nearest = others[np.argsort(-counts[others], kind="stable")[:CANDIDATES]]
        best: Match | None = None
        for other in nearest:
            pair = (row[sid], rows[other])
            if pair not in compared:
                _, (share, _), slices = compare_pair(documents[pair[0]], documents[pair[1]])
                compared[pair] = float(share), (np.asarray(slices[0]), np.asarray(slices[1]))
            share, slices = compared[pair]
            if best is None or share > best.score:
                name = _kit_file(owners, slices[1]) if names[other] == KIT else names[other]
                best = Match(sid, name, share, slices)
        if best is not None:
            matches[sid] = best
    return matches, texts, owners


def _kit_file(owners: dict[str, str], slices: np.ndarray) -> str:
    """The kit file holding most of the matched characters (the kit document's ``slices``)."""
    if slices.size == 0:
        return KIT
    covered = {}
    for name, span in owners.items():
        lo, hi = map(int, span.split(":"))
        covered[name] = int(np.sum(np.clip(slices[1], lo, hi) - np.clip(slices[0], lo, hi)))
    return max(covered, key=covered.get)


def report_html(matches: dict[str, Match], texts: dict[str, str], owners: dict[str, str]) -> str:
    """``similarity.html``: a table of every submission's closest document, flagged pairs side by side.

    Everything a student wrote or named is escaped (``html.escape``); no script, no remote file.
    """
    rows, pairs = [], []
    for sid, match in sorted(matches.items(), key=lambda item: -item[1].score):
        flag = "flagged: review" if match.flagged else ""
        rows.append(
            f"<tr><td>{html.escape(sid)}</td><td>{html.escape(match.other)}</td>"
            f"<td>{match.score:.2f}</td><td>{flag}</td></tr>"
        )
        if not match.flagged:
            continue
        other_doc = KIT if match.other in owners or match.other == KIT else match.other
        mine, _ = highlight_overlap(texts[sid], match.slices[0], "<mark>", "</mark>", escape_html=True)
        theirs, _ = highlight_overlap(texts[other_doc], match.slices[1], "<mark>", "</mark>", escape_html=True)
        if other_doc == KIT and match.other in owners:
            lo, hi = map(int, owners[match.other].split(":"))
            _, theirs_slices = _clip(match.slices[1], lo, hi)
            theirs, _ = highlight_overlap(texts[KIT][lo:hi], theirs_slices, "<mark>", "</mark>", escape_html=True)
        pairs.append(
            f"<h2>{html.escape(sid)} and {html.escape(match.other)}: {match.score:.0%} of {html.escape(sid)}'s "
            "own code</h2>\n<div class='pair'><pre>" + mine + "</pre><pre>" + theirs + "</pre></div>"
        )
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>Similarity</title><style>"
        "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
        "padding:2px 8px}.pair{display:flex;gap:1em}pre{flex:1;overflow:auto;background:#f6f6f6;padding:1em;"
        "font-size:12px}mark{background:#fc8}</style></head><body>\n"
        "<h1>Similarity of the submissions</h1>\n"
        f"<p>Each submission against every other and against the kit's library (the stub is boilerplate). "
        f"Score: the share of the submission's own code found in the other file. From {FLAG_AT:.0%} a pair "
        "is flagged for you to review; a flag is not a grade.</p>\n"
        "<table><tr><th>student</th><th>closest</th><th>score</th><th></th></tr>\n"
        + "\n".join(rows)
        + "\n</table>\n"
        + "\n".join(pairs)
        + "\n</body></html>\n"
    )


def _clip(slices: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """The slices that fall in ``[lo, hi)``, shifted to start at ``lo``."""
    starts, ends = np.clip(slices[0], lo, hi), np.clip(slices[1], lo, hi)
    keep = ends > starts
    return keep, np.vstack([starts[keep] - lo, ends[keep] - lo]).astype(int)


def write_report(
    out_dir: Path,
    sources: dict[str, str],
    stub: str,
    kit: dict[str, str],
    prints: dict[str, Fingerprint | None] | None = None,
) -> dict[str, Match]:
    """Compare (:func:`compare`), write ``out_dir/similarity.html``, and return each student's match."""
    matches, texts, owners = compare(sources, stub, kit, prints)
    path = out_dir / "similarity.html"
    tmp = path.with_name(".similarity.html.tmp")
    tmp.write_text(report_html(matches, texts, owners), encoding="utf-8")
    tmp.replace(path)
    return matches
