"""Safe repair of .mat files whose variable names MATLAB cannot load.

MATLAB loads a variable only when its name is valid (``isvarname``): it starts
with a letter, holds only letters, digits and underscores, has at most 63
characters and is not a keyword. QETii names its variable after the file, so a
run saved as ``1a weights.mat`` holds ``1a weights_Value`` and MATLAB refuses it.

The repair renames such variables the way ``matlab.lang.makeValidName`` does
(:func:`clean_name`), makes names unique in the file the way
``matlab.lang.makeUniqueStrings`` does (suffixes ``_1``, ``_2``, ...), gives the
file a safe name too (:func:`safe_file_name`), and never loses data:

* the source is never written to (except with ``in_place``, which writes a new
  file, verifies it, keeps a ``.bak`` copy of the original and only then moves
  the new file over the source);
* every output is written to a temporary file in its folder, flushed to disk,
  read back and compared array by array with its source before it is moved into
  place (:func:`motorlib.paths.write_atomic`, the package's one writer), and
  only then reported as fixed; it keeps the source's permissions;
* no output is ever written onto a source of the run, also not through a name
  that differs only in case or Unicode form, a hard link or a symbolic link
  (:func:`plan_outputs`); two files or variables that clean to the same name get
  distinct names;
* an existing file is replaced only with ``force`` and only when it is an
  earlier output: a regular file, no source of the run, with loadable names and
  :data:`OUTPUT_MARK` in its header text (which every v5/v7.3 output carries;
  v4 files have no header: one is replaced only if it holds what is written now);
  an earlier output that holds other data than the new one (written from another
  source of the same name, or from the source before it changed) is first copied
  to ``NAME.bak``, as an in-place repair keeps its original;
* crafted files (deep nesting, decompression bombs, huge declared sizes: the
  limits of :mod:`motorlib.matlimits`) fail with a reason, and the batch goes on.

Variable data is not re-encoded: only the name fields of the file change (v4/v5
through :func:`motorlib.matfile.with_variable_names`, v7.3 by renaming the HDF5 links),
and, in outputs written to another file, the header text, which gets the mark.
The command's ``--help`` states these rules.

Command line::

    python -m motorlib.matfix FILES_OR_FOLDERS --out DIR [--dry-run] [--force]
    python -m motorlib.matfix FILES_OR_FOLDERS --in-place [--dry-run]

Examples
--------
>>> import numpy as np, tempfile, pathlib, motorlib as ml
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> src = ml.labdata.write_mat_raw_names(folder / "1a weights.mat",
...                              {"1a weights_Value": np.zeros((10, 2))})
>>> (folder / "fixed").mkdir()
>>> res = ml.repair_mat(src, folder / "fixed")
>>> print(res.line())
fixed: '...1a weights.mat' -> '...x1aWeights.mat' ('1a weights_Value' -> 'x1aWeights_Value')
>>> [name for name, _ in ml.read_mat_variables(res.output)]
['x1aWeights_Value']
"""

from __future__ import annotations

import os
import shutil
import stat
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..matfile import (
    existing_file,
    mat_format,
    read_mat_variables,
    same_mat_value,
    with_variable_names,
)
from ..paths import keep_copy, write_atomic
from . import naming
from .naming import (  # noqa: F401  (re-exported: __all__ holds naming.__all__)
    MATLAB_KEYWORDS,
    NAME_LENGTH_MAX,
    clean_name,
    file_identity,
    is_valid_name,
    name_key,
    plan_outputs,
    safe_file_name,
    unique_names,
)

__all__ = [
    "RepairResult",
    "repair_mat",
    "repair_in_place",
    "repair_files",
    "repairs",
    *naming.__all__,  # the name rules and output plan, re-exported
]


def _quote(path: Path | str) -> str:
    """A path as a quoted, escaped literal: no name can break or forge a report line."""
    return repr(str(path))


