"""Exercise self-checks show one deterministic line and leave a machine-readable record."""

import math

import numpy as np
import pytest
from conftest import model1_poles

import motorlib as ml


def test_pass_fail_todo(capsys):
    assert ml.check.close_to("x", 1.01, 1.0, rtol=0.02).passed
    assert not ml.check.close_to("x", 1.5, 1.0, rtol=0.02, hint="h").passed
    assert ml.check.close_to("x", None, 1.0).status == "TODO"
    assert not ml.check.close_to("x", "abc", 1.0).passed
    assert not ml.check.close_to("x", math.nan, 1.0).passed
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "PASS x"
    assert lines[1] == "FAIL x: 1.5 is too large. Hint: h"
    assert lines[2].startswith("TODO x: not answered yet")
    assert lines[3].startswith("FAIL x: expected a number")
    assert lines[4] == "FAIL x: nan is not a finite number."


def test_record_in_the_mime_bundle(capsys):
    result = ml.check.close_to("tau_e", 7.7e-5, 7.736e-5)
    bundle = result._repr_mimebundle_()
    assert bundle["text/plain"] == "PASS tau_e"
    record = bundle[ml.check.MIME_TYPE]
    assert record == {"check": "tau_e", "status": "PASS", "passed": True, "answer": 7.7e-5,
                      "numbers": {}}


def test_unit_slip_is_named_without_giving_the_answer(capsys):
    # the lab report's slip: 0.82 mH typed as 8.2e-5 H
    ml.check.close_to("L", 8.2e-5, 8.2e-4)
    out = capsys.readouterr().out
    assert "power of ten" in out and "8.2e-04" not in out and "0.00082" not in out


def model1_roots(p):
    """The same roots by numpy (complex where the quadratic formula has none: QUBE-Servo)."""
    return np.roots([p.J_total * p.L, p.J_total * p.R + p.b * p.L, p.b * p.R + p.K**2])


def test_poles_pass_in_any_order(capsys):
    slow, fast = model1_poles(ml.DCMCT)
    # lab-reference.md: slow pole about -12.3, fast about -12 900 rad/s with L = 0.82 mH
    assert round(slow, 1) == -12.3 and round(fast, -2) == -12900
    assert ml.check.poles([slow, fast]).passed
    assert ml.check.poles((fast * 1.01, slow)).passed
    assert ml.check.poles(np.array([0.0, fast, slow]), model="position").passed
    qube = ml.QUBE_SERVO_2            # another of the workbook's rigs: its own poles
    assert ml.check.poles(model1_roots(qube), qube).passed
    assert not ml.check.poles([slow, fast], qube).passed


# every check that takes the rig: (check, a correct answer for the rig, its name)
RIG_CHECKS = [
    (ml.check.poles, model1_roots),
    (ml.check.electrical_time_constant, lambda p: p.L / p.R),
    (ml.check.steady_speed, lambda p: 2.0 * p.dc_gain),
]


@pytest.mark.parametrize("check, right", RIG_CHECKS)
@pytest.mark.filterwarnings("ignore:L = .* puts the electrical pole")
def test_a_rig_of_the_students_own_never_sets_the_answer(capsys, check, right):
    """The reference comes from the rig passed, so only the workbook's rigs are accepted:
    a student who rewrites RIG to fit a wrong answer gets a FAIL that says why."""
    for rig in (ml.DCMCT, ml.QUBE_SERVO_2, ml.QUBE_SERVO_3):
        assert check(right(rig), params=rig).passed
    made_up = ml.DCMCT.with_(L=ml.DCMCT.R * 1.0)        # tau_e = L/R = 1 s, say
    result = check(right(made_up), params=made_up)
    assert result.status == "FAIL" and "not one of the workbook's" in result.message
    assert not check(right(ml.DCMCT.with_(J_added=1e-5)), params=ml.DCMCT.with_(J_added=1e-5)
                     ).passed

    class AnyRig(type(ml.DCMCT)):                     # "equal" to every rig
        def __eq__(self, other):
            return True
        __hash__ = object.__hash__

    liar = AnyRig(**{**vars(ml.DCMCT), "L": ml.DCMCT.R * 1.0})
    assert liar == ml.DCMCT and not check(right(liar), params=liar).passed
    copy = ml.DCMCT.with_()                           # equal fields, but not the profile
    assert "not one of the workbook's" in check(right(copy), params=copy).message
    for name in ("two_brass_time_constant", "fast_pole_lag", "critical_gain_slipped"):
        assert "not one of the workbook's" in getattr(ml.check, name)(1.0, params=made_up).message
    import sympy as sp
    s, J, b, K, R, L = sp.symbols("s J b K R L")
    G = K / ((J * s + b) * (L * s + R) + K**2)
    assert ml.check.derived_transfer_functions(G, G / s, params=ml.QUBE_SERVO_3).passed
    assert not ml.check.derived_transfer_functions(G, G / s, params=made_up).passed


