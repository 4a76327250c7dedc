"""Tests of motorlib.simulator: the exact closed-loop simulator.

Reference values are closed-form solutions (derived in the comments) or python-control's
own linear closed loop; no timing asserts.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from conftest import K2, LAB, TAU2

import motorlib as ml
from motorlib.simulator import Mode
from motorlib.statespace import zoh


def zoh_closed_loop(plant, ctrl, t, r):
    """control's linear closed loop Y/R = feedback(P, C_y) C_r, sampled with ZOH."""
    T = control.feedback(plant, ctrl.feedback_tf()) * ctrl.reference_tf()
    Td = control.sample_system(control.ss(T), t[1] - t[0], method="zoh")
    return np.squeeze(control.forced_response(Td, T=t, U=r).outputs)


def test_unsaturated_loop_equals_controls_linear_closed_loop(model2):
    """Saturation never reached -> exactly the LTI closed loop (issue 5: to 1e-6)."""
    t = ml.time_vector(5.0, 1e-3)
    r = ml.square(t, 0.1, 0.4) + 0.05 * ml.sine(t, 1.0, 1.3)
    c = ml.PID(**LAB, bsd=0.0)   # bsd = 0: no derivative kick, stays within +/-15 V
    res = ml.simulate(model2, c, t, r)
    assert not res.saturation_reached
    np.testing.assert_allclose(res.y, zoh_closed_loop(model2, c, t, r), atol=1e-6, rtol=0)


def test_unsaturated_stiff_model1_equals_controls_linear_closed_loop():
    t = ml.time_vector(2.0, 1e-3)
    r = ml.square(t, 0.05, 0.8)
    c = ml.PID(**LAB)
    for plant in (ml.position_tf(ml.DCMCT), ml.DCMCT):
        res = ml.simulate(plant, c, t, r)
        assert not res.saturation_reached
        ref = zoh_closed_loop(ml.position_tf(ml.DCMCT), c, t, r)
        np.testing.assert_allclose(res.y, ref, atol=1e-6, rtol=0)


def test_saturated_integrator_loop_matches_closed_form():
    """P control of 1/s, |u| <= umax: ramp at umax until kp(1-y) = umax, then exponential.

    y = umax t until t1 = (1 - umax/kp)/umax, then y = 1 - (umax/kp) exp(-kp (t - t1)).
    A coarse step (0.1 s) puts the switch inside a step: the result is still exact.
    """
    kp, umax = 4.0, 1.0
    t = ml.time_vector(3.0, 0.1)
    res = ml.simulate(control.tf([1], [1, 0]), ml.PID(kp=kp, u_min=-umax, u_max=umax),
                      t, np.ones_like(t))
    t1 = (1 - umax / kp) / umax
    exact = np.where(t < t1, umax * t, 1 - umax / kp * np.exp(-kp * (t - t1)))
    np.testing.assert_allclose(res.y, exact, atol=1e-9)
    assert res.saturated[:7].all() and not res.saturated[8:].any()
    assert res.n_switches == 1


def test_motorparams_plant_is_model1_position_tf():
    t = ml.time_vector(2.0, 1e-3)
    r = ml.square(t, 1.0, 0.4)
    c = ml.PID(**LAB)
    a = ml.simulate(ml.DCMCT, c, t, r)
    b = ml.simulate(ml.position_tf(ml.DCMCT), c, t, r)
    assert a.saturation_reached
    np.testing.assert_allclose(a.y, b.y, atol=1e-8)


def test_velocity_pi_with_pole_zero_cancellation_is_first_order():
    """PI with ki/kp = 1/tau on K/(tau s+1): L = kp K/(tau s), y = 1 - exp(-kp K t/tau)."""
    kp = 0.05
    c = ml.PID(kp=kp, ki=kp / TAU2)
    t = ml.time_vector(1.0, 1e-3)
    res = ml.simulate(ml.first_order(K2, TAU2), c, t, np.ones_like(t))
    np.testing.assert_allclose(res.y, 1 - np.exp(-kp * K2 * t / TAU2), atol=1e-9)
    res_mp = ml.simulate(ml.DCMCT, c, t, np.ones_like(t), output="velocity")
    assert res_mp.y[-1] == pytest.approx(1.0, abs=1e-3)


