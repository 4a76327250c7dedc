"""Speed and accuracy of motorlib.simulate and of one PIDTuner update (issues 5 and 17).

Run: ``python benchmarks/bench_pid.py [--smoke]``. Prints a table of measurements, then
the ratio rows; measured in this run:

1. 10 s of the saturated loop at 1 kHz with Model 2 (lab gains kp=5, ki=0.2, kd=0.15,
   tf=0.006, +/-15 V, clamp; ``common.reference_simulation``, the floor "one continuous
   simulation" of the other benchmarks): time of ``ml.simulate``, of the peer
   ``control.input_output_response`` on the same nonlinear loop, and of a plain
   per-step loop in numpy (plant ZOH-discretised by scipy, the PID evaluated once per
   sample: what one writes by hand), and the ratios. The three are timed in
   interleaved rounds, all with one BLAS thread; a ratio is the median over the
   rounds of the ratio within a round. The CPU-time ratio (``time.process_time``) is
   the one judged: other processes' load does not enter it, while on a busy machine a
   run of milliseconds loses a whole scheduler slice more often, relative to its
   length, than a run of seconds (the wall-clock row shows that, with the load
   average). In each round ours is the median of 11 runs in a row (the first after the
   peer finds the caches cold; a slider's runs do not), each peer runs once. Last, the
   switching instants' share: exact flows (``ModeSystem.flow``: a Taylor series in a
   slow mode, a scipy ``expm`` in a fast one) per switch, and the CPU time of the sample
   steps that contain a switch;
2. max |error| against a tight-tolerance continuous-time reference (scipy ``solve_ivp``
   Radau, rtol 1e-10, on the same continuous loop written out by hand) on the
   +/-1 rad 0.4 Hz square wave, for Model 2 and for the stiff Model 1;
3. the median time of one tuner update (simulate, metrics, line update, no browser), with
   the continuous PID and with the "digital 1 kHz" switch on (digital loop plus the
   continuous one kept for comparison);
   and the slowest tuner simulation over 16 corners of its sliders (square and sine,
   0.4 and 10 Hz, kd 0 and 2, tf 6 ms and 0.1 ms), printed with the switching
   instants it located inside sample steps and the CPU time per instant (the tuner
   ramps a sine between samples; as a held staircase it would kick a 0.1 ms
   derivative filter past the limit in every step);
4. with saturation never reached, the distance to control's linear closed loop.

Targets, as ratio rows (<= target): (1) CPU time / 10 ms <= 1, / control's <= 0.01
(>= 100x faster), / the numpy loop's <= 1 (issue 17); (2) error / 1e-9 rad <= 1 (issue 17;
issue 5 asked 1e-3); (3) update / 30 ms <= 1, both switch positions (issue 16 asks the
digital loop <= 3x the continuous one, which brings it in budget), and at the slowest
corner (issue 16: a student never waits on the workbook); (4) error / 1e-12 rad
<= 1 (issue 17; issue 5 asked 1e-6). The absolute times and tolerances are budgets the
issues set; the rows divide by them. ``--smoke``: 0.5 s of simulated time, one round.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import statistics
import time

import common
import control
import matplotlib
import numpy as np
import scipy.integrate
import scipy.signal

matplotlib.use("Agg")

import motorlib as ml  # noqa: E402
from motorlib import simulator  # noqa: E402
from motorlib.statespace import one_blas_thread  # noqa: E402
from motorlib.widgets import PID_TUNER_DEFAULTS, PIDTuner, pid_tuner_update  # noqa: E402

K2, TAU2, CTRL = common.K2, common.TAU2, common.LAB_PID

ROUNDS = 7
BUDGET_S = 0.010            # one continuous simulation (issue 17)
TUNER_BUDGET_S = 0.030      # one tuner update
TOLERANCE = 1e-9            # rad, against the Radau reference (issue 17)
LINEAR_TOLERANCE = 1e-12    # rad, against control's linear loop (issue 17)


@contextlib.contextmanager
def instrumented(cls: type, name: str):
    """Count the calls of method ``cls.name`` and sum their CPU time (s) while inside."""
    method = getattr(cls, name)
    tally = {"calls": 0, "cpu": 0.0}

    def counted(*args, **kwargs):
        c0 = time.process_time()
        try:
            return method(*args, **kwargs)
        finally:
            tally["calls"] += 1
            tally["cpu"] += time.process_time() - c0

    setattr(cls, name, counted)
    try:
        yield tally
    finally:
        setattr(cls, name, method)


def peer_loop(plant: control.LTI, c: ml.PID) -> control.InterconnectedSystem:
    """The same loop in python-control: PID with saturation and clamp as a nonlinear system."""
    kdf = c.kd / c.tf

    def controller_output(x, r, y):
        v = c.kp * (c.bsp * r - y) + x[0] + kdf * (c.bsd * r - y - x[1])
        return v, min(max(v, c.u_min), c.u_max)

    def update(t, x, u, params):
        r, y = u
        v, sat = controller_output(x, r, y)
        e = r - y
        dI = 0.0 if (sat != v and e * (v - sat) > 0) else c.ki * e
        return [dI, (c.bsd * r - y - x[1]) / c.tf]

    def output(t, x, u, params):
        return [controller_output(x, u[0], u[1])[1]]

    pid = control.nlsys(update, output, inputs=["r", "y"], outputs=["u"], states=2,
                        name="pid")
    P = control.ss(plant, inputs="u", outputs="y", name="plant")
    return control.interconnect([pid, P], inputs="r", outputs="y")


def numpy_loop(plant: control.LTI, c: ml.PID, t: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The peer written by hand: a per-step loop, the plant's ZOH from scipy, the PID's
    integrator and derivative filter by Euler steps at the sample rate, clamp anti-windup."""
    ss = control.ss(plant)
    h = float(t[1] - t[0])
    Phi, Gam, C, _, _ = scipy.signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), h, method="zoh")
    gam, C = Gam[:, 0], C[0]
    x = np.zeros(Phi.shape[0])
    integ = xf = 0.0
    kdf = c.kd / c.tf
    y = np.zeros(t.size)
    for k in range(t.size):
        y[k] = yk = C @ x
        rk = r[k]
        e = rk - yk
        v = c.kp * (c.bsp * rk - yk) + integ + kdf * (c.bsd * rk - yk - xf)
        u = min(max(v, c.u_min), c.u_max)
        if not (u != v and e * (v - u) > 0):
            integ += h * c.ki * e
        xf += h * (c.bsd * rk - yk - xf) / c.tf
        x = Phi @ x + gam * u
    return y


