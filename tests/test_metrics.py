"""Tests of motorlib.metrics against published stepinfo examples and closed forms."""

import math

import control
import numpy as np
import pytest

import motorlib as ml

# Published examples: (numerator, denominator, duration s, published values, source).
# Published values are MATLAB/python-control's own, computed on their (coarse) default
# time grids; ours use a dense grid, so they agree to the grid resolution.
PUBLISHED = [
    # MathWorks, "stepinfo" reference page, example "Step-Response Characteristics of
    # Dynamic System": sys = tf([1 5 5],[1 1.65 5 6.5 2]).
    ([1, 5, 5], [1, 1.65, 5, 6.5, 2], 60.0,
     dict(rise_time=3.8456, settling_time=27.9762, overshoot=7.4915, peak=2.6873,
          peak_time=8.0530)),
    # MathWorks, "Numeric Values of Time-Domain System Characteristics":
    # H = tf([8 18 32],[1 6 14 24]).
    ([8, 18, 32], [1, 6, 14, 24], 10.0,
     dict(rise_time=0.2087, settling_time=3.4972, overshoot=26.5302, peak=1.6871,
          peak_time=0.5987)),
    # python-control 0.10 docstring of control.step_info: TransferFunction([-1, 1],
    # [1, 1, 1]) -> RiseTime 1.256, SettlingTime 9.071, Overshoot 20.85, Undershoot
    # 27.88, Peak 1.208, PeakTime 4.187 (a non-minimum-phase response).
    ([-1, 1], [1, 1, 1], 20.0,
     dict(rise_time=1.256, settling_time=9.071, overshoot=20.85, undershoot=27.88,
          peak=1.208, peak_time=4.187)),
]

CONTROL_KEYS = {"rise_time": "RiseTime", "settling_time": "SettlingTime",
                "overshoot": "Overshoot", "undershoot": "Undershoot", "peak": "Peak",
                "peak_time": "PeakTime"}


def _response(num, den, duration, n=None):
    G = control.tf(num, den)
    if n is None:  # python-control's own default grid
        resp = control.step_response(G, duration)
    else:
        resp = control.step_response(G, np.linspace(0, duration, n))
    return resp.time, np.squeeze(resp.outputs), float(G.dcgain())


@pytest.mark.parametrize("num, den, duration, published", PUBLISHED)
@pytest.mark.parametrize("n", [None, 20001])
def test_step_metrics_agree_with_control_step_info(num, den, duration, published, n):
    t, y, yf = _response(num, den, duration, n)
    ours = ml.step_metrics(t, y, y_final=yf)
    theirs = control.step_info(y, t, yfinal=yf)
    for key, ckey in CONTROL_KEYS.items():
        assert ours[key] == pytest.approx(theirs[ckey], rel=5e-3, abs=1e-12), key
    assert ours["settled"]


@pytest.mark.parametrize("num, den, duration, published", PUBLISHED)
def test_step_metrics_near_published_values(num, den, duration, published):
    t, y, yf = _response(num, den, duration, 200001)
    ours = ml.step_metrics(t, y, y_final=yf)
    for key, value in published.items():
        # the peak sits on a flat top: its time depends on the publisher's grid (2 %)
        rel = 0.02 if key == "peak_time" else 0.01
        assert ours[key] == pytest.approx(value, rel=rel), key


def test_second_order_closed_form():
    # Closed form (e.g. Ogata, Modern Control Engineering, sec. 5-3): for
    # wn^2/(s^2 + 2 zeta wn s + wn^2), overshoot = exp(-pi zeta / sqrt(1 - zeta^2)) and
    # peak time = pi / (wn sqrt(1 - zeta^2)).
    zeta, wn = 0.5, 2.0
    t, y, yf = _response([wn**2], [1, 2 * zeta * wn, wn**2], 15.0, 150001)
    m = ml.step_metrics(t, y, y_final=yf)
    wd = wn * math.sqrt(1 - zeta**2)
    assert m["overshoot"] == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(
        1 - zeta**2)), rel=1e-3)
    assert m["peak_time"] == pytest.approx(math.pi / wd, rel=1e-3)
    assert m["peak"] == pytest.approx(1 + m["overshoot"] / 100, rel=1e-9)


