"""Benchmark: every notebook's Run All against a notebook that only imports motorlib.

Target (issue 16): each notebook's Run All <= 2x the import-only notebook, and
``import motorlib`` itself is measured by ``bench_import.py``.

Each notebook runs in a fresh kernel through nbclient (as nbval and nbconvert do),
with one cell appended that reads the kernel's CPU time (``resource.getrusage``, the
kernel and any child it started): the ratio judged is kernel CPU over the import-only
notebook's kernel CPU, in interleaved rounds (floor, notebook, floor, ...), the median of
the ratios within a round. CPU time leaves out the machine's other load; the wall-clock
time of the whole Run All (kernel start included) is printed beside it.

Where a notebook's time goes is printed too, measured in the same runs: the main
thread's CPU spent rendering figures (every ``print_figure``, the inline backend's PNG
included, and every layout run outside one, as ``motorlib.inline`` runs it: a cell
prepended before the notebook wraps them) and the CPU of the threads Python does not
know (OpenBLAS's workers, which spin for about 0.1 s after each LAPACK call wakes them;
read from ``/proc``, so Linux only).

Run: ``python benchmarks/bench_notebooks.py [--smoke]`` (smoke: one round of a two-cell
notebook, one simulation and its figure, against the floor).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import common
import nbclient
import nbformat
from jupyter_client.manager import KernelManager

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]*_*.ipynb"))
ROUNDS = 3
TARGET = 2.0
# the kernel draws its figures as a student's does (PNG, inline), whatever MPLBACKEND the
# caller has (``make bench`` sets Agg, under which a kernel renders nothing)
STUDENT_ENV = os.environ | {"MPLBACKEND": "module://matplotlib_inline.backend_inline"}
FIGURE_CLOCK = """\
import time as _time
import matplotlib.backend_bases as _backend_bases
import matplotlib.layout_engine as _layout_engine
_figures = [0, 0.0]
_depth = [0]
def _clocked(method, counts):
    def timed(*args, **kwargs):
        start = _time.thread_time()
        _depth[0] += 1
        try:
            return method(*args, **kwargs)
        finally:
            _depth[0] -= 1
            if _depth[0] == 0:            # a layout inside print_figure is counted once
                _figures[0] += counts
                _figures[1] += _time.thread_time() - start
    return timed
_backend_bases.FigureCanvasBase.print_figure = _clocked(
    _backend_bases.FigureCanvasBase.print_figure, 1)
for _engine in (_layout_engine.ConstrainedLayoutEngine, _layout_engine.TightLayoutEngine):
    _engine.execute = _clocked(_engine.execute, 0)
"""
CPU_PROBE = """\
import os, resource, threading
_self = resource.getrusage(resource.RUSAGE_SELF)
_kids = resource.getrusage(resource.RUSAGE_CHILDREN)
_python = {t.native_id for t in threading.enumerate()}
_native = 0.0
for _tid in os.listdir("/proc/self/task") if os.path.isdir("/proc/self/task") else []:
    try:                                  # a thread may end while this loop reads
        with open(f"/proc/self/task/{_tid}/stat") as _f:
            _fields = _f.read().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        continue
    if int(_tid) not in _python:
        _native += (int(_fields[11]) + int(_fields[12])) / os.sysconf("SC_CLK_TCK")
print(_self.ru_utime + _self.ru_stime + _kids.ru_utime + _kids.ru_stime, *_figures, _native)
"""


def import_only() -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("import motorlib as ml")]
    return nb


def tiny() -> nbformat.NotebookNode:
    """The smoke run's notebook: the import and one short simulation, plotted."""
    nb = import_only()
    nb.cells.append(nbformat.v4.new_code_cell(
        "t = ml.time_vector(0.1, 1e-3)\n"
        "ml.simulate(ml.first_order(17.49, 0.0815) * ml.integrator(), ml.PID(kp=5), t, "
        "ml.step(t)).plot();"))
    return nb


class Run(NamedTuple):
    """One Run All: kernel CPU and wall seconds, and where part of the CPU went."""

    cpu: float
    wall: float
    figures: int           # figures rendered
    figure_cpu: float      # main-thread CPU seconds rendering them
    native_cpu: float      # CPU seconds of threads Python does not know (BLAS workers)


def run_all(nb: nbformat.NotebookNode) -> Run:
    """Execute ``nb`` top to bottom in a fresh kernel and time it."""
    nb = nbformat.from_dict(nb)                   # a copy: the probes are not kept
    nb.cells.insert(0, nbformat.v4.new_code_cell(FIGURE_CLOCK))
    nb.cells.append(nbformat.v4.new_code_cell(CPU_PROBE))
    with tempfile.TemporaryDirectory() as sockets:     # IPC: no TCP port to race for
        km = KernelManager(kernel_name="python3", transport="ipc", ip=f"{sockets}/kernel")
        client = nbclient.NotebookClient(nb, km=km, timeout=1800, resources={
            "metadata": {"path": str(ROOT / "notebooks")}})
        start = time.perf_counter()
        try:
            client.execute(env=STUDENT_ENV)
            wall = time.perf_counter() - start        # kernel start and Run All
        finally:
            if km.has_kernel:                         # nbclient stops only kernels it made:
                km.shutdown_kernel()                  # gracefully, so its atexit cleanup runs
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.get("name") == "stdout")
    cpu, figures, figure_cpu, native_cpu = text.split()[-4:]
    return Run(float(cpu), wall, int(figures), float(figure_cpu), float(native_cpu))


def ratios(smoke: bool) -> list[common.Ratio]:
    rounds = 1 if smoke else ROUNDS
    floor_nb = import_only()
    loaded = ({"tiny.ipynb": tiny()} if smoke else
              {p.name: nbformat.read(p, as_version=4) for p in NOTEBOOKS})
    times: dict[str, list[Run]] = {name: [] for name in loaded}
    floors: list[Run] = []
    per_round: dict[str, list[float]] = {name: [] for name in loaded}
    for _ in range(rounds):
        for name, nb in loaded.items():
            base = run_all(floor_nb)
            mine = run_all(nb)
            floors.append(base)
            times[name].append(mine)
            per_round[name].append(mine.cpu / base.cpu)

    def median(runs: list[Run], field: str) -> float:
        return statistics.median(getattr(run, field) for run in runs)

    floor_cpu, floor_wall = median(floors, "cpu"), median(floors, "wall")
    print(f"import-only notebook: {floor_cpu:.2f} s kernel CPU ({median(floors, 'native_cpu'):.2f}"
          f" s in BLAS and other native threads), {floor_wall:.2f} s wall "
          f"(medians of {len(floors)})")
    rows = []
    for name, runs in times.items():
        cpu, wall, figures = median(runs, "cpu"), median(runs, "wall"), runs[0].figures
        print(f"{name}: {cpu:.2f} s kernel CPU, of which {median(runs, 'figure_cpu'):.2f} s "
              f"rendering {figures} figure{'s' * (figures != 1)} and "
              f"{median(runs, 'native_cpu'):.2f} s in native threads; {wall:.2f} s wall "
              f"({wall / floor_wall:.2f}x the import-only notebook's)")
        rows.append(common.Ratio(f"Run All {name} / import-only notebook (kernel CPU)",
                                 statistics.median(per_round[name]), TARGET,
                                 f"{cpu:.2f} s / {floor_cpu:.2f} s CPU; wall {wall:.1f} s"))
    return rows


if __name__ == "__main__":
    sys.exit(common.main(ratios))
