"""The checks' machinery: one PASS/FAIL/TODO line and a grading record per check, strict
mode for autograders, claims about the prose, and the general checks (a number, poles,
a first-order fit, a PID design) that the exercise checks build on."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache

import control
import numpy as np

from ..identify import FirstOrderFit, first_order_response, fit_first_order
from ..labdata import LabData, load_lab_data
from ..metrics import fit_percent
from ..models import first_order, position_tf, velocity_tf
from ..params import DCMCT, MotorParams
from ..paths import data_path
from ..pid import PID, integrator
from ..signals import square, time_vector
from ..simulator import simulate

__all__ = ["MIME_TYPE", "CheckResult", "CheckFailed", "strict",
           "close_to", "poles", "is_true", "first_order_fit", "pid_design", "PID_TARGETS",
           "ClaimError", "claim"]

#: MIME type of the machine-readable check record in a cell's output.
MIME_TYPE = "application/vnd.motorlib.check+json"


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one self-check.

    Attributes
    ----------
    check : str
        The check's label.
    status : str
        ``"PASS"``, ``"FAIL"`` or ``"TODO"`` (not answered yet).
    message : str
        The one line shown to the student.
    answer : float or None
        The student's value, when it was a number.
    numbers : dict
        Key numbers for graders (for example the gains and their metrics).
    """

    check: str
    status: str
    message: str
    answer: float | None = None
    numbers: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.status == "PASS"

    def record(self) -> dict:
        """The JSON-ready record stored in the output."""
        return {"check": self.check, "status": self.status, "passed": self.passed,
                "answer": self.answer, "numbers": self.numbers}

    def _repr_mimebundle_(self, include=None, exclude=None) -> dict:
        return {"text/plain": self.message, MIME_TYPE: self.record()}

    def __repr__(self) -> str:
        return self.message


class CheckFailed(AssertionError):
    """A check that did not pass, raised in strict mode; its message is the check's line."""


_strict = False


def strict(on: bool = True) -> bool:
    """Make every check that does not pass raise :class:`CheckFailed` (for autograders).

    nbgrader scores a test cell by whether it raises, so its source notebooks call
    ``ml.check.strict()`` in each check cell. The line shown is the same as without
    strict mode (a FAIL keeps its hint, which the error carries too). Returns the
    previous setting.

    Examples
    --------
    >>> from motorlib import check
    >>> previous = check.strict(True)
    >>> check.close_to("area (m^2)", 5.0, 6.0, hint="width times height")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    motorlib.check.CheckFailed: FAIL area (m^2): 5 is too small. Hint: width times height
    >>> check.strict(previous)
    True
    """
    global _strict
    previous, _strict = _strict, bool(on)
    return previous


__all__ += ["CheckFailed", "strict"]


def emit(result: CheckResult) -> CheckResult:
    from IPython.display import display  # IPython loads on the first check, not on import

    display(result)
    if _strict and not result.passed:
        raise CheckFailed(result.message)
    return result


def foreign_rig(label: str, params: MotorParams) -> CheckResult | None:
    """A FAIL (shown) when ``params`` is not one of the workbook's rigs, else None.

    A check computes its reference from the rig it is given, so a rig of the student's
    own making (``RIG.with_(L=...)``) would set its own answer: only the profile objects
    ``ml.DCMCT``, ``ml.QUBE_SERVO_2`` and ``ml.QUBE_SERVO_3`` themselves are accepted (by
    identity: an object that merely compares equal, a subclass whose ``==`` always holds
    say, is not one of them).

    Examples
    --------
    >>> import motorlib as ml
    >>> foreign_rig("tau", ml.QUBE_SERVO_2) is None
    True
    >>> _ = foreign_rig("tau", ml.DCMCT.with_(R=11.0))  # doctest: +ELLIPSIS
    FAIL tau: the rig given as params is not one of the workbook's ...
    """
    from ..params import PROFILES

    if any(params is motor for motor, _ in PROFILES.values()):
        return None
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: the rig given as params is not one of "
                             "the workbook's (ml.DCMCT, ml.QUBE_SERVO_2 or ml.QUBE_SERVO_3, "
                             "unchanged). Set RIG to one of them and run the notebook again."))


