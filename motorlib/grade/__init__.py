"""Batch grading of submitted notebooks: ``python -m motorlib.grade SUBMISSIONS --out X.csv``.

Each submission is copied into its own temporary folder and executed there in a
fresh kernel (nbclient) with a time limit for the whole notebook, by a grading
process of its own (:mod:`motorlib.grade._run`), the kernel sandboxed (see
:mod:`motorlib.grade.sandbox`); or, with
``--no-execute``, its stored outputs are read as they are. Every check record
that :mod:`motorlib.check` left in a cell output (MIME type
:data:`motorlib.check.MIME_TYPE`) is collected. The result is a CSV with one
row per student and one column per check (its status), plus columns for the
key numbers the checks report, and optionally an HTML summary with a scatter
plot of the class's designs.

A broken submission never stops the batch: its row's ``status`` says what
happened (``ok``, ``error: <ExceptionName: first line> (cell N)``,
``timeout after N s``, ``not a notebook: <why>``, ``refused: <why>``,
``not executed``), and whatever it prints, wherever it writes it, never
reaches the grader's terminal. Check records are read as untrusted data
(:mod:`motorlib.grade.gradebook`). Ctrl-C or SIGTERM stops the whole run: the
kernels and grading processes are killed, their folders and cgroups removed, no
further submission starts, and no grades are written (exit status 130 or 143); only the
:func:`grade_all` call the signal reaches stops (one in another thread goes on).

Without bubblewrap, grading runs the students' code with the grader's rights:
see the README's "For instructors" section for where to run it.

This package is not imported by ``import motorlib`` (nbclient and nbformat
would add about a second to every student's import).

Examples
--------
>>> import nbformat, tempfile, pathlib
>>> from motorlib import grade
>>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 + 1")])
>>> with tempfile.TemporaryDirectory() as folder:
...     nbformat.write(nb, pathlib.Path(folder) / "alice.ipynb")
...     grades = grade.grade_all([folder], execute=False)
>>> [(g.student, g.status, g.records) for g in grades]
[('alice', 'not executed', [])]
"""

from __future__ import annotations

import concurrent.futures as cf
import contextvars
import functools
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..check import MIME_TYPE
from ..paths import write_atomic
from ..termination import signals_deferred
from .gradebook import notes, records, table, write_csv
from .reading import SIZE_LIMIT, describe, load, resolved, why_refused
from .restore import Workbook, counted, load_workbook
from .sandbox import ENTRY_LIMIT, Sandbox, bwrap_works, kill_group, remove_tree
from .tamper import review
from .tasks import limit_groups, memory_kills, pids_group, remove_group

__all__ = ["Submission", "Grade", "find_submissions", "grade_notebook", "grade_all",
           "choose_sandbox", "load_workbook", "table", "write_csv", "write_atomic", "main"]

#: The workbook's notebooks, whose check cells are restored into every submission.
WORKBOOK = Path(__file__).resolve().parents[2] / "notebooks"


@dataclass(frozen=True)
class Submission:
    """One submitted file, the student it belongs to and the folder it was found in.

    ``notebook`` names the notebook among the student's: its path in the
    student's folder without ``.ipynb`` (``01_theory_model``, ``old/01_theory_model``).
    ``named``: the file was named on the command line, so its folder (``root``) may be
    the student's own. ``refused``: why it is not graded (the row's status), if so.
    """

    student: str
    path: Path
    root: Path
    notebook: str
    named: bool = False
    refused: str = ""


@dataclass
class Grade:
    """What grading one submission found.

    Attributes
    ----------
    student, notebook : str
        The student's name and the notebook's file name (without ``.ipynb``).
    status : str
        ``ok``, ``error: ...``, ``timeout after N s``, ``not a notebook: ...``
        or ``not executed``.
    records : list of dict
        The check records found in the outputs, in notebook order.
    seconds : float
        Wall time spent on this submission.
    isolation : str
        Where the kernel ran: ``bwrap``, ``rlimits`` (see
        :mod:`motorlib.grade.sandbox`), ``none (not executed)``, or empty.
    notes : list of str
        What the grader ignored (malformed check records).
    """

    student: str
    notebook: str
    status: str
    records: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    isolation: str = ""
    notes: list[str] = field(default_factory=list)