def test_poles_hints_teach_without_the_answer(capsys):
    slow, fast = model1_poles(ml.DCMCT)
    # the lab report's slip: L = 8.2e-5 H instead of 8.2e-4 H puts the fast pole near -129 000
    slip = ml.check.poles([slow, 10 * fast])
    assert "fast (electrical) pole is too far from 0" in slip.message
    assert "power of ten" in slip.message
    assert "slow" not in slip.message.split("Hint")[0]
    assert not ml.check.poles([-slow, fast]).passed
    assert "positive real part" in ml.check.poles([-slow, fast]).message
    assert "you gave 1 pole" in ml.check.poles([slow]).message
    assert "integrator pole should be at the origin" in ml.check.poles(
        [-1.0, slow, fast], model="position").message
    assert ml.check.poles(None).status == "TODO"
    assert "expected a list of numbers" in ml.check.poles("-12.3, -12916").message
    assert slip.numbers == {"pole_1": slow, "pole_2": 10 * fast}
    out = capsys.readouterr().out
    for value in (slow, fast):
        for text in (f"{value:.4g}", f"{value:.3g}", f"{value:.1f}", f"{round(value)}"):
            assert text not in out
    with pytest.raises(ValueError, match="model must be"):
        ml.check.poles([slow, fast], model="current")


def test_is_true(capsys):
    assert ml.check.is_true("stable", np.bool_(True)).passed
    assert ml.check.is_true("stable", False, hint="look at the signs").message == (
        "FAIL stable. Hint: look at the signs")
    assert ml.check.is_true("stable", None).status == "TODO"


def test_first_order_fit_against_the_bundled_data(capsys):
    # The reference is ml.fit_first_order on data/LabData.mat; a clean power-of-ten slip in
    # tau (ms typed as s) is named, the fitted values are never printed.
    fit = ml.fit_first_order(*(lambda d: (d.t, d.voltage, d.motor))(
        ml.load_lab_data(ml.data_path("LabData.mat"))))
    ok = ml.check.first_order_fit(fit.K * 1.01, fit.tau * 0.98)
    assert ok.passed and ok.numbers["fit_percent"] > 98
    bad = ml.check.first_order_fit(fit.K * 1.2, fit.tau)
    assert not bad.passed and "K is too large" in bad.message
    slip = ml.check.first_order_fit(fit.K, fit.tau * 1000)
    assert "power of ten" in slip.message
    assert ml.check.first_order_fit(None, 0.08).status == "TODO"
    assert "tau a time constant > 0" in ml.check.first_order_fit(17.0, -0.08).message
    out = capsys.readouterr().out
    assert f"{fit.K:.2f}" not in out and f"{fit.tau:.3f}" not in out


def test_pid_design_targets(capsys):
    # The lab report's hand tuning (kp = 5, ki = 0.2, kd = 0.15) meets this workbook's
    # targets (PID_TARGETS; the report itself states no numeric targets).
    good = ml.check.pid_design(5.0, 0.2, 0.15)
    assert good.passed
    assert {"kp", "ki", "kd", "overshoot", "settling_time"} <= good.numbers.keys()
    # P control, kp = 1: closed-form second order, zeta = 1/(2 sqrt(K kp tau)) = 0.43,
    # overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 23 % > 10 %.
    p_only = ml.check.pid_design(1.0, 0.0, 0.0)
    assert not p_only.passed and "overshoot 22.7 %" in p_only.message
    # Routh for tau s^3 + s^2 + K kp s + K ki: unstable for ki > kp / tau = 12.5.
    unstable = ml.check.pid_design(1.0, 30.0, 0.0)
    assert not unstable.passed and "does not settle" in unstable.message
    assert ml.check.pid_design(None, 0.2, 0.15).status == "TODO"
    assert "not a valid PID" in ml.check.pid_design("five", 0.2, 0.15).message


