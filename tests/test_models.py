"""Model 1 and Model 2 transfer functions.

Outside references:
- CTMS = Control Tutorials for MATLAB and Simulink (University of Michigan),
  "DC Motor Speed: System Modeling" and "System Analysis": J = 0.01 kg m^2,
  b = 0.1 N m s, K = 0.01, R = 1 ohm, L = 0.5 H give P = K/((Js+b)(Ls+R)+K^2),
  poles at about -2 and -10, 0.1 rad/s per V at steady state and a 2.07 s
  (2 %) settling time.
- The DCMCT lab (lab-reference.md): DC gain 17.49 rad/s per V with b = 3.3e-5,
  slow pole about -12.3, fast pole about -12 900 rad/s with L = 0.82 mH and
  about -129 000 with the slip L = 8.2e-5 H.
- Closed form: for a(s) = J L s^2 + (J R + b L) s + (b R + K^2), the poles sum
  to -(R/L + b/J) and multiply to (b R + K^2)/(J L); the DC gain is K/(bR + K^2).
"""

import math
import warnings

import control
import numpy as np
import pytest
from conftest import model1_poles

import motorlib as ml

CTMS = dict(J_rotor=0.01, b=0.1, K=0.01, R=1.0, L=0.5)


@pytest.fixture
def ctms():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its R/L is far from the DCMCT's, by design
        return ml.MotorParams(**CTMS)


def test_ctms_speed_model(ctms):
    G = ml.velocity_tf(ctms)
    poles = np.sort(G.poles().real)
    assert poles == pytest.approx([-10.0, -2.0], rel=5e-3)
    assert float(G.dcgain()) == pytest.approx(0.1, rel=2e-3)
    info = control.step_info(G, T=np.linspace(0, 5, 5001), SettlingTimeThreshold=0.02)
    assert info["SettlingTime"] == pytest.approx(2.07, abs=0.02)


def test_closed_form_pole_sum_product_and_gain():
    p = ml.DCMCT
    J = p.J_total
    poles = ml.velocity_tf(p).poles()
    assert poles.sum().real == pytest.approx(-(p.R / p.L + p.b / J), rel=1e-9)
    assert np.prod(poles).real == pytest.approx((p.b * p.R + p.K**2) / (J * p.L), rel=1e-9)
    assert float(ml.velocity_tf(p).dcgain()) == pytest.approx(p.K / (p.b * p.R + p.K**2))


def test_dcmct_numbers_from_the_datasheet():
    G = ml.velocity_tf(ml.DCMCT)
    slow, fast = sorted(G.poles().real, key=abs)
    # lab reference: DC gain 17.49 with b = 3.3e-5, slow pole about -12.3, fast about -12 900
    assert float(G.dcgain()) == pytest.approx(17.49, abs=0.01)
    assert round(slow, 1) == -12.3 and round(fast, -2) == -12900
    assert [slow, fast] == pytest.approx(model1_poles(ml.DCMCT), rel=1e-9)   # closed form


def test_inductance_slip_moves_the_fast_pole_tenfold():
    with pytest.warns(UserWarning):
        slipped = ml.DCMCT.with_(L=8.2e-5)
    fast = min(ml.velocity_tf(slipped).poles().real)
    assert fast == pytest.approx(-129_000, rel=0.01)


def test_position_is_velocity_over_s():
    P = ml.position_tf(ml.DCMCT)
    G = ml.velocity_tf(ml.DCMCT)
    poles = np.sort(P.poles().real)
    assert poles[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.sort(G.poles().real) == pytest.approx(poles[:-1])
    assert control.minreal(P * control.tf([1, 0], [1]) - G, verbose=False).num[0][0] == \
        pytest.approx([0.0], abs=1e-9)


def test_position_ramp_asymptote_closed_form():
    # theta(t) -> G0 (t - tau1 - tau2) for a 1 V step through G0/((tau1 s+1)(tau2 s+1)s)
    P = ml.position_tf(ml.DCMCT)
    tau1, tau2 = (-1 / p for p in ml.velocity_tf(ml.DCMCT).poles().real)
    G0 = ml.DCMCT.dc_gain
    t = np.linspace(0, 2, 20001)
    res = control.step_response(P, T=t)
    assert res.outputs[-1] == pytest.approx(G0 * (2.0 - tau1 - tau2), rel=1e-6)


def test_first_order_and_its_bad_input():
    G = ml.first_order(17.5, 0.08)
    assert G.poles()[0].real == pytest.approx(-12.5)
    assert float(G.dcgain()) == pytest.approx(17.5)
    for tau in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="tau must be a finite time constant > 0"):
            ml.first_order(17.5, tau)
    with pytest.raises(ValueError, match="K must be a finite gain"):
        ml.first_order(float("inf"), 0.08)