def find_submissions(paths: Iterable[str | os.PathLike]) -> list[Submission]:
    """The submissions named on the command line, each with its student's name.

    A folder stands for every ``.ipynb`` below it (checkpoints skipped); a
    notebook in a subfolder belongs to the student named by that subfolder
    (``submissions/alice/01_theory_model.ipynb`` is alice's), one directly in
    it to the student named by the file (``submissions/alice.ipynb``); a
    student folder without any ``.ipynb`` is a submission too (graded as
    ``not a notebook``), and so is anything else named ``*.ipynb`` (a FIFO,
    a symbolic link: :func:`grade_notebook` says what it is, or refuses it). A
    file named directly belongs to the student named by its file name, or by its
    folder when several named files share a file name (``*/01_theory_model.ipynb``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     root = pathlib.Path(folder)
    ...     for name in ["bob.ipynb", "carol/01_x.ipynb", "carol/02_y.ipynb"]:
    ...         (root / name).parent.mkdir(exist_ok=True)
    ...         _ = (root / name).write_text("{}")
    ...     found = find_submissions([root])
    >>> [(s.student, s.path.name) for s in found]
    [('bob', 'bob.ipynb'), ('carol', '01_x.ipynb'), ('carol', '02_y.ipynb')]
    """
    found: list[Submission] = []
    files: list[Path] = []
    for item in map(Path, paths):
        if item.is_dir():
            students = set()
            for nb in sorted(item.rglob("*.ipynb")):
                rel = nb.relative_to(item)
                if ".ipynb_checkpoints" in rel.parts or (nb.is_dir() and not nb.is_symlink()):
                    continue
                student = rel.parts[0] if len(rel.parts) > 1 else nb.stem
                inside = rel.with_suffix("").parts[1:] or (nb.stem,)
                students.add(rel.parts[0])
                found.append(Submission(student, nb, item, "/".join(inside)))
            for folder in sorted(item.iterdir()):   # a student folder without a notebook
                if folder.is_dir() and folder.name not in students | {".ipynb_checkpoints"} \
                        and not folder.name.startswith("."):
                    # a link to a folder here is not searched: the folder itself is
                    # (one to a folder elsewhere is refused as such when graded)
                    target = resolved(folder)
                    linked = "refused: a symbolic link to a folder" if folder.is_symlink() and (
                        target is not None and item.resolve() in target.parents) else ""
                    found.append(Submission(folder.name, folder, item, "", refused=linked))
        elif item.exists() or item.is_symlink():
            files.append(item)
        else:
            raise FileNotFoundError(f"submission {str(item)!r} does not exist")
    names = [f.name for f in files]
    for f in files:
        shared = names.count(f.name) > 1
        found.append(Submission(f.parent.resolve().name if shared else f.stem, f, f.parent,
                                f.stem, named=True))
    kept = []
    for sub in found:
        twins = [s for s in found if (s.student, s.notebook) == (sub.student, sub.notebook)]
        if len(twins) == 1:
            kept.append(sub)
        elif any(s.named for s in twins) or len({s.root for s in twins}) > 1:
            # the command line names one notebook twice: the instructor's to fix, at once
            raise ValueError(f"submissions {[str(s.path) for s in twins]} are all student "
                             f"{sub.student!r}'s notebook {sub.notebook!r}; pass only one "
                             "of them")
        elif sub is twins[0]:     # a student's own layout: one row says so, the rest go on
            names = ", ".join(sorted(repr(str(s.path.relative_to(s.root))) for s in twins))
            kept.append(replace(sub, refused=f"refused: {names} are all this student's "
                                             f"notebook {sub.notebook!r}; keep one of them"))
    return kept


def _first_error(nb: dict) -> str | None:
    """``error: Name: first line (cell N)`` for the first error output, if any."""
    for index, cell in enumerate(nb.get("cells", []), start=1):
        for output in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            if output.get("output_type") == "error":
                name = str(output.get("ename", "Error"))[:80]
                value = str(output.get("evalue", "")).strip().splitlines()
                text = f"{name}: {value[0][:200]}" if value else name
                return f"error: {text} (cell {index})"
    return None