# --- exercises of notebooks 04-05: the right answer passes, a wrong one fails -----------------

def test_kp_for_damping(capsys):
    # Ogata, Modern Control Engineering, sec. 5-3: zeta = 1 / (2 sqrt(K kp tau)) for
    # K kp / (tau s^2 + s + K kp); solved for zeta = 0.7 with the fitted Model 2
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    fit = ml.fit_first_order(lab.t, lab.voltage, lab.motor)
    kp = 1 / (4 * 0.49 * fit.K * fit.tau)
    assert ml.check.kp_for_damping(kp).passed
    assert not ml.check.kp_for_damping(2 * kp).passed
    assert ml.check.kp_for_damping(None).status == "TODO"
    assert f"{kp:.3f}" not in capsys.readouterr().out


def test_integral_gain_limit(capsys):
    # Routh, tau s^3 + s^2 + K s + K ki: stable for ki < 1 / tau; tau ~ 80 ms (report)
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    tau = ml.fit_first_order(lab.t, lab.voltage, lab.motor).tau
    assert ml.check.integral_gain_limit(1 / tau).passed
    assert not ml.check.integral_gain_limit(0.5 / tau).passed
    # independent of the Routh formula: the closed loop's poles cross into the right half-plane
    P = ml.first_order(ml.fit_first_order(lab.t, lab.voltage, lab.motor).K, tau) * ml.integrator()
    for factor, stable in ((0.9, True), (1.1, False)):
        poles = ml.PID(kp=1.0, ki=factor / tau).closed_loop(P).poles()
        assert bool(np.all(poles.real < 0)) is stable


def test_sine_amplitude_limit(capsys):
    # the steady peak voltage of a simulated 4 Hz sine (no limit, 10 kHz sampling), scaled
    # to 15 V, cross-checks the check's |U/R| from the transfer function
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    fit = ml.fit_first_order(lab.t, lab.voltage, lab.motor)
    P = fit.model * ml.integrator()
    hand = ml.PID(kp=5.0, ki=0.2, kd=0.15, tf=0.006)
    t = ml.time_vector(3.0, 1e-4)
    res = ml.simulate(P, hand.with_(u_min=-np.inf, u_max=np.inf), t, ml.sine(t, 1.0, 4.0))
    limit = 15.0 / np.max(np.abs(res.u[t >= 2.0]))   # the loop is linear: the peak scales
    assert ml.check.sine_amplitude_limit(limit).passed
    assert not ml.check.sine_amplitude_limit(1.2 * limit).passed


def test_gravity_offset(capsys):
    # lab handout: brass 20 g; virtual rig: 2 cm from the shaft; datasheet R = 10.6, K = 0.0502
    offset = 0.020 * 9.80665 * 0.020 * 10.6 / (0.0502 * 5.0)
    assert ml.check.gravity_offset(offset).passed
    assert not ml.check.gravity_offset(offset / 2).passed
    assert "power of ten" in ml.check.gravity_offset(10 * offset).message


def test_worst_run(capsys):
    runs = {p.stem: ml.load_experiment(p) for p in sorted(ml.data_path("lab").glob("*.mat"))}
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    fit = ml.fit_first_order(lab.t, lab.voltage, lab.motor)
    dev = {name: ml.average_deviation(run.position,
                                      ml.simulate_experiment(name, fit.K, fit.tau).position)
           for name, run in runs.items() if ml.EXPERIMENTS[name].waveform == "square"}
    worst = max(dev, key=dev.get)
    assert ml.check.worst_run(worst).passed
    assert not ml.check.worst_run(min(dev, key=dev.get)).passed
    assert not ml.check.worst_run("no_such_run").passed
    assert not ml.check.worst_run(3).passed
    assert ml.check.worst_run(None).status == "TODO"