def unit_slip(value: float, expected: float) -> str:
    """A note when the answer is off by a clean power of ten (a unit slip)."""
    if not (math.isfinite(value) and value and expected) or (value > 0) != (expected > 0):
        return ""
    decades = math.log10(value / expected)
    if round(decades) != 0 and abs(decades - round(decades)) < 0.02:
        return " It is off by a power of ten: check the units (mH, ms, ...)."
    return ""


def close_to(label: str, answer: float | None, expected: float, *, rtol: float = 0.02,
             hint: str = "") -> CheckResult:
    """Check a numeric answer against the expected value within a relative tolerance.

    Shows one line: ``PASS label``, ``FAIL label: ... Hint: ...`` or ``TODO``
    while the answer is still ``None``, and returns the :class:`CheckResult`.
    """
    hint_text = f" Hint: {hint}" if hint else ""
    if answer is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet "
                                 f"(replace None with your answer).{hint_text}"))
    try:
        value = float(answer)
    except (TypeError, ValueError):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: expected a number, got "
                                 f"{type(answer).__name__}.{hint_text}"))
    if math.isfinite(value) and math.isclose(value, expected, rel_tol=rtol):
        return emit(CheckResult(label, "PASS", f"PASS {label}", value))
    direction = "too large" if value > expected else "too small"
    if not math.isfinite(value):
        direction = "not a finite number"
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {value:.4g} is {direction}."
                             f"{unit_slip(value, expected)}{hint_text}", value))


def _pole_names(expected: np.ndarray, atol: float) -> list[str]:
    """Teaching names for poles sorted slowest first: integrator, mechanical, electrical."""
    moving = [p for p in expected if abs(p) > atol]
    names = {1: ["pole"], 2: ["slow (mechanical) pole", "fast (electrical) pole"]}.get(
        len(moving), [f"pole {k + 1} (slowest first)" for k in range(len(moving))])
    it = iter(names)
    return ["integrator pole" if abs(p) <= atol else next(it) for p in expected]


def _as_poles(answer: object) -> np.ndarray | None:
    """The answer as a 1-D complex array, or None when it is not a list of numbers."""
    if isinstance(answer, str | bytes) or not isinstance(answer, Iterable | np.ndarray):
        return None
    try:
        values = np.asarray(list(answer), dtype=complex).ravel()
    except (TypeError, ValueError):
        return None
    return values if values.size else None