def radau_reference(model: int, t: np.ndarray, r: np.ndarray, c: ml.PID) -> np.ndarray:
    """The continuous loop as an ODE in physical states, piece by piece of constant r."""
    kdf = c.kd / c.tf
    if model == 2:
        def plant(x, u):
            return [x[1], (K2 * u - x[1]) / TAU2]
        nx = 2
    else:
        p = ml.DCMCT
        J = p.J_total

        def plant(x, u):
            return [x[1], (p.K * x[2] - p.b * x[1]) / J, (u - p.R * x[2] - p.K * x[1]) / p.L]
        nx = 3

    def rhs(_t, z, rk):
        y, integ, xf = z[0], z[nx], z[nx + 1]
        v = c.kp * (c.bsp * rk - y) + integ + kdf * (c.bsd * rk - y - xf)
        u = min(max(v, c.u_min), c.u_max)
        e = rk - y
        d_integ = 0.0 if (u != v and e * (v - u) > 0) else c.ki * e
        return plant(z[:nx], u) + [d_integ, (c.bsd * rk - y - xf) / c.tf]

    bounds = np.unique(np.concatenate([[0], np.flatnonzero(np.diff(r)) + 1, [t.size - 1]]))
    z = np.zeros(nx + 2)
    y = np.zeros(t.size)
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        sol = scipy.integrate.solve_ivp(rhs, (t[a], t[b]), z, method="Radau", rtol=1e-10,
                                        atol=1e-12, t_eval=t[a:b + 1], args=(r[a],))
        if not sol.success:
            raise RuntimeError(f"reference solver failed: {sol.message}")
        y[a:b + 1] = sol.y[0]
        z = sol.y[:, -1]
    return y


def tuner_update_time(plant: control.LTI, t: np.ndarray, digital: bool, repeats: int
                      ) -> float:
    """Median CPU time of one headless PIDTuner update moving kp."""
    with contextlib.redirect_stdout(io.StringIO()):    # the view's display() outside Jupyter
        tuner = PIDTuner(plant, t=t, digital=digital)
    values = iter(np.linspace(1.0, 8.0, 200))
    return common.median_cpu(lambda: tuner.update(kp=float(next(values))), repeats)


