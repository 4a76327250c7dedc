"""The solved edition: each notebook with its reference answers, executed; every check PASSes.

Examples
--------
>>> import nbformat
>>> from motorlib import instructor
>>> from motorlib.instructor.solutions import solved
>>> nb = nbformat.v4.new_notebook(cells=[
...     nbformat.v4.new_code_cell("# ANSWER\\nx = None", id="a1"),
...     nbformat.v4.new_markdown_cell("**2.** (discussion) Why 2?", id="m1")])
>>> sol = instructor.Solutions("demo", answers={"a1": "x = 2.0\\n"}, discussions={
...     "2": instructor.Discussion("Why", "Because.", ("says because",))})
>>> [c.source for c in solved(nb, sol).cells]      # doctest: +NORMALIZE_WHITESPACE
['# ANSWER\\nx = None\\nx = 2.0', '**2.** (discussion) Why 2?',
 '**Model answer to question 2** (1 point)\\n\\nBecause.\\n\\n*A full answer:*\\n\\n- says because']
"""

from __future__ import annotations

import copy
from pathlib import Path

from . import CELL_TIMEOUT, Discussion, Solutions, answer_cells, check_cells, verify

__all__ = ["solved", "model_answer_markdown", "execute", "check_statuses", "problems",
           "build_solutions"]


def _answer_source(stub: str, code: str) -> str:
    """The answer cell's stub (``x = None``, given imports) followed by the reference ``code``."""
    return f"{stub.rstrip()}\n{code.strip()}"


def model_answer_markdown(number: str, d: Discussion) -> str:
    """The model answer and rubric of question ``number`` as a Markdown cell's text."""
    unit = "point" if d.points == 1 else "points"
    rubric = "\n".join(f"- {item}" for item in d.rubric)
    return (f"**Model answer to question {number}** ({d.points:g} {unit})\n\n{d.answer}\n\n"
            f"*A full answer:*\n\n{rubric}")


def solved(nb, solutions: Solutions, *, model_answers: bool = True):
    """A copy of ``nb`` with the reference answers added below the stubs of its answer cells.

    With ``model_answers``, a Markdown cell with the model answer and rubric follows
    the cell of each discussion question. Raises ValueError (:func:`~motorlib.instructor.verify`)
    when the notebook and its solutions do not match.
    """
    import nbformat

    from . import discussion_questions

    verify(nb, solutions)
    nb = copy.deepcopy(nb)
    for cell in answer_cells(nb):
        cell.source = _answer_source(cell.source, solutions.answers[cell.id])
    if model_answers:
        after: dict[str, list[str]] = {}
        for q in discussion_questions(nb):
            after.setdefault(q.cell_id, []).append(q.number)
        cells = []
        for cell in nb.cells:
            cells.append(cell)
            for number in after.get(cell.get("id"), []):
                cells.append(nbformat.v4.new_markdown_cell(
                    model_answer_markdown(number, solutions.discussions[number]),
                    id=f"model-answer-{number}"))
        nb.cells = cells
    return nb


def execute(nb, folder: str | Path, *, timeout: int = CELL_TIMEOUT):
    """Execute ``nb`` in place in a fresh ``python3`` kernel with ``folder`` as working folder.

    A cell that raises does not stop the run; the error stays in its outputs. ``timeout``
    (s) bounds each cell, so that a kernel that stops answering ends the run.
    """
    import nbclient

    nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=True,
                            resources={"metadata": {"path": str(folder)}}).execute()
    return nb


def check_statuses(nb) -> dict[str, list[str]]:
    """Check cell id -> the statuses of the check records in its outputs."""
    from ..check import MIME_TYPE

    return {cell.id: [out["data"][MIME_TYPE]["status"] for out in cell.get("outputs", [])
                      if MIME_TYPE in out.get("data", {})]
            for cell in check_cells(nb)}


def problems(nb) -> list[str]:
    """What keeps an executed solved notebook from being right: errors, checks not PASSing."""
    found = []
    for index, cell in enumerate(nb.cells, start=1):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                found.append(f"cell {index} ({cell.get('id')}) raised {out.get('ename')}: "
                             f"{str(out.get('evalue', '')).splitlines()[:1]}")
    for cell_id, statuses in check_statuses(nb).items():
        if not statuses:
            found.append(f"check cell {cell_id} left no check record")
        elif any(s != "PASS" for s in statuses):
            # the check's own line says which answer and why ("TODO tau_e: not answered yet")
            cell = next(c for c in nb.cells if c.get("id") == cell_id)
            said = [line for out in cell.get("outputs", []) for line in
                    "".join(out.get("text") or out.get("data", {}).get("text/plain", ""))
                    .splitlines() if line and not line.startswith("PASS")]
            found.append(f"check cell {cell_id}: {', '.join(statuses)}"
                         + (f" ({said[0][:200]})" if said else ""))
    return found


def build_solutions(notebooks: list[Path], instructor_dir: Path, out: Path) -> list[Path]:
    """Solve, execute and write every notebook into the new folder ``out``.

    Raises ValueError, after writing every notebook, when any check of the solved
    edition does not PASS or a cell raises (a wrong reference or a wrong check).
    """
    import nbformat

    from ..paths import write_atomic
    from . import load_solutions

    editions = [(path, solved(nbformat.read(path, as_version=4),
                              load_solutions(path, instructor_dir))) for path in notebooks]
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{str(out)!r} exists; the solved edition is written into a new "
                              "folder")
    out.mkdir(parents=True)
    written, failures = [], []
    for path, nb in editions:
        execute(nb, path.parent)
        written.append(write_atomic(out / path.name, nbformat.writes(nb).encode("utf-8")))
        failures += [f"{path.name}: {p}" for p in problems(nb)]
    if failures:
        raise ValueError("the solved edition does not pass: " + "; ".join(failures))
    return written