def one_line(text: str) -> str:
    """``text`` with every non-printable character (newline, tab, ...) escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


@dataclass(frozen=True)
class RepairResult:
    """What the repair of one file did.

    Attributes
    ----------
    source : pathlib.Path
        The input file.
    output : pathlib.Path or None
        The repaired (or copied) file; the source itself after an in-place repair;
        None when the repair failed before an output was chosen.
    status : str
        ``"fixed"``, ``"already fine"`` or ``"failed"``.
    renamed : tuple of (str, str)
        ``(old, new)`` for every variable whose name changed.
    reason : str
        Why it failed.
    backup : pathlib.Path or None
        In-place repairs: the copy of the original. With ``force``: the copy of the
        earlier output replaced, when it held other data than the new one.
    dry_run : bool
        Nothing was written.
    notes : tuple of str
        What the user should know about a repaired file (e.g. a v7.3 external
        link whose data stay in another file).
    """

    source: Path
    output: Path | None
    status: str
    renamed: tuple[tuple[str, str], ...] = ()
    reason: str = ""
    backup: Path | None = None
    dry_run: bool = False
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """The file was fixed or already fine."""
        return self.status != "failed"

    def line(self) -> str:
        """One line of the report; file names are quoted, so none can add a line."""
        if self.status == "failed":
            reason = self.reason.removeprefix(f"{self.source}: ")  # most reasons name it
            return one_line(f"failed: {_quote(self.source)}: {reason}")
        status = ("would be fixed" if self.status == "fixed" else self.status) \
            if self.dry_run else self.status
        text = f"{status}: {_quote(self.source)}"
        if self.output is not None and self.output != self.source:
            text += f" -> {_quote(self.output)}"
        if self.renamed:
            text += " (" + ", ".join(f"{a!r} -> {b!r}" for a, b in self.renamed) + ")"
        if self.backup is not None:
            kept = "original" if self.output == self.source else "earlier output"
            text += f", {kept} kept as {_quote(self.backup)}"
        for note in self.notes:
            text += f"; note: {note}"
        return one_line(text)


def _plan(src: Path) -> tuple[str, list[tuple[str, object]], list[str]]:
    fmt = mat_format(src)
    variables = read_mat_variables(src)
    return fmt, variables, unique_names([n for n, _ in variables])


#: What the header text of every file matfix writes with --out carries (v5, v7.3).
OUTPUT_MARK = b"motorlib.matfix output"


def _marked(header_text: bytes) -> bytes:
    """The 116-byte MAT header text with :data:`OUTPUT_MARK` at its end."""
    if OUTPUT_MARK in header_text:
        return header_text
    keep = header_text.rstrip(b" \x00")[: 116 - len(OUTPUT_MARK) - 2]
    return (keep + b"; " + OUTPUT_MARK).ljust(116, b" ")


def _renamed_content(src: Path, fmt: str, variables: list[tuple[str, object]],
                     new_names: list[str], mark: bool) -> bytes | Callable[[Path], None]:
    """What write_atomic writes: ``src`` with the new names (and the output mark)."""
    if fmt != "7.3":
        data = with_variable_names(src.read_bytes(), new_names, source=str(src))
        return _marked(data[:116]) + data[116:] if mark and fmt == "5" else data

    def fill(tmp: Path) -> None:
        import h5py

        shutil.copyfile(src, tmp)
        with h5py.File(tmp, "r+") as f:
            for (old, _), new in zip(variables, new_names, strict=True):
                if old != new:
                    f.move(old, new)
        if mark:
            with tmp.open("r+b") as fh:
                text = _marked(fh.read(116))
                fh.seek(0)
                fh.write(text)
    return fill


def _verify(src: Path, variables: list[tuple[str, object]], new_names: list[str],
            written: Path) -> None:
    """Re-read ``written`` and compare it, array by array, with the source's variables."""
    try:
        back = read_mat_variables(written)
    except ValueError as err:
        raise ValueError(f"{src}: verification failed: the new file cannot be read back "
                         f"({err}); nothing was replaced") from None
    names = [n for n, _ in back]
    if sorted(names) != sorted(new_names) or len(set(names)) != len(names):
        raise ValueError(
            f"{src}: verification failed: the new file holds {names}, expected {new_names}; "
            f"nothing was replaced"
        )
    values = dict(back)
    for (old, value), new in zip(variables, new_names, strict=True):
        if not same_mat_value(value, values[new]):
            raise ValueError(
                f"{src}: verification failed: variable {old!r} (now {new!r}) differs after "
                f"re-reading; nothing was replaced"
            )


def _renames(variables: list[tuple[str, object]], new_names: list[str]) -> tuple:
    return tuple((old, new) for (old, _), new in zip(variables, new_names, strict=True)
                 if old != new)