#: Characters of printed text (each of stdout, stderr) a graded notebook may send.
OUTPUT_LIMIT = 2_000_000

#: Seconds a kernel may take to start, and the grading process to read and write, on
#: top of the notebook's time limit (a loaded machine starts kernels slowly).
STARTUP_LIMIT = 90.0

#: Address space a graded kernel may use (bytes), unless told otherwise.
MEMORY_LIMIT = 4 * 2**30

#: The event that stops the :func:`grade_all` whose worker thread reads it: set when Ctrl-C
#: or SIGTERM (which reach the main thread only) stops that call; its grading processes
#: end and no submission of it starts. One per call: another call in another thread goes on.
_STOP: contextvars.ContextVar[threading.Event | None] = contextvars.ContextVar(
    "motorlib_grade_stop", default=None)

def _execute(nb, sandbox: Sandbox, timeout: float, kernel_name: str,
             protected: Sequence[str] = ()):
    """Run ``nb`` in a grading process of its own (see :mod:`._run`); status, outputs and
    notes (the memory limit reached).

    The grading process and the kernel each lead a process session; whatever
    happens, both are killed and their folder removed afterwards. A grading
    process killed by a signal (by the notebook itself, or by a classmate's)
    is run once more before the row says so. The outputs of the ``protected``
    cells (the restored check cells) can be neither cleared nor updated.
    """
    for _attempt in (1, 2):
        stopped: list[int] = []
        status, executed, killed = _execute_once(nb, sandbox, timeout, kernel_name, protected,
                                                 stopped)
        if killed is None:
            notes = [f"the kernel's processes reached the memory limit ({sandbox.memory / 2**30:g}"
                     f" GiB in all): {stopped[0]} of them {'was' if stopped[0] == 1 else 'were'}"
                     f" stopped"] if stopped and stopped[0] else []   # why a worker died
            return status, executed, notes
    return f"error: the grading process was killed by {killed}, twice", None, []


def _execute_once(nb, sandbox: Sandbox, timeout: float, kernel_name: str,
                  protected: Sequence[str], stopped: list[int]):
    """One run of :func:`_execute`; ``stopped`` gets how many processes the kernel's memory
    cgroup stopped at its limit."""
    import nbformat

    stop = _STOP.get() or threading.Event()          # the main thread's: never set
    if stop.is_set():
        return "interrupted", None, None
    job = Path(tempfile.mkdtemp(prefix="motorlib-grade-"))
    process = None
    # the kernel's cgroups: tasks, RAM and CPU (none where the grader can make no cgroup)
    groups = list(dict.fromkeys([g for g in [pids_group(job.name)] if g is not None]
                                + limit_groups(job.name, sandbox.memory)))
    try:
        work = job / "work"
        work.mkdir()
        nbformat.write(nb, work / "submission.ipynb")
        task = {"mime": MIME_TYPE, "timeout": timeout, "kernel": kernel_name,
                "output_limit": OUTPUT_LIMIT, "startup_timeout": STARTUP_LIMIT,
                "prefix": sandbox.wrap([], work, groups), "env": sandbox.environment(work),
                "protected": list(protected), "preload": ["motorlib"],
                "memory": sandbox.memory, "disk": sandbox.disk, "entries": ENTRY_LIMIT,
                "groups": [str(g) for g in groups]}
        (job / "task.json").write_text(json.dumps(task))
        runner = [sys.executable, "-P", str(Path(__file__).with_name("_run.py")), str(job)]
        with open(job / "runner.log", "wb") as log:
            process = subprocess.Popen(runner, stdin=subprocess.DEVNULL, stdout=log,
                                       stderr=log, start_new_session=True, cwd=job)
        deadline = time.monotonic() + timeout + 2 * STARTUP_LIMIT
        while process.poll() is None:        # the main thread's Ctrl-C ends the wait too
            if stop.wait(0.05):
                return "interrupted", None, None
            if time.monotonic() > deadline:
                return f"timeout after {timeout:g} s", None, None
        if process.returncode < 0:
            return "", None, signal.Signals(-process.returncode).name
        result_file = job / "result.json"
        if not result_file.is_file() or result_file.stat().st_size > 100 * SIZE_LIMIT:
            return f"error: the grading process failed (exit {process.returncode})", None, None
        result = json.loads(result_file.read_text())
        executed = nbformat.from_dict(result["notebook"]) if result["notebook"] else None
        return str(result["status"]), executed, None
    finally:
        with signals_deferred():            # a second Ctrl-C waits until all is removed
            if process is not None:
                kill_group(process.pid)
                process.wait()
            pid_file = job / "kernel.pid"
            if pid_file.is_file():
                kill_group(int(pid_file.read_text()))
            stopped.append(memory_kills(groups))
            for group in groups:
                remove_group(group)
            remove_tree(job)


