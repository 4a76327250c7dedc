"""The names matfix gives: MATLAB's variable-name rules, safe file names, and outputs.

A name MATLAB loads (:func:`is_valid_name`), the name the repair gives one it does
not (:func:`clean_name`, :func:`unique_names`, as ``matlab.lang.makeValidName``
and ``makeUniqueStrings`` do), a file name that is a valid name too
(:func:`safe_file_name`), and where each output of a run goes so that none is
ever written onto a source of the run (:func:`plan_outputs`, comparing names the
way a case-insensitive file system does: :func:`name_key`). The repair itself is
:mod:`motorlib.matfix`, which re-exports these names.

Examples
--------
>>> clean_name("1a weights_Value"), safe_file_name("1a weights.mat")
('x1aWeights_Value', 'x1aWeights.mat')
"""

from __future__ import annotations

import os
import re
import unicodedata
from collections.abc import Iterable, Sequence
from pathlib import Path

__all__ = [
    "NAME_LENGTH_MAX",
    "MATLAB_KEYWORDS",
    "is_valid_name",
    "clean_name",
    "unique_names",
    "safe_file_name",
    "name_key",
    "file_identity",
    "plan_outputs",
]

#: Longest variable name MATLAB's MAT-file readers accept (``namelengthmax`` before R2025).
NAME_LENGTH_MAX = 63

#: ``iskeyword`` in MATLAB: names that can never be variables.
MATLAB_KEYWORDS = frozenset(
    "break case catch classdef continue else elseif end for function global if "
    "otherwise parfor persistent return spmd switch try while".split()
)

_VALID = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_WINDOWS_RESERVED = frozenset(
    ["CON", "PRN", "AUX", "NUL"] + [f"{d}{i}" for d in ("COM", "LPT") for i in range(1, 10)]
)


def is_valid_name(name: str) -> bool:
    """True when MATLAB can load a variable called ``name`` (like ``isvarname``).

    Examples
    --------
    >>> [is_valid_name(n) for n in ["no_weights_Value", "_1a_weights_Value", "a b", "end"]]
    [True, False, False, False]
    """
    return (
        len(name) <= NAME_LENGTH_MAX
        and _VALID.match(name) is not None
        and name not in MATLAB_KEYWORDS
    )


def clean_name(name: str) -> str:
    """A valid MATLAB name made from ``name``, as ``matlab.lang.makeValidName`` makes it.

    Whitespace is deleted and a lowercase letter after it capitalised; every other
    character that is not a letter, digit or underscore becomes ``_``; a name that
    does not start with a letter gets the prefix ``x`` (a keyword too, capitalised);
    the result is cut to 63 characters. Valid names are returned unchanged.

    Examples
    --------
    >>> [clean_name(n) for n in ["Item_#", "Price/Unit", "1st order", "Contact"]]
    ['Item__', 'Price_Unit', 'x1stOrder', 'Contact']
    >>> clean_name("_1a_weights_Value"), clean_name("for")
    ('x_1a_weights_Value', 'xFor')
    """
    if is_valid_name(name):
        return name
    s = re.sub(r"\s+(.?)", lambda m: m.group(1).upper() if m.group(1).islower() else m.group(1),
               name)
    s = re.sub(r"[^A-Za-z0-9_]", "_", s)
    if s in MATLAB_KEYWORDS:
        s = "x" + s[0].upper() + s[1:]
    elif not s or not ("a" <= s[0].lower() <= "z"):
        s = "x" + s
    return s[:NAME_LENGTH_MAX]


def _with_suffix(base: str, k: int, limit: int) -> str:
    suffix = f"_{k}"
    return base[: limit - len(suffix)] + suffix


