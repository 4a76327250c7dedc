"""Plotting helpers for the notebooks.

Every function takes ``ax=None`` (a new figure is made when it is None),
draws, and returns the axes. None calls ``plt.show()`` or changes rcParams.

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import numpy as np, motorlib as ml
>>> ax = ml.plots.step(ml.velocity_tf(ml.DCMCT), np.linspace(0, 0.5, 501))
>>> ax.get_ylabel()
'velocity (rad/s)'
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import control
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from .statespace import one_blas_thread

__all__ = ["step", "response", "pzmap", "sweep", "ylabel_for", "loop_response", "VOLTAGE_LIMIT"]

#: The ``gid`` of the dotted voltage-limit lines :func:`loop_response` draws: how it
#: knows, on axes it is given again, which limits are already there.
VOLTAGE_LIMIT = "motorlib voltage limit"

_YLABELS = {
    "omega": "velocity (rad/s)",
    "theta": "angle (rad)",
    "i": "current (A)",
}


def _axes(ax: Axes | None) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    return ax


def ylabel_for(sys: control.LTI) -> str:
    """Axis label for a model's output: its signal name mapped to a quantity and unit."""
    name = sys.output_labels[0] if sys.output_labels else ""
    return _YLABELS.get(name, f"{name} (output units)")


def step(sys: control.LTI, t: np.ndarray, ax: Axes | None = None, *,
         amplitude: float = 1.0, label: str | None = None, **line_kw) -> Axes:
    """Open-loop response to a voltage step of ``amplitude`` V at t = 0.

    Parameters
    ----------
    sys : control.LTI
        Model from voltage to velocity or angle.
    t : array_like
        Uniform times, s.
    amplitude : float
        Step height, V.
    label : str, optional
        Legend entry (default: the model's name).
    """
    t = np.asarray(t, dtype=float)
    u = np.full_like(t, amplitude)
    return response(sys, t, u, ax=ax, label=label, **line_kw)


