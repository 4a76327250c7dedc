r"""Tuning the PID on the simulated loop: ITAE, the search box and :func:`autotune`.

The cost is the ITAE of the simulated loop (saturation included); the search box
:data:`AUTOTUNE_BOUNDS` is a design decision, stated in one place.

Examples
--------
>>> import motorlib as ml
>>> ml.AUTOTUNE_BOUNDS["kp"]              # V/rad
(0.1, 50.0)
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import control
import numpy as np

from .metrics import step_metrics
from .params import MotorParams
from .pid import PID
from .progress import Status
from .signals import square, time_vector
from .simulator import simulate
from .statespace import as_plant
from .validation import finite_array, floats, number, real, sample_time, vector

__all__ = ["itae", "AutotuneResult", "AUTOTUNE_BOUNDS", "autotune"]


def _segments(r: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [start, end) over which r is constant."""
    changes = np.flatnonzero(np.diff(r) != 0) + 1
    bounds = np.concatenate([[0], changes, [r.size]])
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True))


def itae(t: object, r: object, y: object) -> float:
    r"""Integral of time-weighted absolute error, time measured from the last change of r.

    :math:`\sum_j \int_{t_j}^{t_{j+1}} (t - t_j)\,|r - y|\,dt` over the pieces of
    constant reference (trapezoidal rule); for a single step it is the classic ITAE.

    Examples
    --------
    >>> import numpy as np, motorlib as ml
    >>> t = np.linspace(0, 20, 20001)
    >>> round(ml.itae(t, np.ones_like(t), 1 - np.exp(-t)), 4)   # int t e^-t dt = 1
    1.0
    """
    t, r, y = (vector(a, name) for a, name in ((t, "t"), (r, "r"), (y, "y")))
    if not t.shape == r.shape == y.shape:
        raise ValueError(f"t, r and y must be 1-D of the same length, got shapes "
                         f"{t.shape}, {r.shape}, {y.shape}")
    if t.size < 2:
        raise ValueError(f"t must hold at least 2 times (s), got {t.size}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t must be strictly increasing (s)")
    total = 0.0
    for a, b in _segments(r):
        b = min(b + 1, t.size)                 # the piece runs up to the next change
        f = (t[a:b] - t[a]) * np.abs(r[a] - y[a:b])
        total += float(np.trapezoid(f, t[a:b]))
    return total


@dataclass(frozen=True)
class AutotuneResult:
    """What :func:`autotune` found.

    Attributes
    ----------
    ctrl : PID
        The tuned controller.
    cost, initial_cost : float
        Penalised ITAE of the tuned and of the starting controller (``ctrl`` as given,
        also when the search starts from its gains moved into the box).
    itae : float
        ITAE of the tuned controller (rad s^2).
    overshoot : float
        Largest overshoot over the reference steps (%).
    n_evals : int
        Simulations run.
    elapsed : float
        Wall time (s).
    stopped_by : str
        "converged" (the convergence test of :func:`autotune` holds), or the safety
        limit that stopped the search first: "max_evals" or "time_budget".
    message : str
        The same in words, with the simulations run and the best cost.
    """

    ctrl: PID
    cost: float
    initial_cost: float
    itae: float
    overshoot: float
    n_evals: int
    elapsed: float
    stopped_by: str
    message: str


#: autotune's default search box per gain (kp V/rad, ki V/(rad s), kd V s/rad, tf s).
AUTOTUNE_BOUNDS: dict[str, tuple[float, float]] = {
    "kp": (0.1, 50.0), "ki": (1e-4, 20.0), "kd": (1e-4, 1.0), "tf": (1e-3, 0.05),
}


class _BudgetSpent(Exception):
    pass