def unique_names(names: Sequence[str], taken: Iterable[str] = (),
                 casefold: bool = False, limit: int = NAME_LENGTH_MAX) -> list[str]:
    """Clean every name and make the results distinct (and distinct from ``taken``).

    Valid names keep their name (the first of equal ones); each other name gets
    :func:`clean_name`, then, if that is taken, the first free ``_1``, ``_2``, ...
    suffix (as ``matlab.lang.makeUniqueStrings`` does), cutting the base so the
    result stays within ``limit`` characters. Deterministic: the same input gives
    the same output.

    Parameters
    ----------
    names : sequence of str
        Names in file order; may repeat.
    taken : iterable of str
        Names that must not be used.
    casefold : bool
        Compare without regard to case (for file names on Windows and macOS).
    limit : int
        Longest result.

    Examples
    --------
    >>> unique_names(["a b", "aB", "1", "x1", "x1"])
    ['aB_1', 'aB', 'x1_1', 'x1', 'x1_2']
    """
    def key(s: str) -> str:
        return s.casefold() if casefold else s

    used = {key(t) for t in taken}
    out: list[str | None] = [None] * len(names)
    for i, name in enumerate(names):  # valid names first: they keep their name
        if is_valid_name(name) and len(name) <= limit and key(name) not in used:
            out[i] = name
            used.add(key(name))
    for i, name in enumerate(names):
        if out[i] is not None:
            continue
        base = clean_name(name)[:limit]
        candidate, k = base, 0
        while key(candidate) in used:
            k += 1
            candidate = _with_suffix(base, k, limit)
        out[i] = candidate
        used.add(key(candidate))
    return [n for n in out if n is not None]


def safe_file_name(file_name: str) -> str:
    """A file name that is also a valid MATLAB name, plus ``.mat``.

    Examples
    --------
    >>> safe_file_name("2a weights A10.mat"), safe_file_name("no_weights.mat")
    ('x2aWeightsA10.mat', 'no_weights.mat')
    """
    stem = file_name[:-4] if file_name.lower().endswith(".mat") else file_name
    stem = clean_name(stem)
    if stem.upper() in _WINDOWS_RESERVED:
        stem += "_"
    return stem + ".mat"


def name_key(name: str) -> str:
    """How a case-insensitive file system may compare names: NFKC form, case-folded.

    Examples
    --------
    >>> name_key("Run.MAT") == name_key("run.mat"), name_key("ﬁle") == name_key("FILE")
    (True, True)
    """
    return unicodedata.normalize("NFKC", name).casefold()


def file_identity(path: Path) -> tuple[int, int]:
    """(device, inode) of ``path``: equal for two names of one file (hard or symbolic link).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> file_identity(d) == file_identity(d / "." / "")
    True
    """
    st = path.stat()
    return st.st_dev, st.st_ino


def plan_outputs(files: Sequence[Path], out_dir: Path) -> list[Path]:
    """Where :func:`repair_files` writes each file: never onto one of ``files``.

    A source already in ``out_dir`` under its own safe name is its own output
    (written only if it needs no change). Every other file gets
    ``safe_file_name``, with ``_1``, ``_2``, ... suffixes so that no two outputs
    and no output and source in ``out_dir`` have names that a case-insensitive
    file system would take for the same (:func:`name_key`); a file whose name is
    already safe keeps it, the renamed ones take the suffixes.

    Examples
    --------
    >>> from pathlib import Path
    >>> d = Path("d")
    >>> [p.name for p in plan_outputs([d / "a b.mat", d / "aB.mat", d / "AB.MAT"], d)]
    ['aB_1.mat', 'aB.mat', 'AB_2.mat']
    >>> [p.name for p in plan_outputs([d / "a b.mat", d / "aB.mat"], Path("out"))]
    ['aB_1.mat', 'aB.mat']
    """
    def folder_key(p: Path) -> tuple:
        try:
            return file_identity(p)
        except OSError:
            return (os.path.abspath(p),)

    out_key = folder_key(out_dir)
    inside = [folder_key(f.parent) == out_key for f in files]
    targets: list[Path | None] = [
        out_dir / f.name if here and safe_file_name(f.name) == f.name else None
        for f, here in zip(files, inside, strict=True)
    ]
    taken = [name_key(f.name)[:-4] for f, here in zip(files, inside, strict=True)
             if here and name_key(f.name).endswith(".mat")]
    # a file already named safely keeps its name; the others take the suffixes
    rest = sorted((i for i, t in enumerate(targets) if t is None),
                  key=lambda i: safe_file_name(files[i].name) != files[i].name)
    stems = unique_names([safe_file_name(files[i].name)[:-4] for i in rest], taken=taken,
                         casefold=True)
    for i, stem in zip(rest, stems, strict=True):
        targets[i] = out_dir / (stem + ".mat")
    return [t for t in targets if t is not None]
