"""A notebook's inline figures, laid out once and drawn once.

IPython's inline backend saves each figure with ``bbox_inches="tight"``. For a figure
with a layout engine, matplotlib then works through it three times: a dry-run draw that
runs the layout, a pass that measures the tight box, and the draw into the PNG. Every
pass recomputes each axis's ticks and text extents, and that is most of a figure's
cost. Constrained and tight layout keep everything inside the canvas, within their
padding, so the tight box crops almost nothing. :func:`png` therefore runs the figure's
own layout once and draws once, at the figure's size, for the same picture. When that
drawing reaches the canvas's edge (a title wider than the figure, say) the tight box
is needed after all, and IPython's path draws it again. Figures without a constrained
or tight layout engine go through IPython's own path unchanged.

``import motorlib`` calls :func:`install` when it runs inside IPython: under the inline
backend (a notebook's default) it wraps the kernel's PNG formatter for figures.
Changing ``%config InlineBackend.figure_formats`` later puts IPython's own back.

>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import matplotlib.pyplot as plt
>>> fig, ax = plt.subplots(figsize=(4, 2), layout="constrained")
>>> _ = ax.plot([0, 1], [0, 1])
>>> import base64, io, PIL.Image
>>> PIL.Image.open(io.BytesIO(base64.b64decode(png(fig)))).size   # 4 x 2 in at 100 dpi
(400, 200)
>>> fig.get_layout_engine() is not None                             # left as it was
True
>>> plt.close(fig)
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable

import matplotlib
import numpy as np
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine, TightLayoutEngine
from matplotlib.legend import Legend
from matplotlib.offsetbox import OffsetBox
from matplotlib.text import Text

INLINE_BACKENDS = ("inline", "module://matplotlib_inline.backend_inline")


def _ipython_png(fig: Figure, **kwargs) -> str | None:
    from IPython.core.pylabtools import print_figure

    return print_figure(fig, "png", base64=True, **kwargs)


def png(fig: Figure, original: Callable[..., str | None] = _ipython_png) -> str | None:
    """``fig`` as a base64 PNG: one layout and one draw when its layout engine allows.

    ``original`` renders the figures this cannot (IPython's formatter, with its
    ``bbox_inches="tight"``): those without a constrained or tight layout engine, and any
    while the rcParams ``figure.autolayout`` or ``figure.constrained_layout.use`` are set
    (``set_layout_engine(None)`` would then put an engine back).
    """
    engine = fig.get_layout_engine()
    if (not isinstance(engine, (ConstrainedLayoutEngine, TightLayoutEngine))
            or matplotlib.rcParams["figure.autolayout"]
            or matplotlib.rcParams["figure.constrained_layout.use"]):
        return original(fig)
    if type(fig.canvas) is FigureCanvasBase:   # a closed figure (a widget's): give it
        FigureCanvasAgg(fig)                      # the inline backend's canvas to keep
    try:
        engine.execute(fig)
    except ValueError:                    # matplotlib's own draw ignores these too
        return original(fig)
    fig.set_layout_engine(None)           # no engine: print_figure skips its dry run
    try:
        data = original(fig, bbox_inches=None)
    finally:
        fig.set_layout_engine(engine)
    if data is not None and _reaches_the_edge(fig):
        return original(fig)              # e.g. a title wider than the figure: the tight box
    return data


def _reaches_the_edge(fig: Figure) -> bool:
    """Whether the last draw may have left something outside the canvas.

    Constrained and tight layout keep a margin of background round the figure. This
    looks at the texts and legends placed on the figure and its axes (the ones a layout
    cannot shrink: titles, annotations, legends), and at the canvas's outer pixels, which
    catch anything else drawn across the edge. Without an Agg canvas it cannot look: True.
    """
    try:
        pixels = np.asarray(fig.canvas.buffer_rgba())
    except AttributeError:
        return True
    renderer = fig.canvas.get_renderer()
    canvas = fig.bbox.padded(0.5)
    placed = [*fig.get_children(), *(child for ax in fig.axes for child in ax.get_children())]
    for artist in placed:
        if (isinstance(artist, (Text, Legend, OffsetBox)) and artist.get_visible()
                and not (isinstance(artist, Text) and not artist.get_text())):
            box = artist.get_window_extent(renderer)
            if not (canvas.contains(box.x0, box.y0) and canvas.contains(box.x1, box.y1)):
                return True
    background = np.round(np.asarray(to_rgba(fig.get_facecolor())) * 255)
    edge = np.concatenate([pixels[0], pixels[-1], pixels[:, 0], pixels[:, -1]])
    return bool(np.any(np.abs(edge.astype(float) - background) > 2))


def shell() -> object | None:
    """The running IPython shell (a Jupyter kernel's), or None; never imports IPython."""
    ipython = sys.modules.get("IPython")
    return ipython.get_ipython() if ipython is not None else None


def install() -> bool:
    """Render the running IPython kernel's inline PNG figures with :func:`png`.

    Returns False (and changes nothing) outside an IPython shell or under another
    matplotlib backend. Installing twice wraps once.
    """
    running = shell()
    if running is None or matplotlib.get_backend(auto_select=False) not in INLINE_BACKENDS:
        return False
    import matplotlib_inline.backend_inline  # noqa: F401  (registers IPython's formatters, once)

    formatter = running.display_formatter.formatters["image/png"]
    try:
        original = formatter.lookup_by_type(Figure)
    except KeyError:                          # PNG figures switched off: leave them off
        return False
    if getattr(original, "_motorlib_png", False):
        return True
    ours = functools.partial(png, original=original)
    ours._motorlib_png = True
    formatter.for_type(Figure, ours)
    return True