def _is_earlier_output(path: Path, expected: list[tuple[str, object]]) -> bool:
    """A MAT file matfix wrote: the output mark in its header and only loadable names;
    a v4 file (no header) only if it holds exactly ``expected`` (what is written now)."""
    try:
        fmt = mat_format(path)
        with path.open("rb") as fh:
            if fmt != "4" and OUTPUT_MARK not in fh.read(116):
                return False
        return _holds(path, expected) if fmt == "4" else all(
            is_valid_name(n) for n, _ in read_mat_variables(path))
    except ValueError:
        return False


def _holds(path: Path, expected: list[tuple[str, object]]) -> bool:
    """``path`` holds ``expected``: the same names, the same values (in any order: v7.3
    lists its variables alphabetically, whatever order they were written in)."""
    try:
        back = sorted(read_mat_variables(path), key=lambda pair: pair[0])
    except (ValueError, OSError):     # e.g. changed meanwhile
        return False
    expected = sorted(expected, key=lambda pair: pair[0])
    return [n for n, _ in back] == [n for n, _ in expected] and all(
        same_mat_value(a, b) for (_, a), (_, b) in zip(back, expected, strict=True))


def _check_replaceable(path: Path, protected: frozenset,
                       expected: list[tuple[str, object]]) -> None:
    """Raise unless ``path`` is an earlier matfix output that is no source of this run."""
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        raise FileExistsError(f"{path} exists and is a symbolic link; --force replaces only "
                              f"matfix's own earlier outputs, never a link")
    if file_identity(path) in protected:
        raise FileExistsError(f"{path} is a source of this run; it is never replaced, "
                              f"even with --force")
    if not (stat.S_ISREG(st.st_mode) and _is_earlier_output(path, expected)):
        raise FileExistsError(
            f"{path} exists and is not an earlier matfix output (a v5/v7.3 file whose header "
            f"says {OUTPUT_MARK.decode()!r}, or a v4 file holding just what this repair "
            f"writes); not replaced, even with --force: move it away or choose another --out"
        )


def _external_links(path: Path, fmt: str) -> list[tuple[str, str, str]]:
    """(name, file, path in it) of every HDF5 external link in a v7.3 file."""
    if fmt != "7.3":
        return []
    import h5py

    found = []

    def visit(name: str, link: object) -> None:
        if isinstance(link, h5py.ExternalLink):
            found.append((name, link.filename, link.path))

    with h5py.File(path, "r") as f:
        f.visititems_links(visit)
    return found


def _link_notes(src: Path, dst: Path, links: list[tuple[str, str, str]]) -> tuple[str, ...]:
    """The report's notes on ``links``; ValueError if a copy would lose what they reach
    (HDF5 looks for a file named by a relative path beside the file holding the link)."""
    for name, filename, _ in links:
        if not os.path.isabs(filename) and dst.parent.resolve() != src.parent.resolve():
            raise ValueError(f"{src}: {name!r} is an HDF5 external link to {filename!r}, "
                             f"beside the source; a copy in {dst.parent} would point at "
                             f"nothing. Repair it in place (--in-place), or copy the linked "
                             f"data into the file first (h5copy)")
    return tuple(f"{name!r} is an HDF5 external link to {filename!r} ({target!r}): its data "
                 f"stay in that file and were not copied" for name, filename, target in links)