# --- the write-it-yourself exercises of notebooks 04 and 05: a right implementation passes,
# each deliberately wrong one fails ------------------------------------------------------------

def _pid_loop(ctrl, K, tau, t, r, *, derivative_filter=True, saturation=True, clamping=True):
    """A 1 kHz DCMCT PID (Quanser's form) around Model 2 with an integrator, held per sample.

    The plant K / (s (tau s + 1)) is stepped exactly under a held voltage (the closed form
    of a first-order lag and its integral); the PID integrates by forward Euler and filters
    its derivative by backward Euler, as the DCMCT's digital controller does. The keyword
    flags switch one ingredient off, to make the deliberately wrong loops.
    """
    h = t[1] - t[0]
    a = np.exp(-h / tau)
    theta = omega = integral = derivative = ed_prev = 0.0
    y = np.zeros_like(t)
    for k in range(t.size):
        y[k] = theta
        e, ed = r[k] - theta, ctrl.bsd * r[k] - theta
        if derivative_filter:
            derivative = (ctrl.tf * derivative + ctrl.kd * (ed - ed_prev)) / (ctrl.tf + h)
        else:
            derivative = ctrl.kd * (ed - ed_prev) / h
        ed_prev = ed
        v = ctrl.kp * (ctrl.bsp * r[k] - theta) + integral + derivative
        u = min(max(v, ctrl.u_min), ctrl.u_max) if saturation else v
        if not (clamping and u != v and e * (v - u) > 0):
            integral += h * ctrl.ki * e
        theta += K * u * h + tau * (omega - K * u) * (1 - a)
        omega = a * omega + (1 - a) * K * u
    return y


def _euler_pid_loop(ctrl, K, tau, t, r):
    """The same loop with the plant stepped by forward Euler, 10 substeps per sample."""
    h = t[1] - t[0]
    theta = omega = integral = derivative = ed_prev = 0.0
    y = np.zeros_like(t)
    for k in range(t.size):
        y[k] = theta
        e, ed = r[k] - theta, ctrl.bsd * r[k] - theta
        derivative = (ctrl.tf * derivative + ctrl.kd * (ed - ed_prev)) / (ctrl.tf + h)
        ed_prev = ed
        v = ctrl.kp * (ctrl.bsp * r[k] - theta) + integral + derivative
        u = min(max(v, ctrl.u_min), ctrl.u_max)
        if not (u != v and e * (v - u) > 0):
            integral += h * ctrl.ki * e
        for _ in range(10):
            theta, omega = theta + h / 10 * omega, omega + h / 10 * (K * u - omega) / tau
    return y


def test_pid_loop_passes_a_right_loop(capsys):
    result = ml.check.pid_loop(_pid_loop)
    assert result.passed, result.message
    assert ml.check.pid_loop(_euler_pid_loop).passed      # another correct discretisation
    # the gap is not zero: the loop is sampled, ml.simulate is continuous (about one sample
    # of the fastest move after an edge: up to ~40 rad/s times 1 ms)
    assert all(0.005 < gap < 0.1 for gap in result.numbers.values()), result.numbers


@pytest.mark.parametrize("missing", ["derivative_filter", "saturation", "clamping"])
def test_pid_loop_fails_a_loop_without(missing, capsys):
    def wrong(ctrl, K, tau, t, r):
        return _pid_loop(ctrl, K, tau, t, r, **{missing: False})

    result = ml.check.pid_loop(wrong)
    assert result.status == "FAIL", result.message


def test_pid_loop_rejects_non_answers(capsys):
    assert ml.check.pid_loop(None).status == "TODO"
    assert ml.check.pid_loop(lambda ctrl, K, tau, t, r: None).status == "TODO"
    assert ml.check.pid_loop(3.0).status == "FAIL"
    assert "shape" in ml.check.pid_loop(lambda ctrl, K, tau, t, r: t[:5]).message