def _step_overshoot(t: np.ndarray, r: np.ndarray, y: np.ndarray) -> float:
    """Largest overshoot (%) over the steps of r, the first one from rest included."""
    worst, previous = 0.0, 0.0
    for a, b in _segments(r):
        if r[a] != previous and b - a >= 2:
            m = step_metrics(t[a:b], y[a:b], y_final=r[a], y_initial=previous)
            worst = max(worst, m["overshoot"])
        previous = r[a]
    return worst


class _Axes:
    """The search coordinates: ln kp, ln ki, ln(kd / sqrt(kp)) (and ln tf), in the box.

    For a plant K/(s(tau s + 1)) under PD control the closed loop's damping ratio is
    (1 + K kd) / (2 sqrt(tau K kp)): at a fixed kd/sqrt(kp) it barely moves with kp,
    so the valley of ITAE along which kp grows (with kd following) lies along an axis.
    """

    def __init__(self, names: list[str], box: dict[str, tuple[float, float]]):
        self.names = names
        self.low = np.array([box[n][0] for n in names])
        self.high = np.array([box[n][1] for n in names])
        self.lower, self.upper = np.log(self.low), np.log(self.high)
        self.kd = names.index("kd")

    def gains(self, u: np.ndarray) -> np.ndarray:
        """The gains of the point u, each clipped to its box."""
        v = u.copy()
        v[0] = min(max(u[0], self.lower[0]), self.upper[0])
        v[self.kd] += 0.5 * v[0]
        g = np.exp(v)
        return np.where(v <= self.lower, self.low, np.where(v >= self.upper, self.high, g))

    def point(self, gains: np.ndarray) -> np.ndarray:
        u = np.log(gains)
        u[self.kd] -= 0.5 * u[0]
        return u

    def project(self, u: np.ndarray) -> np.ndarray:
        return self.point(self.gains(u))


#: How much lower a cost must be to count as lower: a relative 1e-9, far above the
#: simulation's rounding (about 1e-13 relative, which differs between machines and BLAS
#: builds) and far below what a 0.5 % step changes. With a plain "<", a step that changed
#: the cost only by rounding moved the search on one machine and not on another: the same
#: notebook took 41 simulations on one and 42 on the next.
_COST_RTOL = 1e-9


def _lower(a: float, b: float) -> bool:
    """Whether cost ``a`` is lower than ``b`` by more than :data:`_COST_RTOL` (relative).

    >>> _lower(1.0, 1.0 + 1e-12), _lower(1.0, 1.0 + 1e-6)
    (False, True)
    """
    return a < b - _COST_RTOL * abs(b) if math.isfinite(b) else a < b


def _parabola_step(cost: Callable[[np.ndarray], float], axes: _Axes, x: np.ndarray,
                   fx: float, i: int, tried: list[tuple[float, float]], h: float,
                   xtol: float) -> tuple[np.ndarray, float, float]:
    """Both neighbours on axis i cost more: try the vertex of the parabola through the
    three costs; the next step on that axis is the vertex's distance (at least h/4)."""
    (a, fa), (b, fb) = tried
    den = a * b * (a - b)
    curvature = (b * (fa - fx) - a * (fb - fx)) / den
    if not curvature > 0:
        return x, fx, h / 4
    jump = (b * b * (fa - fx) - a * a * (fb - fx)) / (2 * curvature * den)
    if abs(jump) >= xtol:
        y = x.copy()
        y[i] += jump
        y = axes.project(y)
        if _lower(fy := cost(y), fx):
            x, fx = y, fy
    return x, fx, max(abs(jump), h / 4)