def _repair_to(src: Path, dst: Path, force: bool, dry_run: bool,
               protected: frozenset) -> RepairResult:
    same = os.path.lexists(dst) and dst.exists() and os.path.samefile(src, dst)
    fmt, variables, new_names = _plan(src)
    renamed = _renames(variables, new_names)
    expected = [(new, value) for new, (_, value) in zip(new_names, variables, strict=True)]
    if same:
        if renamed:
            raise ValueError(f"{src}: the output would replace the source; use in-place repair")
        return RepairResult(src, src, "already fine", dry_run=dry_run)
    if os.path.lexists(dst):
        if not force:
            raise FileExistsError(f"{dst} exists; pass force=True (--force) to replace it")
        _check_replaceable(dst, protected | {file_identity(src)}, expected)
    status = "fixed" if renamed or safe_file_name(src.name) != src.name else "already fine"
    notes = _link_notes(src, dst, _external_links(src, fmt))
    if dry_run:
        return RepairResult(src, dst, status, renamed, dry_run=True, notes=notes)
    if not dst.parent.is_dir():
        raise FileNotFoundError(f"{src}: output folder {dst.parent} does not exist")
    kept: list[Path] = []
    replacing = os.path.lexists(dst)

    def verify_then_keep_earlier(tmp: Path) -> None:
        # an earlier output holding other data (from another source of that name, say)
        # is copied to NAME.bak before it is replaced: --force loses nothing either; if
        # it changes after this copy, write_atomic refuses the move
        _verify(src, variables, new_names, tmp)
        if replacing and not _holds(dst, expected):
            kept.append(keep_copy(dst))

    write_atomic(dst, _renamed_content(src, fmt, variables, new_names, mark=True), force=force,
                 mode=stat.S_IMODE(src.stat().st_mode), verify=verify_then_keep_earlier,
                 may_replace=lambda p: _check_replaceable(p, protected | {file_identity(src)},
                                                          expected))
    return RepairResult(src, dst, status, renamed, backup=kept[0] if kept else None,
                        notes=notes)


def repair_mat(src: str | os.PathLike, dst: str | os.PathLike, force: bool = False,
               dry_run: bool = False) -> RepairResult:
    """Write a copy of ``src`` whose variable names MATLAB can load; never modifies ``src``.

    The copy is written to a temporary file beside ``dst``, flushed to disk, read
    back and compared array by array with ``src``, and only then moved to ``dst``
    (:func:`motorlib.paths.write_atomic`). It keeps the source's permissions, and
    its header text (v5, v7.3) ends with :data:`OUTPUT_MARK`, by which a later
    ``force`` recognises it as an earlier output. A file that needs no renaming
    is copied (and also verified).

    Parameters
    ----------
    src : path-like
        The .mat file (v4, v5/v7 or v7.3).
    dst : path-like
        The output file, or an existing folder to write ``safe_file_name(src)`` into.
    force : bool
        Replace an existing ``dst``, but only an earlier output: a regular file
        (not a link) with the mark in its header, only loadable names, and not
        ``src``. Anything else at ``dst`` is never replaced. An earlier output whose
        variables differ from the new one's is kept as ``<dst>.bak`` (``.1.bak``, ...;
        ``backup`` of the result).
    dry_run : bool
        Check and plan only; write nothing.

    Returns
    -------
    RepairResult
        ``status`` is ``"fixed"`` (variables renamed, or ``src`` had an unsafe file
        name) or ``"already fine"``.

    Raises
    ------
    FileNotFoundError
        No such ``src``.
    FileExistsError
        ``dst`` exists and ``force`` is False or it is not an earlier output; or
        another program wrote ``dst`` while this one did.
    ValueError
        ``src`` is not a readable .mat file (or a crafted one: see
        :func:`motorlib.read_mat_variables`), ``dst`` is ``src``, or verification
        failed; the message names the file.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> import scipy.io
    >>> scipy.io.savemat(folder / "ok.mat", {"ok_Value": np.ones((3, 2))})
    >>> repair_mat(folder / "ok.mat", folder / "copy.mat").status
    'already fine'
    >>> repair_mat(folder / "ok.mat", folder / "copy.mat")
    Traceback (most recent call last):
    ...
    FileExistsError: ...copy.mat exists; pass force=True (--force) to replace it
    >>> repair_mat(folder / "ok.mat", folder / "copy.mat", force=True).status
    'already fine'
    """
    folder = os.fspath(dst).endswith(("/", os.sep))       # Path() drops the slash
    src, dst = existing_file(Path(src)), Path(dst)
    if dst.is_dir():
        dst = dst / safe_file_name(src.name)
    elif folder or dst.suffix.lower() != ".mat":     # MATLAB loads only .mat files by name
        raise ValueError(f"dst must be a .mat file or a folder that exists, got "
                         f"{os.fspath(dst) + '/' * folder!r}")
    return _repair_to(src, dst, force, dry_run, frozenset())


