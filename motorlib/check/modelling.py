"""The exercise checks of notebooks 01-03 (Model 1, Model 2, their comparison): one
function per exercise, each computing its own reference, so a check cell shows only the
student's variable (read the reference with ``ml.check.<name>??``)."""

from __future__ import annotations

import math
import warnings

import control
import numpy as np

from ..identify import first_order_response, fit_first_order
from ..models import pole_summary, position_tf, velocity_tf
from ..params import DCMCT, MotorParams, weight_inertia
from .core import CheckResult, close_to, emit, foreign_rig, lab_fit, unit_slip

__all__ = ["electrical_time_constant", "two_brass_time_constant", "steady_speed",
           "bump_test_time_constant", "gain_at_four_volts", "fast_pole_lag",
           "critical_gain_slipped", "derived_transfer_functions", "fit_function",
           "KP_FAST_POLE_LAG", "SLIPPED_L", "UNSEEN_MOTOR", "UNSEEN_STEP"]


# --- exercises of notebooks 01-03 ---
# One function per exercise: the reference is computed here, so the notebook's check
# cell shows only the student's variable (read any of them with ``??``).


def electrical_time_constant(tau_e: float | None, params: MotorParams = DCMCT) -> CheckResult:
    """Notebook 01, exercise 1: the electrical time constant L/R in seconds.

    Examples
    --------
    >>> _ = electrical_time_constant(None)
    TODO electrical time constant L/R (s): not answered yet (replace None with your answer). \
Hint: divide the inductance, in henry, by the resistance, in ohm
    """
    label = "electrical time constant L/R (s)"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    return close_to(label, tau_e, params.L / params.R,
                    hint="divide the inductance, in henry, by the resistance, in ohm")


#: Notebook 01, exercise 2: two brass weights of this mass (kg) at this radius (m).
BRASS_MASS, WEIGHT_RADIUS = 0.020, 0.02


def two_brass_time_constant(tau: float | None, params: MotorParams = DCMCT) -> CheckResult:
    """Notebook 01, exercise 2: Model 1's dominant time constant with two brass weights.

    The weights (:data:`BRASS_MASS` each at :data:`WEIGHT_RADIUS`) add ``2 m r^2`` to
    the inertia; the time constant is ``-1 / p`` of the slowest pole.

    Examples
    --------
    >>> _ = two_brass_time_constant(None)
    TODO dominant time constant with two brass weights (s): not answered yet (replace None \
with your answer). Hint: add 2 m r^2 to the inertia; the dominant pole is the slowest one, \
and tau = -1 / pole
    """
    label = "dominant time constant with two brass weights (s)"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    weighted = params.with_(J_added=params.J_added + 2 * weight_inertia(BRASS_MASS,
                                                                          WEIGHT_RADIUS))
    expected = -1 / pole_summary(velocity_tf(weighted)).dominant.real
    return close_to(label, tau, expected,
                    rtol=0.01, hint="add 2 m r^2 to the inertia; the dominant pole is the "
                    "slowest one, and tau = -1 / pole")


def steady_speed(omega: float | None, volts: float = 2.0,
                 params: MotorParams = DCMCT) -> CheckResult:
    """Notebook 01, exercise 3: Model 1's steady speed (rad/s) under a step of ``volts``.

    Examples
    --------
    >>> _ = steady_speed(None)
    TODO steady speed under 2 V (rad/s): not answered yet (replace None with your answer). \
Hint: at steady state s = 0 in the transfer function: the speed is the DC gain times the voltage
    """
    label = f"steady speed under {volts:g} V (rad/s)"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    return close_to(label, omega, volts * params.dc_gain,
                    hint="at steady state s = 0 in the transfer function: the speed is the "
                    "DC gain times the voltage")


def bump_test_time_constant(tau: float | None) -> CheckResult:
    """Notebook 02, exercise 1: tau (s) read by hand off one edge of ``data/LabData.mat``.

    The reference is the least-squares fit on the whole record; a hand reading
    passes within 15 %.

    Examples
    --------
    >>> _ = bump_test_time_constant(None)
    TODO time constant from your bump test (s): not answered yet (replace None with your \
answer). Hint: tau is the time from the edge to 63.2 % of the speed's jump
    """
    _, fit = lab_fit()
    return close_to("time constant from your bump test (s)", tau, fit.tau, rtol=0.15,
                    hint="tau is the time from the edge to 63.2 % of the speed's jump")


