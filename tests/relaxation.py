"""The waveform relaxation that ``lab_sim`` replaced, kept as a reference.

Simulate with the gravity torque along the previous run's angle, repeat until the angle
stops changing. ``tests/test_lab_sim.py`` checks that the one-pass run is its fixed
point; ``benchmarks/bench_digital.py`` prints how far the one pass is from it.
"""

import numpy as np

import motorlib as ml

K, TAU = 17.1, 0.080     # a Model 2 close to the fitted one (rad/s/V, s)


def relaxed(s, max_sweeps=30, K=K, tau=TAU, tol=1e-12):
    """The old waveform relaxation: simulate with the gravity torque along the previous
    run's angle until the angle changes by less than ``tol``; the angle (logged) and the
    changes."""
    p = ml.DCMCT
    tau = tau * (p.J_total + sum(w.inertia for w in s.weights)) / p.J_total
    plant, ctrl = ml.first_order(K, tau) * ml.integrator(), ml.virtual_lab.experiment_pid(s)
    t = np.arange(round(s.duration / 1e-3)) * 1e-3
    y, changes = np.zeros_like(t), []
    while not changes or (changes[-1] >= tol and len(changes) < max_sweeps):
        torque = -ml.G * sum(w.mass * w.radius * np.sin(y + w.angle) for w in s.weights)
        new = ml.simulate(plant, ctrl, t, s.reference(t), disturbance=p.R / p.K * torque).y
        changes.append(float(np.max(np.abs(new - y))))
        y = new
    return y[::10], changes