def poles(my_poles: Iterable[complex] | None, params: MotorParams = DCMCT, *,
          model: str = "velocity", rtol: float = 0.02, atol: float = 1e-3,
          label: str | None = None) -> CheckResult:
    """Check a list of poles (rad/s) against Model 1's, in any order.

    Each expected pole :math:`p` is matched (slowest with slowest) to one of
    the student's and passes when :math:`|p_{student} - p| \\le` ``rtol`` :math:`|p|`
    + ``atol``. A FAIL names which pole is off and in which direction, and
    says so when the error is a clean power of ten (a unit slip); it never
    prints the expected values.

    Parameters
    ----------
    my_poles : list of complex or None
        The student's poles in rad/s (``None``: not answered yet).
    params : MotorParams
        The motor whose Model 1 is the reference (default: the DCMCT datasheet).
    model : {"velocity", "position"}
        Which transfer function: :func:`~motorlib.velocity_tf` (two poles) or
        :func:`~motorlib.position_tf` (also the integrator at 0).
    rtol, atol : float
        Relative tolerance, and absolute tolerance in rad/s (for the integrator).
    label : str, optional
        The check's label; defaults to ``"poles of Model 1 (<model>)"``.

    Returns
    -------
    CheckResult
        Its ``numbers`` hold the student's poles, slowest first
        (``pole_1``, ``pole_2``, ...; real parts, plus ``pole_k_imag`` when complex).

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.poles([-1.0, -50.0])
    FAIL poles of Model 1 (velocity): the slow (mechanical) pole is too close to 0; the fast \
(electrical) pole is too close to 0. Hint: the poles are the roots of the denominator \
J L s^2 + (J R + b L) s + (b R + K^2), with every value in SI units.
    >>> _ = ml.check.poles([-12.28])
    FAIL poles of Model 1 (velocity): you gave 1 pole; a model has as many poles as the \
degree of its denominator. Hint: the poles are the roots of the denominator \
J L s^2 + (J R + b L) s + (b R + K^2), with every value in SI units.
    """
    if model not in ("velocity", "position"):
        raise ValueError(f"poles: model must be 'velocity' or 'position', got {model!r}")
    if not (rtol > 0 and atol >= 0):
        raise ValueError(f"poles: rtol must be > 0 and atol >= 0, got {rtol!r}, {atol!r}")
    label = label or f"poles of Model 1 ({model})"
    if (wrong_rig := foreign_rig(label, params)) is not None:
        return wrong_rig
    den = "J L s^2 + (J R + b L) s + (b R + K^2)" + (" times s" if model == "position" else "")
    hint = f" Hint: the poles are the roots of the denominator {den}, with every value in SI units."
    if my_poles is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet "
                                 f"(replace None with your list of poles).{hint}"))
    given = _as_poles(my_poles)
    if given is None:
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: expected a list of numbers "
                                 f"(rad/s), got {type(my_poles).__name__}.{hint}"))
    order = np.lexsort((given.imag, np.abs(given)))
    given = given[order]
    numbers: dict = {}
    for k, p in enumerate(given, start=1):
        numbers[f"pole_{k}"] = float(p.real)
        if p.imag:
            numbers[f"pole_{k}_imag"] = float(p.imag)
    tf = velocity_tf(params) if model == "velocity" else position_tf(params)
    expected = np.asarray(control.poles(tf), dtype=complex)
    expected = expected[np.lexsort((expected.imag, np.abs(expected)))]
    if given.size != expected.size:
        s = "" if given.size == 1 else "s"
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: you gave {given.size} pole{s}; "
                                 "a model has as many poles as the degree of its "
                                 f"denominator.{hint}", numbers=numbers))
    if not np.all(np.isfinite(given)):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: every pole must be a finite "
                                 f"number.{hint}", numbers=numbers))
    if np.any(given.real > atol):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: a pole with a positive real "
                                 "part would make the motor's speed grow without bound; "
                                 f"check the signs.{hint}", numbers=numbers))
    problems, slip = [], ""
    for name, g, e in zip(_pole_names(expected, atol), given, expected, strict=True):
        if abs(g - e) <= rtol * abs(e) + atol:
            continue
        if abs(e) <= atol:
            problems.append(f"the {name} should be at the origin")
            continue
        problems.append(f"the {name} is {'too far from' if abs(g) > abs(e) else 'too close to'} 0")
        slip = slip or (unit_slip(abs(g), abs(e)) if abs(g.imag) <= atol else "")
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}", numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)}.{slip}{hint}",
                             numbers=numbers))


class ClaimError(AssertionError):
    """A sentence of the workbook's prose that its own computation contradicts."""


def claim(statement: str, condition: object, detail: str = "") -> None:
    """Assert that a sentence of the notebook's prose holds for the numbers just computed.

    The notebooks back every qualitative claim ("overshoots", "inside the bandwidth") with
    one of these, in a short cell next to the sentence. When the data, the gains or a model
    change and the sentence stops being true, the cell raises, so nbval (``make test``)
    fails instead of the text silently going stale. Unlike the exercise checks, a claim is
    about the workbook's own text, not a student's answer: it emits no grading record.

    Parameters
    ----------
    statement : str
        The claim as the prose states it, short.
    condition : bool
        The computed truth of the claim.
    detail : str, optional
        The numbers behind it, shown in the error when the claim fails.

    Raises
    ------
    ClaimError
        If ``condition`` is false.

    Examples
    --------
    >>> claim("the fast pole is 1000 times the slow one", 12916 / 12.28 > 1000)
    claim holds: the fast pole is 1000 times the slow one
    >>> claim("the loop overshoots", 0.0 > 0, detail="overshoot 0 %")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    motorlib.check.ClaimError: the text says "the loop overshoots", but the computation ...
    """
    if not bool(condition):
        raise ClaimError(f'the text says "{statement}", but the computation disagrees'
                         + (f": {detail}" if detail else ""))
    print(f"claim holds: {statement}")


