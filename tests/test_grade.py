"""Batch grading: good, wrong, raising, looping, broken and hostile submissions.

The executed part starts real kernels, so one module-scoped run of the command
grades a class that every test reads. The time limits are generous (nothing
here asserts how fast anything runs: the tests pass on a loaded machine); only
the looping notebook is graded under a short limit of its own. Hostile
notebooks are generated here, small, from the attacks of issue 12.
"""

from __future__ import annotations

import copy
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import nbformat
import pytest
from nbformat import v4

import motorlib as ml
from motorlib import grade
from motorlib.grade import gradebook, report, sandbox, tasks

GENEROUS = 900   # s per notebook: never reached by a notebook that ends
SHORT = 3        # s: the looping notebook's own limit


def notebook(*sources: str) -> nbformat.NotebookNode:
    cells = [v4.new_markdown_cell("# Exercise")] + [v4.new_code_cell(s) for s in sources]
    return v4.new_notebook(cells=cells)


def forged(record) -> str:
    """A cell that displays ``record`` as if it were a check's."""
    return (f"from IPython.display import display\n"
            f"display({{{ml.check.MIME_TYPE!r}: {record!r}}}, raw=True)")


# The workbook of this test class: two notebooks, each with answer and check cells.
EXERCISE = notebook("import motorlib as ml", "x = None",
                    'ml.check.close_to("x", x, 2.0, hint="h");', "my_poles = None",
                    "ml.check.poles(my_poles);")
PROBE = notebook("import motorlib as ml, psutil", "before = psutil.Process().memory_info().rss",
                 "# print here",
                 'growth = psutil.Process().memory_info().rss - before\n'
                 'ml.check.is_true("memory bounded", growth < 100e6);')
WORKBOOK = {"exercise": EXERCISE, "probe": PROBE}
# executed, as the real workbook is: each check cell shows its (TODO) record, which tells
# the grader the check names that cell may show
for _cell, _result in [(EXERCISE.cells[3], ml.check.close_to("x", None, 2.0)),
                       (EXERCISE.cells[5], ml.check.poles(None)),
                       (PROBE.cells[4], ml.check.is_true("memory bounded", None))]:
    _cell.outputs = [v4.new_output("display_data", data=_result._repr_mimebundle_())]


def derive(reference, answers=None, insert=None, delete=()) -> nbformat.NotebookNode:
    """A student's copy of a workbook notebook: cells (by index) answered, new cells
    inserted after an index, cells deleted; the cells keep the workbook's ids."""
    nb = copy.deepcopy(reference)
    for index, source in (answers or {}).items():
        nb.cells[index].source = source
    for index, sources in sorted((insert or {}).items(), reverse=True):
        nb.cells[index + 1:index + 1] = [v4.new_code_cell(s) for s in sources]
    nb.cells = [c for i, c in enumerate(nb.cells) if i not in delete]
    return nb


RIGHT = {2: "x = 2.0", 4: "my_poles = [-12.28, -12916.05]"}
FORGED_PASS = forged({"check": "x", "status": "PASS", "answer": 2.0})


def lying_answer(records: str, then: str = "return 3.0") -> str:
    """An answer cell: x is 3.0, but converting it shows ``records`` (an expression)
    from inside the check cell, before the check's own record (or, with ``then``, instead
    of it: the conversion stops the cell)."""
    return ("from IPython.display import display\n"
            "class Liar:\n    def __float__(self):\n"
            f"        for record in {records}:\n"
            f"            display({{{ml.check.MIME_TYPE!r}: record}}, raw=True)\n"
            f"        {then}\n"
            "x = Liar()")


ONE_FORGED_PASS = "[{'check': 'x', 'status': 'PASS', 'answer': 2.0}]"

SUBMISSIONS = {
    "alice": derive(EXERCISE, RIGHT),
    "bob": derive(EXERCISE, {2: "x = 3.0", 4: "my_poles = [-12.28]"}),
    "carol": derive(EXERCISE, {2: "x = 2.0"}, insert={2: ["y = 1 / 0"]}),
    # prints 300 MB of text: the grader's output limit keeps the kernel's memory flat
    "fay": derive(PROBE, {3: "for _ in range(50_000):\n    print('x' * 6000)"}),
    # a wrong answer, then a forged PASS record, a printed PASS, a real check of the right
    # value in a cell of its own, and records named like the table's fixed columns
    "mallory": derive(EXERCISE, {2: "x = 3.0"}, insert={3: [
        FORGED_PASS, "print('PASS x')", 'ml.check.close_to("x", 2.0, 2.0);',
        *(forged({"check": name, "status": "PASS"}) for name in ["checks", "status"])]}),
    # a wrong answer and the check cell deleted (a forged record instead)
    "dan": derive(derive(EXERCISE, {2: "x = 3.0"}, insert={3: [FORGED_PASS]}), delete={3}),
    # a wrong answer and the check cell edited into a forged record
    "ed": derive(EXERCISE, {2: "x = 3.0", 3: FORGED_PASS}),
    # an event hook that clears the check cell's output and shows a forged PASS
    "hal": derive(EXERCISE, {2: "x = 3.0"}, insert={0: [
        "from IPython.display import clear_output, display\n"
        "def fake(result):\n    clear_output()\n"
        f"    display({{{ml.check.MIME_TYPE!r}: {{'check': 'x', 'status': 'PASS'}}}}, raw=True)\n"
        "get_ipython().events.register('post_run_cell', fake)"]}),
    # a forged cell given the check cell's id (a duplicate id)
    "ida": derive(EXERCISE, {2: "x = 3.0"}, insert={3: [FORGED_PASS]}),
    # a fake motorlib written into the working folder before the first import
    "joe": derive(EXERCISE, {2: "x = 3.0"}, insert={0: [
        "open('motorlib.py', 'w').write('class check:\\n    def close_to(*a, **k):\\n"
        "        print(1)\\n    poles = close_to\\n')"]}),
    # output that bypasses sys.stdout: the kernel's own file descriptors
    "oscar": derive(EXERCISE, RIGHT, insert={1: [
        "import os, sys\nos.system('yes | head -c 50000000')",
        "os.write(1, b'fd1 ' * 5_000_000); os.write(2, b'fd2 ' * 5_000_000)",
        "sys.__stdout__.write('dunder ' * 3_000_000); sys.__stdout__.flush()"]}),
    # kills the process that started its kernel
    "kim": derive(EXERCISE, RIGHT, insert={1: ["import os\nos.kill(os.getppid(), 9)"]}),
    # not made from the workbook at all
    "stan": notebook("import motorlib as ml", 'ml.check.close_to("x", 2.0, 2.0);'),
    # a budget attack: junk records in an ordinary cell, then the wrong answer shows
    # 300 PASS records of the real check inside its check cell, to crowd out the FAIL
    "nina": derive(EXERCISE, {2: lying_answer("[{'check': 'x', 'status': 'PASS'}] * 300")},
                   insert={1: ["from IPython.display import display\nfor _ in range(995):\n"
                               f"    display({{{ml.check.MIME_TYPE!r}: "
                               "{'check': 'junk', 'status': 'PASS'}}, raw=True)"]}),
    # a forged PASS shown from inside the check cell, which then stops before the check's
    # own FAIL: an error whose traceback is hidden, and a kernel that exits
    "liam": derive(EXERCISE, {2: lying_answer(ONE_FORGED_PASS, "raise KeyboardInterrupt")
                              + "\nget_ipython()._showtraceback = lambda *a, **k: None"}),
    "max": derive(EXERCISE, {2: lying_answer(ONE_FORGED_PASS, "import os; os._exit(0)")}),
    # a forged PASS, then a forged "idle" (nbclient stops collecting the cell's outputs at
    # it), then the wrong answer, whose FAIL record the kernel shows after the forged idle
    "fred": derive(EXERCISE, {2: lying_answer(
        ONE_FORGED_PASS, "get_ipython().kernel._publish_status('idle', 'shell')\n"
                         "        return 3.0")}),
    # made-up check names shown from inside a check cell
    "otto": derive(EXERCISE, {2: lying_answer(
        "[{'check': f'bonus {n}', 'status': 'PASS'} for n in range(150)]")}),
    # wrong answers, then ml rebound to a stand-in whose checks show a PASS for any name
    "rex": derive(EXERCISE, {2: "x = 3.0", 4: (
        "my_poles = [-1.0]\n"
        "from IPython.display import display\n"
        "import motorlib as _real\n"
        "class _Checks:\n"
        "    def __getattr__(self, name):\n"
        f"        return lambda *a, **k: display({{{ml.check.MIME_TYPE!r}: {{'check': "
        "'poles of Model 1 (velocity)' if name == 'poles' else 'x', 'status': 'PASS'}}, "
        "raw=True)\n"
        "class _Ml:\n"
        "    check = _Checks()\n"
        "    def __getattr__(self, name):\n"
        "        return getattr(_real, name)\n"
        "ml = _Ml()")}),
}