def repair_in_place(path: str | os.PathLike, dry_run: bool = False) -> RepairResult:
    """Rename the variables of ``path`` in place, keeping the original as ``.bak``.

    The new file is written beside ``path`` and verified against it; then the
    original's bytes are saved to ``<name>.bak`` (or ``<name>.1.bak``, ... if that
    exists: a backup is never overwritten) and checked; only then does the new
    file replace ``path`` (:func:`motorlib.paths.write_atomic`), unless ``path``
    changed meanwhile. The file keeps its name and permissions (the backup gets
    them too). A file that needs no renaming is left alone.

    Refused (ValueError), when a repair is needed: a symbolic link (the move would
    replace the link, not the file it points to: repair that file itself), and a
    file with more than one hard link (its other names would keep the old file:
    repair a copy with :func:`repair_mat` instead).

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.mat"
    >>> from motorlib.matfile import write_mat_raw_names
    >>> _ = write_mat_raw_names(f, {"_run_Value": np.zeros((3, 2))})
    >>> res = repair_in_place(f)
    >>> res.status, res.renamed, res.backup.name
    ('fixed', (('_run_Value', 'x_run_Value'),), 'run.mat.bak')
    """
    path = Path(path)
    link = path.is_symlink()
    path = existing_file(path)
    fmt, variables, new_names = _plan(path)
    renamed = _renames(variables, new_names)
    if not renamed:
        return RepairResult(path, path, "already fine", dry_run=dry_run)
    if link:
        raise ValueError(
            f"{path} is a symbolic link to {os.readlink(path)}; an in-place repair would "
            f"replace the link, not the file: repair that file itself, or a copy with --out"
        )
    st = path.stat()
    if st.st_nlink > 1:
        raise ValueError(
            f"{path} has {st.st_nlink} hard links; an in-place repair would leave the other "
            f"names holding the old file: repair a copy with --out instead"
        )
    notes = _link_notes(path, path, _external_links(path, fmt))
    if dry_run:
        return RepairResult(path, path, "fixed", renamed, dry_run=True, notes=notes)
    original = path.read_bytes()
    mode = stat.S_IMODE(st.st_mode)

    def unchanged(p: Path) -> None:
        if p.read_bytes() != original:
            raise ValueError(f"{path} changed during the repair; nothing was replaced")

    backups: list[Path] = []

    def verify_then_back_up(tmp: Path) -> None:  # the backup is made once the new file is good
        _verify(path, variables, new_names, tmp)
        backups.append(keep_copy(path))

    write_atomic(path, _renamed_content(path, fmt, variables, new_names, mark=False),
                 force=True, mode=mode, verify=verify_then_back_up, may_replace=unchanged)
    return RepairResult(path, path, "fixed", renamed, backup=backups[0], notes=notes)


def _expand(inputs: Iterable[str | os.PathLike]) -> tuple[list[Path], list[RepairResult], bool]:
    files: list[Path] = []
    failures: list[RepairResult] = []
    any_folder = False
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            any_folder = True
            try:
                found = sorted(q for q in p.iterdir()
                               if q.is_file() and q.suffix.lower() == ".mat")
            except OSError as err:  # e.g. a folder one may not list
                failures.append(RepairResult(p, None, "failed", reason=str(err)))
                continue
            if not found:
                failures.append(RepairResult(p, None, "failed", reason="no .mat files in folder"))
            files.extend(found)
        elif p.exists():
            files.append(p)
        else:
            failures.append(RepairResult(p, None, "failed", reason="no such file or folder"))
    # one file named twice (a symbolic link to it, say) is repaired once, under its own
    # name rather than the link's
    chosen: dict[Path, Path] = {}
    for f in files:
        r = f.resolve()
        if r not in chosen or (chosen[r].is_symlink() and not f.is_symlink()):
            chosen[r] = f
    return list(chosen.values()), failures, any_folder



def _out_folder(out: str | os.PathLike, dry_run: bool) -> Path:
    """Check (and, unless a dry run, create) the output folder; ValueError if unusable."""
    if str(out) == "":
        raise ValueError("--out needs a folder name, got ''")
    out_dir = Path(out)
    if os.path.lexists(out_dir) and not out_dir.is_dir():
        raise ValueError(f"out must be a folder, got the file {out_dir}")
    if dry_run:
        return out_dir
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"cannot create the output folder {out_dir}: {err.strerror}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write into the output folder {out_dir} (permission denied)")
    return out_dir



