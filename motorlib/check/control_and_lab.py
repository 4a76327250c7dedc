"""The exercise checks of notebooks 04, 04b and 05 (PID control and the lab runs): one
function per exercise, each computing its own reference, so a check cell shows only the
student's variable (read the reference with ``ml.check.<name>??``)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ..models import first_order
from ..params import DCMCT, G
from ..paths import data_path
from ..pid import PID, integrator
from ..signals import square, time_vector
from ..simulator import simulate
from .core import CheckResult, close_to, emit, lab_fit

__all__ = ["kp_for_damping", "integral_gain_limit", "sine_amplitude_limit",
           "gravity_offset", "worst_run", "pid_loop", "step_metrics_function"]


# --- exercises of notebooks 04-05 ---
# One function per exercise: the reference is computed here, so that the notebook's check
# cell shows only the student's variable (read the reference with ``ml.check.<name>??``).

#: The lab report's hand tuning (kp = 5, ki = 0.2, kd = 0.15, with the lab's tf = 6 ms).
_HAND_TUNING = {"kp": 5.0, "ki": 0.2, "kd": 0.15, "tf": 0.006}


def kp_for_damping(kp: float | None) -> CheckResult:
    """Notebook 04, exercise 1: the P gain that gives Model 2's loop a damping ratio of 0.7.

    The loop ``K kp / (tau s^2 + s + K kp)`` has ``zeta = 1 / (2 sqrt(K kp tau))``
    (Ogata, *Modern Control Engineering*, sec. 5-3), with K and tau of Model 2 fitted to
    ``data/LabData.mat``.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.kp_for_damping(None)
    TODO kp for zeta = 0.7 (V/rad): not answered yet (replace None with your answer). \
Hint: solve zeta = 1 / (2 sqrt(K kp tau)) for kp, with K and tau of the fitted Model 2
    """
    _, fit = lab_fit()
    return close_to("kp for zeta = 0.7 (V/rad)", kp, 1.0 / (4 * 0.7**2 * fit.K * fit.tau),
                    hint="solve zeta = 1 / (2 sqrt(K kp tau)) for kp, with K and tau of the "
                         "fitted Model 2")


def integral_gain_limit(ki: float | None) -> CheckResult:
    """Notebook 04, exercise 2: the largest stable ki with kp = 1, kd = 0 on Model 2.

    Routh on ``tau s^3 + s^2 + K kp s + K ki``: stable while ``1 * K kp > tau * K ki``,
    that is ``ki < kp / tau``.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.integral_gain_limit(1.0)
    FAIL largest stable ki with kp = 1 (V/(rad s)): 1 is too small. Hint: Routh: the \
product of the middle coefficients must exceed tau * K ki
    """
    _, fit = lab_fit()
    return close_to("largest stable ki with kp = 1 (V/(rad s))", ki, 1.0 / fit.tau,
                    hint="Routh: the product of the middle coefficients must exceed tau * K ki")


def sine_amplitude_limit(amplitude: float | None) -> CheckResult:
    """Notebook 04b, exercise 1: the largest 4 Hz sine the hand tuning follows within 15 V.

    The linear loop's voltage per radian of reference is ``|U/R|`` of the hand tuning on
    Model 2 at 4 Hz; the amplitude that needs exactly 15 V is ``15 / |U/R|``.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.sine_amplitude_limit(10.0)
    FAIL largest 4 Hz amplitude within 15 V (rad): 10 is too large. Hint: 15 V divided by \