def tuner_corners(plant: control.LTI, smoke: bool) -> list[tuple[float, dict, int]]:
    """CPU time of the tuner's simulation (``pid_tuner_update``) at corners of its sliders.

    Square and sine references at the lab's 0.4 Hz and the slider's highest 10 Hz, no
    and the largest derivative gain (kd = 2), the default and the shortest filter time
    (6 ms, 0.1 ms); kp = 10, ki = 0.2, 1 rad, +/-15 V, clamp. Each with the number of
    switching instants the continuous loop located inside sample steps.
    """
    t = ml.time_vector(0.5 if smoke else 5.0, 1e-3)
    grid = list(itertools.product(("square", "sine"), (0.4, 10.0), (0.0, 2.0), (0.006, 1e-4)))
    out = []
    for reference, frequency, kd, tf in grid[-2:] if smoke else grid:
        settings = {**PID_TUNER_DEFAULTS, "kp": 10.0, "ki": 0.2, "kd": kd, "tf": tf,
                    "reference": reference, "frequency": frequency}
        start = time.process_time()
        with one_blas_thread():
            result = pid_tuner_update(plant, t, **settings)["result"]
        shown = {k: settings[k] for k in ("reference", "frequency", "kd", "tf")}
        out.append((time.process_time() - start, shown, result.n_switches))
    return out