def response(sys: control.LTI, t: np.ndarray, u: np.ndarray, ax: Axes | None = None, *,
             label: str | None = None, show_input: bool = False, **line_kw) -> Axes:
    """Open-loop response of ``sys`` to the voltage ``u(t)`` (e.g. a square wave).

    The model is simulated with :func:`control.forced_response` (exact
    discretisation, so the stiff Model 1 is no problem; with one BLAS thread, see
    :func:`motorlib.statespace.one_blas_thread`).  With
    ``show_input=True`` the voltage is drawn on a right-hand axis.
    """
    ax = _axes(ax)
    with one_blas_thread():
        res = control.forced_response(sys, T=np.asarray(t, float), U=np.asarray(u, float))
    ax.plot(res.time, np.squeeze(res.outputs), label=label or sys.name, **line_kw)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel_for(sys))
    if show_input:
        right = ax.twinx()
        right.plot(res.time, u, color="0.6", lw=1, ls="--", label="voltage")
        right.set_ylabel("voltage (V)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    return ax


def pzmap(systems: control.LTI | Sequence[control.LTI], ax: Axes | None = None, *,
          labels: Sequence[str] | None = None) -> Axes:
    """Pole-zero map of one or several models on a symmetric-log real axis.

    The DCMCT's poles span three decades (about -12 and -12 900 rad/s), so a
    linear axis would hide the slow pole; the x axis is ``symlog``.
    """
    ax = _axes(ax)
    if isinstance(systems, control.LTI):
        systems = [systems]
    labels = list(labels) if labels is not None else [s.name for s in systems]
    pole_markers, zero_markers = iter("x+1*48"), iter("osd^vp")
    for i, (sys, label) in enumerate(zip(systems, labels, strict=True)):
        poles, zeros = control.poles(sys), control.zeros(sys)
        ax.scatter(poles.real, poles.imag, marker=next(pole_markers), s=90 + 40 * i,
                   linewidths=1.5, label=f"{label}: poles", zorder=3)
        if zeros.size:
            ax.scatter(zeros.real, zeros.imag, marker=next(zero_markers), s=60,
                       facecolors="none", edgecolors="k", label=f"{label}: zeros")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("real part (rad/s, symmetric log scale)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best")
    return ax


def sweep(make_model: Callable[[float], control.LTI], values: Iterable[float],
          t: np.ndarray, ax: Axes | None = None, *, name: str = "value",
          unit: str = "", amplitude: float = 1.0, cmap: str = "viridis") -> Axes:
    """Step responses of ``make_model(v)`` for each ``v`` in ``values``.

    Parameters
    ----------
    make_model : callable
        value -> model, e.g. ``lambda R: ml.velocity_tf(ml.DCMCT.with_(R=R))``.
    values : iterable of float
        Parameter values; one line each, coloured in order.
    name, unit : str
        For the legend, e.g. ``name="R", unit="ohm"``.
    """
    ax = _axes(ax)
    values = list(values)
    colours = plt.get_cmap(cmap)(np.linspace(0.0, 0.9, len(values)))
    for v, colour in zip(values, colours, strict=True):
        step(make_model(v), t, ax=ax, amplitude=amplitude, color=colour,
             label=f"{name} = {v:.3g} {unit}".rstrip())
    ax.set_title(f"step response ({amplitude:g} V) as {name} varies")
    return ax


def loop_response(res, axes: Sequence[Axes] | None = None, *, label: str | None = None,
                  reference: bool = True, limits: bool = True, unit: str = "rad",
                  **line_kw) -> Sequence[Axes]:
    """A closed-loop run of :func:`motorlib.simulate`: output (and reference) above,
    voltage (and the saturation limits) below.

    Parameters
    ----------
    res : motorlib.simulator.SimResult
        The run.
    axes : pair of Axes, optional
        Where to draw (default: a new figure with two rows sharing the time axis).
    label : str, optional
        Legend entry of this run.
    reference, limits : bool
        Also draw the reference (dashed black, once per axes) and the voltage limits
        (dotted, each value once per axes: lines whose gid is :data:`VOLTAGE_LIMIT`).
    unit : str
        Unit of the output ("rad", or "rad/s" for velocity control).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import motorlib as ml
    >>> t = ml.time_vector(2.5, 1e-3)
    >>> res = ml.simulate(ml.first_order(17.5, 0.08) * ml.integrator(), ml.PID(kp=1), t,
    ...                   ml.square(t))
    >>> ax_y, ax_u = ml.plots.loop_response(res, label="kp = 1")
    >>> _ = ml.plots.loop_response(res, (ax_y, ax_u), label="again")
    >>> ax_u.get_ylabel(), sum(line.get_gid() == ml.plots.VOLTAGE_LIMIT for line in ax_u.lines)
    ('voltage (V)', 2)
    """
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(8, 4.8), sharex=True, height_ratios=[3, 2],
                               layout="constrained")
    ax_y, ax_u = axes
    if reference and not any(line.get_label() == "reference" for line in ax_y.lines):
        ax_y.plot(res.t, res.r, "k--", lw=1, label="reference")
    (line,) = ax_y.plot(res.t, res.y, label=label, **line_kw)
    ax_u.plot(res.t, res.u, color=line.get_color(), lw=1, label=label)
    if limits:      # each limit once, however many runs share the axes
        drawn = {float(line.get_ydata()[0]) for line in ax_u.lines
                 if line.get_gid() == VOLTAGE_LIMIT}
        for value in (res.ctrl.u_min, res.ctrl.u_max):
            if np.isfinite(value) and value not in drawn:
                ax_u.axhline(value, color="0.4", ls=":", lw=1, gid=VOLTAGE_LIMIT)
    ax_y.set_ylabel(f"output ({unit})")
    ax_u.set_ylabel("voltage (V)")
    ax_u.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if label is not None:
        ax_y.legend(loc="best", fontsize="small")
    return axes