#: Notebook 02, exercise 4: the repeated velocity test (seed, volts).
VELOCITY_TEST_4V = {"seed": 5, "voltage": 4.0}


def gain_at_four_volts(K: float | None) -> CheckResult:
    """Notebook 02, exercise 4: Model 2's K fitted to the 4 V velocity test.

    The reference fits :func:`motorlib.fit_first_order` to
    ``ml.velocity_test(**VELOCITY_TEST_4V)``.

    Examples
    --------
    >>> _ = gain_at_four_volts(None)
    TODO K fitted to the 4 V recording (rad/s per V): not answered yet (replace None with \
your answer). Hint: ml.fit_first_order(t, u, y).K with the 4 V arrays
    """
    from ..virtual_lab import velocity_test

    rec = velocity_test(**VELOCITY_TEST_4V)
    fit = fit_first_order(rec["Time"][:, 0], rec["Voltage"][:, 0], rec["Motor"][:, 0])
    return close_to("K fitted to the 4 V recording (rad/s per V)", K, fit.K, rtol=0.005,
                    hint="ml.fit_first_order(t, u, y).K with the 4 V arrays")


#: Notebook 03, exercise 1: the proportional gain (V/rad) of the loop in question.
KP_FAST_POLE_LAG = 50.0


def fast_pole_lag(lag_deg: float | None, params: MotorParams = DCMCT) -> CheckResult:
    """Notebook 03, exercise 1: phase lag (degrees) of Model 1's fast pole at crossover.

    The loop is ``kp P(s)`` with ``kp =`` :data:`KP_FAST_POLE_LAG` and ``P`` Model 1's
    position transfer function; the lag of a real pole ``p`` at the crossover
    frequency ``w_c`` is ``arctan(w_c / |p|)``.

    Examples
    --------
    >>> _ = fast_pole_lag(None)
    TODO phase lag of the fast pole at crossover, kp = 50 V/rad (deg): not answered yet \
(replace None with your answer). Hint: find the crossover frequency of kp P(s) \
(control.stability_margins), then the lag of a real pole p there is arctan(w / |p|), in degrees
    """
    label = f"phase lag of the fast pole at crossover, kp = {KP_FAST_POLE_LAG:g} V/rad (deg)"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    loop = KP_FAST_POLE_LAG * position_tf(params)
    w_c = control.stability_margins(loop)[4]
    fast = max(abs(p) for p in control.poles(velocity_tf(params)))
    return close_to(label, lag_deg, math.degrees(math.atan(w_c / fast)), rtol=0.05,
                    hint="find the crossover frequency of kp P(s) (control.stability_margins), "
                    "then the lag of a real pole p there is arctan(w / |p|), in degrees")


#: Notebook 03, exercise 2: the lab report's inductance slip, H.
SLIPPED_L = 8.2e-5


def critical_gain_slipped(kp: float | None, params: MotorParams = DCMCT) -> CheckResult:
    """Notebook 03, exercise 2: the P gain (V/rad) where Model 1 with L = 8.2e-5 H goes unstable.

    Examples
    --------
    >>> _ = critical_gain_slipped(None)
    TODO critical kp with L = 8.2e-5 H (V/rad): not answered yet (replace None with your \
answer). Hint: the gain margin of P(s) itself is the critical gain
    """
    label = "critical kp with L = 8.2e-5 H (V/rad)"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # the slipped inductance warns, on purpose
        slipped = position_tf(params.with_(L=SLIPPED_L))
    return close_to(label, kp,
                    control.stability_margins(slipped)[0], rtol=0.02,
                    hint="the gain margin of P(s) itself is the critical gain")


#: Notebook 01, the derivation: a motor the student has not seen (SI), so that a term
#: that is small on the rig (b R next to K^2) still shows when it is missing.
UNSEEN_MOTOR = {"J": 3.0e-5, "b": 2.0e-3, "K": 0.03, "R": 4.0, "L": 5.0e-4}