def ratios(smoke: bool) -> list[common.Ratio]:
    rows, out = [], []

    def row(what, ours, peer, ratio, target):
        rows.append((what, ours, peer, ratio, target))

    def ratio(name, value, target, detail):
        out.append(common.Ratio(name, value, target, detail))

    rounds = 1 if smoke else ROUNDS
    reference = common.reference_simulation(smoke)
    res = reference()
    t, r = res.t, res.r
    P2 = ml.first_order(K2, TAU2) * ml.integrator()

    # 1. speed against control.input_output_response and a numpy loop, interleaved rounds
    if not res.saturation_reached:
        raise RuntimeError("the reference loop no longer reaches the voltage limit")
    loop = peer_loop(P2, CTRL)
    peer_res = {}

    def run_peer():
        peer_res["y"] = control.input_output_response(loop, t, r).outputs

    walls: dict = {}
    in_a_row = 1 if smoke else 11

    def per_round(fn) -> float:
        """CPU time of ``fn()`` in one round: for ours the median of ``in_a_row`` runs
        (the first after the peer finds the caches cold, a slider's do not), one run of the
        peers; the median wall-clock time kept in ``walls``."""
        cpu, wall = [], []
        for _ in range(in_a_row if fn is reference else 1):
            w0 = time.perf_counter()
            cpu.append(common.cpu_time(fn))
            wall.append(time.perf_counter() - w0)
        walls.setdefault(fn, []).append(statistics.median(wall))
        return statistics.median(cpu)

    load = common.load_note()
    with one_blas_thread():
        ours, peer, to_peer = common.interleaved(reference, run_peer, rounds, per_round)
        ours_w, peer_w = (statistics.median(walls.pop(f)) for f in (reference, run_peer))
        ours_l, loop_time, to_loop = common.interleaved(
            reference, lambda: numpy_loop(P2, CTRL, t, r), rounds, per_round)
    loop_name = f"{t[-1]:g} s saturated loop, 1 kHz, Model 2"
    row(f"{loop_name} (CPU, {rounds} rounds)", f"{ours * 1e3:.2f} ms", f"{peer * 1e3:.0f} ms",
        f"{1 / to_peer:.0f}x", "<= 10 ms, >= 100x")
    row(f"  the same, wall clock ({load})", f"{ours_w * 1e3:.2f} ms",
        f"{peer_w * 1e3:.0f} ms", f"{peer_w / ours_w:.0f}x", "(the load enters)")
    row("  the same, numpy per-step ZOH loop (CPU)", f"{ours_l * 1e3:.2f} ms",
        f"{loop_time * 1e3:.1f} ms", f"{1 / to_loop:.1f}x", ">= 1x")
    ratio(f"one continuous simulation ({loop_name}): CPU / 10 ms budget", ours / BUDGET_S, 1.0,
          f"{ours * 1e3:.2f} ms")
    ratio("one continuous simulation / control.input_output_response (>= 100x faster)",
          to_peer, 0.01, f"{ours * 1e3:.2f} ms / {peer * 1e3:.0f} ms CPU")
    ratio("one continuous simulation / numpy per-step ZOH loop (no slower)", to_loop, 1.0,
          f"{ours_l * 1e3:.2f} ms / {loop_time * 1e3:.1f} ms CPU")

    # the switching instants (brentq on the exact flow): their cost per switch
    repeats = 1 if smoke else 11
    with one_blas_thread(), instrumented(simulator._System, "flow") as flows, \
            instrumented(simulator._Loop, "event_step") as steps:
        n_switches = sum(ml.simulate(P2, CTRL, t, r).n_switches for _ in range(repeats))
    row("  switching instants (brentq): exact flows, CPU per switch",
        f"{flows['calls'] / n_switches:.1f} flows, {steps['cpu'] / n_switches * 1e3:.2f} ms",
        "", f"{steps['cpu'] / repeats / ours:.0%} of run", "")
    peer_err = float(np.max(np.abs(peer_res["y"] - res.y)))
    loop_err = float(np.max(np.abs(numpy_loop(P2, CTRL, t, r) - res.y)))

    # 2. accuracy against a tight-tolerance continuous-time reference
    for model, plant, name in ((2, P2, "Model 2"), (1, ml.position_tf(ml.DCMCT), "Model 1")):
        ref = radau_reference(model, t, r, CTRL)
        err = float(np.max(np.abs(ml.simulate(plant, CTRL, t, r).y - ref)))
        extra = f"{peer_err:.1e} / {loop_err:.1e} rad" if model == 2 else ""
        row(f"max |error| vs Radau rtol 1e-10, {name}", f"{err:.1e} rad", extra, "",
            "<= 1e-9 rad")
        ratio(f"max |error| vs Radau rtol 1e-10, {name} / 1e-9 rad", err / TOLERANCE, 1.0,
              f"{err:.1e} rad")

    # 3. one tuner update, headless, continuous and with the digital 1 kHz switch on
    t_tuner = ml.time_vector(0.5, 1e-3) if smoke else ml.time_vector(5.0, 1e-3)
    for digital, what in ((False, ""), (True, ", digital 1 kHz + continuous")):
        upd = tuner_update_time(P2, t_tuner, digital, 1 if smoke else 31)
        row(f"one PIDTuner update{what} (simulate, metrics, lines)", f"{upd * 1e3:.2f} ms", "",
            "", "<= 30 ms")
        ratio(f"one PIDTuner update{what}: CPU / 30 ms budget", upd / TUNER_BUDGET_S, 1.0,
              f"{upd * 1e3:.2f} ms")

    # 3b. the slowest update over corners of the tuner's sliders
    corners = sorted(tuner_corners(P2, smoke), key=lambda c: -c[0])
    print(f"tuner simulations at {len(corners)} slider corners: median "
          f"{statistics.median(c[0] for c in corners) * 1e3:.1f} ms; slowest:")
    for seconds, settings, switches in corners[:3]:
        per = f", {seconds / switches * 1e3:.2f} ms per instant" if switches else ""
        print(f"  {seconds * 1e3:7.1f} ms, {switches} switching instants located{per}: "
              f"{settings}")
    ratio(f"slowest tuner simulation of {len(corners)} slider corners: CPU / 30 ms budget",
          corners[0][0] / TUNER_BUDGET_S, 1.0, f"{corners[0][0] * 1e3:.0f} ms")

    # 4. unsaturated: the linear closed loop of control
    small = 0.05 * r
    c_lin = CTRL.with_(bsd=0.0)
    lin = ml.simulate(P2, c_lin, t, small)
    if lin.saturation_reached:
        raise RuntimeError("the small reference reaches the voltage limit")
    T = control.feedback(P2, c_lin.feedback_tf()) * c_lin.reference_tf()
    Td = control.sample_system(control.ss(T), 1e-3, method="zoh")
    ref_lin = np.squeeze(control.forced_response(Td, t, small).outputs)
    err_lin = float(np.max(np.abs(lin.y - ref_lin)))
    row("unsaturated vs control feedback + forced_response", f"{err_lin:.1e} rad", "", "",
        "<= 1e-12 rad")
    ratio("unsaturated vs control feedback + forced_response / 1e-12 rad",
          err_lin / LINEAR_TOLERANCE, 1.0, f"{err_lin:.1e} rad")

    head = ("measurement", "motorlib", "peer", "ratio", "target")
    widths = [max(len(str(x[i])) for x in rows + [head]) for i in range(len(head))]
    for line in [head] + rows:
        print("  ".join(str(x).ljust(w) for x, w in zip(line, widths, strict=True)).rstrip())
    print("(peer column of the Model 2 accuracy row: the max deviation from motorlib of "
          "control.input_output_response / of the numpy per-step loop)")
    return out


if __name__ == "__main__":
    raise SystemExit(common.main(ratios))