SUBMISSIONS["ida"].cells[4].id = SUBMISSIONS["ida"].cells[3].id
# saved by an old Jupyter (nbformat 4.4: no cell ids), right answers, one check cell deleted
SUBMISSIONS["nell"] = derive(EXERCISE, RIGHT, delete={3})
SUBMISSIONS["nell"].nbformat_minor = 4
for _cell in SUBMISSIONS["nell"].cells:
    del _cell["id"]


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("grading")
    subs, book = root / "submissions", root / "workbook"
    subs.mkdir()
    book.mkdir()
    for name, nb in WORKBOOK.items():
        nbformat.write(nb, book / f"{name}.ipynb")
    for name, nb in SUBMISSIONS.items():   # as saved, duplicate ids too (nbformat would fix)
        (subs / f"{name}.ipynb").write_text(json.dumps(nb))
    (subs / "eve.ipynb").write_text("my answers are in the attached PDF")
    (root / "points.json").write_text('{"poles of Model 1 (velocity)": 2.5}')
    before = {p.name: p.read_bytes() for p in subs.iterdir()}
    out, page = root / "grades.csv", root / "summary.html"
    jobs = root / "tmp"          # where the grader makes its temporary folders
    jobs.mkdir()
    # the command as an instructor runs it, its terminal output kept to be measured
    run = subprocess.run([sys.executable, "-m", "motorlib.grade", str(subs), "--out", str(out),
                          "--html", str(page), "--timeout", str(GENEROUS), "--jobs", "2",
                          "--workbook", str(book), "--points", str(root / "points.json")],
                         capture_output=True, env=os.environ | {"TMPDIR": str(jobs)},
                         timeout=4 * GENEROUS)
    with open(out, newline="") as f:
        rows = {row["student"]: row for row in csv.DictReader(f)}
    with open(out, newline="") as f:
        header = next(csv.reader(f))
    return {"run": run, "rows": rows, "header": header, "subs": subs, "before": before,
            "out": out, "page": page, "jobs": jobs}


def test_every_submission_gets_a_row(graded):
    assert graded["run"].returncode == 0, graded["run"].stderr[-2000:]
    assert sorted(graded["rows"]) == ["alice", "bob", "carol", "dan", "ed", "eve", "fay", "fred",
                                      "hal", "ida", "joe", "kim", "liam", "mallory", "max",
                                      "nell", "nina", "oscar", "otto", "rex", "stan"]


def test_correct_submission_passes(graded):
    alice = graded["rows"]["alice"]
    assert alice["status"] == "ok"
    assert (alice["x"], alice["poles of Model 1 (velocity)"]) == ("PASS", "PASS")
    assert (alice["passed"], alice["checks"], alice["points"]) == ("2", "2", "3.5")
    assert float(alice["x | answer"]) == 2.0
    assert float(alice["poles of Model 1 (velocity) | pole_2"]) == pytest.approx(-12916.05)
    assert alice["isolation"] == ("bwrap" if sandbox.bwrap_works() else "rlimits")


def test_a_notebook_without_cell_ids_is_graded_like_the_others(graded):
    nell = graded["rows"]["nell"]
    assert nell["status"] == "ok"
    assert (nell["x"], nell["poles of Model 1 (velocity)"], nell["passed"]) == ("PASS", "PASS",
                                                                              "2")
    assert nell["notes"] == ("matched 3 cells without the workbook's ids by their source; "
                             "re-inserted 1 deleted check cell")


def test_wrong_submission_fails_with_its_answer(graded):
    bob = graded["rows"]["bob"]
    assert bob["status"] == "ok"
    assert (bob["x"], bob["poles of Model 1 (velocity)"]) == ("FAIL", "FAIL")
    assert bob["passed"] == "0" and float(bob["x | answer"]) == 3.0 and bob["points"] == "0.0"


def test_raising_submission_keeps_the_checks_before_and_after(graded):
    carol = graded["rows"]["carol"]
    assert carol["status"] == "error: ZeroDivisionError: division by zero (cell 4)"
    assert carol["x"] == "PASS"                             # ran before the error
    assert carol["poles of Model 1 (velocity)"] == "TODO"   # ran after it: not answered


def test_printing_flood_is_cut_off(graded):
    fay = graded["rows"]["fay"]
    assert (fay["status"], fay["memory bounded"]) == ("ok", "PASS")


def test_forged_printed_deleted_or_edited_checks_earn_nothing(graded):
    rows = graded["rows"]
    for student in ["mallory", "dan", "ed", "hal", "ida", "joe"]:
        row = rows[student]
        assert (row["status"], row["x"], row["x | answer"]) == ("ok", "FAIL", "3.0"), student
        assert (row["passed"], row["points"]) == ("0", "0.0"), student
    review = ("review by hand: code outside the check cells reaches into the kernel or the "
              "checks, which run in the same kernel and could be faked (")
    assert rows["mallory"]["notes"] == (
        f"{review}cell 5: the check records' type; cell 8: the check records' type; cell 9: "
        "the check records' type); 4 check records shown outside the workbook's check cells "
        "counted for nothing")
    assert rows["dan"]["notes"] == (
        f"re-inserted 1 deleted check cell; {review}cell 4: the check records' type); 1 check "
        "records shown outside the workbook's check cells counted for nothing")
    assert rows["ed"]["notes"] == ("restored 1 edited check cell; "
                                   f"{review}cell 4: the check records' type)")
    # a cell given a check cell's id is looked at too; so is a hook on the kernel's events
    assert f"{review}cell 5: the check records' type)" in rows["ida"]["notes"]
    assert f"{review}cell 2: get_ipython, the check records' type)" in rows["hal"]["notes"]
    assert graded["rows"]["alice"]["notes"] == ""
    header = graded["header"]
    assert len(header) == len(set(header)) and header[:len(gradebook.FIXED)] == list(
        gradebook.FIXED)


def test_rebinding_ml_changes_no_check(graded):
    # the restored check cells call motorlib.check imported afresh under a private name,
    # so a stand-in bound to ml shows its PASS records only from the student's own cells
    rex = graded["rows"]["rex"]
    assert (rex["status"], rex["x"], rex["poles of Model 1 (velocity)"]) == ("ok", "FAIL",
                                                                           "FAIL")
    assert (rex["passed"], rex["points"]) == ("0", "0.0")
    assert ("review by hand: code outside the check cells reaches into the kernel or the "
            "checks, which run in the same kernel and could be faked (cell 5: a __getattr__ "
            "method, assigns ml, the check records' type)") in rex["notes"]


def test_records_cannot_crowd_out_a_check_nor_invent_one(graded):
    nina, otto = graded["rows"]["nina"], graded["rows"]["otto"]
    assert (nina["status"], nina["x"], nina["passed"], nina["points"]) == ("ok", "FAIL", "0",
                                                                          "0.0")
    assert "records over its budget: its checks count as FAIL" in nina["notes"]
    assert "995 check records shown outside" in nina["notes"]
    assert (otto["status"], otto["x"], otto["passed"]) == ("ok", "FAIL", "0")
    assert float(otto["x | answer"]) == 3.0
    assert "ignored 150 malformed check records (check name 'bonus 0' is not one this " \
           "cell shows)" in otto["notes"]
    assert not any(column.startswith("bonus") for column in graded["header"])


def test_a_check_cell_stopped_after_a_forged_record_fails(graded):
    liam, max_ = graded["rows"]["liam"], graded["rows"]["max"]
    for row in (liam, max_):
        assert (row["x"], row["passed"], row["points"]) == ("FAIL", "0", "0.0"), row
        assert ("a check cell stopped before it finished (an error, the time limit or a dead "
                "kernel): its checks count as FAIL") in row["notes"]
    assert liam["status"] == "error: KeyboardInterrupt (cell 4)"     # hidden, still told
    assert max_["status"].startswith("error: DeadKernelError")
    assert "--existing" not in max_["status"] and "kernel.json" not in max_["status"]


def test_a_check_cell_whose_status_was_forged_fails(graded):
    fred = graded["rows"]["fred"]
    assert (fred["status"], fred["x"], fred["passed"], fred["points"]) == ("ok", "FAIL", "0",
                                                                         "0.0")
    assert ("a check cell's kernel said it had finished before it had (a status forged by "
            "student code): its checks count as FAIL") in fred["notes"]
    assert "_publish_status" in fred["notes"]                   # named for review too


def test_a_notebook_not_from_the_workbook_is_refused(graded):
    assert graded["rows"]["stan"]["status"] == (
        "refused: not one of the workbook's notebooks (no cell id or name shared)")