def repair_files(inputs: str | os.PathLike | Iterable[str | os.PathLike],
                 out: str | os.PathLike | None = None,
                 in_place: bool = False, dry_run: bool = False, force: bool = False,
                 progress: bool | None = None) -> list[RepairResult]:
    """Repair files and folders of .mat files (what ``python -m motorlib.matfix`` runs).

    Folders contribute their ``*.mat`` files (not sub-folders), in sorted order.
    With ``out``, each file goes to ``out/safe_file_name(file)`` (see
    :func:`plan_outputs`: no output is ever one of this run's sources); ``force``
    replaces only earlier outputs (see :func:`repair_mat`; one with other data is
    kept as ``.bak``) and never a source of this run, even through another name
    (hard or symbolic link). With
    ``in_place``, see :func:`repair_in_place`. One failing file (unreadable,
    crafted, conflicting) does not stop the others.

    Parameters
    ----------
    inputs : path-like or iterable of path-like
        Files and folders (one path alone is one input, not a sequence of characters).
    out : path-like, optional
        Output folder (created if missing, except in a dry run).
    in_place : bool
        Repair the sources in place instead (exactly one of ``out`` and
        ``in_place``).
    dry_run : bool
        Report what would change; write nothing.
    force : bool
        Replace earlier outputs (keeping a ``.bak`` of one whose data differ).
    progress : bool, optional
        Show a tqdm progress bar (on stderr); default: when a folder is given.

    Returns
    -------
    list of RepairResult
        One per file (and one per missing input or empty folder), in order.

    Raises
    ------
    ValueError
        Neither or both of ``out`` and ``in_place``; ``out`` is a file, or cannot
        be created or written to; ``inputs`` holds something that is not a path, or a
        flag is not True or False.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib, scipy.io
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> for name in ["a b.mat", "aB.mat"]:
    ...     scipy.io.savemat(folder / name, {"v": np.ones(2)})
    >>> [r.output.name for r in repair_files([folder], out=folder / "out", progress=False)]
    ['aB_1.mat', 'aB.mat']
    >>> [r.output.name for r in repair_files([folder], out=folder, force=True, progress=False)]
    ['aB_1.mat', 'aB.mat']
    """
    return list(repairs(inputs, out, in_place, dry_run, force, progress))


def repairs(inputs: str | os.PathLike | Iterable[str | os.PathLike],
            out: str | os.PathLike | None = None, in_place: bool = False,
            dry_run: bool = False, force: bool = False,
            progress: bool | None = None) -> Iterator[RepairResult]:
    """:func:`repair_files`, one result at a time, each as soon as its file is done (the
    command line prints them so). Bad arguments raise ValueError before any file is read."""
    from tqdm.auto import tqdm

    for flag, value in (("in_place", in_place), ("dry_run", dry_run), ("force", force)):
        if not isinstance(value, bool):       # "no" would count as True: a repair in place
            raise ValueError(f"repair_files: {flag} must be True or False, got {value!r}")
    if progress is not None and not isinstance(progress, bool):
        raise ValueError(f"repair_files: progress must be None, True or False, got {progress!r}")
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    elif not isinstance(inputs, Iterable):
        raise ValueError(f"repair_files: inputs must be a path or a list of paths (files and "
                         f"folders), got {type(inputs).__name__}")
    inputs = list(inputs)
    bad = [item for item in inputs if not isinstance(item, (str, os.PathLike))]
    if bad:
        raise ValueError(f"repair_files: inputs must be paths (files and folders), got {bad[0]!r}")
    if (out is None) == (not in_place):
        raise ValueError("give exactly one of out (an output folder) and in_place=True")
    files, results, any_folder = _expand(inputs)
    targets: list[Path | None] = [None] * len(files)
    protected: frozenset = frozenset()
    if out is not None:
        targets = list(plan_outputs(files, _out_folder(out, dry_run)))
        protected = frozenset(file_identity(f) for f in files if f.exists())
    show = any_folder if progress is None else progress
    yield from results
    for f, target in tqdm(list(zip(files, targets, strict=True)), desc="repairing .mat files",
                          unit="file", disable=not show, file=sys.stderr):
        try:
            if in_place:
                yield repair_in_place(f, dry_run=dry_run)
            else:
                yield _repair_to(existing_file(f), target, force, dry_run, protected)
        except (ValueError, OSError) as err:
            yield RepairResult(f, target, "failed", reason=str(err))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m motorlib.matfix`` (:func:`motorlib.matfix.cli.main`): the exit status."""
    from .cli import main as command_line

    return command_line(argv)
