"""Tests of the digital PID loop (motorlib.digital, ``ml.simulate`` with ``ctrl.ts`` set).

The reference is the law itself run one sample at a time (:func:`per_sample`, the
simulator's loop before the scan: DigitalPID every ts, the plant's exact ZOH step every
h, numpy arithmetic), and python-control's discrete closed loop for the unsaturated
case; the scanned loop must give the same numbers to rounding. No timing asserts.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from conftest import K2, LAB, TAU2
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import motorlib as ml
from motorlib.pid import DigitalPID
from motorlib.statespace import as_plant, zoh


def per_sample(plant, ctrl, t, r, d=None, output="position", disturbance_input="voltage"):
    """The digital loop sample by sample: y measured with the voltage held so far."""
    pl = as_plant(plant, output, disturbance_input)
    h = t[1] - t[0]
    m = round(ctrl.ts / h)
    d = np.zeros(t.size) if d is None else d
    Phi, Gam = zoh(pl.A, np.column_stack([pl.B, pl.Bd]), h)
    out = {name: np.zeros(t.size) for name in ("y", "u", "v", "integral")}
    x, u, v, pid = np.zeros(pl.A.shape[0]), 0.0, 0.0, DigitalPID(ctrl)
    for k in range(t.size):
        out["integral"][k] = pid.integral
        if k % m == 0:
            u, v = pid.step(r[k], float(pl.C @ x + pl.D * u + pl.Dd * d[k]))
        out["y"][k] = pl.C @ x + pl.D * u + pl.Dd * d[k]
        out["u"][k], out["v"][k] = u, v
        x = Phi @ x + Gam[:, 0] * u + Gam[:, 1] * d[k]
    return out


def worst(res, ref):
    """max |difference| of each signal, and whether the flags and e agree."""
    assert np.array_equal(res.saturated, ref["u"] != ref["v"])
    np.testing.assert_array_equal(res.e, res.r - res.y)
    return {name: float(np.max(np.abs(getattr(res, name) - ref[name]))) for name in ref}


T10 = ml.time_vector(10.0, 1e-3)
SQUARE = ml.square(T10, 1.0, 0.4)


def test_reference_case_is_the_per_sample_law(model2):
    """The lab loop at 1 kHz (issue 16's case): the same numbers to 1e-12 rad."""
    ctrl = ml.PID(**LAB, ts=1e-3)
    res = ml.simulate(model2, ctrl, T10, SQUARE)
    diff = worst(res, per_sample(model2, ctrl, T10, SQUARE))
    assert res.saturation_reached
    assert diff["y"] <= 1e-12 and diff["integral"] <= 1e-12
    assert diff["u"] <= 1e-11 and diff["v"] <= 1e-11           # V; kd/tf = 25 V/rad


NOISE = np.random.default_rng(16).normal(0.0, 1.0, T10.size)
CASES = {   # plant, controller, t (samples), simulate keywords (disturbance scaled to the input)
    "Model 1, position": (ml.DCMCT, ml.PID(**LAB, ts=1e-3), 10000, {}),
    "Model 1, velocity, P+I": (ml.DCMCT, ml.PID(kp=0.5, ki=20.0, u_max=0.5, u_min=-0.5,
                                               ts=1e-3), 10000, {"output": "velocity"}),
    "Model 1, torque disturbance": (ml.DCMCT, ml.PID(**LAB, ts=1e-3), 10000,
                                    {"disturbance": 2e-3 * NOISE, "disturbance_input": "torque"}),
    "voltage disturbance": ("model2", ml.PID(**LAB, ts=1e-3), 10000, {"disturbance": NOISE}),
    "ts = 3 h, length not a multiple": ("model2", ml.PID(**LAB, ts=3e-3), 9998,
                                        {"disturbance": NOISE}),
    "ts = 10 h, Model 1": (ml.DCMCT, ml.PID(**LAB, ts=1e-2), 10000, {}),
    "backcalc": ("model2", ml.PID(kp=5.0, ki=5.0, kd=0.15, tf=0.006, antiwindup="backcalc",
                                  ts=1e-3), 10000, {}),
    "backcalc, tt given": ("model2", ml.PID(kp=10.0, ki=5.0, antiwindup="backcalc", tt=0.05,
                                            ts=1e-3), 10000, {}),
    "no anti-windup": ("model2", ml.PID(kp=5.0, ki=5.0, kd=0.15, tf=0.006, antiwindup="none",
                                        ts=1e-3), 10000, {}),
    "clamp, strong integral": ("model2", ml.PID(kp=5.0, ki=20.0, kd=0.15, tf=0.006, ts=1e-3),
                               10000, {}),
    "ideal derivative, weights": ("model2", ml.PID(kp=3.0, ki=1.0, kd=0.1, bsp=0.5, bsd=0.0,
                                                   u_min=-2.0, u_max=2.0, ts=2e-3), 10000, {}),
    "upper limit only": ("model2", ml.PID(**LAB, u_min=-np.inf, u_max=8.0, ts=1e-3), 10000, {}),
    "plant with D != 0": (ml.first_order(2.0, 0.5) + 0.5,
                          ml.PID(kp=0.2, ki=1.0, u_min=-0.3, u_max=0.3, ts=1e-3), 10000,
                          {"disturbance": 0.1 * NOISE}),
}


@pytest.mark.parametrize("case", CASES)
def test_every_variant_is_the_per_sample_law(case, model2):
    plant, ctrl, n, kw = CASES[case]
    plant = model2 if plant == "model2" else plant
    t, r = T10[:n], SQUARE[:n]
    if "disturbance" in kw:
        kw = {**kw, "disturbance": kw["disturbance"][:n]}
    res = ml.simulate(plant, ctrl, t, r, **kw)
    ref = per_sample(plant, ctrl, t, r, kw.get("disturbance"), kw.get("output", "position"),
                     kw.get("disturbance_input", "voltage"))
    scale = max(1.0, float(np.max(np.abs(ref["y"]))))
    diff = worst(res, ref)
    assert diff["y"] <= 1e-12 * scale and diff["integral"] <= 1e-11
    assert diff["u"] <= 1e-10 and diff["v"] <= 1e-10
    np.testing.assert_array_equal(res.disturbance, kw.get("disturbance", 0.0) + 0 * t)


def test_unstable_unsaturated_loop_grows_as_the_law_does(model2):
    """kp = 1, ki = 50 (tau s^3 + s^2 + K kp s + K ki: unstable for ki > kp/tau), no limits:
    the signals grow by orders of magnitude and stay equal to rounding, relatively."""
    ctrl = ml.PID(kp=1.0, ki=50.0, u_min=-np.inf, u_max=np.inf, ts=1e-3)
    t, r = T10[:5000], SQUARE[:5000]
    res, ref = ml.simulate(model2, ctrl, t, r), per_sample(model2, ctrl, t, r)
    assert np.max(np.abs(ref["y"])) > 1e6 and not res.saturation_reached
    np.testing.assert_allclose(res.y, ref["y"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.u, ref["u"], rtol=1e-9, atol=1e-11)


def test_unstable_saturated_loop_is_the_law_while_rounding_is_small(model2):
    """With the limits the unstable loop chatters at them; the law itself amplifies a
    1-ulp change (about x10 a second here), so the horizon is 2 s."""
    ctrl = ml.PID(kp=1.0, ki=50.0, ts=1e-3)
    t, r = T10[:2000], SQUARE[:2000]
    res = ml.simulate(model2, ctrl, t, r)
    diff = worst(res, per_sample(model2, ctrl, t, r))
    assert np.count_nonzero(np.diff(res.saturated.astype(int))) > 100    # it chatters
    assert diff["y"] <= 1e-10 and diff["u"] <= 1e-9


def test_unsaturated_loop_is_controls_discrete_closed_loop(model2):
    """The law's transfer functions (z-domain): I = ts ki/(z - 1) E, forward Euler;
    D = kd (z - 1)/((tf + ts) z - tf) (bsd R - Y), backward Euler; the plant sampled with
    ZOH. No saturation: y equals control's forced response of the sampled closed loop."""
    c = ml.PID(**LAB, bsd=0.0, ts=1e-3)
    t = T10[:3000]
    r = 0.1 * SQUARE[:3000]
    z = control.tf([1.0, 0.0], [1.0], c.ts)
    deriv = c.kd * (z - 1) / ((c.tf + c.ts) * z - c.tf)
    Cy = c.kp + c.ts * c.ki / (z - 1) + deriv
    Cr = c.kp * c.bsp + c.ts * c.ki / (z - 1) + c.bsd * deriv
    Pd = control.sample_system(control.ss(model2), c.ts, method="zoh")
    T = control.feedback(Pd, control.ss(Cy)) * control.ss(Cr)     # state space: no
    expected = np.squeeze(control.forced_response(T, T=t, U=r).outputs)   # cancellations
    res = ml.simulate(model2, c, t, r)
    assert not res.saturation_reached
    np.testing.assert_allclose(res.y, expected, atol=1e-9, rtol=0)


def _stable_law(plant, c):
    """The sampled linear loop's poles inside the unit circle (transfer functions above)."""
    z = control.tf([1.0, 0.0], [1.0], c.ts)
    Cy = c.kp + c.ts * c.ki / (z - 1) + c.kd * (z - 1) / ((c.tf + c.ts) * z - c.tf)
    poles = control.feedback(control.sample_system(plant, c.ts, method="zoh"), Cy).poles()
    return bool(np.all(np.abs(poles) < 1 - 1e-3))


@pytest.mark.property
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kp=st.floats(0.1, 20.0), ki=st.sampled_from([0.0, 0.2, 2.0, 20.0]),
       kd=st.sampled_from([0.0, 0.05, 0.2]), tf=st.sampled_from([0.0, 0.002, 0.02]),
       bsp=st.sampled_from([0.0, 1.0]), bsd=st.sampled_from([0.0, 1.0]),
       limit=st.sampled_from([2.0, 6.0, 15.0, np.inf]),
       antiwindup=st.sampled_from(["clamp", "backcalc", "none"]), m=st.sampled_from([1, 2, 5]),
       amplitude=st.floats(0.05, 2.0), model1=st.booleans())
def test_scan_is_the_per_sample_law_property(kp, ki, kd, tf, bsp, bsd, limit, antiwindup, m,
                                             amplitude, model1):
    plant = ml.DCMCT if model1 else ml.first_order(K2, TAU2) * ml.integrator()
    c = ml.PID(kp=kp, ki=ki, kd=kd, tf=tf, bsp=bsp, bsd=bsd, u_min=-limit, u_max=limit,
               antiwindup=antiwindup, ts=m * 1e-3)
    assume(_stable_law(ml.position_tf(ml.DCMCT) if model1 else plant, c))
    t = T10[:1500]
    r = ml.square(t, amplitude, 1.2)
    diff = worst(ml.simulate(plant, c, t, r), per_sample(plant, c, t, r))
    assert diff["y"] <= 1e-11 and diff["integral"] <= 1e-11 and diff["u"] <= 1e-9


# --------------------------------------------------------------------------- callable


def test_callable_returning_the_array_equals_the_array_path(model2):
    ctrl = ml.PID(**LAB, ts=2e-3)
    seen = []

    def array(k, y):
        seen.append(k)
        return NOISE[k]

    by_call = ml.simulate(model2, ctrl, T10, SQUARE, disturbance=array)
    by_array = ml.simulate(model2, ctrl, T10, SQUARE, disturbance=NOISE)
    assert seen == list(range(T10.size))                       # once per step, in order
    np.testing.assert_array_equal(by_call.disturbance, NOISE)
    for name in ("y", "u", "v", "integral"):
        np.testing.assert_allclose(getattr(by_call, name), getattr(by_array, name),
                                   atol=1e-11, rtol=0)
    ref = per_sample(model2, ctrl, T10, SQUARE, NOISE)          # the same law, sample by sample
    assert worst(by_call, ref)["y"] <= 1e-13


def test_callable_sees_the_output_and_its_value_acts_from_that_step(model2):
    """P control of Model 2 with d = -a y: at rest the plant's input u + d is 0, so
    kp (1 - y) = a y and y = kp / (kp + a)."""
    kp, a = 2.0, 0.5
    t = T10[:6000]
    res = ml.simulate(model2, ml.PID(kp=kp, ts=1e-3), t, np.ones(t.size),
                      disturbance=lambda k, y: -a * y)
    assert res.y[-1] == pytest.approx(kp / (kp + a), abs=1e-9)
    np.testing.assert_allclose(res.disturbance, -a * res.y, rtol=1e-15)
    # the value returned at step k moves the output from step k + 1 on
    step = ml.simulate(model2, ml.PID(kp=0.0, ts=1e-3), t[:5], np.zeros(5),
                       disturbance=lambda k, y: 1.0 if k == 2 else 0.0)
    assert list(step.y[:4] == 0) == [True, True, True, False]


def test_callable_disturbance_errors(model2):
    t = T10[:100]
    r = np.ones(100)
    with pytest.raises(ValueError, match="disturbance: a function of the output needs a "
                                         "digital PID"):
        ml.simulate(model2, ml.PID(kp=1.0), t, r, disturbance=lambda k, y: 0.0)
    with pytest.raises(ValueError, match=r"disturbance\(3, y\) returned nan"):
        ml.simulate(model2, ml.PID(kp=1.0, ts=1e-3), t, r,
                    disturbance=lambda k, y: np.nan if k == 3 else 0.0)
    with pytest.raises(ValueError, match="Dd = 0"):
        ml.simulate(ml.first_order(2.0, 0.5) + 0.5, ml.PID(kp=1.0, ts=1e-3), t, r,
                    disturbance=lambda k, y: 0.0)


@pytest.mark.parametrize(("disturbance", "match"), [
    (lambda k, y: "x", "could not convert string"), (lambda k: 0.0, "positional argument"),
])
def test_a_disturbance_function_that_returns_no_number_is_named(disturbance, match):
    t = ml.time_vector(0.1, 1e-3)
    plant = ml.first_order(17.5, 0.08) * ml.integrator()
    with pytest.raises(ValueError, match=rf"disturbance\(0, y\) must return a number .*{match}"):
        ml.simulate(plant, ml.PID(kp=1.0, ts=1e-3), t, ml.step(t), disturbance=disturbance)
