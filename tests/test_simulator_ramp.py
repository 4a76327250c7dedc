"""Tests of motorlib.simulate with a reference that ramps between samples (r_between).

References: scipy.signal.lsim with ``interp=True`` ("linear interpolation between the
given times", scipy documentation) and python-control's forced_response, which
interpolate the input the same way; a closed-form saturated solution derived in the
docstring; scipy's Radau on the loop written out by hand. No timing asserts.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from conftest import K2, LAB, TAU2

import motorlib as ml


def lsim_closed_loop(plant, ctrl, t, r):
    """scipy's lsim of the linear closed loop Y/R = feedback(P, C_y) C_r, r interpolated."""
    T = control.ss(control.feedback(plant, ctrl.feedback_tf()) * ctrl.reference_tf())
    return scipy.signal.lsim((T.A, T.B, T.C, T.D), r, t, interp=True)[1]


@pytest.mark.parametrize("h", [1e-3, 5e-3])
@pytest.mark.parametrize("plant", ["model2", "model1"])
def test_unsaturated_ramped_loop_equals_scipy_lsim_with_interpolation(plant, h):
    t = ml.time_vector(2.0, h)
    r = 0.1 * ml.sine(t, 1.0, 3.0) + 0.02 * ml.sine(t, 1.0, 11.0)
    c = ml.PID(**LAB, bsd=1.0)
    P = ml.first_order(K2, TAU2) * ml.integrator() if plant == "model2" else \
        ml.position_tf(ml.DCMCT)
    res = ml.simulate(P if plant == "model2" else ml.DCMCT, c, t, r, r_between="linear")
    assert not res.saturation_reached
    np.testing.assert_allclose(res.y, lsim_closed_loop(P, c, t, r), atol=1e-9, rtol=0)
    forced = control.forced_response(control.feedback(P, c.feedback_tf()) * c.reference_tf(),
                                     T=t, U=r).outputs
    np.testing.assert_allclose(res.y, forced, atol=1e-9, rtol=0)
    held = ml.simulate(P, c, t, r)                  # the staircase is another input
    assert np.max(np.abs(held.y - res.y)) > 1e-5


def test_ideal_derivative_of_a_ramp_is_its_slope():
    """tf = 0 on Model 1 (relative degree 3): C_r = kp + kd s is proper in the loop."""
    t = ml.time_vector(1.0, 2e-3)
    r = 0.05 * ml.sine(t, 1.0, 2.0)
    c = ml.PID(kp=5.0, ki=0.2, kd=0.15, tf=0.0)
    res = ml.simulate(ml.DCMCT, c, t, r, r_between="linear")
    assert not res.saturation_reached
    np.testing.assert_allclose(res.y, lsim_closed_loop(ml.position_tf(ml.DCMCT), c, t, r),
                               atol=1e-9, rtol=0)


def test_saturated_p_loop_on_a_ramp_matches_closed_form():
    """P control of 1/s, |u| <= 1, r = 1 + a t (a < 1): y = t until kp e = 1, at
    t1 = (1 - 1/kp) / (1 - a); then e' = a - kp e, so e = a/kp + (1 - a)/kp exp(-kp (t - t1))
    and y = r - e. The step (0.1 s) puts the switch inside a step."""
    kp, a = 4.0, 0.3
    t = ml.time_vector(3.0, 0.1)
    r = 1 + a * t
    res = ml.simulate(control.tf([1], [1, 0]), ml.PID(kp=kp, u_min=-1, u_max=1), t, r,
                      r_between="linear")
    t1 = (1 - 1 / kp) / (1 - a)
    e = a / kp + (1 - a) / kp * np.exp(-kp * (t - t1))
    np.testing.assert_allclose(res.y, np.where(t < t1, t, r - e), atol=1e-9)
    assert res.saturated[:11].all() and not res.saturated[11:].any()
    assert res.n_switches == 1


def radau_loop(c: ml.PID, t: np.ndarray, r: np.ndarray, ramp: bool = True) -> np.ndarray:
    """The continuous loop on Model 2 as an ODE, r a straight line over each step (or held),
    one Radau solve per step."""
    h, kdf = t[1] - t[0], c.kd / c.tf

    def rhs(tau, z, r0, slope):
        rk, (y, omega, integral, xf) = r0 + slope * tau, z
        v = c.kp * (c.bsp * rk - y) + integral + kdf * (c.bsd * rk - y - xf)
        u, e = min(max(v, c.u_min), c.u_max), rk - y
        d_integral = 0.0 if (u != v and e * (v - u) > 0) else c.ki * e     # clamp
        return [omega, (K2 * u - omega) / TAU2, d_integral, (c.bsd * rk - y - xf) / c.tf]

    z, y = np.zeros(4), np.zeros(t.size)
    for k in range(t.size - 1):
        sol = scipy.integrate.solve_ivp(rhs, (0, h), z, method="Radau", rtol=1e-11,
                                        atol=1e-13, args=(r[k], (r[k + 1] - r[k]) / h * ramp))
        z = sol.y[:, -1]
        y[k + 1] = z[0]
    return y