def _pattern_search(cost: Callable[[np.ndarray], float], axes: _Axes, x: np.ndarray,
                    step: float, xtol: float) -> tuple[np.ndarray, float]:
    """Hooke-Jeeves search along the axes, in the box: returns the converged point.

    One sweep tries each axis at its own step (success: move, double that step;
    both directions worse: jump to the minimum of the parabola through the three
    costs, and shrink the step to that jump, at least fourfold), then repeats the
    sweep's displacement while that pays (pattern move). When every step is below
    ``xtol``, a poll tries +/- ``xtol`` on every axis (those the box allows): if none
    lowers the cost, the point has converged; otherwise the search goes on. "Lower" is
    lower by more than rounding (:func:`_lower`), so every machine takes the same path.
    """
    x = axes.project(x)
    fx = cost(x)
    steps = np.full(x.size, step)
    polling = False
    while True:
        base, f_base = x, fx
        for i in range(x.size):
            if steps[i] < xtol and not polling:
                continue
            h = max(steps[i], xtol)
            tried = []
            for sign in (1.0, -1.0):
                y = x.copy()
                y[i] += sign * h
                y = axes.project(y)
                if y[i] != x[i]:              # else the box allows no move that way
                    tried.append((y[i] - x[i], cost(y)))
                    if _lower(tried[-1][1], fx):
                        x, fx = y, tried[-1][1]
                        break
            else:     # no success; at a bound, leave the axis to the poll
                steps[i] = h / 4 if len(tried) == 2 else xtol / 2
                if len(tried) == 2 and not polling:
                    x, fx, steps[i] = _parabola_step(cost, axes, x, fx, i, tried, h, xtol)
                continue
            steps[i] = 2 * h
        if _lower(fx, f_base):
            polling = False
            k = 1.0
            while True:
                y = axes.project(x + k * (x - base))
                if not _lower(fy := cost(y), fx):
                    break
                x, fx, k = y, fy, 2 * k
        elif polling:
            return x, fx
        else:
            polling = bool(np.all(steps < xtol))