def test_reduced_model_time_constant_closed_form():
    p = ml.DCMCT
    G0 = ml.reduced_velocity_tf(p)
    tau = -1 / G0.poles()[0].real
    assert tau == pytest.approx(p.J_total * p.R / (p.b * p.R + p.K**2))
    assert float(G0.dcgain()) == pytest.approx(float(ml.velocity_tf(p).dcgain()))
    # for the DCMCT, L -> 0 barely moves the slow pole (within 0.1 %)
    assert -1 / tau == pytest.approx(min(ml.velocity_tf(p).poles().real, key=abs), rel=1e-3)
    assert len(ml.reduced_position_tf(p).poles()) == 2


def test_pole_summary(ctms):
    s = ml.pole_summary(ml.velocity_tf(ctms))
    assert s.dominant.real == pytest.approx(-2.0, rel=5e-3)
    assert s.separation == pytest.approx(5.0, rel=1e-2)
    s = ml.pole_summary(ml.position_tf(ml.DCMCT))
    assert np.isinf(s.time_constants[0])  # the integrator comes first
    slow = model1_poles(ml.DCMCT)[0]
    assert s.dominant.real == pytest.approx(slow, rel=1e-9)
    assert "integrator" in str(s) and f"dominant pole {slow:.2f}" in str(s)


def test_models_reject_non_params():
    with pytest.raises(ValueError, match="must be a motorlib.MotorParams"):
        ml.velocity_tf({"R": 1.0})


@pytest.mark.parametrize(("K", "tau", "match"), [("1", 0.1, "K must be a number"),
                                                 (1.0, None, "tau must be a number")])
def test_first_order_names_an_argument_that_is_no_number(K, tau, match):
    with pytest.raises(ValueError, match=f"first_order: {match}"):
        ml.first_order(K, tau)


def test_model_parameters_may_be_0d_arrays_as_everywhere_else():
    # PID and the signal generators took np.array(2.0); first_order and
    # first_order_response refused it
    t = ml.time_vector(1.0, 0.01)
    assert ml.first_order(np.array(2.0), np.array(0.5)).dcgain() == pytest.approx(2.0)
    assert ml.first_order_response(t, np.ones(t.size), np.array(2.0), 0.5) == pytest.approx(
        ml.first_order_response(t, np.ones(t.size), 2.0, 0.5))


def test_the_portable_zoh_matches_closed_forms():
    # motorlib.portable.zoh (the virtual rig's, in Python floats): e^{Ah} of a Jordan block
    # is e^{lambda h} [[1, h], [0, 1]]; with B = [0, 1] the input column is its integral
    from motorlib import portable

    lam, h = -1300.0, 1e-4
    Phi, Gam = portable.zoh([[lam, 1.0], [0.0, lam]], [[0.0], [1.0]], h)
    e = math.exp(lam * h)
    assert [*Phi[0], *Phi[1]] == pytest.approx([e, h * e, 0.0, e], rel=2e-16, abs=0.0)
    # integral of e^{lam s} s ds and of e^{lam s} ds over [0, h]
    g1 = (e * (lam * h - 1) + 1) / lam**2
    g2 = (e - 1) / lam
    assert [Gam[0][0], Gam[1][0]] == pytest.approx([g1, g2], rel=1e-13, abs=0.0)
    # the motor, against scipy's expm (statespace.zoh), to rounding
    from motorlib.statespace import LinearPlant, zoh

    plant = LinearPlant.of_motor(ml.DCMCT)
    B = np.column_stack([plant.B, plant.Bd])
    ref_phi, ref_gam = zoh(plant.A, B, h)
    mine_phi, mine_gam = map(np.array, portable.zoh(plant.A, B, h))
    assert np.allclose(mine_phi, ref_phi, rtol=1e-13, atol=1e-15)
    assert np.allclose(mine_gam, ref_gam, rtol=1e-13, atol=1e-15)