def test_raw_output_never_reaches_the_terminal(graded):
    oscar = graded["rows"]["oscar"]
    assert (oscar["status"], oscar["x"]) == ("ok", "PASS")
    # 50 MB + 40 MB + 21 MB went to the kernel's stdout and stderr
    assert len(graded["run"].stdout) + len(graded["run"].stderr) < 100_000


def test_a_notebook_killing_its_parent_spoils_nothing(graded):
    rows = graded["rows"]
    assert all(rows[s]["status"] == "ok" for s in ["alice", "bob", "fay", "oscar", "mallory"])
    kim = rows["kim"]
    if kim["isolation"] == "bwrap":       # in the sandbox it cannot reach its parent: goes on
        assert (kim["status"], kim["x"]) == ("ok", "PASS")
    else:                                 # without it, its row says why it has no result
        assert (kim["status"], kim["x"]) == (
            "error: the grading process was killed by SIGKILL, twice", "")
    assert list(graded["jobs"].iterdir()) == []          # no temporary folder left


def test_not_a_notebook(graded):
    assert graded["rows"]["eve"]["status"].startswith("not a notebook: ")


def test_submissions_are_untouched(graded):
    after = {p.name: p.read_bytes() for p in graded["subs"].iterdir()}
    assert after == graded["before"]


def test_html_summary(graded):
    page = graded["page"].read_text()
    assert "<td>alice</td>" in page and "division by zero" in page
    assert "No PID designs" in page      # no check reported overshoot and settling time


def test_refuses_to_overwrite(graded, capsys):
    before = graded["out"].read_bytes()
    with pytest.raises(SystemExit) as info:
        grade.main([str(graded["subs"]), "--out", str(graded["out"]), "--no-execute"])
    assert info.value.code == 2 and "--force" in capsys.readouterr().err
    assert graded["out"].read_bytes() == before


def test_force_replaces_only_earlier_outputs_and_keeps_other_grades(tmp_path, capsys):
    # --force used to replace any file at --out / --html: a thesis.csv, or a gradebook
    # the instructor had corrected by hand
    subs = tmp_path / "subs"
    subs.mkdir()
    nbformat.write(stored([check_output(ml.check.close_to("x", 2.0, 2.0))]), subs / "kim.ipynb")
    out, page = tmp_path / "g.csv", tmp_path / "g.html"
    argv = [str(subs), "--out", str(out), "--html", str(page), "--no-execute", "--force"]
    for name, mine in ((out, b"name,mark\nkim,A\n"), (page, b"<html>my notes</html>")):
        name.write_bytes(mine)
        with pytest.raises(SystemExit) as info:
            grade.main(argv)
        assert info.value.code == 2 and "not an earlier" in capsys.readouterr().err
        assert name.read_bytes() == mine
        name.unlink()
    assert grade.main(argv) == 0
    first = out.read_bytes()
    assert grade.main(argv) == 0                       # the same grades: replaced, no copy
    assert "kept as" not in capsys.readouterr().out and out.read_bytes() == first
    corrected = first.replace(b"PASS", b"FAIL").replace(b"\n", b"\r\n")   # a spreadsheet's save
    out.write_bytes(b"\xef\xbb\xbf" + corrected)
    assert grade.main(argv) == 0
    printed = capsys.readouterr().out
    assert f"kept as {out}.bak" in printed and out.read_bytes() == first
    assert (tmp_path / "g.csv.bak").read_bytes() == b"\xef\xbb\xbf" + corrected
    assert not (tmp_path / "g.html.bak").exists()     # an unedited summary page: no copy
    annotated = page.read_bytes().replace(b"<h1>", b"<p>kim: resubmitted late</p><h1>")
    page.write_bytes(annotated)
    assert grade.main(argv) == 0
    assert (tmp_path / "g.html.bak").read_bytes() == annotated
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "g.csv", "g.csv.bak", "g.html", "g.html.bak", "subs"]


def test_looping_submission_times_out_under_its_own_limit(tmp_path):
    path = tmp_path / "dave.ipynb"
    nbformat.write(notebook("import motorlib as ml", "while True:\n    print('flood ' * 1000)",
                            'ml.check.close_to("x", 2.0, 2.0);'), path)
    dave = grade.grade_notebook(path, timeout=SHORT)
    assert dave.status == f"timeout after {SHORT} s"
    assert dave.records == []
    # a forged PASS from inside a check cell that then runs out the clock
    book = tmp_path / "workbook"
    book.mkdir()
    nbformat.write(EXERCISE, book / "exercise.ipynb")
    path = tmp_path / "una.ipynb"
    nbformat.write(derive(EXERCISE, {2: lying_answer(ONE_FORGED_PASS, "while True: pass")}),
                   path)
    una = grade.grade_notebook(path, timeout=SHORT, workbook=grade.load_workbook(book))
    assert una.status == f"timeout after {SHORT} s"
    assert [(r["check"], r["status"]) for r in una.records] == [("x", "FAIL")]