def test_a_limit_crossed_and_left_inside_one_step_is_followed(model2):
    """A sine's slope changes at every sample; with tf < h the derivative overshoots
    inside the step: v passes -15 V and comes back before the next sample (step 7 here).
    Checking the limits only at the samples misses it (an error of 4.6e-3 rad)."""
    t = ml.time_vector(0.3, 5e-3)
    r = ml.sine(t, 1.0, 10.0)
    c = ml.PID(kp=10, ki=2, kd=0.3, tf=1e-3, u_min=-15, u_max=15, antiwindup="clamp")
    res = ml.simulate(model2, c, t, r, r_between="linear")
    assert np.abs(res.v[[7, 8]]).max() < 15 and res.n_switches > res.saturated.sum()
    np.testing.assert_allclose(res.y, radau_loop(c, t, r), atol=1e-9, rtol=0)


def test_a_held_kick_that_leaves_and_reenters_the_limit_inside_a_step_is_followed(model2):
    """kp = 100, tf = 0.1 ms, a held 10 Hz sine: each sample's jump kicks v past 15 V; it
    falls back through the limit and, pushed by kp, crosses it again before the next
    sample. Checking only where each mode ends misses that (2e-3 rad within 60 ms)."""
    t = ml.time_vector(0.06, 1e-3)
    r = ml.sine(t, 1.0, 10.0)
    c = ml.PID(kp=100, ki=0.2, kd=0.15, tf=1e-4, u_min=-15, u_max=15, antiwindup="clamp")
    res = ml.simulate(model2, c, t, r)
    np.testing.assert_allclose(res.y, radau_loop(c, t, r, ramp=False), atol=1e-9, rtol=0)


def test_a_slow_dip_past_the_limit_between_two_samples_is_followed(model2):
    """P control, a unit step: v = kp (1 - y) has its minimum, -kp times the overshoot, at
    the peak of y. With u_min 1 % above that minimum and the minimum in the middle of a
    10 ms step, v dips past the limit and comes back between two samples, in a mode with
    no time constant shorter than the step (found by a test outside the suite: 7.9e-4 rad
    off when the guards were checked only at the samples)."""
    fine = ml.time_vector(0.5, 1e-5)
    y = control.step_response(control.feedback(5.0 * model2, 1), T=fine).outputs
    t_min, v_min = fine[np.argmax(y)], 5.0 * (1 - y.max())
    t = np.arange(50) * (t_min / 9.5)
    c = ml.PID(kp=5.0, tf=0.006, u_min=0.99 * v_min, u_max=100.0)
    res = ml.simulate(model2, c, t, np.ones_like(t))
    assert not res.saturated.any() and res.n_switches == 2       # in and out inside a step
    np.testing.assert_allclose(res.y, radau_loop(c, t, np.ones_like(t), ramp=False),
                               atol=1e-9, rtol=0)


def test_a_jump_of_the_reference_ends_a_slide_along_the_limit(model2):
    """Clamp, sliding on -15 V (kp = 1, ki = 50, the slide test of test_simulator.py); a
    held jump of r lifts v off the limit. The loop must leave the slide there: u = v
    inside the limits, as at every sample, and the same run whichever sample a scanned
    run starts at (a run on a grid 20 times finer, read at the samples)."""
    t = ml.time_vector(0.7, 1e-3)
    c = ml.PID(kp=1.0, ki=50.0, u_min=-15, u_max=15)
    r = ml.square(t, 1.0, 0.4)
    r[497:527] += 0.2
    res = ml.simulate(model2, c, t, r)
    assert res.v[497] == pytest.approx(-14.8, abs=1e-6) and not res.saturated[497]
    np.testing.assert_allclose(res.u, np.clip(res.v, -15, 15), atol=1e-9, rtol=0)
    fine_t = ml.time_vector(0.7, 5e-5)
    fine = ml.simulate(model2, c, fine_t, np.repeat(r, 20)[:fine_t.size])
    np.testing.assert_allclose(res.y, fine.y[::20], atol=1e-9, rtol=0)


def test_a_sharp_derivative_hits_the_limit_at_every_step_of_a_staircase_only(model2):
    t = ml.time_vector(2.0, 1e-3)
    r = ml.sine(t, 1.0, 10.0)
    c = ml.PID(kp=10, ki=0.2, kd=2, tf=1e-4, u_min=-15, u_max=15)
    stairs = ml.simulate(model2, c, t, r)
    ramps = ml.simulate(model2, c, t, r, r_between="linear")
    assert stairs.n_switches >= 0.99 * (t.size - 1)
    assert ramps.n_switches < stairs.n_switches / 2


def test_a_digital_pid_reads_the_reference_only_at_its_samples(model2):
    t = ml.time_vector(1.0, 1e-3)
    r = ml.sine(t, 1.0, 2.0)
    c = ml.PID(**LAB, ts=2e-3)
    held, ramped = (ml.simulate(model2, c, t, r, r_between=b) for b in ("hold", "linear"))
    np.testing.assert_array_equal(held.y, ramped.y)


def test_r_between_is_checked(model2):
    t = ml.time_vector(0.1, 1e-3)
    with pytest.raises(ValueError, match="r_between must be 'hold' or 'linear', got 'cubic'"):
        ml.simulate(model2, ml.PID(kp=1), t, ml.step(t), r_between="cubic")
