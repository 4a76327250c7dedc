"""The digital PID loop and a weighted lab run, against one continuous simulation (issue 16).

Run: ``python benchmarks/bench_digital.py [--smoke]``. Each row is a CPU-time ratio
against the floor "one continuous simulation" (``common.reference_simulation``: 10 s
of the lab loop at 1 kHz, continuous PID) timed in the same run, interleaved:

1. the same loop with the digital PID (``ts = 1e-3``, the DCMCT's 1 kHz): target 3;
2. ``ml.simulate_experiment("weights_1b", K, tau)`` (12 s at 1 kHz, the gravity torque
   of a brass weight as a function of the angle, in one pass): target 20.

Printed above the rows, the exactness behind them: the digital loop's max |difference|
from the per-sample law (DigitalPID every sample, through a callable disturbance that
returns zero), and the weighted run's from the waveform relaxation it replaced
(``tests/relaxation.py``, run to convergence and with the old 1e-6 rad
stop); and a tuner-sized run (5 s), digital against continuous.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import common
import numpy as np

import motorlib as ml
from motorlib.statespace import one_blas_thread

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from relaxation import relaxed  # noqa: E402  (the old relaxation, the tests' reference)

PLANT = ml.first_order(common.K2, common.TAU2) * ml.integrator()
DIGITAL = common.LAB_PID.with_(ts=1e-3)


def digital_simulation(duration: float):
    t = ml.time_vector(duration, 1e-3)
    r = ml.square(t, 1.0, 0.4)

    def run() -> ml.simulator.SimResult:
        with one_blas_thread():
            return ml.simulate(PLANT, DIGITAL, t, r)

    return run, t, r


def weights_1b(smoke: bool) -> ml.ExperimentSettings:
    """The run (smoke: its first period, 2.5 s)."""
    s = ml.EXPERIMENTS["weights_1b"]
    return dataclasses.replace(s, duration=2.5) if smoke else s


def exactness(smoke: bool) -> str:
    run, t, r = digital_simulation(0.5 if smoke else 10.0)
    law = ml.simulate(PLANT, DIGITAL, t, r, disturbance=lambda k, y: 0.0)
    scanned = run()
    lines = [f"digital loop vs the per-sample law ({t.size} samples): max |dy| = "
             f"{np.max(np.abs(scanned.y - law.y)):.1e} rad, max |du| = "
             f"{np.max(np.abs(scanned.u - law.u)):.1e} V"]
    s = weights_1b(smoke)
    one = ml.simulate_experiment(s, common.K2, common.TAU2)
    for label, stop in (("converged", 1e-12), ("old 1e-6 rad stop", 1e-6)):
        y, changes = relaxed(s, 30, common.K2, common.TAU2, stop)
        lines.append(f"{s.name} one pass vs relaxation ({label}, {len(changes)} sweeps): "
                     f"max |d theta| = {np.max(np.abs(one.position - y)):.1e} rad")
    return "\n".join(lines)


def tuner_sized(smoke: bool) -> str:
    duration = 0.5 if smoke else 5.0
    t = ml.time_vector(duration, 1e-3)
    r = ml.square(t, 1.0, 0.4)
    digital, continuous, ratio = common.interleaved(
        lambda: ml.simulate(PLANT, DIGITAL, t, r).metrics(),
        lambda: ml.simulate(PLANT, common.LAB_PID, t, r).metrics(), 1 if smoke else 7)
    return (f"tuner-sized run ({duration:g} s at 1 kHz, simulate + metrics): digital "
            f"{digital * 1e3:.1f} ms, continuous {continuous * 1e3:.1f} ms CPU ({ratio:.2f}x)")


def ratios(smoke: bool) -> list[common.Ratio]:
    rounds = 1 if smoke else 9
    print(exactness(smoke))
    print(tuner_sized(smoke))
    floor = common.reference_simulation(smoke)
    digital, base, ratio = common.interleaved(digital_simulation(0.5 if smoke else 10.0)[0],
                                              floor, rounds)
    rows = [common.Ratio("digital PID loop / continuous loop", ratio, 3.0,
                         f"{digital * 1e3:.1f} ms / {base * 1e3:.1f} ms CPU")]
    s = weights_1b(smoke)
    lab, base, ratio = common.interleaved(
        lambda: ml.simulate_experiment(s, common.K2, common.TAU2), floor, rounds)
    rows.append(common.Ratio("simulate_experiment('weights_1b') / one continuous simulation",
                             ratio, 20.0, f"{lab * 1e3:.1f} ms / {base * 1e3:.1f} ms CPU"))
    return rows


if __name__ == "__main__":
    raise SystemExit(common.main(ratios))