def autotune(plant: control.LTI | MotorParams, ctrl: PID | None = None,
             t: object = None, r: object = None, *, overshoot_max: float = 5.0,
             tune_tf: bool = False, bounds: dict[str, tuple[float, float]] | None = None,
             max_evals: int = 200, time_budget: float = 10.0, xtol: float = 0.005,
             progress: bool = False, output: str = "position") -> AutotuneResult:
    r"""Tune kp, ki, kd (and optionally tf) by minimising ITAE on the simulated loop.

    The cost is :func:`itae` of :func:`simulate` (saturation and anti-windup of
    ``ctrl`` included, so the voltage limit is respected by construction) times
    :math:`1 + x^2`, where :math:`x` is the overshoot in % beyond ``overshoot_max``.

    The search is a Hooke-Jeeves pattern search from ``ctrl``, inside the box, on the
    axes :math:`\ln k_p`, :math:`\ln k_i`, :math:`\ln(k_d/\sqrt{k_p})` (and
    :math:`\ln t_f`): for an integrator with a lag under PD control the closed loop's
    damping ratio is :math:`(1 + K k_d)/(2\sqrt{\tau K k_p})`, so along the third axis
    the damping is held while :math:`k_p` moves, and the valley of the cost runs
    nearly along the first. Each axis has its own step (doubled after a success,
    shrunk to the vertex of the parabola through three costs otherwise), and a
    sweep that paid is repeated as a pattern move. Points are simulated once (cached).

    **Convergence** (``stopped_by="converged"``): every step is below ``xtol`` and no
    point :math:`\pm` ``xtol`` along any axis (a change of about ``100 * xtol`` % in
    one gain, where the box allows it) lowers the cost by more than a relative 1e-9 (a
    change that rounding alone could make would send the search down another path on
    another machine): the result is a local minimum of the cost at that resolution. A
    local one: the cost has kinks (saturation, the overshoot limit), and another start may
    find a lower one.

    Parameters
    ----------
    plant : control.LTI or MotorParams
        As for :func:`simulate`.
    ctrl : PID, optional
        Starting point and fixed settings (limits, weights, anti-windup); default
        the lab's hand tuning ``PID(kp=5, ki=0.2, kd=0.15, tf=0.006)``.
    t, r : array_like, optional
        The test: default one and a half periods of the lab's +/-1 rad 0.4 Hz square
        wave at 1 kHz (3.75 s).
    overshoot_max : float
        Overshoot allowed (%) before the penalty starts.
    tune_tf : bool
        Tune the derivative filter time constant too.
    bounds : dict, optional
        Search box per gain, ``name -> (low, high)``, overriding
        :data:`AUTOTUNE_BOUNDS` (about ten times the lab's hand tuning; the optimum
        often sits on the kp or kd bound, because ITAE keeps asking for more gain once
        the voltage is saturated: the box is a design decision).
    max_evals, time_budget : int, float
        Safety limits: stop after this many simulations or seconds, whichever comes
        first (``stopped_by`` then says which), with the best point found so far.
    xtol : float
        Resolution of the convergence test, on the logarithms of the gains.
    progress : bool
        Show a one-line status (:class:`motorlib.progress.Status`: in a notebook the
        cell's output, in a terminal a line on stderr, rewritten in place) with the
        simulations run and the best cost, ending with ``message``.

    Returns
    -------
    AutotuneResult
        The tuned controller, its cost and ITAE, and why the search stopped
        (``stopped_by``, ``message``).

    Examples
    --------
    >>> import motorlib as ml
    >>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
    >>> res = ml.autotune(P, time_budget=float("inf"))     # stopped by convergence alone
    >>> res.stopped_by, res.cost < res.initial_cost, res.overshoot <= 5.0
    ('converged', True, True)
    >>> print(res.message)
    converged after 42 simulations: no 0.5 % step on any axis lowers the cost (best 0.00198448)
    >>> print(ml.autotune(P, max_evals=5).message)
    max_evals after 5 simulations: the limit came before convergence (best 0.00687602)
    """
    ctrl = PID(kp=5.0, ki=0.2, kd=0.15, tf=0.006) if ctrl is None else ctrl
    if not isinstance(ctrl, PID):
        raise ValueError(f"ctrl must be a motorlib.PID, got {type(ctrl).__name__}")
    if t is None and r is None:
        t = time_vector(3.75, 1e-3)
        r = square(t, 1.0, 0.4)
    elif r is None:
        raise ValueError("r must be given when t is given")
    elif t is None:
        raise ValueError("t must be given with r (r's times, s)")
    sample_time(t)
    t = np.asarray(t, dtype=float)
    r = finite_array(floats(r, "r"), "r")
    if r.shape != t.shape:
        raise ValueError(f"r must have the same length as t ({t.size}), got shape {r.shape}")
    overshoot_max = number("overshoot_max (a percentage)", overshoot_max, minimum=0)
    if isinstance(max_evals, bool) or not isinstance(max_evals, numbers.Integral) or max_evals < 1:
        raise ValueError(f"max_evals must be a whole number >= 1, got {max_evals!r}")
    if (isinstance(time_budget, bool) or not isinstance(time_budget, numbers.Real)
            or not time_budget > 0):
        raise ValueError(f"time_budget must be a time > 0 s (inf for none), got {time_budget!r}")
    for flag, value in (("tune_tf", tune_tf), ("progress", progress)):
        if not isinstance(value, bool | np.bool_):   # "yes" would count as True
            raise ValueError(f"autotune: {flag} must be True or False, got {value!r}")
    if not 0 < number("xtol", xtol) < 1:
        raise ValueError(f"xtol must be in (0, 1) (a relative change of the gains), "
                         f"got {xtol!r}")
    as_plant(plant, output, "voltage")         # a bad plant fails here, not in the loop
    names = ["kp", "ki", "kd"] + (["tf"] if tune_tf else [])
    if bounds is not None and not isinstance(bounds, Mapping):
        raise ValueError(f"bounds must be a dict of name: (low, high), e.g. "
                         f"{{'kp': (0.1, 50.0)}}, got {type(bounds).__name__}")
    box = {**AUTOTUNE_BOUNDS, **(bounds or {})}
    for name, limits in box.items():
        try:
            if isinstance(limits, str | bytes):       # "12" would read as (1, 2)
                raise TypeError
            lo, hi = (real(f"bounds {name!r}", x) for x in limits)
        except (TypeError, ValueError):
            raise ValueError(f"bounds: {name!r} must be a (low, high) pair, "
                             f"got {limits!r}") from None
        if name not in AUTOTUNE_BOUNDS or not 0 < lo < hi:
            raise ValueError(f"bounds: {name!r} must be one of {sorted(AUTOTUNE_BOUNDS)} with "
                             f"0 < low < high, got {(lo, hi)!r}")
    axes = _Axes(names, box)
    start = axes.point(np.array([max(getattr(ctrl, n), 1e-3) for n in names]))
    t0 = time.perf_counter()
    best: dict = {"cost": math.inf}
    seen: dict[tuple[float, ...], float] = {}
    status = Status("autotune: starting") if progress else None

    def evaluate(c: PID) -> tuple[float, float, float]:
        """Penalised ITAE, ITAE and overshoot of one controller."""
        res = simulate(plant, c, t, r, output=output)
        if not res.finite:                      # unstable without limits: worse than any
            return 1e12, math.inf, math.inf
        j, over = itae(t, r, res.y), _step_overshoot(t, r, res.y)
        return j * (1.0 + max(0.0, over - overshoot_max) ** 2), j, over

    def cost(u: np.ndarray) -> float:
        gains = axes.gains(u)
        # one point, however the search's arithmetic reached it: gains that differ by less
        # than a millionth of xtol are simulated once (a step there and back again lands a
        # few rounding errors away, and was simulated anew; which points did depended on
        # the machine's last bits, and so did the count)
        key = tuple(np.rint(np.log(gains) / (1e-6 * xtol)).astype(np.int64).tolist())
        if key in seen:
            return seen[key]
        if seen and len(seen) >= max_evals:      # the start is always simulated
            raise _BudgetSpent("max_evals")
        if seen and time.perf_counter() - t0 > time_budget:
            raise _BudgetSpent("time_budget")
        try:
            c = ctrl.with_(**dict(zip(names, gains.tolist(), strict=True)))
        except ValueError:                      # gains the PID refuses (a digital tt < ts)
            seen[key] = 1e12
            return 1e12
        value, j, over = evaluate(c)
        seen[key] = value
        if _lower(value, best["cost"]):
            best.update(cost=value, ctrl=c, itae=j, overshoot=over)
        if status is not None:
            status.update(f"autotune: simulation {len(seen)}, best cost {best['cost']:.6g}")
        return value

    initial_cost = cost(start)
    if not np.allclose(axes.gains(start), [getattr(ctrl, n) for n in names], rtol=1e-12,
                       atol=0.0):
        initial_cost = evaluate(ctrl)[0]       # the search starts inside the box: ctrl is not
    try:
        _pattern_search(cost, axes, start, 0.5, xtol)
        stopped_by = "converged"
        why = f"no {100 * xtol:g} % step on any axis lowers the cost"
    except _BudgetSpent as spent:
        stopped_by = str(spent)
        why = "the limit came before convergence"
    if "ctrl" not in best:
        raise ValueError(f"autotune: the PID refused every gain tried ({len(seen)}), e.g. "
                         f"{dict(zip(names, axes.gains(start).tolist(), strict=True))}: a "
                         f"digital back-calculation needs tt >= ts (give tt, or use "
                         f"antiwindup='clamp')")
    runs = f"{len(seen)} simulation" + "s" * (len(seen) != 1)
    message = f"{stopped_by} after {runs}: {why} (best {best['cost']:.6g})"
    if status is not None:
        status.update(f"autotune: {message}")
        status.close()
    return AutotuneResult(best["ctrl"], best["cost"], initial_cost, best["itae"],
                          best["overshoot"], len(seen), time.perf_counter() - t0, stopped_by,
                          message)