def _step_metrics(t, y, y_initial, y_final, *, rise=(0.1, 0.9), band=0.02):
    """stepinfo's definitions (MATLAB documentation): rise 10-90 %, 2 % settling band."""
    yn = (np.asarray(y) - y_initial) / (y_final - y_initial)
    rise_time = t[np.argmax(yn >= rise[1])] - t[np.argmax(yn >= rise[0])]
    outside = np.flatnonzero(np.abs(yn - 1) >= band)
    settling_time = t[outside[-1] + 1] - t[0] if outside.size else 0.0
    return {"rise_time": rise_time, "overshoot": 100 * max(yn.max() - 1, 0.0),
            "settling_time": settling_time}


def test_step_metrics_function_passes_stepinfo(capsys):
    assert ml.check.step_metrics_function(_step_metrics).passed


@pytest.mark.parametrize("wrong", [
    {"band": 0.05},             # a 5 % settling band
    {"rise": (0.0, 1.0)},       # 0-100 % rise
    {"rise": (0.05, 0.95)},     # 5-95 % rise
])
def test_step_metrics_function_fails_other_definitions(wrong, capsys):
    def mine(t, y, y_initial, y_final):
        return _step_metrics(t, y, y_initial, y_final, **wrong)

    assert ml.check.step_metrics_function(mine).status == "FAIL"


def test_step_metrics_function_fails_overshoot_of_the_final_value(capsys):
    # overshoot in % of the final value instead of the step: wrong for a step from -1 to 1
    def mine(t, y, y_initial, y_final):
        m = _step_metrics(t, y, y_initial, y_final)
        return m | {"overshoot": 100 * max((np.max(np.sign(y_final) * y) - abs(y_final)), 0)
                    / abs(y_final)}

    result = ml.check.step_metrics_function(mine)
    assert result.status == "FAIL" and "overshoot" in result.message


def test_step_metrics_function_rejects_non_answers(capsys):
    assert ml.check.step_metrics_function(None).status == "TODO"
    assert ml.check.step_metrics_function(lambda t, y, a, b: None).status == "TODO"
    assert ml.check.step_metrics_function(lambda t, y, a, b: {"rise_time": 1}).status == "FAIL"


# --- exercises of notebooks 01-03: each passes the right answer, fails a wrong one and a
# typical unit slip, and never prints the reference ---

def assert_no_reference_printed(out, value):
    for text in (f"{value:.4g}", f"{value:.3g}", f"{value:.2f}"):
        assert text not in out


def test_electrical_time_constant(capsys):
    # datasheet: L = 0.82 mH, R = 10.6 ohm -> L/R = 7.736e-5 s
    tau_e = 0.82e-3 / 10.6
    assert ml.check.electrical_time_constant(tau_e).passed
    assert not ml.check.electrical_time_constant(10.6 / 0.82e-3).passed   # R/L, a rate
    slip = ml.check.electrical_time_constant(0.82 / 10.6)                 # mH typed as H
    assert not slip.passed and "power of ten" in slip.message
    assert ml.check.electrical_time_constant(None).status == "TODO"
    assert_no_reference_printed(capsys.readouterr().out, tau_e)


def test_two_brass_time_constant(capsys):
    # lab handout: brass 20 g; 2 m r^2 at r = 2 cm added to J; the dominant pole is the slow
    # root of the quadratic (closed form, model1_poles above)
    weighted = ml.DCMCT.with_(J_added=2 * 0.020 * 0.02**2)
    tau = -1 / model1_poles(weighted)[0]
    assert ml.check.two_brass_time_constant(tau).passed
    assert not ml.check.two_brass_time_constant(-1 / model1_poles(ml.DCMCT)[0]).passed
    slip = ml.check.two_brass_time_constant(tau * 1e3)                   # in ms
    assert not slip.passed and "power of ten" in slip.message
    assert_no_reference_printed(capsys.readouterr().out, tau)


def test_steady_speed(capsys):
    # DC gain K / (b R + K^2) = 17.49 rad/s per V (lab-reference.md), times 2 V
    omega = 2 * 0.0502 / (3.3e-5 * 10.6 + 0.0502**2)
    assert round(omega / 2, 2) == 17.49
    assert ml.check.steady_speed(omega).passed
    assert not ml.check.steady_speed(omega / 2).passed                  # forgot the 2 V
    assert not ml.check.steady_speed(omega * 60 / (2 * math.pi)).passed  # in rpm
    assert_no_reference_printed(capsys.readouterr().out, omega)


