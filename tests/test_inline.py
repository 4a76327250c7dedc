"""motorlib.inline: a notebook's figures laid out once and drawn once, same picture.

The reference is IPython's own inline path (``IPython.core.pylabtools.print_figure`` with
``bbox_inches="tight"``, what Jupyter shows for any figure): the picture must match it.
"""

import base64
import io
import subprocess
import sys
import textwrap

import matplotlib
import matplotlib.figure
import matplotlib.pyplot as plt
import numpy as np
import PIL.Image
import pytest
from IPython.core.pylabtools import print_figure

from motorlib import inline


def _figure(layout="constrained"):
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6, 4), layout=layout)
    t = np.linspace(0, 1, 200)
    top.plot(t, np.sin(20 * t), label="sine")
    top.set(ylabel="angle (rad)", title="two axes, long labels")
    top.legend()
    bottom.plot(t, 1e4 * t, color="C1")
    bottom.set(xlabel="time (s)", ylabel="speed (rad/s)")
    return fig


def _pixels(b64):
    return np.asarray(PIL.Image.open(io.BytesIO(base64.b64decode(b64))).convert("L"), float)


def _content(image):
    """The image cropped to what is not white background."""
    rows, cols = np.nonzero(image < 250)
    return image[rows.min():rows.max() + 1, cols.min():cols.max() + 1]


def _count_draws(monkeypatch):
    calls = {"draw": 0, "layout": 0}
    draw = matplotlib.figure.Figure.draw
    execute = matplotlib.layout_engine.ConstrainedLayoutEngine.execute

    def counted_draw(self, renderer):
        calls["draw"] += 1
        return draw(self, renderer)

    def counted_execute(self, fig):
        calls["layout"] += 1
        return execute(self, fig)

    monkeypatch.setattr(matplotlib.figure.Figure, "draw", counted_draw)
    monkeypatch.setattr(matplotlib.layout_engine.ConstrainedLayoutEngine, "execute",
                        counted_execute)
    return calls


def test_a_laid_out_figure_is_drawn_once_where_ipython_draws_it_twice(monkeypatch):
    fig = _figure()
    calls = _count_draws(monkeypatch)
    print_figure(fig, "png", base64=True)
    assert calls == {"draw": 2, "layout": 1}        # IPython's: the dry run, then the PNG
    calls.update(draw=0, layout=0)
    inline.png(fig)
    assert calls == {"draw": 1, "layout": 1}
    plt.close(fig)


def test_the_picture_is_ipythons_at_the_figures_size():
    fig = _figure()
    ours = _pixels(inline.png(fig))
    theirs = _pixels(print_figure(fig, "png", base64=True))
    plt.close(fig)
    assert ours.shape == (400, 600)                 # 6 x 4 in at 100 dpi, not cropped
    mine, reference = _content(ours), _content(theirs)
    assert abs(mine.shape[0] - reference.shape[0]) <= 1
    assert abs(mine.shape[1] - reference.shape[1]) <= 1
    rows, cols = min(mine.shape[0], reference.shape[0]), min(mine.shape[1], reference.shape[1])
    difference = np.abs(mine[:rows, :cols] - reference[:rows, :cols])
    assert difference.mean() < 2.0                  # anti-aliasing at a sub-pixel offset


def test_skipping_the_layout_would_be_seen():
    """The comparison above can fail: the same figure drawn without its layout differs."""
    laid_out = _figure()
    unlaid = _figure(layout=None)
    mine = _content(_pixels(inline.png(laid_out)))
    other = _content(_pixels(print_figure(unlaid, "png", base64=True, bbox_inches=None)))
    plt.close(laid_out)
    plt.close(unlaid)
    rows, cols = min(mine.shape[0], other.shape[0]), min(mine.shape[1], other.shape[1])
    assert mine.shape != other.shape or np.abs(mine[:rows, :cols] - other[:rows, :cols]).mean() > 5


def test_the_layout_engine_is_left_as_it_was_even_when_drawing_fails():
    fig = _figure()
    engine = fig.get_layout_engine()

    def failing(fig, **kwargs):
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        inline.png(fig, original=failing)
    assert fig.get_layout_engine() is engine
    plt.close(fig)


@pytest.mark.parametrize("layout", [None, "none"])
def test_a_figure_without_a_layout_goes_through_ipythons_path_untouched(layout):
    fig = _figure(layout=layout)
    seen = []
    inline.png(fig, original=lambda fig, **kwargs: seen.append(kwargs))
    assert seen == [{}]                             # IPython keeps its bbox_inches="tight"
    plt.close(fig)


@pytest.mark.parametrize("rc", ["figure.autolayout", "figure.constrained_layout.use"])
def test_an_rc_that_would_put_an_engine_back_leaves_ipythons_path(rc):
    fig = _figure()
    seen = []
    with matplotlib.rc_context({rc: True}):
        inline.png(fig, original=lambda fig, **kwargs: seen.append(kwargs))
    assert seen == [{}]
    plt.close(fig)