def test_load_torque_offset_of_p_control_and_its_removal_by_integral_action():
    """Steady state with load torque Td and P control: omega = 0, K i = -Td, u = R i,
    u = kp (r - y)  =>  y - r = R Td / (K kp). Integral action removes the offset."""
    p = ml.DCMCT
    t = ml.time_vector(4.0, 1e-3)
    td = np.where(t >= 1.0, 2e-3, 0.0)                 # 2 mN m from t = 1 s
    res = ml.simulate(p, ml.PID(kp=5.0, kd=0.15, tf=0.006), t, np.zeros_like(t), td,
                      disturbance_input="torque")
    assert res.y[-1] == pytest.approx(p.R * 2e-3 / (p.K * 5.0), rel=1e-4)
    res_i = ml.simulate(p, ml.PID(kp=5.0, ki=20.0, kd=0.15, tf=0.006), t, np.zeros_like(t),
                        td, disturbance_input="torque")
    assert abs(res_i.y[-1]) < 1e-3 * abs(res.y[-1])


def test_windup_is_cured_by_clamp_and_backcalc(model2):
    t = ml.time_vector(2.5, 1e-3)
    r = ml.step(t, 5.0)                     # a 5 rad step: long saturation
    over = {}
    for aw in ml.pid.ANTIWINDUP_MODES:
        res = ml.simulate(model2, ml.PID(kp=5, ki=20, kd=0.15, tf=0.006, antiwindup=aw), t, r)
        assert res.saturation_reached
        over[aw] = ml.step_metrics(t, res.y, y_final=5.0)["overshoot"]
    assert over["none"] > 1.5 * over["clamp"]
    assert over["none"] > 1.5 * over["backcalc"]


def test_clamp_freezes_the_integrator_while_saturated(model2):
    t = ml.time_vector(1.0, 1e-3)
    res = ml.simulate(model2, ml.PID(kp=5, ki=20, antiwindup="clamp"), t, ml.step(t, 5.0))
    sat = res.saturated & (res.e > 0)
    assert sat.sum() > 20
    assert np.ptp(res.integral[sat]) == pytest.approx(0.0, abs=1e-9)


def test_unstable_gains_finish_finite_and_do_not_settle(model2):
    """tau s^3 + s^2 + K kp s + K ki is unstable for ki > kp/tau (Routh): kp=1, ki=50."""
    t = ml.time_vector(10.0, 1e-3)
    r = ml.square(t, 1.0, 0.4)
    res = ml.simulate(model2, ml.PID(kp=1.0, ki=50.0), t, r)
    assert res.finite and res.saturation_reached
    assert np.max(np.abs(res.u)) <= 15.0
    assert ml.tracking_metrics(t, r, res.y).mean["settled"] is False


def test_digital_pid_approaches_the_continuous_one(model2):
    t = ml.time_vector(2.5, 1e-4)
    r = ml.square(t, 1.0, 0.4)
    cont = ml.simulate(model2, ml.PID(**LAB), t, r)
    digi = ml.simulate(model2, ml.PID(**LAB, ts=1e-4), t, r)
    slow = ml.simulate(model2, ml.PID(**LAB, ts=1e-2), t, r)
    err_fast = np.max(np.abs(digi.y - cont.y))
    assert err_fast < 0.02
    assert np.max(np.abs(slow.y - cont.y)) > 3 * err_fast
    with pytest.raises(ValueError, match="integer multiple"):
        ml.simulate(model2, ml.PID(**LAB, ts=1.5e-4), t, r)


