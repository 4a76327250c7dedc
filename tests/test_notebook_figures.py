"""Every figure a notebook draws labels its axes with units and has a legend for its lines.

Each notebook runs in a fresh Python process (an IPython shell, the Agg backend, so
nothing is rendered). After every cell the figures it left open are inspected and closed:

* an axis that shows tick labels has a label, and the label names a unit in parentheses
  ("time (s)", "angle / amplitude (rad/rad)");
* axes with two or more labelled lines or collections belong to a figure with a legend
  (on any of its axes: a row of panels may carry one legend for all).

Axes without a frame (the schemdraw diagrams) and hidden axes (a twin's x axis) are left
out. No speed is asserted.

Run one notebook by hand: ``python tests/test_notebook_figures.py notebooks/05_lab_analysis.ipynb``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]*_*.ipynb"))
UNIT = re.compile(r"\(.+\)")


def figure_problems(fig) -> list[str]:
    """What the figure lacks, one line per axis or axes (empty: nothing)."""
    problems = []
    has_legend = bool(fig.legends) or any(ax.get_legend() is not None for ax in fig.axes)
    for ax in fig.axes:
        if not (ax.get_visible() and ax.axison):
            continue
        name = ax.get_title() or fig.get_suptitle() or "untitled"
        for axis, label in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
            shows_ticks = axis.get_visible() and any(
                t.get_visible() and t.get_text() for t in axis.get_ticklabels())
            if shows_ticks and not label:
                problems.append(f"{name!r}: its {axis.axis_name} axis has no label")
            elif label and not UNIT.search(label):
                problems.append(f"{name!r}: {label!r} names no unit in parentheses")
        labelled = [a for a in [*ax.get_lines(), *ax.collections]
                    if not str(a.get_label()).startswith("_")]
        if len(labelled) > 1 and not has_legend:
            problems.append(f"{name!r}: {len(labelled)} labelled lines and no legend")
    return problems


def _run(notebook: Path) -> list[str]:
    """Execute ``notebook`` here and return the problems of every figure it leaves open."""
    import contextlib
    import io

    import matplotlib
    import nbformat

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from IPython.core.interactiveshell import InteractiveShell

    os.chdir(notebook.parent)
    shell = InteractiveShell.instance()
    found = []
    for cell in nbformat.read(notebook, as_version=4).cells:
        if cell.cell_type != "code":
            continue
        with contextlib.redirect_stdout(io.StringIO()):
            result = shell.run_cell(cell.source)
        if not result.success:
            raise RuntimeError(f"{notebook.name}: a cell failed: {cell.source[:80]!r}")
        for number in plt.get_fignums():
            found += [f"{notebook.name}: {p}" for p in figure_problems(plt.figure(number))]
        plt.close("all")
    return found


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_figure_labels_its_axes_with_units(notebook):
    env = os.environ | {"MPLBACKEND": "Agg", "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    done = subprocess.run([sys.executable, __file__, str(notebook)], capture_output=True,
                          text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads(done.stdout.splitlines()[-1]) == []


def test_a_figure_without_labels_or_legend_is_named():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2)
    left.plot([0, 1], [0, 1], label="a")
    left.plot([0, 1], [1, 0], label="b")
    left.set_title("left")
    right.set_xlabel("time")
    right.set_ylabel("angle (rad)")
    problems = figure_problems(fig)
    plt.close(fig)
    assert problems == ["'left': its x axis has no label", "'left': its y axis has no label",
                        "'left': 2 labelled lines and no legend",
                        "'untitled': 'time' names no unit in parentheses"]


if __name__ == "__main__":
    print(json.dumps(_run(Path(sys.argv[1]).resolve())))
