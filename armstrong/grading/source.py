"""Reading a submitted ``utils.py`` safely, and decoding it as Python itself would.

``armstrong check``, ``armstrong grade`` and Gradescope read a file through
:func:`read_submission`, so the three agree on what the file says. Decoding follows the
language reference's rules for source files (PEP 263 and PEP 3120,
https://docs.python.org/3/reference/lexical_analysis.html#encoding-declarations): a UTF-8
byte-order mark (what Windows Notepad writes) or a coding line (``# -*- coding: latin-1 -*-``)
choose the encoding, UTF-8 otherwise; and, as for any Python file, ``\\r\\n`` and ``\\r`` both
end a line (https://docs.python.org/3/reference/lexical_analysis.html#physical-lines).
``tokenize.detect_encoding`` is the standard library's implementation of those rules, the
one ``importlib`` uses to read source.
"""

from __future__ import annotations

import ast
import functools
import io
import os
import stat
import threading
import tokenize
from pathlib import Path

from armstrong.grading.protocol import safe_text

#: Largest utils.py read (the stub is about 10 kB).
MAX_SOURCE_BYTES = 256 * 1024
#: One ``ast.parse`` at a time: CPython 3.11 keeps the AST builder's recursion depth in shared
#: state, and two threads parsing at once can fail with "SystemError: AST constructor recursion
#: depth mismatch" (https://github.com/python/cpython/issues/106905); a batch may grade in threads.
_PARSING = threading.Lock()


@functools.lru_cache(maxsize=4)
def parse(source: str) -> ast.Module:
    """``ast.parse(source)``, made once for the grader's readers of one file (the import check,
    copy detection's :func:`~armstrong.grading.similarity.unfold`): read the tree, never change it.

    Raises what ``ast.parse`` raises (``SyntaxError``, ``ValueError`` for a null byte, ...).

    Examples
    --------
    >>> parse("import numpy as np") is parse("import numpy as np")
    True
    """
    with _PARSING:
        return ast.parse(source)


def decode_source(data: bytes, name: str = "utils.py") -> tuple[str, str]:
    """The text of a Python file's bytes and "", or "" and why it cannot be read.

    Parameters
    ----------
    data : bytes
        The file's content.
    name : str
        The file's name, for the reason.

    Returns
    -------
    (str, str)
        The text (the byte-order mark dropped, every line ended by ``\\n``, lone surrogates
        replaced by U+FFFD) and ``""``; or ``""`` and a line the student can act on.

    Examples
    --------
    >>> decode_source(b"\\xef\\xbb\\xbfx = 1\\r\\ny = 2\\r")
    ('x = 1\\ny = 2\\n', '')
    >>> decode_source("# -*- coding: latin-1 -*-\\nname = 'café'\\n".encode("latin-1"))[0][-6:]
    "café'\\n"
    >>> decode_source(b"name = 'caf\\xe9'\\n")[1]
    "utils.py is not UTF-8 text (byte 0xe9 at offset 11): save it as UTF-8 (your editor's Save with Encoding)"
    """
    lines = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")  # the coding line may end in a lone CR
    try:
        encoding, _ = tokenize.detect_encoding(io.BytesIO(lines).readline)
    except SyntaxError as exc:
        if "missing" in exc.msg:  # not UTF-8 in the first two lines, and no coding line: said below
            encoding = "utf-8"
        else:  # an unknown codec named, or a BOM beside another coding line
            return "", f"{name}: {exc.msg} in its coding line: delete that line and save the file as UTF-8"
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        said = "UTF-8" if encoding in ("utf-8", "utf-8-sig") else f"{encoding}, as its coding line says,"
        return "", (
            f"{name} is not {said} text (byte 0x{data[exc.start]:02x} at offset {exc.start}): "
            "save it as UTF-8 (your editor's Save with Encoding)"
        )
    return safe_text(text.replace("\r\n", "\n").replace("\r", "\n")), ""


def read_submission(path: Path) -> tuple[str, str]:
    """The text of a submitted file and "", or "" and why it cannot be graded.

    Only a regular file is read (no symbolic link, neither the file nor its folder), at most
    :data:`MAX_SOURCE_BYTES`, decoded by :func:`decode_source`: each refusal is a line the
    student can act on.

    Examples
    --------
    >>> read_submission(Path("no/such/utils.py"))[1]
    'utils.py was not found'
    """
    name = safe_text(path.name)
    try:
        if path.parent.is_symlink():
            return "", f"{safe_text(path.parent.name)}/ is a symbolic link: hand in the file itself"
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except FileNotFoundError:
        return "", f"{name} was not found"
    except OSError as exc:
        if path.is_symlink():
            return "", f"{name} is a symbolic link: hand in the file itself"
        return "", f"{name} cannot be read: {exc.strerror}"
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            return "", f"{name} is not a regular file: hand in the file itself"
        if info.st_size > MAX_SOURCE_BYTES:
            return "", f"{name} is {info.st_size // 1024} kB, over the {MAX_SOURCE_BYTES // 1024} kB a utils.py may be"
        data = os.read(fd, MAX_SOURCE_BYTES + 1)
        if len(data) > MAX_SOURCE_BYTES:  # it grew since fstat
            return "", f"{name} is over the {MAX_SOURCE_BYTES // 1024} kB a utils.py may be"
    except OSError as exc:
        return "", f"{name} cannot be read: {exc.strerror}"
    finally:
        os.close(fd)
    return decode_source(data, name)
