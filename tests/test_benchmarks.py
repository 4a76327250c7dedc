"""Every benchmark runs (smoke: tiny sizes, once) and follows the protocol of
benchmarks/common.py, so that none rots unnoticed. No timing is asserted: the smoke
numbers mean nothing and the machine may be loaded."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
RUN_ALL = BENCHMARKS / "run_all.py"
SCRIPTS = sorted(BENCHMARKS.glob("bench_*.py"))
ENV = os.environ | {"MPLBACKEND": "Agg"}


def run_all(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(RUN_ALL), *args], capture_output=True,
                          text=True, env=ENV, cwd=BENCHMARKS.parent)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_benchmark_follows_the_protocol(script):
    """ratios(smoke) at top level, and the script ends by exiting with common.main(ratios)."""
    tree = ast.parse(script.read_text(), filename=str(script))
    defs = {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert "ratios" in defs, f"{script.name} defines no ratios(smoke)"
    assert [a.arg for a in defs["ratios"].args.args] == ["smoke"]
    last = tree.body[-1]
    assert isinstance(last, ast.If) and "__main__" in ast.unparse(last.test)
    assert ast.unparse(last.body[-1]) in ("raise SystemExit(common.main(ratios))",
                                          "sys.exit(common.main(ratios))")


def test_every_benchmark_smoke_runs_and_gives_rows(tmp_path):
    rows_file = tmp_path / "rows.json"
    done = run_all("--smoke", "--jobs", "2", "--json", str(rows_file))
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    rows = json.loads(rows_file.read_text())
    assert sorted(rows) == [p.name for p in SCRIPTS]
    for name, bench_rows in rows.items():
        assert bench_rows, f"{name} gave no ratio rows"
        for row in bench_rows:
            assert row["name"] and row["target"] > 0, (name, row)
            assert row["name"] in done.stdout      # the one table lists every row
    assert "every ratio" in done.stdout and "load average" in done.stdout
    # the notebooks' kernels draw inline, as a student's do, although ENV sets Agg
    assert "tiny.ipynb: " in done.stdout and " rendering 1 figure and " in done.stdout


FAKE_MISS = """import common

def ratios(smoke):
    return [common.Ratio("fake twice its budget", 2.0, 1.0)]
"""


def test_run_all_fails_on_a_missed_target_a_crash_and_no_ratios(tmp_path):
    miss = tmp_path / "bench_miss.py"
    miss.write_text(FAKE_MISS)
    crash = tmp_path / "bench_crash.py"
    crash.write_text("raise RuntimeError('broken benchmark')\n")
    bare = tmp_path / "bench_bare.py"
    bare.write_text("X = 1\n")

    done = run_all(str(miss), str(crash), str(bare))
    assert done.returncode == 1
    assert "fake twice its budget" in done.stdout and "MISS" in done.stdout
    assert "broken benchmark" in done.stderr
    assert "bench_bare.py defines no ratios(smoke)" in done.stderr
    assert "FAILED: bench_crash.py, bench_bare.py" in done.stdout

    smoke = run_all("--smoke", str(miss))          # smoke judges no target
    assert smoke.returncode == 0, smoke.stdout + smoke.stderr
    assert "MISS" not in smoke.stdout and "fake twice its budget" in smoke.stdout


def test_run_all_rejects_a_missing_benchmark(tmp_path):
    done = run_all(str(tmp_path / "bench_none.py"))
    assert done.returncode == 2 and "bench_none.py not found" in done.stderr