def grade_notebook(path: str | os.PathLike, student: str | None = None, *, execute: bool = True,
                   timeout: float = 120.0, kernel_name: str = "python3",
                   sandbox: Sandbox | None = None, root: str | os.PathLike | None = None,
                   workbook: Workbook | None = None) -> Grade:
    """Grade one submission: execute it in a sandboxed kernel (or read it), collect checks.

    The submitted file is never modified: a copy is executed in a fresh
    temporary folder, the kernel's working folder, which is removed
    afterwards. Whatever the submission does, the result is a :class:`Grade`
    whose ``status`` says what happened; only a bad ``timeout`` raises.

    Parameters
    ----------
    path : path-like
        The submitted file.
    student : str, optional
        The student's name (default: the file name without ``.ipynb``).
    execute : bool
        Run the notebook (True) or read its stored outputs (False).
    timeout : float
        Time limit (s) for executing the whole notebook, > 0 and finite.
    kernel_name : str
        The Jupyter kernel to run it in (the grader's, not the one the notebook names).
    sandbox : Sandbox, optional
        Where the kernel runs (default: :func:`sandbox` ``("auto")``).
    root : path-like, optional
        The submissions folder (default: the file's folder); a symbolic link
        to anything outside it is refused unread.
    workbook : Workbook, optional
        The workbook (:func:`load_workbook`) whose check cells are restored
        into the submission before it runs (:mod:`motorlib.grade.restore`);
        then only their outputs count, and a notebook that matches none of
        the workbook's is refused. Without it (and with ``execute=False``)
        every check record in the notebook counts: they can be forged.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     bad = pathlib.Path(folder) / "dave.ipynb"
    ...     _ = bad.write_text("my homework")
    ...     print(grade_notebook(bad, execute=False).status)
    not a notebook: Notebook does not appear to be JSON: JSONDecodeError: Expecting value: ...
    """
    _check_timeout(timeout)
    path = Path(path)
    root = Path(root) if root is not None else path.parent
    start = time.perf_counter()
    grade = Grade(student or path.stem, path.stem, "ok")
    refusal = why_refused(path, root)
    if refusal is not None:
        grade.status = refusal
        return grade
    if path.is_dir():
        grade.notebook = ""
        files = sorted(p.name for p in path.rglob("*") if p.is_file())
        grade.status = f"not a notebook: no .ipynb file in {path.name}/ " + (
            f"({len(files)} other files: {', '.join(files[:3])}{', ...' if files[3:] else ''})"
            if files else "(empty)")
        return grade
    nb, problem = load(path)
    reference = workbook.match(nb, path.stem) if workbook and nb is not None and execute \
        else None
    if nb is None:
        grade.status = problem
    elif execute and workbook and reference is None:
        grade.status = "refused: not one of the workbook's notebooks (no cell id or name shared)"
        nb = None
    elif execute:
        if reference is not None:
            flagged = review(nb, reference.nb)            # the cells as the student saved them
            nb, grade.notes = reference.restore(nb)
            grade.notes += flagged
        sandbox = sandbox or choose_sandbox("auto", timeout)
        grade.isolation = sandbox.isolation
        try:
            grade.status, nb, stopped = _execute(nb, sandbox, timeout, kernel_name,
                                                 reference.check_ids if reference else ())
            grade.notes += stopped
        except Exception as exc:  # any failure becomes this row's status
            grade.status, nb = f"error: {describe(exc)}", None
        if grade.status == "ok":
            grade.status = _first_error(nb) or "ok"
    else:
        grade.isolation = "none (not executed)"
        executed = any(c.get("execution_count") for c in nb.cells if c.cell_type == "code")
        grade.status = _first_error(nb) or ("ok" if executed else "not executed")
    if nb is not None and reference is not None:
        grade.records, problems, elsewhere = counted(nb, reference, records)
        # what a whole check cell did (stopped, forged, over budget) is said as it is; the
        # rest are records ignored one by one
        cells = list(dict.fromkeys(p for p in problems if p.startswith("a check cell")))
        grade.notes += notes([p for p in problems if p not in cells]) + cells + (
            [f"{elsewhere} check records shown outside the workbook's check cells counted "
             "for nothing"] if elsewhere else [])
    elif nb is not None:
        grade.records, problems = records(nb, MIME_TYPE)
        grade.notes += notes(problems)
    grade.seconds = time.perf_counter() - start
    return grade