def is_true(label: str, condition: object, hint: str = "") -> CheckResult:
    """Check a yes/no statement the student has computed (``True`` passes).

    ``None`` means not answered yet (TODO); ``False`` (or any falsy value) fails
    and shows the hint.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.is_true("both poles are stable", all(p < 0 for p in [-1.0, -50.0]))
    PASS both poles are stable
    >>> _ = ml.check.is_true("the pole at -1 dominates", False, hint="compare |p| of both poles")
    FAIL the pole at -1 dominates. Hint: compare |p| of both poles
    """
    hint_text = f" Hint: {hint}" if hint else ""
    if condition is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet "
                                 f"(replace None with your answer).{hint_text}"))
    if bool(condition):
        return emit(CheckResult(label, "PASS", f"PASS {label}"))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}.{hint_text}"))


@cache
def lab_fit() -> tuple[LabData, FirstOrderFit]:
    """data/LabData.mat and Model 2 fitted to it (computed once per session)."""
    lab = load_lab_data(data_path("LabData.mat"))
    return lab, fit_first_order(lab.t, lab.voltage, lab.motor)


def first_order_fit(K: float | None, tau: float | None, t: object = None, u: object = None,
                    y: object = None, *, rtol_K: float = 0.03, rtol_tau: float = 0.05,
                    label: str = "Model 2 fitted to the velocity test") -> CheckResult:
    """Check a student's Model 2, ``K`` (rad/s per V) and ``tau`` (s), against the data.

    The reference is :func:`motorlib.fit_first_order` on the same record (by
    default ``data/LabData.mat``). The line says how well the student's model
    fits (fit %), which of K and tau is off and in which direction, never the
    fitted values. ``numbers`` hold K, tau and the student's fit %.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.first_order_fit(5.0, 0.3)
    FAIL Model 2 fitted to the velocity test: your model fits the data 21.9 %; K is too small \
and tau is too large. Hint: tau is the time the speed takes to cover 63 % of a step; K is \
the steady speed change per volt.
    """
    hint = (" Hint: tau is the time the speed takes to cover 63 % of a step; K is the steady "
            "speed change per volt.")
    if K is None or tau is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet "
                                 f"(replace None with your K and tau).{hint}"))
    try:
        K_value, tau_value = float(K), float(tau)
    except (TypeError, ValueError):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: K and tau must be numbers, "
                                 f"got {type(K).__name__} and {type(tau).__name__}.{hint}"))
    if not (math.isfinite(K_value) and math.isfinite(tau_value) and tau_value > 0):
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: K must be finite and tau a "
                                 f"time constant > 0 s.{hint}", numbers={"K": K_value,
                                                                         "tau": tau_value}))
    if t is None:
        lab, ref = lab_fit()
        t, u, y = lab.t, lab.voltage, lab.motor
    else:
        ref = fit_first_order(t, u, y)
    mine = first_order_response(t, u, K_value, tau_value, y0=ref.y0)
    numbers = {"K": K_value, "tau": tau_value, "fit_percent": float(fit_percent(y, mine))}
    problems, slip = [], ""
    for name, value, expected, rtol in (("K", K_value, ref.K, rtol_K),
                                        ("tau", tau_value, ref.tau, rtol_tau)):
        if not math.isclose(value, expected, rel_tol=rtol):
            problems.append(f"{name} is too {'large' if value > expected else 'small'}")
            slip = slip or unit_slip(value, expected)
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}", numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: your model fits the data "
                             f"{numbers['fit_percent']:.1f} %; {' and '.join(problems)}."
                             f"{slip}{hint}", numbers=numbers))