def _tf_values(expr: object, name: str, values: dict[str, float],
               s_points: np.ndarray) -> np.ndarray | str:
    """A SymPy expression evaluated at ``s_points`` for the motor ``values``, or why not."""
    import sympy

    if not isinstance(expr, sympy.Expr):
        return f"{name} must be a SymPy expression, got {type(expr).__name__}"
    unknown = sorted(sym.name for sym in expr.free_symbols if sym.name not in {"s", *values})
    if unknown:
        return (f"{name} contains symbols other than s, J, b, K, R, L: {', '.join(unknown)} "
                "(eliminate the current I and write V = 1, or divide by V)")
    subs = {sym: values[sym.name] for sym in expr.free_symbols if sym.name in values}
    s_sym = next((sym for sym in expr.free_symbols if sym.name == "s"), sympy.Symbol("s"))
    f = sympy.lambdify(s_sym, expr.subs(subs), modules="numpy")
    with np.errstate(all="ignore"):
        out = np.asarray(f(s_points), dtype=complex) * np.ones_like(s_points)
    return out if np.all(np.isfinite(out)) else f"{name} is not finite at every s"


def derived_transfer_functions(omega_over_V: object, theta_over_V: object,
                               params: MotorParams = DCMCT, *,
                               rtol: float = 1e-6) -> CheckResult:
    """Notebook 01: the student's Omega/V and Theta/V, derived with SymPy from the two ODEs.

    The expressions are in the symbols ``s, J, b, K, R, L`` (by name, any assumptions).
    They are evaluated at a set of frequencies, from s = 0 up to beyond the electrical
    pole, with the values of ``params`` (``J`` = ``params.J_total``) and compared with
    :func:`motorlib.velocity_tf` and :func:`motorlib.position_tf`; then again with the
    values of a motor the student has not seen (:data:`UNSEEN_MOTOR`), where every term
    of the denominator weighs. A FAIL says which expression and what goes wrong (the
    steady state or the dynamics), never the expression.

    Examples
    --------
    >>> import sympy as sp
    >>> s, J, b, K, R, L = sp.symbols("s J b K R L", positive=True)
    >>> G = K / ((J * s + b) * (L * s + R))          # the back-emf left out
    >>> _ = derived_transfer_functions(G, G / s)
    FAIL Omega/V and Theta/V derived from the two ODEs: Omega/V is off at s = 0 (its steady \
speed per volt); Theta/V has the wrong dynamics (compare the s terms of the denominator). \
Hint: Laplace-transform both ODEs with zero initial conditions (d/dt -> s, d theta/dt -> \
Omega), solve them together for Omega and I (sympy.solve), divide Omega by V; the angle is \
Omega / s.
    """
    label = "Omega/V and Theta/V derived from the two ODEs"
    hint = (" Hint: Laplace-transform both ODEs with zero initial conditions (d/dt -> s, "
            "d theta/dt -> Omega), solve them together for Omega and I (sympy.solve), divide "
            "Omega by V; the angle is Omega / s.")
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    if omega_over_V is None or theta_over_V is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet (replace "
                                 f"None with your SymPy expressions).{hint}"))
    rig = {"J": params.J_total, "b": params.b, "K": params.K, "R": params.R, "L": params.L}
    problems = []
    for values in (rig, UNSEEN_MOTOR):
        motor = MotorParams(J_rotor=values["J"], b=values["b"], K=values["K"], R=values["R"],
                            L=values["L"]) if values is UNSEEN_MOTOR else params
        fast = values["R"] / values["L"]
        s_points = np.concatenate([[0.0], 1j * np.geomspace(1e-2, 10 * fast, 25)])
        for name, expr, tf, dc in (("Omega/V", omega_over_V, velocity_tf(motor), True),
                                   ("Theta/V", theta_over_V, position_tf(motor), False)):
            points = s_points if dc else s_points[1:]       # Theta/V has its pole at 0
            got = _tf_values(expr, name, values, points)
            if isinstance(got, str):
                return emit(CheckResult(label, "FAIL", f"FAIL {label}: {got}.{hint}"))
            want = np.array([complex(tf(x)) for x in points])
            bad = np.abs(got - want) > rtol * np.abs(want)
            if not bad.any() or any(name in problem for problem in problems):
                continue
            if dc and bad[0]:
                problems.append(f"{name} is off at s = 0 (its steady speed per volt)")
            elif not dc and np.isclose(abs(got[0] / want[0]), abs(points[0]), rtol=1e-3):
                problems.append(f"{name} is the velocity's transfer function, not the angle's")
            else:
                problems.append(f"{name} has the wrong dynamics (compare the s terms of the "
                                "denominator)")
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}"))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)}.{hint}"))


#: Notebook 02, exercise 3: the record the student's fit has not seen, made inside
#: :func:`fit_function`: a motor with a dead zone (speed ``K (u - dead_zone)``), stepped
#: between levels above it from an operating point, sampled at ``dt``, with white noise.
UNSEEN_STEP = {"K": 42.0, "tau": 0.05, "dead_zone": 0.4, "dt": 0.005, "noise": 0.2,
               "seed": 14}