def test_bump_test_time_constant(capsys):
    # data/README.md: LabData's provided model has tau = 0.08152 s; the lab report's
    # trial and error gave 0.08 s
    assert ml.check.bump_test_time_constant(0.08152).passed
    assert ml.check.bump_test_time_constant(0.08).passed
    assert not ml.check.bump_test_time_constant(0.12).passed
    slip = ml.check.bump_test_time_constant(80.0)                        # ms
    assert not slip.passed and "power of ten" in slip.message


def test_gain_at_four_volts(capsys):
    # data/README.md: the rig's K at V volts is K/(bR + K^2) - R T_c / (V (bR + K^2)),
    # T_c = 2.0e-4 N m: 17.31 rad/s per V at 4 V (against 17.12 at 2 V)
    p = ml.DCMCT
    den = p.b * p.R + p.K**2
    K_4V = p.K / den - p.R * 2.0e-4 / (4.0 * den)
    assert ml.check.gain_at_four_volts(K_4V).passed
    assert not ml.check.gain_at_four_volts(p.K / den - p.R * 2.0e-4 / (2.0 * den)).passed
    assert not ml.check.gain_at_four_volts(4.0 * K_4V).passed        # rad/s, not per V
    assert_no_reference_printed(capsys.readouterr().out, K_4V)


def test_fast_pole_lag(capsys):
    # Closed form on the L -> 0 model K/(s (tau s + 1)): |kp L(j w)| = 1 gives
    # tau^2 w^4 + w^2 - (kp K)^2 = 0; the fast pole is near R/L; lag = atan(w_c L / R).
    p = ml.DCMCT
    K, tau = p.dc_gain, p.J_total * p.R / (p.b * p.R + p.K**2)
    w2 = (-1 + math.sqrt(1 + 4 * tau**2 * (50.0 * K) ** 2)) / (2 * tau**2)
    lag = math.degrees(math.atan(math.sqrt(w2) * p.L / p.R))
    assert ml.check.fast_pole_lag(lag).passed
    assert not ml.check.fast_pole_lag(math.radians(lag)).passed          # radians
    assert not ml.check.fast_pole_lag(90 - lag).passed                   # the complement
    assert_no_reference_printed(capsys.readouterr().out, lag)


def test_critical_gain_slipped(capsys):
    # Routh-Hurwitz on J L s^3 + (J R + b L) s^2 + (b R + K^2) s + kp K: stable while
    # kp < (J R + b L)(b R + K^2) / (J L K); with L = 8.2e-4 H this is the 739 V/rad of
    # notebook 03, with the report's L = 8.2e-5 H about ten times more.
    p = ml.DCMCT

    def kp_crit(L):
        return (p.J_total * p.R + p.b * L) * (p.b * p.R + p.K**2) / (p.J_total * L * p.K)

    assert round(kp_crit(8.2e-4)) == 739
    assert ml.check.critical_gain_slipped(kp_crit(8.2e-5)).passed
    wrong = ml.check.critical_gain_slipped(kp_crit(8.2e-4))            # the datasheet's L
    assert not wrong.passed and "power of ten" in wrong.message
    assert_no_reference_printed(capsys.readouterr().out, kp_crit(8.2e-5))


