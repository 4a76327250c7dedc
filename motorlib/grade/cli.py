"""``python -m motorlib.grade``: the command line of :mod:`motorlib.grade`.

Its options, the refusal of an output it must not write (a submission, a student's
folder, a file that is no earlier output of the grader), and the run: Ctrl-C or SIGTERM
stops every kernel, removes their folders and writes no grades (exit status 130 or 143);
a second one does not cut the cleanup short, and one that comes while the grades are
written waits until both files are.
"""

from __future__ import annotations

import argparse
import glob
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from ..paths import not_an_earlier_output
from ..termination import exit_status, signals_deferred, stops_unwind
from . import (
    MEMORY_LIMIT,
    WORKBOOK,
    Submission,
    choose_sandbox,
    find_submissions,
    grade_all,
    load_workbook,
)
from .gradebook import is_gradebook, load_points, write_csv
from .reading import resolved
from .tasks import pids_group, remove_group, task_limit


def _workbook_points(workbook: str | Path) -> dict[str, float]:
    """Points per check name from the instructor's tables beside ``workbook`` (the one place
    points are set); none when there is no ``instructor/`` folder (a students' copy)."""
    from ..instructor import points_by_name, workbook_notebooks

    instructor = Path(workbook).resolve().parent / "instructor"
    if not instructor.is_dir():
        return {}
    return points_by_name(workbook_notebooks(workbook), instructor)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m motorlib.grade",
        description="Grade submitted workbook notebooks: run each in a fresh kernel in a "
                    "temporary folder, collect the motorlib.check results, write a CSV "
                    "(and an HTML summary). This RUNS THE STUDENTS' CODE: each kernel runs "
                    "in a bubblewrap sandbox where bwrap is installed, but still grade in a "
                    "throwaway account, container or VM with no secrets.")
    parser.add_argument("submissions", nargs="+", metavar="SUBMISSION",
                        help="a submitted .ipynb file, or a folder of them (one subfolder "
                             "per student, or one file per student)")
    parser.add_argument("--out", required=True, help="the CSV to write (one row per student)")
    parser.add_argument("--html", help="also write an HTML summary (table and design scatter)")
    parser.add_argument("--no-execute", dest="execute", action="store_false",
                        help="read the stored outputs instead of running the notebooks "
                             "(trusts what the students saved)")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="time limit per notebook in s (default 120)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="notebooks run at once (default: the available cores)")
    parser.add_argument("--kernel", default="python3",
                        help="Jupyter kernel to run them in (default python3)")
    parser.add_argument("--isolation", choices=["auto", "bwrap", "rlimits"], default="auto",
                        help="auto (default): each kernel in a bubblewrap sandbox where bwrap "
                             "works, else only under rlimits; bwrap: refuse to run without it")
    parser.add_argument("--memory", type=float, default=MEMORY_LIMIT / 2**30,
                        help="address space a kernel may use, in GiB (default "
                             f"{MEMORY_LIMIT / 2**30:g})")
    parser.add_argument("--workbook", default=str(WORKBOOK),
                        help="folder of the workbook's notebooks, whose check cells are put "
                             "back into every submission before it runs (default: this "
                             "workbook's notebooks/)")
    parser.add_argument("--points", help="JSON file of points per check name (default: the "
                        "[points] tables of the workbook's instructor/ folder; 1 each where "
                        "none is set)")
    parser.add_argument("--force", action="store_true",
                        help="replace the grader's own earlier output files (a .bak copy is "
                        "kept of one holding other grades or hand edits); no other file is "
                        "ever replaced")
    return parser