def test_first_order_closed_form_and_offset_step():
    # 1 - exp(-t/tau): rise time tau ln 9, 2 % settling time tau ln 50 (closed form).
    tau = 0.08
    t = np.linspace(0, 1, 100001)
    y = 2.0 - 3.0 * np.exp(-t / tau)   # a step from -1 to 2
    m = ml.step_metrics(t, y, y_final=2.0, y_initial=-1.0)
    assert m["rise_time"] == pytest.approx(tau * math.log(9), rel=1e-3)
    assert m["settling_time"] == pytest.approx(tau * math.log(50), rel=1e-3)
    assert m["overshoot"] == 0.0 and m["undershoot"] == 0.0
    assert m["peak"] == pytest.approx(2.0, abs=1e-4)   # 3 exp(-12.5) short of 2
    # IAE of a first-order step: amplitude * tau (closed form, minus the tiny tail)
    assert m["iae"] == pytest.approx(3.0 * tau, rel=1e-3)
    # the same step falling, seen from the other side
    mf = ml.step_metrics(t, -y, y_final=-2.0, y_initial=1.0)
    for key in ("rise_time", "settling_time", "overshoot", "iae"):
        assert mf[key] == pytest.approx(m[key])


def test_unsettled_response_is_flagged_not_nan():
    t = np.linspace(0, 1, 101)
    y = 1 - np.exp(-t / 2.0)          # far too slow for this window
    m = ml.step_metrics(t, y, y_final=1.0)
    assert m["settled"] is False
    assert m["settling_time"] == math.inf
    assert m["rise_time"] == math.inf   # never reaches 90 %
    assert not any(isinstance(v, float) and math.isnan(v) for v in m.values())
    oscillating = np.sin(20 * t)
    m = ml.step_metrics(t, oscillating, y_final=1.0)
    assert m["settled"] is False and math.isinf(m["settling_time"])


def test_steady_state_error():
    t = np.linspace(0, 1, 11)
    m = ml.step_metrics(t, np.full(11, 0.9), y_final=1.0)
    assert m["steady_state_error"] == pytest.approx(0.1)
    assert m["settled"] is False       # 10 % away from the target, outside the 2 % band


@pytest.mark.parametrize("args, match", [
    (([0, 1, 2], [0, 1]), "same length"),
    (([0, 1, np.nan], [0, 1, 1]), "NaN"),
    (([0, 2, 1], [0, 1, 1]), "strictly increasing"),
    (([0, 1, 2], [0, 0, 0]), "zero size"),
])
def test_step_metrics_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        ml.step_metrics(*args)