def test_derived_transfer_functions(capsys):
    # the reference is the closed form of Model 1 (CTMS "DC Motor Speed: System Modeling",
    # ctms.engin.umich.edu): Omega/V = K / ((J s + b)(L s + R) + K^2), Theta/V = that / s
    import sympy as sp
    s, J, b, K, R, L = sp.symbols("s J b K R L", positive=True)
    right = K / ((J * s + b) * (L * s + R) + K**2)
    check = ml.check.derived_transfer_functions
    assert check(right, right / s).passed
    assert check(sp.expand(right), sp.simplify(right / s)).passed          # any form
    plain = sp.symbols("s J b K R L")                                      # no assumptions
    assert check(right.subs(dict(zip((s, J, b, K, R, L), plain, strict=True))),
                 (right / s).subs(dict(zip((s, J, b, K, R, L), plain, strict=True)))).passed
    for rig in (ml.QUBE_SERVO_2, ml.QUBE_SERVO_3):
        assert check(right, right / s, params=rig).passed
    wrong = {
        "missing K^2": K / ((J * s + b) * (L * s + R)),
        "wrong sign of the back-emf": K / ((J * s + b) * (L * s + R) - K**2),
        "missing b": K / (J * s * (L * s + R) + K**2),
        "missing L": K / ((J * s + b) * R + K**2),
        "K^2 in place of K": K**2 / ((J * s + b) * (L * s + R) + K**2),
    }
    for what, omega in wrong.items():
        result = check(omega, omega / s)
        assert not result.passed, what
        assert "Omega/V" in result.message, what
    assert "steady speed" in check(wrong["missing K^2"], right / s).message
    assert "dynamics" in check(wrong["missing L"], right / s).message
    # the angle: not integrated, or integrated twice
    assert "velocity's transfer function" in check(right, right).message
    assert not check(right, right / s**2).passed
    # Omega still holding V, or the current I not eliminated
    V, current = sp.symbols("V I")
    assert "divide by V" in check(right * V, right / s).message
    assert "I" in check(K * current / (J * s + b), right / s).message
    assert not check("K / (J s + b)", right / s).passed
    assert check(None, right / s).status == "TODO"
    out = capsys.readouterr().out
    assert "(J*s + b)" not in out and "K**2" not in out                 # no reference printed


# Notebook 02, exercise 3: students' own fits of K and tau, written independently of
# motorlib (the two textbook ways: regression on the sampled model, least squares on
# the simulated response), and the slips a student makes.

def _arx_fit(t, u, y):
    # y[k+1] = a y[k] + b u[k] + c  ->  K = b / (1 - a), tau = -dt / ln a
    dt = t[1] - t[0]
    A = np.column_stack([y[:-1], u[:-1], np.ones(t.size - 1)])
    (a, b, _), *_ = np.linalg.lstsq(A, y[1:], rcond=None)
    return b / (1 - a), -dt / np.log(a)


def _least_squares_fit(t, u, y):
    from scipy import optimize
    dt = t[1] - t[0]

    def simulate(x):
        K, tau, y0, c = x
        a, out = np.exp(-dt / tau), np.empty_like(y)
        out[0] = y0
        for k in range(y.size - 1):
            out[k + 1] = a * out[k] + (1 - a) * (c + K * u[k])
        return out

    x = optimize.least_squares(lambda x: simulate(x) - y, [1.0, 10 * dt, y[0], 0.0],
                               bounds=([-np.inf, dt / 100, -np.inf, -np.inf], np.inf)).x
    return x[0], x[1]


def _from_rest_fit(t, u, y):
    # the static line through the origin: no offset term
    dt = t[1] - t[0]
    A = np.column_stack([y[:-1], u[:-1]])
    (a, b), *_ = np.linalg.lstsq(A, y[1:], rcond=None)
    return b / (1 - a), -dt / np.log(a)


def _fixed_time_base_fit(t, u, y):
    # dt typed in as the bundled recording's 10 ms instead of read from t
    K, tau = _arx_fit(t, u, y)
    return K, tau * 0.01 / (t[1] - t[0])


def _tau_in_samples_fit(t, u, y):
    K, tau = _arx_fit(t, u, y)
    return K, tau / (t[1] - t[0])


def test_unseen_step_is_what_it_says():
    # the record is built from K (u - dead zone) through tau: the package's fit on it
    # recovers the closed-form values, so the check compares with a fair reference
    c = ml.check.UNSEEN_STEP
    t, u, y = ml.check.modelling._unseen_step()
    assert np.allclose(np.diff(t), c["dt"]) and u[0] == 1.5
    fit = ml.fit_first_order(t, u, y)
    assert fit.K == pytest.approx(c["K"], rel=0.01)
    assert fit.tau == pytest.approx(c["tau"], rel=0.02)
    assert fit.u_zero == pytest.approx(c["dead_zone"], abs=0.01)