def choose_sandbox(isolation: str, timeout: float, memory: int = MEMORY_LIMIT,
                   hidden: Sequence[Path] = ()) -> Sandbox:
    """The :class:`Sandbox` for ``isolation``: ``auto`` (bwrap where it works), ``bwrap``
    (an error where it does not) or ``rlimits``; CPU time limited to what the time
    limits allow.

    Examples
    --------
    >>> choose_sandbox("rlimits", 60.0).cpu      # 60 s + twice STARTUP_LIMIT
    240
    """
    if isolation == "auto":
        isolation = "bwrap" if bwrap_works() else "rlimits"
    elif isolation == "bwrap" and not bwrap_works():
        raise ValueError("isolation 'bwrap' asked for, but bwrap is not installed or cannot "
                         "create namespaces here (Debian: apt-get install bubblewrap)")
    if not (isinstance(memory, int) and memory > 0):
        raise ValueError(f"memory must be a positive number of bytes, got {memory!r}")
    return Sandbox(isolation, memory=memory, cpu=math.ceil(timeout + 2 * STARTUP_LIMIT),
                   hidden=tuple(hidden))


def _check_timeout(timeout: float) -> None:
    if not (isinstance(timeout, int | float) and math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"timeout must be a finite number of seconds > 0, got {timeout!r}")


def _grade_one(submission: Submission, **options) -> Grade:
    if submission.refused:
        return Grade(submission.student, submission.notebook, submission.refused)
    try:
        grade = grade_notebook(submission.path, submission.student, root=submission.root,
                               **options)
    except Exception as exc:  # the batch goes on; the row says what happened
        grade = Grade(submission.student, "", f"error: grading failed: {describe(exc)}")
    grade.notebook = submission.notebook
    return grade


