"""The exact flow of one mode (motorlib.modes.ModeSystem.flow): its Taylor series in
balanced coordinates where ``||Ab|| tau <= 1``, scipy's ``expm`` beyond.

References: closed-form solutions of linear ODEs with constant input, and
``scipy.linalg.expm`` of the augmented matrix (Van Loan) on the simulator's own modes.
"""

import numpy as np
import pytest
import scipy.linalg

import motorlib as ml
from motorlib import simulator
from motorlib.modes import Mode, ModeSystem


def _mode(A, B):
    A, B = np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float)
    n = A.shape[0]
    return ModeSystem(Mode.LINEAR, A, np.hstack([B, np.zeros((n, 4 - B.shape[1]))]),
                      np.zeros((4, n + 4)), np.zeros((0, n + 4)), [], 0.0)


def _expm_flow(s, z, w, tau):
    n = z.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = s.A * tau, (s.B @ w) * tau
    E = scipy.linalg.expm(M)
    return E[:n, :n] @ z + E[:n, n]


def test_double_integrator_with_constant_force_is_a_parabola():
    # x'' = u: x = x0 + v0 t + u t^2 / 2 (the angle under a held voltage, friction-free)
    s = _mode([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    for tau in (0.0, 1e-4, 0.3, 0.999):
        x, v = s.flow(np.array([0.5, -2.0]), np.array([3.0, 0, 0, 0]), tau)
        assert x == pytest.approx(0.5 - 2.0 * tau + 1.5 * tau**2, abs=1e-15)
        assert v == pytest.approx(-2.0 + 3.0 * tau, abs=1e-15)


def test_oscillator_rotates_and_lag_decays():
    w0 = 40.0                     # rad/s: x'' = -w0^2 x, so ||A|| tau crosses 1 inside the run
    s = _mode([[0.0, 1.0], [-w0**2, 0.0]], [[0.0], [0.0]])
    # balanced by powers of two: [[0, 32], [-50, 0]], against 1600 unbalanced
    assert w0 <= s.taylor()[0] <= 2 * w0
    # the series up to 1/50 s; expm beyond, to its own accuracy over 16 rad of rotation
    for tau, tol in ((0.001, 2e-15), (0.02, 2e-15), (0.05, 1e-14), (0.4, 1e-12)):
        x, v = s.flow(np.array([1.0, 0.0]), np.zeros(4), tau)
        assert x == pytest.approx(np.cos(w0 * tau), abs=tol)
        assert v == pytest.approx(-w0 * np.sin(w0 * tau), abs=w0 * tol)
    lag = _mode([[-1 / 0.0815]], [[17.49 / 0.0815]])    # Model 2's velocity, 2 V held
    for tau in (1e-3, 0.05, 1.0):
        (omega,) = lag.flow(np.array([0.0]), np.array([2.0, 0, 0, 0]), tau)
        assert omega == pytest.approx(2 * 17.49 * -np.expm1(-tau / 0.0815), rel=1e-15)


def _loops():
    """The simulator's loops (and so its modes) for slow, stiff and sliding cases."""
    loops, run = [], simulator._Loop.run

    def keep(self, *args):
        loops.append(self)
        return run(self, *args)

    P2 = ml.first_order(17.49, 0.0815) * ml.integrator()
    t = ml.time_vector(3.0, 1e-3)
    r = ml.square(t, 1.0, 0.4)
    cases = [(P2, ml.PID(kp=5.0, ki=0.2, kd=0.15, tf=0.006)),
             (ml.position_tf(ml.DCMCT), ml.PID(kp=5.0, ki=0.2, kd=0.15, tf=0.006)),
             (P2, ml.PID(kp=50.0, ki=5.0, kd=0.6, tf=0.002, bsp=0.5, bsd=0.0)),
             (P2, ml.PID(kp=10.0, ki=0.2, kd=2.0, tf=1e-4))]
    simulator._Loop.run = keep
    try:
        for plant, ctrl in cases:
            ml.simulate(plant, ctrl, t, r)
    finally:
        simulator._Loop.run = run
    return loops


def test_the_series_matches_expm_on_every_mode_the_simulator_builds():
    rng = np.random.default_rng(7)
    series = total = 0
    for loop in _loops():
        for s in loop.systems.values():
            norm, scale, _ = s.taylor()
            for _ in range(50):
                z = rng.normal(size=s.A.shape[0]) * rng.choice([1e-3, 1.0, 1e3])
                w = np.array([rng.normal(), rng.normal(), 15.0, 1.0])
                tau = loop.h * rng.random() ** 2
                series, total = series + (norm * tau <= 1), total + 1
                ours, exact = s.flow(z, w, tau) / scale, _expm_flow(s, z, w, tau) / scale
                size = max(np.abs(exact).max(), np.abs(z / scale).max())
                assert np.abs(ours - exact).max() <= 1e-14 * size
    assert total / 2 < series < total      # both ways are tested, the series most


def test_one_step_matches_scipys_zero_order_hold_on_every_mode():
    from motorlib.statespace import zoh

    kinds = set()
    for loop in _loops():
        for s in loop.systems.values():
            norm, scale, _ = s.taylor()
            kinds.add(norm * loop.h <= 1)
            Phi, Gam = s.step(loop.h)
            Phi_ref, Gam_ref = zoh(s.A, s.B, loop.h)
            # balanced coordinates, where both are computed to rounding
            assert np.abs((Phi - Phi_ref) / scale[:, None] * scale).max() <= 1e-14 * max(
                1.0, np.abs(Phi_ref / scale[:, None] * scale).max())
            assert np.abs((Gam - Gam_ref) / scale[:, None]).max() <= 1e-14 * max(
                1.0, np.abs(Gam_ref / scale[:, None]).max())
    assert kinds == {True, False}          # the series and scipy's zoh both answered
