"""The students' copy: a zip of the workbook's tracked files, without ``instructor/``.

The files that hold right answers or need the solutions stay out too (:data:`EXCLUDED`):
the tests of the exercise checks, of the grader and of the instructor's edition, and the
grading benchmark. A ``conftest.py`` at the top leaves the instructor's tools' doctests
uncollected where ``instructor/`` is missing, so ``make test`` runs in the copy.

Only files that git tracks go in (so no submissions, grades or build output lying in the
checkout leak out), under one top folder. Before writing, everything is checked: no
notebook cell may hold a line of the reference solutions or of a model answer, no check
cell may show a saved record other than TODO (a PASS record holds its answer), and no
other text file a line of more than 20 characters of them; otherwise nothing is written
and ValueError names the cells and files.
"""

from __future__ import annotations

import io
import subprocess
import zipfile
from pathlib import Path, PurePosixPath

from . import load_solutions, solution_lines, workbook_notebooks
from .solutions import check_statuses

__all__ = ["tracked_files", "leaks", "student_release"]

#: What students do not get: the solutions; the tests of the exercise checks, which feed
#: them right answers (a working PID loop, step metrics) to prove they PASS; the grader's
#: tests and benchmark, which grade answered notebooks; and the instructor's edition's
#: tests, which read the solutions.
EXCLUDED = ("instructor/", "tests/test_check.py", "tests/test_grade.py",
            "tests/test_instructor.py", "benchmarks/bench_grade.py")


def tracked_files(root: str | Path) -> list[PurePosixPath]:
    """The files git tracks under ``root`` that exist in the working tree, sorted."""
    root = Path(root)
    try:
        listing = subprocess.run(["git", "-C", str(root), "ls-files", "-z"], check=True,
                                 capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        raise ValueError(f"{str(root)!r} is not a git checkout (the release packs the files "
                         f"git tracks): {err}") from None
    files = [PurePosixPath(name) for name in listing.decode("utf-8").split("\0") if name]
    return sorted(f for f in files if (root / f).is_file())


def leaks(nb, lines: set[str]) -> list[str]:
    """Ids of the cells of ``nb`` whose source holds one of ``lines`` (stripped)."""
    return [cell.get("id") for cell in nb.cells
            if lines & {line.strip() for line in cell.source.splitlines()}]


def student_release(out: str | Path, root: str | Path, instructor_dir: str | Path) -> Path:
    """Write the zip ``out`` (new file) of the workbook at ``root`` for students; returns it.

    Examples
    --------
    >>> import tempfile, zipfile, pathlib
    >>> from motorlib.paths import REPO_ROOT
    >>> from motorlib.instructor import INSTRUCTOR_DIR
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     z = student_release(pathlib.Path(folder) / "w.zip", REPO_ROOT, INSTRUCTOR_DIR)
    ...     names = zipfile.ZipFile(z).namelist()
    >>> [n for n in names if n.startswith("workbook/instructor/")]
    []
    >>> "workbook/notebooks/01_theory_model.ipynb" in names
    True
    """
    import nbformat

    from ..paths import write_atomic

    root = Path(root)
    found, secret = [], set()
    for path in workbook_notebooks(root / "notebooks"):
        nb = nbformat.read(path, as_version=4)
        lines = solution_lines(nb, load_solutions(path, instructor_dir))
        secret |= {line for line in lines if len(line) > 20}
        found += [f"{path.name} cell {cell_id}" for cell_id in leaks(nb, lines)]
        found += [f"{path.name} cell {cell_id} (a saved {status} record)"
                  for cell_id, statuses in check_statuses(nb).items() for status in statuses
                  if status != "TODO"]
    released = [rel for rel in tracked_files(root) if not str(rel).startswith(EXCLUDED)]
    for rel in released:
        if rel.suffix != ".ipynb" and (text := _text(root / rel)) is not None:
            if secret & {line.strip() for line in text.splitlines()}:
                found.append(str(rel))
    if found:
        raise ValueError("refusing to release: solution text in " + ", ".join(found)
                         + " (clear those cells back to their '= None' stubs and their "
                         "check cells' outputs back to TODO, or leave the file out)")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for rel in released:
            zf.write(root / rel, str(PurePosixPath("workbook") / rel))
    return write_atomic(out, buffer.getvalue())


def _text(path: Path) -> str | None:
    """The file as UTF-8 text, or None for a binary one (a recording, an image)."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return None
