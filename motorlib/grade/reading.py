"""Reading a submitted file: what is refused unread, and the notebook within the limits.

A submission comes from a student, so it is read as untrusted: a link that leaves the
submissions folder or loops, a FIFO or a device is refused before it is opened; a file
larger than :data:`SIZE_LIMIT`, with more than :data:`CELL_LIMIT` cells, or that is not an
nbformat notebook gets a ``not a notebook: ...`` status instead of an exception.

Examples
--------
>>> import pathlib, tempfile
>>> with tempfile.TemporaryDirectory() as folder:
...     path = pathlib.Path(folder) / "eve.ipynb"
...     _ = path.write_text('{"nbformat": 4.0, "cells": []}')
...     load(path)
(None, 'not a notebook: nbformat is 4.0, not a version number')
"""

from __future__ import annotations

import codecs
import json
import os
import stat
import warnings
from pathlib import Path


def describe(exc: BaseException) -> str:
    """``ExceptionName: first line of the message``."""
    first = str(exc).strip().splitlines()
    return type(exc).__name__ + (f": {first[0]}" if first else "")



#: Largest notebook file graded (bytes) and most cells: a bigger one is refused unread.
SIZE_LIMIT, CELL_LIMIT = 25_000_000, 5_000

_KINDS = [(stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")]


def resolved(path: Path) -> Path | None:
    """``path`` with its links followed, or None for a loop of links."""
    try:
        return path.resolve()
    except (RuntimeError, OSError):       # Python 3.11 raises RuntimeError for a loop
        return None


def why_refused(path: Path, root: Path) -> str | None:
    """Why ``path`` is not read at all: a link out of ``root``, or not a regular file."""
    target = resolved(path)
    if target is None:
        return "refused: a symbolic link that leads nowhere (a loop)"
    if target != root.resolve() and root.resolve() not in target.parents:
        return "refused: a symbolic link to outside the submissions folder"
    try:
        mode = target.stat().st_mode
    except OSError as exc:
        return f"error: {describe(exc)}"
    for test, kind in _KINDS:
        if test(mode):
            return f"not a notebook: {kind}, not a file"
    return None


def load(path: Path):
    """The notebook at ``path`` (nbformat v4) within the size limits, or why it is not one."""
    import nbformat
    from nbformat.validator import ValidationError

    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                return None, "not a notebook: not a regular file"
            data = f.read(SIZE_LIMIT + 1)
    except OSError as exc:
        return None, f"error: {describe(exc)}"
    if len(data) > SIZE_LIMIT:
        return None, f"not a notebook: larger than the {SIZE_LIMIT / 1e6:g} MB limit"
    if data.startswith(codecs.BOM_UTF8):   # an editor's byte-order mark, not Jupyter's
        data = data[len(codecs.BOM_UTF8):]
    try:
        parsed = json.loads(data)
    except RecursionError:
        return None, "not a notebook: JSON nested too deeply"
    except ValueError as exc:
        return None, f"not a notebook: Notebook does not appear to be JSON: {describe(exc)[:80]}"
    cells = parsed.get("cells") if isinstance(parsed, dict) else None
    for key in ("nbformat", "nbformat_minor") if isinstance(parsed, dict) else ():
        if key in parsed and (type(parsed[key]) is not int or parsed[key] < 0):
            return None, f"not a notebook: {key} is {parsed[key]!r}, not a version number"
    if isinstance(cells, list) and len(cells) > CELL_LIMIT:
        return None, f"not a notebook: {len(cells)} cells, over the {CELL_LIMIT} cell limit"
    try:
        with warnings.catch_warnings():       # nbformat repairs duplicate or missing ids
            warnings.simplefilter("ignore")
            nb = nbformat.reads(data.decode("utf-8"), as_version=4)
            nbformat.validate(nb)
    except (UnicodeDecodeError, ValueError, KeyError, AttributeError, TypeError,
            RecursionError, ValidationError) as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return None, f"not a notebook: {reason[:120]}"
    return nb, None