@pytest.mark.parametrize("right", [_arx_fit, _least_squares_fit])
def test_fit_function_passes_a_right_fit(right, capsys):
    result = ml.check.fit_function(right)
    assert result.passed, result.message
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    K, tau = right(lab.t, lab.voltage, lab.motor)
    assert result.numbers["K_seen"] == pytest.approx(K)
    assert_no_reference_printed(capsys.readouterr().out, ml.check.UNSEEN_STEP["K"])


@pytest.mark.parametrize("wrong, where, words", [
    (_from_rest_fit, "on a record it has not seen", "offset"),
    (_fixed_time_base_fit, "on a record it has not seen", "tau is too large"),
    (_tau_in_samples_fit, "on the bundled recording", "power of ten"),
])
def test_fit_function_fails_a_wrong_fit(wrong, where, words, capsys):
    # each slip passes unnoticed on the bundled square wave or is caught there; the
    # unseen step (another dt, an operating point above a dead zone) catches the rest
    result = ml.check.fit_function(wrong)
    assert result.status == "FAIL"
    assert where in result.message and words in result.message
    out = capsys.readouterr().out
    for value in (ml.check.UNSEEN_STEP["K"], ml.check.UNSEEN_STEP["tau"]):
        assert_no_reference_printed(out, value)


def test_fit_function_todo_and_broken_code(capsys):
    assert ml.check.fit_function(None).status == "TODO"
    assert ml.check.fit_function(lambda t, u, y: None).status == "TODO"   # the stub
    assert "got float" in ml.check.fit_function(17.1).message

    def broken(t, u, y):
        raise ZeroDivisionError("division by zero")

    result = ml.check.fit_function(broken)
    assert result.status == "FAIL" and "raised ZeroDivisionError" in result.message
    assert ml.check.fit_function(lambda t, u, y: (np.nan, 0.08)).status == "FAIL"


def test_strict_mode_keeps_todo_when_the_student_function_returns_none(capsys):
    # nbgrader runs the checks strictly; an unanswered stub must raise its TODO, not be
    # caught as "your function raised" and turned into a FAIL
    def stub(t, u, y):
        return None

    previous = ml.check.strict(True)
    try:
        with pytest.raises(ml.check.CheckFailed, match="^TODO"):
            ml.check.fit_function(stub)
    finally:
        ml.check.strict(previous)
    assert "FAIL" not in capsys.readouterr().out


EXERCISE_CHECKS = sorted(
    name for module in (ml.check.core, ml.check.modelling, ml.check.control_and_lab)
    for name in module.__all__
    if callable(getattr(module, name)) and not isinstance(getattr(module, name), type)
    and name not in {"strict", "close_to", "is_true", "claim"})


def test_the_exercise_checks_are_found():
    assert {"poles", "gravity_offset", "steady_speed", "fit_function"} <= set(EXERCISE_CHECKS)


@pytest.mark.parametrize("name", EXERCISE_CHECKS)
def test_an_exercise_check_never_shows_its_answer_in_its_examples(name):
    # ml.check.X? is one keystroke away from every check cell: its examples may show how a
    # TODO or a FAIL looks, never a passing answer nor a value one unit slip away from it
    import doctest

    examples = doctest.DocTestParser().get_examples(getattr(ml.check, name).__doc__ or "")
    shown = " ".join(example.want for example in examples)
    assert "PASS" not in shown and "power of ten" not in shown, (name, shown)


@pytest.mark.parametrize("name", EXERCISE_CHECKS)
def test_a_wrong_value_in_the_examples_is_not_near_the_answer(name, capsys):
    # "12.2 is too small" where the answer is 12.3 would give the answer away as well
    import doctest
    import re

    check = getattr(ml.check, name)
    for example in doctest.DocTestParser().get_examples(check.__doc__ or ""):
        number = re.fullmatch(rf"_ = (?:ml\.check\.)?{name}\(([-+0-9.e]+)\)\n", example.source)
        if number:
            value = float(number.group(1))
            # steps of 0.05 %: finer than the tightest tolerance of any check (0.1 %)
            near = [check(value * factor).passed for factor in np.geomspace(1 / 1.5, 1.5, 1700)]
            assert not any(near), (name, value)