def test_fit_percent_matlab_definition():
    y = np.array([1.0, 2.0, 4.0, 3.0])
    y_hat = np.array([1.5, 2.0, 3.0, 3.0])
    # 100 (1 - ||y - y_hat|| / ||y - mean y||) by hand: ||.|| = sqrt(1.25), sqrt(5)
    assert ml.fit_percent(y, y_hat) == pytest.approx(50.0)
    assert ml.fit_percent(y, y) == 100.0
    with pytest.raises(ValueError, match="constant"):
        ml.fit_percent([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="same length"):
        ml.fit_percent([1.0, 2.0], [1.0])


def test_average_deviation():
    y = np.array([2.0, -2.0, 2.0, -2.0])
    assert ml.average_deviation(y, y + 0.1) == pytest.approx(0.1)
    assert ml.average_deviation(y, y + 0.1, percent=True) == pytest.approx(5.0)
    with pytest.raises(ValueError, match="zero everywhere"):
        ml.average_deviation([0.0, 0.0], [1.0, 1.0], percent=True)


def _square_tracking(phase=0.0, duration=10.0, tau=0.08):
    t = ml.time_vector(duration, 0.001)
    r = ml.square(t, amplitude=1.0, frequency=0.4, phase=phase)
    y = control.forced_response(control.tf([1], [tau, 1]), t, r).outputs
    return t, r, y


def test_tracking_metrics_first_order_square_wave():
    tau = 0.08
    t, r, y = _square_tracking(tau=tau)
    tm = ml.tracking_metrics(t, r, y)
    # edges at 1.25, 2.5, ..., 8.75 s; the one at 10.0 s has no half period after it
    assert [m["edge_time"] for m in tm.per_edge] == pytest.approx(
        [1.25 * k for k in range(1, 8)])
    assert [m["direction"] for m in tm.per_edge] == [-1, 1, -1, 1, -1, 1, -1]
    later = tm.per_edge[1:]           # from the first edge on, the lag starts settled
    for m in later:
        assert m["amplitude"] == pytest.approx(2.0 * m["direction"])
        assert m["rise_time"] == pytest.approx(tau * math.log(9), rel=1e-2)
        assert m["settling_time"] == pytest.approx(tau * math.log(50), rel=1e-2)
        assert abs(m["steady_state_error"]) < 1e-3
        assert m["iae"] == pytest.approx(2.0 * tau, rel=1e-2)
    assert tm.mean["n_edges"] == 7 and tm.mean["settled"]
    assert tm.mean["overshoot"] == pytest.approx(0.0, abs=1e-9)
    assert "7 edges" in str(tm)


def test_tracking_metrics_record_starting_mid_period_and_unsettled_edge():
    t, r, y = _square_tracking(phase=0.3, duration=6.0, tau=0.08)
    tm = ml.tracking_metrics(t, r, y)
    # edges of 0.4 Hz with phase 0.3: 0.5, 1.75, 3.0, 4.25, 5.5 s; 5.5 s is cut short
    assert [m["edge_time"] for m in tm.per_edge] == pytest.approx([0.5, 1.75, 3.0, 4.25])
    slow = control.forced_response(control.tf([1], [2.0, 1]), t, r).outputs
    tm = ml.tracking_metrics(t, r, slow)
    assert not tm.mean["settled"] and tm.mean["settling_time"] == math.inf
    assert all(math.isinf(m["settling_time"]) for m in tm.per_edge)


def test_tracking_metrics_bad_input():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="no edges"):
        ml.tracking_metrics(t, np.ones(11), np.ones(11))
    with pytest.raises(ValueError, match="same length"):
        ml.tracking_metrics(t, np.ones(10), np.ones(11))
    with pytest.raises(ValueError, match="no full edge"):
        ml.tracking_metrics(t, ml.step(t, start=0.5), np.ones(11))


def test_metrics_table_says_what_it_takes():
    t = ml.time_vector(1.0, 1e-3)
    res = ml.simulate(ml.first_order(17.5, 0.08) * ml.integrator(), ml.PID(kp=1.0), t,
                      ml.step(t))
    # a SimResult in place of its metrics once gave "argument of type ... is not iterable"
    for runs in (["a"], {"run": None}, {"run": res}, res):
        with pytest.raises(ValueError, match=r"runs must be a dict of name: metrics dict"):
            ml.metrics_table(runs)
    assert "IAE (rad s)" in ml.metrics_table({"run": res.metrics()})


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(y_final=[1.0]), "y_final must be a number"),
    (dict(y_final="1"), "y_final must be a number"),
    (dict(y_initial=np.nan), "y_initial must be a finite number"),
])
def test_step_metrics_names_a_level_that_is_no_number(kwargs, match):
    # [1.0] gave a bare float() error and "1" was read as 1.0
    t = np.linspace(0, 1, 101)
    with pytest.raises(ValueError, match=match):
        ml.step_metrics(t, 1 - np.exp(-5 * t), **kwargs)