|U/R| at 4 Hz (hand.voltage_tf)
    """
    _, fit = lab_fit()
    voltage_per_rad = PID(**_HAND_TUNING).voltage_tf(first_order(fit.K, fit.tau) * integrator())
    expected = 15.0 / abs(voltage_per_rad(2j * np.pi * 4.0))
    return close_to("largest 4 Hz amplitude within 15 V (rad)", amplitude, expected, rtol=0.03,
                    hint="15 V divided by |U/R| at 4 Hz (hand.voltage_tf)")


def gravity_offset(offset: float | None) -> CheckResult:
    """Notebook 05, exercise 1: the P-only offset of one brass weight at its largest torque.

    ``T = m g r`` (20 g at 2 cm, the virtual rig's brass weight) acts like the voltage
    ``T R / K`` at the motor's input, and the proportional gain kp = 5 answers it with the
    offset ``T R / (K kp)`` (datasheet R and K).

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.gravity_offset(None)
    TODO proportional-only offset, one brass weight (rad): not answered yet (replace None \
with your answer). Hint: T = m g r; the torque acts like the voltage T R / K; divide by kp
    """
    from ..virtual_lab import BRASS, WEIGHT_RADIUS

    torque = BRASS * G * WEIGHT_RADIUS
    return close_to("proportional-only offset, one brass weight (rad)", offset,
                    torque * DCMCT.R / (DCMCT.K * _HAND_TUNING["kp"]), rtol=0.03,
                    hint="T = m g r; the torque acts like the voltage T R / K; divide by kp")


@cache
def _average_deviations() -> dict[str, float]:
    """Average deviation (rad) of every bundled square-wave run from its Model 2 simulation."""
    from ..lab_sim import simulate_experiment
    from ..labdata import load_experiment
    from ..metrics import average_deviation
    from ..virtual_lab import EXPERIMENTS

    _, fit = lab_fit()
    return {name: average_deviation(load_experiment(data_path("lab", f"{name}.mat")).position,
                                    simulate_experiment(name, fit.K, fit.tau).position)
            for name, settings in EXPERIMENTS.items() if settings.waveform == "square"}


def worst_run(name: str | None) -> CheckResult:
    """Notebook 05, exercise 2: the run of the table farthest from its simulation.

    The reference recomputes the table's last column: the average deviation between each
    bundled square-wave recording (``data/lab/``) and the same run simulated on Model 2.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.worst_run("no_weights")
    FAIL run with the largest average deviation: no_weights is not the largest. Hint: the \
last column of the table; pick its largest value
    """
    label, hint = "run with the largest average deviation", (
        " Hint: the last column of the table; pick its largest value")
    if name is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet "
                                 f"(replace None with the run's name as a string).{hint}"))
    deviations = _average_deviations()
    if not isinstance(name, str) or name not in deviations:
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: expected the name of a run of "
                                 f"the table as a string, for example 'no_weights'.{hint}"))
    if name == max(deviations, key=deviations.__getitem__):
        return emit(CheckResult(label, "PASS", f"PASS {label}"))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {name} is not the largest.{hint}"))


def _not_a_function(label: str, answer: object, signature: str, task: str,
                    hint: str) -> CheckResult | None:
    """TODO while the answer is None, FAIL when it is not callable, else None (go on)."""
    if answer is None:
        name = signature.split("(")[0]
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet (write "
                                 f"{name} and {task}).{hint}"))
    if not callable(answer):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: expected a function "
                                 f"{signature}, got {type(answer).__name__}.{hint}"))
    return None


def _pid_loop_cases() -> dict[str, tuple[PID, np.ndarray, np.ndarray]]:
    """The runs :func:`pid_loop` tries a student's loop on (1 ms samples)."""
    t = time_vector(2.5, 1e-3)
    hand = PID(**_HAND_TUNING)
    return {
        # the lab's square wave: the derivative kick saturates the voltage at every edge
        "the lab's square wave": (hand, t, square(t, amplitude=1.0, frequency=0.4)),
        # a strong integral on a 5 rad step: windup unless the integrator is clamped
        "a 5 rad step with ki = 20": (hand.with_(ki=20.0), t, np.where(t > 0, 5.0, 0.0)),
        # a case the notebook does not show: other weights, a slower filter, no limit
        "a case you have not seen": (PID(kp=2.0, ki=1.0, kd=0.3, bsp=0.7, bsd=0.5, tf=0.02,
                                         u_min=-np.inf, u_max=np.inf), t,
                                     square(t, amplitude=1.0, frequency=0.4)),
    }


def pid_loop(my_pid_loop: object) -> CheckResult:
    """Notebook 04, "Write the loop yourself": a student's discrete PID loop against ml.simulate.

    ``my_pid_loop(ctrl, K, tau, t, r)`` must return the angle at the times ``t``
    (an array like ``t``) of Model 2 with an integrator, ``K / (s (tau s + 1))``, held
    for one sample, under the DCMCT PID ``ctrl`` (kp, ki, kd, bsp, bsd, tf, the limits
    u_min/u_max and clamping) computed once per sample. It runs on three cases
    (:func:`_pid_loop_cases`, with K and tau of Model 2 fitted to ``data/LabData.mat``)
    and is compared with the continuous, exact :func:`motorlib.simulate`. A sampled loop
    cannot match it exactly: it sees the angle up to one sample late and integrates by
    Euler. Its allowance in each case is twice the gap between ``ml.simulate`` of the
    same controller sampled at 1 kHz (``ts=1e-3``) and the continuous one, at least 1 mrad.
    ``numbers`` hold the largest gap in each case.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.pid_loop(None)
    TODO your PID loop: not answered yet (write my_pid_loop and return the angle). Hint: \
each sample: the error terms, the filtered derivative, the sum, the limits, the \
integrator (unless clamped), then the plant one sample on
    """
    label = "your PID loop"
    hint = (" Hint: each sample: the error terms, the filtered derivative, the sum, the "
            "limits, the integrator (unless clamped), then the plant one sample on")
    not_yet = _not_a_function(label, my_pid_loop, "my_pid_loop(ctrl, K, tau, t, r)",
                              "return the angle", hint)
    if not_yet:
        return not_yet
    _, fit = lab_fit()
    plant = first_order(fit.K, fit.tau) * integrator()
    numbers, problems = {}, []
    for case, (ctrl, t, r) in _pid_loop_cases().items():
        y = my_pid_loop(ctrl, fit.K, fit.tau, t.copy(), r.copy())
        if y is None:
            return emit(CheckResult(label, "TODO", f"TODO {label}: my_pid_loop returns "
                                     f"None (return the angle at the times t).{hint}"))
        if isinstance(y, tuple):
            y = y[0]
        y = np.asarray(y, dtype=float)
        if y.shape != t.shape:
            return emit(CheckResult(label, "FAIL", f"FAIL {label}: my_pid_loop must return "
                                     f"one angle per time, shape {t.shape}, got {y.shape}."
                                     f"{hint}"))
        exact = simulate(plant, ctrl, t, r).y
        allowance = max(2 * np.max(np.abs(simulate(plant, ctrl.with_(ts=1e-3), t, r).y - exact)),
                        1e-3)
        gap = float(np.max(np.abs(y - exact))) if np.all(np.isfinite(y)) else math.inf
        numbers[case] = gap
        if not gap <= allowance:
            problems.append(f"on {case} it is {gap:.3g} rad from ml.simulate (a 1 ms loop "
                            f"stays within {allowance:.2g} rad)")
    if not problems:
        gaps = ", ".join(f"{gap:.3f}" for gap in numbers.values())
        return emit(CheckResult(label, "PASS", f"PASS {label}: largest gaps to ml.simulate "
                                 f"{gaps} rad (sampling and the Euler integral)",
                                 numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)}.{hint}",
                             numbers=numbers))


