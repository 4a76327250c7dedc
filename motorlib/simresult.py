"""The closed loop's signals at the sample times: :class:`SimResult`, what
:func:`motorlib.simulate` returns, with its metrics and its plot.

Examples
--------
>>> import motorlib as ml
>>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
>>> t = ml.time_vector(1.0, 1e-3)
>>> res = ml.simulate(P, ml.PID(kp=1.0), t, ml.step(t))
>>> type(res).__name__, res.saturation_reached, round(res.peak_voltage, 3)
('SimResult', False, 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .pid import PID

__all__ = ["SimResult"]


@dataclass(frozen=True)
class SimResult:
    """The closed loop's signals at the sample times.

    Attributes
    ----------
    t, r, y : numpy.ndarray
        Time (s), reference and plant output (rad, or rad/s for velocity control).
    u : numpy.ndarray
        Plant voltage after the saturation (V), just after each sample instant.
    v : numpy.ndarray
        Unsaturated controller output (V).
    e : numpy.ndarray
        Error r - y.
    integral : numpy.ndarray
        The integral term (V).
    saturated : numpy.ndarray
        Boolean, True where u is at a limit.
    disturbance : numpy.ndarray
        The disturbance used (zeros if none).
    ctrl : PID
        The controller simulated.
    n_switches : int
        Switching instants located inside sample steps (continuous controller).
    output : str
        "position" or "velocity": what y is.
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    e: np.ndarray
    integral: np.ndarray
    saturated: np.ndarray
    disturbance: np.ndarray
    ctrl: PID
    n_switches: int = 0
    output: str = "position"

    @property
    def saturation_reached(self) -> bool:
        """True when the voltage hit a limit at some sample."""
        return bool(np.any(self.saturated))

    @property
    def peak_voltage(self) -> float:
        """max |u| (V)."""
        return float(np.max(np.abs(self.u)))

    @property
    def finite(self) -> bool:
        """True when every signal is finite (an unsaturated unstable loop may overflow)."""
        return bool(np.all(np.isfinite(self.y)) and np.all(np.isfinite(self.u)))

    def metrics(self) -> dict:
        """Tracking metrics of the run (:func:`motorlib.tracking_metrics` means).

        For a square-wave reference (two levels): ``rise_time``, ``settling_time`` (inf and
        ``settled`` False when an edge did not settle), ``overshoot`` (%),
        ``steady_state_error`` (mean |error| at the end of the edges); always
        ``peak_voltage`` (V), ``iae`` (integral of |r - y| over the run) and
        ``max_error`` (max |r - y| over the last quarter of the run). Never NaN.

        Examples
        --------
        >>> import motorlib as ml
        >>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
        >>> t = ml.time_vector(5.0, 1e-3)
        >>> m = ml.simulate(P, ml.PID(kp=1.0), t, ml.square(t, 1.0, 0.4)).metrics()
        >>> round(m["rise_time"], 3), m["settled"], round(m["overshoot"], 2)
        (0.102, True, 23.49)

        (Second order, zeta = 1/(2 sqrt(K tau)) = 0.419: overshoot 23.5 %.)
        """
        from .metrics import tracking_metrics

        err = np.abs(self.r - self.y)
        if not np.all(np.isfinite(err)):
            err = np.where(np.isfinite(err), err, np.finfo(float).max)
        out = {
            "peak_voltage": self.peak_voltage if self.finite else math.inf,
            "iae": float(np.trapezoid(err, self.t)),
            "max_error": float(np.max(err[3 * err.size // 4:])),
        }
        if np.unique(self.r).size != 2:     # not a square wave: no step metrics
            return out
        try:
            tm = tracking_metrics(self.t, self.r, np.nan_to_num(self.y)).mean
        except ValueError:                   # no full edge in the record
            return out
        out.update(rise_time=tm["rise_time"], settling_time=tm["settling_time"],
                   settled=tm["settled"], overshoot=tm["overshoot"],
                   steady_state_error=tm["abs_steady_state_error"], n_edges=tm["n_edges"])
        return out

    def plot(self, axes: Sequence | None = None, *, label: str | None = None,
             reference: bool = True, limits: bool = True, unit: str | None = None,
             **line_kw) -> Sequence:
        """Output (and reference) above, voltage (and its limits) below; returns the axes.

        Like python-control's ``TimeResponseData.plot``: the result draws itself, through
        :func:`motorlib.plots.loop_response` (see there for the arguments; ``unit``
        defaults to rad or rad/s after ``output``). Pass the returned axes to the next
        run's ``plot`` to overlay runs.

        Examples
        --------
        >>> import motorlib as ml
        >>> t = ml.time_vector(2.5, 1e-3)
        >>> runs = [ml.simulate(ml.first_order(17.5, 0.08) * ml.integrator(), ml.PID(kp=kp),
        ...                     t, ml.square(t)) for kp in (1, 3)]
        >>> axes = runs[0].plot(label="kp = 1")
        >>> axes = runs[1].plot(axes, label="kp = 3")
        >>> len(axes[0].lines), axes[1].get_ylabel()    # one reference, two runs
        (3, 'voltage (V)')
        """
        from .plots import loop_response

        if unit is None:
            unit = "rad" if self.output == "position" else "rad/s"
        return loop_response(self, axes, label=label, reference=reference, limits=limits,
                             unit=unit, **line_kw)