def test_tracking_levels_ignore_a_sample_caught_mid_edge_and_noise():
    # closed form for a first-order lag: no overshoot, 2 % settling at tau ln 50 = 0.313 s
    t = ml.time_vector(10.0, 1e-3)
    r = ml.square(t, 1.0, 0.4)
    y = ml.first_order_response(t, r, K=1.0, tau=0.08)
    clean = ml.tracking_metrics(t, r, y)
    mid = r.copy()
    k = np.flatnonzero(np.diff(r)) + 1
    mid[k] = 0.1 * r[k]                                  # one sample on the way
    noisy = r + np.random.default_rng(0).normal(0.0, 0.01, r.size)
    for reference in (mid, noisy):
        tm = ml.tracking_metrics(t, reference, y, hysteresis=0.1)
        assert [e["amplitude"] for e in tm.per_edge] == pytest.approx(
            [e["amplitude"] for e in clean.per_edge], abs=2e-3)
        assert tm.mean["overshoot"] < 0.5 and tm.mean["settled"]
        assert tm.mean["settling_time"] == pytest.approx(0.08 * np.log(50), abs=2e-3)


def test_peak_keeps_its_sign_where_step_info_reports_the_magnitude():
    # control.step_info (like MATLAB stepinfo) reports Peak = max |y|; ours is the
    # sample farthest from y_initial, signed: equal for a step up, opposite for a step down
    t, y, yf = _response([8, 18, 32], [1, 6, 14, 24], 10.0, 20001)
    for sign in (1.0, -1.0):
        ours = ml.step_metrics(t, sign * y, y_final=sign * yf)
        theirs = control.step_info(sign * y, t, yfinal=sign * yf)
        assert ours["peak"] == pytest.approx(sign * theirs["Peak"], rel=1e-12)
        assert ours["peak_time"] == pytest.approx(theirs["PeakTime"], rel=1e-12)
        assert ours["overshoot"] == pytest.approx(theirs["Overshoot"], rel=5e-3)


def test_tracking_metrics_refuse_a_reference_that_is_not_held():
    # a 50 ms late copy of a 0.4 Hz sine scored 23.8 % overshoot over "8 edges"
    t = ml.time_vector(10.0, 0.01)
    r = ml.sine(t, 1.0, 0.4)
    with pytest.raises(ValueError, match=r"r is not a square wave: in the middle half of the "
                                         r"half period after its edge at t = [0-9.]+ s it "
                                         r"stays within 5% of the step"):
        ml.tracking_metrics(t, r, np.roll(r, 5))
    triangle = np.interp(t, np.arange(9) * 1.25, [-1, 1] * 4 + [-1])
    with pytest.raises(ValueError, match="r is not a square wave"):
        ml.tracking_metrics(t, triangle, triangle)
    # square waves with ramped edges (0.3 s of each 1.25 s level) or recorded with noise
    # of 4 % of the step are still square waves
    square = ml.square(t, 1.0, 0.4)
    ramped = np.convolve(np.pad(square, (15, 15), mode="edge"), np.ones(31) / 31, mode="valid")
    noisy = square + np.random.default_rng(0).normal(0.0, 0.08, t.size)
    for reference in (ramped, noisy):
        assert ml.tracking_metrics(t, reference, reference).mean["n_edges"] >= 6


def test_table_units_and_flags_say_what_they_are():
    # units="deg" labelled the IAE "rad/s s"; percent="no" returned a percentage
    table = ml.metrics_table({"a": {"iae": 1.0, "steady_state_error": 0.1}}, units="deg")
    assert "IAE (deg s)" in table and "|steady-state error| (deg)" in table
    assert "IAE (rad/s s)" in ml.metrics_table({"a": {"iae": 1.0}}, units="rad/s")
    with pytest.raises(ValueError, match="percent must be True or False, got 'no'"):
        ml.average_deviation([1.0, 2.0], [1.0, 2.5], percent="no")


def test_a_final_error_at_the_level_of_rounding_is_zero():
    # a settled loop ended 5.6e-16 rad off on one machine and 2.9e-15 on another, and the
    # notebook's table printed either as a result; within 1e-12 of the step it is 0, and a
    # real error (1e-9 of the step) is still reported
    t = np.linspace(0.0, 1.0, 101)
    y = 2.0 * (1 - np.exp(-20 * t))
    for last, expected in [(2.0 + 3e-15, 0.0), (2.0 - 5e-16, 0.0), (2.0 - 2e-9, 2e-9)]:
        y[-1] = last
        m = ml.step_metrics(t, y, y_final=2.0)
        assert m["steady_state_error"] == pytest.approx(expected, rel=1e-6, abs=0.0)
