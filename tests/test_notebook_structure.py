"""The notebooks' shape (issue 14): at most 45 cells, working relative links, linked references.

These read the notebook files only (no kernel); nbval executes them.
"""

import base64
import io
import json
import re
from pathlib import Path

import pytest
from PIL import Image

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("[0-9][0-9]*_*.ipynb"))
# the notebooks reshaped by issue 14 so far (at most 45 cells, linked references); 01 follows
# with issue 14's part for it: add it here then
RESHAPED = ["02_data_fit", "03_model_comparison", "04_pid_tuning", "04b_pid_practice",
            "05_lab_analysis"]


def _markdown(path):
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    return [("".join(c["source"]) if c["cell_type"] == "markdown" else "") for c in cells]


def test_the_notebooks_are_found():
    names = [nb.stem for nb in NOTEBOOKS]
    assert "04b_pid_practice" in names and len(names) >= 6


@pytest.mark.parametrize("stem", RESHAPED)
def test_at_most_45_cells(stem):
    assert len(_markdown(NOTEBOOKS[0].parent / f"{stem}.ipynb")) <= 45


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_relative_links_point_to_files(path):
    text = "\n".join(_markdown(path))
    targets = re.findall(r"\]\((?!https?://)([^)#\s]+)", text)
    missing = [target for target in targets if not (path.parent / target).exists()]
    assert missing == []


@pytest.mark.parametrize("stem", RESHAPED)
def test_every_reference_has_a_link(stem):
    text = "\n".join(_markdown(NOTEBOOKS[0].parent / f"{stem}.ipynb"))
    references = text.split("## References", 1)[1]
    entries = [line for line in references.splitlines() if re.match(r"\s*(\*|\d+\.)\s", line)]
    assert entries
    # an entry may run over several lines: join each with its continuation lines
    blocks = re.split(r"\n(?=\s*(?:\*|\d+\.)\s)", references.strip())[1:]
    unlinked = [block.splitlines()[0] for block in blocks if "](http" not in block]
    assert unlinked == []


@pytest.mark.parametrize("stem", RESHAPED)
def test_cross_references_to_notebooks_are_links(stem):
    text = "\n".join(_markdown(NOTEBOOKS[0].parent / f"{stem}.ipynb"))
    bare = re.findall(r"(?<!\[)\b[Nn]otebook 0[1-5]b?\b(?!\]\()", text)
    assert bare == []


def test_own_recordings_walkthrough_reads_three_formats():
    # issue 15: 05's "Use your own recordings" is a walkthrough run by nbval: a QETii .mat, a
    # QUARC matrix (written to a temporary folder, never into data/) and a CSV, each read and
    # checked by claims; the detection warning is caught, so no stored output shows one
    path = NOTEBOOKS[0].parent / "05_lab_analysis.ipynb"
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    ids = [c["id"] for c in cells]
    assert cells[ids.index("b3bb6084")]["source"][0].startswith("## Use your own recordings")
    walk = cells[ids.index("b3bb6084") + 1]
    code = "".join(walk["source"])
    for needle in ('data_path("lab", "no_weights.mat")',
                   'columns=("time", "reference", "position")',
                   "tempfile.TemporaryDirectory()", "warnings.catch_warnings(record=True)",
                   "DCmotor_step_closed_exp.csv", "keiel-position-pid", "ml.check.claim("):
        assert needle in code
    text = "".join("".join(o.get("text", "")) for o in walk["outputs"])
    assert text.count("claim holds:") >= 4 and "(a) QETii" in text and "(c) " in text
    streams = [o for c in cells if c["cell_type"] == "code" for o in c["outputs"]
               if o.get("name") == "stderr" or o["output_type"] == "error"]
    assert streams == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_figure_cell_ends_by_showing_it(path):
    """A cell that leaves a pyplot figure open is drawn twice by the inline backend:
    matplotlib's post-execute ``draw_all`` renders it (a full Agg draw nobody sees),
    then the backend's flush renders it again for the PNG. ``plt.show()`` at the end
    of the cell displays and closes it, so it is drawn once (issue 16)."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    unshown = []
    for index, cell in enumerate(cells):
        figures = [o for o in cell.get("outputs", []) if "image/png" in o.get("data", {})
                   and "".join(o["data"].get("text/plain", "")).startswith("<Figure size")]
        lines = "".join(cell["source"]).rstrip().splitlines()
        if figures and lines[-1] != "plt.show()":
            unshown.append(index)
    assert unshown == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_stored_figure_fits_its_canvas(path):
    """Each figure's PNG is the figure's own size (``<Figure size 900x350 ...>``): drawn
    once by ``motorlib.inline``, with nothing across its edge. A title wider than the
    figure, say, makes the inline backend widen the PNG to show it (drawn twice)."""
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    misfits = []
    for index, cell in enumerate(cells):
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            size = re.match(r"<Figure size (\d+)x(\d+)", "".join(data.get("text/plain", "")))
            if "image/png" in data and size:
                png = Image.open(io.BytesIO(base64.b64decode(data["image/png"])))
                if png.size != (int(size[1]), int(size[2])):
                    misfits.append((index, png.size, size[0]))
    assert misfits == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_notebook_leaves_temporary_files_behind(path):
    # tempfile.mkdtemp's folder outlives the kernel: each Run All of 05 left its repaired
    # copies in the student's /tmp. A TemporaryDirectory goes with the kernel (or its block).
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert not re.search(r"\b(mkdtemp|mkstemp|NamedTemporaryFile\([^)]*delete\s*=\s*False)",
                         code)