def _step_metrics_cases() -> dict[str, tuple[np.ndarray, np.ndarray, float, float]]:
    """The edges :func:`step_metrics_function` tries a student's metrics on."""
    from ..labdata import load_experiment

    run = load_experiment(data_path("lab", "no_weights.mat"))
    edges = np.flatnonzero(np.diff(run.reference) != 0) + 1
    first, second, third = edges[:3]
    # an underdamped second-order step (zeta = 0.3, wn = 20 rad/s), 1 ms samples, 0 -> 2
    t = time_vector(1.0, 1e-3)
    zeta, wn = 0.3, 20.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 2.0 * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                              * np.sin(wd * t)))
    cases = {}
    for start, end in ((first, second), (second, third)):
        y0, yf = float(run.reference[start - 1]), float(run.reference[start])
        name = f"a {'rising' if yf > y0 else 'falling'} edge of no_weights.mat"
        cases[name] = (run.t[start:end] - run.t[start], run.position[start:end], y0, yf)
    return {
        **cases,
        "an edge you have not seen": (t, y, 0.0, 2.0),
    }


def step_metrics_function(my_step_metrics: object) -> CheckResult:
    """Notebook 05, exercise 3: a student's step metrics of one edge against ml.step_metrics.

    ``my_step_metrics(t, y, y_initial, y_final)`` must return a dict with
    ``rise_time`` (10 to 90 % of the step, s), ``overshoot`` (% of the step) and
    ``settling_time`` (last entry into the 2 % band, s from ``t[0]``): the definitions
    of MATLAB ``stepinfo``. It runs on a rising and a falling edge of the simulated
    recording ``no_weights.mat`` and on an underdamped second-order step it has not
    seen, against :func:`motorlib.step_metrics`. Times may differ by one sample (a
    threshold can be read at either side of a crossing), overshoot by 0.5 points.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.step_metrics_function(None)
    TODO your step metrics: not answered yet (write my_step_metrics and return the dict). \
Hint: normalise the edge to go from 0 to 1 first; then each metric is a threshold crossing \
or a maximum
    """
    from ..metrics import step_metrics

    label = "your step metrics"
    hint = (" Hint: normalise the edge to go from 0 to 1 first; then each metric is a "
            "threshold crossing or a maximum")
    not_yet = _not_a_function(label, my_step_metrics, "my_step_metrics(t, y, y_initial, y_final)",
                              "return the dict", hint)
    if not_yet:
        return not_yet
    keys = ("rise_time", "overshoot", "settling_time")
    problems, numbers = [], {}
    for case, (t, y, y0, yf) in _step_metrics_cases().items():
        mine = my_step_metrics(t.copy(), y.copy(), y0, yf)
        if mine is None:
            return emit(CheckResult(label, "TODO", f"TODO {label}: my_step_metrics returns "
                                     f"None (return a dict of {', '.join(keys)}).{hint}"))
        if not isinstance(mine, dict) or any(key not in mine for key in keys):
            return emit(CheckResult(label, "FAIL", f"FAIL {label}: return a dict with the "
                                     f"keys {', '.join(keys)}.{hint}"))
        ref = step_metrics(t, y, y_final=yf, y_initial=y0)
        h = float(np.max(np.diff(t)))
        wrong = []
        for key in keys:
            try:
                value = float(mine[key])
            except (TypeError, ValueError):
                value = math.nan
            numbers[f"{case}: {key}"] = value
            tol = 0.5 if key == "overshoot" else 1.01 * h
            if not abs(value - ref[key]) <= tol:
                wrong.append(key.replace("_", " "))
        if wrong:
            problems.append(f"the {' and the '.join(wrong)} "
                            f"{'differs' if len(wrong) == 1 else 'differ'} on {case}")
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}", numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)} (compare "
                             f"your thresholds and band with stepinfo's).{hint}",
                             numbers=numbers))