def test_tight_layout_figures_are_laid_out_once_too():
    fig = _figure(layout="tight")
    seen = []
    inline.png(fig, original=lambda fig, **kwargs: seen.append(
        (kwargs, fig.get_layout_engine())))
    assert seen == [({"bbox_inches": None}, None)]
    assert isinstance(fig.get_layout_engine(), matplotlib.layout_engine.TightLayoutEngine)
    plt.close(fig)


def test_install_needs_an_ipython_shell():
    assert inline.install() is False                # pytest: no shell, backend Agg


def test_install_in_an_inline_kernel_wraps_the_png_formatter_once():
    """In a fresh process: an IPython shell, the inline backend, ``import motorlib``.

    There ``import motorlib`` also leaves BLAS on one thread (``keep_blas_on_one_thread``).
    """
    script = textwrap.dedent("""
        import base64, io, os
        os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
        from IPython.core.interactiveshell import InteractiveShell
        shell = InteractiveShell.instance()
        import matplotlib.pyplot as plt
        from matplotlib.figure import Figure
        import PIL.Image
        import motorlib
        formatter = shell.display_formatter.formatters["image/png"]
        ours = formatter.lookup_by_type(Figure)
        assert motorlib.inline.install() is True    # a second install wraps nothing more
        assert formatter.lookup_by_type(Figure) is ours
        assert ours.func is motorlib.inline.png, ours
        fig, ax = plt.subplots(figsize=(3, 2), layout="constrained")
        ax.plot([0, 1], [1, 0])
        data, _ = shell.display_formatter.format(fig)
        size = PIL.Image.open(io.BytesIO(base64.b64decode(data["image/png"]))).size
        import threadpoolctl
        blas = {i["num_threads"] for i in threadpoolctl.threadpool_info()
                if i["user_api"] == "blas"}
        assert blas == {1}, blas                    # BLAS on one thread in a kernel
        print(size)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "(300, 200)"


def test_a_plain_script_keeps_its_figures_and_blas_threads():
    script = textwrap.dedent("""
        import threadpoolctl
        def blas():
            return [i["num_threads"] for i in threadpoolctl.threadpool_info()
                    if i["user_api"] == "blas"]
        import numpy, scipy.linalg
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig = plt.figure()
        backend, before = matplotlib.get_backend(), blas()
        import motorlib, sys
        assert blas() == before, (before, blas())
        assert plt.get_fignums() == [fig.number] and matplotlib.get_backend() == backend
        assert "IPython" not in sys.modules           # not imported by motorlib either
        print("ok")
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_a_title_wider_than_the_figure_is_shown_whole_as_ipython_shows_it():
    fig = _figure()
    fig.axes[0].set_title("a title far wider than the six inches of this figure " * 3)
    ours = _pixels(inline.png(fig))
    theirs = _pixels(print_figure(fig, "png", base64=True))
    plt.close(fig)
    assert ours.shape == theirs.shape and ours.shape[1] > 600     # widened to show it
    assert np.abs(ours - theirs).mean() < 0.5


@pytest.mark.parametrize("x", np.linspace(0.80, 0.99, 7))
def test_a_text_or_line_past_the_edge_is_seen_wherever_it_crosses(x):
    fig = _figure()
    inline.png(fig)
    assert not inline._reaches_the_edge(fig)
    fig.set_layout_engine(None)                         # as laid out: no layout makes room
    annotation = fig.axes[1].annotate("past the right edge", (1.0, 0.5), xytext=(x, 0.5),
                                      textcoords="figure fraction", annotation_clip=False)
    print_figure(fig, "png", base64=True, bbox_inches=None)
    assert inline._reaches_the_edge(fig)                # a gap between words, or a glyph
    annotation.remove()
    top = fig.axes[0]                                   # a line drawn across the edge
    top.plot([0.5, 1.3], [0.5, 0.5], transform=top.transAxes, clip_on=False)
    print_figure(fig, "png", base64=True, bbox_inches=None)
    assert inline._reaches_the_edge(fig)
    plt.close(fig)


def test_a_closed_figure_a_widgets_is_drawn_once_too(monkeypatch):
    fig = _figure()
    plt.close(fig)                                  # widgets.FigureView closes its figure
    calls = _count_draws(monkeypatch)
    size = _pixels(inline.png(fig)).shape
    assert calls == {"draw": 1, "layout": 1} and size == (400, 600)


def test_a_layout_that_fails_leaves_the_figure_to_ipythons_path(monkeypatch):
    fig = _figure()

    def failing(self, fig):
        raise ValueError("cannot lay out")          # what matplotlib's Figure.draw ignores

    monkeypatch.setattr(matplotlib.layout_engine.ConstrainedLayoutEngine, "execute", failing)
    seen = []
    inline.png(fig, original=lambda fig, **kwargs: seen.append(kwargs))
    assert seen == [{}]
    plt.close(fig)