@pytest.mark.parametrize(("t", "r", "match"), [
    (np.array([0.0, 0.1, 0.3, 0.4]), np.zeros(4), "uniformly sampled"),
    (np.array([0.0, 0.1, 0.1, 0.2]), np.zeros(4), "strictly increasing"),
    (np.array([0.2, 0.1, 0.0]), np.zeros(3), "strictly increasing"),
    (np.linspace(0, 1, 11), np.zeros(10), "r must have the same length as t"),
    (np.linspace(0, 1, 11), np.full(11, np.nan), "r contains NaN"),
    (["0", "a"], np.zeros(2), "t must hold numbers"),
    (np.linspace(0, 1, 3), ["x", "y", "z"], "r must hold numbers"),
])
def test_simulate_rejects_bad_signals(model2, t, r, match):
    with pytest.raises(ValueError, match=match):
        ml.simulate(model2, ml.PID(kp=1), t, r)


def test_simulate_rejects_bad_plants():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="proper"):
        ml.simulate(control.tf([1, 0, 0], [1, 1]), ml.PID(kp=1), t, np.ones(11))
    with pytest.raises(ValueError, match="relative degree"):
        ml.simulate(ml.first_order(K2, TAU2), ml.PID(kp=1, kd=0.1), t, np.ones(11))
    with pytest.raises(ValueError, match="torque"):
        ml.simulate(ml.first_order(K2, TAU2), ml.PID(kp=1), t, np.ones(11), np.zeros(11),
                    disturbance_input="torque")
    with pytest.raises(ValueError, match="plant must be"):
        ml.simulate("motor", ml.PID(kp=1), t, np.ones(11))


def test_clamp_slides_on_the_limit_instead_of_chattering(model2):
    """Conditional integration on the saturation boundary: where the running and the frozen
    integrator both push v back onto the limit, the exact (Filippov) solution slides along
    v = u_max. The simulator must follow it (v at the limit) with few switching instants."""
    t = ml.time_vector(10.0, 1e-3)
    res = ml.simulate(model2, ml.PID(kp=1.0, ki=50.0), t, ml.square(t, 1.0, 0.4))
    sliding = res.saturated & (np.abs(res.v - res.u) < 1e-5)
    assert sliding.sum() > 100
    assert res.n_switches < 1000          # not one or more per sample


def test_zoh_is_controls_sample_system_for_model1():
    """The one ZOH of the package (scipy's cont2discrete) against python-control's."""
    ss = control.ss(ml.velocity_tf(ml.DCMCT))
    Phi, Gam = zoh(np.asarray(ss.A), np.asarray(ss.B), 1e-3)
    ref = control.sample_system(ss, 1e-3, method="zoh")
    np.testing.assert_allclose(Phi, ref.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Gam, ref.B, rtol=1e-12, atol=1e-15)


def test_modes_are_named_and_a_p_loop_goes_saturated_then_linear():
    assert Mode.at(1, "frozen") is Mode.UPPER_FROZEN and Mode.UPPER_FROZEN.side == 1
    assert Mode.at(-1, "slide").sliding and Mode.at(0) is Mode.LINEAR
    # P control of 1/s from 0 to 1 rad with |u| <= 1 V and kp = 4: at the limit until
    # y = 1 - 1/4 (t = 0.75 s), linear after (see the closed-form test above)
    t = ml.time_vector(2.0, 0.01)
    res = ml.simulate(control.tf([1], [1, 0]), ml.PID(kp=4.0, u_min=-1, u_max=1), t,
                      np.ones_like(t))
    assert res.saturated[t < 0.74].all() and not res.saturated[t > 0.76].any()


@pytest.mark.parametrize("name", ["tf", "u_min", "u_max", "tt", "ts"])
def test_pid_arguments_that_are_not_numbers_are_named(name):
    with pytest.raises(ValueError, match=f"PID: {name} must be a number, got 'x'"):
        ml.PID(kp=1.0, **{name: "x"})