#: The design targets of :func:`pid_design`, on the lab's +/-1 rad, 0.4 Hz square wave
#: (means over every full edge): overshoot (%), 2 % settling time (s), and
#: |steady-state error| (rad) at the end of each half period. They are this workbook's
#: choice: the lab handout and report state no numeric targets.
PID_TARGETS = {"overshoot": 10.0, "settling_time": 0.3, "steady_state_error": 0.01}


def pid_design(kp: float | None, ki: float | None, kd: float | None, *, tf: float = 0.006,
               targets: dict | None = None, label: str = "PID design on Model 2") -> CheckResult:
    """Simulate a student's gains on Model 2 and check this workbook's :data:`PID_TARGETS`.

    The plant is Model 2 fitted to ``data/LabData.mat`` with an integrator; the
    controller is the DCMCT PID (``bsp = bsd = 1``, derivative filter ``tf``,
    +/-15 V, clamping) on the lab's +/-1 rad, 0.4 Hz square wave for 10 s. The
    line names each target missed and what usually helps; ``numbers`` hold the
    gains and the metrics (rise and settling time, overshoot, steady-state
    error, peak voltage), which ``motorlib.grade`` plots for the class.

    Examples
    --------
    >>> import motorlib as ml
    >>> _ = ml.check.pid_design(1.0, 0.0, 0.0)
    FAIL PID design on Model 2: overshoot 22.7 % (target <= 10 %): add damping, raise kd or \
lower kp; settling 0.57 s (target <= 0.3 s): a faster loop needs a larger kp, with kd to keep \
it damped.
    """
    targets = {**PID_TARGETS, **(targets or {})}
    if kp is None or ki is None or kd is None:
        return emit(CheckResult(label, "TODO", f"TODO {label}: not answered yet (replace None "
                                 "with your kp, ki and kd)."))
    try:
        gains = {"kp": float(kp), "ki": float(ki), "kd": float(kd)}
        ctrl = PID(tf=tf, **gains)
    except (TypeError, ValueError) as err:
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: the gains are not a valid "
                                 f"PID ({err})."))
    _, fit = lab_fit()
    t = time_vector(10.0, 1e-3)
    r = square(t, amplitude=1.0, frequency=0.4)
    m = simulate(first_order(fit.K, fit.tau) * integrator(), ctrl, t, r).metrics()
    numbers = {**gains, **{key: float(m[key]) for key in ("rise_time", "settling_time",
                                                          "overshoot", "steady_state_error",
                                                          "peak_voltage")}}
    if not m["settled"]:
        return emit(CheckResult(label, "FAIL", f"FAIL {label}: the angle does not settle "
                                 "within a half period; the loop is too oscillatory or "
                                 "unstable (too much ki or kp for the damping kd gives).",
                                 numbers=numbers))
    problems = []
    if m["overshoot"] > targets["overshoot"]:
        problems.append(f"overshoot {m['overshoot']:.1f} % (target <= {targets['overshoot']:g} "
                        "%): add damping, raise kd or lower kp")
    if m["settling_time"] > targets["settling_time"]:
        problems.append(f"settling {m['settling_time']:.2f} s (target <= "
                        f"{targets['settling_time']:g} s): a faster loop needs a larger kp, "
                        "with kd to keep it damped")
    if abs(m["steady_state_error"]) > targets["steady_state_error"]:
        problems.append(f"steady-state error {abs(m['steady_state_error']):.3f} rad (target <= "
                        f"{targets['steady_state_error']:g} rad): the integral action ki "
                        "removes what is left")
    if not problems:
        return emit(CheckResult(label, "PASS", f"PASS {label}", numbers=numbers))
    return emit(CheckResult(label, "FAIL", f"FAIL {label}: {'; '.join(problems)}.",
                             numbers=numbers))


