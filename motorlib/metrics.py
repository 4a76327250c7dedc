r"""How good is a response or a model: step metrics, tracking metrics, fit %, deviation.

Definitions (the ones of MATLAB ``stepinfo`` and ``control.step_info``), for a step
from :math:`y_0` (``y_initial``) to :math:`y_f` (``y_final``) with the response
normalised as :math:`\hat y = (y - y_0)/(y_f - y_0)`:

- rise time: from the first sample with :math:`\hat y \ge 0.1` to the first with
  :math:`\hat y \ge 0.9`;
- settling time: time of the first sample after which :math:`|\hat y - 1| < 0.02`
  for good (2 % of the step size :math:`|y_f - y_0|`);
- overshoot: :math:`100\,\max(0, \max \hat y - 1)` %, undershoot
  :math:`100\,\max(0, -\min \hat y)` %;
- peak: the value of :math:`y` farthest from :math:`y_0`, and its time. It keeps its
  sign: stepinfo and step_info report ``Peak`` as :math:`\max |y|`, the same number
  for a step up from 0 and its magnitude for a step down from 0;
- steady-state error: :math:`y_f - y[-1]` (zero when ``y_final`` is not given);
- IAE: :math:`\int |y_f - y|\,dt` by the trapezoidal rule.

Times are measured from ``t[0]``, the instant of the step. Thresholds are taken on
the samples (no interpolation), as ``control.step_info`` does, so the two agree on
the same arrays.

Fit measures: :func:`fit_percent` (MATLAB ``compare``, NRMSE fit) and
:func:`average_deviation` (mean absolute deviation, and its percentage of the mean
absolute measured value).

Examples
--------
>>> import numpy as np, motorlib as ml
>>> t = np.linspace(0, 1, 1001)
>>> m = ml.step_metrics(t, 1 - np.exp(-t / 0.08))
>>> round(m["rise_time"], 3), round(m["settling_time"], 3), m["settled"]
(0.176, 0.313, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .signals import edges
from .validation import number, vector

__all__ = [
    "fit_percent",
    "average_deviation",
    "step_metrics",
    "TrackingMetrics",
    "tracking_metrics",
    "format_metric",
    "metrics_table",
]

#: Settling band (fraction of the step size) and rise-time limits, as in stepinfo.
SETTLING_BAND = 0.02
RISE_LIMITS = (0.1, 0.9)
#: A final error within this share of the step size is rounding, reported as 0: a settled
#: simulation ends a few units in the last place off (5.6e-16 rad on one machine, 2.9e-15
#: on another, for the same loop), which a table would print as if it were a result.
ROUNDING = 1e-12


def _pair(y: object, y_model: object, names: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    a = vector(y, names[0])
    b = vector(y_model, names[1])
    if a.size != b.size:
        raise ValueError(f"{names[0]} and {names[1]} must have the same length, "
                         f"got {a.size} and {b.size}")
    if a.size == 0:
        raise ValueError(f"{names[0]} must not be empty")
    return a, b


def _time_and_signal(t: object, y: object, y_name: str = "y") -> tuple[np.ndarray, np.ndarray]:
    t, y = _pair(t, y, ("t", y_name))
    if t.size < 2:
        raise ValueError("t must hold at least two samples")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    return t, y


def fit_percent(y: object, y_model: object) -> float:
    r"""Normalised RMS fit, %, as MATLAB ``compare`` reports it.

    :math:`100\,(1 - \lVert y - \hat y\rVert / \lVert y - \bar y\rVert)`: 100 is a
    perfect fit, 0 is no better than the mean of ``y``, and it can be negative.

    Parameters
    ----------
    y : array_like
        Measured signal (not constant).
    y_model : array_like
        Model output, same length.

    Examples
    --------
    >>> import motorlib as ml
    >>> ml.fit_percent([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0])
    100.0
    >>> round(ml.fit_percent([0.0, 1.0, 2.0, 3.0], [1.5, 1.5, 1.5, 1.5]), 6)
    0.0
    """
    y, y_model = _pair(y, y_model, ("y", "y_model"))
    spread = np.linalg.norm(y - y.mean())
    if spread == 0:
        raise ValueError("y is constant: fit percent is undefined for a constant measurement")
    return float(100.0 * (1.0 - np.linalg.norm(y - y_model) / spread))


def average_deviation(y: object, y_model: object, percent: bool = False) -> float:
    r"""Average deviation of a model from a measurement.

    :math:`\frac{1}{N}\sum_k |y_k - \hat y_k|` in the units of ``y``; with
    ``percent=True`` as a percentage of the mean absolute measured value,
    :math:`100 \sum_k |y_k - \hat y_k| / \sum_k |y_k|`.

    Parameters
    ----------
    y : array_like
        Measured signal.
    y_model : array_like
        Model output, same length.
    percent : bool
        Return the relative value in % instead of the absolute one.

    Examples
    --------
    >>> import motorlib as ml
    >>> ml.average_deviation([1.0, 2.0, -3.0], [1.5, 2.0, -2.0])
    0.5
    >>> ml.average_deviation([1.0, 2.0, -3.0], [1.5, 2.0, -2.0], percent=True)
    25.0
    """
    if not isinstance(percent, bool | np.bool_):      # "no" would count as True
        raise ValueError(f"average_deviation: percent must be True or False, got {percent!r}")
    y, y_model = _pair(y, y_model, ("y", "y_model"))
    deviation = float(np.mean(np.abs(y - y_model)))
    if not percent:
        return deviation
    scale = float(np.mean(np.abs(y)))
    if scale == 0:
        raise ValueError("y is zero everywhere: a relative deviation is undefined")
    return 100.0 * deviation / scale


def step_metrics(t: object, y: object, y_final: float | None = None,
                 y_initial: float | None = None) -> dict:
    """Step-response characteristics of one step (MATLAB ``stepinfo`` definitions).

    Parameters
    ----------
    t : array_like
        Times, s, strictly increasing; ``t[0]`` is the instant of the step.
    y : array_like
        Response, same length.
    y_final : float, optional
        The value the response should settle at (e.g. the new reference); default
        the last sample ``y[-1]``, as stepinfo does for data.
    y_initial : float, optional
        The value before the step; default 0, as stepinfo does.

    Returns
    -------
    dict
        ``rise_time``, ``settling_time`` (s from ``t[0]``), ``settled`` (bool),
        ``overshoot``, ``undershoot`` (% of the step size), ``peak``, ``peak_time``,
        ``steady_state_error`` (``y_final - y[-1]``; 0 within :data:`ROUNDING` of
        the step size), ``iae`` (integral of
        ``|y_final - y|``, units of y times s), ``y_initial``, ``y_final``.
        Definitions in the module docstring.

        A response that never reaches 10 % / 90 % of the step has ``rise_time = inf``;
        one that is still outside the 2 % band at the last sample has
        ``settling_time = inf`` and ``settled = False``. Nothing is ever NaN.

    Raises
    ------
    ValueError
        Bad arrays (lengths, NaN/inf, non-increasing t) or a step of zero size.

    Examples
    --------
    MATLAB's stepinfo example (rise 3.8456 s, settling 27.9762 s, overshoot 7.49 %):

    >>> import numpy as np, control, motorlib as ml
    >>> G = control.tf([1, 5, 5], [1, 1.65, 5, 6.5, 2])
    >>> t = np.linspace(0, 60, 60001)
    >>> y = control.step_response(G, t).outputs
    >>> m = ml.step_metrics(t, y, y_final=2.5)
    >>> round(m["rise_time"], 2), round(m["settling_time"], 1), round(m["overshoot"], 1)
    (3.84, 28.0, 7.5)

    A response cut off before it settles:

    >>> m = ml.step_metrics(t[:5000], y[:5000], y_final=2.5)
    >>> m["settled"], m["settling_time"]
    (False, inf)
    """
    t, y = _time_and_signal(t, y)
    y0 = 0.0 if y_initial is None else number("y_initial", y_initial)
    yf = float(y[-1]) if y_final is None else number("y_final", y_final)
    size = yf - y0
    if size == 0:
        raise ValueError(f"y_final equals y_initial ({yf!r}): a step of zero size has no "
                         "step metrics")
    yn = (y - y0) / size
    tr = t - t[0]

    low = np.flatnonzero(yn >= RISE_LIMITS[0])
    high = np.flatnonzero(yn >= RISE_LIMITS[1])
    rise_time = float(tr[high[0]] - tr[low[0]]) if high.size else math.inf

    outside = np.flatnonzero(np.abs(yn - 1.0) >= SETTLING_BAND)
    settled = outside.size == 0 or outside[-1] + 1 < y.size
    if not settled:
        settling_time = math.inf
    else:
        settling_time = 0.0 if outside.size == 0 else float(tr[outside[-1] + 1])

    peak_index = int(np.argmax(np.abs(y - y0)))
    error = np.abs(yf - y)
    iae = float(np.trapezoid(error, t))
    final_error = float(yf - y[-1])
    return {
        "rise_time": rise_time,
        "settling_time": settling_time,
        "settled": bool(settled),
        "overshoot": float(100.0 * max(0.0, yn.max() - 1.0)),
        "undershoot": float(100.0 * max(0.0, -yn.min())),
        "peak": float(y[peak_index]),
        "peak_time": float(tr[peak_index]),
        "steady_state_error": 0.0 if abs(final_error) <= ROUNDING * abs(size) else final_error,
        "iae": iae,
        "y_initial": y0,
        "y_final": yf,
    }


@dataclass(frozen=True)
class TrackingMetrics:
    """Step metrics of every full edge of a square-wave reference, and their mean.

    Attributes
    ----------
    per_edge : list of dict
        One :func:`step_metrics` dict per full edge, plus ``edge_index``,
        ``edge_time`` (s), ``direction`` (+1 rising, -1 falling) and ``amplitude``
        (reference after minus before the edge).
    mean : dict
        Mean over the edges of every numeric metric (``rise_time``, ``settling_time``,
        ``overshoot``, ``undershoot``, ``peak_time``, ``steady_state_error`` (signed,
        normalised by the edge direction so rising and falling errors do not cancel),
        ``abs_steady_state_error``, ``iae``); ``settled`` is True only if every edge
        settled (else ``settling_time`` is inf); ``n_edges``.
    """

    per_edge: list[dict]
    mean: dict

    def __str__(self) -> str:
        m = self.mean
        return (f"{m['n_edges']} edges: rise {m['rise_time']:.4g} s, settling "
                f"{m['settling_time']:.4g} s, overshoot {m['overshoot']:.3g} %, "
                f"|steady-state error| {m['abs_steady_state_error']:.3g}, IAE {m['iae']:.3g}")


_MEAN_KEYS = ("rise_time", "settling_time", "overshoot", "undershoot", "peak_time", "iae")


#: A square wave's level after an edge: held within this share of the step ...
HELD_BAND = 0.05
#: ... for at least this share of the half period (a ramped or noisy edge passes, a sine
#: does not; tracking metrics of a sine would score a delayed copy as 24 % overshoot).
HELD_SHARE = 0.8


def tracking_metrics(t: object, r: object, y: object, level: float | None = None,
                     hysteresis: float = 0.0) -> TrackingMetrics:
    """Square-wave tracking: step metrics of ``y`` after every full edge of ``r``.

    An edge of ``r`` (found by the comparator of :func:`motorlib.edges`) is *full*
    when the record holds a whole half period after it: up to the next edge, or, for
    the last edge, at least as many samples as the shortest half period between edges.
    For each full edge, :func:`step_metrics` is taken over that half period with
    ``y_initial`` and ``y_final`` the reference's levels before and after the edge (its
    medians over the half periods before and after it: a sample caught mid-edge, or noise
    on a recorded reference, does not move them), and times measured from the edge. A
    reference that is not held between its edges (within :data:`HELD_BAND` of the step,
    or three times its noise, for :data:`HELD_SHARE` of the middle half of each half
    period: a sine, say) is refused.

    Parameters
    ----------
    t : array_like
        Times, s, strictly increasing.
    r : array_like
        Reference (a square wave), same length.
    y : array_like
        Measured or simulated output, same length.
    level, hysteresis : float, optional
        Comparator settings for the edges (default: midpoint of r, no hysteresis).

    Returns
    -------
    TrackingMetrics
        ``.per_edge`` (list of dict) and ``.mean`` (dict).

    Examples
    --------
    A first-order lag (tau = 0.08 s) following a 0.4 Hz square wave of 1 rad:

    >>> import numpy as np, control, motorlib as ml
    >>> t = ml.time_vector(10.0, 0.001)
    >>> r = ml.square(t, amplitude=1.0, frequency=0.4)
    >>> y = control.forced_response(ml.first_order(1.0, 0.08), t, r).outputs
    >>> tm = ml.tracking_metrics(t, r, y)
    >>> tm.mean["n_edges"], round(tm.mean["rise_time"], 3), tm.mean["settled"]
    (7, 0.176, True)
    """
    t, y = _time_and_signal(t, y)
    r = vector(r, "r")
    if r.size != t.size:
        raise ValueError(f"t and r must have the same length, got {t.size} and {r.size}")
    rising, falling = edges(r, level, hysteresis)
    all_edges = np.sort(np.concatenate([rising, falling]))
    if all_edges.size == 0:
        at = "its mid-level" if level is None else f"level={level:g}"
        raise ValueError(f"r has no edges at {at} (r spans {r.min():g} to {r.max():g}): "
                         f"tracking metrics need a square-wave reference crossing the level")
    ends = np.append(all_edges[1:], t.size)
    full = np.ones(all_edges.size, dtype=bool)
    # the last edge is full only if a whole (shortest) half period follows it
    full[-1] = all_edges.size >= 2 and ends[-1] - all_edges[-1] >= np.diff(all_edges).min()
    starts = np.concatenate([[0], all_edges[:-1]])
    per_edge = []
    for start, k, end in zip(starts[full], all_edges[full], ends[full], strict=True):
        if end - k < 2:
            raise ValueError(f"r changes again one sample after its edge at t = "
                             f"{float(t[k]):g} s: a pulse, not a square wave's half period")
        r_before, r_after = float(np.median(r[start:k])), float(np.median(r[k:end]))
        # over the middle half of the half period (clear of ramped edges at both ends),
        # within 5 % of the step or three times the reference's own noise (from its
        # sample-to-sample changes, which a smooth wave like a sine does not have)
        late = r[k + (end - k) // 4:end - (end - k) // 4]
        noise = 1.4826 * float(np.median(np.abs(np.diff(late)))) / math.sqrt(2) \
            if late.size > 1 else 0.0
        band = max(HELD_BAND * abs(r_after - r_before), 3.0 * noise)
        held = float(np.mean(np.abs(late - r_after) <= band))
        if held < HELD_SHARE:
            raise ValueError(
                f"r is not a square wave: in the middle half of the half period after its "
                f"edge at t = {float(t[k]):g} s it stays within {HELD_BAND:.0%} of the step "
                f"of its level (or three times its noise) for {held:.0%} of the samples (a "
                f"square wave's is held for at least {HELD_SHARE:.0%}); step metrics measure "
                f"steps, so compare a sine's tracking by its error r - y")
        m = step_metrics(t[k:end], y[k:end], y_final=r_after, y_initial=r_before)
        m.update(edge_index=int(k), edge_time=float(t[k]),
                 direction=1 if r_after > r_before else -1, amplitude=r_after - r_before)
        per_edge.append(m)
    if not per_edge:
        raise ValueError("r has no full edge (an edge followed by a whole half period)")
    mean = {key: float(np.mean([m[key] for m in per_edge])) for key in _MEAN_KEYS}
    mean["steady_state_error"] = float(np.mean(
        [m["steady_state_error"] * m["direction"] for m in per_edge]))
    mean["abs_steady_state_error"] = float(np.mean(
        [abs(m["steady_state_error"]) for m in per_edge]))
    mean["settled"] = all(m["settled"] for m in per_edge)
    mean["n_edges"] = len(per_edge)
    return TrackingMetrics(per_edge, mean)


_METRIC_LABELS = {
    "rise_time": ("rise time", "s"),
    "overshoot": ("overshoot", "%"),
    "settling_time": ("settling time (2 %)", "s"),
    "steady_state_error": ("|steady-state error|", "rad"),
    "peak_voltage": ("peak voltage", "V"),
    "iae": ("IAE", "rad s"),
}


def format_metric(name: str, value: float, settled: bool = True) -> str:
    """A metric as table text: 4 significant digits, "did not settle" / "not reached" for inf.

    Examples
    --------
    >>> import math, motorlib as ml
    >>> ml.metrics.format_metric("settling_time", math.inf, settled=False)
    'did not settle'
    >>> ml.metrics.format_metric("overshoot", 12.3456)
    '12.35'
    """
    if name == "settling_time" and (not settled or math.isinf(value)):
        return "did not settle"
    if math.isinf(value):
        return "not reached" if name == "rise_time" else "inf"
    return f"{value:.4g}"


def metrics_table(runs: dict[str, dict], units: str = "rad") -> str:
    """A text table of :meth:`motorlib.simulator.SimResult.metrics` dicts, one column per run.

    With two runs a last column gives the change from the first to the second (%),
    with "better" / "worse" (every metric here is better when smaller). ``units`` is the
    output's unit ("rad", "rad/s", "deg", ...), for the error row and the IAE's (``units``
    times s).

    Examples
    --------
    >>> import motorlib as ml
    >>> a = {"rise_time": 0.27, "overshoot": 0.0, "settling_time": 0.5, "settled": True,
    ...      "steady_state_error": 0.01, "peak_voltage": 2.0, "iae": 1.0}
    >>> b = dict(a, rise_time=0.09, iae=0.5)
    >>> print(ml.metrics_table({"initial": a, "tuned": b}))   # doctest: +NORMALIZE_WHITESPACE
    metric                     initial   tuned   change
    rise time (s)              0.27      0.09    -67 % better
    overshoot (%)              0         0       same
    settling time (2 %) (s)    0.5       0.5     same
    |steady-state error| (rad) 0.01      0.01    same
    peak voltage (V)           2         2       same
    IAE (rad s)                1         0.5     -50 % better
    """
    if not isinstance(units, str) or not units:
        raise ValueError(f"metrics_table: units must be the output's unit as text, e.g. 'rad' "
                         f"or 'rad/s', got {units!r}")
    if not isinstance(runs, Mapping) or not all(isinstance(m, Mapping) for m in runs.values()):
        raise ValueError("metrics_table: runs must be a dict of name: metrics dict, e.g. "
                         "{'hand-tuned': res.metrics()}")
    names = list(runs)
    header = ["metric", *names] + (["change"] if len(names) == 2 else [])
    lines = [header]
    for key, (label, unit) in _METRIC_LABELS.items():
        if not all(key in m for m in runs.values()):
            continue
        unit = units if unit == "rad" else f"{units} s" if unit == "rad s" else unit
        row = [f"{label} ({unit})"] + [format_metric(key, m[key], m.get("settled", True))
                                       for m in runs.values()]
        if len(names) == 2:
            a, b = (runs[n][key] for n in names)
            if not (math.isfinite(a) and math.isfinite(b)):
                row.append("better" if math.isfinite(b) and not math.isfinite(a) else
                           "worse" if math.isfinite(a) and not math.isfinite(b) else "")
            elif math.isclose(a, b, rel_tol=1e-3, abs_tol=1e-12):
                row.append("same")
            elif a == 0:
                row.append("worse" if b > a else "better")
            else:
                change = 100 * (b - a) / abs(a)
                row.append(f"{change:+.0f} % {'better' if b < a else 'worse'}")
        lines.append(row)
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(width) for cell, width in zip(line, widths,
                                                                        strict=True)).rstrip()
                     for line in lines)