def grade_all(paths: Iterable[str | os.PathLike], *, execute: bool = True,
              timeout: float = 120.0, jobs: int | None = None, kernel_name: str = "python3",
              progress: bool = False, isolation: str = "auto",
              memory: int = MEMORY_LIMIT, workbook: Workbook | None = None) -> list[Grade]:
    """Grade every submission under ``paths`` (see :func:`find_submissions`), in parallel.

    ``jobs`` notebooks (default: the available cores) are graded at once, each
    in a grading process and a kernel of its own (see :func:`grade_notebook`
    and :mod:`motorlib.grade.sandbox`); the grades come back in submission
    order. With a ``workbook``, its check cells are restored into every
    submission that is executed (see :func:`grade_notebook`).

    Examples
    --------
    >>> import nbformat, tempfile, pathlib
    >>> from motorlib import check
    >>> record = check.CheckResult("K", "FAIL", "FAIL K", 20.0).record()
    >>> cell = nbformat.v4.new_code_cell("...", execution_count=1, outputs=[
    ...     nbformat.v4.new_output("display_data", data={check.MIME_TYPE: record})])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     nbformat.write(nbformat.v4.new_notebook(cells=[cell]),
    ...                    pathlib.Path(folder) / "bob.ipynb")
    ...     [bob] = grade_all([folder], execute=False)
    >>> bob.status, [(r["check"], r["status"], r["answer"]) for r in bob.records]
    ('ok', [('K', 'FAIL', 20.0)])
    """
    submissions = find_submissions(paths)
    if execute and workbook is not None:
        submissions = _one_copy_each(submissions, workbook)
    if jobs is None:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    _check_timeout(timeout)
    options = {"execute": execute, "timeout": timeout, "kernel_name": kernel_name,
               "workbook": workbook}
    if execute:
        # the submissions (no notebook reads a classmate's) and the solutions
        hidden = {s.root.resolve() for s in submissions} | set(_instructor_folders(workbook))
        options["sandbox"] = choose_sandbox(isolation, timeout, memory, hidden=sorted(hidden))
    task = functools.partial(_grade_one, **options)
    if not execute or jobs == 1 or len(submissions) <= 1:
        return list(_progress(map(task, submissions), len(submissions), progress))
    stop = threading.Event()

    def submit(pool: cf.Executor, submission: Submission) -> cf.Future:
        context = contextvars.copy_context()          # one per task: a context runs once
        context.run(_STOP.set, stop)
        return pool.submit(context.run, task, submission)

    with cf.ThreadPoolExecutor(max_workers=min(jobs, len(submissions))) as pool:
        futures = [submit(pool, s) for s in submissions]
        try:
            return list(_progress((f.result() for f in futures), len(futures), progress))
        except BaseException:         # Ctrl-C, SIGTERM: stop the running ones, start none
            stop.set()
            with signals_deferred():
                pool.shutdown(cancel_futures=True)    # waits for their cleanup
            raise


def _one_copy_each(submissions: list[Submission], workbook: Workbook) -> list[Submission]:
    """The submissions, a student's copies of one workbook notebook refused together.

    Copies (``exercise.ipynb`` and ``exercise (1).ipynb``, Jupyter's ``-Copy1``: each holds
    most of the notebook's check cells, by id) would each score the notebook's checks,
    adding its points up twice; as for two files of one name, one row says which files to
    keep one of, and none is graded.
    """
    copies: dict[tuple[str, str], list[Submission]] = {}
    for sub in submissions:
        if sub.refused or sub.path.is_dir() or why_refused(sub.path, sub.root):
            continue
        nb, _ = load(sub.path)
        reference = workbook.match(nb, sub.path.stem) if nb is not None else None
        # a copy holds most of the notebook's check cells, by id (a name alone, or a cell
        # pasted into a scratch notebook, makes no copy)
        ids = {c.get("id") for c in nb.cells} if nb is not None else set()
        if reference is not None and 2 * len(ids & set(reference.check_ids)) > len(
                reference.check_ids):
            copies.setdefault((sub.student, reference.name), []).append(sub)
    kept = []
    for sub in submissions:
        group = next((g for g in copies.values() if sub in g), [sub])
        if len(group) == 1:
            kept.append(sub)
        elif sub is group[0]:
            names = ", ".join(repr(str(s.path.relative_to(s.root))) for s in group)
            name = next(k[1] for k, g in copies.items() if g is group)
            kept.append(replace(sub, notebook=name, refused=(
                f"refused: {names} are all copies of the workbook's {name!r}, whose points "
                "would count once for each; keep one of them")))
    return kept


def _progress(iterator, total: int, enabled: bool):
    if not enabled:
        return iterator
    from tqdm import tqdm
    return tqdm(iterator, total=total, unit="notebook", desc="grading", file=sys.stderr)


def _instructor_folders(workbook: Workbook | None) -> list[Path]:
    """The instructor's folder beside the workbook graded against (reference solutions),
    which no kernel may see; the sandbox hides this repository's in any case."""
    if workbook is None or workbook.folder is None:
        return []
    folder = workbook.folder.parent / "instructor"
    return [folder] if folder.is_dir() else []


from .cli import main  # noqa: E402  (the command line uses the functions above)