def _output_problem(out: Path, other: Path | None, force: bool,
                    submissions: Sequence[Submission], own: Callable[[bytes], bool],
                    what: str) -> str | None:
    """Why the grader cannot or must not write ``out``; None when it can.

    ``own`` tells an earlier output of the grader (``what``) from any other file, which
    is never replaced, whatever the flags.
    """
    target = resolved(out)
    if target is None:
        return f"{str(out)!r} is a symbolic link that leads nowhere (a loop)"
    if other is not None and target == resolved(other):
        return f"--out and --html are the same file {str(out)!r}"
    if out.is_dir():
        return f"{str(out)!r} is a folder; name the file to write"
    for sub in submissions:
        # a folder given: its subfolders are students'; a file given: its own folder may be
        root = sub.root.resolve()
        student_folder = root in target.parent.parents or (sub.named and target.parent == root)
        if target == resolved(sub.path) or student_folder:
            return f"{str(out)!r} is a submission or in a student's folder; write it elsewhere"
    if out.exists() and not force:
        return f"{str(out)!r} exists; pass --force to replace it"
    if os.path.lexists(out) and (refusal := not_an_earlier_output(out, own, what)):
        return refusal
    if not target.parent.is_dir():
        return f"the folder of {str(out)!r} does not exist"
    if not os.access(target.parent, os.W_OK | os.X_OK):
        return f"the folder of {str(out)!r} is not writable"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point; returns 0 once the files are written (rows say what failed).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     _ = (pathlib.Path(folder) / "eve.ipynb").write_text("not JSON")
    ...     main([folder, "--out", str(pathlib.Path(folder) / "g.csv"), "--no-execute"])
    graded 1 notebooks (1 not ok) -> .../g.csv
    0
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        parser.error(f"--timeout must be a finite number of seconds > 0, got {args.timeout:g}")
    if args.jobs is not None and args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if not (math.isfinite(args.memory) and args.memory > 0):
        parser.error(f"--memory must be a finite number of GiB > 0, got {args.memory:g}")
    try:
        submitted = find_submissions(args.submissions)
    except (FileNotFoundError, ValueError) as exc:
        parser.error(str(exc))
    html = Path(args.html) if args.html else None
    from .report import is_summary, write_html
    outputs = [(Path(args.out), html, is_gradebook, "grades CSV of motorlib.grade"),
               (html, None, is_summary, "summary page of motorlib.grade")]
    for out, other, own, what in outputs:
        problem = out and _output_problem(out, other, args.force, submitted, own, what)
        if problem:
            parser.error(problem)
    backups_before = _backups(Path(args.out), html)
    if args.execute:
        try:
            isolation = choose_sandbox(args.isolation, args.timeout).isolation
        except ValueError as exc:
            parser.error(str(exc))
        print(f"isolation: {isolation}; tasks per kernel: {_task_limit_here(isolation)}")
    try:
        points = load_points(args.points) if args.points else _workbook_points(args.workbook)
        workbook = load_workbook(args.workbook) if args.execute else None
        with stops_unwind():
            grades = grade_all(args.submissions, execute=args.execute, timeout=args.timeout,
                               jobs=args.jobs, kernel_name=args.kernel, progress=True,
                               isolation=args.isolation, memory=int(args.memory * 2**30),
                               workbook=workbook)
    except (FileNotFoundError, ValueError) as exc:
        parser.error(str(exc))
    except KeyboardInterrupt as stop:
        print(f"{_stopped(stop)}: the kernels were stopped and their folders removed; no grades "
              "written", file=sys.stderr)
        return exit_status(stop)
    written = []
    try:
        with stops_unwind(), signals_deferred():      # both files, or (stopped before) none
            write_csv(args.out, grades, force=args.force, points=points)
            written.append(args.out)
            if args.html:
                write_html(args.html, grades, force=args.force, points=points)
                written.append(args.html)
    except KeyboardInterrupt as stop:                    # came while they were written
        print(f"{_stopped(stop)} after the grades were written to {', '.join(written)}",
              file=sys.stderr)
        return exit_status(stop)
    bad = [g for g in grades if g.status != "ok"]
    print(f"graded {len(grades)} notebooks ({len(bad)} not ok) -> {args.out}"
          + (f", {args.html}" if args.html else ""))
    for kept in sorted(_backups(Path(args.out), html) - backups_before):
        print(f"the earlier file, which held other grades or edits, is kept as {kept}")
    return 0


def _stopped(stop: KeyboardInterrupt) -> str:
    return "terminated" if exit_status(stop) == 143 else "interrupted"


def _task_limit_here(isolation: str) -> str:
    """What will limit each kernel's tasks (:func:`motorlib.grade.tasks.task_limit`)."""
    probe = pids_group(f"motorlib-grade-probe-{os.getpid()}")
    if probe is not None:
        remove_group(probe)
    return task_limit(isolation, probe)


def _backups(*outputs: Path | None) -> set[Path]:
    """The ``NAME.bak``, ``NAME.1.bak``, ... copies next to ``outputs``."""
    return {p for out in outputs if out is not None
            for p in out.parent.glob(glob.escape(out.name) + "*.bak")}