def _unseen_step() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, u, y of :data:`UNSEEN_STEP`: 1.5 V held, then 3 V at 0.5 s, 2 V at 1.2 s."""
    c = UNSEEN_STEP
    t = c["dt"] * np.arange(400)
    u = np.select([t < 0.5, t < 1.2], [1.5, 3.0], 2.0)
    clean = c["K"] * (first_order_response(t, u, 1.0, c["tau"], y0=1.5) - c["dead_zone"])
    noise = np.random.default_rng(c["seed"]).normal(0.0, c["noise"], t.size)
    return t, u, clean + noise


def _k_and_tau(result: object) -> tuple[float, float]:
    """K and tau from what a student's fit returns: ``(K, tau)`` or an object with both."""
    if hasattr(result, "K") and hasattr(result, "tau"):
        return float(result.K), float(result.tau)
    K, tau = result
    return float(K), float(tau)


def fit_function(fit: object, *, rtol_K: float = 0.02, rtol_tau: float = 0.05) -> CheckResult:
    """Notebook 02, exercise 3: the student's own fit of K and tau, ``fit(t, u, y) -> (K, tau)``.

    The function is run on two records: ``data/LabData.mat`` (the square wave the
    notebook fits) and one it has not seen (:data:`UNSEEN_STEP`: another sample
    time, another motor, a step from an operating point above a dead zone, so the
    static line does not pass through the origin). On each, K and tau must agree
    with :func:`motorlib.fit_first_order` on the same record within ``rtol_K`` and
    ``rtol_tau``. The line says which record and which parameter is off, and in
    which direction, never the values.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = fit_function(lambda t, u, y: ml.fit_first_order(t, u, y, from_rest=True))
    FAIL your fit of K and tau (seen and unseen record): on a record it has not seen, K is \
too small and tau is too small. Hint: allow the static line an offset (y = c + K u, or fit \
y_op): a real step starts from an operating point, not from rest
    """
    label = "your fit of K and tau (seen and unseen record)"
    hint = (" Hint: write y_hat for a first-order lag held per sample (a = exp(-dt/tau), dt "
            "from t), then least squares over K, tau, the initial speed and an offset")
    if fit is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet (replace "
                                 f"None with your function of t, u, y).{hint}"))
    if not callable(fit):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: expected a function of (t, "
                                 f"u, y), got {type(fit).__name__}.{hint}"))
    lab, lab_ref = lab_fit()
    t, u, y = _unseen_step()
    records = (("the bundled recording", lab.t, lab.voltage, lab.motor, lab_ref),
               ("a record it has not seen", t, u, y, fit_first_order(t, u, y)))
    numbers, problems, slip = {}, [], ""
    for key, (where, tt, uu, yy, ref) in zip(("seen", "unseen"), records, strict=True):
        try:
            with np.errstate(all="ignore"):
                result = fit(np.array(tt), np.array(uu), np.array(yy))
            K, tau = (None, None) if result is None else _k_and_tau(result)
        except Exception as err:            # the student's code: report it, do not crash
            return emit(CheckResult(label, "FAIL", f"FAIL {label}: on {where} your function "
                                     f"raised {type(err).__name__}: {err}.{hint}"))
        if result is None:                  # (emitted outside the try: strict mode raises)
            return emit(CheckResult(label, "TODO", f"TODO {label}: your function "
                                     f"returns None (return K and tau).{hint}"))
        numbers.update({f"K_{key}": K, f"tau_{key}": tau})
        off = []
        for name, value, expected, rtol in (("K", K, ref.K, rtol_K),
                                            ("tau", tau, ref.tau, rtol_tau)):
            if not (math.isfinite(value) and math.isclose(value, expected, rel_tol=rtol)):
                big = math.isfinite(value) and value > expected
                off.append(f"{name} is too {'large' if big else 'small'}"
                           if math.isfinite(value) else f"{name} is not a finite number")
                slip = slip or unit_slip(value, expected)
        if off:
            problems.append(f"on {where}, {' and '.join(off)}")
            if key == "unseen" and not slip and abs(K / ref.K - 1) > rtol_K:
                hint = (" Hint: allow the static line an offset (y = c + K u, or fit y_op): "
                        "a real step starts from an operating point, not from rest")
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}", numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)}.{slip}"
                             f"{hint}", numbers=numbers))