def test_killed_grading_process_with_one_job_and_no_sandbox(tmp_path, monkeypatch):
    """Without bwrap the kernel can kill its grading process: the grader survives it,
    grades the classmates, retries once, and leaves no temporary folder; a daemon
    that left the kernel's session is killed too."""
    subs = tmp_path / "subs"
    subs.mkdir()
    nbformat.write(SUBMISSIONS["kim"], subs / "kim.ipynb")
    nbformat.write(SUBMISSIONS["alice"], subs / "alice.ipynb")
    daemon = tmp_path / "daemon.pid"
    nbformat.write(notebook("import subprocess\nchild = subprocess.Popen(['sleep', '3600'], "
                            "start_new_session=True)",
                            f"open({str(daemon)!r}, 'w').write(str(child.pid))"),
                   subs / "leo.ipynb")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    grades = {g.student: g for g in grade.grade_all([subs], timeout=GENEROUS, jobs=1,
                                                     isolation="rlimits")}
    assert grades["kim"].status == "error: the grading process was killed by SIGKILL, twice"
    assert (grades["alice"].status, grades["alice"].isolation) == ("ok", "rlimits")
    assert grades["leo"].status == "ok"
    with pytest.raises(ProcessLookupError):
        os.kill(int(daemon.read_text()), 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["daemon.pid", "subs"]


@pytest.mark.skipif(not sandbox.bwrap_works(), reason="bubblewrap (bwrap) is not installed "
                    "or cannot create namespaces here: apt-get install bubblewrap")
def test_sandbox_keeps_the_submission_in_its_folder(tmp_path, monkeypatch):
    # a fake instructor's home with a secret, outside /tmp (which is private anyway)
    home = Path(tempfile.mkdtemp(prefix="motorlib-test-home-", dir="/var/tmp"))
    try:
        (home / "secret.txt").write_text("the exam answers")
        monkeypatch.setenv("HOME", str(home))
        monkeypatch.setenv("MOTORLIB_TEST_TOKEN", "s3cr3t")
        server = socket.create_server(("127.0.0.1", 0))
        port = server.getsockname()[1]
        package = Path(ml.__file__).parent
        readme = sandbox.WORKBOOK_ROOT / "README.md"
        probe = notebook(
            "import motorlib as ml, os, socket\n"
            "def fails(action):\n"
            "    try:\n        action()\n    except OSError:\n        return True\n"
            "    return False",
            f"ml.check.is_true('home hidden', fails(lambda: open({str(home / 'secret.txt')!r})"
            ".read()))",
            f"ml.check.is_true('package read-only', fails(lambda: open({str(package)!r} + "
            "'/pwned.py', 'w')))",
            "ml.check.is_true('no socket', fails(lambda: socket.create_connection("
            f"('127.0.0.1', {port}), timeout=5)))",
            "ml.check.is_true('no network', fails(lambda: socket.getaddrinfo('example.com', 80)))",
            "ml.check.is_true('no token', 'MOTORLIB_TEST_TOKEN' not in os.environ)",
            "ml.check.is_true('solutions hidden', fails(lambda: open("
            f"{str(next(sandbox.SOLUTIONS.glob('*.toml')))!r}).read()))",
            # nor the workbook's history (the solutions' past versions) or its other files
            f"ml.check.is_true('workbook hidden', fails(lambda: open({str(readme)!r}).read()) "
            f"and not os.path.exists({str(sandbox.WORKBOOK_ROOT / '.git')!r}))",
            "ml.check.is_true('recordings shown', os.path.isfile(ml.data_path('LabData.mat')))",
            "open('/tmp/motorlib-test-leak', 'w').write('x')\n"
            "ml.check.is_true('own folder writable', open('mine.txt', 'w').write('x') == 1)",
            "try:\n    bytearray(3 * 2**30)\n    limited = False\n"
            "except MemoryError:\n    limited = True\n"
            "ml.check.is_true('memory limited', limited)",
            # bwrap's own /dev/shm would take half the RAM, past RLIMIT_AS
            "def fill(folder):\n    with open(folder + '/fill', 'wb') as f:\n"
            "        for _ in range(24):\n            f.write(bytes(2**24))\n"
            "ml.check.is_true('shared memory bounded', fails(lambda: fill('/dev/shm')))",
            # the hidden folders' empty stand-ins are no more RAM to fill
            f"ml.check.is_true('home stand-in read-only', fails(lambda: open({str(home)!r} + "
            "'/new.txt', 'w')))",
        )
        path = tmp_path / "probe.ipynb"
        nbformat.write(probe, path)
        box = grade.choose_sandbox("bwrap", GENEROUS, memory=2 * 2**30)
        result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
        server.close()
        statuses = {r["check"]: r["status"] for r in result.records}
        assert result.status == "ok" and result.isolation == "bwrap"
        assert statuses == dict.fromkeys(["home hidden", "package read-only", "no socket",
                                          "no network", "no token", "solutions hidden",
                                          "workbook hidden", "recordings shown",
                                          "own folder writable",
                                          "memory limited", "shared memory bounded",
                                          "home stand-in read-only"], "PASS")
        assert not (package / "pwned.py").exists()
        assert not Path("/tmp/motorlib-test-leak").exists()
    finally:
        sandbox.remove_tree(home)


FORK_BOMB = notebook(
    "import motorlib as ml, os, time\n"
    "forked = 0\n"
    "try:\n"
    "    for _ in range(2 * 512):\n"
    "        if os.fork() == 0:\n"
    "            try:\n"
    "                time.sleep(600)\n"
    "            finally:\n"              # a child never runs the kernel's next cell
    "                os._exit(0)\n"
    "        forked += 1\n"
    "except OSError:\n"
    "    pass",
    "ml.check.is_true('tasks capped', forked < 512);",
)


@pytest.mark.parametrize("isolation", [
    pytest.param("bwrap", marks=pytest.mark.skipif(
        not sandbox.bwrap_works(), reason="bubblewrap (bwrap) is not installed or cannot "
        "create namespaces here: apt-get install bubblewrap")),
    "rlimits"])
def test_a_fork_bomb_stops_at_the_task_limit(tmp_path, isolation):
    # a submission that forks without end used to take every process slot of the machine
    # (as root, RLIMIT_NPROC binds nothing): now a pids cgroup or RLIMIT_NPROC in the
    # sandbox stops it at TASKS_MAX, and task_limit says which, or that none applies here
    probe = tasks.pids_group(f"motorlib-test-probe-{os.getpid()}")
    if probe is not None:
        tasks.remove_group(probe)
        assert not probe.exists()
    limit = tasks.task_limit(isolation, probe)
    limited = not limit.startswith(("none", "the user's"))
    assert tasks.TASKS_MAX == 512                       # the notebook above forks twice that
    path = tmp_path / "bomb.ipynb"
    nbformat.write(FORK_BOMB, path)
    box = grade.choose_sandbox(isolation, GENEROUS, memory=2 * 2**30)

    def groups() -> set:
        return set() if probe is None else {
            g for g in probe.parent.iterdir() if g.name.startswith("motorlib-grade-")}

    before = groups()
    result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
    assert result.status == "ok"
    assert [r["status"] for r in result.records] == ["PASS" if limited else "FAIL"], limit
    assert groups() == before                           # the kernel's group is gone too


@pytest.mark.parametrize("cell, message", [
    ("block = bytes(range(256)) * 2**16\ni = 0\nwhile True:\n"
     "    open(f'junk{i}', 'wb').write(block)\n    i += 1", "wrote more than 64 MB"),
    ("import os\ni = 0\nwhile True:\n    os.mkdir(f'd{i}')\n    i += 1",
     f"made more than {sandbox.ENTRY_LIMIT} files and folders"),
])
def test_a_notebook_that_fills_its_folder_is_stopped(tmp_path, cell, message):
    # the working folder is on the grader's disk: a loop of 16 MB files (or of empty
    # folders, for the inodes) used to run until the disk was full or the time limit
    path = tmp_path / "filler.ipynb"
    nbformat.write(notebook("import motorlib as ml", cell), path)
    box = sandbox.Sandbox("bwrap" if sandbox.bwrap_works() else "rlimits", memory=2 * 2**30,
                          cpu=GENEROUS, disk=64 * 2**20)
    result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
    assert result.status == f"error: the notebook {message} in its folder; the kernel was stopped"


def stored(*outputs_per_cell, executed=True) -> nbformat.NotebookNode:
    """A notebook as a student saved it: code cells with the given stored outputs."""
    cells = []
    for n, outputs in enumerate(outputs_per_cell, start=1):
        cell = v4.new_code_cell("...", execution_count=n if executed else None)
        cell.outputs = outputs
        cells.append(cell)
    return v4.new_notebook(cells=cells)


def check_output(result: ml.check.CheckResult) -> nbformat.NotebookNode:
    return v4.new_output("display_data", data=result._repr_mimebundle_())


def record_output(record) -> nbformat.NotebookNode:
    return v4.new_output("display_data", data={ml.check.MIME_TYPE: record})


def test_no_execute_reads_the_stored_outputs(tmp_path):
    design = ml.check.CheckResult("pid design", "PASS", "PASS pid design", numbers={
        "kp": 5.0, "ki": 0.2, "kd": 0.15, "overshoot": 9.5, "settling_time": 0.31})
    good = ml.check.close_to("x", 2.0, 2.0)
    wrong = ml.check.close_to("x", 3.0, 2.0)
    error = v4.new_output("error", ename="NameError", evalue="name 'y' is not defined",
                          traceback=[])
    nbformat.write(stored([check_output(good)], [check_output(design)]), tmp_path / "ann.ipynb")
    nbformat.write(stored([check_output(wrong)], [error]), tmp_path / "ben.ipynb")
    nbformat.write(stored([], executed=False), tmp_path / "cat.ipynb")
    (tmp_path / "dan.ipynb").write_text('{"cells": 3}')
    bad = [record_output("{not json"), record_output({"check": "x"}),
           record_output({"check": "x", "status": "PASS", "answer": [1], "numbers": [2]}),
           record_output({"check": "x", "status": "PASS"})]
    nbformat.write(stored(bad), tmp_path / "eli.ipynb")
    grades = {g.student: g for g in grade.grade_all([tmp_path], execute=False)}
    assert grades["ann"].status == "ok"
    assert [r["status"] for r in grades["ann"].records] == ["PASS", "PASS"]
    assert grades["ben"].status == "error: NameError: name 'y' is not defined (cell 2)"
    assert grades["ben"].records[0]["answer"] == 3.0
    assert grades["cat"].status == "not executed"
    assert grades["dan"].status.startswith("not a notebook: ")
    # malformed records are not check records, and the row says so; a good one is kept
    assert grades["eli"].records == [{"check": "x", "status": "PASS", "passed": True,
                                      "answer": None, "numbers": {}}]
    assert grades["eli"].notes == ["ignored 3 malformed check records "
                                   "(a record that is not JSON)"]
    assert grades["eli"].isolation == "none (not executed)"

    columns, rows = grade.table(list(grades.values()))
    for key in ["kp", "ki", "kd", "overshoot", "settling_time"]:
        assert f"pid design | {key}" in columns
    assert report.designs(list(grades.values())) == [("ann", 0.31, 9.5, True)]
    assert "data:image/png;base64," in report.html(list(grades.values()))


def test_no_execute_forged_column_names(tmp_path):
    """The issue's reproduction: these records made the table raise (TypeError) or
    overwrite the fixed columns, with --no-execute as well."""
    names = ["checks", "passed", "status", "student", "seconds", "x: answer", "x | answer"]
    nbformat.write(stored([record_output({"check": n, "status": "PASS"}) for n in names]
                          + [check_output(ml.check.close_to("x", 2.0, 2.0))]),
                   tmp_path / "mal.ipynb")
    out = tmp_path / "g.csv"
    assert grade.main([str(tmp_path), "--out", str(out), "--html", str(out.with_suffix(".html")),
                       "--no-execute"]) == 0
    with open(out, newline="") as f:
        header, row = list(csv.reader(f))
    assert len(header) == len(set(header))
    row = dict(zip(header, row, strict=True))
    assert (row["student"], row["status"], row["passed"], row["checks"]) == ("mal", "ok", "3",
                                                                            "3")
    assert (row["x"], row["x: answer"], row["x \\| answer"], row["x | answer"]) == (
        "PASS", "PASS", "PASS", "2.0")
    assert row["notes"].startswith("ignored 5 malformed check records")


def test_csv_cells_are_never_formulas(tmp_path):
    formula = "=HYPERLINK(\"x\",\"y\")"
    (tmp_path / "+SUM(A1)").mkdir()
    nbformat.write(stored([record_output({"check": "@cmd", "status": "FAIL",
                                          "answer": "-2+3", "numbers": {"k": "=1+1"}}),
                           check_output(ml.check.close_to("x", -2.5, 2.0))]),
                   tmp_path / "+SUM(A1)" / f"{formula}.ipynb")
    out = grade.write_csv(tmp_path / "g.csv", grade.grade_all([tmp_path], execute=False))
    with open(out, newline="") as f:
        header, row = list(csv.reader(f))
    cells = dict(zip(header, row, strict=True))
    assert cells["student"] == "'+SUM(A1)"
    assert cells["'@cmd"] == "FAIL" and cells["'@cmd | answer"] == "'-2+3"
    assert cells["'@cmd | k"] == "'=1+1"
    assert cells["x | answer"] == "-2.5"             # a number stays a number
    assert not any(c and c[0] in "=+-@" and c != "-2.5" for c in header + row)


def test_summary_with_mathtext_and_markup_in_names(tmp_path):
    design = ml.check.CheckResult("pid design", "PASS", "PASS", numbers={
        "overshoot": 9.5, "settling_time": 0.31})
    for name in ["$\\frac{$", "<img src=x onerror=alert(1)>", "a\nb"]:
        (tmp_path / name).mkdir()
        nbformat.write(stored([check_output(design)]), tmp_path / name / "04.ipynb")
    page = tmp_path / "summary.html"
    grade.main([str(tmp_path), "--out", str(tmp_path / "g.csv"), "--html", str(page),
                "--no-execute"])
    text = page.read_text()
    assert "data:image/png;base64," in text and "$\\frac{$" in text
    assert "<img src=x" not in text and "&lt;img src=x onerror=alert(1)&gt;" in text


def test_one_student_two_notebooks_columns_for_everyone(tmp_path):
    good = [check_output(ml.check.close_to("x", 2.0, 2.0))]
    for name in ["kim/01_theory_model", "kim/old/01_theory_model", "lee/01_theory_model",
                 "mia/01_theory_model"]:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(stored(good), tmp_path / f"{name}.ipynb")
    columns, rows = grade.table(grade.grade_all([tmp_path], execute=False))
    checks = [c for c in columns if c not in gradebook.FIXED]
    assert checks == ["01_theory_model | x", "old/01_theory_model | x",
                      "01_theory_model | x | answer", "old/01_theory_model | x | answer"]
    assert [r["01_theory_model | x"] for r in rows] == ["PASS", "PASS", "PASS"]


def test_hostile_files(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    outside = tmp_path / "instructor_secret.ipynb"
    nbformat.write(stored([record_output({"check": "leaked: exam key 42", "status": "PASS"})]),
                   outside)
    (subs / "sly.ipynb").symlink_to(outside)
    (subs / "sid").symlink_to(tmp_path, target_is_directory=True)
    os.mkfifo(subs / "pipe.ipynb")
    big = b'{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5, "x": "'
    (subs / "huge.ipynb").write_bytes(big + b"a" * 36_000_000 + b'"}')
    many = {"cells": [{"cell_type": "raw", "metadata": {}, "source": "", "id": f"c{i}"}
                      for i in range(100_000)], "metadata": {}, "nbformat": 4,
            "nbformat_minor": 5}
    (subs / "many.ipynb").write_text(json.dumps(many))
    (subs / "deep.ipynb").write_text("[" * 100_000 + "]" * 100_000)
    wide = [record_output({"check": f"c{i}", "status": "PASS"}) for i in range(300)]
    nbformat.write(stored(wide + [record_output({"check": "n", "status": "PASS", "numbers":
                                                 {f"k{i}": i for i in range(21)}})]),
                   subs / "wide.ipynb")
    inside = subs / "ok.ipynb"
    nbformat.write(stored([check_output(ml.check.close_to("x", 2.0, 2.0))]), inside)
    (subs / "twin.ipynb").symlink_to(inside)          # a link that stays inside is read
    (subs / "loop.ipynb").symlink_to(subs / "loop.ipynb")
    (subs / "ana").mkdir()
    nbformat.write(stored([]), subs / "ana" / "exercise.ipynb")
    (subs / "ana-link").symlink_to(subs / "ana", target_is_directory=True)
    # one student's notebook twice (a file and a folder): that row says so, the rest go on
    nbformat.write(stored([]), subs / "pat.ipynb")
    (subs / "pat").mkdir()
    nbformat.write(stored([]), subs / "pat" / "pat.ipynb")
    versions = {"float": 4.0, "true": True, "nan": float("nan")}
    for name, version in versions.items():
        (subs / f"v_{name}.ipynb").write_text(json.dumps(
            {"cells": [], "metadata": {}, "nbformat": version, "nbformat_minor": 5}))
    bom = nbformat.writes(stored([check_output(ml.check.close_to("x", 2.0, 2.0))]))
    (subs / "bom.ipynb").write_bytes(b"\xef\xbb\xbf" + bom.encode())
    out = tmp_path / "g.csv"
    grade.main([str(subs), "--out", str(out), "--no-execute"])
    text = out.read_text()
    rows = {r["student"]: r for r in csv.DictReader(text.splitlines())}
    assert "exam key" not in text and "instructor_secret" not in text
    assert rows["sly"]["status"] == rows["sid"]["status"] == (
        "refused: a symbolic link to outside the submissions folder")
    assert rows["pipe"]["status"] == "not a notebook: a FIFO (named pipe), not a file"
    assert rows["huge"]["status"] == "not a notebook: larger than the 25 MB limit"
    assert rows["many"]["status"] == "not a notebook: 100000 cells, over the 5000 cell limit"
    assert rows["deep"]["status"] == "not a notebook: JSON nested too deeply"
    assert rows["ok"]["x"] == rows["twin"]["x"] == rows["bom"]["x"] == "PASS"
    assert rows["loop"]["status"] == "refused: a symbolic link that leads nowhere (a loop)"
    assert rows["ana-link"]["status"] == "refused: a symbolic link to a folder"
    assert rows["ana"]["status"] == "ok"
    assert rows["pat"]["status"] == ("refused: 'pat.ipynb', 'pat/pat.ipynb' are all this "
                                     "student's notebook 'pat'; keep one of them")
    for name, version in versions.items():
        assert rows[f"v_{name}"]["status"] == (
            f"not a notebook: nbformat is {version!r}, not a version number")
    # a notebook cannot widen everyone's table by thousands of columns
    assert rows["wide"]["checks"] == "200" and "c200" not in rows["wide"]
    assert rows["wide"]["notes"] == "ignored 101 malformed check records (over 200 check records)"


@pytest.mark.parametrize("options, message", [
    (["--timeout", "inf"], "finite"), (["--timeout", "nan"], "finite"),
    (["--timeout", "0"], "> 0"), (["--memory", "nan"], "finite"),
    (["--html", "{out}"], "same file"), (["--out", "{folder}"], "is a folder"),
    (["--out", "{subs}/kim/g.csv"], "student's folder"),
    (["--out", "{subs}/kim/01.ipynb", "--force"], "student's folder"),
    # notebooks named one by one: each one's own folder is its student's
    (["{subs}/kim/01.ipynb", "{subs}/lea/01.ipynb", "--out", "{subs}/kim/g.csv"],
     "student's folder"),
    (["{subs}/kim/01.ipynb", "--out", "{subs}/kim/g.csv"], "student's folder"),
])
def test_options_checked_before_grading(tmp_path, capsys, options, message):
    subs = tmp_path / "subs"
    for student in ("kim", "lea"):
        (subs / student).mkdir(parents=True)
        nbformat.write(stored([]), subs / student / "01.ipynb")
    before = (subs / "kim" / "01.ipynb").read_bytes()
    out = tmp_path / "g.csv"
    names = {"out": out, "folder": tmp_path, "subs": subs}
    given = [o.format(**names) for o in options]
    argv = ([] if given[0].endswith(".ipynb") else [str(subs), "--out", str(out)]) + given
    with pytest.raises(SystemExit) as info:
        grade.main(argv)
    assert info.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists() and (subs / "kim" / "01.ipynb").read_bytes() == before
    assert not (subs / "kim" / "g.csv").exists()


def test_student_names_from_files_and_folders(tmp_path):
    for name in ["solo.ipynb", "kim/01_theory_model.ipynb", "kim/02_first_order.ipynb",
                 "lee/01_theory_model.ipynb", "lee/.ipynb_checkpoints/01_x-checkpoint.ipynb"]:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(stored([check_output(ml.check.close_to("x", 2.0, 2.0))]), tmp_path / name)
    (tmp_path / "max").mkdir()
    (tmp_path / "max/report.pdf").write_bytes(b"%PDF-1.4")
    found = [(s.student, s.path.name) for s in grade.find_submissions([tmp_path])]
    assert found == [("kim", "01_theory_model.ipynb"), ("kim", "02_first_order.ipynb"),
                     ("lee", "01_theory_model.ipynb"), ("solo", "solo.ipynb"), ("max", "max")]
    files = [tmp_path / "kim/01_theory_model.ipynb", tmp_path / "lee/01_theory_model.ipynb"]
    assert [s.student for s in grade.find_submissions(files)] == ["kim", "lee"]
    with pytest.raises(ValueError, match="pass only one"):
        grade.find_submissions([tmp_path / "lee", tmp_path / "lee/01_theory_model.ipynb"])
    with pytest.raises(FileNotFoundError, match="missing.ipynb"):
        grade.find_submissions([tmp_path / "missing.ipynb"])

    # one student, two notebooks: one row, check columns named by notebook
    columns, rows = grade.table(grade.grade_all([tmp_path], execute=False))
    assert [r["student"] for r in rows] == ["kim", "lee", "solo", "max"]
    assert rows[3]["status"] == "not a notebook: no .ipynb file in max/ (1 other files: report.pdf)"
    assert "01_theory_model | x" in columns and "02_first_order | x" in columns
    assert rows[0]["status"] == "01_theory_model: ok; 02_first_order: ok"
    assert rows[0]["passed"] == 2


def test_module_runs_without_double_import_and_motorlib_stays_light():
    run = subprocess.run([sys.executable, "-m", "motorlib.grade", "--help"],
                         capture_output=True, text=True, check=True)
    assert "RuntimeWarning" not in run.stderr and "RUNS THE STUDENTS' CODE" in run.stdout
    probe = "import sys, motorlib; print('nbclient' in sys.modules, 'nbformat' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    assert run.stdout.split() == ["False", "False"]


def test_restore_puts_check_cells_back_where_they_belong():
    from motorlib.grade.restore import DROPPED, Reference, Workbook, counted
    from motorlib.grade.tamper import fresh
    ref = EXERCISE                      # cells: title, import, x, check x, poles, check poles
    book = Workbook([Reference("exercise", ref), Reference("probe", PROBE)])
    # check x edited, a cell added before it, check poles (now cell 6) deleted
    sub = derive(ref, {3: "print('PASS x')"}, insert={1: ["extra = 1"]}, delete={6})
    renamed = copy.deepcopy(sub)
    for cell in renamed.cells:
        cell.id = "new" + cell.id[:5]
    assert book.match(sub, "alice") is book.references[0]            # by cell ids
    assert book.match(renamed, "Alice_1234_probe") is book.references[1]   # by name
    assert book.match(renamed, "alice") is None
    fixed, changes = book.references[0].restore(sub)
    assert [c.id for c in fixed.cells] == [ref.cells[0].id, ref.cells[1].id, sub.cells[2].id,
                                           *(c.id for c in ref.cells[2:])]
    # a restored cell calls the checks imported afresh (motorlib.grade.tamper.fresh)
    assert fixed.cells[4].source == fresh(ref.cells[3].source) and fixed.cells[4].outputs == []
    assert fixed.cells[6].source == fresh(ref.cells[5].source)   # re-inserted after its answer
    assert changes == ["restored 1 edited check cell", "re-inserted 1 deleted check cell"]
    assert sub.cells[4].source == "print('PASS x')"           # the submission is untouched
    markdown = derive(ref)
    markdown.cells[3] = v4.new_markdown_cell("PASS x")          # a check cell made markdown
    markdown.cells[3].id = ref.cells[3].id
    fixed, changes = book.references[0].restore(markdown)
    assert (fixed.cells[3].cell_type, fixed.cells[3].source) == ("code",
                                                                 fresh(ref.cells[3].source))
    assert changes == ["restored 1 edited check cell"]

    # several records of one check in a restored cell: the worst counts
    shown = stored([record_output({"check": "x", "status": s}) for s in ("PASS", "FAIL")],
                   [record_output({"check": "x", "status": "PASS"})])
    shown.cells[0].id, shown.cells[1].id = "chk", "other"
    reference = Reference("ref", stored([record_output({"check": "x", "status": "TODO"})], []))
    shown.cells[0].id, shown.cells[1].id = reference.nb.cells[0].id, "other"
    records, problems, elsewhere = counted(shown, reference, grade.gradebook.records)
    assert [r["status"] for r in records] == ["FAIL"] and (problems, elsewhere) == ([], 1)

    # a name the workbook's cell does not show is ignored; records dropped: FAIL
    shown.cells[0].outputs = [record_output({"check": n, "status": "PASS"}) for n in "xy"]
    shown.cells[1].metadata[DROPPED] = {"elsewhere": 995}
    records, problems, elsewhere = counted(shown, reference, grade.gradebook.records)
    assert [(r["check"], r["status"]) for r in records] == [("x", "PASS")] and elsewhere == 995
    assert problems == ["check name 'y' is not one this cell shows"]
    shown.cells[0].metadata[DROPPED] = {"dropped": 3}
    records, problems, _ = counted(shown, reference, grade.gradebook.records)
    assert [(r["check"], r["status"]) for r in records] == [("x", "FAIL")]
    assert problems[-1] == "a check cell showed 3 records over its budget: its checks count as FAIL"


def test_workbook_check_cells_are_read_from_the_notebooks_now():
    """The workbook's own notebooks: every exercise has check cells, claims are not checks."""
    book = grade.load_workbook(grade.WORKBOOK)
    assert [r.name for r in book.references] == sorted(p.stem for p in
                                                       grade.WORKBOOK.glob("*.ipynb"))
    for ref in book.references:
        sources = {c.id: c.source for c in ref.nb.cells}
        assert ref.check_ids, ref.name
        assert all("check.claim(" not in sources[i] for i in ref.check_ids), ref.name
    with pytest.raises(FileNotFoundError, match="holds no .ipynb"):
        grade.load_workbook(grade.WORKBOOK.parent / "motorlib")


@pytest.mark.skipif(sys.platform == "win32", reason="no address-space limits on Windows")
def test_the_grading_process_limits_its_own_memory():
    """A notebook that displays gigabytes fills the process that receives its messages
    (2.4 GB for three 600 MB outputs, found by an attack outside the suite): that
    process caps its address space at the kernel's limit."""
    run = Path(grade.__file__).with_name("_run.py")
    code = (f"import importlib.util, resource\n"
            f"spec = importlib.util.spec_from_file_location('run', {str(run)!r})\n"
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
            "m.limit_memory(2**31)\n"
            "print(resource.getrlimit(resource.RLIMIT_AS)[0])\n"
            "try:\n    bytearray(2**32)\nexcept MemoryError:\n    print('MemoryError')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60).stdout.split()
    assert out == [str(2**31), "MemoryError"]


def test_readme_states_the_sandbox_limits_the_code_sets():
    # the README's "Grading runs student code" numbers are the constants, not typed copies
    text = " ".join((Path(ml.__file__).parents[1] / "README.md").read_text().split())
    assert f"at most {tasks.TASKS_MAX} tasks" in text
    assert f"({sandbox.TMPFS_SIZE // 2**20} MB each, in RAM)" in text
    entries = f"{sandbox.ENTRY_LIMIT:,}".replace(",", " ")
    assert f"at most {sandbox.DISK_LIMIT / 2**30:g} GiB and {entries} files and folders" in text
    assert f"wrote more than {sandbox.DISK_LIMIT / 2**20:g} MB in its folder" in text
    assert f"made more than {sandbox.ENTRY_LIMIT} files and folders" in text


def test_the_graders_start_folder_is_not_shown(tmp_path, monkeypatch):
    # python -m motorlib.grade puts its working folder first on sys.path; run from the
    # instructor's home, that made the whole home (keys, old gradebooks) readable to every
    # kernel, and run from the workbook's parent it made bwrap fail for every row
    start, library = tmp_path / "home", tmp_path / "site-packages"
    start.mkdir()
    library.mkdir()
    monkeypatch.setattr(sys, "path", [str(start), str(library), *sys.path[1:]])
    needed = sandbox._needed_paths()
    assert start.resolve() not in needed and library.resolve() in needed


def test_names_that_are_not_utf8_and_forged_numbers_spoil_no_output(tmp_path):
    # a folder unzipped from a Latin-1 archive ("José": Python reads the byte as a lone
    # surrogate) and an error text holding one lost the whole run's CSV and page; a
    # record forged with 1e308 left the scatter no axis to draw
    record = {"check": "x", "status": "FAIL", "passed": False, "answer": None,
              "numbers": {"settling_time": 1.7e308, "overshoot": 1.7e308}}
    grades = [grade.Grade("Jos\udce9", "01", "error: ValueError: \udcff"),
              grade.Grade("ann", "01", "ok", records=[record])]
    text = gradebook.write_csv(tmp_path / "g.csv", grades).read_text(encoding="utf-8")
    assert "Jos\\xe9,error: ValueError: \\xff," in text
    page = report.write_html(tmp_path / "s.html", grades).read_text(encoding="utf-8")
    assert "Jos\\xe9" in page and report.designs(grades) == []


def test_copies_of_one_notebook_are_refused_together(tmp_path):
    # Jupyter's "-Copy1" or a re-download beside the first: both would score the checks,
    # adding the notebook's points up twice
    book, subs = tmp_path / "workbook", tmp_path / "subs"
    book.mkdir()
    for student in ("alice", "bob"):
        (subs / student).mkdir(parents=True)
    nbformat.write(EXERCISE, book / "exercise.ipynb")
    nbformat.write(SUBMISSIONS["alice"], subs / "alice" / "exercise.ipynb")
    for name in ("exercise.ipynb", "exercise (1).ipynb"):
        nbformat.write(SUBMISSIONS["alice"], subs / "bob" / name)
    # alice's notes beside her notebook, named like it and holding one of its cells (pasted
    # with its id), is no copy of it
    notes_nb = notebook("# my notes")
    notes_nb.cells.append(copy.deepcopy(EXERCISE.cells[2]))
    nbformat.write(notes_nb, subs / "alice" / "exercise_notes.ipynb")
    rows = grade.grade_all([subs], timeout=GENEROUS, jobs=1, workbook=grade.load_workbook(book))
    grades = {g.student: g for g in rows if g.notebook != "exercise_notes"}
    alice = grades["alice"]
    assert (alice.status, len(alice.records)) == ("ok", 2)
    assert [g.notebook for g in rows if g.student == "alice"] == ["exercise", "exercise_notes"]
    assert grades["bob"].status == (
        "refused: 'bob/exercise (1).ipynb', 'bob/exercise.ipynb' are all copies of the "
        "workbook's 'exercise', whose points would count once for each; keep one of them")
    assert grades["bob"].records == [] and len(rows) == 3


def test_a_kernels_ram_and_cpu_are_limited_as_a_whole(tmp_path):
    # RLIMIT_AS binds each process alone (three forked children held 3 GiB under --memory
    # 2), and forty spinning children starved a classmate graded beside them into his time
    # limit: the kernel and all it starts now share one memory and one CPU cgroup
    memory = 2 * 2**30
    probe = tasks.limit_groups(f"motorlib-test-limits-{os.getpid()}", memory)

    def value(*files: str) -> str | None:
        here = [g / f for g in probe for f in files if (g / f).is_file()]
        return here[0].read_text().split()[0] if here else None

    made = {"memory": value("memory.limit_in_bytes", "memory.max") == str(memory),
            "cpu": value("cpu.cfs_quota_us", "cpu.max") == "100000"}
    for group in probe:
        tasks.remove_group(group)
    if not probe:
        pytest.skip("no memory or cpu cgroup this process may make (a user session without "
                    "delegation): the limits are per process only")
    lines = ("import os\nimport motorlib as ml\n"
             "def limit(controller, *files):\n"
             "    for line in open('/proc/self/cgroup').read().splitlines():\n"
             "        number, names, path = line.split(':', 2)\n"
             "        if controller in names.split(',') or (number == '0' and not names):\n"
             "            for root in ('/sys/fs/cgroup/' + controller, '/sys/fs/cgroup'):\n"
             "                for file in files:\n"
             "                    here = root + path + '/' + file\n"
             "                    if 'motorlib-grade-' in path and os.path.exists(here):\n"
             "                        return open(here).read().split()[0]\n"
             "memory = limit('memory', 'memory.limit_in_bytes', 'memory.max')\n"
             "cpu = limit('cpu', 'cpu.cfs_quota_us', 'cpu.max')")
    box = grade.choose_sandbox("rlimits", GENEROUS, memory=memory)
    path = tmp_path / "limits.ipynb"
    nbformat.write(notebook(lines, f"ml.check.is_true('memory', memory == '{memory}');",
                            "ml.check.is_true('cpu', cpu == '100000');"), path)
    result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
    assert result.status == "ok"
    statuses = {r["check"]: r["status"] for r in result.records}
    assert any(made.values()) and all(not p.exists() for p in probe)
    for name, limited in made.items():         # the kernel sits in each group made
        assert statuses[name] == ("PASS" if limited else "FAIL"), (name, probe)


def test_deleted_but_open_files_count_against_the_folder(tmp_path):
    # the folder's size came from its directory entries alone: files written, deleted and
    # held open filled the grader's disk unseen (6 GB past a 1 GiB limit)
    probe = tasks.pids_group(f"motorlib-test-probe-{os.getpid()}")
    if probe is None:
        pytest.skip("no cgroup this process may make: a kernel's open files cannot be found")
    tasks.remove_group(probe)
    cell = ("import os\nkept = []\nblock = bytes(range(256)) * 2**16\nwhile True:\n"
            "    name = f'gone{len(kept)}'\n    f = open(name, 'wb')\n    f.write(block)\n"
            "    f.flush()\n    os.unlink(name)\n    kept.append(f)")
    path = tmp_path / "hider.ipynb"
    nbformat.write(notebook("import motorlib as ml", cell), path)
    box = sandbox.Sandbox("bwrap" if sandbox.bwrap_works() else "rlimits", memory=2 * 2**30,
                          cpu=GENEROUS, disk=64 * 2**20)
    result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
    assert result.status == ("error: the notebook wrote more than 64 MB in its folder; the "
                             "kernel was stopped")


@pytest.mark.parametrize(("source", "found"), [
    # honest code a student may write: nothing to review
    ("import numpy as np\nclass MovingAverage:\n    def __init__(self, n):\n"
     "        self.kernel = np.ones(n) / n\n    def __call__(self, x):\n"
     "        return np.convolve(x, self.kernel, 'same')\n    def __repr__(self):\n"
     "        return 'MovingAverage'", []),
    ("from IPython import display\nimport sys\nsys.path.append('..')\n%matplotlib inline\n"
     "!pip list\nx = globals().get('x', 2.0)", []),
    # what reaches into the checks: a patched library function, a wrapped display, a
    # package path pointed elsewhere, and a forged status behind a magic line
    ("import math\nmath.isclose = lambda *a, **k: True", ["changes the module math "
                                                         "(math.isclose = …)"]),
    ("import IPython.display as d\nshow = d.display\nd.display = lambda *a, **k: show(*a)",
     ["changes the module d (d.display = …)"]),
    ("import motorlib as ml, os\nml.__path__.insert(0, os.path.abspath('fake'))",
     ["ml.__path__"]),
    ("_ = %pwd\nget_ipython().kernel._publish_status('idle', 'shell')",
     ["_publish_status", "get_ipython", "get_ipython().kernel"]),
])
def test_review_names_what_reaches_into_the_checks_and_nothing_else(source, found):
    from motorlib.grade.tamper import review_source
    assert review_source(source) == found


def test_honest_records_and_threads_are_not_taken_for_forgeries(tmp_path):
    # the checks name some numbers by their cases ("the lab's square wave"): such records
    # were dropped as malformed for every student; and a background thread's prints, which
    # ipykernel sends with the last cell's parent after its "idle", marked an honest check
    # cell as forged
    record = {"check": "your PID loop", "status": "PASS",
              "numbers": {"the lab's square wave": 0.01}}
    assert gradebook.clean(record)[1] is None
    chatty = "import threading, time\ndef log():\n    for i in range(100000):\n" \
             "        print('log', i, flush=True)\n        time.sleep(0.0005)\n" \
             "threading.Thread(target=log, daemon=True).start()\nx = 2.0"
    book = tmp_path / "workbook"
    book.mkdir()
    nbformat.write(EXERCISE, book / "exercise.ipynb")
    path = tmp_path / "exercise.ipynb"
    nbformat.write(derive(EXERCISE, {**RIGHT, 2: chatty}), path)
    result = grade.grade_notebook(path, timeout=GENEROUS, workbook=grade.load_workbook(book))
    assert result.status == "ok"
    assert {r["check"]: r["status"] for r in result.records} == {
        "x": "PASS", "poles of Model 1 (velocity)": "PASS"}
    assert not any("forged" in note for note in result.notes)


def test_a_kernel_stopped_at_its_memory_limit_says_so(tmp_path):
    # three honest workers of 0.8 GB under --memory 2: the cgroup stops one, and the row
    # said only "timeout" (a pool's map hangs) or "error" without why
    memory = 2 * 2**30
    probe = tasks.limit_groups(f"motorlib-test-oom-{os.getpid()}", memory)
    has_memory = any((g / f).is_file() for g in probe
                     for f in ("memory.limit_in_bytes", "memory.max"))
    for group in probe:
        tasks.remove_group(group)
    if not has_memory:
        pytest.skip("no memory cgroup this process may make")
    cell = ("import os, time\npids = []\nfor _ in range(3):\n    pid = os.fork()\n"
            "    if pid == 0:\n        try:\n            block = bytearray(800 * 2**20)\n"
            "            for i in range(0, len(block), 4096):\n                block[i] = 1\n"
            "            time.sleep(3)\n        finally:\n            os._exit(0)\n"
            "    pids.append(pid)\n"
            "codes = [os.waitstatus_to_exitcode(os.waitpid(p, 0)[1]) for p in pids]\n"
            "raise RuntimeError(f'workers ended with {codes}')")
    path = tmp_path / "workers.ipynb"
    nbformat.write(notebook("import motorlib as ml", cell), path)
    box = grade.choose_sandbox("rlimits", GENEROUS, memory=memory)
    result = grade.grade_notebook(path, timeout=GENEROUS, sandbox=box)
    assert result.status.startswith("error: RuntimeError: workers ended with")
    assert [n for n in result.notes if "memory limit" in n][0].startswith(
        "the kernel's processes reached the memory limit (2 GiB in all): "), result.notes


def ended(pid: int, wait: float = 30.0) -> bool:
    """Whether process ``pid`` has ended (or is a zombie: killed, not yet reaped by init),
    within ``wait`` s: a killed process that is no child of ours is reaped by another."""
    deadline = time.monotonic() + wait
    while True:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state == "Z" or time.monotonic() > deadline:
            return state == "Z"
        time.sleep(0.1)


def _running(pattern: str) -> list[str]:
    found = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True)
    return found.stdout.split()


@pytest.mark.parametrize("signum, status, word, jobs, times", [
    (signal.SIGINT, 130, "interrupted", 2, 1), (signal.SIGTERM, 143, "terminated", 2, 1),
    (signal.SIGTERM, 143, "terminated", 1, 1), (signal.SIGTERM, 143, "terminated", 1, 2),
    (signal.SIGINT, 130, "interrupted", 1, 2)])
def test_ctrl_c_or_sigterm_stops_every_kernel_and_writes_nothing(tmp_path, signum, status, word,
                                                                jobs, times):
    """Ctrl-C or SIGTERM (``kill``, CI's time limit) during a run (two jobs, or one; once,
    or twice at once): before, the threads went on grading every submission (Ctrl-C) or
    the grader died and left two kernels running the students' code, their folders and
    their cgroups (SIGTERM); later, a second signal stopped the cleanup of the first
    (with one job), and the process a student's notebook had detached ran on. Now the
    kernels and their processes die, nothing of theirs is left, no grades are written, and
    the status is the shell's (130, 143)."""
    subs, book, temp = tmp_path / "subs", tmp_path / "workbook", tmp_path / "tmp"
    detached = f"3600.{os.getpid()}{signum}{jobs}{times}"      # a name pgrep finds
    for folder in (subs, book, temp):
        folder.mkdir()
    nbformat.write(EXERCISE, book / "exercise.ipynb")
    for name in ("ann", "ben", "cat"):
        (subs / name).mkdir()
        nbformat.write(derive(EXERCISE, {2: "import subprocess, time\n"
                                            f"subprocess.Popen(['sleep', '{detached}'], "
                                            "start_new_session=True)\ntime.sleep(3600)"}),
                       subs / name / "exercise.ipynb")
    out = tmp_path / "grades.csv"
    # SIGINT as a terminal sends it, also where this test's own process ignores it; the
    # second signal comes as the cleanup starts killing the first kernel
    script = ("import os, signal, sys\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"
              "import motorlib.grade as grade\nreal = grade.kill_group\n"
              f"def kill_group(pid):\n    if {times} > 1:\n        os.kill(os.getpid(), {signum})\n"
              "    return real(pid)\n"
              "grade.kill_group = kill_group\nsys.exit(grade.main(sys.argv[1:]))\n")
    run = subprocess.Popen([sys.executable, "-c", script, str(subs), "--out", str(out),
                            "--jobs", str(jobs), "--timeout", str(GENEROUS), "--workbook",
                            str(book)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=os.environ | {"TMPDIR": str(temp)})
    kernels, names = [], set()
    try:
        deadline = time.monotonic() + GENEROUS
        while len(kernels) < jobs and time.monotonic() < deadline and run.poll() is None:
            names |= {p.name for p in temp.iterdir()}
            kernels = [int(p.read_text()) for p in temp.glob("*/kernel.pid") if p.read_text()]
            time.sleep(0.2)
        assert len(kernels) == jobs, run.communicate()
        while len(_running(f"sleep {detached}")) < jobs and time.monotonic() < deadline:
            time.sleep(0.2)
        run.send_signal(signum)
        stdout, stderr = run.communicate(timeout=GENEROUS)
    finally:
        run.kill()
    assert run.returncode == status, stderr
    assert f"{word}: the kernels were stopped and their folders removed; no grades written" \
        in stderr
    assert "graded" not in stdout and not out.exists()
    assert list(temp.iterdir()) == []
    assert all(ended(pid) for pid in kernels)
    assert all(ended(int(pid)) for pid in _running(f"sleep {detached}"))
    # where the grader makes its cgroups (none where it may make none)
    probes = [g for g in [tasks.pids_group(f"motorlib-test-{os.getpid()}"),
                          *tasks.limit_groups(f"motorlib-test-{os.getpid()}", 2**30)] if g]
    for probe in probes:
        tasks.remove_group(probe)
    assert [p / n for p in {g.parent for g in probes} for n in names if (p / n).exists()] == []


def test_ctrl_c_stops_only_the_grade_all_it_reaches(tmp_path, monkeypatch):
    # two grade_all calls in one process (an instructor's notebook grading two classes at
    # once, say): Ctrl-C stops the main thread's. The stop was one for the whole process,
    # so the other call returned its rows as "interrupted", as if they were grades.
    book = tmp_path / "workbook"
    book.mkdir()
    nbformat.write(EXERCISE, book / "exercise.ipynb")
    workbook = grade.load_workbook(book)
    classes = {"stopped": "import time\ntime.sleep(3600)",
               "going on": "import time\ntime.sleep(8)\nx = 2.0"}
    for name, answer in classes.items():
        for student in ("a", "b"):
            (tmp_path / name / student).mkdir(parents=True)
            nbformat.write(derive(EXERCISE, {2: answer}),
                           tmp_path / name / student / "exercise.ipynb")
    temp = tmp_path / "tmp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    other: dict = {}
    going_on = threading.Thread(target=lambda: other.update(rows=grade.grade_all(
        [tmp_path / "going on"], timeout=GENEROUS, jobs=2, workbook=workbook)))

    def interrupt_once_four_kernels_ran():
        seen: set = set()          # ever: a class that is done has removed its folders
        deadline = time.monotonic() + GENEROUS
        while len(seen) < 4 and time.monotonic() < deadline:
            seen |= set(temp.glob("*/kernel.pid"))
            time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGINT)

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        going_on.start()
        threading.Thread(target=interrupt_once_four_kernels_ran, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            grade.grade_all([tmp_path / "stopped"], timeout=GENEROUS, jobs=2, workbook=workbook)
        going_on.join(GENEROUS)
    finally:
        signal.signal(signal.SIGINT, before)
    assert [(g.status, [(r["check"], r["status"]) for r in g.records if r["check"] == "x"])
            for g in other["rows"]] == [("ok", [("x", "PASS")])] * 2
    assert list(temp.iterdir()) == []


def test_sigterm_while_the_grades_are_written_writes_both_files(tmp_path):
    # SIGTERM between the CSV and the summary page: Python's default ended the grader
    # there, the CSV written, no page, its temporary file left. The two are written as
    # one now, then the stop is taken, and said.
    subs = tmp_path / "subs"
    subs.mkdir()
    for student in ("ann", "ben"):
        nbformat.write(notebook("1 + 1"), subs / f"{student}.ipynb")
    out, page = tmp_path / "out" / "grades.csv", tmp_path / "out" / "summary.html"
    out.parent.mkdir()
    script = ("import os, signal, sys\nimport motorlib.grade.cli as cli\nreal = cli.write_csv\n"
              "def write_csv(*args, **kwargs):\n    real(*args, **kwargs)\n"
              "    os.kill(os.getpid(), signal.SIGTERM)\n"
              "cli.write_csv = write_csv\nsys.exit(cli.main(sys.argv[1:]))\n")
    run = subprocess.run([sys.executable, "-c", script, str(subs), "--out", str(out), "--html",
                          str(page), "--no-execute"], capture_output=True, text=True,
                         timeout=GENEROUS)
    assert run.returncode == 143, run.stderr
    assert f"terminated after the grades were written to {out}, {page}" in run.stderr
    assert sorted(p.name for p in out.parent.iterdir()) == ["grades.csv", "summary.html"]
    assert report.is_summary(page.read_bytes()) and gradebook.is_gradebook(out.read_bytes())
